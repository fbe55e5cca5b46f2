"""pilotsim.numerics: the identities its fast paths rely on."""
from __future__ import annotations

import numpy as np
import pytest

from pilotsim.backend.exudyn_backend import ExudynSystem
from pilotsim.case.load import load_case
from pilotsim.model.assembly import build_from_case
from pilotsim.numerics import lambda_columns, lsq_multipliers, null_basis


@pytest.mark.parametrize("case", ["collective_left_p50", "cyclic_right_neutral_6body", "full_pilot_two_arms"])
def test_residual_is_affine_in_lambda_with_the_constraint_jacobian(case):
    """Exudyn's static residual is f(q) + C(q)^T lambda on every active row (away from the
    reference posture), so lsq_multipliers may use C^T instead of one residual per row."""
    s = ExudynSystem(build_from_case(load_case(case)))
    q = s.get_q() + 1e-3 * np.random.default_rng(1).standard_normal(s.n)
    B = lambda_columns(s, q)
    C = s.C(q)
    assert np.abs(B - C.T).max() <= 1e-12 * max(1.0, np.abs(C).max())
    lam, res = lsq_multipliers(s, q)
    f = s.residual(q)[0]
    # the least-squares residual is orthogonal to the constraint forces and equals the projection
    r = f + C.T @ lam[s.active_rows()]
    assert np.abs(C @ r).max() < 1e-8 * max(1.0, np.abs(f).max())
    assert res == pytest.approx(np.abs(r).max(), rel=1e-12)
    N = null_basis(C)
    assert np.abs(N.T @ r - N.T @ f).max() < 1e-9 * max(1.0, np.abs(f).max())
    with s.muscles_off():   # the pattern without the muscles (what stiffness_matrix uses)
        K0 = s._stiffness_fd(q, lam, 1e-7)
        K0_dense = s._stiffness_fd(q, lam, 1e-7, dense=True)
    assert np.abs(K0 - K0_dense).max() <= 1e-9 * np.abs(K0_dense).max()
    s.close_solver()


@pytest.mark.parametrize("case", ["collective_left_p50", "cyclic_right_neutral_6body", "full_pilot_two_arms"])
def test_grouped_finite_difference_stiffness_equals_column_by_column(case):
    """The coloured finite differences (groups of coordinates with disjoint residual supports)
    reproduce the one-column-at-a-time stiffness, muscles and reflex on, away from equilibrium."""
    s = ExudynSystem(build_from_case(load_case(case)))
    s.set_activations(np.full(len(s.muscle_items), 0.2))
    s.set_reflex(0.8, 0.08)
    q = s.get_q() + 1e-3 * np.random.default_rng(2).standard_normal(s.n)
    lam, _ = lsq_multipliers(s, q)
    K_dense = s._stiffness_fd(q, lam, 1e-7, dense=True)
    K = s._stiffness_fd(q, lam, 1e-7)
    if case == "full_pilot_two_arms":  # the spine chain: far fewer groups than coordinates
        assert len(s.fd_colours()) < s.n / 3
    scale = np.abs(K_dense).max()
    assert np.abs(K - K_dense).max() <= 1e-9 * scale
    # and the entries outside the structural pattern are zero in the dense one (the pattern is complete)
    mask = np.zeros((s.n, s.n), bool)
    for j, r in enumerate(s.coordinate_coupling()):
        mask[r, j] = True
    assert np.abs(K_dense[~mask]).max(initial=0.0) <= 1e-9 * scale
    with s.muscles_off():   # the pattern without the muscles (what stiffness_matrix uses)
        K0 = s._stiffness_fd(q, lam, 1e-7)
        K0_dense = s._stiffness_fd(q, lam, 1e-7, dense=True)
    assert np.abs(K0 - K0_dense).max() <= 1e-9 * np.abs(K0_dense).max()
    s.close_solver()


def test_softest_mode_names_the_eigenvalue_and_the_turning_body():
    """numerics.softest_mode (the static solver's stall message): the lowest eigenvalue of the
    reduced stiffness' symmetric part and the body whose Euler parameters that mode moves most."""
    from pilotsim.numerics import softest_mode

    rng = np.random.default_rng(3)
    N = np.linalg.qr(rng.standard_normal((14, 14)))[0]
    ltg = {"a": np.arange(7), "b": np.arange(7, 14)}
    mode = np.zeros(14)
    mode[[10, 11]] = [0.6, 0.8]               # Euler parameters of body b
    z = N.T @ mode
    Kr = 5.0 * np.eye(14) - 5.02 * np.outer(z, z)
    Kr = Kr + 0.3 * (np.triu(np.ones((14, 14)), 1) - np.tril(np.ones((14, 14)), -1))   # skew part ignored
    w, body = softest_mode(Kr, N, ltg)
    assert abs(w - (-0.02)) < 1e-12 and body == "b"
    w, body = softest_mode(np.eye(3) * 2.0, np.eye(3), {})
    assert w == 2.0 and body is None
