"""Comparison of a model frequency response with published / measured ones.

:func:`compare_frf` takes the model's lever-rotation response (per seat acceleration, on its
frequency grid) and references given as ``(freq_hz, H)`` or any ``control`` LTI (for instance
``to_lever_rotation(load_reference('mayo-meso'), 0.35)``), and reports per reference

- the peak frequency and magnitude of each curve and their ratio (model / reference),
- the RMS of the dB error 20 log10|H_model/H_ref| and the mean of the phase error
  angle(H_model/H_ref) (each point wrapped to (-180, 180] deg) over the band,
- the natural frequency and damping of a second-order fit of each curve.

What is fitted (``basis``): the curves are multiplied by (j w)^k before peak picking and
fitting, k = 0, 1, 2 for 'acceleration', 'velocity' (default) and 'displacement'. The default
fits lever rotation per seat *velocity* with (b1 s + b0)/(s^2 + a1 s + a0): this form is exact
both for Mayo's converted model, (H - 1)/(L s) = -(s + a1 - b1)/(L (s^2 + a1 s + a0)) when the
alpha poles go to zero, and for a lever on a spring, -m b s/(J s^2 + R s + K); its f_n and zeta
are those of the body/lever resonance. The dB/phase errors do not depend on ``basis``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import control as ct
import numpy as np

from pilotsim.errors import DataError, SolveError

from .identify import SecondOrderFit, apply_basis, fit_second_order

_N_DENSE = 400  #: points at which LTI references are evaluated over the band


@dataclass(frozen=True)
class CurveMetrics:
    """Peak (of the ``basis`` curve, in the band) and second-order fit of one curve."""

    peak_hz: float  #: frequency of the largest |H| in the band (parabolic refinement) [Hz]
    peak_mag: float  #: that |H| (units of the basis curve)
    fit: SecondOrderFit | None
    note: str = ""  #: why ``fit`` is None, when it is


@dataclass(frozen=True)
class RefComparison:
    name: str
    freq_hz: np.ndarray  #: common grid (model points in band and in the reference's range)
    mag_db_error: np.ndarray  #: 20 log10|H_model/H_ref| [dB]
    phase_deg_error: np.ndarray  #: angle(H_model/H_ref), wrapped to (-180, 180] [deg]
    rms_db_error: float
    mean_phase_error_deg: float
    peak_ratio: float  #: model peak magnitude / reference peak magnitude (basis curves)
    ref: CurveMetrics


@dataclass(frozen=True)
class ComparisonResult:
    band: tuple
    basis: str
    model: CurveMetrics
    refs: dict[str, RefComparison] = field(default_factory=dict)

    def rows(self) -> list[dict]:
        """One flat dict of scalars per reference (for tables, CSV or HDF5 attributes)."""
        out = []
        mf = self.model.fit
        for name, r in self.refs.items():
            rf = r.ref.fit
            out.append({
                "reference": name,
                "peak_hz_model": self.model.peak_hz, "peak_hz_ref": r.ref.peak_hz,
                "peak_ratio": r.peak_ratio, "rms_db_error": r.rms_db_error,
                "mean_phase_error_deg": r.mean_phase_error_deg,
                "f_n_hz_model": mf.f_n_hz if mf else float("nan"),
                "zeta_model": mf.zeta if mf else float("nan"),
                "f_n_hz_ref": rf.f_n_hz if rf else float("nan"),
                "zeta_ref": rf.zeta if rf else float("nan"),
            })
        return out

    def format(self) -> str:
        head = (f"{'reference':<16}{'peak Hz m/r':>14}{'peak ratio':>11}{'RMS dB':>8}{'phase deg':>10}"
                f"{'f_n Hz m/r':>14}{'zeta m/r':>13}")
        lines = [f"band {self.band[0]:g}-{self.band[1]:g} Hz, fit per seat {self.basis}", head]
        for r in self.rows():
            lines.append(
                f"{r['reference']:<16}{r['peak_hz_model']:>7.2f}/{r['peak_hz_ref']:<6.2f}{r['peak_ratio']:>11.3f}"
                f"{r['rms_db_error']:>8.2f}{r['mean_phase_error_deg']:>10.1f}"
                f"{r['f_n_hz_model']:>7.2f}/{r['f_n_hz_ref']:<6.2f}{r['zeta_model']:>6.3f}/{r['zeta_ref']:<6.3f}")
        return "\n".join(lines)


def _as_curve(value, f_model, band, what) -> tuple[np.ndarray, np.ndarray, bool]:
    """-> (freq_hz, H, is_exact_lti)."""
    if isinstance(value, ct.FrequencyResponseData):
        f = np.asarray(value.omega, dtype=float) / (2 * np.pi)
        return f, np.asarray(value.frdata, dtype=complex).reshape(-1)[: f.size], False
    if isinstance(value, ct.LTI):
        if value.ninputs != 1 or value.noutputs != 1:
            raise DataError(f"compare_frf: {what} must be SISO, got {value.noutputs}x{value.ninputs}")
        f = np.geomspace(max(band[0], 1e-6), band[1], _N_DENSE) if band[0] > 0 else np.linspace(*band, _N_DENSE)
        f = np.union1d(f, f_model[(f_model >= band[0]) & (f_model <= band[1])])
        return f, np.asarray(value(2j * np.pi * f), dtype=complex).reshape(-1), True
    try:
        f, H = value
        f = np.asarray(f, dtype=float)
        H = np.asarray(H, dtype=complex)
    except (TypeError, ValueError):
        raise DataError(f"compare_frf: {what} must be (freq_hz, H) or a control LTI, got "
                        f"{type(value).__name__}") from None
    if f.ndim != 1 or f.shape != H.shape:
        raise DataError(f"compare_frf: {what}: freq_hz and H must be 1-D of equal length, got {f.shape}, {H.shape}")
    order = np.argsort(f)
    return f[order], H[order], False


def _interp_complex(f_new, f, H):
    """Interpolate log-magnitude and unwrapped phase linearly in frequency."""
    mag = np.interp(f_new, f, np.log(np.abs(H)))
    ph = np.interp(f_new, f, np.unwrap(np.angle(H)))
    return np.exp(mag + 1j * ph)


def _peak(f, mag) -> tuple[float, float]:
    """Largest |H| on the grid, refined by a parabola through log|H| at the 3 points around it
    (so that curves sampled on different grids give comparable peaks)."""
    i = int(np.argmax(mag))
    if 0 < i < f.size - 1 and np.all(mag[i - 1:i + 2] > 0):
        x, y = f[i - 1:i + 2], np.log(mag[i - 1:i + 2])
        c2, c1, c0 = np.polyfit(x, y, 2)
        if c2 < 0:
            xp = -c1 / (2 * c2)
            if x[0] <= xp <= x[2]:
                return float(xp), float(np.exp(np.polyval([c2, c1, c0], xp)))
    return float(f[i]), float(mag[i])


def _metrics(f, H, band, basis) -> CurveMetrics:
    m = (f >= band[0]) & (f <= band[1])
    if m.sum() < 1:
        raise DataError(f"compare_frf: a curve has no point in band {band!r} Hz")
    fb, Hb = f[m], apply_basis(f[m], H[m], basis)
    peak_hz, peak_mag = _peak(fb, np.abs(Hb))
    try:
        fit, note = fit_second_order(fb, Hb), ""
    except (SolveError, DataError) as exc:
        fit, note = None, str(exc)
    return CurveMetrics(peak_hz, peak_mag, fit, note)


def compare_frf(freq_hz, H_model, refs: dict, band=(1.0, 8.0), *, basis: str = "velocity") -> ComparisonResult:
    """Compare the model response ``H_model`` on ``freq_hz`` [Hz] with each reference.

    Parameters
    ----------
    freq_hz, H_model : model frequencies [Hz] and complex response (e.g. rad/(m/s^2)); H_model
        may also be a control LTI, evaluated on ``freq_hz``.
    refs : name -> (freq_hz, H) or control LTI (TransferFunction, StateSpace, FRD), in the same
        units as ``H_model``. Tabulated references are interpolated (log-magnitude and phase)
        onto the model points inside their frequency range.
    band : (f_lo, f_hi) [Hz] over which metrics are computed.
    basis : 'acceleration', 'velocity' or 'displacement': the curve that is peak-picked and
        fitted (see the module docstring).
    """
    lo, hi = (float(b) for b in band)
    if not lo < hi:
        raise DataError(f"compare_frf: band must be (f_lo, f_hi) with f_lo < f_hi [Hz], got {band!r}")
    band = (lo, hi)
    f = np.asarray(freq_hz, dtype=float)
    Hm = H_model(2j * np.pi * f) if isinstance(H_model, ct.LTI) else H_model
    Hm = np.asarray(Hm, dtype=complex).reshape(-1)
    if f.ndim != 1 or f.shape != Hm.shape:
        raise DataError(f"compare_frf: freq_hz and H_model must be 1-D of equal length, got {f.shape}, {Hm.shape}")
    model = _metrics(f, Hm, band, basis)
    inband = (f >= lo) & (f <= hi)
    out = {}
    for name, value in refs.items():
        fr, Hr, exact = _as_curve(value, f, band, f"reference '{name}'")
        m = inband & (f >= fr.min()) & (f <= fr.max())
        if not m.any():
            raise DataError(f"compare_frf: reference '{name}' covers {fr.min():g}-{fr.max():g} Hz, no "
                            f"model point inside band {band!r} Hz")
        fc = f[m]
        Hr_c = np.asarray(value(2j * np.pi * fc), dtype=complex).reshape(-1) if exact else _interp_complex(fc, fr, Hr)
        ratio = Hm[m] / Hr_c
        db = 20 * np.log10(np.abs(ratio))
        ph = np.rad2deg(np.angle(ratio))
        ref = _metrics(fr, Hr, band, basis)
        out[name] = RefComparison(name, fc, db, ph, float(np.sqrt(np.mean(db**2))), float(np.mean(ph)),
                                  model.peak_mag / ref.peak_mag if ref.peak_mag > 0 else float("inf"), ref)
    return ComparisonResult(band, basis, model, out)


# --------------------------------------------------------------------------- tables
@dataclass(frozen=True)
class TableComparison:
    rows: list  #: dicts: position_pct, f_exp_hz, f_model_hz, f_error_pct, zeta_exp, zeta_model, zeta_error

    def format(self) -> str:
        def fmt(v, spec):
            return "-".rjust(int(spec.split(".")[0])) if v is None else format(v, spec)

        lines = [f"{'pos %':>6}{'f exp Hz':>10}{'f model':>9}{'err %':>8}{'zeta exp':>10}{'model':>8}{'diff':>8}"]
        for r in self.rows:
            lines.append(f"{r['position_pct']:>6g}{fmt(r['f_exp_hz'], '10.2f')}{fmt(r['f_model_hz'], '9.2f')}"
                         f"{fmt(r['f_error_pct'], '8.1f')}{fmt(r['zeta_exp'], '10.3f')}"
                         f"{fmt(r['zeta_model'], '8.3f')}{fmt(r['zeta_error'], '8.3f')}")
        return "\n".join(lines)


def _table(rows, what) -> dict[float, dict]:
    out = {}
    if not isinstance(rows, (list, tuple)):
        raise DataError(f"compare_table: {what} must be a list of {{position_pct, f_hz, zeta}}, got {type(rows).__name__}")
    for i, r in enumerate(rows):
        if not isinstance(r, dict):
            raise DataError(f"compare_table: {what}[{i}] must be a mapping, got {r!r}")
        vals = {}
        for k in ("position_pct", "f_hz", "zeta"):
            v = r.get(k)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v):
                raise DataError(f"compare_table: {what}[{i}].{k}: expected a finite number, got {v!r}")
            vals[k] = float(v)
        if vals["position_pct"] in out:
            raise DataError(f"compare_table: {what}[{i}].position_pct: duplicate {vals['position_pct']:g}")
        out[vals["position_pct"]] = vals
    return out


def compare_table(experimental, model) -> TableComparison:
    """Match experimental and model (frequency, damping) per lever position.

    Both are lists of ``{position_pct, f_hz, zeta}``. Rows are sorted by position; a position
    present on one side only gets ``None`` on the other. ``f_error_pct`` = 100 (f_model -
    f_exp)/f_exp; ``zeta_error`` = zeta_model - zeta_exp.
    """
    exp = _table(experimental, "experimental")
    mod = _table(model, "model")
    rows = []
    for p in sorted(set(exp) | set(mod)):
        e, m = exp.get(p), mod.get(p)
        both = e is not None and m is not None
        rows.append({
            "position_pct": p,
            "f_exp_hz": e["f_hz"] if e else None, "f_model_hz": m["f_hz"] if m else None,
            "f_error_pct": 100 * (m["f_hz"] - e["f_hz"]) / e["f_hz"] if both else None,
            "zeta_exp": e["zeta"] if e else None, "zeta_model": m["zeta"] if m else None,
            "zeta_error": m["zeta"] - e["zeta"] if both else None,
        })
    return TableComparison(rows)
