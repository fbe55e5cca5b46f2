"""The Exudyn adapter: the ONLY module of pilotsim that imports exudyn.

:class:`ExudynSystem` builds an Exudyn multibody system from a :class:`~pilotsim.model.assembly.PilotModel`
(Euler-parameter rigid bodies, joints, Pennestri muscles as spring-damper connectors with a
symbolic user function, inceptor on a hinge or gimbal with springs/dampers, gravity and seat
acceleration as mass-proportional loads in the seat frame) and offers what the numeric stages
need: coordinates and poses, constraint residuals and Jacobians, mass matrix, generalised forces,
muscle lengths, static solves, full linearisation and fixed-step time integration.

Traps handled here (see the project notes on Exudyn 1.13.6): Newton Jacobians and
``ComputeLinearizedSystem`` omit the constraint-force stiffness d(C_q^T lambda)/dq, so the
stiffness matrix is taken as the finite-difference derivative of the full static residual;
``ComputeJacobianAE`` accumulates, so the Jacobian is reset before each call; the static solver
calls time user functions with its pseudo-time, so excitation is gated by a symbolic variable;
Lagrange multipliers have opposite signs in the static and dynamic solvers.

Linearisation of the muscles (issue 14.4). The muscle forces are not differentiated numerically:
:meth:`ExudynSystem.muscle_linear_parts` evaluates, at (q, qdot), the muscle lengths l(q), their
Jacobian B = dl/dq and Hessians d2l/dq2 in closed form from Exudyn's own Euler-parameter
kinematics (Exudyn's rotation matrix is the *unnormalised* quadratic form A(e), so the point
Hessians are constant; checked against Exudyn's marker positions off the |e| = 1 manifold), and the
partial derivatives of the Hill law with the reflex (:func:`pilotsim.model.muscle_law.law_derivatives`):

    K_m = B^T diag(dF/dl) B + sum_i F_i d2l_i/dq2,      D_m = B^T diag(dF/dldot) B  (symmetric)

Each is split into an intrinsic part (the law at the activation a, incl. the geometric term) and
a reflex part (F0 f1 f2 g kp/L0 and F0 f1 f2 g kd/V0, g the activation-clip factor), which the
linear stage needs for the reflex delay. Everything else (constraint-force stiffness, gravity,
seat elements, inceptor springs and dampers) is taken as before from Exudyn with the muscles
switched off (F0 = 0 in their connectors): K_rest by central differences of the full static
residual f(q) - C_q^T lambda, D_rest from Exudyn's Jacobian (native elements: analytic).

Activation clip a = clip(a0 + r, 0, 1), r the reflex term (0 at the operating point): the reflex
derivative is 0 on the side the clip cuts. Rule (:func:`reflex_gain_factor`, :data:`BOUND_RULE`):
a muscle strictly inside (0, 1) has its full gains; one strictly outside none; one *on* a bound
(|a_pre - bound| <= BOUND_TOL = 1e-4; typical for a0 = 0 from the static optimisation) gets **half** its
gains by default ('half'): it is a half-wave rectifier of the reflex signal, max(r, 0) =
r/2 + |r|/2, and |r| has no component at the excitation frequency, so for a sinusoidal motion
of *any* amplitude the fundamental of its reflex force is exactly half the unclipped one (the
describing function of the rectifier is 1/2; the rest is a DC shift and even harmonics). This is
what the time-domain runs do, and it is also what central differences gave before, but now by
rule, independent of the step and of its sign. 'stretch' (the stretch-side value: full gain at
a0 = 0, none at a0 = 1) and 'zero' (none at either bound) are available for bounds studies.
BOUND_TOL is 1e-4 of activation, not round-off: in the full pilot the reflex reference lengths are
those of the arm-only IK posture and the composed equilibrium differs from it by micrometres, so a
muscle with a0 = 0 has a_pre = kp (l - l_ref)/L0 of +-1e-8..6e-6 (measured on
``full_pilot_two_arms``, 24 of 54 muscles). With a tolerance of 1e-9 these were classed by the sign
of that offset as fully in (g = 1) or out (g = 0), while a run of any practical amplitude sees the
rectifier (g = 1/2): the two-arm pilot's lever response at 2 Hz was 1.96 dB below the direct run
(0.23 dB with the rule applied). 1e-4 is well below the reflex modulation of the direct runs
(kp dl/L0 of order 1e-3 for mm muscle excursions) and below the smallest non-zero a0 of the
shipped arm-only cases (3.7e-4, collective at 90 %), whose linear models it leaves unchanged.

Seat rotation (issue 15; docs/methods.md 5.1): an :class:`Excitation` with ``rotational`` set makes
the system put every ``base`` attachment on a driven *cockpit* body (Tait-Bryan node at the seat
point, its six coordinates tied to the ground by coordinate constraints, the rotation axis's one
following theta(t) at position and velocity level) instead of the ground; gravity stays inertial.
The run starts rigidly turning at theta'(0) (at rest relative to the seat); :meth:`ExudynSystem.simulate`
returns poses and the lever rotation in the seat (cockpit) frame. Not with a delayed reflex or with
multi-point/wrapped paths on the base (their numpy kinematics assume a fixed base; refused).

Reflex delay (issue 14.5): with ``reflex_delay_s`` > 0 the muscle user function takes the reflex
term from the connector's ``damping`` parameter (unused by a spring-damper with a force user
function; stored shifted by :data:`DELAY_OFFSET` because Exudyn rejects negative values),
a = clip(a0 + r, 0, 1), and :meth:`ExudynSystem.simulate` writes r(t + dt - tau) =
kp (l - l_ref)/L0 + kd ldot/V0 of the delayed state into it before each step, from a ring buffer of
the muscle lengths and rates computed in numpy from the coordinates (linear interpolation between
stored steps; before t = 0 the initial state). The zero-delay path is unchanged (reflex in the
symbolic function).

Per-muscle delays (issue 18): the delay is a per-muscle array of the system,
``reflex_delays_s`` (given at construction, from the operating point: each muscle's
``Muscle.reflex_delay_s`` from the case's ``reflex.delays_s``, else the case's ``reflex.delay_s``;
without it every muscle has the scalar ``reflex_delay_s``). Muscles with
tau_i = 0 keep the undelayed path (reflex of the current state in their user function, and in
the Jacobian of the multi-point path object) in the same system as delayed ones; only the delayed
muscles read their reflex term from ``damping``, which the pre-step writes from the one ring
buffer (as long as the longest delay) at each muscle's own t + dt - tau_i. Every tau_i > 0 must
be >= dt. :meth:`ExudynSystem.muscle_linear_parts` also returns the reflex share per distinct
delay (``reflex_groups``) for the linear stage.
"""
from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg

os.environ.setdefault("OMP_NUM_THREADS", "1")
# Exudyn's build without parameter range checks is 30-40 % faster on the direct runs; set
# PILOTSIM_EXUDYN_CHECKS=1 to use the checked build when debugging a model.
if os.environ.get("PILOTSIM_EXUDYN_CHECKS", "0") != "1" and "exudyn" not in sys.modules:
    sys.exudynFast = True
import contextlib  # noqa: E402
import warnings  # noqa: E402
import io  # noqa: E402

with contextlib.redirect_stdout(io.StringIO()):  # Exudyn announces the fast build on stdout
    import exudyn as exu  # noqa: E402
from exudyn.advancedUtilities import CreateSymbolicUserFunction  # noqa: E402
from exudyn.utilities import (  # noqa: E402
    LoadMassProportional, LoadTorqueVector, MarkerBodyMass, MarkerBodyPosition, MarkerBodyRigid,
    ObjectConnectorRigidBodySpringDamper, ObjectConnectorSpringDamper, ObjectGenericODE2, ObjectJointGeneric, SensorBody,
    SensorNode,
    SensorObject,
    RigidBodyInertia,
)

from pilotsim.errors import DataWarning, ModelError, SolveError  # noqa: E402
from pilotsim.model.muscle_law import LawSet, law_of, make_law, make_law_lean, thelen_rigid_symbolic  # noqa: E402
from pilotsim.model.muscle_law import evaluate as law_evaluate  # noqa: E402
from pilotsim.model.wrapping import surface_wrap  # noqa: E402
from pilotsim.model import wrapping as _wrapping  # noqa: E402

esym = exu.symbolic
CUR = exu.ConfigurationType.Current
INI = exu.ConfigurationType.Initial
EXUDYN_VERSION = exu.__version__


def _simulation_settings():
    """``exu.SimulationSettings`` that write no file: by default Exudyn writes every solve's
    solution to ``solution/coordinatesSolution.txt`` in the working folder
    (``solution.file.write``, formerly ``solutionSettings.writeSolutionToFile``). The sensors of
    the direct runs keep their data in memory (``storeInternal=True, writeToFile=False``)."""
    s = exu.SimulationSettings()
    s.solution.file.write = False
    return s


def quat_to_matrix(ep) -> np.ndarray:
    """Rotation matrix of (possibly unnormalised) Euler parameters [e0, e1, e2, e3]."""
    e0, e1, e2, e3 = ep.tolist() if isinstance(ep, np.ndarray) else (float(x) for x in ep)
    n = 1.0 / math.sqrt(e0 * e0 + e1 * e1 + e2 * e2 + e3 * e3)
    e0, e1, e2, e3 = e0 * n, e1 * n, e2 * n, e3 * n
    return np.array([
        [1 - 2 * (e2 * e2 + e3 * e3), 2 * (e1 * e2 - e0 * e3), 2 * (e1 * e3 + e0 * e2)],
        [2 * (e1 * e2 + e0 * e3), 1 - 2 * (e1 * e1 + e3 * e3), 2 * (e2 * e3 - e0 * e1)],
        [2 * (e1 * e3 - e0 * e2), 2 * (e2 * e3 + e0 * e1), 1 - 2 * (e1 * e1 + e2 * e2)],
    ])


def quat_to_matrix_derivatives(ep) -> tuple[np.ndarray, np.ndarray]:
    """R of :func:`quat_to_matrix` and its derivatives dR/de_k (shape (4, 3, 3)) with respect to
    the unnormalised Euler parameters e (R depends on e / |e| only)."""
    e = np.asarray(ep, float)
    ne = math.sqrt(float(e @ e))
    u0, u1, u2, u3 = (e / ne).tolist()
    R = quat_to_matrix(e)
    dRu = 2.0 * np.array([  # dR/du_l of the unit-quaternion formula
        [[0.0, -u3, u2], [u3, 0.0, -u1], [-u2, u1, 0.0]],
        [[0.0, u2, u3], [u2, -2 * u1, -u0], [u3, u0, -2 * u1]],
        [[-2 * u2, u1, u0], [u1, 0.0, u3], [-u0, u3, -2 * u2]],
        [[-2 * u3, -u0, u1], [u0, -2 * u3, u2], [u1, u2, 0.0]],
    ])
    u = np.array([u0, u1, u2, u3])
    P = (np.eye(4) - np.outer(u, u)) / ne  # du/de
    return R, np.einsum("lij,lk->kij", dRu, P)


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


def matrix_to_rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vector of a rotation matrix (scipy convention)."""
    from scipy.spatial.transform import Rotation
    return Rotation.from_matrix(np.asarray(R, float)).as_rotvec()


def _frame_from(x: np.ndarray) -> np.ndarray:
    """Rotation matrix whose first column is ``x``."""
    x = x / np.linalg.norm(x)
    ref = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    y = np.cross(ref, x)
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def _symbolic_generic_force(mbs, fn, item, n: int):
    """Exudyn symbolic ``forceUserFunction`` of the ObjectGenericODE2 ``item`` recorded from ``fn``
    (mbs, t, itemNumber, q, q_t) with q, q_t symbolic vectors of length ``n``: Exudyn's
    CreateSymbolicUserFunction records vector arguments with length 0, and indexing them beyond
    that crashes the recording (1.13.6, fast build without range checks)."""
    args = {"mbs": mbs, "t": esym.Real("t", 0.0), "itemNumber": esym.Real("itemNumber", 0),
            "q": esym.Vector("q", [0.0] * n), "q_t": esym.Vector("q_t", [0.0] * n)}
    rec = esym.GetRecording()
    esym.SetRecording(True)
    try:
        ret = fn(**args)
    finally:
        esym.SetRecording(rec)
    fd = {"functionName": fn.__name__, "argList": list(args.values()),
          "argTypeList": ["MainSystem", "Real", "Index", "StdVector", "StdVector"],
          "returnValue": ret, "returnType": "StdVector"}
    sf = esym.UserFunction()
    sf.SetUserFunctionFromDict(mbs, fd, "forceUserFunction", item, "None")
    return sf


def _muscle_uf(L0: float, V0: float, symbolic: bool, l_ref: float | None = None, delayed: bool = False,
               gains=None, index: int = 0, law=None):
    """Spring-force user function of one muscle (``law``: its pilotsim.model.muscle_law law; None
    or Pennestri2007: the Pennestri law on L0, V0; Thelen2003 rigid: the same expression tree for
    symbolic and Python, :func:`pilotsim.model.muscle_law.thelen_rigid_symbolic`; a compliant
    tendon has no symbolic form: Python only, the caller passes ``symbolic=False``).

    Connector parameters carry the run-time values: ``stiffness`` = F0, ``force`` = baseline
    activation a0; ``referenceLength`` = L0, so deltaL = l - L0. The reflex reference length
    l_ref (default L0) is a constant of the function (a system is built per operating point).
    Reflex gains belong to the system (``gains``: its :class:`_ReflexGains`): muscle ``index``'s
    own named symbolic variables kp_i, kd_i and the system's kd_transient, used while t <
    t_transient; changing them (:meth:`ExudynSystem.set_reflex`) changes no other system.
    ``delayed``: the reflex term is not computed here but read from the ``damping`` parameter
    (written by the pre-step of a delayed run).
    """
    m = esym if symbolic else np
    f1, f2, f3 = make_law(m, np_mode=not symbolic)
    off = 0.0 if l_ref is None else (l_ref - L0) / L0
    if law is not None and law.kind != "pennestri2007":
        return _hill_uf(law, L0, V0, symbolic, off, delayed, gains, index)
    if symbolic:
        # the lean tree (make_law_lean: each argument once per factor; the plain f1 f2 a + f3 tree
        # is ~3x larger and Exudyn evaluates every repeated subexpression again)
        lean = make_law_lean(esym, np_mode=False)
        iL0, iV0 = 1.0 / L0, 1.0 / V0
        if delayed:
            def uf_d(mbs, t, itemNumber, deltaL, deltaL_t, stiffness, damping, force):
                a = esym.min(esym.max(force + damping - DELAY_OFFSET, esym.Real(0.0)), esym.Real(1.0))
                return stiffness * lean(deltaL * iL0, deltaL_t * iV0, a)
            return uf_d
        kp, kd = gains.sym_kp[index], gains.sym_kd[index]
        kdt, tt = gains.sym["kd_transient"], gains.sym["t_transient"]

        def uf(mbs, t, itemNumber, deltaL, deltaL_t, stiffness, damping, force):
            kde = esym.IfThenElse(t < tt, kdt, kd)
            a = force + kp * (deltaL * iL0 - off) + kde * (deltaL_t * iV0)
            a = esym.min(esym.max(a, esym.Real(0.0)), esym.Real(1.0))
            return stiffness * lean(deltaL * iL0, deltaL_t * iV0, a)
        return uf

    def uf_py(mbs, t, itemNumber, deltaL, deltaL_t, stiffness, damping, force):
        g = gains
        x = 1.0 + deltaL / L0
        v = deltaL_t / V0
        if delayed:
            a = min(max(force + damping - DELAY_OFFSET, 0.0), 1.0)
        else:
            kde = g.kd_transient if t < g.t_transient else g.kd[index]
            a = min(max(force + g.kp[index] * (deltaL / L0 - off) + kde * v, 0.0), 1.0)
        return float(stiffness * (f1(x) * f2(v) * a + f3(x)))
    return uf_py


def _hill_uf(law, L0, V0, symbolic, off, delayed, gains, index):
    """Spring-force user function of a Thelen2003 muscle (same activation and reflex handling as
    the Pennestri function; l = L0 + deltaL)."""
    if symbolic:
        if law.tendon != "rigid":
            raise ModelError("internal: a compliant-tendon muscle has no symbolic user function")

        def uf(mbs, t, itemNumber, deltaL, deltaL_t, stiffness, damping, force):
            if delayed:
                a = force + damping - DELAY_OFFSET
            else:
                kp, kd = gains.sym_kp[index], gains.sym_kd[index]
                kde = esym.IfThenElse(t < gains.sym["t_transient"], gains.sym["kd_transient"], kd)
                a = force + kp * (deltaL / L0 - off) + kde * (deltaL_t / V0)
            a = esym.min(esym.max(a, esym.Real(0.0)), esym.Real(1.0))
            return stiffness * thelen_rigid_symbolic(esym, law, L0 + deltaL, deltaL_t, a, np_mode=False)
        return uf

    def uf_py(mbs, t, itemNumber, deltaL, deltaL_t, stiffness, damping, force):
        g = gains
        if delayed:
            a = min(max(force + damping - DELAY_OFFSET, 0.0), 1.0)
        else:
            kde = g.kd_transient if t < g.t_transient else g.kd[index]
            a = min(max(force + g.kp[index] * (deltaL / L0 - off) + kde * deltaL_t / V0, 0.0), 1.0)
        if stiffness == 0.0:
            return 0.0
        return float(stiffness * law_evaluate(law, float(L0 + deltaL), float(deltaL_t), float(a), derivatives=False))
    return uf_py


#: the delayed reflex term r is stored as damping = max(r, -2) + 2 (Exudyn rejects a negative
#: damping; a0 <= 1, so r < -2 gives a clipped activation of 0 either way: the shift is exact)
DELAY_OFFSET = 2.0

#: linearisation rule for a muscle whose activation sits on a clip bound (module docstring)
BOUND_RULE = "half"
BOUND_RULES = ("half", "stretch", "zero")
#: |a_pre - bound| below which a muscle counts as sitting on the bound (module docstring: it must
#: cover the micrometre offsets between the full pilot's equilibrium and its reflex reference)
BOUND_TOL = 1e-4


def reflex_gain_factor(a_pre, rule: str = BOUND_RULE, tol: float = BOUND_TOL) -> np.ndarray:
    """Share g of the reflex gains the activation clip leaves to the linear model, per muscle.

    ``a_pre`` is the unclipped activation a0 + reflex term at the operating point. Inside (0, 1):
    1; outside: 0; on a bound: 'half' 0.5 (describing function of the rectifier), 'stretch' the
    stretch-side value (1 at a = 0, where stretch raises the activation; 0 at a = 1, where it
    would exceed 1), 'zero' 0."""
    if rule not in BOUND_RULES:
        raise ValueError(f"reflex bound rule: expected one of {', '.join(BOUND_RULES)}, got {rule!r}")
    a = np.asarray(a_pre, float)
    g = np.where((a > tol) & (a < 1.0 - tol), 1.0, 0.0)
    lo, hi = np.abs(a) <= tol, np.abs(a - 1.0) <= tol
    if rule == "half":
        g = np.where(lo | hi, 0.5, g)
    elif rule == "stretch":
        g = np.where(lo, 1.0, g)
    return g


def _ep_A(e) -> np.ndarray:
    """Exudyn's rotation matrix of Euler parameters e (..., 4): the quadratic form without
    normalisation (EP2RotationMatrix), shape (..., 3, 3)."""
    e = np.asarray(e, float)
    e0, e1, e2, e3 = (e[..., i] for i in range(4))
    A = np.empty(e.shape[:-1] + (3, 3))
    A[..., 0, 0] = 1 - 2 * (e2 * e2 + e3 * e3)
    A[..., 0, 1] = 2 * (e1 * e2 - e0 * e3)
    A[..., 0, 2] = 2 * (e1 * e3 + e0 * e2)
    A[..., 1, 0] = 2 * (e1 * e2 + e0 * e3)
    A[..., 1, 1] = 1 - 2 * (e1 * e1 + e3 * e3)
    A[..., 1, 2] = 2 * (e2 * e3 - e0 * e1)
    A[..., 2, 0] = 2 * (e1 * e3 - e0 * e2)
    A[..., 2, 1] = 2 * (e2 * e3 + e0 * e1)
    A[..., 2, 2] = 1 - 2 * (e1 * e1 + e2 * e2)
    return A


def _ep_G(e) -> np.ndarray:
    """Exudyn's local EP matrix G (..., 3, 4): body angular velocity = G(e) edot (linear in e)."""
    e = np.asarray(e, float)
    e0, e1, e2, e3 = (e[..., i] for i in range(4))
    G = np.empty(e.shape[:-1] + (3, 4))
    G[..., 0, :] = np.stack([-e1, e0, e3, -e2], axis=-1)
    G[..., 1, :] = np.stack([-e2, -e3, e0, e1], axis=-1)
    G[..., 2, :] = np.stack([-e3, e2, -e1, e0], axis=-1)
    return 2.0 * G


