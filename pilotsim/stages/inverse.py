"""Inverse chain: inverse kinematics -> inverse dynamics -> muscle activation (docs/methods.md 2, 3).

Position level: min H(theta(x)) subject to phi(x) = 0 (Exudyn joint constraints and Euler-
parameter normalisation) and psi(x) = alpha(t) (grip point on the inceptor grip; for a weld grip
also the hand orientation). H is the Pennestri ergonomy potential
``sum w_i ((theta_i - theta_M,i)/Delta_i)^4`` plus the quadratic term
``sum w_i ((theta_i - theta_c,i)/Delta_i)^2`` (theta_c: comfort angle, default mid-range) that
makes it positive definite. The elastic energy of the model's bushings (e.g. the 6-body limb's
scapulothoracic joint) is added, as docs/methods.md 2 adds the spine's elastic elements, plus a small
numerical regularisation of the weight-0 angles (:func:`inverse_potential`). The potential is
minimised on the constraint manifold by a Newton method in the
null space of the constraint Jacobian with a projection back onto the manifold after each
step (constraint residual driven below 1e-13). Gradient and Hessian in the null space are central
finite differences (step :data:`_FD_STEP`) of the projected potential; one SVD of the constraint
Jacobian per iteration gives the null-space basis and the chord (simplified Newton) projections of
all stencil points and line-search trials (:class:`_Chart`).

Velocity / acceleration levels: the M-weighted linear problems of docs/methods.md with BDF reference
values, solved as KKT systems; the time-derivative terms of the prescribed grip motion are taken
by central differences of the constraint function along (qdot, 1).

Inverse dynamics: Theta_q^T c + C_q^T lambda = M qddot - f(q, qdot) solved for the motor torques
c (torques the 7 motor joints must apply) and the joint reactions; f contains gravity, passive
muscle forces and the load of the inceptor on the hand. The inceptor load: the hand supplies the
hinge torque the inceptor needs (J thddot + R thdot + K (th - th_n) minus its gravity torque) as
a force at the grip perpendicular to the lever.

Activation: A a = c_req, 0 <= a <= 1, with A the activation-to-torque matrix (A_ij: torque of
motor joint i per unit activation of muscle j at the current length and velocity), minimising
J(a) = 1/4 sum w'_i a_i^4 + 1/2 sum w''_i a_i^2 (objective from the case). Torque-less activation
modes: V_TLAM spans the null space of A (SVD); the TLAM combination b minimises 1/2 b^T W''' b
for a unit weighted co-contraction g^T V b = 1 (g from the case's tlam_weights: larger favours),
and a = a0 + K_TLAM V_TLAM b.
"""
from __future__ import annotations

import dataclasses

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import null_space, solve_triangular, svd
from scipy.optimize import minimize, lsq_linear
from scipy.spatial.transform import Rotation

from pilotsim.backend.exudyn_backend import ExudynSystem, quat_to_matrix_derivatives
from pilotsim.errors import CaseError, SolveError
from pilotsim.model.assembly import MIRROR
from pilotsim.model.muscle_law import force_of, is_linear_in_activation, law_of


# ---------------------------------------------------------------------------- angles, ergonomy
_AX = {"X": 0, "Y": 1, "Z": 2}


def cardan_angles(R: np.ndarray, sequence: str) -> tuple[float, float, float]:
    """Intrinsic Tait-Bryan angles (a, b, c) of R = R_i(a) R_j(b) R_k(c), sequence 'ijk' of three
    distinct axes (same convention as scipy's ``as_euler('IJK')``, without its overhead)."""
    i, j, k = (_AX[ch] for ch in sequence)
    e = 1.0 if (i, j, k) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0
    b = math.asin(max(-1.0, min(1.0, e * R[i, k])))
    a = math.atan2(-e * R[j, k], R[k, k])
    c = math.atan2(-e * R[i, j], R[i, i])
    return a, b, c


def _body_rotation(system, q, body, cache):
    """R_body R_body,model^T (the body's rotation from its model frame), memoised in ``cache``."""
    R = cache.get(body)
    if R is None:
        if body == "base" and system.model.base_rotation is not None:
            R = cache[body] = system.model.base_rotation  # a turned thorax (composed pilot's limb chain)
        else:
            R = cache[body] = system.pose(q, body)[1] @ system.model_frame[body][1].T
    return R


def joint_angles(system, q) -> np.ndarray:
    """Motor-joint angles theta(q) [rad] (anatomical, incl. offsets).

    The three angles of a joint share its relative rotation and Cardan decomposition, and a body
    is the child of one joint and the parent of the next: both are computed once per call (the
    arithmetic is that of ExudynSystem.relative_rotation)."""
    model = system.model
    out = np.empty(len(model.angles))
    rots: dict = {}
    cardans: dict = {}
    for i, a in enumerate(model.angles):
        key = (a.parent, a.child, a.sequence, a.frame.tobytes())
        ang = cardans.get(key)
        if ang is None:
            R = _body_rotation(system, q, a.parent, rots).T @ _body_rotation(system, q, a.child, rots)
            if model.mirrored:
                R = MIRROR @ R @ MIRROR
            Rf = a.frame @ R @ a.frame.T
            ang = cardans[key] = cardan_angles(Rf, a.sequence)
        out[i] = ang[a.index] + a.offset
    return out


def angle_jacobian(system, q, h=1e-7) -> np.ndarray:
    """d theta / dq by central differences over the coordinates of the bodies involved."""
    n = system.n
    J = np.zeros((len(system.model.angles), n))
    cols = sorted({int(c) for a in system.model.angles for b in (a.parent, a.child) if b in system.ltg
                   for c in system.ltg[b]})
    for j in cols:
        qp, qm = q.copy(), q.copy()
        qp[j] += h
        qm[j] -= h
        J[:, j] = (joint_angles(system, qp) - joint_angles(system, qm)) / (2 * h)
    return J


