"""`tools/bench.py --quick` runs and writes valid JSON with the documented keys.

Benchmarks are not tests: no figure is held to a threshold here (wall-clock figures depend on
the machine). What is checked is the contract of the output: every key the benchmark issue
names is present, nested as documented, holds a number (or a boolean where it is a verdict)
or null, and a null always comes with the section's reason.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.sim  # starts the bridge and MAVSDK, and the PyBullet rover

THESIS_RUN = ("time_s", "final_error_m", "max_abs_pitch_deg", "max_abs_roll_deg")
DOCUMENTED: dict[str, tuple[str, ...]] = {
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
    "reliability": (
        "faults_injected",
        "faults_survived",
        "bad_inputs",
        "bad_inputs_refused",
        "fuzz_frames",
        "crashes",
        "data_lost",
    ),
}
TEXT_KEYS = {"cpu_model"}
VERDICT_KEYS = {"nees_in_band"}


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    done = subprocess.run(
        [sys.executable, str(REPO / "tools" / "bench.py"), "--quick", "--json", str(out)],
        cwd=REPO,
        capture_output=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr.decode()[-3000:]
    assert "Traceback" not in done.stderr.decode(), done.stderr.decode()[-3000:]
    data: dict[str, Any] = json.loads(out.read_text())  # valid JSON, or this raises
    return data


def _check_value(section: dict[str, Any], key: str, where: str) -> None:
    assert key in section, f"{where}: {key} missing"
    value = section[key]
    if value is None:
        assert section.get("not_measured"), f"{where}.{key} is null without a reason"
    elif key in TEXT_KEYS:
        assert isinstance(value, str) and value
    elif key in VERDICT_KEYS:
        assert isinstance(value, bool), f"{where}.{key} = {value!r}"
    else:
        assert isinstance(value, int | float) and not isinstance(value, bool), (where, key)
        assert math.isfinite(value), f"{where}.{key} = {value}"


def test_every_documented_key_is_there_with_a_number_or_a_reasoned_null(
    results: dict[str, Any],
) -> None:
    assert results["quick"] is True
    thesis = results["thesis_scenario"]
    assert thesis["limit_time_s"] == pytest.approx(36.1)
    for setup in ("perfect", "realistic"):
        run = thesis[setup]
        for key in THESIS_RUN:
            assert key in run, f"thesis_scenario.{setup}.{key} missing"
            if run[key] is None:
                assert thesis.get("not_measured"), f"thesis_scenario.{setup}.{key}: no reason"
            else:
                assert isinstance(run[key], int | float) and math.isfinite(run[key])
    for name, keys in DOCUMENTED.items():
        for key in keys:
            _check_value(results[name], key, name)


def test_the_figures_this_tree_can_measure_are_measured(results: dict[str, Any]) -> None:
    # Every room these sections measure has landed: a null here is a broken benchmark.
    measured = {
        "tracking": DOCUMENTED["tracking"],
        "suspension": DOCUMENTED["suspension"],
        "traction": DOCUMENTED["traction"],
        "ekf": DOCUMENTED["ekf"],
        "compute": DOCUMENTED["compute"],
        "sitl": ("physics_realtime_factor", "bridge_tick_cpu_ms", "bridge_physics_cpu_ms"),
        "mission_upload": ("seconds",),
        "reliability": DOCUMENTED["reliability"],
    }
    for name, keys in measured.items():
        for key in keys:
            assert results[name][key] is not None, (name, key, results[name].get("not_measured"))
    planar = results["thesis_scenario"]["planar_perfect"]
    assert planar["time_s"] is not None and planar["final_error_m"] is not None
    assert results["compute"]["ticks"] >= 1000
    assert results["mission_upload"]["verified_items"] == results["mission_upload"]["items"]


def test_the_machine_is_named(results: dict[str, Any]) -> None:
    m = results["machine"]
    assert isinstance(m["cpu_model"], str) and m["cpu_model"]
    assert isinstance(m["cpus"], int) and m["cpus"] >= 1
