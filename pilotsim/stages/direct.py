"""Direct (time-domain) analysis: sine runs, frequency sweeps and multisine identification.

All runs start from an :class:`~pilotsim.stages.equilibrium.OperatingPoint` (``op.build`` gives
the Exudyn system in the equilibrium posture with a0 and the reflex set; docs/methods.md 5). A seat
translation (x, y, z; input in m/s^2) is applied by the backend as d'Alembert loads in the seat
frame; a seat rotation (roll, pitch, yaw about the seat x, y, z axes through the seat point
``direct.rotation_point_m``, default the seat-frame origin; input the angular acceleration in
rad/s^2) by driving a cockpit body, on which every base attachment sits, through the seat angle
theta(t) in the inertial frame (gravity fixed there, so it turns in the seat frame; Euler,
centrifugal and Coriolis effects are those of the true motion). The output is the inceptor rotation
relative to the operating position (relative to the seat), per m/s^2 or per rad/s^2: the units of
the linear stage's ``acc_x`` ... ``acc_yaw`` inputs. Integrator settings: case ``direct:``
(:func:`solver_kwargs`).

* :func:`sine_run`: a(t) = A sin(2 pi f t) along one axis; the steady response per seat
  acceleration is the ratio of the harmonic fits (:func:`~pilotsim.stages.identify.harmonic_fit`)
  of lever angle and seat acceleration over t >= settle_s, with a transient check (first vs
  second half of that window).
* :func:`sweep`: sine runs at several frequencies (and axes) in worker processes
  (``ProcessPoolExecutor``, 'spawn' context: each worker rebuilds the Exudyn system from the
  pickled OperatingPoint); Ctrl-C cancels the pool and re-raises ``KeyboardInterrupt`` before
  anything is written.
* :func:`multisine_run`: periodic random-phase multisine over the band with the axis's RMS
  (docs/methods.md 9), H1 estimate and coherence over t >= settle_s, second-order fit -> f_n, zeta.
* :func:`write_sweep` / :func:`write_multisine`: HDF5 groups ``sweep`` / ``multisine``.

Muscle activation histories are *reconstructed* (the backend does not output them): the
muscle user function computes a = clip(a0 + kp (l - l_ref)/L0 + kd_eff ldot/V0, 0, 1) with
kd_eff = kd_transient for t < t_transient, else kd; here l(t) is the stored muscle length and
ldot its central-difference derivative (np.gradient on the full-rate samples, O(dt^2) error),
so the reconstruction matches the applied activation to that accuracy. With reflex delays
(the system's per-muscle ``reflex_delays_s``, case ``reflex.delay_s`` and ``reflex.delays_s``) the
backend applies each muscle's reflex term of the state at t - tau_i (pre-step ring buffer, see the
backend) and the reconstruction shifts that muscle's l and ldot likewise; kp, kd are the system's
per-muscle gains (``reflex.scale``).
Muscle forces are likewise evaluated from the muscle law (:func:`muscle_forces`).
"""
from __future__ import annotations

import math
import multiprocessing as mp
import os
import pickle
import signal
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field

import numpy as np

from pilotsim.backend.exudyn_backend import Excitation, periodic_double_integral
from pilotsim.errors import CaseError, DataError, SolveError
from pilotsim.stages.identify import (SecondOrderFit, design_multisine, harmonic_fit, periodic_identification,
                                      transient_check)

#: seat axes of the direct runs: translations x, y, z (d'Alembert loads in the seat frame, input in
#: m/s^2) and rotations roll, pitch, yaw about the seat x, y, z axes through the seat point
#: (``direct.rotation_point_m``; a driven cockpit body, input the angular acceleration in rad/s^2,
#: output per rad/s^2 as the linear stage's ``acc_roll``... inputs)
DIRECT_AXES = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0]),
               "roll": np.array([1.0, 0.0, 0.0]), "pitch": np.array([0.0, 1.0, 0.0]),
               "yaw": np.array([0.0, 0.0, 1.0])}
ROTATIONAL_AXES = ("roll", "pitch", "yaw")

#: default sample rate of the stored (decimated) time histories [Hz]
DEFAULT_OUTPUT_RATE_HZ = 200.0

#: number of multisine periods in the analysis window
MULTISINE_PERIODS = 8
#: Welch segment length in periods: with two periods per segment the lines fall on every other
#: bin, and the Hann window's leakage (to the adjacent bins only, for a periodic signal) lands on
#: the bins in between, which are dropped; the estimate on the lines is then leakage-free
#: (7 averages with 50 % overlap)
SEGMENT_PERIODS = 2


def _check_axis(axis: str, where: str = "sweep.axis") -> np.ndarray:
    if axis not in DIRECT_AXES:
        raise CaseError(f"{where}: {axis!r} is not a seat axis; expected one of {', '.join(DIRECT_AXES)}")
    return DIRECT_AXES[axis]


def is_rotational(axis: str) -> bool:
    return axis in ROTATIONAL_AXES


def input_unit(axis: str) -> str:
    """Unit of the seat input along/about ``axis``: m/s^2 (translation) or rad/s^2 (rotation)."""
    return "rad/s^2" if is_rotational(axis) else "m/s^2"


def response_unit(axis: str) -> str:
    return f"rad/({input_unit(axis)})"


def sweep_amplitude(spec, axis: str | None = None) -> float:
    """Seat input amplitude of a sweep spec along ``axis`` (default ``spec.axis``): translation
    A [m/s^2] = ``amplitude_m_s2`` or d (2 pi 1 Hz)^2 from ``displacement_amplitude_at_1hz_m``
    (docs/methods.md 5: 0.0101 m -> 0.399); rotation alpha [rad/s^2] = ``rotation_amplitude_rad_s2``
    (no default: there is no published rotational test amplitude in docs/methods.md)."""
    axis = spec.axis if axis is None else axis
    if is_rotational(axis):
        amp = getattr(spec, "rotation_amplitude_rad_s2", None)
        if amp is None:
            raise CaseError(f"sweep.rotation_amplitude_rad_s2: required for the rotational axis {axis!r} "
                            f"(angular acceleration amplitude [rad/s^2]; no default); set it in the case or "
                            f"with --set sweep.rotation_amplitude_rad_s2=VALUE or --amplitude")
        return float(amp)
    if spec.amplitude_m_s2 is not None:
        return float(spec.amplitude_m_s2)
    return float(spec.displacement_amplitude_at_1hz_m) * (2 * math.pi) ** 2


