"""Pennestri 2007 muscle law: published curve values, symbolic (C++) vs Python, derivatives."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pilotsim.backend.exudyn_backend import ExudynSystem, matrix_to_quat
from pilotsim.case.load import load_case
from pilotsim.model.assembly import build_from_case
from pilotsim.model.muscle_law import d_force, f1, f2, f3, make_law_lean, muscle_force, reflex_activation


def test_curve_values():
    # f1(1) = exp(0.05^2 - 40 * 0.05^4), f2(0) = 1.6 - 1.6 e^-1, f3(1) = 1.3 atan(0.1 * 0.78^10)
    assert round(float(f1(1.0)), 3) == 1.002
    assert round(float(f2(0.0)), 3) == 1.011
    assert round(float(f3(1.0)), 3) == 0.011
    assert f1(0.95) == 1.0
    # removable singularity of f2 at v = 1: the floored value is the limit 1.6
    assert abs(float(f2(1.0)) - 1.6) < 1e-12


def test_lean_form_equals_the_law():
    # the symbolic user functions use make_law_lean (completed squares, one power); over the whole
    # range incl. the floored f2 near v = 1 and the steep passive f3 it is the published form
    law = make_law_lean(np, np_mode=True)
    x = np.linspace(0.3, 1.9, 321)[:, None]
    v = np.concatenate([np.linspace(-1.2, 1.5, 271), [0.995, 1.0, 1.005]])[None, :]
    for a in (0.0, 0.37, 1.0):
        ref = f1(x) * f2(v) * a + f3(x)
        np.testing.assert_allclose(law(x - 1.0, v, a), ref, rtol=1e-13, atol=1e-15)


@pytest.fixture
def reflex_gains():
    return 0.8, 0.08


def _lever_state(s, angle, rate):
    """q, qd of the lever rotated by ``angle`` about its hinge, turning at ``rate``."""
    inc = s.inceptor
    ax = inc.axes[0]
    dR = Rotation.from_rotvec(ax * angle).as_matrix()
    c0, R0 = s.model_frame["inceptor"]
    c = inc.pivot + dR @ (c0 - inc.pivot)
    ep = matrix_to_quat(dR @ R0)
    ref = s.ref["inceptor"]
    q = np.zeros(s.n)
    idx = s.ltg["inceptor"]
    q[idx[:3]] = c - ref[:3]
    q[idx[3:7]] = ep - ref[3:7]
    # velocity: v = w x (c - pivot); Euler-parameter rates ep_t = 1/2 G^T w (w in global axes)
    w = ax * rate
    e0, e1, e2, e3 = ep
    G = np.array([[-e1, e0, -e3, e2], [-e2, e3, e0, -e1], [-e3, -e2, e1, e0]])
    qd = np.zeros(s.n)
    qd[idx[:3]] = np.cross(w, c - inc.pivot)
    qd[idx[3:7]] = 0.5 * G.T @ w
    return q, qd


def test_symbolic_user_function_equals_python_reference(reflex_gains):
    case = load_case("cases/lever_antagonist.yaml")
    model = build_from_case(case)
    l_ref = [0.29, 0.31]  # reflex reference lengths off the current lengths: the Kp term acts
    ss = ExudynSystem(model, symbolic=True, reflex_lengths=l_ref)
    sp = ExudynSystem(model, symbolic=False, reflex_lengths=l_ref)
    a = [0.3, 0.15]
    ss.set_activations(a)
    sp.set_activations(a)
    ss.set_reflex(*reflex_gains)
    sp.set_reflex(*reflex_gains)
    q, qd = _lever_state(ss, 0.07, 1.5)
    fs, fp = ss.forces(q, qd), sp.forces(q, qd)
    # the muscles load the lever: a non-trivial comparison
    assert np.abs(fp).max() > 10.0
    np.testing.assert_allclose(fs, fp, rtol=0, atol=1e-12 * np.abs(fp).max())
    # and both are the numpy law on the current lengths and lengthening rates
    L = sp.muscle_lengths(q)
    h = 1e-7
    Ld = (sp.muscle_lengths(q + h * qd) - sp.muscle_lengths(q - h * qd)) / (2 * h)
    kp, kd = reflex_gains
    for i, m in enumerate(model.muscles):
        act = reflex_activation(a[i], L[i], Ld[i], l_ref[i], m.L0, m.V0, kp, kd)
        assert 0 < act < 1
        F = muscle_force(L[i], Ld[i], act, m.F0, m.L0, m.V0)
        assert F > 0


@pytest.mark.parametrize("l, ldot, a", [(0.30, 0.0, 0.2), (0.27, 0.3, 0.5), (0.34, -0.6, 0.05)])
def test_d_force_matches_finite_differences(l, ldot, a):
    F0, L0, V0, kp, kd, l_ref = 500.0, 0.30, 2.5, 0.8, 0.08, l

    def F(ll, vv, kp_, kd_):
        act = a + kp_ * (ll - l_ref) / L0 + kd_ * vv / V0
        return muscle_force(ll, vv, act, F0, L0, V0)

    h = 1e-6
    for kp_, kd_ in ((0.0, 0.0), (kp, kd)):
        # d_force takes the total activation at the state (baseline + reflex at (l, ldot))
        a_tot = a + kd_ * ldot / V0
        dFdl, dFdv = d_force(l, ldot, a_tot, F0, L0, V0, kp=kp_, kd=kd_)
        fd_l = (F(l + h, ldot, kp_, kd_) - F(l - h, ldot, kp_, kd_)) / (2 * h)
        fd_v = (F(l, ldot + h, kp_, kd_) - F(l, ldot - h, kp_, kd_)) / (2 * h)
        assert dFdl == pytest.approx(fd_l, rel=1e-5)
        assert dFdv == pytest.approx(fd_v, rel=1e-5)


def test_reflex_gains_belong_to_each_system():
    """Two systems in one process keep their own reflex gains (issue 18: the gains were
    process-global Exudyn variables); a case's reflex.scale scales one muscle's gains only."""
    from pilotsim.case.load import load_case as _load

    case = _load("cases/lever_antagonist.yaml")
    model = build_from_case(case)
    l_ref = [0.29, 0.31]
    a, b = (ExudynSystem(model, symbolic=True, reflex_lengths=l_ref) for _ in range(2))
    for s in (a, b):
        s.set_activations([0.3, 0.15])
    q, qd = _lever_state(a, 0.07, 1.5)
    a.set_reflex(0.0, 0.0)
    f_off = a.forces(q, qd)
    b.set_reflex(2.0, 0.2)
    # setting b's gains does not reach a's muscles
    np.testing.assert_array_equal(a.forces(q, qd), f_off)
    f_b = b.forces(q, qd)
    assert np.abs(f_b - f_off).max() > 1.0
    a.set_reflex(2.0, 0.2)
    np.testing.assert_allclose(a.forces(q, qd), f_b, rtol=0, atol=1e-9 * np.abs(f_b).max())
    # per-muscle scale from the case: the first muscle's reflex off
    name = model.muscles[0].name
    scaled = build_from_case(_load("cases/lever_antagonist.yaml", [f"reflex.scale.{name}=[0.0, 0.0]"]))
    assert scaled.muscles[0].reflex_scale == (0.0, 0.0) and scaled.muscles[1].reflex_scale == (1.0, 1.0)
    c = ExudynSystem(scaled, symbolic=True, reflex_lengths=l_ref)
    c.set_activations([0.3, 0.15])
    c.set_reflex(2.0, 0.2)
    np.testing.assert_array_equal(c.reflex.kp, [0.0, 2.0])
    Fa = a.muscle_linear_parts(q, qd)["F"]
    Fc = c.muscle_linear_parts(q, qd)["F"]
    Fo = ExudynSystem(model, symbolic=True, reflex_lengths=l_ref)
    Fo.set_activations([0.3, 0.15])
    F_off = Fo.muscle_linear_parts(q, qd)["F"]
    assert Fc[0] == pytest.approx(F_off[0], rel=1e-12) and Fc[1] == pytest.approx(Fa[1], rel=1e-12)
    assert abs(Fa[0] - F_off[0]) > 1.0


def test_law_values_equal_law_derivatives():
    # law_values (the history's forces, issue 15) is the value part of law_derivatives, bit for bit
    from pilotsim.model.muscle_law import law_derivatives, law_values

    x = np.linspace(0.3, 1.9, 161)[:, None]
    v = np.concatenate([np.linspace(-1.2, 1.5, 136), [0.995, 1.0, 1.005]])[None, :]
    for a, b in zip(law_values(x, v), law_derivatives(x, v)[:3]):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("case_name", ["lever_antagonist.yaml", "tests/cases/lever_thelen.yaml"])
def test_muscle_forces_of_some_rows_equal_the_full_rows(case_name):
    # _run evaluates the history's forces at its decimated rows only (issue 15): the same numbers
    from pathlib import Path

    from pilotsim.stages.direct import muscle_forces

    root = Path(__file__).resolve().parents[1]
    path = root / case_name if case_name.startswith("tests/") else root / "cases" / case_name
    muscles = build_from_case(load_case(path)).muscles
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 201)
    L = np.array([m.L0 for m in muscles]) * (1.0 + 0.05 * np.sin(2 * np.pi * 3.0 * t[:, None]
                                                                  + rng.uniform(0, 6, len(muscles))))
    act = rng.uniform(0.0, 1.0, L.shape)
    full = muscle_forces(muscles, t, L, act)
    assert np.isfinite(full).all() and np.abs(full).max() > 0.0
    for rows in (slice(None, None, 5), slice(3, None, 7), np.array([0, 17, 200])):
        assert np.array_equal(muscle_forces(muscles, t, L, act, rows=rows), full[rows])
