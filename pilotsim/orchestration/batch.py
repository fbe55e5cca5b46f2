"""Batch runs: grid files, pilot populations, one result file per case, local pool or Dask.

A batch is a list of :class:`CaseTask` (a base case file plus ``key.path=value`` overrides, a
stable name and an output folder). It comes from

* a **grid file** (YAML, :class:`GridFile`): ``base`` case, Cartesian ``grid``, zipped ``zip``
  lists and/or a ``population`` of virtual pilots (each sample overrides ``pilot.sex``,
  ``pilot.stature_m``, ``pilot.body_mass_kg``, ``pilot.age_yr``); the case list is the product
  (base cases, when ``base`` is a list) x (grid) x (zip rows) x (population samples);
* plain case files (names, paths or globs), one task each.

Each task runs :func:`run_case` (the same function in a local process pool and on a Dask
cluster): load the case, run the analysis (:data:`ANALYSES`: ``impedance`` of an arm case, or
``fullpilot`` of a two-arm seated-pilot case), write
``<dir>/<name>.h5`` atomically (stages of the analysis + ``batch_case`` holding the varied
parameters as attributes and the case's key results), or, on failure, ``<name>.error.json``
(one-line error and the stage). Every run appends ``start``/``end`` lines to ``<dir>/runs.log``.

The summary (:func:`build_summary`) is rebuilt from the files of the output folder, so a resumed
batch or a Dask run gives the same table as an uninterrupted local run.
"""
from __future__ import annotations

import contextlib
import csv
import glob as _glob
import hashlib
import io
import itertools
import json
import math
import os
import socket
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal

from pydantic import Field, model_validator

from pilotsim import paths
from pilotsim.anthropometry.population import PopulationSpec
from pilotsim.errors import CaseError, PilotsimError
from pilotsim.schema import Strict, read_raw, validate

#: version of the per-case ``batch_case`` group; a file with another version is re-run
BATCH_CASE_VERSION = 1
CASE_STAGE = "batch_case"
SUMMARY_STAGE = "batch"
SUMMARY_BDFT_STAGE = "batch_bdft"
RUN_LOG = "runs.log"
#: most cases one grid file may expand to (a 40^5 grid is refused before it is built)
MAX_BATCH_CASES = 100_000
POPULATION_KEYS = ("pilot.sex", "pilot.stature_m", "pilot.body_mass_kg", "pilot.age_yr")


# ----------------------------------------------------------------------------------------------
# grid file schema
# ----------------------------------------------------------------------------------------------
class PopulationGrid(Strict):
    spec: str | PopulationSpec = Field(description="population spec file (relative to the grid "
                                       "file) or an inline PopulationSpec")
    n: int = Field(50, ge=1, le=100000)
    seed: int = 1


class GridFile(Strict):
    """A batch: one base case expanded by parameter lists and/or a pilot population."""

    base: str | list[str] = Field(description="case name or path (relative to the grid file); a list "
                                  "of cases is one more grid axis (e.g. two cockpit layouts), outermost")
    name: str | None = Field(None, pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.+-]{0,63}$",
                             description="prefix of the case names (default: base case stem): letters, "
                             "digits, '_', '.', '+', '-'; no path separators")
    description: str = ""
    set: list[str] = Field(default_factory=list, description="fixed key.path=value overrides")
    grid: dict[str, list[Any]] = Field(default_factory=dict, description="Cartesian product")
    zip: dict[str, list[Any]] = Field(default_factory=dict, description="zipped lists (equal lengths)")
    population: PopulationGrid | None = None
    analysis: Literal["impedance", "fullpilot"] = Field(
        "impedance", description="impedance: arm-only cases; fullpilot: both hands on the controls "
                                 "(full_pilot_two_arms-like cases)")
    output: str | None = Field(None, description="output folder (relative to the current folder)")

    @model_validator(mode="after")
    def _lists(self):
        if isinstance(self.base, list) and not self.base:
            raise ValueError("base: empty list of cases")
        for sect in ("grid", "zip"):
            for k, v in getattr(self, sect).items():
                if not v:
                    raise ValueError(f"{sect} key '{k}': empty list of values")
        both = set(self.grid) & set(self.zip)
        if both:
            raise ValueError(f"keys in both grid and zip: {', '.join(sorted(both))}")
        if self.population is not None:
            clash = (set(self.grid) | set(self.zip)) & set(POPULATION_KEYS)
            if clash:
                raise ValueError(f"keys set by the population cannot be varied too: {', '.join(sorted(clash))}")
        return self


# ----------------------------------------------------------------------------------------------
# tasks and outcomes (plain, picklable)
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CaseTask:
    name: str
    base: str                      #: absolute path of the base case file
    overrides: tuple[str, ...]     #: key.path=value strings, applied in order
    params: dict                   #: varied parameter -> value (summary columns)
    out_dir: str                   #: absolute output folder
    analysis: str = "impedance"
    index: int = 0                 #: position in the batch (summary row order)
    command_line: tuple[str, ...] = ()   #: the batch command that runs this case (provenance)

    @property
    def result_path(self) -> Path:
        return Path(self.out_dir) / f"{self.name}.h5"

    @property
    def error_path(self) -> Path:
        return Path(self.out_dir) / f"{self.name}.error.json"

    @property
    def key(self) -> str:
        """Hash of what defines the case (base case file name + overrides)."""
        return overrides_hash(Path(self.base).name, self.overrides)


@dataclass
class CaseOutcome:
    name: str
    status: Literal["ok", "failed"]
    wall_s: float
    stage: str = ""
    error: str = ""
    host: str = ""
    pid: int = 0
    metrics: dict = field(default_factory=dict)


def overrides_hash(base_name: str, overrides) -> str:
    text = json.dumps([base_name, list(overrides)], separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:8]


# ----------------------------------------------------------------------------------------------
# expansion
# ----------------------------------------------------------------------------------------------
def _fmt_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (int, str)):
        return str(v)
    return json.dumps(v, separators=(",", ":"))


def _override(key: str, v) -> str:
    """key=value with the value written so that YAML reads it back identically."""
    if isinstance(v, str):
        return f"{key}={json.dumps(v)}" if _needs_quotes(v) else f"{key}={v}"
    return f"{key}={_fmt_value(v)}"


def _needs_quotes(s: str) -> bool:
    import yaml

    try:
        return yaml.safe_load(s) != s
    except yaml.YAMLError:
        return True