def _excitation(axis: str, d, *, rotation_point=None, **kw) -> Excitation:
    if is_rotational(axis):
        P = np.zeros(3) if rotation_point is None else np.asarray(rotation_point, float)
        return Excitation(direction=d, rotational=True, point=P, **kw)
    return Excitation(direction=d, **kw)


# ----------------------------------------------------------------------------- lever angles
def angle_names(system) -> list[str]:
    """Signal names of every inceptor axis, in order (first inceptor first; the axes of extra
    inceptors are prefixed with their kind, as in the linear stage)."""
    return [n for inc in system.inceptors for n in inc.signal_names]


def _all_angles(system, rot_of) -> np.ndarray:
    """(T, k_total) absolute angles of every inceptor; ``rot_of(body)`` gives its rotation(s)
    (convention of :func:`pilotsim.stages.linear.angles_from_rotations`)."""
    from pilotsim.stages.linear import angles_from_rotations

    cols = []
    for inc in system.inceptors:
        Rg = rot_of(inc.gimbal_name) if inc.kind == "cyclic" else None
        cols.append(angles_from_rotations(system, inc, rot_of(inc.name), Rg))
    return np.column_stack(cols)


def operating_angles(system) -> np.ndarray:
    """Absolute inceptor angles (k_total,) of the posture the system was built in (operating point)."""
    return _all_angles(system, lambda b: system.R_ref[b])[0]


def lever_angles_at(system, q) -> np.ndarray:
    """Angle(s) (k_total,) of every inceptor at coordinates ``q`` relative to the operating position."""
    return _all_angles(system, lambda b: system.pose(q, b)[1])[0] - operating_angles(system)


def lever_angle_history(out: dict, system) -> np.ndarray:
    """Rotation(s) (T, k_total) [rad] of every inceptor relative to the operating position from a
    :meth:`ExudynSystem.simulate` output (bodies' rotations in ``body_rot``)."""
    if "inceptor_R" not in out:
        raise SolveError("direct run: the system has no inceptor (no inceptor_R in the output)")
    names = list(system.bodies)

    def rot_of(b):
        return out["inceptor_R"] if b == "inceptor" else out["body_rot"][:, names.index(b)]
    return _all_angles(system, rot_of) - operating_angles(system)


# ----------------------------------------------------------------------------- activation ramps
@dataclass(frozen=True)
class ActivationRamp:
    """Baseline activation of muscle ``muscle`` (name or index) ramped linearly from ``a_start``
    to ``a_end`` over [t_start, t_end] [s] (constant outside)."""

    muscle: str | int
    a_start: float
    a_end: float
    t_start: float
    t_end: float

    def value(self, t):
        if self.t_end <= self.t_start:
            return np.where(np.asarray(t) < self.t_start, self.a_start, self.a_end)
        s = np.clip((np.asarray(t, float) - self.t_start) / (self.t_end - self.t_start), 0.0, 1.0)
        return self.a_start + (self.a_end - self.a_start) * s


def _ramp_index(system, ramp: ActivationRamp) -> int:
    names = list(system.model.muscle_names)
    if isinstance(ramp.muscle, str):
        if ramp.muscle not in names:
            raise CaseError(f"activation ramp: unknown muscle {ramp.muscle!r}; model muscles: {', '.join(names)}")
        return names.index(ramp.muscle)
    if not 0 <= int(ramp.muscle) < len(names):
        raise CaseError(f"activation ramp: muscle index {ramp.muscle} out of range 0..{len(names) - 1}")
    return int(ramp.muscle)


def _pre_step(system, ramps, progress):
    """Per-step hook (the backend calls its ``progress`` callable from its pre-step user function,
    so ramps work with every excitation kind): set ramped activations, report progress."""
    idx = [(_ramp_index(system, r), r) for r in ramps]
    items = system.muscle_items
    mbs = system.mbs

    def hook(t):
        for i, r in idx:
            mbs.SetObjectParameter(items[i], "force", float(r.value(t)))
        if progress is not None:
            progress(t)
    return hook


def reconstruct_activation(t, lengths, a0, l_ref, L0, V0, *, kp, kd, kd_transient=None,
                           t_transient=-1.0, delay_s=0.0) -> np.ndarray:
    """Activation (T, nm) the muscle user function applies (see the module docstring).

    ``a0`` is (nm,) or (T, nm) (ramped baselines); ``kp``, ``kd``: scalars or per muscle (nm,);
    ``delay_s`` (scalar or per muscle, the system's ``reflex_delays_s``): the reflex term uses the
    length and rate at t - delay_s (linear interpolation; the initial values before the start)."""
    L = np.asarray(lengths, float)
    if L.shape[0] < 2:
        return np.clip(np.broadcast_to(a0, L.shape), 0.0, 1.0)
    r = reflex_term(t, L, l_ref, L0, V0, kp=kp, kd=kd, kd_transient=kd_transient, t_transient=t_transient,
                    delay_s=delay_s)
    return np.clip(np.asarray(a0, float) + r, 0.0, 1.0)


