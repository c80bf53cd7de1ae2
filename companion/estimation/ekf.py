"""GPS / IMU / wheel-odometry navigation filter for the rover, on filterpy's EKF.

Why an EKF and not a UKF: the model is nonlinear only through the heading rotation, whose
Jacobian is closed-form; one covariance product per IMU sample costs a fraction of a UKF's
21 sigma points on the Pi; and EKF3 and EKF2 are EKFs, so their gating carries over.

Flow, all in the companion's clock:

- `predict(imu)` propagates at IMU rate (gyro z for yaw, accelerometer x for speed, tilt from
  the autopilot's attitude) and keeps a short history of states.
- `fuse_gps(gps)` forms the delayed fix's innovation at the state `gps.delay_s` before arrival
  (from the history) and applies the correction now and to the history, as EKF3's delayed
  fusion does in effect; position and velocity are gated separately at `*_gate_sigma` before
  filterpy's `update`. A fix that fails is rejected; after `glitch_timeout_s` of failures, or
  an innovation spread above `glitch_radius_m`, the position is reset to the GPS with its
  covariance (EKF3's GLITCH_RAD / retry timeout logic).
- `fuse_odometry(odo)` fuses the slip-corrected encoder speed with a noise that grows with
  slip and skid; standing still it also fuses zero yaw rate to learn the gyro bias.
- `fuse_attitude(att)`: the autopilot's tilt for the prediction, its yaw to initialise (or,
  with `heading.use: fuse`, as a measurement). The odometry scale starts at its calibration.
- `status()`, once per tick: above `health.max_horizontal_sigma_m` the position is unfit to
  navigate until the uncertainty is below `health.resume_horizontal_sigma_m`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

import numpy as np

from companion.estimation.history import StateHistory
from companion.estimation.inputs import AttitudeInput, GpsInput, ImuInput, OdometryInput
from companion.estimation.kalman import ProcessEkf, largest_sigma_m
from companion.estimation.model import (
    DIM_X,
    OUTPUT_STATES,
    ProcessInput,
    S,
    gps_position_h,
    gps_position_jacobian,
    gps_velocity_h,
    gps_velocity_jacobian,
    heading_h,
    heading_jacobian,
    lateral_noise,
    odometry_h,
    odometry_jacobian,
    process,
    process_jacobian,
    process_noise,
    residual_angle,
    yaw_rate_radps,
)
from companion.estimation.params import EstimationParams
from companion.estimation.status import EstimatorStatus, GpsState, Innovation
from companion.frames import GeoPoint, ned_from_geodetic, wrap_pi

__all__ = ["Estimator"]

log = logging.getLogger(__name__)

_HISTORY_MARGIN_S = 0.5  # history kept beyond the GPS delay, so a late fix finds its state


class Estimator:
    """The navigation filter; one instance per run, fed in time order."""

    def __init__(self, params: EstimationParams, home: GeoPoint) -> None:
        self._p = params
        self._home = home
        self._ekf = ProcessEkf(DIM_X)
        self._ekf.x = np.zeros(DIM_X)
        self._aligned = False
        self._t_s = 0.0
        self._last_imu_t_s: float | None = None
        self._attitude: AttitudeInput | None = None
        self._history = StateHistory(params.gps.delay_s + _HISTORY_MARGIN_S)
        self._gyro_z_sum = 0.0
        self._gyro_z_count = 0
        self._last_gps_pass_t_s = -math.inf
        self._last_gps_used_t_s = -math.inf
        self._gps_resets = 0
        self._innovations: dict[str, Innovation] = {}
        self._last_input: ProcessInput | None = None
        self._last_heading_t_s = -math.inf
        self._unfit = False  # the uncertainty passed the bound and has not come back under
        self._fused_sum = np.zeros(DIM_X)  # measurement corrections since alignment (no resets)

    # --- inputs ---------------------------------------------------------------------------

    def predict(self, imu: ImuInput) -> None:
        last = self._last_imu_t_s
        if last is not None and imu.t_s < last:
            log.warning("IMU sample at %.3f s older than the last (%.3f s): dropped", imu.t_s, last)
            return
        self._t_s = max(self._t_s, imu.t_s)
        self._gyro_z_sum += imu.gyro_frd_radps[2]
        self._gyro_z_count += 1
        self._last_imu_t_s = imu.t_s
        if last is None or not self._aligned or imu.t_s == last:
            return
        dt_s = min(imu.t_s - last, self._p.process.max_dt_s)
        att = self._attitude
        u = ProcessInput(
            gyro_y_radps=imu.gyro_frd_radps[1],
            gyro_z_radps=imu.gyro_frd_radps[2],
            accel_x_mps2=imu.accel_frd_mps2[0],
            roll_rad=att.roll_rad if att else 0.0,
            pitch_rad=att.pitch_rad if att else 0.0,
        )
        self._last_input = u
        ekf = self._ekf
        ekf.F = process_jacobian(ekf.x, u, self._p, dt_s)
        ekf.Q = process_noise(ekf.x, self._p, dt_s, yaw_rate_radps(ekf.x, u))
        ekf.fx = lambda x: process(x, u, self._p, dt_s)
        ekf.predict()
        self._history.append(imu.t_s, ekf.x)

    def fuse_attitude(self, att: AttitudeInput) -> None:
        self._t_s = max(self._t_s, att.t_s)
        self._attitude = att
        heading = self._p.heading
        if not self._aligned or heading.use != "fuse":
            return
        # The autopilot's yaw comes from its own filter: its error is slow (compass, course),
        # not white at the message rate, so it is taken as an independent measurement only
        # every `interval_s` (else the filter would trust it far beyond its accuracy).
        if att.t_s - self._last_heading_t_s < heading.interval_s:
            return
        self._last_heading_t_s = att.t_s
        x = self._ekf.x
        self._fuse(
            "heading",
            att.t_s,
            np.array([att.yaw_rad]),
            heading_jacobian(x),
            heading_h(x),
            np.array([[heading.white_noise_rad**2]]),
            heading.gate_sigma,
            residual=residual_angle,
        )

    def fuse_gps(self, gps: GpsInput) -> None:
        self._t_s = max(self._t_s, gps.t_s)
        p = self._p.gps
        if not self._usable(gps):
            return
        point = GeoPoint(gps.lat_deg, gps.lon_deg, gps.alt_m)
        north, east, _ = ned_from_geodetic(point, self._home)
        z_pos = np.array([north, east])
        white_m = p.pos_noise_m
        if gps.h_acc_m is not None:
            # The receiver's accuracy covers its drift too, which the filter carries as a state.
            white_m = max(white_m, math.sqrt(max(gps.h_acc_m**2 - p.bias_sigma_m**2, 0.0)))
        r_pos = np.eye(2) * white_m**2
        if not self._aligned:
            self._align(gps.t_s, z_pos, r_pos)
            return
        self._last_gps_used_t_s = gps.t_s
        x_then = self._history.at(gps.t_s - p.delay_s, self._ekf.x)

        if gps.vel_ned_mps is not None:
            vel_m = max(p.vel_noise_mps, gps.vel_acc_mps or 0.0)
            # The sideways slide of a turn is not in the model: count it as velocity noise.
            rate = yaw_rate_radps(x_then, self._last_input) if self._last_input else 0.0
            r_vel = np.eye(2) * (vel_m**2 + lateral_noise(self._p, rate) ** 2)
            self._fuse(
                "gps_vel",
                gps.t_s,
                np.array(gps.vel_ned_mps[:2]),
                gps_velocity_jacobian(x_then),
                gps_velocity_h(x_then),
                r_vel,
                p.vel_gate_sigma,
            )

        passed = self._fuse(
            "gps_pos",
            gps.t_s,
            z_pos,
            gps_position_jacobian(x_then),
            gps_position_h(x_then),
            r_pos,
            p.pos_gate_sigma,
        )
        if passed:
            self._last_gps_pass_t_s = gps.t_s
            return
        H = gps_position_jacobian(x_then)
        spread_m2 = float(np.trace(H @ self._ekf.P @ H.T + r_pos))
        timed_out = gps.t_s - self._last_gps_pass_t_s > p.glitch_timeout_s
        if timed_out or spread_m2 > p.glitch_radius_m**2:
            self._reset_position(z_pos - gps_position_h(x_then), r_pos)
            self._last_gps_pass_t_s = gps.t_s
            log.warning(
                "GPS offset persisted (%s): position reset to GPS",
                "timeout" if timed_out else "glitch radius",
            )

    def fuse_odometry(self, odo: OdometryInput) -> None:
        self._t_s = max(self._t_s, odo.t_s)
        mean_gyro_z = self._gyro_z_sum / self._gyro_z_count if self._gyro_z_count else None
        self._gyro_z_sum, self._gyro_z_count = 0.0, 0
        if not self._aligned:
            return
        p = self._p.odometry
        wheel_mps = 0.5 * (odo.left_speed_mps + odo.right_speed_mps)
        slip = min(max(odo.slip_ratio, -1.0), 0.95)
        # Turning, a skid-steer's wheels scrub: their mean speed misreads the ground speed by
        # a part of the left-right difference (SPEC §3: the wheels slide about the ICR).
        half_diff = 0.5 * abs(odo.left_speed_mps - odo.right_speed_mps)
        sigma = (
            p.speed_noise_mps
            + p.slip_noise_gain * abs(slip) * abs(wheel_mps)
            + p.turn_noise_gain * half_diff
        )
        x = self._ekf.x
        H = odometry_jacobian(x)
        if abs(wheel_mps) < p.scale_min_speed_mps:
            # h = v·(1 + k) is bilinear: at v ≈ 0 it tells nothing of k, yet linearised at a
            # speed error ε each update moves k by -P_kk·ε²/S, always towards smaller 1 + k:
            # seconds of standing or pivoting walk k off by its prior. Slow: speed only.
            H[0, S.ODO_SCALE] = 0.0
        self._fuse(
            "odometry",
            odo.t_s,
            np.array([wheel_mps * (1.0 - slip)]),  # v = rω(1 - s), SPEC §13
            H,
            odometry_h(x),
            np.array([[sigma**2]]),
            p.gate_sigma,
        )
        still = max(abs(odo.left_speed_mps), abs(odo.right_speed_mps)) < p.stationary_speed_mps
        if still and mean_gyro_z is not None:
            # Standing still the true yaw rate is zero: the gyro reads its bias.
            Hb = np.zeros((1, DIM_X))
            Hb[0, S.GYRO_BIAS] = 1.0
            self._fuse(
                "stationary",
                odo.t_s,
                np.array([mean_gyro_z]),
                Hb,
                np.array([self._ekf.x[S.GYRO_BIAS]]),
                np.array([[p.stationary_rate_noise**2]]),
                p.gate_sigma,
            )

    # --- output ---------------------------------------------------------------------------

    def status(self) -> EstimatorStatus:
        x, P = self._ekf.x, self._ekf.P
        horizontal = largest_sigma_m(P[0:2, 0:2]) if self._aligned else 0.0
        gps_state = self._gps_state()
        # Hysteresis: once above the bound, fit again only below the lower resume bound, so
        # the hold does not flicker while the uncertainty hovers at the bound.
        h = self._p.health
        limit = h.resume_horizontal_sigma_m if self._unfit else h.max_horizontal_sigma_m
        if not self._aligned:
            ok, reason = False, "waiting for a usable GPS fix and the autopilot's attitude"
        elif horizontal > limit:
            ok = False
            reason = (
                f"horizontal uncertainty {horizontal:.2f} m above {limit:.2f} m "
                f"(GPS {gps_state.value})"
            )
        else:
            ok, reason = True, ""
        self._unfit = self._aligned and not ok
        return EstimatorStatus(
            t_s=self._t_s,
            aligned=self._aligned,
            north_m=float(x[S.NORTH]),
            east_m=float(x[S.EAST]),
            yaw_rad=float(x[S.YAW]),
            speed_mps=float(x[S.SPEED]),
            yaw_rate_radps=yaw_rate_radps(x, self._last_input) if self._last_input else 0.0,
            gyro_bias_radps=float(x[S.GYRO_BIAS]),
            accel_bias_mps2=float(x[S.ACCEL_BIAS]),
            gps_bias_north_m=float(x[S.GPS_BIAS_N]),
            gps_bias_east_m=float(x[S.GPS_BIAS_E]),
            odometry_scale_error=float(x[S.ODO_SCALE]),
            heading_bias_rad=float(x[S.HEADING_BIAS]),
            horizontal_sigma_m=horizontal,
            yaw_sigma_rad=float(math.sqrt(P[S.YAW, S.YAW])),
            speed_sigma_mps=float(math.sqrt(P[S.SPEED, S.SPEED])),
            covariance=tuple(tuple(row) for row in P.tolist()),
            gps_state=gps_state,
            gps_resets=self._gps_resets,
            innovations=tuple(self._innovations.values()),
            position_ok=ok,
            ready_to_start=ok and horizontal <= self._p.health.start_horizontal_sigma_m,
            reason=reason,
            corrections=tuple(float(self._fused_sum[i]) for i in OUTPUT_STATES),
        )

    # --- internals ------------------------------------------------------------------------

    def _gps_state(self) -> GpsState:
        if not self._aligned:
            return GpsState.WAITING
        if self._t_s - self._last_gps_used_t_s > self._p.gps.lost_timeout_s:
            return GpsState.LOST
        last = self._innovations.get("gps_pos")
        if last is not None and not last.accepted:
            return GpsState.REJECTING
        return GpsState.OK

    def _usable(self, gps: GpsInput) -> bool:
        p = self._p.gps
        if gps.fix_type < p.min_fix_type or gps.satellites < p.min_satellites:
            return False
        return gps.h_acc_m is None or gps.h_acc_m <= p.max_h_acc_m

    def _align(self, t_s: float, z_pos: np.ndarray, r_pos: np.ndarray) -> None:
        heading = self._p.heading
        att = self._attitude
        if heading.use != "off" and att is None:
            return  # wait for the autopilot's yaw
        h = self._p.health
        sigma_b2 = self._p.gps.bias_sigma_m**2
        x = np.zeros(DIM_X)
        x[S.NORTH], x[S.EAST], x[S.ODO_SCALE] = z_pos[0], z_pos[1], h.init_odometry_scale_error
        x[S.YAW] = att.yaw_rad if att is not None and heading.use != "off" else 0.0
        P = np.zeros((DIM_X, DIM_X))
        # z = p + β: the position inherits the receiver's drift variance, anti-correlated.
        for i, b in ((S.NORTH, S.GPS_BIAS_N), (S.EAST, S.GPS_BIAS_E)):
            P[i, i] = r_pos[0, 0] + sigma_b2
            P[b, b] = sigma_b2
            P[i, b] = P[b, i] = -sigma_b2
        if heading.use == "off":
            P[S.YAW, S.YAW] = math.pi**2
        else:
            # z = ψ + b_h + white: the initial yaw inherits the autopilot's slow error,
            # anti-correlated with the error state, as the position does the GPS drift.
            P[S.YAW, S.YAW] = heading.noise_rad**2 + heading.white_noise_rad**2
            P[S.YAW, S.HEADING_BIAS] = P[S.HEADING_BIAS, S.YAW] = -(heading.noise_rad**2)
        P[S.HEADING_BIAS, S.HEADING_BIAS] = heading.noise_rad**2
        P[S.SPEED, S.SPEED] = h.init_speed_sigma_mps**2
        P[S.GYRO_BIAS, S.GYRO_BIAS] = h.init_gyro_bias_sigma_radps**2
        P[S.ACCEL_BIAS, S.ACCEL_BIAS] = h.init_accel_bias_sigma_mps2**2
        P[S.ODO_SCALE, S.ODO_SCALE] = h.init_odometry_scale_sigma**2
        self._ekf.x, self._ekf.P = x, P
        self._history.reset(t_s, x)
        self._aligned = True
        self._last_gps_pass_t_s = self._last_gps_used_t_s = t_s
        yaw_deg = math.degrees(x[S.YAW])
        log.info("aligned at %.2f s: N %.2f m, E %.2f m, yaw %.1f deg", t_s, *z_pos, yaw_deg)

    def _fuse(
        self,
        source: str,
        t_s: float,
        z: np.ndarray,
        H: np.ndarray,
        hx: np.ndarray,
        R: np.ndarray,
        gate_sigma: float,
        residual: Callable[[np.ndarray, np.ndarray], np.ndarray] = np.subtract,
    ) -> bool:
        """Gate, then (if it passes) update through filterpy. True when fused."""
        ekf = self._ekf
        y = residual(z, hx)
        S_mat = H @ ekf.P @ H.T + R
        # Squared Mahalanobis distance of the innovation (scalar case without a solve).
        d2 = float(y[0] ** 2 / S_mat[0, 0]) if len(y) == 1 else float(y @ np.linalg.solve(S_mat, y))
        ratio = d2 / gate_sigma**2
        accepted = ratio < 1.0
        self._innovations[source] = Innovation(
            source, t_s, tuple(float(v) for v in y), ratio, accepted
        )
        if not accepted:
            return False
        before = ekf.x.copy()
        # hx/H belong to the (possibly delayed) state the measurement describes.
        ekf.update(z, HJacobian=lambda _x: H, Hx=lambda _x: hx, R=R, residual=residual)
        ekf.x[S.YAW] = wrap_pi(float(ekf.x[S.YAW]))
        dx = ekf.x - before
        dx[S.YAW] = wrap_pi(float(dx[S.YAW]))
        self._history.correct(dx)
        self._fused_sum += dx
        return True

    def _reset_position(self, offset_m: np.ndarray, r_pos: np.ndarray) -> None:
        """Move the position onto the GPS; its covariance becomes the fix's (EKF3 reset)."""
        ekf = self._ekf
        dx = np.zeros(DIM_X)
        dx[S.NORTH], dx[S.EAST] = offset_m
        ekf.x = ekf.x + dx
        P = ekf.P.copy()
        for i, b in ((S.NORTH, S.GPS_BIAS_N), (S.EAST, S.GPS_BIAS_E)):
            P[i, :] = 0.0
            P[:, i] = 0.0
            P[i, i] = r_pos[0, 0] + P[b, b]
            P[i, b] = P[b, i] = -P[b, b]
        ekf.P = P
        self._history.correct(dx)
        self._gps_resets += 1
