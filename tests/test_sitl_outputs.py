"""The emulated ArduPilot's outputs as the firmware drives them: each output's PWM follows its
SERVOn_FUNCTION, DO_SET_SERVO is refused on an output with a function, RC override passes
through to RCINn outputs in every mode and times out; PX4's actuator set as before."""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav
from test_sitl_commands import GCS, HOME, _from

from companion.clock import ManualClock
from companion.params import load_named
from companion.params.schema import ParamError, defaults
from sitl_bridge.mavlink.autopilot import Autopilot, SensorHealth
from sitl_bridge.mavlink.config import ArduPilotOutputParams, BridgeParams
from sitl_bridge.mavlink.modes import Flavour, Role, mode_for_role
from sitl_bridge.mavlink.streams import Scheduler

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))
COMPANION = (1, 191)
HEALTHY = SensorHealth(gps_fix_type=3, battery_remaining_frac=1.0)
IGNORE = 65535


def _autopilot(**outputs: int) -> Autopilot:
    params = dataclasses.replace(
        defaults(BridgeParams),
        outputs=dataclasses.replace(defaults(ArduPilotOutputParams), **outputs),
    )
    return Autopilot(Flavour.ARDUPILOT, params, HOME, ManualClock())


def _set_servo(
    ap: Autopilot, output: float, pwm: float, src: tuple[int, int] = GCS
) -> tuple[int, list[str]]:
    """DO_SET_SERVO as a COMMAND_LONG: (MAV_RESULT, STATUSTEXTs)."""
    msg = _from(mav.MAVLink_command_long_message(1, 1, 183, 0, output, pwm, 0, 0, 0, 0, 0), src)
    replies = [r.message for r in ap.handle(msg, Scheduler({}))]
    acks = [m.result for m in replies if m.get_type() == "COMMAND_ACK"]
    assert len(acks) == 1
    return acks[0], [m.text for m in replies if m.get_type() == "STATUSTEXT"]


def _override(ap: Autopilot, src: tuple[int, int], **channels: int) -> None:
    values = [channels.get(f"chan{n}", IGNORE) for n in range(1, 9)]
    ap.handle(_from(mav.MAVLink_rc_channels_override_message(1, 1, *values), src), Scheduler({}))


def _upload_two_waypoints(ap: Autopilot) -> None:
    """Home and one waypoint through the mission protocol, as a ground station stores them."""
    ap.handle(_from(mav.MAVLink_mission_count_message(1, 1, 2, 0)), Scheduler({}))
    for seq in (0, 1):
        item = mav.MAVLink_mission_item_int_message(
            1, 1, seq, 6, 16, 0, 1, 0, 0, 0, 0, 508660000 + seq * 100, 206280000, 0.0, 0
        )
        ap.handle(_from(item), Scheduler({}))
    assert len(ap.missions.items()) == 2


def _tick(ap: Autopilot, t_s: float) -> None:
    ap.update(t_s, HEALTHY)


def test_set_servo_is_refused_on_a_throttle_left_output_with_the_firmware_answer() -> None:
    ap = _autopilot()  # the standard skid-steer rover: SERVO1 73, SERVO3 74
    ap.arm()
    assert ap.params.get("SERVO1_FUNCTION") == 73
    result, texts = _set_servo(ap, 1, 1750)
    assert result == mav.MAV_RESULT_FAILED
    assert texts == ["ServoRelayEvent: Channel 1 is already in use"]
    assert _set_servo(ap, 3, 1250)[0] == mav.MAV_RESULT_FAILED
    assert ap.outputs().left is None and ap.outputs().right is None  # nothing drives them
    assert ap.output_pwm_us()[0] == 0  # armed, not MANUAL: the mixer drives nothing here
    assert _set_servo(ap, 17, 1500)[0] == mav.MAV_RESULT_FAILED  # no such output
    assert _set_servo(ap, 0, 1500)[0] == mav.MAV_RESULT_FAILED


