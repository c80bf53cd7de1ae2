"""The SITL runner's figures (tools/sitl_report.py) on hand-made runs and the real mission files."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))

from sitl_report import REPORT_KEYS, ReportParams, Route, compute_report, planned_route  # noqa: E402
from sitl_session import TruthSample  # noqa: E402

from companion.missionfile import load_mission_file_params, load_plan_file  # noqa: E402
from companion.missionfile.wire import autopilot_mission  # noqa: E402
from companion.params import load_named  # noqa: E402
from companion.params.schema import defaults  # noqa: E402
from companion.runtime.params import CompanionParams  # noqa: E402

REAL = Path(__file__).resolve().parents[2] / "shared" / "missions-real"
MISSION = load_named("tuning/companion.yaml", CompanionParams).mission
PARAMS = defaults(ReportParams)


def _route(name: str, ardupilot: bool = True) -> Route:
    path = REAL / name if (REAL / name).exists() else REPO / "missions" / name
    plan = load_plan_file(path, load_mission_file_params().limits)
    assert plan.home is not None
    items = autopilot_mission(plan, ardupilot)
    return planned_route(items, 1 if ardupilot else 0, plan.home, (0.0, 0.0), MISSION)


def test_route_of_the_thesis_goal() -> None:
    for ardupilot, seq in ((True, 1), (False, 0)):
        route = _route("thesis_goal.plan", ardupilot)
        assert route.reached_seqs == (seq,)
        assert route.last_ne_m == pytest.approx((10.0, 15.0), abs=0.01)


def test_route_clamps_rover1_speeds_and_skips_takeoff() -> None:
    rover1 = _route("ardupilot-autotest-rover1.waypoints")
    assert "item 1: speed 5.00 m/s clamped to 0.50 m/s" in rover1.warnings
    assert "item 5: speed 1.00 m/s clamped to 0.50 m/s" in rover1.warnings
    assert len(rover1.points_ne_m) == 17  # start and 16 waypoints; the DO_ items drive nowhere
    square = _route("qgc-test-simple_square.plan")
    assert square.warnings == ("item 1: command 22 is not possible for a rover, skipped",)
    assert square.reached_seqs[0] == 2


def test_route_of_rtl_ends_at_home() -> None:
    route = _route("ardupilot-autotest-rtl.waypoints")
    assert route.points_ne_m[0] == route.points_ne_m[-1] == (0.0, 0.0)
    assert route.reached_seqs == (1, 2, 3)


def _straight_run(speed_mps: float, duration_s: float, rate_hz: float = 50.0) -> list[TruthSample]:
    # Due east at constant speed after 1 s at rest; the height drops from 0.45 m to 0.40 m over
    # the first 2 s and stays there; a 0.2 deg pitch while moving.
    out = []
    for k in range(round(duration_s * rate_hz) + 1):
        t = k / rate_hz
        east = max(0.0, t - 1.0) * speed_mps
        height = 0.45 - 0.025 * min(t, 2.0)
        pitch = math.radians(0.2) if t > 1.0 else 0.0
        out.append(TruthSample(t, 0.0, east, -height, 0.0, speed_mps, 0.0, pitch, 1.5708, 0.0))
    return out


def _rows(t0: float, t1: float, offset_m: float) -> list[dict[str, str]]:
    rows = []
    for k in range(round(t1 * 50) + 1):
        t = k / 50
        phase = "drive" if t < t1 else "done"
        east = max(0.0, t - 1.0) * 0.5
        rows.append(
            {
                "t_s": f"{t:.2f}",
                "activity": "mission" if t >= t0 else "idle",
                "mission_phase": phase if t >= t0 else "",
                "nav_valid": "1",
                "north_m": f"{offset_m}",
                "east_m": f"{east}",
            }
        )
    return rows


def test_report_of_a_straight_run() -> None:
    truth = _straight_run(0.5, 21.0)
    route = Route(((0.0, 0.0), (0.0, 10.0)), (1,), ())
    battery = [(t, 24.0, 10.0) for t in np.arange(0.0, 22.0, 0.1)]
    r = compute_report(
        route, truth, battery, _rows(1.0, 21.0, 0.3), [1], True, "ekf", (1.0, 21.0), 5.0, 4.0,
        PARAMS,
    )  # fmt: skip
    assert list(r)[: len(REPORT_KEYS)] == list(REPORT_KEYS)
    assert r["completed"] and r["items_reached"] == r["items_total"] == 1
    assert r["sim_time_s"] == pytest.approx(20.0)
    assert r["realtime_factor"] == 4.0
    assert r["final_error_m"] == pytest.approx(0.0, abs=1e-6)
    assert r["path_length_m"] == pytest.approx(10.0, abs=1e-3)
    assert r["xtrack_max_m"] == pytest.approx(0.0, abs=1e-9)
    assert r["max_abs_pitch_deg"] == pytest.approx(0.2)
    assert r["rms_roll_deg"] == 0.0
    # 0.45 m -> 0.40 m at 25 mm/s: inside the 2 % band (8 mm) of 0.40 m from 1.68 s on.
    assert r["height_settle_s"] == pytest.approx(1.68, abs=0.03)
    assert r["energy_wh"] == pytest.approx(240.0 * 20.0 / 3600.0, rel=0.01)  # 240 W for 20 s
    assert r["estimate_rms_error_m"] == pytest.approx(0.3, abs=1e-6)


def test_report_of_an_unfinished_run_off_the_route() -> None:
    truth = [
        TruthSample(t, 1.0, 0.1 * t, 0.0, 0.0, 0.1, math.radians(-1.0), 0.0, 0.0, 0.0)
        for t in np.arange(0.0, 10.0, 0.02)
    ]
    route = Route(((0.0, 0.0), (0.0, 10.0), (5.0, 10.0)), (1, 2), ())
    r = compute_report(route, truth, [], [], [1], False, "truth", (0.0, 10.0), 3.0, None, PARAMS)
    assert r["completed"] is False and (r["items_reached"], r["items_total"]) == (1, 2)
    assert r["xtrack_max_m"] == pytest.approx(1.0, abs=1e-6)  # 1 m north of the first leg
    assert r["max_abs_roll_deg"] == pytest.approx(1.0)
    assert r["final_error_m"] == pytest.approx(math.hypot(4.0, 10.0 - 0.1 * 9.98), abs=1e-3)
    assert r["estimate_rms_error_m"] is None  # the state source is the truth itself
    assert r["energy_wh"] is None and r["realtime_factor"] is None


def test_final_error_is_taken_settle_after_s_past_the_end_not_at_the_last_sample() -> None:
    # The mission ends at 21 s on the goal; the run is stopped at a wall-clock moment, here
    # 4 s later, with the rover pushed 1 m on after 23 s: the error is read at 21 + 2 s.
    truth = _straight_run(0.5, 21.0)
    for k in range(1, 201):
        t = 21.0 + k / 50
        east = 10.0 + (1.0 if t > 23.0 + 1e-9 else 0.0)
        truth.append(TruthSample(t, 0.0, east, -0.40, 0.0, 0.0, 0.0, 0.0, 1.5708, 0.0))
    route = Route(((0.0, 0.0), (0.0, 10.0)), (1,), ())
    rows = _rows(1.0, 21.0, 0.0)
    r = compute_report(route, truth, [], rows, [1], True, "ekf", (1.0, 25.0), 5.0, 4.0, PARAMS)
    assert PARAMS.settle_after_s == 2.0
    assert r["final_error_m"] == pytest.approx(0.0, abs=1e-6)
    unfinished = compute_report(
        route, truth, [], rows, [1], False, "ekf", (1.0, 25.0), 5.0, 4.0, PARAMS
    )
    assert unfinished["final_error_m"] == pytest.approx(1.0, abs=1e-6)  # the last sample
