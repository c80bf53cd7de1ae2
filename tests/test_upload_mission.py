"""tools/upload_mission.py against the SITL bridge (both autopilot flavours) over real UDP, with
MAVSDK inside the tool and pymavlink in the test as an independent second client: what the
vehicle holds afterwards is read back by pymavlink, never taken from the tool's own report."""

from __future__ import annotations

import contextlib
import json
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink import mavutil

from companion.missionfile import PlanType, load_plan_file
from companion.missionfile.wire import expected_upload
from sitl_bridge.process import interrupt

REPO = Path(__file__).resolve().parents[1]
TOOL = REPO / "tools" / "upload_mission.py"
MISSIONS = REPO / "missions"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "missions-real"
BAD = Path(__file__).resolve().parent / "data" / "bad_missions"
CAPACITY = 30
FRAME_TWIN = {5: 0, 6: 3}


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def run_tool(*args: str | Path, timeout: float = 90.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(TOOL), *map(str, args)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_check_mode_reads_the_file_and_sends_nothing() -> None:
    good = run_tool("--check", MISSIONS / "square_20m.plan")
    assert good.returncode == 0, good.stderr
    assert "checked (mission 5, fence 4, rally points 1 items)" in good.stdout
    bad = run_tool("--check", BAD / "sequence_gap.waypoints")
    assert bad.returncode == 2
    assert f"{BAD / 'sequence_gap.waypoints'}: line 3: index 2 where 1 was expected" in bad.stderr


@pytest.mark.sim
def test_no_vehicle_is_reported_within_the_connect_timeout(tmp_path: Path) -> None:
    params = tmp_path / "missionfile.yaml"
    text = (REPO / "params" / "tuning" / "missionfile.yaml").read_text()
    params.write_text(text.replace("connect_timeout_s: 15.0", "connect_timeout_s: 1.0"))
    port = free_udp_port()
    url = f"udpin://0.0.0.0:{port}"
    result = run_tool("--params", params, "--url", url, MISSIONS / "thesis_goal.plan")
    assert result.returncode == 3
    assert f"no autopilot heard on udpin://0.0.0.0:{port} within 1 s" in result.stderr


@dataclass
class RunningBridge:
    flavour: str
    gcs_port: int
    process: subprocess.Popen[bytes]

    @property
    def url(self) -> str:
        return f"udpin://0.0.0.0:{self.gcs_port}"

    @property
    def ardupilot(self) -> bool:
        return self.flavour == "ardupilot"


@contextlib.contextmanager
def _bridge(flavour: str, gcs_port: int, log: Path) -> Iterator[RunningBridge]:
    """A bridge sending its GCS link to `gcs_port`; the client listens on `gcs_port` (or on the
    far side of a proxy listening there)."""
    with log.open("wb") as out:
        process = subprocess.Popen(
            [sys.executable, "-m", "sitl_bridge.cli", "--physics", "planar", "--autopilot", flavour,
             "--clock", "realtime", "--gcs", f"udpout:127.0.0.1:{gcs_port}",
             "--companion", f"udpout:127.0.0.1:{free_udp_port()}",
             "--mission-capacity", str(CAPACITY), "--seed", "5"],
            cwd=REPO, stdout=out, stderr=subprocess.STDOUT,
        )  # fmt: skip
    try:
        yield RunningBridge(flavour, gcs_port, process)
    finally:
        interrupt(process)
        assert b"Traceback" not in log.read_bytes(), log.read_text()


@pytest.fixture(scope="module", params=["ardupilot", "px4"])
def bridge(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[RunningBridge]:
    log = tmp_path_factory.mktemp("bridge") / "bridge.log"
    with _bridge(request.param, free_udp_port(), log) as running:
        yield running


Held = tuple[tuple[int, int, int, int, float], ...]  # (command, frame, x, y, z) per item


def held_plan(b: RunningBridge) -> dict[PlanType, Held]:
    """The vehicle's three stores, downloaded with pymavlink (MISSION_REQUEST_INT)."""
    conn = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{b.gcs_port}", source_system=254, source_component=190
    )
    try:
        conn.wait_heartbeat(timeout=10)
        out: dict[PlanType, Held] = {}
        for plan_type in PlanType:
            out[plan_type] = _download(conn, int(plan_type))
        conn.mav.mission_ack_send(1, 1, 0, int(PlanType.RALLY))
        return out
    finally:
        conn.close()


def _download(conn: mavutil.mavfile, mission_type: int) -> Held:
    def answer(kind: str) -> object:
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:
            msg = conn.recv_match(type=kind, blocking=True, timeout=0.2)
            if msg is not None and getattr(msg, "mission_type", 0) == mission_type:
                return msg
        raise AssertionError(f"no {kind} for plan type {mission_type}")

    for _ in range(3):
        conn.mav.mission_request_list_send(1, 1, mission_type)
        try:
            count = answer("MISSION_COUNT").count  # type: ignore[attr-defined]
            break
        except AssertionError:
            continue
    items = []
    for seq in range(count):
        conn.mav.mission_request_int_send(1, 1, seq, mission_type)
        m = answer("MISSION_ITEM_INT")
        items.append((m.command, m.frame, m.x, m.y, m.z))  # type: ignore[attr-defined]
    conn.mav.mission_ack_send(1, 1, 0, mission_type)
    return tuple(items)


def expected(b: RunningBridge, path: Path) -> dict[PlanType, Held]:
    plan = load_plan_file(path)
    types = list(PlanType) if plan.file_format == "plan" else [PlanType.MISSION]
    return {
        t: tuple((w.command, w.frame, w.x, w.y, w.z) for w in expected_upload(plan, t, b.ardupilot))
        for t in types
    }


def assert_holds(held: dict[PlanType, Held], want: dict[PlanType, Held]) -> None:
    for plan_type, items in want.items():
        assert len(held[plan_type]) == len(items), plan_type
        for got, sent in zip(held[plan_type], items, strict=True):
            # MAVSDK sends ArduPilot's home item in MAV_FRAME_GLOBAL_INT, the twin of GLOBAL.
            assert got[0] == sent[0] and FRAME_TWIN.get(got[1], got[1]) == sent[1]
            assert abs(got[2] - sent[2]) <= 2 and abs(got[3] - sent[3]) <= 2  # SPEC §13
            assert got[4] == pytest.approx(sent[4], abs=1e-3)


@pytest.mark.sim
def test_plan_with_fence_and_rally_is_uploaded_verified_and_held(b: RunningBridge) -> None:
    result = run_tool("--url", b.url, MISSIONS / "square_20m.plan")
    assert result.returncode == 0, result.stderr
    n = 6 if b.ardupilot else 5
    assert f"mission: {n} items uploaded and verified" in result.stdout
    assert "fence: 4 items uploaded and verified" in result.stdout
    assert_holds(held_plan(b), expected(b, MISSIONS / "square_20m.plan"))


@pytest.mark.sim
def test_a_refused_item_names_the_result_and_the_file_item_and_restores_everything(
    b: RunningBridge, tmp_path: Path
) -> None:
    assert run_tool("--url", b.url, MISSIONS / "rendezvous.plan").returncode == 0
    before = held_plan(b)
    assert_holds(before, expected(b, MISSIONS / "rendezvous.plan"))
    # A VTOL take-off in a rover's plan: MAVLink defines it, the rover does not store it.
    doc = json.loads((MISSIONS / "square_20m.plan").read_text())
    doc["mission"]["items"][3]["command"] = 84
    vtol = tmp_path / "vtol.plan"
    vtol.write_text(json.dumps(doc))
    result = run_tool("--url", b.url, vtol)
    assert result.returncode == 1, result.stdout + result.stderr
    seq = 4 if b.ardupilot else 3
    assert (
        f"mission refused at item {seq} (mission.items[3], MAV_CMD_NAV_VTOL_TAKEOFF): "
        "MAV_MISSION_UNSUPPORTED (Command is not supported)"
    ) in result.stderr
    # The square's fence and rally had been accepted before the mission was refused: all
    # three stores hold the rendezvous plan again, not a mixture.
    assert "previous fence (1 items) is back in place" in result.stderr
    assert held_plan(b) == before


@pytest.mark.sim
def test_more_items_than_the_vehicle_stores_is_no_space_and_the_old_mission_stays(
    b: RunningBridge, tmp_path: Path
) -> None:
    if not b.ardupilot:
        pytest.skip("refusal and restore on PX4 are covered by the refused-item test")
    assert run_tool("--url", b.url, MISSIONS / "thesis_goal.plan").returncode == 0
    before = held_plan(b)
    rows = [
        f"{i}\t0\t3\t16\t0\t0\t0\t0\t{50.866 + i * 1e-5:.6f}\t20.628000\t0\t1"
        for i in range(CAPACITY + 5)
    ]
    big = tmp_path / "big.waypoints"
    big.write_text("QGC WPL 110\n" + "\n".join(rows) + "\n")
    result = run_tool("--url", b.url, big)
    assert result.returncode == 1
    assert "mission refused: MAV_MISSION_NO_SPACE (Mission items exceed storage space)" in (
        result.stderr
    )
    assert held_plan(b) == before


@pytest.mark.sim
def test_a_malformed_file_is_refused_before_anything_is_sent(b: RunningBridge) -> None:
    if not b.ardupilot:
        pytest.skip("the file check comes before the autopilot is known")
    before = held_plan(b)
    result = run_tool("--url", b.url, BAD / "nan_latitude.plan")
    assert result.returncode == 2
    assert f"{BAD / 'nan_latitude.plan'}: mission.items[1]: latitude is missing" in result.stderr
    assert held_plan(b) == before


@pytest.mark.sim
def test_real_waypoints_files_upload_as_mission_planner_numbers_them(b: RunningBridge) -> None:
    path = SHARED / "ardupilot-autotest-rover1.waypoints"
    if not b.ardupilot:
        pytest.skip("an ArduPilot mission file: line 0 is ArduPilot's home")
    if not path.exists():
        pytest.skip(f"shared mission files not found at {SHARED}")
    result = run_tool("--url", b.url, path)
    assert result.returncode == 0, result.stderr
    assert "mission: 20 items uploaded and verified" in result.stdout
    held = held_plan(b)
    assert_holds(held, expected(b, path))
    assert [c for c, *_ in held[PlanType.MISSION]].count(178) == 3  # DO_CHANGE_SPEED kept


@pytest.fixture
def b(bridge: RunningBridge) -> RunningBridge:
    return bridge


@pytest.mark.sim
def test_a_lost_final_ack_is_settled_by_the_download_and_the_upload_stands(
    tmp_path: Path,
) -> None:
    """The vehicle's one final MISSION_ACK is lost on the way: MAVSDK gives up (TIMEOUT), the
    plan is stored all the same, and the tool finds it so instead of restoring the old one."""
    sys.path.insert(0, str(REPO / "tools"))
    from lossy_proxy import LossyProxy

    proxy_port, client_port = free_udp_port(), free_udp_port()
    proxy = LossyProxy(proxy_port, ("127.0.0.1", client_port), 0.0, 0.0, seed=3)
    lost: list[bytes] = []
    forward = proxy.down.push

    def push(data: bytes, now_s: float) -> list[bytes]:
        # One MAVLink 2 frame per datagram: message id 47 is MISSION_ACK.
        if not lost and len(data) > 10 and data[0] == 0xFD and data[7:10] == bytes((47, 0, 0)):
            lost.append(data)
            return []
        return forward(data, now_s)

    proxy.down.push = push  # type: ignore[method-assign]
    rows = [
        f"{i}\t{int(i == 0)}\t{0 if i == 0 else 3}\t16\t0\t0\t0\t0\t{50.866 + i * 1e-5:.6f}"
        f"\t20.628000\t{0 if i == 0 else 5}\t1"
        for i in range(4)
    ]
    route = tmp_path / "route.waypoints"
    route.write_text("QGC WPL 110\n" + "\n".join(rows) + "\n")
    proxy.start()
    try:
        with _bridge("ardupilot", proxy_port, tmp_path / "bridge.log") as running:
            b = RunningBridge(running.flavour, client_port, running.process)
            result = run_tool("-v", "--url", b.url, route)
            assert len(lost) == 1, "the final MISSION_ACK never came"
            assert result.returncode == 0, result.stderr
            assert "the final MISSION_ACK was lost; the vehicle holds what was sent" in (
                result.stderr
            )
            assert "mission: 4 items uploaded and verified" in result.stdout
            assert_holds(held_plan(b), expected(b, route))
    finally:
        proxy.stop()
