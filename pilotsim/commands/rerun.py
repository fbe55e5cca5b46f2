"""``pilotsim rerun RESULT.h5``: reproduce stages of a result file from what the file holds.

For each stage (``--stage``, default all): its provenance (``/provenance/stages/<stage>``,
docs/results.md) gives the resolved case text, the model files (paths and sha256) and the
command chain with its parameters. The model files are checked first (missing: error; changed:
error unless ``--allow-changed``), the case text is written to a temporary case file whose
``model:`` (and ``recording.file``) point to the stored absolute paths, and the innermost
command that wrote the stage (``impedance``, ``report``, ...; a command run by another one with
``ctx.invoke`` records both) is run again with the stored parameters (``--set`` overrides are already in the case
text; side outputs such as ``--bode``/``--animate`` are not written) into a temporary result.
Every dataset of the stage is compared with the stored one (:func:`pilotsim.io.hdf5.
stage_differences`: ``max|new - old| / max|old|``), a table is printed, and the exit code is 0
when every dataset is within ``--rtol`` (default 1e-9), 1 when not. The input file is never
written unless ``--out`` names it. Stages written by one invocation are reproduced by one run.
"""
from __future__ import annotations

import contextlib
import io
import json
import tempfile
import time
from pathlib import Path

import click

from pilotsim.commands._common import FiniteFloat, check_output, console, print_table
from pilotsim.errors import DataError

#: commands rerun can repeat: output parameter, the result file inside it (for a folder), and
#: the parameters of side outputs (figures, animations) that a rerun leaves out
RERUNNABLE = {
    "impedance": ("out", None, ("bode",)),
    "sweep": ("out", None, ("animate", "animate_freq")),
    "inverse": ("out", None, ()),
    "multisine": ("out", None, ("animate",)),
    "simulate": ("out", None, ("animate",)),
    "report": ("out_dir", "results.h5", ()),
    "pose": ("out", None, ("animate",)),
    "track": ("out", None, ("plot", "emg_plot")),
    "emg-compare": ("out", None, ("plot",)),
}
#: parameters set for a quiet rerun when the command has them
_QUIET = {"no_progress": True}


def _fail(msg):
    raise DataError(msg)


def _check_files(result, stage, st, allow_changed) -> list[str]:
    """Missing model/recording file: DataError; changed: DataError unless allow_changed (then a
    warning line). Returns the warning lines."""
    from pilotsim.case.load import file_sha256

    files = list(zip(st.get("model_files", []), st.get("model_sha256", [])))
    if not files:
        _fail(f"{result}: /{stage}: no model files recorded in its provenance (written by an older "
              f"pilotsim?); cannot check what it was computed from")
    if st.get("recording_file"):
        files.append((st["recording_file"], st.get("recording_sha256", "")))
    warnings = []
    for path, sha in files:
        if not Path(path).is_file():
            _fail(f"{result}: /{stage}: input file {path} not found (it was sha256 {sha[:12]}...); "
                  f"cannot rerun")
        now = file_sha256(path)
        if now != sha:
            msg = (f"{result}: /{stage}: input file {path} changed since the stage was written "
                   f"(sha256 {sha[:12]}... -> {now[:12]}...)")
            if not allow_changed:
                _fail(msg + "; pass --allow-changed to rerun with the file as it is now")
            warnings.append(msg)
    return warnings


def _case_file(st, folder: Path) -> Path:
    """The stored case text as a case file in ``folder``, its file references made absolute."""
    import yaml

    raw = yaml.safe_load(st["case_text"])
    raw["model"] = st["model_files"][0]
    if st.get("recording_file") and isinstance(raw.get("recording"), dict):
        raw["recording"]["file"] = st["recording_file"]
    p = folder / "case.yaml"
    p.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return p


def _invoke(ctx, entry, case_path: Path, folder: Path, verbose: bool) -> tuple[Path, float]:
    """Run the command ``entry`` ({command, params}) again; returns its result file and wall time."""
    from pilotsim.cli import main

    name = entry["command"]
    out_param, inner, side = RERUNNABLE[name]
    cmd = main.get_command(ctx, name)
    params = dict(entry["params"])
    known = {p.name for p in cmd.params}
    params = {k: v for k, v in params.items() if k in known}
    params["case"] = str(case_path)
    if "overrides" in params:
        params["overrides"] = ()    # already applied in the stored case text
    for k in side:
        if k in params:
            params[k] = None
    for k, v in _QUIET.items():
        if k in known:
            params[k] = v
    target = folder / ("out" if inner else "result.h5")
    params[out_param] = str(target)
    t0 = time.perf_counter()
    buf = io.StringIO()
    with contextlib.ExitStack() as stack:
        if not verbose:
            stack.enter_context(contextlib.redirect_stdout(buf))
        ctx.invoke(cmd, **params)
    return (target / inner if inner else target), time.perf_counter() - t0


def _fmt(x) -> str:
    if x is None:
        return "-"
    return "inf" if x == float("inf") else f"{x:.2e}"


@click.command("rerun")
@click.argument("result")
@click.option("--stage", "stages", multiple=True, help="stage to reproduce (repeatable; default: every stage of RESULT)")
@click.option("--out", default=None, help="also write the reproduced stages into this result file (RESULT "
              "itself only when named here); default: nothing is written")
