"""Measure every figure the project claims, against baselines run in the same process.

    python tools/bench.py [--quick] [--json PATH] [--markdown PATH]

Prints a table and writes JSON (default `runs/bench.json`) with one object per section:
thesis_scenario, tracking, suspension, traction, ekf, compute, sitl, mission_upload,
rendezvous, reliability, plus `machine`. A figure that cannot be measured in this tree is
null, and the section's `not_measured` says why; a section that fails records its error the
same way and the others still run. `--quick` uses smaller counts (under a minute) and fills
every key it can. `--markdown PATH` writes the table with each figure's goal (BENCHMARKS.md).

Wall-clock figures use `time.perf_counter` (benchmark code may read it) and come with a
baseline from the same process: the compute tick against a reference workload, the MAVSDK
upload against a bare pymavlink client; the CPU model is recorded from /proc/cpuinfo.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import platform
import sys
import time
import traceback
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tools")]

from bench_markdown import markdown  # noqa: E402
from bench_report import GOALS, table  # noqa: E402

Section = dict[str, Any]
THESIS_KEYS = ("time_s", "final_error_m", "max_abs_pitch_deg", "max_abs_roll_deg")
LIMIT_TIME_S = 36.1  # SPEC §10: 18.03 m at 0.5 m/s
QUICK_NEES_RUNS = 4


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> Section:
    from bench_compute import reference_us

    return {
        # a fixed pure-Python workload timed here: divide any wall-clock figure by it to
        # compare runs on different or differently loaded machines
        "reference_us": reference_us(),
        "cpu_model": cpu_model(),
        "cpus": os.cpu_count(),
        "load_average": list(os.getloadavg()),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "date_utc": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
    }


def thesis_scenario(quick: bool, run_dir: Path) -> Section:
    from bench_planar import thesis_planar
    from bench_sitl import sitl_runs

    runs, reason = sitl_runs(quick, run_dir)
    out: Section = {"limit_time_s": LIMIT_TIME_S}
    for name in ("perfect", "realistic"):
        run = runs.get(name)
        extra = ("completed", "realtime_factor", "estimate_rms_error_m")
        done = bool(run and run.get("completed") is True)
        out[name] = {
            # the mission's own window, AUTO to complete; none if it never completed
            "time_s": run.get("sim_time_s") if run and done else None,
            **{k: run.get(k) if run else None for k in (*THESIS_KEYS[1:], *extra)},
        }
    out["planar_perfect"] = thesis_planar()
    if reason:
        out["not_measured"] = f"PyBullet end-to-end runs: {reason}"
    out["_sitl_runs"] = runs
    return out


def tracking(quick: bool) -> Section:
    from bench_planar import tracking as run

    return run(quick)


def suspension(quick: bool) -> Section:
    from bench_physics import suspension as run

    return run(quick)


def traction(quick: bool) -> Section:
    from bench_physics import traction as run

    return run(quick)


def ekf(quick: bool) -> Section:
    from sitl_bridge.sensors import evaluate as evaluation

    # The consistency test's Monte Carlo count is NEES_RUNS (16); --quick runs 4, whose band
    # `nees_band(2, runs)` widens to match, so the verdict stays a fair one.
    runs = QUICK_NEES_RUNS if quick else evaluation.NEES_RUNS
    figures = evaluation.evaluate(seed=0, nees_runs=runs)
    keys = ("ekf_rmse_m", "gps_rmse_m", "glitch_max_error_m", "outage_drift_m", "nees_in_band")
    out: Section = {k: figures[k] for k in keys}
    out.update({k: v for k, v in figures.items() if k not in keys})
    out["nees_runs"] = runs
    return out


def compute(quick: bool) -> Section:
    from bench_compute import tick_figures

    out = tick_figures(1000 if quick else 10_000)
    out["cpu_model"] = cpu_model()
    return out


def sitl(quick: bool, thesis: Section | None, compute: Section | None) -> Section:
    """Real-time factors: the thesis runs end to end (companion in lockstep), the plant alone.

    `realtime_factor` is the perfect-sensor run's (truth state, so the estimator's cost is
    not in it), `realtime_factor_ekf` the realistic run's; the runner measures both over the
    mission window. The plant alone is the baseline: the ratio of the two is what the
    companion, the wire and the bridge's MAVLink and RoboClaw emulation cost. The bridge's own
    CPU per lockstep tick, split into physics, telemetry and the rest, is measured in-process
    with no companion answering (tools/bench_sitl_tick.py), and a tick's RoboClaw traffic at
    both ends with the companion's own driver.

    `lockstep_ceiling` bounds what strict lockstep can reach on this machine: the control
    period over the CPU a tick cannot overlap (the bridge up to LS_TICK, the companion's tick,
    without the estimator for the truth-state run, and the serial traffic at both ends),
    leaving out the companion's MAVLink, the context switches and the ground station."""
    from bench_physics import physics_rtf
    from bench_sitl_tick import serial_tick_cpu, tick_cpu

    physics, physics_median = physics_rtf(quick)
    out: Section = {
        "realtime_factor": None,
        "physics_realtime_factor": physics,
        "physics_realtime_factor_median": physics_median,
    }
    ticks = 200 if quick else 1000
    split = tick_cpu(ticks)
    for key in (
        "tick_cpu_ms",
        "to_ls_tick_cpu_ms",
        "physics_cpu_ms",
        "telemetry_cpu_ms",
        "rest_cpu_ms",
    ):
        out[f"bridge_{key}"] = split[key]
    out.update(serial_tick_cpu(ticks))
    out.update(_lockstep_ceilings(out, compute or {}))
    runs = (thesis or {}).get("_sitl_runs") or {}
    for name, key in (("perfect", "realtime_factor"), ("realistic", "realtime_factor_ekf")):
        run = runs.get(name)
        out[key] = run.get("realtime_factor") if run else None
    if out["realtime_factor"] is None:
        reasons = [
            out.get("not_measured"),
            "realtime_factor: "
            + str((thesis or {}).get("not_measured", "the end-to-end runner gave no figure")),
        ]
        out["not_measured"] = "; ".join(r for r in reasons if r)
    elif physics > 0.0:
        out["fraction_of_physics"] = float(out["realtime_factor"]) / physics
    return out


