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

Commands that read other files than a case (``compare``, ``identify``, ``recording``,
``emg-spm``, the clamped-arm case of ``fullpilot``) record them with their sha256 in the stage
attribute ``rerun_inputs_json`` (:func:`pilotsim.runinfo.rerun_inputs`); they are checked like the
model files and passed by their stored absolute paths. A batch case file (stage ``batch_case``)
is reproduced by running its analysis in this process (:func:`pilotsim.orchestration.batch.
run_case`) from the stored case text; a batch ``summary.h5`` by rerunning every case of it (ok
ones from their case files next to it, failed ones from base case and overrides) and rebuilding
the summary from those results (docs/results.md, the table of what rerun repeats).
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

#: commands rerun can repeat: output parameter, the result file inside it (for a folder), the
#: parameters of side outputs (figures, animations) that a rerun leaves out, and the parameter
#: that takes the case (None: the command reads no case; a function: it depends on the parameters)
RERUNNABLE = {
    "impedance": ("out", None, ("bode",), "case"),
    "sweep": ("out", None, ("animate", "animate_freq"), "case"),
    "inverse": ("out", None, (), "case"),
    "multisine": ("out", None, ("animate",), "case"),
    "simulate": ("out", None, ("animate",), "case"),
    "report": ("out_dir", "results.h5", (), "case"),
    "pose": ("out", None, ("animate",), "case"),
    "track": ("out", None, ("plot", "emg_plot"), "case"),
    "emg-compare": ("out", None, ("plot",), "case"),
    "fullpilot": ("out", None, ("bode", "animate"),
                  lambda params: "two_arm_case" if params.get("two_arms") else "torso_case"),
    "compare": ("out", None, ("plot_path",), None),
    "identify": ("out", None, ("plot",), None),
    "recording": ("out", None, ("plot",), None),
    "emg-spm": ("out", None, ("plot",), None),
    "bounce": ("result", None, (), lambda params: "case" if params.get("pilot") == "case" else None),
}
#: folder parameters of side outputs (figures) that a rerun points into its temporary folder
_SIDE_FOLDERS = {"bounce": "out_dir"}
#: parameters set for a quiet rerun when the command has them
_QUIET = {"no_progress": True}


def _fail(msg):
    raise DataError(msg)


def _case_param(name, params):
    c = RERUNNABLE[name][3]
    return c(params) if callable(c) else c


def _other_inputs(attrs) -> dict | None:
    """The stage's recorded other input files (:data:`pilotsim.runinfo.RERUN_INPUTS_ATTR`; {} for
    a command that read none, None when not recorded)."""
    from pilotsim.runinfo import RERUN_INPUTS_ATTR

    text = (attrs or {}).get(RERUN_INPUTS_ATTR)
    if text is None:
        return None      # not recorded (another command, or an older pilotsim)
    try:
        return json.loads(text or "{}")
    except ValueError:
        return None


def _pairs(v) -> list:
    return [v] if v and isinstance(v[0], str) else list(v)


def _check_one(result, stage, path, sha, allow_changed, warnings):
    from pilotsim.case.load import file_sha256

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


def _check_files(result, stage, st, allow_changed, *, models=True, others=None) -> list[str]:
    """Missing input file: DataError; changed: DataError unless allow_changed (then a warning
    line). ``models``: the case's model files (and recording) must be recorded; ``others``: the
    stage's other inputs (:func:`_other_inputs`). Returns the warning lines."""
    files = list(zip(st.get("model_files", []), st.get("model_sha256", []))) if models else []
    if models and not files:
        _fail(f"{result}: /{stage}: no model files recorded in its provenance (written by an older "
              f"pilotsim?); cannot check what it was computed from")
    if models and st.get("recording_file"):
        files.append((st["recording_file"], st.get("recording_sha256", "")))
    for v in (others or {}).values():
        files += [tuple(x) for x in _pairs(v)]
    if not files and others is None:
        _fail(f"{result}: /{stage}: no input files recorded (written by an older pilotsim?); cannot "
              f"check what it was computed from")
    warnings: list[str] = []
    for path, sha in files:
        _check_one(result, stage, path, sha, allow_changed, warnings)
    return warnings


