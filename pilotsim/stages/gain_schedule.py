"""Time-to-target gain scheduling of the TLAM and reflex contributions (issue 17; docs/methods.md 3).

The project's method (docs/methods.md 3) writes the total activation with a time-to-target schedule as

    a = a0 + K(tau) (V_TLAM b + a_r),

a0 the baseline of the activation objective, V_TLAM b the torque-less co-contraction and a_r the
reflex term. No publication found gives a form or values of K(tau) for these gains: Padfield 2011
(Aeronautical J 115:521) and Lu, Jump & Padfield 2018 (J Guid Control Dyn 41:904) couple the
motion's tau to an intrinsic tau guide (a guidance law), not to muscle co-contraction or reflex
gains. pilotsim therefore ships NO schedule; this module applies one that a user gives in the case
(``gain_schedule:``, :class:`pilotsim.case.schema.GainScheduleSpec`, its ``source`` required and
written to the results).

* The variable x is tau [s] or tau_dot [1] of the motion (:func:`pilotsim.stages.tau.time_to_closure`:
  the lever angle in ``emg-compare``, the hand's grip-point path in ``track --chain``); K(x) is the
  table, linear between knots and held at the end values outside them (saturation).
* Where x is undefined (frames at rest or between movements, the gap not closing) K is the
  schedule's ``rest_gain``; for tau its default is the saturation value towards tau -> -inf (the
  first knot's K): a gap that closes infinitely slowly, which is also the value at the onset of a
  movement (tau starts there at large negative values), so K does not jump when a movement starts.
* Along a motion (per frame): a = a0 + K (a_tlam - a0) without reflex, a = a0 + K (a_tlam - a0 +
  a_r) with it, both clipped to [0, 1] (a K above 1 can push an activation past a bound; the clipped
  entries are counted). A TLAM change is torque-less, so K scales it without changing the torque;
  the clip is the only place where the torque can change.
* Operating points (linear and direct runs, :func:`scheduled_point`): a direct run is a hold about
  the operating point, excited by the seat; the task has no gap (its goal is the hold), so tau is
  undefined throughout and K = ``rest_gain``, one constant: a = a0 + K (a_tlam - a0) and the reflex
  gains K kp, K kd. K is not re-evaluated from the run's response to the excitation: that response is
  not a voluntary closure of a gap (tau of a sine response would make K oscillate at twice its
  frequency, a modulation no source describes).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from pilotsim.errors import CaseError


@dataclass
class ScheduledGain:
    """K(t) of a gain schedule along a motion (rows = frames)."""

    t: np.ndarray
    variable: str             # 'tau' or 'tau_dot'
    value: np.ndarray         # (T,) tau [s] or tau_dot [1]; NaN where undefined
    gain: np.ndarray          # (T,) K
    at_rest: np.ndarray       # (T,) bool: the variable undefined -> rest gain
    rest_gain: float
    source: str
    table: np.ndarray         # (n, 2) knots [x, K]


def rest_gain(spec) -> float:
    """K where the schedule's variable is undefined (at rest; a hold): ``spec.rest_gain``, or for
    tau the saturation value towards tau -> -inf (the first knot's K)."""
    return float(spec.table[0][1]) if spec.rest_gain is None else float(spec.rest_gain)


def gain_of(spec, x) -> np.ndarray:
    """K(x) of the schedule ``spec`` (linear between knots, saturated outside, ``rest_gain`` at NaN)."""
    x = np.asarray(x, float)
    tab = np.asarray(spec.table, float)
    K = np.interp(x, tab[:, 0], tab[:, 1])
    return np.where(np.isfinite(x), K, rest_gain(spec))


def gain_along(spec, tau) -> ScheduledGain:
    """K(t) of ``spec`` along the motion whose :class:`pilotsim.stages.tau.Tau` is ``tau``."""
    x = np.asarray(tau.tau_s if spec.variable == "tau" else tau.tau_dot, float)
    return ScheduledGain(np.asarray(tau.t, float), spec.variable, x, gain_of(spec, x), ~np.isfinite(x),
                         rest_gain(spec), spec.source, np.asarray(spec.table, float))


def apply_gain(a0, a, K, a_r=None) -> tuple[np.ndarray, int]:
    """clip(a0 + K (a - a0 [+ a_r]), 0, 1) per frame (rows) and the number of clipped entries.
    ``a0``, ``a``, ``a_r``: (T, nm); ``K``: (T,). NaN rows (failed frames) stay NaN."""
    a0 = np.asarray(a0, float)
    d = np.asarray(a, float) - a0
    if a_r is not None:
        d = d + np.asarray(a_r, float)
    x = a0 + np.asarray(K, float)[:, None] * d
    fin = np.isfinite(x)
    n_clip = int(((x[fin] < 0.0) | (x[fin] > 1.0)).sum())
    return np.clip(x, 0.0, 1.0), n_clip


def schedule_attrs(g: ScheduledGain) -> dict:
    """HDF5 group of a schedule along a motion (pilotsim.io.hdf5 layout)."""
    from pilotsim.io.hdf5 import Dataset

    unit = "s" if g.variable == "tau" else "1"
    return {"time": Dataset(g.t, "s", ("time",)),
            g.variable: Dataset(g.value, unit, ("time",), "the schedule's variable along the motion (NaN: undefined)"),
            "gain": Dataset(g.gain, "1", ("time",), "K(t) applied to the TLAM and reflex contributions"),
            "table": Dataset(g.table, "1", (), f"knots [{g.variable} [{unit}], K]"),
            "_attrs": {"source": g.source, "variable": g.variable, "rest_gain": float(g.rest_gain),
                       "interpolation": "linear, saturated outside the knots",
                       "frames_at_rest": int(g.at_rest.sum())}}


def scheduled_point(case, op):
    """The operating point ``op`` of an arm case with the case's gain schedule applied (module
    docstring: a hold, K = rest gain): activations a0 + K (a - a0), reflex gains K kp, K kd. Without
    a schedule ``op`` itself. ``op.info['gain_schedule']`` records K and the source."""
    spec = case.spec.gain_schedule
    if spec is None:
        return op
    K = rest_gain(spec)
    inv = op.info.get("inverse")
    a = np.asarray(op.activations, float)
    if inv is not None:
        a0 = np.asarray(inv.activation_a0[0], float)
        a = np.clip(a0 + K * (a - a0), 0.0, 1.0)
    info = {**op.info, "gain_schedule": {"gain": K, "source": spec.source, "variable": spec.variable,
                                         "why": "a hold: no gap, the variable is undefined -> rest gain"}}
    return dataclasses.replace(op, activations=a, kp=K * op.kp, kd=K * op.kd, info=info)


def require_grip(case, grip_body):
    """A one-line CaseError when a schedule is asked for and the model has no grip body (the
    hand path whose tau the schedule reads is then undefined)."""
    if case.spec.gain_schedule is not None and not grip_body:
        raise CaseError(f"{case.path}: gain_schedule: the model has no grip point, so the hand path's tau "
                        f"(the schedule's variable) is undefined")
