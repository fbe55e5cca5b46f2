"""pilotsim compare end to end (CliRunner): user references from the case file, --case,
--ref-file, --experimental tables, and the one-line errors of malformed references."""
from __future__ import annotations

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from pilotsim import paths
from pilotsim.cli import main
from pilotsim.orchestration.compare import default_compare_path, metric_rows
from pilotsim.io.hdf5 import read_stage

# lever_antagonist by hand (docs/status.md, cases/lever_antagonist.yaml): m = 1.2 kg, L = 0.35 m,
# J = m L^2/3 = 0.0490 kg m^2, K = 111.709 N m/rad, R = 24.282 N m s/rad; a seat acceleration a
# loads the lever with -m a at L/2: theta/a = -(m L/2) / (J s^2 + R s + K)
M, L = 1.2, 0.35
HAND = {"name": "lever-by-hand", "citation": "hand calculation, docs/status.md (lever_antagonist)",
        "num": [-M * L / 2], "den": [M * L**2 / 3, 24.282, 111.709]}


def _case(tmp_path, name, user_refs, references=("mayo-meso",)):
    raw = yaml.safe_load(paths.resolve("lever_antagonist", "cases").read_text())
    raw["name"] = name
    raw["compare"] = {"references": list(references), "user_references": user_refs}
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    return p


def _invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def _one_line_error(r):
    assert r.exit_code == 2, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error:") and "Traceback" not in r.output, r.output
    return lines[0]


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cmp")
    case = _case(tmp, "lever_user_ref", [HAND])
    out = tmp / "results.h5"
    r = _invoke("impedance", case, "--out", out)
    assert r.exit_code == 0, r.output
    return out


def test_user_reference_from_the_case_end_to_end(result):
    from pilotsim.references import load_reference, to_lever_rotation
    from pilotsim.stages.compare import compare_frf

    r = _invoke("compare", result, "--overwrite")  # references and user references from the provenance case_text
    assert r.exit_code == 0, r.output
    assert "lever-by-hand" in r.output and "mayo-meso" in r.output
    cmp = read_stage(default_compare_path(result), "comparison")
    assert list(cmp["_attrs"]["references"]) == ["mayo-meso", "lever-by-hand"]
    rows = {(r["setting"], r["reference"]): r for r in metric_rows(cmp["metrics"])}
    m = rows[0, "lever-by-hand"]
    # the hand-derived lever model is the linear BDFT of the lever case
    assert abs(float(m["rms_db_error"])) < 1e-3
    assert abs(float(m["mean_phase_error_deg"])) < 1e-2
    assert float(m["f_n_hz_ref"]) == pytest.approx(float(m["f_n_hz_model"]), rel=1e-3)
    ref = cmp["references"]["lever-by-hand"]
    assert "hand calculation" in ref["_attrs"]["citation"]
    # the Mayo metrics are those of compare_frf on the stored response
    b = read_stage(result, "bdft_linear")
    exp = compare_frf(b["frequency_hz"], b["lever_rotation"][0],
                      {"mayo-meso": to_lever_rotation(load_reference("mayo-meso"), L)}, band=(1, 8)).rows()[0]
    got = rows[0, "mayo-meso"]
    for k in ("rms_db_error", "mean_phase_error_deg", "peak_hz_ref", "f_n_hz_ref", "zeta_ref"):
        assert float(got[k]) == pytest.approx(exp[k], rel=1e-12)


