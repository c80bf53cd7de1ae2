"""End-to-end SITL missions through `tools/sitl_mission.py`, as a user runs them.

Each case is one run of the tool: the bridge and the companion as real processes, the mission
uploaded by `tools/upload_mission.py` through MAVSDK, the figures read from its JSON report. The
runs are started together (a few at a time: each run's processes mostly wait on one another in
lockstep) by a module fixture, and each test checks its own run.

PyBullet where the test is about physics (the thesis scenario on the main configuration), the
planar plant where it is about mission logic. The long real missions are cut with
`--max-sim-time` and checked for the behaviour the issue names; `ANACLETO_SITL_FULL=1` drives
`ardupilot-autotest-rover1.waypoints` and `ardupilot-autotest-rtl.waypoints` to the end
(several minutes).
"""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[1]
TOOLS = REPO / "tools"
sys.path.insert(0, str(TOOLS))

from sitl_report import REPORT_KEYS, planned_route  # noqa: E402

from companion.missionfile import load_mission_file_params, load_plan_file  # noqa: E402
from companion.missionfile.wire import autopilot_mission  # noqa: E402
from companion.params import load_named  # noqa: E402
from companion.runtime.params import CompanionParams  # noqa: E402

# The module's runs start together in the first test's setup: its timeout covers all of them.
pytestmark = [pytest.mark.sim, pytest.mark.timeout(900)]

REAL = Path(__file__).resolve().parents[2] / "shared" / "missions-real"
THESIS = REPO / "missions" / "thesis_goal.plan"
FULL = os.environ.get("ANACLETO_SITL_FULL") == "1"
HOME = (50.8660, 20.6280, 260.0)  # the bridge's default home (sitl_bridge.bridge.DEFAULT_HOME)
M_PER_DEG_LAT = 111_250.0  # at 50.9 deg N
M_PER_DEG_LON = M_PER_DEG_LAT * math.cos(math.radians(HOME[0]))
PARALLEL = 3  # runs at a time on two cores
# The autopilot-outputs backend's other ArduPilot method (the default is RC override of RCINn
# outputs): DO_SET_SERVO on outputs with no function, which the runner configures.
DO_SET_SERVO = ["--param", "tuning/companion.yaml:autopilot_outputs.method=do_set_servo"]


def _waypoints(path: Path, points_ne_m: list[tuple[float, float]], rtl: bool = False) -> Path:
    """A QGC WPL 110 file about HOME: line 0 home, then waypoints, then RTL if asked."""
    lines = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{HOME[0]:.7f}\t{HOME[1]:.7f}\t{HOME[2]}\t1"]
    for i, (n, e) in enumerate(points_ne_m, start=1):
        lat, lon = HOME[0] + n / M_PER_DEG_LAT, HOME[1] + e / M_PER_DEG_LON
        lines.append(f"{i}\t0\t3\t16\t0\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t0\t1")
    if rtl:
        lines.append(f"{len(points_ne_m) + 1}\t0\t3\t20\t0\t0\t0\t0\t0\t0\t0\t1")
    path.write_text("\n".join(lines) + "\n")
    return path


@dataclass
class Case:
    args: list[str]
    proc: subprocess.Popen[bytes] | None = None
    code: int | None = None
    report: dict[str, Any] = field(default_factory=dict)
    run_dir: Path = Path()
    output: str = ""

    def run_log(self) -> list[dict[str, str]]:
        logs = sorted((self.run_dir / "companion").glob("run-*/run.csv"))
        with logs[-1].open(newline="") as f:
            return list(csv.DictReader(f))

    def texts(self, needle: str) -> list[str]:
        return [t for t in self.report.get("statustexts", []) if needle in t]


