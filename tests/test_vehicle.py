"""Tests of pilotsim.vehicle: hover derivatives, heave/coning model, pilot-vehicle loop stability."""
from __future__ import annotations

import math
import warnings

import control as ct
import numpy as np
import pytest
from click.testing import CliRunner
from scipy.optimize import brentq

from pilotsim.errors import DataError, ModelError
from pilotsim.vehicle import (close_loop, coning_mode, critical_gearing, heave_model, hover_trim,
                              load_vehicle, loop_transfer, stability)

# Mayo 1989 coefficients as written in docs/methods.md section 7 (b1, a1, a0 = b0)
MAYO = {"mayo-meso": (4.02, 13.31, 555.4), "mayo-ecto": (5.19, 13.7, 452.3)}
ALPHA = (-0.05, -0.1)  # drift-compensation poles [rad/s]: the registry's default choice
L_REF = 0.35


def mayo_lever(name: str, lever_length_m: float) -> ct.TransferFunction:
    """Seat acceleration -> lever rotation, built here from docs/methods.md section 7:
    (1/L) (H - 1) / ((s - alpha1)(s - alpha2)), H - 1 = -s (s + a1 - b1) / (s^2 + a1 s + a0)."""
    b1, a1, a0 = MAYO[name]
    num = -np.array([1.0, a1 - b1, 0.0]) / lever_length_m
    den = np.polymul([1.0, a1, a0], np.polymul([1.0, -ALPHA[0]], [1.0, -ALPHA[1]]))
    return ct.tf(num, den)


@pytest.fixture(scope="module")
def bo105():
    return load_vehicle("bo105")


@pytest.fixture(scope="module")
def coning_model(bo105):
    return heave_model(bo105)


# ------------------------------------------------------------------ data and hover derivatives
def test_bo105_file_flags_and_derived(bo105):
    assert bo105.n_blades == 4 and bo105.radius_m == 4.91
    assert bo105.solidity == pytest.approx(4 * 0.27 / (math.pi * 4.91))
    assert bo105.solidity == pytest.approx(0.07, abs=5e-4)  # Padfield's s = 0.07
    # values not re-read from a source are flagged
    assert "lift_slope_per_rad" in bo105.unverified()
    assert "rotor_radius_m" not in bo105.unverified()
    for v in bo105.sources.values():
        assert v["source"].strip()


def test_hover_derivatives_hand_calculation(bo105):
    rho, r, om, m, g = 1.225, 4.91, 44.4, 2200.0, 9.80665
    a0, s = 6.113, 4 * 0.27 / (math.pi * 4.91)
    area, vt = math.pi * r**2, om * r
    ct_ = m * g / (rho * area * vt**2)
    lam0 = math.sqrt(ct_ / 2)
    t = hover_trim(bo105)
    assert t.ct == pytest.approx(ct_, rel=1e-12)
    assert t.lambda0 == pytest.approx(lam0, rel=1e-12)
    assert t.ct == pytest.approx(0.004893, rel=1e-3)

    # independent check: finite differences of the nonlinear blade-element/momentum thrust
    def thrust(theta, mu):
        f = lambda c: c - a0 * s / 2 * (theta / 3 - (mu + (-mu / 2 + math.sqrt(mu**2 / 4 + c / 2))) / 2)
        return brentq(f, 1e-6, 0.05, xtol=1e-16)

    theta_trim = brentq(lambda th: thrust(th, 0.0) - ct_, 0.05, 0.5, xtol=1e-15)
    h = 1e-5
    dct_dmu = (thrust(theta_trim, h) - thrust(theta_trim, -h)) / (2 * h)
    dct_dth = (thrust(theta_trim + h, 0) - thrust(theta_trim - h, 0)) / (2 * h)
    assert t.dct_dmu_z == pytest.approx(dct_dmu, rel=1e-5)
    assert t.dct_dtheta0 == pytest.approx(dct_dth, rel=1e-5)
    assert t.z_w_per_s == pytest.approx(rho * area * vt * dct_dmu / m, rel=1e-5)
    assert t.z_theta0_m_s2_rad == pytest.approx(-rho * area * vt**2 * dct_dth / m, rel=1e-5)
    assert t.z_w_per_s < 0 and t.z_theta0_m_s2_rad < 0
    assert t.lock_number == pytest.approx(rho * a0 * 0.27 * r**4 / 231.7, rel=1e-12)
    assert t.inflow_tau_s == pytest.approx(8 / (3 * math.pi) / (4 * lam0 * om), rel=1e-12)