def _short(key: str, v) -> str:
    leaf = key.split(".")[-1]
    for suffix in ("_pct", "_m", "_kg", "_yr", "_deg", "_hz"):
        if leaf.endswith(suffix) and len(leaf) > len(suffix):
            leaf = leaf[: -len(suffix)]
            break
    def one(x):
        return f"{x:.4g}" if isinstance(x, float) else _fmt_value(x)

    val = "+".join(one(x) for x in v) if isinstance(v, (list, tuple)) else one(v)
    text = f"{leaf}{val}"
    return "".join(ch if ch.isalnum() or ch in "._+-" else "_" for ch in text)[:40]


def case_name(prefix: str, parts: list[str], base_name: str, overrides) -> str:
    """``<prefix>-<part>-...-<hash8>``: readable and unique (the hash covers base + overrides)."""
    h = overrides_hash(base_name, overrides)
    readable = "-".join([prefix] + [p for p in parts if p])
    if len(readable) > 120:
        readable = readable[:120]
    return f"{readable}-{h}"


def _check_key(key: str, base_raw: dict, source: str) -> None:
    """Raise CaseError unless ``key`` (a.b.c) names a field of the case schema."""
    import difflib
    import typing

    from pydantic import BaseModel

    from pilotsim.case.schema import CaseFile, CollectiveSpec, CyclicSpec

    cls: Any = CaseFile
    node: Any = base_raw
    parts = key.split(".")
    for i, part in enumerate(parts):
        fields = cls.model_fields
        if part not in fields:
            hint = difflib.get_close_matches(part, list(fields), n=1)
            where = ".".join(parts[:i]) or "<top level>"
            msg = f"{source}: key '{key}': '{part}' is not a case key under {where}"
            raise CaseError(msg + (f"; did you mean '{hint[0]}'?" if hint else
                                   f"; expected one of: {', '.join(fields)}"))
        node = node.get(part) if isinstance(node, dict) else None
        if i == len(parts) - 1:
            return
        ann = fields[part].annotation
        models = []
        stack = [ann]
        while stack:
            a = stack.pop()
            if isinstance(a, type) and issubclass(a, BaseModel):
                models.append(a)
            else:
                stack += list(typing.get_args(a))
        if part == "inceptor":
            kind = node.get("kind") if isinstance(node, dict) else None
            models = [CyclicSpec] if kind == "cyclic" else [CollectiveSpec]
        if not models:
            if typing.get_origin(ann) is dict or (ann is not None and "dict" in str(ann)):
                return  # free-form mapping (muscle weights, activations)
            raise CaseError(f"{source}: key '{key}': '{part}' is a value, not a section")
        cls = models[0]


def _base_path(base: str, relative_to: Path | None) -> Path:
    p = paths.resolve(base, "cases", relative_to=relative_to)
    if p is None:
        raise CaseError(f"{relative_to / '?' if relative_to else ''}base: case {base!r} not found "
                        f"(looked next to the grid file, in the current folder and "
                        f"{', '.join(str(d) for d in paths.shipped_dirs('cases'))})")
    return p.resolve()


def load_grid(path) -> GridFile:
    path = Path(path)
    raw = read_raw(path)
    return validate(GridFile, raw, str(path))


def _population_spec(pop: PopulationGrid, grid_path: Path) -> PopulationSpec:
    from pilotsim.anthropometry.population import load_population_spec

    if isinstance(pop.spec, PopulationSpec):
        return pop.spec
    p = Path(pop.spec)
    cands = [p] if p.is_absolute() else [grid_path.parent / p, Path.cwd() / p]
    if pop.spec in ("example", "population_example"):
        from pilotsim.anthropometry.population import example_spec_path
        cands.append(example_spec_path())
    for c in cands:
        if c.is_file():
            return load_population_spec(c)
    raise CaseError(f"{grid_path}: population.spec: file {pop.spec!r} not found (looked in "
                    f"{', '.join(str(c.parent) for c in cands)}; 'example' = the shipped ANSUR II example)")


def expand_grid(path, out_dir, extra_overrides=()) -> list[CaseTask]:
    """The cases of a grid file (see the module docstring), in a stable order: (base cases) x
    (grid rows) x (zip rows) x (population samples)."""
    path = Path(path).resolve()
    g = load_grid(path)
    base_list = g.base if isinstance(g.base, list) else [g.base]
    bases = [_base_path(b, path.parent) for b in base_list]
    for b, base in zip(base_list, bases):
        if base == path:
            raise CaseError(f"{path}: base: {b!r} is this grid file itself; expected a case file")
        base_raw = read_raw(base)
        if "base" in base_raw and "model" not in base_raw:
            raise CaseError(f"{path}: base: {b!r} ({base}) is a grid file; expected a case file "
                            f"(grids do not include grids)")
        for sect in ("grid", "zip"):
            for key in getattr(g, sect):
                _check_key(key, base_raw, f"{path}: {sect}")
        for item in list(g.set) + list(extra_overrides):
            if "=" not in item:
                raise CaseError(f"{path}: set {item!r}: expected KEY.PATH=VALUE")
            _check_key(item.split("=", 1)[0].strip(), base_raw, f"{path}: set")
    lengths = {k: len(v) for k, v in g.zip.items()}
    if len(set(lengths.values())) > 1:
        raise CaseError(f"{path}: zip: lists must have equal lengths, got "
                        + ", ".join(f"{k}: {n}" for k, n in lengths.items()))
    n_cases = math.prod(len(v) for v in g.grid.values()) * (next(iter(lengths.values())) if lengths else 1) \
        * (g.population.n if g.population is not None else 1)
    if n_cases > MAX_BATCH_CASES:
        raise CaseError(f"{path}: grid: {n_cases} cases (product of the grid lists x zip rows x population); "
                        f"expected at most {MAX_BATCH_CASES} (pilotsim.orchestration.batch.MAX_BATCH_CASES)")
    grid_keys = list(g.grid)
    grid_rows = list(itertools.product(*(g.grid[k] for k in grid_keys))) if grid_keys else [()]
    zip_keys = list(g.zip)
    zip_rows = list(zip(*(g.zip[k] for k in zip_keys))) if zip_keys else [()]
    if g.population is not None:
        from pilotsim.anthropometry.population import sample_population

        spec = _population_spec(g.population, path)
        samples = sample_population(spec, g.population.n, g.population.seed)
        width = len(str(len(samples) - 1))
    else:
        samples = [None]
        width = 0
    several = len(bases) > 1
    if several and len({b.stem for b in bases}) < len(bases):
        raise CaseError(f"{path}: base: two cases with the same name ({', '.join(b.stem for b in bases)})")
    prefix = g.name or bases[0].stem
    fixed = list(g.set) + list(extra_overrides)
    tasks = []
    for base, grow, zrow, (k, sample) in itertools.product(bases, grid_rows, zip_rows, enumerate(samples)):
        params: dict = {"base": base.stem} if several else {}
        parts: list[str] = [_short("", base.stem)] if several else []
        for key, v in itertools.chain(zip(grid_keys, grow), zip(zip_keys, zrow)):
            params[key] = v
            parts.append(_short(key, v))
        if sample is not None:
            params["population.index"] = k
            for key in POPULATION_KEYS:
                params[key] = sample[key.split(".")[1]]
            params["pilot.bmi"] = sample["bmi"]
            parts.append(f"pop{k:0{width}d}")
        ovs = tuple(fixed + [_override(key, v) for key, v in params.items()
                             if key not in ("base", "population.index", "pilot.bmi")])
        name = case_name(prefix, parts, base.name, ovs)
        tasks.append(CaseTask(name=name, base=str(base), overrides=ovs, params=params,
                              out_dir=str(Path(out_dir).resolve()), analysis=g.analysis))
    return tasks