def test_set_servo_drives_an_output_with_no_function_armed_or_not() -> None:
    ap = _autopilot(left_function=0, right_function=0)
    assert _set_servo(ap, 1, 1750) == (mav.MAV_RESULT_ACCEPTED, [])
    assert ap.outputs().left == 0.5  # the firmware holds the value disarmed too
    ap.arm()
    assert _set_servo(ap, 3, 1250)[0] == mav.MAV_RESULT_ACCEPTED
    assert (ap.outputs().left, ap.outputs().right) == (0.5, -0.5)
    ap.disarm()
    assert (ap.outputs().left, ap.outputs().right) == (0.5, -0.5)
    assert ap.output_pwm_us()[:4] == [1750, 0, 1250, 0]
    # A function set by the ground station at run time counts at once.
    set_function = mav.MAVLink_param_set_message(1, 1, b"SERVO3_FUNCTION", 74.0, 4)
    ap.handle(_from(set_function), Scheduler({}))
    assert ap.params.get("SERVO3_FUNCTION") == 74
    assert _set_servo(ap, 3, 1600)[0] == mav.MAV_RESULT_FAILED


def test_rc_override_drives_rcin_outputs_in_auto_and_times_out() -> None:
    ap = _autopilot(left_function=51, right_function=53, gcs_sysid=COMPANION[0])
    _upload_two_waypoints(ap)
    ap.arm()
    assert ap.set_mode(mode_for_role(Flavour.ARDUPILOT, Role.AUTO)) is None
    _tick(ap, 1.0)
    _override(ap, COMPANION, chan1=1700, chan3=1400)
    assert (ap.outputs().left, ap.outputs().right) == pytest.approx((0.4, -0.2))
    assert ap.output_pwm_us()[:3] == [1700, 0, 1400]
    # Channel 3 refreshed at 3.5 s, channel 1 not: RC_OVERRIDE_TIME (3 s) ends each on its own.
    _tick(ap, 3.5)
    _override(ap, COMPANION, chan3=1450)
    _tick(ap, 3.99)
    assert (ap.outputs().left, ap.outputs().right) == pytest.approx((0.4, -0.1))
    _tick(ap, 4.0)
    assert ap.outputs().left is None and ap.outputs().right == pytest.approx(-0.1)
    _tick(ap, 6.6)
    assert ap.outputs() == type(ap.outputs())(None, None)
    assert ap.rc_override_us == {}


def test_rc_override_passes_through_in_hold_and_disarmed_but_only_from_sysid_mygcs() -> None:
    ap = _autopilot(left_function=51, right_function=53, gcs_sysid=COMPANION[0])
    _override(ap, GCS, chan1=1900, chan3=1900)  # not SYSID_MYGCS: dropped, as the firmware does
    assert ap.rc_override_us == {}
    _override(ap, COMPANION, chan1=1600, chan3=1600)
    assert ap.mode.role is Role.HOLD and not ap.armed
    assert (ap.outputs().left, ap.outputs().right) == pytest.approx((0.2, 0.2))
    _override(ap, COMPANION, chan1=0)  # 0 on channels 1-8 releases the channel
    assert ap.outputs().left is None and ap.outputs().right == pytest.approx(0.2)


def test_rc_override_time_zero_disables_and_negative_never_expires() -> None:
    ap = _autopilot(left_function=51, right_function=53, gcs_sysid=COMPANION[0])
    _override(ap, COMPANION, chan1=1600)
    set_time = mav.MAVLink_param_set_message(1, 1, b"RC_OVERRIDE_TIME", -1.0, 9)
    ap.handle(_from(set_time), Scheduler({}))
    _tick(ap, 1000.0)
    assert ap.outputs().left == pytest.approx(0.2)
    ap.handle(
        _from(mav.MAVLink_param_set_message(1, 1, b"RC_OVERRIDE_TIME", 0.0, 9)), Scheduler({})
    )
    _tick(ap, 1000.02)
    assert ap.outputs().left is None


def test_manual_mixes_rc1_and_rc3_on_the_throttle_outputs_only_while_armed() -> None:
    ap = _autopilot()
    ap.set_mode(mode_for_role(Flavour.ARDUPILOT, Role.MANUAL))
    _override(ap, GCS, chan1=1600, chan3=1700)
    assert ap.outputs().left is None  # disarmed: the mixer holds trim
    assert ap.output_pwm_us()[:3] == [1500, 0, 1500]
    ap.arm()
    out = ap.outputs()
    assert out.left == pytest.approx(0.6) and out.right == pytest.approx(0.2)
    ap.set_mode(mode_for_role(Flavour.ARDUPILOT, Role.HOLD))
    assert ap.outputs().left is None  # no navigation of its own: HOLD drives nothing here


