"""``pilotsim rerun`` of the stages beyond the case commands (issue 19): batch case files and
batch summaries, ``compare`` files, ``identify``, ``fullpilot`` (one and two arms). For each: the
rerun reproduces the stored numbers within the default rtol, a planted change of a stored
number is exit 1 (the dataset named), an edited input file is exit 2 (one line)."""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

import test_rerun as tr   # its helpers (a module import: its tests are not collected twice)

ROOT, DEFAULT, _run, _error_line, _edit_model = tr.ROOT, tr.DEFAULT, tr._run, tr._error_line, tr._edit_model
lever = tr.lever


def _max_rel(output: str) -> dict:
    """stage -> the 'max rel diff' the rerun's table printed."""
    out = {}
    for ln in output.splitlines():
        m = re.match(r"\s*(\w+)\s+(\d+)\s+([0-9]\.[0-9]+e[+-][0-9]+|inf)\s", ln)
        if m:
            out[m.group(1)] = float(m.group(3))
    return out


def _matches(r, stages):
    assert r.exit_code == 0, r.output
    found = _max_rel(r.output)
    assert set(stages) <= set(found), (stages, r.output)
    assert all(found[s] <= 1e-9 for s in stages), found
    assert "DIFFERS" not in r.output
    return found


def _plant(src: Path, dst: Path, dataset: str, factor=1.0 + 1e-6) -> Path:
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        d = f[dataset]
        a = np.array(d[()])
        a.flat[0] = a.flat[0] * factor if a.flat[0] != 0 else 1e-6
        d[...] = a
    return dst


# ------------------------------------------------------------------------------------------ batch
@pytest.fixture
def lever_batch(lever, tmp_path):
    """Two cases of the lever model (a copy the test may edit), run in this process as a batch runs
    them (:func:`run_case`), and the summary; returns (folder, tasks, model file)."""
    from pilotsim.orchestration.batch import expand_grid, run_case, write_summary

    case, model = lever
    g = tmp_path / "g.yaml"
    g.write_text(f"base: {case.name}\ngrid:\n  inceptor.position_pct: [40.0, 60.0]\n", encoding="utf-8")
    out = tmp_path / "out"
    tasks = expand_grid(g, out)
    for t in tasks:
        assert run_case(t).status == "ok"
    write_summary(tasks, out)
    return out, tasks, model


def test_rerun_reproduces_batch_case_files_and_the_summary(lever_batch, tmp_path):
    out, tasks, _ = lever_batch
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    for t in tasks:
        _matches(_run("rerun", t.result_path), ["batch_case", "impedance", "bdft_linear"])
    r = _run("rerun", out / "summary.h5")
    _matches(r, ["batch", "batch_bdft"])
    assert r.output.count("rerun: 'batch summary' for") == 1
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before      # nothing written there
    new = tmp_path / "again.h5"                                           # --out: itself rerunnable
    assert _run("rerun", tasks[0].result_path, "--out", new).exit_code == 0
    _matches(_run("rerun", new), ["batch_case", "impedance"])


def test_rerun_of_a_batch_detects_planted_numbers_and_an_edited_model(lever_batch, tmp_path):
    out, tasks, model = lever_batch
    key = next(k for k in h5py.File(tasks[0].result_path, "r")["batch_case/metrics"] if k.startswith("f_hz"))
    bad = _plant(tasks[0].result_path, tmp_path / "case.h5", f"batch_case/metrics/{key}")
    r = _run("rerun", bad)
    assert r.exit_code == 1 and "DIFFERS" in r.output and key in r.output, r.output
    assert _max_rel(r.output)["batch_case"] == pytest.approx(1e-6, rel=1e-3)
    # the summary: a planted metric column; the summary rerun is run next to the case files
    shutil.copy(out / "summary.h5", out / "summary_planted.h5")
    with h5py.File(out / "summary_planted.h5", "r+") as f:
        f[f"batch/metric_{key}"][1] *= 1.0 + 1e-6
    r = _run("rerun", out / "summary_planted.h5")
    assert r.exit_code == 1 and f"metric_{key}" in r.output, r.output
    (out / "summary_planted.h5").unlink()
    _edit_model(model)
    line = _error_line(_run("rerun", tasks[0].result_path))
    assert "changed since" in line and str(model.resolve()) in line
    line = _error_line(_run("rerun", out / "summary.h5"))
    assert "changed since" in line and str(model.resolve()) in line
    r = _run("rerun", tasks[0].result_path, "--allow-changed")     # 8000 N muscles: other numbers
    assert r.exit_code == 1 and "DIFFERS" in r.output, r.output


