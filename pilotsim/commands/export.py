"""``pilotsim export RESULT --csv DIR``: one CSV per dataset of a result file.

Files: ``DIR/<stage>/<sub-group>/<name>.csv``; scalars of a group go to ``scalars.csv`` there
(columns ``name, value, units``). Header row: ``name [units]`` per column. The rows run along
the dataset's longest axis with a numeric scale (frequency, time, lever position), else along
its first axis; that axis' scale is the first column (for settings: their labels, followed by
the per-setting parameters such as ``position_pct``, ``kp``, ``kd``). Every other combination of
axes is one column ``name[<label>,<label>]`` with the labels of their scales (muscle or axis
names, setting labels, values in ``%g``) or the index, e.g. ``K_n_m_rad[lever,lever]``. Complex
values give two columns ``... real`` and ``... imag``. Datasets that would need more than 10000
columns are skipped (listed on the terminal).
"""
from __future__ import annotations

import csv
from pathlib import Path

import click
import numpy as np


def _num(x) -> str:
    return repr(float(x)) if isinstance(x, (float, np.floating)) else str(x)


def _value(ds):
    return getattr(ds, "data", ds)


def _columns(name: str, units: str, values: np.ndarray):
    """(header, column array) pairs of a 1-D column, complex split into real/imag."""
    u = f" [{units}]" if units else ""
    if np.iscomplexobj(values):
        return [(f"{name} real{u}", values.real), (f"{name} imag{u}", values.imag)]
    return [(f"{name}{u}", values)]


def _fmt_labels(values) -> list[str]:
    """Short, unique text labels of a scale's values (``%g``; full precision only if needed)."""
    vals = list(values)
    if all(isinstance(v, str) for v in vals):
        return vals
    short = [f"{float(v):g}" for v in vals]
    return short if len(set(short)) == len(short) else [_num(v) for v in vals]


def _axis_labels(data: dict, key: str, a: np.ndarray, dims) -> list:
    """Per axis of dataset ``key``: (scale name or '', labels or None)."""
    n_labels = len(_value(data["labels"])) if isinstance(_value(data.get("labels")), list) else -1
    out = []
    for i, n in enumerate(a.shape):
        scale = dims[i] if i < len(dims) else ""
        lv = _value(data[scale]) if scale and scale in data and scale != key else None
        if lv is not None and len(lv) != n:
            lv = None
        if scale == "setting" and n_labels == n:
            lv = _value(data["labels"])  # the settings' readable names instead of their index
        elif lv is None and not scale and n_labels == n:
            lv = _value(data["labels"])
        elif lv is None and not scale:  # files without dims: the impedance group's axes by length
            if i == 0 and "setting" in data and len(np.atleast_1d(_value(data["setting"]))) == n:
                scale, lv = "setting", np.atleast_1d(_value(data["setting"]))
            elif i > 0 and isinstance(_value(data.get("inceptor_axis")), list) \
                    and len(_value(data["inceptor_axis"])) == n:
                scale, lv = "inceptor_axis", _value(data["inceptor_axis"])
        out.append((scale if lv is not None else "", lv))
    return out


