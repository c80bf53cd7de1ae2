"""Signing with real clients (issue 11): MAVProxy with and without the key against the
`anacleto-sitl` process, and `tools/signing_key.py` creating and installing a key."""

from __future__ import annotations

import stat
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from test_security_signing import KEY, PASSPHRASE, ThreadBridge
from test_sitl_support import (
    REPO,
    SHARED,
    MavproxyConsole,
    free_udp_port,
    start_bridge,
    stop_bridge,
)

from companion.security import SigningKey, read_key_file, write_key_file
from sitl_bridge.mavlink.signing import SigningConfig

# --- MAVProxy against the anacleto-sitl process ---------------------------------------------


def _mavproxy(master: str) -> MavproxyConsole:
    console = MavproxyConsole.__new__(MavproxyConsole)
    mavproxy = Path(sys.executable).with_name("mavproxy.py")
    console.process = subprocess.Popen(
        [
            sys.executable,
            str(mavproxy),
            f"--master={master}",
            "--no-state",
            "--default-modules=wp,mode,arm,param,signing",
        ],
        cwd=REPO,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    console.output = ""
    return console


@pytest.fixture
def signed_process(tmp_path: Path) -> Iterator[int]:
    key_file = tmp_path / "rover.key"
    write_key_file(key_file, SigningKey(KEY))
    gcs = free_udp_port()
    log = tmp_path / "bridge.log"
    process = start_bridge(log, gcs, "--signing-key", str(key_file))
    try:
        yield gcs
    finally:
        stop_bridge(process, log)
    # The timestamp last signed with is saved on shutdown, so it never repeats.
    assert read_key_file(key_file).timestamp_10us > 0


def _arms(console: MavproxyConsole, attempts: int) -> bool:
    for _ in range(attempts):
        console.send("arm throttle")
        try:
            console.expect("ARMED", timeout=4.0)
            return True
        except AssertionError:
            continue
    return False


@pytest.mark.sim
def test_mavproxy_with_the_key_arms_and_uploads_without_it_cannot(signed_process: int) -> None:
    mission = SHARED / "ardupilot-autotest-rover1.waypoints"
    if not mission.exists():
        pytest.skip(f"shared mission files not found at {SHARED}")
    outsider = _mavproxy(f"udpin:127.0.0.1:{signed_process}")
    try:
        outsider.expect("online system 1")  # it sees the vehicle: signing is not encryption
        assert not _arms(outsider, attempts=1)
        outsider.send(f"wp load {mission}")
        with pytest.raises(AssertionError):
            outsider.expect("Sent all", timeout=4.0)
    finally:
        outsider.close()
    insider = _mavproxy(f"udpin:127.0.0.1:{signed_process}")
    try:
        insider.expect("online system 1")
        insider.send(f"signing key {PASSPHRASE}")
        insider.expect("Setup signing key")
        insider.send(f"wp load {mission}")
        insider.expect("Sent all")
        insider.expect("Got MISSION_ACK: TYPE_MISSION: ACCEPTED")
        assert _arms(insider, attempts=3)
    finally:
        insider.close()


# --- the key tool ---------------------------------------------------------------------------


def test_key_tool_creates_a_private_key_and_installs_it_with_setup_signing(tmp_path: Path) -> None:
    tool = REPO / "tools" / "signing_key.py"
    secret = tmp_path / "pass.txt"
    secret.write_text(PASSPHRASE + "\n")
    key_file = tmp_path / "rover.key"
    made = subprocess.run(
        [sys.executable, str(tool), "create", str(key_file), "--passphrase-file", str(secret)],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert made.returncode == 0, made.stderr
    assert read_key_file(key_file).key == KEY
    assert stat.S_IMODE(key_file.stat().st_mode) == 0o600
    again = subprocess.run(
        [sys.executable, str(tool), "create", str(key_file), "--passphrase-file", str(secret)],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert again.returncode == 2 and "exists" in again.stderr
    saved = tmp_path / "bridge.key"
    with ThreadBridge(SigningConfig(key_file=saved)) as b:
        done = subprocess.run(
            [
                sys.executable,
                str(tool),
                "install",
                str(key_file),
                "--url",
                f"udpin:127.0.0.1:{b.gcs_port}",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert done.returncode == 0, done.stdout + done.stderr
        assert b.guard.signing and read_key_file(saved).key == KEY
