"""Marker-driven inverse kinematics of the free arm (issue 17).

Frame by frame, the posture q on the constraint manifold phi(q) = 0 (the model's joints and the
Euler-parameter normalisation; shoulder at the case's ``shoulder_position_m``, no inceptor) that
minimises

    f(q) = sum_m w_m |p_m(q) - x_m(t)|^2  +  w_reg * H(theta(q))

with p_m the model marker m (a body point), x_m(t) the recorded position [m] in the seat frame,
w_m a dimensionless weight per marker (default 1) and H the ergonomy potential of
:func:`pilotsim.stages.inverse.ergonomy` (dimensionless, summed over the motor angles; plus the
small regularisation of weight-0 angles :func:`~pilotsim.stages.inverse.flat_angle_regularisation`).
``w_reg`` [m^2] is a NUMERICAL regularisation weight, not a physiological parameter
(:data:`ERGONOMY_WEIGHT_M2`): it fixes the angles the markers cannot see (the wrist when all markers
are on the forearm and above) at the ergonomy's optimum for them, and biases the observed angles
by about w_reg * dH/dtheta / (sum_m w_m |dp_m/dtheta|^2) (measured in tests/test_markers.py).

The problem is a nonlinear least-squares problem (H = sum_i w_i (u_i^4 + v_i^2) is a sum of
squares of sqrt(w_i) u_i^2 and sqrt(w_i) v_i), solved by Levenberg-Marquardt steps in the null
space of the constraint Jacobian, each step projected back onto the manifold
(:meth:`ExudynSystem.project`), warm-started from the previous frame's posture. Marker
Jacobians are analytic (position and Euler parameters of the marker's body), angle Jacobians are
central differences (:func:`pilotsim.stages.inverse.angle_jacobian`). A missing sample (NaN) drops
that marker from its frame. Models with bushing joints (the 6-body limb) are not supported here:
their elastic energy is not part of f.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import null_space

from pilotsim.backend.exudyn_backend import ExudynSystem, quat_to_matrix_derivatives
from pilotsim.errors import CaseError, SolveError
from pilotsim.stages.inverse import FLAT_ANGLE_REGULARISATION, angle_jacobian, ergonomy, joint_angles

#: default regularisation weight w_reg [m^2]: one unit of ergonomy costs as much as a marker
#: residual of sqrt(1e-5) m = 3.2 mm. A numerical parameter chosen so that the bias it puts on the
#: observed angles stays well below the effect of 1 mm marker noise (tests/test_markers.py,
#: docs/recordings.md); larger values pull the posture towards the ergonomic comfort posture.
ERGONOMY_WEIGHT_M2 = 1e-5


@dataclass
class MarkerIK:
    """Marker-driven IK over a recording (rows = frames)."""

    t: np.ndarray                  # (T,) s
    q: np.ndarray                  # (T, n) coordinates of the free arm
    theta: np.ndarray              # (T, n_angles) rad
    angle_names: list[str]
    recorded: list[str]            # recorded marker names (map keys)
    model_markers: list[str]       # model markers they drive
    residual: np.ndarray           # (T, M) |p_m(q) - x_m| [m] (NaN where the sample is missing)
    rms_mm: np.ndarray             # (M,) RMS of the residual over the frames [mm]
    constraint_residual: np.ndarray  # (T,) max |phi(q)|
    iterations: np.ndarray         # (T,) LM iterations
    ergonomy_weight_m2: float = ERGONOMY_WEIGHT_M2
    info: dict = field(default_factory=dict)


def marker_system(model) -> ExudynSystem:
    """The free arm (no inceptor, no muscles, no gravity: kinematics only)."""
    return ExudynSystem(model, inceptor=False, muscles=False, gravity=False)


def resolve_markers(model, names, extra=None, *, where="markers") -> dict:
    """{model marker: (body, reference-posture point in the model frame)} for ``names`` from the
    model's markers and ``extra`` ({name: (body, point)}, same frame as ``model.markers``)."""
    table = dict(model.markers)
    bodies = {"base"} | {b.name for b in model.bodies}
    for k, (body, p) in (extra or {}).items():
        if body not in bodies:
            raise CaseError(f"{where}: marker '{k}': unknown body '{body}' (bodies: {', '.join(sorted(bodies))})")
        table[k] = (body, np.asarray(p, float))
    out = {}
    for n in names:
        if n not in table:
            raise CaseError(f"{where}: unknown model marker '{n}' (model markers: {', '.join(table) or 'none'})")
        out[n] = table[n]
    return out


