"""Flavour and mode decoding against the autopilots' published numbers (SPEC §13)."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from companion.link.modes import (
    Flavour,
    Mode,
    ModeError,
    custom_mode_for,
    decode_mode,
    flavour_from_autopilot,
)
from sitl_bridge.drone import modes as drone_modes
from sitl_bridge.mavlink import modes as bridge_modes
from sitl_bridge.mavlink.modes import Flavour as BridgeFlavour


def test_flavour_from_heartbeat_autopilot_field() -> None:
    assert flavour_from_autopilot(3) is Flavour.ARDUPILOT
    assert flavour_from_autopilot(12) is Flavour.PX4
    assert flavour_from_autopilot(0) is Flavour.GENERIC


@pytest.mark.parametrize(
    ("custom", "mode", "name"),
    [
        (0, Mode.MANUAL, "MANUAL"),
        (4, Mode.HOLD, "HOLD"),
        (10, Mode.AUTO, "AUTO"),
        (11, Mode.RTL, "RTL"),
        (12, Mode.RTL, "SMART_RTL"),
        (15, Mode.GUIDED, "GUIDED"),
        (16, Mode.OTHER, "INITIALISING"),
        (99, Mode.OTHER, "MODE99"),
    ],
)
def test_ardupilot_rover_modes(custom: int, mode: Mode, name: str) -> None:
    decoded = decode_mode(Flavour.ARDUPILOT, custom)
    assert (decoded.mode, decoded.name) == (mode, name)


@pytest.mark.parametrize(
    ("main", "sub", "mode", "name"),
    [
        (4, 4, Mode.AUTO, "AUTO.MISSION"),
        (4, 5, Mode.RTL, "AUTO.RTL"),
        (4, 3, Mode.HOLD, "AUTO.LOITER"),
        (6, 0, Mode.GUIDED, "OFFBOARD"),
        (3, 0, Mode.MANUAL, "POSCTL"),
        (1, 0, Mode.MANUAL, "MANUAL"),
    ],
)
def test_px4_modes(main: int, sub: int, mode: Mode, name: str) -> None:
    decoded = decode_mode(Flavour.PX4, main << 16 | sub << 24)
    assert (decoded.mode, decoded.name) == (mode, name)


@pytest.mark.parametrize("flavour", [Flavour.ARDUPILOT, Flavour.PX4])
@pytest.mark.parametrize("mode", [Mode.HOLD, Mode.AUTO, Mode.RTL, Mode.GUIDED, Mode.MANUAL])
def test_custom_mode_round_trip(flavour: Flavour, mode: Mode) -> None:
    assert decode_mode(flavour, custom_mode_for(flavour, mode)).mode is mode


def test_unknown_mode_request_is_a_typed_error() -> None:
    with pytest.raises(ModeError, match="generic"):
        custom_mode_for(Flavour.GENERIC, Mode.AUTO)


# --- the bridge's tables (rover and drone share their lookups) --------------------------------


@pytest.mark.parametrize("flavour", list(BridgeFlavour))
def test_the_companion_decodes_every_rover_mode_the_bridge_reports(flavour: BridgeFlavour) -> None:
    companion_flavour = Flavour.ARDUPILOT if flavour is BridgeFlavour.ARDUPILOT else Flavour.PX4
    for mode in bridge_modes.modes(flavour):
        assert bridge_modes.mode_by_custom(flavour, mode.custom_mode) == mode
        assert bridge_modes.mode_by_name(flavour, mode.name.lower()) == mode
        assert decode_mode(companion_flavour, mode.custom_mode).name == mode.name


@pytest.mark.parametrize(
    ("by_custom", "owner"),
    [(bridge_modes.mode_by_custom, "px4"), (drone_modes.copter_mode_by_custom, "px4 copter")],
)
def test_px4_auto_without_sub_mode_reads_as_loiter_for_rover_and_drone(
    by_custom: Callable[[BridgeFlavour, int], bridge_modes.TableMode], owner: str
) -> None:
    auto = bridge_modes.px4_custom_mode(4)
    assert by_custom(BridgeFlavour.PX4, auto).name == "AUTO.LOITER"
    with pytest.raises(bridge_modes.ModeError, match=f"^{owner} has no custom_mode"):
        by_custom(BridgeFlavour.PX4, bridge_modes.px4_custom_mode(9))


def test_copter_tables_find_by_name_and_role_and_refuse_unknown_names() -> None:
    for flavour in BridgeFlavour:
        for mode in drone_modes.copter_modes(flavour):
            assert drone_modes.copter_mode_by_name(flavour, mode.name) == mode
            assert drone_modes.copter_mode_by_custom(flavour, mode.custom_mode) == mode
    land = drone_modes.copter_mode_for_role(BridgeFlavour.ARDUPILOT, drone_modes.CopterRole.LAND)
    assert (land.name, land.custom_mode) == ("LAND", 9)
    with pytest.raises(bridge_modes.ModeError, match="ardupilot copter has no mode 'HOLD'"):
        drone_modes.copter_mode_by_name(BridgeFlavour.ARDUPILOT, "HOLD")
