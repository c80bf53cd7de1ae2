"""The bridge's autopilot protocol cores without sockets: the mission server and the parameters."""

from __future__ import annotations

import math
import os
import struct

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from companion.clock import ManualClock
from companion.frames import GeoPoint
from sitl_bridge.mavlink.ap_params import ParamServer
from sitl_bridge.mavlink.mission import MissionServer, MissionTiming
from sitl_bridge.mavlink.modes import Flavour

GCS = (255, 190)
HOME = GeoPoint(50.866, 20.628, 260.0)


def _from(msg: mav.MAVLink_message, src: tuple[int, int] = GCS) -> mav.MAVLink_message:
    """Pack and parse `msg` as sent by `src`, as the bridge receives it."""
    sender = mav.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    sender.robust_parsing = True
    buf = msg.pack(sender)
    parser = mav.MAVLink(None)
    return parser.parse_char(buf)


def _item(
    seq: int,
    command: int = 16,
    frame: int = 6,
    lat: float = 50.0,
    lon: float = 20.0,
    mission_type: int = 0,
) -> mav.MAVLink_message:
    return _from(
        mav.MAVLink_mission_item_int_message(
            1,
            1,
            seq,
            frame,
            command,
            0,
            1,
            0.0,
            0.0,
            0.0,
            math.nan,
            round(lat * 1e7),
            round(lon * 1e7),
            0.0,
            mission_type,
        )
    )


def _count(n: int, mission_type: int = 0) -> mav.MAVLink_message:
    return _from(mav.MAVLink_mission_count_message(1, 1, n, mission_type))


def _server(
    capacity: int = 10, flavour: Flavour = Flavour.ARDUPILOT
) -> tuple[MissionServer, ManualClock]:
    clock = ManualClock()
    timing = MissionTiming(1.0, 8.0) if flavour is Flavour.ARDUPILOT else MissionTiming(0.25, 5.0)
    return MissionServer({0: capacity, 1: 5, 2: 3}, timing, clock, flavour), clock


def _only(replies: list, kind: str) -> mav.MAVLink_message:  # type: ignore[type-arg]
    assert len(replies) == 1, [r.message for r in replies]
    assert replies[0].message.get_type() == kind, replies[0].message
    return replies[0].message


def _upload(server: MissionServer, items: list[mav.MAVLink_message]) -> mav.MAVLink_message:
    reply = _only(server.handle(_count(len(items), items[0].mission_type)), "MISSION_REQUEST_INT")
    for item in items:
        assert reply.seq == item.seq
        replies = server.handle(item)
        reply = replies[0].message
    return reply


def test_upload_and_download_round_trip_with_requests_addressed_to_the_uploader() -> None:
    server, _ = _server()
    ack = _upload(server, [_item(i, lat=50 + i * 1e-5) for i in range(4)])
    assert ack.get_type() == "MISSION_ACK" and ack.type == mav.MAV_MISSION_ACCEPTED
    assert (ack.target_system, ack.target_component) == GCS
    count = _only(
        server.handle(_from(mav.MAVLink_mission_request_list_message(1, 1, 0))), "MISSION_COUNT"
    )
    assert count.count == 4
    item = _only(
        server.handle(_from(mav.MAVLink_mission_request_int_message(1, 1, 2, 0))),
        "MISSION_ITEM_INT",
    )
    assert item.x == round((50 + 2e-5) * 1e7) and item.command == 16


def test_mission_completes_on_the_final_navigation_item_reached_until_it_changes() -> None:
    server, _ = _server()
    # home, two waypoints, then DO_CHANGE_SPEED (178): the mission ends at item 2.
    _upload(server, [_item(0), _item(1), _item(2), _item(3, command=178, frame=2)])
    assert not server.mark_reached(1) and not server.complete
    assert server.mark_reached(2) and server.complete and server.current_seq == 2
    assert not server.mark_reached(2)  # a repeated report completes nothing more
    assert server.set_current(2) and server.complete  # the same item: still complete
    assert server.set_current(1) and not server.complete  # restarted from item 1
    assert server.mark_reached(2)
    _upload(server, [_item(0), _item(1)])
    assert not server.complete  # a new mission


def test_legacy_mission_request_answers_float_degrees() -> None:
    server, _ = _server()
    _upload(server, [_item(0, lat=45.1234567, lon=-105.5)])
    item = _only(
        server.handle(_from(mav.MAVLink_mission_request_message(1, 1, 0, 0))), "MISSION_ITEM"
    )
    assert item.x == pytest.approx(45.1234567, abs=1e-6) and item.y == pytest.approx(-105.5)


