"""Cooperation in SITL, each in a world of its own: the drone's link cut mid-rendezvous (for
good), and a meeting with a PX4 drone (OFFBOARD). Times are simulated seconds.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest
from test_coop_sitl import ROVER_HOLD, checked_meet
from test_coop_support import HEIGHT_M, START_DISTANCE_M, coop_sitl, met_figures, place_drone

from companion.coop.service import (
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED,
    PX4_OFFBOARD,
    CoopCommand,
)

pytestmark = pytest.mark.sim


def test_meeting_in_minimum_time_with_a_px4_drone_in_offboard(tmp_path: Path) -> None:
    with coop_sitl(tmp_path, drone_autopilot="px4") as sitl:
        sitl.prepare(HEIGHT_M)
        took_s, separation, predicted = checked_meet(sitl, CoopCommand.MEET_MIN_TIME)
        hb = sitl.drone.heartbeat
        assert hb is not None and hb.custom_mode == PX4_OFFBOARD  # entered by the companion
    print(f"minimum time, PX4 drone: met in {took_s:.1f} s (predicted {predicted:.1f} s)")
    assert separation <= 1.0
    assert took_s <= 1.5 * predicted


def test_drone_link_lost_mid_rendezvous_rover_holds_within_1_s_and_says_so(tmp_path: Path) -> None:
    with coop_sitl(tmp_path) as sitl:
        sitl.prepare(HEIGHT_M)
        assert sitl.coop(CoopCommand.MEET_MIDPOINT) == MAV_RESULT_ACCEPTED
        ref = sitl.reference
        assert ref is not None

        def driving() -> bool:
            fix = sitl.rover.fix(ref)
            return fix is not None and fix.ground_speed_mps > 0.4

        sitl.run_until(driving, 10.0)
        assert driving()
        sitl.relay.cut()
        t_cut = sitl.relay.last_time_boot_s  # the drone's last word to the companion
        samples: list[tuple[float, float]] = []
        while sitl.clock.now_s() < t_cut + 3.0:
            sitl.wait(0.05)
            fix = sitl.rover.fix(ref)
            assert fix is not None
            samples.append((sitl.clock.now_s(), fix.ground_speed_mps))
        said = sitl.said("drone link lost")
        assert said, sitl.texts
        stopped = next(t for t, speed in samples if speed < 0.05)
        # The companion's own log: when it stopped driving (goal hold, speed command 0).
        with (sitl.run_dir / "run.csv").open() as f:
            rows = [r for r in csv.DictReader(f) if float(r["t_s"]) > t_cut]
        held = next(float(r["t_s"]) for r in rows if r["goal"] == "hold")
        hb = sitl.rover.heartbeat
        print(
            f"drone link cut at {t_cut:.2f} s: said so at {said[0][0]:.2f} s, companion holds "
            f"at {held:.2f} s, rover at rest at {stopped:.2f} s"
        )
        assert said[0][0] - t_cut <= 1.0
        assert held - t_cut <= 1.0
        assert stopped - t_cut <= 1.0 + 0.5  # braking from 0.5 m/s after the hold
        assert hb is not None and hb.custom_mode == ROVER_HOLD
        assert all(speed < 0.05 for t, speed in samples if t >= stopped)
        # With the drone link down a new behaviour is refused, and said so.
        assert sitl.coop(CoopCommand.MEET_MIN_TIME) == MAV_RESULT_DENIED
        sitl.wait(0.3)
        assert sitl.said("meet_min_time refused: no drone link")


def test_a_meeting_point_outside_the_autopilots_fence_is_moved_inside_and_said(
    tmp_path: Path,
) -> None:
    """A GCS uploads a 2 m keep-in circle about the rover's start; the minimum-time point of a
    meeting from 40 m is 3.6 m out: the companion moves it to the fence's edge, says so, and
    both meet there, the rover never leaving the fence."""
    radius_m = 2.0
    with coop_sitl(tmp_path) as sitl:
        sitl.prepare(HEIGHT_M)
        ref = sitl.reference
        start = sitl.rover.fix(ref) if ref else None
        assert ref is not None and start is not None
        sitl.upload_fence_circle(start.ne, radius_m)
        place_drone(sitl, START_DISTANCE_M, 0.0)
        n = len(sitl.texts)
        assert sitl.coop(CoopCommand.MEET_MIN_TIME) == MAV_RESULT_ACCEPTED
        reach = 0.0
        t_end = sitl.clock.now_s() + 30.0
        while not sitl.said("met in", n) and sitl.clock.now_s() < t_end:
            sitl.wait(0.05)
            fix = sitl.rover.fix(ref)
            assert fix is not None
            reach = max(reach, math.dist(fix.ne, start.ne))
        met = sitl.said("met in", n)
        print(f"fenced meeting: texts {[t for _, t in sitl.texts[n:]]}; rover reach {reach:.2f} m")
        assert sitl.said("fence: 1 zones enforced", n)
        assert sitl.said("target outside the fence, moved inside", n)
        assert met, sitl.texts[n:]
        _, separation = met_figures(met[0][1])
        assert separation <= 1.0
        assert reach <= radius_m
        drone = sitl.drone.fix(ref)
        assert drone is not None and math.dist(drone.ne, start.ne) <= radius_m + separation
