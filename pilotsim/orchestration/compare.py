"""The library part of ``pilotsim compare RESULT`` (orchestration layer): pilotsim's linear BDFT against published / user pilot models and
experimental (frequency, damping) tables.

References, in this order: ``--ref`` names or files (default: the case's ``compare.references``),
the case's ``compare.user_references`` (from the result's provenance ``case_text``, or from
``--case CASE``), and ``--ref-file FILE.yaml`` (one reference mapping, a list of them, or
``{references: [...]}``). Inline references are validated by the registry
(:func:`pilotsim.references.reference_from_dict`): a malformed one is a one-line DataError.
"""
from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np


DEFAULT_REFS = ("mayo-meso", "mayo-ecto")
EXP_COLUMNS = ("position_pct", "f_hz", "zeta")


def _units(key: str) -> str:
    if "ratio" in key or "zeta" in key:
        return "1"
    if "db" in key:
        return "dB"
    if "deg" in key:
        return "deg"
    return "Hz"


def case_sections(text: str, source: str) -> tuple[dict, list]:
    """(validated case without user references as a dict of sections, raw user references).

    The user references are taken out before the case is validated, so that the registry (not
    the case schema) reports what is wrong with them.
    """
    import yaml

    from pilotsim.case.schema import CaseFile
    from pilotsim.errors import DataError

    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise DataError(f"{source}: invalid YAML ({getattr(exc, 'problem', exc)})") from None
    if not isinstance(raw, dict):
        raise DataError(f"{source}: expected a case mapping, got {type(raw).__name__}")
    comp = raw.get("compare") or {}
    if not isinstance(comp, dict):
        raise DataError(f"{source}: compare: expected a mapping, got {comp!r}")
    comp = dict(comp)
    user = comp.pop("user_references", None) or []
    if not isinstance(user, list):
        raise DataError(f"{source}: compare.user_references: expected a list of references, got {user!r}")
    raw = dict(raw, compare=comp)
    try:
        spec = CaseFile.model_validate(raw)
    except Exception as exc:  # noqa: BLE001 - pydantic ValidationError: first error in one line
        errs = getattr(exc, "errors", lambda: [])()
        where = ".".join(str(x) for x in errs[0]["loc"]) if errs else "?"
        msg = errs[0]["msg"] if errs else str(exc).splitlines()[0]
        raise DataError(f"{source}: case key '{where}': {msg}") from None
    return {"spec": spec}, user


def user_references(user: list, source: str) -> list:
    from pilotsim.references import reference_from_dict

    return [reference_from_dict(d, f"{source}: compare.user_references[{i}]") for i, d in enumerate(user)]


def ref_file_references(path: str) -> list:
    """References from a YAML file: one mapping, a list of mappings, or {references: [...]}."""
    import yaml

    from pilotsim.errors import DataError
    from pilotsim.references import reference_from_dict

    try:
        d = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise DataError(f"{path}: cannot read reference file ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise DataError(f"{path}: invalid YAML ({getattr(exc, 'problem', exc)})") from None
    if isinstance(d, dict) and set(d) == {"references"}:
        d = d["references"]
    if isinstance(d, dict):
        return [reference_from_dict(d, path)]
    if isinstance(d, list) and d:
        return [reference_from_dict(x, f"{path}[{i}]") for i, x in enumerate(d)]
    raise DataError(f"{path}: expected a reference mapping or a non-empty list of them, got {type(d).__name__}")


def read_experimental(path: str) -> list[dict]:
    """CSV with a header row containing position_pct, f_hz, zeta (other columns ignored)."""
    from pilotsim.errors import DataError

    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(line for line in fh if line.strip() and not line.lstrip().startswith("#")))
    except OSError as exc:
        raise DataError(f"{path}: cannot read experimental table ({exc.strerror})") from None
    if not rows:
        raise DataError(f"{path}: empty experimental table; expected a header {','.join(EXP_COLUMNS)}")
    head = [h.strip() for h in rows[0]]
    missing = [c for c in EXP_COLUMNS if c not in head]
    if missing:
        raise DataError(f"{path}: header: missing column(s) {missing}; got {head}, expected {list(EXP_COLUMNS)}")
    idx = {c: head.index(c) for c in EXP_COLUMNS}
    out = []
    for n, r in enumerate(rows[1:], start=2):
        vals = {}
        for c, i in idx.items():
            try:
                v = float(r[i])
            except (IndexError, ValueError):
                raise DataError(f"{path} line {n}: column {c}: expected a number, got "
                                f"{(r[i] if i < len(r) else '')!r}") from None
            if not np.isfinite(v):
                raise DataError(f"{path} line {n}: column {c}: expected a finite number, got {v!r}")
            vals[c] = v
        out.append(vals)
    if not out:
        raise DataError(f"{path}: no data rows")
    return out