def _skew(r) -> np.ndarray:
    r = np.asarray(r, float)
    S = np.zeros(r.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2], S[..., 1, 2] = -r[..., 2], r[..., 1], -r[..., 0]
    S[..., 1, 0], S[..., 2, 0], S[..., 2, 1] = r[..., 2], -r[..., 1], r[..., 0]
    return S


#: d2A/de_k de_l (4, 4, 3, 3), constant (A is quadratic in e): (A(ek + el) - A(ek - el)) / 2
_EP_H = np.array([[(_ep_A(np.eye(4)[k] + np.eye(4)[m]) - _ep_A(np.eye(4)[k] - np.eye(4)[m])) / 2
                   for m in range(4)] for k in range(4)])


class _PathKinematics:
    """Numpy kinematics of a set of muscle paths (any number of points on any bodies).

    ``paths``: per muscle a list of path points (idx, ref, loc): ``idx`` the 7 Euler-parameter
    node coordinates of the point's body in a coordinate vector of size ``n`` (None: the point is
    fixed in the base, ``loc`` its position), ``ref`` the node's reference coordinates, ``loc`` the
    body-fixed position. Segment s runs from point a_s to point b_s of one muscle; the muscle
    length is the sum of its segment lengths and the same tension acts along every segment, so
    the generalised force is -F b with b = sum_s u_s^T (J_G(b_s) - J_G(a_s)) (a via point is
    pulled along the bisector of its two segments). Positions use Exudyn's unnormalised A(e)
    (:func:`_ep_A`), so B = dl/dq and the Hessians are exact in the node coordinates."""

    def __init__(self, paths, n: int, wraps=None, coords=None):
        pts, sa, sb, sm = [], [], [], []
        #: per muscle: wrap surfaces (idx | None, ref, centre in the body, wrap axes in the body,
        #: (kind, radius or radii), quadrant, range); muscles with any are evaluated by :meth:`_wrap_eval`
        self.wraps = list(wraps) if wraps is not None else [[] for _ in paths]
        #: OpenSim moving / conditional path points (issue 15): path row -> {"moving": (loc0, L, funcs),
        #: "cond": (coordinate, lo, hi)} (a path entry's optional 4th element); the coordinates are
        #: recovered from the bodies' rotations by ``coords``: [(CoordinateJoint, (idx | None, ref,
        #: R0) of the parent, of the child)] (R0: the body's rotation in the model's reference posture)
        self.coords = list(coords or [])
        self.extra: dict[int, dict] = {}
        #: muscles with moving or conditional points (evaluated by :meth:`_wrap_eval_reference` only)
        self._tracked = set()
        for i, path in enumerate(paths):
            for k, pt in enumerate(path):
                if len(pt) > 3 and pt[3]:
                    self.extra[sum(len(pp) for pp in paths[:i]) + k] = pt[3]
                    self._tracked.add(i)
        self.wrapped = [i for i, w in enumerate(self.wraps) if w or i in self._tracked]
        self._first, self._count = [], []
        for i, path in enumerate(paths):
            base = len(pts)
            self._first.append(base)
            self._count.append(len(path))
            pts.extend(path)
            for k in range(len(path) - 1):
                sa.append(base + k)
                sb.append(base + k + 1)
                sm.append(i)
        self.n, self.nm, self.ns = n, len(paths), len(sa)
        npt = len(pts)
        self.idx = np.full((npt, 7), n, dtype=int)
        self.ref = np.zeros((npt, 7))
        self.ref[:, 3] = 1.0
        self.loc = np.zeros((npt, 3))
        for r, (ix, rf, lc, *_) in enumerate(pts):
            if ix is None:
                self.ref[r, :3] = lc
            else:
                self.idx[r], self.ref[r], self.loc[r] = ix, rf, lc
        self.a, self.b, self.m = np.array(sa, int), np.array(sb, int), np.array(sm, int)
        self.S = np.zeros((self.nm, self.ns))
        self.S[self.m, np.arange(self.ns)] = 1.0
        self.rt = _skew(self.loc)

    def _points(self, q):
        qx = np.append(np.asarray(q, float), 0.0)
        C = self.ref + qx[self.idx]
        e = C[:, 3:7]
        A = _ep_A(e)
        p = C[:, :3] + np.einsum("kij,kj->ki", A, self.loc)
        W = -np.einsum("nij,njk,nkl->nil", A, self.rt, _ep_G(e))  # dv/d(edot) (npt, 3, 4)
        return e, A, p, W

    def state(self, q, qd=None):
        """(l, ldot, segment lengths, segment unit vectors, W) at (q, qd)."""
        self._last_q = np.asarray(q, float)
        e, A, p, W = self._points(q)
        d = p[self.b] - p[self.a]
        ls = np.sqrt(np.einsum("si,si->s", d, d))
        u = d / ls[:, None]
        l = np.bincount(self.m, ls, minlength=self.nm)
        if qd is None:
            ld = np.zeros(self.nm)
        else:
            Cd = np.append(np.asarray(qd, float), 0.0)[self.idx]
            pd = Cd[:, :3] + np.einsum("nil,nl->ni", W, Cd[:, 3:7])
            ld = np.bincount(self.m, np.einsum("si,si->s", u, pd[self.b] - pd[self.a]), minlength=self.nm)
        poses = {}
        for i in self.wrapped:
            l[i], ld[i], _ = self._wrap_eval(i, q, qd, poses)
        return l, ld, (e, A, ls, u, W)

    def generalised_force(self, cache, F) -> np.ndarray:
        """-sum_m F_m b_m (n,): the tension F (nm,) along every segment, applied at the points."""
        e, A, ls, u, W = cache
        Fw = np.array(F, float)
        Fw[self.wrapped] = 0.0
        fs = Fw[self.m][:, None] * u                     # force on point a (towards b); -fs on b
        fp = np.zeros((len(self.loc), 3))
        np.add.at(fp, self.a, fs)
        np.add.at(fp, self.b, -fs)
        gen = np.zeros(self.n + 1)
        np.add.at(gen, self.idx[:, :3], fp)
        np.add.at(gen, self.idx[:, 3:7], np.einsum("nil,ni->nl", W, fp))
        out = gen[:self.n]
        for i in self.wrapped:
            out -= F[i] * self._wrap_eval(i, self._last_q)[2]
        return out

    # -- lean evaluation for the force user function (component-wise numpy: einsum and cross are
    #    slow on arrays this small)
    def _prep_fast(self):
        self._rc = (self.loc[:, 0].copy(), self.loc[:, 1].copy(), self.loc[:, 2].copy())
        npt = len(self.loc)
        self._inc = np.zeros((npt, self.ns))            # point <- segment force incidence
        self._inc[self.a, np.arange(self.ns)] += 1.0
        self._inc[self.b, np.arange(self.ns)] -= 1.0
        self._flat = self.idx.ravel()
        self._buf = np.zeros(self.n + 1)

    def fast_state(self, q, qd):
        """(l, ldot, cache) with the same values as :meth:`state` (ldot = b qd). With numba every
        muscle (wrapped or not) is evaluated by the compiled path kernel (equal to 1e-12: the
        vectorised numpy form below cost ~40 % of a force call on arm26 after the wrapped paths
        were compiled)."""
        if _wrapping.HAVE_NUMBA:
            qx = np.append(np.asarray(q, float), 0.0)
            qdv = np.asarray(qd, float)
            l, ld, bs = np.empty(self.nm), np.empty(self.nm), []
            for i in range(self.nm):
                if self._has_extra(i):
                    li, _, bi = self._wrap_eval_reference(i, q)
                else:
                    li, bi = self._kernel_eval(i, qx)
                l[i], ld[i] = li, bi @ qdv
                bs.append(bi)
            return l, ld, ("kernel", np.array(bs))
        if not hasattr(self, "_rc"):
            self._prep_fast()
        buf = self._buf
        buf[:self.n] = q
        C = self.ref + buf[self.idx]
        e0, e1, e2, e3 = C[:, 3], C[:, 4], C[:, 5], C[:, 6]
        rx, ry, rz = self._rc
        # A(e) r = r + 2 e0 (w x r) + 2 w x (w x r), w = (e1, e2, e3) (Exudyn's unnormalised A)
        tx, ty, tz = e2 * rz - e3 * ry, e3 * rx - e1 * rz, e1 * ry - e2 * rx
        sx, sy, sz = e2 * tz - e3 * ty, e3 * tx - e1 * tz, e1 * ty - e2 * tx
        px, py, pz = C[:, 0] + rx + 2 * (e0 * tx + sx), C[:, 1] + ry + 2 * (e0 * ty + sy), C[:, 2] + rz + 2 * (e0 * tz + sz)
        a, b = self.a, self.b
        dx, dy, dz = px[b] - px[a], py[b] - py[a], pz[b] - pz[a]
        ls = np.sqrt(dx * dx + dy * dy + dz * dz)
        ux, uy, uz = dx / ls, dy / ls, dz / ls
        l = self.S @ ls
        buf[:self.n] = qd
        Cd = buf[self.idx]
        d0, d1, d2, d3 = Cd[:, 3], Cd[:, 4], Cd[:, 5], Cd[:, 6]
        # body angular velocity G(e) edot, then v = cdot + A (omega x r)
        ox = 2 * (-e1 * d0 + e0 * d1 + e3 * d2 - e2 * d3)
        oy = 2 * (-e2 * d0 - e3 * d1 + e0 * d2 + e1 * d3)
        oz = 2 * (-e3 * d0 + e2 * d1 - e1 * d2 + e0 * d3)
        vx, vy, vz = oy * rz - oz * ry, oz * rx - ox * rz, ox * ry - oy * rx
        tx, ty, tz = e2 * vz - e3 * vy, e3 * vx - e1 * vz, e1 * vy - e2 * vx
        sx, sy, sz = e2 * tz - e3 * ty, e3 * tx - e1 * tz, e1 * ty - e2 * tx
        wx, wy, wz = Cd[:, 0] + vx + 2 * (e0 * tx + sx), Cd[:, 1] + vy + 2 * (e0 * ty + sy), Cd[:, 2] + vz + 2 * (e0 * tz + sz)
        ld = self.S @ (ux * (wx[b] - wx[a]) + uy * (wy[b] - wy[a]) + uz * (wz[b] - wz[a]))
        wb, poses = {}, {}
        for i in self.wrapped:
            l[i], ld[i], wb[i] = self._wrap_eval(i, q, qd, poses)
        return l, ld, (e0, e1, e2, e3, ux, uy, uz, wb)

    def fast_force(self, cache, F) -> np.ndarray:
        """-sum_m F_m b_m (n,) from :meth:`fast_state`'s cache (equal to :meth:`generalised_force`)."""
        if isinstance(cache[0], str):   # ("kernel", b of every muscle)
            return -(np.asarray(F, float) @ cache[1])
        e0, e1, e2, e3, ux, uy, uz, wb = cache
        Fs = F[self.m]
        if wb:
            Fs = Fs.copy()
            if not hasattr(self, "_wmask"):   # segments of wrapped muscles (wb always holds all of them)
                self._wmask = np.isin(self.m, self.wrapped)
            Fs[self._wmask] = 0.0
        inc = self._inc
        fx, fy, fz = inc @ (Fs * ux), inc @ (Fs * uy), inc @ (Fs * uz)
        # A^T f = f - 2 e0 (w x f) + 2 w x (w x f); local moment m = r x (A^T f); EP force G^T m
        tx, ty, tz = e2 * fz - e3 * fy, e3 * fx - e1 * fz, e1 * fy - e2 * fx
        sx, sy, sz = e2 * tz - e3 * ty, e3 * tx - e1 * tz, e1 * ty - e2 * tx
        gx, gy, gz = fx + 2 * (sx - e0 * tx), fy + 2 * (sy - e0 * ty), fz + 2 * (sz - e0 * tz)
        rx, ry, rz = self._rc
        mx, my, mz = ry * gz - rz * gy, rz * gx - rx * gz, rx * gy - ry * gx
        G7 = np.column_stack([fx, fy, fz, 2 * (-e1 * mx - e2 * my - e3 * mz), 2 * (e0 * mx - e3 * my + e2 * mz),
                              2 * (e3 * mx + e0 * my - e1 * mz), 2 * (-e2 * mx + e1 * my + e0 * mz)])
        out = np.bincount(self._flat, weights=G7.ravel(), minlength=self.n + 1)[:self.n]
        for i, bi in wb.items():
            out -= F[i] * bi
        return out

    # -- wrapped paths (pilotsim.model.wrapping): evaluated per muscle; the tangent points are
    #    held in the wrap body for the force direction b (the length is stationary in them), B and
    #    db/dq are central differences of l and b (step WRAP_FD_STEP)
    def _pose(self, qx, idx, ref):
        if idx is None:
            return np.zeros(3), np.eye(3), None, np.eye(3)
        C = ref + qx[idx]
        e = C[3:7]
        return C[:3], _ep_A(e), e, quat_to_matrix(e)

    def _wrap_eval(self, i, q, qd=None, poses=None):
        """(l, ldot, b) of wrapped muscle i: the compiled kernel
        (:func:`pilotsim.model.wrapping.wrapped_path_kernel`) where numba is installed, else
        :meth:`_wrap_eval_python`; both equal :meth:`_wrap_eval_reference` to 1e-12
        (tests/test_wrap_fast.py)."""
        if self._has_extra(i):   # OpenSim moving / conditional points: the numpy implementation
            return self._wrap_eval_reference(i, q, qd)
        if not _wrapping.HAVE_NUMBA:
            return self._wrap_eval_python(i, q, qd, poses)
        l, b = self._kernel_eval(i, np.append(np.asarray(q, float), 0.0))
        ld = 0.0 if qd is None else float(b @ np.asarray(qd, float))
        return float(l), ld, b

    def _has_extra(self, i) -> bool:
        """Muscle i has OpenSim moving or conditional path points (evaluated by
        :meth:`_wrap_eval_reference` only: the fast paths do not carry them)."""
        return i in self._tracked

    def _kernel_eval(self, i, qx):
        """(l, b) of muscle i by the compiled path kernel at the extended coordinates ``qx``."""
        kd = self._kernel_data(i)
        return _wrapping.wrapped_path_kernel(qx, self._kb_cols, self._kb_ref, *kd, _wrapping._WARM, self.n,
                                             WRAP_PASSES, WRAP_PASS_TOL)

    def _kernel_data(self, i):
        """Static arrays of wrapped muscle i for the compiled kernel (built once)."""
        if not hasattr(self, "_kd"):
            self._kd, slots, cols, refs = {}, {}, [], []

            def slot(ix, ref):
                key = int(ix[0])
                if key not in slots:
                    slots[key] = len(cols)
                    cols.append(np.asarray(ix, np.int64))
                    refs.append(np.asarray(ref, float))
                return slots[key]
            for k in range(self.nm):
                r0 = self._first[k]
                pb, pl = [], []
                for r in range(r0, r0 + self._count[k]):
                    if self.idx[r, 0] == self.n:
                        pb.append(-1)
                        pl.append(self.ref[r, :3])
                    else:
                        pb.append(slot(self.idx[r], self.ref[r]))
                        pl.append(self.loc[r])
                wb, wc, wM, wk, wd, wq, wlo, whi, ws = [], [], [], [], [], [], [], [], []
                for (wix, wref, c, M, R, quad, rng) in self.wraps[k]:
                    wb.append(-1 if wix is None else slot(wix, wref))
                    wc.append(np.asarray(c, float))
                    wM.append(np.asarray(M, float))
                    kind, dims = R
                    if kind == "cylinder":
                        radius, length = _wrapping.cylinder_dims(dims)
                        d = (radius, -1.0 if length is None else length, 0.0)
                        wk.append(0)
                    elif kind == "sphere":
                        d, _ = (float(dims), 0.0, 0.0), wk.append(1)
                    elif kind == "ellipsoid":
                        d, _ = tuple(float(x) for x in dims), wk.append(2)
                    else:
                        raise ModelError(f"unknown wrap surface kind {kind!r}")
                    wd.append(d)
                    wq.append(_wrapping.QUADRANTS_3D.index(quad))
                    wlo.append(1.0 if rng is None else float(rng[0]))
                    whi.append(1e300 if rng is None else float(rng[1]))
                    ws.append(_wrapping.warm_slot(d, quad) if kind == "ellipsoid" else 0)
                nw = len(wb)
                self._kd[k] = (np.array(pb, np.int64), np.array(pl, float).reshape(-1, 3), np.array(wb, np.int64),
                               np.array(wc, float).reshape(nw, 3), np.array(wM, float).reshape(nw, 3, 3),
                               np.array(wk, np.int64), np.array(wd, float).reshape(nw, 3), np.array(wq, np.int64),
                               np.array(wlo, float), np.array(whi, float), np.array(ws, np.int64))
            self._kb_cols = np.array(cols, np.int64).reshape(-1, 7)
            self._kb_ref = np.array(refs, float).reshape(-1, 7)
        return self._kd[i]

    def _wrap_eval_python(self, i, q, qd=None, poses=None):
        """(l, ldot, b) of wrapped muscle i (issue 15, speed): the same computation as
        :meth:`_wrap_eval_reference` (equal to 1e-12 on random poses, tests/test_wrap_fast.py) with each body's
        pose built once from scalars and shared by all points, surfaces and muscles of one
        evaluation (``poses``: a dict the caller passes to share them; the reference built A(e),
        G(e) and skew matrices per point with small-array numpy, ~60 % of its time), and the
        virtual-work vector of a point as G(e)^T (r x A(e)^T u) instead of (-A ~r G)^T u."""
        n = self.n
        qx = np.append(np.asarray(q, float), 0.0)
        if poses is None:
            poses = {}

        def pose(ix, ref):
            key = int(ix[0])
            p = poses.get(key)
            if p is None:
                C = ref + qx[ix]
                e0, e1, e2, e3 = ev = C[3:7].tolist()
                A = np.array([[1 - 2 * (e2 * e2 + e3 * e3), 2 * (e1 * e2 - e0 * e3), 2 * (e1 * e3 + e0 * e2)],
                              [2 * (e1 * e2 + e0 * e3), 1 - 2 * (e1 * e1 + e3 * e3), 2 * (e2 * e3 - e0 * e1)],
                              [2 * (e1 * e3 - e0 * e2), 2 * (e2 * e3 + e0 * e1), 1 - 2 * (e1 * e1 + e2 * e2)]])
                p = poses[key] = (C[:3], A, ev, quat_to_matrix(ev))
            return p

        r0 = self._first[i]
        eff = []   # (position label, idx | None, ref, loc, world position, surface tag)
        for k in range(self._count[i]):
            r = r0 + k
            if self.idx[r, 0] == n:
                eff.append([k + 1.0, None, self.ref[r], self.loc[r], self.ref[r, :3], None])
            else:
                ix = self.idx[r]
                c, A, _, _ = pose(ix, self.ref[r])
                eff.append([k + 1.0, ix, self.ref[r], self.loc[r], c + A @ self.loc[r], None])
        arc_of, geo = {}, {}
        for k, (wix, wref, wc, wM, R, quad, rng) in enumerate(self.wraps[i]):
            if wix is None:
                c, Rn, o, M = _ZERO3, _EYE3, wc, wM
            else:
                c, A, _, Rn = pose(wix, wref)
                o, M = c + A @ wc, Rn @ wM
            geo[k] = (c, Rn, o, M, wix, wref, R, quad)
            self._first_wrap(eff, geo[k], k, rng, arc_of)
        self._rewrap_passes(eff, geo, arc_of)
        l, gen = float(sum(arc_of.values())), np.zeros(n + 1)
        for j in range(len(eff) - 1):
            a_, b_ = eff[j], eff[j + 1]
            if a_[5] is not None and a_[5] == b_[5]:   # the arc over a surface
                continue
            dx, dy, dz = (b_[4] - a_[4]).tolist()
            lj = math.sqrt(dx * dx + dy * dy + dz * dz)
            l += lj
            u = (dx / lj, dy / lj, dz / lj)
            for sign, pt in ((1.0, b_), (-1.0, a_)):
                ix = pt[1]
                if ix is None:
                    continue
                _, A, (e0, e1, e2, e3), _ = pose(ix, pt[2])
                # A^T u, then m = r x (A^T u), then G(e)^T m (Exudyn's G = 2 [..]: see _ep_G)
                gx = A[0, 0] * u[0] + A[1, 0] * u[1] + A[2, 0] * u[2]
                gy = A[0, 1] * u[0] + A[1, 1] * u[1] + A[2, 1] * u[2]
                gz = A[0, 2] * u[0] + A[1, 2] * u[1] + A[2, 2] * u[2]
                rx, ry, rz = pt[3].tolist()
                mx, my, mz = ry * gz - rz * gy, rz * gx - rx * gz, rx * gy - ry * gx
                gen[ix] += (sign * u[0], sign * u[1], sign * u[2],
                            sign * 2 * (-e1 * mx - e2 * my - e3 * mz), sign * 2 * (e0 * mx - e3 * my + e2 * mz),
                            sign * 2 * (e3 * mx + e0 * my - e1 * mz), sign * 2 * (-e2 * mx + e1 * my + e0 * mz))
        b = gen[:n]
        ld = 0.0 if qd is None else float(b @ np.asarray(qd, float))
        return l, ld, b

    def _wrap_eval_reference(self, i, q, qd=None):
        """(l, ldot, b) of wrapped muscle i: the original numpy implementation, kept as the
        reference the fast :meth:`_wrap_eval` is tested against (tests/test_wrap_fast.py)."""
        n = self.n
        qx = np.append(np.asarray(q, float), 0.0)
        r0 = self._first[i]
        cv = self._coordinate_values(qx) if self.coords and self._has_extra(i) else {}
        # (position label, idx | None, ref, loc, world position, surface tag, dp/dq of a moving point (3, n + 1))
        eff = []
        for k in range(self._count[i]):
            r = r0 + k
            ix = None if self.idx[r, 0] == n else self.idx[r]
            c, A, e, _ = self._pose(qx, ix, self.ref[r])
            loc, dpm = self.loc[r], None
            ex = self.extra.get(r)
            if ex is not None and "cond" in ex:
                cn, lo, hi = ex["cond"]
                if not lo <= cv[cn][0] <= hi:
                    continue
            if ex is not None and "moving" in ex:
                loc0, Lm, funcs = ex["moving"]
                fv, Df = np.zeros(3), np.zeros((3, n + 1))
                for a, (cn, f) in enumerate(funcs):
                    x = cv[cn][0] if cn else 0.0
                    fv[a] = f(x)
                    if cn:
                        Df[a] = f.derivative(x) * cv[cn][1]   # analytic (osim_import.Func)
                loc = loc0 + Lm @ fv
                dpm = (A @ Lm if ix is not None else Lm) @ Df
            # the label is the index in the muscle's path-point list, inactive conditional points
            # included: a PathWrap range refers to it (OpenSim's GeometryPath::applyWrapObjects)
            eff.append([k + 1.0, ix, self.ref[r], loc, c + A @ loc if ix is not None else
                        (loc if ex is not None and "moving" in ex else self.ref[r, :3]), None, dpm])
        # first pass: each surface, in order, wraps the first straight piece (within its range) it
        # crosses; its tangent points are inserted, tagged with the surface (eff[.][5])
        arc_of, geo = {}, {}
        for k, (wix, wref, wc, wM, R, quad, rng) in enumerate(self.wraps[i]):
            c, A, e, Rn = self._pose(qx, wix, wref)
            o = c + (A @ wc if wix is not None else wc)
            M = Rn @ wM if wix is not None else wM
            geo[k] = (c, Rn, o, M, wix, wref, R, quad)
            self._first_wrap(eff, geo[k], k, rng, arc_of)
        self._rewrap_passes(eff, geo, arc_of)
        arcs = {j for j in range(len(eff) - 1) if eff[j][5] is not None and eff[j][5] == eff[j + 1][5]}
        arc_len = float(sum(arc_of.values()))
        l, gen = arc_len, np.zeros(n + 1)
        for j in range(len(eff) - 1):
            if j in arcs:
                continue
            d = eff[j + 1][4] - eff[j][4]
            lj = float(np.sqrt(d @ d))
            l += lj
            u = d / lj
            for sign, pt in ((1.0, eff[j + 1]), (-1.0, eff[j])):
                ix = pt[1]
                if pt[6] is not None:      # a moving point: its motion along the coordinates
                    gen += sign * (u @ pt[6])
                if ix is None:
                    continue
                C = pt[2] + qx[ix]
                e = C[3:7]
                W = -_ep_A(e) @ _skew(pt[3]) @ _ep_G(e)
                gen[ix[:3]] += sign * u
                gen[ix[3:7]] += sign * (W.T @ u)
        b = gen[:n]
        ld = 0.0 if qd is None else float(b @ np.asarray(qd, float))
        return l, ld, b

    def _first_wrap(self, eff, g, k, rng, arc_of):
        """Insert surface ``k`` (geometry ``g``) into the path ``eff`` on the first segment within
        its range ``rng`` (path-point labels; None: all) that wraps it."""
        o, MT, R, quad = g[2], g[3].T, g[6], g[7]
        lo, hi = (1.0, float(len(eff) + 1e9)) if rng is None else (float(rng[0]), float(rng[1]))
        for j in range(len(eff) - 1):
            if (eff[j][5] is not None and eff[j][5] == eff[j + 1][5]) or not (lo <= eff[j][0] and eff[j + 1][0] <= hi):
                continue
            res = surface_wrap(R[0], MT @ (eff[j][4] - o), MT @ (eff[j + 1][4] - o), R[1], quad)
            if res is None:
                continue
            eff[j + 1:j + 1] = self._wrap_points(g, res, eff[j][0] + 0.5, k)
            arc_of[k] = res.arc
            return

    def _rewrap_passes(self, eff, geo, arc_of):
        """Several surfaces on one path: re-wrap each between its current neighbours (which may be
        another surface's tangent points, as OpenSim does) until the tangent points stop moving,
        so the path is the shortest over all of them (its length stationary in every tangent
        point). ``eff`` and ``arc_of`` are updated in place."""
        for _ in range(WRAP_PASSES if len(arc_of) > 1 else 0):
            moved = 0.0
            for k in list(arc_of):
                j = next(jj for jj, e_ in enumerate(eff) if e_[5] == k)
                g = geo[k]
                o, MT = g[2], g[3].T
                res = surface_wrap(g[6][0], MT @ (eff[j - 1][4] - o), MT @ (eff[j + 2][4] - o), g[6][1], g[7])
                if res is None:   # no longer wrapped between its neighbours
                    del eff[j:j + 2]
                    del arc_of[k]
                    moved = np.inf
                    continue
                new = self._wrap_points(g, res, eff[j][0], k)
                moved = max(moved, float(np.abs(new[0][4] - eff[j][4]).max()), float(np.abs(new[1][4] - eff[j + 1][4]).max()))
                eff[j:j + 2] = new
                arc_of[k] = res.arc
            if moved < WRAP_PASS_TOL:
                break

    @staticmethod
    def _wrap_points(g, res, label, tag):
        """The two path entries (label, idx, ref, body-fixed loc, world position, tag) of a
        surface's tangent points, fixed in the surface's body."""
        c, Rn, o, M, wix, wref = g[:6]
        out = []
        for T in (o + M @ res.T1, o + M @ res.T2):
            loc = Rn.T @ (T - c) if wix is not None else T
            out.append([label, wix, wref if wix is not None else np.array([T[0], T[1], T[2], 1.0, 0.0, 0.0, 0.0]),
                        loc, T, tag, None])
        return out

    def _coordinate_values(self, qx) -> dict:
        """OpenSim coordinate -> (value, d value / dq (n + 1,)) at the extended coordinates ``qx``
        (pilotsim.model.osim_coords): each joint's R_FM from its two bodies' rotations since the
        model's reference posture, the coordinates by Newton's method, their gradient exactly
        from the joint's spatial angular velocity per Euler parameter (dq = pinv(J) w_F)."""
        out = {}
        for cj, par, chi in self.coords:
            rots = []
            for ix, ref, R0 in (par, chi):
                if ix is None:
                    rots.append((np.eye(3), None, None))
                    continue
                R, dR = quat_to_matrix_derivatives(ref[3:7] + qx[ix[3:7]])
                rots.append((R @ R0.T, np.einsum("kij,lj->kil", dR, R0), ix))
            (dRp, ddRp, ip), (dRc, ddRc, ic) = rots
            th, Jp = cj.solve(cj.relative(dRp, dRc))
            g = np.zeros((len(th), self.n + 1))
            z = np.zeros((3, 3))
            for k in range(4):
                if ip is not None:
                    g[:, ip[3 + k]] += Jp @ cj.omega(dRp, dRc, ddRp[k], z)
                if ic is not None:
                    g[:, ic[3 + k]] += Jp @ cj.omega(dRp, dRc, z, ddRc[k])
            for name, v, gk in zip(cj.coords, th, g):
                out[name] = (float(v), gk)
        return out

    def _wrap_deps(self, i) -> np.ndarray:
        """The coordinates wrapped muscle i depends on: those of the bodies of its path points and
        of its wrap surfaces (l and b are functions of these only, so dl/dq and db/dq are exactly
        zero in every other column). Issue 15: differencing only these makes the composed pilot's
        (350 coordinates) wrapped muscles ~15x cheaper; the values are unchanged."""
        if not hasattr(self, "_deps"):
            self._deps = {}
        if i not in self._deps:
            r0 = self._first[i]
            cols = set(self.idx[r0:r0 + self._count[i]].ravel().tolist())
            for w in self.wraps[i]:
                if w[0] is not None:
                    cols.update(np.asarray(w[0], int).ravel().tolist())
            if self._has_extra(i):
                for _, par, chi in self.coords:    # the coordinates' bodies move the tracked points
                    for ix, *_ in (par, chi):
                        if ix is not None:
                            cols.update(np.asarray(ix, int).ravel().tolist())
            cols.discard(self.n)
            self._deps[i] = np.array(sorted(cols), int)
        return self._deps[i]

    def _wrap_full(self, i, q, qd, hessian):
        l, ld, b = self._wrap_eval(i, q, qd)
        h = WRAP_FD_STEP
        B = np.zeros(self.n)
        H = np.zeros((self.n, self.n)) if hessian else None
        for j in self._wrap_deps(i):
            qp, qm = np.array(q, float), np.array(q, float)
            qp[j] += h
            qm[j] -= h
            lp, _, bp = self._wrap_eval(i, qp)
            lm, _, bm = self._wrap_eval(i, qm)
            B[j] = (lp - lm) / (2 * h)
            if hessian:
                H[:, j] = (bp - bm) / (2 * h)
        return l, ld, B, b, H

    def full(self, q, qd=None, *, hessian=False):
        """(l, ldot, B, b[, Hb]) as :meth:`ExudynSystem.muscle_kinematics`."""
        n = self.n
        l, ld, (e, A, ls, u, W) = self.state(q, qd)
        npt = len(self.loc)
        idx = self.idx
        dA = np.einsum("klij,nl->nkij", _EP_H, e)            # dA/de_k (npt, 4, 3, 3)
        dpe = np.einsum("nkij,nj->nik", dA, self.loc)         # dp/de_k (npt, 3, 4)
        rows = np.arange(npt)
        Jt = np.zeros((npt, 3, n + 1))
        Jg = np.zeros((npt, 3, n + 1))
        for c in range(3):
            np.add.at(Jt[:, c, :], (rows, idx[:, c]), 1.0)
            np.add.at(Jg[:, c, :], (rows, idx[:, c]), 1.0)
        for k in range(4):
            np.add.at(Jt, (rows, slice(None), idx[:, 3 + k]), dpe[:, :, k])
            np.add.at(Jg, (rows, slice(None), idx[:, 3 + k]), W[:, :, k])
        dJt = (Jt[self.b] - Jt[self.a])[:, :, :n]
        dJg = (Jg[self.b] - Jg[self.a])[:, :, :n]
        B = self.S @ np.einsum("si,sin->sn", u, dJt)
        bv = self.S @ np.einsum("si,sin->sn", u, dJg)
        wr = {i: self._wrap_full(i, q, qd, hessian) for i in self.wrapped}
        for i, (li, ldi, Bi, bi, _) in wr.items():
            l[i], ld[i], B[i], bv[i] = li, ldi, Bi, bi
        if not hessian:
            return l, ld, B, bv
        P = (np.eye(3)[None] - np.einsum("si,sj->sij", u, u)) / ls[:, None, None]
        Hs = np.matmul(dJg.transpose(0, 2, 1), np.matmul(P, dJt))  # dJ_G^T du/dq per segment (batched BLAS)
        # d(W^T u)/de at fixed u: dW/de_l = -(dA/de_l) ~r G - A ~r G(e_l)
        Gl = _ep_G(np.eye(4))                                  # (4, 3, 4): G is linear in e
        G = _ep_G(e)
        dW = -(np.einsum("nlij,njk,nkm->nlim", dA, self.rt, G) + np.einsum("nij,njk,lkm->nlim", A, self.rt, Gl))
        for pts, sign in ((self.b, 1.0), (self.a, -1.0)):
            T = sign * np.einsum("si,slik->skl", u, dW[pts])  # T[k, l] = d(W^T u)_k / de_l
            ie = idx[pts, 3:7]
            for s in range(self.ns):
                if ie[s, 0] < n:
                    Hs[s][np.ix_(ie[s], ie[s])] += T[s]
        Hb = np.tensordot(self.S, Hs, axes=1)
        for i, (*_, Hi) in wr.items():
            Hb[i] = Hi
        return l, ld, B, bv, Hb


