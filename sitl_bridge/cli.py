"""`anacleto-sitl`: run the SITL bridge (autopilot on MAVLink, RoboClaws on ptys, a plant)."""

from __future__ import annotations

import argparse
import logging
import math
import sys
from pathlib import Path

from companion.clock import MonotonicClock
from companion.frames import GeoPoint
from companion.params.schema import ParamError
from companion.security import SigningKeyError, read_key_file
from companion.stop_signals import stop_on_signals
from sitl_bridge.bridge import DEFAULT_HOME, Bridge, BridgeConfig, BridgeError, ClockMode
from sitl_bridge.mavlink.links import AUTOPILOT_SYSTEM, LinkError
from sitl_bridge.mavlink.modes import Flavour
from sitl_bridge.mavlink.signing import LinkGuard, SigningConfig

__all__ = ["main", "parse_args"]


def _home(text: str) -> GeoPoint:
    parts = text.split(",")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--home {text!r}: expected LAT,LON,ALT") from exc
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and math.isfinite(alt)):
        raise argparse.ArgumentTypeError(f"--home {text!r}: latitude or longitude out of range")
    return GeoPoint(lat, lon, alt)


def _sysids(text: str) -> frozenset[int]:
    try:
        ids = frozenset(int(p) for p in text.split(","))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(
            f"--gcs-sysids {text!r}: expected ids like 255,254"
        ) from exc
    if not ids or any(not 1 <= i <= 255 for i in ids):
        raise argparse.ArgumentTypeError(f"--gcs-sysids {text!r}: system ids are 1-255")
    return ids


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    h = DEFAULT_HOME
    p = argparse.ArgumentParser(
        prog="anacleto-sitl",
        description="SITL bridge: impersonates the autopilot (MAVLink) and the RoboClaw "
        "controllers (ptys) over a simulated rover. Wire spec: sitl_bridge/README.md.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument(
        "--autopilot",
        choices=[f.value for f in Flavour],
        default="ardupilot",
        help="firmware to impersonate",
    )
    p.add_argument(
        "--physics",
        choices=["planar", "pybullet"],
        default="pybullet",
        help="plant: PyBullet multibody (legs, terrain), or the planar model (fast, flat)",
    )
    p.add_argument(
        "--gcs",
        default="udpout:127.0.0.1:14550",
        help="GCS endpoint (udpin:/udpout:/tcp:/tcpin:HOST:PORT)",
    )
    p.add_argument(
        "--companion",
        default="udpout:127.0.0.1:14540",
        help="companion endpoint; carries the lockstep messages",
    )
    p.add_argument(
        "--clock",
        choices=[m.value for m in ClockMode],
        default="lockstep",
        help="lockstep with the companion, wall-clock real time, or free-running",
    )
    p.add_argument(
        "--control-rate",
        type=float,
        default=None,
        metavar="HZ",
        help="tick rate (default: params/sim/bridge.yaml clock.control_rate_hz, 50)",
    )
    p.add_argument(
        "--lockstep-timeout",
        type=float,
        default=None,
        metavar="S",
        help="wall time to wait for LS_DONE (default: bridge.yaml, 1 s)",
    )
    p.add_argument(
        "--lockstep-retry",
        type=float,
        default=None,
        metavar="S",
        help="wall time between copies of LS_TICK while LS_DONE is awaited "
        "(default: bridge.yaml clock.lockstep_retry_s)",
    )
    p.add_argument(
        "--lockstep-start",
        choices=["hold", "run"],
        default="hold",
        help="before the companion's first LS_DONE: hold simulated time at the first tick, or "
        "run at real-time pace",
    )
    p.add_argument(
        "--terrain-file",
        type=Path,
        default=None,
        metavar="FILE",
        help="heightfield (.npy or .csv, metres, rows north) for sim.yaml terrain.kind file",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of every random process (default: sim.yaml physics.seed)",
    )
    p.add_argument(
        "--home",
        type=_home,
        default=h,
        metavar="LAT,LON,ALT",
        help=f"home and NED origin, degrees and metres (default {h.lat_deg},{h.lon_deg},{h.alt_m})",
    )
    p.add_argument(
        "--start-yaw-deg",
        type=float,
        default=None,
        help="initial heading, clockwise from north (default: sim.yaml spawn.yaw, 0)",
    )
    p.add_argument(
        "--ports-file",
        type=Path,
        default=None,
        help='write {"ports": {name: pty}} here for the companion\'s --ports-file',
    )
    p.add_argument(
        "--mission-capacity",
        type=int,
        default=None,
        metavar="N",
        help="mission items the autopilot stores (default: bridge.yaml, 700)",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="stop after this much simulated time (default: run until SIGINT)",
    )
    p.add_argument(
        "--params-dir",
        type=Path,
        default=None,
        help="parameter directory (default: $ANACLETO_PARAMS or ./params)",
    )
    p.add_argument(
        "--signing-key",
        type=Path,
        default=None,
        metavar="FILE",
        help="MAVLink 2 signing key file (tools/signing_key.py); without it signing starts off "
        "and a SETUP_SIGNING installs a key",
    )
    p.add_argument(
        "--signing-links",
        choices=["both", "gcs", "companion"],
        default="both",
        help="links that sign and require signatures",
    )
    p.add_argument(
        "--gcs-sysids",
        type=_sysids,
        default=None,
        metavar="IDS",
        help="only these ground-station system ids may command, upload or set parameters",
    )
    p.add_argument(
        "--drone",
        choices=["none", *(f.value for f in Flavour)],
        default="none",
        help="also simulate a multicopter (system 2) under this autopilot (sitl_bridge/drone)",
    )
    p.add_argument(
        "--drone-url",
        default="udpout:127.0.0.1:14560",
        help="the drone's MAVLink endpoint (udpin:/udpout:/tcp:/tcpin:HOST:PORT)",
    )
    p.add_argument("-v", "--verbose", action="count", default=0, help="debug logging")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    level = logging.DEBUG if args.verbose else logging.INFO
    logging.basicConfig(level=level, format="%(asctime)s %(name)s %(levelname)s: %(message)s")
    if args.mission_capacity is not None and args.mission_capacity < 1:
        print("anacleto-sitl: --mission-capacity must be at least 1", file=sys.stderr)
        return 2
    if args.lockstep_retry is not None and not 0.001 <= args.lockstep_retry <= 10.0:
        print("anacleto-sitl: --lockstep-retry must be within 0.001-10 s", file=sys.stderr)
        return 2
    config = BridgeConfig(
        flavour=Flavour(args.autopilot),
        physics=args.physics,
        gcs_url=args.gcs,
        companion_url=args.companion,
        clock=ClockMode(args.clock),
        seed=args.seed,
        home=args.home,
        start_yaw_rad=None if args.start_yaw_deg is None else math.radians(args.start_yaw_deg),
        ports_file=args.ports_file,
        mission_capacity=args.mission_capacity,
        control_rate_hz=args.control_rate,
        lockstep_timeout_s=args.lockstep_timeout,
        lockstep_retry_s=args.lockstep_retry,
        duration_s=args.duration,
        params_dir=args.params_dir,
        drone=args.drone,
        drone_url=args.drone_url,
        lockstep_start=args.lockstep_start,
        terrain_file=args.terrain_file,
    )
    try:
        key = None if args.signing_key is None else read_key_file(args.signing_key)
    except SigningKeyError as exc:
        print(f"anacleto-sitl: --signing-key: {exc}", file=sys.stderr)
        return 2
    try:
        bridge = Bridge(config)
    except (BridgeError, ParamError, LinkError, ValueError) as exc:
        print(f"anacleto-sitl: {exc}", file=sys.stderr)
        return 2
    guard = LinkGuard(
        SigningConfig(key, args.signing_key, args.gcs_sysids), AUTOPILOT_SYSTEM, MonotonicClock()
    )
    for link in (bridge.gcs, bridge.companion):
        if args.signing_links in ("both", link.name):
            link.guard_with(guard)
    for name, path in bridge.ports().items():
        print(f"{name} {path}", flush=True)
    print(
        f"anacleto-sitl: {args.autopilot} on {args.gcs} and {args.companion}, clock {args.clock}"
        + (f", signing on {args.signing_links}" if key is not None else ""),
        flush=True,
    )
    with stop_on_signals(bridge.stop):
        try:
            bridge.run()
        finally:
            try:
                guard.save()
            except SigningKeyError as exc:
                print(f"anacleto-sitl: {exc}", file=sys.stderr)
            bridge.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