def reflex_term(t, lengths, l_ref, L0, V0, *, kp, kd, kd_transient=None, t_transient=-1.0,
                delay_s=0.0) -> np.ndarray:
    """The unclipped reflex term r (T, nm) = kp (l(t - tau) - l_ref)/L0 + kd ldot(t - tau)/V0 of
    :func:`reconstruct_activation` (ldot by np.gradient of the sampled lengths; the delayed values by
    linear interpolation, the initial values before the start; kd_transient while t < t_transient).
    The applied activation is clip(a0 + r, 0, 1) (the muscle user function's)."""
    t = np.asarray(t, float)
    L = np.asarray(lengths, float)
    if L.shape[0] < 2:
        return np.zeros_like(L)
    Ld = np.gradient(L, t, axis=0)
    taus = np.broadcast_to(np.asarray(delay_s, float), (L.shape[1],))
    if np.any(taus > 0):
        L, Ld = L.copy(), Ld.copy()
        for i in np.flatnonzero(taus > 0):
            td = np.maximum(t - taus[i], t[0])
            L[:, i], Ld[:, i] = np.interp(td, t, L[:, i]), np.interp(td, t, Ld[:, i])
    kdt = kd if kd_transient is None else kd_transient
    kde = np.where((t < t_transient)[:, None], kdt, np.asarray(kd, float))
    return kp * (L - l_ref) / L0 + kde * Ld / V0


def muscle_forces(muscles, t, lengths, activation, rows=None) -> np.ndarray:
    """Muscle forces (T, nm) [N] from the muscle law F0 (f1(x) f2(v) a + f3(x)), x = l/L0,
    v = ldot/V0 (ldot by np.gradient), i.e. what the muscle user function applies.
    ``rows`` (a slice or index array of the time samples): the forces of those samples only (ldot
    still from the full-rate lengths, so the values equal the full computation's rows; a run's
    history keeps only its decimated rows).

    (The backend's ``muscle_force`` channel, a SensorObject ``Force`` of the spring-damper,
    does not include the spring-force user function in Exudyn 1.13.6 and reads ~0.)"""
    from pilotsim.model.muscle_law import evaluate, law_of, law_values

    L = np.asarray(lengths, float)
    Ld = np.gradient(L, np.asarray(t, float), axis=0) if L.shape[0] > 1 else np.zeros_like(L)
    act = np.asarray(activation, float)
    if rows is not None:
        L, Ld, act = L[rows], Ld[rows], act[rows]
    F = np.empty_like(L)
    laws = [law_of(m) for m in muscles]
    pen = [i for i, lw in enumerate(laws) if lw.kind == "pennestri2007"]
    if pen:  # all Pennestri muscles at once (the same arithmetic as evaluate(), one call)
        L0 = np.array([laws[i].L0 for i in pen])
        V0 = np.array([laws[i].V0 for i in pen])
        F0 = np.array([muscles[i].F0 for i in pen], float)
        F1, F2, F3 = law_values(L[:, pen] / L0, Ld[:, pen] / V0)
        F[:, pen] = F0 * (F1 * F2 * act[:, pen] + F3)
    for i, m in enumerate(muscles):  # the other laws, each muscle's own (pilotsim.model.muscle_law)
        if laws[i].kind != "pennestri2007":
            F[:, i] = m.F0 * evaluate(laws[i], L[:, i], Ld[:, i], act[:, i], derivatives=False)
    return F


# ----------------------------------------------------------------------------- integrator settings
#: integrators of the direct runs (case ``direct.integrator``) -> Exudyn's dynamic solver and mode
INTEGRATORS = ("generalized_alpha", "newmark", "trapezoidal_index2")


def solver_kwargs(solver) -> dict:
    """Keyword arguments of :meth:`ExudynSystem.simulate` from a ``DirectSpec`` (or a dict with its
    fields, or None = the defaults): integrator, spectral radius, Newton tolerances and mode."""
    if solver is None:
        return {}
    d = solver.model_dump() if hasattr(solver, "model_dump") else dict(solver)
    keys = ("integrator", "spectral_radius", "newton_rel_tol", "newton_abs_tol", "modified_newton",
            "jacobian_updates", "max_newton_iterations", "channels", "path_forces", "jacobian_refresh")
    out = {k: d[k] for k in keys if k in d and d[k] is not None}
    if "newton_rel_tol" in out:
        out["rel_tol"] = out.pop("newton_rel_tol")
    if "newton_abs_tol" in out:
        out["abs_tol"] = out.pop("newton_abs_tol")
    return out


def settings_attrs(solver, axis=None, rotation_point=None) -> dict:
    """Integrator settings (and the rotation point of a rotational run) as result attributes."""
    out = {}
    for k, v in solver_kwargs(solver).items():
        out[f"solver_{k}"] = v if isinstance(v, str) else float(v)
    if axis is not None and is_rotational(axis):
        P = np.zeros(3) if rotation_point is None else np.asarray(rotation_point, float)
        out.update(rotation_point_x_m=float(P[0]), rotation_point_y_m=float(P[1]), rotation_point_z_m=float(P[2]))
    return out


def _direct_kw(direct) -> dict:
    """sine_run keywords (solver settings, rotation point) of a ``DirectSpec`` (None: defaults)."""
    if direct is None:
        return {}
    return {"solver": direct, "rotation_point": np.asarray(direct.rotation_point_m, float)}


# ----------------------------------------------------------------------------- one run
@dataclass
class RunHistory:
    """Decimated time histories of one direct run."""

    t: np.ndarray                 # (T,) s
    lever_angle: np.ndarray       # (T, k) rad, relative to the operating position
    seat_acc: np.ndarray          # (T,) m/s^2 along the run's axis
    muscle_force: np.ndarray      # (T, nm) N
    muscle_length: np.ndarray     # (T, nm) m
    activation: np.ndarray        # (T, nm) reconstructed (module docstring)
    # body poses, only when the run was asked to keep them (``keep_poses``: for animations)
    body_names: list = field(default_factory=list)   # (nb) the order of system.bodies
    body_pos: np.ndarray | None = None               # (T, nb, 3) m, body frame origins (CoM)
    body_rot: np.ndarray | None = None               # (T, nb, 3, 3) body -> seat frame
    #: Exudyn's counters of the run: steps, newton_iterations, jacobians, wall_s (of the integration)
    solver_stats: dict = field(default_factory=dict)


