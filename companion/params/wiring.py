"""The wiring description (`params/wiring.yaml`): which serial port and channel drives what.

Read by the companion (to open its ports and address its motors) and by the SITL bridge (to
emulate the same units on pseudo-terminals). Layout of the file:

    ports:          name -> {device: /dev/..., baud: 115200}
    actuators:      wheel_N / leg_N -> {port, address 0x80-0x87, channel M1|M2, direction ±1}
                    (legs also alpha_at_zero_deg: the hip angle at which the encoder reads 0)
    knee_sensors:   {port, address, adc_max_counts, knees: {knee_N: {input, counts_at_zero,
                     counts_per_deg}}}
    link:           reply timeout and retries of every packet-serial port
    speed_control:  the units' own velocity PID, as configured on the controllers

N is the thesis wheel number (1 rear-left, 2 front-left, 3 front-right, 4 rear-right). A
direction of -1 means a positive duty on the wire turns the actuator backwards (motor wired
reversed or mirrored leg); it is applied to duty, encoder counts and speeds alike, so the rest
of the code always speaks the actuator's own positive sense.

A quadrature encoder counts from wherever it was when the controller powered up, so a hip's
absolute angle needs a reference: at start-up the rover homes each hip against its mechanical
stop and resets the encoders there (deploy/README.md, "Homing the hips"); `alpha_at_zero_deg`
is the hip angle α of that stop, measured once on the assembled rover. Then α = α₀ + counts /
(counts per rad), the same on the rover, in the companion and in the SITL bridge's emulated
encoders (`encoder_angle_rad`, `encoder_counts`). `--ports-file PATH` (JSON
`{"ports": {name: device}}`, written by the bridge with its pty paths) overrides device paths.

Ports and actuators are names and strings the numeric schema does not describe, so they are
checked here, with errors in the loader's style (file, key, value, what is allowed); the
numeric sections use the schema and `from_mapping`. The data types and the encoder
conversions are in `companion.params.wiring_types`, re-exported here.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from companion.geometry import Wheel
from companion.params import params_dir
from companion.params.loader import from_mapping
from companion.params.schema import ParamError
from companion.params.wiring_types import (
    ALL_ACTUATORS,
    BAUD_RATES,
    Actuator,
    ActuatorKind,
    ActuatorWiring,
    Channel,
    KneeInput,
    KneeSensorWiring,
    LinkParams,
    PortWiring,
    SpeedControlParams,
    WiringParams,
    counts_per_rad,
    encoder_angle_rad,
    encoder_counts,
)

__all__ = [
    "ALL_ACTUATORS",
    "BAUD_RATES",
    "Actuator",
    "ActuatorKind",
    "ActuatorWiring",
    "Channel",
    "KneeInput",
    "KneeSensorWiring",
    "LinkParams",
    "PortWiring",
    "SpeedControlParams",
    "WiringParams",
    "counts_per_rad",
    "encoder_angle_rad",
    "encoder_counts",
    "load_wiring",
    "read_ports_file",
]

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


def _mapping(value: Any, source: str, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ParamError(f"{source}: {where} must be a mapping, got {value!r}")
    return value


def _only_keys(data: Mapping[str, Any], allowed: tuple[str, ...], source: str, where: str) -> None:
    for key in data:
        if key not in allowed:
            raise ParamError(
                f"{source}: unknown key {where}.{key}; allowed here: {', '.join(allowed)}"
            )
    for key in allowed:
        if key not in data:
            raise ParamError(f"{source}: {where}.{key} is missing")


def _int_in(value: Any, lo: int, hi: int, source: str, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ParamError(f"{source}: {where} = {value!r} is not a whole number in [{lo}, {hi}]")
    return value


def _parse_port(name: str, data: Any, source: str) -> PortWiring:
    where = f"ports.{name}"
    if not _NAME.match(name):
        raise ParamError(f"{source}: port name {name!r} must be lower_case_with_underscores")
    entry = _mapping(data, source, where)
    _only_keys(entry, ("device", "baud"), source, where)
    device = entry["device"]
    if not isinstance(device, str) or not device:
        raise ParamError(f"{source}: {where}.device = {device!r} is not a device path")
    baud = entry["baud"]
    if baud not in BAUD_RATES or isinstance(baud, bool):
        allowed = ", ".join(str(b) for b in BAUD_RATES)
        raise ParamError(f"{source}: {where}.baud = {baud!r} is not one of {allowed}")
    return PortWiring(device=device, baud=int(baud))


def _parse_actuator(
    key: str, data: Any, ports: Mapping[str, PortWiring], source: str
) -> tuple[Actuator, ActuatorWiring]:
    where = f"actuators.{key}"
    try:
        actuator = Actuator.from_key(key)
    except ParamError as exc:
        raise ParamError(f"{source}: {where}: {exc}") from exc
    entry = _mapping(data, source, where)
    keys: tuple[str, ...] = ("port", "address", "channel", "direction")
    if actuator.kind is ActuatorKind.LEG:
        keys += ("alpha_at_zero_deg",)
    _only_keys(entry, keys, source, where)
    if entry["port"] not in ports:
        raise ParamError(
            f"{source}: {where}.port = {entry['port']!r} is not a port of this file; "
            f"ports: {', '.join(sorted(ports))}"
        )
    address = _int_in(entry["address"], 0x80, 0x87, source, f"{where}.address")
    if entry["channel"] not in ("M1", "M2"):
        raise ParamError(f"{source}: {where}.channel = {entry['channel']!r} is not M1 or M2")
    if entry["direction"] not in (1, -1) or isinstance(entry["direction"], bool):
        raise ParamError(f"{source}: {where}.direction = {entry['direction']!r} is not 1 or -1")
    zero_rad = 0.0
    if actuator.kind is ActuatorKind.LEG:
        zero = entry["alpha_at_zero_deg"]
        if isinstance(zero, bool) or not isinstance(zero, int | float) or not -180 <= zero <= 180:
            raise ParamError(
                f"{source}: {where}.alpha_at_zero_deg = {zero!r} is not an angle in [-180, 180] deg"
            )
        zero_rad = math.radians(zero)
    wiring = ActuatorWiring(
        entry["port"], address, Channel(entry["channel"]), entry["direction"], zero_rad
    )
    return actuator, wiring


def _parse_knees(data: Any, ports: Mapping[str, PortWiring], source: str) -> KneeSensorWiring:
    where = "knee_sensors"
    entry = _mapping(data, source, where)
    _only_keys(entry, ("port", "address", "adc_max_counts", "knees"), source, where)
    if entry["port"] not in ports:
        raise ParamError(f"{source}: {where}.port = {entry['port']!r} is not a port of this file")
    address = _int_in(entry["address"], 0x00, 0xFF, source, f"{where}.address")
    adc_max = _int_in(entry["adc_max_counts"], 1, 65535, source, f"{where}.adc_max_counts")
    knees_data = _mapping(entry["knees"], source, f"{where}.knees")
    knees: dict[Wheel, KneeInput] = {}
    for wheel in Wheel:
        key = f"knee_{int(wheel)}"
        kw = f"{where}.knees.{key}"
        if key not in knees_data:
            raise ParamError(f"{source}: {kw} is missing")
        knee = _mapping(knees_data[key], source, kw)
        _only_keys(knee, ("input", "counts_at_zero", "counts_per_deg"), source, kw)
        board_input = _int_in(knee["input"], 0, 3, source, f"{kw}.input")
        zero = knee["counts_at_zero"]
        per_deg = knee["counts_per_deg"]
        for name, value in (("counts_at_zero", zero), ("counts_per_deg", per_deg)):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParamError(f"{source}: {kw}.{name} = {value!r} is not a number")
        if not math.isfinite(per_deg) or abs(per_deg) < 1e-3:
            raise ParamError(f"{source}: {kw}.counts_per_deg = {per_deg!r} must be non-zero")
        knees[wheel] = KneeInput(board_input, float(zero), float(per_deg) * 180.0 / math.pi)
    extra = sorted(set(knees_data) - {f"knee_{int(w)}" for w in Wheel})
    if extra:
        raise ParamError(f"{source}: unknown key {where}.knees.{extra[0]}")
    inputs = [k.input for k in knees.values()]
    if len(set(inputs)) != len(inputs):
        raise ParamError(f"{source}: {where}.knees: two knees share one board input")
    return KneeSensorWiring(entry["port"], address, adc_max, knees)


def _parse(data: Any, source: str) -> WiringParams:
    top = _mapping(data, source, "top level")
    allowed = ("ports", "actuators", "knee_sensors", "link", "speed_control")
    for key in top:
        if key not in allowed:
            raise ParamError(f"{source}: unknown key {key}; allowed here: {', '.join(allowed)}")
    for key in ("ports", "actuators", "knee_sensors"):
        if key not in top:
            raise ParamError(f"{source}: {key} is missing")
    ports_data = _mapping(top["ports"], source, "ports")
    ports = {str(name): _parse_port(str(name), p, source) for name, p in ports_data.items()}
    actuators: dict[Actuator, ActuatorWiring] = {}
    seen: dict[tuple[str, int, Channel], str] = {}
    for key, entry in _mapping(top["actuators"], source, "actuators").items():
        actuator, wiring = _parse_actuator(str(key), entry, ports, source)
        slot = (wiring.port, wiring.address, wiring.channel)
        if slot in seen:
            raise ParamError(
                f"{source}: actuators.{key} and actuators.{seen[slot]} both use "
                f"{wiring.port} 0x{wiring.address:02X} {wiring.channel.value}"
            )
        seen[slot] = str(key)
        actuators[actuator] = wiring
    missing = [a.key for a in ALL_ACTUATORS if a not in actuators]
    if missing:
        raise ParamError(f"{source}: actuators.{missing[0]} is missing")
    knees = _parse_knees(top["knee_sensors"], ports, source)
    if knees.port in {w.port for w in actuators.values()}:
        raise ParamError(f"{source}: knee_sensors.port {knees.port!r} is also a RoboClaw port")
    link = from_mapping(top.get("link", {}), LinkParams, source, "link.")
    speed = from_mapping(top.get("speed_control", {}), SpeedControlParams, source, "speed_control.")
    return WiringParams(ports, actuators, knees, link, speed)


def read_ports_file(path: str | Path) -> dict[str, str]:
    """The `{"ports": {name: device}}` file the bridge writes with its pty paths."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParamError(f"{path}: cannot read ports file: {exc.strerror}") from exc
    except json.JSONDecodeError as exc:
        raise ParamError(f"{path}: not valid JSON: {exc}") from exc
    ports = data.get("ports") if isinstance(data, dict) else None
    if not isinstance(ports, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in ports.items()
    ):
        raise ParamError(f'{path}: expected {{"ports": {{name: device path}}}}')
    return dict(ports)


def load_wiring(
    path: str | Path | None = None, ports_file: str | Path | None = None
) -> WiringParams:
    """Load and check the wiring file (default `params/wiring.yaml`), then apply `ports_file`."""
    if path is None:
        path = params_dir() / "wiring.yaml"
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParamError(f"{path}: cannot read wiring file: {exc.strerror}") from exc
    except yaml.YAMLError as exc:
        raise ParamError(f"{path}: not valid YAML: {exc}") from exc
    wiring = _parse(data, str(path))
    if ports_file is not None:
        try:
            wiring = wiring.with_devices(read_ports_file(ports_file))
        except ParamError as exc:
            raise ParamError(f"{ports_file}: {exc}") from exc
    return wiring
