"""The mission runner's default run directory: two runs started in the same second get two."""

from __future__ import annotations

import sys
from pathlib import Path

from test_sitl_support import REPO

sys.path.insert(0, str(REPO / "tools"))
import sitl_setup


def test_runs_started_in_the_same_second_get_their_own_directories(tmp_path: Path) -> None:
    first = sitl_setup.new_run_dir(tmp_path / "runs", "20261213-001500-thesis_goal")
    (first / "report.json").write_text("{}")
    second = sitl_setup.new_run_dir(tmp_path / "runs", "20261213-001500-thesis_goal")
    third = sitl_setup.new_run_dir(tmp_path / "runs", "20261213-001500-thesis_goal")
    assert [p.name for p in (first, second, third)] == [
        "20261213-001500-thesis_goal",
        "20261213-001500-thesis_goal-2",
        "20261213-001500-thesis_goal-3",
    ]
    assert (first / "report.json").exists() and not any(second.iterdir())
