"""The run log: the loop's internal state, one CSV row per tick, loadable in one line.

    rows = numpy.genfromtxt("run.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    frame = pandas.read_csv("run.csv")

Columns are fixed by the first row (SI units in the names); a later row missing a column
writes it empty, a new key in a later row is refused (a typed error naming it), so every row
lines up with the header. The tlog of the autopilot link is written beside it by the link.
"""

from __future__ import annotations

import csv
import math
import operator
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from itertools import compress
from pathlib import Path
from typing import IO, Any

from companion.mission.goal import Goal
from companion.params.wiring import Actuator
from companion.runtime.nav import NavState
from companion.runtime.pipeline import ControlOutput

__all__ = ["LoopCounters", "RunLog", "RunLogError", "tick_row"]

Value = float | int | str | bool


class RunLogError(ValueError):
    """A row that does not fit the log's columns."""


def _cell(value: Value) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.9g}"
    return str(value)


# csv's minimal quoting, for the text cells the fast path writes itself: a cell holding the
# delimiter, the quote or a line break is quoted, its quotes doubled.
_NEEDS_QUOTES = (",", '"', "\r", "\n")


def _quoted(text: str) -> str:
    if any(c in text for c in _NEEDS_QUOTES):
        return '"' + text.replace('"', '""') + '"'
    return text


def _spec(value: Value) -> str:
    """The %-format of a column, from its value in the first row (as `_cell` writes it)."""
    if isinstance(value, bool) or type(value) is int:
        return "%d"
    if isinstance(value, float):
        return "%.9g"
    return "%s"


class _RowFormat:
    """One %-template per row shape, built once: a row whose cells have the first row's types
    is written by a single `%` on a tuple instead of a call per cell; its NaN cells (empty in
    the log) pick the template, cached by where they are."""

    def __init__(self, columns: list[str], first: Mapping[str, Value]) -> None:
        self.keys = frozenset(columns)
        self.values: Callable[[Mapping[str, Value]], tuple[Value, ...]] = (
            operator.itemgetter(*columns) if len(columns) > 1 else lambda r: (r[columns[0]],)
        )
        self.types = tuple(type(first[c]) for c in columns)
        self._specs = [_spec(first[c]) for c in columns]
        self._text = [i for i, spec in enumerate(self._specs) if spec == "%s"]
        self._templates: dict[tuple[bool, ...], str] = {}

    def line(self, row: Mapping[str, Value]) -> str | None:
        """The row's CSV line, or None if its shape is not the first row's (the caller then
        writes it cell by cell)."""
        if row.keys() != self.keys:
            return None
        values = self.values(row)
        if tuple(map(type, values)) != self.types:
            return None
        if self._text:
            cells = list(values)
            for i in self._text:
                cells[i] = _quoted(str(cells[i]))
            values = tuple(cells)
        keep = tuple(map(operator.eq, values, values))  # False only at NaN
        template = self._templates.get(keep)
        if template is None:
            specs = (spec if kept else "" for spec, kept in zip(self._specs, keep, strict=True))
            template = self._templates[keep] = ",".join(specs) + "\r\n"
        return template % tuple(compress(values, keep))


@dataclass(frozen=True)
class LoopCounters:
    """The loop's own state at a tick, as the run log records it."""

    ticks: int
    overruns: int
    command_faults: int
    drive_battery_v: float
    connected: bool
    mode_name: str
    activity: str


def tick_row(
    t_s: float,
    counters: LoopCounters,
    mission_state: Any,
    nav: NavState,
    goal: Goal,
    out: ControlOutput,
    duties: Mapping[Actuator, float],
    signal_names: tuple[str, ...],
) -> dict[str, Value]:
    """One run-log row: the loop, the mission, the navigation state, the goal, the command,
    every duty (actuator order fixed by key) and every pipeline signal (NaN when absent)."""
    row: dict[str, Value] = {
        "t_s": t_s,
        "tick": counters.ticks,
        "overruns": counters.overruns,
        "connected": counters.connected,
        "mode": counters.mode_name,
        "activity": counters.activity,
        "mission_seq": mission_state.seq if mission_state else -1,
        "mission_phase": mission_state.phase.value if mission_state else "",
        "nav_valid": nav.valid,
        "north_m": nav.north_m,
        "east_m": nav.east_m,
        "yaw_rad": nav.yaw_rad,
        "speed_mps": nav.forward_speed_mps,
        "yaw_rate_radps": nav.yaw_rate_radps,
        "goal": goal.kind.value,
        "target_north_m": goal.target_ned_m[0] if goal.target_ned_m else math.nan,
        "target_east_m": goal.target_ned_m[1] if goal.target_ned_m else math.nan,
        "goal_speed_mps": goal.speed_mps,
        "cmd_speed_mps": out.command_vw[0],
        "cmd_yaw_rate_radps": out.command_vw[1],
        "drive_battery_v": counters.drive_battery_v,
        "command_faults": counters.command_faults,
    }
    for actuator in sorted(duties, key=lambda a: a.key):
        row[f"duty_{actuator.key}"] = duties[actuator]
    for name in signal_names:
        row[name] = out.signals.get(name, math.nan)
    return row


class RunLog:
    def __init__(self, path: Path, flush_every: int = 50) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._file: IO[str] = path.open("w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file)
        self._columns: list[str] | None = None
        self._format: _RowFormat | None = None
        self._flush_every = flush_every
        self.rows = 0

    def write(self, row: Mapping[str, Value]) -> None:
        if self._columns is None or self._format is None:
            self._columns = list(row)
            self._writer.writerow(self._columns)
            self._format = _RowFormat(self._columns, row)
        line = self._format.line(row)
        if line is not None:
            self._file.write(line)
        else:
            extra = [k for k in row if k not in self._format.keys]
            if extra:
                raise RunLogError(f"{self.path}: column {extra[0]!r} not in the log's header")
            self._writer.writerow([_cell(row[c]) if c in row else "" for c in self._columns])
        self.rows += 1
        if self.rows % self._flush_every == 0:
            self._file.flush()

    def close(self) -> None:
        self._file.close()