def is_grid_file(path: Path) -> bool:
    try:
        raw = read_raw(path)
    except PilotsimError:
        return False
    return "base" in raw and "model" not in raw


def _shipped_grid(name: str) -> Path | None:
    """A shipped grid file by name (``population_50`` -> ``cases/grids/population_50.yaml``)."""
    stem = Path(name).name
    for d in paths.shipped_dirs("cases"):
        for suffix in ("", ".yaml", ".yml"):
            p = d / "grids" / f"{stem}{suffix}"
            if p.is_file():
                return p
    return None


def expand_inputs(inputs, out_dir=None, extra_overrides=()) -> tuple[list[CaseTask], Path]:
    """Grid files and case names/paths/globs -> (tasks with unique names, output folder).

    The output folder is ``out_dir``, else the first grid file's ``output``, else
    ``results/batch/<first input stem>``.
    """
    if not inputs:
        raise CaseError("batch: give at least one grid file or case file (glob)")
    files: list[tuple[str, Path]] = []
    for item in inputs:
        matches = sorted(_glob.glob(item)) if any(ch in item for ch in "*?[") else []
        if any(ch in item for ch in "*?[") and not matches:
            raise CaseError(f"batch: {item!r} matches no file")
        for m in matches or [item]:
            p = Path(m)
            if not p.is_file():
                r = paths.resolve(m, "cases") or _shipped_grid(m)
                if r is None:
                    raise CaseError(f"batch: {m!r}: no such grid or case file")
                p = r
            files.append(("grid" if is_grid_file(p) else "case", p.resolve()))
    if out_dir is None:
        first_grid = next((p for kind, p in files if kind == "grid"), None)
        out_dir = (load_grid(first_grid).output if first_grid else None) or \
            str(Path("results") / "batch" / files[0][1].stem)
    out = Path(out_dir).resolve()
    anc = out
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise CaseError(f"batch --out {out}: '{anc}' is a file, expected a folder")
    tasks: list[CaseTask] = []
    seen: set[str] = set()
    for kind, p in files:
        if kind == "grid":
            new = expand_grid(p, out, extra_overrides)
        else:
            ovs = tuple(extra_overrides)
            new = [CaseTask(name=case_name(p.stem, [], p.name, ovs), base=str(p), overrides=ovs,
                            params={"case_file": str(p)}, out_dir=str(out))]
        for t in new:
            if t.name in seen:
                continue  # the same case twice: run it once
            seen.add(t.name)
            tasks.append(t)
    tasks = [CaseTask(**{**asdict(t), "index": i}) for i, t in enumerate(tasks)]
    return tasks, out


# ----------------------------------------------------------------------------------------------
# analyses: case -> (stages for write_stages, scalar metrics {name: (value, units)})
# ----------------------------------------------------------------------------------------------
def _pos_tag(p: float) -> str:
    return f"p{p:g}"


def impedance_analysis(case, stage_cb: Callable[[str], None]):
    """Impedance at the case's positions without reflex (Kp = Kd = 0) and with the case's
    reflex; linear BDFT; errors against the case's ``compare.references``."""
    from pilotsim.references import load_reference, to_lever_rotation
    from pilotsim.stages.compare import compare_frf
    from pilotsim.stages.impedance import rows_to_stage, study

    c = case.spec
    r = c.reflex
    kp, kd = (r.kp, r.kd) if r.enabled else (0.0, 0.0)
    stage_cb("impedance")
    rows, freqs = study(case, kp_values=sorted({0.0, kp}), kd_values=sorted({0.0, kd}))
    keep = {(0.0, 0.0), (kp, kd)}
    rows = [x for x in rows if (x.kp, x.kd) in keep]
    rows.sort(key=lambda x: (x.position_pct, x.tlam, x.kp, x.kd))
    data, bdft = rows_to_stage(rows, freqs)
    metrics: dict[str, tuple[Any, str]] = {}
    stage_cb("compare")
    band = tuple(c.compare.band_hz)
    length = getattr(c.inceptor, "length", None) or getattr(c.inceptor, "length_m", None)
    if length is None:
        raise CaseError(f"{case.path}: inceptor: the impedance batch analysis needs an inceptor")
    refs = {}
    for name in c.compare.references:
        ref = load_reference(name)
        refs[name] = to_lever_rotation(ref, length) if ref.kind != "lever_rotation" else ref.tf
    for pos in sorted({x.position_pct for x in rows}):
        tag = _pos_tag(pos)
        at = {(x.kp, x.kd): x for x in rows if x.position_pct == pos and x.tlam == rows[0].tlam}
        for which, setting in (("intrinsic", (0.0, 0.0)), ("reflex", (kp, kd))):
            x = at[setting]
            # f and zeta are NaN where K <= 0 (Impedance.f_hz)
            metrics[f"f_hz_{tag}_{which}"] = (float(x.f_hz[0]), "Hz")
            metrics[f"zeta_{tag}_{which}"] = (float(x.zeta[0]), "1")
            metrics[f"stable_{tag}_{which}"] = (float(x.stable), "1")
        cmp = compare_frf(freqs, at[(kp, kd)].H, refs, band=band, basis="velocity")
        metrics[f"peak_hz_{tag}"] = (float(cmp.model.peak_hz), "Hz")
        metrics[f"peak_mag_{tag}"] = (float(cmp.model.peak_mag), "rad/(m/s)")
        for rn, rc in cmp.refs.items():
            metrics[f"rms_db_{rn}_{tag}"] = (float(rc.rms_db_error), "dB")
    stages = {"impedance": (data, {"case": c.name}),
              "bdft_linear": (bdft, {"input": "seat z acceleration", "output": "lever rotation"})}
    info = {"reflex_kp": kp, "reflex_kd": kd, "positions_pct": [float(p) for p in c.impedance.positions_pct],
            "band_hz": list(band), "references": list(c.compare.references), "peak_basis": "velocity"}
    return stages, metrics, info