def test_ref_file_list_and_explicit_refs(result, tmp_path):
    f = tmp_path / "refs.yaml"
    other = dict(HAND, name="lever-stiffer", den=[M * L**2 / 3, 24.282, 2 * 111.709])
    f.write_text(yaml.safe_dump([other]))
    r = _invoke("compare", result, "--overwrite", "--ref", "mayo-ecto", "--ref-file", f, "--band", "2:6")
    assert r.exit_code == 0, r.output
    cmp = read_stage(default_compare_path(result), "comparison")
    assert sorted(k for k in cmp["references"] if k != "_attrs") == ["lever-by-hand", "lever-stiffer", "mayo-ecto"]
    assert list(cmp["_attrs"]["band_hz"]) == [2.0, 6.0]
    # the model is the hand-derived lever: the error against the stiffer lever is |G/G_stiff| in dB
    b = read_stage(result, "bdft_linear")
    f = b["frequency_hz"][(b["frequency_hz"] >= 2) & (b["frequency_hz"] <= 6)]
    s = 2j * np.pi * f
    db = 20 * np.log10(np.abs(np.polyval(other["den"], s) / np.polyval(HAND["den"], s)))
    rows = {(r["setting"], r["reference"]): r for r in metric_rows(cmp["metrics"])}
    assert float(rows[0, "lever-stiffer"]["rms_db_error"]) == pytest.approx(
        np.sqrt(np.mean(db**2)), abs=1e-3)


@pytest.mark.parametrize("bad, expect", [
    ({"name": "nocite", "num": [1.0], "den": [1.0, 1.0]}, "reference key 'citation': required non-empty string"),
    ({"name": "improper", "citation": "x", "num": [1.0, 0.0, 0.0], "den": [1.0, 1.0]},
     "improper transfer function"),
    ({"name": "unstable", "citation": "x", "num": [1.0], "den": [1.0, -2.0, 5.0]}, "unstable or marginal poles"),
])
def test_malformed_user_reference_in_a_case(result, tmp_path, bad, expect):
    case = _case(tmp_path, "bad_case", [HAND, bad])
    msg = _one_line_error(_invoke("compare", result, "--overwrite", "--case", case))
    assert "compare.user_references[1]" in msg and str(case) in msg and expect in msg


def test_malformed_ref_file(result, tmp_path):
    f = tmp_path / "improper.yaml"
    f.write_text(yaml.safe_dump({"name": "improper", "citation": "x", "num": [1, 0, 0], "den": [1, 1]}))
    msg = _one_line_error(_invoke("compare", result, "--overwrite", "--ref-file", f))
    assert str(f) in msg and "improper transfer function" in msg


def test_unstable_reference_accepted_when_not_required(result, tmp_path):
    ok = {"name": "unstable-ok", "citation": "x", "num": [1.0], "den": [1.0, -0.5, 50.0], "require_stable": False}
    case = _case(tmp_path, "ok_case", [ok], references=())
    r = _invoke("compare", result, "--overwrite", "--case", case)
    assert r.exit_code == 0, r.output
    assert [k for k in read_stage(default_compare_path(result), "comparison")["references"] if k != "_attrs"] == ["unstable-ok"]


def test_experimental_table(result, tmp_path):
    csv = tmp_path / "exp.csv"
    csv.write_text("# test bed fit\nposition_pct,f_hz,zeta,operator\n50,7.0,4.0,A\n90,3.0,0.3,A\n")
    r = _invoke("compare", result, "--overwrite", "--experimental", csv)
    assert r.exit_code == 0, r.output
    imp = read_stage(result, "impedance")
    f_model, z_model = float(imp["f_hz"][0, 0]), float(imp["zeta"][0, 0])
    assert f_model == pytest.approx(7.599, abs=1e-3)  # the hand calculation
    e = read_stage(default_compare_path(result), "comparison")["experimental"]
    np.testing.assert_array_equal(e["position_pct"], [50.0, 90.0])
    assert e["f_error_pct"][0] == pytest.approx(100 * (f_model - 7.0) / 7.0)
    assert e["zeta_error"][0] == pytest.approx(z_model - 4.0)
    assert np.isnan(e["f_model_hz"][1])  # no model row at 90 %
    assert f"{100 * (f_model - 7.0) / 7.0:.1f}" in r.output


def test_experimental_table_errors(result, tmp_path):
    csv = tmp_path / "exp.csv"
    csv.write_text("position_pct,f_hz\n50,7.0\n")
    msg = _one_line_error(_invoke("compare", result, "--overwrite", "--experimental", csv))
    assert "missing column(s) ['zeta']" in msg
    csv.write_text("position_pct,f_hz,zeta\n50,seven,4\n")
    msg = _one_line_error(_invoke("compare", result, "--overwrite", "--experimental", csv))
    assert "line 2" in msg and "f_hz" in msg
