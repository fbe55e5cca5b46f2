"""pilotsim report --quick on the default case: files written, report.md carries the numbers of
the result file (read back here and looked up in the text)."""
from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.io.hdf5 import list_stages, read_stage

pytestmark = pytest.mark.slow  # the whole chain, ~1 min


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    r = CliRunner().invoke(main, ["report", "collective_left_p50", "--quick", "--out", str(out),
                                  "--workers", "1"])
    assert r.exit_code == 0, r.output
    return out, r.output


def test_files(report):
    out, output = report
    for name in ("results.h5", "report.md", "animation.html", "bode.png", "bode.svg", "activation.png",
                 "activation.svg", "impedance.png", "impedance.svg"):
        assert (out / name).is_file() and (out / name).stat().st_size > 1000, name
    assert not (out / ".path.h5").exists()
    assert set(list_stages(out / "results.h5")) >= {"kinematics", "dynamics", "activation", "animation",
                                                    "impedance", "bdft_linear", "sweep", "comparison"}
    assert "step 6/6" in output
    md = (out / "report.md").read_text()
    for name in ("bode.png", "activation.png", "impedance.png", "animation.html"):
        assert f"({name})" in md


def test_report_md_has_the_result_numbers(report):
    out, _ = report
    res = out / "results.h5"
    md = (out / "report.md").read_text()
    imp = read_stage(res, "impedance")
    assert len(imp["position_pct"]) == 6  # 3 positions x (intrinsic, reflex)
    for i in range(6):
        K = float(imp["K_n_m_rad"][i].ravel()[0])
        assert f"| {K:.2f} |" in md
        if K > 0:
            assert f"| {float(imp['f_hz'][i].ravel()[0]):.3f} |" in md
            assert f"| {float(imp['zeta'][i].ravel()[0]):.3f} |" in md
    sw = read_stage(res, "sweep")
    np.testing.assert_allclose(sw["frequency_hz"], [1.5, 3.0, 6.0])
    for h in np.atleast_2d(sw["lever_rotation"])[0]:
        assert f"| {1e3 * abs(h):.3f} |" in md
    cmp = read_stage(res, "comparison")
    n = 0
    from pilotsim.orchestration.compare import metric_rows

    for m in metric_rows(cmp["metrics"]):
        n += 1
        assert f"| {float(m['rms_db_error']):.2f} | {float(m['mean_phase_error_deg']):.1f} |" in md
        assert f"{float(m['f_n_hz_model']):.2f} / {float(m['f_n_hz_ref']):.2f}" in md
    assert n == 12  # 6 settings x (mayo-meso, mayo-ecto)
    kin = read_stage(res, "kinematics")
    elbow = list(kin["joint"]).index("elbow_flexion")
    for k in range(3):
        assert f"| {np.degrees(kin['theta'][k, elbow]):.1f} |" in md
    # the animation is the path (more samples than the 3 static postures)
    assert len(read_stage(res, "animation")["time_s"]) > 3


def test_report_quick_on_the_cyclic_case(tmp_path):
    """The report runs on a two-axis inceptor (no % travel position) end to end."""
    out = tmp_path / "rep"
    r = CliRunner().invoke(main, ["report", "cyclic_right_neutral", "--quick", "--out", str(out)])
    assert r.exit_code == 0, r.output
    md = (out / "report.md").read_text()
    imp = read_stage(out / "results.h5", "impedance")
    assert np.asarray(imp["f_hz"]).shape[1] == 2  # roll and pitch
    assert "roll" in md or "cyclic" in md
