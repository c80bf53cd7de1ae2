"""Failsafe recovery (issue 11): after an autopilot link loss while armed the rover stays
stopped when the link returns until another mode or a disarm, or resumes by parameter; the
navigation failsafe (the estimate's uncertainty above its bound) follows the same rules."""

from __future__ import annotations

from companion.link.modes import Mode
from companion.runtime.behaviour import PositionHold, Recovery, position_hold_step, recovery_step


def _run(steps: list[tuple[bool, bool, Mode]], resume: bool) -> tuple[Recovery, list[str]]:
    state, said = Recovery(), []
    for connected, armed, mode in steps:
        state, text = recovery_step(state, connected, armed, mode, resume)
        if text is not None:
            said.append(text)
    return state, said


def test_link_back_stays_stopped_until_another_mode() -> None:
    state, said = _run([(True, True, Mode.AUTO), (False, True, Mode.AUTO)], resume=False)
    assert state.lost_armed and state.stopped_in is None and said == []
    state, text = recovery_step(state, True, True, Mode.AUTO, False)
    assert state.stopped_in is Mode.AUTO and text and "stopped" in text and "link" in text
    state, text = recovery_step(state, True, True, Mode.AUTO, False)
    assert state.stopped_in is Mode.AUTO and text is None  # same mode: still stopped
    state, text = recovery_step(state, True, True, Mode.HOLD, False)
    assert state == Recovery() and text and "cleared" in text


def test_disarm_clears_the_stop() -> None:
    state, _ = _run([(False, True, Mode.AUTO), (True, True, Mode.AUTO)], resume=False)
    assert state.stopped_in is Mode.AUTO
    state, _ = recovery_step(state, True, False, Mode.AUTO, False)
    assert state == Recovery()


def test_resume_on_recovery_carries_on_and_says_so() -> None:
    state, said = _run([(False, True, Mode.AUTO), (True, True, Mode.AUTO)], resume=True)
    assert state == Recovery() and len(said) == 1 and "resuming AUTO" in said[0]


def test_a_loss_while_disarmed_stops_nothing() -> None:
    state, said = _run([(False, False, Mode.AUTO), (True, False, Mode.AUTO)], resume=False)
    assert state.stopped_in is None and said == []


# --- the navigation failsafe: the estimate's uncertainty above its bound -------------------


def _hold(
    steps: list[tuple[bool, bool, Mode]], resume: bool
) -> tuple[PositionHold, list[str], list[bool]]:
    state, said, stopped = PositionHold(), [], []
    for position_ok, armed, mode in steps:
        state, text = position_hold_step(state, position_ok, "sigma 2.6 m", armed, mode, resume)
        stopped.append(state.stopped)
        if text is not None:
            said.append(text)
    return state, said, stopped


def test_unfit_position_holds_and_says_why_once() -> None:
    _, said, stopped = _hold(
        [(True, True, Mode.AUTO), (False, True, Mode.AUTO), (False, True, Mode.AUTO)], False
    )
    assert stopped == [False, True, True]
    assert said == ["companion: holding, sigma 2.6 m"]


def test_position_back_stays_stopped_until_another_mode() -> None:
    state, said, stopped = _hold(
        [
            (False, True, Mode.AUTO),
            (True, True, Mode.AUTO),
            (True, True, Mode.AUTO),
            (True, True, Mode.HOLD),
        ],
        False,
    )
    assert stopped == [True, True, True, False]
    assert said[1] == "companion: position fit again, stopped until a mode is set (AUTO now)"
    assert said[2] == "companion: mode HOLD set, position hold cleared"
    assert state == PositionHold()


def test_position_back_resumes_by_parameter_and_says_so() -> None:
    _, said, stopped = _hold([(False, True, Mode.AUTO), (True, True, Mode.AUTO)], True)
    assert stopped == [True, False]
    assert said[-1] == "companion: position fit again, resuming AUTO"


def test_position_back_while_disarmed_leaves_nothing_to_clear() -> None:
    state, _, stopped = _hold([(False, False, Mode.AUTO), (True, False, Mode.AUTO)], False)
    assert stopped == [True, False] and state == PositionHold()