def _run(op, excitation, *, duration_s, dt_s, gravity_ramp_s=0.0, kd_transient=None, t_transient=-1.0,
         ramps=(), progress=None, output_rate_hz=DEFAULT_OUTPUT_RATE_HZ, keep_poses=False, solver=None):
    """Build, simulate, and return (full-rate t, lever angle, seat acc, decimated RunHistory, system)."""
    system = op.build(excitation=excitation, gravity_ramp_s=gravity_ramp_s, kd_transient=kd_transient,
                      t_transient=t_transient)
    if system.inceptor is None:
        raise SolveError("direct run: the operating point's model has no inceptor")
    hook = _pre_step(system, ramps, progress) if (ramps or progress is not None) else None
    if ramps:
        for r in ramps:  # the value at t = 0 (the first pre-step comes before the first step)
            system.mbs.SetObjectParameter(system.muscle_items[_ramp_index(system, r)], "force",
                                          float(r.value(0.0)))
    out = system.simulate(duration_s, dt_s, progress=hook, **solver_kwargs(solver))
    t = out["t"]
    theta = lever_angle_history(out, system)
    acc = np.asarray(excitation.value(t), float) if excitation is not None else np.zeros_like(t)
    muscles = system.model.muscles
    nm = len(muscles)
    if nm:
        L0 = np.array([m.L0 for m in muscles])
        V0 = np.array([m.V0 for m in muscles])
        a0 = np.tile(np.asarray(op.activations, float), (len(t), 1))
        for r in ramps:
            a0[:, _ramp_index(system, r)] = r.value(t)
        kdt = op.kd if kd_transient is None else kd_transient
        L = out["muscle_length"]
        # the system's per-muscle gains (reflex.scale) and delays (reflex.delay_s, reflex.delays_s)
        act = reconstruct_activation(t, L, a0, np.asarray(op.l_ref), L0, V0,
                                     kp=system.reflex.kp, kd=system.reflex.kd, kd_transient=kdt,
                                     t_transient=t_transient, delay_s=system.reflex_delays_s)
    step = max(1, int(round(1.0 / (dt_s * output_rate_hz)))) if output_rate_hz else 1
    sl = slice(None, None, step)
    if nm:
        F = muscle_forces(muscles, t, L, act, rows=sl)  # the history's rows only
    else:
        act = L = np.zeros((len(t), 0))
        F = L[sl]
    hist = RunHistory(t[sl].copy(), theta[sl].copy(), acc[sl].copy(), F, L[sl].copy(), act[sl].copy())
    if keep_poses:
        hist.body_names = list(system.bodies)
        hist.body_pos = np.asarray(out["body_pos"])[sl].copy()
        hist.body_rot = np.asarray(out["body_rot"])[sl].copy()
    hist.solver_stats = dict(out.get("solver_stats") or {})
    return t, theta, acc, hist, system


def _stats_attrs(hist) -> dict:
    """Newton iterations per step and the Exudyn run's wall time of a run (result attributes)."""
    st = getattr(hist, "solver_stats", {}) or {}
    out = {}
    if st.get("steps"):
        out["newton_per_step"] = st["newton_iterations"] / st["steps"]
    if "wall_s" in st:
        out["sim_wall_s"] = float(st["wall_s"])
    return out


@dataclass
class SineResult:
    """Steady response of one sine run (lever rotation per seat acceleration)."""

    axis: str
    freq_hz: float
    amplitude_m_s2: float
    H: np.ndarray                  # (k,) complex [rad/(m/s^2)]
    settled: np.ndarray            # (k,) bool (transient_check on t >= settle_s)
    rel_amplitude_change: np.ndarray
    phase_change_rad: np.ndarray
    residual_rms_rad: np.ndarray   # RMS of the harmonic-fit residual
    offset_rad: np.ndarray         # mean lever angle over the window (static shift)
    history: RunHistory
    angle_names: list[str]
    muscle_names: list[str]
    settings: dict = field(default_factory=dict)
    wall_s: float = 0.0

    @property
    def amplitude(self) -> np.ndarray:
        """|theta / a| [rad/(m/s^2)]."""
        return np.abs(self.H)

    @property
    def phase_deg(self) -> np.ndarray:
        return np.rad2deg(np.angle(self.H))


