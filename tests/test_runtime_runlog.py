"""The run log's one-template-per-row writer writes exactly what csv and `_cell` would."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.runtime.runlog import RunLog, RunLogError, _cell

floats = st.floats(allow_nan=True, allow_infinity=True) | st.just(math.nan)
texts = st.text(alphabet=st.sampled_from(list('ab ,"\r\nx-_é')), max_size=8)
rows = st.fixed_dictionaries(
    {
        "t_s": floats,
        "tick": st.integers(-(2**40), 2**40),
        "connected": st.booleans(),
        "mode": texts,
        "north_m": floats,
        "signal_a": floats | st.integers(-5, 5),  # a column whose type changes mid-log
        "signal_b": floats | st.sampled_from(["", "x"]),
    }
)


def reference_csv(header: list[str], body: list[dict[str, object]]) -> str:
    """The log as the plain csv writer with `_cell` per cell writes it."""
    out = io.StringIO(newline="")
    writer = csv.writer(out)
    writer.writerow(header)
    for row in body:
        writer.writerow([_cell(row[c]) if c in row else "" for c in header])  # type: ignore[arg-type]
    return out.getvalue()


@settings(max_examples=200, deadline=None)
@given(st.lists(rows, min_size=1, max_size=6))
def test_fast_rows_match_the_csv_writer(
    tmp_path_factory: pytest.TempPathFactory, body: list[dict[str, object]]
) -> None:
    path = tmp_path_factory.mktemp("log") / "run.csv"
    log = RunLog(path)
    for row in body:
        log.write(row)  # type: ignore[arg-type]
    log.close()
    with path.open(encoding="utf-8", newline="") as f:
        assert f.read() == reference_csv(list(body[0]), body)


def test_missing_cells_are_empty_and_new_columns_refused(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    log = RunLog(path)
    log.write({"t_s": 0.02, "tick": 1, "mode": "AUTO"})
    log.write({"t_s": 0.04, "mode": "HOLD"})
    with pytest.raises(RunLogError, match="'extra' not in the log's header"):
        log.write({"t_s": 0.06, "tick": 3, "mode": "HOLD", "extra": 1.0})
    log.close()
    assert path.read_text(encoding="utf-8").splitlines() == [
        "t_s,tick,mode",
        "0.02,1,AUTO",
        "0.04,,HOLD",
    ]
    assert log.rows == 2


def test_nan_cells_are_empty_and_precision_is_nine_digits(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    log = RunLog(path)
    log.write({"a": math.pi, "b": math.nan, "c": True, "d": 'say "hi", then go'})
    log.write({"a": math.nan, "b": -1e-300, "c": False, "d": "x"})
    log.close()
    assert path.read_text(encoding="utf-8").splitlines() == [
        "a,b,c,d",
        '3.14159265,,1,"say ""hi"", then go"',
        ",-1e-300,0,x",
    ]
