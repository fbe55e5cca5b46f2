"""Seated whole-body response of a model without inceptor (issue 10 part 4).

Pipeline (pure functions on an :class:`~pilotsim.backend.exudyn_backend.ExudynSystem`):

1. :func:`static_equilibrium`: the model in gravity from its reference posture (springs unloaded)
   to the seated static equilibrium, by Exudyn's static solver, refined by Newton steps on the
   constraint manifold with the full stiffness (``ExudynSystem.stiffness_matrix`` includes the
   constraint-force stiffness); the multipliers are the least-squares solution of the static
   residual, which must vanish (checked).
2. :func:`linearize_seated`: M, D, K on the redundant coordinates (Euler parameters included)
   about the equilibrium, reduced to the null space N of the constraint Jacobian (the Euler
   parameter normalisation rows are part of it): Mr = N^T M N etc.
3. Seat acceleration input (d'Alembert, seat frame): a seat translation a along axis e loads every
   body with -m e a, i.e. f = -M r_e a, r_e the rigid translation of all coordinates. With
   x = N z the relative (seat-frame) motion: (Kr - w^2 Mr + i w Dr) Z = -N^T M r_e.
   Outputs (absolute accelerations = seat acceleration + relative acceleration):

   * seat-to-head transmissibility T_ij = (a_seat,i delta_ij + (-w^2) e_j^T N Z_i) / a_seat,i at
     the head CoM (input axis i, head axis j);
   * apparent mass AM_i = F_seat,i / a_seat,i = r_i^T M (r_i + (-w^2) N Z_i): the force the seat
     exerts on the body (Newton's law for the whole body; the seat element is the only connection
     to the base, so this equals the seat element's dynamic force; checked in tests).

   The gravity preload enters K through the equilibrium (geometric stiffness and constraint
   forces). Resonance = frequency of the largest |AM_z| / |T_zz| on the frequency grid, refined
   by a parabola through the three points around the maximum (log-frequency).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np
from scipy.linalg import null_space

from pilotsim.errors import SolveError

AXES = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}
DEFAULT_FREQS_HZ = np.geomspace(0.5, 20.0, 400)


def build_seated(model_name_or_model, *, gravity=(0.0, 0.0, -9.81), contacts=()):
    """ExudynSystem of a model (name or PilotModel) without inceptor and muscles, in gravity.
    ``contacts``: seat contacts to build from a model name ('backrest', 'belt'; ignored for a
    PilotModel, which already holds its elements)."""
    from pilotsim.backend.exudyn_backend import ExudynSystem
    from pilotsim.model.assembly import build_model

    model = (build_model(model_name_or_model, gravity=gravity, contacts=contacts)
             if isinstance(model_name_or_model, str) else model_name_or_model)
    return ExudynSystem(model, inceptor=False, muscles=False, gravity=True)


def multipliers(system, q) -> tuple[np.ndarray, float]:
    """Least-squares multipliers of the static residual at q and the remaining residual [N]."""
    f, _ = system.residual(q)
    lam0 = np.zeros(system.nAE)
    # the residual is affine in lambda: r(lam) = f + B lam
    B = np.array([system.residual(q, lam=e)[0] - f for e in np.eye(system.nAE)]).T
    lam = np.linalg.lstsq(B, -f, rcond=None)[0]
    del lam0
    return lam, float(np.abs(f + B @ lam).max())


def _rigid_translation(system, e) -> np.ndarray:
    r = np.zeros(system.n)
    for idx in system.ltg.values():
        r[idx[:3]] = e
    return r


def static_equilibrium(system, *, tol_n=1e-6, newton_steps=10):
    """Seated static equilibrium in gravity: (q, lambda, residual [N]).

    Exudyn's static solver first (its Jacobian omits the constraint-force stiffness, which only
    slows it down here because the springs carry the load), then Newton steps of the full
    projected residual with the complete stiffness, until the least-squares static residual is
    below ``tol_n`` times the largest applied force.
    """
    q, _ = system.solve_static(stage="seated static equilibrium")
    scale = max(1.0, float(np.abs(system.forces(q)).max()))
    lam, res = multipliers(system, q)
    for _ in range(newton_steps):
        if res <= tol_n * scale:
            break
        N = null_space(system.C(q))
        K = system.stiffness_matrix(q, lam)
        r = system.residual(q, lam=lam)[0]
        dz = np.linalg.solve(N.T @ K @ N, N.T @ r)
        q = q + N @ dz
        q = system.project(q, iters=10)
        lam, res = multipliers(system, q)
    if res > tol_n * scale:
        raise SolveError(f"seated static equilibrium: residual {res:.3e} N after Newton refinement "
                         f"(tolerance {tol_n * scale:.3e} N)")
    return q, lam, res


@dataclass
class SeatedLinear:
    """Linearisation of a seated model about its static equilibrium."""

    q: np.ndarray
    lam: np.ndarray
    M: np.ndarray
    K: np.ndarray
    D: np.ndarray
    N: np.ndarray
    Mr: np.ndarray
    Kr: np.ndarray
    Dr: np.ndarray
    r: dict                       # axis -> rigid seat translation of all coordinates
    head_rows: np.ndarray         # (3, n): head CoM position coordinates
    total_mass: float
    static_residual: float
    body_names: list = field(default_factory=list)

    @property
    def dof(self) -> int:
        return self.N.shape[1]


def linearize_seated(system, q, lam, *, head="head", static_residual=float("nan")) -> SeatedLinear:
    M = system.mass_matrix(q)
    D = system.damping_matrix(q)
    K = system.stiffness_matrix(q, lam)
    N = null_space(system.C(q), rcond=1e-10)
    r = {k: _rigid_translation(system, e) for k, e in AXES.items()}
    H = np.zeros((3, system.n))
    for k, i in enumerate(system.ltg[head][:3]):
        H[k, i] = 1.0
    total = float(r["z"] @ M @ r["z"])
    return SeatedLinear(q, lam, M, K, D, N, N.T @ M @ N, N.T @ K @ N, N.T @ D @ N, r, H, total,
                        static_residual, list(system.body_names))


def modes(lin: SeatedLinear) -> tuple[np.ndarray, np.ndarray]:
    """Damped modes: natural frequencies [Hz] (ascending) and damping ratios."""
    ev = np.linalg.eigvals(state_space(lin).A)
    ev = ev[ev.imag > 1e-9]
    wn = np.abs(ev)
    order = np.argsort(wn)
    return wn[order] / (2 * math.pi), (-ev.real / wn)[order]


def mode_directions(lin: SeatedLinear, body_rows=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Damped modes with their direction at the head CoM: natural frequencies [Hz] (ascending),
    damping ratios and (n_modes, 3) shares |u_x|, |u_y|, |u_z| of the head displacement in the mode
    shape (normalised to sum 1). ``body_rows``: (3, n) rows of another point instead of the head."""
    lam, V, _ = _eig(lin)
    d = lin.dof
    keep = lam.imag > 1e-9
    lam, V = lam[keep], V[:d, keep]
    H = lin.head_rows if body_rows is None else body_rows
    u = np.abs(H @ lin.N @ V).T  # (modes, 3)
    u = u / np.maximum(u.sum(axis=1, keepdims=True), 1e-300)
    wn = np.abs(lam)
    order = np.argsort(wn)
    return wn[order] / (2 * math.pi), (-lam.real / wn)[order], u[order]


