"""One HDF5 layout for the results of every pilotsim stage.

Layout (``layout_version`` 1, documented for users in ``docs/results.md``)::

    /                       attrs: format='pilotsim-results', layout_version=1
    /<stage>/               one group per stage (case, model, kinematics, ..., animation)
        <name>              numeric dataset, attrs: units (always), description, dims
        <name>_real         complex data as two real datasets, attrs: units, complex_pair=<name>,
        <name>_imag             part='real'|'imag'
        <names>             variable-length UTF-8 strings (joint / muscle / axis names)
        <sub>/              nested dicts become sub-groups (same rules)
    /provenance/            attrs: layout_version, versions, git commit, host, UTC times, command
        case_text               line, case_sha256; the resolved case text (UTF-8 string)
        stages/<stage>/         attrs: written_utc, command_line, command, parameters_json (the
                                CLI parameters of the command chain that wrote the stage, JSON),
                                case_sha256, case_path, case_file_sha256, model_files,
                                model_sha256 (every model file the case loads, composition parts
                                included), input_sha256 (case text + defining arguments + model
                                sha256), versions, git_commit, host
            case_text           the resolved case text the stage was computed from

Axes named in ``Dataset.dims`` are other datasets of the same group; they are made HDF5
dimension scales (``H5DS``) and, for readers without dimension-scale support (MATLAB
``h5read``), their names are also stored as the string-list attribute ``dims``.

Writes are atomic: the previous file is read into memory (HDF5 core driver), the stage group
is replaced there, and the new file image is written to a temporary file in the same folder,
fsync'ed and ``os.replace``'d over the original. A crash leaves the previous file untouched
(and at most a stale ``.<name>.*.tmp`` next to it, which can be deleted); a full disk or a
read-only folder is one ``OSError`` naming the file, with nothing left behind.

No pickles; the only object references in a file are those the HDF5 dimension-scale API keeps
itself (``DIMENSION_LIST`` / ``REFERENCE_LIST``).
"""
from __future__ import annotations

import datetime as _dt
import hashlib
import importlib.metadata
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import h5py
import numpy as np

from pilotsim.errors import DataError

LAYOUT_VERSION = 1
FORMAT_NAME = "pilotsim-results"

#: Stage (group) names used by the pipeline; others are allowed if they are identifiers.
STAGES = (
    "case", "model", "kinematics", "dynamics", "activation", "impedance", "bdft_linear",
    "sweep", "multisine", "comparison", "bounce", "animation",
)

#: Set by the CLI's ``--overwrite`` option: replace a stage written by another run without asking.
ALLOW_REPLACE = False
#: command-line options that do not change a stage's numbers (left out of its input identity)
_NEUTRAL_OPTIONS = {"--out": 1, "--overwrite": 0, "--no-progress": 0, "--workers": 1, "--plot": 1,
                    "--bode": 1, "--animate": 1, "--resume": 0}

#: Test hook: seconds to sleep after each dataset written (used to test interrupted writes).
_DELAY_ENV = "PILOTSIM_TEST_WRITE_DELAY_S"

#: Datasets with more elements than this are written chunked with gzip (level 4) + shuffle.
_COMPRESS_MIN_SIZE = 4096

_RESERVED_DS_ATTRS = {"units", "description", "dims", "complex_pair", "part", "dtype",
                      "CLASS", "NAME", "DIMENSION_LIST", "REFERENCE_LIST", "_Netcdf4Dimid"}
#: File-format bounds: objects readable by HDF5 1.8 and later (MATLAB, older h5py/netCDF).
_LIBVER = ("earliest", "v108")
_NAME_RE = re.compile(r"^[A-Za-z0-9_.+\-]+$")
_STR_DT = h5py.string_dtype(encoding="utf-8")


@dataclass
class Dataset:
    """A numeric (or string) array with its units and axis names.

    Parameters
    ----------
    data : array_like
        Real, complex, integer, boolean or string data; a scalar gives a 0-d dataset.
    units : str
        Units of the values (``'1'`` for dimensionless); required and non-empty for numbers.
    dims : tuple of str
        For each axis, the name of a 1-D dataset of the same group used as its dimension scale
        (``''`` for an axis without scale); empty tuple for none.
    description : str
        Free text stored as the ``description`` attribute.
    """

    data: Any
    units: str
    dims: tuple[str, ...] = ()
    description: str = ""


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------
def _utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return ""


def _git_commit() -> str:
    """Commit of the running pilotsim, when known: the source checkout it runs from (editable
    install; ``+dirty`` if modified), else the commit pip recorded for a VCS install
    (``direct_url.json``); ``''`` when unknown (e.g. ``pip install .`` of a folder: then the
    package version, ``pilotsim_version``, is what identifies the code)."""
    root = Path(__file__).resolve().parents[2]
    if (root / ".git").exists():
        try:
            sha = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                                 text=True, timeout=5, check=True).stdout.strip()
            dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                    "--untracked-files=no"], capture_output=True, text=True,
                                   timeout=5).stdout.strip()
            return sha + ("+dirty" if dirty else "")
        except (OSError, subprocess.SubprocessError):
            pass
    return _installed_commit()


