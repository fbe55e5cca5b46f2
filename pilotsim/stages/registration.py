"""Lab frame -> seat frame of a recording, and subject scaling from marker distances (issue 17).

Registration: x_seat = s R x_lab + t.

- ``points``: the least-squares similarity/rigid transform between recorded marker positions and
  their seat-frame positions (Kabsch 1976 Acta Cryst A32:922; with a uniform scale, Umeyama 1991
  IEEE TPAMI 13(4):376-380): centre both point sets, SVD of the cross-covariance, the sign
  correction that excludes reflections; s = trace(D S) / var(x) when the scale is fitted.
- ``thorax``: the rotation from the ISB thorax frame (Wu G et al. 2005, J Biomech 38(5):981-992,
  doi:10.1016/j.jbiomech.2004.05.042: Y from the midpoint of PX and T8 to the midpoint of IJ and
  C7, Z perpendicular to the plane of IJ, C7 and the PX-T8 midpoint, pointing right, X = Y x Z
  forward), mapped onto the seat axes (x forward, y left, z up: seat = [X, -Z, Y]); the
  translation is the least-squares one of the ``points`` under that rotation (their mean).

The residual of every registration point (|s R x + t - p| [m]) is reported; in ``thorax`` mode
with one point it is zero by construction (the fit has no redundancy), which the report says.

Subject scaling: k = sum(d_rec d_mod) / sum(d_mod^2) over the segment pairs (least squares of
d_rec = k d_mod), d_rec the mean recorded distance of a marker pair over the frames, d_mod the
model's distance of the corresponding model markers in the reference posture; each pair's own
ratio is reported. ``mode: per_segment``: one factor per arm segment instead
(:func:`segment_scale`, :mod:`pilotsim.model.segment_scaling`). ``window_s``: the distances are
the means over that (static) window instead of the whole trial.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pilotsim.errors import CaseError, DataError


def rigid_fit(x, y, *, scale: bool = False):
    """(R, t, s) minimising sum |s R x_i + t - y_i|^2 over the point pairs (N, 3) x, y (rows);
    R a proper rotation (det +1). Kabsch/Umeyama."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    mx, my = x.mean(axis=0), y.mean(axis=0)
    X, Y = x - mx, y - my
    U, S, Vt = np.linalg.svd(Y.T @ X / len(x))
    d = np.sign(np.linalg.det(U) * np.linalg.det(Vt)) or 1.0
    D = np.diag([1.0, 1.0, d])
    R = U @ D @ Vt
    var = float((X ** 2).sum() / len(x))
    s = float(np.trace(np.diag(S) @ D) / var) if scale else 1.0
    return R, my - s * R @ mx, s


def isb_thorax_rotation(ij, c7, px, t8) -> np.ndarray:
    """Rows: the seat axes (x forward, y left, z up) in lab coordinates, from the ISB thorax frame
    of the four landmarks (Wu et al. 2005)."""
    ij, c7, px, t8 = (np.asarray(v, float) for v in (ij, c7, px, t8))
    low, up = 0.5 * (px + t8), 0.5 * (ij + c7)
    Y = up - low
    Y /= np.linalg.norm(Y)
    Z = np.cross(c7 - ij, low - ij)
    Z /= np.linalg.norm(Z)
    X = np.cross(Y, Z)
    X /= np.linalg.norm(X)
    Z = np.cross(X, Y)
    return np.array([X, -Z, Y])


@dataclass
class Registration:
    """x_seat = s R x_lab + t; one transform (R (3, 3), t (3,)) or one per frame (T, 3, 3)/(T, 3)."""

    R: np.ndarray
    t: np.ndarray
    s: float
    method: str
    points: list[str]
    residual: np.ndarray            # (P,) or (T, P) [m]
    per_frame: bool = False
    info: dict = field(default_factory=dict)

    def apply(self, x) -> np.ndarray:
        """(T, M, 3) lab positions -> seat positions."""
        x = np.asarray(x, float)
        if self.per_frame:
            return self.s * np.einsum("tij,tmj->tmi", self.R, x) + self.t[:, None, :]
        return self.s * x @ self.R.T + self.t

    @property
    def rms_mm(self) -> np.ndarray:
        r = np.atleast_2d(self.residual)
        with np.errstate(invalid="ignore"):
            return 1e3 * np.sqrt(np.nanmean(r ** 2, axis=0))


def _targets(spec, model, where):
    out = {}
    for k, v in spec.points.items():
        if isinstance(v, str):
            if v not in model.markers:
                raise CaseError(f"{where}.points: '{k}': unknown model marker '{v}' (model markers: "
                                f"{', '.join(model.markers) or 'none'})")
            body, p = model.markers[v]
            if body != "base":
                raise CaseError(f"{where}.points: '{k}': model marker '{v}' is on body '{body}', not on the "
                                f"base: only base markers have a fixed seat-frame position")
            out[k] = np.asarray(p, float)
        else:
            out[k] = np.asarray(v, float)
    return out


