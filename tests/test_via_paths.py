"""Muscle paths with via points in the Exudyn backend (issue 15.1): lengths, rates, moment arms
(-dl/dq) and the analytic linearisation (incl. the path-curvature terms) against finite
differences, the force Exudyn applies against -F b, and the linear model against a direct run on a
lever whose muscles run over via points (tests/cases/lever_via.yaml)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import null_space

from pilotsim.backend.exudyn_backend import ExudynSystem
from pilotsim.case.load import load_case
from pilotsim.model.assembly import build_from_case
from pilotsim.stages import direct
from pilotsim.stages.equilibrium import fixed_activation_point
from pilotsim.stages.linear import frequency_response, linearize

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
VIA_CASE = HERE / "cases" / "lever_via.yaml"


def with_via_points(model):
    """The model with two via points added to every muscle that spans two bodies: one fixed in the
    origin's body at 1/3 of the reference chord, one in the insertion's body at 2/3, both moved
    15 mm off the chord (a bent path; geometry for the tests only)."""
    out = []
    for m in model.muscles:
        (b0, p0), (b1, p1) = m.path[0], m.path[-1]
        d = p1 - p0
        n = np.cross(d, [0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 * np.linalg.norm(d) else np.cross(d, [1.0, 0.0, 0.0])
        n = 0.015 * n / np.linalg.norm(n)
        via = [(b0, p0 + d / 3 + n), (b1, p0 + 2 * d / 3 - n)]
        out.append(dataclasses.replace(m, path=[m.path[0], *via, m.path[-1]]))
    return dataclasses.replace(model, muscles=out)


@pytest.fixture(scope="module")
def arm():
    model = with_via_points(build_from_case(load_case(ROOT / "cases" / "collective_left_p50.yaml")))
    s = ExudynSystem(model, inceptor=False)
    rng = np.random.default_rng(15)
    q = s.project(s.get_q() + rng.normal(0.0, 0.03, s.n))   # off the reference posture, on the manifold
    qd = null_space(s.C(q)) @ rng.normal(0.0, 0.5, s.n - len(s.active_rows()))
    return s, q, qd


def test_lengths_rates_and_gradients_of_multi_point_paths(arm):
    s, q, qd = arm
    assert all(len(m.path) == 4 for m in s.model.muscles) and s.path_object is not None
    l, ld, B, bv, Hb = s.muscle_kinematics(q, qd, hessian=True)
    # two independent implementations of the length (normalised rotation matrices vs Exudyn's A(e))
    np.testing.assert_allclose(l, s.muscle_lengths(q), rtol=0, atol=1e-12)
    # B = dl/dq and db/dq by central differences over every coordinate
    h = 1e-6
    Bfd = np.zeros_like(B)
    Hfd = np.zeros_like(Hb)
    for j in range(s.n):
        e = np.zeros(s.n)
        e[j] = h
        Bfd[:, j] = (s.muscle_kinematics(q + e)[0] - s.muscle_kinematics(q - e)[0]) / (2 * h)
        Hfd[:, :, j] = (s.muscle_kinematics(q + e, jacobian=True)[3] - s.muscle_kinematics(q - e, jacobian=True)[3]) / (2 * h)
    np.testing.assert_allclose(B, Bfd, rtol=0, atol=1e-8)
    np.testing.assert_allclose(Hb, Hfd, rtol=0, atol=1e-6 * np.abs(Hb).max())
    # the lengthening rate of an admissible motion: b qd = B qd = d/dt l (central difference in time)
    np.testing.assert_allclose(ld, bv @ qd, atol=1e-13)
    lt = (s.muscle_lengths(s.project(q + h * qd)) - s.muscle_lengths(s.project(q - h * qd))) / (2 * h)
    np.testing.assert_allclose(ld, lt, rtol=0, atol=1e-7)


def test_force_exudyn_applies_is_tension_times_moment_arm(arm):
    """Generalised force of one muscle at a = 1 minus a = 0 (Exudyn's residual) equals
    -(F(a=1) - F(a=0)) b, and along each admissible motion N_k it is -dF dl/ds: moment arm = -dl/dq."""
    s, q, _ = arm
    nm = len(s.muscle_items)
    s.set_activations(np.zeros(nm))
    f0 = s.forces(q)
    l, _, _, bv = s.muscle_kinematics(q, jacobian=True)
    from pilotsim.model.muscle_law import muscle_force
    N = null_space(s.C(q))
    h = 1e-6
    dl_ds = np.array([(s.muscle_lengths(s.project(q + h * N[:, k])) - s.muscle_lengths(s.project(q - h * N[:, k])))
                      / (2 * h) for k in range(N.shape[1])]).T          # (nm, dof)
    F0 = np.array([m.F0 for m in s.model.muscles])
    for i in (0, nm // 2, nm - 1):
        a = np.zeros(nm)
        a[i] = 1.0
        s.set_activations(a)
        g = s.forces(q) - f0
        m = s.model.muscles[i]
        dF = muscle_force(l[i], 0.0, 1.0, F0[i], m.L0, m.V0) - muscle_force(l[i], 0.0, 0.0, F0[i], m.L0, m.V0)
        assert dF > 1.0
        np.testing.assert_allclose(g, -dF * bv[i], rtol=0, atol=1e-9 * dF)
        np.testing.assert_allclose(N.T @ g, -dF * dl_ds[i], rtol=0, atol=1e-6 * dF)
    s.set_activations(np.zeros(nm))


def test_analytic_muscle_stiffness_and_damping_match_finite_differences(arm):
    """K_i + K_r and D_i + D_r of muscle_linear_parts against central differences of Exudyn's
    generalised muscle forces (muscles on minus muscles off), with reflex gains acting and
    activations inside (0, 1). K is the tangent at rest (qd = 0, an operating point: at qd != 0
    the rate ldot = b(q) qd would add dF/dldot d(b qd)/dq); D is checked at a moving state."""
    s, q, qd = arm
    nm = len(s.muscle_items)
    s.set_activations(np.linspace(0.2, 0.6, nm))
    s.set_reflex(0.3, 0.05)
    qd = 0.05 * qd
    try:
        def fm(qq, vv):
            f = s.forces(qq, vv)
            with s.muscles_off():
                return f - s.forces(qq, vv)
        z = np.zeros(s.n)
        p = s.muscle_linear_parts(q, z)
        pd = s.muscle_linear_parts(q, qd)
        assert np.all(p["g"] == 1.0) and np.all(pd["g"] == 1.0)
        K, D = p["K_i"] + p["K_r"], pd["D_i"] + pd["D_r"]
        h = 1e-6
        Kfd, Dfd = np.zeros_like(K), np.zeros_like(D)
        for j in range(s.n):
            e = np.zeros(s.n)
            e[j] = h
            Kfd[:, j] = -(fm(q + e, z) - fm(q - e, z)) / (2 * h)
            Dfd[:, j] = -(fm(q, qd + e) - fm(q, qd - e)) / (2 * h)
        scale = np.abs(K).max()
        np.testing.assert_allclose(K, Kfd, rtol=0, atol=2e-6 * scale)
        np.testing.assert_allclose(D, Dfd, rtol=0, atol=2e-6 * np.abs(D).max())
        # the curvature term matters here (it is not a trivial check of B^T k B)
        assert np.abs(np.einsum("m,mnk->nk", p["F"], s.muscle_kinematics(q, hessian=True)[4])).max() > 1e-3 * scale
        # Exudyn's own Jacobian of the path object (its jacobian user function) is the same tangent
        sol, _ = s._solver()
        s.set_q(q, qd=z)
        sol.ComputeJacobianODE2RHS(s.mbs, scalarFactor_ODE2=-1.0, scalarFactor_ODE2_t=0.0, scalarFactor_ODE1=0.0)
        Kx = np.array(sol.GetSystemJacobian())[:s.n, :s.n]
        with s.muscles_off():
            sol.ComputeJacobianODE2RHS(s.mbs, scalarFactor_ODE2=-1.0, scalarFactor_ODE2_t=0.0, scalarFactor_ODE1=0.0)
            Kx0 = np.array(sol.GetSystemJacobian())[:s.n, :s.n]
        np.testing.assert_allclose(Kx - Kx0, K, rtol=0, atol=1e-6 * scale)
    finally:
        s.set_reflex(0.0, 0.0)
        s.set_activations(np.zeros(nm))


def test_linear_model_matches_direct_run_with_via_points():
    """3 Hz vertical, A = 0.4 m/s^2, 10 s at dt 1 ms on the via-point lever: amplitude within 1 %,
    phase within 1 deg of the linear model (as the two-point lever in test_direct.py)."""
    op = fixed_activation_point(load_case(VIA_CASE))
    s = op.build()
    assert s.path_object is not None
    q, lam = s.solve_static()
    lm = linearize(s, q, lam)
    r = direct.sine_run(op, "z", 3.0, 0.4, duration_s=10.0, settle_s=4.0, dt_s=1e-3)
    H_lin = frequency_response(lm, [3.0], input_axis="z")[0]
    assert r.settled.all()
    assert abs(abs(r.H[0]) / abs(H_lin) - 1) < 0.01
    assert abs(np.degrees(np.angle(r.H[0] / H_lin))) < 1.0
    # the run's muscle lengths are the path lengths (not the end-point chord)
    L = r.history.muscle_length if hasattr(r.history, "muscle_length") else None
    if L is not None:
        assert np.all(L > 0.39)


def test_symbolic_path_force_equals_python_function():
    """The direct runs' C++ symbolic path force (ExudynSystem._symbolic_path_function) is the
    Python force function (-sum F b, incl. the reflex and the activation clip) on the via-point
    lever, off the reference posture and moving; activations changed afterwards reach it."""
    s = ExudynSystem(build_from_case(load_case(VIA_CASE)), reflex_lengths=[0.39, 0.41])
    rng = np.random.default_rng(3)
    s.set_activations([0.2, 0.1])
    s.set_reflex(2.0, 0.2, 0.6, 0.5)
    sf = s._symbolic_path_function()
    assert sf is not None
    force_uf, _, _ = s._path_uf
    n = s._path_sym["n_loc"]
    for t in (0.2, 1.0):   # transient and steady reflex damping gain
        for _ in range(3):
            q, qd = rng.normal(0.0, 0.03, n), rng.normal(0.0, 0.8, n)
            # unit Euler parameters (the normalisation constraint; the symbolic function takes a
            # segment within the lever at its constant length)
            e = s._path_sym["paths"][0][-1][1][3:7] + q[3:7]
            q[3:7] = e / np.linalg.norm(e) - s._path_sym["paths"][0][-1][1][3:7]
            fp = np.asarray(force_uf(s.mbs, t, 0, q, qd))
            fs = np.asarray(sf.Evaluate(s.mbs, t, 0, list(q), list(qd)))
            assert np.abs(fp).max() > 1.0
            np.testing.assert_allclose(fs, fp, rtol=0, atol=1e-12 * np.abs(fp).max())
    s.set_activations([0.6, 0.0])
    s._sync_path_variables()
    fp = np.asarray(force_uf(s.mbs, 1.0, 0, q, qd))
    np.testing.assert_allclose(sf.Evaluate(s.mbs, 1.0, 0, list(q), list(qd)), fp, rtol=0,
                               atol=1e-12 * np.abs(fp).max())


def test_paths_on_several_bodies_keep_the_python_force(arm):
    # Exudyn 1.13.6 symbolic vectors longer than 7 crash: the arm's path object (4 bodies) stays Python
    s, _, _ = arm
    assert s._path_sym is None and s._symbolic_path_function() is None


def test_symbolic_and_python_path_forces_give_the_same_direct_run():
    """dt 5 ms, 4 s on the via-point lever: the symbolic and the Python path force give the same
    response (to the Newton tolerance) and the run reports which one it used."""
    op = fixed_activation_point(load_case(VIA_CASE))
    H = {}
    for mode in ("symbolic", "python"):
        r = direct.sine_run(op, "z", 3.0, 0.4, duration_s=4.0, settle_s=2.0, dt_s=5e-3,
                            solver={"path_forces": mode, "newton_rel_tol": 1e-8})
        assert r.history.solver_stats["path_forces"] == mode
        H[mode] = r.H[0]
    assert abs(H["symbolic"] / H["python"] - 1) < 1e-6


def test_the_exudyn_symbolic_vector_limit_behind_the_one_body_rule():
    # why paths on several bodies keep the Python force (docs/methods.md 5.2): Exudyn 1.13.6 aborts
    # on symbolic vectors of more than 7 entries (benchmarks/exudyn_symbolic_vector_crash.py). If
    # this fails with 8 entries working, a newer Exudyn lifted the limit and the n_loc <= 7 gate of
    # ExudynSystem._add_path_object can be revisited.
    import sys
    from importlib.metadata import version

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        from exudyn_symbolic_vector_crash import status
    finally:
        sys.path.pop(0)
    assert status(7, "index") == "ok" and status(7, "add") == "ok"
    if version("exudyn") != "1.13.6":
        pytest.skip(f"the limit was measured with Exudyn 1.13.6 (installed: {version('exudyn')})")
    assert status(8, "index").startswith("CRASH") and status(14, "add").startswith("CRASH")