def test_rerun_of_a_summary_needs_its_case_files(lever_batch):
    out, tasks, _ = lever_batch
    tasks[1].result_path.unlink()
    line = _error_line(_run("rerun", out / "summary.h5"))
    assert tasks[1].name in line and "missing" in line


@pytest.mark.slow
def test_rerun_of_a_cli_batch_with_a_failed_case(lever, tmp_path):
    """`pilotsim batch` (a worker process) with one case failing validation: the summary rerun
    repeats both (the failed row fails again with the same error) and matches (~25 s)."""
    case, _ = lever
    g = tmp_path / "g.yaml"
    g.write_text(f"base: {case.name}\ngrid:\n  reflex.kp: [0.0, -1.0]\n", encoding="utf-8")
    out = tmp_path / "out"
    r = _run("batch", g, "--out", out, "--workers", "1", "--no-progress")
    assert r.exit_code == 3, r.output
    _matches(_run("rerun", out / "summary.h5"), ["batch", "batch_bdft"])
    ok = [p for p in out.glob("*.h5") if p.name != "summary.h5"]
    assert len(ok) == 1
    _matches(_run("rerun", ok[0]), ["batch_case", "impedance", "bdft_linear"])


# ---------------------------------------------------------------------------- compare, identify
def test_rerun_reproduces_a_compare_file(lever, tmp_path):
    case, _ = lever
    res = tmp_path / "imp.h5"
    assert _run("impedance", case, "--out", res).exit_code == 0
    r = _run("compare", res)
    assert r.exit_code == 0, r.output
    cmp = tmp_path / "imp_compare.h5"
    _matches(_run("rerun", cmp), ["comparison", "bdft_linear", "impedance"])
    with h5py.File(cmp, "r") as f:
        names = []
        f["comparison"].visit(lambda n: names.append(n) if isinstance(f["comparison"][n], h5py.Dataset) else None)
        metric = next(n for n in names if n.startswith("metrics/") and f["comparison"][n].dtype.kind == "f")
    bad = _plant(cmp, tmp_path / "planted_compare.h5", f"comparison/{metric}")
    r = _run("rerun", bad)
    assert r.exit_code == 1 and "DIFFERS" in r.output, r.output
    with h5py.File(res, "r+") as f:    # the compared result file changed since
        f["impedance/K_n_m_rad"][0] *= 2.0
    line = _error_line(_run("rerun", cmp))
    assert str(res.resolve()) in line and "changed since" in line


def _write_run_csv(path: Path, seed=4):
    """A test signal through a damped second-order filter (numbers of no physiological meaning)."""
    from scipy.signal import lfilter

    rng = np.random.default_rng(seed)
    dt = 0.005
    u = rng.standard_normal(4000)
    y = lfilter([0.0, 2e-4, 1.8e-4], [1.0, -1.9, 0.91], u)
    t = np.arange(u.size) * dt
    with open(path, "w") as fh:
        fh.write("time,platform_acceleration,lever_rotation\n")
        for row in zip(t, u, y):
            fh.write(",".join(f"{v:.12g}" for v in row) + "\n")


