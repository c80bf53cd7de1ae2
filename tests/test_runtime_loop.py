"""The companion runtime against a real pymavlink autopilot peer on UDP, on simulated time.

The control cores are another room's; here a constant-duty pipeline stands in for them so the
runtime's own duties can be checked: mode following, mission progress reports, lockstep, the
run log and overrun counting. Wheel commands travel as real RC_CHANNELS_OVERRIDE messages
(autopilot-outputs backend) and are read back by the peer.
"""

from __future__ import annotations

import shutil
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavwp
from test_link_support import MissionServer, Peer, free_udp_port

from companion.actuators import AutopilotOutputs
from companion.clock import ManualClock
from companion.frames import GeoPoint, geodetic_from_ned
from companion.gcs.registry import ParamRegistry
from companion.geometry import Wheel
from companion.guidance.manoeuvre import Manoeuvre
from companion.link.autopilot import AutopilotLink
from companion.params import params_dir
from companion.params.wiring import Actuator
from companion.runtime.app import Runtime, RuntimeConfig
from companion.runtime.behaviour import Activity
from companion.runtime.cores import tuning_sets
from companion.runtime.loops import run_lockstep, run_realtime
from companion.runtime.pipeline import ControlInputs, ControlOutput

HOME = GeoPoint(44.4949, 11.3426, 50.0)
WHEELS = tuple(Actuator.wheel_motor(w) for w in Wheel)
ARDUPILOT, PX4 = 3, 12
AUTO, HOLD = 10, 4


class ConstantPipeline:
    """Stands in for the guidance/control cores: a fixed forward duty while driving."""

    signal_names = ("test_duty", "manoeuvre_index")

    def __init__(self, duty: float, clock: ManualClock | None = None, cost_s: float = 0.0):
        self.duty = duty
        self.clock = clock
        self.cost_s = cost_s
        self.resets = 0
        self.steps = 0

    def step(self, inputs: ControlInputs) -> ControlOutput:
        self.steps += 1
        if self.clock is not None and self.cost_s:
            self.clock.advance(self.cost_s)  # a tick that takes longer than its period
        duty = self.duty if inputs.goal.kind.value == "drive" else 0.0
        # As guidance does: at rest (STOP) once the target is under the rover; the mission's
        # final point is reached on that (companion.mission.semantics).
        target = inputs.goal.target_ned_m
        here = inputs.nav.position_ne_m
        on_it = target is not None and np.hypot(target[0] - here[0], target[1] - here[1]) < 0.02
        manoeuvre = list(Manoeuvre).index(Manoeuvre.STOP if on_it else Manoeuvre.MOVE)
        signals = {"test_duty": duty, "manoeuvre_index": float(manoeuvre)}
        return ControlOutput(
            {a: duty for a in WHEELS}, signals, {"TDUTY": "test_duty"}, (duty, 0.0)
        )

    def reset(self) -> None:
        self.resets += 1


class Rig:
    def __init__(self, tmp: Path, pipeline_duty: float = 0.4) -> None:
        shutil.copytree(params_dir(), tmp / "params")
        port = free_udp_port()
        self.clock = ManualClock()
        directory = tmp / "params"
        self.registry = ParamRegistry(tuning_sets(directory), directory, None)
        self.link = AutopilotLink(
            f"udpin:127.0.0.1:{port}",
            self.registry.get("companion").link,
            self.clock,
            1.5,
            tlog_path=tmp / "run" / "link.tlog",
        )
        self.outputs = AutopilotOutputs(
            self.link.mav,
            1,
            lambda: self.link.flavour,
            lambda: self.registry.get("companion").autopilot_outputs,
        )
        self.pipeline = ConstantPipeline(pipeline_duty, self.clock)
        config = RuntimeConfig("udpin", 0, False, directory, "autopilot", tmp / "run", None)
        self.runtime = Runtime(
            config, self.clock, self.registry, self.link, self.outputs, self.pipeline
        )
        self.ap = Peer(f"udpout:127.0.0.1:{port}", 1, 1)
        self._last_hb: tuple[int, int, int] | None = None
        self._ticks = 0

    def heartbeat(self, custom_mode: int, armed: bool, autopilot: int = ARDUPILOT) -> None:
        self._last_hb = (autopilot, 1 | (128 if armed else 0), custom_mode)
        self.ap.mav.heartbeat_send(10, autopilot, self._last_hb[1], custom_mode, 4)

    def position(self, north_m: float, east_m: float) -> None:
        p = geodetic_from_ned(north_m, east_m, 0.0, HOME)
        self.ap.mav.global_position_int_send(
            round(self.clock.now_s() * 1000),
            round(p.lat_deg * 1e7),
            round(p.lon_deg * 1e7),
            50000,
            0,
            0,
            0,
            0,
            0,
        )
        self.ap.mav.attitude_send(round(self.clock.now_s() * 1000), 0, 0, 0, 0, 0, 0)

    def home(self) -> None:
        self.ap.mav.home_position_send(
            round(HOME.lat_deg * 1e7),
            round(HOME.lon_deg * 1e7),
            50000,
            0,
            0,
            0,
            [1, 0, 0, 0],
            0,
            0,
            0,
        )

    def tick(self, settle_s: float = 0.01) -> None:
        self._ticks += 1
        if self._last_hb is not None and self._ticks % 25 == 0:  # 2 Hz of simulated time
            autopilot, base, custom = self._last_hb
            self.ap.mav.heartbeat_send(10, autopilot, base, custom, 4)
        time.sleep(settle_s)  # let the UDP datagrams land before the tick reads them
        self.clock.advance(0.02)
        self.runtime.tick()

    def close(self) -> None:
        self.runtime.close()
        self.ap.close()


