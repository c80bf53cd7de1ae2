"""The bridge against the real clients: MAVSDK (MissionRaw, Action, Telemetry), MAVProxy and
pymavlink, for both autopilot flavours, over real UDP sockets. One bridge per flavour."""

from __future__ import annotations

import asyncio
import math
import os
import time

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink import mavutil, mavwp
from test_sitl_support import (
    CAPACITY,
    HOME,
    SHARED,
    MavproxyConsole,
    RunningBridge,
    bridge,
    gcs_client,
    wait,
)

pytestmark = pytest.mark.sim
__all__ = ["bridge"]  # the module-scoped fixture, one bridge per flavour for this module


# --- MAVSDK ----------------------------------------------------------------------------------


def _mavsdk(b: RunningBridge, body):  # type: ignore[no-untyped-def]
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

    async def main():  # type: ignore[no-untyped-def]
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as mavsdk:
            await mavsdk.add_any_connection(f"udpin://0.0.0.0:{b.gcs_port}")
            system = await mavsdk.first_autopilot(timeout_s=10.0)
            assert system is not None, "MAVSDK found no autopilot"
            return await asyncio.wait_for(body(system), timeout=30.0)

    return asyncio.run(main())


def test_mavsdk_uploads_50_items_downloads_them_arms_auto_hold_and_reads_position(
    bridge: RunningBridge,
) -> None:
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission_raw import MissionItem, MissionRawAsync
    from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync

    lat0, lon0, _ = HOME
    items = [
        MissionItem(
            i,
            6 if i else 0,
            16,
            int(i == 0),
            1,
            0.0,
            2.0,
            0.0,
            math.nan,
            round((lat0 + 1.3e-5 * i) * 1e7),
            round((lon0 - 0.7e-5 * i) * 1e7),
            float(i % 3),
            0,
        )
        for i in range(50)
    ]

    async def body(system):  # type: ignore[no-untyped-def]
        async def mode_becomes(wanted: FlightMode) -> FlightMode:
            mode = await telemetry.flight_mode()
            for _ in range(30):  # the mode comes with the next heartbeat (1 Hz)
                if mode == wanted:
                    break
                await asyncio.sleep(0.1)
                mode = await telemetry.flight_mode()
            return mode

        mission, action, telemetry = (
            MissionRawAsync(system),
            ActionAsync(system),
            TelemetryAsync(system),
        )
        await mission.upload_mission(items)
        back = await mission.download_mission()
        await action.arm()
        armed = False
        for _ in range(30):  # the armed state comes with the next heartbeat (1 Hz)
            armed = await telemetry.armed()
            if armed:
                break
            await asyncio.sleep(0.1)
        await mission.start_mission()
        auto = await mode_becomes(FlightMode.MISSION)
        await action.hold()
        hold = await mode_becomes(FlightMode.HOLD)
        position = await telemetry.position()
        await action.disarm()
        return back, armed, auto, hold, position

    back, armed, auto, hold, position = _mavsdk(bridge, body)
    assert len(back) == 50
    for sent, got in zip(items, back, strict=True):
        assert (got.seq, got.command, got.frame) == (sent.seq, sent.command, sent.frame)
        assert abs(got.x - sent.x) <= 2 and abs(got.y - sent.y) <= 2
        assert got.z == pytest.approx(sent.z) and got.param2 == pytest.approx(2.0)
    assert armed
    assert auto == FlightMode.MISSION and hold == FlightMode.HOLD
    assert position.latitude_deg == pytest.approx(lat0, abs=1e-5)
    assert position.longitude_deg == pytest.approx(lon0, abs=1e-5)


