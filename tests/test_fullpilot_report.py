"""``pilotsim report`` on the full-pilot cases (pilotsim.orchestration.fullpilot_report)."""
import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.io.hdf5 import list_stages, read_stage


def _report(case, out):
    r = CliRunner().invoke(main, ["report", case, "--out", str(out), "--quick"])
    assert r.exit_code == 0, r.output
    return out / "results.h5", (out / "report.md").read_text()


def test_report_of_the_arm_carried_by_the_torso(tmp_path):
    from pilotsim.case.load import load_case
    from pilotsim.stages import fullpilot as fp
    from pilotsim.stages.inverse import operating_point

    res, md = _report("collective_left_p50_torso", tmp_path)
    assert {"fullpilot_point", "fullpilot_linear", "fullpilot_direct", "bounce", "animation"} <= set(list_stages(res))
    lin = read_stage(res, "fullpilot_linear")
    # the stored lever BDFT peaks at the carried lever mode: below the clamped case's lever mode
    # (the torso adds compliance and mass) and above that mode scaled by the static
    # series-compliance ratio sqrt(K_carried / K_clamped) (measured 2.58 Hz; clamped 2.97 Hz,
    # K 29.1 vs 52.3 N m/rad; the stored Guyan f is 1.28 Hz, no mode: tests/test_fullpilot.py)
    f = np.asarray(lin["frequency_hz"])
    f_peak = f[np.argmax(np.abs(np.asarray(lin["bdft_z"])[0]))]
    clamped = fp.clamped_bdft(operating_point(load_case("collective_left_p50")), "clamped (case shoulder)")
    K_car = float(np.asarray(lin["K_n_m_rad"])[0, 0])
    assert np.sqrt(K_car / clamped.K) * clamped.modes_hz[0] < f_peak < clamped.modes_hz[0]
    d = read_stage(res, "fullpilot_direct")
    # project target 1 dB / 5 deg; measured +0.40 dB / -2.4 deg at 2 Hz (issue-14 arm; old arm
    # -0.37 dB / -3.0 deg; the reflex's clip on the inactive muscles)
    assert np.abs(d["direct_minus_linear_db"]).max() < 1.0 and np.abs(d["direct_minus_linear_deg"]).max() < 5.0
    b = read_stage(res, "bounce")
    assert 0.5 < float(b["critical_gearing"]) < 3.0       # measured 0.709 rad/rad at 4.27 Hz (old arm 1.269 at 4.73)
    assert "Critical gearing" in md and "| lever |" in md
    w = read_stage(res, "fullpilot_wholebody")
    f = np.asarray(w["frequency_hz"])
    am = np.abs(np.asarray(w["apparent_mass_z"]))
    # the seated body's vertical resonance at the seat interface in the 4-6 Hz band of seated humans
    # (Fairley & Griffin 1989; measured 4.72 Hz, 58.4 kg), head following the seat at low frequency
    assert 4.0 <= f[np.argmax(am)] <= 6.0
    assert abs(np.asarray(w["T_zz"])[0]) == pytest.approx(1.0, abs=0.05)   # measured 1.018 at 0.5 Hz
    assert (tmp_path / "wholebody.png").exists()
    assert (tmp_path / "animation.html").stat().st_size > 10_000 and (tmp_path / "bode.png").exists()


@pytest.mark.slow
def test_report_of_both_hands_on_the_controls(tmp_path):
    res, md = _report("full_pilot_two_arms", tmp_path)
    lin = read_stage(res, "fullpilot_linear")
    assert list(lin["axis"]) == ["lever", "cyclic_roll", "cyclic_pitch"]
    assert "receptance" in lin and (tmp_path / "coupling.png").exists()
    pt = read_stage(res, "fullpilot_point")
    assert np.abs(np.asarray(pt["head_rotvec_deg"])).max() < 1e-4     # the case's postural control
    assert "postural_torque_n_m" in pt
    # the seated pilot is more critical than the arm clamped to the seat (docs/vehicle.md: the
    # ranking clamped > pan only is the robust part; issue-14 arm measured 0.735 vs 1.200 rad/rad,
    # old arm 1.387 vs 2.125)
    from pilotsim.case.load import load_case
    from pilotsim.vehicle import case_pilot, critical_gearing, heave_model, load_vehicle

    g_clamped, _ = critical_gearing(heave_model(load_vehicle("bo105")),
                                    case_pilot(load_case("collective_left_p50"), 50.0).sys)
    g_seated = float(read_stage(res, "bounce")["critical_gearing"])
    assert 0.1 < g_seated < g_clamped
    assert "| cyclic_pitch |" in md