def marker_positions(system, q, markers: dict) -> np.ndarray:
    """(M, 3) positions [m] of ``markers`` ({name: (body, point)}) at q."""
    return np.array([system.point(q, b, p) for b, p in markers.values()])


def _point_jacobian(system, q, body, p_ref) -> np.ndarray:
    J = np.zeros((3, system.n))
    if body == "base":
        return J
    idx = system.ltg[body]
    c = system.ref[body] + q[idx]
    _, dR = quat_to_matrix_derivatives(c[3:7])
    J[:, idx[:3]] = np.eye(3)
    J[:, idx[3:7]] = (dR @ system.local(body, p_ref)).T
    return J


class _Problem:
    """Residual vector r(q) and its Jacobian: sqrt(w_m) (p_m - x_m), then the ergonomy terms."""

    def __init__(self, system, markers, weights, w_reg):
        self.s = system
        self.mk = list(markers.values())
        self.sw = np.sqrt(np.asarray(weights, float))
        model = system.model
        self.lo = np.array([a.lo for a in model.angles])
        self.hi = np.array([a.hi for a in model.angles])
        self.mid = 0.5 * (self.lo + self.hi)
        self.half = np.array([a.half_range for a in model.angles])
        self.comfort = np.array([a.comfort for a in model.angles])
        self.off = np.array([a.offset for a in model.angles])
        w = np.array([a.weight for a in model.angles])
        self.sa = np.sqrt(w_reg * w)
        self.sflat = np.where(w == 0.0, math.sqrt(w_reg * FLAT_ANGLE_REGULARISATION), 0.0)

    def residual(self, q, x, present):
        r = [self.sw[m] * (self.s.point(q, b, p) - x[m]) for m, (b, p) in enumerate(self.mk) if present[m]]
        th = joint_angles(self.s, q)
        u = (th - self.mid) / self.half
        v = (th - self.comfort) / self.half
        r += [self.sa * u ** 2, self.sa * v, self.sflat * (th - self.off)]
        return np.concatenate(r), th

    def jacobian(self, q, th, present):
        J = [self.sw[m] * _point_jacobian(self.s, q, b, p) for m, (b, p) in enumerate(self.mk) if present[m]]
        Ja = angle_jacobian(self.s, q)
        u = (th - self.mid) / self.half
        J += [(self.sa * 2 * u / self.half)[:, None] * Ja, (self.sa / self.half)[:, None] * Ja,
              self.sflat[:, None] * Ja]
        return np.vstack(J)


def _solve_frame(prob, q, x, present, *, tol, max_iter):
    s = prob.s
    r, th = prob.residual(q, x, present)
    f = float(r @ r)
    lam = None
    it = 0
    for it in range(1, max_iter + 1):
        J = prob.jacobian(q, th, present)
        N = null_space(s.C(q))
        Jr = J @ N
        A = Jr.T @ Jr
        g = Jr.T @ r
        if lam is None:
            lam = 1e-6 * max(float(np.trace(A)) / max(A.shape[0], 1), 1e-30)
        accepted = False
        for _ in range(30):
            dz = -np.linalg.solve(A + lam * np.eye(A.shape[0]), g)
            q1 = s.project(q + N @ dz)
            r1, th1 = prob.residual(q1, x, present)
            f1 = float(r1 @ r1)
            if f1 <= f:
                accepted = True
                break
            lam *= 4.0
        if not accepted:
            break
        lam = max(lam / 3.0, 1e-30)
        df = f - f1
        q, r, th, f = q1, r1, th1, f1
        if float(np.linalg.norm(dz)) < tol or df <= 1e-15 * max(f, 1e-30):
            break
    return q, th, it