def sine_run(op, axis: str, freq_hz: float, amplitude: float, *, duration_s: float = 10.0,
             settle_s: float = 4.0, dt_s: float = 1e-3, gravity_ramp_s: float = 0.0,
             kd_transient: float | None = None, t_transient: float = -1.0, progress=None,
             output_rate_hz: float = DEFAULT_OUTPUT_RATE_HZ, keep_poses: bool = False,
             solver=None, rotation_point=None) -> SineResult:
    """One sine run a(t) = ``amplitude`` sin(2 pi ``freq_hz`` t) along ``axis`` (x|y|z [m/s^2]) or
    about it (roll|pitch|yaw [rad/s^2], about the seat axis through ``rotation_point`` [m], default
    the seat-frame origin, the linear stage's rotation centre).
    ``keep_poses``: the history also keeps the body poses (for :func:`run_animation`).
    ``solver``: integrator settings (a ``DirectSpec`` or dict, :func:`solver_kwargs`).

    The response H = theta/a is the ratio of the harmonic fits of the lever angle and of the seat
    acceleration over t >= ``settle_s``; ``kd_transient``/``t_transient`` are the reflex's start
    transient (case ``reflex.transient_kd``/``transient_s``), ``gravity_ramp_s`` the cosine ramp.
    """
    d = _check_axis(axis)
    if not freq_hz > 0 or not amplitude > 0:
        raise CaseError(f"sine run: freq_hz and amplitude must be > 0, got {freq_hz!r}, {amplitude!r}")
    if duration_s - settle_s < 2.0 / freq_hz:
        raise CaseError(f"sweep: duration_s - settle_s = {duration_s - settle_s:g} s must span two periods "
                        f"at {freq_hz:g} Hz ({2.0 / freq_hz:g} s) for the transient check")
    exc = _excitation(axis, d, rotation_point=rotation_point, kind="sine", amplitude=float(amplitude),
                      freq_hz=float(freq_hz))
    t0 = time.perf_counter()
    try:
        t, theta, acc, hist, system = _run(op, exc, duration_s=duration_s, dt_s=dt_s,
                                           gravity_ramp_s=gravity_ramp_s, kd_transient=kd_transient,
                                           t_transient=t_transient, progress=progress,
                                           output_rate_hz=output_rate_hz, keep_poses=keep_poses, solver=solver)
    except SolveError as e:
        raise SolveError(f"sine run {axis} {freq_hz:g} Hz: {e}") from None
    wall = time.perf_counter() - t0
    fu = harmonic_fit(t, acc, freq_hz, settle_s)
    u = fu.amplitude * np.exp(1j * fu.phase_rad)
    H, st, rel, dph, res, off = [], [], [], [], [], []
    for j in range(theta.shape[1]):
        fy = harmonic_fit(t, theta[:, j], freq_hz, settle_s)
        H.append(fy.amplitude * np.exp(1j * fy.phase_rad) / u)
        tc = transient_check(t, theta[:, j], freq_hz, settle_s)
        st.append(tc.settled)
        rel.append(tc.rel_amplitude_change)
        dph.append(tc.phase_change_rad)
        res.append(fy.residual_rms)
        off.append(fy.offset)
    settings = dict(duration_s=duration_s, settle_s=settle_s, dt_s=dt_s, gravity_ramp_s=gravity_ramp_s,
                    kd_transient=op.kd if kd_transient is None else kd_transient, t_transient_s=t_transient,
                    **settings_attrs(solver, axis, rotation_point), **_stats_attrs(hist))
    return SineResult(axis, float(freq_hz), float(amplitude), np.array(H), np.array(st, bool), np.array(rel),
                      np.array(dph), np.array(res), np.array(off), hist, angle_names(system),
                      list(system.model.muscle_names), settings, wall)


def run_animation(op, history: RunHistory, *, title: str | None = None):
    """:class:`pilotsim.viz.animation.AnimationData` of a run kept with ``keep_poses`` (body poses
    as integrated, muscles coloured by the reconstructed activation)."""
    from pilotsim.stages.animation_data import direct_animation

    if history.body_pos is None:
        raise SolveError("direct run animation: the run did not keep its body poses (keep_poses=True)")
    act = history.activation if history.activation.shape[1] else None
    return direct_animation(op.model, history.body_names, history.t, history.body_pos, history.body_rot, act,
                            title=title)


def ramp_run(op, ramps, *, duration_s: float, dt_s: float = 1e-3, excitation: Excitation | None = None,
             progress=None, output_rate_hz: float = DEFAULT_OUTPUT_RATE_HZ) -> RunHistory:
    """A run with baseline activations ramped in time (:class:`ActivationRamp`), e.g. a step of
    co-contraction; returns the decimated histories (lever angle relative to the operating
    position)."""
    return _run(op, excitation, duration_s=duration_s, dt_s=dt_s, ramps=tuple(ramps), progress=progress,
                output_rate_hz=output_rate_hz)[3]


# ----------------------------------------------------------------------------- sweep
@dataclass
class SweepResult:
    """Sine runs at ``freqs_hz`` along one axis."""

    axis: str
    freqs_hz: np.ndarray
    amplitude_m_s2: float
    runs: list[SineResult]
    settings: dict = field(default_factory=dict)
    wall_s: float = 0.0
    workers: int = 1

    @property
    def H(self) -> np.ndarray:
        """(k, n_freq) complex lever rotation per seat acceleration."""
        return np.array([r.H for r in self.runs]).T

    @property
    def settled(self) -> np.ndarray:
        return np.array([r.settled for r in self.runs]).T

    @property
    def angle_names(self) -> list[str]:
        return self.runs[0].angle_names

    @property
    def muscle_names(self) -> list[str]:
        return self.runs[0].muscle_names


def _worker_init():
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops the pool
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def _sine_job(op, axis, f, amplitude, kw):
    return sine_run(op, axis, f, amplitude, **kw)


def check_picklable(op) -> None:
    """Raise SolveError naming what fails when the OperatingPoint cannot be sent to workers."""
    try:
        pickle.dumps(op)
    except Exception as exc:  # noqa: BLE001 - report any pickling failure in one line
        bad = []
        for k, v in vars(op).items():
            try:
                pickle.dumps(v)
            except Exception:  # noqa: BLE001
                bad.append(k)
        raise SolveError(f"sweep: the operating point cannot be sent to worker processes ({exc}); "
                         f"unpicklable field(s): {', '.join(bad) or '?'}; use --workers 1") from None


def _progress_bar(enabled: bool):
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                               TimeRemainingColumn)

    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), TimeRemainingColumn(), disable=not enabled, transient=False)


