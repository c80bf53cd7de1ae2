"""The autopilot link against a real pymavlink autopilot peer over real UDP sockets."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from pymavlink import mavutil
from test_link_support import Peer, free_udp_port

from companion.clock import ManualClock
from companion.link.autopilot import AutopilotLink
from companion.link.modes import Flavour, Mode
from companion.link.streams import MAV_CMD_SET_MESSAGE_INTERVAL, stream_plan
from companion.params import defaults
from companion.runtime.params import LinkParams

MAV_TYPE_GROUND_ROVER = 10
Pair = tuple[AutopilotLink, Peer, ManualClock]


@pytest.fixture
def pair(tmp_path: Path) -> Iterator[Pair]:
    port = free_udp_port()
    clock = ManualClock()
    link = AutopilotLink(
        f"udpin:127.0.0.1:{port}",
        defaults(LinkParams),
        clock,
        autopilot_timeout_s=1.5,
        tlog_path=tmp_path / "link.tlog",
    )
    autopilot = Peer(f"udpout:127.0.0.1:{port}", 1, 1)
    yield link, autopilot, clock
    link.close()
    autopilot.close()


def _heartbeat(peer: Peer, autopilot: int, custom_mode: int, armed: bool = False) -> None:
    base = 1 | (128 if armed else 0)
    peer.mav.heartbeat_send(MAV_TYPE_GROUND_ROVER, autopilot, base, custom_mode, 4)


def _until(link: AutopilotLink, predicate: Callable[[], bool], tries: int = 200) -> None:
    for _ in range(tries):
        link.poll()
        if predicate():
            return
        time.sleep(0.005)
    raise AssertionError("condition not reached")


def test_companion_heartbeat_is_onboard_controller_component_191(pair: Pair) -> None:
    link, autopilot, _ = pair
    _heartbeat(autopilot, 3, 10)  # udpin learns the peer's address from its first packet
    _until(link, lambda: link.connected)
    link.send_heartbeat()
    hb = autopilot.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 191)
    assert hb.type == 18 and hb.autopilot == 8 and hb.get_srcSystem() == 1


def test_flavour_mode_and_armed_state_from_heartbeat(pair: Pair) -> None:
    link, autopilot, _ = pair
    _heartbeat(autopilot, 12, 4 << 16 | 4 << 24, armed=True)
    _until(link, lambda: link.connected)
    status = link.telemetry.status
    assert status is not None
    assert status.flavour is Flavour.PX4 and status.armed and status.mode.mode is Mode.AUTO


def _intervals(link: AutopilotLink, autopilot: Peer, count: int, result: int = 0) -> dict[int, int]:
    """The SET_MESSAGE_INTERVAL requests the link sends (message id -> interval µs), each
    answered with `result`."""
    got: dict[int, int] = {}
    while len(got) < count:
        cmd = autopilot.wait(
            "COMMAND_LONG", lambda m: m.command == MAV_CMD_SET_MESSAGE_INTERVAL, pump=link.poll
        )
        assert cmd.target_system == 1 and cmd.target_component == 1
        got[int(cmd.param1)] = int(cmd.param2)
        autopilot.mav.command_ack_send(MAV_CMD_SET_MESSAGE_INTERVAL, result)
    return got


def test_streams_requested_with_set_message_interval(pair: Pair) -> None:
    """The companion's EKF (the default state source): attitude and IMU every tick, the
    autopilot's position at the status rate (the reference until HOME_POSITION), RAW_IMU and
    LOCAL_POSITION_NED off."""
    link, autopilot, _ = pair
    _heartbeat(autopilot, 3, 4)
    _until(link, lambda: link.connected)
    wanted = {
        33: 500000,
        30: 20000,
        105: 20000,
        27: -1,
        32: -1,
        24: 200000,  # GPS_RAW_INT at the receiver's 5 Hz
        1: 500000,
        42: 500000,
        242: 1000000,
        87: 500000,
    }
    assert _intervals(link, autopilot, len(wanted)) == wanted


@pytest.mark.parametrize(
    ("source", "tick_rate", "slow", "off"),
    [
        ("autopilot", {33, 30}, set(), {105, 27, 32}),
        ("ekf", {30, 105}, {33}, {27, 32}),
        ("truth", {108}, {33, 30}, {105, 27, 32}),
    ],
)
def test_tick_rate_streams_follow_the_state_source(
    source: str, tick_rate: set[int], slow: set[int], off: set[int]
) -> None:
    link_params = defaults(LinkParams)
    plan = stream_plan(
        link_params.position_rate_hz,
        link_params.attitude_rate_hz,
        link_params.status_rate_hz,
        link_params.gps_rate_hz,
        source,
    )
    rates = {r.message_id: r.rate_hz for r in plan.requests}
    assert {m for m, hz in rates.items() if hz == 50.0} == tick_rate
    assert {33, 30} - tick_rate == slow and all(rates[m] == 2.0 for m in slow)
    assert {m for m, hz in rates.items() if hz == 0.0} == off
    assert (108 in rates) is (source == "truth")  # SIM_STATE: nothing but SITL has it
    with pytest.raises(ValueError, match="state source"):
        stream_plan(50.0, 50.0, 2.0, 5.0, "gps")


def test_a_refused_off_request_is_no_reason_to_fall_back(tmp_path: Path) -> None:
    """An autopilot that refuses every interval (an old ArduPilot): the refusals of the
    streams asked for bring REQUEST_DATA_STREAM, the refusal of an "off" alone does not."""
    for refused_first, falls_back in ((27, False), (30, True)):
        port = free_udp_port()
        clock = ManualClock()
        link = AutopilotLink(
            f"udpin:127.0.0.1:{port}", defaults(LinkParams), clock, 1.5, state_source="ekf"
        )
        autopilot = Peer(f"udpout:127.0.0.1:{port}", 1, 1)
        try:
            _heartbeat(autopilot, 3, 4)
            _until(link, lambda link=link: link.connected)  # type: ignore[misc]
            while True:
                cmd = autopilot.wait(
                    "COMMAND_LONG",
                    lambda m: m.command == MAV_CMD_SET_MESSAGE_INTERVAL,
                    pump=link.poll,
                )
                refused = int(cmd.param1) == refused_first
                autopilot.mav.command_ack_send(MAV_CMD_SET_MESSAGE_INTERVAL, 3 if refused else 0)
                if refused:
                    break
            _until(link, lambda: True, tries=20)
            time.sleep(0.05)
            autopilot.drain()
            sent = {m.get_type() for m in autopilot.seen}
            assert ("REQUEST_DATA_STREAM" in sent) is falls_back, refused_first
            assert link.status().streams_fallback is falls_back
        finally:
            link.close()
            autopilot.close()


def test_refused_interval_falls_back_to_request_data_stream(pair: Pair) -> None:
    link, autopilot, _ = pair
    _heartbeat(autopilot, 3, 4)
    _until(link, lambda: link.connected)
    autopilot.wait(
        "COMMAND_LONG", lambda m: m.command == MAV_CMD_SET_MESSAGE_INTERVAL, pump=link.poll
    )
    autopilot.mav.command_ack_send(MAV_CMD_SET_MESSAGE_INTERVAL, 3)  # MAV_RESULT_UNSUPPORTED
    streams = set()
    while len(streams) < 3:
        req = autopilot.wait("REQUEST_DATA_STREAM", pump=link.poll)
        assert req.start_stop == 1
        streams.add((req.req_stream_id, req.req_message_rate))
    assert streams == {(6, 2), (10, 50), (2, 2)}  # POSITION slow: the EKF navigates
    assert link.status().streams_fallback


def test_unanswered_requests_are_resent_a_bounded_number_of_times(pair: Pair) -> None:
    link, autopilot, clock = pair
    _heartbeat(autopilot, 3, 4)
    _until(link, lambda: link.connected)
    for _ in range(6):
        clock.advance(1.01)
        _heartbeat(autopilot, 3, 4)
        _until(link, lambda: True, tries=3)
        time.sleep(0.05)
    autopilot.drain()
    sent = [m for m in autopilot.seen if m.get_type() == "COMMAND_LONG" and m.param1 == 33]
    assert len(sent) == 3  # max_attempts
    assert any(m.get_type() == "REQUEST_DATA_STREAM" for m in autopilot.seen)


def test_telemetry_decoded_into_si(pair: Pair) -> None:
    link, autopilot, _ = pair
    _heartbeat(autopilot, 3, 10)
    autopilot.mav.global_position_int_send(
        12_340, 445_000_000, 113_000_000, 54_321, 1_234, 50, -25, 10, 9000
    )
    autopilot.mav.attitude_send(12_340, 0.01, -0.02, 1.5, 0.1, 0.2, -0.3)
    _until(
        link, lambda: link.telemetry.position is not None and link.telemetry.attitude is not None
    )
    pos = link.telemetry.position
    att = link.telemetry.attitude
    assert pos is not None and att is not None
    assert pos.point.lat_deg == pytest.approx(44.5) and pos.point.lon_deg == pytest.approx(11.3)
    assert pos.point.alt_m == pytest.approx(54.321) and pos.relative_alt_m == pytest.approx(1.234)
    assert pos.vel_ned_mps == pytest.approx((0.5, -0.25, 0.1))
    assert pos.heading_rad == pytest.approx(math.pi / 2)
    assert pos.t_s == pytest.approx(12.34)
    assert att.euler.yaw_rad == pytest.approx(1.5) and att.omega_frd_radps[2] == pytest.approx(-0.3)


def test_link_lost_after_timeout_and_found_again(pair: Pair) -> None:
    link, autopilot, clock = pair
    _heartbeat(autopilot, 3, 4)
    _until(link, lambda: link.connected)
    clock.advance(1.4)
    link.poll()
    assert link.connected
    clock.advance(0.2)
    link.poll()
    assert not link.connected
    _heartbeat(autopilot, 3, 4)
    _until(link, lambda: link.connected)


def test_tlog_holds_both_directions(pair: Pair, tmp_path: Path) -> None:
    link, autopilot, _ = pair
    _heartbeat(autopilot, 3, 4)
    _until(link, lambda: link.connected)
    link.send_heartbeat()
    link.close()
    log = mavutil.mavlink_connection(str(tmp_path / "link.tlog"))
    sources = set()
    while (msg := log.recv_match()) is not None:
        if msg.get_type() == "HEARTBEAT":
            sources.add(msg.get_srcComponent())
    assert sources == {1, 191}
