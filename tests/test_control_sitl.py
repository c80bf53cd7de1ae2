"""The motion loops on the PyBullet rover, end to end (issue 9's thesis scenario, perfect state).

One run of `tools/sitl_mission.py` (bridge, companion, MAVSDK upload, lockstep), then its
truth log (`truth.csv`, 50 Hz) and the companion's run log (manoeuvre per tick) are read:

- on the straight the yaw rate settles (no friction-compensation limit cycle: the switched
  Coulomb yaw feed-forward made it hunt +-6 deg/s with a 2.5 s period), and the chassis with it;
- the speed never passes the competition's 0.5 m/s by more than 0.02 m/s (the speed integrator
  wound up during the pivot and after it, to 0.72 m/s);
- the thesis figures of time and final error hold.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from companion.guidance.manoeuvre import Manoeuvre

pytestmark = [pytest.mark.sim, pytest.mark.timeout(600)]

REPO = Path(__file__).resolve().parents[1]
SETTLE_S = 5.0  # the straight is judged from this long after MOVE begins


@dataclass(frozen=True)
class Run:
    report: dict[str, object]
    truth: list[dict[str, float]]
    manoeuvre_at: dict[float, int]  # t_s (rounded to the tick) -> manoeuvre index


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Run:
    tmp = tmp_path_factory.mktemp("control_sitl")
    argv = [
        sys.executable,
        str(REPO / "tools" / "sitl_mission.py"),
        str(REPO / "missions" / "thesis_goal.plan"),
        "--physics",
        "pybullet",
        "--start-yaw-deg",
        "180",
        "--sensors",
        "perfect",
        "--state-source",
        "truth",
        "--run-dir",
        str(tmp / "run"),
        "--json",
        str(tmp / "report.json"),
        "--no-progress",
    ]
    done = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=540)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    with (tmp / "run" / "truth.csv").open() as f:
        truth = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    with (tmp / "run" / "companion" / "run-001" / "run.csv").open() as f:
        manoeuvre_at = {
            round(float(row["t_s"]), 2): int(float(row["manoeuvre_index"]))
            for row in csv.DictReader(f)
            if row["manoeuvre_index"]
        }
    return Run(json.loads((tmp / "report.json").read_text()), truth, manoeuvre_at)


def _straight(run: Run) -> list[dict[str, float]]:
    move = list(Manoeuvre).index(Manoeuvre.MOVE)
    rows = [r for r in run.truth if run.manoeuvre_at.get(round(r["t_s"], 2)) == move]
    assert rows, "no MOVE in the run"
    start = rows[0]["t_s"]
    return [r for r in rows if r["t_s"] >= start + SETTLE_S]


def test_thesis_time_and_final_error(run: Run) -> None:
    r = run.report
    assert r["completed"] is True
    assert isinstance(r["sim_time_s"], float) and r["sim_time_s"] <= 42.0
    assert isinstance(r["final_error_m"], float) and r["final_error_m"] <= 0.10


def test_no_yaw_limit_cycle_on_the_straight(run: Run) -> None:
    straight = _straight(run)
    assert straight[-1]["t_s"] - straight[0]["t_s"] > 20.0  # most of the 18 m leg
    yaw_rate_degps = [math.degrees(r["yaw_rate_radps"]) for r in straight]
    assert max(abs(w) for w in yaw_rate_degps) < 1.0  # was +-6 deg/s
    roll_deg = [abs(math.degrees(r["roll_rad"])) for r in straight]
    pitch_deg = [abs(math.degrees(r["pitch_rad"])) for r in straight]
    assert max(roll_deg) < 0.1 and max(pitch_deg) < 0.1  # the chassis no longer rocks


def test_speed_stays_within_the_competition_limit(run: Run) -> None:
    speed_mps = [math.hypot(r["vn_mps"], r["ve_mps"]) for r in run.truth]
    assert max(speed_mps) <= 0.52  # was 0.72 m/s after the pivot


def test_attitude_bound_through_the_whole_run(run: Run) -> None:
    r = run.report
    assert isinstance(r["max_abs_roll_deg"], float) and r["max_abs_roll_deg"] <= 0.5
    assert isinstance(r["max_abs_pitch_deg"], float) and r["max_abs_pitch_deg"] <= 0.5