def sweep(op, sweep_spec, *, axes=None, freqs_hz=None, amplitude: float | None = None, workers=None,
          progress: bool = True, reflex=None, output_rate_hz: float = DEFAULT_OUTPUT_RATE_HZ,
          keep_poses: bool = False, direct=None):
    """Sine runs over ``freqs_hz`` (default ``sweep_spec.freqs_hz``) along ``axes`` (default
    ``[sweep_spec.axis]``), in ``workers`` processes (default ``sweep_spec.workers``; 0 = all
    cores; 1 = in this process).

    ``reflex``: the case's ReflexSpec for the start transient (transient_kd for t < transient_s
    when enabled). Returns a :class:`SweepResult` for one axis, or a dict axis -> SweepResult
    when ``axes`` is a list of several. Ctrl-C cancels pending runs, stops the workers and
    re-raises ``KeyboardInterrupt``. ``keep_poses``: every run keeps its body poses
    (:func:`run_animation`). ``amplitude``: one amplitude for every axis (m/s^2 or rad/s^2);
    default each axis's from the spec (:func:`sweep_amplitude`). ``direct``: the case's
    ``DirectSpec`` (integrator settings, rotation point; default its defaults).
    """
    single = axes is None or isinstance(axes, str)
    axes = [sweep_spec.axis] if axes is None else ([axes] if isinstance(axes, str) else list(axes))
    for a in axes:
        _check_axis(a)
    freqs = np.asarray(sweep_spec.freqs_hz if freqs_hz is None else freqs_hz, float)
    if freqs.size == 0 or np.any(freqs <= 0):
        raise CaseError(f"sweep.freqs_hz: expected positive frequencies, got {freqs.tolist()}")
    amps = {a: (sweep_amplitude(sweep_spec, a) if amplitude is None else float(amplitude)) for a in axes}
    kw = dict(duration_s=float(sweep_spec.duration_s), settle_s=float(sweep_spec.settle_s),
              dt_s=float(sweep_spec.dt_s), gravity_ramp_s=float(sweep_spec.gravity_ramp_s),
              output_rate_hz=output_rate_hz, keep_poses=bool(keep_poses), **_direct_kw(direct))
    if reflex is not None and reflex.enabled:
        kw.update(kd_transient=float(reflex.transient_kd), t_transient=float(reflex.transient_s))
    jobs = [(a, float(f)) for a in axes for f in freqs]
    n_workers = sweep_spec.workers if workers is None else int(workers)
    n_workers = (os.cpu_count() or 1) if n_workers <= 0 else n_workers
    n_workers = max(1, min(n_workers, len(jobs)))
    results: dict[tuple[str, float], SineResult] = {}
    t0 = time.perf_counter()
    with _progress_bar(progress) as bar:
        task = bar.add_task(f"sweep {','.join(axes)} ({n_workers} worker{'s' * (n_workers > 1)})",
                            total=len(jobs))
        if n_workers == 1:
            T = kw["duration_s"]
            for i, (a, f) in enumerate(jobs):
                def prog(t, i=i):
                    bar.update(task, completed=i + min(t / T, 1.0))
                results[(a, f)] = sine_run(op, a, f, amps[a], progress=prog if progress else None, **kw)
                bar.update(task, completed=i + 1)
        else:
            check_picklable(op)
            results = _run_pool(op, jobs, amps, kw, n_workers, bar, task)
    wall = time.perf_counter() - t0
    out = {}
    for a in axes:
        runs = [results[(a, float(f))] for f in freqs]
        out[a] = SweepResult(a, freqs.copy(), amps[a], runs, settings=dict(runs[0].settings), wall_s=wall,
                             workers=n_workers)
    return out[axes[0]] if single else out


def _run_pool(op, jobs, amps, kw, n_workers, bar, task):
    ctx = mp.get_context("spawn")
    ex = ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx, initializer=_worker_init)
    results = {}
    try:
        futs = {ex.submit(_sine_job, op, a, f, amps[a], kw): (a, f) for a, f in jobs}
        pending = set(futs)
        while pending:
            done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            for fu in done:
                results[futs[fu]] = fu.result()
                bar.advance(task)
    except BaseException:
        # Ctrl-C (or a failed run): drop queued runs, stop the workers we started, re-raise
        procs = list(getattr(ex, "_processes", {}).values())
        ex.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=5)
        raise
    ex.shutdown(wait=True)
    return results


# ----------------------------------------------------------------------------- multisine
@dataclass
class MultisineResult:
    axis: str
    rms_m_s2: float
    band_hz: tuple
    excited_hz: np.ndarray        # multisine lines
    freq_hz: np.ndarray           # H1 estimate frequencies (inside the band)
    H: np.ndarray                 # (k, nf) complex [rad/(m/s^2)]
    coherence: np.ndarray         # (k, nf)
    f_n_hz: np.ndarray            # (k,)
    zeta: np.ndarray              # (k,)
    fit: list                     # SecondOrderFit per angle
    history: RunHistory
    angle_names: list[str]
    muscle_names: list[str]
    settings: dict = field(default_factory=dict)
    wall_s: float = 0.0
    #: (t, seat acceleration, inceptor angles) of the analysed window at the solver rate
    analysis: tuple | None = None