def _wrap_shape(w) -> tuple:
    """(kind, radius | radii) of an assembly ``Wrap`` (older objects without ``shape``: cylinders)."""
    return w.shape() if hasattr(w, "shape") else ("cylinder", float(w.radius))


_ZERO3, _EYE3 = np.zeros(3), np.eye(3)

#: passes and tangent-point tolerance [m] of the re-wrapping of paths over several surfaces
WRAP_PASSES, WRAP_PASS_TOL = 200, 1e-13

#: central-difference step of the wrapped paths' B and db/dq [coordinate units]
WRAP_FD_STEP = 1e-6

#: bodies whose inertia warning was already issued in this process
_INERTIA_WARNED: set = set()

class _ReflexGains:
    """The reflex gains of ONE system: per muscle kp_i = kp s_kp,i and kd_i = kd s_kd,i (s from the
    model's muscles, ``Muscle.reflex_scale``, set by the case's ``reflex.scale``), and the
    transient damping gain kd_transient used by every muscle while t < t_transient. Held twice:
    as numpy arrays (Python user functions, linearisation, delayed-reflex pre-step) and as named
    Exudyn symbolic variables owned by this system's user functions (``esym.Real(name, value)``:
    its ``SetValue`` reaches only the expressions that captured it; measured in
    tests/test_muscle_law.py, two systems with different gains in one process)."""

    def __init__(self, scales):
        sc = np.asarray(scales, float).reshape(-1, 2)
        self.scale_kp, self.scale_kd = sc[:, 0].copy(), sc[:, 1].copy()
        n = len(sc)
        self.kp, self.kd = np.zeros(n), np.zeros(n)
        self.kd_transient, self.t_transient = 0.0, -1.0
        self.base = (0.0, 0.0)
        self.sym_kp = [esym.Real("kp", 0.0) for _ in range(n)]
        self.sym_kd = [esym.Real("kd", 0.0) for _ in range(n)]
        self.sym = {"kd_transient": esym.Real("kd_transient", 0.0), "t_transient": esym.Real("t_transient", -1.0)}

    def set(self, kp: float, kd: float, kd_transient: float | None = None, t_transient: float = -1.0):
        self.base = (float(kp), float(kd))
        self.kp, self.kd = float(kp) * self.scale_kp, float(kd) * self.scale_kd
        self.kd_transient = float(kd if kd_transient is None else kd_transient)
        self.t_transient = float(t_transient)
        for v, x in zip(self.sym_kp, self.kp.tolist()):
            v.SetValue(x)
        for v, x in zip(self.sym_kd, self.kd.tolist()):
            v.SetValue(x)
        self.sym["kd_transient"].SetValue(self.kd_transient)
        self.sym["t_transient"].SetValue(self.t_transient)