def marker_ik(model, t, x, marker_map: dict, *, weights=None, extra_markers=None,
              ergonomy_weight_m2: float = ERGONOMY_WEIGHT_M2, q0=None, tol=1e-10, max_iter=50,
              progress=None, where="markers") -> MarkerIK:
    """Marker-driven IK of ``model`` (free arm) frame by frame.

    ``x``: (T, M, 3) recorded positions [m] in the seat frame, columns in the order of
    ``marker_map`` ({recorded name: model marker}); ``weights``: per recorded marker (default 1);
    ``extra_markers``: {name: (body, point)} added to the model's markers (reference posture,
    the frame of ``model.markers``); ``ergonomy_weight_m2``: w_reg (:data:`ERGONOMY_WEIGHT_M2`);
    ``q0``: start posture of the first frame (default: the reference posture)."""
    if any(j.type == "bushing" for j in model.joints):
        raise CaseError(f"{where}: model '{model.name}' has bushing joints: marker IK supports the "
                        f"free arm without bushings (e.g. upper_limb_pennestri2007)")
    if not ergonomy_weight_m2 > 0:
        raise CaseError(f"{where}: the ergonomy weight must be > 0 (got {ergonomy_weight_m2!r})")
    rec_names = list(marker_map)
    model_names = [marker_map[k] for k in rec_names]
    markers = resolve_markers(model, model_names, extra_markers, where=where)
    mk = {f"{i}": markers[n] for i, n in enumerate(model_names)}
    x = np.asarray(x, float)
    if x.ndim != 3 or x.shape[1:] != (len(rec_names), 3):
        raise CaseError(f"{where}: expected marker positions of shape (T, {len(rec_names)}, 3), got {x.shape}")
    w = np.ones(len(rec_names)) if weights is None else np.array([float(weights.get(k, 1.0)) for k in rec_names]
                                                                    if isinstance(weights, dict) else weights, float)
    s = marker_system(model)
    prob = _Problem(s, mk, w, ergonomy_weight_m2)
    q = np.zeros(s.n) if q0 is None else np.asarray(q0, float).copy()
    q = s.project(q)
    T = x.shape[0]
    Q, TH, its, cres = [], [], [], []
    for k in range(T):
        present = np.isfinite(x[k]).all(axis=1)
        if not present.any():
            raise SolveError(f"{where}: frame {k} (t = {t[k]:.3f} s): no mapped marker has a sample")
        q, th, it = _solve_frame(prob, q, x[k], present, tol=tol, max_iter=max_iter)
        Q.append(q)
        TH.append(th)
        its.append(it)
        cres.append(float(np.abs(s.phi(q)).max()))
        if progress:
            progress(k)
    Q = np.array(Q)
    P = np.array([marker_positions(s, qq, mk) for qq in Q])
    res = np.linalg.norm(P - x, axis=2)
    with np.errstate(invalid="ignore"):
        rms = 1e3 * np.sqrt(np.nanmean(res ** 2, axis=0))
    n_dof = int(s.n - s.C(Q[-1]).shape[0])
    s.close_solver()
    return MarkerIK(np.asarray(t, float), Q, np.array(TH), list(model.angle_names), rec_names, model_names,
                    res, rms, np.array(cres), np.array(its), float(ergonomy_weight_m2),
                    {"model": model.name, "n_dof": n_dof,
                     "ergonomy_end": float(ergonomy(model, TH[-1]))})


def case_extra_markers(case, model) -> dict:
    """{name: (body, point)} of the case's ``recording.extra_markers`` on ``model`` (named body
    points of the placed, scaled model plus the offset)."""
    out = {}
    for name, m in case.spec.recording.extra_markers.items():
        p = body_point(model, m.body, m.point, where=f"{case.path}: recording.extra_markers.{name}")
        out[name] = (m.body, p + np.asarray(m.offset_m, float))
    return out


def body_point(model, body: str, point: str, *, where: str) -> np.ndarray:
    """Named point ``point`` of ``body`` of ``model`` (reference posture, model frame); a one-line
    CaseError naming ``where``.body / ``where``.point when either is unknown."""
    bodies = {b.name: b for b in model.bodies}
    if body not in bodies:
        raise CaseError(f"{where}.body: unknown body '{body}' (bodies: {', '.join(bodies)})")
    pts = bodies[body].points or {}
    if point not in pts:
        raise CaseError(f"{where}.point: body '{body}' has no point '{point}' (points: {', '.join(pts) or 'none'})")
    return np.asarray(pts[point], float)


