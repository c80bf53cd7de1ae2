"""anacleto-companion's command line: every option with its default, config file, clear errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from companion.cli import _with_config, build_parser

OPTIONS = (
    "--autopilot",
    "--baud",
    "--lockstep",
    "--ports-file",
    "--params",
    "--state-source",
    "--actuators",
    "--log-dir",
    "--state-dir",
    "--log-level",
    "--signing-key",
    "--config",
    "--drone-url",
)


def test_help_names_every_option_with_its_default() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "companion.cli", "--help"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    flat = " ".join(out.split())
    for option in OPTIONS:
        assert option in flat
    # SITL defaults match the bridge: it sends to UDP 14540, the companion listens there.
    assert "(default: udpin:0.0.0.0:14540)" in flat
    assert "(default: roboclaw)" in flat and "(default: ekf)" in flat
    assert flat.count("(default:") == len(OPTIONS)


def test_config_file_sets_defaults_and_the_command_line_wins(tmp_path: Path) -> None:
    config = tmp_path / "companion.yaml"
    config.write_text("autopilot: /dev/serial0\nbaud: 921600\nstate-source: autopilot\n")
    args = _with_config(build_parser(), ["--config", str(config), "--baud", "57600"])
    assert args.autopilot == "/dev/serial0" and args.baud == 57600


def test_unknown_config_key_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "companion.yaml"
    config.write_text("autopilto: /dev/serial0\n")
    with pytest.raises(SystemExit):
        _with_config(build_parser(), ["--config", str(config)])
    assert "unknown option 'autopilto'" in capsys.readouterr().err


def test_bad_parameter_directory_exits_with_the_reason(tmp_path: Path) -> None:
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "companion.cli",
            "--params",
            str(tmp_path / "nowhere"),
            "--log-dir",
            str(tmp_path / "logs"),
            "--actuators",
            "autopilot-outputs",
        ],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert proc.returncode == 1
    assert "nowhere/vehicle.yaml: cannot read parameter file" in proc.stderr
