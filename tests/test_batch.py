"""Batch runs: grid expansion, local pool, Dask LocalCluster, kill + resume, failing cases."""
from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.errors import CaseError
from pilotsim.io.hdf5 import list_stages, read_stage
from pilotsim.orchestration.batch import (CASE_STAGE, SUMMARY_BDFT_STAGE, SUMMARY_STAGE, expand_grid,
                                   expand_inputs, result_is_valid)

from helpers_batch import BASE, SMALL, check_no_corrupt, grid_file, log_lines, read_csv, running_batch, start_batch

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------------------- expansion
def test_grid_product_and_names(tmp_path):
    g = grid_file(tmp_path, grid={"inceptor.position_pct": [10.0, 50.0, 90.0], "reflex.kp": [0.0, 2.0],
                              "inceptor.preset": ["light", "heavy"]})
    tasks = expand_grid(g, tmp_path / "out")
    assert len(tasks) == 12
    combos = {(t.params["inceptor.position_pct"], t.params["reflex.kp"], t.params["inceptor.preset"]) for t in tasks}
    assert len(combos) == 12
    names = [t.name for t in tasks]
    assert len(set(names)) == 12
    # readable + stable: expanding again gives the same names, in the same order
    assert names == [t.name for t in expand_grid(g, tmp_path / "out")]
    t = next(t for t in tasks if t.params == {"inceptor.position_pct": 90.0, "reflex.kp": 2.0,
                                               "inceptor.preset": "heavy"})
    assert "position90" in t.name and "kp2" in t.name and "presetheavy" in t.name
    assert t.overrides == ("inceptor.position_pct=90.0", "reflex.kp=2.0", "inceptor.preset=heavy")
    # the overrides give a case with those values
    from pilotsim.case.load import load_case
    c = load_case(t.base, t.overrides)
    assert (c.spec.inceptor.position_pct, c.spec.reflex.kp, c.spec.inceptor.preset) == (90.0, 2.0, "heavy")


def test_grid_zip_times_product(tmp_path):
    g = grid_file(tmp_path, zip={"reflex.kp": [0.0, 0.8, 2.0], "reflex.kd": [0.0, 0.08, 0.2]},
              grid={"inceptor.position_pct": [10.0, 90.0]}, set=["impedance.n_freq=40"])
    tasks = expand_grid(g, tmp_path)
    assert len(tasks) == 6
    pairs = sorted({(t.params["reflex.kp"], t.params["reflex.kd"]) for t in tasks})
    assert pairs == [(0.0, 0.0), (0.8, 0.08), (2.0, 0.2)]
    assert all(t.overrides[0] == "impedance.n_freq=40" for t in tasks)


def test_zip_length_mismatch_one_line(tmp_path):
    g = grid_file(tmp_path, zip={"reflex.kp": [0.0, 0.8, 2.0], "reflex.kd": [0.0, 0.08]})
    with pytest.raises(CaseError) as e:
        expand_grid(g, tmp_path)
    msg = str(e.value)
    assert "\n" not in msg and str(g) in msg and "zip" in msg and "reflex.kp: 3" in msg and "reflex.kd: 2" in msg


def test_unknown_grid_file_key(tmp_path):
    g = grid_file(tmp_path, grids={"reflex.kp": [0.0]})
    with pytest.raises(CaseError) as e:
        expand_grid(g, tmp_path)
    msg = str(e.value)
    assert "\n" not in msg and str(g) in msg and "'grids'" in msg and "did you mean 'grid'" in msg