@dataclass
class Excitation:
    """Seat acceleration along (translation) or about (rotation) unit ``direction`` (seat frame).

    Translation (``rotational`` False): a(t) [m/s^2] applied as d'Alembert loads -m a on every
    body in the seat frame. Rotation (``rotational`` True): angular acceleration alpha(t)
    [rad/s^2] about the axis ``direction`` through the seat point ``point`` [m, seat frame]; the
    backend then drives the cockpit (the body every ``base`` attachment sits on) through the seat
    angle theta(t) in the inertial frame, so gravity keeps its inertial direction and turns in the
    seat frame, and Euler, centrifugal and Coriolis effects are those of the true motion (see
    :class:`ExudynSystem`).

    ``kind`` 'sine': A sin(2 pi f t) (translations need no initial velocity in the seat frame;
    a rotation is driven with the periodic angle theta = -A/w^2 sin(w t), whose rate at t = 0,
    -A/w, is the initial rigid rotation rate of the whole system); 'samples': linear interpolation
    of (t, a) samples (multisine or measured signals); a rotation also needs the seat angle
    ``theta_samples`` [rad] and its rate ``omega_samples`` [rad/s] on the same times (for a periodic
    signal :func:`periodic_double_integral`; the rate drives velocity-level constraints, e.g. the
    TrapezoidalIndex2 solver, and its first value is the initial rigid rotation rate)."""

    kind: str
    direction: np.ndarray
    amplitude: float = 0.0
    freq_hz: float = 0.0
    t_samples: np.ndarray | None = None
    a_samples: np.ndarray | None = None
    rotational: bool = False
    point: np.ndarray | None = None
    theta_samples: np.ndarray | None = None
    omega_samples: np.ndarray | None = None

    def value(self, t):
        if self.kind == "sine":
            return self.amplitude * np.sin(2 * math.pi * self.freq_hz * t)
        return np.interp(t, self.t_samples, self.a_samples)

    def angle(self, t):
        """Seat rotation angle theta(t) [rad] of a rotational excitation."""
        if self.kind == "sine":
            w = 2 * math.pi * self.freq_hz
            return -self.amplitude / w ** 2 * np.sin(w * t)
        return np.interp(t, self.t_samples, self.theta_samples)

    def rate(self, t):
        """Seat rotation rate theta'(t) [rad/s] of a rotational excitation."""
        if self.kind == "sine":
            w = 2 * math.pi * self.freq_hz
            return -self.amplitude / w * np.cos(w * t)
        return np.interp(t, self.t_samples, self.omega_samples)

    def rate0(self) -> float:
        """Seat rotation rate at t = 0 [rad/s] of a rotational excitation."""
        return float(self.rate(0.0))


