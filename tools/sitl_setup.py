"""Setting up a SITL run: its options, its copy of the parameters, the children's command lines.

The run's parameters are a copy of the tree (`params/`) with the run's terrain, sensor mode,
seed and `--param` overrides written into it, so a run directory records exactly what ran and
the bridge and the companion read the same files.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import datetime as dt
import io
import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from sitl_report import ReportParams
from sitl_session import REPO, python

from companion.missionfile import Plan
from companion.params import load_named
from companion.params.loader import replace_value
from companion.params.render import render_yaml
from companion.params.schema import Spec, defaults, specs
from companion.params.wiring import LinkParams, load_wiring
from companion.runtime.params import CompanionParams
from sitl_bridge.bridge import DEFAULT_HOME
from sitl_bridge.mavlink.config import BridgeParams
from sitl_bridge.mavlink.servo_outputs import FUNCTION_NONE, FUNCTION_RCIN1
from sitl_bridge.params import SimParams
from sitl_bridge.sensors import SensorParams

__all__ = [
    "RunOptions",
    "bridge_argv",
    "companion_argv",
    "new_run_dir",
    "prepare_params",
    "run_directory",
    "write_truth",
]


def _reply_timeout_max_s() -> float:
    """The wiring schema's own upper bound on a reply timeout."""
    spec = specs(LinkParams)["reply_timeout_s"]
    assert isinstance(spec, Spec)
    return spec.hi


@dataclass(frozen=True)
class RunOptions:
    mission: Path
    autopilot: str = "ardupilot"
    physics: str = "pybullet"
    terrain: str = "flat"
    sensors: str = "realistic"
    state_source: str = "ekf"
    actuators: str = "roboclaw"
    seed: int | None = None
    start_yaw_deg: float | None = None
    realtime: bool = False
    run_dir: Path | None = None
    max_sim_time_s: float | None = None
    reupload: Path | None = None
    reupload_after_item: int = 1
    progress: bool | None = None  # None: when stderr is a terminal
    report_params: ReportParams = dataclasses.field(default_factory=lambda: defaults(ReportParams))
    params_dir: Path = REPO / "params"
    overrides: tuple[str, ...] = ()  # "FILE:KEY=VALUE", e.g. "sim/sim.yaml:battery.initial_soc=0.8"


def run_directory(given: Path | None, mission_stem: str) -> Path:
    """The run's directory, made here: `given` (new or empty), or `runs/<time>-<mission>`."""
    if given is None:
        stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d-%H%M%S")
        return new_run_dir(REPO / "runs", f"{stamp}-{mission_stem}")
    if given.exists() and any(given.iterdir()):
        raise ValueError(f"run directory {given} is not empty: give a new one")
    given.mkdir(parents=True, exist_ok=True)
    return given


def new_run_dir(parent: Path, name: str) -> Path:
    """`parent/name`, or `name-2`, `name-3`… when a run started in the same second has it:
    made here, so two runners never share one."""
    parent.mkdir(parents=True, exist_ok=True)
    for n in range(1, 1000):
        candidate = parent / (name if n == 1 else f"{name}-{n}")
        try:
            candidate.mkdir()
        except FileExistsError:
            continue
        return candidate
    raise ValueError(f"no free run directory for {name} in {parent}")


