#!/usr/bin/env python3
"""Run a mission file end to end in SITL and report how the rover drove it.

    tools/sitl_mission.py missions/thesis_goal.plan --physics pybullet --json report.json
    tools/sitl_mission.py route.waypoints --autopilot px4 --sensors perfect --state-source truth

Starts the SITL bridge (`sitl_bridge.cli`), uploads the file as a ground station would
(`tools/upload_mission.py`, MAVSDK) and arms while the lockstep bridge holds simulated time at its
first tick, then starts the companion (`companion.cli`) as a separate process, lets the rover
settle (`armed_settle_s` of simulated time), switches to AUTO, waits for the companion's
"Mission complete" or the autopilot's MISSION_CURRENT saying MISSION_STATE_COMPLETE, drives on
a moment so the rover comes to rest, and stops
everything (also on Ctrl-C or SIGTERM). The run directory holds the parameters the run used
(`params/`, with the options applied), the children's logs, the GCS tlog, the truth the ground
station heard (`truth.csv`), the companion's run log and the report. Exit status: 0 the mission
completed; 1 it did not; 2 bad options or file; 130 interrupted.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import shutil
import signal
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sitl_report import ReportParams, Route, compute_report, planned_route, read_run_log
from sitl_session import (
    MSG_ATTITUDE,
    MSG_BATTERY_STATUS,
    MSG_HIGHRES_IMU,
    MSG_LOCAL_POSITION_NED,
    MSG_RAW_IMU,
    REPO,
    GroundStation,
    SessionError,
    SitlProcesses,
    free_udp_port,
    python,
)
from sitl_setup import (
    RunOptions,
    bridge_argv,
    companion_argv,
    prepare_params,
    run_directory,
    write_truth,
)

from companion.clock import MonotonicClock
from companion.link.modes import Flavour, Mode
from companion.missionfile import MissionFileError, Plan, load_plan_file
from companion.missionfile import load_mission_file_params as mission_file_params
from companion.missionfile.wire import autopilot_mission
from companion.params import load, load_named
from companion.params.schema import ParamError, defaults
from companion.runtime.params import CompanionParams
from sitl_bridge.bridge import DEFAULT_HOME
from sitl_bridge.mavlink.config import BridgeParams
from sitl_bridge.params import SimParams

__all__ = ["RunOptions", "RunResult", "main", "parse_args", "run"]

log = logging.getLogger("sitl_mission")

EXIT_DONE, EXIT_NOT_DONE, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
COMPANION_COMPID = 191  # MAV_COMP_ID_ONBOARD_COMPUTER: the companion announces the mission's end


@dataclass(frozen=True)
class RunResult:
    report: dict[str, Any]
    run_dir: Path
    run_log: Path | None
    truth_csv: Path
    tlog: Path
    texts: tuple[str, ...]  # every STATUSTEXT heard, "comp: text"


def _terminate(_sig: int, _frame: Any) -> None:
    raise KeyboardInterrupt  # SIGTERM: the same clean stop as Ctrl-C


def _healthy(procs: SitlProcesses, gcs: GroundStation, what: str) -> None:
    gcs.check()
    gone = procs.exited()
    if gone:
        raise SessionError(f"{gone} exited {what}:\n{procs.log_tail(gone)}")


def _wait(
    clock: MonotonicClock,
    what: str,
    timeout_s: float,
    done: Any,
    procs: SitlProcesses,
    gcs: GroundStation,
) -> None:
    deadline = clock.now_s() + timeout_s
    while not done():
        gcs.check()
        gone = procs.exited()
        if gone:
            raise SessionError(f"{gone} exited while waiting for {what}:\n{procs.log_tail(gone)}")
        if clock.now_s() > deadline:
            raise SessionError(f"no {what} within {timeout_s:g} s")
        clock.sleep_until(clock.now_s() + 0.02)


def _route(plan: Plan, flavour: Flavour, sim: SimParams, mission: Any) -> Route:
    ardupilot = flavour is Flavour.ARDUPILOT
    items = autopilot_mission(plan, ardupilot)
    home = plan.home or DEFAULT_HOME
    start = (sim.spawn.north_m, sim.spawn.east_m)
    return planned_route(items, 1 if ardupilot else 0, home, start, mission)


def _progress(t_s: float, route: Route, reached: int, rtf: float, limit_s: float) -> None:
    total = max(len(route.reached_seqs), 1)
    filled = round(30 * min(reached / total, 1.0))
    bar = "#" * filled + "." * (30 - filled)
    sys.stderr.write(
        f"\r[{bar}] items {reached}/{total}  sim {t_s:7.1f} s / {limit_s:g}  {rtf:5.1f}x "
    )
    sys.stderr.flush()


def run(opts: RunOptions) -> RunResult:
    """Run one mission; raises SessionError when the chain cannot be brought up."""
    rp = opts.report_params
    limits = mission_file_params().limits
    plan = load_plan_file(opts.mission, limits)
    second = load_plan_file(opts.reupload, limits) if opts.reupload else None
    run_dir = run_directory(opts.run_dir, opts.mission.stem)
    sim, heightfield = prepare_params(opts, run_dir / "params")
    mission_params = load_named(
        "tuning/companion.yaml", CompanionParams, run_dir / "params"
    ).mission
    bridge_params = load_named("sim/bridge.yaml", BridgeParams, run_dir / "params")
    start_unix_s = bridge_params.clock.start_unix_time_s
    flavour = Flavour(opts.autopilot)
    route = _route(plan, flavour, sim, mission_params)
    limit_s = opts.max_sim_time_s or rp.max_sim_time_s
    show = sys.stderr.isatty() if opts.progress is None else opts.progress
    clock = MonotonicClock()
    ports = (free_udp_port(), free_udp_port())
    tlog = run_dir / "gcs.tlog"
    gcs = GroundStation(ports[0], tlog, start_unix_s, free_udp_port())
    procs = SitlProcesses(run_dir, rp.stop_grace_s)
    heard = gcs.heard
    wall0 = clock.now_s()
    completed = False
    t_start = t_end = 0.0
    wall_start = wall_end = wall0
    try:
        procs.start("bridge", bridge_argv(opts, plan, ports, run_dir, heightfield))
        ports_file = run_dir / "ports.json"
        _wait(clock, "ports file", rp.connect_timeout_s, ports_file.exists, procs, gcs)
        _wait(clock, "HEARTBEAT", rp.connect_timeout_s, lambda: heard.flavour, procs, gcs)
        for msg_id, rate in (
            (MSG_LOCAL_POSITION_NED, rp.truth_rate_hz),
            (MSG_ATTITUDE, rp.truth_rate_hz),
            (MSG_BATTERY_STATUS, rp.battery_rate_hz),
            (MSG_RAW_IMU, 0.0),  # the ground station needs no raw IMU: lighter link
            (MSG_HIGHRES_IMU, 0.0),
        ):
            gcs.set_stream(msg_id, rate)
        upload_t_s = _upload(gcs, procs, opts.mission, rp)
        _command(clock, gcs, rp, "arming", gcs.arm, lambda: heard.armed, procs)
        # In lockstep the bridge has held simulated time at t_1 so far: the upload and the
        # arming land there in every run, and time runs from the companion's first answer.
        procs.start("companion", companion_argv(opts, ports[1], run_dir))
        armed_t_s = heard.t_s
        _wait(
            clock,
            "the rover to settle after arming",
            rp.stall_timeout_s,
            lambda: heard.t_s >= armed_t_s + rp.armed_settle_s,
            procs,
            gcs,
        )
        _command(
            clock,
            gcs,
            rp,
            "AUTO",
            lambda: gcs.set_mode(flavour, Mode.AUTO),
            lambda: gcs.in_mode(flavour, Mode.AUTO),
            procs,
        )
        t_start, wall_start = heard.t_s, clock.now_s()
        finished_at: float | None = None
        last_t, last_move_wall = heard.t_s, clock.now_s()
        next_draw = 0.0
        while True:
            now_wall, t_s = clock.now_s(), heard.t_s
            # The companion's STATUSTEXT is said once; the autopilot's MISSION_CURRENT repeats
            # MISSION_STATE_COMPLETE: either ends the run (a lossy link may drop the text).
            done = [
                t
                for t, comp, _, text in heard.texts
                if comp == COMPANION_COMPID and text == "Mission complete" and t >= upload_t_s
            ] + [t for t in heard.complete if t >= upload_t_s]
            reached = {seq for t, seq in heard.reached if t >= upload_t_s}
            if finished_at is None and done:
                finished_at, completed = t_s, True
            if finished_at is not None and t_s >= finished_at + rp.settle_after_s:
                break
            if t_s - t_start >= limit_s:
                log.warning("stopped at %.1f s of simulated time, mission not finished", t_s)
                break
            if second is not None and opts.reupload and opts.reupload_after_item in reached:
                upload_t_s = _upload(gcs, procs, opts.reupload, rp)
                plan, second = second, None
                route = _route(plan, flavour, sim, mission_params)
            _healthy(procs, gcs, "during the mission")
            if t_s > last_t:
                last_t, last_move_wall = t_s, now_wall
            elif now_wall - last_move_wall > rp.stall_timeout_s:
                raise SessionError(f"simulated time stuck at {t_s:.2f} s")
            if show and now_wall >= next_draw:
                rtf = (t_s - t_start) / max(now_wall - wall_start, 1e-6)
                count = len(reached & set(route.reached_seqs))
                _progress(t_s - t_start, route, count, rtf, limit_s)
                next_draw = now_wall + 0.5
            clock.sleep_until(now_wall + 0.05)
        t_end, wall_end = heard.t_s, clock.now_s()
    finally:
        if show:
            sys.stderr.write("\n")
        procs.close()
        gcs.close()
    truth_csv = run_dir / "truth.csv"
    write_truth(truth_csv, heard)
    logs = sorted((run_dir / "companion").glob("run-*/run.csv"))
    run_log = logs[-1] if logs else None
    rows = read_run_log(run_log) if run_log else []
    pace = (t_end - t_start) / (wall_end - wall_start) if wall_end > wall_start else None
    reached_seqs = [seq for t, seq in heard.reached if t >= upload_t_s]
    report = compute_report(
        route,
        heard.truth,
        heard.battery,
        rows,
        reached_seqs,
        completed,
        opts.state_source,
        (t_start, t_end),
        wall_end - wall0,
        pace,
        rp,
    )
    report["options"] = {
        k: str(v) for k, v in dataclasses.asdict(opts).items() if k != "report_params"
    }
    texts = tuple(f"{comp}: {text}" for _, comp, _, text in heard.texts)
    report["statustexts"] = list(texts)
    (run_dir / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    return RunResult(report, run_dir, run_log, truth_csv, tlog, texts)


def _upload(gcs: GroundStation, procs: SitlProcesses, mission: Path, rp: ReportParams) -> float:
    """Upload through the ground-station tool over the relay; the simulated time it finished."""
    gcs.relaying.set()
    try:
        argv = [python(), str(REPO / "tools" / "upload_mission.py"), str(mission.resolve())]
        argv += ["--url", f"udpin://0.0.0.0:{gcs.relay_port}"]
        name = f"upload-{len([n for n in procs.procs if n.startswith('upload')]) + 1}"
        code = procs.run(name, argv, rp.upload_timeout_s)
    finally:
        gcs.relaying.clear()
    if code != 0:
        raise SessionError(f"upload of {mission} failed (exit {code}):\n{procs.log_tail(name)}")
    return gcs.heard.t_s


def _command(
    clock: MonotonicClock,
    gcs: GroundStation,
    rp: ReportParams,
    what: str,
    send: Any,
    done: Any,
    procs: SitlProcesses,
) -> None:
    """Send a command once a second (simulated pace may be fast) until the vehicle shows it."""
    deadline = clock.now_s() + rp.command_timeout_s
    while not done():
        if clock.now_s() > deadline:
            raise SessionError(
                f"the autopilot did not accept {what} within {rp.command_timeout_s:g} s"
            )
        send()
        resend_at = clock.now_s() + 0.5
        while not done() and clock.now_s() < resend_at:
            clock.sleep_until(clock.now_s() + 0.02)
        _healthy(procs, gcs, f"before {what}")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="sitl_mission",
        description="Run a .plan or .waypoints mission end to end in SITL (bridge, companion, "
        "ground station) and report the figures of the run.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("mission", type=Path, help="QGroundControl .plan or QGC WPL 110 .waypoints")
    p.add_argument("--autopilot", choices=["ardupilot", "px4"], default="ardupilot")
    p.add_argument("--physics", choices=["pybullet", "planar"], default="pybullet")
    p.add_argument("--terrain", default="flat", help="flat, slope, bumps or a heightfield FILE")
    p.add_argument("--sensors", choices=["realistic", "perfect"], default="realistic")
    p.add_argument("--state-source", choices=["ekf", "autopilot", "truth"], default="ekf")
    p.add_argument("--actuators", choices=["roboclaw", "autopilot-outputs"], default="roboclaw")
    p.add_argument("--seed", type=int, default=None, help="seed (default: sim.yaml's)")
    p.add_argument("--start-yaw-deg", type=float, default=None, help="start heading, CW from N")
    p.add_argument("--realtime", action="store_true", help="wall-clock pace instead of lockstep")
    p.add_argument("--json", type=Path, default=None, help="write the report here too")
    p.add_argument("--plots", type=Path, default=None, help="write the plots into this directory")
    p.add_argument("--animation", action="store_true", help="with --plots: also an animation")
    p.add_argument("--tlog", type=Path, default=None, help="copy the GCS tlog here")
    p.add_argument("--run-dir", type=Path, default=None, help="default: runs/<time>-<mission>")
    p.add_argument("--max-sim-time", type=float, default=None, metavar="S")
    p.add_argument("--reupload", type=Path, default=None, help="upload this mission mid-run")
    p.add_argument("--reupload-after-item", type=int, default=1, metavar="SEQ")
    p.add_argument("--report-params", type=Path, default=None, help="YAML of ReportParams")
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="FILE:KEY=VALUE",
        help="set a parameter in the run's copy (repeatable), e.g. "
        "tuning/companion.yaml:mission.cruise_speed_mps=0.4",
    )
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None)
    p.add_argument("-v", "--verbose", action="count", default=0)
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    level = (logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)]
    logging.basicConfig(level=level, format="%(name)s %(levelname)s: %(message)s")
    signal.signal(signal.SIGTERM, _terminate)
    try:
        rp = load(args.report_params, ReportParams) if args.report_params else None
        opts = RunOptions(
            mission=args.mission,
            autopilot=args.autopilot,
            physics=args.physics,
            terrain=args.terrain,
            sensors=args.sensors,
            state_source=args.state_source,
            actuators=args.actuators,
            seed=args.seed,
            start_yaw_deg=args.start_yaw_deg,
            realtime=args.realtime,
            run_dir=args.run_dir,
            max_sim_time_s=args.max_sim_time,
            reupload=args.reupload,
            reupload_after_item=args.reupload_after_item,
            progress=args.progress,
            report_params=rp or defaults(ReportParams),
            overrides=tuple(args.param),
        )
        result = run(opts)
    except (MissionFileError, ParamError, ValueError) as exc:
        print(f"sitl_mission: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except SessionError as exc:
        print(f"sitl_mission: {exc}", file=sys.stderr)
        return EXIT_NOT_DONE
    except KeyboardInterrupt:
        print("sitl_mission: interrupted; bridge and companion stopped", file=sys.stderr)
        return EXIT_INTERRUPTED
    report = result.report
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    if args.tlog:
        shutil.copyfile(result.tlog, args.tlog)
    if args.plots and result.run_log is not None:
        from plots import write_plots

        write_plots(result.run_log, result.truth_csv, result.run_dir / "report.json", args.plots,
                    animation=args.animation, params_dir=result.run_dir / "params")  # fmt: skip
    for key, value in report.items():
        if key not in ("options", "route_warnings", "route_ne_m", "statustexts"):
            print(f"{key:<22} {value}")
    print(f"run directory          {result.run_dir}")
    return EXIT_DONE if report["completed"] else EXIT_NOT_DONE


if __name__ == "__main__":
    sys.exit(main())
