"""GPS glitch and outage injected by the bridge (issue 11): the estimator rejects the glitch,
dead-reckons through a short outage, and the rover holds when a long one pushes the estimate's
uncertainty past its bound.

The thesis scenario end to end through `tools/sitl_mission.py`'s public `run` (PyBullet,
realistic sensors, `--state-source ekf`); the bridge's GPS model takes its events from the run's
copy of `sim/sensors.yaml` (`events`, by simulated time), set through the runner's overrides.
The rover sets off about 6 s in (once the filter has averaged the first fixes) and drives until
about 45 s. What the companion decides is read from its log (`companion.log` in the run
directory) and what the rover did from the simulator's truth (`truth.csv`).
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path
from typing import Any

import pytest
from test_sitl_support import REPO

sys.path.insert(0, str(REPO / "tools"))
import sitl_mission

THESIS = REPO / "missions" / "thesis_goal.plan"
SEED = 2
STOPPED_MPS = 0.01
DRIVING_MPS = 0.2
# The end point after a glitch or a short outage: within the goal's approach, the mission not
# thrown off (the 0.30 m figure on the filter is test_sitl_ekf's, without injected events).
AFTER_EVENT_ERROR_M = 1.0

pytestmark = [pytest.mark.sim, pytest.mark.timeout(300)]


def _events(**values: float) -> tuple[str, ...]:
    return tuple(f"sim/sensors.yaml:events.{key}={value}" for key, value in values.items())


def _run(tmp_path: Path, overrides: tuple[str, ...], max_sim_time_s: float | None = None) -> Any:
    opts = sitl_mission.RunOptions(
        mission=THESIS,
        physics="pybullet",
        sensors="realistic",
        state_source="ekf",
        seed=SEED,
        start_yaw_deg=180.0,
        run_dir=tmp_path / "run",
        progress=False,
        max_sim_time_s=max_sim_time_s,
        overrides=overrides,
    )
    return sitl_mission.run(opts)


def _truth(result: Any) -> list[dict[str, float]]:
    with result.truth_csv.open() as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _speed(row: dict[str, float]) -> float:
    return math.hypot(row["vn_mps"], row["ve_mps"])


def _companion_log(result: Any) -> str:
    return str((result.run_dir / "companion.log").read_text())


def test_a_20_m_jump_for_5_s_is_rejected_and_the_true_path_does_not_jump(tmp_path: Path) -> None:
    result = _run(
        tmp_path, _events(glitch_start_s=20.0, glitch_duration_s=5.0, glitch_north_m=20.0)
    )
    report, log = result.report, _companion_log(result)
    assert "EKF: GPS rejecting" in log  # the gate refused the jumped fixes
    assert "position reset to GPS" not in log  # and never took them for a real move
    assert "holding" not in log
    assert report["completed"] is True, report
    # The true path stays on the planned line: no 20 m (nor 1 m) swerve after the jump.
    assert report["xtrack_max_m"] < 0.6, report
    assert report["final_error_m"] <= AFTER_EVENT_ERROR_M, report
    truth = _truth(result)
    during = [r for r in truth if 20.0 <= r["t_s"] <= 30.0]
    assert min(_speed(r) for r in during) > DRIVING_MPS  # it kept driving through the glitch


def test_a_10_s_outage_is_dead_reckoned_and_the_mission_goes_on(tmp_path: Path) -> None:
    result = _run(tmp_path, _events(outage_start_s=20.0, outage_duration_s=10.0))
    report, log = result.report, _companion_log(result)
    assert "EKF: GPS lost" in log and "EKF: GPS ok" in log
    assert "holding" not in log  # the uncertainty stayed under its bound
    assert report["completed"] is True, report
    assert report["final_error_m"] <= AFTER_EVENT_ERROR_M, report
    truth = _truth(result)
    during = [r for r in truth if 21.0 <= r["t_s"] <= 30.0]
    assert min(_speed(r) for r in during) > DRIVING_MPS  # driving on through the outage


def test_a_long_outage_past_the_bound_holds_the_rover_until_a_mode_is_set(
    tmp_path: Path,
) -> None:
    """The bound lowered to 0.35 m so that the outage crosses it while the rover drives (the
    default 2.5 m takes minutes of dead reckoning); the GPS comes back 25 s after it left, and
    the rover stays stopped, as after a link failsafe, since no one sets a mode."""
    bound = (
        "tuning/estimation.yaml:health.resume_horizontal_sigma_m=0.3",
        "tuning/estimation.yaml:health.max_horizontal_sigma_m=0.35",
    )
    result = _run(tmp_path, (*bound, *_events(outage_start_s=15.0, outage_duration_s=25.0)), 55.0)
    report, log = result.report, _companion_log(result)
    assert report["completed"] is False, report
    held = log.index("companion: holding, horizontal uncertainty")
    assert log.index("EKF: GPS lost") < held
    assert "(GPS lost)" in log[held : held + 200]
    again = log.index("companion: position fit again, stopped until a mode is set (AUTO now)")
    assert held < again
    with (result.run_log).open() as f:
        rows = list(csv.DictReader(f))
    hold_t = next(float(r["t_s"]) for r in rows if float(r["t_s"]) > 15.0 and r["nav_valid"] == "0")
    assert 15.0 < hold_t < 40.0
    truth = _truth(result)
    before = [r for r in truth if 14.0 <= r["t_s"] < hold_t]
    after = [r for r in truth if r["t_s"] >= hold_t + 1.5]
    assert min(_speed(r) for r in before) > DRIVING_MPS  # it was driving when the bound was passed
    assert after and max(_speed(r) for r in after) < STOPPED_MPS  # then held, GPS back or not