def register(spec, model, rec, *, where="recording.registration") -> Registration:
    """The registration of ``spec`` (:class:`pilotsim.case.schema.RegistrationSpec`) for recording
    ``rec``; every named marker is checked before anything is fitted."""
    tg = _targets(spec, model, where)
    names = list(tg)
    if spec.method == "points" and len(names) < 3:
        raise CaseError(f"{where}.points: method points needs at least 3 points, got {len(names)}")
    if spec.method == "thorax" and len(names) < 1:
        raise CaseError(f"{where}.points: method thorax needs at least 1 point for the translation")
    X = np.stack([rec.marker(k) for k in names], axis=1)                       # (T, P, 3)
    th = None
    if spec.method == "thorax":
        th = np.stack([rec.marker(spec.thorax[k]) for k in ("IJ", "C7", "PX", "T8")], axis=1)
    Y = np.array([tg[k] for k in names])
    t = rec.marker_times
    keep = np.ones(len(t), bool)
    if spec.window_s is not None:
        t0, t1 = spec.window_s
        if not (t[0] - 1e-9 <= t0 < t1 <= t[-1] + 1e-9):
            raise CaseError(f"{where}.window_s: {[t0, t1]} is outside the marker frames {t[0]:g}-{t[-1]:g} s "
                            f"of {rec.path}")
        keep = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)

    def fit(x, xt):
        ok = np.isfinite(x).all(axis=1)
        if spec.method == "points":
            if ok.sum() < 3:
                return None
            xs = x[ok] - x[ok].mean(axis=0)
            if np.linalg.svd(xs, compute_uv=False)[1] < 1e-3 * max(np.linalg.norm(xs), 1e-12):
                raise DataError(f"{rec.path}: {where}.points: the recorded points are (nearly) collinear: "
                                f"the rotation is not determined")
            R, tt, s = rigid_fit(x[ok], Y[ok], scale=spec.scale)
        else:
            if not np.isfinite(xt).all() or not ok.any():
                return None
            R = isb_thorax_rotation(*xt)
            s = 1.0
            tt = (Y[ok] - x[ok] @ R.T).mean(axis=0)
        res = np.linalg.norm(s * x @ R.T + tt - Y, axis=1)
        return R, tt, s, res

    if spec.per_frame:
        Rs, ts, res = [], [], []
        for k in range(len(t)):
            r = fit(X[k], None if th is None else th[k])
            if r is None:
                raise DataError(f"{rec.path}: {where}: frame {k} (t = {t[k]:.3f} s) lacks samples of the "
                                f"registration markers")
            Rs.append(r[0])
            ts.append(r[1])
            res.append(r[3])
        return Registration(np.array(Rs), np.array(ts), 1.0, spec.method, names, np.array(res), True)
    with np.errstate(invalid="ignore"):
        xm = np.nanmean(X[keep], axis=0)
        xtm = None if th is None else np.nanmean(th[keep], axis=0)
    r = fit(xm, xtm)
    if r is None:
        raise DataError(f"{rec.path}: {where}: the registration markers have no samples in the window")
    R, tt, s, res = r
    # the residual of every frame under the one transform (how much the trunk moves against it)
    frame_res = np.linalg.norm(s * X @ R.T + tt - Y[None], axis=2)
    return Registration(R, tt, s, spec.method, names, res, False,
                        {"frame_residual": frame_res})


@dataclass
class Scaling:
    k: float
    stature_m: float
    pairs: list                     # [(recorded a, b, model a, b, d_rec [m], d_mod [m])]


def subject_scale(spec, model, rec, reference_stature_m, *, markers=None, where="recording.scaling") -> Scaling:
    """Uniform length factor from marker distances (module docstring). ``markers``: {name: (body,
    point)} (default ``model.markers``; the case's extra markers may be added)."""
    if reference_stature_m is None:
        raise CaseError(f"{where}: the model has no reference_subject stature to scale")
    table = dict(model.markers if markers is None else markers)
    rows, _ = _pair_distances(rec, spec, table, where, getattr(spec, "window_s", None))
    dr = np.array([r[4] for r in rows])
    dm = np.array([r[5] for r in rows])
    k = float(dr @ dm / (dm @ dm))
    return Scaling(k, k * reference_stature_m, rows)


@dataclass
class SegmentScaling:
    """Per-segment length factors from marker distances (:func:`segment_scale`)."""

    factors: dict                   # {segment: k} (pilotsim.model.segment_scaling.SEGMENT_NAMES)
    observed: dict                  # {segment: True when a pair's distance depends on its factor}
    uniform: Scaling                # the uniform fit on the same pairs (reported next to it)
    pairs: list                     # as Scaling.pairs
    d_scaled: np.ndarray            # (P,) model distances [m] after the per-segment scaling
    d_uniform: np.ndarray           # (P,) model distances [m] under the uniform factor

    @property
    def k(self) -> float:           # for the stature-range check and printing
        return float(np.mean(list(self.factors.values())))