def prepare_case(case, rec, *, where=None):
    """The case scaled to the subject (``recording.scaling``), its model, and the registration
    (``recording.registration``, or None) of recording ``rec``. Uniform scaling changes the case's
    stature (the returned case builds the returned model); per-segment scaling
    (``mode: per_segment``) leaves the case as it is and returns the model with its segments scaled
    (:func:`pilotsim.model.segment_scaling.scale_segments`, a free arm without the inceptor): use
    the returned model, not one rebuilt from the case."""
    from pilotsim.model.assembly import load_model_file
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.registration import register, subject_scale

    spec = case.spec.recording
    model = model_at(case, None)
    scaling = None
    if spec.scaling is not None:
        mf, _ = load_model_file(case.spec.model, case.path.parent)
        ref = mf.reference_subject
        stature = case.spec.pilot.stature_m or (ref.stature_m if ref else None)
        where = f"{case.path}: recording.scaling"
        table = {**model.markers, **case_extra_markers(case, model)}
        if spec.scaling.mode == "per_segment":
            from pilotsim.model.segment_scaling import scale_segments
            from pilotsim.stages.registration import segment_scale

            scaling = segment_scale(spec.scaling, model, rec, stature, markers=table, where=where)
            bad = {s: k for s, k in scaling.factors.items() if not 1.3 <= k * stature <= 2.2}
            if bad:
                s, k = next(iter(bad.items()))
                raise CaseError(f"{where}: the marker distances give segment '{s}' a length factor {k:.3f} "
                                f"(as a stature {k * stature:.3f} m, outside 1.3-2.2 m: wrong marker pairs, or "
                                f"markers in another unit?)")
            model = scale_segments(model, scaling.factors, where=where)
        else:
            scaling = subject_scale(spec.scaling, model, rec, stature, markers=table, where=where)
            if not 1.3 <= scaling.stature_m <= 2.2:
                raise CaseError(f"{where}: the marker distances give a length factor "
                                f"{scaling.k:.3f}, i.e. stature {scaling.stature_m:.3f} m, outside 1.3-2.2 m "
                                f"(wrong marker pairs, or markers in another unit?)")
            pilot = case.spec.pilot.model_copy(update={"stature_m": float(scaling.stature_m)})
            case = type(case)(spec=case.spec.model_copy(update={"pilot": pilot}), path=case.path,
                              resolved_text=case.resolved_text)
            model = model_at(case, None)
    reg = None
    if spec.registration is not None:
        reg = register(spec.registration, model, rec, where=f"{case.path}: recording.registration")
    return case, model, reg, scaling


def lowpass_markers(x, rate_hz, cutoff_hz, *, where="markers", order=4):
    """Zero-phase Butterworth low-pass of (T, M, 3) marker trajectories (gaps bridged linearly
    for the filter and put back as NaN)."""
    from scipy.signal import butter, sosfiltfilt

    from pilotsim.errors import DataError

    if not 0 < cutoff_hz < rate_hz / 2:
        raise DataError(f"{where}: marker_filter_hz {cutoff_hz:g} Hz must be below half the marker rate "
                        f"{rate_hz:g} Hz")
    x = np.array(x, float)
    T = x.shape[0]
    if T < 3 * (order + 1) * 2:
        raise DataError(f"{where}: too few marker frames ({T}) to low-pass")
    sos = butter(order, cutoff_hz, fs=rate_hz, output="sos")
    idx = np.arange(T)
    out = np.full_like(x, np.nan)
    for m in range(x.shape[1]):
        ok = np.isfinite(x[:, m]).all(axis=1)
        if ok.sum() < 2:
            continue
        y = np.column_stack([np.interp(idx, idx[ok], x[ok, m, k]) for k in range(3)])
        out[:, m] = sosfiltfilt(sos, y, axis=0)
        out[~ok, m] = np.nan
    return out