#: frequencies of the full-pilot batch metrics (collective per cyclic rotation) [Hz]
FULLPILOT_COUPLING_HZ = (1.0, 2.0, 5.0)


def fullpilot_analysis(case, stage_cb: Callable[[str], None]):
    """The seated pilot with both hands on the controls (a ``full_pilot_two_arms``-like case):
    operating point (:func:`pilotsim.stages.operating.operating_point`: 4-body or 6-body limbs, with the
    case's posture and seat contacts), 3 x 3 impedance, collective BDFT and the cyclic-to-collective coupling."""
    import numpy as np

    from pilotsim.io.hdf5 import Dataset
    from pilotsim.stages import fullpilot as fp
    from pilotsim.stages.linear import equivalent_impedance
    from pilotsim.stages.operating import operating_point

    if len(case.spec.extra_inceptors) != 1 or case.spec.inceptor is None:
        raise CaseError(f"{case.path}: extra_inceptors: the fullpilot analysis needs both hands on the controls "
                        f"(inceptor + one extra inceptor, e.g. cases/full_pilot_two_arms.yaml)")
    stage_cb("full pilot operating point")
    point = operating_point(case)
    stage_cb("full pilot linearisation")
    _, lm = fp.two_arm_linear(point)
    imp = equivalent_impedance(lm)
    cc = fp.cross_coupling(lm, fp.BDFT_FREQS_HZ)
    G, f = cc["G"], cc["freqs_hz"]
    ps = fp.posture_summary(point)
    names = list(lm.inceptor_names)
    metrics: dict[str, tuple[Any, str]] = {}
    for i, n in enumerate(names):
        metrics[f"f_hz_{n}"] = (float(imp.f_hz[i]), "Hz")
        metrics[f"zeta_{n}"] = (float(imp.zeta[i]), "1")
        metrics[f"K_{n}"] = (float(imp.K[i, i]), "N*m/rad")
    for fq in FULLPILOT_COUPLING_HZ:
        k = int(np.argmin(np.abs(f - fq)))
        for j, ax in ((1, "roll"), (2, "pitch")):
            metrics[f"coupling_{ax}_{fq:g}hz"] = (float(abs(G[0, j, k] / G[j, j, k])), "rad/rad")
    metrics["t3_tilt_deg"] = (float(ps["t3_tilt_deg"]), "deg")
    metrics["head_rotation_deg"] = (float(np.linalg.norm(ps["head_rotvec_deg"])), "deg")
    tn = np.linalg.norm(ps["torques_n_m"], axis=1) if ps["levels"] else np.zeros(1)
    metrics["postural_torque_max_n_m"] = (float(tn.max()), "N*m")
    metrics["static_residual_n"] = (float(point.static_residual_n), "N")
    metrics["mass_kg"] = (float(sum(b.mass for b in point.model.bodies)), "kg")
    data = {"frequency_hz": Dataset(f, "Hz"), "axis": names,
            "receptance": Dataset(G, "rad/(N*m)", ("axis", "axis", "frequency_hz")),
            "bdft_z": Dataset(cc["bdft_z"], "rad/(m/s^2)", ("axis", "frequency_hz")),
            "J_kg_m2": Dataset(imp.J, "kg*m^2"), "K_n_m_rad": Dataset(imp.K, "N*m/rad"),
            "R_n_m_s_rad": Dataset(imp.R, "N*m*s/rad")}
    info = {"dof": int(lm.dof), "iterations": len(point.history),
            "posture": "on" if case.spec.posture is not None else "off",
            "seat_contacts": ",".join(case.spec.seat.contacts) or "none"}
    return {"fullpilot_two_arms": (data, {"case": case.spec.name})}, metrics, info


#: analysis name -> function(case, stage_cb) -> (stages, metrics, info); the grid's ``analysis``
ANALYSES: dict[str, Callable] = {"impedance": impedance_analysis, "fullpilot": fullpilot_analysis}
#: stages a valid result file of each analysis holds (besides ``batch_case``)
ANALYSIS_STAGES = {"impedance": ("impedance", "bdft_linear"), "fullpilot": ("fullpilot_two_arms",)}


# ----------------------------------------------------------------------------------------------
# one case (runs in a worker: local process or Dask)
# ----------------------------------------------------------------------------------------------
def _log_run(task: CaseTask, text: str) -> None:
    line = f"{time.time():.3f} {socket.gethostname()} {os.getpid()} {text} {task.name}\n"
    fd = os.open(Path(task.out_dir) / RUN_LOG, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line.encode())
    finally:
        os.close(fd)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    if isinstance(exc, PilotsimError):
        return text
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _attr_param(v):
    return v if isinstance(v, (int, float, str)) else json.dumps(v)


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


#: GIL switch interval [s] while a case runs in a worker thread (Dask): with the default 5 ms the
#: worker's event-loop thread preempts the solver's Python callbacks so often that a case takes
#: ~1.7x as long (measured: one impedance study 1.25 s vs 0.74 s; 0.74 s with 50 ms).
WORKER_THREAD_SWITCH_INTERVAL_S = 0.05


def run_case(task: CaseTask) -> CaseOutcome:
    """Run one case and write its result (or error) file; never raises for a case failure."""
    import sys
    import threading

    if threading.current_thread() is threading.main_thread():
        return _run_case(task)
    old = sys.getswitchinterval()
    sys.setswitchinterval(max(old, WORKER_THREAD_SWITCH_INTERVAL_S))
    try:
        return _run_case(task)
    finally:
        sys.setswitchinterval(old)


