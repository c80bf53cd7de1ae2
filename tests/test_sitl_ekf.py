"""The thesis scenario end to end on the companion's own filter (issue 8 acceptance).

`tools/sitl_mission.py`'s public `run`, as a user runs it: PyBullet, the simulator's realistic
sensors (u-blox-class GPS: 1.5 m white noise per axis, fixes 0.2 s old at 5 Hz; ICM-20602-class
IMU), `--state-source ekf`, one seeded scenario per seed. The rover's *true* position at the end
is judged against the goal.

The companion asks the autopilot for GPS_RAW_INT at the receiver's 5 Hz (`link.gps_rate_hz`).

The bound is tight against the receiver's slowly drifting error, which no GPS-only filter can
tell from position: reconstructed from the bridge's seeded GPS stream (it matches the fixes to
5 mm), it is 0.13 m at the goal for seed 1 (0.27 m at the start), 0.22 m for seed 2 and 0.31 m
for seed 3; the filter's own error (the white noise it has not averaged out: its position σ
settles near 0.16 m per axis besides the drift, what 5 Hz fixes of 1.5 m give over the ~18 s
that the heading and odometry scale, learnt from the GPS velocity, let it remember) comes on
top, in any direction: true error at the end / slow error / the vector left when the slow
error is taken out, with the output predictor and the calibrated odometry scale:

    seed 1: 0.11 m / 0.13 m / 0.03 m      seed 2: 0.29 m / 0.22 m / 0.20 m
    seed 3: 0.06 m / 0.31 m / 0.34 m      (4: 0.31 / 0.09 / 0.23, 5: 0.11 / 0.16 / 0.17)

(the filter's raw state and an odometry scale learnt from 0: seed 1 0.16 / 0.12 / 0.13, seed 2
0.34 / 0.22 / 0.28, seed 3 0.15 / 0.33 / 0.19). Seed 2 holds the bound by 7 mm.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from test_sitl_support import REPO

sys.path.insert(0, str(REPO / "tools"))
import sitl_mission

THESIS = REPO / "missions" / "thesis_goal.plan"
SEEDS = (1, 2, 3)
GOAL_TOLERANCE_M = 0.30  # issue 8
MAX_SIM_TIME_S = 42.0  # issue 9, the thesis' figure
MAX_ATTITUDE_DEG = 0.5  # issue 9: max |roll|, |pitch| while moving


@pytest.mark.sim
@pytest.mark.timeout(300)
@pytest.mark.parametrize("seed", SEEDS)
def test_thesis_scenario_on_the_companion_filter_ends_within_30_cm(
    tmp_path: Path, seed: int
) -> None:
    opts = sitl_mission.RunOptions(
        mission=THESIS,
        physics="pybullet",
        sensors="realistic",
        state_source="ekf",
        seed=seed,
        start_yaw_deg=180.0,  # the thesis scenario starts facing south
        run_dir=tmp_path / "run",
        progress=False,
    )
    result = sitl_mission.run(opts)
    report = result.report
    assert report["completed"] is True, report
    assert report["final_error_m"] <= GOAL_TOLERANCE_M, report
    # Steering by the output predictor, the estimate's 5 Hz steps neither rock the chassis nor
    # send the rover pivoting on the goal (the filter's raw state: 41.4-44.8 s, roll 0.9-1.8°).
    assert report["sim_time_s"] <= MAX_SIM_TIME_S, report
    assert report["max_abs_roll_deg"] <= MAX_ATTITUDE_DEG, report
    assert report["max_abs_pitch_deg"] <= MAX_ATTITUDE_DEG, report
    log = (result.run_dir / "companion.log").read_text()
    assert "EKF: position ready" in log  # it set off on an averaged position
    assert "holding, horizontal uncertainty" not in log
