"""Provenance of every stage and ``pilotsim rerun`` (issue 19): the model files' paths and
sha256 (composition parts included), the CLI parameters, versions and host in each stage; a
rerun reproduces impedance, sweep and report stages of the default case from the file alone;
planted changes (a stored dataset, the model file) are detected; bad inputs are one line, exit 2."""
from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.io.hdf5 import read_provenance, read_stage

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = str(ROOT / "cases" / "collective_left_p50.yaml")


def _run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def _error_line(r) -> str:
    lines = [ln for ln in r.output.splitlines() if ln.strip() and not ln.startswith("using ")]
    assert r.exit_code == 2, r.output
    assert len(lines) == 1 and lines[0].startswith("Error: "), r.output
    assert "Traceback" not in r.output
    return lines[0]


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


@pytest.fixture
def lever(tmp_path):
    """The lever_antagonist case with its model file copied next to it (so the test can edit it)."""
    model = tmp_path / "lever_model.yaml"
    shutil.copy(ROOT / "models" / "lever_antagonist.yaml", model)
    case = tmp_path / "lever.yaml"
    text = (ROOT / "cases" / "lever_antagonist.yaml").read_text(encoding="utf-8")
    case.write_text(text.replace("model: lever_antagonist", "model: lever_model.yaml"), encoding="utf-8")
    return case, model


def _edit_model(model: Path):
    """A real change of the model: both muscles 8000 N instead of 500 N (the file size changes too)."""
    text = model.read_text(encoding="utf-8")
    assert text.count("F0_N: 500.0") == 2
    model.write_text(text.replace("F0_N: 500.0", "F0_N: 8000.0"), encoding="utf-8")


def test_stage_provenance_names_model_files_parameters_versions_host(lever, tmp_path):
    case, model = lever
    out = tmp_path / "r.h5"
    r = _run("impedance", case, "--kp", "0,0.5", "--position", "50", "--out", out)
    assert r.exit_code == 0, r.output
    st = read_provenance(out)["stages"]["impedance"]
    assert st["model_files"] == [str(model.resolve())]
    assert st["model_sha256"] == [_sha(model)]
    assert st["case_path"] == str(case.resolve()) and st["case_file_sha256"] == _sha(case)
    chain = json.loads(st["parameters_json"])
    assert chain == st["parameters"] and [e["command"] for e in chain] == ["impedance"] == [st["command"]]
    params = chain[0]["params"]
    assert params["kp"] == "0,0.5" and params["position"] == "50" and params["intrinsic"] is True  # CLI-only ones
    for k in ("pilotsim_version", "exudyn_version", "numpy_version", "scipy_version", "control_version",
              "h5py_version", "host"):
        assert st[k], k
    assert st["numpy_version"] == np.__version__ and st["h5py_version"] == h5py.__version__
    assert "model:" in st["case_text"]


def test_editing_the_model_changes_sha256_and_the_replace_check_sees_it(lever, tmp_path):
    case, model = lever
    out = tmp_path / "r.h5"
    assert _run("impedance", case, "--out", out).exit_code == 0
    before = read_provenance(out)["stages"]["impedance"]
    K0 = float(np.ravel(read_stage(out, "impedance")["K_n_m_rad"])[0])
    _edit_model(model)
    r = _run("impedance", case, "--out", out)           # same case text, same arguments
    assert r.exit_code == 2, r.output                   # refused when writing (after the table)
    line = r.output.strip().splitlines()[-1]
    assert line.startswith("Error: ") and "a model file changed" in line and "--overwrite" in line
    r = _run("impedance", case, "--out", out, "--overwrite")
    assert r.exit_code == 0, r.output
    after = read_provenance(out)["stages"]["impedance"]
    assert after["case_sha256"] == before["case_sha256"]            # the case text is the same
    assert after["model_sha256"] != before["model_sha256"] and after["model_sha256"] == [_sha(model)]
    assert after["input_sha256"] != before["input_sha256"]
    K1 = float(np.ravel(read_stage(out, "impedance")["K_n_m_rad"])[0])
    assert abs(K1 - K0) > 1.0                                          # and the numbers did change


def test_composed_pilot_records_every_part():
    from pilotsim.case.load import load_case

    files = load_case(str(ROOT / "cases" / "collective_left_p50_torso.yaml")).input_files()
    names = [Path(p).name for p in files["model_files"]]
    assert names == ["pilot_torso_left_arm.yaml", "torso_spine_kitazaki1997.yaml",
                     "upper_limb_pennestri2007.yaml"], names
    assert files["model_sha256"] == [_sha(Path(p)) for p in files["model_files"]]


@pytest.fixture(scope="module")
def default_impedance(tmp_path_factory):
    """impedance of the default case at 50 % with Kp 0.8 (and the intrinsic row)."""
    out = tmp_path_factory.mktemp("rerun") / "imp.h5"
    r = _run("impedance", DEFAULT, "--position", "50", "--kp", "0.8", "--out", out)
    assert r.exit_code == 0, r.output
    return out