def test_heave_only_pole_is_zw_and_sign(bo105):
    t = hover_trim(bo105)
    sys = heave_model(bo105, coning=False)
    assert sys.nstates == 1
    np.testing.assert_allclose(np.linalg.eigvals(sys.A), [t.z_w_per_s], rtol=1e-12)
    # z up: raising the collective accelerates upward with -Z_theta0 > 0 at once
    d = sys.D[sys.output_index["az_seat"], 0]
    assert d == pytest.approx(-t.z_theta0_m_s2_rad, rel=1e-12) and d > 0
    assert ct.dcgain(sys)[sys.output_index["w"], 0] == pytest.approx(
        t.z_theta0_m_s2_rad / t.z_w_per_s, rel=1e-10)


@pytest.mark.parametrize("kw", [dict(), dict(inflow="dynamic"), dict(servo_tau_s=0.05),
                                dict(coning=False, inflow="dynamic")])
def test_variants_keep_steady_climb_rate(bo105, kw):
    """Quasi-steady and dynamic inflow, coning and servo all give the same steady climb rate
    per unit collective (coning and inflow are fast modes, not changing the equilibrium)."""
    ref = ct.dcgain(heave_model(bo105, coning=False))[0, 0]
    sys = heave_model(bo105, **kw)
    assert list(sys.input_labels) == ["theta0"]
    assert list(sys.output_labels) == ["w", "az_seat", "coning"]
    assert ct.dcgain(sys)[0, 0] == pytest.approx(ref, rel=1e-9)
    assert np.all(np.linalg.eigvals(sys.A).real < 0)


def test_coning_mode_close_to_rigid_blade_estimate(bo105, coning_model):
    f, zeta = coning_mode(coning_model)
    nu, om, gam = bo105.flap_frequency_ratio, bo105.omega_rad_s, bo105.lock_number
    # isolated blade in vacuum-like frame: omega_n = nu Omega; aerodynamic damping below gamma/(16 nu)
    assert f == pytest.approx(nu * om / (2 * math.pi), rel=0.1)
    assert 0 < zeta < gam / (16 * nu)


def test_heave_model_rejects_bad_options(bo105):
    with pytest.raises(ModelError, match="inflow"):
        heave_model(bo105, inflow="pitt")
    with pytest.raises(ModelError, match="servo_tau_s"):
        heave_model(bo105, servo_tau_s=-1.0)


# ----------------------------------------------------------------------------- load_vehicle
def _write(tmp_path, text):
    p = tmp_path / "v.yaml"
    p.write_text(text)
    return p


def test_load_vehicle_errors(tmp_path):
    import yaml
    from pilotsim.vehicle.params import DATA_DIR
    raw = yaml.safe_load((DATA_DIR / "bo105.yaml").read_text())

    def dump(d):
        return _write(tmp_path, yaml.safe_dump(d))

    with pytest.raises(DataError, match="no such file"):
        load_vehicle(tmp_path / "missing.yaml")
    with pytest.raises(DataError, match="not valid YAML"):
        load_vehicle(_write(tmp_path, "parameters: [1, 2\n"))
    bad = yaml.safe_load(yaml.safe_dump(raw))
    bad["parameters"]["rotor_radius"] = bad["parameters"].pop("rotor_radius_m")
    with pytest.raises(DataError, match=r"parameters.rotor_radius: unknown key \(did you mean"):
        load_vehicle(dump(bad))
    bad = yaml.safe_load(yaml.safe_dump(raw))
    bad["parameters"]["mass_kg"]["value"] = "heavy"
    with pytest.raises(DataError, match=r"parameters.mass_kg.value: expected a positive number"):
        load_vehicle(dump(bad))
    bad = yaml.safe_load(yaml.safe_dump(raw))
    del bad["parameters"]["n_blades"]
    with pytest.raises(DataError, match="parameters.n_blades: missing"):
        load_vehicle(dump(bad))
    bad = yaml.safe_load(yaml.safe_dump(raw))
    bad["parameters"]["n_blades"]["value"] = 3.5
    with pytest.raises(DataError, match="expected an integer"):
        load_vehicle(dump(bad))
    assert load_vehicle(dump(raw)) == load_vehicle("bo105")
    with pytest.raises(DataError) as info:
        load_vehicle("nope")
    assert "\n" not in str(info.value) and "bo105" in str(info.value)


