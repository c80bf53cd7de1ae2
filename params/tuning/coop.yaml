# Rover-drone cooperation in the companion (companion/coop, run with --drone-url). Every key:
# [range] unit; meaning. Schema: companion/coop/params.py. vehicles.rover_speed_mps must be the
# speed the companion drives at (companion.yaml mission.cruise_speed_mps): meeting points are
# planned with it. Targets are kept in the autopilot's own geofence (downloaded by the companion);
# safety.fence_alt_max_m is the drone's ceiling, which the fence plan type does not carry.
#
# follow (rover follows drone): the rover holds a point standoff_m behind the drone on its course,
# tracked with the point's velocity fed forward plus distance_gain_per_s x its position error
# (ArduPilot AP_Follow: FOLL_OFS_* relative to the leader, FOLL_POS_P; PX4 follow-me: the
# offset relative to the target's course, held while it hovers). When the drone turns, the point
# swings round it on the standoff circle at swing_rate_degps, so the rover circles at the
# standoff instead of cutting the corner toward the drone (the line-of-sight law went to 1.7 m of
# it). Why not the others: AP_Follow's heading is the copter's yaw, which a camera or pilot sets,
# not where it goes; an unfiltered course offset jumps 90 deg at a corner and the rover crosses
# the circle's chord (2.1 m from the drone on a 3 m standoff); breadcrumbs on the drone's track
# dip to 2.1 m at a right-angle corner at the standoff's arc length, and when the drone flies back
# along its track the point behind it lies beyond the drone, so the rover would drive under it; a
# distance floor keeps the cut corner, only shorter. 6 deg/s: the point's speed is at most
# sqrt(v_drone^2 + (standoff x rate)^2), 0.47 m/s for a 0.35 m/s drone at 3 m, within the rover's
# 0.5 m/s (rate <= sqrt(v_rover^2 - v_drone^2) / standoff = 6.8 deg/s); a 90 deg turn takes 15 s.
# Inside the standoff the rover closes no faster than the drone draws away (no parameter: the
# standoff is the line). SITL, 8 m square at 0.35 m/s: closest 2.93-2.95 m, RMS 0.11-0.12 m.
#
vehicles:
  rover_speed_mps: 0.5  # [0.05, 5] m/s; rover speed limit (meeting plans)
  drone_speed_mps: 5.0  # [0.1, 30] m/s; drone speed limit (meeting plans)
  drone_sysid: 2  # [1, 255]; MAVLink system id of the drone's autopilot
follow:
  standoff_m: 3.0  # [0.5, 100] m; rover follows drone at this ground distance
  distance_gain_per_s: 0.5  # [0.05, 5] 1/s; rover follow: speed added per metre of position error
  swing_rate_degps: 6.0  # [0.5, 90] deg/s; rover follow: the standoff point swings round the drone at most this fast when its course turns (the point's speed, drone's + standoff x rate, within the rover's)
  aim_distance_m: 1.0  # [0.2, 20] m; rover follow: the rover's target is put this far along its desired velocity (guidance steers to it, never stopping there)
  leader_stopped_mps: 0.1  # [0, 5] m/s; rover follow: drone slower than this counts as stopped
  min_speed_mps: 0.05  # [0, 1] m/s; rover follow: a desired speed below this holds the rover (the drone stopped: the rover stops within min_speed / gain of the standoff)
  drone_height_m: 10.0  # [1, 500] m; drone height above home when following
  drone_offset_north_m: 0.0  # [-100, 100] m; drone offset from the rover, N
  drone_offset_east_m: 0.0  # [-100, 100] m; drone offset from the rover, E
meet:
  meet_radius_m: 0.75  # [0.1, 20] m; met when the horizontal separation is within this
  drone_height_m: 10.0  # [1, 500] m; drone height above home while meeting
  approach_gain_per_s: 1.0  # [0.1, 10] 1/s; drone approach: commanded speed = gain × distance, up to its cap
safety:
  altitude_floor_m: 5.0  # [0.5, 500] m; drone never commanded below this height above home
  fence_alt_max_m: 50.0  # [2, 10000] m; drone never commanded above this height (FENCE_ALT_MAX)
link:
  rover_timeout_s: 0.5  # [0.1, 30] s; no rover position this long: link lost, behaviour stops
  drone_timeout_s: 0.5  # [0.1, 30] s; no drone position this long: link lost, behaviour stops
  update_rate_hz: 10.0  # [0.5, 50] Hz; targets computed and sent this often
  heartbeat_rate_hz: 1.0  # [0.2, 10] Hz; our GCS HEARTBEAT rate on the drone link (its failsafe watches it)
  mode_retry_s: 1.0  # [0.1, 10] s; a mode asked of a vehicle again this often until it reports it