@pytest.fixture
def rig(tmp_path: Path) -> Iterator[Rig]:
    r = Rig(tmp_path)
    yield r
    r.close()


def _write_mission(path: Path, points: list[tuple[float, float]]) -> mavwp.MAVWPLoader:
    lines = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{HOME.lat_deg}\t{HOME.lon_deg}\t50\t1"]
    for seq, (n, e) in enumerate(points, start=1):
        p = geodetic_from_ned(n, e, 0.0, HOME)
        lines.append(f"{seq}\t0\t3\t16\t0\t0\t0\t0\t{p.lat_deg:.8f}\t{p.lon_deg:.8f}\t0\t1")
    path.write_text("\n".join(lines) + "\n")
    loader = mavwp.MAVWPLoader()
    loader.load(str(path))
    return loader


def _overrides(peer: Peer) -> list[tuple[int, int]]:
    """RC overrides (left, right PWM) received since the last call."""
    peer.drain()
    new, peer.cursor = peer.seen[peer.cursor :], len(peer.seen)
    return [(m.chan1_raw, m.chan3_raw) for m in new if m.get_type() == "RC_CHANNELS_OVERRIDE"]


def test_auto_mission_progress_and_disarm_stops_wheels_within_one_tick(
    rig: Rig, tmp_path: Path
) -> None:
    loader = _write_mission(tmp_path / "m.waypoints", [(5.0, 0.0), (5.0, 5.0)])
    server = MissionServer(rig.ap, loader)
    rig.heartbeat(AUTO, armed=True)
    rig.home()
    rig.position(0.0, 0.0)
    for _ in range(100):
        rig.tick()
        server.pump()
        if rig.runtime.missions.state is not None:
            break
    assert rig.runtime.activity is Activity.MISSION
    assert rig.runtime.missions.items is not None and len(rig.runtime.missions.items) == 3
    rig.tick()
    pwm = _overrides(rig.ap)[-1]
    assert pwm == (1700, 1700)  # duty 0.4 on both sides: 1500 + 0.4 * 500 µs

    # The rover "arrives" at each waypoint: the GCS sees reached items and the current advance.
    for n, e in [(5.0, 0.0), (5.0, 5.0)]:
        rig.position(n, e)
        rig.tick()
        rig.tick()
    time.sleep(0.05)
    rig.ap.drain()
    seen = rig.ap.seen
    reached = [m.seq for m in seen if m.get_type() == "MISSION_ITEM_REACHED"]
    current = [m.seq for m in seen if m.get_type() == "MISSION_SET_CURRENT"]
    assert reached == [1, 2]
    assert current[:2] == [1, 2]
    texts = [m.text for m in seen if m.get_type() == "STATUSTEXT"]
    assert "Mission complete" in texts

    # A second mission, then disarm mid-run: the very next tick commands zero.
    rig.heartbeat(HOLD, armed=True)
    rig.tick()
    rig.heartbeat(AUTO, armed=True)
    rig.position(0.0, 0.0)
    for _ in range(20):
        rig.tick()
        server.pump()
    assert _overrides(rig.ap)[-1] == (1700, 1700)
    rig.heartbeat(AUTO, armed=False)
    rig.tick()
    assert _overrides(rig.ap) == [(1500, 1500)]
    assert all(d == 0.0 for d in rig.runtime.last_duties.values())


def _start_mission(rig: Rig, path: Path, points: list[tuple[float, float]]) -> MissionServer:
    """The autopilot serves a mission from `points`, armed in AUTO at home: 60 ticks."""
    server = MissionServer(rig.ap, _write_mission(path, points))
    rig.heartbeat(AUTO, armed=True)
    rig.home()
    rig.position(0.0, 0.0)
    for _ in range(60):
        rig.tick()
        server.pump()
    return server


def test_mission_reuploaded_mid_run_is_switched_to(rig: Rig, tmp_path: Path) -> None:
    server = _start_mission(rig, tmp_path / "a.waypoints", [(10.0, 0.0)])
    state = rig.runtime.missions.state
    assert state is not None and state.target_ned_m is not None
    assert state.target_ned_m[0] == pytest.approx(10.0, abs=0.01)
    # A GCS uploads a longer mission; the autopilot's MISSION_CURRENT shows the new size.
    server.loader = _write_mission(tmp_path / "b.waypoints", [(0.0, 8.0), (3.0, 8.0)])
    rig.ap.mav.mission_current_send(1, 3)
    for _ in range(60):
        rig.tick()
        server.pump()
    state = rig.runtime.missions.state
    assert state is not None and state.target_ned_m is not None
    assert state.target_ned_m[1] == pytest.approx(8.0, abs=0.01)
    assert rig.runtime.missions.items is not None and len(rig.runtime.missions.items) == 3