def test_rerun_reproduces_the_default_case_impedance(default_impedance, tmp_path):
    before = default_impedance.read_bytes()
    r = _run("rerun", default_impedance)
    assert r.exit_code == 0, r.output
    assert "impedance" in r.output and "bdft_linear" in r.output and "match" in r.output
    assert "DIFFERS" not in r.output
    assert default_impedance.read_bytes() == before                  # the input is never written
    new = tmp_path / "new.h5"
    r = _run("rerun", default_impedance, "--stage", "impedance", "--out", new)
    assert r.exit_code == 0, r.output
    assert default_impedance.read_bytes() == before
    a, b = read_stage(default_impedance, "impedance"), read_stage(new, "impedance")
    np.testing.assert_allclose(b["K_n_m_rad"], a["K_n_m_rad"], rtol=1e-9)
    prov = read_provenance(new)["stages"]["impedance"]
    assert prov["parameters"][-1]["params"]["kp"] == "0.8"          # the stage keeps its own parameters
    assert _run("rerun", new).exit_code == 0                          # and can be rerun from there


def test_rerun_detects_a_planted_change_of_a_stored_dataset(default_impedance, tmp_path):
    bad = tmp_path / "planted.h5"
    shutil.copy(default_impedance, bad)
    with h5py.File(bad, "r+") as f:
        f["impedance/K_n_m_rad"][0] *= 1.0 + 1e-6
    r = _run("rerun", bad, "--stage", "impedance")
    assert r.exit_code == 1, r.output
    assert "DIFFERS" in r.output and "K_n_m_rad" in r.output
    r = _run("rerun", bad, "--stage", "impedance", "--rtol", "1e-3")   # a stated, looser tolerance
    assert r.exit_code == 0, r.output


def test_rerun_with_a_changed_model_file(lever, tmp_path):
    case, model = lever
    out = tmp_path / "r.h5"
    assert _run("impedance", case, "--out", out).exit_code == 0
    assert _run("rerun", out).exit_code == 0
    _edit_model(model)
    line = _error_line(_run("rerun", out))
    assert str(model.resolve()) in line and "changed since" in line and "--allow-changed" in line
    r = _run("rerun", out, "--allow-changed")                       # the edit changes K: mismatch
    assert r.exit_code == 1, r.output
    assert "K_n_m_rad" in r.output and "DIFFERS" in r.output
    model.unlink()
    line = _error_line(_run("rerun", out, "--allow-changed"))
    assert "not found" in line and str(model.resolve()) in line


def test_rerun_bad_inputs_are_one_line_exit_2(default_impedance, tmp_path):
    assert "not an HDF5 file" in _error_line(_run("rerun", DEFAULT))
    assert "not found" in _error_line(_run("rerun", tmp_path / "missing.h5"))
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = 1.0
    assert "not a pilotsim result file" in _error_line(_run("rerun", tmp_path / "other.h5"))
    line = _error_line(_run("rerun", default_impedance, "--stage", "sweep"))
    assert "--stage sweep" in line and "impedance" in line
    # a stage written without the CLI (Python API): no command recorded
    from pilotsim.io.hdf5 import Dataset, write_stage

    api = tmp_path / "api.h5"
    write_stage(api, "impedance", {"K": Dataset(np.ones(1), "N*m/rad")}, case_text="name: x\n")
    assert "no command recorded" in _error_line(_run("rerun", api))
    # nothing was written next to the inputs
    assert sorted(p.name for p in tmp_path.iterdir()) == ["api.h5", "other.h5"]


def _sweep_then_rerun(case, freqs, out):
    r = _run("sweep", case, "--freqs", freqs, "--set", "sweep.duration_s=2.5", "--set", "sweep.settle_s=1.2",
             "--workers", "1", "--no-progress", "--out", out)
    assert r.exit_code == 0, r.output
    r = _run("rerun", out)
    assert r.exit_code == 0, r.output
    assert "sweep" in r.output and "match" in r.output and "wall_time_s" in r.output   # timings: not compared


def test_rerun_reproduces_a_sweep(lever, tmp_path):
    _sweep_then_rerun(lever[0], "2,3", tmp_path / "sw.h5")


@pytest.mark.slow
def test_rerun_reproduces_a_sweep_of_the_default_case(tmp_path):
    """The inverse chain and one 2.5 s run, twice: 24-35 s wall at load average 6-10."""
    _sweep_then_rerun(DEFAULT, "2", tmp_path / "sw.h5")


@pytest.mark.slow
def test_rerun_reproduces_a_report_of_the_default_case(tmp_path):
    """report --quick at one position, then its rerun: every stage reproduced, the whole report rerun once
    (130 s wall for both at load average ~6, 206 s at ~10, on the shared 2-core machine)."""
    d = tmp_path / "rep"
    r = _run("report", DEFAULT, "--quick", "--workers", "1", "--set", "impedance.positions_pct=[50]", "--out", d)
    assert r.exit_code == 0, r.output
    result = d / "results.h5"
    r = _run("rerun", result)
    assert r.exit_code == 0, r.output
    for s in ("kinematics", "dynamics", "activation", "animation", "impedance", "bdft_linear", "sweep",
              "comparison"):
        assert s in r.output, s
    assert "DIFFERS" not in r.output
    assert r.output.count("rerun: 'report' for") == 1