def _installed_commit() -> str:
    """``vcs_info.commit_id`` of pip's ``direct_url.json`` (PEP 610) for pilotsim, or ''."""
    import json

    try:
        text = importlib.metadata.distribution("pilotsim").read_text("direct_url.json")
        info = json.loads(text) if text else {}
    except (importlib.metadata.PackageNotFoundError, ValueError, OSError):
        return ""
    return str(info.get("vcs_info", {}).get("commit_id", ""))


def _source_kind() -> str:
    root = Path(__file__).resolve().parents[2]
    if (root / "pyproject.toml").exists():
        return "source checkout" if (root / ".git").exists() else "source tree"
    return "installed package"


def _is_str_list(x) -> bool:
    return isinstance(x, (list, tuple)) and all(isinstance(s, str) for s in x)


def _attr_value(v, where: str):
    """Python value -> something h5py stores as a plain attribute."""
    if isinstance(v, (bool, np.bool_)):
        return np.bool_(v)
    if isinstance(v, str):
        return v
    if isinstance(v, (int, float, np.integer, np.floating)):
        return v
    if isinstance(v, (list, tuple, np.ndarray)):
        if len(v) == 0:
            return np.zeros(0)
        if _is_str_list(v) or (isinstance(v, np.ndarray) and v.dtype.kind in "US"):
            return np.array([str(s) for s in v], dtype=_STR_DT)
        arr = np.asarray(v)
        if arr.dtype.kind in "biuf" and arr.ndim == 1:
            return arr
    raise ValueError(f"{where}: attribute values must be str, numbers or lists of numbers/str; "
                     f"got {type(v).__name__} {v!r:.60}")


def _attr_to_py(v):
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.ndarray):
        if v.dtype.kind == "O" or v.dtype.kind in "SU":
            return [s.decode("utf-8") if isinstance(s, bytes) else str(s) for s in v.tolist()]
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


def _check_name(name: str, where: str) -> None:
    if not isinstance(name, str) or not _NAME_RE.match(name) or name.startswith("_"):
        raise ValueError(f"{where}: invalid name {name!r}: expected letters, digits, '_', '.', "
                         f"'+', '-' and not starting with '_'")


def _create(g: h5py.Group, name: str, arr: np.ndarray) -> h5py.Dataset:
    if arr.ndim > 0 and arr.size > _COMPRESS_MIN_SIZE and arr.dtype.kind in "biuf":
        ds = g.create_dataset(name, data=arr, compression="gzip", compression_opts=4,
                              shuffle=True, chunks=True)
    else:
        ds = g.create_dataset(name, data=arr)
    delay = os.environ.get(_DELAY_ENV)
    if delay:
        g.file.flush()
        time.sleep(float(delay))
    return ds


def _write_group(g: h5py.Group, data: Mapping, where: str) -> None:
    if not isinstance(data, Mapping):
        raise ValueError(f"{where}: expected a dict of datasets, got {type(data).__name__}")
    pending_dims: list[tuple[list[h5py.Dataset], tuple[str, ...], str]] = []
    for key, value in data.items():
        if key == "_attrs":
            for ak, av in (value or {}).items():
                g.attrs[ak] = _attr_value(av, f"{where}/@{ak}")
            continue
        _check_name(key, where)
        w = f"{where}/{key}"
        if isinstance(value, Mapping):
            _write_group(g.create_group(key), value, w)
            continue
        if isinstance(value, str) or _is_str_list(value) or (
                isinstance(value, np.ndarray) and value.dtype.kind in "US"):
            _write_strings(g, key, value, None, w)
            continue
        if not isinstance(value, Dataset):
            raise ValueError(f"{w}: numeric data needs units: wrap it as "
                             f"Dataset(data, units='...') (got {type(value).__name__})")
        written = _write_dataset(g, key, value, w)
        if value.dims:
            pending_dims.append((written, tuple(value.dims), w))
    for dsets, dims, w in pending_dims:
        _attach_dims(g, dsets, dims, w)
    _auto_dims(g)


#: attribute of the index dimension scales the writer adds for unnamed axes (not returned by read_stage)
AUTO_DIM_ATTR = "pilotsim_auto_dim"


def _auto_dims(g: h5py.Group) -> None:
    """Give every unnamed axis of the group's numeric datasets its own index dimension scale
    ``<name>_dim<axis>`` (integers 0..n-1, attribute :data:`AUTO_DIM_ATTR`), so that netCDF-style
    readers (netCDF4, xarray/h5netcdf) see named dimensions on every axis; 1-D datasets that are
    dimension scales themselves are left alone."""
    for key in list(g):
        ds = g[key]
        if not isinstance(ds, h5py.Dataset) or ds.ndim == 0 or ds.attrs.get(AUTO_DIM_ATTR) is not None:
            continue
        if ds.is_scale:
            continue
        for axis in range(ds.ndim):
            if len(ds.dims[axis]):
                continue
            base = _attr_to_py(ds.attrs.get("complex_pair", "")) or key
            name = f"{base}_dim{axis}"
            if name not in g:
                sc = g.create_dataset(name, data=np.arange(ds.shape[axis], dtype=np.int64))
                sc.attrs["units"] = "1"
                sc.attrs["description"] = f"index of axis {axis} of {base}"
                sc.attrs[AUTO_DIM_ATTR] = np.uint8(1)
                sc.make_scale(name)
            sc = g[name]
            if sc.shape[0] != ds.shape[axis]:
                continue
            ds.dims[axis].attach_scale(sc)
            ds.dims[axis].label = name