def _lockstep_ceilings(sitl: Section, compute: Section) -> Section:
    """Control period over the CPU of a tick that strict lockstep serialises (sitl's doc)."""
    from companion.params import load_runtime

    tick_us, estimator_us = compute.get("tick_cpu_median_us"), compute.get("estimator_median_us")
    if tick_us is None or estimator_us is None:
        return {
            "lockstep_ceiling": None,
            "lockstep_ceiling_ekf": None,
            "not_measured": "lockstep_ceiling: the compute section gave no companion tick",
        }
    period_ms = 1e3 / load_runtime().loop.control_rate_hz
    wire_ms = (
        sitl["bridge_to_ls_tick_cpu_ms"]
        + sitl["serial_bridge_cpu_ms_per_tick"]
        + sitl["serial_companion_cpu_ms_per_tick"]
    )
    return {
        "lockstep_ceiling": period_ms / (wire_ms + (tick_us - estimator_us) / 1e3),
        "lockstep_ceiling_ekf": period_ms / (wire_ms + tick_us / 1e3),
    }


def mission_upload(quick: bool) -> Section:
    from bench_sitl import mission_upload as run

    return run(quick)


def rendezvous(quick: bool) -> Section:
    """Issue 10's meetings in SITL (tools/bench_rendezvous.py): the bridge with its drone, the
    companion with its drone link, a GCS commanding each meeting; simulated seconds."""
    from bench_rendezvous import rendezvous as run

    return run(quick)


def reliability(quick: bool) -> Section:
    """The reliability summary of issue 11, counted by `tools/reliability.py` running its
    checks (RoboClaw faults, bad mission files, items and parameters, four fuzz runs)."""
    if not (REPO / "tools" / "reliability.py").exists():
        keys = (
            "faults_injected",
            "faults_survived",
            "bad_inputs",
            "bad_inputs_refused",
            "fuzz_frames",
            "crashes",
            "data_lost",
        )
        out: Section = dict.fromkeys(keys)
        out["not_measured"] = "tools/reliability.py is not in the tree (issue 11)"
        return out
    from reliability import reliability_summary

    return dict(reliability_summary(quick))


