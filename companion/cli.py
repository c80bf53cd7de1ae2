"""anacleto-companion: the companion process for the Raspberry Pi (and for SITL).

Defaults are the SITL ones, matching the bridge: the bridge sends to UDP 14540, the companion
listens there. On the rover, the deployed config file (deploy/companion.yaml) names the serial
link to the Cube and the RoboClaw ports.
"""

from __future__ import annotations

import argparse
import logging
import sys
import threading
from pathlib import Path
from typing import Any

import yaml

from companion.actuators import BACKENDS, ActuatorError, open_actuators
from companion.clock import Clock, ManualClock, MonotonicClock
from companion.gcs.registry import ParamRegistry
from companion.geometry import Wheel
from companion.link.autopilot import AutopilotLink, LinkError
from companion.link.streams import STATE_SOURCES
from companion.params import ParamError, load_vehicle, params_dir
from companion.params.vehicle import VehicleParams
from companion.params.wiring import Actuator
from companion.runtime.app import Runtime, RuntimeConfig
from companion.runtime.coop_binding import RuntimeCoop, open_coop
from companion.runtime.cores import tuning_sets
from companion.runtime.drive import DrivePipeline
from companion.runtime.ekf_source import EkfSource
from companion.runtime.loops import run_lockstep, run_realtime
from companion.runtime.nav import NavSource
from companion.runtime.pipeline import ControlPipeline, IdlePipeline
from companion.security import SigningKey, SigningKeyError, read_key_file, write_key_file
from companion.stop_signals import stop_on_signals

__all__ = ["build_parser", "main"]

log = logging.getLogger("companion")

DEFAULTS: dict[str, Any] = {
    "autopilot": "udpin:0.0.0.0:14540",
    "baud": 921600,
    "lockstep": False,
    "ports_file": None,
    "params": str(params_dir()),
    "state_source": "ekf",
    "actuators": "roboclaw",
    "log_dir": "logs",
    "state_dir": "state",
    "log_level": "info",
    "signing_key": None,
    "drone_url": None,
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="anacleto-companion",
        description="MAVLink companion for the Anacleto rover (component 191 of the autopilot).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument(
        "--config",
        default=None,
        help="YAML file of these options (keys as the long names, - or _); "
        "options on the command line win",
    )
    p.add_argument(
        "--autopilot",
        default=DEFAULTS["autopilot"],
        help="autopilot link: udpin:/udpout:/tcp:/tcpin:HOST:PORT, or a serial "
        "device such as /dev/serial0 or /dev/serial0:921600",
    )
    p.add_argument(
        "--baud",
        type=int,
        default=DEFAULTS["baud"],
        help="serial baud rate of the autopilot link (TELEM2)",
    )
    p.add_argument(
        "--lockstep",
        action="store_true",
        default=DEFAULTS["lockstep"],
        help="SITL: run one tick per LS_TICK of the bridge, on its simulated clock",
    )
    p.add_argument(
        "--ports-file",
        default=DEFAULTS["ports_file"],
        help='JSON {"ports": {name: device}} overriding the wiring\'s serial devices '
        "(the bridge writes it with its pty paths)",
    )
    p.add_argument(
        "--params",
        default=DEFAULTS["params"],
        help="parameter directory (vehicle.yaml, wiring.yaml, tuning/)",
    )
    p.add_argument(
        "--state-source",
        choices=STATE_SOURCES,
        default=DEFAULTS["state_source"],
        help="navigation state: the autopilot's estimate, the companion's EKF, or "
        "the simulator's truth (SITL only)",
    )
    p.add_argument(
        "--actuators",
        choices=BACKENDS,
        default=DEFAULTS["actuators"],
        help="motor backend: RoboClaw units, or throttle through the autopilot",
    )
    p.add_argument(
        "--log-dir",
        default=DEFAULTS["log_dir"],
        help="run logs go to a new run-NNN directory here (run.csv, link.tlog)",
    )
    p.add_argument(
        "--state-dir",
        default=DEFAULTS["state_dir"],
        help="where parameters set from a GCS are kept across restarts",
    )
    p.add_argument(
        "--signing-key",
        default=DEFAULTS["signing_key"],
        help="MAVLink 2 signing key file (anacleto key tools): sign the autopilot link and "
        "refuse unsigned messages; the last timestamp is saved back on exit",
    )
    p.add_argument(
        "--drone-url",
        default=DEFAULTS["drone_url"],
        help="MAVLink link to a drone's autopilot (its telemetry radio, e.g. /dev/ttyUSB0:57600; "
        "SITL: udpin:127.0.0.1:14560): the rover-drone cooperation (companion/coop)",
    )
    p.add_argument(
        "--log-level",
        default=DEFAULTS["log_level"],
        choices=("debug", "info", "warning", "error"),
        help="console log level",
    )
    return p


def _with_config(parser: argparse.ArgumentParser, argv: list[str] | None) -> argparse.Namespace:
    first, _ = parser.parse_known_args(argv)
    if first.config:
        try:
            data = yaml.safe_load(Path(first.config).read_text(encoding="utf-8")) or {}
        except (OSError, yaml.YAMLError) as exc:
            parser.error(f"{first.config}: cannot read config: {exc}")
        if not isinstance(data, dict):
            parser.error(f"{first.config}: config must be a mapping of option names")
        known = {a.dest for a in parser._actions}
        values = {}
        for key, value in data.items():
            dest = str(key).replace("-", "_")
            if dest not in known or dest in ("help", "config"):
                parser.error(f"{first.config}: unknown option {key!r}")
            values[dest] = value
        parser.set_defaults(**values)
    return parser.parse_args(argv)