def _run_case(task: CaseTask) -> CaseOutcome:
    from pilotsim.case.load import load_case
    from pilotsim.io.hdf5 import Dataset, write_stages

    t0 = time.perf_counter()
    out = Path(task.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _log_run(task, "start")
    stage = ["case"]
    outcome = CaseOutcome(task.name, "ok", 0.0, host=socket.gethostname(), pid=os.getpid())
    try:
        case = load_case(task.base, task.overrides)
        fn = ANALYSES.get(task.analysis)
        if fn is None:
            raise CaseError(f"analysis {task.analysis!r}: expected one of {', '.join(ANALYSES)}")
        stages, metrics, info = fn(case, lambda s: stage.__setitem__(0, s))
        stage[0] = "write"
        attrs = {"name": task.name, "key": task.key, "batch_case_version": BATCH_CASE_VERSION,
                 "analysis": task.analysis, "base": task.base, "overrides": list(task.overrides),
                 "param_names": list(task.params), "host": outcome.host, "pid": outcome.pid}
        for k, v in info.items():
            attrs[f"info.{k}"] = v
        for k, v in task.params.items():
            attrs[f"param.{k}"] = _attr_param(v)
        mdata = {k: Dataset(v, u) for k, (v, u) in metrics.items()}
        stages = dict(stages)
        stages[CASE_STAGE] = ({"metrics": mdata}, attrs)
        partial = out / f".{task.name}.partial.h5"
        partial.unlink(missing_ok=True)
        # the command that wrote the file: the batch's own (set by `pilotsim batch`); from the API, a
        # one-case batch of the same base case and overrides (what a case-file input runs)
        cmd = list(task.command_line) or ["pilotsim", "batch", task.base,
                                          *[x for ov in task.overrides for x in ("--set", ov)]]
        write_stages(partial, stages, case_text=case.resolved_text, command_line=cmd)
        os.replace(partial, task.result_path)
        task.error_path.unlink(missing_ok=True)
        outcome.metrics = {k: v for k, (v, _) in metrics.items()}
    except Exception as exc:  # noqa: BLE001 - a failing case is recorded, the batch goes on
        outcome.status = "failed"
        outcome.stage = stage[0]
        outcome.error = _one_line(exc)
        rec = {"name": task.name, "stage": outcome.stage, "error": outcome.error,
               "type": type(exc).__name__, "base": task.base, "overrides": list(task.overrides),
               "params": task.params, "host": outcome.host, "pid": outcome.pid,
               "traceback_last": traceback.format_exc().strip().splitlines()[-3:]
               if not isinstance(exc, PilotsimError) else []}
        _atomic_text(task.error_path, json.dumps(rec, indent=1, default=str) + "\n")
        task.result_path.unlink(missing_ok=True)  # an older result of this case is stale now
    outcome.wall_s = time.perf_counter() - t0
    _log_run(task, f"end:{outcome.status}")
    return outcome


def result_is_valid(task: CaseTask) -> bool:
    """True when ``<name>.h5`` is readable, of this layout version, holds the analysis' stages and
    a ``batch_case`` group of this case (same key and version)."""
    from pilotsim.io.hdf5 import list_stages, read_stage

    p = task.result_path
    if not p.is_file():
        return False
    try:
        present = set(list_stages(p))
        need = set(ANALYSIS_STAGES.get(task.analysis, ())) | {CASE_STAGE}
        if not need <= present:
            return False
        a = read_stage(p, CASE_STAGE)["_attrs"]
        for st in need - {CASE_STAGE}:
            read_stage(p, st)
    except Exception:  # noqa: BLE001 - anything unreadable is not a valid result
        return False
    return a.get("key") == task.key and a.get("batch_case_version") == BATCH_CASE_VERSION


# ----------------------------------------------------------------------------------------------
# runners: the same submit / completed interface for a local pool and a Dask client
# ----------------------------------------------------------------------------------------------
#: lock files of an output folder: the batch parent holds BATCH_LOCK exclusively for the whole run;
#: every local worker holds WORKER_LOCK shared while it lives (so a later batch or --resume waits
#: for orphaned workers before it touches the folder's temporary files)
BATCH_LOCK = ".pilotsim-batch.lock"
WORKER_LOCK = ".pilotsim-workers.lock"
#: period of the worker's watchdog on its parent [s]
WATCHDOG_S = 0.5
_worker_lock_fh = None


def _flock(path: Path, mode: str, blocking: bool = False, timeout_s: float = 0.0):
    """An open file holding an flock on ``path`` ('ex' | 'sh'), or None when it is held elsewhere
    (after ``timeout_s`` when ``blocking``). No-op (a plain open file) where fcntl is missing."""
    fh = open(path, "a+")
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return fh
    flag = fcntl.LOCK_EX if mode == "ex" else fcntl.LOCK_SH
    t_end = time.monotonic() + timeout_s
    while True:
        try:
            fcntl.flock(fh.fileno(), flag | fcntl.LOCK_NB)
            return fh
        except BlockingIOError:
            if not blocking or time.monotonic() > t_end:
                fh.close()
                return None
            time.sleep(0.1)


def _watch_parent(parent_pid: int) -> None:
    """Exit this worker as soon as its parent is gone (kill -9 of the batch leaves no orphans)."""
    import threading

    def loop():
        while True:
            if os.getppid() != parent_pid:
                os._exit(3)
            time.sleep(WATCHDOG_S)
    threading.Thread(target=loop, name="pilotsim-parent-watchdog", daemon=True).start()


def _worker_init(parent_pid: int | None = None, out_dir: str | None = None):
    import signal

    global _worker_lock_fh
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if parent_pid is not None:
        try:   # Linux: the kernel kills the worker with its parent
            import ctypes

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - not Linux
            pass
        if os.getppid() != parent_pid:
            os._exit(3)
        _watch_parent(parent_pid)
    if out_dir is not None:
        _worker_lock_fh = _flock(Path(out_dir) / WORKER_LOCK, "sh", blocking=True, timeout_s=60)


@contextlib.contextmanager
def _sigint_blocked():
    """SIGINT blocked in this thread for the block (POSIX; a no-op elsewhere). Processes started
    in the block inherit the blocked mask through fork and exec. A Ctrl-C meanwhile is not lost:
    it stays pending (or goes to another thread of this process) and raises KeyboardInterrupt as
    soon as it can (measured: tests/test_batch_faults.py, a SIGINT while the workers start)."""
    import signal

    mask = getattr(signal, "pthread_sigmask", None)
    if mask is None:   # pragma: no cover - not POSIX
        yield
        return
    old = mask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        mask(signal.SIG_SETMASK, old)


def _wait_exited(procs, timeout_s: float) -> bool:
    """Wait until every process of ``procs`` (multiprocessing.Process) has exited; True when they
    all did within ``timeout_s``. Decided by each process' sentinel (a pipe the kernel closes at
    its exit), not by ``is_alive()``: the pool's manager thread reaps the same processes, and a
    process reaped by that thread reads as alive here (waitpid fails with ECHILD, exitcode stays
    None; seen after a Ctrl-C: the process was gone from /proc, is_alive() was True)."""
    from multiprocessing.connection import wait

    sentinels = {}
    for p in procs:
        try:
            sentinels[p.sentinel] = p
        except ValueError:   # a closed Process object: it was joined and closed already
            continue
    t_end = time.monotonic() + timeout_s
    while sentinels:
        left = t_end - time.monotonic()
        if left <= 0:
            return False
        for s_ in wait(list(sentinels), timeout=left):
            sentinels.pop(s_, None)
    for p in procs:   # reap what is ours to reap (no zombies); the manager thread may have done it
        p.join(timeout=0)
    return True


class LocalRunner:
    """``ProcessPoolExecutor`` ('spawn' context) with ``workers`` processes (0: all cores)."""

    kind = "local"

    def __init__(self, workers: int = 0):
        if workers < 0:
            raise CaseError(f"--workers {workers}: expected >= 0 (0 = all cores)")
        self.workers = workers or os.cpu_count() or 1
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")  # one BLAS thread per worker process (inherited)
        self.out_dir: str | None = None
        self._ex = None

    def _executor(self):
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        if self._ex is None:
            try:   # multiprocessing's resource tracker unblocks SIGINT after starting itself (CPython
                # 3.11 resource_tracker.ensure_running): start it here, before submit blocks SIGINT
                from multiprocessing import resource_tracker

                resource_tracker.ensure_running()
            except (ImportError, OSError):  # pragma: no cover - not POSIX
                pass
            self._ex = ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context("spawn"),
                                           initializer=_worker_init, initargs=(os.getpid(), self.out_dir))
        return self._ex

    def rebuild(self):
        """A fresh pool after a worker died (the old one is broken: every pending future fails)."""
        if self._ex is not None:
            self.abort()
        self._ex = None

    def submit(self, fn, arg):
        # the pool starts its worker processes inside submit: with SIGINT blocked, so that they are
        # born with it blocked and a Ctrl-C while a worker is still starting (before _worker_init
        # ignores SIGINT) does not print that worker's KeyboardInterrupt traceback
        ex = self._executor()
        with _sigint_blocked():
            return ex.submit(fn, arg)

    def completed(self, futures):
        from concurrent.futures import as_completed

        return as_completed(futures)

    def close(self):
        if self._ex is not None:
            self._ex.shutdown(wait=True)

    def abort(self) -> bool:
        """Stop now: cancel what has not started, terminate and join the workers. True when every
        worker process is gone (then no temporary file of theirs is being written any more)."""
        if self._ex is None:
            return True
        procs = list((getattr(self._ex, "_processes", None) or {}).values())
        self._ex.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            if p.is_alive():
                p.terminate()
        gone = _wait_exited(procs, timeout_s=10.0)
        # join the executor's manager thread too: left running, it closes its wake-up pipe while the
        # interpreter's exit hook (concurrent.futures' _python_exit) writes to it, which printed
        # "Exception ignored ... OSError: Bad file descriptor" after a Ctrl-C (seen once under load)
        t = getattr(self._ex, "_executor_manager_thread", None)
        if t is not None:
            t.join(timeout=5)
        return gone


