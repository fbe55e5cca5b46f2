"""Results never overwrite or mix silently: every stage carries its own case text, a stage written
from other inputs is not replaced without --overwrite, compare does not modify its input, and the
sweep records the lever position it ran at."""
from __future__ import annotations

import hashlib
from types import SimpleNamespace

import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.errors import DataError
from pilotsim.io.hdf5 import Dataset, list_stages, read_provenance, read_stage, write_stage


def _data(v):
    return {"x": Dataset(np.array([v]), "1")}


def test_same_stage_other_case_refused_then_overwritten(tmp_path):
    p = tmp_path / "r.h5"
    write_stage(p, "impedance", _data(1.0), case_text="name: a\n", command_line=["pilotsim", "impedance", "a"])
    before = p.read_bytes()
    with pytest.raises(DataError, match=r"/impedance holds the result of another run .*--overwrite"):
        write_stage(p, "impedance", _data(2.0), case_text="name: b\n", command_line=["pilotsim", "impedance", "b"])
    assert p.read_bytes() == before  # untouched
    # other arguments with the same case are another run too (e.g. inverse --path vs --position)
    with pytest.raises(DataError):
        write_stage(p, "impedance", _data(3.0), case_text="name: a\n",
                    command_line=["pilotsim", "impedance", "a", "--kp", "2"])
    # the same inputs (another --out or worker count does not matter) replace it
    write_stage(p, "impedance", _data(4.0), case_text="name: a\n",
                command_line=["pilotsim", "impedance", "a", "--out", "elsewhere.h5"])
    assert read_stage(p, "impedance")["x"][0] == 4.0
    write_stage(p, "impedance", _data(5.0), case_text="name: b\n", command_line=["x"], overwrite=True)
    assert read_stage(p, "impedance")["x"][0] == 5.0


def test_each_stage_carries_its_case(tmp_path):
    p = tmp_path / "r.h5"
    write_stage(p, "impedance", _data(1.0), case_text="name: a\n", command_line=["pilotsim", "impedance"])
    write_stage(p, "sweep", _data(1.0), case_text="name: b\n", command_line=["pilotsim", "sweep"])
    st = read_provenance(p)["stages"]
    assert st["impedance"]["case_text"] == "name: a\n" and st["sweep"]["case_text"] == "name: b\n"
    assert st["impedance"]["input_sha256"] != st["sweep"]["input_sha256"]


def test_cli_set_variant_into_the_same_file_asks_for_overwrite(tmp_path):
    out = tmp_path / "r.h5"
    run = lambda *a: CliRunner().invoke(main, ["impedance", "lever_antagonist", "--out", str(out), *a])  # noqa: E731
    assert run().exit_code == 0
    r = run("--set", "inceptor.stiffness_n_m_rad=60")
    assert r.exit_code == 2 and "Traceback" not in r.output
    err = [ln for ln in r.output.splitlines() if ln.startswith("Error:")]
    assert len(err) == 1 and "--overwrite" in err[0] and str(out) in err[0]
    assert "Equivalent impedance" not in r.output   # refused before computing (no table printed)
    assert "stiffness_n_m_rad: 48.3611" in read_provenance(out)["stages"]["impedance"]["case_text"]
    r = run("--set", "inceptor.stiffness_n_m_rad=60", "--overwrite")
    assert r.exit_code == 0, r.output
    assert "stiffness_n_m_rad: 60.0" in read_provenance(out)["stages"]["impedance"]["case_text"]


def test_compare_writes_its_own_file(tmp_path):
    from pilotsim.orchestration.compare import default_compare_path

    res = tmp_path / "r.h5"
    assert CliRunner().invoke(main, ["impedance", "lever_antagonist", "--out", str(res)]).exit_code == 0
    digest = hashlib.sha256(res.read_bytes()).hexdigest()
    r = CliRunner().invoke(main, ["compare", str(res), "--ref", "mayo-meso"])
    assert r.exit_code == 0, r.output
    assert hashlib.sha256(res.read_bytes()).hexdigest() == digest and "comparison" not in list_stages(res)
    own = default_compare_path(res)
    assert set(list_stages(own)) >= {"comparison", "bdft_linear"}
    assert read_provenance(own)["case_text"] == read_provenance(res)["case_text"]
    # told otherwise: into the result itself
    r = CliRunner().invoke(main, ["compare", str(res), "--ref", "mayo-meso", "--out", str(res)])
    assert r.exit_code == 0 and "comparison" in list_stages(res)


def test_sweep_records_the_case_position():
    from pilotsim.stages.direct import _op_attrs

    op = SimpleNamespace(position_pct=None, kp=0.8, kd=0.08,
                         model=SimpleNamespace(inceptor=SimpleNamespace(spec=SimpleNamespace(position_pct=50.0))))
    assert _op_attrs(op)["position_pct"] == 50.0
    op.position_pct = 10.0
    assert _op_attrs(op)["position_pct"] == 10.0