# ------------------------------------------------------------------------------- the loop
def test_close_loop_signals_and_open_loop_poles(coning_model):
    p = mayo_lever("mayo-meso", L_REF)
    cl0 = close_loop(coning_model, p, 0.0)
    assert list(cl0.input_labels) == ["theta0_ext"]
    assert {"az_seat", "lever_rot", "theta0", "w", "coning"} <= set(cl0.output_labels)
    expected = np.concatenate([np.linalg.eigvals(coning_model.A), np.roots(p.den[0][0])])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(cl0.A)),
                               np.sort_complex(expected), rtol=1e-8, atol=1e-10)
    # closed-loop characteristic polynomial = open-loop one times (1 + L): check at a point
    g, s0 = 0.7, 3.0 + 20.0j
    cl = close_loop(coning_model, p, g)
    lval = complex(loop_transfer(coning_model, p, g)(s0))
    char = lambda a: np.linalg.det(s0 * np.eye(a.shape[0]) - a)
    assert char(cl.A) / char(cl0.A) == pytest.approx(1 + lval, rel=1e-8)


def test_lever_length_option_equals_scaled_pilot(coning_model):
    b1, a1, a0 = MAYO["mayo-meso"]
    hand_disp = mayo_lever("mayo-meso", 1.0)  # metres of hand travel per m/s^2 (L = 1)
    a = stability(coning_model, hand_disp, 1.0, lever_length_m=L_REF)
    b = stability(coning_model, mayo_lever("mayo-meso", L_REF), 1.0)
    assert a.max_real_part == pytest.approx(b.max_real_part, rel=1e-10)


def test_pilot_model_validation(coning_model):
    frd = ct.frd([1.0, 1.0], [1.0, 2.0])
    with pytest.raises(ModelError, match="parametric"):
        close_loop(coning_model, frd, 1.0)
    with pytest.raises(ModelError, match="SISO"):
        close_loop(coning_model, ct.tf([[[1]], [[1]]], [[[1, 1]], [[1, 2]]]), 1.0)
    with pytest.raises(ModelError, match="theta0"):
        close_loop(ct.ss(-1, 1, 1, 0), mayo_lever("mayo-meso", L_REF), 1.0)


@pytest.mark.parametrize("pilot", sorted(MAYO))
def test_heave_only_loop_not_destabilised(bo105, pilot):
    """Heave only: L(s) = G |Z_theta0|/L * s^2 (s + a1 - b1) / ((s - Z_w)(s - alpha1)(s - alpha2)
    (s^2 + a1 s + a0)). Its phase is 180 deg only at w -> 0 and w -> inf, where |L| -> 0, so the
    curve never crosses the negative real axis and no gearing destabilises the loop; the two
    root-locus asymptotes (relative degree 2) are vertical at (Z_w + alpha1 + alpha2 - b1)/2 < 0."""
    veh = heave_model(bo105, coning=False)
    p = mayo_lever(pilot, L_REF)
    for g in np.logspace(-2, math.log10(30.0), 12):
        r = stability(veh, p, g)
        assert r.stable and r.stable_nyquist and r.encirclements_cw == 0
        assert not np.isfinite(r.gain_margin)  # no negative-real-axis crossing
    g_c, _ = critical_gearing(veh, p, g_max=30.0)
    assert g_c == math.inf
    b1, a1, a0 = MAYO[pilot]
    t = hover_trim(bo105)
    num = np.polymul([1.0, 0.0, 0.0], [1.0, a1 - b1]) * (-t.z_theta0_m_s2_rad / L_REF)
    den = np.polymul(np.polymul([1.0, -t.z_w_per_s], [1.0, -ALPHA[0]]),
                     np.polymul([1.0, -ALPHA[1]], [1.0, a1, a0]))
    lsys = loop_transfer(veh, p, 1.0)
    for s0 in (0.3j, 5.0 + 2j, 40j):
        assert complex(lsys(s0)) == pytest.approx(np.polyval(num, s0) / np.polyval(den, s0),
                                                  rel=1e-9)
    centroid = (-den[1] + num[1] / num[0]) / (len(den) - len(num))
    assert centroid == pytest.approx((t.z_w_per_s + sum(ALPHA) - b1) / 2, rel=1e-12)
    assert centroid < 0