def moment_arms(system, q, h=1e-7) -> np.ndarray:
    """Muscle moment arms r = -dL/dtheta [m] (n_muscles x n_angles) on the constraint manifold of
    the free limb (positive: tension increases the angle)."""
    N = null_space(system.C(q))
    Th = angle_jacobian(system, q) @ N
    dL = np.zeros((len(system.model.muscles), system.n))
    for j in range(system.n):
        qp, qm = q.copy(), q.copy()
        qp[j] += h
        qm[j] -= h
        dL[:, j] = (system.muscle_lengths(qp) - system.muscle_lengths(qm)) / (2 * h)
    return -(dL @ N) @ np.linalg.inv(Th)


def ergonomy(model, theta) -> float:
    H = 0.0
    for a, t in zip(model.angles, theta):
        mid = 0.5 * (a.lo + a.hi)
        H += a.weight * (((t - mid) / a.half_range) ** 4 + ((t - a.comfort) / a.half_range) ** 2)
    return H


def rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vector of a rotation matrix, as scipy's ``Rotation.from_matrix(R).as_rotvec()``
    (the same algorithm: Shepperd's quaternion, canonical w >= 0, series below 1e-3 rad) without
    its per-call overhead (~0.5 ms); R must be orthogonal (scipy would orthogonalise it first)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    tr = r00 + r11 + r22
    dec = (r00, r11, r22, tr)
    c = dec.index(max(dec))
    if c == 3:
        x, y, z, w = r21 - r12, r02 - r20, r10 - r01, 1.0 + tr
    else:
        i = c
        j, k = (i + 1) % 3, (i + 2) % 3
        M = ((r00, r01, r02), (r10, r11, r12), (r20, r21, r22))
        qv = [0.0, 0.0, 0.0]
        qv[i] = 1.0 - tr + 2.0 * M[i][i]
        qv[j] = M[j][i] + M[i][j]
        qv[k] = M[k][i] + M[i][k]
        x, y, z = qv
        w = M[k][j] - M[j][k]
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    angle = 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), w)
    if angle <= 1e-3:
        a2 = angle * angle
        scale = 2.0 + a2 / 12.0 + 7.0 * a2 * a2 / 2880.0
    else:
        scale = angle / math.sin(angle / 2.0)
    return np.array([scale * x, scale * y, scale * z])


def bushing_energy(system, q) -> float:
    """Elastic energy [J] of the model's ``bushing`` joints (6-D linear springs) at ``q``.

    E = 1/2 sum_i k_i u_i^2 + 1/2 sum_i k_(3+i) phi_i^2 with u the displacement of the child's
    bushing point from the parent's, in the parent's axes, and phi the rotation vector of the
    child's rotation relative to the parent's, both measured from the model's reference posture,
    where the bushing is unloaded (so is Exudyn's connector, also in a system built in another
    posture: its markers are the reference-posture points and it measures absolute relative
    rotations). Exudyn's
    ObjectConnectorRigidBodySpringDamper measures the rotation by Euler angles instead of the
    rotation vector: the two agree to second order in the angle, so this energy's gradient equals
    the connector's generalised force to first order (tests/test_6body.py checks it).
    """
    E = 0.0
    for j in system.model.joints:
        if j.type != "bushing":
            continue
        k = np.asarray(j.stiffness, float)
        p0 = system.point(q, j.parent, j.position if j.parent_position is None else j.parent_position)
        p1 = system.point(q, j.child, j.position)
        A = np.eye(3) if j.axes is None else np.asarray(j.axes, float)  # parent frame (model_format.md)
        if j.parent == "base":
            Rp = A
        else:
            Rp = system.pose(q, j.parent)[1] @ system.model_frame[j.parent][1].T @ A
        u = Rp.T @ (p1 - p0)
        phi = rotvec(A.T @ system.relative_rotation(q, j.parent, j.child))
        E += 0.5 * float(k[:3] @ u ** 2 + k[3:] @ phi ** 2)
    return E


#: Numerical regularisation [J/rad^2] of the motor angles with ergonomy weight 0 (the 6-body limb's
#: shoulder-girdle angles). NOT a physiological parameter: with SC and AC both spherical, the
#: clavicle's spin about its SC-AC axis changes neither the ergonomy nor the bushing energy, so the
#: IK minimiser is not unique. This term picks, among postures of (nearly) equal potential, the one
#: with the girdle angles nearest their reference values; it is small against the bushing energy
#: (20 N m/rad rotational: 10 J/rad^2 per axis, 1000x larger) and the ergonomy.
FLAT_ANGLE_REGULARISATION = 1e-2


def flat_angle_regularisation(model, theta) -> float:
    return FLAT_ANGLE_REGULARISATION * sum((t - a.offset) ** 2 for a, t in zip(model.angles, theta)
                                           if a.weight == 0.0)


def inverse_potential(system, q) -> float:
    """The potential minimised by the position-level IK (docs/methods.md 2): the ergonomy H(theta(q))
    plus the elastic energy of the model's bushings (and the regularisation of weight-0 angles,
    :data:`FLAT_ANGLE_REGULARISATION`). H is read as an energy in J, as docs/methods.md 2 does
    (V_/x + phi_/x^T lambda + psi_/x^T mu = f, with the equivalent quadratic form K_e)."""
    th = joint_angles(system, q)
    return ergonomy(system.model, th) + flat_angle_regularisation(system.model, th) + bushing_energy(system, q)


