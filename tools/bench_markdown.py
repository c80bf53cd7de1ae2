"""BENCHMARKS.md from a benchmark run: the table with goals, the machine, the method."""

from __future__ import annotations

from typing import Any

from bench_report import ROWS, cells

__all__ = ["METHOD", "markdown"]

Results = dict[str, Any]


def _get(results: Results, section: str, key: str) -> Any:
    node = results.get(section)
    return node.get(key) if isinstance(node, dict) else None


# How each section is measured, for the notes under the table.
METHOD: dict[str, str] = {
    "thesis_scenario": "`tools/sitl_mission.py missions/thesis_goal.plan --physics pybullet "
    "--start-yaw-deg 180 --seed 1` (ArduPilot flavour, RoboClaw backend, companion in "
    "lockstep), once `--sensors perfect --state-source truth`, once `--sensors realistic "
    "--state-source ekf`; time is the mission window (AUTO to complete). The planar rows run "
    "the same cores on `companion.model.planar` with perfect state "
    "(`companion.model.closed_loop.run_path`, the DC motor model between duty and torque).",
    "tracking": "The planar closed loop with perfect state, same plant and seed, run twice "
    "per path: yaw-rate command from L1 (`GuidanceCore`), then from PX4-style pure pursuit "
    "(`companion.guidance.pure_pursuit`, lookahead = gain·speed clamped to [min, max]) in "
    "MOVE and APPROACH; manoeuvre logic, speed profile and pivots shared. Cross-track RMS "
    "over every tick after the first corner, on the 20 m square and `missions/slalom.plan`.",
    "suspension": "PyBullet rover on the seeded bumps terrain, 0.5 m/s straight for 20 s, "
    "the suspension core at 50 Hz; pitch RMS after 3 s with `mode: active` against "
    "`mode: hold` (hips held at the nominal angle).",
    "traction": "PyBullet rover on flat ground, the drive of the suspension acceptance test "
    "(settle, pivot, cruise on an arc; 12 s); slip energy Σ|τ/r · s_t|·dt and the mean "
    "longitudinal slip ratio while moving, traction `mode: load` against `mode: equal`.",
    "ekf": "`sitl_bridge.sensors.evaluate.evaluate(seed=0)`: thesis route and 20 m square on "
    "the simulator's IMU and GPS models, a 20 m jump for 5 s, a 30 s outage, and a Monte "
    "Carlo NEES test (16 runs; 4 with --quick).",
    "compute": "One full companion tick (estimator tick, drive pipeline: guidance, speed and "
    "yaw-rate loops, mixer, motor map; suspension core; traction split) on prepared sensor "
    "inputs along the square, 10 000 ticks; the reference is a fixed pure-Python workload "
    "timed in the same process.",
    "sitl": "`realtime_factor` from the thesis runs above (simulated over wall time across "
    "the mission window); the plant alone from `sitl_bridge.physics.bench` (20 s straight "
    "drive, duties through the DC motor model, no companion), best of three runs. The "
    "bridge's CPU per lockstep tick (`tools/bench_sitl_tick.py`): 1000 ticks of the PyBullet "
    "bridge in-process, no companion answering, CPU time split into the plant step, the "
    "telemetry and the rest (lockstep, links, RoboClaw service); a tick's RoboClaw traffic "
    "(feedback round with the knee board, duties, health once a second) between the "
    "companion's own driver in a child process and the bridge's emulated units, CPU at both "
    "ends. The strict-lockstep ceiling is the control period over what a tick serialises: "
    "the bridge up to LS_TICK, the companion tick above (less its estimator median for the "
    "truth-state run) and that serial traffic; the companion's MAVLink, the context switches "
    "and the ground station are left out, so no lockstep run on this machine can beat it.",
    "mission_upload": "The bridge (planar, real-time clock) on free loopback ports; MAVSDK "
    "MissionRaw uploads 500 waypoints and downloads them back (verified item by item); the "
    "baseline is a bare pymavlink client doing the same exchange against a fresh bridge.",
    "rendezvous": "`tools/bench_rendezvous.py`: bridge with a simulated ArduCopter, companion "
    "with `--drone-url`; a pymavlink GCS hovers the drone 40 m away (20 m with `--quick`) and "
    "commands each meeting by MAV_CMD_USER_1; times are the companion's, in simulated seconds.",
    "reliability": "The summary the reliability suite prints (issue 11).",
}


def markdown(results: Results) -> str:
    m = results.get("machine", {})
    out = [
        "# Benchmarks",
        "",
        "Measured by `python tools/bench.py` (`make bench`); regenerate this file with",
        "`python tools/bench.py --markdown BENCHMARKS.md`. Every figure is computed in that run;",
        "a figure the tree cannot measure yet says why. Wall-clock figures depend on the",
        "machine and its load; each has a baseline from the same process beside it.",
        "",
        f"Machine: {m.get('cpu_model')}, {m.get('cpus')} CPUs, load average "
        f"{', '.join(f'{x:.1f}' for x in m.get('load_average', []))} at the start and "
        f"{', '.join(f'{x:.1f}' for x in m.get('load_average_end', []))} at the end "
        f"(1, 5, 15 min); reference workload {m.get('reference_us', 0.0):.0f} µs; "
        f"Python {m.get('python')}; {m.get('date_utc')}"
        f"{' (quick run)' if results.get('quick') else ''}.",
        "",
        "| figure | this run | goal | met |",
        "|---|---|---|---|",
    ]
    for row in ROWS:
        shown, met = cells(row, results)
        label = row.label.strip() if not row.label.startswith("  ") else "↳ " + row.label.strip()
        cells_md = (c.replace("|", "\\|") for c in (label, shown, row.goal, met))
        out.append("| " + " | ".join(cells_md) + " |")
    out += ["", "## How each figure is measured", ""]
    for section, text in METHOD.items():
        reason = _get(results, section, "not_measured")
        note = f" Not measured in this run: {reason}." if reason else ""
        out.append(f"- **{section}**: {text}{note}")
    return "\n".join(out) + "\n"