def test_mavsdk_imports_the_qgc_plan_uploads_and_reads_it_back(bridge: RunningBridge) -> None:
    plan = SHARED / "qgc-test-simple_square.plan"
    if not plan.exists():
        pytest.skip(f"shared mission files not found at {SHARED}")
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    async def body(system):  # type: ignore[no-untyped-def]
        mission = MissionRawAsync(system)
        imported = await mission.import_qgroundcontrol_mission(str(plan))
        await mission.upload_mission(imported.mission_items)
        return imported.mission_items, await mission.download_mission()

    sent, back = _mavsdk(bridge, body)
    assert len(sent) >= 5 and len(back) == len(sent)
    assert mavutil.mavlink.MAV_CMD_NAV_TAKEOFF in [i.command for i in back]
    for s, g in zip(sent, back, strict=True):
        assert (g.command, g.frame, g.x, g.y) == (s.command, s.frame, s.x, s.y)


# --- MAVProxy --------------------------------------------------------------------------------


def test_mavproxy_wp_load_of_the_ardupilot_autotest_mission_is_accepted(
    bridge: RunningBridge,
) -> None:
    waypoints = SHARED / "ardupilot-autotest-rover1.waypoints"
    if not waypoints.exists():
        pytest.skip(f"shared mission files not found at {SHARED}")
    console = MavproxyConsole(f"udpin:127.0.0.1:{bridge.gcs_port}")
    try:
        console.expect("online system 1")
        console.send(f"wp load {waypoints}")
        console.expect("Sent all 20 waypoints")
        console.expect("Got MISSION_ACK: TYPE_MISSION: ACCEPTED")
        # MAVProxy sets modes by name for ArduPilot only; for PX4 its prompt shows the decoded
        # mode of the heartbeat.
        if bridge.flavour == "px4":
            console.expect("LOITER>")
        else:
            console.send("mode MANUAL")
            console.expect("MANUAL>")
    finally:
        console.close()
    # The stored mission equals the file (MAVProxy passes coordinates through float32).
    loader = mavwp.MAVWPLoader()
    loader.load(str(waypoints))
    conn = gcs_client(bridge)
    try:
        conn.mav.mission_request_list_send(1, 1, 0)
        count = wait(conn, "MISSION_COUNT").count
        assert count == loader.count()
        for seq in range(count):
            conn.mav.mission_request_int_send(1, 1, seq, 0)
            got = wait(conn, "MISSION_ITEM_INT", seq=seq)
            want = loader.wp(seq)
            assert got.command == want.command
            assert abs(got.x - round(want.x * 1e7)) <= 2 and abs(got.y - round(want.y * 1e7)) <= 2
        conn.mav.mission_ack_send(1, 1, 0, 0)
    finally:
        conn.close()


# --- pymavlink -------------------------------------------------------------------------------


def _upload_start(conn: mavutil.mavfile, count: int) -> None:
    conn.mav.mission_count_send(1, 1, count, 0)


def _item(
    conn: mavutil.mavfile, seq: int, command: int = 16, lat: float = HOME[0], frame: int = 6
) -> None:
    conn.mav.mission_item_int_send(
        1, 1, seq, frame, command, 0, 1, 0, 0, 0, 0, round(lat * 1e7), round(HOME[1] * 1e7), 0.0, 0
    )


def test_pymavlink_sees_the_mission_results_for_bad_uploads(bridge: RunningBridge) -> None:
    conn = gcs_client(bridge)
    R = mavutil.mavlink
    try:
        _upload_start(conn, CAPACITY + 1)
        assert wait(conn, "MISSION_ACK").type == R.MAV_MISSION_NO_SPACE
        _upload_start(conn, 3)
        assert wait(conn, "MISSION_REQUEST_INT").seq == 0
        _item(conn, 1)  # out of order
        if bridge.flavour == "px4":
            # PX4 ignores an unexpected item and asks again for the one it wants.
            assert wait(conn, "MISSION_REQUEST_INT").seq == 0
        else:
            assert wait(conn, "MISSION_ACK").type == R.MAV_MISSION_INVALID_SEQUENCE
        _item(conn, 0)
        assert wait(conn, "MISSION_REQUEST_INT").seq == 1
        _item(conn, 1, command=31010)  # not a command a rover mission stores
        assert wait(conn, "MISSION_ACK").type == R.MAV_MISSION_UNSUPPORTED
        _upload_start(conn, 1)
        wait(conn, "MISSION_REQUEST_INT", seq=0)
        _item(conn, 0, lat=95.0)
        assert wait(conn, "MISSION_ACK").type == R.MAV_MISSION_INVALID_PARAM5_X
        _upload_start(conn, 1)
        wait(conn, "MISSION_REQUEST_INT", seq=0)
        _item(conn, 0, frame=R.MAV_FRAME_BODY_FRD)
        assert wait(conn, "MISSION_ACK").type == R.MAV_MISSION_UNSUPPORTED_FRAME
    finally:
        conn.close()