def _pair_distances(rec, spec, table, where, window_s=None):
    """[(recorded a, b, model a, b, d_rec [m], d_mod [m])] of the pairs and the model markers'
    (body, point) pairs; d_rec the mean over the frames (of ``window_s``: a static window)."""
    rows, pts = [], []
    t = rec.marker_times
    keep = np.ones(len(t), bool) if window_s is None else (t >= window_s[0] - 1e-9) & (t <= window_s[1] + 1e-9)
    if not keep.any():
        raise CaseError(f"{where}.window_s: {list(window_s)} holds no marker frame "
                        f"({t[0]:g}-{t[-1]:g} s in {rec.path})")
    for i, sp in enumerate(spec.segments):
        for m in sp.model:
            if m not in table:
                raise CaseError(f"{where}.segments[{i}].model: unknown model marker '{m}' (model markers: "
                                f"{', '.join(table)})")
        a, b = (rec.marker(n)[keep] for n in sp.recorded)
        d = np.linalg.norm(a - b, axis=1)
        if not np.isfinite(d).any():
            raise DataError(f"{rec.path}: {where}.segments[{i}]: markers {sp.recorded} have no common sample")
        (ba, pa), (bb, pb) = (table[m] for m in sp.model)
        dm = float(np.linalg.norm(np.asarray(pa, float) - np.asarray(pb, float)))
        if dm <= 0:
            raise CaseError(f"{where}.segments[{i}].model: the two model markers coincide")
        rows.append((*sp.recorded, *sp.model, float(np.nanmean(d)), dm))
        pts.append(((ba, np.asarray(pa, float)), (bb, np.asarray(pb, float))))
    return rows, pts


def segment_scale(spec, model, rec, reference_stature_m, *, markers=None,
                  where="recording.scaling") -> SegmentScaling:
    """Per-segment length factors (upper arm, forearm, hand; :mod:`pilotsim.model.segment_scaling`)
    minimising sum_p (d_rec,p - d_p(k))^2, d_p(k) the distance of pair p's model markers in the
    reference posture of the model scaled by k (nonlinear: a pair across a joint, e.g. acromion on
    the trunk - lateral elbow, depends on its segment's factor through the joint geometry). A
    segment no pair depends on keeps the uniform factor of all pairs (``observed`` False). Pairs
    that do not determine the observed factors (a rank-deficient Jacobian) are a CaseError.
    ``markers``: {name: (body, point)} (default ``model.markers``; the case's extra markers may be
    added)."""
    from scipy.optimize import least_squares

    from pilotsim.model.segment_scaling import SEGMENT_NAMES, segment_maps

    table = dict(model.markers if markers is None else markers)
    rows, pts = _pair_distances(rec, spec, table, where, getattr(spec, "window_s", None))
    dr = np.array([r[4] for r in rows])
    dm = np.array([r[5] for r in rows])
    k_u = float(dr @ dm / (dm @ dm))
    uniform = Scaling(k_u, k_u * reference_stature_m if reference_stature_m else float("nan"), rows)

    def dist(k):
        maps = segment_maps(model, dict(zip(SEGMENT_NAMES, k)), where=where)
        out = []
        for (ba, pa), (bb, pb) in pts:
            xa = maps[ba](pa) if ba in maps else pa
            xb = maps[bb](pb) if bb in maps else pb
            out.append(np.linalg.norm(xa - xb))
        return np.array(out)

    n = len(SEGMENT_NAMES)
    k0 = np.full(n, k_u)
    J = np.array([(dist(k0 + 1e-6 * e) - dist(k0 - 1e-6 * e)) / 2e-6 for e in np.eye(n)]).T
    obs = np.abs(J).max(axis=0) > 1e-9
    if np.linalg.matrix_rank(J[:, obs], tol=1e-6 * max(np.abs(J).max(), 1e-12)) < obs.sum():
        names = [s for s, o in zip(SEGMENT_NAMES, obs) if o]
        raise CaseError(f"{where}: the marker pairs do not determine the factors of {', '.join(names)} "
                        f"separately (mode per_segment: give a pair bounding each segment)")

    def res(kobs):
        k = k0.copy()
        k[obs] = kobs
        return dist(k) - dr

    sol = least_squares(res, k0[obs], bounds=(0.2, 5.0), xtol=1e-14, ftol=1e-14, gtol=1e-14)
    k = k0.copy()
    k[obs] = sol.x
    return SegmentScaling(dict(zip(SEGMENT_NAMES, map(float, k))), dict(zip(SEGMENT_NAMES, map(bool, obs))),
                          uniform, rows, dist(k), k_u * dm)