# ---------------------------------------------------------------------------- grip constraint
@dataclass
class GripTarget:
    point: np.ndarray
    R: np.ndarray | None  # None: position only (spherical or planar grip)
    #: planar grip: 2 x 3 rows spanning the plane normal to the hinge axis; the grip point is held in
    #: that plane's two directions only (it slides along the hinge axis). None: all three.
    plane: np.ndarray | None = None


def grip_residual(system, q, target: GripTarget) -> np.ndarray:
    model = system.model
    p = system.point(q, model.grip_body, model.grip_point)
    r = [p - target.point if target.plane is None else target.plane @ (p - target.point)]
    if target.R is not None:
        _, Rh = system.pose(q, model.grip_body)
        E = target.R.T @ Rh
        r.append(0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]]))
    return np.concatenate(r)


def grip_jacobian(system, q, target: GripTarget) -> np.ndarray:
    """d grip_residual / dq, analytic (the residual depends on the grip body's 7 coordinates only:
    position, and the Euler parameters through the normalised rotation matrix)."""
    model = system.model
    b = model.grip_body
    idx = system.ltg[b]
    c = system.ref[b] + q[idx]
    _, dR = quat_to_matrix_derivatives(c[3:7])
    J = np.zeros((3 if target.R is None else 6, system.n))
    J[:3, idx[:3]] = np.eye(3)
    J[:3, idx[3:7]] = (dR @ system.local(b, model.grip_point)).T
    if target.plane is not None:
        return target.plane @ J
    if target.R is not None:
        dE = target.R.T @ dR
        J[3:, idx[3:7]] = 0.5 * np.array([dE[:, 2, 1] - dE[:, 1, 2], dE[:, 0, 2] - dE[:, 2, 0],
                                          dE[:, 1, 0] - dE[:, 0, 1]])
    return J


#: constraint residual [m or 1] below which a projection only redraws the rounding (the residual's
#: rounding floor is ~1e-14..1e-13 for the 6-body limb)
_FLOOR = 1e-10
#: constraint residual [m or 1] of a trial step before projection beyond which the step is rejected
#: without trying to project it (the limb is ~0.7 m long)
_FAR = 0.5


class _MinNorm:
    """Minimum-norm solutions of the under-determined A x = b (A: m x n, m <= n) by a QR
    factorisation of A^T (about 4x faster than numpy's SVD-based lstsq at the 6-body limb's size;
    the same solution to rounding), with lstsq when A is not of full row rank."""

    def __init__(self, A):
        self.A = A
        self.QR = None
        m, n = A.shape
        if m <= n:
            Q, R = np.linalg.qr(A.T)
            d = np.abs(np.diag(R))
            if d.size and d.min() > 1e-10 * d.max():
                self.QR = Q, R

    def solve(self, b):
        if self.QR is None:
            return np.linalg.lstsq(self.A, b, rcond=None)[0]
        Q, R = self.QR
        return Q @ solve_triangular(R, b, trans="T")


def _fd_jac(fun, q, h=1e-7, cols=None):
    """Central-difference Jacobian; ``cols``: the only coordinates ``fun`` depends on."""
    f0 = fun(q)
    J = np.zeros((len(f0), len(q)))
    for j in (range(len(q)) if cols is None else cols):
        qp, qm = q.copy(), q.copy()
        qp[j] += h
        qm[j] -= h
        J[:, j] = (fun(qp) - fun(qm)) / (2 * h)
    return J


class Kinematics:
    """Constraint function and Jacobian of the free arm with a prescribed grip."""

    def __init__(self, system: ExudynSystem):
        self.s = system

    def g(self, q, target):
        return np.concatenate([self.s.phi(q), grip_residual(self.s, q, target)])

    def G(self, q, target):
        return np.vstack([self.s.C(q), grip_jacobian(self.s, q, target)])

    def project(self, q, target, tol=1e-13, max_iter=60):
        """Newton projection onto the manifold (minimum-norm steps); ``tol`` is near the rounding
        floor of the residual (~1e-14..1e-13): below ``_FLOOR`` the last Jacobian's factorisation
        is reused (the steps there only redraw the rounding)."""
        fact = None
        for _ in range(max_iter):
            r = self.g(q, target)
            rmax = float(np.abs(r).max())
            if rmax < tol:
                return q, rmax
            if fact is None or rmax > _FLOOR:
                fact = _MinNorm(self.G(q, target))
            q = q - fact.solve(r)
        r = np.abs(self.g(q, target)).max()
        if r > 1e-9:
            raise SolveError(f"inverse kinematics: the grip target cannot be reached (constraint residual "
                             f"{r:.2e} m); check shoulder_position_m and the inceptor position")
        return q, float(r)


def solve_posture(system, target: GripTarget, q0=None, *, tol=1e-9, max_iter=60):
    """Position-level IK: minimise the ergonomy on the constraint manifold."""
    kin = Kinematics(system)
    model = system.model
    far = q0 is None or np.abs(grip_residual(system, np.asarray(q0, float), target)).max() > 0.02
    if far:
        # continuation from the start posture: move the grip target there in small steps (a plain
        # Newton projection from far away can land on a wrong branch of the arm's kinematics)
        q = np.zeros(system.n) if q0 is None else np.array(q0, float)
        p0 = system.point(q, model.grip_body, model.grip_point)
        _, R0 = system.pose(q, model.grip_body)
        rv = Rotation.from_matrix(target.R @ R0.T).as_rotvec() if target.R is not None else None
        n_steps = 20
        for k in range(1, n_steps + 1):
            s_ = k / n_steps
            Rk = None if rv is None else Rotation.from_rotvec(s_ * rv).as_matrix() @ R0
            tk = GripTarget(p0 + s_ * (target.point - p0), Rk, target.plane)
            q, _ = kin.project(q, tk)
            if k % 5 == 0 or k == n_steps:
                q, _ = _descend(system, kin, tk, q, tol=1e-6, max_iter=5)
    else:
        q = np.array(q0, float)
    q, _ = kin.project(q, target)
    return _descend(system, kin, target, q, tol=tol, max_iter=max_iter)


