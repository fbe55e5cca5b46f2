r"""Coupled pilot-vehicle time-domain simulation (collective bounce, docs/methods.md 8).

The Exudyn arm model holds the collective lever in hover; the linear hover heave/coning/inflow
model of the vehicle (:func:`pilotsim.vehicle.heave_model`) is co-simulated with it and its
vertical acceleration acts on the seat. The loop (signs as in :mod:`pilotsim.vehicle.loop`)::

    theta0 = G (lever - lever_trim) + theta0_ext        collective blade pitch [rad]
    vehicle: theta0 -> z, w, az_seat, coning            (z up; az_seat = dw/dt)
    arm (Exudyn): seat acceleration az_seat (d'Alembert loads) -> lever rotation [rad, grip up]

**Co-simulation scheme.** The backend calls the excitation's ``value(t)`` once per time step from
its pre-step function, with ``t`` the *end* time of the coming step and the system in its state
at the step start (checked in tests/test_coupled.py). :class:`CoupledExcitation` then

1. reads the lever angle theta_k at the step start
   (:func:`pilotsim.stages.linear.inceptor_angles` of the current configuration);
2. forms u_k = G (theta_k - theta_trim) + theta0_ext(t_k) and predicts the step-end input
   u_{k+1}^p = G (theta_{k+1}^p - theta_trim) + theta0_ext(t_{k+1}) with the lever angle
   extrapolated linearly, theta_{k+1}^p = theta_k + (theta_k - theta_{k-1}) h_k / h_{k-1} (the
   lever angle at the step end is not known yet: an explicit coupling; the extrapolation makes
   the coupling error O(h^2) instead of a one-step delay);
3. advances the vehicle state exactly (matrix exponential of the augmented system) over the
   step with the input held at the mid-step value (u_k + u_{k+1}^p) / 2;
4. returns the seat acceleration az = C x_{k+1} + D u_{k+1}^p, which the backend applies along
   z during the step;
5. sets the muscle activations of the perturbation (:class:`Perturbation`, target
   'activation') for the step through the connectors' ``force`` parameter (the baseline
   activation of the muscle user function; the reflex still acts on top of it).

Before ``release_s`` the vehicle is held (state 0, seat acceleration 0) and theta_trim follows the
lever: at release the helicopter is in hover trim with the lever where the pilot holds it.

**Linear counterpart.** :func:`linear_coupled_run` simulates the same loop with the case's linear
BDFT (``control.forced_response`` of the interconnected closed loop), including the activation
perturbation through the linearised generalised force per unit activation
(:func:`pilot_with_activation`), so both runs can be compared sample by sample, and
:func:`dominant_mode` (matrix-pencil fit) extracts the growth rate and frequency of the dominant
oscillation for the comparison with the closed-loop eigenvalues.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import control as ct
import numpy as np
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from pilotsim.errors import CaseError, ModelError, SolveError

#: default perturbation group: the two heads of biceps brachii (elbow flexors; they raise the
#: grip of the left-hand collective). They carry a non-zero baseline activation in the default
#: case, so a symmetric (doublet) change stays inside [0, 1].
ELBOW_FLEXORS = ("BicepsBrachii1", "BicepsBrachii2")

SHAPES = ("pulse", "doublet")
TARGETS = ("activation", "collective")


# --------------------------------------------------------------------------------- perturbation
@dataclass(frozen=True)
class Perturbation:
    """A perturbation of the loop starting at ``t_start_s``.

    ``shape`` 'pulse': increase and return, a trapezoid 0 -> 1 over ``rise_s``, held, back to 0
    over ``rise_s``, total ``duration_s``. 'doublet' (the double, sinusoidal perturbation): one
    full period sin(2 pi (t - t_start)/duration_s), up then down.

    ``target`` 'activation': ``amplitude`` is the activation increment [-] added to the baseline
    of each muscle in ``muscles`` (clipped to [0, 1] by the muscle law); 'collective':
    ``amplitude`` [rad] is an external collective pitch theta0_ext.
    """

    target: str = "activation"
    shape: str = "pulse"
    t_start_s: float = 5.0
    duration_s: float = 0.3
    rise_s: float = 0.05
    amplitude: float = 0.1
    muscles: tuple = ELBOW_FLEXORS

    def __post_init__(self):
        if self.target not in TARGETS:
            raise CaseError(f"perturbation.target: {self.target!r}; expected one of {TARGETS}")
        if self.shape not in SHAPES:
            raise CaseError(f"perturbation.shape: {self.shape!r}; expected one of {SHAPES}")
        if not (self.duration_s > 0 and self.t_start_s >= 0):
            raise CaseError(f"perturbation: duration_s={self.duration_s!r}, t_start_s={self.t_start_s!r}; "
                            "expected duration_s > 0 and t_start_s >= 0")
        if self.shape == "pulse" and not (0 < self.rise_s <= self.duration_s / 2):
            raise CaseError(f"perturbation.rise_s: {self.rise_s!r}; expected 0 < rise_s <= duration_s/2")

    @property
    def t_end_s(self) -> float:
        return self.t_start_s + self.duration_s

    def unit(self, t):
        """The shape (peak 1) at time(s) t."""
        tau = np.asarray(t, float) - self.t_start_s
        inside = (tau >= 0) & (tau <= self.duration_s)
        if self.shape == "doublet":
            y = np.sin(2 * math.pi * tau / self.duration_s)
        else:
            r = self.rise_s
            y = np.clip(np.minimum(tau / r, (self.duration_s - tau) / r), 0.0, 1.0)
        return np.where(inside, y, 0.0)

    def value(self, t):
        return self.amplitude * self.unit(t)

    def theta0_ext(self, t):
        return self.value(t) if self.target == "collective" else np.zeros_like(np.asarray(t, float))

    def d_activation(self, t):
        return self.value(t) if self.target == "activation" else np.zeros_like(np.asarray(t, float))


# ------------------------------------------------------------------------------- vehicle model
def vehicle_with_height(vehicle_ss) -> ct.StateSpace:
    """The vehicle model with the heave displacement ``z`` (z' = w) as an extra state; outputs
    ``z`` [m], ``w`` [m/s], ``az_seat`` [m/s^2], ``coning`` [rad]; input ``theta0``."""
    try:
        i = vehicle_ss.input_index["theta0"]
        o = {k: vehicle_ss.output_index[k] for k in ("w", "az_seat", "coning")}
    except (AttributeError, KeyError):
        raise ModelError(f"vehicle model {getattr(vehicle_ss, 'name', '?')}: expected input 'theta0' "
                         "and outputs 'w', 'az_seat', 'coning' (pilotsim.vehicle.heave_model)") from None
    v = ct.ss(vehicle_ss)
    n = v.nstates
    A = np.zeros((n + 1, n + 1))
    A[:n, :n] = v.A
    A[n, :n] = v.C[o["w"]]
    B = np.vstack([v.B[:, [i]], v.D[[o["w"]]][:, [i]]])
    rows = [np.r_[np.zeros(n), 1.0]] + [np.r_[v.C[o[k]], 0.0] for k in ("w", "az_seat", "coning")]
    C = np.vstack(rows)
    D = np.vstack([[0.0]] + [v.D[[o[k]]][:, [i]] for k in ("w", "az_seat", "coning")])
    return ct.ss(A, B, C, D, inputs=["theta0"], outputs=["z", "w", "az_seat", "coning"],
                 states=list(vehicle_ss.state_labels) + ["z"], name="vehicle_z")


def _zoh(A, B, h):
    """Exact discretisation over h with the input held: (Ad, Bd)."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * h)
    return E[:n, :n], E[:n, n:]


# --------------------------------------------------------------------------------- result
@dataclass
class CoupledResult:
    """Time histories of a coupled run on one time grid (``t`` [s])."""

    t: np.ndarray
    z_m: np.ndarray             #: heave displacement (up)
    w_m_s: np.ndarray           #: heave velocity (up)
    az_m_s2: np.ndarray         #: heave (= seat) acceleration (up)
    theta0_rad: np.ndarray      #: collective blade pitch perturbation G (lever - trim) + ext
    theta0_ext_rad: np.ndarray  #: external collective perturbation
    lever_rad: np.ndarray       #: lever rotation relative to the operating position (grip up)
    coning_rad: np.ndarray
    d_activation: np.ndarray    #: activation increment of the perturbed group
    gearing: float
    release_s: float
    perturbation: Perturbation
    kind: str                   #: 'exudyn' (co-simulation) or 'linear'
    settings: dict = field(default_factory=dict)
    #: co-simulation only: lever angle read by the excitation at each step start (t[:-1])
    lever_read_rad: np.ndarray | None = None

    def channels(self) -> dict:
        return {k: getattr(self, k) for k in ("z_m", "w_m_s", "az_m_s2", "theta0_rad", "theta0_ext_rad",
                                             "lever_rad", "coning_rad", "d_activation")}


# ------------------------------------------------------------------------------ co-simulation
class CoupledExcitation:
    """Seat excitation for :meth:`ExudynSystem.simulate` (``kind`` 'callback'): advances the
    vehicle in the backend's pre-step call and returns the seat vertical acceleration (module
    docstring). Call :meth:`attach` with the built system before simulating."""

    kind = "callback"

    def __init__(self, vehicle_ss, gearing: float, *, release_s: float = 1.0,
                 perturbation: Perturbation | None = None):
        if not np.isfinite(gearing):
            raise ModelError(f"gearing={gearing!r}: expected a finite number [rad/rad]")
        self.direction = np.array([0.0, 0.0, 1.0])
        self.veh = vehicle_with_height(vehicle_ss)
        self.gearing = float(gearing)
        self.release_s = float(release_s)
        self.pert = perturbation
        self.system = None
        self._cache: dict = {}
        self.x = np.zeros(self.veh.nstates)
        self.t_last = 0.0
        self.h_last = None
        self.lever_last = None
        self.trim = 0.0
        self.a_out = 0.0
        self.rec: list[tuple] = []

    def attach(self, system, baseline_activations, muscle_idx=()):
        self.system = system
        self.a0 = np.asarray(baseline_activations, float)
        self.idx = list(muscle_idx)

    def _disc(self, h):
        key = round(h, 12)
        if key not in self._cache:
            self._cache[key] = _zoh(self.veh.A, self.veh.B, h)
        return self._cache[key]

    def value(self, t):
        if np.ndim(t):  # history query (not used by the backend): the recorded seat acceleration
            r = np.array(self.rec, float).reshape(-1, 9)
            return np.interp(t, np.r_[0.0, r[:, 0]], np.r_[0.0, r[:, 3]])
        t = float(t)
        h = t - self.t_last
        if h <= 0.0:  # repeated call for the same step
            return self.a_out
        s = self.system
        lever = float(inceptor_angles_now(s))
        t_k = self.t_last
        da = 0.0
        if self.pert is not None and self.pert.target == "activation" and self.idx:
            da = float(self.pert.d_activation(t))
            for i in self.idx:
                s.mbs.SetObjectParameter(s.muscle_items[i], "force", float(min(max(self.a0[i] + da, 0.0), 1.0)))
        ext_k = float(self.pert.theta0_ext(t_k)) if self.pert is not None else 0.0
        ext = float(self.pert.theta0_ext(t)) if self.pert is not None else 0.0
        if t_k < self.release_s - 1e-12:  # held: hover trim follows the lever
            self.trim = lever
            self.a_out = 0.0
            u_pred = 0.0
        else:
            u_k = self.gearing * (lever - self.trim) + ext_k
            slope = 0.0 if self.lever_last is None else (lever - self.lever_last) / self.h_last
            u_pred = self.gearing * (lever + slope * h - self.trim) + ext
            Ad, Bd = self._disc(h)
            self.x = Ad @ self.x + Bd[:, 0] * (0.5 * (u_k + u_pred))
            y = self.veh.C @ self.x + self.veh.D[:, 0] * u_pred
            self.a_out = float(y[2])
            self.lever_last, self.h_last = lever, h  # lever angle and step of the previous call
        y = self.veh.C @ self.x + self.veh.D[:, 0] * u_pred
        # t, z, w, az, coning, theta0, theta0_ext, d_act, lever at t_k
        self.rec.append((t, y[0], y[1], self.a_out, y[3], u_pred, ext, da, lever))
        self.t_last = t
        return self.a_out


def inceptor_angles_now(system) -> float:
    from pilotsim.stages.linear import inceptor_angles

    return inceptor_angles(system, system.get_q())[0]


def _lever_from_rotations(system, Rs) -> np.ndarray:
    """Lever rotation (as :func:`pilotsim.stages.linear.inceptor_angles`) from inceptor rotation
    matrices (T, 3, 3)."""
    R0 = system.model_frame["inceptor"][1]
    ax = system.inceptor.axes[0]
    return Rotation.from_matrix(Rs @ R0.T).as_rotvec() @ ax


def _muscle_indices(system, muscles) -> list[int]:
    names = list(system.model.muscle_names)
    bad = [m for m in muscles if m not in names]
    if bad:
        raise CaseError(f"perturbation.muscles: unknown muscle(s) {bad}; model muscles: {', '.join(names)}")
    return [names.index(m) for m in muscles]


def _check_times(t_end, dt, release_s, pert):
    if not (dt > 0 and t_end > dt):
        raise CaseError(f"coupled run: t_end={t_end!r}, dt={dt!r}; expected 0 < dt < t_end")
    if release_s < 0 or release_s >= t_end:
        raise CaseError(f"coupled run: release_s={release_s!r}; expected 0 <= release_s < t_end={t_end}")
    if pert is not None and pert.t_start_s < release_s:
        raise CaseError(f"coupled run: perturbation.t_start_s={pert.t_start_s} is before the release at "
                        f"{release_s} s; expected t_start_s >= release_s")


def coupled_run(pilot, vehicle_ss, gearing: float, *, t_end: float = 10.0, dt: float = 1e-3,
                release_s: float = 1.0, perturbation: Perturbation | None = Perturbation(),
                kp: float | None = None, kd: float | None = None, progress=None) -> CoupledResult:
    """Exudyn arm + linear vehicle co-simulation (module docstring).

    Parameters
    ----------
    pilot : CasePilot or OperatingPoint
        the operating point of the arm (a :class:`pilotsim.vehicle.CasePilot` also fixes kp/kd).
    vehicle_ss : control.StateSpace
        :func:`pilotsim.vehicle.heave_model` (input ``theta0``; outputs ``w``, ``az_seat``,
        ``coning``).
    gearing : float
        G [rad of collective per rad of lever].
    """
    op = getattr(pilot, "op", None) or pilot
    if kp is None:
        kp = getattr(pilot, "kp", op.kp)
    if kd is None:
        kd = getattr(pilot, "kd", op.kd)
    _check_times(t_end, dt, release_s, perturbation)
    exc = CoupledExcitation(vehicle_ss, gearing, release_s=release_s, perturbation=perturbation)
    system = op.build(excitation=exc, kp=kp, kd=kd)
    if system.inceptor is None or system.inceptor.kind != "collective":
        raise SolveError("coupled run: the operating point's model has no collective lever")
    idx = _muscle_indices(system, perturbation.muscles) if (
        perturbation is not None and perturbation.target == "activation") else []
    exc.attach(system, op.activations, idx)

    def prog(t):
        if progress is not None:
            progress(t)
    out = system.simulate(t_end, dt, progress=prog if progress is not None else None)
    t = out["t"]
    rec = np.array(exc.rec)
    if rec.shape[0] != len(t) - 1 or not np.allclose(rec[:, 0], t[1:], atol=1e-9):
        raise SolveError(f"coupled run: the backend called the excitation {rec.shape[0]} times for "
                         f"{len(t) - 1} steps; the co-simulation needs exactly one call per step")
    lever = _lever_from_rotations(system, out["inceptor_R"])
    col = lambda j: np.r_[0.0, rec[:, j]]  # noqa: E731
    # collective as applied by the loop law at the sample times (not the step-end prediction)
    theta0 = np.where(t >= release_s - 1e-12, float(gearing) * (lever - exc.trim) + col(6), 0.0)
    return CoupledResult(t=t, z_m=col(1), w_m_s=col(2), az_m_s2=col(3), theta0_rad=theta0,
                         theta0_ext_rad=col(6), lever_rad=lever, coning_rad=col(4), d_activation=col(7),
                         gearing=float(gearing), release_s=float(release_s), perturbation=perturbation,
                         kind="exudyn", settings=dict(dt_s=dt, t_end_s=t_end, kp=float(kp), kd=float(kd),
                                                      lever_trim_rad=float(exc.trim)),
                         lever_read_rad=rec[:, 8].copy())


# ------------------------------------------------------------------------------ linear loop
def activation_input(pilot, muscles=ELBOW_FLEXORS, *, h: float = 1e-4) -> np.ndarray:
    """Generalised force per unit activation increment of ``muscles`` at the operating point of
    ``pilot`` (a CasePilot): (f(a0 + h e) - f(a0)) / h on the full coordinates (the muscle law is
    linear in the activation; at the equilibrium the reflex term is zero)."""
    op = pilot.op
    s = op.build(kp=pilot.kp, kd=pilot.kd)
    idx = _muscle_indices(s, muscles)
    a0 = np.asarray(op.activations, float)
    if np.any(a0[idx] + h > 1.0):
        raise SolveError(f"activation_input: muscle(s) {list(muscles)} at full activation; an increase "
                         "is clipped by the muscle law")
    f0 = s.residual(pilot.q, lam=pilot.lam)[0]
    a = a0.copy()
    a[idx] += h
    s.set_activations(a)
    f1 = s.residual(pilot.q, lam=pilot.lam)[0]
    return (f1 - f0) / h


def pilot_with_activation(pilot, muscles=ELBOW_FLEXORS) -> ct.StateSpace:
    """Linear pilot with two inputs: ``az_seat`` [m/s^2] and ``d_act`` (activation increment of
    ``muscles``) -> ``lever_rot`` [rad]; same states as ``pilot.sys``."""
    from pilotsim.stages.linear import state_space

    lm = dataclasses.replace(pilot.lm, inputs={**pilot.lm.inputs, "act": activation_input(pilot, muscles)})
    full = state_space(lm, inputs=["z", "act"])
    k = full.output_index[f"theta_{lm.inceptor_names[0]}"]
    return ct.ss(full.A, full.B, full.C[[k], :], full.D[[k]], inputs=["az_seat", "d_act"],
                 outputs=["lever_rot"], name="case_pilot_act")


def closed_loop_with_height(vehicle_ss, pilot_ss, gearing: float) -> ct.StateSpace:
    """Closed loop with inputs ``theta0_ext`` (and ``d_act`` when the pilot has it), outputs
    ``z``, ``w``, ``az_seat``, ``coning``, ``lever_rot``, ``theta0``."""
    veh = vehicle_with_height(vehicle_ss)
    p = ct.ss(pilot_ss)
    p_in = list(getattr(pilot_ss, "input_labels", []))
    if p.ninputs == 1:
        p_in = ["az_seat"]
    elif p_in != ["az_seat", "d_act"]:
        raise ModelError(f"pilot model inputs {p_in}: expected ['az_seat'] or ['az_seat', 'd_act']")
    p = ct.ss(p.A, p.B, p.C, p.D, inputs=p_in, outputs=["lever_rot"], name="pilot")
    gear = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[float(gearing)]],
                 inputs=["lever_rot"], outputs=["theta0_pilot"], name="gearing")
    total = ct.summing_junction(inputs=["theta0_ext", "theta0_pilot"], output="theta0", name="collective")
    ins = ["theta0_ext"] + (["d_act"] if "d_act" in p_in else [])
    return ct.interconnect([veh, p, gear, total], inputs=ins,
                           outputs=["z", "w", "az_seat", "coning", "lever_rot", "theta0"], name="loop_z")