# Empty sections in the shape the JSON promises, for a section that raised.
SHAPES: dict[str, tuple[str, ...]] = {
    "tracking": ("l1_xtrack_rms_m", "pure_pursuit_xtrack_rms_m"),
    "suspension": ("active_rms_pitch_deg", "passive_rms_pitch_deg"),
    "traction": (
        "load_slip_energy_j",
        "equal_slip_energy_j",
        "load_mean_slip_ratio",
        "equal_mean_slip_ratio",
    ),
    "ekf": ("ekf_rmse_m", "gps_rmse_m", "glitch_max_error_m", "outage_drift_m", "nees_in_band"),
    "compute": ("tick_median_us", "tick_p99_us", "cpu_model"),
    "sitl": ("realtime_factor", "physics_realtime_factor", "lockstep_ceiling"),
    "mission_upload": ("seconds",),
    "rendezvous": ("midpoint_time_s", "min_time_s", "final_separation_m"),
}


def _failed(name: str, exc: BaseException) -> Section:
    logging.getLogger("bench").error("%s failed:\n%s", name, traceback.format_exc())
    out: Section = dict.fromkeys(SHAPES.get(name, ()))
    if name == "thesis_scenario":
        out = {
            "limit_time_s": LIMIT_TIME_S,
            "perfect": dict.fromkeys(THESIS_KEYS),
            "realistic": dict.fromkeys(THESIS_KEYS),
        }
    out["not_measured"] = f"failed: {type(exc).__name__}: {exc}"
    return out


def run_all(quick: bool, run_dir: Path, only: set[str] | None = None) -> Section:
    results: Section = {"quick": quick, "machine": machine()}
    plan: list[tuple[str, Callable[[], Section]]] = [
        ("thesis_scenario", lambda: thesis_scenario(quick, run_dir)),
        ("tracking", lambda: tracking(quick)),
        ("suspension", lambda: suspension(quick)),
        ("traction", lambda: traction(quick)),
        ("ekf", lambda: ekf(quick)),
        ("compute", lambda: compute(quick)),
        ("sitl", lambda: sitl(quick, results.get("thesis_scenario"), results.get("compute"))),
        ("mission_upload", lambda: mission_upload(quick)),
        ("rendezvous", lambda: rendezvous(quick)),
        ("reliability", lambda: reliability(quick)),
    ]
    for name, fn in plan:
        if only and name not in only:
            continue
        t0 = time.perf_counter()
        try:
            section = fn()
        except Exception as exc:  # one broken room must not hide every other figure
            section = _failed(name, exc)
        section["bench_wall_s"] = time.perf_counter() - t0
        results[name] = section
        print(f"  {name}: {section['bench_wall_s']:.1f} s", file=sys.stderr, flush=True)
    results["machine"]["load_average_end"] = list(os.getloadavg())
    thesis = results.get("thesis_scenario")
    if isinstance(thesis, dict):
        thesis.pop("_sitl_runs", None)
    return results


def _clean(value: Any) -> Any:
    """JSON has no NaN or infinity: they become null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--quick", action="store_true", help="smaller counts, under a minute")
    parser.add_argument(
        "--json",
        type=Path,
        default=REPO / "runs" / "bench.json",
        help="where to write the JSON results",
    )
    parser.add_argument(
        "--markdown",
        type=Path,
        default=None,
        help="also write the table with goals here (e.g. BENCHMARKS.md)",
    )
    parser.add_argument(
        "--only",
        action="append",
        choices=sorted(GOALS),
        default=None,
        help="run only this section (repeatable)",
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    run_dir = args.json.parent / f"{args.json.stem}-sitl"
    results = _clean(run_all(args.quick, run_dir, set(args.only) if args.only else None))
    args.json.write_text(json.dumps(results, indent=2, sort_keys=False) + "\n")
    print(table(results))
    print(f"\nJSON: {args.json}")
    if args.markdown:
        args.markdown.write_text(markdown(results))
        print(f"Markdown: {args.markdown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
