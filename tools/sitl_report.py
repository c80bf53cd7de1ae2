"""The figures of a SITL run, from what the ground station heard and the companion's run log.

Pure functions: no process, no socket, no clock. Inputs are

- the planned route: the companion's own mission semantics (`companion.mission.semantics`)
  replayed on the mission as the autopilot holds it, with a rover that teleports to each target,
  so the route, the items that count as reached and the warnings are the ones the companion
  applies (DO_JUMP, RTL, skipped NAV_TAKEOFF, clamped DO_CHANGE_SPEED);
- the truth samples (`TruthSample`: the plant's pose, which the emulated autopilot streams as
  LOCAL_POSITION_NED and ATTITUDE) and the pack's voltage and current (BATTERY_STATUS);
- the run log rows (`run.csv`): the companion's navigation estimate and mission phase per tick.

The mission window runs from the first tick the companion drives the mission to the tick it
finishes (or the end of the run); every figure but `height_settle_s` is taken over it.

The attitude figures (`max_abs_pitch_deg`, `max_abs_roll_deg`, `rms_pitch_deg`, `rms_roll_deg`)
hold the rover "while moving" (issue 7): over the truth samples of the mission window whose
horizontal ground speed is at least `ReportParams.moving_speed_mps` or whose |yaw rate| is at
least `moving_yaw_rate_radps` (so the pivot on the spot counts as moving, standing still does
not). The same four over the whole mission window, standing included, are reported too, under
`..._all_deg` keys, and the share of the window spent moving as `moving_fraction`.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from sitl_session import TruthSample

from companion.frames import GeoPoint
from companion.mission.items import MissionItem
from companion.mission.semantics import MissionInputs, Phase, start, step
from companion.params.schema import number
from companion.runtime.params import MissionParams

__all__ = [
    "REPORT_KEYS",
    "ReportParams",
    "Route",
    "compute_report",
    "planned_route",
    "read_run_log",
]

# Every key of the JSON report, in order (issue 9).
REPORT_KEYS = (
    "completed",
    "items_reached",
    "items_total",
    "sim_time_s",
    "wall_time_s",
    "realtime_factor",
    "final_error_m",
    "path_length_m",
    "xtrack_rms_m",
    "xtrack_max_m",
    "max_abs_pitch_deg",
    "max_abs_roll_deg",
    "rms_pitch_deg",
    "rms_roll_deg",
    "height_settle_s",
    "energy_wh",
    "estimate_rms_error_m",
)


@dataclass(frozen=True)
class ReportParams:
    """How the runner judges a run (tools/sitl_mission.py --report-params FILE)."""

    # Settled = inside the settling band of control practice (2 % of the height held while
    # driving) and held there a while; later ripple of the active suspension shows in the
    # attitude figures, not here.
    height_band_frac: float = number(
        0.02, "", 1e-4, 0.5, "ride height band, as a fraction of its median on the mission"
    )
    height_hold_s: float = number(
        2.0, "s", 0.0, 60.0, "ride height settled once inside its band for this long"
    )
    settle_after_s: float = number(
        2.0, "s", 0.0, 60.0, "simulated time driven on after the mission ends (rest, final error)"
    )
    armed_settle_s: float = number(
        3.0,
        "s",
        0.0,
        60.0,
        "simulated time between arming and AUTO: the rover lands from its spawn and the legs"
        " take the ride height (thesis: within 3 s), as an operator waits before AUTO",
    )
    max_sim_time_s: float = number(
        600.0, "s", 1.0, 1e6, "stop a run that has not finished after this much simulated time"
    )
    connect_timeout_s: float = number(
        30.0, "s", 1.0, 600.0, "wall time to wait for the bridge's first telemetry"
    )
    upload_timeout_s: float = number(120.0, "s", 5.0, 3600.0, "wall time the upload tool may take")
    command_timeout_s: float = number(
        10.0, "s", 0.5, 120.0, "wall time to wait for the autopilot to arm or change mode"
    )
    stall_timeout_s: float = number(
        60.0, "s", 1.0, 3600.0, "wall time without simulated time advancing before giving up"
    )
    stop_grace_s: float = number(
        5.0, "s", 0.1, 60.0, "wall time a child has to exit on SIGINT before SIGKILL"
    )
    moving_speed_mps: float = number(
        0.05, "m/s", 0.0, 5.0, "moving (attitude figures): ground speed at least this, or"
    )
    moving_yaw_rate_radps: float = number(
        3.0, "deg/s", 0.0, 360.0, "moving (attitude figures): |yaw rate| at least this"
    )
    truth_rate_hz: float = number(
        50.0, "Hz", 1.0, 400.0, "LOCAL_POSITION_NED and ATTITUDE rate asked for on the GCS link"
    )
    battery_rate_hz: float = number(10.0, "Hz", 0.5, 50.0, "BATTERY_STATUS rate on the GCS link")


@dataclass(frozen=True)
class Route:
    """The planned route in NED about home: start, then each target driven to."""

    points_ne_m: tuple[tuple[float, float], ...]
    reached_seqs: tuple[int, ...]  # items the companion reports reached, in order
    warnings: tuple[str, ...]

    @property
    def last_ne_m(self) -> tuple[float, float]:
        return self.points_ne_m[-1]


def planned_route(
    mission: tuple[MissionItem, ...],
    first_seq: int,
    home: GeoPoint,
    start_ne_m: tuple[float, float],
    params: MissionParams,
    max_steps: int = 100_000,
) -> Route:
    """Replay the mission semantics with a rover that arrives at each target at once, and
    stops there (a final point is reached when guidance has stopped on it)."""
    position = start_ne_m
    t_s = 0.0
    inputs = MissionInputs(t_s, position, home, (0.0, 0.0), True)
    state, events = start(mission, first_seq, inputs, params)
    points = [start_ne_m]
    reached: list[int] = list(events.reached)
    warnings = list(events.warnings)
    for _ in range(max_steps):
        if state.phase is Phase.DONE or state.phase is Phase.LOITER:
            break
        if state.phase is Phase.DRIVE and state.target_ned_m is not None:
            position = state.target_ned_m
            if points[-1] != position:
                points.append(position)
        t_s += 1e6  # past every hold and delay
        state, _, events = step(
            state, mission, MissionInputs(t_s, position, home, (0.0, 0.0), True), params
        )
        reached += events.reached
        warnings += events.warnings
    return Route(tuple(points), tuple(reached), tuple(warnings))


def read_run_log(path: Path) -> list[dict[str, str]]:
    if not path.exists():
        return []
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _float(row: Mapping[str, str], key: str) -> float:
    text = row.get(key, "")
    return float(text) if text not in ("", None) else math.nan


def mission_window(rows: Sequence[Mapping[str, str]]) -> tuple[float | None, float | None]:
    """(start, end) simulated time of the mission in the run log: the first tick in the mission
    activity, the first tick after it whose phase is done (None while it runs)."""
    t0 = t1 = None
    for row in rows:
        if (
            t0 is None
            and row.get("activity") == "mission"
            and row.get("mission_phase")
            not in (
                "",
                "idle",
            )
        ):
            t0 = _float(row, "t_s")
        if t0 is not None and row.get("mission_phase") == "done":
            t1 = _float(row, "t_s")
            break
    return t0, t1


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    length2 = float(ab @ ab)
    if length2 < 1e-12:
        return np.linalg.norm(p - a, axis=1)
    s = np.clip(((p - a) @ ab) / length2, 0.0, 1.0)
    return np.linalg.norm(p - (a + s[:, None] * ab), axis=1)


def crosstrack_m(positions_ne: np.ndarray, route: Route) -> np.ndarray:
    """Distance of each position to the nearest leg of the planned route."""
    pts = np.asarray(route.points_ne_m, dtype=float)
    if len(pts) < 2:
        return np.linalg.norm(positions_ne - pts[0], axis=1)
    d = np.stack([_segment_distance(positions_ne, pts[i], pts[i + 1]) for i in range(len(pts) - 1)])
    out: np.ndarray = d.min(axis=0)
    return out


def _settle_time(
    t: np.ndarray, h: np.ndarray, reference: float, band: float, hold_s: float
) -> float | None:
    """First time from which h stays within band of reference for hold_s (None: never)."""
    inside = np.abs(h - reference) <= band
    since: float | None = None
    for tk, ok in zip(t, inside, strict=True):
        if not ok:
            since = None
        elif since is None:
            since = float(tk)
        if since is not None and tk - since >= hold_s:
            return since
    return None


def _energy_wh(battery: Sequence[tuple[float, float, float]], t0: float, t1: float) -> float | None:
    b = np.array([s for s in battery if t0 <= s[0] <= t1 and math.isfinite(s[1] * s[2])])
    if len(b) < 2:
        return None
    power_w = b[:, 1] * b[:, 2]
    return float(np.sum(0.5 * (power_w[1:] + power_w[:-1]) * np.diff(b[:, 0])) / 3600.0)


def _r(value: float | None, digits: int) -> float | None:
    if value is None or not math.isfinite(value):
        return None
    return round(float(value), digits)


def compute_report(
    route: Route,
    truth: Sequence[TruthSample],
    battery: Sequence[tuple[float, float, float]],
    rows: Sequence[Mapping[str, str]],
    reached: Sequence[int],
    completed: bool,
    state_source: str,
    sim_window_s: tuple[float, float],
    wall_time_s: float,
    realtime_factor: float | None,
    params: ReportParams,
) -> dict[str, Any]:
    """The JSON report (every key of `REPORT_KEYS`, and a few more after them).

    `sim_window_s` is (simulated time the mission was started, simulated time the run ended)
    as the runner saw them, used where the run log has no mission window; `realtime_factor`
    the simulated over the wall time the runner measured over that window."""
    log_t0, log_t1 = mission_window(rows)
    t0 = log_t0 if log_t0 is not None else sim_window_s[0]
    t_end = log_t1 if (completed and log_t1 is not None) else sim_window_s[1]
    report: dict[str, Any] = dict.fromkeys(REPORT_KEYS)
    items = [s for s in reached if s in route.reached_seqs]
    report["completed"] = completed
    report["items_reached"] = len(dict.fromkeys(items))
    report["items_total"] = len(dict.fromkeys(route.reached_seqs))
    report["sim_time_s"] = _r(t_end - t0, 3)
    report["wall_time_s"] = _r(wall_time_s, 3)
    report["realtime_factor"] = _r(realtime_factor, 2)
    tr = np.array(
        [(s.t_s, s.north_m, s.east_m, -s.down_m, s.roll_rad, s.pitch_rad, 0.0, 0.0) for s in truth]
    ).reshape(-1, 8)
    # Columns 6, 7: horizontal ground speed and |yaw rate|, for the "while moving" rule.
    tr[:, 6] = [math.hypot(s.vn_mps, s.ve_mps) for s in truth]
    tr[:, 7] = [abs(s.yaw_rate_radps) for s in truth]
    mission = tr[(tr[:, 0] >= t0) & (tr[:, 0] <= t_end)] if len(tr) else tr
    if len(tr):
        # At rest `settle_after_s` after the mission's end (the runner runs at least that long),
        # not at the last sample heard: the run's end is a wall-clock moment.
        at_rest = tr[tr[:, 0] <= t_end + params.settle_after_s] if completed else tr
        last = at_rest[-1] if len(at_rest) else tr[-1]
        report["final_error_m"] = _r(math.dist(last[1:3], route.last_ne_m), 4)
    if len(mission) >= 2:
        ne = mission[:, 1:3]
        report["path_length_m"] = _r(float(np.sum(np.linalg.norm(np.diff(ne, axis=0), axis=1))), 3)
        xt = crosstrack_m(ne, route)
        report["xtrack_rms_m"] = _r(float(np.sqrt(np.mean(xt**2))), 4)
        report["xtrack_max_m"] = _r(float(xt.max()), 4)
        moving = (mission[:, 6] >= params.moving_speed_mps) | (
            mission[:, 7] >= params.moving_yaw_rate_radps
        )
        report.update(_attitude(mission[moving], ""))
        report.update(_attitude(mission, "_all"))
        report["moving_fraction"] = _r(float(np.mean(moving)), 3)
        # From the drop at t = 0, through the suspension's first lift, to the height it holds
        # while driving (thesis §10: reached within 3 s of the drop).
        median = float(np.median(mission[:, 3]))
        band_m = params.height_band_frac * abs(median)
        settle = _settle_time(tr[:, 0], tr[:, 3], median, band_m, params.height_hold_s)
        report["height_settle_s"] = _r(settle, 3)
    report["energy_wh"] = _r(_energy_wh(battery, t0, t_end), 4)
    if state_source != "truth" and len(tr) >= 2:
        report["estimate_rms_error_m"] = _r(_estimate_rms(rows, tr, t0, t_end), 4)
    report["mission_start_s"] = _r(t0, 3)
    report["route_warnings"] = list(route.warnings)
    report["route_ne_m"] = [[round(n, 3), round(e, 3)] for n, e in route.points_ne_m]
    return report


def _attitude(samples: np.ndarray, suffix: str) -> dict[str, float | None]:
    """Max |pitch|, |roll| and their RMS (degrees) over truth rows; None over no rows."""
    keys = ("max_abs_pitch", "max_abs_roll", "rms_pitch", "rms_roll")
    if len(samples) == 0:
        return {f"{k}{suffix}_deg": None for k in keys}
    roll, pitch = np.degrees(samples[:, 4]), np.degrees(samples[:, 5])
    values = (
        np.abs(pitch).max(),
        np.abs(roll).max(),
        np.sqrt(np.mean(pitch**2)),
        np.sqrt(np.mean(roll**2)),
    )
    return {f"{k}{suffix}_deg": _r(float(v), 3) for k, v in zip(keys, values, strict=True)}


def _estimate_rms(
    rows: Sequence[Mapping[str, str]], tr: np.ndarray, t0: float, t1: float
) -> float | None:
    """RMS horizontal distance of the companion's position estimate to the truth, per tick."""
    est = np.array(
        [
            (_float(r, "t_s"), _float(r, "north_m"), _float(r, "east_m"))
            for r in rows
            if r.get("nav_valid") == "1"
        ]
    ).reshape(-1, 3)
    est = est[(est[:, 0] >= t0) & (est[:, 0] <= t1) & np.isfinite(est).all(axis=1)]
    est = est[(est[:, 0] >= tr[0, 0]) & (est[:, 0] <= tr[-1, 0])]
    if len(est) == 0:
        return None
    n = np.interp(est[:, 0], tr[:, 0], tr[:, 1])
    e = np.interp(est[:, 0], tr[:, 0], tr[:, 2])
    return float(np.sqrt(np.mean((est[:, 1] - n) ** 2 + (est[:, 2] - e) ** 2)))