def test_unknown_command_is_unsupported_and_capabilities_are_announced(
    bridge: RunningBridge,
) -> None:
    conn = gcs_client(bridge)
    R = mavutil.mavlink
    try:
        conn.mav.command_long_send(1, 1, 31999, 0, 0, 0, 0, 0, 0, 0, 0)
        assert wait(conn, "COMMAND_ACK", command=31999).result == R.MAV_RESULT_UNSUPPORTED
        conn.mav.command_long_send(
            1, 1, R.MAV_CMD_REQUEST_MESSAGE, 0, R.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0
        )
        version = wait(conn, "AUTOPILOT_VERSION")
        for cap in ("MISSION_INT", "PARAM_FLOAT", "MAVLINK2", "COMMAND_INT"):
            assert version.capabilities & getattr(R, f"MAV_PROTOCOL_CAPABILITY_{cap}"), cap
        conn.mav.command_long_send(
            1, 1, R.MAV_CMD_REQUEST_MESSAGE, 0, R.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0
        )
        home = wait(conn, "HOME_POSITION")
        assert abs(home.latitude - round(HOME[0] * 1e7)) <= 1
        hb = wait(conn, "HEARTBEAT")
        autopilot = (
            R.MAV_AUTOPILOT_ARDUPILOTMEGA if bridge.flavour == "ardupilot" else R.MAV_AUTOPILOT_PX4
        )
        assert (hb.type, hb.autopilot) == (R.MAV_TYPE_GROUND_ROVER, autopilot)
    finally:
        conn.close()


