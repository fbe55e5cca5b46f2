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
from pilotsim.runinfo import file_sha256  # noqa: F401 - re-exported (rerun, provenance)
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

    def input_files(self) -> dict:
        """The files this case's results depend on, for provenance: ``case_path`` and
        ``case_file_sha256`` (the case file as it is on disk, before ``--set``), ``model_files``
        (absolute paths: the model file and, for a composed pilot, the torso and limb files it
        names) and ``model_sha256`` (of their bytes now), and ``recording_file`` / ``recording_sha256``
        when the case names one. A model that cannot be resolved gives empty lists (the stage that needs it
        fails on its own)."""
        from pilotsim.errors import PilotsimError
        from pilotsim.model.assembly import model_sources

        out = {"case_path": str(Path(self.path).resolve()), "case_file_sha256": file_sha256(self.path),
               "model_files": [], "model_sha256": []}
        try:
            files = model_sources(self.spec.model, Path(self.path).parent)
        except (PilotsimError, OSError):
            files = []
        for f in files:
            out["model_files"].append(str(Path(f).resolve()))
            out["model_sha256"].append(file_sha256(f))
        rec = getattr(self.spec, "recording", None)
        if rec is not None and getattr(rec, "file", None):
            p = Path(rec.file)
            p = (Path(self.path).parent / p).resolve() if not p.is_absolute() else p
            out["recording_file"], out["recording_sha256"] = str(p), file_sha256(p)
        return out


#: cases loaded in this process by the sha256 of their resolved text (last 64): the result
#: writer finds the case (its files) of a stage from the case text it is given
_LOADED: dict[str, Case] = {}


def case_for_text(text: str | None) -> Case | None:
    """The case loaded in this process whose resolved text is ``text`` (the last one), or None."""
    if not text:
        return None
    return _LOADED.get(hashlib.sha256(text.encode("utf-8")).hexdigest())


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
    case = Case(spec=spec, path=path, resolved_text=text)
    if len(_LOADED) >= 64:
        _LOADED.pop(next(iter(_LOADED)))
    _LOADED.pop(case.hash, None)
    _LOADED[case.hash] = case
    return case