def prepare_params(opts: RunOptions, target: Path) -> tuple[SimParams, Path | None]:
    """Copy the parameter tree to the run, with the run's terrain, sensors and seed in it."""
    shutil.copytree(opts.params_dir, target)
    sim = load_named("sim/sim.yaml", SimParams, target)
    heightfield = None
    kind = opts.terrain
    if kind not in ("flat", "slope", "bumps"):
        heightfield = Path(kind).resolve()
        if not heightfield.is_file():
            raise ValueError(f"--terrain {kind!r}: not flat, slope, bumps or an existing file")
        if not _bridge_takes("--terrain-file", str(heightfield)):
            raise ValueError(f"--terrain {kind}: this bridge has no --terrain-file option yet")
        kind = "file"
    sim = replace_value(sim, "terrain.kind", kind, "--terrain")
    if opts.seed is not None:
        sim = replace_value(sim, "physics.seed", opts.seed, "--seed")
    (target / "sim" / "sim.yaml").write_text(render_yaml(sim))
    sensors = load_named("sim/sensors.yaml", SensorParams, target)
    sensors = replace_value(sensors, "mode", opts.sensors, "--sensors")
    (target / "sim" / "sensors.yaml").write_text(render_yaml(sensors))
    if not opts.realtime:
        _lockstep_reply_timeout(target)
    for text in opts.overrides:
        _override(target, text)
    _wire_autopilot_outputs(opts, target)
    return load_named("sim/sim.yaml", SimParams, target), heightfield


def _wire_autopilot_outputs(opts: RunOptions, target: Path) -> None:
    """`--actuators autopilot-outputs` on ArduPilot: the emulated RoboClaws' RC inputs wired to
    the companion's `left_servo`/`right_servo` outputs, and the autopilot set up for its method
    as a user sets the Cube up in Mission Planner. `rc_override`: SERVOn_FUNCTION = 50 + n
    (RCINn) on both, and SYSID_MYGCS = the companion's system id (ArduPilot takes RC override
    only from SYSID_MYGCS); `do_set_servo`: function 0 on both (DO_SET_SERVO is refused on an
    output with a function). A run that sets `sim/bridge.yaml:outputs.*` itself keeps it."""
    if opts.actuators != "autopilot-outputs" or opts.autopilot != "ardupilot":
        return
    if any(text.startswith("sim/bridge.yaml:outputs.") for text in opts.overrides):
        return
    companion = load_named("tuning/companion.yaml", CompanionParams, target)
    ao = companion.autopilot_outputs
    rc = ao.method == "rc_override"
    bridge = load_named("sim/bridge.yaml", BridgeParams, target)
    outputs = dataclasses.replace(
        bridge.outputs,
        left_output=ao.left_servo,
        right_output=ao.right_servo,
        left_function=FUNCTION_RCIN1 - 1 + ao.left_servo if rc else FUNCTION_NONE,
        right_function=FUNCTION_RCIN1 - 1 + ao.right_servo if rc else FUNCTION_NONE,
        gcs_sysid=companion.link.autopilot_sysid if rc else bridge.outputs.gcs_sysid,
    )
    (target / "sim" / "bridge.yaml").write_text(
        render_yaml(dataclasses.replace(bridge, outputs=outputs))
    )
    load_named("sim/bridge.yaml", BridgeParams, target)  # checked as the bridge will read it


def _lockstep_reply_timeout(target: Path) -> None:
    """In lockstep the companion's serial replies come from the bridge's emulated RoboClaws,
    which answer as soon as the host schedules them: under load that can be longer than the
    20 ms a real unit on USB needs, and a reply timeout in wall time would then retry or drop
    a command, so the run would depend on the host's load. The run's wiring waits as long as
    the bridge waits for the companion (`clock.lockstep_timeout_s`): an emulator that does not
    answer for that long is as dead as a companion that does not answer its tick."""
    bridge = load_named("sim/bridge.yaml", BridgeParams, target)
    path = target / "wiring.yaml"
    timeout_s = min(bridge.clock.lockstep_timeout_s, _reply_timeout_max_s())
    text, count = re.subn(
        r"(?m)^(\s*reply_timeout_s:)\s*[-+0-9.eE]+", rf"\g<1> {timeout_s:g}", path.read_text()
    )
    if count != 1:
        raise ValueError(f"{path}: expected one link.reply_timeout_s, found {count}")
    path.write_text(text)
    load_wiring(path)  # checked as the companion and the bridge will read it