def linear_coupled_run(vehicle_ss, pilot_ss, gearing: float, *, t_end: float = 10.0, dt: float = 1e-3,
                       release_s: float = 1.0, perturbation: Perturbation | None = Perturbation()
                       ) -> CoupledResult:
    """The same loop purely linear: ``control.forced_response`` of the closed loop (zero state at
    release; an activation perturbation needs the two-input pilot of :func:`pilot_with_activation`)."""
    _check_times(t_end, dt, release_s, perturbation)
    cl = closed_loop_with_height(vehicle_ss, pilot_ss, gearing)
    n = int(round(t_end / dt))
    t = np.linspace(0.0, n * dt, n + 1)
    pert = perturbation
    ext = pert.theta0_ext(t) if pert is not None else np.zeros_like(t)
    dact = pert.d_activation(t) if pert is not None else np.zeros_like(t)
    if np.any(dact != 0) and "d_act" not in cl.input_labels:
        raise ModelError("linear_coupled_run: an activation perturbation needs the two-input pilot "
                         "(pilot_with_activation)")
    m = t >= release_s - 1e-12
    U = [ext[m]] + ([dact[m]] if "d_act" in cl.input_labels else [])
    resp = ct.forced_response(cl, T=t[m], U=np.vstack(U))
    y = {k: np.zeros_like(t) for k in cl.output_labels}
    for j, k in enumerate(cl.output_labels):
        y[k][m] = resp.outputs[j]
    return CoupledResult(t=t, z_m=y["z"], w_m_s=y["w"], az_m_s2=y["az_seat"], theta0_rad=y["theta0"],
                         theta0_ext_rad=ext, lever_rad=y["lever_rot"], coning_rad=y["coning"],
                         d_activation=dact, gearing=float(gearing), release_s=float(release_s),
                         perturbation=pert, kind="linear", settings=dict(dt_s=dt, t_end_s=t_end))