def _write_strings(g, key, value, ds_meta: Dataset | None, where) -> list[h5py.Dataset]:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, str):
        arr = np.array(value, dtype=_STR_DT)
    else:
        if not _is_str_list(value):
            raise ValueError(f"{where}: expected a list of str, got {value!r:.60}")
        arr = np.array(list(value), dtype=_STR_DT)
    ds = _create(g, key, arr)
    if ds_meta is not None:
        if ds_meta.units:
            ds.attrs["units"] = ds_meta.units
        if ds_meta.description:
            ds.attrs["description"] = ds_meta.description
    return [ds]


def _write_dataset(g: h5py.Group, key: str, d: Dataset, where: str) -> list[h5py.Dataset]:
    raw = d.data
    if isinstance(raw, str) or _is_str_list(raw) or (
            isinstance(raw, np.ndarray) and raw.dtype.kind in "US"):
        return _write_strings(g, key, raw, d, where)
    if not isinstance(d.units, str) or not d.units.strip():
        raise ValueError(f"{where}: every numeric dataset needs units (use '1' when "
                         f"dimensionless), got units={d.units!r}")
    arr = np.asarray(raw)
    if arr.dtype.kind not in "biufc":
        raise ValueError(f"{where}: expected numeric, boolean or string data, got dtype "
                         f"{arr.dtype} ({type(raw).__name__})")
    if d.dims and len(d.dims) != arr.ndim:
        raise ValueError(f"{where}: dims {tuple(d.dims)} name {len(d.dims)} axes but the data "
                         f"has shape {arr.shape}")
    out = []
    if arr.dtype.kind == "c":
        for part, vals in (("real", arr.real), ("imag", arr.imag)):
            ds = _create(g, f"{key}_{part}", np.ascontiguousarray(vals))
            ds.attrs["complex_pair"] = key
            ds.attrs["part"] = part
            out.append(ds)
    elif arr.dtype.kind == "b":
        ds = _create(g, key, arr.astype(np.uint8))
        ds.attrs["dtype"] = "bool"
        out.append(ds)
    else:
        out.append(_create(g, key, arr))
    for ds in out:
        ds.attrs["units"] = d.units
        if d.description:
            ds.attrs["description"] = d.description
        if d.dims:
            ds.attrs["dims"] = np.array([str(x or "") for x in d.dims], dtype=_STR_DT)
    return out


def _attach_dims(g: h5py.Group, dsets, dims, where: str) -> None:
    for axis, dim in enumerate(dims):
        if not dim:
            continue
        if dim not in g or not isinstance(g[dim], h5py.Dataset):
            raise ValueError(f"{where}: dims[{axis}]={dim!r} is not a dataset of the same group "
                             f"(datasets: {sorted(k for k in g if isinstance(g[k], h5py.Dataset))})")
        scale = g[dim]
        if scale.ndim != 1:
            raise ValueError(f"{where}: dimension scale {dim!r} must be 1-D, has shape {scale.shape}")
        for ds in dsets:
            if ds.name == scale.name:
                continue
            if ds.shape[axis] != scale.shape[0]:
                raise ValueError(f"{where}: axis {axis} has length {ds.shape[axis]} but its scale "
                                 f"{dim!r} has length {scale.shape[0]}")
            if not scale.is_scale:
                scale.make_scale(dim)
            ds.dims[axis].attach_scale(scale)
            ds.dims[axis].label = dim


def _read_group(g: h5py.Group, with_units: bool) -> dict:
    out: dict[str, Any] = {"_attrs": {k: _attr_to_py(v) for k, v in g.attrs.items()}}
    pairs: dict[str, dict[str, h5py.Dataset]] = {}
    for key in g:
        obj = g[key]
        if isinstance(obj, h5py.Group):
            out[key] = _read_group(obj, with_units)
            continue
        if obj.attrs.get(AUTO_DIM_ATTR) is not None:
            continue  # index scale added by the writer for an unnamed axis
        pair = obj.attrs.get("complex_pair")
        if pair is not None:
            pairs.setdefault(_attr_to_py(pair), {})[_attr_to_py(obj.attrs.get("part", ""))] = obj
            continue
        out[key] = _read_dataset(obj, with_units)
    for name, parts in pairs.items():
        if set(parts) != {"real", "imag"}:
            raise DataError(f"{g.file.filename}: {g.name}/{name}: complex pair incomplete "
                            f"(found parts {sorted(parts)}, expected real and imag)")
        value = parts["real"][()] + 1j * parts["imag"][()]
        out[name] = _wrap(parts["real"], value) if with_units else value
    return out


