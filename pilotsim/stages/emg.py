"""EMG processing, model activation vs EMG, and 1-D SPM regression of EMG on a workload score.

Processing (:func:`envelope`), each step a documented parameter (:class:`EmgProcessing`):

1. DC removal (the mean of the channel);
2. band-pass ``band_hz`` (default 20-450 Hz), Butterworth of order ``order`` run forwards and
   backwards (zero phase, scipy ``sosfiltfilt``). The 20 Hz corner is the high-pass De Luca et
   al. recommend against movement artefacts and baseline noise (De Luca CJ, Gilmore LD,
   Kuznetsov M, Roy SH (2010) J Biomech 43(8):1573-1579); the upper edge keeps the surface-EMG
   band below 500 Hz (SENIAM: Hermens HJ, Freriks B, Disselhorst-Klug C, Rau G (2000)
   J Electromyogr Kinesiol 10(5):361-374);
3. full-wave rectification;
4. linear envelope: low-pass ``envelope_hz`` (default 6 Hz, zero phase), a value inside the
   3-10 Hz range used for linear envelopes of movement EMG (Winter DA, Biomechanics and Motor
   Control of Human Movement, Wiley); UNVERIFIED as a recommendation for this task: a parameter;
5. normalisation: by an MVC value (``mvc``) or by the trial's peak envelope (``peak``); a case's
   ``recording.mvc`` trial gives each channel's MVC value as the peak of its envelope in that
   trial (:func:`mapped_envelopes`);
6. resampling to the model's time base by linear interpolation.

The sampling rate must exceed twice the upper band edge (else :class:`DataError`).

Model vs EMG (:func:`compare`): Pearson correlation, RMS difference of the normalised curves, the
lag of the cross-correlation maximum (within ``max_lag_s``), and onset/offset times where each
curve first/last exceeds ``threshold`` of its own peak (a fraction-of-peak rule, a documented
choice: baseline-based onset rules need a rest period the trials may not have).

Workload statistics (:func:`spm_regression`): time-normalised curves of a set of trials (101
points, 0-100 % of the window) regressed on per-trial scores by spm1d's 1-D SPM regression
(Pataky TC (2012) Comput Methods Biomech Biomed Engin 15(3):295-301; random field theory
inference), the supra-threshold clusters with their p values, and a linear regression of the
mean EMG in each cluster on the score (scipy ``linregress``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pilotsim.errors import CaseError, DataError


@dataclass(frozen=True)
class EmgProcessing:
    band_hz: tuple = (20.0, 450.0)
    order: int = 4
    envelope_hz: float = 6.0
    normalise: str = "peak"          # 'peak' or 'mvc'
    mvc: float | None = None          # volts, with normalise='mvc'


def envelope(signal, rate_hz: float, p: EmgProcessing = EmgProcessing(), *, where: str = "EMG") -> np.ndarray:
    """Linear envelope of one raw EMG channel (steps 1-5 of the module docstring)."""
    from scipy.signal import butter, sosfiltfilt

    x = np.asarray(signal, float)
    lo, hi = float(p.band_hz[0]), float(p.band_hz[1])
    if not (0.0 < lo < hi):
        raise DataError(f"{where}: band_hz: expected 0 < low < high, got {list(p.band_hz)}")
    if rate_hz <= 2.0 * hi:
        raise DataError(f"{where}: sampling rate {rate_hz:g} Hz is not above twice the band-pass upper edge "
                        f"{hi:g} Hz; lower band_hz[1] below {rate_hz / 2:g} Hz")
    if not 0.0 < p.envelope_hz < rate_hz / 2:
        raise DataError(f"{where}: envelope_hz: expected 0 < f < {rate_hz / 2:g} Hz, got {p.envelope_hz}")
    finite = np.isfinite(x)
    if finite.sum() < 3 * (p.order + 1) * 4:
        raise DataError(f"{where}: too few finite samples ({int(finite.sum())}) to filter")
    if not finite.all():   # gaps: linear interpolation before filtering
        idx = np.arange(len(x))
        x = np.interp(idx, idx[finite], x[finite])
    x = x - x.mean()
    bp = butter(p.order, [lo, hi], btype="bandpass", fs=rate_hz, output="sos")
    x = np.abs(sosfiltfilt(bp, x))
    lp = butter(p.order, p.envelope_hz, btype="lowpass", fs=rate_hz, output="sos")
    e = np.maximum(sosfiltfilt(lp, x), 0.0)
    if p.normalise == "mvc":
        if not p.mvc or p.mvc <= 0:
            raise DataError(f"{where}: normalise: mvc needs a positive 'mvc' value (V)")
        return e / p.mvc
    if p.normalise != "peak":
        raise DataError(f"{where}: normalise: expected 'peak' or 'mvc', got {p.normalise!r}")
    peak = float(e.max())
    if peak <= 0:
        raise DataError(f"{where}: the envelope is zero everywhere (a flat channel?)")
    return e / peak


def resample(t_src, y, t_new) -> np.ndarray:
    """Linear interpolation onto ``t_new`` (inside the source's time range only)."""
    t_src, t_new = np.asarray(t_src, float), np.asarray(t_new, float)
    if t_new.min() < t_src[0] - 1e-12 or t_new.max() > t_src[-1] + 1e-12:
        raise DataError(f"resample: target times {t_new.min():g}-{t_new.max():g} s outside the recording "
                        f"{t_src[0]:g}-{t_src[-1]:g} s")
    return np.interp(t_new, t_src, np.asarray(y, float))


def _on_off(t, y, threshold):
    above = np.nonzero(y >= threshold * y.max())[0]
    return (float(t[above[0]]), float(t[above[-1]])) if above.size else (float("nan"), float("nan"))


@dataclass
class Agreement:
    r: float                 # Pearson correlation
    rms: float               # RMS of (model - emg), both normalised to their peak
    lag_s: float             # lag of the cross-correlation maximum (> 0: EMG leads the model)
    onset_s: tuple           # (model, emg)
    offset_s: tuple          # (model, emg)


def compare(t, model, emg, *, max_lag_s: float = 0.2, threshold: float = 0.2,
            absolute: bool = False) -> Agreement:
    """Agreement of a model activation and an EMG envelope on one time base ``t``. The RMS
    difference is of the curves normalised to their own peaks, or, with ``absolute`` (an
    MVC-normalised envelope against the activation, both in units of maximal activation), of the
    curves as given. Frames where either curve is NaN (e.g. a failed activation solve) are left out."""
    t = np.asarray(t, float)
    a, e = np.asarray(model, float), np.asarray(emg, float)
    if a.shape != t.shape or e.shape != t.shape:
        raise DataError(f"compare: model ({a.shape}) and EMG ({e.shape}) must be sampled at the {t.shape} times")
    ok = np.isfinite(a) & np.isfinite(e)
    if ok.sum() < 3:
        nan = float("nan")
        return Agreement(nan, nan, nan, (nan, nan), (nan, nan))
    t, a, e = t[ok], a[ok], e[ok]
    if absolute:
        an, en = a, e
    else:
        an = a / a.max() if a.max() > 0 else a
        en = e / e.max() if e.max() > 0 else e
    r = float(np.corrcoef(an, en)[0, 1]) if an.std() > 0 and en.std() > 0 else float("nan")
    dt = float(np.mean(np.diff(t)))
    k = max(1, int(round(max_lag_s / dt)))
    x, y = an - an.mean(), en - en.mean()
    lags = np.arange(-k, k + 1)
    cc = [np.sum(x[max(0, -l):len(x) - max(0, l)] * y[max(0, l):len(y) - max(0, -l)]) for l in lags]
    lag = -float(lags[int(np.argmax(cc))]) * dt
    on_m, off_m = _on_off(t, an, threshold)
    on_e, off_e = _on_off(t, en, threshold)
    return Agreement(r, float(np.sqrt(np.mean((an - en) ** 2))), lag, (on_m, on_e), (off_m, off_e))


def check_mapped_channels(case, rec, *, where: str) -> None:
    """Before any computation: every mapped EMG channel is in ``rec`` and its sampling rate is above
    twice the band-pass upper edge (DataError naming the file and the channel)."""
    spec = case.spec.recording
    hi = float(spec.processing.band_hz[1])

    def check(r, labels, w):
        for lab in labels:
            r.channel(lab)                                # DataError naming the file and the channel
            if r.analog_rate_hz <= 2.0 * hi:
                raise DataError(f"{w}: channel {lab}: sampling rate {r.analog_rate_hz:g} Hz is not above twice "
                                f"the band-pass upper edge {hi:g} Hz; lower recording.processing.band_hz[1] "
                                f"below {r.analog_rate_hz / 2:g} Hz")

    check(rec, list(spec.emg), where)
    if spec.mvc is not None:
        rm, fm = _mvc_recording(case)
        check(rm, [spec.mvc.channels.get(ch, ch) for ch in spec.emg], fm)


def _mvc_recording(case):
    from pathlib import Path

    from pilotsim.errors import CaseError
    from pilotsim.io.recording import read_recording

    spec = case.spec.recording
    unknown = sorted(set(spec.mvc.channels) - set(spec.emg))
    if unknown:
        raise CaseError(f"{case.path}: recording.mvc.channels: '{unknown[0]}' is not a mapped EMG channel "
                        f"(recording.emg: {', '.join(spec.emg)})")
    fm = spec.mvc.file if Path(spec.mvc.file).is_absolute() else str(case.path.parent / spec.mvc.file)
    return read_recording(fm), fm


def mapped_envelopes(case, rec, t, *, where: str) -> tuple[dict, str]:
    """Envelopes of the case's mapped EMG channels (``recording.emg``) of recording ``rec`` on the
    times ``t`` and the normalisation used: 'mvc' (each divided by the peak of its envelope in the
    ``recording.mvc`` trial, same processing) or 'peak' (each by its own peak on ``t``).
    Every channel (and its MVC channel) is checked before any is filtered."""
    from pilotsim.errors import CaseError

    spec = case.spec.recording
    check_mapped_channels(case, rec, where=where)
    proc = EmgProcessing(band_hz=tuple(spec.processing.band_hz), order=spec.processing.order,
                         envelope_hz=spec.processing.envelope_hz, normalise="mvc", mvc=1.0)
    mvc = {}
    if spec.mvc is not None:
        rm, fm = _mvc_recording(case)
        labels = {ch: spec.mvc.channels.get(ch, ch) for ch in spec.emg}
        tm = rm.analog_times
        keep = np.ones(len(tm), bool)
        if spec.mvc.window_s is not None:
            t0, t1 = spec.mvc.window_s
            if not (tm[0] - 1e-9 <= t0 < t1 <= tm[-1] + 1e-9):
                raise CaseError(f"{case.path}: recording.mvc.window_s: {[t0, t1]} is outside the MVC trial "
                                f"{tm[0]:g}-{tm[-1]:g} s of {fm}")
            keep = (tm >= t0 - 1e-9) & (tm <= t1 + 1e-9)
        for ch, lab in labels.items():
            e = envelope(rm.channel(lab), rm.analog_rate_hz, proc, where=f"{fm}: channel {lab}")
            peak = float(e[keep].max())
            if not peak > 0:
                raise DataError(f"{fm}: channel {lab}: the MVC envelope is zero (a flat channel?)")
            mvc[ch] = peak
    out = {}
    for ch in spec.emg:
        e = resample(rec.analog_times, envelope(rec.channel(ch), rec.analog_rate_hz, proc,
                                                where=f"{where}: channel {ch}"), t)
        if spec.mvc is not None:
            out[ch] = e / mvc[ch]
        else:
            if not e.max() > 0:
                raise DataError(f"{where}: channel {ch}: the envelope is zero everywhere (a flat channel?)")
            out[ch] = e / e.max()
    return out, ("mvc" if spec.mvc is not None else "peak")


def activation_variants(case) -> dict:
    """{label: ActivationSpec}: the case's activation, and one per ``recording.tlam_variants``
    entry (its tlam_level and tlam_weights); labels '' and '+<variant>'."""
    act = case.spec.activation
    out = {"": act}
    for name, v in (case.spec.recording.tlam_variants if case.spec.recording else {}).items():
        out[f"+{name}"] = act.model_copy(update={"tlam_level": v.tlam_level, "tlam_weights": dict(v.tlam_weights)})
    return out


def time_normalise(t, y, n: int = 101, window=None) -> np.ndarray:
    """``y(t)`` on ``n`` points from 0 to 100 % of ``window`` (default: the whole of ``t``)."""
    t = np.asarray(t, float)
    t0, t1 = (float(t[0]), float(t[-1])) if window is None else (float(window[0]), float(window[1]))
    if not (t[0] - 1e-12 <= t0 < t1 <= t[-1] + 1e-12):
        raise DataError(f"time_normalise: window {t0:g}-{t1:g} s outside the trial {t[0]:g}-{t[-1]:g} s")
    return np.interp(np.linspace(t0, t1, n), t, np.asarray(y, float))


@dataclass
class Cluster:
    start_pct: float
    end_pct: float
    p: float
    slope: float = float("nan")      # of the cluster-mean EMG on the score (per score unit)
    r: float = float("nan")
    p_linear: float = float("nan")


@dataclass
class SpmRegression:
    z: np.ndarray            # SPM{t} over 0-100 %
    zstar: float             # critical threshold at alpha
    alpha: float
    fwhm: float
    df: tuple
    clusters: list = field(default_factory=list)
    beta: np.ndarray | None = None   # regression slope of the curves on the score, per node


def spm_regression(curves, scores, *, alpha: float = 0.05, two_tailed: bool = True,
                   where: str = "trials") -> SpmRegression:
    """1-D SPM linear regression of ``curves`` (J trials x Q nodes) on ``scores`` (J) by spm1d,
    with a linear regression of each cluster's mean on the score."""
    import warnings

    import spm1d
    from scipy.stats import linregress

    Y = np.asarray(curves, float)
    x = np.asarray(scores, float)
    if Y.ndim != 2 or Y.shape[0] != x.shape[0]:
        raise DataError(f"{where}: expected one score per trial curve, got {Y.shape[0] if Y.ndim == 2 else '?'} "
                        f"curves and {x.shape[0]} scores")
    if Y.shape[0] < 4:
        raise DataError(f"{where}: a regression needs at least 4 trials, got {Y.shape[0]}")
    if not np.isfinite(Y).all() or not np.isfinite(x).all():
        raise DataError(f"{where}: curves and scores must be finite (missing score or sample?)")
    if np.ptp(x) == 0:
        raise DataError(f"{where}: all scores are equal: nothing to regress on")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t = spm1d.stats.regress(Y, x)
        ti = t.inference(alpha=alpha, two_tailed=two_tailed)
    q = Y.shape[1]
    out = SpmRegression(np.asarray(t.z, float), float(ti.zstar), alpha, float(t.fwhm), tuple(float(d) for d in t.df),
                        beta=np.asarray(t.beta[1] if np.ndim(t.beta) == 2 else t.beta, float))
    for c in ti.clusters:
        a, b = (float(v) for v in c.endpoints)
        cl = Cluster(100.0 * a / (q - 1), 100.0 * b / (q - 1), float(c.P))
        i0, i1 = int(np.floor(a)), int(np.ceil(b))
        m = Y[:, i0:i1 + 1].mean(axis=1)
        lr = linregress(x, m)
        cl.slope, cl.r, cl.p_linear = float(lr.slope), float(lr.rvalue), float(lr.pvalue)
        out.clusters.append(cl)
    return out


# ---------------------------------------------------------------------------- model on a recording
@dataclass
class Tracking:
    """The inverse chain along a recorded collective motion and its EMG comparison."""

    t: np.ndarray                      # model time base [s]
    lever_angle: np.ndarray            # (T,) rad
    activation: dict                   # channel -> F0-weighted activation of its muscles (T,)
    envelope: dict                     # channel -> EMG envelope on t (T,), normalised to its peak
    agreement: dict                    # channel -> Agreement
    objective: str = ""
    info: dict = field(default_factory=dict)
    normalisation: str = "peak"        # of the envelopes: 'peak' (own peak) or 'mvc'
    tau: object = None                 # pilotsim.stages.tau.Tau of the lever motion


def _lever_signal(case, rec, model):
    """Lever angle [rad] over the recording's analog time base from ``recording.lever``."""
    spec = case.spec.recording.lever
    if spec is None:
        raise DataError(f"{case.path}: recording.lever: not given (the collective's position channel is "
                        f"needed to run the chain on a recorded collective task)")
    raw = rec.channel(spec.channel)
    v = spec.scale * raw + spec.offset
    inc = model.inceptor
    if inc is None or inc.kind != "collective":
        raise DataError(f"{case.path}: recording.lever: the case needs a collective inceptor")
    if spec.unit == "pct":
        lo, hi = inc.travel[0]
        if np.nanmin(v) < -1e-9 or np.nanmax(v) > 100 + 1e-9:
            raise DataError(f"{case.path}: recording.lever: channel '{spec.channel}' gives {np.nanmin(v):.3g}-"
                            f"{np.nanmax(v):.3g} %, outside 0-100 % of the travel (check scale/offset)")
        return lo + (hi - lo) * v / 100.0
    return np.radians(v) if spec.unit == "deg" else v


def track_collective(case, *, objective: str | None = None, tlam_variant: str | None = None,
                     progress=None) -> Tracking:
    """Run the case's inverse chain along the recorded lever motion of ``case.spec.recording``
    (resampled to ``rate_hz`` inside ``window_s``) and compare each mapped EMG channel with the
    F0-weighted activation of its muscles (:func:`compare`). ``objective`` overrides the case's
    activation objective (min_norm, min_total_activation, metabolic, min_force); ``tlam_variant``
    names a ``recording.tlam_variants`` entry whose TLAM level and weights replace the case's.
    The result carries tau(t) of the lever motion (:mod:`pilotsim.stages.tau`)."""
    from pilotsim.errors import CaseError
    from pilotsim.io.recording import read_recording
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.inverse import run_inverse

    spec = case.spec.recording
    if spec is None:
        raise CaseError(f"{case.path}: recording: the case has no recording section")
    if spec.hand_load is not None:
        raise CaseError(f"{case.path}: recording.hand_load: applies to the marker-driven chain (track --chain); "
                        f"on a recorded collective task the hand holds the lever, whose load the chain models")
    label = ""
    if tlam_variant is not None:
        variants = activation_variants(case)
        if f"+{tlam_variant}" not in variants:
            raise CaseError(f"{case.path}: recording.tlam_variants: no variant '{tlam_variant}' "
                            f"(variants: {', '.join(v[1:] for v in variants if v) or 'none'})")
        label = f"+{tlam_variant}"
        case = type(case)(spec=case.spec.model_copy(update={"activation": variants[label]}), path=case.path,
                          resolved_text=case.resolved_text)
    if objective is not None:
        act = case.spec.activation.model_copy(update={"objective": objective})
        case = type(case)(spec=case.spec.model_copy(update={"activation": act}), path=case.path,
                          resolved_text=case.resolved_text)
    from pathlib import Path

    from pilotsim.stages.tau import time_to_closure

    f = spec.file if Path(spec.file).is_absolute() else str(case.path.parent / spec.file)
    rec = read_recording(f)
    model = model_at(case, None)
    unknown = sorted({m for ms in spec.emg.values() for m in ms} - set(model.muscle_names))
    if unknown:
        raise CaseError(f"{case.path}: recording.emg: unknown muscle '{unknown[0]}' (model muscles: "
                        f"{', '.join(model.muscle_names[:8])}, ...)")
    ta = rec.analog_times
    t0, t1 = (ta[0], ta[-1]) if spec.window_s is None else spec.window_s
    if not (ta[0] - 1e-9 <= t0 < t1 <= ta[-1] + 1e-9):
        raise CaseError(f"{case.path}: recording.window_s: {[t0, t1]} is outside the recording "
                        f"{ta[0]:g}-{ta[-1]:g} s")
    t = np.arange(t0, t1 + 0.5 / spec.rate_hz, 1.0 / spec.rate_hz)
    t = t[t <= t1 + 1e-12]
    lever = resample(ta, _lever_signal(case, rec, model), t)
    env, norm = mapped_envelopes(case, rec, t, where=f)
    res = run_inverse(case, model, lever[:, None], t, progress=progress)
    tau = time_to_closure(t, lever, where=f"{f}: lever")
    A, sched, n_clip = res.activation, None, 0
    if case.spec.gain_schedule is not None:     # a = a0 + K(tau) (a_tlam - a0) (pilotsim.stages.gain_schedule)
        from pilotsim.stages.gain_schedule import apply_gain, gain_along

        sched = gain_along(case.spec.gain_schedule, tau)
        A, n_clip = apply_gain(res.activation_a0, res.activation, sched.gain)
    F0 = np.array([m.F0 for m in model.muscles])
    act, agr = {}, {}
    for ch, muscles in spec.emg.items():
        idx = [model.muscle_names.index(m) for m in muscles]
        act[ch] = A[:, idx] @ F0[idx] / F0[idx].sum()
        agr[ch] = compare(t, act[ch], env[ch], absolute=norm == "mvc")
    return Tracking(t, lever, act, env, agr, case.spec.activation.objective + label,
                    {"source": f, "max_constraint_residual_m": float(res.constraint_residual.max()),
                     "max_torque_residual_n_m": float(res.torque_residual.max()),
                     "chain": (model, A, res.muscle_length), "baseline": res.activation_a0,
                     "unscheduled": res.activation, "gain_schedule": sched, "gain_clipped": n_clip},
                    norm, tau)


#: label suffix of the activation variants with the reflex term
REFLEX_SUFFIX = "+reflex"


@dataclass
class ReflexAlong:
    """The reflex term along a motion (rows = frames; :func:`reflex_along`)."""

    term: np.ndarray          # (T, nm) unclipped a_r
    lengths: np.ndarray       # (T, nm) musculotendon lengths [m]
    l_ref: np.ndarray         # (nm,) reference lengths [m] (posture at t_ref)
    t_ref: float              # s
    kp: np.ndarray            # (nm,) per-muscle gains (reflex.kp x scale)
    kd: np.ndarray
    delay_s: np.ndarray       # (nm,)


def reflex_along(case, model, t, lengths) -> ReflexAlong:
    """The case's reflex law along a sampled motion, the law of the direct runs
    (:func:`pilotsim.stages.direct.reflex_term`, the muscle user function of the backend; docs/methods.md
    3): a_r,i = kp_i (l_i(t - tau_i) - l_ref,i) / L0_i + kd_i ldot_i(t - tau_i) / V0_i, with
    kp_i = reflex.kp x scale_kp,i, kd_i = reflex.kd x scale_kd,i (``reflex.scale``), tau_i from
    ``reflex.delay_s`` / ``delays_s`` (before the first frame: the first frame's values, as a direct
    run's initial state), ldot by central differences of the sampled lengths, and l_ref the lengths
    at ``recording.reflex_reference_s`` (linear interpolation between frames; default the first
    frame). The start transient of direct runs (transient_kd) belongs to their gravity ramp and is
    not applied. The applied activation is clip(a_base + a_r, 0, 1). A modelling choice to keep in
    mind: the reflex of the direct runs regulates a fixed posture; along a voluntary motion its
    reference would be the intended trajectory, which a recording does not give, so a fixed
    reference posture makes a_r the stretch reflex of the lengthening relative to that posture."""
    from pilotsim.stages.direct import reflex_term
    from pilotsim.stages.equilibrium import reflex_delay, reflex_delays

    r = case.spec.reflex
    where = f"{case.path}: recording.reflex"
    if not r.enabled:
        raise CaseError(f"{where}: the case's reflex is disabled (reflex.enabled: false): no reflex gains "
                        f"to apply along the motion")
    t = np.asarray(t, float)
    L = np.asarray(lengths, float)
    t_ref = case.spec.recording.reflex_reference_s
    t_ref = float(t[0]) if t_ref is None else float(t_ref)
    if not t[0] - 1e-9 <= t_ref <= t[-1] + 1e-9:
        raise CaseError(f"{case.path}: recording.reflex_reference_s: {t_ref:g} s is outside the motion "
                        f"{t[0]:g}-{t[-1]:g} s")
    l_ref = np.array([np.interp(t_ref, t, L[:, i]) for i in range(L.shape[1])])
    sc = np.array([getattr(m, "reflex_scale", (1.0, 1.0)) for m in model.muscles], float).reshape(-1, 2)
    kp, kd = r.kp * sc[:, 0], r.kd * sc[:, 1]
    d = reflex_delays(case, model)
    delays = np.full(L.shape[1], reflex_delay(case)) if d is None else np.asarray(d, float)
    L0 = np.array([m.L0 for m in model.muscles])
    V0 = np.array([m.V0 for m in model.muscles])
    term = reflex_term(t, L, l_ref, L0, V0, kp=kp, kd=kd, delay_s=delays)
    return ReflexAlong(term, L, l_ref, t_ref, kp, kd, delays)



def reflex_tracking(case, tr: Tracking) -> Tracking:
    """The run ``tr`` of :func:`track_collective` with the case's reflex term along its motion
    (:func:`reflex_along` on the chain's muscle lengths): activation clip(a + a_r, 0, 1), label
    '<label>+reflex', compared with the same envelopes; ``info['reflex']`` holds the term."""
    model, A, L = tr.info["chain"]
    rx = reflex_along(case, model, tr.t, L)
    sched = tr.info.get("gain_schedule")
    n_clip = 0
    if sched is None:
        A = np.clip(A + rx.term, 0.0, 1.0)
    else:          # a = a0 + K(tau) (a_tlam - a0 + a_r)
        from pilotsim.stages.gain_schedule import apply_gain

        A, n_clip = apply_gain(tr.info["baseline"], tr.info["unscheduled"], sched.gain, rx.term)
    F0 = np.array([m.F0 for m in model.muscles])
    act, agr = {}, {}
    for ch, muscles in case.spec.recording.emg.items():
        idx = [model.muscle_names.index(m) for m in muscles]
        act[ch] = A[:, idx] @ F0[idx] / F0[idx].sum()
        agr[ch] = compare(tr.t, act[ch], tr.envelope[ch], absolute=tr.normalisation == "mvc")
    info = {**tr.info, "reflex": rx, "chain": (model, A, L), "gain_clipped": n_clip}
    return Tracking(tr.t, tr.lever_angle, act, tr.envelope, agr, tr.objective + REFLEX_SUFFIX, info,
                    tr.normalisation, tr.tau)