def _case_file(st, folder: Path, name: str = "case.yaml") -> Path:
    """The stored case text as a case file in ``folder``, its file references made absolute."""
    import yaml

    raw = yaml.safe_load(st["case_text"])
    raw["model"] = st["model_files"][0]
    if st.get("recording_file") and isinstance(raw.get("recording"), dict):
        raw["recording"]["file"] = st["recording_file"]
    p = folder / name
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return p


def _invoke(ctx, entry, st, others, folder: Path, verbose: bool) -> tuple[Path, float]:
    """Run the command ``entry`` ({command, params}) again with the stage's case (``st``) and
    other inputs; returns its result file and wall time."""
    from pilotsim.cli import main

    name = entry["command"]
    out_param, inner, side, _ = RERUNNABLE[name]
    cmd = main.get_command(ctx, name)
    params = dict(entry["params"])
    known = {p.name for p in cmd.params}
    params = {k: v for k, v in params.items() if k in known}
    cparam = _case_param(name, params)
    if cparam is not None:
        params[cparam] = str(_case_file(st, folder))
    for k, v in (others or {}).items():
        if not k.startswith("_") and k in known:
            paths = [x[0] for x in _pairs(v)]
            params[k] = paths[0] if v and isinstance(v[0], str) else tuple(paths)
    if "overrides" in params:
        params["overrides"] = ()    # already applied in the stored case text
    for k in side:
        if k in params:
            params[k] = None
    for k, v in _QUIET.items():
        if k in known:
            params[k] = v
    if name in _SIDE_FOLDERS:
        params[_SIDE_FOLDERS[name]] = str(folder / "side")
    target = folder / ("out" if inner else "result.h5")
    params[out_param] = str(target)
    # ctx.invoke passes values as they are: a path parameter declared with path_type gets that type
    types = {p.name: p.type.type for p in cmd.params if isinstance(p.type, click.Path)}
    for k, v in list(params.items()):
        pt = types.get(k)
        if pt is not None and v is not None and isinstance(pt, type):
            params[k] = tuple(pt(x) for x in v) if isinstance(v, (list, tuple)) else pt(v)
    t0 = time.perf_counter()
    buf = io.StringIO()
    with contextlib.ExitStack() as stack:
        if not verbose:
            stack.enter_context(contextlib.redirect_stdout(buf))
        ctx.invoke(cmd, **params)
    return (target / inner if inner else target), time.perf_counter() - t0


# ------------------------------------------------------------------------------------- batches
def _summary_tasks(result) -> list[dict]:
    """The tasks a batch summary was built from (its ``task_*`` datasets)."""
    from pilotsim.io.hdf5 import read_stage
    from pilotsim.orchestration.batch import SUMMARY_STAGE

    g = read_stage(result, SUMMARY_STAGE)
    if "task_base" not in g:
        _fail(f"{result}: /{SUMMARY_STAGE}: no task_base/task_overrides datasets (a summary written by an "
              f"older pilotsim); cannot rerun it (rerun the case files instead)")
    out = []
    for i, name in enumerate(g["case"]):
        out.append({"name": name, "base": g["task_base"][i], "overrides": json.loads(g["task_overrides"][i]),
                    "params": json.loads(g["task_params"][i]), "analysis": g["task_analysis"][i],
                    "status": g["status"][i]})
    return out


def _check_batch_summary(result, allow_changed) -> list[str]:
    """Every case file of an ok row must be there, belong to the summary and have its inputs."""
    from pilotsim.io.hdf5 import read_provenance
    from pilotsim.orchestration.batch import CASE_STAGE, CaseTask, result_is_valid

    warnings = []
    src = Path(result).resolve().parent
    for t in _summary_tasks(result):
        task = CaseTask(t["name"], t["base"], tuple(t["overrides"]), t["params"], str(src), t["analysis"])
        if t["status"] == "ok":
            if not result_is_valid(task):
                _fail(f"{result}: case '{t['name']}': {task.result_path} is missing or not the result of this "
                      f"case; cannot rerun the summary")
            st = read_provenance(task.result_path)["stages"][CASE_STAGE]
            warnings += _check_files(task.result_path, CASE_STAGE, st, allow_changed)
        elif t["status"] == "failed" and not Path(t["base"]).is_file():
            _fail(f"{result}: case '{t['name']}' (failed): its base case {t['base']} not found; cannot rerun")
    return warnings


