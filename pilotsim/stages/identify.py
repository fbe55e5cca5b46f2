"""Identification of frequency responses from time histories (numpy/scipy only).

- :func:`harmonic_fit` / :func:`transient_check`: one sine excitation, steady-state amplitude
  and phase by linear least squares (docs/methods.md 5: sine runs at 1..8 Hz);
- :func:`design_multisine`: periodic random-phase multisine over a band (docs/methods.md 9: the RPC
  test bed's pseudo-random excitation in [1, 7.5] Hz, RMS 1 m/s^2 vertical);
- :func:`h1_estimate`: H1 = P_uy / P_uu with Welch averaging, and the coherence;
- :func:`fit_second_order`: H(s) = (b1 s + b0)/(s^2 + a1 s + a0) -> natural frequency and damping;
- :func:`identify_file`: the above on a CSV or HDF5 file of measured/simulated data.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy import optimize, signal

from pilotsim.errors import DataError, SolveError

#: transient_check thresholds: relative amplitude change and phase change between the two
#: halves of the window below which the response counts as settled (steady state).
SETTLED_AMPLITUDE_TOL = 0.02
SETTLED_PHASE_TOL_RAD = np.deg2rad(2.0)

#: ``basis`` of a frequency response: the power of (j w) it is multiplied by
BASIS_POWER = {"acceleration": 0, "velocity": 1, "displacement": 2}


def apply_basis(freq_hz, H, basis: str) -> np.ndarray:
    """Response per seat acceleration -> per seat ``basis`` (multiply by (j w)^k, k = 0, 1, 2)."""
    if basis not in BASIS_POWER:
        raise DataError(f"basis: expected one of {sorted(BASIS_POWER)}, got {basis!r}")
    jw = 2j * np.pi * np.asarray(freq_hz, dtype=float)
    return np.asarray(H, dtype=complex) * jw ** BASIS_POWER[basis]


# --------------------------------------------------------------------------- harmonic fit
class HarmonicFit(NamedTuple):
    amplitude: float  #: A (units of y)
    phase_rad: float  #: phi in y ~ c + A sin(w t + phi), t as given
    offset: float  #: c
    residual_rms: float  #: RMS of y - fit over the window


class TransientCheck(NamedTuple):
    rel_amplitude_change: float  #: |A2 - A1| / A2 (first vs second half of the window)
    phase_change_rad: float  #: phi2 - phi1 wrapped to (-pi, pi]
    settled: bool  #: both below SETTLED_AMPLITUDE_TOL and SETTLED_PHASE_TOL_RAD


def _window(t, y, t_start, freq_hz, what):
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape:
        raise DataError(f"{what}: t and y must be 1-D arrays of equal length, got {t.shape} and {y.shape}")
    if not freq_hz > 0:
        raise DataError(f"{what}: freq_hz must be > 0, got {freq_hz!r}")
    m = t >= t_start
    if m.sum() < 4 or t[m][-1] - t[m][0] < 1.0 / freq_hz:
        raise DataError(f"{what}: the window t >= {t_start} s must span at least one period "
                        f"({1.0 / freq_hz:.4g} s) with >= 4 samples; got {int(m.sum())} samples "
                        f"over {t[m][-1] - t[m][0] if m.any() else 0:.4g} s")
    return t[m], y[m]


def _harmonic_ls(t, y, freq_hz) -> HarmonicFit:
    w = 2 * np.pi * freq_hz
    X = np.column_stack([np.ones_like(t), np.sin(w * t), np.cos(w * t)])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    c, p, q = coef  # p = A cos(phi), q = A sin(phi)
    res = y - X @ coef
    return HarmonicFit(float(np.hypot(p, q)), float(np.arctan2(q, p)), float(c),
                       float(np.sqrt(np.mean(res**2))))


def harmonic_fit(t, y, freq_hz: float, t_start: float) -> HarmonicFit:
    """Least-squares fit y ~ c + A sin(w t + phi), w = 2 pi freq_hz, on samples t >= t_start.

    The phase is relative to t = 0 of the given time axis; the ratio of the output's and the
    input's fits gives the frequency response at ``freq_hz``.
    """
    tw, yw = _window(t, y, t_start, freq_hz, "harmonic_fit")
    return _harmonic_ls(tw, yw, freq_hz)


def transient_check(t, y, freq_hz: float, t_start: float, *,
                    amplitude_tol: float = SETTLED_AMPLITUDE_TOL,
                    phase_tol_rad: float = SETTLED_PHASE_TOL_RAD) -> TransientCheck:
    """Compare harmonic fits on the first and second halves of the window t >= t_start.

    ``settled`` is True when the relative amplitude change is <= ``amplitude_tol`` (2 %) and the
    phase change is <= ``phase_tol_rad`` (2 deg): the transient has died out.
    """
    tw, yw = _window(t, y, t_start, freq_hz, "transient_check")
    t_mid = 0.5 * (tw[0] + tw[-1])
    first, second = tw < t_mid, tw >= t_mid
    if tw[first][-1] - tw[0] < 1.0 / freq_hz or tw[-1] - tw[second][0] < 1.0 / freq_hz:
        raise DataError(f"transient_check: each half of the window t >= {t_start} s must span one "
                        f"period ({1.0 / freq_hz:.4g} s); the window is {tw[-1] - tw[0]:.4g} s")
    f1 = _harmonic_ls(tw[first], yw[first], freq_hz)
    f2 = _harmonic_ls(tw[second], yw[second], freq_hz)
    rel = abs(f2.amplitude - f1.amplitude) / max(f2.amplitude, np.finfo(float).tiny)
    dphi = float(np.angle(np.exp(1j * (f2.phase_rad - f1.phase_rad))))
    return TransientCheck(float(rel), dphi, bool(rel <= amplitude_tol and abs(dphi) <= phase_tol_rad))


# --------------------------------------------------------------------------- multisine
def design_multisine(band_hz=(1.0, 7.5), rms: float = 1.0, *, duration_s: float, dt_s: float,
                     seed: int = 0, df_hz: float | None = None):
    """Random-phase multisine, flat amplitude on a grid k*df_hz inside ``band_hz``.

    Parameters
    ----------
    band_hz : (f_lo, f_hi) [Hz]; f_hi below the Nyquist frequency 1/(2 dt_s).
    rms : RMS of the signal (units of the excitation, e.g. m/s^2).
    duration_s, dt_s : length and sample time [s]; duration_s/dt_s must be an integer N.
    seed : seed of the phases (numpy default_rng): the same seed gives the same signal.
    df_hz : grid spacing [Hz]; default 1/duration_s. duration_s*df_hz must be an integer so that
        the signal is periodic over ``duration_s`` (period 1/df_hz).

    Returns
    -------
    t : (N,) s;  u : (N,);  freqs : (K,) Hz, the excited frequencies.
    """
    f_lo, f_hi = (float(f) for f in band_hz)
    if not (dt_s > 0 and duration_s > 0):
        raise DataError(f"design_multisine: duration_s and dt_s must be > 0, got {duration_s!r}, {dt_s!r}")
    n = int(round(duration_s / dt_s))
    if abs(n * dt_s - duration_s) > 1e-9 * duration_s:
        raise DataError(f"design_multisine: duration_s/dt_s must be an integer, got {duration_s / dt_s!r}")
    df = 1.0 / duration_s if df_hz is None else float(df_hz)
    cycles = duration_s * df
    if df <= 0 or abs(cycles - round(cycles)) > 1e-6:
        raise DataError(f"design_multisine: duration_s*df_hz must be a positive integer (periodic "
                        f"signal), got {cycles!r}")
    if not (0 <= f_lo < f_hi < 0.5 / dt_s):
        raise DataError(f"design_multisine: band_hz must satisfy 0 <= f_lo < f_hi < Nyquist "
                        f"{0.5 / dt_s:g} Hz, got {band_hz!r}")
    k = np.arange(int(np.ceil(f_lo / df - 1e-9)), int(np.floor(f_hi / df + 1e-9)) + 1)
    k = k[k > 0]
    if k.size == 0:
        raise DataError(f"design_multisine: no grid frequency k*{df:g} Hz inside band_hz {band_hz!r}")
    freqs = k * df
    phases = np.random.default_rng(seed).uniform(0.0, 2 * np.pi, size=k.size)
    t = np.arange(n) * dt_s
    u = np.cos(2 * np.pi * np.outer(t, freqs) + phases).sum(axis=1)
    u *= rms / np.sqrt(np.mean(u**2))
    return t, u, freqs


# --------------------------------------------------------------------------- H1 estimate
@dataclass(frozen=True)
class FRFEstimate:
    freq_hz: np.ndarray
    H: np.ndarray  #: complex, units of output / units of input
    coherence: np.ndarray  #: ordinary coherence, 0..1

    def __iter__(self):
        return iter((self.freq_hz, self.H, self.coherence))

    @property
    def mag_db(self) -> np.ndarray:
        return 20 * np.log10(np.abs(self.H))

    @property
    def phase_deg(self) -> np.ndarray:
        return np.rad2deg(np.unwrap(np.angle(self.H)))

    def mean_coherence(self) -> float:
        return float(np.mean(self.coherence)) if self.coherence.size else float("nan")

    def to_frd(self):
        """The estimate as a ``control.FrequencyResponseData`` (omega in rad/s)."""
        import control as ct

        return ct.frd(self.H, 2 * np.pi * self.freq_hz)


def _sample_rate(t, what: str, rtol: float = 1e-6) -> float:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 8:
        raise DataError(f"{what}: time must be a 1-D array of at least 8 samples, got shape {t.shape}")
    dt = np.diff(t)
    mean = (t[-1] - t[0]) / (t.size - 1)
    if not mean > 0 or np.max(np.abs(dt - mean)) > rtol * mean + 1e-12:
        raise DataError(f"{what}: time must be uniformly sampled (relative tolerance {rtol:g}); got steps "
                        f"from {dt.min():.6g} to {dt.max():.6g} s; resample the data first")
    return 1.0 / mean


def _band_mask(f, band, what):
    if band is None:
        return np.ones(f.shape, dtype=bool)
    lo, hi = (float(b) for b in band)
    if not lo < hi:
        raise DataError(f"{what}: band must be (f_lo, f_hi) with f_lo < f_hi [Hz], got {band!r}")
    m = (f >= lo) & (f <= hi)
    if not m.any():
        raise DataError(f"{what}: no frequency point inside band {band!r} Hz")
    return m


def h1_estimate(t, u, y, *, nperseg: int | None = None, band=None) -> FRFEstimate:
    """H1 frequency response estimate H = P_uy / P_uu (Welch, Hann window, 50 % overlap).

    Parameters
    ----------
    t : (N,) uniformly sampled time [s] (DataError otherwise).
    u, y : (N,) input and output.
    nperseg : segment length in samples; default N // 8 (15 averages). For a periodic multisine,
        a multiple of the period avoids leakage.
    band : (f_lo, f_hi) [Hz] to keep, or None for all frequencies.
    """
    fs = _sample_rate(t, "h1_estimate")
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if u.shape != np.shape(t) or y.shape != np.shape(t):
        raise DataError(f"h1_estimate: t, u, y must have equal lengths, got {np.shape(t)}, {u.shape}, {y.shape}")
    n = u.size
    nperseg = n // 8 if nperseg is None else int(nperseg)
    if not 8 <= nperseg <= n:
        raise DataError(f"h1_estimate: nperseg must be in [8, {n}], got {nperseg}")
    kw = dict(fs=fs, window="hann", nperseg=nperseg, noverlap=nperseg // 2, detrend="constant")
    f, puu = signal.welch(u, **kw)
    _, pyy = signal.welch(y, **kw)
    _, puy = signal.csd(u, y, **kw)  # conj(U) Y
    m = _band_mask(f, band, "h1_estimate") & (puu > 0)
    H = puy[m] / puu[m]
    den = puu[m] * pyy[m]
    coh = np.divide(np.abs(puy[m]) ** 2, den, out=np.zeros(den.shape), where=den > 0)
    return FRFEstimate(f[m], H, np.clip(coh.real, 0.0, 1.0))


# --------------------------------------------------------------------------- second-order fit
@dataclass(frozen=True)
class SecondOrderFit:
    """H(s) = (b1 s + b0) / (s^2 + a1 s + a0) (times a fixed known factor, if one was given)."""

    b1: float
    b0: float
    a1: float
    a0: float
    f_n_hz: float  #: sqrt(a0) / (2 pi)
    zeta: float  #: a1 / (2 sqrt(a0))
    rms_db_error: float  #: RMS of 20 log10|fit / data| over the fitted points

    def tf(self):
        """The fitted second-order part as a ``control.TransferFunction``."""
        import control as ct

        return ct.tf([self.b1, self.b0], [1.0, self.a1, self.a0])

    def freqresp(self, freq_hz) -> np.ndarray:
        s = 2j * np.pi * np.asarray(freq_hz, dtype=float)
        return (self.b1 * s + self.b0) / (s**2 + self.a1 * s + self.a0)


def _known_response(known, f):
    if known is None:
        return np.ones(f.shape, dtype=complex)
    if callable(known):  # control LTI objects are callable on s
        return np.asarray(known(2j * np.pi * f), dtype=complex).reshape(f.shape)
    k = np.asarray(known, dtype=complex)
    if k.shape != f.shape:
        raise DataError(f"fit_second_order: known factor must be an LTI, a callable of s, or an array "
                        f"like freq_hz {f.shape}, got shape {k.shape}")
    return k


def fit_second_order(freq_hz, H, *, weights=None, band=None, known=None) -> SecondOrderFit:
    """Fit H(jw) ~ K(jw) (b1 s + b0)/(s^2 + a1 s + a0) at s = j 2 pi freq_hz.

    Levy's linearised least squares (H/K)(s^2 + a1 s + a0) = b1 s + b0 gives the start; it is
    refined by nonlinear least squares (scipy.optimize.least_squares) on the complex log error
    log(fit/H) = ln|fit/H| + j (phase error), which weighs magnitude (in dB) and phase evenly
    over the band whatever the level of H.

    Parameters
    ----------
    freq_hz, H : frequencies [Hz] and complex response.
    weights : optional non-negative weights per point (e.g. the coherence).
    band : (f_lo, f_hi) [Hz] of the points used; default all.
    known : optional fixed known factor K: a control LTI (or callable of s) or a complex array
        on ``freq_hz``; default 1.
    """
    f = np.asarray(freq_hz, dtype=float)
    H = np.asarray(H, dtype=complex)
    if f.ndim != 1 or f.shape != H.shape:
        raise DataError(f"fit_second_order: freq_hz and H must be 1-D of equal length, got {f.shape}, {H.shape}")
    K = _known_response(known, f)
    w = np.ones(f.shape) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != f.shape or np.any(w < 0) or not np.all(np.isfinite(w)):
        raise DataError(f"fit_second_order: weights must be finite, >= 0 and like freq_hz {f.shape}")
    m = _band_mask(f, band, "fit_second_order") & (f > 0) & (np.abs(H) > 0) & np.isfinite(H) & (w > 0)
    if m.sum() < 4:
        raise DataError(f"fit_second_order: need >= 4 usable points (f > 0, H != 0, weight > 0) in band "
                        f"{band!r}, got {int(m.sum())}")
    f, H, K, w = f[m], H[m], K[m], w[m]
    s = 2j * np.pi * f
    G = H / K
    # Levy: b1 s + b0 - a1 s G - a0 G = s^2 G, scaled by 1/|s^2 G| so all points count alike
    scale = w / np.abs(s**2 * G)
    A = np.column_stack([s, np.ones_like(s), -s * G, -G]) * scale[:, None]
    rhs = s**2 * G * scale
    x0, *_ = np.linalg.lstsq(np.vstack([A.real, A.imag]), np.concatenate([rhs.real, rhs.imag]), rcond=None)
    sw = np.sqrt(w)

    def resid(x):
        b1, b0, a1, a0 = x
        r = np.log(K * (b1 * s + b0) / (s**2 + a1 * s + a0) / H)
        r = r.real + 1j * np.angle(np.exp(1j * r.imag))
        return np.concatenate([sw * r.real, sw * r.imag])

    if not np.all(np.isfinite(x0)):
        raise SolveError("fit_second_order: the linear (Levy) start is not finite; check that H is a "
                         "second-order-like response in the band")
    try:
        sol = optimize.least_squares(resid, x0, method="lm", x_scale="jac")
        x = sol.x if sol.success and np.all(np.isfinite(sol.x)) else x0
    except (ValueError, FloatingPointError):
        x = x0
    b1, b0, a1, a0 = (float(v) for v in x)
    if not a0 > 0:
        raise SolveError(f"fit_second_order: fitted a0 = {a0:.4g} <= 0 (no resonance in band "
                         f"{band!r} Hz); try a wider band or another basis")
    fit_H = K * (b1 * s + b0) / (s**2 + a1 * s + a0)
    rms_db = float(np.sqrt(np.mean((20 * np.log10(np.abs(fit_H / H))) ** 2)))
    return SecondOrderFit(b1, b0, a1, a0, float(np.sqrt(a0) / (2 * np.pi)), float(a1 / (2 * np.sqrt(a0))),
                          rms_db)


def periodic_identification(t, u, y, *, period_s: float, lines_hz, band, segment_periods: int = 2,
                            basis: str = "acceleration", fit: bool = True) -> tuple[FRFEstimate, SecondOrderFit]:
    """The multisine analysis of :func:`pilotsim.stages.direct.multisine_run` (docs/methods.md 9) on
    given signals: H1 estimate with Welch segments of ``segment_periods`` periods, kept on the
    excited ``lines_hz`` inside ``band``, then the coherence-weighted second-order fit over the band
    (of the response per seat ``basis``; ``fit=False``: no fit, None). The estimate is returned as
    measured (per acceleration)."""
    fs = _sample_rate(t, "periodic_identification")
    n_per = int(round(period_s * fs))
    est = h1_estimate(t, u, y, nperseg=segment_periods * n_per, band=band)
    k_est = est.freq_hz * period_s
    on_line = np.isin(np.round(k_est).astype(int), np.round(np.asarray(lines_hz) * period_s).astype(int)) & \
        (np.abs(k_est - np.round(k_est)) < 1e-6)
    frf = FRFEstimate(est.freq_hz[on_line], est.H[on_line], est.coherence[on_line])
    if not fit:
        return frf, None
    fit = fit_second_order(frf.freq_hz, apply_basis(frf.freq_hz, frf.H, basis), weights=frf.coherence, band=band)
    return frf, fit


def fit_warnings(fit: SecondOrderFit, band, *, edge_fraction: float = 0.05) -> list[str]:
    """Why a fit may not mean what it says: the fitted mode at (or beyond) an edge of the band
    (within ``edge_fraction`` of its width), or over-damped (zeta > 1: no resonance)."""
    lo, hi = (float(b) for b in band)
    out = []
    margin = edge_fraction * (hi - lo)
    if not lo + margin < fit.f_n_hz < hi - margin:
        out.append(f"the fitted mode f_n = {fit.f_n_hz:.3f} Hz lies at or beyond the edge of the band "
                   f"{lo:g}-{hi:g} Hz: the fit extrapolates; widen the band")
    if fit.zeta > 1:
        out.append(f"zeta = {fit.zeta:.3f} > 1: over-damped, no resonance in the band; f_n is not a "
                   f"resonance frequency")
    return out


# --------------------------------------------------------------------------- files
@dataclass(frozen=True)
class Identification:
    frf: FRFEstimate
    fit: SecondOrderFit
    source: str
    input_key: str
    output_key: str
    band: tuple
    basis: str = "acceleration"
    method: str = "welch"   #: 'welch' (H1, Welch N/8 segments) or 'multisine' (periodic, excited lines)

    @property
    def mean_coherence(self) -> float:
        return self.frf.mean_coherence()

    @property
    def warnings(self) -> list[str]:
        return fit_warnings(self.fit, self.band)


_HDF5_SUFFIXES = {".h5", ".hdf5", ".hdf", ".he5"}


def _strip_units(name: str) -> str:
    """Column name without a trailing unit in brackets: 'time [s]' -> 'time', 'a (m/s^2)' -> 'a'."""
    import re

    return re.sub(r"\s*[\[(][^\])]*[\])]\s*$", "", name.strip())


def _read_csv(path: Path, keys: list[str]) -> dict[str, np.ndarray]:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            sample = fh.read(4096)
            fh.seek(0)
            try:
                dialect = csv.Sniffer().sniff(sample, delimiters=",;\t ")
            except csv.Error:
                dialect = csv.excel
            rows = list(csv.reader(fh, dialect))
    except OSError as exc:
        raise DataError(f"{path}: cannot read data file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise DataError(f"{path}: not a text CSV file (expected a header row and numeric columns)") from None
    rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
    if len(rows) < 2:
        raise DataError(f"{path}: expected a header row and data rows, got {len(rows)} row(s)")
    header = [h.strip() for h in rows[0]]
    bare = [_strip_units(h) for h in header]  # 'time [s]' (the style pilotsim export writes) -> 'time'
    out = {}
    for key in keys:
        if key in header:
            j = header.index(key)
        elif _strip_units(key) in bare and bare.count(_strip_units(key)) == 1:
            j = bare.index(_strip_units(key))
        else:
            raise DataError(f"{path}: column '{key}' not found; header has {header}")
        try:
            out[key] = np.array([float(r[j]) for r in rows[1:]])
        except (ValueError, IndexError):
            raise DataError(f"{path}: column '{key}' has non-numeric or missing values") from None
    return out


def _read_hdf5(path: Path, keys: list[str], group: str | None) -> dict[str, np.ndarray]:
    import h5py

    try:
        fh = h5py.File(path, "r")
    except OSError:
        raise DataError(f"{path}: cannot open as HDF5") from None
    with fh:
        base = fh
        if group:
            if group not in fh or not isinstance(fh[group], h5py.Group):
                raise DataError(f"{path}: group '{group}' not found")
            base = fh[group]
        out = {}
        for key in keys:
            obj = base.get(key)
            if not isinstance(obj, h5py.Dataset):
                avail = sorted(k for k in base.keys() if isinstance(base[k], h5py.Dataset))
                raise DataError(f"{path}: dataset '{base.name.rstrip('/')}/{key}' not found; datasets there: {avail}")
            try:
                arr = np.asarray(obj[()], dtype=float).squeeze()
            except (TypeError, ValueError):
                raise DataError(f"{path}: dataset '{key}' is not numeric") from None
            if arr.ndim != 1:
                raise DataError(f"{path}: dataset '{key}' must be 1-D, got shape {arr.shape}")
            out[key] = arr
    return out


def read_columns(path, keys: list[str], *, group: str | None = None) -> dict[str, np.ndarray]:
    """Read 1-D columns ``keys`` from a CSV (header row) or HDF5 file (datasets at root or ``group``)."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: data file not found")
    if path.suffix.lower() in _HDF5_SUFFIXES:
        return _read_hdf5(path, keys, group)
    return _read_csv(path, keys)


