"""Postural control of the seated torso: head orientation and C1 alignment (docs/methods.md 2).

docs/methods.md section 2 poses the full pilot's posture as an inverse kinetostatic problem: the hand
targets, a head-orientation constraint and a C1-alignment constraint, with the spine's elastic
elements in the potential that is minimised. In a seated body those posture constraints have
no ground to react on: the only thing that can hold the head level and the trunk upright is the
trunk and neck muscles' tone. This stage therefore meets the posture targets with **constant
postural torques at the intervertebral levels** (internal torque pairs, the same mechanism as
the arm's reserve torques), and the posture is the static equilibrium under them:

    N^T ( f(q) + B(q) tau ) = 0        equilibrium on the constraint manifold (spine springs,
                                       buttocks/seat, gravity, arms, inceptors: all in f)
    P(q) = 0                           posture targets (below)
    min 1/2 |tau|^2                    the minimum-norm set of postural torques

The first two lines are the stationarity conditions of docs/methods.md's potential (spine elastic
energy, gravity) with the posture constraints; the multipliers of P are produced by the internal
torques instead of an (impossible) external reaction, which is why tau, not a constraint
force, appears. With ``levels`` torques of 3 components each and 5 (or fewer) targets the torques
are under-determined; the minimum Euclidean norm (N m, seat axes) picks one set. This choice is
ours, not the science brief's (which does not say how the posture is held; docs/methods.md 2), and is documented as such.

Targets (case ``posture:``, :class:`pilotsim.case.schema.PostureSpec`):

* **head orientation**: the head's rotation (rotation vector R_head R_target^T, 3 equations)
  equals a target relative to the reference posture; [0, 0, 0] = eyes level and looking straight
  ahead as in the model's reference posture;
* **C1 alignment**: the fore-aft and lateral position of the atlas (C1 centre of mass) relative
  to the pelvis equals its reference-posture value (2 equations): the neck column stays over the
  pelvis, i.e. the trunk does not lean or slump.

Solution: a Newton / minimum-norm iteration. At (q, tau) the stiffness K (full finite-difference
stiffness of the residual, including the constraint-force terms) and B (generalised force per
unit postural torque, exact because f is affine in tau) give dz = Kr^-1 (E + N^T B dtau) for the
null-space step and P + Pz dz = 0 for the targets; the new torques are the minimum-norm solution
of the resulting 5 x n_tau linear system. The loop ends when the static residual is below
``tol_rel`` of the largest force and the targets are met to ``tol_target``.

The torques stay constant in direct runs and linearisations (no postural feedback beyond the
FLAGGED intervertebral rotational stiffness, which stands for the muscle tone's stiffness).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pilotsim.errors import CaseError, SolveError

LEVEL_PREFIX = "iv_"
#: largest accepted static residual, relative to the largest applied force (as in
#: :func:`pilotsim.numerics.static_solve`); the iteration aims at ``tol_rel`` but stops
#: below this when it stalls
ACCEPT_REL = 1e-6
HEAD, ATLAS, PELVIS = "head", "C1", "pelvis"


def postural_levels(model, which: str = "all") -> list[str]:
    """Reserve keys ``'parent>child'`` of the intervertebral levels (the model's ``iv_*`` joints):
    ``all``, ``cervical`` (HEAD-C1 ... C7-T1) or ``thoracolumbar`` (T1-T2 ... L5-S1)."""
    keys = []
    for j in model.joints:
        if not j.name.startswith(LEVEL_PREFIX):
            continue
        cervical = j.child == HEAD or j.child.startswith("C")
        if which == "all" or (which == "cervical") == cervical:
            keys.append(f"{j.parent}>{j.child}")
    if not keys:
        raise CaseError(f"posture: the model '{model.name}' has no intervertebral levels ({LEVEL_PREFIX}* "
                        f"joints); postural control needs the torso/spine model")
    return keys


@dataclass
class PostureTargets:
    head_R: np.ndarray | None          # target head orientation (seat axes), None = free
    c1_offset: np.ndarray | None       # target (C1 - pelvis) CoM offset, x and y [m], None = free

    @classmethod
    def from_spec(cls, spec, model) -> "PostureTargets":
        names = set(model.body_names) if hasattr(model, "body_names") else {b.name for b in model.bodies}
        missing = {HEAD, ATLAS, PELVIS} - names
        if missing:
            raise CaseError(f"posture: the model '{model.name}' has no bod(y/ies) {sorted(missing)}; postural "
                            f"control needs the torso/spine model")
        head_R = None
        if spec.head_rotation_deg is not None:
            head_R = Rotation.from_rotvec(np.radians(spec.head_rotation_deg)).as_matrix()
        c1 = None
        if spec.c1_alignment:
            c1 = (np.asarray(model.body(ATLAS).com, float) - np.asarray(model.body(PELVIS).com, float))[:2]
        return cls(head_R, c1)

    @property
    def size(self) -> int:
        return (3 if self.head_R is not None else 0) + (2 if self.c1_offset is not None else 0)

    def residual(self, system, q) -> np.ndarray:
        out = []
        if self.head_R is not None:
            _, R = system.pose(q, HEAD)
            out.append(Rotation.from_matrix(R @ self.head_R.T).as_rotvec())
        if self.c1_offset is not None:
            c1, _ = system.pose(q, ATLAS)
            cp, _ = system.pose(q, PELVIS)
            out.append((c1 - cp)[:2] - self.c1_offset)
        return np.concatenate(out) if out else np.zeros(0)

    def jacobian(self, system, q, h=1e-7) -> np.ndarray:
        cols = np.concatenate([system.ltg[b] for b in (HEAD, ATLAS, PELVIS)])
        J = np.zeros((self.size, system.n))
        for j in cols:
            qp, qm = q.copy(), q.copy()
            qp[j] += h
            qm[j] -= h
            J[:, j] = (self.residual(system, qp) - self.residual(system, qm)) / (2 * h)
        return J


def torque_matrix(system, q, keys, tau: dict) -> np.ndarray:
    """B: generalised force per unit postural torque (columns: key x [x, y, z], seat axes). f is
    affine in the constant torques, so one-sided differences of unit size are exact."""
    for k in keys:
        system.set_reserve(k, np.zeros(3))
    f0 = system.forces(q)
    B = np.empty((system.n, 3 * len(keys)))
    for i, k in enumerate(keys):
        for a in range(3):
            e = np.zeros(3)
            e[a] = 1.0
            system.set_reserve(k, e)
            B[:, 3 * i + a] = system.forces(q) - f0
        system.set_reserve(k, np.zeros(3))
    for k in keys:
        system.set_reserve(k, tau[k])
    return B


@dataclass
class PostureSolution:
    q: np.ndarray
    lam: np.ndarray
    torques: dict                     # 'parent>child' -> constant torque on the child [N m], seat axes
    static_residual_n: float
    force_scale_n: float
    target_residual: float            # max |P| [rad or m]
    iterations: int
    seconds: float
    stalled: bool = False             # stopped on a stalled residual below ACCEPT_REL (not tol_rel)

    @property
    def torque_norms(self) -> dict:
        return {k: float(np.linalg.norm(v)) for k, v in self.torques.items()}


def _max_abs(x) -> float:
    return float(np.abs(x).max()) if np.size(x) else 0.0


def solve(system, targets: PostureTargets, keys: list[str], *, q0=None, tau0: dict | None = None,
          tol_rel=1e-9, tol_target=1e-9, max_iter=25, stage="postural control") -> PostureSolution:
    """Static equilibrium of ``system`` with the posture ``targets`` met by minimum-norm postural
    torques on ``keys`` (the system must have been built with these keys in ``reserve_bodies``).
    Everything else (activations, arm reserves, reflex gains) stays as set in the system."""
    from pilotsim.numerics import lsq_multipliers, null_basis

    t0 = time.perf_counter()
    q = system.get_q() if q0 is None else np.array(q0, float)
    tau = {k: np.zeros(3) if tau0 is None or k not in tau0 else np.asarray(tau0[k], float) for k in keys}
    for k in keys:
        system.set_reserve(k, tau[k])
    scale = max(1.0, float(np.abs(system.forces(q)).max()))
    it = 0
    merits = []
    stalled = False
    for it in range(1, max_iter + 1):
        lam, res = lsq_multipliers(system, q)
        P = targets.residual(system, q)
        pmax = _max_abs(P)
        if res <= tol_rel * scale and pmax <= tol_target:
            it -= 1
            break
        merits.append(max(res, scale * pmax))
        # stalled with an acceptable residual: stop and finish with the torques frozen (below). Seen
        # on the two-arm pilot at ~1e-4 N (4e-7 of the largest force) while the frozen-torque Newton
        # then reaches 1e-7 N; the cause is not pinned down (candidates: the reflex's clip at a = 0 of
        # the inactive muscles, which sit at l = l_ref; the weakly controllable C1 targets, whose
        # singular values are ~20x smaller than the head's)
        if len(merits) > 3 and merits[-1] > 0.5 * merits[-4] and res <= ACCEPT_REL * scale and pmax <= 1e-6:
            stalled = True
            break
        N = null_basis(system.C(q))
        Kr = N.T @ system.stiffness_matrix(q, lam) @ N
        E = N.T @ system.residual(q, lam=lam)[0]
        t_vec = np.concatenate([tau[k] for k in keys])
        if targets.size:
            B = N.T @ torque_matrix(system, q, keys, tau)
            Pz = targets.jacobian(system, q) @ N
            KiE = np.linalg.solve(Kr, E)
            KiB = np.linalg.solve(Kr, B)
            A = Pz @ KiB
            c = -P - Pz @ KiE + A @ t_vec
            t_new = np.linalg.lstsq(A, c, rcond=None)[0]      # minimum-norm torques meeting the targets
            dz = KiE + KiB @ (t_new - t_vec)
        else:
            t_new = t_vec
            dz = np.linalg.solve(Kr, E)
        # backtracking on the larger of the static residual and the (force-scaled) target residual
        merit0 = max(res, scale * pmax)
        for step in (1.0, 0.5, 0.25, 0.125, 0.0625):
            t_try = t_vec + step * (t_new - t_vec)
            tau_try = {k: t_try[3 * i:3 * i + 3].copy() for i, k in enumerate(keys)}
            for k in keys:
                system.set_reserve(k, tau_try[k])
            q_try = system.project(q + step * (N @ dz))
            _, res_try = lsq_multipliers(system, q_try)
            P_try = targets.residual(system, q_try)
            if max(res_try, scale * _max_abs(P_try)) < merit0:
                break
        q, tau = q_try, tau_try
        scale = max(1.0, float(np.abs(system.forces(q)).max()))
    else:
        lam, res = lsq_multipliers(system, q)
        P = targets.residual(system, q)
        pmax = _max_abs(P)
    if stalled:
        # finish with the torques frozen (plain Newton on the equilibrium): the targets then hold to
        # the stalled iterate's accuracy, reported in target_residual
        from pilotsim.numerics import static_solve

        q, lam, res, _ = static_solve(system, stage=stage, q0=q)
        P = targets.residual(system, q)
        pmax = _max_abs(P)
    if res > ACCEPT_REL * scale or pmax > 1e-6:
        raise SolveError(f"{stage}: no equilibrium meeting the posture targets after {it} iterations (static "
                         f"residual {res:.3e} N of {scale:.1f} N, target residual {pmax:.3e}); try "
                         f"posture.c1_alignment: false or posture.levels: all")
    return PostureSolution(q, lam, tau, res, scale, pmax, it, time.perf_counter() - t0, stalled)