def _rerun_batch_case(result, prov, folder: Path, sub: str = "case"):
    """A batch case file again, in this process: its stored case text through the same analysis.
    The stored text is written as a file of the base case's name (in ``folder/cases/<sub>/``) and
    the case's overrides are applied again (assignments: a no-op on the resolved text), so that
    the case key, and with it a summary built from the rerun, equals the stored one. Returns
    (result file, error line or '')."""
    from pilotsim.io.hdf5 import read_stage
    from pilotsim.orchestration.batch import CASE_STAGE, CaseTask, run_case

    a = read_stage(result, CASE_STAGE)["_attrs"]
    overrides = a.get("overrides") or []
    overrides = [overrides] if isinstance(overrides, str) else list(overrides)
    case_path = _case_file(prov["stages"][CASE_STAGE], folder / "cases" / sub, Path(a["base"]).name)
    task = CaseTask(a["name"], str(case_path), tuple(overrides), {}, str(folder / "out"), a["analysis"])
    o = run_case(task)
    return task.result_path, ("" if o.status == "ok" else f"[{o.stage}] {o.error}")


def _rerun_batch_summary(result, folder: Path) -> tuple[Path, str]:
    """Every case of a batch summary again (ok ones from their case files' stored case text,
    failed ones from their base case and overrides), then the summary from those results."""
    from pilotsim.io.hdf5 import read_provenance
    from pilotsim.orchestration.batch import CaseTask, run_case, write_summary

    src = Path(result).resolve().parent
    out = folder / "out"
    out.mkdir(parents=True, exist_ok=True)
    tasks, errors = [], []
    for i, t in enumerate(_summary_tasks(result)):
        task = CaseTask(t["name"], t["base"], tuple(t["overrides"]), t["params"], str(out), t["analysis"], i)
        if t["status"] == "ok":
            case_file = src / f"{t['name']}.h5"
            _, err = _rerun_batch_case(case_file, read_provenance(case_file), folder, str(i))
            if err:
                errors.append(f"{t['name']}: {err}")
        elif t["status"] == "failed":
            run_case(task)
        tasks.append(task)
    _, h5 = write_summary(tasks, out)
    return h5, "; ".join(errors)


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

    from pilotsim.orchestration.batch import CASE_STAGE, SUMMARY_BDFT_STAGE, SUMMARY_STAGE

    present = list_stages(result)     # DataError for a missing or non-result file
    prov = read_provenance(result)
    for s in stages:
        if s not in present:
            _fail(f"{result}: --stage {s}: no such stage (stages present: {', '.join(present) or 'none'})")
    todo = list(dict.fromkeys(stages)) or present
    if out:
        check_output(Path(out))
    # groups of stages reproduced by one run: (kind, label, stages, entry, stage provenance, other inputs)
    groups: list[tuple] = []
    warnings: list[str] = []
    if CASE_STAGE in present:             # a batch case file: the whole case once
        st = prov["stages"].get(CASE_STAGE) or {}
        if not st.get("case_text"):
            _fail(f"{result}: /{CASE_STAGE}: no case text in its provenance; cannot rerun")
        warnings += _check_files(result, CASE_STAGE, st, allow_changed)
        groups.append(("batch_case", "batch case", todo, None, st, {}))
    elif SUMMARY_STAGE in present and set(todo) <= {SUMMARY_STAGE, SUMMARY_BDFT_STAGE}:
        warnings += _check_batch_summary(result, allow_changed)
        groups.append(("batch_summary", "batch summary", todo, None, None, {}))
    else:
        groups = _command_groups(result, prov, todo)
        for _, _, group, entry, _, others in groups:   # check every input before running anything
            needs_case = _case_param(entry["command"], entry["params"]) is not None
            for s in group:
                warnings += _check_files(result, s, prov["stages"][s], allow_changed, models=needs_case,
                                         others=others)
    for w in dict.fromkeys(warnings):
        click.echo(f"Warning: {w}; rerunning with it (--allow-changed)", err=True)
    con = console()
    rows, worst, skipped = [], 0.0, set()
    with tempfile.TemporaryDirectory(prefix="pilotsim-rerun-") as tmp:
        for n, (kind, label, group, entry, st, others) in enumerate(groups):
            folder = Path(tmp) / f"run{n}"
            folder.mkdir()
            click.echo(f"rerun: '{label}' for /{', /'.join(group)} ...", err=True)
            t0, err = time.perf_counter(), ""
            if kind == "batch_case":
                new_file, err = _rerun_batch_case(result, prov, folder)
            elif kind == "batch_summary":
                new_file, err = _rerun_batch_summary(result, folder)
            else:
                new_file, _ = _invoke(ctx, entry, st, others, folder, verbose)
            wall = time.perf_counter() - t0
            if err:
                click.echo(f"rerun: '{label}' failed: {err}", err=True)
            new_present = list_stages(new_file) if Path(new_file).is_file() else []
            new_prov = read_provenance(new_file) if new_present else {"stages": {}}
            click.echo(f"rerun: '{label}' done in {wall:.1f} s", err=True)
            for s in group:
                if s not in new_present:
                    rows.append([s, "-", "inf", "-", "DIFFERS: the rerun did not write this stage"])
                    worst = float("inf")
                    continue
                old_st, new_st = prov["stages"].get(s, {}), new_prov["stages"].get(s, {})
                old_files = sorted(zip(old_st.get("model_files", []), old_st.get("model_sha256", [])))
                new_files = sorted(zip(new_st.get("model_files", []), new_st.get("model_sha256", [])))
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
                others_ = [d for d in compared if d["max_rel_diff"] > rtol and d is not top]
                for d in sorted(others_, key=lambda d: -d["max_rel_diff"])[:8]:   # the next largest
                    rows.append(["", "", _fmt(d["max_rel_diff"]), d["name"], d["note"] or "DIFFERS"])
            if out and new_present:
                copy_stages(new_file, out, [s for s in group if s in new_present])
    print_table(con, f"rerun of {result}: max |new - old| / max |old| (rtol {rtol:g})",
                ["stage", "datasets", "max rel diff", "largest in", "status"], rows)
    if skipped:
        click.echo(f"not compared (timings of the run): {', '.join(sorted(skipped))}")
    if out:
        click.echo(f"wrote the reproduced stages to {out}")
    ctx.exit(0 if worst <= rtol else 1)