def rocking_mode(lin: SeatedLinear, axis: str, *, share=0.6) -> tuple[float, float]:
    """(frequency [Hz], damping ratio) of the lowest damped mode whose head motion is mostly along
    ``axis`` ('x': fore-aft rocking, 'y': lateral rocking): share of that axis >= ``share``."""
    f, z, u = mode_directions(lin)
    k = "xyz".index(axis)
    for fi, zi, ui in zip(f, z, u):
        if ui[k] >= share:
            return float(fi), float(zi)
    raise SolveError(f"no damped mode with a head {axis} share >= {share}")


def undamped_frequencies(lin: SeatedLinear) -> np.ndarray:
    from scipy.linalg import eigh
    w2 = eigh(lin.Kr, lin.Mr, eigvals_only=True)
    return np.sqrt(np.maximum(w2, 0.0)) / (2 * math.pi)


def relative_response(lin: SeatedLinear, freqs_hz, axis: str, *, method: str = "modal") -> np.ndarray:
    """Z(w) (len(f), dof): reduced coordinates per unit seat acceleration along ``axis``.

    ``modal`` (default): diagonalise the first-order system once, Z = [I 0] V (i w - Lambda)^-1
    V^-1 [0; Mr^-1 f] (fast for many frequencies; falls back to ``direct`` when the eigenvector
    matrix is ill-conditioned); ``direct``: one complex solve of (Kr - w^2 Mr + i w Dr) per
    frequency."""
    f = -lin.N.T @ lin.M @ lin.r[axis]
    w = 2 * math.pi * np.asarray(freqs_hz, float)
    d = lin.dof
    if method == "modal":
        lam, V, Vinv = _eig(lin)
        if Vinv is not None:
            b = Vinv[:, d:] @ np.linalg.solve(lin.Mr, f)
            return (V[:d] @ (b[:, None] / (1j * w[None, :] - lam[:, None]))).T
    return np.array([np.linalg.solve(lin.Kr - wi ** 2 * lin.Mr + 1j * wi * lin.Dr, f) for wi in w])


