"""The emulated autopilot without sockets: modes as the clients decode them, commands and their
results, the outputs that drive the wheels, the GCS failsafe."""

from __future__ import annotations

import math
import os

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav

from companion.clock import ManualClock
from companion.frames import GeoPoint
from companion.params.schema import defaults
from sitl_bridge.mavlink.autopilot import Autopilot, SensorHealth
from sitl_bridge.mavlink.config import BridgeParams
from sitl_bridge.mavlink.modes import Flavour, Role, mode_by_name, mode_for_role, modes
from sitl_bridge.mavlink.streams import Scheduler

GCS = (255, 190)
HOME = GeoPoint(50.866, 20.628, 260.0)


def _from(msg: mav.MAVLink_message, src: tuple[int, int] = GCS) -> mav.MAVLink_message:
    """Pack and parse `msg` as sent by `src`, as the bridge receives it."""
    sender = mav.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    return mav.MAVLink(None).parse_char(msg.pack(sender))


# --- modes and commands ----------------------------------------------------------------------


@pytest.mark.parametrize("flavour", list(Flavour))
def test_every_mode_decodes_to_its_name_in_pymavlink(flavour: Flavour) -> None:
    for mode in modes(flavour):
        hb = mav.MAVLink_heartbeat_message(
            mav.MAV_TYPE_GROUND_ROVER,
            flavour.mav_autopilot,
            mode.base_flags,
            mode.custom_mode,
            3,
            3,
        )
        name = mavutil.mode_string_v10(hb)
        expected = mode.name.split(".")[-1] if flavour is Flavour.PX4 else mode.name
        if mode.name == "AUTO.READY":
            expected = "UNKNOWN"  # pymavlink has no name for PX4's READY sub-mode
        assert name == expected


def _autopilot(flavour: Flavour) -> Autopilot:
    return Autopilot(flavour, defaults(BridgeParams), HOME, ManualClock())


def _command(command: int, *params: float) -> mav.MAVLink_message:
    p = list(params) + [0.0] * (7 - len(params))
    return _from(mav.MAVLink_command_long_message(1, 1, command, 0, *p))


def _result(ap: Autopilot, msg: mav.MAVLink_message) -> int:
    acks = [
        r.message for r in ap.handle(msg, Scheduler({})) if r.message.get_type() == "COMMAND_ACK"
    ]
    assert len(acks) == 1
    return int(acks[0].result)


@pytest.mark.parametrize("flavour", list(Flavour))
def test_unknown_command_is_unsupported_and_prearm_can_deny(flavour: Flavour) -> None:
    ap = _autopilot(flavour)
    assert _result(ap, _command(31999)) == mav.MAV_RESULT_UNSUPPORTED
    if flavour is Flavour.PX4:
        ap.params._values["COM_ARM_WO_GPS"] = 0.0  # require GPS, as a PX4 rover setup does
    ap.update(0.0, SensorHealth(gps_fix_type=1, battery_remaining_frac=1.0))
    denied = mav.MAV_RESULT_FAILED if flavour is Flavour.ARDUPILOT else mav.MAV_RESULT_DENIED
    assert _result(ap, _command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)) == denied
    assert not ap.armed
    ap.update(0.02, SensorHealth(gps_fix_type=3, battery_remaining_frac=1.0))
    assert _result(ap, _command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)) == mav.MAV_RESULT_ACCEPTED
    assert ap.armed


def test_auto_without_a_mission_is_refused() -> None:
    ap = _autopilot(Flavour.ARDUPILOT)
    auto = mode_by_name(Flavour.ARDUPILOT, "AUTO")
    result = _result(ap, _command(mav.MAV_CMD_DO_SET_MODE, 1.0, float(auto.custom_mode)))
    assert result == mav.MAV_RESULT_FAILED and ap.mode.role is Role.HOLD


def test_px4_set_actuator_leaves_nan_channels_alone() -> None:
    ap = _autopilot(Flavour.PX4)
    ap.arm()
    nan = math.nan
    assert (
        _result(ap, _command(mav.MAV_CMD_DO_SET_ACTUATOR, 0.3, -0.3, nan, nan, nan, nan, 0.0)) == 0
    )
    assert (
        _result(ap, _command(mav.MAV_CMD_DO_SET_ACTUATOR, nan, 0.1, nan, nan, nan, nan, 0.0)) == 0
    )
    assert (ap.outputs().left, ap.outputs().right) == pytest.approx((0.3, 0.1))  # float32
    assert _result(ap, _command(mav.MAV_CMD_DO_SET_ACTUATOR, 2.0)) == mav.MAV_RESULT_DENIED


def test_guided_target_from_reposition_and_position_target() -> None:
    ap = _autopilot(Flavour.ARDUPILOT)
    target = _from(
        mav.MAVLink_set_position_target_global_int_message(
            0,
            1,
            1,
            mav.MAV_FRAME_GLOBAL_INT,
            0b0000_1111_1111_1000,
            508670000,
            206290000,
            260.0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
        )
    )
    ap.handle(target, Scheduler({}))
    assert ap.guided_target is None  # ignored outside GUIDED
    reposition = _from(
        mav.MAVLink_command_int_message(
            1,
            1,
            mav.MAV_FRAME_GLOBAL_INT,
            mav.MAV_CMD_DO_REPOSITION,
            0,
            0,
            -1.0,
            float(mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE),
            0,
            0,
            508665000,
            206285000,
            260.0,
        )
    )
    assert _result(ap, reposition) == mav.MAV_RESULT_ACCEPTED
    assert ap.mode.name == "GUIDED" and ap.guided_target is not None
    assert (ap.guided_target.lat_deg, ap.guided_target.lon_deg) == pytest.approx((50.8665, 20.6285))
    ap.handle(target, Scheduler({}))
    assert (ap.guided_target.lat_deg, ap.guided_target.lon_deg) == pytest.approx((50.867, 20.629))
    assert ap.status().guided_target == ap.guided_target


def test_gcs_heartbeat_loss_puts_an_armed_rover_in_hold() -> None:
    link_clock = ManualClock()
    ap = Autopilot(Flavour.ARDUPILOT, defaults(BridgeParams), HOME, link_clock)
    ap.params._values["FS_GCS_ENABLE"] = 1.0
    ap.set_mode(mode_for_role(Flavour.ARDUPILOT, Role.MANUAL))
    ap.arm()
    gcs_hb = _from(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, 8, 0, 0, 0, 3))
    ap.observe(gcs_hb, from_gcs=True)
    link_clock.advance(1.4)
    assert ap.update(1.4, ap.health) == [] and ap.mode.role is Role.MANUAL
    link_clock.advance(0.2)  # FS_TIMEOUT 1.5 s
    texts = [r.message.text for r in ap.update(1.6, ap.health)]
    assert ap.gcs_failsafe and ap.mode.name == "HOLD" and any("GCS" in t for t in texts)
