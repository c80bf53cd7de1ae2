"""What a bridge is started with (`sitl_bridge.bridge.Bridge`; the command line: cli.py)."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from pathlib import Path

from companion.frames import GeoPoint
from sitl_bridge.mavlink.modes import Flavour

__all__ = ["DEFAULT_HOME", "BridgeConfig", "BridgeError", "ClockMode"]

# The European Rover Challenge site near Kielce (Poland); any point on Earth works.
DEFAULT_HOME = GeoPoint(50.8660, 20.6280, 260.0)


class BridgeError(RuntimeError):
    """A configuration the bridge cannot run."""


class ClockMode(enum.Enum):
    LOCKSTEP = "lockstep"
    REALTIME = "realtime"
    FAST = "fast"


@dataclass(frozen=True)
class BridgeConfig:
    flavour: Flavour = Flavour.ARDUPILOT
    physics: str = "planar"
    gcs_url: str = "udpout:127.0.0.1:14550"
    companion_url: str = "udpout:127.0.0.1:14540"
    clock: ClockMode = ClockMode.LOCKSTEP
    seed: int | None = None  # None: params/sim/sim.yaml physics.seed
    home: GeoPoint = DEFAULT_HOME
    start_yaw_rad: float | None = None  # None: params/sim/sim.yaml spawn.yaw
    ports_file: Path | None = None
    mission_capacity: int | None = None
    control_rate_hz: float | None = None  # None: params/sim/bridge.yaml
    lockstep_timeout_s: float | None = None
    lockstep_retry_s: float | None = None  # None: bridge.yaml clock.lockstep_retry_s
    duration_s: float | None = None  # stop after this much simulated time
    params_dir: Path | None = None
    drone: str = "none"  # a simulated multicopter beside the rover: ardupilot | px4 | none
    drone_url: str = "udpout:127.0.0.1:14560"
    # Before the first LS_DONE: "hold" stays at t_1 (README, lockstep), "run" paces real time.
    lockstep_start: str = "hold"
    terrain_file: Path | None = None  # the heightfield of sim.yaml terrain.kind "file"