class _Chart:
    """The constraint manifold near ``base`` parametrised by null-space coordinates z:
    x(z) = base + N z + (correction in the row space of G(base)), found by chord (simplified
    Newton) iterations with the Jacobian G(base) factorised once (SVD: N and the pseudo-inverse
    from one factorisation). One factorisation serves the whole finite-difference stencil and the
    line search of an iteration of :func:`_descend`; Kinematics.project instead re-evaluates and
    re-factorises G at every Newton iteration.

    The iteration runs until the residual stops decreasing below ``tol`` (rounding level): the
    potential's gradient normal to the manifold is large (the bushings), so a residual left at
    1e-13 would put noise of ~1e-11 J into the potential and ~1e-7 into its finite-difference
    gradient. A step the chord iteration does not bring back (slow contraction far from ``base``)
    is finished by Kinematics.project; one that leaves the manifold by more than :data:`_FAR` is
    rejected at once (SolveError, as the projection's failure: the line search halves it).
    Such steps come from the eigenvalue floor of :func:`_descend` where the Hessian is indefinite
    (constraint residuals of 1e13 and more were seen); the Newton projection failed on them after
    its 60 iterations.
    """

    def __init__(self, kin, target, base):
        self.kin, self.target, self.base = kin, target, base
        U, S, Vt = svd(kin.G(base, target))  # as scipy.linalg.null_space
        r = int((S > 1e-10 * S[0]).sum()) if S.size else 0  # rcond of scipy.linalg.null_space
        self.N = Vt[r:].T
        self.pinv = Vt[:r].T @ (U[:, :r].T / S[:r, None])

    def point(self, z, *, tol=1e-13, max_iter=30):
        x = self.base + self.N @ z
        r = self.kin.g(x, self.target)
        rmax = float(np.abs(r).max())
        if not rmax < _FAR:
            raise SolveError(f"trial step off the manifold by {rmax:.1e}")
        for _ in range(max_iter):
            x1 = x - self.pinv @ r
            r1 = self.kin.g(x1, self.target)
            r1max = float(np.abs(r1).max())
            if r1max >= rmax and (rmax < tol or rmax > _FLOOR):
                break  # converged to rounding level, or (far from base) not contracting
            x, r, rmax = x1, r1, r1max  # (at the rounding floor above tol: another draw)
        if rmax < tol:
            return x
        return self.kin.project(x, self.target)[0]


#: finite-difference step in the null-space coordinates [rad-like] of :func:`_descend`. It was
#: 1e-4 up to 2026-12: with the 6-body limb, the central-difference gradient's truncation error
#: at that step (~2e-6) kept the gradient above the tolerance and the descent stalled in its line
#: search at a point within ~1e-6 rad of the optimum that depended on rounding; at 1e-5 it
#: converges (the optimum agrees with the one at 3e-6 to 4e-11 in the ergonomy).
_FD_STEP = 1e-5


def _descend(system, kin, target, q, *, tol, max_iter):
    model = system.model

    def F(z, base, chart):
        try:
            qq = chart.point(z)
        except SolveError:  # a trial step too far for the projection: reject it (line search)
            return math.inf, None
        return inverse_potential(system, qq), qq

    it = 0
    for it in range(max_iter):
        chart = _Chart(kin, target, q)
        N = chart.N
        d = N.shape[1]
        if d == 0:
            break
        h = _FD_STEP
        f0, _ = F(np.zeros(d), q, chart)
        g = np.zeros(d)
        Hm = np.zeros((d, d))
        fp = np.zeros(d)
        fm = np.zeros(d)
        for k in range(d):
            e = np.zeros(d)
            e[k] = h
            fp[k] = F(e, q, chart)[0]
            fm[k] = F(-e, q, chart)[0]
            g[k] = (fp[k] - fm[k]) / (2 * h)
            Hm[k, k] = (fp[k] - 2 * f0 + fm[k]) / h ** 2
        for k in range(d):
            for m in range(k + 1, d):
                e = np.zeros(d)
                e[k] = e[m] = h
                Hm[k, m] = Hm[m, k] = (F(e, q, chart)[0] - fp[k] - fp[m] + f0) / h ** 2
        if np.linalg.norm(g) < tol:
            break
        w, V = np.linalg.eigh(Hm)
        w = np.maximum(w, 1e-6 * max(1.0, abs(w).max()))
        step = -V @ ((V.T @ g) / w)
        t = 1.0
        while t > 1e-6:
            f1, q1 = F(t * step, q, chart)
            if f1 < f0:
                break
            t *= 0.5
        else:
            break
        q = q1
        if np.linalg.norm(t * step) < 1e-12:
            break
    q, res = kin.project(q, target)
    return q, {"residual": res, "iterations": it + 1, "ergonomy": ergonomy(model, joint_angles(system, q)),
               "elastic_energy": bushing_energy(system, q)}


# ---------------------------------------------------------------------------- targets along the lever
def grip_target(model, inceptor_angles) -> GripTarget:
    inc = model.inceptor
    p, R = inc.grip_pose(inceptor_angles)
    if inc.grip == "planar":
        return GripTarget(p, None, plane_rows(inc.axes[0]))
    return GripTarget(p, R if inc.grip == "weld" else None)