def _next_run_dir(root: Path) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    n = 1 + max(
        (int(p.name[4:]) for p in root.glob("run-[0-9][0-9][0-9]*") if p.name[4:].isdigit()),
        default=0,
    )
    run = root / f"run-{n:03d}"
    run.mkdir()
    return run


def _pipeline(registry: ParamRegistry, vehicle: VehicleParams, backend: str) -> ControlPipeline:
    """Guidance and motion control when their parameters are in the tree, else idle; the
    suspension and traction loops when theirs are and the backend drives leg motors."""
    if "guidance" in registry and "control" in registry:
        battery = vehicle.battery
        legs = backend == "roboclaw"  # autopilot-outputs: two throttles, no leg motors
        if not legs:
            log.info("actuators %s: no leg motors, suspension and traction off", backend)
        return DrivePipeline(
            vehicle,
            lambda: registry.get("guidance"),
            lambda: registry.get("control"),
            0.5 * (battery.voltage_full_v + battery.voltage_empty_v),
            (lambda: registry.get("suspension")) if legs and "suspension" in registry else None,
            (lambda: registry.get("traction")) if legs and "traction" in registry else None,
        )
    missing = "guidance/control parameters missing: wheels held at zero"
    log.error("%s", missing)
    actuators = tuple(Actuator.wheel_motor(w) for w in Wheel) + tuple(
        Actuator.leg_motor(w) for w in Wheel
    )
    return IdlePipeline(actuators, missing)


def main(argv: list[str] | None = None) -> int:
    args = _with_config(build_parser(), argv)
    logging.basicConfig(
        level=args.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    clock: Clock = ManualClock() if args.lockstep else MonotonicClock()
    directory = Path(args.params)
    run_dir = _next_run_dir(Path(args.log_dir)) if args.log_dir else None
    key_path = Path(args.signing_key) if args.signing_key else None
    try:
        key = read_key_file(key_path) if key_path is not None else None
        vehicle = load_vehicle(directory)
        registry = ParamRegistry(
            tuning_sets(directory), directory, Path(args.state_dir) / "gcs_params.yaml"
        )
        runtime_params = registry.get("runtime")
        link = AutopilotLink(
            args.autopilot,
            registry.get("companion").link,
            clock,
            runtime_params.failsafe.autopilot_timeout_s,
            args.baud,
            run_dir / "link.tlog" if run_dir else None,
            args.state_source,
        )
        if key is not None:
            link.enable_signing(key)
        sysid = registry.get("companion").link.autopilot_sysid
        coop: RuntimeCoop | None = None
        if args.drone_url:
            coop = open_coop(args.drone_url, directory, clock, sysid)
        actuators = open_actuators(
            args.actuators,
            params_dir=directory,
            ports_file=Path(args.ports_file) if args.ports_file else None,
            vehicle=vehicle,
            clock=clock,
            serial_timeout_s=runtime_params.failsafe.roboclaw_serial_timeout_s,
            mav=link.mav,
            autopilot_sysid=registry.get("companion").link.autopilot_sysid,
            flavour=lambda: link.flavour,
            output_params=lambda: registry.get("companion").autopilot_outputs,
        )
    except (ParamError, LinkError, ActuatorError, SigningKeyError) as exc:
        print(f"anacleto-companion: {exc}", file=sys.stderr)
        return 1
    try:
        pipeline = _pipeline(registry, vehicle, args.actuators)
    except ParamError as exc:
        print(f"anacleto-companion: {exc}", file=sys.stderr)
        return 1
    config = RuntimeConfig(
        args.autopilot,
        args.baud,
        args.lockstep,
        directory,
        args.state_source,
        run_dir,
        Path(args.state_dir) / "gcs_params.yaml",
    )
    nav_source: NavSource | None = None
    if args.state_source == "ekf":
        if "estimation" not in registry:
            print(
                "anacleto-companion: --state-source ekf needs tuning/estimation.yaml",
                file=sys.stderr,
            )
            return 1
        nav_source = EkfSource(
            registry.get("estimation"),
            vehicle.wheel.radius_m,
            link.mav,
            lambda: registry.get("companion").failsafe.resume_on_recovery,
        )
    runtime = Runtime(config, clock, registry, link, actuators, pipeline, nav_source, coop)
    stopping = threading.Event()
    log.info(
        "companion running: %s, %s, state from %s, logs in %s",
        args.autopilot,
        "lockstep" if args.lockstep else "real time",
        args.state_source,
        run_dir,
    )
    with stop_on_signals(stopping.set):
        try:
            if args.lockstep:
                run_lockstep(runtime, stopping.is_set)
            else:
                run_realtime(runtime, stopping.is_set)
        finally:
            runtime.close()
            if key is not None and key_path is not None:
                # The timestamp never goes backwards across restarts (MAVLink signing).
                write_key_file(key_path, SigningKey(key.key, link.signing_timestamp_10us))
                log.info("signing: %s; timestamp saved to %s", link.signing_counts(), key_path)
            log.info(
                "companion stopped after %d ticks, %d overruns", runtime.ticks, runtime.overruns
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