# -------------------------------------------------------------------------------- mode fit
@dataclass(frozen=True)
class Mode:
    sigma_per_s: float   #: growth (> 0) / decay (< 0) rate
    freq_hz: float
    amplitude: float     #: |A| at the window end (dominance measure)

    @property
    def pole(self) -> complex:
        return complex(self.sigma_per_s, 2 * math.pi * self.freq_hz)


def dominant_mode(t, y, t_start: float, t_stop: float | None = None, *, rate_hz: float = 200.0,
                  order: int = 12, min_freq_hz: float = 0.5) -> tuple[Mode, list[Mode]]:
    """Dominant oscillation of ``y`` over [t_start, t_stop] by the matrix-pencil method (Hua &
    Sarkar 1990, IEEE Trans. ASSP 38(5)): a sum of ``order`` damped exponentials; the dominant mode
    is the oscillatory one (f >= ``min_freq_hz``) with the largest amplitude at the window end.

    Returns (dominant Mode, all modes sorted by that amplitude)."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    t_stop = t[-1] if t_stop is None else t_stop
    m = (t >= t_start) & (t <= t_stop)
    ts, ys = t[m], y[m]
    step = max(1, int(round(1.0 / (rate_hz * np.median(np.diff(ts))))))
    ts, ys = ts[::step], ys[::step]
    Ts = float(np.median(np.diff(ts)))
    N = len(ys)
    if N < 4 * order:
        raise SolveError(f"dominant_mode: {N} samples in [{t_start}, {t_stop}] s; need >= {4 * order}")
    L = N // 2
    Y = np.array([ys[i:i + L + 1] for i in range(N - L)])
    _, _, Vh = np.linalg.svd(Y, full_matrices=False)
    V = Vh[:order].conj().T
    V1, V2 = V[:-1], V[1:]
    z = np.linalg.eigvals(np.linalg.pinv(V1) @ V2)
    z = z[np.abs(z) > 1e-12]
    Z = np.vander(z, N, increasing=True).T
    amp = np.linalg.lstsq(Z, ys.astype(complex), rcond=None)[0]
    s = np.log(z) / Ts
    end = np.abs(amp) * np.abs(z) ** (N - 1)
    modes = [Mode(float(si.real), float(abs(si.imag)) / (2 * math.pi), float(e)) for si, e in zip(s, end)]
    modes.sort(key=lambda md: -md.amplitude)
    osc = [md for md in modes if md.freq_hz >= min_freq_hz]
    if not osc:
        raise SolveError("dominant_mode: no oscillatory component found")
    return osc[0], modes