def test_set_servo_on_a_passthrough_output_holds_until_the_rc_input_moves() -> None:
    ap = _autopilot(left_function=51, right_function=53, gcs_sysid=COMPANION[0])
    _override(ap, COMPANION, chan1=1600)
    assert _set_servo(ap, 1, 1800)[0] == mav.MAV_RESULT_ACCEPTED
    _tick(ap, 0.02)
    assert ap.output_pwm_us()[0] == 1800
    _override(ap, COMPANION, chan1=1550)
    _tick(ap, 0.04)
    assert ap.output_pwm_us()[0] == 1550


def test_wheel_outputs_follow_the_wiring_and_must_differ() -> None:
    ap = _autopilot(left_output=5, right_output=6, left_function=0, right_function=0)
    assert ap.params.get("SERVO5_FUNCTION") == 0 and ap.params.get("SERVO1_FUNCTION") == 73
    assert _set_servo(ap, 5, 2000)[0] == mav.MAV_RESULT_ACCEPTED
    assert ap.outputs().left == 1.0 and ap.outputs().right is None
    with pytest.raises(ParamError, match="must differ"):
        dataclasses.replace(defaults(ArduPilotOutputParams), left_output=2, right_output=2)


def test_px4_actuator_set_is_unchanged_and_set_servo_unsupported() -> None:
    ap = Autopilot(Flavour.PX4, defaults(BridgeParams), HOME, ManualClock())
    assert _set_servo(ap, 1, 1700)[0] == mav.MAV_RESULT_UNSUPPORTED
    nan = math.nan
    command = mav.MAVLink_command_long_message(1, 1, 187, 0, 0.4, -0.4, nan, nan, nan, nan, 0)
    ap.handle(_from(command), Scheduler({}))
    assert ap.outputs().left is None  # disarmed
    ap.arm()
    ap.handle(_from(command), Scheduler({}))
    assert (ap.outputs().left, ap.outputs().right) == pytest.approx((0.4, -0.4))
    assert ap.output_pwm_us()[:3] == [1700, 0, 1300]
    ap.disarm()
    assert ap.outputs().left is None and ap.output_pwm_us()[0] == 1500


def _prepared_outputs(tmp: Path, *overrides: str, actuators: str = "autopilot-outputs") -> Any:
    from sitl_setup import RunOptions, prepare_params  # tools/

    opts = RunOptions(REPO / "missions" / "thesis_goal.plan", actuators=actuators)
    prepare_params(dataclasses.replace(opts, overrides=overrides), tmp / "params")
    return load_named("sim/bridge.yaml", BridgeParams, tmp / "params").outputs


def test_sitl_setup_wires_the_autopilot_for_the_companion_method(tmp_path: Path) -> None:
    rc = _prepared_outputs(tmp_path / "rc")
    assert (rc.left_output, rc.right_output, rc.left_function, rc.right_function) == (1, 3, 51, 53)
    assert rc.gcs_sysid == 1  # the companion's system id (tuning/companion.yaml link)
    servo = _prepared_outputs(
        tmp_path / "servo",
        "tuning/companion.yaml:autopilot_outputs.method=do_set_servo",
        "tuning/companion.yaml:autopilot_outputs.left_servo=5",
    )
    assert (servo.left_output, servo.right_output) == (5, 3)
    assert (servo.left_function, servo.right_function, servo.gcs_sysid) == (0, 0, 255)
    assert _prepared_outputs(tmp_path / "roboclaw", actuators="roboclaw") == defaults(
        ArduPilotOutputParams
    )  # the standard skid-steer rover
    by_hand = _prepared_outputs(tmp_path / "hand", "sim/bridge.yaml:outputs.left_function=0")
    assert (by_hand.left_function, by_hand.right_function) == (0, 74)