def _table(data: dict, key: str, ds) -> list[list[str]]:
    """Rows of the CSV of an N-d dataset: one row per value of its row axis (the longest axis with
    a numeric scale, e.g. frequency or time; else the first), one column per combination of the
    other axes, named ``key[label,label]`` from their scales (names, setting labels, values)."""
    from pilotsim.io.hdf5 import Dataset

    a = np.asarray(_value(ds))
    units = ds.units if isinstance(ds, Dataset) else ""
    dims = tuple(ds.dims) if isinstance(ds, Dataset) else ()
    axes = _axis_labels(data, key, a, dims)
    numeric = [i for i, (sc, lv) in enumerate(axes)
               if lv is not None and not isinstance(lv, list) and np.asarray(lv).dtype.kind in "iuf"
               and sc != "setting"]
    row = max(numeric, key=lambda i: a.shape[i]) if numeric else 0
    a = np.moveaxis(a, row, 0)
    others = [axes[i] for i in range(len(axes)) if i != row]
    cols = []
    scale, lv = axes[row]
    if isinstance(lv, list):  # names (muscles, axes) or the settings' labels
        cols.append((scale if scale and scale != "setting" else "setting", np.array(lv, dtype=object)))
    elif lv is not None:
        cols += _columns(scale, getattr(data[scale], "units", ""), np.asarray(lv))
    if scale == "setting":  # per-setting parameters next to the values (position, gains)
        order = ("position_pct", "kp", "kd", "tlam_level", "stable")
        for k, d in sorted(data.items(), key=lambda kv: (order.index(kv[0]) if kv[0] in order else len(order))):
            if (k not in (key, "setting") and isinstance(d, Dataset) and tuple(d.dims) == ("setting",)
                    and np.asarray(d.data).ndim == 1 and len(d.data) == a.shape[0]):
                cols += _columns(k, d.units, np.asarray(d.data))
    if a.ndim == 1:
        cols += _columns(key, units, a)
    else:
        labels = [_fmt_labels(lv) if lv is not None else [str(j) for j in range(n)]
                  for (sc, lv), n in zip(others, a.shape[1:])]
        flat = a.reshape(a.shape[0], -1)
        for j, idx in enumerate(np.ndindex(*a.shape[1:])):
            lab = ",".join(labels[m][x] for m, x in enumerate(idx))
            cols += _columns(f"{key}[{lab}]", units, flat[:, j])
    arrays = [c for _, c in cols]
    rows = [[h for h, _ in cols]]
    rows += [[_num(c[i]) if not isinstance(c[i], str) else c[i] for c in arrays] for i in range(len(arrays[0]))]
    return rows


def export_group(data: dict, folder: Path, prefix: str = "") -> tuple[list[Path], list[str]]:
    """Write the datasets of one group dict (from ``read_stage(..., with_units=True)``)."""
    from pilotsim.io.hdf5 import Dataset

    written: list[Path] = []
    skipped: list[str] = []
    scalars = []
    folder.mkdir(parents=True, exist_ok=True)
    for key, ds in data.items():
        if key == "_attrs":
            continue
        if isinstance(ds, dict):
            w, s = export_group(ds, folder / key, f"{prefix}{key}/")
            written += w
            skipped += s
            continue
        value = ds.data if isinstance(ds, Dataset) else ds
        units = ds.units if isinstance(ds, Dataset) else ""
        if isinstance(value, str):
            scalars.append((key, value, units))
            continue
        if isinstance(value, list):
            rows = [[key]] + [[s] for s in value]
        else:
            a = np.asarray(value)
            if a.ndim == 0:
                v = a[()]
                scalars.append((key, f"{_num(v.real)}{v.imag:+}j" if np.iscomplexobj(a)
                                else _num(v), units))
                continue
            if a.ndim > 2 and int(np.prod(a.shape[1:])) > 10000:
                skipped.append(f"{prefix}{key} {a.shape} (more than 10000 columns)")
                continue
            rows = _table(data, key, ds)
        p = folder / f"{key}.csv"
        tmp = p.with_name(f".{p.name}.tmp")
        with tmp.open("w", newline="", encoding="utf-8") as fh:
            csv.writer(fh).writerows(rows)
        tmp.replace(p)
        written.append(p)
    if scalars:
        p = folder / "scalars.csv"
        with p.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["name", "value", "units"])
            w.writerows(scalars)
        written.append(p)
    return written, skipped


def export_csv(result, folder, stages=None) -> tuple[list[Path], list[str]]:
    """Export the given (default: all) stages of ``result`` to CSV files below ``folder``."""
    from pilotsim.io.hdf5 import list_stages, read_stage

    present = list_stages(result)
    written, skipped = [], []
    for stage in (stages or present):
        data = read_stage(result, stage, with_units=True)
        w, s = export_group(data, Path(folder) / stage, f"{stage}/")
        written += w
        skipped += s
    return written, skipped


@click.command("export")
@click.argument("result", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--csv", "csv_dir", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="folder for the CSV files (one per dataset)")
@click.option("--stage", "stages", multiple=True, help="export only this stage (repeatable)")
def command(result, csv_dir, stages):
    """Export the datasets of a RESULT file as CSV files with a 'name [units]' header row."""
    written, skipped = export_csv(result, csv_dir, list(stages) or None)
    click.echo(f"{len(written)} CSV files written below {csv_dir}")
    for s in skipped:
        click.echo(f"  skipped: {s}")