def periodic_double_integral(a, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Periodic seat angle of one period of angular-acceleration samples ``a`` (spacing ``dt``, zero
    mean): theta_k = -a_k / w_k^2 on every Fourier line (theta'' = a exactly for the band-limited
    signal), with the period shifted in time (exactly, by a Fourier phase shift) so that theta(0) = 0:
    the run then starts from the built posture with the periodic motion's own rate. Returns the
    shifted acceleration samples, the angle samples [rad] and the rate samples [rad/s]."""
    a = np.asarray(a, float)
    n = a.size
    A = np.fft.rfft(a)
    w = 2 * math.pi * np.fft.rfftfreq(n, dt)
    if abs(A[0]) > 1e-9 * max(1.0, np.abs(A).max()):
        raise ValueError("periodic_double_integral: the signal has a non-zero mean (no periodic angle)")
    Th = np.zeros_like(A)
    Th[1:] = -A[1:] / w[1:] ** 2

    def theta_at(tau):  # the Fourier series at time tau
        return float(np.fft.irfft(Th * np.exp(1j * w * tau), n)[0])
    th = np.fft.irfft(Th, n)
    k = int(np.argmax((th[:-1] <= 0) & (th[1:] > 0)))  # an upward zero crossing (zero mean: one exists)
    tau = k * dt + dt * th[k] / (th[k] - th[k + 1])
    for _ in range(4):  # Newton on the series (the linear guess is already within dt^2 curvature)
        rate = float(np.fft.irfft(1j * w * Th * np.exp(1j * w * tau), n)[0])
        tau -= theta_at(tau) / rate
    sh = np.exp(1j * w * tau)
    return np.fft.irfft(A * sh, n), np.fft.irfft(Th * sh, n), np.fft.irfft(1j * w * Th * sh, n)


class ExudynSystem:
    """An Exudyn system built from a PilotModel.

    Parameters
    ----------
    model : PilotModel
    inceptor : bool
        Include the inceptor body and the grip joint (direct/linear stages). Without it, the arm
        is free (inverse stages prescribe the grip pose in numpy).
    muscles : bool
        Include the muscle connectors.
    symbolic : bool
        Muscle law as Exudyn symbolic (C++) user function (fast) or Python (reference).
    gravity : bool
    poses : dict, optional
        body name -> (CoM position, rotation matrix): build the system in this posture (e.g. the
        inverse-kinematics solution) instead of the model's reference posture; joints (incl. the
        weld grip) are created in it, so their locked relative poses are those of this posture.
    """

    def __init__(self, model, *, inceptor: bool = True, muscles: bool = True, symbolic: bool = True,
                 gravity: bool = True, excitation: Excitation | None = None, gravity_ramp_s: float = 0.0,
                 poses: dict | None = None, reserve_bodies: tuple = (), reflex_lengths=None,
                 reflex_delay_s: float = 0.0, reflex_delays_s=None):
        #: seat-excitation gate and sampled acceleration: named symbolic variables of THIS system
        self._seat = {k: esym.Real(k, 0.0) for k in ("dyn", "ax", "ay", "az")}
        self.reflex = _ReflexGains([getattr(m, "reflex_scale", (1.0, 1.0)) for m in model.muscles] if muscles
                                   else np.zeros((0, 2)))
        #: the system's default reflex delay [s] (case reflex.delay_s) and the delay of each muscle
        #: (``reflex_delays_s``: per muscle, e.g. from the case's reflex.delays_s through the operating
        #: point, :func:`pilotsim.stages.equilibrium.reflex_delays`; None: every muscle the default)
        self.reflex_delay_s = float(reflex_delay_s)
        if not self.reflex_delay_s >= 0 or not math.isfinite(self.reflex_delay_s):
            raise ModelError(f"reflex delay: expected a finite delay >= 0 s, got {reflex_delay_s!r}")
        nmus = len(model.muscles) if muscles else 0
        if reflex_delays_s is None:
            self.reflex_delays_s = np.full(nmus, self.reflex_delay_s)
        else:
            d = np.asarray(reflex_delays_s, float).ravel()
            if muscles and d.shape != (nmus,):
                raise ModelError(f"reflex delays: expected one per muscle ({nmus}), got {d.size}")
            self.reflex_delays_s = d.copy() if muscles else np.zeros(0)
        bad = [m.name for m, x in zip(model.muscles, self.reflex_delays_s) if not 0 <= x < math.inf]
        if bad:
            raise ModelError(f"reflex delay of muscle {bad[0]}: expected a finite delay >= 0 s")
        #: muscles whose reflex is delayed (read from their ``damping`` parameter, pre-step hook)
        self._delayed = self.reflex_delays_s > 0
        #: per muscle: ([(body, body-fixed point), ...], l_ref, L0, V0) for the numpy kinematics
        self._muscle_geo: list[tuple] = []
        #: indices of the multi-point muscles (forces from :meth:`_add_path_object`)
        self._via: list[int] = []
        #: per muscle: its law (pilotsim.model.muscle_law), in the order of muscle_items
        self._laws: list = []
        self._lawset = None
        self.path_object = None
        self._geo = None
        self.model = model
        self.symbolic = symbolic
        self.SC = exu.SystemContainer()
        mbs = self.mbs = self.SC.AddSystem()
        self.ground = mbs.CreateGround(referencePosition=[0.0, 0.0, 0.0])
        self.bodies: dict[str, int] = {}
        self.nodes: dict[str, int] = {}
        self.com: dict[str, np.ndarray] = {}
        self.R_ref: dict[str, np.ndarray] = {}
        self._keep = []  # symbolic functions must stay alive
        self.excitation = excitation
        g = np.asarray(model.gravity, float) if gravity else np.zeros(3)
        self.g = g

        self.poses = dict(poses or {})
        # model frame of each body: (CoM, orientation) in the model's reference posture
        self.model_frame: dict[str, tuple[np.ndarray, np.ndarray]] = {"base": (np.zeros(3), np.eye(3))}
        for b in model.bodies:
            self._add_body(b.name, b.mass, b.com, b.inertia, np.eye(3))
        self.inceptors = list(model.inceptors) if inceptor else []
        inc = self.inceptors[0] if self.inceptors else None
        self.inceptor = inc
        for ic in self.inceptors:
            self._add_body(ic.name, ic.mass, ic.com, ic.inertia_com, ic.rotation(ic.angles0))
            if ic.kind == "cyclic":
                # massless-like gimbal ring between the roll and pitch hinges
                self._add_body(ic.gimbal_name, 1e-3, ic.pivot, 1e-7 * np.eye(3), np.eye(3))

        # rotational seat motion: every base attachment sits on a driven cockpit body
        self.cockpit = None
        self.base_origin = np.zeros(3)
        self._base_item = self.ground
        if excitation is not None and getattr(excitation, "rotational", False):
            if reflex_delay_s > 0:
                raise ModelError("rotational seat motion with a delayed reflex (reflex.delay_s > 0) is not "
                                 "supported: the delay's muscle kinematics are evaluated in the seat frame "
                                 "from the coordinates, which a rotating cockpit makes inertial")
            self._add_cockpit(excitation)
        # gravity + seat translation (d'Alembert, seat frame) as mass-proportional loads
        self.loads = {}
        self._add_loads(g, None if self.cockpit is not None else excitation, gravity_ramp_s)

        self.joint_items: dict[str, object] = {}
        for j in model.joints:
            self._add_joint(j)
        for ic in self.inceptors:
            self._add_inceptor(ic)

        self.muscle_items: list[int] = []
        self.muscle_markers: list[tuple[int, int]] = []
        if muscles:
            for i, m in enumerate(model.muscles):
                self._add_muscle(m, None if reflex_lengths is None else float(reflex_lengths[i]))
            if self._via:
                self._add_path_object()
        # reserve torques (constant, global axes) between a joint's parent and child
        self.reserve_loads: dict[str, tuple] = {}
        for key in reserve_bodies:
            parent, child = key.split(">")
            pair = []
            for b in (child, parent):
                if b == "base":
                    continue
                mk = mbs.AddMarker(MarkerBodyRigid(bodyNumber=self.bodies[b], localPosition=[0.0, 0.0, 0.0]))
                pair.append(mbs.AddLoad(LoadTorqueVector(markerNumber=mk, loadVector=[0.0, 0.0, 0.0],
                                                         bodyFixed=False)))
            self.reserve_loads[key] = tuple(pair)
        mbs.Assemble()
        self.n = mbs.systemData.ODE2Size()
        self.nAE = mbs.systemData.AEsize()
        self.ltg = {name: np.array(mbs.systemData.GetNodeLTGODE2(nd)) for name, nd in self.nodes.items()}
        self.ref = {name: np.array(mbs.GetNode(nd)["referenceCoordinates"], float)
                    for name, nd in self.nodes.items()}
        self._static = None
        self._rows = None

    # ------------------------------------------------------------------ construction
    def _add_body(self, name, mass, com, inertia, R0):
        """Body with model-frame CoM ``com`` and orientation ``R0`` (inertia given in seat axes in
        that orientation), placed at ``self.poses[name]`` when given."""
        com, R0 = np.asarray(com, float), np.asarray(R0, float)
        self.model_frame[name] = (com, R0)
        I_local = R0.T @ np.asarray(inertia) @ R0
        c, R = self.poses.get(name, (com, R0))
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):  # Exudyn prints its inertia check on every build
            inr = RigidBodyInertia(mass=mass, inertiaTensor=I_local, com=[0.0, 0.0, 0.0])
        if "triangle inequality" in buf.getvalue() and name not in _INERTIA_WARNED:
            _INERTIA_WARNED.add(name)  # once per body and process (the source data is known, docs)
            warnings.warn(f"body '{name}' of model '{self.model.name}': the inertia tensor violates the triangle "
                          f"inequality (source data; see the model file's notes)", DataWarning, stacklevel=2)
        d = self.mbs.CreateRigidBody(name=name, inertia=inr, referencePosition=list(map(float, c)),
                                     referenceRotationMatrix=np.asarray(R), gravity=[0.0, 0.0, 0.0],
                                     nodeType=exu.NodeType.RotationEulerParameters, returnDict=True)
        self.bodies[name] = d["bodyNumber"]
        self.nodes[name] = d["nodeNumber"]
        self.com[name] = np.asarray(c, float)
        self.R_ref[name] = np.asarray(R, float)

    def _add_cockpit(self, exc):
        """The cockpit of a rotational run: a rigid body with Tait-Bryan (Rxyz) coordinates at the
        seat point, every coordinate tied to the ground by an ``ObjectConnectorCoordinate``; the one
        of the rotation axis follows the seat angle theta(t) (symbolic sine, or a symbolic variable
        the pre-step sets from the samples), the other five stay 0. With one non-zero Tait-Bryan
        angle the rotation is exactly theta about that axis. Its mass does not matter (driven)."""
        from exudyn.utilities import MarkerNodeCoordinate, NodePointGround, ObjectConnectorCoordinate

        e = np.asarray(exc.direction, float)
        k = int(np.argmax(np.abs(e)))
        if not (np.isclose(abs(e[k]), 1.0) and np.allclose(np.delete(e, k), 0.0)):
            raise ModelError(f"rotational seat motion: the axis must be a seat axis (roll x, pitch y, yaw z), "
                             f"got {e.tolist()}")
        sign = float(np.sign(e[k]))
        P = np.zeros(3) if exc.point is None else np.asarray(exc.point, float)
        mbs = self.mbs
        with contextlib.redirect_stdout(io.StringIO()):
            inr = RigidBodyInertia(mass=1.0, inertiaTensor=np.eye(3) * 1e-2, com=[0.0, 0.0, 0.0])
        d = mbs.CreateRigidBody(name="cockpit", inertia=inr, referencePosition=list(map(float, P)),
                                referenceRotationMatrix=np.eye(3), gravity=[0.0, 0.0, 0.0],
                                nodeType=exu.NodeType.RotationRxyz, returnDict=True)
        ng = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
        mg = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ng, coordinate=0))
        dyn = self._seat["dyn"]
        self._seat["theta"] = esym.Real("theta", 0.0)
        self._seat["omega"] = esym.Real("omega", 0.0)
        th, om = self._seat["theta"], self._seat["omega"]
        if exc.kind == "sine":
            A, w = float(exc.amplitude), 2 * math.pi * float(exc.freq_hz)

            def off(mbs_, t, itemNumber, lOffset):
                return dyn * (-sign * A / w ** 2) * esym.sin(w * t)

            def off_t(mbs_, t, itemNumber, lOffset):  # velocity-level constraints (TrapezoidalIndex2)
                return dyn * (-sign * A / w) * esym.cos(w * t)
        else:
            def off(mbs_, t, itemNumber, lOffset):
                return dyn * sign * th

            def off_t(mbs_, t, itemNumber, lOffset):
                return dyn * sign * om
        self.cockpit_constraints = []
        for c in range(6):
            mc = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=d["nodeNumber"], coordinate=c))
            co = mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[mg, mc], offset=0.0))
            if c == 3 + k:
                for name, fn in (("offsetUserFunction", off), ("offsetUserFunction_t", off_t)):
                    sf = CreateSymbolicUserFunction(mbs, fn, name, co)
                    mbs.SetObjectParameter(co, name, sf)
                    self._keep.append(sf)
            self.cockpit_constraints.append(co)
        self.cockpit = {"body": d["bodyNumber"], "node": d["nodeNumber"], "axis": k, "sign": sign}
        self.base_origin = P
        self._base_item = d["bodyNumber"]

    def local(self, body: str, p_model) -> np.ndarray:
        """Body-fixed coordinates of a point given in the model frame (reference posture)."""
        c, R = self.model_frame[body]
        return R.T @ (np.asarray(p_model, float) - c)

    def now(self, body: str, p_model) -> np.ndarray:
        """Where a model-frame point of ``body`` is in the posture the system was built in."""
        if body == "base":
            return np.asarray(p_model, float)
        return self.com[body] + self.R_ref[body] @ self.local(body, p_model)

    def axis_now(self, body: str, a_model) -> np.ndarray:
        if body == "base":
            return np.asarray(a_model, float)
        return self.R_ref[body] @ self.model_frame[body][1].T @ np.asarray(a_model, float)

    def _add_loads(self, g, exc, ramp):
        mbs = self.mbs
        dyn = self._seat["dyn"]
        dyn.SetValue(0.0)
        gx, gy, gz = map(float, g)
        if exc is not None and exc.kind == "sine":
            A, w = float(exc.amplitude), 2 * math.pi * float(exc.freq_hz)
            dx, dy, dz = map(float, exc.direction)

            def comp(gc, dc):
                def f(t):
                    return gc - dyn * (A * dc) * esym.sin(w * t)
                return f
            fx, fy, fz = comp(gx, dx), comp(gy, dy), comp(gz, dz)
        elif exc is not None:
            self._exc_py = exc

            def comp(gc, idx):
                def f(t):
                    return gc - dyn * self._seat["a" + "xyz"[idx]]
                return f
            fx, fy, fz = comp(gx, 0), comp(gy, 1), comp(gz, 2)
        else:
            def fx(t): return esym.Real(gx) + 0.0 * t
            def fy(t): return esym.Real(gy) + 0.0 * t
            def fz(t): return esym.Real(gz) + 0.0 * t

        if ramp > 0:
            T = float(ramp)

            def r(t):  # cosine ramp 0 -> 1 over T (docs/methods.md 5); only gravity is ramped
                return esym.IfThenElse(t < T, 0.5 - 0.5 * esym.cos(math.pi * t / T), esym.Real(1.0))
            gfx, gfy, gfz = fx, fy, fz

            def fx(t): return gfx(t) - gx + gx * r(t)  # noqa: E731
            def fy(t): return gfy(t) - gy + gy * r(t)  # noqa: E731
            def fz(t): return gfz(t) - gz + gz * r(t)  # noqa: E731

        def load_uf(mbs, t, loadVector):
            return [fx(t), fy(t), fz(t)]

        for name, b in self.bodies.items():
            mk = mbs.AddMarker(MarkerBodyMass(bodyNumber=b))
            ld = mbs.AddLoad(LoadMassProportional(markerNumber=mk, loadVector=list(map(float, g))))
            if exc is not None or ramp > 0:
                sf = CreateSymbolicUserFunction(mbs, load_uf, "loadVectorUserFunction", ld)
                mbs.SetLoadParameter(ld, "loadVectorUserFunction", sf)
                self._keep.append(sf)
            self.loads[name] = ld

    def item(self, body: str) -> int:
        return self._base_item if body == "base" else self.bodies[body]

    def _marker_pos(self, body: str, p) -> int:
        p = np.asarray(p, float)
        if body == "base":
            return self.mbs.AddMarker(MarkerBodyPosition(bodyNumber=self._base_item,
                                                         localPosition=list(p - self.base_origin)))
        local = self.local(body, p)
        return self.mbs.AddMarker(MarkerBodyPosition(bodyNumber=self.bodies[body], localPosition=list(local)))

    def _add_joint(self, j):
        mbs = self.mbs
        items = [self.item(j.parent), self.item(j.child)]
        p = list(map(float, self.now(j.parent, j.position)))
        if j.type == "spherical":
            obj = mbs.CreateSphericalJoint(itemNumbers=items, position=p, show=False)
        elif j.type == "revolute":
            obj = mbs.CreateRevoluteJoint(itemNumbers=items, position=p, axis=list(self.axis_now(j.parent, j.axis)),
                                          useGlobalFrame=True, show=False)
        elif j.type == "universal" and getattr(j, "parent_axis1", None) is not None:
            # the parent's axis1 turned against the child's reference (a limb on a turned thorax): the
            # constraint x0.y1 = 0 (ObjectJointGeneric), which need not hold in the posture the system is
            # built in; marker axes in the model frame of the reference posture: x0 = parent_axis1,
            # y1 = axis2 made perpendicular to axis1 (as the branch below does in the built posture)
            a2 = j.axis2 - (j.axis1 @ j.axis2) * j.axis1
            obj = mbs.AddObject(ObjectJointGeneric(
                markerNumbers=[self._marker_rigid(j.parent, j.position, _frame_from(j.parent_axis1)),
                               self._marker_rigid(j.child, j.position, _frame_from(a2)[:, [2, 0, 1]])],
                constrainedAxes=[1, 1, 1, 0, 0, 1], visualization={"show": False, "axesRadius": 0.001, "axesLength": 0.01,
                                                                      "color": [-1.0, -1.0, -1.0, -1.0]}))
        elif j.type == "universal":
            a1, a2 = self.axis_now(j.parent, j.axis1), self.axis_now(j.child, j.axis2)
            a2 = a2 - (a1 @ a2) * a1
            a2 /= np.linalg.norm(a2)
            R = np.column_stack([a1, a2, np.cross(a1, a2)])
            obj = mbs.CreateGenericJoint(itemNumbers=items, position=p, rotationMatrixAxes=R,
                                         constrainedAxes=[1, 1, 1, 0, 0, 1], useGlobalFrame=True, show=False)
        elif j.type == "point_on_line":
            # the child's point (at position_m in the reference posture) slides on the line
            p = list(map(float, self.now(j.child, j.position)))
            obj = mbs.CreateGenericJoint(itemNumbers=items, position=p,
                                         rotationMatrixAxes=_frame_from(self.axis_now(j.parent, j.axis)),
                                         constrainedAxes=[0, 1, 1, 0, 0, 0], useGlobalFrame=True, show=False)
        elif j.type == "generic":
            R = self.R_ref[j.parent] @ self.model_frame[j.parent][1].T @ j.axes if j.parent != "base" else j.axes
            obj = mbs.CreateGenericJoint(itemNumbers=items, position=p, rotationMatrixAxes=R,
                                         constrainedAxes=list(j.locked), useGlobalFrame=True, show=False)
        elif j.type == "weld":
            obj = mbs.CreateGenericJoint(itemNumbers=items, position=p, constrainedAxes=[1] * 6,
                                         useGlobalFrame=True, show=False)
        elif j.type == "bushing":
            # parent frame: at parent_position with the axes ``axes`` (default: position, model axes)
            pp = j.position if j.parent_position is None else j.parent_position
            m0 = self._marker_rigid(j.parent, pp, j.axes)
            m1 = self._marker_rigid(j.child, j.position)
            obj = mbs.AddObject(ObjectConnectorRigidBodySpringDamper(
                markerNumbers=[m0, m1], stiffness=np.diag(j.stiffness), damping=np.diag(j.damping),
                visualization={"show": False, "drawSize": -1.0, "color": [-1.0, -1.0, -1.0, -1.0]}))
        else:  # pragma: no cover - schema prevents this
            raise ModelError(f"joint {j.name}: unsupported type {j.type}")
        self.joint_items[j.name] = obj

    def _marker_rigid(self, body, p, axes=None):
        """Rigid marker at the model-frame point ``p`` of ``body``; ``axes`` (columns, model frame):
        its orientation relative to the body's model frame (default: the body axes)."""
        p = np.asarray(p, float)
        if body == "base":
            pb = p - self.base_origin
            if axes is None:
                return self.mbs.AddMarker(MarkerBodyRigid(bodyNumber=self._base_item, localPosition=list(pb)))
            return self.mbs.AddMarker(MarkerBodyRigid(bodyNumber=self._base_item,
                                                      localHT=exu.HT(rotation=np.asarray(axes, float), translation=pb)))
        local = self.local(body, p)
        if axes is None:
            return self.mbs.AddMarker(MarkerBodyRigid(bodyNumber=self.bodies[body], localPosition=list(local)))
        A = self.model_frame[body][1].T @ np.asarray(axes, float)
        return self.mbs.AddMarker(MarkerBodyRigid(bodyNumber=self.bodies[body], localHT=exu.HT(rotation=A,
                                                                                             translation=local)))

    def _add_inceptor(self, inc):
        """Hinge (collective) or gimbal (cyclic) with springs/dampers, and the grip joint to the
        hand. Joint names of the first inceptor: inceptor_hinge/_spring (or _roll/_pitch,
        _spring_roll/_pitch) and grip; of further inceptors the same with '_<name>' appended."""
        mbs = self.mbs
        ib = self.bodies[inc.name]
        sfx = "" if inc.name == "inceptor" else f"_{inc.name}"
        p = list(map(float, inc.pivot))
        # the torsional springs measure the rotation from the posture the system is built in: when it
        # is built with ``poses`` that turn the inceptor away from its operating angles (e.g. a static
        # equilibrium), that deviation goes into the spring offset
        dev = self._built_inceptor_deviation(inc)
        if inc.kind == "collective":
            ax = inc.axes[0]
            self.joint_items["inceptor_hinge" + sfx] = mbs.CreateRevoluteJoint(
                itemNumbers=[self._base_item, ib], position=p, axis=list(ax), useGlobalFrame=True, show=False)
            offs = [inc.angles0[0] + dev[0] - inc.spring_neutral[0]]
            self.joint_items["inceptor_spring" + sfx] = mbs.CreateTorsionalSpringDamper(
                itemNumbers=[self._base_item, ib], position=p, axis=list(ax), stiffness=float(inc.stiffness[0]),
                damping=float(inc.damping[0]), offset=-offs[0], show=False)
        else:
            gb = self.bodies[inc.gimbal_name]
            self.joint_items["inceptor_roll" + sfx] = mbs.CreateRevoluteJoint(
                itemNumbers=[self._base_item, gb], position=p, axis=list(inc.axes[0]), useGlobalFrame=True, show=False)
            self.joint_items["inceptor_pitch" + sfx] = mbs.CreateRevoluteJoint(
                itemNumbers=[gb, ib], position=p, axis=list(inc.axes[1]), useGlobalFrame=True, show=False)
            for k, (name, pair) in enumerate((("roll", [self._base_item, gb]), ("pitch", [gb, ib]))):
                self.joint_items[f"inceptor_spring_{name}" + sfx] = mbs.CreateTorsionalSpringDamper(
                    itemNumbers=pair, position=p, axis=list(inc.axes[k]), stiffness=float(inc.stiffness[k]),
                    damping=float(inc.damping[k]), offset=-(inc.angles0[k] + dev[k] - inc.spring_neutral[k]),
                    show=False)
        if inc.grip_body is None:
            return
        gb_ = self.item(inc.grip_body)
        gp = list(map(float, self.now(inc.name, inc.grip_point)))
        if inc.grip == "weld":
            self.joint_items["grip" + sfx] = mbs.CreateGenericJoint(itemNumbers=[gb_, ib], position=gp,
                                                                    constrainedAxes=[1] * 6, useGlobalFrame=True,
                                                                    show=False)
        elif inc.grip == "planar":
            # the hand's point moves along the lever's hinge axis only (x of the joint frame fixed in
            # the lever, which turns about that axis): 2 constraints, hand rotation free
            d = np.asarray(inc.axes[0], float)
            d = d / np.linalg.norm(d)
            e2 = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 1.0, 0.0])
            e2 /= np.linalg.norm(e2)
            Rj = np.column_stack([d, e2, np.cross(d, e2)])
            # at the hand's grip point (which may lie off the lever's point along the hinge axis in a
            # posture the case turns the lever to): the reaction acts where the inverse chain puts it
            hp = list(map(float, self.now(inc.grip_body, inc.hand_point)))
            self.joint_items["grip" + sfx] = mbs.CreateGenericJoint(
                itemNumbers=[ib, gb_], position=hp, rotationMatrixAxes=Rj.tolist(),
                constrainedAxes=[0, 1, 1, 0, 0, 0], useGlobalFrame=True, show=False)
        else:
            self.joint_items["grip" + sfx] = mbs.CreateSphericalJoint(itemNumbers=[gb_, ib], position=gp,
                                                                      show=False)

    def _built_inceptor_deviation(self, inc) -> list[float]:
        """Inceptor angles [rad] of the built posture relative to its operating angles (0 unless
        ``poses`` turn it; same definition as pilotsim.stages.linear.inceptor_angles)."""
        if inc.name not in self.poses:
            return [0.0] * len(inc.axes)
        dR = self.R_ref[inc.name] @ self.model_frame[inc.name][1].T
        if inc.kind == "collective":
            return [float(matrix_to_rotvec(dR) @ inc.axes[0])]
        Rg = self.R_ref[inc.gimbal_name]
        return [float(matrix_to_rotvec(Rg) @ inc.axes[0]), float(matrix_to_rotvec(Rg.T @ dR) @ inc.axes[1])]

    def _add_muscle(self, m, l_ref=None):
        """Two-point muscle: a spring-damper connector with the muscle's (symbolic) user function.
        Multi-point path: a parameter holder (an inactive connector between the first and last
        point, carrying F0, a0 and the delayed reflex term like the others) plus a share of the
        one user-load object of all multi-point muscles (:meth:`_add_path_object`)."""
        for b, _p in m.path:
            if b != "base" and b not in self.bodies:
                raise ModelError(f"muscle {m.name}: path point on unknown body '{b}' "
                                 f"(bodies: {', '.join(['base', *self.bodies])})")
        pts = [(b, self.local(b, p) if b != "base" else np.asarray(p, float)) for b, p in m.path]
        wraps = []
        for w in getattr(m, "wraps", ()) or ():
            if w.body != "base" and w.body not in self.bodies:
                raise ModelError(f"muscle {m.name}: wrap surface {w.name or ''} on unknown body '{w.body}'")
            if w.body == "base":
                wraps.append((w.body, np.asarray(w.center, float), w.frame(), _wrap_shape(w), w.quadrant, w.range))
            else:
                wraps.append((w.body, self.local(w.body, w.center), self.model_frame[w.body][1].T @ w.frame(),
                              _wrap_shape(w), w.quadrant, w.range))
        extras = [None] * len(pts)   # OpenSim moving / conditional points (issue 15)
        names = {c for cj in getattr(self.model, "coordinate_joints", ()) for c in cj.coords}
        for k, (cn, lo, hi) in (getattr(m, "conditions", None) or {}).items():
            if cn not in names:
                raise ModelError(f"muscle {m.name}: conditional point {k} follows unknown coordinate '{cn}'")
            extras[k] = {"cond": (cn, lo, hi)}
        for k, (origin, Lm, funcs) in (getattr(m, "moving", None) or {}).items():
            for cn, _ in funcs:
                if cn is not None and cn not in names:
                    raise ModelError(f"muscle {m.name}: moving point {k} follows unknown coordinate '{cn}'")
            b = m.path[k][0]
            if b == "base":
                loc0, Ll = np.asarray(origin, float), np.asarray(Lm, float)
            else:
                loc0 = self.local(b, origin)
                Ll = np.column_stack([self.local(b, origin + Lm[:, a]) - loc0 for a in range(3)])
            extras[k] = {**(extras[k] or {}), "moving": (loc0, Ll, funcs)}
        if not any(extras):
            extras = None
        self._muscle_geo.append((pts, float(m.L0 if l_ref is None else l_ref), float(m.L0), float(m.V0), wraps,
                                 extras))
        (b0, p0), (b1, p1) = m.path[0], m.path[-1]
        m0, m1 = self._marker_pos(b0, p0), self._marker_pos(b1, p1)
        via = len(m.path) > 2 or bool(wraps) or extras is not None
        delayed = bool(self._delayed[len(self.muscle_items)])
        law = law_of(m)
        self._laws.append(law)
        # a compliant tendon has no symbolic form (an iterative equilibrium): Python user function
        sym = self.symbolic and (law.kind == "pennestri2007" or law.tendon == "rigid")
        uf = None if via else _muscle_uf(m.L0, m.V0, sym, l_ref, delayed=delayed,
                                         gains=self.reflex, index=len(self.muscle_items), law=law)
        co = self.mbs.AddObject(ObjectConnectorSpringDamper(
            name=m.name, markerNumbers=[m0, m1], referenceLength=m.L0, stiffness=m.F0,
            damping=DELAY_OFFSET if delayed else 0.0,
            force=0.0, springForceUserFunction=uf if (uf is not None and not sym) else 0,
            activeConnector=not via,
            visualization={"show": False, "drawSize": -1.0, "color": [-1.0, -1.0, -1.0, -1.0]}))
        if sym and not via:
            sf = CreateSymbolicUserFunction(self.mbs, uf, "springForceUserFunction", co)
            self.mbs.SetObjectParameter(co, "springForceUserFunction", sf)
            self._keep.append(sf)
        if via:
            self._via.append(len(self.muscle_items))
        self.muscle_items.append(co)
        self.muscle_markers.append((m0, m1))

    def _add_path_object(self):
        """One ``ObjectGenericODE2`` (no mass, stiffness or damping matrices) on the nodes of the
        bodies the multi-point muscles touch, whose Python force user function applies every
        multi-point muscle's tension along each of its segments (vectorised numpy,
        :class:`_PathKinematics`) and whose Jacobian user function returns the analytic stiffness
        and damping (B^T dF/dl B + F d2l/dq2, b^T dF/dldot b; incl. the reflex where the
        activation is not clipped), so Newton and the static solver see the exact tangent.

        Why this and not one connector per segment: a segment connector's user function sees only
        its own length, while the Hill force depends on the total path length and rate; with
        segment connectors the other segments' lengths would have to be frozen per step (explicit
        coupling, no Jacobian across segments) or read back through ``mbs`` in Python for every
        segment (measured in tests/test_via_paths.py's timing note and docs/osim_import.md). One
        object per system evaluates all paths in a single Python call per residual."""
        via = self._via
        if self.cockpit is not None:
            on_base = [self.model.muscles[i].name for i in via
                       if any(b == "base" for b, _ in self._muscle_geo[i][0])
                       or any(w[0] == "base" for w in self._muscle_geo[i][4])]
            if on_base:
                raise ModelError(f"rotational seat motion: multi-point/wrapped muscle path(s) with points or "
                                 f"surfaces on the base are not supported yet ({', '.join(on_base[:5])}); "
                                 f"their numpy path kinematics hold base points fixed in the inertial frame")
        bodies = []
        cjs = self._coordinate_joints(via)
        for i in via:
            for b in ([b for b, _ in self._muscle_geo[i][0]] + [w[0] for w in self._muscle_geo[i][4]]
                      + [b for cj in cjs for b in (cj.parent, cj.child)]):
                if b != "base" and b not in bodies:
                    bodies.append(b)
        nodes = [self.nodes[b] for b in bodies]
        self._path_bodies = list(bodies)
        n_loc = 7 * len(nodes)
        col = {b: np.arange(7 * k, 7 * k + 7) for k, b in enumerate(bodies)}
        paths = []
        for i in via:
            path = []
            ex = self._muscle_geo[i][5] or [None] * len(self._muscle_geo[i][0])
            for (b, loc), x in zip(self._muscle_geo[i][0], ex):
                if b == "base":
                    path.append((None, None, loc, x))
                else:
                    ref = np.array(self.mbs.GetNode(self.nodes[b])["referenceCoordinates"], float)
                    path.append((col[b], ref, loc, x))
            paths.append(path)
        refs = {b: np.array(self.mbs.GetNode(self.nodes[b])["referenceCoordinates"], float) for b in bodies}
        wraps = [[(None if w[0] == "base" else col[w[0]], None if w[0] == "base" else refs[w[0]], *w[1:])
                  for w in self._muscle_geo[i][4]] for i in via]
        pk = _PathKinematics(paths, n_loc, wraps, self._coordinate_rows(cjs, col, refs))
        par = np.array([self._muscle_geo[i][1:4] for i in via], float).reshape(-1, 3)
        l_ref, L0, V0 = par[:, 0], par[:, 1], par[:, 2]
        cos = [self.muscle_items[i] for i in via]
        g, mbs_ = self.reflex, self.mbs
        via_idx = np.array(via, int)
        laws = LawSet([self._laws[i] for i in via])
        # per muscle: delayed (reflex term r from the damping parameter, written by the pre-step;
        # no reflex share in the Jacobian) or undelayed (reflex from the current state)
        dmask = self._delayed[via_idx]
        delayed, mixed = bool(dmask.all()), bool(dmask.any() and not dmask.all())

        def params():
            F0 = np.array([mbs_.GetObjectParameter(co, "stiffness") for co in cos], float)
            a0 = np.array([mbs_.GetObjectParameter(co, "force") for co in cos], float)
            if delayed or mixed:
                r = np.array([mbs_.GetObjectParameter(co, "damping") for co in cos], float) - DELAY_OFFSET
                return F0, a0, r, None
            return F0, a0, None, None

        def activation(t, l, ld, a0, r):
            if delayed:
                pre = a0 + r
                return np.clip(pre, 0.0, 1.0), pre, 0.0, 0.0
            kp = g.kp[via_idx]
            kd = np.full(len(via), g.kd_transient) if t < g.t_transient else g.kd[via_idx]
            pre = a0 + kp * (l - l_ref) / L0 + kd * ld / V0
            if mixed:
                pre = np.where(dmask, a0 + r, pre)
                kp, kd = np.where(dmask, 0.0, kp), np.where(dmask, 0.0, kd)
            return np.clip(pre, 0.0, 1.0), pre, kp, kd

        def force_uf(mbs, t, itemNumber, q, q_t):
            if self._constraints_only:  # phi(): only the algebraic residual is read
                return np.zeros(n_loc)
            if getattr(self, "_muscles_off", False):
                # muscles_off(): every F0 is 0, so the force is exactly 0; skipping the path
                # evaluation matters with wrapped paths (issue 15: the finite-difference stiffness
                # of the composed full-limb pilot evaluated every wrapped path per column group)
                return np.zeros(n_loc)
            F0, a0, r, _ = params()
            l, ld, cache = pk.fast_state(q, q_t)
            a, _, _, _ = activation(t, l, ld, a0, r)
            F = F0 * laws.evaluate(l, ld, a, derivatives=False)
            return pk.fast_force(cache, F)

        def jac_uf(mbs, t, itemNumber, q, q_t, fODE2, fODE2_t):
            if fODE2 == 0.0 and fODE2_t == 0.0:
                # constraint_jacobian's call (scalar factors 0): the muscle Jacobian is not needed; with
                # wrapped paths (finite-difference Hessians) computing it cost seconds per call
                return np.zeros((n_loc, n_loc))
            if getattr(self, "_muscles_off", False):   # every F0 is 0: K = D = 0 exactly
                return np.zeros((n_loc, n_loc))
            F0, a0, r, _ = params()
            l, ld, B, bv, Hb = pk.full(q, q_t, hessian=True)
            a, pre, kp, kd = activation(t, l, ld, a0, r)
            inside = ((pre > 0.0) & (pre < 1.0)).astype(float)
            f, dfdl, dfdv, dfda = laws.evaluate(l, ld, a)
            F = F0 * f
            kl = F0 * (dfdl + dfda * kp * inside / L0)
            kv = F0 * (dfdv + dfda * kd * inside / V0)
            K = bv.T @ (kl[:, None] * B) + np.tensordot(F, Hb, axes=1)
            D = bv.T @ (kv[:, None] * bv)
            return fODE2 * K + fODE2_t * D

        z = np.zeros((n_loc, n_loc))
        self.path_object = self.mbs.AddObject(ObjectGenericODE2(
            nodeNumbers=nodes, massMatrix=z, stiffnessMatrix=z, dampingMatrix=z,
            forceUserFunction=force_uf, jacobianUserFunction=jac_uf))
        self._path_uf = (force_uf, jac_uf, pk)
        # Exudyn 1.13.6's symbolic vectors longer than 7 entries crash (indexing or any operation:
        # 'free(): invalid pointer' / segfault), so the symbolic path force is limited to paths on
        # one body besides the base (n_loc = 7)
        sym_ok = (n_loc <= 7 and not any(self._muscle_geo[i][4] or self._muscle_geo[i][5] for i in via)
                  and not dmask.any()
                  and all(lw.kind == "pennestri2007" for lw in laws.laws))
        self._path_sym = {"paths": paths, "n_loc": n_loc, "l_ref": l_ref, "L0": L0, "V0": V0, "cos": cos,
                          "via": list(via), "fn": None} if sym_ok else None

    def _symbolic_path_function(self):
        """The path object's force as ONE Exudyn symbolic vector function (C++; issue 15), the same
        quantity as the Python ``force_uf`` (-sum_m F_m dl_m/dq): per muscle the path points
        p = c + A(e) s (Exudyn's unnormalised A), segment vectors d, length l = sum |d|, rate
        ldot = sum u . (pdot_b - pdot_a) (a segment within one rigid body: its constant length only,
        it applies no net force to that body; with unit Euler parameters, which the normalisation
        constraint holds, exactly what the Python function computes), the Pennestri force with the reflex (lean tree,
        make_law_lean) and the generalised force -F sum_i E_i g_i (g_i = dl/dp_i, E_i = dp_i/dq^T),
        built from vector and matrix nodes so that each muscle's force is evaluated once. F0 and a0
        are named symbolic variables, synchronised from the holder connectors' parameters by
        :meth:`_sync_path_variables`. Only for paths on one body besides the base (Exudyn 1.13.6
        crashes on symbolic vectors longer than 7), without wrap surfaces, without a reflex delay
        and with the Pennestri law (else None: the Python function stays). No Jacobian function:
        Exudyn differentiates it numerically (with modified Newton: rarely)."""
        d = self._path_sym
        if d is None:
            return None
        if d["fn"] is not None:
            return d["fn"]
        paths, n_loc = d["paths"], d["n_loc"]
        g = self.reflex
        lean = make_law_lean(esym, np_mode=False)
        R = esym.Real
        d["F0"] = [R("F0", 0.0) for _ in paths]
        d["a0"] = [R("a0", 0.0) for _ in paths]
        kdt, tt = g.sym["kd_transient"], g.sym["t_transient"]

        def const_matrix(rows):
            return esym.Matrix([[float(x) for x in r] for r in rows])

        def point_terms(q, q_t, idx, ref, loc):
            """(p, pdot, gen) of a path point: position and velocity Vector(3) and gen(f), the
            generalised force Vector(n_loc) of a point force f, in Exudyn's marker convention
            (pdot = cdot - A S G edot, EP force G^T S A^T f, S = skew(s), G the local EP matrix)."""
            if idx is None:
                return esym.Vector([float(x) for x in loc]), None, None
            ix = [int(k) for k in idx]
            e0, e1, e2, e3 = (q[ix[3 + k]] + float(ref[3 + k]) for k in range(4))
            A = [[1.0 - 2.0 * (e2 * e2 + e3 * e3), 2.0 * (e1 * e2 - e0 * e3), 2.0 * (e1 * e3 + e0 * e2)],
                 [2.0 * (e1 * e2 + e0 * e3), 1.0 - 2.0 * (e1 * e1 + e3 * e3), 2.0 * (e2 * e3 - e0 * e1)],
                 [2.0 * (e1 * e3 - e0 * e2), 2.0 * (e2 * e3 + e0 * e1), 1.0 - 2.0 * (e1 * e1 + e2 * e2)]]
            G = [[-2.0 * e1, 2.0 * e0, 2.0 * e3, -2.0 * e2], [-2.0 * e2, -2.0 * e3, 2.0 * e0, 2.0 * e1],
                 [-2.0 * e3, 2.0 * e2, -2.0 * e1, 2.0 * e0]]
            MA, MAT = esym.Matrix(A), esym.Matrix([[A[r][c] for r in range(3)] for c in range(3)])
            MG, MGT = esym.Matrix(G), esym.Matrix([[G[r][c] for r in range(3)] for c in range(4)])
            S = const_matrix(_skew(np.asarray(loc, float)))
            c = esym.Vector([q[ix[k]] + float(ref[k]) for k in range(3)])
            # p = c + A(e) s with A(e) s = s + 2 e0 (w x s) + 2 w x (w x s), w = (e1, e2, e3): fewer
            # nodes than the matrix (each use of p evaluates it again)
            w = esym.Vector([e1, e2, e3])
            W = esym.Matrix([[R(0.0), -1.0 * e3, e2], [e3, R(0.0), -1.0 * e1], [-1.0 * e2, e1, R(0.0)]])
            t = const_matrix(-_skew(np.asarray(loc, float))) * w  # w x s = -S w
            p = c + esym.Vector([float(x) for x in loc]) + (2.0 * e0) * t + 2.0 * (W * t)
            pd = esym.Vector([q_t[ix[k]] for k in range(3)]) - MA * (S * (MG * esym.Vector([q_t[ix[3 + k]] for k in range(4)])))
            Pt, Pe = np.zeros((n_loc, 3)), np.zeros((n_loc, 4))
            Pt[ix[:3], range(3)] = 1.0
            Pe[ix[3:], range(4)] = 1.0
            Pt, Pe = const_matrix(Pt), const_matrix(Pe)

            def gen(f):
                return Pt * f + Pe * (MGT * (S * (MAT * f)))
            return p, pd, gen

        def body_key(ix):
            return None if ix is None else tuple(int(k) for k in ix)

        def fn(mbs, t, itemNumber, q, q_t):
            total = None
            for m, path in enumerate(paths):
                i = d["via"][m]
                pts = [point_terms(q, q_t, ix, rf, lc) for ix, rf, lc, *_ in path]
                keys = [body_key(ix) for ix, *_ in path]
                # a segment between two points of one body (or of the base) has a constant length
                # and applies no net force to that rigid body: it enters only as its length
                L_fixed = sum(float(np.linalg.norm(np.asarray(path[k + 1][2], float) - np.asarray(path[k][2], float)))
                              for k in range(len(path) - 1) if keys[k] == keys[k + 1])
                free = [k for k in range(len(path) - 1) if keys[k] != keys[k + 1]]
                segs = {k: pts[k + 1][0] - pts[k][0] for k in free}
                us = {k: (1.0 / segs[k].NormL2()) * segs[k] for k in free}
                L = R(L_fixed)
                for k in free:
                    L = L + segs[k].NormL2()
                Lt = R(0.0)
                for k in free:
                    va, vb = pts[k][1], pts[k + 1][1]
                    dvel = vb if va is None else ((-1.0) * va if vb is None else vb - va)
                    Lt = Lt + us[k] * dvel
                xi = L * (1.0 / float(d["L0"][m])) - 1.0
                vn = Lt * (1.0 / float(d["V0"][m]))
                kde = esym.IfThenElse(t < tt, kdt, g.sym_kd[i])
                a = d["a0"][m] + g.sym_kp[i] * ((L - float(d["l_ref"][m])) * (1.0 / float(d["L0"][m]))) + kde * vn
                a = esym.min(esym.max(a, R(0.0)), R(1.0))
                F = d["F0"][m] * lean(xi, vn, a)
                B = None
                for k, (p, pd, gen) in enumerate(pts):
                    if gen is None:
                        continue
                    gk = None  # dl/dp_k = u_in - u_out (segments to other bodies only)
                    if k - 1 in us:
                        gk = us[k - 1]
                    if k in us:
                        gk = (-1.0) * us[k] if gk is None else gk - us[k]
                    if gk is None:
                        continue
                    term = gen(gk)
                    B = term if B is None else B + term
                if B is None:
                    continue
                fm = (-1.0 * F) * B
                total = fm if total is None else total + fm
            return total if total is not None else esym.Vector([0.0] * n_loc)

        sf = _symbolic_generic_force(self.mbs, fn, self.path_object, n_loc)
        d["fn"] = sf
        self._keep.append(sf)
        self._sync_path_variables()
        return sf

    def _sync_path_variables(self):
        """Copy F0 (``stiffness``) and a0 (``force``) of the multi-point muscles' holder connectors
        into the symbolic path function's variables (set_activations, ramps, muscles_off write
        the connectors)."""
        d = self._path_sym
        if d is None or d.get("fn") is None:
            return
        for co, vF, va in zip(d["cos"], d["F0"], d["a0"]):
            vF.SetValue(float(self.mbs.GetObjectParameter(co, "stiffness")))
            va.SetValue(float(self.mbs.GetObjectParameter(co, "force")))

    # ------------------------------------------------------------------ state access
    @property
    def body_names(self) -> list[str]:
        return list(self.nodes)

    def get_q(self, config=CUR) -> np.ndarray:
        return np.array(self.mbs.systemData.GetODE2Coordinates(config))

    def set_q(self, q, config=CUR, qd=None):
        self.mbs.systemData.SetODE2Coordinates(list(map(float, q)), config)
        if qd is not None:
            self.mbs.systemData.SetODE2Coordinates_t(list(map(float, qd)), config)

    def pose(self, q: np.ndarray, body: str) -> tuple[np.ndarray, np.ndarray]:
        """(CoM position, rotation matrix) of ``body`` for ODE2 coordinates ``q``."""
        if body == "base":
            return np.zeros(3), np.eye(3)
        idx, ref = self.ltg[body], self.ref[body]
        c = ref + q[idx]
        return c[:3], quat_to_matrix(c[3:7])

    def point(self, q, body: str, p_ref) -> np.ndarray:
        """Current position of the body point that is at ``p_ref`` in the reference posture."""
        p_ref = np.asarray(p_ref, float)
        if body == "base":
            return p_ref
        c, R = self.pose(q, body)
        return c + R @ self.local(body, p_ref)

    def relative_rotation(self, q, parent: str, child: str) -> np.ndarray:
        """R_parent^T R_child relative to the reference posture."""
        _, Rp = self.pose(q, parent)
        _, Rc = self.pose(q, child)
        Rp = Rp @ self.model_frame[parent][1].T
        Rc = Rc @ self.model_frame[child][1].T
        return Rp.T @ Rc

    def set_reserve(self, key: str, torque):
        """Reserve torque on the child of joint ``'parent>child'`` (and its reaction on the parent)."""
        loads = self.reserve_loads[key]
        self.mbs.SetLoadParameter(loads[0], "loadVector", list(map(float, torque)))
        if len(loads) > 1:
            self.mbs.SetLoadParameter(loads[1], "loadVector", [-float(x) for x in torque])

    def set_activations(self, a):
        for co, ai in zip(self.muscle_items, a):
            self.mbs.SetObjectParameter(co, "force", float(ai))

    def set_reflex(self, kp: float, kd: float, kd_transient: float | None = None, t_transient: float = -1.0):
        """Reflex gains of THIS system's muscles (times each muscle's ``reflex_scale``); a larger
        ``kd_transient`` is used while t < ``t_transient`` in direct runs. Other systems keep theirs.
        A delayed-reflex system gets the reflex term of its built (static) state written into the
        muscles' ``damping`` parameters, so that its static residual and linearisation see the
        steady-state reflex (a delay does not change a steady state) until a direct run's pre-step
        takes over; before 2026-12-17 they saw no reflex at all, which is exact only when every
        muscle sits at its reflex reference length (the arm-only points, not a composed pilot)."""
        self.reflex.set(kp, kd, kd_transient, t_transient)
        if self._delayed.any() and self.muscle_items:
            _, par = self._geo_arrays()
            l, _ = self.muscle_kinematics(self.get_q(INI))
            self._write_reflex_terms(self.reflex.kp * (l - par[:, 0]) / par[:, 1])

    def _write_reflex_terms(self, r) -> None:
        """The reflex activation terms ``r`` (all muscles) of a delayed-reflex system into the
        delayed muscles' ``damping`` parameters, shifted by :data:`DELAY_OFFSET` (their user
        functions read them from there; the undelayed muscles compute their own)."""
        r = (np.maximum(r, -DELAY_OFFSET) + DELAY_OFFSET).tolist()
        for i in np.flatnonzero(self._delayed).tolist():
            self.mbs.SetObjectParameter(self.muscle_items[i], "damping", r[i])

    def muscle_lengths(self, q) -> np.ndarray:
        """Path length of every model muscle (sum of its segments) at ODE2 coordinates ``q``."""
        out = np.empty(len(self.model.muscles))
        for i, m in enumerate(self.model.muscles):
            P = [self.point(q, b, p) for b, p in m.path]
            out[i] = sum(float(np.linalg.norm(P[k + 1] - P[k])) for k in range(len(P) - 1))
        if any(getattr(m, "wraps", None) or getattr(m, "moving", None) or getattr(m, "conditions", None)
               for m in self.model.muscles):
            if len(self._muscle_geo) != len(self.model.muscles):
                raise ModelError("muscle lengths of wrapped paths need a system built with its muscles")
            pk, _ = self._geo_arrays()
            for i in pk.wrapped:
                out[i] = pk._wrap_eval(i, q)[0]
        return out

    def lengths_from_poses(self, body_pos, body_rot, muscles=None) -> np.ndarray:
        """Muscle path lengths (T, nm) from stored body poses (T, nb, 3) / (T, nb, 3, 3) in the
        order of :attr:`bodies` (the direct run's sensors); ``muscles``: indices (default all)."""
        names = list(self.bodies)
        sel = range(len(self._muscle_geo)) if muscles is None else muscles
        out = np.zeros((body_pos.shape[0], len(sel)))
        for j, i in enumerate(sel):
            P = []
            for b, loc in self._muscle_geo[i][0]:
                if b == "base":
                    P.append(np.broadcast_to(loc, (body_pos.shape[0], 3)))
                else:
                    k = names.index(b)
                    P.append(body_pos[:, k] + np.einsum("tij,j->ti", body_rot[:, k], loc))
            for k in range(len(P) - 1):
                out[:, j] += np.linalg.norm(P[k + 1] - P[k], axis=1)
        wrapped = [(j, i) for j, i in enumerate(sel) if self._muscle_geo[i][4] or self._muscle_geo[i][5]]
        if wrapped:  # coordinates from the poses, then the wrapped path per sample
            pk, _ = self._geo_arrays()
            for t in range(body_pos.shape[0]):
                q = np.zeros(self.n)
                for k, b in enumerate(names):
                    ep = matrix_to_quat(body_rot[t, k])
                    ref = self.ref[b]
                    if ep @ ref[3:7] < 0:
                        ep = -ep
                    q[self.ltg[b]] = np.concatenate([body_pos[t, k], ep]) - ref
                for j, i in wrapped:
                    out[t, j] = pk._wrap_eval(i, q)[0]
        return out

    # ------------------------------------------------------------------ muscle kinematics (numpy)
    def _geo_arrays(self):
        """(path kinematics of all muscles in the system's coordinates, parameters (nm, 3):
        l_ref, L0, V0)."""
        if self._geo is None:
            paths = [[(None, None, loc, x) if b == "base" else (self.ltg[b], self.ref[b], loc, x)
                      for (b, loc), x in zip(g[0], g[5] or [None] * len(g[0]))] for g in self._muscle_geo]
            wraps = [[(None if w[0] == "base" else self.ltg[w[0]], None if w[0] == "base" else self.ref[w[0]], *w[1:])
                      for w in g[4]] for g in self._muscle_geo]
            par = np.array([g[1:4] for g in self._muscle_geo], float).reshape(-1, 3)
            cjs = self._coordinate_joints(range(len(self._muscle_geo)))
            self._geo = (_PathKinematics(paths, self.n, wraps, self._coordinate_rows(cjs, self.ltg, self.ref)), par)
        return self._geo

    def _coordinate_joints(self, muscles) -> list:
        """The model's coordinate joints (pilotsim.model.osim_coords) if any of ``muscles`` has
        moving or conditional points (issue 15), else []."""
        if not any(self._muscle_geo[i][5] for i in muscles):
            return []
        cjs = list(getattr(self.model, "coordinate_joints", ()) or ())
        for cj in cjs:
            for b in (cj.parent, cj.child):
                if b != "base" and b not in self.nodes:
                    raise ModelError(f"coordinates {cj.name}: unknown body '{b}'")
        return cjs

    def _coordinate_rows(self, cjs, cols, refs) -> list:
        """[(joint, (idx, ref, R0) of the parent, of the child)] for :class:`_PathKinematics`."""
        def one(b):
            if b == "base":
                return (None, None, None)
            return (np.asarray(cols[b]), np.asarray(refs[b], float), self.model_frame[b][1])
        return [(cj, one(cj.parent), one(cj.child)) for cj in cjs]

    def muscle_kinematics(self, q, qd=None, *, jacobian=False, hessian=False):
        """Muscle lengths and rates at (q, qd) with Exudyn's Euler-parameter kinematics (numpy),
        for paths of any number of points (:class:`_PathKinematics`).

        Returns (l, ldot) [m, m/s]; with ``jacobian`` also (B, b): B = dl/dq (nm, n), the gradient
        of the length (Exudyn's positions use the unnormalised quadratic A(e)), and
        b = sum over segments of J_G^T u (nm, n), the virtual-work vector the muscle force is
        applied with (velocity Jacobian with the EP matrix G: it differs from B only along the
        EP-normalisation directions, which the constraint removes; ldot = b qd); with ``hessian``
        also db/dq (nm, n, n) in closed form (the path-curvature terms of every segment)."""
        pk, _ = self._geo_arrays()
        if not (jacobian or hessian):
            l, ld, _ = pk.state(q, qd)
            return l, ld
        return pk.full(q, qd, hessian=hessian)

    @property
    def lawset(self) -> LawSet:
        """The muscles' laws (pilotsim.model.muscle_law.LawSet), in the order of muscle_items."""
        if self._lawset is None:
            self._lawset = LawSet(self._laws)
        return self._lawset

    def muscle_parameters(self) -> tuple[np.ndarray, np.ndarray]:
        """(F0, a0) per muscle as set in the connectors [N, 1]."""
        F0 = np.array([float(self.mbs.GetObjectParameter(co, "stiffness")) for co in self.muscle_items])
        a0 = np.array([float(self.mbs.GetObjectParameter(co, "force")) for co in self.muscle_items])
        return F0, a0

    def muscle_linear_parts(self, q, qd=None, *, bound_rule: str = BOUND_RULE) -> dict:
        """Analytic muscle stiffness and damping at (q, qd) (module docstring): dict with K_i, K_r,
        D_i, D_r (n, n) [N/m...], the per-muscle clip factor ``g`` and forces ``F`` [N], and
        ``reflex_groups``: [(tau_g [s], K_r,g, D_r,g)] the reflex share of the muscles with each
        distinct delay of :attr:`reflex_delays_s` (ascending; sums K_r, D_r; one entry: K_r, D_r)."""
        n = self.n
        nm = len(self.muscle_items)
        z = np.zeros((n, n))
        if nm == 0:
            return dict(K_i=z, K_r=z.copy(), D_i=z.copy(), D_r=z.copy(), g=np.zeros(0), F=np.zeros(0),
                        a_pre=np.zeros(0), reflex_groups=[])

        l, ldot, B, bv, Hb = self.muscle_kinematics(q, qd, hessian=True)
        _, par = self._geo_arrays()
        l_ref, L0, V0 = par[:, 0], par[:, 1], par[:, 2]
        F0, a0 = self.muscle_parameters()
        kp, kd = self.reflex.kp, self.reflex.kd
        v = ldot / V0
        a_pre = a0 + kp * (l - l_ref) / L0 + kd * v
        a = np.clip(a_pre, 0.0, 1.0)
        g = reflex_gain_factor(a_pre, bound_rule)
        # every law's (f, df/dl, df/dldot, df/da), normalised (pilotsim.model.muscle_law.LawSet):
        # Pennestri dF/dl = F0 (f1' f2 a + f3')/L0, dF/da = F0 f1 f2 (as in the module docstring)
        f, dfdl, dfdv, dfda = self.lawset.evaluate(l, ldot, a)
        F = F0 * f
        kl_i = F0 * dfdl
        kl_r = F0 * dfda * g * kp / L0
        kv_i = F0 * dfdv
        kv_r = F0 * dfda * g * kd / V0
        # generalised muscle force f = -F b  =>  K = -df/dq = dF/dl b B^T + F db/dq, D = dF/dldot b b^T
        K_i = bv.T @ (kl_i[:, None] * B) + np.tensordot(F, Hb, axes=1)
        K_r, D_r = bv.T @ (kl_r[:, None] * B), bv.T @ (kv_r[:, None] * bv)
        # the reflex share per distinct delay (sum = K_r, D_r); one entry holds K_r, D_r themselves
        taus = np.asarray(self.reflex_delays_s, float)
        groups = []
        for tau in np.unique(taus).tolist():
            if len(groups) == 0 and np.all(taus == tau):
                groups.append((float(tau), K_r, D_r))
                break
            sel = (taus == tau).astype(float)
            groups.append((float(tau), bv.T @ ((kl_r * sel)[:, None] * B), bv.T @ ((kv_r * sel)[:, None] * bv)))
        return dict(K_i=K_i, K_r=K_r, D_i=bv.T @ (kv_i[:, None] * bv), D_r=D_r, g=g, F=F, a_pre=a_pre,
                    reflex_groups=groups)

    @contextlib.contextmanager
    def muscles_off(self):
        """Temporarily set every muscle's F0 to 0 (its user function then returns 0)."""
        F0 = [self.mbs.GetObjectParameter(co, "stiffness") for co in self.muscle_items]
        try:
            for co in self.muscle_items:
                self.mbs.SetObjectParameter(co, "stiffness", 0.0)
            self._muscles_off = True
            yield
        finally:
            self._muscles_off = False
            for co, f in zip(self.muscle_items, F0):
                self.mbs.SetObjectParameter(co, "stiffness", float(f))

    # ------------------------------------------------------------------ system matrices
    def _solver(self):
        if self._static is None:
            s = _simulation_settings()
            s.solution.sensors.active = False
            s.staticSolver.verboseMode = 0
            sol = exu.MainSolverStatic()
            sol.InitializeSolver(self.mbs, s)
            self._static = (sol, s)
        return self._static

    def close_solver(self):
        if self._static is not None:
            sol, s = self._static
            sol.FinalizeSolver(self.mbs, s)
            self._static = None

    def residual(self, q, qd=None, lam=None) -> tuple[np.ndarray, np.ndarray]:
        """(generalised ODE2 forces incl. -C_q^T lambda, algebraic residuals) at (q, qd)."""
        sol, s = self._solver()
        self.set_q(q, CUR, qd if qd is not None else np.zeros(self.n))
        self.mbs.systemData.SetAECoordinates(list(np.zeros(self.nAE) if lam is None else lam), CUR)
        sol.ComputeNewtonResidual(self.mbs, s)
        r = np.array(sol.GetSystemResidual())
        return r[:self.n].copy(), r[self.n:].copy()

    def forces(self, q, qd=None) -> np.ndarray:
        """Generalised applied forces f(q, qd) (gravity, muscles, springs; lambda = 0)."""
        return self.residual(q, qd)[0]

    def constraint_jacobian(self, q) -> np.ndarray:
        sol, s = self._solver()
        self.set_q(q, CUR)
        sol.ComputeJacobianODE2RHS(self.mbs, scalarFactor_ODE2=0.0, scalarFactor_ODE2_t=0.0, scalarFactor_ODE1=0.0)
        sol.ComputeJacobianAE(self.mbs, scalarFactor_ODE2=1.0, scalarFactor_ODE2_t=0.0, scalarFactor_ODE1=0.0,
                              velocityLevel=False)
        return np.array(sol.GetSystemJacobian())[self.n:, :self.n].copy()

    def active_rows(self) -> np.ndarray:
        """Indices of algebraic equations that are real constraints (not free generic-joint axes)."""
        if self._rows is None:
            C = self.constraint_jacobian(self.get_q(INI))
            self._rows = np.nonzero(np.linalg.norm(C, axis=1) > 1e-12)[0]
        return self._rows

    #: set while phi() evaluates the residual: the via-point muscles' user function (which does not
    #: enter the algebraic residual) returns zeros instead of evaluating every (wrapped) path
    _constraints_only = False

    def _no_slow_muscles(self):
        """Context switching the muscles off while only constraints are evaluated, when some muscle
        law runs in Python (a compliant tendon): Exudyn evaluates every force with the residual
        and the Jacobian, and those would dominate the inverse kinematics (else a no-op)."""
        slow = any(lw.kind != "pennestri2007" and lw.tendon != "rigid" for lw in self._laws)
        return self.muscles_off() if slow else contextlib.nullcontext()

    def phi(self, q) -> np.ndarray:
        self._constraints_only = True
        try:
            with self._no_slow_muscles():
                return self.residual(q)[1][self.active_rows()]
        finally:
            self._constraints_only = False

    def C(self, q) -> np.ndarray:
        with self._no_slow_muscles():
            return self.constraint_jacobian(q)[self.active_rows()]

    def project(self, q, iters=20, tol=1e-13) -> np.ndarray:
        """Back onto the constraint manifold phi(q) = 0 by minimum-norm Gauss-Newton steps."""
        q = np.array(q, float)
        for _ in range(iters):
            phi = self.phi(q)
            if np.abs(phi).max() < tol:
                break
            # minimum-norm step by complete orthogonal factorisation (LAPACK gelsy; the SVD of
            # numpy's lstsq took 10 ms per step on the two-arm pilot's 185 x 322 Jacobian)
            q = q - scipy.linalg.lstsq(self.C(q), phi, lapack_driver="gelsy")[0]
        return q

    def mass_matrix(self, q) -> np.ndarray:
        sol, s = self._solver()
        self.set_q(q, CUR)
        sol.ComputeMassMatrix(self.mbs)
        return np.array(sol.GetSystemMassMatrix())[:self.n, :self.n].copy()

    def _damping_exudyn(self, q, qd=None) -> np.ndarray:
        sol, s = self._solver()
        self.set_q(q, CUR, qd if qd is not None else np.zeros(self.n))
        sol.ComputeJacobianODE2RHS(self.mbs, scalarFactor_ODE2=0.0, scalarFactor_ODE2_t=-1.0, scalarFactor_ODE1=0.0)
        return np.array(sol.GetSystemJacobian())[:self.n, :self.n].copy()

    def coordinate_coupling(self) -> list[np.ndarray]:
        """Per ODE2 coordinate j, the coordinates whose residual can depend on it: those that share
        an Exudyn object (body, joint, connector, muscle) with j (``GetObjectLTGODE2``; loads act on
        their own body's coordinates). The structural sparsity of the stiffness matrix; inside
        :meth:`muscles_off` without the muscles."""
        off = bool(getattr(self, "_muscles_off", False))
        cache = getattr(self, "_coupling", None)
        if cache is None:
            cache = self._coupling = {}
        if off not in cache:
            sd = self.mbs.systemData
            skip = set(self.muscle_items) if off else set()
            rows = [set([j]) for j in range(self.n)]
            for i in range(sd.NumberOfObjects()):
                if i in skip:
                    continue
                ltg = [int(k) for k in sd.GetObjectLTGODE2(i) if 0 <= int(k) < self.n]
                for j in ltg:
                    rows[j].update(ltg)
            cache[off] = [np.array(sorted(r), dtype=int) for r in rows]
        return cache[off]

    def fd_colours(self) -> list[list[int]]:
        """Groups of coordinates whose residual supports are disjoint (greedy distance-2 colouring
        of :meth:`coordinate_coupling`): perturbing a whole group at once gives each member's
        column of the finite-difference stiffness exactly (Curtis, Powell & Reid 1974, J Inst Math
        Appl 13:117-119). The two-arm pilot: 322 coordinates in 63 groups (42 with the muscles off)."""
        off = bool(getattr(self, "_muscles_off", False))
        cache = getattr(self, "_colours", None)
        if cache is None:
            cache = self._colours = {}
        if off not in cache:
            rows = self.coordinate_coupling()
            groups, covered = [], []
            for j in range(self.n):
                rj = set(rows[j].tolist())
                for g, cov in zip(groups, covered):
                    if not (cov & rj):
                        g.append(j)
                        cov |= rj
                        break
                else:
                    groups.append([j])
                    covered.append(set(rj))
            cache[off] = groups
        return cache[off]

    def _stiffness_fd(self, q, lam, eps, *, dense: bool = False) -> np.ndarray:
        """-d r/dq by central differences (step eps max(1, |q_j|)). Columns are perturbed in
        groups (:meth:`fd_colours`), which gives the same matrix as one column at a time
        (``dense=True``, the reference; tests/test_numerics.py) with 2 x 69 instead of 2 x 322
        residual evaluations on the two-arm pilot (2 x 42 with the muscles off)."""
        n = self.n
        K = np.zeros((n, n))
        h_all = eps * np.maximum(1.0, np.abs(q))
        groups = [[j] for j in range(n)] if dense else self.fd_colours()
        rows = self.coordinate_coupling()
        for g in groups:
            qp, qm = q.copy(), q.copy()
            qp[g] += h_all[g]
            qm[g] -= h_all[g]
            d = self.residual(qp, lam=lam)[0] - self.residual(qm, lam=lam)[0]
            if dense:
                K[:, g[0]] = -d / (2 * h_all[g[0]])
                continue
            for j in g:
                K[rows[j], j] = -d[rows[j]] / (2 * h_all[j])
        return K

    def linear_parts(self, q, lam, *, qd=None, eps=1e-7, bound_rule: str = BOUND_RULE) -> dict:
        """Stiffness and damping split as K = K_rest + K_i + K_r, D = D_rest + D_i + D_r (module
        docstring): the muscles analytically (intrinsic i, reflex r), the rest with the muscles
        switched off, K_rest by central differences (step ``eps``) of the full static residual
        (incl. the constraint-force stiffness), D_rest from Exudyn's Jacobian."""
        parts = self.muscle_linear_parts(q, qd, bound_rule=bound_rule)
        with self.muscles_off():
            parts["K_rest"] = self._stiffness_fd(q, lam, eps)
            parts["D_rest"] = self._damping_exudyn(q, qd)
        return parts

    def damping_matrix(self, q, qd=None, *, muscles: str = "analytic", bound_rule: str = BOUND_RULE) -> np.ndarray:
        """D = -d f / d qdot. ``muscles='analytic'`` (default): the muscles' B^T diag(dF/dldot) B plus
        Exudyn's Jacobian of the rest (symmetric where the law is); 'numerical': Exudyn's numerical
        (forward-difference) Jacobian of everything, the pre-issue-14 behaviour (one-sided at the
        activation clip)."""
        if muscles == "numerical":
            return self._damping_exudyn(q, qd)
        p = self.muscle_linear_parts(q, qd, bound_rule=bound_rule)
        with self.muscles_off():
            D = self._damping_exudyn(q, qd)
        return D + p["D_i"] + p["D_r"]

    def stiffness_matrix(self, q, lam, eps=1e-7, *, muscles: str = "analytic",
                         bound_rule: str = BOUND_RULE) -> np.ndarray:
        """K = -d r/dq of the full residual r = f(q) - C_q^T lambda (includes the constraint-force
        stiffness that Exudyn's own linearisation omits). ``muscles='analytic'`` (default): the
        muscles in closed form, the rest by central differences with step ``eps``; 'numerical':
        central differences of everything (the pre-issue-14 behaviour; at the activation clip the
        result is the mean of the two one-sided gains, and depends on the step when a bound lies
        within it)."""
        if muscles == "numerical":
            return self._stiffness_fd(q, lam, eps)
        p = self.muscle_linear_parts(q, bound_rule=bound_rule)
        with self.muscles_off():
            K = self._stiffness_fd(q, lam, eps)
        return K + p["K_i"] + p["K_r"]

    # ------------------------------------------------------------------ solves
    def static_settings(self, max_iter=400, tol=1e-10):
        s = _simulation_settings()
        s.staticSolver.verboseMode = 0
        s.staticSolver.newton.maxIterations = max_iter
        s.staticSolver.newton.relativeTolerance = tol
        s.staticSolver.newton.absoluteTolerance = 1e-10
        s.staticSolver.stabilizerODE2term = 1.0
        s.staticSolver.numberOfLoadSteps = 1
        s.solution.sensors.active = False
        s.linearSolver.solverType = exu.LinearSolverType.EXUdense
        return s

    def set_initial(self, q, qd=None, lam=None):
        self.close_solver()
        self.set_q(q, INI, qd if qd is not None else np.zeros(self.n))
        if lam is not None:
            self.mbs.systemData.SetAECoordinates(list(lam), INI)

    def solve_static(self, stage="static equilibrium"):
        """Exudyn static solve from the initial state; result becomes the initial state."""
        self.close_solver()
        self._seat["dyn"].SetValue(0.0)
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # failures are reported as SolveError
                ok = self.mbs.SolveStatic(self.static_settings(), updateInitialValues=True)
        except Exception as exc:  # noqa: BLE001 - Exudyn raises its own SolverError/RuntimeError
            raise SolveError(f"{stage}: Exudyn's static solver failed ({str(exc).splitlines()[0][:120]}); "
                             f"a system without stiffness in some direction (e.g. a free hanging pendulum, "
                             f"whose restoring stiffness comes only from the constraint forces that "
                             f"Exudyn's static Jacobian omits) cannot be solved this way: start it at its "
                             f"equilibrium and use the inverse chain, or add passive stiffness") from None
        if not ok:
            raise SolveError(f"{stage}: Exudyn's static solver did not converge; try a posture closer "
                             f"to equilibrium, more activation or passive stiffness")
        q = self.get_q(INI)
        lam = np.array(self.mbs.systemData.GetAECoordinates(INI))
        return q, lam

    def simulate(self, t_end, dt, *, sensors_every=1, progress=None, rel_tol=1e-6, linear_solver="auto",
                 integrator="generalized_alpha", spectral_radius=0.8, abs_tol=None, modified_newton=True,
                 jacobian_updates=None, max_newton_iterations=None, stats=None, exudyn_settings=None,
                 channels="coordinates", path_forces="symbolic", jacobian_refresh=False, muscle_lengths=True):
        """Fixed-step implicit run from the initial state; returns stored channels.

        Integrator settings (case ``direct:``, docs/methods.md 5): ``integrator`` 'generalized_alpha'
        (Exudyn's index-3 generalized-alpha with ``spectral_radius`` rho_inf in [0, 1]; 1 = no
        numerical damping), 'newmark' (the same solver in its Newmark mode, beta = 1/4, gamma = 1/2:
        the trapezoidal rule, index 3) or 'trapezoidal_index2' (Exudyn's TrapezoidalIndex2 solver:
        Newmark with velocity-level constraints); Newton: ``rel_tol`` / ``abs_tol`` (Exudyn's
        relative and absolute residual tolerances), ``modified_newton`` (Jacobian kept over steps and
        updated only when the iteration stalls), ``jacobian_updates`` (Exudyn's
        modifiedNewtonJacUpdatePerStep: a new Jacobian every step), ``max_newton_iterations``.
        ``stats``: a dict filled with Exudyn's solver counters and its timer breakdown [s]
        (Newton iterations, Jacobians, residual evaluations, factorisations, sensors; for profiling).

        ``linear_solver``: 'dense', 'sparse' (Exudyn's EigenSparse) or 'auto' (sparse above 80
        coordinates: the 134-coordinate full pilot runs 3.4x faster sparse with the same
        trajectory to 1e-12 rad; the 35-coordinate arm is faster dense).

        ``path_forces``: how the multi-point muscles' forces are evaluated in the run: 'symbolic'
        (default; Exudyn's C++ symbolic vector function, :meth:`_symbolic_path_function`, where the
        paths allow it: no wrap surfaces, no reflex delay, Pennestri law; else Python) or 'python'
        (the numpy user function with its analytic Jacobian, as statics and linearisation use).
        ``jacobian_refresh``: with modified Newton, a new Jacobian at the first step after the
        reflex's start-up transient (t_transient) ends. ``muscle_lengths`` False: the output has no
        ``muscle_length`` (for runs that use only the poses, e.g. the drop of
        stages/osim_fidelity: recomputing the wrapped paths' lengths at every stored sample took
        ~20 s of arm26's 1 s drop at dt 1 ms before issue 15's speed pass)."""
        mbs = self.mbs
        self.close_solver()
        if channels not in ("coordinates", "sensors"):
            raise ModelError(f"simulate: channels must be 'coordinates' or 'sensors', got {channels!r}")
        by_coords = channels == "coordinates"
        lever_sensors = []
        grip_sensor = None
        if self.inceptor is not None:
            if not by_coords:
                lever_sensors.append(mbs.AddSensor(SensorBody(bodyNumber=self.bodies["inceptor"], storeInternal=True,
                                                              writeToFile=False,
                                                              outputVariableType=exu.OutputVariableType.RotationMatrix)))
            grip_sensor = (mbs.AddSensor(SensorObject(objectNumber=self.joint_items["grip"], storeInternal=True,
                                                      writeToFile=False,
                                                      outputVariableType=exu.OutputVariableType.ForceLocal))
                           if "grip" in self.joint_items else None)
        # NOTE: the connector's Force output ignores the spring-force user function in Exudyn
        # 1.13.6 (reads ~0 N), so muscle forces are recomputed from lengths with the muscle law
        # by the stages (pilotsim.stages.direct.muscle_forces); only lengths are sensed here.
        # channels 'coordinates' (default): one node sensor per body (its 7 coordinates) instead of
        # 2 per body + 1 per muscle + 1 for the lever; poses, lever rotation and muscle lengths are
        # then computed in numpy from them (same values: tests/test_direct_rotation.py); storing the
        # sensors was ~15 % of a default-arm step (docs/methods.md 5)
        node_s = ([mbs.AddSensor(SensorNode(nodeNumber=self.nodes[b], storeInternal=True, writeToFile=False,
                                            outputVariableType=exu.OutputVariableType.Coordinates))
                   for b in self.bodies] if by_coords else [])
        mus_L = [] if by_coords else [
            mbs.AddSensor(SensorObject(objectNumber=co, storeInternal=True, writeToFile=False,
                                       outputVariableType=exu.OutputVariableType.Distance))
            for co in self.muscle_items]
        pose_s = [] if by_coords else [
            mbs.AddSensor(SensorBody(bodyNumber=b, storeInternal=True, writeToFile=False,
                                     outputVariableType=exu.OutputVariableType.Position))
            for b in self.bodies.values()]
        rot_s = [] if by_coords else [
            mbs.AddSensor(SensorBody(bodyNumber=b, storeInternal=True, writeToFile=False,
                                     outputVariableType=exu.OutputVariableType.RotationMatrix))
            for b in self.bodies.values()]
        cockpit_s = (mbs.AddSensor(SensorBody(bodyNumber=self.cockpit["body"], storeInternal=True, writeToFile=False,
                                              outputVariableType=exu.OutputVariableType.RotationMatrix))
                     if self.cockpit is not None else None)
        if path_forces not in ("symbolic", "python"):
            raise ModelError(f"direct.path_forces: expected 'symbolic' or 'python', got {path_forces!r}")
        sym_path = self._symbolic_path_function() if (self.path_object is not None
                                                      and path_forces == "symbolic") else None
        if sym_path is not None:
            self._sync_path_variables()
            mbs.SetObjectParameter(self.path_object, "forceUserFunction", sym_path)
            mbs.SetObjectParameter(self.path_object, "jacobianUserFunction", 0)  # numerical
        mbs.Assemble()
        if self.cockpit is not None:
            self._set_rigid_rotation_rate(self.excitation.rate0())
        s = _simulation_settings()
        s.timeIntegration.endTime = t_end
        s.timeIntegration.numberOfSteps = int(round(t_end / dt))
        s.timeIntegration.verboseMode = 0
        if integrator not in ("generalized_alpha", "newmark", "trapezoidal_index2"):
            raise ModelError(f"direct.integrator: unknown integrator {integrator!r} (expected generalized_alpha, "
                             f"newmark or trapezoidal_index2)")
        s.timeIntegration.generalizedAlpha.spectralRadius = float(spectral_radius)
        if integrator == "newmark":
            s.timeIntegration.generalizedAlpha.useNewmark = True
            s.timeIntegration.generalizedAlpha.newmarkBeta = 0.25
            s.timeIntegration.generalizedAlpha.newmarkGamma = 0.5
        s.timeIntegration.newton.useModifiedNewton = bool(modified_newton)
        s.timeIntegration.newton.relativeTolerance = rel_tol
        if abs_tol is not None:
            s.timeIntegration.newton.absoluteTolerance = float(abs_tol)
        if jacobian_updates is not None:
            s.timeIntegration.newton.modifiedNewtonJacUpdatePerStep = bool(jacobian_updates)
        if max_newton_iterations is not None:
            s.timeIntegration.newton.maxIterations = int(max_newton_iterations)
        for path, value in (exudyn_settings or {}).items():  # expert/benchmark use: 'a.b.c' -> value
            obj = s
            *parents, leaf = path.split(".")
            for p_ in parents:
                obj = getattr(obj, p_)
            setattr(obj, leaf, value)
        s.timeIntegration.adaptiveStep = False
        s.solution.file.write = False   # again: exudyn_settings above may not switch it on
        if stats is not None:
            s.displayComputationTime = True  # switches Exudyn's solver timer on (printed: stdout is captured)
        s.solution.sensors.writePeriod = dt * sensors_every
        s.solution.sensors.active = True
        use_sparse = linear_solver == "sparse" or (linear_solver == "auto" and self.n > 80)
        s.linearSolver.solverType = (exu.LinearSolverType.EigenSparse if use_sparse
                                     else exu.LinearSolverType.EXUdense)
        exc = self.excitation
        self._seat["dyn"].SetValue(1.0)
        hooks = []
        if self.cockpit is not None and exc.kind != "sine":
            th_var, om_var = self._seat["theta"], self._seat["omega"]

            def seat_angle(t):  # the pre-step gets the step's end time: the constraint holds there
                th_var.SetValue(float(exc.angle(t)))
                om_var.SetValue(float(exc.rate(t)))
            hooks.append(seat_angle)
        elif exc is not None and exc.kind != "sine":
            d = np.asarray(exc.direction, float)

            def seat(t):
                a = float(exc.value(t))
                self._seat["ax"].SetValue(a * d[0])
                self._seat["ay"].SetValue(a * d[1])
                self._seat["az"].SetValue(a * d[2])
            hooks.append(seat)
        if self._delayed.any() and self.muscle_items:
            hooks.append(self._delayed_reflex_hook(dt))
        if jacobian_refresh and modified_newton and self.muscle_items and self.reflex.t_transient > 0.0:
            # the reflex's start-up damping gain switches off at t_transient: the kept Jacobian
            # (from t = 0, with the transient gain in the muscle damping) is then stale; ask Exudyn
            # for a new one at the first step after the switch (default arm, dt 8 ms: 3.60 -> 2.57
            # Newton iterations per step at rtol 1e-4, 5.5 -> 4.1 at 1e-6; docs/methods.md 5.2: with
            # it, a loose tolerance's iteration error changes, so it is opt-in)
            t_sw = self.reflex.t_transient
            state = {"done": False}

            def refresh_jacobian(t):
                if not state["done"] and t - dt >= t_sw:
                    state["done"] = True
                    dsol_ = mbs.sys.get("dynamicSolver")
                    if dsol_ is not None:
                        dsol_.conv.jacobianUpdateRequested = True
            hooks.append(refresh_jacobian)
        if progress is not None:
            hooks.append(progress)
        if sym_path is not None:
            if hooks:  # a hook may change activations (ramps): the variables follow each step
                hooks.append(lambda t: self._sync_path_variables())
        if hooks:
            def pre(mbs_, t):
                for h in hooks:
                    h(t)
                return True
            mbs.SetPreStepUserFunction(pre)
        def t_now():
            try:
                return float(mbs.systemData.GetTime(exu.ConfigurationType.Current))
            except Exception:  # noqa: BLE001
                return float("nan")
        t_start = time.perf_counter()
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # failures are reported as SolveError
                ok = mbs.SolveDynamic(s, solverType=(exu.DynamicSolverType.TrapezoidalIndex2
                                                     if integrator == "trapezoidal_index2"
                                                     else exu.DynamicSolverType.GeneralizedAlpha))
        except Exception as exc_:  # noqa: BLE001 - Exudyn raises generic errors
            raise SolveError(f"direct run: Exudyn failed at t = {t_now():.4f} s "
                             f"({str(exc_).splitlines()[0][:120]}); try a smaller dt_s") from None
        finally:
            self._seat["dyn"].SetValue(0.0)
            if sym_path is not None:  # statics and linearisation keep the Python function
                mbs.SetObjectParameter(self.path_object, "forceUserFunction", self._path_uf[0])
                mbs.SetObjectParameter(self.path_object, "jacobianUserFunction", self._path_uf[1])
        counters = {"wall_s": time.perf_counter() - t_start, "path_forces": "symbolic" if sym_path is not None
                    else ("python" if self.path_object is not None else "none")}
        dsol = mbs.sys.get("dynamicSolver")
        if dsol is not None:
            it = dsol.it
            counters.update(steps=int(it.currentStepIndex), newton_iterations=int(it.newtonStepsCount),
                            jacobians=int(it.newtonJacobiCount))
            if stats is not None:
                tm = dsol.timer
                counters["timer_s"] = {k: float(getattr(tm, k)) for k in dir(tm)
                                       if not k.startswith("_") and isinstance(getattr(tm, k), float)}
        if stats is not None:
            stats.update(counters)
        if not ok:
            raise SolveError(f"direct run: time integration did not converge at t = {t_now():.4f} s; try a "
                             f"smaller dt_s, a smaller amplitude or a longer gravity ramp")
        out = {"solver_stats": counters}
        names = list(self.bodies)
        if by_coords:
            data = [mbs.GetSensorStoredData(x) for x in node_s]
            out["t"] = data[0][:, 0]
            c = np.stack([d[:, 1:] + self.ref[b] for d, b in zip(data, names)], axis=1)  # (T, nb, 7)
            out["body_pos"] = c[..., :3].copy()
            out["body_rot"] = _ep_A(c[..., 3:7])  # Exudyn's own (unnormalised) rotation matrix A(e)
        else:
            out["body_pos"] = np.stack([mbs.GetSensorStoredData(x)[:, 1:] for x in pose_s], axis=1)
            out["body_rot"] = np.stack([mbs.GetSensorStoredData(x)[:, 1:].reshape(-1, 3, 3) for x in rot_s], axis=1)
        if self.inceptor is not None:
            if lever_sensors:
                data = mbs.GetSensorStoredData(lever_sensors[0])
                out["t"] = data[:, 0]
                out["inceptor_R"] = data[:, 1:].reshape(-1, 3, 3)
            else:
                out["inceptor_R"] = out["body_rot"][:, names.index("inceptor")].copy()
            out["grip_force"] = mbs.GetSensorStoredData(grip_sensor)[:, 1:] if grip_sensor is not None else None
        out["muscle_force"] = None
        out["muscle_length"] = np.column_stack([mbs.GetSensorStoredData(x)[:, 1] for x in mus_L]) if mus_L else None
        if "t" not in out:
            out["t"] = mbs.GetSensorStoredData(pose_s[0])[:, 0]
        if cockpit_s is not None:  # inertial -> seat frame (the cockpit's frame, origin at the seat point)
            Rc = mbs.GetSensorStoredData(cockpit_s)[:, 1:].reshape(-1, 3, 3)
            RcT = np.transpose(Rc, (0, 2, 1))
            P = self.base_origin
            out["cockpit_R"] = Rc
            out["body_pos"] = P + np.einsum("tij,tbj->tbi", RcT, out["body_pos"] - P)
            out["body_rot"] = np.einsum("tij,tbjk->tbik", RcT, out["body_rot"])
            if "inceptor_R" in out:
                out["inceptor_R"] = RcT @ out["inceptor_R"]
        if not muscle_lengths:
            out["muscle_length"] = None
        elif by_coords and self.muscle_items:  # from the seat-frame poses (numpy, every muscle)
            out["muscle_length"] = self.lengths_from_poses(out["body_pos"], out["body_rot"])
        elif self._via and out["muscle_length"] is not None:  # their connector spans only the end points
            out["muscle_length"][:, self._via] = self.lengths_from_poses(out["body_pos"], out["body_rot"], self._via)
        return out

    def _set_rigid_rotation_rate(self, omega: float) -> None:
        """Initial velocities of a rotational run: the whole system (cockpit and every body) turns
        rigidly at ``omega`` [rad/s] about the seat axis through the seat point, i.e. it starts at
        rest relative to the seat. Body: v = w x (c - P), Euler parameters edot = 1/2 (0, w) * e
        (quaternion product, w in global axes)."""
        sd = self.mbs.systemData
        qd = np.array(sd.GetODE2Coordinates_t(INI))
        q = np.array(sd.GetODE2Coordinates(INI))
        k = self.cockpit["axis"]
        w = np.zeros(3)
        w[k] = self.cockpit["sign"] * float(omega)
        P = self.base_origin
        for b, idx in self.ltg.items():
            c = self.ref[b] + q[idx]
            e = c[3:7]
            qd[idx[:3]] = np.cross(w, c[:3] - P)
            qd[idx[3:7]] = 0.5 * np.array([-w @ e[1:], *(e[0] * w + np.cross(w, e[1:]))])
        ic = np.array(sd.GetNodeLTGODE2(self.cockpit["node"]))
        qd[ic[3 + k]] = float(omega) * self.cockpit["sign"]
        sd.SetODE2Coordinates_t(list(map(float, qd)), INI)

    def _delayed_reflex_hook(self, dt: float):
        """Pre-step hook of a delayed-reflex run (module docstring): before each step (t_n -> t_n + dt)
        it stores the muscle lengths and rates of the current state (t_n) in a ring buffer (fixed
        step dt, sample k at k dt) and writes the reflex term of the delayed state at
        t_n + dt - tau_i, linearly interpolated (before t = 0: the initial state), into the
        ``damping`` parameter of each delayed muscle i (its own delay tau_i, ``reflex_delays_s``;
        one buffer of all muscles, as long as the longest delay). Muscles with tau_i = 0 are not
        touched: their user functions take the reflex of the current state, as without delays."""
        taus = self.reflex_delays_s
        for name, tau in zip(self.model.muscle_names, taus):
            if 0 < tau < dt * (1 - 1e-9):
                raise ModelError(f"reflex delay {tau:g} s of muscle {name} (reflex.delay_s / reflex.delays_s) is "
                                 f"shorter than the time step {dt:g} s: a delayed reflex needs 0 or >= dt_s")
        pk, par = self._geo_arrays()
        l_ref, L0, V0 = par[:, 0], par[:, 1], par[:, 2]
        cap = int(math.ceil(float(taus.max()) / dt)) + 3
        nm = len(self.muscle_items)
        bufL, bufV = np.zeros((cap, nm)), np.zeros((cap, nm))
        state = {"k0": None}
        sd = self.mbs.systemData
        g = self.reflex
        m_step = taus / dt
        cols = np.arange(nm)

        def hook(t):
            # Exudyn calls the pre-step with the step's end time t_{n+1}; the current state is
            # still that of t_n = t - dt (sample k)
            k = int(round(t / dt)) - 1
            # the lean evaluation of the path object's force function (same values as
            # muscle_kinematics to 1e-16, half its cost; the hook dominates a delayed run's time)
            l, ld, _ = pk.fast_state(sd.GetODE2Coordinates(CUR), sd.GetODE2Coordinates_t(CUR))
            if state["k0"] is None:  # history before the start: the initial state
                state["k0"] = k
                bufL[:], bufV[:] = l, ld
            bufL[k % cap], bufV[k % cap] = l, ld
            # per muscle: delayed sample position, its floor and the interpolation fraction
            pos = np.maximum(k + 1 - m_step, float(state["k0"]))
            i0 = np.floor(pos + 1e-9).astype(int)
            fr = pos - i0
            fr = np.where(fr > 1e-9, fr, 0.0)
            j0, j1 = i0 % cap, (i0 + 1) % cap
            Ld = (1 - fr) * bufL[j0, cols] + fr * bufL[j1, cols]
            Vd = (1 - fr) * bufV[j0, cols] + fr * bufV[j1, cols]
            kde = g.kd_transient if t + dt < g.t_transient else g.kd
            self._write_reflex_terms(g.kp * (Ld - l_ref) / L0 + kde * Vd / V0)
        return hook

    def dof(self) -> dict:
        d = self.mbs.ComputeSystemDegreeOfFreedom(verbose=False)
        return d