def _cases(tmp: Path) -> dict[str, list[str]]:
    yaw = ["--start-yaw-deg", "180"]  # the thesis scenario starts facing south
    planar = ["--physics", "planar"]
    cut = [] if FULL else ["--max-sim-time", "20"]
    short = _waypoints(tmp / "rtl_short.waypoints", [(3.0, 0.0), (3.0, 3.0)], rtl=True)
    # The second leg is long (28 m, about 56 s) so the first mission cannot finish while the
    # second is still being uploaded, however slowly a loaded machine runs the ground station.
    first = _waypoints(tmp / "first.waypoints", [(2.0, 0.0), (30.0, 0.0)])
    second = _waypoints(tmp / "second.waypoints", [(2.0, -2.0)])
    return {
        "thesis-ardupilot-roboclaw-pybullet": [str(THESIS), *yaw, "--plots", str(tmp / "plots")],
        "thesis-px4-roboclaw": [str(THESIS), *yaw, *planar, "--autopilot", "px4"],
        "thesis-ardupilot-outputs": [
            str(THESIS),
            *yaw,
            *planar,
            "--actuators",
            "autopilot-outputs",
        ],
        "thesis-ardupilot-outputs-do-set-servo": [
            str(THESIS),
            *yaw,
            *planar,
            "--actuators",
            "autopilot-outputs",
            *DO_SET_SERVO,
            "--max-sim-time",
            "12",
        ],
        # On PyBullet: with no wheel encoders the pivot on sand must still turn the rover.
        "thesis-px4-outputs": [
            str(THESIS),
            *yaw,
            "--autopilot",
            "px4",
            "--actuators",
            "autopilot-outputs",
        ],
        "rover1": [str(REAL / "ardupilot-autotest-rover1.waypoints"), *planar, *cut],
        "rtl-short": [str(short), *planar, "--state-source", "autopilot"],
        "simple-square": [
            str(REAL / "qgc-test-simple_square.plan"),
            *planar,
            "--max-sim-time",
            "15",
        ],
        "px4sitl-far": [
            str(REAL / "qgc-test-PX4SITL-ArduRover.plan"),
            *planar,
            "--autopilot",
            "px4",
            "--max-sim-time",
            "20",
        ],
        "reupload": [
            str(first),
            *planar,
            "--state-source",
            "autopilot",
            "--reupload",
            str(second),
            "--reupload-after-item",
            "1",
        ],
        **({"rtl-real": [str(REAL / "ardupilot-autotest-rtl.waypoints"), *planar]} if FULL else {}),
    }


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Case]]:
    tmp = tmp_path_factory.mktemp("sitl_missions")
    cases = {name: Case(args) for name, args in _cases(tmp).items()}
    pending = list(cases.items())
    running: list[Case] = []
    try:
        while pending or running:
            while pending and len(running) < PARALLEL:
                name, case = pending.pop(0)
                case.run_dir = tmp / name
                argv = [sys.executable, str(TOOLS / "sitl_mission.py"), *case.args]
                argv += ["--run-dir", str(case.run_dir), "--json", str(tmp / f"{name}.json")]
                case.proc = subprocess.Popen(
                    [*argv, "--no-progress"],
                    cwd=REPO,
                    stdout=subprocess.PIPE,
                    stderr=subprocess.STDOUT,
                )
                running.append(case)
            for case in list(running):
                assert case.proc is not None
                if case.proc.poll() is None:
                    continue
                out, _ = case.proc.communicate()
                case.code, case.output = case.proc.returncode, out.decode(errors="replace")
                report = case.run_dir / "report.json"
                case.report = json.loads(report.read_text()) if report.exists() else {}
                running.remove(case)
            time.sleep(0.2)
        yield cases
    finally:
        for case in running:
            if case.proc is not None and case.proc.poll() is None:
                case.proc.terminate()  # the runner stops its own children on SIGTERM
                case.proc.wait(timeout=30)


def _done(case: Case) -> dict[str, Any]:
    assert case.code == 0, case.output[-3000:]
    r = case.report
    assert r["completed"] is True
    assert r["items_reached"] == r["items_total"] >= 1, r
    return r


def test_thesis_scenario_pybullet_main_configuration(runs: dict[str, Case]) -> None:
    case = runs["thesis-ardupilot-roboclaw-pybullet"]
    r = _done(case)
    assert list(r)[: len(REPORT_KEYS)] == list(REPORT_KEYS)
    print({k: r[k] for k in REPORT_KEYS})
    assert r["route_ne_m"][-1] == pytest.approx([10.0, 15.0], abs=0.01)
    # The runner's own sanity bounds (the figures are quoted from these reports, not
    # asserted here): stopped near the goal, drove about the straight line, truth-based
    # attitude and the companion's EKF estimate measured.
    assert r["final_error_m"] < 1.5
    assert 17.0 < r["path_length_m"] < 25.0
    assert r["estimate_rms_error_m"] is not None and r["estimate_rms_error_m"] < 2.0
    assert r["max_abs_pitch_deg"] is not None and r["energy_wh"] > 0.0
    assert r["realtime_factor"] is not None and r["realtime_factor"] > 0.0  # measured, not judged
    assert case.run_dir.joinpath("gcs.tlog").stat().st_size > 10_000
    assert {p.name for p in case.run_dir.parent.joinpath("plots").glob("*.png")} >= {
        "trajectory.png",
        "speed_yaw_rate.png",
        "wheel_torques.png",
        "attitude_height.png",
    }


@pytest.mark.parametrize(
    "name", ["thesis-px4-roboclaw", "thesis-ardupilot-outputs", "thesis-px4-outputs"]
)
def test_thesis_scenario_other_flavours_and_backends(runs: dict[str, Case], name: str) -> None:
    r = _done(runs[name])
    assert r["final_error_m"] < 1.5, r
    assert r["path_length_m"] > 17.0


def _bridge_outputs(case: Case) -> dict[str, int]:
    from sitl_bridge.mavlink.config import BridgeParams

    outputs = load_named("sim/bridge.yaml", BridgeParams, case.run_dir / "params").outputs
    return {k: getattr(outputs, k) for k in ("left_function", "right_function", "gcs_sysid")}