def _bridge_takes(*argv: str) -> bool:
    """Whether the bridge's command line accepts these arguments."""
    from sitl_bridge.cli import parse_args as bridge_args

    try:
        with contextlib.redirect_stderr(io.StringIO()):
            bridge_args(list(argv))
    except SystemExit:
        return False
    return True


def _override(target: Path, text: str) -> None:
    """Apply one --param FILE:KEY=VALUE to the run's copy of the parameters (checked there)."""
    relative, _, assignment = text.partition(":")
    key, _, value = assignment.partition("=")
    classes = _param_classes()
    if relative not in classes or not key or not value:
        known = ", ".join(sorted(classes))
        raise ValueError(f"--param {text!r}: expected FILE:KEY=VALUE with FILE one of {known}")
    cls = classes[relative]
    obj: Any = load_named(relative, cls, target)
    obj = replace_value(obj, key, yaml.safe_load(value), f"--param {text}")
    (target / relative).write_text(render_yaml(obj))


def _param_classes() -> dict[str, type]:
    from companion.control.params import ControlParams
    from companion.estimation.params import EstimationParams
    from companion.guidance.params import GuidanceParams
    from companion.params.runtime import RuntimeParams
    from companion.suspension.params import SuspensionParams
    from companion.traction.params import TractionParams

    return {
        "sim/sim.yaml": SimParams,
        "sim/sensors.yaml": SensorParams,
        "sim/bridge.yaml": BridgeParams,
        "tuning/companion.yaml": CompanionParams,
        "tuning/runtime.yaml": RuntimeParams,
        "tuning/guidance.yaml": GuidanceParams,
        "tuning/control.yaml": ControlParams,
        "tuning/estimation.yaml": EstimationParams,
        "tuning/suspension.yaml": SuspensionParams,
        "tuning/traction.yaml": TractionParams,
    }


def bridge_argv(
    opts: RunOptions, plan: Plan, ports: tuple[int, int], run_dir: Path, heightfield: Path | None
) -> list[str]:
    home = plan.home or DEFAULT_HOME
    argv = [python(), "-m", "sitl_bridge.cli", "--autopilot", opts.autopilot]
    argv += ["--physics", opts.physics, "--clock", "realtime" if opts.realtime else "lockstep"]
    if not opts.realtime:
        # Simulated time stands at the first tick until the companion answers: the ground
        # station uploads and arms at t_1 whatever the host's speed (a repeatable run).
        argv += ["--lockstep-start", "hold"]
    argv += ["--gcs", f"udpout:127.0.0.1:{ports[0]}", "--companion", f"udpout:127.0.0.1:{ports[1]}"]
    argv += ["--ports-file", str(run_dir / "ports.json"), "--params-dir", str(run_dir / "params")]
    argv += ["--home", f"{home.lat_deg},{home.lon_deg},{home.alt_m}"]
    if opts.seed is not None:
        argv += ["--seed", str(opts.seed)]
    if opts.start_yaw_deg is not None:
        argv += ["--start-yaw-deg", str(opts.start_yaw_deg)]
    if heightfield is not None:
        argv += ["--terrain-file", str(heightfield)]
    return argv


def companion_argv(opts: RunOptions, companion_port: int, run_dir: Path) -> list[str]:
    argv = [python(), "-m", "companion.cli", "--autopilot", f"udpin:127.0.0.1:{companion_port}"]
    argv += ["--ports-file", str(run_dir / "ports.json"), "--params", str(run_dir / "params")]
    argv += ["--log-dir", str(run_dir / "companion"), "--state-dir", str(run_dir / "state")]
    argv += ["--state-source", opts.state_source, "--actuators", opts.actuators]
    return argv + ([] if opts.realtime else ["--lockstep"])


def write_truth(path: Path, heard: Any) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        fields = [fl.name for fl in dataclasses.fields(heard.truth[0])] if heard.truth else ["t_s"]
        w.writerow(fields)
        for s in heard.truth:
            w.writerow([f"{getattr(s, n):.9g}" for n in fields])