def test_mission_end_is_reported_again_until_the_autopilot_says_complete(
    rig: Rig, tmp_path: Path
) -> None:
    """The final MISSION_ITEM_REACHED is what a GCS ends the mission on; over a lossy link it
    is sent again every second until the autopilot's MISSION_CURRENT says
    MISSION_STATE_COMPLETE, and no more after that."""
    _start_mission(rig, tmp_path / "m.waypoints", [(2.0, 0.0)])
    rig.position(2.0, 0.0)
    for _ in range(160):  # 3.2 s: the end, then three repeats a second apart
        rig.tick(settle_s=0.002)
    time.sleep(0.05)
    rig.ap.drain()
    reached = [m.seq for m in rig.ap.seen if m.get_type() == "MISSION_ITEM_REACHED"]
    assert reached == [1, 1, 1, 1]
    rig.ap.mav.mission_current_send(1, 2, 5, 0)  # mission_state 5: MISSION_STATE_COMPLETE
    for _ in range(150):
        rig.tick(settle_s=0.002)
    time.sleep(0.05)
    rig.ap.drain()
    reached = [m.seq for m in rig.ap.seen if m.get_type() == "MISSION_ITEM_REACHED"]
    assert reached == [1, 1, 1, 1]


def test_hold_and_manual_modes_do_not_drive(rig: Rig) -> None:
    rig.heartbeat(HOLD, armed=True)
    rig.home()
    rig.position(0.0, 0.0)
    for _ in range(5):
        rig.tick()
    assert rig.runtime.activity is Activity.HOLD
    assert set(_overrides(rig.ap)) == {(1500, 1500)}
    rig.heartbeat(0, armed=True)  # MANUAL: a person drives
    rig.tick()
    assert rig.runtime.activity is Activity.IDLE


def test_guided_target_from_position_target_drives_there(rig: Rig) -> None:
    rig.heartbeat(15, armed=True)  # GUIDED
    rig.home()
    rig.position(0.0, 0.0)
    rig.tick()
    assert rig.runtime.activity is Activity.HOLD  # no target yet
    p = geodetic_from_ned(6.0, -2.0, 0.0, HOME)
    rig.ap.mav.position_target_global_int_send(
        0,
        6,
        0b110111111000,
        round(p.lat_deg * 1e7),
        round(p.lon_deg * 1e7),
        0,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
    )
    rig.tick()
    rig.tick()
    assert rig.runtime.activity is Activity.GUIDED
    assert rig.runtime.target is not None
    assert (rig.runtime.target.north_m, rig.runtime.target.east_m) == pytest.approx(
        (6.0, -2.0), abs=0.01
    )
    assert _overrides(rig.ap)[-1] == (1700, 1700)


def test_lockstep_answers_each_tick_at_the_bridge_time(rig: Rig) -> None:
    rig.heartbeat(HOLD, armed=False)
    stop = threading.Event()
    thread = threading.Thread(target=run_lockstep, args=(rig.runtime, stop.is_set, 0.01))
    thread.start()
    try:
        for k in range(1, 6):
            rig.ap.mav.named_value_int_send(k * 20, b"LS_TICK", k)
            done = rig.ap.wait("NAMED_VALUE_INT", lambda m: m.name == "LS_DONE")
            assert (done.value, done.time_boot_ms) == (k, k * 20)
            assert rig.clock.now_s() == pytest.approx(k * 0.02)
    finally:
        stop.set()
        thread.join()
    assert rig.runtime.ticks == 5
    # Each tick's run-log row is written after its LS_DONE (Runtime.after_answer), none lost.
    assert rig.runtime.runlog is not None and rig.runtime.runlog.rows == 5


def test_run_log_loads_in_one_line(rig: Rig, tmp_path: Path) -> None:
    rig.heartbeat(HOLD, armed=True)
    rig.position(0.0, 0.0)
    for _ in range(10):
        rig.tick(settle_s=0.002)
    rig.runtime.runlog.close()  # type: ignore[union-attr]
    rows = np.genfromtxt(
        tmp_path / "run" / "run.csv", delimiter=",", names=True, dtype=None, encoding="utf-8"
    )
    assert len(rows) == 10
    assert rows["t_s"][-1] == pytest.approx(0.2)
    assert {"duty_wheel_1", "test_duty", "north_m", "activity"} <= set(rows.dtype.names)


def test_overruns_counted_when_a_tick_outlasts_its_period(tmp_path: Path) -> None:
    r = Rig(tmp_path)
    try:
        r.pipeline.cost_s = 0.05  # 50 ms of work in a 20 ms period
        ticks = iter(range(10))
        run_realtime(r.runtime, lambda: next(ticks, None) is None)
        assert r.runtime.overruns == 10
        # Missed ticks are skipped, not run late in a burst: time stays on the 20 ms grid.
        assert r.clock.now_s() == pytest.approx(0.6, abs=1e-9)
    finally:
        r.close()
