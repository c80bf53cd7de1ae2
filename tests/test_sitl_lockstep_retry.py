"""Lockstep retransmission (sitl_bridge/README.md, "Clock and lockstep"): the bridge's rule for
repeating LS_TICK, and the companion's for answering a repeat without running the tick again."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from companion.clock import ManualClock
from companion.link.lockstep import LockstepClient
from sitl_bridge.mavlink.lockstep import Lockstep, tick_message


def test_ls_tick_is_repeated_every_retry_interval_until_its_answer() -> None:
    rule = Lockstep(timeout_s=1.0, retry_s=0.05)
    rule.sent(1, wall_s=0.0)
    assert not rule.resend_due(0.2)  # no companion yet: the hold repeats tick 1 itself
    rule.done(1)
    rule.sent(2, wall_s=1.0)
    assert not rule.resend_due(1.04) and rule.wait_s(1.04, 0.01) == pytest.approx(0.01)
    assert rule.wait_s(1.045, 0.01) == pytest.approx(0.005)
    assert rule.resend_due(1.05)
    rule.resent(1.05)
    assert not rule.resend_due(1.09) and rule.resend_due(1.1)
    rule.done(1)  # a second answer to an older tick changes nothing
    assert not rule.may_step(1.5) and rule.resends == 1
    rule.done(2)
    assert rule.may_step(1.5) and not rule.resend_due(2.0)
    # The timeout still counts from the first LS_TICK, however many copies went out.
    rule.sent(3, wall_s=2.0)
    for wall_s in (2.05, 2.1, 2.15):
        rule.resent(wall_s)
    assert not rule.may_step(2.99) and rule.may_step(3.01) and not rule.synced
    assert not rule.resend_due(3.2)  # companion dead: real-time pace, no more copies


def test_without_a_retry_interval_nothing_is_repeated() -> None:
    rule = Lockstep(timeout_s=1.0)
    rule.sent(1, wall_s=0.0)
    rule.done(1)
    rule.sent(2, wall_s=1.0)
    assert not rule.resend_due(1.9) and rule.wait_s(1.95, 0.01) == pytest.approx(0.01)


@dataclass
class Sent:
    """A pymavlink encoder stand-in that keeps what the client sends."""

    done: list[tuple[int, int]] = field(default_factory=list)

    def named_value_int_send(self, time_boot_ms: int, name: bytes, value: int) -> None:
        assert name == b"LS_DONE"
        self.done.append((value, time_boot_ms))


def _ticks(*ks: int) -> list[mav.MAVLink_message]:
    return [tick_message(k, k * 0.02) for k in ks]


def test_the_companion_runs_each_tick_once_and_answers_its_repeats() -> None:
    clock, sent = ManualClock(), Sent()
    client = LockstepClient(clock)
    tick = client.take(_ticks(1))
    assert tick is not None and tick.k == 1 and clock.now_s() == pytest.approx(0.02)
    client.done(sent, tick)
    # LS_DONE 1 was lost: the bridge repeats LS_TICK 1. Not run again, answered again.
    assert client.take(_ticks(1)) is None
    assert client.answer_repeat(sent) and sent.done == [(1, 20), (1, 20)]
    assert not client.answer_repeat(sent)  # once per copy heard
    # Several copies and the next tick in one read: the next tick runs, no re-answer needed.
    tick = client.take(_ticks(1, 1, 2))
    assert tick is not None and tick.k == 2
    assert not client.answer_repeat(sent)
    # A copy of tick 2 heard while tick 2 still runs is answered by tick 2's own LS_DONE.
    assert client.take(_ticks(2)) is None
    assert not client.answer_repeat(sent)
    client.done(sent, tick)
    assert sent.done[-1] == (2, 40) and len(sent.done) == 3
    # A stale copy of an older tick is ignored; the clock never goes back.
    assert client.take(_ticks(1)) is None and not client.answer_repeat(sent)
    assert clock.now_s() == pytest.approx(0.04)
    # Ticks the bridge stepped without us (its timeout) are counted, and the newest runs.
    tick = client.take(_ticks(5, 4))
    assert tick is not None and tick.k == 5 and client.ticks_skipped == 2
    assert client.repeats_answered == 1