def track_markers(case, *, ergonomy_weight_m2: float = ERGONOMY_WEIGHT_M2, every: int = 1,
                  for_chain: bool = False, progress=None) -> MarkerIK:
    """Marker IK on the recording of ``case.spec.recording`` (its ``markers`` map, ``window_s``):
    the case's model (side, subject scaling, ``shoulder_position_m``) as a free arm. The recorded
    positions are registered to the seat frame by ``recording.registration`` (else taken as
    seat-frame positions) after the model is scaled by ``recording.scaling``; with ``for_chain``
    (the chain and the EMG comparison follow) they are low-passed at ``recording.marker_filter_hz``
    first and the mapped EMG channels are checked too. Every mapped marker is checked before any
    frame is solved (CaseError: model marker unknown; DataError: recorded marker not in the file).
    ``info`` holds the registration, the scaling, the recording and the (scaled) case the IK used."""
    from pathlib import Path

    from pilotsim.errors import DataError
    from pilotsim.io.recording import read_recording
    from pilotsim.stages.equilibrium import model_at

    spec = case.spec.recording
    if spec is None:
        raise CaseError(f"{case.path}: recording: the case has no recording section")
    if not spec.markers:
        raise CaseError(f"{case.path}: recording.markers: no marker map (recorded marker -> model marker)")
    m0 = model_at(case, None)
    if any(j.type == "bushing" for j in m0.joints):      # before the recording is read or anything scaled
        if spec.scaling is not None and spec.scaling.mode == "per_segment":
            raise CaseError(f"{case.path}: recording.scaling.mode: per_segment scaling is built for the 4-body arm "
                            f"only; model '{m0.name}' has bushing joints (the 6-body limb), which neither the "
                            f"segment scaling nor the marker IK supports")
        raise CaseError(f"{case.path}: model: '{m0.name}' has bushing joints: marker IK supports the free arm "
                        f"without bushings (e.g. upper_limb_pennestri2007)")
    resolve_markers(m0, list(spec.markers.values()), case_extra_markers(case, m0),
                    where=f"{case.path}: recording.markers")
    f = spec.file if Path(spec.file).is_absolute() else str(case.path.parent / spec.file)
    rec = read_recording(f)
    x = np.stack([rec.marker(k) for k in spec.markers], axis=1)        # (T, M, 3)
    t = rec.marker_times
    if x.shape[0] == 0:
        raise DataError(f"{f}: no marker frames")
    if for_chain and spec.emg:
        from pilotsim.stages.emg import check_mapped_channels

        check_mapped_channels(case, rec, where=f)
    hl = spec.hand_load
    if for_chain and hl is not None:
        hand_load(case, m0)                   # body and point: one line before any frame
        for n in (hl.force_channels or []) + (hl.moment_channels or []):
            rec.channel(n)                    # a missing load channel: one line before any frame
        if hl.frame == "lab" and (hl.force_channels or hl.moment_channels) and spec.registration is None:
            raise CaseError(f"{case.path}: recording.hand_load.frame: lab needs recording.registration (the "
                            f"lab -> seat rotation)")
    case, model, reg, scaling = prepare_case(case, rec)
    if reg is not None:
        x = reg.apply(x)
    if for_chain and spec.marker_filter_hz is not None:
        x = lowpass_markers(x, rec.marker_rate_hz, spec.marker_filter_hz,
                            where=f"{case.path}: recording.marker_filter_hz ({f})")
    if spec.window_s is not None:
        t0, t1 = spec.window_s
        if not (t[0] - 1e-9 <= t0 < t1 <= t[-1] + 1e-9):
            raise CaseError(f"{case.path}: recording.window_s: {[t0, t1]} is outside the marker frames "
                            f"{t[0]:g}-{t[-1]:g} s of {f}")
        keep = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
        t, x = t[keep], x[keep]
    t, x = t[::every], x[::every]
    empty = [k for k, m in zip(spec.markers, np.isfinite(x).all(axis=2).T) if not m.any()]
    if empty:
        raise DataError(f"{f}: marker '{empty[0]}' has no sample in the tracked frames")
    out = marker_ik(model, t, x, dict(spec.markers), extra_markers=case_extra_markers(case, model),
                    ergonomy_weight_m2=ergonomy_weight_m2, progress=progress, where=f"{case.path}: recording.markers")
    out.info.update({"source": f, "registration": reg, "scaling": scaling, "case": case, "recording": rec,
                     "model": model})
    return out


# ---------------------------------------------------------------------------- chain along the motion
@dataclass
class MarkerChain:
    """Inverse dynamics and activations along a marker-driven motion (rows = IK frames), per
    activation variant (label: objective, '+<TLAM variant>')."""

    t: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    torque: np.ndarray                 # (T, n_angles) N m, motor-joint torques
    activation: dict                   # label -> (T, nm) (NaN rows: frames the muscles cannot hold)
    failed: dict                       # label -> number of such frames
    muscle_names: list
    angle_names: list
    velocity_constraint_residual: np.ndarray   # (T,) max |C qd|
    info: dict = field(default_factory=dict)


