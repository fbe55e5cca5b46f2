"""``pilotsim show RESULT``: what a result file holds, its key numbers and its provenance."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

#: Columns of the impedance table (dataset names), in this order, when present.
IMPEDANCE_COLUMNS = ("position_pct", "J_kg_m2", "K_n_m_rad", "R_n_m_s_rad", "f_hz", "zeta")
#: 1-D datasets up to this length are printed in full.
SMALL_1D = 12


def _fmt(v) -> str:
    if isinstance(v, (complex, np.complexfloating)):
        return f"{v.real:.4g}{v.imag:+.4g}j"
    if isinstance(v, (float, np.floating)):
        return f"{v:.4g}"
    return str(v)


def _shape(v) -> str:
    if isinstance(v, list):
        return f"{len(v)} str"
    if isinstance(v, str):
        return "str"
    a = np.asarray(v)
    kind = {"c": "complex", "f": "float", "i": "int", "u": "uint", "b": "bool"}.get(a.dtype.kind, str(a.dtype))
    return f"{'x'.join(map(str, a.shape)) or 'scalar'} {kind}"


def _walk(data: dict, prefix=""):
    for k, v in data.items():
        if k == "_attrs":
            continue
        if isinstance(v, dict):
            yield from _walk(v, f"{prefix}{k}/")
        else:
            yield prefix + k, v


def impedance_table(stage: dict) -> list[str]:
    """Lines of the table of the impedance parameters present in ``stage`` (with units): one row
    per setting, the first inceptor axis (matrix diagonal [0, 0]); statically unstable settings
    (``stable`` = 0) say so instead of a NaN frequency."""
    from pilotsim.stages.impedance import stable_flags

    cols = [c for c in IMPEDANCE_COLUMNS if c in stage]
    if not cols:
        return []
    vals = []
    for c in cols:
        a = np.asarray(stage[c].data)
        a = a.reshape(len(a), -1)[:, 0] if a.ndim > 1 else np.atleast_1d(a)  # [i, 0, 0] / [i, 0]
        vals.append(a)
    n = max(len(v) for v in vals)
    stable = stable_flags(stage)
    heads = [f"{c} [{stage[c].units}]" for c in cols]
    rows = [[_fmt(v[i]) if i < len(v) else "" for v in vals] for i in range(n)]
    if stable is not None and len(stable) == n and not stable.all():
        for i in np.nonzero(~stable)[0]:
            for j, c in enumerate(cols):
                if c in ("f_hz", "zeta"):
                    rows[i][j] = "unstable" if c == "f_hz" else "-"
    w = [max(len(h), *(len(r[j]) for r in rows)) for j, h in enumerate(heads)]
    out = ["  ".join(h.rjust(w[j]) for j, h in enumerate(heads))]
    out += ["  ".join(r[j].rjust(w[j]) for j in range(len(cols))) for r in rows]
    return out


def describe(path) -> list[str]:
    """The text printed by ``pilotsim show`` (list of lines)."""
    from pilotsim.io.hdf5 import list_stages, read_provenance, read_stage

    lines = [f"{path}"]
    for stage in list_stages(path):
        data = read_stage(path, stage, with_units=True)
        attrs = data.get("_attrs", {})
        lines.append("")
        lines.append(f"/{stage}" + (f"   ({len(attrs)} attributes)" if attrs else ""))
        for k, v in attrs.items():
            lines.append(f"    @{k} = {_fmt(v) if not isinstance(v, list) else v}")
        for name, ds in _walk(data):
            units = getattr(ds, "units", "")
            value = getattr(ds, "data", ds)
            dims = getattr(ds, "dims", ())
            dim_txt = f"  dims {tuple(dims)}" if dims else ""
            line = f"  {name:32s} {_shape(value):18s} [{units}]{dim_txt}" if units else \
                f"  {name:32s} {_shape(value):18s}"
            a = None if isinstance(value, (str, list)) else np.asarray(value)
            if a is not None and a.ndim == 0:
                line += f" = {_fmt(a[()])}"
            elif a is not None and a.ndim == 1 and len(a) <= SMALL_1D:
                line += " = [" + ", ".join(_fmt(x) for x in a) + "]"
            elif isinstance(value, list) and len(value) <= SMALL_1D:
                line += " = " + ", ".join(value)
            elif isinstance(value, str):
                line += f" = {value[:60]!r}"
            lines.append(line)
        if stage == "impedance":
            table = impedance_table(data)
            if table:
                lines.append("  impedance parameters:")
                lines += ["    " + t for t in table]
    prov = read_provenance(path)
    lines.append("")
    lines.append("provenance:")
    for k in ("pilotsim_version", "git_commit", "exudyn_version", "control_version",
              "numpy_version", "scipy_version", "h5py_version", "created_utc", "modified_utc"):
        if k in prov:
            lines.append(f"  {k:18s} {prov[k]}")
    if prov.get("command_line"):
        lines.append(f"  {'command_line':18s} {' '.join(prov['command_line'])}")
    if prov.get("case_text") is not None:
        lines.append(f"  {'case':18s} {len(prov['case_text'].splitlines())} lines, sha256 "
                     f"{prov.get('case_sha256', '')[:16]}...")
    for s, info in prov.get("stages", {}).items():
        by = f" by {info['command']}" if info.get("command") else ""
        lines.append(f"  stage {s:12s} written {info.get('written_utc', '?')}{by}")
        for f, sha in zip(info.get("model_files", []), info.get("model_sha256", [])):
            lines.append(f"    model file {f} (sha256 {sha[:12]}...)")
    return lines


@click.command("show")
@click.argument("result", type=click.Path(dir_okay=False, path_type=Path))
def command(result):
    """Show the stages of a RESULT file (HDF5) with their datasets, units, key numbers (small
    datasets, the impedance table) and the provenance."""
    for line in describe(result):
        click.echo(line)