def impedance_table(imp: dict, rows: str = "total") -> list[dict]:
    """Per-position (f, zeta) of the impedance stage: 'total' rows (reflex on; all rows when no
    reflex row exists) or 'intrinsic' rows (Kp = Kd = 0); first inceptor axis; TLAM 0 first;
    unstable settings (K <= 0, no resonance) are left out."""
    pos = np.asarray(imp["position_pct"], float)
    kp, kd = np.asarray(imp["kp"], float), np.asarray(imp["kd"], float)
    tl = np.asarray(imp.get("tlam_level", np.zeros_like(pos)), float)
    f = np.asarray(imp["f_hz"], float).reshape(len(pos), -1)[:, 0]
    z = np.asarray(imp["zeta"], float).reshape(len(pos), -1)[:, 0]
    K = np.asarray(imp["K_n_m_rad"], float).reshape(len(pos), -1)[:, 0]
    reflex = (kp != 0) | (kd != 0)
    sel = ~reflex if rows == "intrinsic" else (reflex if reflex.any() else np.ones_like(reflex))
    out = {}
    for i in sorted(np.nonzero(sel)[0], key=lambda i: (tl[i], i)):
        if pos[i] in out or not (K[i] > 0 and np.isfinite(f[i]) and np.isfinite(z[i])):
            continue
        out[float(pos[i])] = {"position_pct": float(pos[i]), "f_hz": float(f[i]), "zeta": float(z[i])}
    return list(out.values())


def _metrics_group(per_setting, labels, stable) -> dict:
    """``/comparison/metrics``: one (setting, reference) array per metric, with the settings'
    index, label and stability and the reference names as dimension scales."""
    from pilotsim.io.hdf5 import Dataset

    if not per_setting:
        return {}
    refs = [r["reference"] for r in per_setting[0][1]]
    keys = [k for k in per_setting[0][1][0] if k != "reference"]
    idx = [i for i, _ in per_setting]
    g = {"setting": Dataset(np.array(idx), "1", description="bdft_linear setting index"),
         "reference": refs,
         "label": Dataset([labels[i] for i in idx], "", ("setting",)),
         "stable": Dataset(np.array([-1 if stable is None else int(stable[i]) for i in idx], np.int8), "1",
                           ("setting",), "1 stable, 0 unstable (scores not meaningful), -1 unknown")}
    for k in keys:
        g[k] = Dataset(np.array([[row[k] for row in rows] for _, rows in per_setting], float), _units(k),
                       ("setting", "reference"))
    return g


def metric_rows(metrics: dict) -> list[dict]:
    """The rows of a ``/comparison/metrics`` group (``read_stage(...)['metrics']``): one dict per
    (setting, reference) with ``setting``, ``label``, ``reference``, ``stable`` and the metrics."""
    val = lambda d: getattr(d, "data", d)  # noqa: E731
    if "setting" not in metrics:
        return []
    idx = np.atleast_1d(val(metrics["setting"]))
    refs = list(val(metrics["reference"]))
    labels = list(val(metrics.get("label", [str(i) for i in idx])))
    stable = np.atleast_1d(val(metrics.get("stable", np.full(len(idx), -1))))
    keys = [k for k in metrics if k not in ("_attrs", "setting", "reference", "label", "stable")]
    out = []
    for a, i in enumerate(idx):
        for b, ref in enumerate(refs):
            out.append({"setting": int(i), "label": labels[a], "reference": ref, "stable": int(stable[a]),
                        **{k: float(np.asarray(val(metrics[k]))[a, b]) for k in keys}})
    return out


