"""`sitl_bridge.process.interrupt`: Ctrl-C first, SIGKILL after the grace."""

from __future__ import annotations

import signal
import subprocess
import sys

from sitl_bridge.process import interrupt


def _child(code: str) -> subprocess.Popen[bytes]:
    process = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE)
    assert process.stdout is not None and process.stdout.readline() == b"ready\n"
    return process


def test_a_process_that_ends_on_sigint_gives_its_own_status() -> None:
    code = (
        "import signal, sys, time\n"
        "signal.signal(signal.SIGINT, lambda *_: sys.exit(3))\n"
        "print('ready', flush=True)\n"
        "time.sleep(30)\n"
    )
    assert interrupt(_child(code), grace_s=5.0) == 3


def test_a_process_that_ignores_sigint_is_killed_after_the_grace() -> None:
    code = (
        "import signal, time\n"
        "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
        "print('ready', flush=True)\n"
        "time.sleep(30)\n"
    )
    assert interrupt(_child(code), grace_s=0.3) == -signal.SIGKILL


def test_an_ended_process_is_left_alone() -> None:
    process = _child("print('ready', flush=True)")
    process.wait()
    assert interrupt(process) == 0
