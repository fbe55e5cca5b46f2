"""Tests of the coupled pilot-vehicle loop with the case's musculoskeletal pilot
(pilotsim.vehicle.case_pilot, pilotsim.stages.coupled, pilotsim bounce --pilot case).

Tolerances (stated here, used below):
* linear closed loop in the time domain vs its eigenvalues: the matrix-pencil fit of a noise-free
  response must reproduce the critical-branch pole to 1e-6 relative (it is exact up to round-off);
* Exudyn co-simulation (nonlinear arm, explicit coupling, generalized-alpha with dt = 1 ms) vs the
  linear closed-loop eigenvalue at 0.9 and 1.1 G_crit: frequency within 1 %, growth/decay rate
  within 0.2 1/s, and the sign of the rate right (decays below, grows above the boundary).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.case.load import load_case
from pilotsim.stages.coupled import (CoupledExcitation, Perturbation, closed_loop_with_height,
                                     coupled_run, dominant_mode, linear_coupled_run,
                                     pilot_with_activation, vehicle_with_height)
from pilotsim.errors import CaseError
from pilotsim.vehicle import case_pilot, critical_gearing, heave_model, load_vehicle, stability

CASE = "cases/collective_left_p50.yaml"


@pytest.fixture(scope="module")
def vehicle():
    return heave_model(load_vehicle("bo105"))


@pytest.fixture(scope="module")
def pilot50():
    return case_pilot(load_case(CASE), 50.0)


@pytest.fixture(scope="module")
def pilot_act(pilot50):
    return pilot_with_activation(pilot50)


@pytest.fixture(scope="module")
def boundary(vehicle, pilot50):
    return critical_gearing(vehicle, pilot50.sys)


def critical_branch_pole(vehicle, pilot, gearing, f_crit):
    """Closed-loop pole nearest to j 2 pi f_crit (the pilot-coning mode)."""
    ev = np.linalg.eigvals(closed_loop_with_height(vehicle, pilot, gearing).A)
    return ev[np.argmin(np.abs(ev - 2j * math.pi * f_crit))]


# ------------------------------------------------------------------ the case pilot model
def test_case_pilot_is_stable_with_real_static_gain(pilot50):
    assert list(pilot50.sys.input_labels) == ["az_seat"]
    assert list(pilot50.sys.output_labels) == ["lever_rot"]
    assert pilot50.stable
    # a real, non-integrating static gain (the Mayo conversion has a zero at s = 0): an upward
    # seat acceleration makes the lever sag
    assert pilot50.static_gain < 0 and np.isfinite(pilot50.static_gain)
    assert pilot50.lever_length_m > 0


def test_activation_input_of_elbow_flexors_raises_lever(pilot50, pilot_act):
    import control as ct
    g = ct.dcgain(pilot_act)
    assert g[0, 0] == pytest.approx(pilot50.static_gain, rel=1e-10)  # same seat channel
    assert g[0, 1] > 0  # more biceps activation: grip up (lever axis -y, left arm)


def test_heave_only_with_case_pilot_not_destabilised(pilot50):
    veh = heave_model(load_vehicle("bo105"), coning=False)
    g_c, _ = critical_gearing(veh, pilot50.sys, g_max=100.0)
    assert g_c == math.inf
    for g in (0.5, 5.0, 50.0):
        r = stability(veh, pilot50.sys, g)
        assert r.stable and r.stable_nyquist


def test_boundary_with_coning_is_finite(boundary, vehicle, pilot50):
    g_c, f_c = boundary
    assert np.isfinite(g_c) and 0.1 < g_c < 100.0
    # between the pilot's lightly damped mode and the coning mode (8 Hz)
    assert 2.0 < f_c < 8.0
    assert stability(vehicle, pilot50.sys, 0.98 * g_c).stable
    assert not stability(vehicle, pilot50.sys, 1.02 * g_c).stable


# ------------------------------------------------------------------ linear loop, time domain
def test_vehicle_with_height_integrates_w(vehicle):
    import control as ct
    vz = vehicle_with_height(vehicle)
    t = np.linspace(0, 3, 3001)
    r = ct.forced_response(vz, T=t, U=0.01 * np.ones_like(t))
    z, w = r.outputs[0], r.outputs[1]
    assert z[-1] == pytest.approx(np.trapezoid(w, t), rel=1e-4)
    assert np.all(np.sort(np.linalg.eigvals(vz.A).real)[-1:] == 0.0)


@pytest.mark.parametrize("factor", [0.95, 1.05])
def test_linear_time_domain_agrees_with_eigenvalues(vehicle, pilot_act, boundary, factor):
    g_c, f_c = boundary
    g = factor * g_c
    pole = critical_branch_pole(vehicle, pilot_act, g, f_c)
    res = linear_coupled_run(vehicle, pilot_act, g, perturbation=Perturbation(amplitude=0.02))
    assert np.all(res.az_m_s2[res.t < 5.0] == 0.0)
    md, _ = dominant_mode(res.t, res.az_m_s2, 5.8, 9.0)
    assert md.pole == pytest.approx(pole, rel=1e-6)
    assert (md.sigma_per_s < 0) == (factor < 1)


def test_doublet_and_collective_perturbations():
    p = Perturbation(shape="doublet", t_start_s=5.0, duration_s=0.4, amplitude=0.1)
    t = np.linspace(4.9, 5.5, 601)
    u = p.d_activation(t)
    assert u.max() == pytest.approx(0.1, rel=1e-3) and u.min() == pytest.approx(-0.1, rel=1e-3)
    assert np.all(u[(t < 5.0) | (t > 5.4)] == 0.0)
    assert np.all(p.theta0_ext(t) == 0.0)
    q = Perturbation(target="collective", t_start_s=5.0, duration_s=0.3, rise_s=0.1, amplitude=0.01)
    assert q.theta0_ext(5.15) == pytest.approx(0.01) and q.theta0_ext(5.05) == pytest.approx(0.005)
    assert np.all(q.d_activation(t) == 0.0)
    with pytest.raises(CaseError, match="shape"):
        Perturbation(shape="step")
    with pytest.raises(CaseError, match="rise_s"):
        Perturbation(rise_s=1.0, duration_s=0.3)


# ------------------------------------------------------------------ co-simulation
REFLEX_CLIP_REASON = (
    "open (issue 14, measured): with the reflex on, the Exudyn co-simulation and the linear loop "
    "differ by 15 % of the peak heave acceleration (7-23 % over the loop signals at G = 0.3), the "
    "same at 1/4 of the amplitude (scale-invariant), while with the reflex off they agree to "
    "0.15-0.2 %: the cause is the activation clip of the reflex on the muscles with a0 = 0 (a "
    "half-wave rectifier). The linear model gives them half their gains, which is exact for a steady "
    "sine (describing function 1/2) but not for this transient pulse response, whose rectified "
    "|r| has low-frequency content; the loop at G = 1 (0.83 G_crit, closed-loop zeta 0.04) "
    "amplifies the difference. The old arm showed 2.6-3.0 %.")


@pytest.mark.parametrize("reflex", [
    pytest.param(True, marks=pytest.mark.xfail(strict=True, reason=REFLEX_CLIP_REASON)),
    False])
def test_cosimulation_matches_linear_loop_short_run(vehicle, reflex, pilot50):
    """Short Exudyn co-simulation (stable gearing, collective pulse): excitation called once per
    step with the step-start state; histories agree with the linear closed loop.

    Without the reflex the arm's force law is smooth (no activation clip), so the co-simulation
    and the linear loop differ only by terms of second order in the 2 mrad pulse and by the
    explicit coupling (one step of delay, 1 ms): measured 0.15-0.19 % of the peak for the loop
    signals, 0.8 % for w and 1.5 % for z (they integrate a nearly zero-mean acceleration pulse,
    which amplifies the same difference). Bounds: 2 % for the loop signals, 5 % for w and z.
    With the reflex on the check is the strict xfail of REFLEX_CLIP_REASON (bounds 2 %/5 % too)."""
    pilot = pilot50 if reflex else case_pilot(load_case(CASE, overrides=["reflex.enabled=false"]), 50.0)
    pilot_a = pilot_with_activation(pilot)
    pert = Perturbation(target="collective", t_start_s=0.6, duration_s=0.2, rise_s=0.05,
                        amplitude=0.002)
    ex = coupled_run(pilot, vehicle, 1.0, t_end=2.0, release_s=0.5, perturbation=pert)
    lin = linear_coupled_run(vehicle, pilot_a, 1.0, t_end=2.0, release_s=0.5, perturbation=pert)
    np.testing.assert_allclose(ex.t, lin.t, atol=1e-12)
    # the excitation read the lever in the state at the start of each step
    np.testing.assert_allclose(ex.lever_read_rad, ex.lever_rad[:-1], atol=1e-12)
    assert np.all(ex.az_m_s2[ex.t <= 0.5] == 0.0)  # vehicle held before release
    for k, tol in (("az_m_s2", 0.02), ("lever_rad", 0.02), ("theta0_rad", 0.02),
                   ("coning_rad", 0.02), ("w_m_s", 0.05), ("z_m", 0.05)):
        a, b = getattr(ex, k), getattr(lin, k)
        scale = np.abs(b).max()
        assert scale > 0
        assert np.abs(a - b).max() < tol * scale, k


def test_coupled_run_rejects_perturbation_before_release(vehicle, pilot50):
    with pytest.raises(CaseError, match="before the release"):
        coupled_run(pilot50, vehicle, 1.0, t_end=2.0, release_s=1.0,
                    perturbation=Perturbation(t_start_s=0.5))
    with pytest.raises(CaseError, match="unknown muscle"):
        coupled_run(pilot50, vehicle, 1.0, t_end=2.0, release_s=0.5,
                    perturbation=Perturbation(t_start_s=1.0, muscles=("Biceps",)))


def test_excitation_repeated_call_does_not_advance(vehicle):
    exc = CoupledExcitation(vehicle, 1.0, release_s=0.0)

    class _Sys:  # minimal stand-in: a fixed lever angle
        pass
    import pilotsim.stages.coupled as cpl
    orig = cpl.inceptor_angles_now
    cpl.inceptor_angles_now = lambda s: 0.01
    try:
        exc.attach(_Sys(), np.zeros(0))
        exc.trim = 0.0
        a1 = exc.value(0.001)
        a2 = exc.value(0.001)
        assert a1 == a2 and len(exc.rec) == 1
    finally:
        cpl.inceptor_angles_now = orig


@pytest.mark.slow
@pytest.mark.parametrize("factor", [0.9, 1.1])
def test_cosimulation_growth_rate_near_boundary(vehicle, pilot50, pilot_act, boundary, factor):
    """Exudyn co-simulation, release at 1 s, activation pulse of the elbow flexors at 5 s: the
    pilot-coning oscillation decays at 0.9 G_crit and grows at 1.1 G_crit at the rate and
    frequency of the linear closed-loop eigenvalue (module docstring tolerances)."""
    g_c, f_c = boundary
    g = factor * g_c
    pole = critical_branch_pole(vehicle, pilot_act, g, f_c)
    t_end, window = (10.0, (5.8, 9.0)) if factor < 1 else (7.0, (5.6, 7.0))
    ex = coupled_run(pilot50, vehicle, g, t_end=t_end, perturbation=Perturbation(amplitude=0.05))
    md, _ = dominant_mode(ex.t, ex.az_m_s2, *window)
    assert md.freq_hz == pytest.approx(abs(pole.imag) / (2 * math.pi), rel=0.01)
    assert abs(md.sigma_per_s - pole.real) < 0.2
    assert (md.sigma_per_s < 0) == (factor < 1)


# ------------------------------------------------------------------ CLI
def test_bounce_cli_pilot_case(tmp_path):
    from pilotsim.cli import main

    res = CliRunner().invoke(main, ["bounce", CASE, "--pilot", "case", "--gearing", "1,3",
                                    "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "pilot: case collective_left_p50 50%" in res.output
    assert "G = 1: STABLE" in res.output and "G = 3: UNSTABLE" in res.output
    assert "critical gearing G_crit" in res.output
    assert len(list(tmp_path.glob("*.png"))) == 2
    # intrinsic pilot at 50 % of a 10 %-strength arm: the arm alone is unstable -> one-line
    # SolveError, exit 3 (the full-strength intrinsic arm is stable since issue 14: K = 11.5 N m/rad)
    res = CliRunner().invoke(main, ["bounce", CASE, "--pilot", "case", "--intrinsic", "--set",
                                    "pilot.strength_scale=0.1", "--set", "activation.shoulder_reserve=true",
                                    "--out", str(tmp_path)])
    assert res.exit_code == 3 and "itself unstable" in res.output
    res = CliRunner().invoke(main, ["bounce", "--pilot", "mayo-meso", "--intrinsic",
                                    "--out", str(tmp_path)])
    assert res.exit_code == 2 and "--pilot case only" in res.output
