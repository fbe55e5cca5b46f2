"""Impedance and linear BDFT studies over lever positions and reflex gains (docs/methods.md 4)."""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from pilotsim.errors import SolveError
from pilotsim.stages.linear import equivalent_impedance, frequency_response, linearize


def equilibrium_multipliers(system, q, *, tol=1e-6):
    """Multipliers that make (q) a static equilibrium; SolveError when it is not one."""
    f, _ = system.residual(q)
    B = np.array([system.residual(q, lam=e)[0] - f for e in np.eye(system.nAE)]).T
    lam = np.linalg.lstsq(B, -f, rcond=None)[0]
    r = np.abs(system.residual(q, lam=lam)[0]).max()
    scale = max(1.0, np.abs(f).max())
    if r > tol * scale:
        raise SolveError(f"impedance: the operating point is not a static equilibrium (residual {r:.2e} N); "
                         f"check the activations or solve statics first")
    return lam


@dataclass
class ImpedanceRow:
    position_pct: float
    kp: float
    kd: float
    tlam: float
    J: np.ndarray
    K: np.ndarray
    R: np.ndarray
    J_pilot: np.ndarray
    K_pilot: np.ndarray
    R_pilot: np.ndarray
    f_hz: np.ndarray
    zeta: np.ndarray
    H: np.ndarray           # (n_freq,) lever rotation per seat z acceleration [rad/(m/s^2)]
    names: list
    dof: int
    stable: bool = True     # equivalent stiffness K positive definite (Impedance.stable)


def impedance_at(op, *, freqs_hz, axis="z", kp=None, kd=None, displacement=False, rotation_point=None):
    """Linear model, equivalent impedance and BDFT (inceptor angle per seat input along/about
    ``axis``; rotations about ``rotation_point``, default the seat origin) of an operating point."""
    s = op.build(kp=kp, kd=kd)
    q = s.get_q()
    # overflow of absurd inputs (e.g. a stiffness of 1e308) is detected below, as one error line,
    # instead of numpy's floating-point warnings
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        lam = equilibrium_multipliers(s, q)
        lm = linearize(s, q, lam, rotation_point=rotation_point)
        imp = equivalent_impedance(lm)
        H = frequency_response(lm, freqs_hz, input_axis=axis, displacement=displacement)
    bad = [k for k, v in (("J", imp.J), ("K", imp.K), ("R", imp.R), ("BDFT", H)) if not np.all(np.isfinite(v))]
    if bad:
        pos = getattr(op, "position_pct", None)
        raise SolveError(f"impedance{f' at {pos:g} %' if pos is not None else ''}: the linear model gives "
                         f"non-finite {'/'.join(bad)} (inf or NaN): a stiffness, damping or mass of the case or "
                         f"model is beyond double precision for this computation; check those values (e.g. "
                         f"inceptor.stiffness_n_m_rad) for a unit or exponent error")
    return lm, imp, H


def study(case, *, positions=None, kp_values=None, kd_values=None, tlam_levels=None, freqs_hz=None,
          progress=None, gains=None):
    """Rows of J, K, R, frequency and damping per (position, Kp, Kd, TLAM) setting.

    ``gains``: explicit list of (Kp, Kd) pairs instead of the product of kp_values x kd_values.
    The inverse chain runs once per (position, TLAM level); the gains only change the
    linearisation."""
    from pilotsim.stages.inverse import operating_point

    c = case.spec
    positions = positions or c.impedance.positions_pct
    r = c.reflex
    kp_values = kp_values if kp_values is not None else (c.impedance.kp_values or [r.kp if r.enabled else 0.0])
    kd_values = kd_values if kd_values is not None else (c.impedance.kd_values or [r.kd if r.enabled else 0.0])
    tlam_levels = tlam_levels if tlam_levels is not None else [c.activation.tlam_level]
    if freqs_hz is None:
        lo, hi = c.impedance.band_hz
        freqs_hz = np.linspace(lo, hi, c.impedance.n_freq)
    rows = []
    for pos, tl in itertools.product(positions, tlam_levels):
        op = operating_point(case, pos, tlam_level=tl)
        for kp, kd in (gains if gains is not None else itertools.product(kp_values, kd_values)):
            lm, imp, H = impedance_at(op, freqs_hz=freqs_hz, kp=kp, kd=kd,
                                      displacement=c.impedance.input == "displacement")
            rows.append(ImpedanceRow(pos, kp, kd, tl, imp.J, imp.K, imp.R, imp.J_pilot, imp.K_pilot,
                                     imp.R_pilot, imp.f_hz, imp.zeta, H, imp.names, lm.dof, imp.stable))
            if progress:
                progress()
    return rows, np.asarray(freqs_hz)


MATRIX_DIMS = ("setting", "torque_axis", "motion_axis")


