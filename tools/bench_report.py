"""The benchmark's table: every figure with its goal (from the issues) and whether it is met."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["GOALS", "ROWS", "Row", "cells", "table"]

Results = dict[str, Any]


@dataclass(frozen=True)
class Row:
    section: str
    key: str  # dotted inside the section
    label: str
    fmt: str
    goal: str
    met: Callable[[Any, Results], bool] | None = None  # None: no target, reported only


def _get(results: Results, section: str, key: str) -> Any:
    node: Any = results.get(section)
    for part in key.split("."):
        if not isinstance(node, dict):
            return None
        node = node.get(part)
    return node


def _num(results: Results, section: str, key: str) -> float | None:
    v = _get(results, section, key)
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None


def _le(bound: float) -> Callable[[Any, Results], bool]:
    return lambda v, _r: v <= bound


def _ge(bound: float) -> Callable[[Any, Results], bool]:
    return lambda v, _r: v >= bound


def _below(section: str, key: str, factor: float | None = None) -> Callable[[Any, Results], bool]:
    """Strictly below the other figure, or at most `factor` times it."""

    def check(v: Any, r: Results) -> bool:
        other = _num(r, section, key)
        if other is None:
            return False
        return v < other if factor is None else v <= factor * other

    return check


ROWS: tuple[Row, ...] = (
    Row(
        "thesis_scenario",
        "perfect.completed",
        "thesis, PyBullet, perfect + truth: completed",
        "{}",
        "true (issue 9)",
        lambda v, _r: v is True,
    ),
    Row(
        "thesis_scenario",
        "perfect.time_s",
        "  time (AUTO to complete)",
        "{:.2f} s",
        "≤ 42 s (issues 3, 9)",
        _le(42.0),
    ),
    Row(
        "thesis_scenario",
        "perfect.final_error_m",
        "  final error",
        "{:.3f} m",
        "≤ 0.10 m (issue 9)",
        _le(0.10),
    ),
    Row(
        "thesis_scenario",
        "perfect.max_abs_pitch_deg",
        "  max |pitch|",
        "{:.3f}°",
        "≤ 0.5° (issues 7, 9)",
        _le(0.5),
    ),
    Row(
        "thesis_scenario",
        "perfect.max_abs_roll_deg",
        "  max |roll|",
        "{:.3f}°",
        "≤ 0.5° (issues 7, 9)",
        _le(0.5),
    ),
    Row(
        "thesis_scenario",
        "realistic.completed",
        "thesis, PyBullet, realistic + EKF: completed",
        "{}",
        "true (issue 9)",
        lambda v, _r: v is True,
    ),
    Row(
        "thesis_scenario",
        "realistic.time_s",
        "  time (AUTO to complete)",
        "{:.2f} s",
        "≤ 42 s (issue 9)",
        _le(42.0),
    ),
    Row(
        "thesis_scenario",
        "realistic.final_error_m",
        "  final error",
        "{:.3f} m",
        "≤ 0.30 m (issues 8, 9)",
        _le(0.30),
    ),
    Row(
        "thesis_scenario",
        "realistic.max_abs_pitch_deg",
        "  max |pitch|",
        "{:.3f}°",
        "≤ 0.5° (issue 9)",
        _le(0.5),
    ),
    Row(
        "thesis_scenario",
        "realistic.max_abs_roll_deg",
        "  max |roll|",
        "{:.3f}°",
        "≤ 0.5° (issue 9)",
        _le(0.5),
    ),
    Row(
        "thesis_scenario",
        "planar_perfect.time_s",
        "thesis, planar model, perfect: time",
        "{:.2f} s",
        "≤ 42 s, floor 36.1 s (issue 3)",
        _le(42.0),
    ),
    Row(
        "thesis_scenario",
        "planar_perfect.final_error_m",
        "  final error",
        "{:.3f} m",
        "≤ 0.10 m (issue 3)",
        _le(0.10),
    ),
    Row(
        "tracking",
        "square_l1_xtrack_rms_m",
        "20 m square, L1: cross-track RMS",
        "{:.3f} m",
        "≤ 0.05 m (issue 3)",
        _le(0.05),
    ),
    Row(
        "tracking",
        "square_pure_pursuit_xtrack_rms_m",
        "  pure pursuit (PX4-style)",
        "{:.3f} m",
        "baseline",
    ),
    Row(
        "tracking",
        "slalom_l1_xtrack_rms_m",
        "slalom, L1: cross-track RMS",
        "{:.3f} m",
        "< pure pursuit",
        _below("tracking", "slalom_pure_pursuit_xtrack_rms_m"),
    ),
    Row(
        "tracking",
        "slalom_pure_pursuit_xtrack_rms_m",
        "  pure pursuit (PX4-style)",
        "{:.3f} m",
        "baseline",
    ),
    Row(
        "tracking",
        "l1_xtrack_rms_m",
        "both paths, L1: cross-track RMS",
        "{:.3f} m",
        "< pure pursuit",
        _below("tracking", "pure_pursuit_xtrack_rms_m"),
    ),
    Row(
        "tracking",
        "pure_pursuit_xtrack_rms_m",
        "  pure pursuit (PX4-style)",
        "{:.3f} m",
        "baseline",
    ),
    Row(
        "suspension",
        "active_rms_pitch_deg",
        "bumps, active suspension: pitch RMS",
        "{:.3f}°",
        "≤ 1/3 of legs held (issue 7)",
        _below("suspension", "passive_rms_pitch_deg", 1.0 / 3.0),
    ),
    Row("suspension", "passive_rms_pitch_deg", "  legs held at nominal", "{:.3f}°", "baseline"),
    Row(
        "traction",
        "load_slip_energy_j",
        "thesis drive, load split: slip energy",
        "{:.2f} J",
        "< equal split (issue 7)",
        _below("traction", "equal_slip_energy_j"),
    ),
    Row("traction", "equal_slip_energy_j", "  equal split", "{:.2f} J", "baseline"),
    Row(
        "traction",
        "load_mean_slip_ratio",
        "  load split: mean slip ratio",
        "{:.3f}",
        "< equal split",
        _below("traction", "equal_mean_slip_ratio"),
    ),
    Row("traction", "equal_mean_slip_ratio", "  equal split", "{:.3f}", "baseline"),
    Row(
        "ekf",
        "ekf_rmse_m",
        "EKF position RMSE",
        "{:.3f} m",
        "≤ 0.5 × GPS-only (issue 8)",
        _below("ekf", "gps_rmse_m", 0.5),
    ),
    Row("ekf", "gps_rmse_m", "  GPS-only", "{:.3f} m", "baseline"),
    Row(
        "ekf",
        "glitch_max_error_m",
        "20 m GPS jump for 5 s: max error",
        "{:.3f} m",
        "≤ 1 m (issue 8)",
        _le(1.0),
    ),
    Row(
        "ekf", "outage_drift_m", "30 s GPS outage: drift", "{:.3f} m", "≤ 1.5 m (issue 8)", _le(1.5)
    ),
    Row(
        "ekf",
        "nees_in_band",
        "NEES in its 95 % χ² band",
        "{}",
        "true (issue 8)",
        lambda v, _r: v is True,
    ),
    Row("compute", "tick_median_us", "companion tick: median", "{:.0f} µs", "reported"),
    Row(
        "compute",
        "tick_p99_us",
        "  p99",
        "{:.0f} µs",
        "< 20 000 µs (50 Hz loop, issue 5)",
        _le(20_000.0),
    ),
    Row(
        "compute",
        "tick_per_reference",
        "  median / reference workload",
        "{:.2f}",
        "reported (machine-independent)",
    ),
    Row(
        "sitl",
        "realtime_factor",
        "SITL, companion in lockstep: real-time factor",
        "{:.1f}×",
        "≥ 20× (issue 9)",
        _ge(20.0),
    ),
    Row(
        "sitl",
        "realtime_factor_ekf",
        "  with realistic sensors and the EKF",
        "{:.1f}×",
        "≥ 20× (issue 9)",
        _ge(20.0),
    ),
    Row("sitl", "bridge_tick_cpu_ms", "bridge CPU per lockstep tick", "{:.2f} ms", "reported"),
    Row("sitl", "bridge_to_ls_tick_cpu_ms", "  of it before LS_TICK", "{:.2f} ms", "reported"),
    Row("sitl", "bridge_physics_cpu_ms", "  of it the physics", "{:.2f} ms", "reported"),
    Row("sitl", "bridge_telemetry_cpu_ms", "  of it the telemetry", "{:.2f} ms", "reported"),
    Row(
        "sitl",
        "serial_bridge_cpu_ms_per_tick",
        "a tick's RoboClaw traffic: bridge CPU",
        "{:.2f} ms",
        "reported",
    ),
    Row("sitl", "serial_companion_cpu_ms_per_tick", "  companion CPU", "{:.2f} ms", "reported"),
    Row("sitl", "lockstep_ceiling", "strict-lockstep ceiling", "{:.1f}×", "bound on the 20× above"),
    Row("sitl", "lockstep_ceiling_ekf", "  with the EKF", "{:.1f}×", "bound on the 20× above"),
    Row(
        "sitl",
        "physics_realtime_factor",
        "PyBullet rover alone: real-time factor",
        "{:.1f}×",
        "≥ 50× (issue 6)",
        _ge(50.0),
    ),
    Row("mission_upload", "seconds", "MAVSDK upload + verify", "{:.3f} s", "reported"),
    Row("mission_upload", "pymavlink_seconds", "  bare pymavlink client", "{:.3f} s", "baseline"),
    Row(
        "rendezvous",
        "midpoint_time_s",
        "rendezvous at the midpoint: time",
        "{:.1f} s",
        "within 20 % of geometry (issue 10)",
        lambda v, r: (
            (p := _num(r, "rendezvous", "midpoint_predicted_s")) is not None
            and abs(v - p) <= 0.2 * p
        ),
    ),
    Row(
        "rendezvous",
        "min_time_s",
        "  minimum-time meeting",
        "{:.1f} s",
        "≥ 3× faster than midpoint (issue 10)",
        lambda v, r: (m := _num(r, "rendezvous", "midpoint_time_s")) is not None and 3 * v <= m,
    ),
    Row(
        "rendezvous",
        "final_separation_m",
        "  final separation",
        "{:.2f} m",
        "≤ 1.0 m (issue 10)",
        _le(1.0),
    ),
    Row(
        "reliability",
        "faults_survived",
        "reliability: RoboClaw faults survived",
        "{}",
        "all injected (issue 11)",
        lambda v, r: v == _num(r, "reliability", "faults_injected"),
    ),
    Row("reliability", "faults_injected", "  faults injected", "{}", "reported"),
    Row(
        "reliability",
        "bad_inputs_refused",
        "  bad inputs refused",
        "{}",
        "all (issue 11)",
        lambda v, r: v == _num(r, "reliability", "bad_inputs"),
    ),
    Row("reliability", "bad_inputs", "  bad inputs", "{}", "reported"),
    Row(
        "reliability",
        "fuzz_frames",
        "  fuzz frames",
        "{}",
        "≥ 40 000: 10 000 per input (issue 11)",
        _ge(40_000),
    ),
    Row("reliability", "crashes", "  crashes", "{}", "0 (issue 11)", lambda v, _r: v == 0),
    Row("reliability", "data_lost", "  data lost", "{}", "0 (issue 11)", lambda v, _r: v == 0),
)

GOALS: tuple[str, ...] = tuple(dict.fromkeys(r.section for r in ROWS))


def cells(row: Row, results: Results) -> tuple[str, str]:
    value = _get(results, row.section, row.key)
    if value is None:
        reason = _get(results, row.section, "not_measured") or "no figure"
        return f"not measured: {reason}", "—"
    shown = row.fmt.format(value)
    if row.met is None:
        return shown, "—"
    try:
        return shown, "yes" if row.met(value, results) else "NO"
    except TypeError:
        return shown, "—"


def table(results: Results) -> str:
    lines = []
    m = results.get("machine", {})
    lines.append(
        f"Anacleto benchmarks{' (quick)' if results.get('quick') else ''}: "
        f"{m.get('cpu_model')}, {m.get('cpus')} CPUs, {m.get('date_utc')}"
    )
    for row in ROWS:
        shown, met = cells(row, results)
        if shown.startswith("not measured"):
            shown = shown[:60]
        lines.append(f"  {row.label:<46} {shown:<24} {row.goal:<34} {met}")
    return "\n".join(lines)