def multisine_group(path) -> bool:
    """True when ``path`` is a pilotsim result file with a ``/multisine`` group that holds the
    analysed signals (written by ``pilotsim multisine``)."""
    import h5py

    path = Path(path)
    if path.suffix.lower() not in _HDF5_SUFFIXES or not path.is_file() or not h5py.is_hdf5(path):
        return False
    with h5py.File(path, "r") as fh:
        return "multisine" in fh and "analysis_time_s" in fh["multisine"]


def identify_multisine_result(path, *, axis: int | str = 0, band=None, basis: str = "acceleration") -> Identification:
    """Identification of pilotsim's own multisine result: the analysed window stored in
    ``/multisine`` (``analysis_time_s``, ``analysis_seat_acc_m_s2``, ``analysis_lever_angle_rad``)
    through :func:`periodic_identification` with the run's period and lines; ``band`` defaults to
    the run's band. Reproduces the run's f_n and zeta (same signals, same analysis)."""
    from pilotsim.io.hdf5 import read_stage

    g = read_stage(path, "multisine")
    attrs = g["_attrs"]
    names = list(g.get("inceptor_axis", []))
    if isinstance(axis, str):
        if axis not in names:
            raise DataError(f"{path}: /multisine: inceptor axis '{axis}' not found; axes: {names}")
        axis = names.index(axis)
    y = np.asarray(g["analysis_lever_angle_rad"])
    if not 0 <= axis < y.shape[1]:
        raise DataError(f"{path}: /multisine: axis index {axis} out of range 0..{y.shape[1] - 1}")
    band = tuple(float(b) for b in (band if band is not None else attrs["band_hz"]))
    frf, fit = periodic_identification(np.asarray(g["analysis_time_s"]), np.asarray(g["analysis_seat_acc_m_s2"]),
                                       y[:, axis], period_s=float(attrs["period_s"]),
                                       lines_hz=np.asarray(g["excited_hz"]), band=band,
                                       segment_periods=int(attrs.get("segment_periods", 2)), basis=basis)
    name = names[axis] if names else str(axis)
    return Identification(frf, fit, str(path), f"multisine/analysis_seat_acc_m_s2 ({attrs.get('axis', '?')})",
                          f"multisine/analysis_lever_angle_rad[{name}]", band, basis, "multisine")