@pytest.mark.parametrize("pilot", sorted(MAYO))
def test_critical_gearing_linear_in_lever_length(coning_model, pilot):
    g1, f1 = critical_gearing(coning_model, mayo_lever(pilot, L_REF))
    g2, f2 = critical_gearing(coning_model, mayo_lever(pilot, 2 * L_REF))
    assert np.isfinite(g1)
    assert g2 / g1 == pytest.approx(2.0, rel=1e-6)
    assert f2 == pytest.approx(f1, rel=1e-6)


@pytest.mark.parametrize("pilot", sorted(MAYO))
def test_eigenvalue_and_nyquist_agree_across_boundary(coning_model, pilot):
    p = mayo_lever(pilot, L_REF)
    g_c, f_c = critical_gearing(coning_model, p)
    below = stability(coning_model, p, 0.98 * g_c)
    above = stability(coning_model, p, 1.02 * g_c)
    assert below.stable and below.stable_nyquist and below.encirclements_cw == 0
    assert not above.stable and not above.stable_nyquist and above.encirclements_cw == 2
    assert below.gain_margin == pytest.approx(1 / 0.98, rel=1e-6)
    assert above.gain_margin == pytest.approx(1 / 1.02, rel=1e-6)
    assert below.critical_frequency_hz == pytest.approx(f_c, rel=1e-6)
    # at the boundary, a closed-loop pair sits on the imaginary axis at f_crit
    poles = np.linalg.eigvals(close_loop(coning_model, p, g_c).A)
    k = np.argmax(poles.real)
    assert abs(poles[k].real) < 1e-6 * abs(poles[k])
    assert abs(poles[k].imag) / (2 * np.pi) == pytest.approx(f_c, rel=1e-6)
    # python-control's own count agrees with ours
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for r in (below, above):
            resp = ct.nyquist_response(loop_transfer(coning_model, p, r.gearing),
                                       warn_encirclements=False, warn_nyquist=False)
            assert resp.count == r.encirclements_cw


def test_dynamic_inflow_changes_boundary(bo105):
    p = mayo_lever("mayo-meso", L_REF)
    g_qs, _ = critical_gearing(heave_model(bo105), p)
    g_dyn, _ = critical_gearing(heave_model(bo105, inflow="dynamic"), p)
    assert np.isfinite(g_dyn) and g_dyn != pytest.approx(g_qs, rel=1e-3)


def test_registry_pilot_matches_methods_formula():
    refs = pytest.importorskip("pilotsim.references")
    p_reg = refs.to_lever_rotation(refs.load_reference("mayo-meso"), lever_length_m=L_REF)
    p_loc = mayo_lever("mayo-meso", L_REF)
    for f in (0.5, 3.75, 6.0):
        s0 = 2j * math.pi * f
        assert complex(p_reg(s0)) == pytest.approx(complex(p_loc(s0)), rel=1e-9)


def test_bounce_cli(tmp_path):
    pytest.importorskip("pilotsim.references")
    from pilotsim.cli import main

    res = CliRunner().invoke(main, ["bounce", "--gearing", "0.5,3", "--pilot", "mayo-meso",
                                    "--lever-length", "0.35", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "G = 0.5: STABLE" in res.output and "G = 3: UNSTABLE" in res.output
    assert "critical gearing G_crit" in res.output
    assert sorted(p.suffix for p in tmp_path.iterdir()) == [".png", ".png"]
    res = CliRunner().invoke(main, ["bounce", "--pilot", "case", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "no CASE given" in res.output
    res = CliRunner().invoke(main, ["bounce", "--gearing", "a,b", "--out", str(tmp_path)])
    assert res.exit_code == 2