def default_compare_path(result) -> Path:
    """``compare``'s own result file next to its input: ``<stem>_compare.h5``."""
    result = Path(result)
    return result.with_name(f"{result.stem}_compare.h5")


def run_compare(result, *, refs=None, case=None, ref_files=(), setting=None, lever_length=None, band=None,
                plot_path=None, experimental=None, impedance_rows="total", echo=print, title=None,
                out=None, command_line=None) -> dict:
    """Compare the result's ``bdft_linear`` with references, write stage ``comparison``.

    ``out``: the file to write; None writes into ``result`` itself. Into any other file the
    compared groups (``bdft_linear``, ``impedance`` when present) are copied too, with the input's
    case text, so that the comparison file stands on its own (``pilotsim plot --what bode``).

    Returns ``{'metrics': {setting label: [row dicts]}, 'experimental': TableComparison | None,
    'references': {name: Reference-like info}, 'figures': [paths], 'lever_length_m', 'band_hz'}``.
    """
    from pilotsim import paths
    from pilotsim.errors import DataError
    from pilotsim.io.hdf5 import Dataset, list_stages, read_provenance, read_stage
    from pilotsim.references import load_reference, to_lever_rotation
    from pilotsim.stages.compare import compare_frf, compare_table
    from pilotsim.viz.plots import bode_figure

    out_file = out
    b = read_stage(result, "bdft_linear")
    f, H, labels = np.asarray(b["frequency_hz"]), np.atleast_2d(b["lever_rotation"]), list(b["labels"])
    # the case: --case, else the result's provenance
    if case is not None:
        cpath = paths.resolve(case, "cases")
        if cpath is None:
            raise DataError(f"--case {case}: case file not found")
        ctext, csource = Path(cpath).read_text(encoding="utf-8"), str(cpath)
    else:
        ctext, csource = read_provenance(result).get("case_text"), f"{result}: provenance case_text"
    spec, user = None, []
    if ctext:
        sec, user = case_sections(ctext, csource)
        spec = sec["spec"]
    if lever_length is None:
        if spec is None or spec.inceptor is None:
            raise DataError(f"{result}: provenance has no inceptor length; pass --lever-length or --case")
        lever_length = spec.inceptor.length
    if band is None:
        lo, hi = spec.compare.band_hz if spec is not None else (1.0, 8.0)
    else:
        try:
            lo, hi = (float(x) for x in band.split(":"))
        except ValueError:
            raise DataError(f"--band: expected FROM:TO, got {band[:60]!r}") from None
        if not 0 <= lo < hi < float("inf"):
            raise DataError(f"--band {band!r}: expected 0 <= FROM < TO, finite")
    alpha = tuple(spec.compare.integrator_poles_rad_s) if spec is not None else (-0.05, -0.1)
    names = list(refs) if refs else (list(spec.compare.references) if spec is not None else list(DEFAULT_REFS))
    loaded = [load_reference(r) for r in names]
    loaded += user_references(user, csource)
    for rf in ref_files:
        loaded += ref_file_references(rf)
    ref_tfs, ref_info = {}, {}
    for ref in loaded:
        if ref.name in ref_tfs:
            raise DataError(f"{ref.source}: reference name '{ref.name}' given twice; names must be unique")
        a = tuple(ref.params.get("alpha_rad_s", alpha))
        sign = int(ref.params.get("axis_sign", 1))
        ref_tfs[ref.name] = to_lever_rotation(ref, lever_length, alpha=a, sign=sign)
        ref_info[ref.name] = ref
    exp_rows = read_experimental(experimental) if experimental is not None else None
    if exp_rows is not None and "impedance" not in list_stages(result):
        raise DataError(f"{result}: --experimental needs the stage 'impedance' (run pilotsim impedance)")
    idx = range(len(labels)) if setting is None else [setting]
    if setting is not None and not 0 <= setting < len(labels):
        raise DataError(f"--setting {setting}: bdft_linear has settings 0..{len(labels) - 1}")
    from pilotsim.stages.impedance import stable_flags

    stable = stable_flags(b, read_stage(result, "impedance") if "impedance" in list_stages(result) else None)
    if stable is None or len(stable) != len(labels):
        stable = None
    metrics, per_setting = {}, []
    for i in idx:
        cmp = compare_frf(f, H[i], ref_tfs, band=(lo, hi)) if ref_tfs else None
        if cmp is None:
            continue
        unstable = stable is not None and not stable[i]
        echo(f"[{i}] {labels[i]}" + ("  UNSTABLE setting (K not positive definite): its linear BDFT is not "
                                     "a steady-state response, the scores below do not measure agreement"
                                     if unstable else ""))
        echo(cmp.format())
        metrics[labels[i]] = cmp.rows()
        per_setting.append((i, cmp.rows()))
    out = _metrics_group(per_setting, labels, stable)
    w = 2 * np.pi * f
    refs_stage = {}
    for name, tf in ref_tfs.items():
        ref = ref_info[name]
        refs_stage[name] = {
            "_attrs": {"citation": ref.citation, "kind": ref.kind, "source": ref.source,
                       "num": np.asarray(tf.num[0][0], float), "den": np.asarray(tf.den[0][0], float)},
            "frequency_hz": Dataset(f, "Hz"),
            "response": Dataset(np.asarray(tf(1j * w)).ravel(), "rad/(m/s^2)", ("frequency_hz",))}
    data = {"metrics": out, "references": refs_stage}
    table = None
    if exp_rows is not None:
        model_rows = impedance_table(read_stage(result, "impedance"), impedance_rows)
        table = compare_table(exp_rows, model_rows)
        echo(f"experimental table {experimental} vs impedance ({impedance_rows} rows):")
        echo(table.format())
        nan = float("nan")
        col = lambda k: np.array([nan if r[k] is None else r[k] for r in table.rows], float)  # noqa: E731
        data["experimental"] = {
            "_attrs": {"source": str(experimental), "impedance_rows": impedance_rows},
            "position_pct": Dataset(col("position_pct"), "%"),
            **{k: Dataset(col(k), u, ("position_pct",)) for k, u in (
                ("f_exp_hz", "Hz"), ("f_model_hz", "Hz"), ("f_error_pct", "%"), ("zeta_exp", "1"),
                ("zeta_model", "1"), ("zeta_error", "1"))}}
    from pilotsim.io.hdf5 import write_stages

    attrs = {"lever_length_m": float(lever_length), "band_hz": [lo, hi], "integrator_poles_rad_s": list(alpha),
             "references": list(ref_tfs), "input_file": str(Path(result).resolve())}
    target = Path(result) if out_file is None else Path(out_file)
    from pilotsim.runinfo import RERUN_INPUTS_ATTR, rerun_inputs

    # the files read, for pilotsim rerun (registry references are package data: the version identifies
    # them); the compared result only when the comparison goes to another file (written into the result
    # itself, e.g. by a report, it compares stages of the same run, which that run's rerun reproduces)
    own = target.resolve() == Path(result).resolve()
    attrs[RERUN_INPUTS_ATTR] = rerun_inputs(result=None if own else result,
                                            case=cpath if case is not None else None,
                                            ref_files=list(ref_files), experimental=experimental)
    stages = {"comparison": (data, attrs)}
    if target.resolve() != Path(result).resolve():
        for st in ("bdft_linear", "impedance"):
            if st in list_stages(result):
                g = read_stage(result, st, with_units=True)
                stages[st] = (g, g.pop("_attrs", None))
    write_stages(target, stages, case_text=read_provenance(result).get("case_text"), command_line=list(sys.argv) if command_line is None else command_line)
    echo(f"comparison: {target}")
    figures = []
    if plot_path:
        curves = {labels[i]: H[i] for i in idx}
        curves.update({n: (f, refs_stage[n]["response"].data) for n in ref_tfs})
        bad = [labels[i] for i in idx if stable is not None and not stable[i]]
        figures = list(bode_figure(f, curves, plot_path, title=title, references=list(ref_tfs), unstable=bad))
        echo(f"Bode plot: {', '.join(map(str, figures))}")
    return {"metrics": metrics, "experimental": table, "references": ref_info, "figures": figures,
            "lever_length_m": float(lever_length), "band_hz": (lo, hi), "labels": labels}