def plane_rows(axis) -> np.ndarray:
    """2 x 3: two orthonormal rows normal to ``axis`` (the directions a planar grip holds)."""
    d = np.asarray(axis, float) / np.linalg.norm(axis)
    e2 = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 1.0, 0.0])
    e2 /= np.linalg.norm(e2)
    return np.vstack([e2, np.cross(d, e2)])


def lever_path_angles(model, pct) -> list[float]:
    """Absolute inceptor angle(s) for a collective position in % of travel."""
    inc = model.inceptor
    if inc.kind == "collective":
        lo, hi = inc.travel[0]
        return [lo + (hi - lo) * pct / 100.0]
    return list(inc.angles0)


def inceptor_load(model, th, thd, thdd, gravity) -> np.ndarray:
    """Force the hand must apply at the grip to move the inceptor along (th, thd, thdd)."""
    inc = model.inceptor
    R = inc.rotation(th) @ inc.rotation(inc.angles0).T
    r_g = R @ (inc.grip_point - inc.pivot)
    r_c = R @ (inc.com - inc.pivot)
    F = np.zeros(3)
    for k, ax in enumerate(inc.axes):
        a = R @ ax if k else ax
        d = r_c
        J = float(a @ inc.inertia_com @ a + inc.mass * (d @ d - (d @ a) ** 2))
        tg = float(a @ np.cross(r_c, inc.mass * np.asarray(gravity)))
        T = J * thdd[k] + inc.damping[k] * thd[k] + inc.stiffness[k] * (th[k] - inc.spring_neutral[k]) - tg
        t = np.cross(a, r_g)
        F += T * t / (t @ t)
    return F


def grip_generalized_force(system, q, F_on_lever) -> np.ndarray:
    """Generalised force on the arm of the inceptor's reaction -F at the grip point."""
    model = system.model
    J = _fd_jac(lambda x: system.point(x, model.grip_body, model.grip_point), q, cols=system.ltg[model.grip_body])
    return J.T @ (-F_on_lever)


# ---------------------------------------------------------------------------- dynamics + activation
@dataclass
class TorqueMap:
    T: np.ndarray   # (n_angles, n): c = T (M qdd - f)
    Theta: np.ndarray


def torque_map(system, q) -> TorqueMap:
    C = system.C(q)
    Th = angle_jacobian(system, q)
    A = np.hstack([C.T, Th.T])
    if np.linalg.matrix_rank(A) < A.shape[0]:
        raise SolveError("inverse dynamics: the motor-joint angles do not parametrise the free arm here "
                         "(singular [C^T Theta^T]; gimbal lock of a Cardan sequence?)")
    Ainv = np.linalg.inv(A)
    return TorqueMap(Ainv[C.shape[0]:], Th)


def activation_matrix(system, q, qd, tm: TorqueMap):
    """A (n_angles x n_muscles): motor torque per unit activation; and f at a = 0."""
    nm = len(system.muscle_items)
    system.set_activations(np.zeros(nm))
    f0 = system.forces(q, qd)
    G = np.zeros((system.n, nm))
    for i, co in enumerate(system.muscle_items):
        system.mbs.SetObjectParameter(co, "force", 1.0)
        G[:, i] = system.forces(q, qd) - f0
        system.mbs.SetObjectParameter(co, "force", 0.0)
    return tm.T @ G, f0, G


def objective_weights(model, spec):
    F0 = np.array([m.F0 for m in model.muscles])
    w = np.array([spec.weights.get(m.name, spec.weights.get(m.group, 1.0)) for m in model.muscles])
    unknown = set(spec.weights) - set(model.muscle_names) - {m.group for m in model.muscles}
    if unknown:
        raise CaseError(f"activation.weights: unknown muscle or group {sorted(unknown)}")
    if spec.objective == "min_norm":
        return np.zeros_like(w), w
    if spec.objective == "min_total_activation":
        return w, w
    if spec.objective == "metabolic":
        return np.zeros_like(w), w * F0 / F0.mean()
    return np.zeros_like(w), w * (F0 / F0.mean()) ** 2  # min_force


def solve_activations(A, c_req, model, spec, a_start=None, *, stage="activation", A_res=None):
    """Activations (and reserve torques when ``A_res`` is given: returned after the activations)."""
    nm = A.shape[1]
    w4, w2 = objective_weights(model, spec)
    lo = np.full(nm, spec.min_activation)
    hi = np.ones(nm)
    if A_res is not None and A_res.shape[1]:
        nr = A_res.shape[1]
        A = np.hstack([A, A_res])
        w4 = np.concatenate([w4, np.zeros(nr)])
        w2 = np.concatenate([w2, np.full(nr, spec.reserve_weight)])
        lo = np.concatenate([lo, np.full(nr, -1e3)])
        hi = np.concatenate([hi, np.full(nr, 1e3)])
        if a_start is not None and len(a_start) == nm:
            a_start = np.concatenate([a_start, np.zeros(nr)])
        nm = A.shape[1]
    fun = lambda a: 0.25 * w4 @ a ** 4 + 0.5 * w2 @ a ** 2  # noqa: E731
    jac = lambda a: w4 * a ** 3 + w2 * a  # noqa: E731
    x0 = np.clip(np.full(nm, 0.05) if a_start is None else a_start, lo, hi)
    res = minimize(fun, x0, jac=jac, method="SLSQP", bounds=list(zip(lo, hi)),
                   constraints=[{"type": "eq", "fun": lambda a: A @ a - c_req, "jac": lambda a: A}],
                   options={"ftol": 1e-14, "maxiter": 500})
    a = np.clip(res.x, lo, hi)
    # polish the equality on the muscles that are not at a bound
    for _ in range(5):
        r = c_req - A @ a
        free = (a > lo + 1e-9) & (a < hi - 1e-9)
        if np.abs(r).max() < 1e-10 or not free.any():
            break
        a[free] += np.linalg.lstsq(A[:, free], r, rcond=None)[0]
        a = np.clip(a, lo, hi)
    resid = c_req - A @ a
    if np.abs(resid).max() > 1e-6:
        best = lsq_linear(A, c_req, bounds=(lo, hi))
        deficit = c_req - A @ best.x
        k = int(np.argmax(np.abs(deficit)))
        raise SolveError(f"{stage}: the muscles cannot produce the required torques: "
                         f"{model.angles[k].name} short by {deficit[k]:+.3f} N m (of {c_req[k]:+.3f}); "
                         f"try a different posture/lever position, activation.shoulder_reserve: true, "
                         f"or check the muscle set")
    return a, resid


