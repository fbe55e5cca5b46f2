"""Load a case: file -> raw dict -> ``--set`` overrides -> one strict validation."""
from __future__ import annotations

import copy
import hashlib
from dataclasses import dataclass
from pathlib import Path

import yaml

from pilotsim import paths
from pilotsim.case.schema import CaseFile
from pilotsim.errors import CaseError
from pilotsim.schema import apply_overrides, read_raw, validate


@dataclass(frozen=True)
class Case:
    """A validated case with where it came from."""

    spec: CaseFile
    path: Path
    resolved_text: str  #: YAML of the validated, override-applied case (for provenance)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def hash(self) -> str:
        return hashlib.sha256(self.resolved_text.encode()).hexdigest()


def load_case(name_or_path, overrides=()) -> Case:
    path = paths.resolve(name_or_path, "cases")
    if path is None:
        raise CaseError(f"{name_or_path}: case file not found (looked in the current folder and "
                        f"{', '.join(str(d) for d in paths.shipped_dirs('cases'))})")
    raw = read_raw(path)
    raw_set = apply_overrides(copy.deepcopy(raw), list(overrides))
    try:
        spec = validate(CaseFile, raw_set, str(path))
    except CaseError:
        if not overrides:
            raise
        validate(CaseFile, raw, str(path))   # the file alone is invalid: its own error
        keys = ", ".join(str(o).split("=", 1)[0] for o in overrides)
        spec = validate(CaseFile, raw_set, f"{path} with --set {keys}")  # raises: the --set's fault
    text = yaml.safe_dump(spec.model_dump(mode="json"), sort_keys=False)
    paths.report_resolved(name_or_path, "cases", path)
    return Case(spec=spec, path=path, resolved_text=text)