def _command_groups(result, prov, todo) -> list[tuple]:
    """Stages written by a CLI command, grouped by the invocation that wrote them: the innermost
    command of each stage's chain, or an outer one when that one wrote other selected stages
    itself (a whole report is rerun once, not once for it and again for the impedance it ran)."""
    from pilotsim.io.hdf5 import read_stage

    def key_of(entry, st):
        return json.dumps([entry, st["case_text"]], sort_keys=True)

    for s in todo:
        st = prov["stages"].get(s)
        if not st or not st.get("parameters"):
            _fail(f"{result}: /{s}: no command recorded in its provenance (written by an older pilotsim "
                  f"or the Python API); cannot rerun")
        name = st["parameters"][-1]["command"]
        if name not in RERUNNABLE:
            _fail(f"{result}: /{s}: written by '{name}', which rerun does not repeat "
                  f"(it repeats: {', '.join(RERUNNABLE)})")
        if not st.get("case_text") and _case_param(name, st["parameters"][-1]["params"]) is not None:
            _fail(f"{result}: /{s}: no case text in its provenance; cannot rerun")
    inner = {key_of(prov["stages"][s]["parameters"][-1], prov["stages"][s]) for s in todo}
    groups: dict[str, list] = {}
    for s in todo:
        st = prov["stages"][s]
        entry = next(e for e in st["parameters"] if key_of(e, st) in inner or e is st["parameters"][-1])
        key = key_of(entry, st)
        if key not in groups:
            groups[key] = [entry["command"], entry["command"], [], entry, st, None]
        groups[key][2].append(s)
        # the other input files the stages of one invocation recorded (a compare file: only its
        # comparison stage records them, not the copied bdft_linear)
        o = _other_inputs(read_stage(result, s)["_attrs"])
        if o is not None:
            groups[key][5] = {**(groups[key][5] or {}), **o}
    return [("command", *g[1:]) for g in groups.values()]