def _tangent_kinematics(s, t, Q):
    """Velocities and accelerations of the sampled motion Q(t) consistent with the constraints:
    the M-weighted projections of central differences (docs/methods.md 2, velocity and
    acceleration levels) with C qd = 0 and C qdd = -(C qd)_q qd."""
    from pilotsim.stages.inverse import _kkt

    Qd_r = np.gradient(Q, t, axis=0)
    qd_all, qdd_all = [], []
    for k, q in enumerate(Q):
        M = s.mass_matrix(q)
        qd_all.append(_kkt(M, s.C(q), M @ Qd_r[k], np.zeros(s.C(q).shape[0])))
    Qd = np.array(qd_all)
    Qdd_r = np.gradient(Qd, t, axis=0)
    for k, q in enumerate(Q):
        M = s.mass_matrix(q)
        qd = Qd[k]
        eps = 1e-4 / max(float(np.abs(qd).max()), 1.0)
        gam = (s.phi(q + eps * qd) - 2 * s.phi(q) + s.phi(q - eps * qd)) / eps ** 2
        qdd_all.append(_kkt(M, s.C(q), M @ Qdd_r[k], -gam))
    return Qd, np.array(qdd_all)


@dataclass(frozen=True)
class HandLoad:
    """A constant external load on a body of the arm (``recording.hand_load``): force [N] at a point
    and moment [N m], both in the seat frame, applied BY the environment ON the body."""

    body: str
    point: np.ndarray          # reference-frame point of the body (as model markers)
    force_n: np.ndarray
    moment_n_m: np.ndarray


def hand_load(case, model) -> HandLoad | None:
    """The case's ``recording.hand_load`` resolved on ``model`` (None: none given)."""
    spec = case.spec.recording.hand_load if case.spec.recording else None
    if spec is None:
        return None
    if spec.body is None:
        if not model.grip_body:
            raise CaseError(f"{case.path}: recording.hand_load: the model has no grip point; give body and point")
        body, p = model.grip_body, np.asarray(model.grip_point, float)
    else:
        body, p = spec.body, body_point(model, spec.body, spec.point, where=f"{case.path}: recording.hand_load")
    return HandLoad(body, p, np.asarray(spec.force_n, float), np.asarray(spec.moment_n_m, float))


def hand_load_series(case, rec, reg, t, *, where: str) -> np.ndarray | None:
    """(T, 6) seat-frame [F, M] of ``recording.hand_load`` at the frame times ``t`` when it has
    analog channels (None otherwise: the constant load of :func:`hand_load`): force_n / moment_n_m
    plus channel_scale x the channels resampled (linear interpolation) to ``t``; ``frame: lab``
    channels are rotated by the registration ``reg`` (its R; per frame: the marker frame's R). A
    missing channel is the recording's one-line DataError naming ``where`` and the channel."""
    from pilotsim.stages.emg import resample

    spec = case.spec.recording.hand_load if case.spec.recording else None
    if spec is None or (spec.force_channels is None and spec.moment_channels is None):
        return None
    t = np.asarray(t, float)
    ch = np.zeros((len(t), 6))
    for k, names in ((0, spec.force_channels), (3, spec.moment_channels)):
        if names:
            ch[:, k:k + 3] = spec.channel_scale * np.stack(
                [resample(rec.analog_times, rec.channel(n), t) for n in names], axis=1)
    if spec.frame == "lab":
        if reg is None:
            raise CaseError(f"{case.path}: recording.hand_load.frame: lab needs recording.registration (the "
                            f"lab -> seat rotation)")
        if reg.per_frame:
            R = reg.R[np.clip(np.searchsorted(rec.marker_times, t - 1e-9), 0, len(reg.R) - 1)]
        else:
            R = np.broadcast_to(reg.R, (len(t), 3, 3))
        ch[:, :3] = np.einsum("tij,tj->ti", R, ch[:, :3])
        ch[:, 3:] = np.einsum("tij,tj->ti", R, ch[:, 3:])
    if not np.isfinite(ch).all():
        raise CaseError(f"{where}: recording.hand_load: the load channels have missing or non-finite samples "
                        f"in the tracked frames")
    return ch + np.concatenate([spec.force_n, spec.moment_n_m])[None, :]


