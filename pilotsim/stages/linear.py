"""Linearisation about a static equilibrium, equivalent impedance at the inceptor, linear BDFT.

M, K, D are taken on the redundant coordinates and reduced to the constraint null space
(docs/methods.md 4). K is the finite-difference Jacobian of the full static residual
f(q) - C_q^T lambda, i.e. it includes the constraint-reaction stiffness d(C_q^T lambda)/dq that
Exudyn's own ``ComputeLinearizedSystem`` omits (a hanging pendulum would come out at 0 Hz without
it; see tests/test_linear.py). The muscles' share of K and D is taken in closed form from the
Hill law with the reflex (:meth:`pilotsim.backend.exudyn_backend.ExudynSystem.linear_parts`:
symmetric D, no difference step; a muscle on an activation bound gets half its reflex gains by
default, the describing-function value, see the backend's docstring). K and D are the "total"
(reflexive) impedance; with the gains at 0 they are the "intrinsic" one.

Reflex delay tau (case ``reflex.delay_s``): the reflex share is kept apart, K = K_i + K_r,
D = D_i + D_r (K_i, D_i: intrinsic muscle law, geometric term, constraint forces, gravity, seat and
inceptor elements; K_r, D_r: B^T diag(F0 f1 f2 g kp/L0) B, B^T diag(F0 f1 f2 g kd/V0) B), and the
delayed reflex force is -(K_r dq + D_r dqdot)(t - tau). Hence

* :func:`frequency_response` uses the exact dynamic stiffness
  Z(s) = K_i + e^{-s tau} K_r + s (D_i + e^{-s tau} D_r) + s^2 M, s = j omega;
* :func:`state_space` replaces e^{-s tau} by a Pade approximant of order ``pade_order`` (default
  :data:`PADE_ORDER`) on the delayed reflex forces, i.e. ``pade_order`` states per reduced
  coordinate and per inceptor axis (the hand-torque outputs need the delayed force too);
* :func:`equivalent_impedance` keeps J and K (e^{-s tau} -> 1 as s -> 0: the delay does not change
  the static stiffness) and reports the low-frequency damping R = R_i + R_r - tau K_r (first order of
  e^{-s tau} = 1 - s tau + ...; valid for omega tau << 1); ``Impedance.effective(f)`` gives the
  frequency-dependent K_eff(omega) = Re Z_eq, R_eff(omega) = Im Z_eq / omega of the condensed
  dynamic stiffness for larger omega tau.

Per-muscle delays (case ``reflex.delays_s``, issue 18): with several distinct delays tau_g among
the muscles the reflex share is split per delay, K_r = sum_g K_r,g, D_r = sum_g D_r,g
(``LinearModel.reflex_groups``, from the backend), and each share gets its own delay: the dynamic
stiffness K_i + sum_g e^{-s tau_g} K_r,g + s (D_i + sum_g e^{-s tau_g} D_r,g) + s^2 M (exact), one
Pade block per delay > 0 in the state space (zero-delay shares stay in the undelayed part), and
R = R_i + R_r - sum_g tau_g K_r,g. With one distinct delay (also when it is given muscle by muscle)
``reflex_groups`` is None and everything is computed as before (``delay_s``). With several,
``delay_s`` is the largest (informational); :meth:`LinearModel.undelayed` sets all to 0.

Equivalent impedance: static (Guyan) condensation of the reduced model onto the inceptor
angle(s) theta: with z = t theta + T y (T spans the coordinates that leave theta unchanged),
the condensed shape psi = [1; -K_yy^-1 K_y theta] gives K_eq = psi^T K psi, J_eq = psi^T M psi,
R_eq = psi^T D psi. The pilot's share is the total minus the inceptor's own hinge inertia,
spring and damper.

Seat inputs (d'Alembert, seat frame): a translational acceleration a along axis e loads every
body with -m e a, i.e. f = -M r_e a with r_e the rigid translation of all coordinates; an angular
acceleration about an axis through the seat origin loads with -M r_w alpha (r_w: rigid rotation).
For rotational inputs the gravity tilt is included: a seat rotation theta about e turns gravity in
the seat frame, adding the load -theta m (e x g) on every body; with the angular acceleration as
input, theta = alpha / s^2 (two integrator states per rotational input in the state space;
``gravity_tilt=False`` leaves the term out).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg
from scipy.linalg import null_space
from scipy.spatial.transform import Rotation

from pilotsim.errors import SolveError

AXES = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}
ROT_AXES = {"roll": np.array([1.0, 0, 0]), "pitch": np.array([0, 1.0, 0]), "yaw": np.array([0, 0, 1.0])}
INPUTS = ["x", "y", "z", "roll", "pitch", "yaw"]
#: default order of the Pade approximant of the reflex delay in :func:`state_space`
PADE_ORDER = 3


@dataclass
class LinearModel:
    M: np.ndarray
    K: np.ndarray
    D: np.ndarray
    C: np.ndarray
    N: np.ndarray
    Mr: np.ndarray
    Kr: np.ndarray
    Dr: np.ndarray
    theta_rows: np.ndarray       # (n_inc, n): d theta / dq
    inputs: dict[str, np.ndarray]  # name -> generalised force per unit seat acceleration (n,)
    inceptor_names: list[str]
    inceptor_own: list[tuple[float, float, float]]  # (J_hinge, R, K) of each inceptor axis
    lever_length: float
    static_residual: float
    hinge_dirs: np.ndarray | None = None  # (n_inc, n): inceptor coordinates per unit hinge rotation
    axis_lengths: np.ndarray | None = None  # pivot-to-grip length per inceptor axis [m]
    tilt: dict | None = None  # rotational axis -> generalised force per unit seat rotation angle (gravity tilt)
    K_reflex: np.ndarray | None = None  # reflex share K_r of K (n, n); K - K_r is the intrinsic part
    D_reflex: np.ndarray | None = None  # reflex share D_r of D (n, n)
    delay_s: float = 0.0                # reflex delay tau [s] (several delays: the largest)
    #: several distinct reflex delays (case reflex.delays_s): per delay (tau_g [s], K_r,g, D_r,g (n, n)),
    #: sum_g K_r,g = K_reflex, sum_g D_r,g = D_reflex; None: one delay, ``delay_s``, on all of K_reflex
    reflex_groups: tuple | None = None

    @property
    def Kr_reflex(self) -> np.ndarray:
        return np.zeros_like(self.Kr) if self.K_reflex is None else self.N.T @ self.K_reflex @ self.N

    @property
    def Dr_reflex(self) -> np.ndarray:
        return np.zeros_like(self.Dr) if self.D_reflex is None else self.N.T @ self.D_reflex @ self.N

    def delay_groups(self) -> list[tuple[float, np.ndarray, np.ndarray]]:
        """The reflex share per distinct delay: [(tau_g [s], K_r,g, D_r,g)] on the full coordinates
        (one entry, (delay_s, K_reflex, D_reflex), without ``reflex_groups``; [] without a reflex share)."""
        if self.reflex_groups is not None:
            return [(float(t), Kg, Dg) for t, Kg, Dg in self.reflex_groups]
        if self.K_reflex is None:
            return []
        return [(float(self.delay_s), self.K_reflex, self.D_reflex)]

    def undelayed(self) -> "LinearModel":
        """The same model with every reflex delay set to 0."""
        return dataclasses.replace(self, delay_s=0.0, reflex_groups=None)

    @property
    def has_delay(self) -> bool:
        return any(t > 0 and bool(np.any(Kg) or np.any(Dg)) for t, Kg, Dg in self.delay_groups())

    def _delayed_reduced(self):
        """[(tau_g, N^T K_r,g N, N^T D_r,g N)] of the groups with tau_g > 0 (one group: Kr_reflex, Dr_reflex)."""
        if self.reflex_groups is None:
            return [(float(self.delay_s), self.Kr_reflex, self.Dr_reflex)] if self.delay_s > 0 else []
        return [(t, self.N.T @ Kg @ self.N, self.N.T @ Dg @ self.N) for t, Kg, Dg in self.delay_groups() if t > 0]

    def dynamic_stiffness(self, w) -> np.ndarray:
        """Reduced dynamic stiffness K_i + sum_g e^{-j w tau_g} K_r,g + j w (D_i + sum_g e^{-j w tau_g}
        D_r,g) - w^2 M at angular frequency ``w`` [rad/s] (one delay: K_i + e^{-j w tau} K_r + ...)."""
        if self.reflex_groups is None:
            Kd, Dd = self.Kr_reflex, self.Dr_reflex
            z = np.exp(-1j * w * self.delay_s)
            return (self.Kr - Kd + z * Kd) + 1j * w * (self.Dr - Dd + z * Dd) - w ** 2 * self.Mr
        Z = self.Kr + 1j * w * self.Dr - w ** 2 * self.Mr
        for tau, Kd, Dd in self._delayed_reduced():
            Z = Z + (np.exp(-1j * w * tau) - 1) * (Kd + 1j * w * Dd)
        return Z

    @property
    def dof(self) -> int:
        return self.N.shape[1]


def angles_from_rotations(system, inc, R_inc, R_gimbal=None) -> np.ndarray:
    """Angles (T, k) of inceptor ``inc`` from rotation matrices (T, 3, 3) of its body (and of the
    cyclic's gimbal): rotation vector of R R_model^T projected on the inceptor axes; cyclic: roll
    of the gimbal about x (seat), then pitch of the stick about the gimbal's y."""
    R_inc = np.asarray(R_inc, float).reshape(-1, 3, 3)
    dR = R_inc @ system.model_frame[inc.name][1].T
    if inc.kind == "collective":
        return (Rotation.from_matrix(dR).as_rotvec() @ np.asarray(inc.axes[0]))[:, None]
    Rg = np.asarray(R_gimbal, float).reshape(-1, 3, 3)
    roll = Rotation.from_matrix(Rg).as_rotvec() @ np.asarray(inc.axes[0])
    pitch = Rotation.from_matrix(np.transpose(Rg, (0, 2, 1)) @ dR).as_rotvec() @ np.asarray(inc.axes[1])
    return np.column_stack([roll, pitch])


def _angles_of(system, q, inc) -> np.ndarray:
    Rg = system.pose(q, inc.gimbal_name)[1] if inc.kind == "cyclic" else None
    return angles_from_rotations(system, inc, system.pose(q, inc.name)[1], Rg)[0]


def inceptor_angles(system, q, *, all_inceptors: bool = False) -> np.ndarray:
    """Inceptor rotation(s) [rad] relative to the operating position, about its axes; of the first
    inceptor, or of all of them in order (``all_inceptors``)."""
    incs = system.inceptors if all_inceptors else [system.inceptor]
    return np.concatenate([_angles_of(system, q, inc) for inc in incs])


def _rigid_motion_vectors(system, q):
    """Generalised displacement of all coordinates per unit rigid seat translation / rotation."""
    n = system.n
    out = {}
    for name, e in AXES.items():
        r = np.zeros(n)
        for b, idx in system.ltg.items():
            r[idx[:3]] = e
        out[name] = r
    eps = 1e-7
    for name, e in ROT_AXES.items():
        Rd = Rotation.from_rotvec(e * eps).as_matrix()
        r = np.zeros(n)
        for b, idx in system.ltg.items():
            c, R = system.pose(q, b)
            ref = system.ref[b]
            pos_new = Rd @ c
            ep_cur = ref[3:7] + q[idx[3:7]]
            from pilotsim.backend.exudyn_backend import matrix_to_quat
            ep_new = matrix_to_quat(Rd @ R)
            if ep_new @ ep_cur < 0:
                ep_new = -ep_new
            ep_new *= np.linalg.norm(ep_cur)
            r[idx[:3]] = (pos_new - c) / eps
            r[idx[3:7]] = (ep_new - ep_cur) / eps
        out[name] = r
    return out


def _hinge_dirs(system, q, inc=None) -> np.ndarray:
    """Generalised displacement of the inceptor body (and gimbal) per unit rotation about each
    inceptor axis, all other bodies fixed."""
    from pilotsim.backend.exudyn_backend import matrix_to_quat

    inc = system.inceptor if inc is None else inc
    eps = 1e-7
    out = np.zeros((len(inc.axes), system.n))
    for k, ax in enumerate(inc.axes):
        moved = [inc.name] + ([inc.gimbal_name] if inc.kind == "cyclic" and k == 0 else [])
        if inc.kind == "cyclic" and k == 1:
            _, Rg = system.pose(q, inc.gimbal_name)
            ax = Rg @ ax
        Rd = Rotation.from_rotvec(np.asarray(ax) * eps).as_matrix()
        for b in moved:
            idx = system.ltg[b]
            c, R = system.pose(q, b)
            ep = system.ref[b][3:7] + q[idx[3:7]]
            ep_new = matrix_to_quat(Rd @ R)
            if ep_new @ ep < 0:
                ep_new = -ep_new
            out[k, idx[:3]] = (inc.pivot + Rd @ (c - inc.pivot) - c) / eps
            out[k, idx[3:7]] = (ep_new * np.linalg.norm(ep) - ep) / eps
    return out


def linearize(system, q, lam, *, bound_rule: str | None = None) -> LinearModel:
    """Full linearisation of ``system`` at the equilibrium (q, lambda_static).

    ``bound_rule``: reflex gain of muscles on an activation bound ('half', 'stretch', 'zero'; default
    the backend's BOUND_RULE, see its docstring). The reflex delays are the system's per-muscle
    ``reflex_delays_s`` (case ``reflex.delay_s`` and ``reflex.delays_s``): one distinct delay gives
    ``delay_s`` on the whole reflex share (as before per-muscle delays existed); several give
    ``reflex_groups``, the reflex share split per delay."""
    from pilotsim.backend.exudyn_backend import BOUND_RULE

    if system.inceptor is None:
        raise SolveError("linearisation: the system has no inceptor")
    r0 = system.residual(q, lam=lam)[0]
    M = system.mass_matrix(q)
    parts = system.linear_parts(q, lam, bound_rule=bound_rule or BOUND_RULE)
    K = parts["K_rest"] + parts["K_i"] + parts["K_r"]
    D = parts["D_rest"] + parts["D_i"] + parts["D_r"]
    C = system.C(q)
    N = null_space(C, rcond=1e-10)
    if N.shape[1] == 0:
        raise SolveError("linearisation: the constrained system has no degree of freedom")
    Mr, Kr, Dr = N.T @ M @ N, N.T @ K @ N, N.T @ D @ N
    # inceptor angle rows by central differences
    n = system.n
    th0 = inceptor_angles(system, q, all_inceptors=True)
    rows = np.zeros((len(th0), n))
    h = 1e-7
    for j in range(n):
        qp, qm = q.copy(), q.copy()
        qp[j] += h
        qm[j] -= h
        rows[:, j] = (inceptor_angles(system, qp, all_inceptors=True)
                      - inceptor_angles(system, qm, all_inceptors=True)) / (2 * h)
    rig = _rigid_motion_vectors(system, q)
    inputs = {k: -M @ v for k, v in rig.items()}
    # gravity tilt: a seat rotation theta about e turns gravity in the seat frame by -theta, i.e.
    # every body gets -theta m (e x g) at its CoM: the load of a rigid translation along e x g
    tilt = {}
    for k, e in ROT_AXES.items():
        v = np.cross(e, system.g)
        r = np.zeros(system.n)
        for b, idx in system.ltg.items():
            r[idx[:3]] = v
        tilt[k] = -M @ r
    own, names, lengths = [], [], []
    for inc in system.inceptors:
        names += inc.signal_names
        lengths += [inc.length] * len(inc.axes)
        for k in range(len(inc.axes)):
            if inc.kind == "collective":
                d = inc.com - inc.pivot
                a = inc.axes[0]
                J = float(a @ inc.inertia_com @ a + inc.mass * (d @ d - (d @ a) ** 2))
            else:
                J = float(inc.spec.axis_params(["roll", "pitch"][k])[0])
            own.append((J, float(inc.damping[k]), float(inc.stiffness[k])))
    inc = system.inceptor
    scale = max(1.0, float(np.abs(system.forces(q)).max()))
    groups = parts.get("reflex_groups") or []
    if len(groups) > 1:
        delay, rgroups = max(t for t, _, _ in groups), tuple(groups)
    else:
        delay = groups[0][0] if groups else float(getattr(system, "reflex_delay_s", 0.0))
        rgroups = None
    return LinearModel(M, K, D, C, N, Mr, Kr, Dr, rows, inputs, names, own, inc.length,
                       float(np.abs(r0).max() / scale),
                       np.vstack([_hinge_dirs(system, q, ic) for ic in system.inceptors]), np.array(lengths),
                       tilt, parts["K_r"], parts["D_r"], float(delay), rgroups)


@dataclass
class Impedance:
    names: list[str]
    J: np.ndarray  # (k, k) [kg m^2]
    K: np.ndarray  # [N m/rad]
    R: np.ndarray  # [N m s/rad]
    J_pilot: np.ndarray
    K_pilot: np.ndarray
    R_pilot: np.ndarray
    K_reflex: np.ndarray | None = None  # condensed reflex share of K (delayed by delay_s) [N m/rad]
    R_reflex: np.ndarray | None = None  # condensed reflex share of the undelayed R [N m s/rad]
    delay_s: float = 0.0                # R above is the low-frequency R_i + R_r - delay_s K_r
    #: several delays: per delay (tau_g [s], K_r,g, R_r,g) condensed (sums K_reflex, R_reflex); R
    #: above is then R_i + R_r - sum_g tau_g K_r,g; None: one delay, delay_s
    reflex_groups: tuple | None = None

    def _groups(self):
        if self.reflex_groups is not None:
            return list(self.reflex_groups)
        Kd = np.zeros_like(self.K) if self.K_reflex is None else self.K_reflex
        Rd = np.zeros_like(self.R) if self.R_reflex is None else self.R_reflex
        return [(float(self.delay_s), Kd, Rd)]

    def effective(self, freqs_hz) -> tuple[np.ndarray, np.ndarray]:
        """Frequency-dependent (K_eff, R_eff) (nf, k, k): real part and imaginary part / omega of the
        condensed K_i + sum_g e^{-j w tau_g} K_r,g + j w (R_i + sum_g e^{-j w tau_g} R_r,g) (the
        inertia is J; one delay: K_i + e^{-j w tau} K_r + ...)."""
        w = 2 * math.pi * np.asarray(freqs_hz, float)
        groups = self._groups()
        Kd = sum(Kg for _, Kg, _ in groups)
        Rd = sum(Rg for _, _, Rg in groups)
        R0 = self.R + sum(t * Kg for t, Kg, _ in groups)  # undelayed total R
        Ke, Re = [], []
        for wi in w:
            zK = sum(np.exp(-1j * wi * t) * Kg for t, Kg, _ in groups)
            zR = sum(np.exp(-1j * wi * t) * Rg for t, _, Rg in groups)
            Z = (self.K - Kd + zK) + 1j * wi * (R0 - Rd + zR)
            Ke.append(Z.real)
            Re.append(Z.imag / wi if wi > 0 else self.R)
        return np.array(Ke), np.array(Re)

    @staticmethod
    def _fz(J, K, R):
        """Undamped natural frequency and damping ratio per inceptor axis from the diagonal of J, K,
        R; NaN where K_ii <= 0 (no restoring stiffness: no resonance, see :attr:`stable`)."""
        Jd, Kd, Rd = np.diag(J), np.diag(K), np.diag(R)
        ok = Kd > 0
        Kp = np.where(ok, Kd, 1.0)
        f = np.where(ok, np.sqrt(Kp / Jd) / (2 * math.pi), np.nan)
        z = np.where(ok, Rd / (2 * np.sqrt(Kp * Jd)), np.nan)
        return f, z

    @property
    def f_hz(self):
        return self._fz(self.J, self.K, self.R)[0]

    @property
    def zeta(self):
        return self._fz(self.J, self.K, self.R)[1]

    @property
    def stable(self) -> bool:
        """Static stability of the equivalent impedance: K (symmetric part) positive definite, i.e.
        the pilot and lever return to the operating point after a small deflection. False means
        that the linear BDFT of this setting is not a steady-state response."""
        return stiffness_stable(self.K)


def stiffness_stable(K) -> bool:
    """True when the (k x k) equivalent stiffness ``K`` has a positive-definite symmetric part."""
    K = np.atleast_2d(np.asarray(K, float))
    if not np.all(np.isfinite(K)):
        return False
    return bool(np.linalg.eigvalsh(0.5 * (K + K.T)).min() > 0)


def equivalent_impedance(lm: LinearModel) -> Impedance:
    """Guyan condensation onto the inceptor angle(s) (see module docstring)."""
    cr = lm.theta_rows @ lm.N  # (k, d)
    k = cr.shape[0]
    Tt = np.linalg.pinv(cr)  # d x k: z = Tt theta moves theta by unit amounts
    To = null_space(cr)      # d x (d-k)
    B = np.hstack([Tt, To])
    Mb, Kb, Db = B.T @ lm.Mr @ B, B.T @ lm.Kr @ B, B.T @ lm.Dr @ B
    if To.shape[1]:
        Kyy, Kyt = Kb[k:, k:], Kb[k:, :k]
        try:
            X = -np.linalg.solve(Kyy, Kyt)
        except np.linalg.LinAlgError:
            raise SolveError("impedance: the arm coordinates other than the inceptor angle have no "
                             "stiffness (singular K_yy); add activation or passive joint stiffness") from None
        Psi = np.vstack([np.eye(k), X])
    else:
        Psi = np.eye(k)
    J, K, R = (Psi.T @ A @ Psi for A in (Mb, Kb, Db))
    Kx, Rx = (Psi.T @ B.T @ A @ B @ Psi for A in (lm.Kr_reflex, lm.Dr_reflex))
    tau = float(lm.delay_s)
    groups = None
    if lm.reflex_groups is None:
        R = R - tau * Kx  # low-frequency damping with the delay (module docstring)
    else:  # per delay: R = R_i + R_r - sum_g tau_g K_r,g
        groups = tuple((t, Psi.T @ B.T @ (lm.N.T @ Kg @ lm.N) @ B @ Psi, Psi.T @ B.T @ (lm.N.T @ Dg @ lm.N) @ B @ Psi)
                       for t, Kg, Dg in lm.delay_groups())
        for t, Kg, _ in groups:
            R = R - t * Kg
    own = np.array(lm.inceptor_own)
    Jl, Rl, Kl = np.diag(own[:, 0]), np.diag(own[:, 1]), np.diag(own[:, 2])
    return Impedance(lm.inceptor_names, J, K, R, J - Jl, K - Kl, R - Rl, Kx, Rx, tau, groups)


def _pade_ss(tau: float, order: int):
    """(A, B, C, D) of the order-``order`` Pade approximant of e^{-s tau} (SISO)."""
    num, den = ct.pade(tau, order)
    P = ct.ss(ct.tf(num, den))
    return (np.atleast_2d(P.A), np.atleast_2d(P.B), np.atleast_2d(P.C), np.atleast_2d(P.D))


def state_space(lm: LinearModel, *, inputs=INPUTS, gravity_tilt: bool = True,
                pade_order: int = PADE_ORDER) -> ct.StateSpace:
    """Seat accelerations [m/s^2, rad/s^2] -> inceptor angle(s) [rad], hand torque(s) on the
    inceptor [N m] and tangential grip force(s) [N] (python-control, named signals).

    With a reflex delay (``lm.delay_s`` > 0 and a reflex share) the delayed reflex forces
    w = [N^T; S] (K_r N z + D_r N zdot) (reduced coordinates and hand-torque rows) pass through a
    Pade approximant of order ``pade_order`` (states ``pade{i}``); without, the model is the
    undelayed M, K, D one."""
    d = lm.dof
    Minv = np.linalg.inv(lm.Mr)
    S = lm.hinge_dirs
    k = (lm.theta_rows @ lm.N).shape[0]
    delayed = lm.has_delay and pade_order > 0
    # the delayed reflex shares (one per distinct delay > 0; zero-delay shares stay undelayed)
    dg = [(t, Kg, Dg) for t, Kg, Dg in lm.delay_groups() if t > 0] if delayed else []
    if lm.reflex_groups is None:
        Kr_i, Dr_i = (lm.Kr - lm.Kr_reflex, lm.Dr - lm.Dr_reflex) if delayed else (lm.Kr, lm.Dr)
        SK = S @ (lm.K - lm.K_reflex if delayed else lm.K) @ lm.N
        SD = S @ (lm.D - lm.D_reflex if delayed else lm.D) @ lm.N
    else:
        Kdel = sum((Kg for _, Kg, _ in dg), np.zeros_like(lm.K))
        Ddel = sum((Dg for _, _, Dg in dg), np.zeros_like(lm.D))
        Kr_i, Dr_i = lm.Kr - lm.N.T @ Kdel @ lm.N, lm.Dr - lm.N.T @ Ddel @ lm.N
        SK, SD = S @ (lm.K - Kdel) @ lm.N, S @ (lm.D - Ddel) @ lm.N
    Bf = np.column_stack([lm.N.T @ lm.inputs[i] for i in inputs])
    nu = len(inputs)
    # mechanical states x = [z, zd] (+ Pade states xi); zdd = Minv (-Kr_i z - Dr_i zd - w_d[:d] + Bf u)
    if delayed:
        nch = d + k
        P = np.vstack([lm.N.T, S])
        I = np.eye(nch)
        # per delay g: xi_g' = A_xi,g xi_g + B_xi,g Wz_g x, its delayed force C_xi,g xi_g + D_xi,g Wz_g x
        blocks = []
        for t, Kg, Dg in dg:
            Ap, Bp, Cp, Dp = _pade_ss(float(t), int(pade_order))
            Wz = np.hstack([P @ Kg @ lm.N, P @ Dg @ lm.N])  # (nch, 2d)
            blocks.append((np.kron(I, Ap), np.kron(I, Bp) @ Wz, np.kron(I, Cp), np.kron(I, Dp) @ Wz))
        A_xi = scipy.linalg.block_diag(*[b[0] for b in blocks])
        BW_xi = np.vstack([b[1] for b in blocks])
        npd = A_xi.shape[0]
        # w_d = sum_g (C_xi,g xi_g + D_xi,g Wz_g x)
        Wd = np.hstack([sum(b[3] for b in blocks)] + [b[2] for b in blocks])   # (nch, 2d + npd)
    else:
        npd = 0
        Wd = np.zeros((0, 2 * d))
    ns = 2 * d + npd
    Zdd = np.hstack([-Minv @ Kr_i, -Minv @ Dr_i, np.zeros((d, npd))])
    if delayed:
        Zdd = Zdd - Minv @ Wd[:d]
    A = np.zeros((ns, ns))
    A[:d, d:2 * d] = np.eye(d)
    A[d:2 * d] = Zdd
    if delayed:
        A[2 * d:, :2 * d] = BW_xi
        A[2 * d:, 2 * d:] = A_xi
    B = np.zeros((ns, nu))
    B[d:2 * d] = Minv @ Bf
    rot = [j for j, i in enumerate(inputs) if i in ROT_AXES] if (gravity_tilt and lm.tilt) else []
    cr = lm.theta_rows @ lm.N
    C_th = np.hstack([cr, np.zeros((k, ns - d))])
    # hand torque on the inceptor about each axis: the virtual work of the grip reaction along the
    # hinge rotation s (the hinge reaction does no work along s): T = s^T (M qdd + K dq + D dqd - f_u u),
    # restricted to the inceptor's coordinates (the first-order change of s times the static grip
    # load is neglected); with the delay, s^T (K_r dq + D_r dqd) is the delayed w_d[d:].
    SMN = S @ lm.M @ lm.N
    C_T = SMN @ A[d:2 * d] + np.hstack([SK, SD, np.zeros((k, npd))])
    if delayed:
        C_T = C_T + Wd[d:]
    D_T = SMN @ B[d:2 * d] - np.column_stack([S @ lm.inputs[i] for i in inputs])
    # tangential grip force = hand torque / lever length (grip at the lever end)
    Lg = (lm.axis_lengths if lm.axis_lengths is not None else np.full(k, lm.lever_length))[:, None]
    Cm = np.vstack([C_th, C_T, C_T / Lg])
    Dm = np.vstack([np.zeros((k, nu)), D_T, D_T / Lg])
    outs = ([f"theta_{n}" for n in lm.inceptor_names] + [f"torque_{n}" for n in lm.inceptor_names]
            + [f"grip_force_{n}" for n in lm.inceptor_names])
    states = [f"z{i}" for i in range(d)] + [f"zd{i}" for i in range(d)] + [f"pade{i}" for i in range(npd)]
    if rot:
        # augment: seat angle and rate per rotational input (theta'' = alpha); the tilt load enters
        # the zdd equation and, through the hand-torque rows, the torque outputs
        nr = len(rot)
        Ft = np.column_stack([lm.N.T @ lm.tilt[inputs[j]] for j in rot])  # d x nr
        A_zth = np.zeros((ns, nr))
        A_zth[d:2 * d] = Minv @ Ft
        A = np.block([[A, A_zth, np.zeros((ns, nr))],
                      [np.zeros((nr, ns)), np.zeros((nr, nr)), np.eye(nr)],
                      [np.zeros((nr, ns)), np.zeros((nr, nr)), np.zeros((nr, nr))]])
        Bx = np.zeros((2 * nr, nu))
        for m, j in enumerate(rot):
            Bx[nr + m, j] = 1.0
        B = np.vstack([B, Bx])
        # hand torque rows: s^T (M N zdd + ...) - s^T f_u u - s^T F_tilt theta
        St = np.column_stack([S @ lm.tilt[inputs[j]] for j in rot])        # k x nr
        C_T_th = SMN @ (Minv @ Ft) - St
        zero_rate = np.zeros((k, nr))
        Cm = np.hstack([Cm, np.vstack([np.zeros((k, nr)), C_T_th, C_T_th / Lg]),
                        np.vstack([zero_rate, zero_rate, zero_rate])])
        states += [f"seat_{inputs[j]}" for j in rot] + [f"seat_{inputs[j]}_rate" for j in rot]
    return ct.ss(A, B, Cm, Dm, inputs=[f"acc_{i}" for i in inputs], outputs=outs, states=states)


def frequency_response(lm: LinearModel, freqs_hz, *, input_axis="z", output=0, displacement=False,
                       gravity_tilt: bool = True):
    """Complex response of inceptor angle ``output`` to seat acceleration (or displacement); for
    rotational axes the seat angle is alpha / (j w)^2 and the gravity tilt is included. The reflex
    delay enters exactly (e^{-j w tau} on the reflex share, :meth:`LinearModel.dynamic_stiffness`)."""
    w = 2 * math.pi * np.asarray(freqs_hz, float)
    f_r = lm.N.T @ lm.inputs[input_axis]
    t_r = (lm.N.T @ lm.tilt[input_axis]) if (gravity_tilt and lm.tilt and input_axis in ROT_AXES) else None
    cr = (lm.theta_rows @ lm.N)[output]
    H = np.empty(len(w), complex)
    for i, wi in enumerate(w):
        rhs = f_r if t_r is None else f_r - t_r / wi ** 2
        H[i] = cr @ np.linalg.solve(lm.dynamic_stiffness(wi), rhs)
    if displacement:
        H = H * (-(w ** 2))
    return H