def _eig(lin: SeatedLinear):
    cache = getattr(lin, "_eig_cache", None)
    if cache is None:
        d = lin.dof
        Minv = np.linalg.inv(lin.Mr)
        A = np.block([[np.zeros((d, d)), np.eye(d)], [-Minv @ lin.Kr, -Minv @ lin.Dr]])
        lam, V = np.linalg.eig(A)
        Vinv = np.linalg.inv(V) if np.linalg.cond(V) < 1e10 else None
        cache = (lam, V, Vinv)
        lin._eig_cache = cache
    return cache


def transmissibility(lin: SeatedLinear, freqs_hz, input_axis="z", head_axis="z") -> np.ndarray:
    """Head CoM acceleration (absolute, along ``head_axis``) / seat acceleration (``input_axis``)."""
    w = 2 * math.pi * np.asarray(freqs_hz, float)
    Z = relative_response(lin, freqs_hz, input_axis)
    j = "xyz".index(head_axis)
    rel = -(w ** 2) * (Z @ (lin.head_rows[j] @ lin.N))
    return (1.0 if input_axis == head_axis else 0.0) + rel


def apparent_mass(lin: SeatedLinear, freqs_hz, axis="z") -> np.ndarray:
    """Seat force on the body along ``axis`` / seat acceleration along ``axis`` [kg]."""
    w = 2 * math.pi * np.asarray(freqs_hz, float)
    Z = relative_response(lin, freqs_hz, axis)
    rM = lin.r[axis] @ lin.M
    return rM @ lin.r[axis] - (w ** 2) * (Z @ (rM @ lin.N))


def state_space(lin: SeatedLinear) -> ct.StateSpace:
    """Seat accelerations (x, z) -> head CoM absolute accelerations (x, z), seat forces (x, z)."""
    d = lin.dof
    Minv = np.linalg.inv(lin.Mr)
    A = np.block([[np.zeros((d, d)), np.eye(d)], [-Minv @ lin.Kr, -Minv @ lin.Dr]])
    ins = ["x", "z"]
    Bf = np.column_stack([-lin.N.T @ lin.M @ lin.r[a] for a in ins])
    B = np.vstack([np.zeros((d, 2)), Minv @ Bf])
    # relative acceleration of the reduced coordinates = rows d: of (A s + B u)
    Aacc, Bacc = A[d:], B[d:]
    rows, Drows = [], []
    for a in ins:  # head acceleration along a
        c = lin.head_rows["xyz".index(a)] @ lin.N
        rows.append(c @ Aacc)
        Drows.append(c @ Bacc + np.array([1.0 if a == b else 0.0 for b in ins]))
    for a in ins:  # seat force along a
        rM = lin.r[a] @ lin.M
        c = rM @ lin.N
        rows.append(c @ Aacc)
        Drows.append(c @ Bacc + np.array([rM @ lin.r[b] for b in ins]))
    return ct.ss(A, B, np.array(rows), np.array(Drows), inputs=["acc_seat_x", "acc_seat_z"],
                 outputs=["acc_head_x", "acc_head_z", "force_seat_x", "force_seat_z"])


