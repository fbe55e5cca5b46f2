"""Numerics shared by the stages: static equilibrium on a constraint manifold, null spaces,
least-squares multipliers, and a single-threaded BLAS context.

Below the stages and above nothing but numpy/scipy (and :mod:`pilotsim.errors`): the functions
take any object with the :class:`pilotsim.backend.exudyn_backend.ExudynSystem` interface
(``get_q``, ``forces``, ``residual``, ``C``, ``phi``, ``project``, ``stiffness_matrix``,
``active_rows``, ``nAE``, ``n``, ``solve_static``), so that this module never imports Exudyn.
Until 2026-12-17 they lived in :mod:`pilotsim.stages.fullpilot`, which
:mod:`pilotsim.stages.posture` imported back (an import circle).
"""
from __future__ import annotations

import time
from contextlib import contextmanager

import numpy as np
from scipy.linalg import qr, solve_triangular

from pilotsim.errors import SolveError

_BLAS_GET = ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads", "openblas_get_num_threads64_",
             "openblas_get_num_threads")


def _openblas_libs():
    import ctypes

    out = []
    try:
        paths = sorted({ln.split()[-1] for ln in open("/proc/self/maps") if "openblas" in ln.lower()})
    except OSError:  # not Linux
        return out
    for p in paths:
        try:
            lib = ctypes.CDLL(p)
        except OSError:
            continue
        for g in _BLAS_GET:
            if hasattr(lib, g):
                out.append((getattr(lib, g), getattr(lib, g.replace("get_", "set_"))))
                break
    return out


@contextmanager
def single_thread_blas():
    """OpenBLAS on 1 thread inside the block (restored after). On this 2-core machine, with other
    processes running, OpenBLAS's threads make a QR/SVD of the 146 x 280 constraint Jacobian
    ~400x slower (1.3 s instead of 3 ms). pilotsim sets OMP_NUM_THREADS=1 in the Exudyn backend
    only after numpy is imported, where it has no effect."""
    libs = _openblas_libs()
    old = [g() for g, _ in libs]
    for _, s in libs:
        s(1)
    try:
        yield
    finally:
        for (_, s), n in zip(libs, old):
            s(int(n))


def projected_residual(system, q) -> tuple[float, float]:
    """max |N^T f(q)| (static residual on the constraint manifold, lambda eliminated) [N] and the
    largest applied generalised force [N] for scale."""
    f = system.forces(q)
    N = null_basis(system.C(q))
    return float(np.abs(N.T @ f).max()), max(1.0, float(np.abs(f).max()))


def null_basis(C, tol=1e-10) -> np.ndarray:
    """Orthonormal null-space basis of C by a pivoted QR of C^T (the SVD of scipy's
    ``null_space`` takes ~0.6 s on this machine for the 266 x 280 constraint Jacobian, the QR
    15 ms)."""
    Q, R, _ = qr(C.T, mode="full", pivoting=True)
    d = np.abs(np.diag(R))
    r = int((d > tol * max(1.0, d.max())).sum()) if d.size else 0
    return Q[:, r:]


def lambda_columns(system, q) -> np.ndarray:
    """d r / d lambda of the static residual r(q, lambda) on the active constraint rows, by
    evaluating the residual once per row (r is affine in lambda). Exudyn's residual is
    f(q) + C_q(q)^T lambda, so this equals ``system.C(q).T`` (tests/test_numerics.py checks it on
    the shipped models); kept as the reference the fast path is tested against."""
    f, _ = system.residual(q)
    rows = system.active_rows()
    B = np.empty((system.n, len(rows)))
    for k, i in enumerate(rows):
        e = np.zeros(system.nAE)
        e[i] = 1.0
        B[:, k] = system.residual(q, lam=e)[0] - f
    return B


