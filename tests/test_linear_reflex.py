"""Issue 14 items 4-5: one consistent muscle derivative in the linearisation (closed form, no
difference step, symmetric D, explicit activation-clip rule) and the reflex delay (exact
e^{-s tau} in frequency responses, Pade in state spaces, delayed reflex in the direct runs).

The tests check invariances and agreements only (no K values of today's muscle data)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pilotsim.backend.exudyn_backend import ExudynSystem, reflex_gain_factor
from pilotsim.case.load import load_case
from pilotsim.errors import ModelError
from pilotsim.model.muscle_law import f1, f2, f3, law_derivatives
from pilotsim.stages.direct import sine_run
from pilotsim.stages.impedance import equilibrium_multipliers
from pilotsim.stages.inverse import operating_point
from pilotsim.stages.linear import equivalent_impedance, frequency_response, linearize, state_space

DEFAULT = "cases/collective_left_p50.yaml"
LEVER = "cases/lever_antagonist.yaml"
LEVER_REFLEX = ["reflex.enabled=true", "reflex.kp=0.8", "reflex.kd=0.08"]


def _at(case, overrides=(), **kw):
    op = operating_point(load_case(case, overrides=list(overrides)), **kw)
    s = op.build()
    q = s.get_q()
    lam = equilibrium_multipliers(s, q)
    return op, s, q, lam


def _reduced(s, q, A):
    from scipy.linalg import null_space
    N = null_space(s.C(q), rcond=1e-10)
    return N.T @ A @ N


@pytest.fixture(scope="module")
def default_point():
    return _at(DEFAULT)


# ----------------------------------------------------------------------------- the law
def test_law_derivatives_match_finite_differences():
    x = np.linspace(0.6, 1.4, 9)
    v = np.linspace(-0.6, 0.6, 9)
    F1, F2, F3, dF1, dF2, dF3 = law_derivatives(x, v)
    h = 1e-6
    np.testing.assert_allclose(F1, f1(x), rtol=1e-14)
    np.testing.assert_allclose(F2, f2(v), rtol=1e-14)
    np.testing.assert_allclose(dF1, (f1(x + h) - f1(x - h)) / (2 * h), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(dF2, (f2(v + h) - f2(v - h)) / (2 * h), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(dF3, (f3(x + h) - f3(x - h)) / (2 * h), rtol=1e-6, atol=1e-9)


def test_reflex_gain_factor_rules():
    # -6e-6 / +5e-5: the micrometre offsets of the full pilot's equilibrium from its reflex
    # reference count as on the bound (BOUND_TOL 1e-4); 5e-4 is inside
    a = np.array([-0.1, -6e-6, 0.0, 1e-12, 5e-5, 5e-4, 0.3, 1.0, 1.2])
    np.testing.assert_array_equal(reflex_gain_factor(a, "half"), [0, 0.5, 0.5, 0.5, 0.5, 1, 1, 0.5, 0])
    np.testing.assert_array_equal(reflex_gain_factor(a, "stretch"), [0, 1, 1, 1, 1, 1, 1, 0, 0])
    np.testing.assert_array_equal(reflex_gain_factor(a, "zero"), [0, 0, 0, 0, 0, 1, 1, 0, 0])
    with pytest.raises(ValueError, match="half"):
        reflex_gain_factor(a, "mean")


# ----------------------------------------------------------------------------- analytic = numerical
@pytest.mark.parametrize("case, overrides, kw", [(LEVER, (), {}), (LEVER, LEVER_REFLEX, {}),
                                                 (DEFAULT, (), dict(kp=0.0, kd=0.0))])
def test_analytic_muscle_matrices_equal_differences_away_from_bounds(case, overrides, kw):
    """Where the law is smooth (no activation on a clip bound) the closed-form K and D equal the
    differences of Exudyn's residual (K: central, all coordinates; D: Exudyn's forward-difference
    Jacobian, reduced)."""
    op, s, q, lam = _at(case, overrides, **kw)
    a_pre = s.muscle_linear_parts(q)["a_pre"]
    assert kw or np.all((a_pre > 1e-6) & (a_pre < 1 - 1e-6))
    Ka, Kn = s.stiffness_matrix(q, lam), s.stiffness_matrix(q, lam, muscles="numerical")
    assert np.abs(Ka - Kn).max() < 1e-7 * np.abs(Kn).max()
    Da, Dn = _reduced(s, q, s.damping_matrix(q)), _reduced(s, q, s.damping_matrix(q, muscles="numerical"))
    assert np.abs(Da - Dn).max() < 1e-5 * np.abs(Dn).max()


@pytest.mark.parametrize("case, overrides", [(DEFAULT, ()), (LEVER, LEVER_REFLEX)])
def test_K_and_R_do_not_depend_on_the_difference_step(case, overrides):
    op, s, q, lam = _at(case, overrides)
    lm = linearize(s, q, lam)
    out = []
    for eps in (1e-5, 1e-6, 1e-7, 1e-8):
        p = s.linear_parts(q, lam, eps=eps)
        K = p["K_rest"] + p["K_i"] + p["K_r"]
        D = p["D_rest"] + p["D_i"] + p["D_r"]
        imp = equivalent_impedance(dataclasses.replace(lm, K=K, D=D, Kr=lm.N.T @ K @ lm.N, Dr=lm.N.T @ D @ lm.N))
        out.append((imp.K[0, 0], imp.R[0, 0]))
    out = np.array(out)
    np.testing.assert_allclose(out[:, 0], out[2, 0], rtol=1e-7)   # K: 1e-5 .. 1e-8
    np.testing.assert_allclose(out[:, 1], out[2, 1], rtol=1e-9)   # R: D has no step (K does, via the condensation)


def test_D_symmetric(default_point):
    op, s, q, lam = default_point
    lm = linearize(s, q, lam)
    for A in (lm.D, lm.Dr, lm.D_reflex):
        assert np.abs(A - A.T).max() <= 1e-10 * np.abs(A).max()


def test_bound_rule_half_is_between_zero_and_stretch(default_point):
    """The default case has muscles at a0 = 0 (static optimisation): their reflex gain follows
    the rule, by rule (not by the step's sign)."""
    op, s, q, lam = default_point
    g = s.muscle_linear_parts(q)["g"]
    assert np.any(g == 0.5)
    K = {r: equivalent_impedance(linearize(s, q, lam, bound_rule=r)).K[0, 0] for r in ("zero", "half", "stretch")}
    assert K["zero"] < K["half"] < K["stretch"]


# ----------------------------------------------------------------------------- delay: linear
@pytest.fixture(scope="module")
def lever_delayed():
    op, s, q, lam = _at(LEVER, LEVER_REFLEX + ["reflex.delay_s=0.025"])
    return op, s, q, lam, linearize(s, q, lam)


def test_delay_reaches_the_linear_model(lever_delayed):
    op, s, q, lam, lm = lever_delayed
    assert op.reflex_delay_s == s.reflex_delay_s == lm.delay_s == 0.025
    assert lm.has_delay
    lm0 = dataclasses.replace(lm, delay_s=0.0)
    f = np.array([1e-3, 2.0, 6.0])
    H, H0 = frequency_response(lm, f), frequency_response(lm0, f)
    assert abs(H[0] / H0[0] - 1) < 1e-3          # e^{-s tau} -> 1 as s -> 0
    assert abs(np.angle(H[1] / H0[1])) > math.radians(2)  # and matters at a few Hz
    imp, imp0 = equivalent_impedance(lm), equivalent_impedance(lm0)
    np.testing.assert_allclose(imp.K, imp0.K, rtol=1e-14)
    np.testing.assert_allclose(imp.J, imp0.J, rtol=1e-14)
    np.testing.assert_allclose(imp.R, imp0.R - 0.025 * imp.K_reflex, rtol=1e-12)
    Ke, Re = imp.effective([1e-4, 5.0])
    np.testing.assert_allclose(Ke[0], imp.K, rtol=1e-6)
    np.testing.assert_allclose(Re[0], imp.R, rtol=1e-4)


@pytest.mark.parametrize("order, tol", [(3, 0.02), (6, 1e-4)])
def test_state_space_pade_approximates_the_exact_delay(lever_delayed, order, tol):
    op, s, q, lam, lm = lever_delayed
    f = np.array([1.0, 3.0, 6.0, 8.0])
    H = frequency_response(lm, f)
    sys_ = state_space(lm, inputs=["z"], pade_order=order)
    Hs = np.array([sys_(2j * math.pi * fi)[0, 0] for fi in f])
    assert np.abs(Hs / H - 1).max() < tol
    assert sys_.nstates == 2 * lm.dof + order * (lm.dof + 1)


def test_state_space_without_delay_is_unchanged(default_point):
    op, s, q, lam = default_point
    lm = linearize(s, q, lam)
    assert not lm.has_delay
    sys_ = state_space(lm, inputs=["z"])
    assert sys_.nstates == 2 * lm.dof


# ----------------------------------------------------------------------------- delay: direct
def test_delay_shorter_than_the_step_is_refused():
    op, *_ = _at(LEVER, LEVER_REFLEX + ["reflex.delay_s=0.0005"])
    with pytest.raises(Exception, match="delay_s"):
        sine_run(op, "z", 2.0, 0.4, duration_s=3.0, settle_s=1.0, dt_s=1e-3)


def test_negative_delay_is_refused():
    with pytest.raises(Exception, match="delay_s"):
        load_case(LEVER, overrides=["reflex.delay_s=-0.01"])
    with pytest.raises(ModelError):
        ExudynSystem(operating_point(load_case(LEVER)).model, reflex_delay_s=-1.0)


@pytest.mark.parametrize("f", [2.0, 8.0])
def test_direct_matches_linear_with_delay_lever(lever_delayed, f):
    """Lever with reflex (kp 0.8, kd 0.08) and a 25 ms delay: the time-domain run with the
    delayed reflex and the exact-delay linear model agree (measured: 0.002 dB, 0.01 deg), while the
    delay itself moves the response by 1-3 dB / up to 9 deg."""
    op, s, q, lam, lm = lever_delayed
    r = sine_run(op, "z", f, 0.4, duration_s=6.0, settle_s=3.0, dt_s=1e-3)
    H = frequency_response(lm, [f])[0]
    H0 = frequency_response(dataclasses.replace(lm, delay_s=0.0), [f])[0]
    assert r.settled.all()
    assert abs(20 * math.log10(abs(r.H[0] / H))) < 0.1
    assert abs(math.degrees(np.angle(r.H[0] / H))) < 0.5
    assert abs(20 * math.log10(abs(H / H0))) > 0.5  # the check is not blind to the delay


def _least_damped_pole(lm):
    """Least damped oscillatory pole of the Pade state space below 20 Hz (the Pade states' own
    poles lie far above: 65-165 Hz for 10-25 ms)."""
    ev = np.linalg.eigvals(state_space(lm, inputs=["z"], pade_order=6).A)
    ev = ev[(ev.imag > 1e-6) & (np.abs(ev) < 2 * math.pi * 20.0)]
    return ev[np.argmax(ev.real)]


@pytest.mark.parametrize("tau", [0.006, 0.010])
def test_delayed_default_arm_stability_direct_matches_linear(tau):
    """Default arm, reflex on (kp 0.8, kd 0.08): the delayed reflex destabilises its 4.1 Hz mode
    (the lever mode, 2.97 Hz, stays damped). Pade (order 6) state space: least damped pole
    4.03 Hz / -0.24 1/s at 6 ms, 4.01 Hz / +0.87 1/s at 10 ms (boundary 6.9 ms; before the
    latissimus dorsi L0 correction of 2026-12-17: 4.08 / -0.57, 4.06 / +0.55, 8.0 ms), so with 10 ms
    there is no steady sine response to compare (the old 6 Hz sine check could not settle). The
    check is the pole itself: a step of 1e-4 in the baseline activation of the most active muscle
    (FDS, a0 0.25: no muscle crosses a clip bound at this amplitude), matrix-pencil fit of the
    lever angle over 1-6 s (pilotsim.stages.coupled.dominant_mode), against the linear pole with
    the co-simulation tolerances of tests/test_coupled.py (frequency 1 %, rate 0.2 1/s, sign right).
    Measured (before that correction): 4.051 Hz / +0.535 1/s at 10 ms; -0.547 1/s at 6 ms (frequency 2 % low there: the
    decaying 4.1 Hz and 3.0 Hz modes are closer in amplitude, so only the rate is compared)."""
    from pilotsim.stages.coupled import dominant_mode
    from pilotsim.stages.direct import ActivationRamp, ramp_run

    op, s, q, lam = _at(DEFAULT, [f"reflex.delay_s={tau}"])
    lm = linearize(s, q, lam)
    pole = _least_damped_pole(lm)
    # the delay only takes damping away (the reflex force lags): the undelayed pole is more damped
    assert _least_damped_pole(dataclasses.replace(lm, delay_s=0.0)).real < pole.real
    names = list(s.model.muscle_names)
    _, a0 = s.muscle_parameters()
    i = int(np.argmax(a0))
    assert 1e-3 < a0[i] < 1 - 1e-3
    h = ramp_run(op, [ActivationRamp(names[i], float(a0[i]), float(a0[i]) + 1e-4, 0.2, 0.21)], duration_s=6.0)
    md, _ = dominant_mode(h.t, h.lever_angle[:, 0], 1.0, 6.0)
    assert (md.sigma_per_s > 0) == (pole.real > 0)
    assert abs(md.sigma_per_s - pole.real) < 0.2
    if pole.real > 0:
        assert md.freq_hz == pytest.approx(abs(pole.imag) / (2 * math.pi), rel=0.01)