def peak_frequency(freqs_hz, H) -> float:
    """Frequency of max |H|, refined by a parabola in log-frequency through the neighbours."""
    f = np.asarray(freqs_hz, float)
    a = np.abs(H)
    i = int(np.argmax(a))
    if 0 < i < len(f) - 1:
        x = np.log(f[i - 1:i + 2])
        c = np.polyfit(x, a[i - 1:i + 2], 2)
        if c[0] < 0:
            return float(np.exp(-c[1] / (2 * c[0])))
    return float(f[i])


@dataclass
class WholeBodyResponse:
    model: str
    freqs_hz: np.ndarray
    apparent_mass_z: np.ndarray
    apparent_mass_x: np.ndarray
    T_zz: np.ndarray   # vertical seat -> head vertical
    T_zx: np.ndarray   # vertical seat -> head fore-aft
    T_xx: np.ndarray   # fore-aft seat -> head fore-aft
    am_peak_hz: float
    tzz_peak_hz: float
    txx_peak_hz: float
    total_mass_kg: float
    static_seat_force_n: np.ndarray
    dof: int
    natural_hz: np.ndarray
    damping: np.ndarray
    static_residual_n: float
    linear: SeatedLinear | None = None
    contacts: tuple = ()                                 # seat contacts built ('backrest', 'belt')
    static_contact_forces_n: dict = field(default_factory=dict)  # 'pan' / 'backrest' / 'belt' -> F [N]


def seat_element_force(system, q, joint="seat_pan") -> np.ndarray:
    """Static force [N] that a base-to-body bushing exerts on its child body (model axes)."""
    j = next(j for j in system.model.joints if j.name == joint)
    if j.parent != "base" or j.type != "bushing":
        raise SolveError(f"{joint}: expected a bushing from the base")
    d = system.point(q, j.child, j.position) - j.position
    return -np.asarray(j.stiffness[:3]) * d


def base_elements(system) -> list:
    """The bushings from the base (seat pan, backrest, belt, ...) of a system's model."""
    return [j for j in system.model.joints if j.type == "bushing" and j.parent == "base"]


def base_element_forces(system, q) -> dict:
    """Static force [N] of every base-to-body bushing on its child (model axes): name -> F."""
    return {j.name: seat_element_force(system, q, j.name) for j in base_elements(system)}


def contact_forces(system, q) -> dict:
    """Static forces [N] summed by contact: 'pan' (untagged base bushings), 'backrest', 'belt'."""
    out = {}
    for j in base_elements(system):
        key = j.contact or "pan"
        out[key] = out.get(key, np.zeros(3)) + seat_element_force(system, q, j.name)
    return out


def element_point_jacobian(system, q, joint, *, h=1e-7) -> np.ndarray:
    """(3, n) Jacobian of a bushing's child point (central differences of ``system.point`` over the
    child's own coordinates; the other columns are zero)."""
    j = next(j for j in system.model.joints if j.name == joint)
    J = np.zeros((3, system.n))
    for k in system.ltg[j.child]:
        qp, qm = q.copy(), q.copy()
        qp[k] += h
        qm[k] -= h
        J[:, k] = (system.point(qp, j.child, j.position) - system.point(qm, j.child, j.position)) / (2 * h)
    return J


