"""The motion loops on the PyBullet rover, end to end (issue 9's thesis scenario, perfect state).

One run of `tools/sitl_mission.py` (bridge, companion, MAVSDK upload, lockstep), then its
truth log (`truth.csv`, 50 Hz) and the companion's run log (manoeuvre per tick) are read:

- on the straight the yaw rate settles (no friction-compensation limit cycle: the switched
  Coulomb yaw feed-forward made it hunt +-6 deg/s with a 2.5 s period), and the chassis with it;
- the speed never passes the competition's 0.5 m/s by more than 0.02 m/s (the speed integrator
  wound up during the pivot and after it, to 0.72 m/s);
- the thesis figures of time and final error hold;
- the final approach freezes its steering near the point: no yaw-rate command inside
  steer_freeze_radius (L1 at a point a few centimetres away saturated it at 60 deg/s), no
  pivot after the first, and STOP once the rover is at rest (it reached STOP at 0.2 m/s).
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
from companion.guidance.params import GuidanceParams
from companion.params import load_named

pytestmark = [pytest.mark.sim, pytest.mark.timeout(600)]

REPO = Path(__file__).resolve().parents[1]
SETTLE_S = 5.0  # the straight is judged from this long after MOVE begins


@dataclass(frozen=True)
class Run:
    report: dict[str, object]
    truth: list[dict[str, float]]
    manoeuvre_at: dict[float, int]  # t_s (rounded to the tick) -> manoeuvre index
    companion: list[dict[str, str]]  # the companion's run log, one row a tick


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
        companion = list(csv.DictReader(f))
    manoeuvre_at = {
        round(float(row["t_s"]), 2): int(float(row["manoeuvre_index"]))
        for row in companion
        if row["manoeuvre_index"]
    }
    return Run(json.loads((tmp / "report.json").read_text()), truth, manoeuvre_at, companion)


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


def test_final_approach_holds_the_heading_and_stops_at_rest(run: Run) -> None:
    m = load_named("tuning/guidance.yaml", GuidanceParams).manoeuvre
    index = {man: list(Manoeuvre).index(man) for man in Manoeuvre}
    rows = [r for r in run.companion if r["manoeuvre_index"] and r["goal"] == "drive"]
    driving = [int(float(r["manoeuvre_index"])) for r in rows]
    first_move = driving.index(index[Manoeuvre.MOVE])
    assert index[Manoeuvre.ROTATE] not in driving[first_move:]  # no pivot after the first
    near = [
        r
        for r in rows
        if int(float(r["manoeuvre_index"])) == index[Manoeuvre.APPROACH]
        and float(r["distance_to_end_m"]) < m.steer_freeze_radius_m
    ]
    assert len(near) >= 10, "the approach never came within steer_freeze_radius"
    assert all(float(r["cmd_w_radps"]) == 0.0 for r in near)
    # STOP (the end of the mission) comes at rest: the truth speed at that tick.
    stop_t = next(
        float(r["t_s"])
        for r in run.companion
        if r["manoeuvre_index"]
        and int(float(r["manoeuvre_index"])) == index[Manoeuvre.STOP]
        and float(r["t_s"]) > float(near[-1]["t_s"]) - 1.0
    )
    at_stop = min(run.truth, key=lambda r: abs(r["t_s"] - stop_t))
    assert math.hypot(at_stop["vn_mps"], at_stop["ve_mps"]) < 2.0 * m.stopped_speed_mps