def identify_file(path, *, time_key: str = "time", input_key: str = "platform_acceleration",
                  output_key: str = "lever_rotation", band=(1.0, 7.5), group: str | None = None,
                  nperseg: int | None = None, basis: str = "acceleration") -> Identification:
    """H1 estimate and second-order fit of ``output_key`` per ``input_key`` in a data file.

    The fit is weighted by the coherence and uses the points inside ``band``. ``basis``
    ('acceleration', 'velocity', 'displacement') multiplies the estimate by (j w)^k before
    fitting (see :func:`apply_basis`): another basis is another second-order model, so its f_n
    differs; the returned ``frf`` is the estimate as measured.
    """
    cols = read_columns(path, [time_key, input_key, output_key], group=group)
    t, u, y = cols[time_key], cols[input_key], cols[output_key]
    if not (t.size == u.size == y.size):
        raise DataError(f"{path}: '{time_key}', '{input_key}', '{output_key}' have different lengths "
                        f"{t.size}, {u.size}, {y.size}")
    try:
        frf = h1_estimate(t, u, y, nperseg=nperseg, band=band)
    except DataError as exc:
        raise DataError(f"{path} ('{time_key}'): {exc}") from None
    fit = fit_second_order(frf.freq_hz, apply_basis(frf.freq_hz, frf.H, basis), weights=frf.coherence, band=band)
    return Identification(frf, fit, str(path), input_key, output_key, tuple(band), basis)