def lsq_multipliers(system, q) -> tuple[np.ndarray, float]:
    """Least-squares multipliers of the static residual r = f(q) + C(q)^T lambda on the active
    constraint rows, by QR of C^T; and the remaining residual [N] (cf.
    pilotsim.stages.wholebody.multipliers). Until 2026-12-17 d r/d lambda was built by one residual
    evaluation per constraint row (:func:`lambda_columns`): 186 evaluations for the two-arm pilot,
    7.4 of its 33 s operating point; one constraint Jacobian gives the same matrix."""
    f, _ = system.residual(q)
    rows = system.active_rows()
    B = system.C(q).T
    Q, R = qr(B, mode="economic")
    lam = np.zeros(system.nAE)
    lam[rows] = solve_triangular(R, -(Q.T @ f))
    return lam, float(np.abs(f + B @ lam[rows]).max())


def static_solve(system, *, tol_rel=1e-9, newton_steps=15, stage="full pilot static equilibrium",
                 use_exudyn=False, q0=None, backtrack=False):
    """Static equilibrium from the system's initial state with everything fixed (activations,
    reserves, reflex gains): Newton steps on the constraint manifold with the full stiffness
    (incl. the constraint-force stiffness d(C^T lambda)/dq). Exudyn's own static solver
    (``use_exudyn=True``, tried first) fails on the composed pilot after ~12 s (its Jacobian omits
    that stiffness, which the arm on the shoulder joint needs), so it is off by default.
    ``q0``: start there instead of the system's current state.
    ``backtrack``: halve a Newton step while it makes the residual more than twice larger (the
    pilot with 6-body limbs diverges with full steps from its second operating-point iteration;
    off by default, so the 4-body results are those of plain Newton steps).
    Returns (q, lambda, residual [N], info)."""
    t0 = time.perf_counter()
    q = system.get_q() if q0 is None else np.array(q0, float)
    info = {"exudyn_static": False}
    if use_exudyn:
        try:
            q, _ = system.solve_static(stage=stage)
            info["exudyn_static"] = True
        except SolveError as exc:
            info["exudyn_static_error"] = str(exc)[:200]
    scale = max(1.0, float(np.abs(system.forces(q)).max()))
    lam, res = lsq_multipliers(system, q)
    steps = 0
    for steps in range(1, newton_steps + 1):
        if res <= tol_rel * scale:
            steps -= 1
            break
        N = null_basis(system.C(q))
        K = system.stiffness_matrix(q, lam)
        r = system.residual(q, lam=lam)[0]
        dz = np.linalg.solve(N.T @ K @ N, N.T @ r)
        for _ in range(12 if backtrack else 1):
            q_new = system.project(q + N @ dz)
            lam_new, res_new = lsq_multipliers(system, q_new)
            if res_new < 2.0 * res:
                break
            dz = 0.5 * dz
        q, lam, res = q_new, lam_new, res_new
    if res > 1e-6 * scale:
        soft = ""
        if steps:   # the reduced stiffness of the last Newton step: say which mode defeats Newton
            w, body = softest_mode(N.T @ K @ N, N, getattr(system, "ltg", {}))
            soft = (f"; softest mode of the reduced stiffness: eigenvalue {w:.3g}"
                    f"{f', mostly body {body}' if body else ''}"
                    f"{' (indefinite: no stable equilibrium near here)' if w < 0 else ''}")
        raise SolveError(f"{stage}: static residual {res:.3e} N after {steps} Newton steps "
                         f"(largest force {scale:.1f} N){soft}")
    info.update(newton_steps=steps, residual_n=res, force_scale_n=scale, seconds=time.perf_counter() - t0)
    return q, lam, res, info


def softest_mode(Kr, N, ltg) -> tuple[float, str | None]:
    """Lowest eigenvalue of the symmetric part of a reduced stiffness ``Kr`` (null-space
    coordinates, basis ``N``) and the body whose coordinates (``ltg``: body -> coordinate indices,
    Euler parameters at 3:7) that mode turns most (None without bodies)."""
    w, V = np.linalg.eigh(0.5 * (Kr + Kr.T))
    dq = N @ V[:, 0]
    turn = {b: float(np.linalg.norm(dq[np.asarray(idx)[3:7]])) for b, idx in ltg.items() if len(idx) >= 7}
    return float(w[0]), (max(turn, key=turn.get) if turn else None)