def tlam(A, a0, model, spec):
    """Torque-less activation modes and the TLAM co-contraction (docs/methods.md 3).

    V_TLAM spans the null space of A (SVD). The combination b solves
        min 1/2 b^T W_TLAM b   s.t.  g^T V b = K_TLAM,  0 <= a0 + V b <= 1,
    i.e. the smallest torque-less change that adds the requested weighted co-contraction
    K_TLAM = sum_i g_i (a_i - a0_i) (g: ``tlam_weights``, default 1 per muscle; W_TLAM = I). When
    the level is not reachable within the bounds, the largest reachable level (linear program,
    times 0.999) is used and returned as ``k_used``.
    """
    from scipy.optimize import linprog

    U, S, Vt = np.linalg.svd(A)
    r = int((S > 1e-10 * S[0]).sum())
    V = Vt[r:].T  # nm x (nm - r)
    if spec.tlam_level == 0.0 or V.shape[1] == 0:
        return a0.copy(), V, np.zeros(V.shape[1]), 0.0
    g = np.array([spec.tlam_weights.get(m.name, spec.tlam_weights.get(m.group, 1.0)) for m in model.muscles])
    c = g @ V
    lp = linprog(-c, A_ub=np.vstack([V, -V]), b_ub=np.concatenate([1 - a0, a0]),
                 bounds=[(None, None)] * V.shape[1], method="highs")
    kmax = float(-lp.fun) if lp.status == 0 else 0.0
    k_used = min(spec.tlam_level, 0.999 * kmax)
    if k_used <= 0:
        return a0.copy(), V, np.zeros(V.shape[1]), 0.0
    cons = [{"type": "eq", "fun": lambda b: c @ b - k_used, "jac": lambda b: c},
            {"type": "ineq", "fun": lambda b: 1 - a0 - V @ b, "jac": lambda b: -V},
            {"type": "ineq", "fun": lambda b: a0 + V @ b, "jac": lambda b: V}]
    b0 = lp.x * (k_used / kmax)  # feasible start
    res = minimize(lambda b: 0.5 * b @ b, b0, jac=lambda b: b, constraints=cons, method="SLSQP",
                   options={"ftol": 1e-14, "maxiter": 300})
    b = res.x if res.success else b0
    a = np.clip(a0 + V @ b, 0.0, 1.0)
    return a, V, b, k_used


@dataclass
class InverseResult:
    """Inverse chain at one or more grip states (rows = samples)."""

    t: np.ndarray
    lever_angle: np.ndarray        # (T, n_inc) rad
    q: np.ndarray                  # (T, n)
    qd: np.ndarray
    qdd: np.ndarray
    theta: np.ndarray              # (T, n_angles) rad
    torque: np.ndarray             # (T, n_angles) N m
    activation: np.ndarray         # (T, nm) baseline a0 (+ TLAM)
    activation_a0: np.ndarray
    muscle_force: np.ndarray
    muscle_length: np.ndarray
    constraint_residual: np.ndarray  # (T,)
    torque_residual: np.ndarray      # (T,)
    tlam_torque_change: np.ndarray   # (T,) |A (a - a0)|
    ergonomy: np.ndarray
    info: dict = field(default_factory=dict)


def reserve_bodies(model, spec) -> tuple:
    """'parent>child' keys of the joints that get reserve torques (one per distinct angle pair)."""
    if not spec.shoulder_reserve:
        return ()
    keys = []
    for a in model.angles:
        k = f"{a.parent}>{a.child}"
        if k not in keys:
            keys.append(k)
    return tuple(keys)


def _free_arm(model, reserves=()):
    return ExudynSystem(model, inceptor=False, muscles=True, gravity=True, reserve_bodies=reserves)


def reserve_matrix(system, q, tm):
    cols = []
    for b in system.reserve_loads:
        for k in range(3):
            e = np.zeros(3)
            e[k] = 1.0
            f0 = system.forces(q)
            system.set_reserve(b, e)
            cols.append(system.forces(q) - f0)
            system.set_reserve(b, np.zeros(3))
    return tm.T @ np.array(cols).T if cols else np.zeros((tm.T.shape[0], 0))