def rows_to_stage(rows, freqs_hz):
    from pilotsim.io.hdf5 import Dataset

    k = len(rows[0].names)
    col = lambda attr: np.array([getattr(r, attr) for r in rows])  # noqa: E731
    data = {
        "setting": Dataset(np.arange(len(rows)), "1", description="setting index"),
        "position_pct": Dataset(col("position_pct"), "%", ("setting",)),
        "kp": Dataset(col("kp"), "1", ("setting",)),
        "kd": Dataset(col("kd"), "1", ("setting",)),
        "tlam_level": Dataset(col("tlam"), "1", ("setting",)),
        "inceptor_axis": list(rows[0].names),
        # J, K, R [i, j]: torque about axis i per angular acceleration / rotation / velocity of axis j
        "torque_axis": list(rows[0].names),
        "motion_axis": list(rows[0].names),
        "J_kg_m2": Dataset(col("J").reshape(len(rows), k, k), "kg*m^2", MATRIX_DIMS),
        "K_n_m_rad": Dataset(col("K").reshape(len(rows), k, k), "N*m/rad", MATRIX_DIMS),
        "R_n_m_s_rad": Dataset(col("R").reshape(len(rows), k, k), "N*m*s/rad", MATRIX_DIMS),
        "J_pilot_kg_m2": Dataset(col("J_pilot").reshape(len(rows), k, k), "kg*m^2", MATRIX_DIMS),
        "K_pilot_n_m_rad": Dataset(col("K_pilot").reshape(len(rows), k, k), "N*m/rad", MATRIX_DIMS),
        "R_pilot_n_m_s_rad": Dataset(col("R_pilot").reshape(len(rows), k, k), "N*m*s/rad", MATRIX_DIMS),
        "f_hz": Dataset(col("f_hz").reshape(len(rows), k), "Hz", ("setting", "inceptor_axis"),
                        description="undamped natural frequency sqrt(K/J)/(2 pi); NaN where K <= 0"),
        "zeta": Dataset(col("zeta").reshape(len(rows), k), "1", ("setting", "inceptor_axis"),
                        description="damping ratio R/(2 sqrt(K J)); NaN where K <= 0"),
        "stable": Dataset(col("stable").astype(np.int8), "1", ("setting",), STABLE_DESCRIPTION),
    }
    bdft = {
        "frequency_hz": Dataset(np.asarray(freqs_hz), "Hz"),
        "lever_rotation": Dataset(np.array([r.H for r in rows]), "rad/(m/s^2)", ("setting", "frequency_hz")),
        "setting": Dataset(np.arange(len(rows)), "1"),
        "labels": [f"{r.position_pct:g}% Kp={r.kp:g} Kd={r.kd:g}" + (f" TLAM={r.tlam:g}" if r.tlam else "")
                   for r in rows],
        "position_pct": Dataset(col("position_pct"), "%", ("setting",)),
        "stable": Dataset(col("stable").astype(np.int8), "1", ("setting",), STABLE_DESCRIPTION),
    }
    return data, bdft


STABLE_DESCRIPTION = ("1: the setting's equivalent stiffness K is positive definite (statically stable); "
                      "0: it is not, f_hz and zeta are NaN and the linear BDFT is not a steady-state response")


def stable_flags(group: dict, impedance: dict | None = None) -> np.ndarray | None:
    """Per-setting stability (bool array) of an ``impedance`` or ``bdft_linear`` group as read by
    :func:`pilotsim.io.hdf5.read_stage`: its ``stable`` dataset, else (files written before it
    existed) derived from the impedance group's K; None when neither is available."""
    from pilotsim.stages.linear import stiffness_stable

    val = lambda d: getattr(d, "data", d)  # noqa: E731
    if "stable" in group:
        return np.atleast_1d(np.asarray(val(group["stable"]))).astype(bool)
    src = group if "K_n_m_rad" in group else impedance
    if src is None or "K_n_m_rad" not in src:
        return None
    K = np.asarray(val(src["K_n_m_rad"]), float)
    K = K.reshape(len(K), int(round(np.sqrt(K[0].size))), -1) if K.ndim != 3 else K
    return np.array([stiffness_stable(k) for k in K])


def format_rows(rows) -> list[list[str]]:
    out = []
    for r in rows:
        for i, n in enumerate(r.names):
            out.append([f"{r.position_pct:g}", f"{r.kp:g}", f"{r.kd:g}", f"{r.tlam:g}", n,
                        f"{r.J[i, i]:.4f}", f"{r.K[i, i]:.2f}", f"{r.R[i, i]:.3f}",
                        f"{r.K_pilot[i, i]:.2f}",
                        f"{r.f_hz[i]:.3f}" if np.isfinite(r.f_hz[i]) else "unstable (K<=0)",
                        f"{r.zeta[i]:.3f}" if np.isfinite(r.zeta[i]) else "-"])
    return out


HEADER = ["pos %", "Kp", "Kd", "TLAM", "axis", "J kg m2", "K N m/rad", "R N m s/rad", "K_pilot",
          "f Hz", "zeta"]
