"""`companion.stop_signals`: SIGINT and SIGTERM stop a program, and are ignored once it has.

The late signal is sent from an object's finaliser, so it lands while the interpreter exits:
the moment a supervisor's stop hits a program that has just ended on its own.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

LATE_SIGNAL = (
    "import os, signal\n"
    "class Late:\n"
    "    def __del__(self, kill=os.kill, pid=os.getpid(), sig=signal.{sig}):\n"
    "        kill(pid, sig)\n"
    "late = Late()\n"
)


def _run(code: str) -> subprocess.CompletedProcess[bytes]:
    return subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, timeout=30, check=False
    )


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_a_signal_inside_the_block_calls_stop(sig: str) -> None:
    code = (
        "import os, signal, threading\n"
        "from companion.stop_signals import stop_on_signals\n"
        "stopped = threading.Event()\n"
        "with stop_on_signals(stopped.set):\n"
        f"    os.kill(os.getpid(), signal.{sig})\n"
        "    assert stopped.wait(5)\n"
        "print('stopped')\n"
    )
    done = _run(code)
    assert (done.returncode, done.stdout, done.stderr) == (0, b"stopped\n", b"")


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_a_signal_during_the_exit_after_the_block_changes_nothing(sig: str) -> None:
    code = (
        LATE_SIGNAL.format(sig=sig)
        + "from companion.stop_signals import stop_on_signals\n"
        + "with stop_on_signals(lambda: None):\n"
        + "    pass\n"
    )
    done = _run(code)
    assert (done.returncode, done.stderr) == (0, b"")


def test_without_it_the_late_signal_breaks_the_exit() -> None:
    # What the test above guards against: a Python handler still set as the interpreter exits.
    code = LATE_SIGNAL.format(sig="SIGINT") + "signal.signal(signal.SIGINT, lambda *_: None)\n"
    done = _run(code)
    assert done.returncode != 0 or b"race condition" in done.stderr