def _refine_nonlinear_activations(s, q, qd, tm, f0, A_res, c_req, x, model, spec, stage, tol=1e-10, iters=20):
    """Activations when some muscle force is not linear in its activation (a compliant tendon: the
    fibre length depends on a): Newton-type refinement of the optimisation from the secant
    solution ``x`` (activation matrix from a = 0 and 1): at each step the torques are linearised at
    the current activations (tangent by differences, step 1e-6) and the same optimisation is solved
    with that affine constraint, until the torques of the full law meet c_req within ``tol``."""
    nm = len(model.muscles)
    nr = A_res.shape[1] if A_res is not None else 0

    def torques(a):
        s.set_activations(a)
        return tm.T @ (s.forces(q, qd) - f0)
    resid = None
    for _ in range(iters):
        a, res_t = x[:nm].copy(), x[nm:]
        c_a = torques(a) + (A_res @ res_t if nr else 0.0)
        resid = c_req - c_a
        if np.abs(resid).max() < tol:
            break
        h = 1e-6
        At = np.zeros((tm.T.shape[0], nm))
        for i in range(nm):
            e = np.zeros(nm)
            lo = a[i] + h <= 1.0
            e[i] = h if lo else -h
            At[:, i] = (torques(a + e) - torques(a) if lo else torques(a) - torques(a + e)) / h
        rhs = c_req - (c_a - At @ a - (A_res @ res_t if nr else 0.0))
        x, _ = solve_activations(At, rhs, model, spec, a, A_res=A_res, stage=stage)
    resid = c_req - torques(x[:nm]) - (A_res @ x[nm:] if nr else 0.0)
    s.set_activations(np.zeros(nm))
    if np.abs(resid).max() > 1e-6:
        raise SolveError(f"{stage}: the activations of the compliant-tendon muscles did not converge "
                         f"(torque residual {np.abs(resid).max():.2e} N m)")
    return x, resid


def run_inverse(case, model, lever_angles, t=None, *, progress=None, q0=None) -> InverseResult:
    """Inverse chain along a sequence of inceptor angles (static when ``t`` is None); ``q0``: start
    posture of the first IK (coordinates of the free limb; default: the reference posture)."""
    if model.inceptor is None or model.grip_body is None:
        raise CaseError(f"{case.path}: inverse analysis needs an inceptor and a model with a grip")
    posed = {b for a in model.angles for b in (a.parent, a.child)}
    grown = True
    while grown:  # a body welded to a posed one is posed with it (imported limbs with locked joints)
        new = {j.child for j in model.joints if j.type == "weld" and j.parent in posed} \
            | {j.parent for j in model.joints if j.type == "weld" and j.child in posed}
        grown = bool(new - posed)
        posed |= new
    loose = [b.name for b in model.bodies if b.name not in posed]
    if loose:
        raise CaseError(f"{case.path}: model '{model.name}' has bodies outside the motor-joint chain "
                        f"({', '.join(loose[:4])}{', ...' if len(loose) > 4 else ''}): the inverse chain "
                        f"poses the arm from the seat only; for the arm carried by the torso use "
                        f"'pilotsim fullpilot' (pilotsim.stages.fullpilot)")
    spec = case.spec.activation
    s = _free_arm(model, reserve_bodies(model, spec))
    s.set_reflex(0.0, 0.0)
    lever_angles = np.atleast_2d(np.asarray(lever_angles, float))
    if lever_angles.shape[0] == 1 and lever_angles.shape[1] > 1 and model.inceptor.kind == "collective":
        lever_angles = lever_angles.T
    T = lever_angles.shape[0]
    static = t is None
    dt = None if static else float(t[1] - t[0])
    nm, n = len(model.muscles), s.n
    out = {k: [] for k in ("q", "qd", "qdd", "theta", "torque", "a", "a0", "F", "L", "res", "tres", "tl", "H",
                           "reserve")}
    q_prev = qd_prev = q_prev2 = qd_prev2 = None
    a_prev = None
    nonlinear = not all(is_linear_in_activation(law_of(m)) for m in model.muscles)
    kin = Kinematics(s)
    q_guess = None if q0 is None else np.asarray(q0, float)
    M = None
    if not static:
        from scipy.interpolate import CubicSpline
        spline = CubicSpline(np.asarray(t, float), lever_angles, axis=0)
    for k in range(T):
        th = lever_angles[k]
        tgt = grip_target(model, th)
        q, info = solve_posture(s, tgt, q0=q_guess)
        q_guess = q
        if static or k == 0:
            qd = np.zeros(n)
            qdd = np.zeros(n)
            thd = np.zeros_like(th)
            thdd = np.zeros_like(th)
        else:
            tk = t[k]
            M = s.mass_matrix(q)
            G = kin.G(q, tgt)

            def g_t(qq, tt):
                return kin.g(qq, grip_target(model, spline(tt)))
            # steps for the time derivatives of the grip constraint: large enough that the IK
            # residual noise (~1e-13) is not amplified, small against the path's time scale
            h = 0.01 * dt
            gt = (g_t(q, tk + h) - g_t(q, tk - h)) / (2 * h)
            # BDF reference values (docs/methods.md 2): first order at the first step, BDF2 after
            if q_prev2 is None:
                qd_r = (q - q_prev) / dt
            else:
                qd_r = (3 * q - 4 * q_prev + q_prev2) / (2 * dt)
            qd = _kkt(M, G, M @ qd_r, -gt)
            eps = 0.1 * dt
            gam = (g_t(q + eps * qd, tk + eps) - 2 * g_t(q, tk) + g_t(q - eps * qd, tk - eps)) / eps ** 2
            if qd_prev2 is None:
                qdd_r = (qd - qd_prev) / dt
            else:
                qdd_r = (3 * qd - 4 * qd_prev + qd_prev2) / (2 * dt)
            qdd = _kkt(M, G, M @ qdd_r, -gam)
            thd = spline(tk, 1)
            thdd = spline(tk, 2)
        if M is None or static:
            M = s.mass_matrix(q)
        tm = torque_map(s, q)
        A, f0, _ = activation_matrix(s, q, qd, tm)
        f_grip = grip_generalized_force(s, q, inceptor_load(model, th, thd, thdd, model.gravity))
        c_req = tm.T @ (M @ qdd - f0 - f_grip)
        A_res = reserve_matrix(s, q, tm)
        stage = f"activation at lever angle {np.degrees(th).round(3).tolist()} deg"
        x, resid = solve_activations(A, c_req, model, spec, a_prev, A_res=A_res, stage=stage)
        if nonlinear:
            x, resid = _refine_nonlinear_activations(s, q, qd, tm, f0, A_res, c_req, x, model, spec, stage)
        a0, reserve = x[:nm], x[nm:]
        a_prev = a0
        out["reserve"].append(reserve)
        a, V, b, k_used = tlam(A, a0, model, spec)
        L = s.muscle_lengths(q)
        s.set_activations(a)
        Ldot = np.array([(s.muscle_lengths(q + 1e-7 * qd) - L) / 1e-7]).ravel() if nm else np.zeros(0)
        F = np.array([float(force_of(mu, L[i], Ldot[i], a[i])) for i, mu in enumerate(model.muscles)])
        out["q"].append(q)
        out["qd"].append(qd)
        out["qdd"].append(qdd)
        out["theta"].append(joint_angles(s, q))
        out["torque"].append(c_req)
        out["a"].append(a)
        out["a0"].append(a0)
        out["F"].append(F)
        out["L"].append(L)
        out["res"].append(info["residual"])
        out["tres"].append(float(np.abs(resid).max()))
        out["tl"].append(float(np.abs(A @ (a - a0)).max()))
        out["H"].append(info["ergonomy"])
        q_prev2, qd_prev2 = q_prev, qd_prev
        q_prev, qd_prev = q, qd
        if progress:
            progress(k)
    s.close_solver()
    arr = {k: np.array(v) for k, v in out.items()}
    return InverseResult(np.zeros(T) if static else np.asarray(t, float), lever_angles, arr["q"], arr["qd"],
                         arr["qdd"], arr["theta"], arr["torque"], arr["a"], arr["a0"], arr["F"], arr["L"],
                         arr["res"], arr["tres"], arr["tl"], arr["H"],
                         info={"angle_names": model.angle_names, "muscle_names": model.muscle_names,
                               "reserve_bodies": list(s.reserve_loads), "reserve_torque": arr["reserve"]})