def _rotation_jacobian(system, q, body) -> np.ndarray:
    """(3, n) W with omega = W qdot (angular velocity of ``body`` in the seat frame): for Euler
    parameters e (Exudyn's, scalar first) omega = 2 G(e) edot, G = [-e_v, e0 I + [e_v]x]; computed
    from the rotation matrix's derivatives, omega^ = dR/dt R^T, so it holds whatever the parametrisation
    of the quaternion."""
    W = np.zeros((3, system.n))
    if body == "base":
        return W
    idx = system.ltg[body]
    c = system.ref[body] + q[idx]
    R, dR = quat_to_matrix_derivatives(c[3:7])      # dR[j] = dR/de_j
    for j in range(4):
        S = dR[j] @ R.T
        W[:, idx[3 + j]] = [S[2, 1], S[0, 2], S[1, 0]]
    return W


def load_generalized_force(system, q, load: HandLoad) -> np.ndarray:
    """Generalised force of ``load`` at q: J_p^T F + W^T M (J_p: the load point's Jacobian, W the
    body's angular-velocity Jacobian)."""
    J = _point_jacobian(system, q, load.body, load.point)
    W = _rotation_jacobian(system, q, load.body)
    return J.T @ load.force_n + W.T @ load.moment_n_m


def chain_along(case, model, t, Q, *, objectives=None, reflex=None, progress=None,
                load_series=None) -> MarkerChain:
    """Inverse dynamics of the free arm (gravity, passive muscle forces; the case's
    ``recording.hand_load`` when given, :func:`hand_load`) along the IK motion Q(t), then the activations of every objective in ``objectives``
    (default: the case's) and every TLAM variant (:func:`pilotsim.stages.emg.activation_variants`).
    A frame whose torques the muscles cannot produce is NaN in that variant (counted in ``failed``).
    ``reflex`` (default: the case's ``recording.reflex``): also every variant with the reflex term
    added, label '<label>+reflex' (:func:`pilotsim.stages.emg.reflex_along`); the term is in
    ``info['reflex']``. With the case's ``gain_schedule`` the TLAM and reflex parts are scaled by
    K(tau(t)) of the grip-point path (:mod:`pilotsim.stages.gain_schedule`; ``info['gain_schedule']``,
    the baselines a0 in ``info['baseline']``). ``load_series``: (T, 6) seat-frame [F, M] per frame
    (:func:`hand_load_series`, a hand load with analog channels) instead of the constant load."""
    from pilotsim.stages.emg import activation_variants
    from pilotsim.stages.inverse import (_free_arm, activation_matrix, reserve_bodies, reserve_matrix,
                                         solve_activations, tlam, torque_map)

    spec = case.spec.activation
    objectives = list(objectives or [spec.objective])
    variants = activation_variants(case)
    s = _free_arm(model, reserve_bodies(model, spec))
    s.set_reflex(0.0, 0.0)
    t = np.asarray(t, float)
    Q = np.asarray(Q, float)
    Qd, Qdd = _tangent_kinematics(s, t, Q)
    nm = len(model.muscles)
    labels = [o + v for o in objectives for v in variants]
    act = {lb: np.full((len(t), nm), np.nan) for lb in labels}
    failed = {lb: 0 for lb in labels}
    a_prev = {o: None for o in objectives}
    base = {o: np.full((len(t), nm), np.nan) for o in objectives}      # a0 of each objective
    from pilotsim.stages.gain_schedule import apply_gain, gain_along, require_grip

    require_grip(case, model.grip_body)      # before any frame: the schedule needs the hand path
    load = hand_load(case, model)
    torq, cres = [], []
    for k, q in enumerate(Q):
        qd, qdd = Qd[k], Qdd[k]
        M = s.mass_matrix(q)
        tm = torque_map(s, q)
        A, f0, _ = activation_matrix(s, q, qd, tm)
        load_k = load if load is None or load_series is None else \
            HandLoad(load.body, load.point, load_series[k, :3], load_series[k, 3:])   # this frame's channels
        f_ext = load_generalized_force(s, q, load_k) if load_k is not None else 0.0
        c_req = tm.T @ (M @ qdd - f0 - f_ext)
        A_res = reserve_matrix(s, q, tm)
        torq.append(c_req)
        cres.append(float(np.abs(s.C(q) @ qd).max()))
        for o in objectives:
            so = spec.model_copy(update={"objective": o})
            try:
                x, _ = solve_activations(A, c_req, model, so, a_prev[o], A_res=A_res,
                                         stage=f"activation at t = {t[k]:.3f} s")
            except SolveError:
                for v in variants:
                    failed[o + v] += 1
                a_prev[o] = None
                continue
            a0 = x[:nm]
            a_prev[o] = a0
            base[o][k] = a0
            for v, sv in variants.items():
                a, *_ = tlam(A, a0, model, sv.model_copy(update={"objective": o}))
                act[o + v][k] = a
        if progress:
            progress(k)
    from pilotsim.stages.tau import time_to_closure

    grip = np.array([s.point(q, model.grip_body, model.grip_point) for q in Q]) if model.grip_body else None
    tau = time_to_closure(t, grip, where="grip-point path") if grip is not None else None
    sched = gain_along(case.spec.gain_schedule, tau) if case.spec.gain_schedule is not None else None
    n_clip = 0
    unscheduled = dict(act)
    if sched is not None:          # a = a0 + K (a_tlam - a0) (pilotsim.stages.gain_schedule)
        for o in objectives:
            for v in variants:
                act[o + v], n = apply_gain(base[o], unscheduled[o + v], sched.gain)
                n_clip += n
    use_reflex = case.spec.recording.reflex if (reflex is None and case.spec.recording) else bool(reflex)
    rx = None
    if use_reflex:
        L = np.array([s.muscle_lengths(q) for q in Q])
        from pilotsim.stages.emg import REFLEX_SUFFIX, reflex_along

        rx = reflex_along(case, model, t, L)
        if any(lb.endswith(REFLEX_SUFFIX) for lb in act):
            raise CaseError(f"{case.path}: recording.tlam_variants: a variant named 'reflex' collides with the "
                            f"reflex variants' label '{REFLEX_SUFFIX}': rename it")
        for o in objectives:
            for v in variants:
                lb = o + v
                if sched is None:
                    act[lb + REFLEX_SUFFIX] = np.clip(act[lb] + rx.term, 0.0, 1.0)
                else:      # a = a0 + K (a_tlam - a0 + a_r)
                    act[lb + REFLEX_SUFFIX], n = apply_gain(base[o], unscheduled[lb], sched.gain, rx.term)
                    n_clip += n
                failed[lb + REFLEX_SUFFIX] = failed[lb]
    s.close_solver()
    return MarkerChain(t, Qd, Qdd, np.array(torq), act, failed, list(model.muscle_names), list(model.angle_names),
                       np.array(cres), {"objectives": objectives, "variants": list(variants), "tau": tau,
                                        "grip_path": grip, "reflex": rx, "baseline": base,
                                        "gain_schedule": sched, "gain_clipped": n_clip,
                                        "hand_load": load, "hand_load_series": load_series})