def multisine_run(op, spec, *, reflex=None, gravity_ramp_s: float = 0.0, progress=None,
                  output_rate_hz: float = DEFAULT_OUTPUT_RATE_HZ, keep_poses: bool = False,
                  direct=None) -> MultisineResult:
    """Periodic multisine on ``spec.band_hz`` with RMS ``spec.rms_m_s2[spec.axis]`` along
    ``spec.axis`` (docs/methods.md 9), or ``spec.rms_rad_s2[axis]`` [rad/s^2] about a rotational
    axis (the seat angle is the periodic double integral of one period,
    :func:`~pilotsim.backend.exudyn_backend.periodic_double_integral`), H1 estimate + coherence over
    t >= settle_s, second-order fit. ``direct``: the case's ``DirectSpec`` (integrator, rotation point).

    The period is (duration_s - settle_s)/8 (rounded down to whole samples): the analysis window
    is the last 8 periods; Welch segments of two periods (see :data:`SEGMENT_PERIODS`); the
    estimate is kept on the excited lines only.
    """
    d = _check_axis(spec.axis, "multisine.axis")
    rot = is_rotational(spec.axis)
    table, key = (spec.rms_rad_s2, "rms_rad_s2") if rot else (spec.rms_m_s2, "rms_m_s2")
    if spec.axis not in table:
        raise CaseError(f"multisine.{key}: no RMS for axis {spec.axis!r} (given: {sorted(table)})")
    rms = float(table[spec.axis])
    dt = float(spec.dt_s)
    n_per = int(math.floor((spec.duration_s - spec.settle_s) / MULTISINE_PERIODS / dt + 1e-9))
    period = n_per * dt
    if period * min(spec.band_hz) < 2.0:
        raise CaseError(f"multisine: period (duration_s - settle_s)/{MULTISINE_PERIODS} = {period:g} s is too "
                        f"short for the band's lower edge {min(spec.band_hz):g} Hz (need 2 cycles); "
                        f"increase duration_s")
    tp, up, lines = design_multisine(tuple(spec.band_hz), rms, duration_s=period, dt_s=dt, seed=int(spec.seed))
    n_tot = int(round(spec.duration_s / dt)) + 2
    reps = int(math.ceil(n_tot / n_per)) + 1
    ts = np.arange(reps * n_per) * dt
    us = np.tile(up, reps)
    dkw = _direct_kw(direct)
    if rot:
        up, th, om = periodic_double_integral(up, dt)  # the period shifted so that theta(0) = 0
        exc = _excitation(spec.axis, d, rotation_point=dkw.get("rotation_point"), kind="samples", t_samples=ts,
                          a_samples=np.tile(up, reps), theta_samples=np.tile(th, reps),
                          omega_samples=np.tile(om, reps))
    else:
        exc = Excitation(kind="samples", direction=d, t_samples=ts, a_samples=us)
    kd_t, t_t = None, -1.0
    if reflex is not None and reflex.enabled:
        kd_t, t_t = float(reflex.transient_kd), float(reflex.transient_s)
    t0 = time.perf_counter()
    try:
        t, theta, acc, hist, system = _run(op, exc, duration_s=float(spec.duration_s), dt_s=dt,
                                           gravity_ramp_s=gravity_ramp_s, kd_transient=kd_t, t_transient=t_t,
                                           progress=progress, output_rate_hz=output_rate_hz, keep_poses=keep_poses,
                                           solver=dkw.get("solver"))
    except SolveError as e:
        raise SolveError(f"multisine run: {e}") from None
    wall = time.perf_counter() - t0
    n = len(t)
    i0 = n - MULTISINE_PERIODS * n_per
    if i0 < 0 or t[i0] < spec.settle_s - 1e-9:
        raise DataError(f"multisine: the run has {n} samples, fewer than settle + {MULTISINE_PERIODS} periods")
    tw, uw = t[i0:], acc[i0:]
    band = tuple(float(b) for b in spec.band_hz)
    Hs, cohs, fits = [], [], []
    for j in range(theta.shape[1]):
        kw_id = dict(period_s=period, lines_hz=lines, band=band, segment_periods=SEGMENT_PERIODS)
        try:
            est, fit = periodic_identification(tw, uw, theta[i0:, j], **kw_id)
        except SolveError:
            if not rot:
                raise
            # a seat rotation's response includes the gravity tilt (theta = alpha/s^2): not a
            # second-order response per angular acceleration; the estimate stands, the fit is NaN
            est, _ = periodic_identification(tw, uw, theta[i0:, j], fit=False, **kw_id)
            fit = NO_FIT
        f_est = est.freq_hz
        Hs.append(est.H)
        cohs.append(est.coherence)
        fits.append(fit)
    settings = dict(duration_s=float(spec.duration_s), settle_s=float(spec.settle_s), dt_s=dt, seed=int(spec.seed),
                    period_s=period, n_periods=MULTISINE_PERIODS, segment_periods=SEGMENT_PERIODS,
                    analysis_start_s=float(t[i0]), gravity_ramp_s=gravity_ramp_s,
                    **settings_attrs(dkw.get("solver"), spec.axis, dkw.get("rotation_point")), **_stats_attrs(hist))
    return MultisineResult(spec.axis, rms, band, lines, f_est, np.array(Hs), np.array(cohs),
                           np.array([f.f_n_hz for f in fits]), np.array([f.zeta for f in fits]), fits, hist,
                           angle_names(system), list(system.model.muscle_names), settings, wall,
                           analysis=(np.asarray(tw), np.asarray(uw), np.asarray(theta[i0:])))


#: the second-order fit of a rotational multisine whose response is not second-order-like (NaN)
NO_FIT = SecondOrderFit(*([float("nan")] * 7))


# ----------------------------------------------------------------------------- HDF5
def _attr_values(settings: dict) -> dict:
    """Settings as HDF5 attributes: numbers as floats, strings (the integrator) as they are."""
    return {k: (v if isinstance(v, str) else float(v)) for k, v in settings.items()}


def _history_data(hists, lead: tuple[str, ...], names_k, muscle_names, axis: str = "z") -> dict:
    """Datasets of stacked histories; ``lead`` are the dims of the stacking axes."""
    from pilotsim.io.hdf5 import Dataset

    h0 = hists[0]
    stack = (lambda attr: np.stack([getattr(h, attr) for h in hists])) if lead else (lambda attr: getattr(h0, attr))
    return {
        "time_s": Dataset(h0.t, "s", description="time of the decimated histories"),
        "lever_angle_rad": Dataset(stack("lever_angle"), "rad", lead + ("time_s", "inceptor_axis"),
                                   "inceptor rotation relative to the operating position"),
        "seat_acc_m_s2": Dataset(stack("seat_acc"), input_unit(axis), lead + ("time_s",),
                                 "seat angular acceleration about the input axis [rad/s^2] (the name keeps the "
                                 "translational runs' layout)" if is_rotational(axis)
                                 else "seat acceleration along the input axis"),
        "muscle_force_n": Dataset(stack("muscle_force"), "N", lead + ("time_s", "muscle")),
        "muscle_length_m": Dataset(stack("muscle_length"), "m", lead + ("time_s", "muscle")),
        "activation": Dataset(stack("activation"), "1", lead + ("time_s", "muscle"),
                              "reconstructed: clip(a0 + kp (l - l_ref)/L0 + kd_eff ldot/V0, 0, 1)"),
        "inceptor_axis": list(names_k),
        "muscle": list(muscle_names),
    }