@pytest.mark.parametrize(
    ("item", "result"),
    [
        (dict(command=1), mav.MAV_MISSION_UNSUPPORTED),
        (dict(frame=mav.MAV_FRAME_LOCAL_NED), mav.MAV_MISSION_UNSUPPORTED_FRAME),
        (dict(lat=91.0), mav.MAV_MISSION_INVALID_PARAM5_X),
        (dict(lon=-181.0), mav.MAV_MISSION_INVALID_PARAM6_Y),
        (dict(command=mav.MAV_CMD_NAV_RALLY_POINT), mav.MAV_MISSION_UNSUPPORTED),
    ],
)
def test_bad_item_is_refused_with_its_code_and_the_stored_mission_survives(
    item: dict,
    result: int,  # type: ignore[type-arg]
) -> None:
    server, _ = _server()
    _upload(server, [_item(0), _item(1)])
    before = server.items()
    _only(server.handle(_count(3)), "MISSION_REQUEST_INT")
    server.handle(_item(0))
    ack = _only(server.handle(_item(1, **item)), "MISSION_ACK")
    assert ack.type == result
    assert server.items() == before
    # The upload is abandoned: a further item is unexpected.
    assert _only(server.handle(_item(2)), "MISSION_ACK").type == mav.MAV_MISSION_ERROR


