"""Where the runtime finds the other rooms' cores: tuning sets for the GCS and the pipeline.

The cores land independently; each is looked up by module name, and one that is not there
yet is reported and left out (its parameters are not served; the pipeline falls back to
`IdlePipeline` and the runtime announces which core is missing).
"""

from __future__ import annotations

import importlib
import logging
from pathlib import Path

from companion.gcs.registry import ParamSet
from companion.params.runtime import RuntimeParams
from companion.runtime.params import CompanionParams

__all__ = ["OPTIONAL_SETS", "tuning_sets"]

log = logging.getLogger(__name__)

# (set name, MAVLink prefix, file, module, class, required) of the other rooms' tuning;
# required: the runtime runs on it (the drive pipeline, the ekf source), so a bad file stops
# start-up.
OPTIONAL_SETS: tuple[tuple[str, str, str, str, str, bool], ...] = (
    ("guidance", "GD", "tuning/guidance.yaml", "companion.guidance.params", "GuidanceParams", True),
    ("control", "CT", "tuning/control.yaml", "companion.control.params", "ControlParams", True),
    (
        "traction",
        "TC",
        "tuning/traction.yaml",
        "companion.traction.params",
        "TractionParams",
        False,
    ),
    (
        "suspension",
        "SU",
        "tuning/suspension.yaml",
        "companion.suspension.params",
        "SuspensionParams",
        False,
    ),
    (
        "estimation",
        "EK",
        "tuning/estimation.yaml",
        "companion.estimation.params",
        "EstimationParams",
        True,
    ),
    # Read at start by the drone link (--drone-url) too, so a bad file stops start-up there.
    ("coop", "CO", "tuning/coop.yaml", "companion.coop.params", "CoopParams", False),
)


def tuning_sets(params_dir: Path) -> list[ParamSet]:
    """The companion's own sets and every other room's set present in this tree."""
    sets = [
        ParamSet("companion", "CP", "tuning/companion.yaml", CompanionParams),
        ParamSet("runtime", "RT", "tuning/runtime.yaml", RuntimeParams),
    ]
    for name, prefix, relative, module, cls_name, required in OPTIONAL_SETS:
        if not (params_dir / relative).exists():
            log.info("no %s parameters (%s absent)", name, relative)
            continue
        try:
            cls = getattr(importlib.import_module(module), cls_name)
        except (ImportError, AttributeError) as exc:
            log.info("no %s parameters: %s", name, exc)
            continue
        sets.append(ParamSet(name, prefix, relative, cls, required))
    return sets