def test_unknown_case_key_in_grid(tmp_path):
    g = grid_file(tmp_path, grid={"reflex.kpp": [0.0, 1.0]})
    with pytest.raises(CaseError) as e:
        expand_grid(g, tmp_path)
    msg = str(e.value)
    assert "\n" not in msg and str(g) in msg and "reflex.kpp" in msg and "did you mean 'kp'" in msg
    res = CliRunner().invoke(main, ["batch", str(g), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and res.output.count("\n") == 1 and "reflex.kpp" in res.output


def test_population_expansion_reproducible(tmp_path):
    from pilotsim.anthropometry.population import example_spec_path, load_population_spec, sample_population

    g = grid_file(tmp_path, population={"spec": str(example_spec_path()), "n": 7, "seed": 3})
    a, b = expand_grid(g, tmp_path), expand_grid(g, tmp_path)
    assert [t.name for t in a] == [t.name for t in b] and len(a) == 7
    ref = sample_population(load_population_spec(example_spec_path()), 7, 3)
    for t, s in zip(a, ref):
        assert t.params["pilot.stature_m"] == s["stature_m"] and t.params["pilot.sex"] == s["sex"]
        assert f"pilot.body_mass_kg={s['body_mass_kg']!r}" in t.overrides
    g2 = grid_file(tmp_path, "g2.yaml", population={"spec": "example", "n": 7, "seed": 4})
    assert {t.name for t in expand_grid(g2, tmp_path)}.isdisjoint({t.name for t in a})


def test_case_glob_inputs(tmp_path):
    tasks, out = expand_inputs([str(ROOT / "cases" / "*.yaml")], tmp_path / "o")
    assert sorted(Path(t.base).name for t in tasks) == sorted(p.name for p in (ROOT / "cases").glob("*.yaml"))
    assert out == (tmp_path / "o").resolve()


def test_shipped_grids_expand(tmp_path):
    n = {p.name: len(expand_grid(p, tmp_path)) for p in (ROOT / "cases" / "grids").glob("*.yaml")}
    assert n["positions_kp.yaml"] == 12 and n["population_50.yaml"] == 50
    assert n["fullpilot_population.yaml"] == 4


def test_grid_with_several_base_cases(tmp_path):
    heavy = ROOT / "cases" / "collective_left_p50_heavy.yaml"
    g = grid_file(tmp_path, base=[str(BASE), str(heavy)], grid={"reflex.kp": [0.8, 2.0]})
    tasks = expand_grid(g, tmp_path)
    assert [(Path(t.base).name, t.params["reflex.kp"]) for t in tasks] == [
        (BASE.name, 0.8), (BASE.name, 2.0), (heavy.name, 0.8), (heavy.name, 2.0)]
    assert [t.params["base"] for t in tasks[::2]] == [BASE.stem, heavy.stem]
    assert len({t.name for t in tasks}) == 4 and all(t.overrides[0].startswith("reflex.kp=") for t in tasks)
    # the case-name part and the summary parameter, but no override "base=..."
    assert all(Path(t.base).stem in t.name and not any(o.startswith("base") for o in t.overrides) for t in tasks)


def test_shipped_positions_grid_cases_are_reachable():
    """Every case of the shipped example grid has its grip within the arm's reach (the heavy
    collective is its own cockpit layout, not the light layout with a longer lever)."""
    from pilotsim.case.load import load_case
    from pilotsim.stages.inverse import grip_reachability

    tasks = expand_grid(ROOT / "cases" / "grids" / "positions_kp.yaml", ROOT / "results" / "unused")
    assert {load_case(t.base, t.overrides).spec.inceptor.preset for t in tasks} == {"light", "heavy"}
    for t in tasks:
        c = load_case(t.base, t.overrides)
        res = grip_reachability(c, c.spec.impedance.positions_pct)
        assert all(r is not None and r < 1e-9 for _, r, _ in res), (t.name, res)


@pytest.mark.slow
def test_shipped_positions_grid_runs(tmp_path):
    res = CliRunner().invoke(main, ["batch", str(ROOT / "cases" / "grids" / "positions_kp.yaml"),
                                    "--out", str(tmp_path), "--workers", "2", "--no-progress"])
    assert res.exit_code == 0, res.output
    assert [r["status"] for r in read_csv(tmp_path / "summary.csv")] == ["ok"] * 12


# ---------------------------------------------------------------------------------- runs
@pytest.fixture(scope="module")
def pop_grid(tmp_path_factory):
    d = tmp_path_factory.mktemp("popgrid")
    return grid_file(d, name="pop3.yaml", set=SMALL, population={"spec": "example", "n": 3, "seed": 2})


@pytest.fixture(scope="module")
def local_run(pop_grid, tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    res = CliRunner().invoke(main, ["batch", str(pop_grid), "--out", str(out), "--workers", "2", "--no-progress"])
    assert res.exit_code == 0, res.output
    return out


def test_local_pool_results(local_run, pop_grid):
    from pilotsim.case.load import load_case
    from pilotsim.stages.impedance import study

    tasks = expand_grid(pop_grid, local_run)
    rows = read_csv(local_run / "summary.csv")
    assert [r["case"] for r in rows] == [t.name for t in tasks]
    assert all(r["status"] == "ok" for r in rows)
    t, row = tasks[0], rows[0]
    assert result_is_valid(t)
    assert {"impedance", "bdft_linear", CASE_STAGE} <= set(list_stages(t.result_path))
    attrs = read_stage(t.result_path, CASE_STAGE)["_attrs"]
    assert attrs["param.pilot.stature_m"] == t.params["pilot.stature_m"]
    assert float(row["pilot.stature_m"]) == t.params["pilot.stature_m"]
    # the summary's frequencies are those of the same case run directly (in this process, whose
    # BLAS threading may differ from the workers': agreement to the solvers' tolerance)
    c = load_case(t.base, t.overrides)
    ref, _ = study(c, kp_values=[0.0, c.spec.reflex.kp], kd_values=[0.0, c.spec.reflex.kd])
    by = {(r.kp, r.kd): r for r in ref}
    np.testing.assert_allclose(float(row["f_hz_p50_reflex"]), by[(c.spec.reflex.kp, c.spec.reflex.kd)].f_hz[0],
                               rtol=1e-6)
    intr = by[(0.0, 0.0)]
    if intr.K[0, 0] > 0:
        np.testing.assert_allclose(float(row["f_hz_p50_intrinsic"]), intr.f_hz[0], rtol=1e-6)
    else:
        assert row["f_hz_p50_intrinsic"] == ""
    # HDF5 summary: same table, and BDFT curves equal to the case files'
    s = read_stage(local_run / "summary.h5", SUMMARY_STAGE)
    assert s["case"] == [r["case"] for r in rows]
    np.testing.assert_array_equal(s["metric_f_hz_p50_reflex"], [float(r["f_hz_p50_reflex"]) for r in rows])
    bd = read_stage(local_run / "summary.h5", SUMMARY_BDFT_STAGE)
    one = read_stage(t.result_path, "bdft_linear")
    imp = read_stage(t.result_path, "impedance")
    on = np.flatnonzero(np.asarray(imp["kp"]) != 0)
    np.testing.assert_array_equal(bd["lever_rotation"][0], one["lever_rotation"][on])
    # provenance: the command that wrote the case file is the batch's own (the process's argv;
    # until 2026-12-17 a made-up 'pilotsim batch --case NAME' that no CLI accepts)
    import sys

    from pilotsim.io.hdf5 import read_provenance

    cmd = read_provenance(t.result_path)["stages"]["impedance"]["command_line"]
    cmd = [cmd] if isinstance(cmd, str) else list(cmd)
    assert cmd == list(sys.argv) and "--case" not in cmd
    # every run logged once: one start and one end per case
    log = log_lines(local_run)
    for tk in tasks:
        assert [ln[3] for ln in log if ln[4] == tk.name] == ["start", "end:ok"]


def test_plot_population(local_run, tmp_path):
    from pilotsim.commands.plot_population import frequency_vs_stature, population_band

    summary = local_run / "summary.h5"
    b = population_band(summary)
    curves = np.abs(read_stage(summary, SUMMARY_BDFT_STAGE)["lever_rotation"])
    np.testing.assert_allclose(b["bands"][1], np.median(curves, axis=0))
    assert np.all(b["bands"][0] <= b["bands"][1]) and np.all(b["bands"][1] <= b["bands"][2])
    rows = read_csv(local_run / "summary.csv")
    st, f = frequency_vs_stature(summary)[50.0]
    np.testing.assert_array_equal(st, [float(r["pilot.stature_m"]) for r in rows])
    np.testing.assert_array_equal(f, [float(r["f_hz_p50_reflex"]) for r in rows])
    for suffix in (".png", ".svg"):
        out = tmp_path / f"pop{suffix}"
        res = CliRunner().invoke(main, ["plot-population", str(summary), "--out", str(out)])
        assert res.exit_code == 0, res.output
        head = out.read_bytes()[:200]
        assert head.startswith(b"\x89PNG") if suffix == ".png" else b"<svg" in out.read_bytes()[:2000]


def test_resume_skips_valid_and_reruns_corrupt(local_run, pop_grid, tmp_path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(local_run, out)
    tasks = expand_grid(pop_grid, out)
    tasks[1].result_path.write_bytes(b"not an hdf5 file")  # a damaged result
    n_before = len(log_lines(out))
    res = CliRunner().invoke(main, ["batch", str(pop_grid), "--out", str(out), "--resume", "--workers", "1",
                                    "--no-progress"])
    assert res.exit_code == 0, res.output
    assert "2 skipped" in res.output
    new = log_lines(out)[n_before:]
    assert [(ln[3], ln[4]) for ln in new] == [("start", tasks[1].name), ("end:ok", tasks[1].name)]
    assert all(result_is_valid(t) for t in tasks)


def test_dask_local_cluster_same_summary(local_run, pop_grid, tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "dask"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        res = CliRunner().invoke(main, ["batch", str(pop_grid), "--out", str(out), "--no-progress",
                                        "--scheduler", cluster.scheduler_address])
        assert res.exit_code == 0, res.output
        assert "dask workers" in res.output
    a, b = read_csv(local_run / "summary.csv"), read_csv(out / "summary.csv")
    assert [r["case"] for r in a] == [r["case"] for r in b]
    for ra, rb in zip(a, b):
        assert ra.keys() == rb.keys()
        for k in ra:
            if ra[k] and k.startswith(("f_hz", "zeta", "peak", "rms", "pilot.")) and k != "pilot.sex":
                np.testing.assert_allclose(float(ra[k]), float(rb[k]), rtol=1e-10, err_msg=k)
            else:
                assert ra[k] == rb[k], k
    # the cases ran in the cluster's worker processes, not in the local pool's
    pids_local = {ln[2] for ln in log_lines(local_run)}
    pids_dask = {ln[2] for ln in log_lines(out)}
    assert pids_dask.isdisjoint(pids_local) and len(pids_dask) >= 1


def test_failing_cases_recorded(tmp_path):
    # case 1: infeasible activation (5 % strength, no reserve torques) -> SolveError in the impedance stage;
    # case 2: invalid value (negative gain) -> CaseError when the case is loaded; case 0 fine
    g = grid_file(tmp_path, set=SMALL, zip={"pilot.strength_scale": [1.0, 0.05, 1.0],
                                        "reflex.kp": [0.8, 0.8, -1.0]})
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["batch", str(g), "--out", str(out), "--workers", "2", "--no-progress"])
    # failed cases make the batch fail (exit 3, one line saying how many), after the summary
    assert res.exit_code == 3, res.output
    assert res.output.strip().splitlines()[-1].startswith("Error: batch: 2 of 3 cases failed")
    assert "Traceback" not in res.output
    tasks = expand_grid(g, out)
    rows = read_csv(out / "summary.csv")
    assert [r["status"] for r in rows] == ["ok", "failed", "failed"]
    assert rows[1]["stage"] == "impedance" and "muscles cannot produce" in rows[1]["error"]
    assert rows[2]["stage"] == "case" and "reflex.kp" in rows[2]["error"]
    for t, r in zip(tasks[1:], rows[1:]):
        rec = json.loads(t.error_path.read_text())
        assert rec["error"] == r["error"] and "\n" not in rec["error"] and not t.result_path.exists()
    assert result_is_valid(tasks[0]) and rows[0]["f_hz_p50_reflex"]
    assert "2 failed" in res.output


# ---------------------------------------------------------------------------------- kill / resume
def test_sigkill_then_resume(tmp_path):
    g, out, tasks, proc = running_batch(tmp_path, n=4, seed=5)
    os.killpg(proc.pid, signal.SIGKILL)  # the batch and its workers, as a crash would
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    done_before = check_no_corrupt(out, tasks)
    assert 1 <= len(done_before) < len(tasks)
    n_log = len(log_lines(out))
    proc = start_batch(g, out, "--resume")
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert f"{len(done_before)} skipped" in stdout
    log = log_lines(out)
    resumed = [ln for ln in log[n_log:]]
    for t in tasks:
        assert result_is_valid(t), t.name  # no case lost
        ends = [ln for ln in log if ln[4] == t.name and ln[3] == "end:ok"]
        assert len(ends) <= 1, t.name  # none completed twice
        starts_after = [ln for ln in resumed if ln[4] == t.name and ln[3] == "start"]
        assert len(starts_after) == (0 if t.name in done_before else 1), t.name
    rows = read_csv(out / "summary.csv")
    assert [r["status"] for r in rows] == ["ok"] * len(tasks)
    assert not list(out.glob(".*.tmp")) and not list(out.glob(".*.partial.h5"))


def test_ctrl_c_leaves_no_corrupt_result(tmp_path):
    _, out, tasks, proc = running_batch(tmp_path, n=6, seed=6)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C in a terminal goes to the process group
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, (stdout, stderr)
    assert "Interrupted" in stderr and "Traceback" not in stderr
    done = check_no_corrupt(out, tasks)
    assert 1 <= len(done)


@pytest.mark.slow
def test_fullpilot_population_batch(tmp_path):
    # one virtual pilot through the full-pilot analysis: both hands on the controls, the whole
    # assembly scaled to the pilot; the summary row equals the case's own result file, and the
    # metrics are those of the same case run directly
    from pilotsim.case.load import load_case
    from pilotsim.stages import fullpilot as fp
    from pilotsim.stages.linear import equivalent_impedance

    g = grid_file(tmp_path, base=str(ROOT / "cases" / "full_pilot_two_arms.yaml"), analysis="fullpilot",
              population={"spec": "example", "n": 1, "seed": 1})
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["batch", str(g), "--out", str(out), "--workers", "1", "--no-progress"])
    assert res.exit_code == 0, res.output
    (t,) = expand_grid(g, out)
    (row,) = read_csv(out / "summary.csv")
    assert row["status"] == "ok" and result_is_valid(t)
    assert {"fullpilot_two_arms", CASE_STAGE} <= set(list_stages(t.result_path))
    c = load_case(t.base, t.overrides)
    p = fp.two_arm_point(c)
    _, lm = fp.two_arm_linear(p)
    imp = equivalent_impedance(lm)
    np.testing.assert_allclose(float(row["f_hz_lever"]), imp.f_hz[0], rtol=1e-5)
    assert float(row["mass_kg"]) == pytest.approx(sum(b.mass for b in p.model.bodies), rel=1e-9)
    assert float(row["static_residual_n"]) < 1e-6 * p.force_scale_n
    assert float(row["head_rotation_deg"]) < 1e-3        # the case's postural control