def element_dynamic_force(system, lin: "SeatedLinear", joint, freqs_hz, axis="z", *, J=None) -> np.ndarray:
    """(len(f), 3) dynamic force [N per m/s^2 of seat acceleration along ``axis``] of a base bushing
    on its child: -(K + i w C) delta, delta the relative displacement of its point (the base moves
    with the seat, so delta is the reduced response mapped through the point Jacobian)."""
    j = next(j for j in system.model.joints if j.name == joint)
    J = element_point_jacobian(system, lin.q, joint) if J is None else J
    w = 2 * math.pi * np.asarray(freqs_hz, float)
    Z = relative_response(lin, freqs_hz, axis)
    delta = (J @ lin.N @ Z.T).T  # (f, 3)
    k, c = np.asarray(j.stiffness[:3]), np.asarray(j.damping[:3])
    return -(k[None, :] + 1j * w[:, None] * c[None, :]) * delta


def seated_response(model_name_or_model, freqs_hz=DEFAULT_FREQS_HZ, *, seat_joint="seat_pan",
                    head="head", contacts=()) -> WholeBodyResponse:
    """Static equilibrium, linearisation and whole-body frequency responses of a seated model.

    ``contacts``: seat contacts to build for a model name (``('backrest',)``, ``('backrest',
    'belt')``). The apparent mass is the total force of the seat on the body (pan, backrest and
    belt together: Newton's law for the whole body)."""
    s = build_seated(model_name_or_model, contacts=contacts)
    q, lam, res = static_equilibrium(s)
    lin = linearize_seated(s, q, lam, head=head, static_residual=res)
    f = np.asarray(freqs_hz, float)
    am_z, am_x = apparent_mass(lin, f, "z"), apparent_mass(lin, f, "x")
    tzz, tzx = transmissibility(lin, f, "z", "z"), transmissibility(lin, f, "z", "x")
    txx = transmissibility(lin, f, "x", "x")
    fn, zeta = modes(lin)
    F = seat_element_force(s, q, seat_joint) if any(j.name == seat_joint for j in s.model.joints) else np.full(3, np.nan)
    name = model_name_or_model if isinstance(model_name_or_model, str) else s.model.name
    out = WholeBodyResponse(name, f, am_z, am_x, tzz, tzx, txx, peak_frequency(f, am_z), peak_frequency(f, tzz),
                            peak_frequency(f, txx), lin.total_mass, F, lin.dof, fn, zeta, res, lin,
                            tuple(sorted({j.contact for j in s.model.joints if getattr(j, "contact", None)})),
                            contact_forces(s, q))
    s.close_solver()
    return out


def seated_response_from_case(case_or_path, freqs_hz=DEFAULT_FREQS_HZ, **kw) -> WholeBodyResponse:
    """:func:`seated_response` of a case's model (placed, scaled by the case's pilot; the case's
    inceptor, if any, is not built: the torso holds nothing)."""
    from pilotsim.case.load import load_case
    from pilotsim.model.assembly import build_from_case

    case = load_case(str(case_or_path)) if not hasattr(case_or_path, "spec") else case_or_path
    model = build_from_case(case)
    model.inceptor = None
    return seated_response(model, freqs_hz, **kw)


def attachment_point_for_seated_position(torso_model: str, body: str, seated_position_m, *,
                                         gravity=(0.0, 0.0, -9.81)) -> np.ndarray:
    """The point of ``body`` (torso reference posture) that is at ``seated_position_m`` in the
    torso's own seated static equilibrium in gravity, without limbs (about 4 s): the placement
    rule of the shipped pilots. p_ref = c_ref + R_eq^T (p - c_eq)."""
    s = build_seated(str(torso_model), gravity=gravity)
    try:
        q, _, _ = static_equilibrium(s)
        c_eq, R_eq = s.pose(q, body)
        c_ref = np.asarray(s.com[body], float)
    finally:
        s.close_solver()
    return c_ref + np.asarray(R_eq).T @ (np.asarray(seated_position_m, float) - np.asarray(c_eq))
