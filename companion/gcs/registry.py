"""The companion's live parameter sets, their MAVLink names, and the file that keeps GCS edits.

Each set is a schema dataclass loaded from `params/<relative>` (e.g. `tuning/companion.yaml`).
A GCS edit replaces the live instance (validated by `companion.params.replace_value`, so a bad
value is refused with the schema's reason) and is written to the overrides file, which is laid
over the parameter files at the next start so the edit survives a restart.

MAVLink parameter ids are at most 16 characters: `<PREFIX>_<KEY>` with the set's prefix and the
dotted key's words, shortened word by word until it fits (`mission.acceptance_radius_m` in set
`CMP` → `CMP_MISS_ACCEP_RA`...). Unit suffixes stay in the key words only while there is room.
Collisions are refused at start-up, so every name is unique and stable.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from companion.params import ParamError, flatten, load_named, replace_value
from companion.params.schema import Spec, file_value

__all__ = ["ParamEntry", "ParamRegistry", "ParamSet", "mavlink_id"]

log = logging.getLogger(__name__)

PARAM_ID_LEN = 16


@dataclass(frozen=True)
class ParamSet:
    """A parameter set served to the GCS: `prefix` names it on the wire (2-4 capitals)."""

    name: str
    prefix: str
    relative: str  # file under the parameter directory
    cls: type
    # A set the companion does not run on yet: if its file does not load, it is reported and
    # left out instead of stopping the companion.
    required: bool = True


@dataclass(frozen=True)
class ParamEntry:
    param_id: str
    set_name: str
    key: str  # dotted file key inside the set
    spec: Spec


_UNIT_WORDS = frozenset(
    {"m", "s", "mps", "mps2", "hz", "rad", "radps", "deg", "degps", "nm", "us", "v", "a", "kg"}
)


def _section_tag(section: str) -> str:
    words = [w for w in section.split("_") if w]
    if len(words) > 1:
        return "".join(w[0] for w in words).upper()
    return section[:3].upper()


def mavlink_id(prefix: str, key: str) -> str:
    """The ≤16-character MAVLink name of `key` in the set with `prefix`.

    `<PREFIX>_<SECTION>_<FIELD>`: sections become 3 letters (or their initials), the unit
    suffix is dropped when the name is too long, then the field's words are cut to 5, 4, 3
    letters until it fits: `mission.acceptance_radius_m` in set CP → `CP_MIS_ACCE_RADI`.
    """
    *sections, name = key.split(".")
    head = "_".join([prefix, *(_section_tag(s) for s in sections)])
    budget = PARAM_ID_LEN - len(head) - 1
    words = [w for w in name.split("_") if w]
    candidates = [words]
    if len(words) > 1 and words[-1] in _UNIT_WORDS:
        candidates.append(words[:-1])
    for width in (99, 5, 4, 3, 2):
        for cand in candidates:
            text = "_".join(w[:width] for w in cand).upper()
            if len(text) <= budget:
                return f"{head}_{text}"
    return f"{head}_{''.join(w[:2] for w in candidates[-1]).upper()[:budget]}"


class ParamRegistry:
    """Live parameter sets, addressed by MAVLink id; edits persisted to `overrides_path`."""

    def __init__(self, sets: list[ParamSet], params_dir: Path, overrides_path: Path | None) -> None:
        self._values: dict[str, Any] = {}
        for s in sets:
            try:
                self._values[s.name] = load_named(s.relative, s.cls, params_dir)
            except ParamError as exc:
                if s.required:
                    raise
                log.error("parameter set %s left out: %s", s.name, exc)
        sets = [s for s in sets if s.name in self._values]
        self._sets = {s.name: s for s in sets}
        self._overrides: dict[str, dict[str, Any]] = {s.name: {} for s in sets}
        self._path = overrides_path
        self.entries: list[ParamEntry] = []
        by_id: dict[str, ParamEntry] = {}
        for s in sets:
            for key, (_, spec) in flatten(self._values[s.name]).items():
                entry = ParamEntry(mavlink_id(s.prefix, key), s.name, key, spec)
                if entry.param_id in by_id:
                    other = by_id[entry.param_id]
                    raise ParamError(
                        f"MAVLink name {entry.param_id} for both {other.set_name}.{other.key} "
                        f"and {s.name}.{key}"
                    )
                by_id[entry.param_id] = entry
                self.entries.append(entry)
        self._by_id = by_id
        self._load_overrides()

    def __contains__(self, set_name: object) -> bool:
        """Whether the set is served (an optional set with a bad file is left out)."""
        return set_name in self._values

    def get(self, set_name: str) -> Any:
        """The live instance of a set (read it each tick: GCS edits replace it)."""
        return self._values[set_name]

    def entry(self, param_id: str) -> ParamEntry | None:
        return self._by_id.get(param_id)

    def value(self, entry: ParamEntry) -> Any:
        """The entry's value in file units (degrees where the file has degrees)."""
        internal, spec = flatten(self._values[entry.set_name])[entry.key]
        return file_value(internal, spec)

    def set(self, param_id: str, value: Any) -> None:
        """Validate and apply one value (file units); raises ParamError, changing nothing."""
        entry = self._by_id.get(param_id)
        if entry is None:
            raise ParamError(f"unknown parameter {param_id}")
        source = f"GCS {param_id}"
        self._values[entry.set_name] = replace_value(
            self._values[entry.set_name], entry.key, value, source
        )
        self._overrides[entry.set_name][entry.key] = value
        self._save()

    # --- persistence --------------------------------------------------------------------------

    def _load_overrides(self) -> None:
        if self._path is None or not self._path.exists():
            return
        try:
            data = yaml.safe_load(self._path.read_text(encoding="utf-8")) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise ParamError(f"{self._path}: cannot read parameter overrides: {exc}") from exc
        if not isinstance(data, dict):
            raise ParamError(f"{self._path}: parameter overrides must be a mapping")
        for set_name, keys in data.items():
            if set_name not in self._sets or not isinstance(keys, dict):
                log.warning("%s: unknown parameter set %r ignored", self._path, set_name)
                continue
            for key, value in keys.items():
                try:
                    self._values[set_name] = replace_value(
                        self._values[set_name], key, value, str(self._path)
                    )
                except ParamError as exc:
                    log.warning("override dropped: %s", exc)
                    continue
                self._overrides[set_name][key] = value
        log.info("parameter overrides applied from %s", self._path)

    def _save(self) -> None:
        if self._path is None:
            return
        data = {name: dict(keys) for name, keys in self._overrides.items() if keys}
        self._path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self._path.with_suffix(self._path.suffix + ".tmp")
        text = "# Parameters set from a ground station; laid over params/ at start-up.\n"
        tmp.write_text(text + yaml.safe_dump(data, sort_keys=True), encoding="utf-8")
        os.replace(tmp, self._path)