def test_thesis_ardupilot_outputs_wired_as_rc_passthrough(runs: dict[str, Case]) -> None:
    """The default method: the runner set SERVO1/3_FUNCTION to RCIN1/RCIN3 and SYSID_MYGCS to
    the companion's system id, as on the real Cube; no DO_SET_SERVO was refused."""
    case = runs["thesis-ardupilot-outputs"]
    assert _bridge_outputs(case) == {"left_function": 51, "right_function": 53, "gcs_sysid": 1}
    assert not case.texts("already in use")


def test_thesis_ardupilot_outputs_do_set_servo_short_run(runs: dict[str, Case]) -> None:
    """DO_SET_SERVO on function-0 outputs still drives the rover (cut at 12 s of sim time)."""
    case = runs["thesis-ardupilot-outputs-do-set-servo"]
    assert _bridge_outputs(case) == {"left_function": 0, "right_function": 0, "gcs_sysid": 255}
    assert not case.texts("already in use"), case.report.get("statustexts")
    assert case.report, case.output[-3000:]
    assert case.report["path_length_m"] > 1.0, case.report


def test_rover1_speed_change_clamped_with_a_warning(runs: dict[str, Case]) -> None:
    case = runs["rover1"]
    assert case.texts("item 1: speed 5.00 m/s clamped to 0.50 m/s"), case.report.get("statustexts")
    rows = [r for r in case.run_log() if r["goal"] == "drive"]
    assert rows, "the mission never drove"
    assert max(float(r["goal_speed_mps"]) for r in rows) <= 0.5 + 1e-9
    if FULL:
        _done(case)
    else:
        assert case.code == 1 and case.report["completed"] is False  # cut at 20 s


def test_rtl_returns_home(runs: dict[str, Case]) -> None:
    r = _done(runs["rtl-short"])
    assert r["route_ne_m"][-1] == [0.0, 0.0]
    assert r["final_error_m"] < 0.6  # the companion's acceptance radius is 0.5 m
    # The real file plans its return home too (driven to the end with ANACLETO_SITL_FULL=1).
    plan = load_plan_file(
        REAL / "ardupilot-autotest-rtl.waypoints", load_mission_file_params().limits
    )
    mission = load_named("tuning/companion.yaml", CompanionParams).mission
    route = planned_route(autopilot_mission(plan, True), 1, plan.home, (0.0, 0.0), mission)
    assert route.last_ne_m == (0.0, 0.0) and route.reached_seqs == (1, 2, 3)
    if FULL:
        real = _done(runs["rtl-real"])
        assert real["final_error_m"] < 0.6


def test_simple_square_skips_takeoff_with_a_warning(runs: dict[str, Case]) -> None:
    case = runs["simple-square"]
    assert case.texts("item 1: command 22 is not possible for a rover, skipped")
    driving = [r for r in case.run_log() if r["goal"] == "drive"]
    assert driving and {r["mission_seq"] for r in driving} == {"2"}


def test_far_away_legs_load_and_plan(runs: dict[str, Case]) -> None:
    case = runs["px4sitl-far"]
    assert case.code == 1, case.output[-3000:]  # cut at 20 s; uploaded and started
    assert not case.texts("mission download failed")
    route = case.report["route_ne_m"]
    assert max(math.hypot(n, e) for n, e in route) > 1000.0  # legs of kilometres
    driving = [r for r in case.run_log() if r["goal"] == "drive"]
    assert driving
    target = (float(driving[0]["target_north_m"]), float(driving[0]["target_east_m"]))
    assert target == pytest.approx(tuple(route[1]), abs=0.05)


def test_mission_reuploaded_mid_run_is_picked_up(runs: dict[str, Case]) -> None:
    case = runs["reupload"]
    r = _done(case)
    assert case.texts("mission changed")
    assert r["route_ne_m"][-1] == pytest.approx([2.0, -2.0], abs=0.01)
    assert r["final_error_m"] < 0.6


def _processes_mentioning(text: str) -> list[int]:
    """Live processes whose command line names `text` (a run directory unique to one test)."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = (proc / "stat").read_text().split(") ")[-1][:1]
        except OSError:
            continue
        if text in cmdline and state != "Z":
            found.append(int(proc.name))
    return found


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_run_leaves_no_process_behind(tmp_path: Path, sig: signal.Signals) -> None:
    run_dir = tmp_path / "run"
    runner = subprocess.Popen(
        [sys.executable, str(TOOLS / "sitl_mission.py"), str(THESIS), "--physics", "planar",
         "--run-dir", str(run_dir), "--no-progress"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not (run_dir / "upload-1.log").exists():
            assert runner.poll() is None, runner.communicate()[0].decode()
            time.sleep(0.1)
        # The companion starts once the rover is armed, after the upload.
        children: list[int] = []
        while time.monotonic() < deadline and len(children) < 2:
            children = [p for p in _processes_mentioning(str(run_dir)) if p != runner.pid]
            time.sleep(0.1)
        assert len(children) >= 2, "bridge and companion should be running"
        runner.send_signal(sig)
        out, _ = runner.communicate(timeout=60)
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait()
    assert runner.returncode == 130, out.decode()
    assert b"interrupted" in out
    assert _processes_mentioning(str(run_dir)) == []