def _op_position(op) -> float:
    """The lever position [% of travel] of an operating point: the one asked for, else the case's
    (``position_pct`` None = the case position); NaN for an inceptor without one (cyclic)."""
    if op.position_pct is not None:
        return float(op.position_pct)
    inc = getattr(getattr(op, "model", None), "inceptor", None)
    pct = getattr(getattr(inc, "spec", None), "position_pct", None)
    return float("nan") if pct is None else float(pct)


def _op_attrs(op) -> dict:
    return {"position_pct": _op_position(op),
            "kp": float(op.kp), "kd": float(op.kd), "reflex_delay_s": float(getattr(op, "reflex_delay_s", 0.0))}


def sweep_data(res: SweepResult) -> tuple[dict, dict]:
    from pilotsim.io.hdf5 import Dataset

    H = res.H
    runs = res.runs
    data = {
        "frequency_hz": Dataset(res.freqs_hz, "Hz"),
        "lever_rotation": Dataset(H, response_unit(res.axis), ("inceptor_axis", "frequency_hz"),
                                  f"steady lever rotation per seat {'angular ' * is_rotational(res.axis)}"
                                  f"acceleration ({res.axis})"),
        "amplitude": Dataset(np.abs(H), response_unit(res.axis), ("inceptor_axis", "frequency_hz")),
        "phase_deg": Dataset(np.rad2deg(np.angle(H)), "deg", ("inceptor_axis", "frequency_hz")),
        "settled": Dataset(res.settled, "1", ("inceptor_axis", "frequency_hz"),
                           "transient_check: amplitude change <= 2 %, phase change <= 2 deg"),
        "rel_amplitude_change": Dataset(np.array([r.rel_amplitude_change for r in runs]).T, "1",
                                        ("inceptor_axis", "frequency_hz")),
        "phase_change_deg": Dataset(np.rad2deg(np.array([r.phase_change_rad for r in runs]).T), "deg",
                                    ("inceptor_axis", "frequency_hz")),
        "residual_rms_rad": Dataset(np.array([r.residual_rms_rad for r in runs]).T, "rad",
                                    ("inceptor_axis", "frequency_hz")),
        "wall_time_s": Dataset(np.array([r.wall_s for r in runs]), "s", ("frequency_hz",)),
        "labels": [f"sweep {res.axis} {n}" for n in res.angle_names],
    }
    data.update(_history_data([r.history for r in runs], ("frequency_hz",), res.angle_names, res.muscle_names,
                              res.axis))
    amp_key = "amplitude_rad_s2" if is_rotational(res.axis) else "amplitude_m_s2"
    attrs = {"axis": res.axis, amp_key: res.amplitude_m_s2, "workers": res.workers,
             "wall_s": res.wall_s, **_attr_values(res.settings)}
    return data, attrs


def write_sweep(path, res, op=None, *, case_text=None, command_line=None):
    """Write a SweepResult (or a dict axis -> SweepResult: one sub-group per axis) to ``/sweep``."""
    from pilotsim.io.hdf5 import write_stage

    extra = _op_attrs(op) if op is not None else {}
    if isinstance(res, SweepResult):
        data, attrs = sweep_data(res)
        attrs.update(extra)
    else:
        data, attrs = {}, {"axes": list(res), **extra}
        for a, r in res.items():
            d, at = sweep_data(r)
            d["_attrs"] = at
            data[a] = d
    return write_stage(path, "sweep", data, attrs, case_text=case_text, command_line=command_line)


def write_multisine(path, res: MultisineResult, op=None, *, case_text=None, command_line=None):
    from pilotsim.io.hdf5 import Dataset, write_stage

    dims = ("inceptor_axis", "frequency_hz")
    data = {
        "frequency_hz": Dataset(res.freq_hz, "Hz", description="H1 estimate frequencies in the band"),
        "excited_hz": Dataset(res.excited_hz, "Hz", description="multisine lines"),
        "lever_rotation": Dataset(res.H, response_unit(res.axis), dims,
                                  f"H1 estimate per seat acceleration ({res.axis})"),
        "coherence": Dataset(res.coherence, "1", dims),
        "f_n_hz": Dataset(res.f_n_hz, "Hz", ("inceptor_axis",), "second-order fit"),
        "zeta": Dataset(res.zeta, "1", ("inceptor_axis",), "second-order fit"),
        "fit_coefficients": Dataset(np.array([[f.b1, f.b0, f.a1, f.a0] for f in res.fit]), "1",
                                    ("inceptor_axis", ""), "(b1 s + b0)/(s^2 + a1 s + a0), SI units"),
        "fit_rms_db_error": Dataset(np.array([f.rms_db_error for f in res.fit]), "dB", ("inceptor_axis",)),
        "labels": [f"multisine {res.axis} {n}" for n in res.angle_names],
    }
    if res.analysis is not None:  # the analysed signals: pilotsim identify reproduces the fit from them
        ta, ua, ya = res.analysis
        data.update({
            "analysis_time_s": Dataset(ta, "s", description="analysed window (last periods) at the solver rate"),
            "analysis_seat_acc_m_s2": Dataset(ua, input_unit(res.axis), ("analysis_time_s",),
                                              "seat acceleration, analysed"),
            "analysis_lever_angle_rad": Dataset(ya, "rad", ("analysis_time_s", "inceptor_axis"),
                                                "inceptor rotation relative to the operating position, analysed"),
        })
    data.update(_history_data([res.history], (), res.angle_names, res.muscle_names, res.axis))
    attrs = {"axis": res.axis, ("rms_rad_s2" if is_rotational(res.axis) else "rms_m_s2"): res.rms_m_s2,
             "band_hz": list(res.band_hz), "wall_s": res.wall_s, **_attr_values(res.settings)}
    if op is not None:
        attrs.update(_op_attrs(op))
    return write_stage(path, "multisine", data, attrs, case_text=case_text, command_line=command_line)