def test_parameter_list_and_set_round_trip(bridge: RunningBridge) -> None:
    conn = gcs_client(bridge)
    name = "WP_RADIUS" if bridge.flavour == "ardupilot" else "NAV_ACC_RAD"
    try:
        conn.mav.param_request_list_send(1, 1)
        first = wait(conn, "PARAM_VALUE")
        seen = {first.param_id: first}
        while len(seen) < first.param_count:
            msg = wait(conn, "PARAM_VALUE")
            seen[msg.param_id] = msg
        assert sorted(m.param_index for m in seen.values()) == list(range(first.param_count))
        conn.param_set_send(name, 3.5, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        echo = wait(conn, "PARAM_VALUE", param_id=name)
        assert echo.param_value == pytest.approx(3.5)
        conn.mav.param_request_read_send(1, 1, name.encode(), -1)
        assert wait(conn, "PARAM_VALUE", param_id=name).param_value == pytest.approx(3.5)
        conn.mav.param_request_read_send(1, 1, b"", seen[name].param_index)
        assert wait(conn, "PARAM_VALUE", param_id=name).param_value == pytest.approx(3.5)
    finally:
        conn.close()


def test_mode_names_in_pymavlink(bridge: RunningBridge) -> None:
    conn = gcs_client(bridge)
    px4 = bridge.flavour == "px4"
    try:
        for name in ("MANUAL", "LOITER") if px4 else ("MANUAL", "HOLD"):
            if px4:
                conn.set_mode_px4(name, None, None)
            else:
                conn.set_mode(name)
            deadline = time.monotonic() + 5
            while conn.flightmode != name and time.monotonic() < deadline:
                conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            assert conn.flightmode == name
    finally:
        conn.close()


def test_routing_between_gcs_and_companion_component_191(bridge: RunningBridge) -> None:
    R = mavutil.mavlink
    companion = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{bridge.companion_port}", source_system=1, source_component=191
    )
    gcs = gcs_client(bridge)
    try:
        companion.wait_heartbeat(timeout=5)
        for _ in range(3):  # heartbeats make the route to component 191 known
            companion.mav.heartbeat_send(
                R.MAV_TYPE_ONBOARD_CONTROLLER, R.MAV_AUTOPILOT_INVALID, 0, 0, R.MAV_STATE_ACTIVE
            )
            gcs.mav.heartbeat_send(R.MAV_TYPE_GCS, R.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            time.sleep(0.05)
        companion.mav.statustext_send(R.MAV_SEVERITY_INFO, b"companion up")
        text = wait(gcs, "STATUSTEXT", text="companion up")
        assert text.get_srcComponent() == 191
        gcs.mav.command_long_send(1, 191, R.MAV_CMD_REQUEST_MESSAGE, 0, 0, 0, 0, 0, 0, 0, 0)
        command = wait(companion, "COMMAND_LONG", command=R.MAV_CMD_REQUEST_MESSAGE)
        assert command.target_component == 191 and command.get_srcSystem() == 255
        _upload_start(gcs, 5)
        for seq in range(5):
            wait(gcs, "MISSION_REQUEST_INT", seq=seq)
            _item(gcs, seq, lat=HOME[0] + 1e-5 * seq)
        assert wait(gcs, "MISSION_ACK").type == R.MAV_MISSION_ACCEPTED
        companion.mav.mission_current_send(3)  # the companion advanced the mission
        current = wait(gcs, "MISSION_CURRENT", seq=3)
        assert current.get_srcComponent() == 1 and current.total == 5
        companion.mav.mission_item_reached_send(4)
        reached = wait(gcs, "MISSION_ITEM_REACHED", seq=4)
        assert reached.get_srcComponent() == 1  # the autopilot reports the progress
    finally:
        gcs.close()
        companion.close()


def test_pymavlink_set_servo_and_rc_override_follow_the_output_functions(
    bridge: RunningBridge,
) -> None:
    """ArduPilot over the wire: DO_SET_SERVO refused on the ThrottleLeft output with the
    firmware's answer, taken once its function is 0; an RC override passed through to an
    RCIN3 output (SERVO_OUTPUT_RAW shows both). PX4 does not know the command."""
    R = mavutil.mavlink
    conn = gcs_client(bridge)

    texts: list[str] = []

    def set_servo(output: int, pwm: int) -> int:
        conn.mav.command_long_send(1, 1, R.MAV_CMD_DO_SET_SERVO, 0, output, pwm, 0, 0, 0, 0, 0)
        while (msg := wait(conn, ["COMMAND_ACK", "STATUSTEXT"])).get_type() == "STATUSTEXT":
            texts.append(msg.text)
        assert msg.command == R.MAV_CMD_DO_SET_SERVO
        return int(msg.result)

    def set_function(output: int, function: int) -> None:
        name = f"SERVO{output}_FUNCTION"
        conn.param_set_send(name, function, R.MAV_PARAM_TYPE_INT16)
        assert wait(conn, "PARAM_VALUE", param_id=name).param_value == function

    try:
        if bridge.flavour == "px4":
            assert set_servo(1, 1700) == R.MAV_RESULT_UNSUPPORTED
            return
        assert set_servo(1, 1700) == R.MAV_RESULT_FAILED
        assert "ServoRelayEvent: Channel 1 is already in use" in texts
        set_function(1, 0)
        set_function(3, 53)  # RCIN3
        assert set_servo(1, 1700) == R.MAV_RESULT_ACCEPTED
        conn.mav.rc_channels_override_send(1, 1, *([65535] * 2), 1600, *([65535] * 5))
        wait(conn, "SERVO_OUTPUT_RAW", servo1_raw=1700, servo3_raw=1600)
    finally:
        if bridge.flavour == "ardupilot":  # the module's other tests share this bridge
            conn.mav.rc_channels_override_send(1, 1, *([65535] * 2), 0, *([65535] * 5))
            set_function(1, 73)
            set_function(3, 74)
        conn.close()