@click.option("--allow-changed", is_flag=True, help="rerun even when a model file changed since the stage was written")
@click.option("--rtol", type=FiniteFloat(lo=0), default=1e-9, show_default=True,
              help="largest max|new - old| / max|old| of a dataset that counts as reproduced")
@click.option("--verbose", is_flag=True, help="show the output of the re-run commands")
@click.pass_context
def command(ctx, result, stages, out, allow_changed, rtol, verbose):
    """Reproduce stages of RESULT from its provenance and say whether the numbers match."""
    from pilotsim.io.hdf5 import copy_stages, list_stages, read_provenance, read_stage, stage_differences

    present = list_stages(result)     # DataError for a missing or non-result file
    prov = read_provenance(result)
    for s in stages:
        if s not in present:
            _fail(f"{result}: --stage {s}: no such stage (stages present: {', '.join(present) or 'none'})")
    todo = list(dict.fromkeys(stages)) or present
    if out:
        check_output(Path(out))
    # group the stages by the invocation that wrote them: the innermost command of each stage's
    # chain, or an outer one when that one wrote other selected stages itself (a whole report is
    # rerun once, not once for it and again for the impedance it ran)
    def key_of(entry, st):
        return json.dumps([entry, st["case_text"]], sort_keys=True)

    for s in todo:
        st = prov["stages"].get(s)
        if not st or not st.get("parameters"):
            _fail(f"{result}: /{s}: no command recorded in its provenance (written by an older pilotsim, "
                  f"the Python API or a batch); cannot rerun")
        if not st.get("case_text"):
            _fail(f"{result}: /{s}: no case text in its provenance; cannot rerun")
        name = st["parameters"][-1]["command"]
        if name not in RERUNNABLE:
            _fail(f"{result}: /{s}: written by '{name}', which rerun does not repeat "
                  f"(it repeats: {', '.join(RERUNNABLE)})")
    inner = {key_of(prov["stages"][s]["parameters"][-1], prov["stages"][s]) for s in todo}
    groups: dict[str, list[str]] = {}
    entries = {}
    for s in todo:
        st = prov["stages"][s]
        entry = next(e for e in st["parameters"] if key_of(e, st) in inner or e is st["parameters"][-1])
        key = key_of(entry, st)
        groups.setdefault(key, []).append(s)
        entries[key] = entry
    for key, group in groups.items():   # check every input before running anything
        for s in group:
            for w in _check_files(result, s, prov["stages"][s], allow_changed):
                click.echo(f"Warning: {w}; rerunning with it (--allow-changed)", err=True)
    con = console()
    rows, worst, skipped = [], 0.0, set()
    with tempfile.TemporaryDirectory(prefix="pilotsim-rerun-") as tmp:
        for n, (key, group) in enumerate(groups.items()):
            folder = Path(tmp) / f"run{n}"
            folder.mkdir()
            st0 = prov["stages"][group[0]]
            case_path = _case_file(st0, folder)
            entry = entries[key]
            click.echo(f"rerun: '{entry['command']}' for /{', /'.join(group)} ...", err=True)
            new_file, wall = _invoke(ctx, entry, case_path, folder, verbose)
            new_prov = read_provenance(new_file)
            new_present = list_stages(new_file)
            click.echo(f"rerun: '{entry['command']}' done in {wall:.1f} s", err=True)
            for s in group:
                if s not in new_present:
                    rows.append([s, "-", "inf", "-", "DIFFERS: the rerun did not write this stage"])
                    worst = float("inf")
                    continue
                old_files = sorted(zip(prov["stages"][s]["model_files"], prov["stages"][s]["model_sha256"]))
                new_files = sorted(zip(new_prov["stages"][s]["model_files"], new_prov["stages"][s]["model_sha256"]))
                diffs = stage_differences(read_stage(result, s), read_stage(new_file, s))
                compared = [d for d in diffs if d["max_rel_diff"] is not None]
                skipped.update(d["name"] for d in diffs if d["max_rel_diff"] is None)
                top = max(compared, key=lambda d: d["max_rel_diff"], default=None)
                m = top["max_rel_diff"] if top else 0.0
                status = "match" if m <= rtol else "DIFFERS"
                if old_files != new_files and not allow_changed:
                    m, status = float("inf"), "DIFFERS: the rerun loaded other model files"
                worst = max(worst, m)
                if top and top["note"] and m > rtol:
                    status += f" ({top['note']})"
                rows.append([s, str(len(compared)), _fmt(m), top["name"] if top and m > 0 else "-", status])
                others = [d for d in compared if d["max_rel_diff"] > rtol and d is not top]
                for d in sorted(others, key=lambda d: -d["max_rel_diff"])[:8]:   # the next largest
                    rows.append(["", "", _fmt(d["max_rel_diff"]), d["name"], d["note"] or "DIFFERS"])
            if out:
                copy_stages(new_file, out, group)
    print_table(con, f"rerun of {result}: max |new - old| / max |old| (rtol {rtol:g})",
                ["stage", "datasets", "max rel diff", "largest in", "status"], rows)
    if skipped:
        click.echo(f"not compared (timings of the run): {', '.join(sorted(skipped))}")
    if out:
        click.echo(f"wrote the reproduced stages to {out}")
    ctx.exit(0 if worst <= rtol else 1)