def _kkt(M, G, rhs, b):
    n, m = M.shape[0], G.shape[0]
    K = np.block([[M, G.T], [G, np.zeros((m, m))]])
    sol = np.linalg.lstsq(K, np.concatenate([rhs, b]), rcond=None)[0]
    return sol[:n]


def operating_point(case, position_pct=None, *, kp=None, kd=None, tlam_level=None, q0=None):
    """OperatingPoint (posture, activations, reflex) from the inverse chain or fixed activations;
    ``q0``: IK start posture (e.g. the previous solution when the case changes a little)."""
    from pilotsim.stages.equilibrium import (OperatingPoint, case_activations, fixed_activation_point, model_at,
                                             reflex_delays)

    model = model_at(case, position_pct)
    if case_activations(case, model) is not None:
        from pilotsim.stages.gain_schedule import scheduled_point

        return scheduled_point(case, fixed_activation_point(case, position_pct, kp=kp, kd=kd))
    if tlam_level is not None:
        spec = case.spec.model_copy(update={"activation": case.spec.activation.model_copy(
            update={"tlam_level": float(tlam_level)})})
        case = dataclasses.replace(case, spec=spec)
    inc = model.inceptor
    res = run_inverse(case, model, [inc.angles0], q0=q0)
    s = _free_arm(model)
    q = res.q[0]
    poses = {b: s.pose(q, b) for b in s.body_names}
    poses["inceptor"] = (inc.com, inc.rotation(inc.angles0))
    if inc.kind == "cyclic":
        poses["gimbal"] = (inc.pivot, np.eye(3))
    r = case.spec.reflex
    kp = (r.kp if r.enabled else 0.0) if kp is None else kp
    kd = (r.kd if r.enabled else 0.0) if kd is None else kd
    reserves = {b: res.info["reserve_torque"][0][3 * i:3 * i + 3]
                for i, b in enumerate(res.info["reserve_bodies"])}
    from pilotsim.stages.equilibrium import reflex_delay

    from pilotsim.stages.gain_schedule import scheduled_point

    return scheduled_point(case, OperatingPoint(model, position_pct, poses, res.activation[0], res.muscle_length[0],
                                                kp, kd, info={"inverse": res}, reserves=reserves,
                                                reflex_delay_s=reflex_delay(case),
                                                reflex_delays_s=reflex_delays(case, model)))


def seat_fixed_limb(model) -> bool:
    """True for a limb on a seat-fixed shoulder holding one inceptor (the arm-only cases whose
    posture :func:`solve_posture` finds); torso models are placed by the full-pilot stages."""
    return (model.inceptor is not None and model.grip_body is not None and not model.extra_inceptors
            and any(j.parent == "base" for j in model.joints))


def grip_reachability(case, positions_pct) -> list[tuple[float, float | None, str]]:
    """Solve the position-level IK of a seat-fixed limb with the grip at each collective position
    (% of travel; the cyclic is tested at its case position). Returns (position, IK residual [m]
    or None, error message or '') per position; an unreachable grip is an entry with the
    :func:`Kinematics.project` message, not an exception."""
    from pilotsim.stages.equilibrium import model_at

    out = []
    for pct in positions_pct:
        model = model_at(case, pct)
        try:
            _, info = solve_posture(_free_arm(model), grip_target(model, model.inceptor.angles0))
            out.append((pct, float(info["residual"]), ""))
        except SolveError as exc:
            out.append((pct, None, str(exc)))
    return out
