"""Comparison metrics, experimental tables and Bode figures."""
import math

import control as ct
import numpy as np
import pytest

from pilotsim.errors import DataError
from pilotsim.references import load_reference, to_lever_rotation
from pilotsim.stages.compare import compare_frf, compare_table
from pilotsim.viz.plots import bode_figure

F = np.linspace(0.5, 10.0, 200)
G = ct.tf([5.19, 452.3], [1.0, 13.7, 452.3])  # a known second-order system


def resp(sys, f=F):
    return np.asarray(sys(2j * np.pi * f), dtype=complex)


def test_identical_curves_give_zero_error():
    res = compare_frf(F, resp(G), {"same": G, "same_tab": (F, resp(G))}, band=(1, 8), basis="acceleration")
    for r in res.refs.values():
        assert r.rms_db_error == pytest.approx(0.0, abs=1e-12)
        assert r.mean_phase_error_deg == pytest.approx(0.0, abs=1e-10)
        assert r.peak_ratio == pytest.approx(1.0, rel=1e-4)  # grids differ for the LTI
        assert r.freq_hz.min() >= 1 and r.freq_hz.max() <= 8


def test_gain_of_two_is_6_02_db():
    res = compare_frf(F, 2 * resp(G), {"ref": G})
    r = res.refs["ref"]
    assert r.rms_db_error == pytest.approx(20 * math.log10(2), rel=1e-9)  # 6.0206 dB
    assert r.mean_phase_error_deg == pytest.approx(0.0, abs=1e-9)
    # model peak on F, reference (LTI) peak on a dense grid, both refined by a parabola
    assert r.peak_ratio == pytest.approx(2.0, rel=1e-4)
    np.testing.assert_allclose(r.mag_db_error, 20 * math.log10(2))


def test_phase_error_is_wrapped():
    shift = np.exp(1j * np.deg2rad(350.0))  # +350 deg == -10 deg
    res = compare_frf(F, resp(G) * shift, {"ref": (F, resp(G))})
    assert res.refs["ref"].mean_phase_error_deg == pytest.approx(-10.0, abs=1e-9)
    assert res.refs["ref"].rms_db_error == pytest.approx(0.0, abs=1e-9)


def test_tabulated_reference_on_other_grid_is_interpolated():
    f_coarse = np.geomspace(0.8, 9.0, 60)
    frd = ct.frd(resp(G, f_coarse), 2 * np.pi * f_coarse)
    res = compare_frf(F, resp(G), {"tab": (f_coarse, resp(G, f_coarse)), "frd": frd}, basis="acceleration")
    for r in res.refs.values():
        assert r.rms_db_error < 0.05 and abs(r.mean_phase_error_deg) < 0.5


def test_second_order_fit_of_each_curve():
    res = compare_frf(F, resp(G), {"G": G}, basis="acceleration")
    fn, zeta = math.sqrt(452.3) / (2 * math.pi), 13.7 / (2 * math.sqrt(452.3))
    for m in (res.model, res.refs["G"].ref):
        assert m.fit.f_n_hz == pytest.approx(fn, rel=1e-6)
        assert m.fit.zeta == pytest.approx(zeta, rel=1e-6)
    row = res.rows()[0]
    assert row["f_n_hz_ref"] == pytest.approx(fn, rel=1e-6) and row["reference"] == "G"
    assert "G" in res.format()


def test_mayo_lever_rotation_fit_per_velocity_gives_body_mode():
    # per seat velocity the converted Mayo model is (b1 s + b0)/(s^2 + a1 s + a0) up to the alpha poles
    lever = to_lever_rotation(load_reference("mayo-meso"), 0.35)
    res = compare_frf(F, lever, {"mayo-meso": lever}, band=(1, 8))
    fit = res.refs["mayo-meso"].ref.fit
    assert fit.f_n_hz == pytest.approx(math.sqrt(555.4) / (2 * math.pi), rel=0.01)
    assert fit.zeta == pytest.approx(13.31 / (2 * math.sqrt(555.4)), rel=0.02)


def test_compare_frf_errors():
    with pytest.raises(DataError, match="band"):
        compare_frf(F, resp(G), {"G": G}, band=(8, 1))
    with pytest.raises(DataError, match="no model point"):
        compare_frf(F, resp(G), {"far": (np.array([20.0, 30.0]), np.array([1.0, 1.0]))})
    with pytest.raises(DataError, match="reference 'bad'"):
        compare_frf(F, resp(G), {"bad": 3.0})


def test_compare_table():
    exp = [{"position_pct": 10, "f_hz": 3.0, "zeta": 0.30}, {"position_pct": 90, "f_hz": 4.0, "zeta": 0.2}]
    mod = [{"position_pct": 10, "f_hz": 3.3, "zeta": 0.25}, {"position_pct": 50, "f_hz": 3.5, "zeta": 0.3}]
    tab = compare_table(exp, mod)
    rows = {r["position_pct"]: r for r in tab.rows}
    assert rows[10]["f_error_pct"] == pytest.approx(10.0)
    assert rows[10]["zeta_error"] == pytest.approx(-0.05)
    assert rows[50]["f_exp_hz"] is None and rows[90]["f_model_hz"] is None
    assert [r["position_pct"] for r in tab.rows] == [10, 50, 90]
    assert "10" in tab.format()
    with pytest.raises(DataError, match=r"experimental\[0\]\.zeta"):
        compare_table([{"position_pct": 10, "f_hz": 3.0}], mod)


def test_bode_figure_writes_png_and_svg(tmp_path):
    lever = to_lever_rotation(load_reference("mayo-ecto"), 0.35)
    png, svg = bode_figure(F, {"mayo-ecto": lever, "tab": resp(lever), "pair": (F[::2], resp(lever, F[::2]))},
                           tmp_path / "fig" / "bode.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = svg.read_text()
    assert "<svg" in text
    png2, _ = bode_figure(F, {"G": G}, tmp_path / "db.svg", units="dB")
    assert png2.suffix == ".png" and png2.stat().st_size > 0