def _wrap(ds: h5py.Dataset, value) -> Dataset:
    a = ds.attrs
    dims = tuple(_attr_to_py(a["dims"])) if "dims" in a else ()
    return Dataset(value, _attr_to_py(a.get("units", "")), dims,
                   _attr_to_py(a.get("description", "")))


def _read_dataset(ds: h5py.Dataset, with_units: bool):
    if h5py.check_string_dtype(ds.dtype) is not None:
        raw = ds[()]
        value = (raw.decode("utf-8") if isinstance(raw, bytes) else str(raw)) if ds.ndim == 0 \
            else [s.decode("utf-8") if isinstance(s, bytes) else str(s) for s in raw.tolist()]
    else:
        value = ds[()]
        if _attr_to_py(ds.attrs.get("dtype", "")) == "bool":
            value = np.asarray(value).astype(bool)
    return _wrap(ds, value) if with_units else value


def _check_file(path: Path) -> None:
    """Raise DataError unless ``path`` is a pilotsim result file of this layout version."""
    if not path.is_file():
        raise DataError(f"{path}: result file not found")
    if not h5py.is_hdf5(path):
        raise DataError(f"{path}: not an HDF5 file (expected a pilotsim result file)")
    try:
        with h5py.File(path, "r") as f:
            ver = f.attrs.get("layout_version")
            fmt = _attr_to_py(f.attrs.get("format", ""))
            by = _attr_to_py(f["provenance"].attrs.get("pilotsim_version", "?")) \
                if "provenance" in f else "?"
    except OSError as exc:
        raise DataError(f"{path}: cannot be opened as HDF5 ({exc})") from None
    if fmt != FORMAT_NAME or ver is None:
        raise DataError(f"{path}: not a pilotsim result file (no format='{FORMAT_NAME}' / "
                        f"layout_version attributes on '/')")
    if int(ver) != LAYOUT_VERSION:
        raise DataError(f"{path}: layout_version {int(ver)} (written by pilotsim {by}), this "
                        f"pilotsim reads layout_version {LAYOUT_VERSION}; re-run the case or use "
                        f"a matching pilotsim version")


def _open_read(path) -> h5py.File:
    path = Path(path)
    _check_file(path)
    return h5py.File(path, "r")


# ----------------------------------------------------------------------------------------------
# public API
# ----------------------------------------------------------------------------------------------
def write_stage(path, stage: str, data: dict, attrs: dict | None = None, *,
                case_text: str | None = None, command_line: list[str] | None = None,
                overwrite: bool = False) -> Path:
    """Write (replace) the group ``/<stage>`` of the result file ``path`` atomically.

    Other groups stay as they are; ``/provenance`` is updated. See the module docstring and
    ``docs/results.md`` for the layout.

    Parameters
    ----------
    path : path-like
        Result file (created when missing).
    stage : str
        Stage name, one of :data:`STAGES` or another identifier (not ``provenance``).
    data : dict
        ``name -> Dataset | str | list[str] | dict`` (dicts become sub-groups; a ``'_attrs'``
        key in a dict gives that group's attributes).
    attrs : dict, optional
        Attributes of the stage group (str, numbers, lists of numbers or str).
    case_text : str, optional
        Resolved case text to store in ``/provenance/case_text`` (kept from before if None).
    command_line : list of str, optional
        Command line to record (default ``sys.argv``).

    Returns
    -------
    Path
        The result file.
    """
    return write_stages(path, {stage: (data, attrs)}, case_text=case_text,
                        command_line=command_line, overwrite=overwrite)


def run_inputs(command_line) -> list[str]:
    """The arguments of a command line that define a stage's numbers (the program name and
    options such as ``--out``, ``--workers``, ``--overwrite`` left out)."""
    args = list(command_line or [])[1:]
    out, skip = [], 0
    for a in args:
        if skip:
            skip -= 1
            continue
        opt = a.split("=", 1)[0]
        if opt in _NEUTRAL_OPTIONS:
            skip = 0 if "=" in a else _NEUTRAL_OPTIONS[opt]
            continue
        out.append(a)
    return out


#: version of :func:`input_sha256` stored with each stage (``input_identity``); stages without it
#: were written before the model files were part of the identity (text and arguments only)
INPUT_IDENTITY = 2