def test_out_of_sequence_item_gets_invalid_sequence_and_the_upload_goes_on() -> None:
    server, _ = _server()
    _only(server.handle(_count(2)), "MISSION_REQUEST_INT")
    assert _only(server.handle(_item(1)), "MISSION_ACK").type == mav.MAV_MISSION_INVALID_SEQUENCE
    assert _only(server.handle(_item(0)), "MISSION_REQUEST_INT").seq == 1
    assert _only(server.handle(_item(1)), "MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED
    assert len(server.items()) == 2


def test_ardupilot_refuses_copies_and_acknowledges_an_upload_once() -> None:
    server, clock = _server()
    server.handle(_count(2))
    assert _only(server.handle(_item(0)), "MISSION_REQUEST_INT").seq == 1
    # A copy of the item just stored (the answer to a repeated request that crossed it):
    # MissionItemProtocol::handle_mission_item checks seq first; the upload goes on.
    copy = _only(server.handle(_item(0)), "MISSION_ACK")
    assert copy.type == mav.MAV_MISSION_INVALID_SEQUENCE
    assert _only(server.handle(_item(1)), "MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED
    # The final item again (our ACK was lost): no upload in progress, ERROR; never a second ACK.
    assert _only(server.handle(_item(1)), "MISSION_ACK").type == mav.MAV_MISSION_ERROR
    clock.advance(10.0)
    assert server.update() == []
    assert len(server.items()) == 2


def test_ardupilot_lets_the_uploader_restart_with_a_new_count() -> None:
    server, _ = _server()
    server.handle(_count(3))
    server.handle(_item(0))
    assert _only(server.handle(_count(2)), "MISSION_REQUEST_INT").seq == 0
    server.handle(_item(0))
    assert _only(server.handle(_item(1)), "MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED
    assert len(server.items()) == 2


def test_px4_ignores_copies_and_acknowledges_the_final_item_again() -> None:
    server, clock = _server(flavour=Flavour.PX4)
    # Before any item, a repeated count is taken as a lost first request.
    assert _only(server.handle(_count(2)), "MISSION_REQUEST_INT").seq == 0
    assert _only(server.handle(_count(2)), "MISSION_REQUEST_INT").seq == 0
    assert _only(server.handle(_item(0)), "MISSION_REQUEST_INT").seq == 1
    assert server.handle(_item(0)) == []  # a copy: ignored, the request stands
    assert server.handle(_from(_item(1), src=(1, 191))) == []  # not the uploader: ignored
    # Once items have come, a count again is refused as busy and the upload goes on.
    assert _only(server.handle(_count(2)), "MISSION_ACK").type == mav.MAV_MISSION_ERROR
    clock.advance(0.3)
    assert _only(server.update(), "MISSION_REQUEST_INT").seq == 1  # every 0.25 s
    assert _only(server.handle(_item(1)), "MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED
    # The final item again (our ACK was lost): acknowledged again, nothing changes.
    assert _only(server.handle(_item(1)), "MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED
    assert _only(server.handle(_item(0)), "MISSION_ACK").type == mav.MAV_MISSION_ERROR
    assert len(server.items()) == 2


def test_px4_does_not_acknowledge_the_last_item_of_an_abandoned_upload() -> None:
    server, clock = _server(flavour=Flavour.PX4)
    server.handle(_count(3))
    server.handle(_item(0))
    clock.advance(5.1)
    assert _only(server.update(), "MISSION_ACK").type == mav.MAV_MISSION_OPERATION_CANCELLED
    # A late copy of item 0 is not taken for the end of a complete upload (PX4-Autopilot#28738).
    assert _only(server.handle(_item(0)), "MISSION_ACK").type == mav.MAV_MISSION_ERROR
    assert server.items() == ()


def test_px4_counts_an_ignored_copy_from_the_uploader_as_a_sign_of_life() -> None:
    server, clock = _server(flavour=Flavour.PX4)
    server.handle(_count(3))
    server.handle(_item(0))
    clock.advance(4.0)
    assert server.handle(_item(0)) == []
    clock.advance(4.0)  # 8 s since item 0, 4 s since its copy: inside PX4's 5 s
    assert all(r.message.get_type() == "MISSION_REQUEST_INT" for r in server.update())
    clock.advance(1.1)
    assert _only(server.update(), "MISSION_ACK").type == mav.MAV_MISSION_OPERATION_CANCELLED


def test_px4_answers_a_second_uploader_with_error() -> None:
    server, _ = _server(flavour=Flavour.PX4)
    server.handle(_count(2))
    other = _from(mav.MAVLink_mission_count_message(1, 1, 2, 0), src=(1, 191))
    assert _only(server.handle(other), "MISSION_ACK").type == mav.MAV_MISSION_ERROR


def test_count_over_capacity_is_no_space_per_plan_type() -> None:
    server, _ = _server(capacity=10)
    assert _only(server.handle(_count(11)), "MISSION_ACK").type == mav.MAV_MISSION_NO_SPACE
    assert _only(server.handle(_count(10)), "MISSION_REQUEST_INT").seq == 0
    ack = _only(server.handle(_count(4, mission_type=2)), "MISSION_ACK")
    assert ack.type == mav.MAV_MISSION_NO_SPACE and ack.mission_type == 2


def test_second_uploader_is_denied_while_one_is_in_progress() -> None:
    server, _ = _server()
    server.handle(_count(2))
    other = _from(mav.MAVLink_mission_count_message(1, 1, 2, 0), src=(1, 191))
    assert _only(server.handle(other), "MISSION_ACK").type == mav.MAV_MISSION_DENIED


def test_request_is_repeated_then_the_upload_is_cancelled_on_the_link_clock() -> None:
    server, clock = _server()
    server.handle(_count(3))
    server.handle(_item(0))
    clock.advance(0.5)
    assert server.update() == []
    clock.advance(0.6)  # 1.1 s without an item: ArduPilot repeats the request every 1 s
    again = _only(server.update(), "MISSION_REQUEST_INT")
    assert again.seq == 1
    clock.advance(7.5)  # 8.1 s since the last item
    ack = _only(server.update(), "MISSION_ACK")
    assert ack.type == mav.MAV_MISSION_OPERATION_CANCELLED and server.items() == ()


def test_fence_and_rally_are_stored_apart_and_clear_all_clears_one_type() -> None:
    server, _ = _server()
    _upload(server, [_item(0)])
    fence = [
        _item(i, command=mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, mission_type=1)
        for i in range(3)
    ]
    assert _upload(server, fence).type == mav.MAV_MISSION_ACCEPTED
    rally = [_item(0, command=mav.MAV_CMD_NAV_RALLY_POINT, mission_type=2)]
    assert _upload(server, rally).type == mav.MAV_MISSION_ACCEPTED
    assert [len(server.items(t)) for t in (0, 1, 2)] == [1, 3, 1]
    clear = _from(mav.MAVLink_mission_clear_all_message(1, 1, 1))
    assert _only(server.handle(clear), "MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED
    assert [len(server.items(t)) for t in (0, 1, 2)] == [1, 0, 1]


def test_download_of_a_missing_item_is_invalid_sequence() -> None:
    server, _ = _server()
    request = _from(mav.MAVLink_mission_request_int_message(1, 1, 0, 0))
    assert _only(server.handle(request), "MISSION_ACK").type == mav.MAV_MISSION_INVALID_SEQUENCE


# --- parameters ----------------------------------------------------------------------------------


def test_px4_integer_parameters_travel_bytewise_and_ardupilot_cast() -> None:
    px4 = ParamServer(Flavour.PX4)
    raw = struct.unpack("<f", struct.pack("<i", 2))[0]
    echo = _only(
        px4.handle(
            _from(
                mav.MAVLink_param_set_message(1, 1, b"NAV_DLL_ACT", raw, mav.MAV_PARAM_TYPE_INT32)
            )
        ),
        "PARAM_VALUE",
    )
    assert px4.get("NAV_DLL_ACT") == 2.0 and echo.param_value == raw
    ap = ParamServer(Flavour.ARDUPILOT)
    echo = _only(
        ap.handle(
            _from(
                mav.MAVLink_param_set_message(1, 1, b"FS_GCS_ENABLE", 1.0, mav.MAV_PARAM_TYPE_INT8)
            )
        ),
        "PARAM_VALUE",
    )
    assert echo.param_value == 1.0 and ap.get("FS_GCS_ENABLE") == 1.0


def test_refused_parameter_set_echoes_the_old_value_with_a_reason() -> None:
    ap = ParamServer(Flavour.ARDUPILOT)
    replies = ap.handle(
        _from(mav.MAVLink_param_set_message(1, 1, b"WP_RADIUS", 1e6, mav.MAV_PARAM_TYPE_REAL32))
    )
    kinds = [r.message.get_type() for r in replies]
    assert kinds == ["STATUSTEXT", "PARAM_VALUE"] and replies[1].message.param_value == 2.0
    unknown = ap.handle(
        _from(mav.MAVLink_param_set_message(1, 1, b"NO_SUCH", 1.0, mav.MAV_PARAM_TYPE_REAL32))
    )
    assert b"NO_SUCH" in _only(unknown, "STATUSTEXT").text.encode()