def compare_with_emg(case, model, chain: MarkerChain, rec, *, where: str):
    """Per mapped EMG channel (``recording.emg``), the F0-weighted activation of its muscles of
    every chain variant against the envelope on the chain's times: a list of
    :class:`pilotsim.stages.emg.Tracking` (one per variant, lever_angle empty)."""
    from pilotsim.stages.emg import Tracking, compare, mapped_envelopes

    spec = case.spec.recording
    unknown = sorted({m for ms in spec.emg.values() for m in ms} - set(model.muscle_names))
    if unknown:
        raise CaseError(f"{case.path}: recording.emg: unknown muscle '{unknown[0]}' (model muscles: "
                        f"{', '.join(model.muscle_names[:8])}, ...)")
    env, norm = mapped_envelopes(case, rec, chain.t, where=where)
    F0 = np.array([m.F0 for m in model.muscles])
    runs = []
    for lb, A in chain.activation.items():
        act, agr = {}, {}
        for ch, muscles in spec.emg.items():
            idx = [model.muscle_names.index(m) for m in muscles]
            act[ch] = A[:, idx] @ F0[idx] / F0[idx].sum()
            agr[ch] = compare(chain.t, act[ch], env[ch], absolute=norm == "mvc")
        runs.append(Tracking(chain.t, np.zeros(0), act, env, agr, lb, {"source": where,
                                                                      "failed_frames": chain.failed[lb]}, norm))
    return runs
