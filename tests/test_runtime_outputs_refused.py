"""An autopilot that refuses the output commands: the companion says so and stops on the fault.

ArduPilot answers MAV_CMD_DO_SET_SERVO on an output that has a function (a Cube set up with
SERVO1_FUNCTION 73 instead of 0) with MAV_RESULT_FAILED. The runtime (the rig of
test_runtime_loop: a real pymavlink autopilot peer on UDP, simulated time) must count that as a
failing motor command, tell the GCS, and stop the wheels on the drive fault, as it would for a
RoboClaw that stopped answering; an accepted command clears the failure.
"""

from __future__ import annotations

import time
from pathlib import Path

from test_runtime_loop import Rig, _start_mission

from companion.runtime.behaviour import Activity

MAV_CMD_DO_SET_SERVO = 183
MAV_RESULT_ACCEPTED, MAV_RESULT_FAILED = 0, 4


def _servo_commands(rig: Rig) -> int:
    rig.ap.drain()
    new, rig.ap.cursor = rig.ap.seen[rig.ap.cursor :], len(rig.ap.seen)
    return sum(
        1 for m in new if m.get_type() == "COMMAND_LONG" and m.command == MAV_CMD_DO_SET_SERVO
    )


def _texts(rig: Rig) -> list[str]:
    time.sleep(0.02)
    rig.ap.drain()
    return [m.text for m in rig.ap.seen if m.get_type() == "STATUSTEXT"]


def test_refused_output_commands_are_a_drive_fault(tmp_path: Path) -> None:
    rig = Rig(tmp_path)
    try:
        rig.registry.set("CP_AO_METHOD", "do_set_servo")
        _start_mission(rig, tmp_path / "m.waypoints", [(20.0, 0.0)])
        assert rig.runtime.activity is Activity.MISSION
        assert _servo_commands(rig) > 0  # the wheels are driven through DO_SET_SERVO
        assert not rig.runtime.motors.command_failing

        rig.ap.mav.command_ack_send(MAV_CMD_DO_SET_SERVO, MAV_RESULT_FAILED)
        rig.tick()
        assert rig.runtime.motors.command_failing
        assert "motors: outputs refused: MAV_RESULT_FAILED" in _texts(rig)
        limit = rig.runtime.companion.drive_fault.max_failing_ticks
        for _ in range(limit + 1):
            rig.tick()
        assert rig.runtime.activity is Activity.DRIVE_FAULT
        assert all(d == 0.0 for d in rig.runtime.last_duties.values())

        rig.ap.mav.command_ack_send(MAV_CMD_DO_SET_SERVO, MAV_RESULT_ACCEPTED)
        rig.tick()
        rig.tick()
        assert not rig.runtime.motors.command_failing
        assert "motors: commands ok" in _texts(rig)
    finally:
        rig.close()


def test_acknowledgements_of_other_commands_are_not_refusals(tmp_path: Path) -> None:
    rig = Rig(tmp_path)
    try:
        rig.registry.set("CP_AO_METHOD", "do_set_servo")
        _start_mission(rig, tmp_path / "m.waypoints", [(20.0, 0.0)])
        rig.ap.mav.command_ack_send(400, MAV_RESULT_FAILED)  # an arming refusal, not ours
        rig.tick()
        rig.tick()
        assert not rig.runtime.motors.command_failing
        assert rig.runtime.activity is Activity.MISSION
    finally:
        rig.close()
