"""Time to closure of a gap, tau(t), of a recorded or prescribed motion (issue 17).

General tau theory (Lee DN (1998) Guiding movement by coupling taus, Ecological Psychology
10(3-4):221-250; applied to flight control by Padfield GD (2011) The tau of flight control,
Aeronautical Journal 115(1171):521-556): for a gap g(t) >= 0 between the current state and the
goal of a movement, tau(t) = g / (dg/dt), negative while the gap closes and -> 0 at closure;
dtau/dt (constant during a constant-deceleration approach: 0.5; < 0.5 a soft, > 0.5 a hard
stop, Padfield 2011).

Here a motion x(t) (a lever angle, or a point's path (T, d)) is split into movements: maximal runs
of frames whose speed exceeds ``rest_fraction`` x the peak speed (a numerical segmentation
threshold, not a physiological value) and, for a scalar motion, whose direction does not change.
A movement's goal is the state at the speed minimum that ends it; g = |x_goal - x(t)|; dg/dt and dtau/dt are central
differences. Frames outside movements get NaN.

The gain schedule K(tau) of the TLAM and reflex contributions (a = a0 + K(tau) (V_TLAM b + a_r),
docs/methods.md 3) is applied by :mod:`pilotsim.stages.gain_schedule` to this tau when a case gives
one; no published form of K(tau) for these gains was found (searched: Padfield 2011; Lu, Jump,
Padfield 2018 J Guid Control Dyn 41(4):904-915, which couple the motion's tau to an intrinsic tau
guide, not a muscle gain), so pilotsim ships no schedule.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pilotsim.errors import DataError

#: frames slower than this fraction of the peak speed are "at rest" (segmentation threshold)
REST_FRACTION = 0.05


@dataclass
class Tau:
    t: np.ndarray
    gap: np.ndarray              # (T,) |x_goal - x| (units of x); NaN at rest
    tau_s: np.ndarray            # (T,) g / (dg/dt) [s]; NaN at rest
    tau_dot: np.ndarray          # (T,) d tau / dt [1]
    movements: list              # [(i_start, i_end)] frame indices (inclusive)


def time_to_closure(t, x, *, rest_fraction: float = REST_FRACTION, where: str = "motion") -> Tau:
    """tau(t) of motion ``x`` ((T,) or (T, d)) sampled at times ``t`` (module docstring)."""
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    X = x[:, None] if x.ndim == 1 else x
    if X.shape[0] != t.shape[0] or t.shape[0] < 3:
        raise DataError(f"{where}: tau needs >= 3 samples of the motion at the given times")
    if not (0 < rest_fraction < 1):
        raise DataError(f"{where}: rest_fraction must be in (0, 1), got {rest_fraction}")
    V = np.gradient(X, t, axis=0)
    speed = np.linalg.norm(V, axis=1)
    vmax = float(np.nanmax(speed))
    n = len(t)
    gap = np.full(n, np.nan)
    tau = np.full(n, np.nan)
    taud = np.full(n, np.nan)
    if not vmax > 0:
        return Tau(t, gap, tau, taud, [])
    moving = speed > rest_fraction * vmax
    sign = np.sign(V[:, 0]) if X.shape[1] == 1 else np.ones(n)
    runs, i = [], 0
    while i < n:
        if not moving[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and moving[j + 1] and sign[j + 1] == sign[i]:
            j += 1
        if j - i >= 2:
            runs.append((i, j))
        i = j + 1
    for i, j in runs:
        # the goal: where the movement stops: the speed minimum after the run's last frame
        end = min(j + 1, n - 1)
        while end + 1 < n and speed[end + 1] <= speed[end]:
            end += 1
        g = np.linalg.norm(X[end] - X[i:j + 1], axis=1)
        gd = np.gradient(g, t[i:j + 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            tt = np.where(gd < 0, g / gd, np.nan)
        gap[i:j + 1] = g
        tau[i:j + 1] = tt
        taud[i:j + 1] = np.gradient(tt, t[i:j + 1])
    return Tau(t, gap, tau, taud, runs)
