"""Pose a limb from joint coordinates (issue 15): ``pilotsim pose CASE --set-coord NAME=DEG``.

The case's limb (free, no inceptor) is moved from its reference posture so that the named motor
angles take the given values and every other angle keeps its reference value: a Newton
iteration (minimum-norm steps, as the inverse kinematics') on [joint constraints phi(q) = 0,
theta(q) - theta_target = 0], with d theta/dq by central differences. At the pose: the muscle
path lengths (via points and wrap surfaces included) and the moment arms -dl/dtheta on the
constraint manifold (a least-squares inverse of dtheta/ds where the angles are more than the
degrees of freedom, reported)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pilotsim.errors import CaseError, SolveError


@dataclass
class PoseResult:
    angle_names: list[str]
    theta: np.ndarray             # (na,) rad, anatomical
    theta_reference: np.ndarray   # (na,) rad, in the reference posture
    muscle_names: list[str]
    lengths: np.ndarray           # (nm,) m
    lengths_reference: np.ndarray
    moment_arms: np.ndarray       # (nm, na) m, -dl/dtheta
    body_names: list[str]
    body_pos: np.ndarray          # (nb, 3) m, CoM
    body_rot: np.ndarray          # (nb, 3, 3)
    q: np.ndarray
    residual: float               # max |[phi; theta - target]| at the solution
    dof: int
    model: object


def _moment_arms(system, q, h=1e-7):
    from scipy.linalg import null_space

    from pilotsim.stages.inverse import angle_jacobian

    N = null_space(system.C(q))
    Th = angle_jacobian(system, q) @ N                      # (na, dof)
    dL = np.zeros((len(system.model.muscles), system.n))
    for j in range(system.n):
        qp, qm = q.copy(), q.copy()
        qp[j] += h
        qm[j] -= h
        dL[:, j] = (system.muscle_lengths(qp) - system.muscle_lengths(qm)) / (2 * h)
    return -(dL @ N) @ np.linalg.pinv(Th), N.shape[1]


def pose(case, coords_deg: dict[str, float], *, tol: float = 1e-10, max_iter: int = 50) -> PoseResult:
    """The case's limb at the joint angles ``coords_deg`` {angle name: value [deg]}."""
    from pilotsim.backend.exudyn_backend import ExudynSystem
    from pilotsim.model.assembly import build_from_case
    from pilotsim.stages.inverse import _MinNorm, angle_jacobian, joint_angles

    model = build_from_case(case)
    names = list(model.angle_names)
    for k, v in coords_deg.items():
        if k not in names:
            raise CaseError(f"--set-coord {k}: unknown angle of model '{model.name}' (angles: {', '.join(names)})")
        a = model.angles[names.index(k)]
        if not math.radians(v) - 1e-12 <= a.hi or not math.radians(v) + 1e-12 >= a.lo:
            raise CaseError(f"--set-coord {k}={v:g}: outside the angle's range "
                            f"[{math.degrees(a.lo):g}, {math.degrees(a.hi):g}] deg")
    s = ExudynSystem(model, inceptor=False, muscles=True, gravity=False)
    q = s.get_q()
    th0 = joint_angles(s, q)
    l0 = s.muscle_lengths(q)
    target = th0.copy()
    for k, v in coords_deg.items():
        target[names.index(k)] = math.radians(v)
    res = np.inf
    for _ in range(max_iter):
        r = np.concatenate([s.phi(q), joint_angles(s, q) - target])
        res = float(np.abs(r).max())
        if res < tol:
            break
        q = q - _MinNorm(np.vstack([s.C(q), angle_jacobian(s, q)])).solve(r)
    if res > 1e-8:
        raise SolveError(f"pose: the angles {coords_deg} cannot be reached with the other angles at their reference "
                         f"values (residual {res:.2e}); the model's angles may not be independent coordinates")
    R, dof = _moment_arms(s, q)
    bn = list(s.body_names)
    pos = np.array([s.pose(q, b)[0] for b in bn])
    rot = np.array([s.pose(q, b)[1] for b in bn])
    return PoseResult(names, joint_angles(s, q), th0, list(model.muscle_names), s.muscle_lengths(q), l0, R, bn,
                      pos, rot, q, res, dof, model)