def test_rerun_reproduces_identify(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _write_run_csv(tmp_path / "run.csv")
    r = _run("identify", "run.csv", "--band", "1:20", "--out", "id.h5")   # a relative path: stored absolute
    assert r.exit_code == 0, r.output
    other = tmp_path / "elsewhere"
    other.mkdir()
    monkeypatch.chdir(other)
    _matches(_run("rerun", tmp_path / "id.h5"), ["identification"])
    bad = _plant(tmp_path / "id.h5", tmp_path / "planted_id.h5", "identification/coherence")
    r = _run("rerun", bad)
    assert r.exit_code == 1 and "coherence" in r.output, r.output
    _write_run_csv(tmp_path / "run.csv", seed=5)     # other data under the same name
    line = _error_line(_run("rerun", tmp_path / "id.h5"))
    assert str(tmp_path / "run.csv") in line and "changed since" in line
    r = _run("rerun", tmp_path / "id.h5", "--allow-changed")
    assert r.exit_code == 1 and "DIFFERS" in r.output, r.output


# ----------------------------------------------------------------------------------- fullpilot
@pytest.mark.slow
def test_rerun_reproduces_fullpilot_and_checks_the_arm_case(tmp_path):
    """The seated pilot vs the clamped arm (~20 s a run at load average ~6): reproduced; an edited
    clamped-arm case (a second case, recorded by sha256) is exit 2."""
    arm = tmp_path / "arm.yaml"
    text = (ROOT / "cases" / "collective_left_p50.yaml").read_text(encoding="utf-8")
    arm.write_text(text.replace("model: upper_limb_pennestri2007",
                                f"model: {ROOT / 'models' / 'upper_limb_pennestri2007.yaml'}"), encoding="utf-8")
    out = tmp_path / "fp.h5"
    r = _run("fullpilot", "--arm-case", arm, "--out", out)
    assert r.exit_code == 0, r.output
    _matches(_run("rerun", out), ["fullpilot"])
    arm.write_text(arm.read_text(encoding="utf-8") + "\n# edited\n", encoding="utf-8")
    line = _error_line(_run("rerun", out))
    assert str(arm.resolve()) in line and "changed since" in line


@pytest.mark.slow
def test_rerun_reproduces_fullpilot_two_arms(tmp_path):
    """Both hands on the controls (~25 s a run): reproduced; a planted number is exit 1."""
    out = tmp_path / "fp2.h5"
    r = _run("fullpilot", "--two-arms", "--out", out)
    assert r.exit_code == 0, r.output
    _matches(_run("rerun", out), ["fullpilot_two_arms"])
    bad = _plant(out, tmp_path / "planted.h5", "fullpilot_two_arms/K_n_m_rad")
    r = _run("rerun", bad)
    assert r.exit_code == 1 and "K_n_m_rad" in r.output, r.output


# ------------------------------------------------------------------------ multisine, simulate
def test_rerun_reproduces_multisine_and_identify_of_it(lever, tmp_path):
    """A 20 s multisine of the lever (both runs and the identify ones: 5.7 s at load average ~7), and `identify` of that result
    file (an HDF5 input recorded by sha256): both reproduced; an edited model is exit 2."""
    case, model = lever
    ms = tmp_path / "ms.h5"
    assert _run("multisine", case, "--duration", "20", "--out", ms).exit_code == 0
    ident = tmp_path / "id.h5"
    assert _run("identify", ms, "--out", ident).exit_code == 0
    _matches(_run("rerun", ms), ["multisine"])
    _matches(_run("rerun", ident), ["identification"])
    _edit_model(model)
    assert "changed since" in _error_line(_run("rerun", ms))


def test_rerun_reproduces_simulate(tmp_path):
    """A 0.3 s free run of the default case (the three runs: 3.5 s at load average ~7); a planted
    number: exit 1."""
    out = tmp_path / "sim.h5"
    assert _run("simulate", DEFAULT, "--duration", "0.3", "--out", out).exit_code == 0
    _matches(_run("rerun", out), ["free_run"])
    with h5py.File(out, "r") as f:
        name = next(k for k in f["free_run"] if isinstance(f["free_run"][k], h5py.Dataset)
                    and f["free_run"][k].dtype.kind == "f" and f["free_run"][k].size > 1)
    bad = _plant(out, tmp_path / "planted.h5", f"free_run/{name}", factor=1.001)
    r = _run("rerun", bad)
    assert r.exit_code == 1 and name in r.output, r.output


# ------------------------------------------------------------------------------ recording, emg-spm
def test_rerun_reproduces_recording_and_emg_spm(tmp_path):
    """Synthetic C3D trials (tests/test_emg.py's writer): `recording --out` and `emg-spm --out`
    reproduced; a trial file rewritten with other data is exit 2 for the SPM (the trial set names it)."""
    import test_emg as te

    rate, T = 2000.0, 2.0
    n = int(rate * T)
    lines = ["channel: Biceps", "trials:"]
    for k, score in enumerate(np.linspace(1, 10, 8)):
        te.write_c3d(tmp_path / f"t{k}.c3d", channels={"Biceps.EMG1": te._emg_signal(n, rate, T, seed=k)})
        lines.append(f"  - {{file: t{k}.c3d, score: {score}}}")
    (tmp_path / "trials.yaml").write_text("\n".join(lines) + "\n")
    rec, spm = tmp_path / "rec.h5", tmp_path / "spm.h5"
    assert _run("recording", tmp_path / "t0.c3d", "--out", rec).exit_code == 0
    assert _run("emg-spm", tmp_path / "trials.yaml", "--out", spm).exit_code == 0
    _matches(_run("rerun", rec), ["emg_envelopes"])
    _matches(_run("rerun", spm), ["emg_spm"])
    bad = _plant(spm, tmp_path / "planted.h5", "emg_spm/z")
    r = _run("rerun", bad)
    assert r.exit_code == 1 and "DIFFERS" in r.output, r.output
    te.write_c3d(tmp_path / "t3.c3d", channels={"Biceps.EMG1": te._emg_signal(n, rate, T, seed=99)})
    line = _error_line(_run("rerun", spm))
    assert "t3.c3d" in line and "changed since" in line
    _matches(_run("rerun", rec), ["emg_envelopes"])      # t0 is as it was


# ------------------------------------------------------------------------------------------ bounce
@pytest.mark.slow
def test_rerun_reproduces_bounce(tmp_path):
    """`bounce --result` (new: the stability numbers in HDF5) with a registry pilot (no input file:
    package data): reproduced; a planted margin is exit 1 (three bounce runs: 20 s at load ~4)."""
    res = tmp_path / "b.h5"
    r = _run("bounce", "--gearing", "0.5,3", "--pilot", "mayo-meso", "--out", tmp_path / "fig",
             "--result", res)
    assert r.exit_code == 0, r.output
    g = h5py.File(res, "r")["bounce_stability"]
    assert list(g["stable"][()]) == [1, 0] and 0.5 < g["critical_gearing"][()] < 3.0   # as printed
    _matches(_run("rerun", res), ["bounce_stability"])
    bad = _plant(res, tmp_path / "planted.h5", "bounce_stability/gain_margin_db")
    r = _run("rerun", bad)
    assert r.exit_code == 1 and "gain_margin_db" in r.output, r.output


def test_rerun_reproduces_bounce_with_a_case_pilot(lever, tmp_path):
    """The lever case as the pilot (its model checked): reproduced; the edited model is exit 2 (8 s)."""
    case, model = lever
    res2 = tmp_path / "b2.h5"
    r = _run("bounce", case, "--pilot", "case", "--gearing", "1", "--out", tmp_path / "fig2", "--result", res2)
    assert r.exit_code == 0, r.output
    figs = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "fig2").iterdir()}
    _matches(_run("rerun", res2), ["bounce_stability"])
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "fig2").iterdir()} == figs   # figures: elsewhere
    _edit_model(model)
    assert "changed since" in _error_line(_run("rerun", res2))