def input_sha256(case_text: str | None, command_line, model_sha256=None) -> str:
    """Identity of a stage's inputs: the resolved case text, the defining command arguments and
    the sha256 of every model file the case loads (``model_sha256``; None gives the identity of
    version 1, text and arguments only, for stages written before version 2)."""
    import json

    items = [case_text or "", run_inputs(command_line)]
    if model_sha256 is not None:
        items.append(sorted(model_sha256))
    text = json.dumps(items, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def stage_inputs(case_text: str | None, case=None) -> dict:
    """The files a stage depends on (:meth:`pilotsim.case.load.Case.input_files`) for the case
    object given, else for the case of this process whose resolved text is ``case_text``; ``{}``
    when unknown (e.g. a stage written without a case, or from a case text read from a file)."""
    if case is None and case_text:
        from pilotsim.case.load import case_for_text

        case = case_for_text(case_text)
    if case is None:
        return {}
    return case.input_files()


def _check_replace(path: Path, stages, case_text, command_line, overwrite: bool, model_sha) -> None:
    """Refuse to replace a stage that another run (other case text, arguments or model files)
    wrote."""
    if overwrite or ALLOW_REPLACE or not path.exists():
        return
    with h5py.File(path, "r") as f:
        sg = f.get("provenance/stages")
        for stage in stages:
            if sg is None or stage not in sg or stage not in f:
                continue
            a = sg[stage].attrs
            old = _attr_to_py(a.get("input_sha256", ""))
            version = int(_attr_to_py(a.get("input_identity", 1)))
            new = input_sha256(case_text, command_line, model_sha if version >= 2 else None)
            if old and old != new:
                cmd = " ".join(_attr_to_py(a.get("command_line", [])) or ["?"])
                why = "other case or arguments"
                if version >= 2 and sorted(_attr_to_py(a.get("model_sha256", [])) or []) != sorted(model_sha):
                    if input_sha256(case_text, command_line) == input_sha256(
                            _attr_to_py(sg[stage]["case_text"][()]) if "case_text" in sg[stage] else None,
                            _attr_to_py(a.get("command_line", []))):
                        why = "same case and arguments, but a model file changed since"
                raise DataError(f"{path}: /{stage} holds the result of another run ('{cmd}', {why}); "
                                f"not replaced: pass --overwrite to replace it, or --out another file")


def check_replace(path, stages, *, case, command_line=None) -> None:
    """The replace check of :func:`write_stages` made BEFORE a command computes anything: a stage
    of ``stages`` (names) in the existing file ``path`` that another run wrote (other case text,
    arguments or model files) raises the same one-line DataError the write would raise (unless
    ``--overwrite``), so that a refused replace costs no computation. ``case``: the loaded case;
    ``command_line``: the one the write will record (default ``sys.argv``, as there)."""
    path = Path(path)
    if not path.exists():
        return
    _check_file(path)
    cmd = list(command_line) if command_line is not None else list(sys.argv)
    inputs = stage_inputs(case.resolved_text, case)
    _check_replace(path, list(stages), case.resolved_text, cmd, False, inputs.get("model_sha256", []))


def write_stages(path, stages: Mapping[str, tuple[dict, dict | None]], *,
                 case_text: str | None = None, command_line: list[str] | None = None,
                 overwrite: bool = False, case=None) -> Path:
    """Write several stage groups at once (one atomic replace); see :func:`write_stage`.

    A stage that exists in the file and was written from other inputs (resolved case text,
    defining command arguments or model files, :func:`input_sha256`) is not replaced unless
    ``overwrite`` (or the CLI's ``--overwrite``): DataError, the file stays as it was.

    ``case`` (a :class:`pilotsim.case.load.Case`) names the case whose files (case path, model
    files and their sha256) are recorded; by default the case loaded in this process whose
    resolved text is ``case_text`` (:func:`stage_inputs`). The running CLI command and its
    parameters come from :func:`pilotsim.runinfo.command_chain`."""
    path = Path(path)
    for stage, spec in stages.items():
        _check_name(stage, str(path))
        if stage == "provenance":
            raise ValueError(f"{path}: 'provenance' is reserved and cannot be written as a stage")
        if not (isinstance(spec, tuple) and len(spec) == 2):
            raise ValueError(f"{path}: stages[{stage!r}] must be a tuple (data, attrs)")
    if path.exists():
        _check_file(path)
    cmd = list(command_line) if command_line is not None else list(sys.argv)
    if case is not None and case_text is None:
        case_text = case.resolved_text
    if case_text is None and path.exists():  # the stage inherits the file's case text
        with h5py.File(path, "r") as f:
            if "provenance/case_text" in f:
                case_text = _read_dataset(f["provenance/case_text"], False)
    from pilotsim import runinfo

    inputs = stage_inputs(case_text, case)
    chain = runinfo.command_chain()
    _check_replace(path, stages, case_text, cmd, overwrite, inputs.get("model_sha256", []))
    command_line = cmd

    def edit(f):
        for stage, (data, attrs) in stages.items():
            if stage in f:
                del f[stage]
            g = f.create_group(stage)
            for ak, av in (attrs or {}).items():
                g.attrs[ak] = _attr_value(av, f"{path}:/{stage}/@{ak}")
            _write_group(g, data, f"{path}:/{stage}")
        _write_provenance(f, list(stages), case_text, command_line, inputs, chain)
    return _atomic_update(path, edit)


def _write_provenance(f: h5py.File, stages: list[str], case_text, command_line, inputs=None,
                      chain=None) -> None:
    import json

    inputs, chain = dict(inputs or {}), list(chain or [])
    p = f.require_group("provenance")
    now = _utc_now()
    cmd = list(command_line) if command_line is not None else list(sys.argv)
    commit = _git_commit()
    if "created_utc" not in p.attrs:
        p.attrs["created_utc"] = now
    info = {
        "layout_version": LAYOUT_VERSION,
        "pilotsim_version": _version("pilotsim"),
        "exudyn_version": _version("exudyn"),
        "numpy_version": np.__version__,
        "scipy_version": _version("scipy"),
        "control_version": _version("control"),
        "h5py_version": h5py.__version__,
        "hdf5_version": h5py.version.hdf5_version,
        "python_version": platform.python_version(),
        "git_commit": commit,
        "host": platform.node(),
        "pilotsim_source": _source_kind(),
        "modified_utc": now,
        "command_line": cmd,
    }
    for k, v in info.items():
        p.attrs[k] = _attr_value(v, f"/provenance/@{k}")
    if case_text is not None:
        if "case_text" in p:
            del p["case_text"]
        ds = p.create_dataset("case_text", data=np.array(case_text, dtype=_STR_DT))
        ds.attrs["description"] = "resolved case text (after overrides)"
        p.attrs["case_sha256"] = hashlib.sha256(case_text.encode("utf-8")).hexdigest()
    elif "case_sha256" not in p.attrs:
        p.attrs["case_sha256"] = ""
    sg = p.require_group("stages")
    text = case_text if case_text is not None else (
        _read_dataset(p["case_text"], False) if "case_text" in p else None)
    for stage in stages:
        if stage in sg:
            del sg[stage]
        s = sg.create_group(stage)
        s.attrs["written_utc"] = now
        s.attrs["command_line"] = _attr_value(cmd, "/provenance/stages/@command_line")
        s.attrs["case_sha256"] = p.attrs["case_sha256"]
        model_sha = list(inputs.get("model_sha256", []))
        s.attrs["input_sha256"] = input_sha256(text, cmd, model_sha)
        s.attrs["input_identity"] = INPUT_IDENTITY
        s.attrs["command"] = chain[-1]["command"] if chain else ""
        s.attrs["parameters_json"] = json.dumps(chain, sort_keys=True, allow_nan=True)
        for k in ("case_path", "case_file_sha256", "recording_file", "recording_sha256"):
            s.attrs[k] = str(inputs.get(k, ""))
        s.attrs["model_files"] = np.array([str(x) for x in inputs.get("model_files", [])], dtype=_STR_DT)
        s.attrs["model_sha256"] = np.array(model_sha, dtype=_STR_DT)
        for k in ("git_commit", "host", "pilotsim_version", "exudyn_version", "numpy_version",
                  "scipy_version", "control_version", "h5py_version", "python_version"):
            s.attrs[k] = _attr_value(info[k], f"/provenance/stages/{stage}/@{k}")
        if text is not None:  # each stage carries the case it was computed from
            ds = s.create_dataset("case_text", data=np.array(text, dtype=_STR_DT))
            ds.attrs["description"] = "resolved case text of this stage (after overrides)"


def read_stage(path, stage: str, *, with_units: bool = False) -> dict:
    """Read the group ``/<stage>`` of a result file.

    Returns a dict ``name -> numpy array`` (strings as ``list[str]``, complex pairs recombined
    into one complex array ``<name>``, sub-groups as dicts) plus ``'_attrs'`` (the group's
    attributes). With ``with_units=True`` every value (strings included, with ``units=''``
    unless stored) is a :class:`Dataset` carrying units, dims and description.

    Raises
    ------
    DataError
        When the file is missing, not HDF5, of another ``layout_version`` or lacks the stage.
    """
    with _open_read(path) as f:
        if stage not in f or not isinstance(f[stage], h5py.Group) or stage == "provenance":
            present = [k for k in f if k != "provenance"]
            raise DataError(f"{path}: no group '/{stage}' (stages present: "
                            f"{', '.join(present) or 'none'})")
        return _read_group(f[stage], with_units)


def list_stages(path) -> list[str]:
    """Stage groups present in a result file, in file order (``/provenance`` excluded)."""
    with _open_read(path) as f:
        return [k for k in f if k != "provenance" and isinstance(f[k], h5py.Group)]


def read_provenance(path) -> dict:
    """``/provenance`` as a dict: its attributes, ``case_text`` (str or None) and ``stages``
    (``stage -> {written_utc, command_line, command, parameters (the decoded parameters_json:
    list of {command, params}), case_sha256, case_path, case_file_sha256, model_files,
    model_sha256, input_sha256, versions, git_commit, host, case_text}``: the case and inputs
    each stage was computed from)."""
    import json

    with _open_read(path) as f:
        if "provenance" not in f:
            raise DataError(f"{path}: no group '/provenance'")
        p = f["provenance"]
        out = {k: _attr_to_py(v) for k, v in p.attrs.items()}
        out["case_text"] = _read_dataset(p["case_text"], False) if "case_text" in p else None
        out["stages"] = {}
        for s in p.get("stages", {}):
            g = p["stages"][s]
            out["stages"][s] = {k: _attr_to_py(v) for k, v in g.attrs.items()}
            st = out["stages"][s]
            st["case_text"] = _read_dataset(g["case_text"], False) if "case_text" in g else None
            for k in ("model_files", "model_sha256"):
                if isinstance(st.get(k), str):
                    st[k] = [st[k]]
                st[k] = list(st.get(k) or [])
            try:
                st["parameters"] = json.loads(st.get("parameters_json") or "[]")
            except ValueError:
                st["parameters"] = []
        return out


def _memory_file(image: bytes | None) -> h5py.File:
    """An HDF5 file held in memory (core driver, no backing store): empty, or opened from the
    bytes ``image`` of a file; objects within HDF5 1.8 bounds (:data:`_LIBVER`)."""
    fapl = h5py.h5p.create(h5py.h5p.FILE_ACCESS)
    fapl.set_fapl_core(block_size=1 << 20, backing_store=False)
    fapl.set_libver_bounds(h5py.h5f.LIBVER_EARLIEST, h5py.h5f.LIBVER_V18)
    if image is None:
        fid = h5py.h5f.create(b"pilotsim-in-memory.h5", h5py.h5f.ACC_TRUNC, fapl=fapl)
    else:
        fapl.set_file_image(image)
        fid = h5py.h5f.open(b"pilotsim-in-memory.h5", h5py.h5f.ACC_RDWR, fapl=fapl)
    return h5py.File(fid)


#: longest wait [s] for another process writing the same result file
LOCK_TIMEOUT_S = 300.0


class _ResultLock:
    """Exclusive lock of one result file for a read-modify-write: ``flock`` on ``.<name>.lock``
    next to it (released by the kernel if the process dies). The lock file is removed on release;
    a waiter that then holds a lock on the removed file notices (other inode) and locks again.
    A second writer waits (up to :data:`LOCK_TIMEOUT_S`, then one-line DataError), so two
    writers of one file cannot lose a stage. Local-file locks: not across NFS hosts."""

    def __init__(self, path: Path):
        self.path = path
        self.lock = path.parent / f".{path.name}.lock"
        self.fd = -1

    def __enter__(self):
        import fcntl

        deadline = time.monotonic() + LOCK_TIMEOUT_S
        while True:
            fd = os.open(self.lock, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                while True:
                    try:
                        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                        break
                    except BlockingIOError:
                        if time.monotonic() > deadline:
                            raise DataError(f"{self.path}: another process has been writing this result file for "
                                            f"more than {LOCK_TIMEOUT_S:g} s (lock {self.lock}); try again later") from None
                        time.sleep(0.05)
                mine = os.fstat(fd)
                try:
                    now = os.stat(self.lock)
                except FileNotFoundError:
                    now = None
            except BaseException:
                os.close(fd)
                raise
            if now is not None and (now.st_ino, now.st_dev) == (mine.st_ino, mine.st_dev):
                self.fd = fd
                return self
            os.close(fd)   # the previous holder removed the file while we waited: lock the new one

    def __exit__(self, *exc):
        try:
            self.lock.unlink()
        except OSError:
            pass
        os.close(self.fd)
        self.fd = -1
        return False


def _atomic_update(path: Path, edit) -> Path:
    """Apply ``edit(h5py.File)`` to the result file ``path`` (or a new one) and replace it atomically.

    The file is edited in memory (HDF5 core driver, from the bytes of the old file) and its new
    image written to a temporary file in the same folder with plain writes, fsync'ed and
    ``os.replace``'d over ``path``. So a full disk or a read-only folder is a plain ``OSError``
    naming the file (HDF5 itself, writing to a full disk, fails while closing and leaves its
    objects half-open: "Can't destroy cache (slist already enabled?)"), and the old file is
    untouched whatever happens. The read-modify-write holds the file's lock (:class:`_ResultLock`):
    a second writer of the same file waits for the first, so neither loses the other's stage."""
    path = Path(path)
    folder = path.resolve().parent
    folder.mkdir(parents=True, exist_ok=True)
    with _ResultLock(path):
        return _update_locked(path, folder, edit)


def _update_locked(path: Path, folder: Path, edit) -> Path:
    image = path.read_bytes() if path.exists() else None
    with _memory_file(image) as f:
        f.attrs["format"] = FORMAT_NAME
        f.attrs["layout_version"] = LAYOUT_VERSION
        edit(f)
        f.flush()
        image = f.id.get_file_image()
    fd, tmp_name = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
    tmp = Path(tmp_name)
    try:
        # mkstemp makes the file 0600: give it the existing file's mode, else the usual 0666 - umask
        if path.exists():
            os.chmod(tmp, path.stat().st_mode & 0o7777)
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        try:
            with os.fdopen(fd, "wb") as fh:
                fd = -1
                fh.write(image)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:
            if exc.filename is None:   # a failed write() does not name the file
                raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
            raise
        os.replace(tmp, path)
        try:
            dfd = os.open(folder, os.O_RDONLY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
        except OSError:  # pragma: no cover - directories cannot be fsync'ed on some systems
            pass
    except BaseException:
        if fd >= 0:
            os.close(fd)
        tmp.unlink(missing_ok=True)
        raise
    return path


def copy_stages(src, dst, stages) -> Path:
    """Copy the groups ``stages`` of the result file ``src`` with their provenance
    (``/provenance/stages/<stage>``) into ``dst`` (created when missing; other groups of ``dst``
    stay), atomically like :func:`write_stages`. ``dst``'s root provenance is taken from ``src``
    when ``dst`` is new."""
    src, dst = Path(src), Path(dst)
    _check_file(src)
    if dst.exists():
        _check_file(dst)

    def edit(f):
        with h5py.File(src, "r") as s:
            new = "provenance" not in f
            p = f.require_group("provenance")
            if new:
                for k, v in s["provenance"].attrs.items():
                    p.attrs[k] = v
                if "case_text" in s["provenance"]:
                    s.copy(s["provenance/case_text"], p, name="case_text")
            p.attrs["modified_utc"] = _utc_now()
            sg = p.require_group("stages")
            for stage in stages:
                # the stage is rebuilt from what read_stage gives (H5Ocopy between files would keep
                # dimension-scale references into the source file); its provenance has none
                data = _read_group(s[stage], True)
                attrs = data.pop("_attrs")
                if stage in f:
                    del f[stage]
                g = f.create_group(stage)
                for ak, av in attrs.items():
                    g.attrs[ak] = _attr_value(av, f"{dst}:/{stage}/@{ak}")
                _write_group(g, data, f"{dst}:/{stage}")
                if stage in sg:
                    del sg[stage]
                s.copy(s["provenance/stages"][stage], sg, name=stage)
    return _atomic_update(dst, edit)


#: datasets that are timings of the run, not results (left out when a rerun is compared)
TIMING_DATASETS = frozenset({"wall_time_s"})


def stage_differences(old: Mapping, new: Mapping, *, skip=TIMING_DATASETS) -> list[dict]:
    """Compare two stages read by :func:`read_stage`: for every dataset, ``{'name', 'shape',
    'max_rel_diff', 'note'}``, where ``max_rel_diff`` is ``max|new - old| / max|old|`` over the
    elements (NaN in the same places and equal infinities count as equal; ``max|new - old|`` when
    ``old`` is all zeros; ``inf`` for a different shape, a missing dataset, NaN or infinity in
    other places, or different strings; 0 for equal strings). Datasets named in ``skip`` (the
    last path component) are reported with ``note='timing, not compared'`` and
    ``max_rel_diff`` None."""
    a, b = dict(iter_datasets(old)), dict(iter_datasets(new))
    out = []
    for name in sorted(set(a) | set(b)):
        row = {"name": name, "shape": None, "max_rel_diff": 0.0, "note": ""}
        out.append(row)
        if name.split("/")[-1] in skip:
            row.update(max_rel_diff=None, note="timing, not compared")
            continue
        if name not in a or name not in b:
            row.update(max_rel_diff=float("inf"), note="only in the " + ("rerun" if name in b else "stored stage"))
            continue
        x, y = a[name], b[name]
        if isinstance(x, (str, list)) or isinstance(y, (str, list)):
            if x != y:
                row.update(max_rel_diff=float("inf"), note="strings differ")
            continue
        x, y = np.asarray(x), np.asarray(y)
        row["shape"] = tuple(x.shape)
        if x.shape != y.shape:
            row.update(max_rel_diff=float("inf"), note=f"shape {x.shape} -> {y.shape}")
            continue
        if x.size == 0:
            continue
        if x.dtype.kind == "b" or y.dtype.kind == "b":
            x, y = x.astype(np.uint8), y.astype(np.uint8)
        x, y = x.astype(complex if "c" in (x.dtype.kind, y.dtype.kind) else float), \
            y.astype(complex if "c" in (x.dtype.kind, y.dtype.kind) else float)
        fx, fy = np.isfinite(x), np.isfinite(y)
        same_special = (~fx & ~fy) & ((np.isnan(x) & np.isnan(y)) | (x == y))
        if np.any((~fx | ~fy) & ~same_special):
            row.update(max_rel_diff=float("inf"), note="NaN/inf in other places")
            continue
        both = fx & fy
        if not both.any():
            continue
        d = float(np.max(np.abs(y[both] - x[both])))
        scale = float(np.max(np.abs(x[both])))
        row["max_rel_diff"] = d / scale if scale > 0 else d
        if scale == 0:
            row["note"] = "stored values all 0: absolute difference"
    return out


def iter_datasets(data: Mapping, prefix: str = ""):
    """Yield ``(path, value)`` for every dataset of a dict returned by :func:`read_stage`
    (nested groups flattened to ``'sub/name'``; ``'_attrs'`` skipped)."""
    for k, v in data.items():
        if k == "_attrs":
            continue
        if isinstance(v, Mapping):
            yield from iter_datasets(v, f"{prefix}{k}/")
        else:
            yield f"{prefix}{k}", v


__all__ = ["Dataset", "LAYOUT_VERSION", "STAGES", "write_stage", "write_stages", "read_stage",
           "list_stages", "read_provenance", "iter_datasets", "input_sha256", "stage_inputs", "copy_stages",
           "stage_differences", "TIMING_DATASETS"]