class DaskRunner:
    """A ``dask.distributed`` client on ``address`` (tcp://HOST:PORT) or ``scheduler_file``."""

    kind = "dask"

    def __init__(self, address: str | None = None, scheduler_file: str | None = None, timeout_s: float = 30):
        try:
            from distributed import Client
        except ImportError:
            raise CaseError("--scheduler: dask.distributed is not installed (pip install 'pilotsim[dask]')") from None
        where = address or f"scheduler file {scheduler_file}"
        if scheduler_file is not None and not Path(scheduler_file).is_file():
            raise CaseError(f"--scheduler-file {scheduler_file}: file not found")
        try:
            if address:
                self.client = Client(address, timeout=timeout_s)
            else:
                self.client = Client(scheduler_file=scheduler_file, timeout=timeout_s)
        except (OSError, TimeoutError) as exc:
            raise CaseError(f"--scheduler: cannot connect to {where} ({_one_line(exc)})") from None
        self.workers = len(self.client.scheduler_info().get("workers", {}))
        self._futures: list = []

    def submit(self, fn, arg):
        fu = self.client.submit(fn, arg, key=f"pilotsim-batch-{arg.name}-{time.time_ns()}", pure=False,
                                retries=0)
        self._futures.append(fu)
        return fu

    def completed(self, futures):
        from distributed import as_completed

        return as_completed(futures)

    def close(self):
        self.client.close()

    def abort(self) -> bool:
        """Cancel what has not started; running cases finish (their writes are atomic). False:
        workers elsewhere may still be writing."""
        try:
            self.client.cancel(self._futures)
        finally:
            self.client.close()
        return False


def make_runner(workers: int = 0, scheduler: str | None = None, scheduler_file: str | None = None):
    if scheduler and scheduler_file:
        raise CaseError("batch: give --scheduler or --scheduler-file, not both")
    if scheduler or scheduler_file:
        return DaskRunner(scheduler, scheduler_file)
    return LocalRunner(workers)


@dataclass
class BatchReport:
    out_dir: Path
    total: int
    skipped: list[str] = field(default_factory=list)
    outcomes: list[CaseOutcome] = field(default_factory=list)
    wall_s: float = 0.0
    workers: int = 0
    runner: str = ""

    @property
    def failed(self) -> list[CaseOutcome]:
        return [o for o in self.outcomes if o.status != "ok"]


def _clean_stale(out: Path) -> None:
    """Remove temporary files an interrupted run left (never a finished ``<name>.h5``)."""
    for pat in (".*.tmp", ".*.partial.h5", ".*.partial.h5.lock"):   # (the lock of a killed writer)
        for p in out.glob(pat):
            p.unlink(missing_ok=True)


def run_batch(tasks: list[CaseTask], out_dir, *, runner=None, resume: bool = False,
              progress: bool = True, fn: Callable = run_case) -> BatchReport:
    """Run ``tasks`` (skipping valid results with ``resume``) on ``runner`` (default: local pool).

    Ctrl-C stops the runner and re-raises ``KeyboardInterrupt``; every result file is written
    atomically, so what exists is complete.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with batch_lock(out):
        return _run_batch(tasks, out, runner=runner, resume=resume, progress=progress, fn=fn)


_HELD_LOCKS: dict[str, Any] = {}


class batch_lock:
    """Exclusive use of an output folder (re-entrant in one process): a second batch (or a
    ``--resume``) on a folder a live batch uses stops with one line; it then waits (up to 30 s)
    until orphaned workers of a killed batch have exited before it touches the folder."""

    def __init__(self, out):
        self.out = Path(out).resolve()
        self.key, self.mine = str(self.out), False

    def __enter__(self):
        if self.key in _HELD_LOCKS:
            return self
        self.out.mkdir(parents=True, exist_ok=True)
        fh = _flock(self.out / BATCH_LOCK, "ex")
        if fh is None:
            raise CaseError(f"batch --out {self.out}: another batch is running on this folder (lock "
                            f"{BATCH_LOCK} held); wait for it or use another --out")
        workers = _flock(self.out / WORKER_LOCK, "ex", blocking=True, timeout_s=30)
        if workers is None:
            fh.close()
            raise CaseError(f"batch --out {self.out}: worker processes of an earlier batch are still "
                            f"writing here ({WORKER_LOCK} held after 30 s); try again when they are gone")
        workers.close()   # released: this batch's own workers take it shared
        fh.seek(0)
        fh.truncate()
        fh.write(f"{socket.gethostname()} {os.getpid()}\n")
        fh.flush()
        _HELD_LOCKS[self.key] = fh
        self.mine = True
        return self

    def __exit__(self, *exc):
        if self.mine:
            _HELD_LOCKS.pop(self.key).close()
        return False


def _started_not_ended(out: Path, names: set[str]) -> dict[str, int]:
    """Cases of ``names`` whose last runs.log line on this host is ``start``: name -> worker pid."""
    host = socket.gethostname()
    last: dict[str, tuple[str, int]] = {}
    try:
        lines = (out / RUN_LOG).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return {}
    for ln in lines:
        parts = ln.split()
        if len(parts) == 5 and parts[1] == host and parts[4] in names:
            last[parts[4]] = (parts[3], int(parts[2]) if parts[2].isdigit() else 0)
    return {n: pid for n, (what, pid) in last.items() if what == "start"}


def _run_batch(tasks, out: Path, *, runner, resume, progress, fn) -> BatchReport:
    from concurrent.futures.process import BrokenProcessPool

    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    _clean_stale(out)
    rep = BatchReport(out, len(tasks))
    todo = []
    for t in tasks:
        if resume and result_is_valid(t):
            rep.skipped.append(t.name)
        else:
            todo.append(t)
    t0 = time.perf_counter()
    if not todo:
        return rep
    own = runner is None
    runner = runner or LocalRunner()
    if isinstance(runner, LocalRunner) and runner._ex is None:
        runner.out_dir = str(out)
    rep.workers, rep.runner = runner.workers, runner.kind
    cols = [TextColumn("batch"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
            TextColumn("[green]{task.fields[done]} done[/] [red]{task.fields[failed]} failed[/] "
                       "{task.fields[remaining]} remaining"), TimeElapsedColumn(), TimeRemainingColumn()]
    done = failed = 0
    import signal
    import threading

    old_term = None
    if threading.current_thread() is threading.main_thread():
        def _term(signum, frame):
            raise KeyboardInterrupt("SIGTERM")
        old_term = signal.signal(signal.SIGTERM, _term)   # SIGTERM: abort like Ctrl-C (workers stopped)
    attempts: dict[str, int] = {}

    def record_failure(t, error):
        o = CaseOutcome(t.name, "failed", 0.0, stage="worker", error=error)
        _atomic_text(t.error_path, json.dumps({"name": t.name, "stage": "worker", "error": o.error,
                                               "params": t.params}, default=str) + "\n")
        return o
    try:
        with Progress(*cols, disable=not progress, transient=False) as prog:
            bar = prog.add_task("batch", total=len(todo), done=0, failed=0, remaining=len(todo))
            pending = list(todo)
            while pending:
                futs = {runner.submit(fn, t): t for t in pending}
                pending, broken = [], []
                for fu in runner.completed(list(futs)):
                    t = futs[fu]
                    try:
                        o = fu.result()
                    except BrokenProcessPool:
                        broken.append(t)   # a worker died: which case it was is decided below
                        continue
                    except Exception as exc:  # noqa: BLE001 - cluster lost the task
                        o = record_failure(t, _one_line(exc))
                    rep.outcomes.append(o)
                    done += o.status == "ok"
                    failed += o.status != "ok"
                    prog.update(bar, advance=1, done=done, failed=failed, remaining=len(todo) - done - failed)
                if not broken:
                    break
                # a dead worker: the cases that were running get one more try each (the case that
                # kills its worker fails on its second try), the others are simply resubmitted
                running = _started_not_ended(out, {t.name for t in broken})
                runner.rebuild()
                for t in broken:
                    if t.name in running:
                        attempts[t.name] = attempts.get(t.name, 0) + 1
                        if attempts[t.name] >= 2:
                            o = record_failure(t, f"worker process died running this case (pid "
                                                  f"{running[t.name]}, twice); the other cases went on")
                            rep.outcomes.append(o)
                            failed += 1
                            prog.update(bar, advance=1, done=done, failed=failed,
                                        remaining=len(todo) - done - failed)
                            continue
                    pending.append(t)
    except BaseException:
        if runner.abort() is True:
            # the workers are gone: what they were writing (a case's .partial.h5, the temporary
            # file of its HDF5 write) is half-done; remove it now, not only at the next start
            _clean_stale(out)
        raise
    else:
        if own:
            runner.close()
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
    rep.wall_s = time.perf_counter() - t0
    return rep


# ----------------------------------------------------------------------------------------------
# summary
# ----------------------------------------------------------------------------------------------
def _param_units(key: str) -> str:
    leaf = key.split(".")[-1]
    for suf, u in (("_pct", "%"), ("_m", "m"), ("_kg", "kg"), ("_yr", "yr"), ("_deg", "deg"),
                   ("_hz", "Hz"), ("_n_m_rad", "N*m/rad"), ("_n_m_s_rad", "N*m*s/rad"), ("_s", "s")):
        if leaf.endswith(suf):
            return u
    return "kg/m^2" if leaf == "bmi" else "1"


def collect_rows(tasks: list[CaseTask]) -> tuple[list[dict], dict]:
    """One dict per task from its result / error file (status ok | failed | missing) and the
    units of each metric column."""
    from pilotsim.io.hdf5 import read_stage

    rows, units = [], {}
    for t in tasks:
        row: dict[str, Any] = {"case": t.name, **{f"param:{k}": v for k, v in t.params.items()}}
        if result_is_valid(t):
            g = read_stage(t.result_path, CASE_STAGE, with_units=True)
            row["status"], row["stage"], row["error"] = "ok", "", ""
            for k, d in g.get("metrics", {}).items():
                if k == "_attrs":
                    continue
                row[f"metric:{k}"] = float(d.data)
                units[k] = d.units
        elif t.error_path.is_file():
            try:
                rec = json.loads(t.error_path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                rec = {"stage": "?", "error": f"{t.error_path}: unreadable error record"}
            row["status"], row["stage"], row["error"] = "failed", rec.get("stage", ""), rec.get("error", "")
        else:
            row["status"], row["stage"], row["error"] = "missing", "", "no result file"
        rows.append(row)
    return rows, units


def _columns(rows):
    params, metrics = [], []
    for r in rows:
        for k in r:
            if k.startswith("param:") and k not in params:
                params.append(k)
            if k.startswith("metric:") and k not in metrics:
                metrics.append(k)
    return params, metrics


def write_summary(tasks: list[CaseTask], out_dir) -> tuple[Path, Path]:
    """``<dir>/summary.csv`` and ``<dir>/summary.h5`` (stage ``batch``: one row per case; stage
    ``batch_bdft``: the BDFT curves with reflex of the ok cases, when they share one grid)."""
    import numpy as np

    from pilotsim.io.hdf5 import Dataset, read_stage, write_stages

    out = Path(out_dir)
    rows, units = collect_rows(tasks)
    params, metrics = _columns(rows)
    header = ["case", "status", "stage", "error"] + [p[6:] for p in params] + [m[7:] for m in metrics]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        vals = [r["case"], r["status"], r["stage"], r["error"]]
        vals += ["" if r.get(p) is None else r.get(p) for p in params]
        vals += ["" if r.get(m) is None or (isinstance(r.get(m), float) and math.isnan(r[m]))
                 else repr(r[m]) for m in metrics]
        w.writerow(vals)
    csv_path = out / "summary.csv"
    _atomic_text(csv_path, buf.getvalue())

    data: dict[str, Any] = {"case_index": Dataset(np.arange(len(rows)), "1", description="case (row) index"),
                            "case": [r["case"] for r in rows], "status": [r["status"] for r in rows],
                            "stage": [r["stage"] for r in rows], "error": [r["error"] for r in rows],
                            # what each case was run from (pilotsim rerun summary.h5 repeats the batch)
                            "task_base": [t.base for t in tasks],
                            "task_overrides": [json.dumps(list(t.overrides)) for t in tasks],
                            "task_params": [json.dumps(t.params, sort_keys=True, default=str) for t in tasks],
                            "task_analysis": [t.analysis for t in tasks]}
    col_names = {}
    for p in params:
        key = p[6:]
        vals = [r.get(p) for r in rows]
        ds_name = "param_" + "".join(ch if ch.isalnum() or ch in "_.+-" else "_" for ch in key)
        col_names[ds_name] = key
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals if v is not None) \
                and any(v is not None for v in vals):
            arr = np.array([np.nan if v is None else float(v) for v in vals])
            data[ds_name] = Dataset(arr, _param_units(key), ("case_index",), description=key)
        else:
            data[ds_name] = ["" if v is None else _fmt_value(v) for v in vals]
    for m in metrics:
        key = m[7:]
        arr = np.array([r.get(m, np.nan) for r in rows], dtype=float)
        data[f"metric_{key}"] = Dataset(arr, units.get(key, "1"), ("case_index",))
    attrs = {"n_cases": len(rows), "n_ok": sum(r["status"] == "ok" for r in rows),
             "n_failed": sum(r["status"] == "failed" for r in rows),
             "n_missing": sum(r["status"] == "missing" for r in rows),
             "param_columns": [f"{k}={v}" for k, v in col_names.items()]}
    stages = {SUMMARY_STAGE: (data, attrs)}
    # BDFT curves with reflex (or the only setting) for population bands
    curves, freq, pos, idx = [], None, None, []
    for i, (t, r) in enumerate(zip(tasks, rows)):
        if r["status"] != "ok" or t.analysis != "impedance":   # full-pilot results keep theirs per case
            continue
        b = read_stage(t.result_path, "bdft_linear")
        imp = read_stage(t.result_path, "impedance")
        kp, kd = np.asarray(imp["kp"]), np.asarray(imp["kd"])
        on = (kp != 0) | (kd != 0)
        sel = on if on.any() else np.ones_like(on)
        f, p = np.asarray(b["frequency_hz"]), np.asarray(b["position_pct"])[sel]
        if freq is None:
            freq, pos = f, p
        if f.shape != freq.shape or not np.allclose(f, freq) or p.shape != pos.shape or not np.allclose(p, pos):
            curves = []
            attrs["bdft_note"] = "cases have different frequency grids or positions: no batch_bdft stage"
            break
        curves.append(np.asarray(b["lever_rotation"])[sel])
        idx.append(i)
    if curves:
        stages[SUMMARY_BDFT_STAGE] = ({
            "frequency_hz": Dataset(freq, "Hz"), "position_pct": Dataset(pos, "%"),
            "case_index": Dataset(np.array(idx), "1", description="row of the batch table"),
            "lever_rotation": Dataset(np.array(curves), "rad/(m/s^2)", ("case_index", "position_pct", "frequency_hz"),
                                      description="linear BDFT with the case's reflex"),
        }, {"input": "seat z acceleration", "output": "lever rotation"})
    h5_path = out / "summary.h5"
    partial = out / ".summary.partial.h5"  # rebuilt from the case files, never merged
    partial.unlink(missing_ok=True)
    write_stages(partial, stages, command_line=None)
    os.replace(partial, h5_path)
    return csv_path, h5_path


__all__ = ["GridFile", "PopulationGrid", "CaseTask", "CaseOutcome", "BatchReport", "ANALYSES",
           "load_grid", "expand_grid", "expand_inputs", "run_case", "result_is_valid", "run_batch",
           "LocalRunner", "DaskRunner", "make_runner", "collect_rows", "write_summary"]
