"""Hill-type muscle law of Pennestri et al. (2007), J Biomech 40(6):1350-1361 (docs/methods.md 1.4).

    f_m(x, v, a) = F0 (f1(x) f2(v) a + f3(x)),  x = l / L0,  v = ldot / V0
    f1(x) = exp((x - 0.95)^2 - 40 (x - 0.95)^4)
    f2(v) = 1.6 - 1.6 exp(0.1 / (v - 1)^2 - 1.1 / (v - 1)^4)
    f3(x) = 1.3 atan(0.1 (x - 0.22)^10)

f2 has a removable singularity at v = 1 (its limit is 1.6); pilotsim evaluates it with
(v - 1)^2 floored at 1e-4 (only |v - 1| < 0.01 is affected, where f2 = 1.6 to machine precision).
The law is meant for |v| < 1: it is symmetric about v = 1, so it is not physical for v > 1.

The same source serves numpy and Exudyn's symbolic math (argument ``m``), so the symbolic user
function used in simulations is the numpy reference by construction; a test checks them equal.
"""
from __future__ import annotations

import numpy as np

D2_FLOOR = 1e-4


def make_law(m, *, np_mode: bool):
    """Return (f1, f2, f3) written with math module ``m`` (numpy or exudyn.symbolic)."""
    if np_mode:
        def atan(y):
            return np.arctan(y)

        def mx(a, b):
            return np.maximum(a, b)
    else:
        def atan(y):
            return m.atan2(y, m.Real(1.0))

        def mx(a, b):
            return m.max(a, m.Real(b) if isinstance(b, float) else b)

    def f1(x):
        d = x - 0.95
        return m.exp(d * d - 40.0 * d * d * d * d)

    def f2(v):
        d2 = mx((v - 1.0) * (v - 1.0), D2_FLOOR)
        return 1.6 - 1.6 * m.exp(0.1 / d2 - 1.1 / (d2 * d2))

    def f3(x):
        y = x - 0.22
        y2 = y * y
        y10 = y2 * y2 * y2 * y2 * y2
        return 1.3 * atan(0.1 * y10)

    return f1, f2, f3


f1, f2, f3 = make_law(np, np_mode=True)


def muscle_force(l, ldot, a, F0, L0, V0):
    """Muscle tension [N] (numpy reference)."""
    x, v = np.asarray(l) / L0, np.asarray(ldot) / V0
    return F0 * (f1(x) * f2(v) * a + f3(x))


def reflex_activation(a0, l, ldot, l_ref, L0, V0, kp, kd):
    """Total activation a0 + Kp (l - l_ref)/L0 + Kd ldot/V0, saturated to [0, 1] (docs/methods.md 3)."""
    return np.clip(a0 + kp * (l - l_ref) / L0 + kd * ldot / V0, 0.0, 1.0)


def law_derivatives(x, v):
    """(f1, f2, f3, f1'(x), f2'(v), f3'(x)) of the law in closed form (numpy).

    f1' = f1 (2 d - 160 d^3), d = x - 0.95;  f3' = 1.3 y^9 / (1 + (0.1 y^10)^2), y = x - 0.22;
    f2' = -1.6 exp(E) dE/dv with E = 0.1/d2 - 1.1/d2^2, d2 = (v - 1)^2 (0 where d2 is floored).
    """
    x, v = np.asarray(x, float), np.asarray(v, float)
    d = x - 0.95
    F1 = np.exp(d * d - 40.0 * d ** 4)
    dF1 = F1 * (2.0 * d - 160.0 * d ** 3)
    d2raw = (v - 1.0) ** 2
    d2 = np.maximum(d2raw, D2_FLOOR)
    E = np.exp(0.1 / d2 - 1.1 / (d2 * d2))
    F2 = 1.6 - 1.6 * E
    dE_dd2 = -0.1 / d2 ** 2 + 2.2 / d2 ** 3
    dF2 = np.where(d2raw > D2_FLOOR, -1.6 * E * dE_dd2 * 2.0 * (v - 1.0), 0.0)
    y = x - 0.22
    F3 = 1.3 * np.arctan(0.1 * y ** 10)
    dF3 = 1.3 * y ** 9 / (1.0 + (0.1 * y ** 10) ** 2)
    return F1, F2, F3, dF1, dF2, dF3


def d_force(l, ldot, a, F0, L0, V0, kp=0.0, kd=0.0):
    """Partial derivatives (dF/dl, dF/dldot) [N/m, N s/m] including the reflex (docs/methods.md 3),
    in closed form (:func:`law_derivatives`); ``kp``/``kd`` are the reflex gains that act (the
    caller decides what the activation clip leaves of them, see
    :func:`pilotsim.backend.exudyn_backend.reflex_gain_factor`)."""
    F1, F2, F3, dF1, dF2, dF3 = law_derivatives(np.asarray(l) / L0, np.asarray(ldot) / V0)
    dFdl = F0 * (F2 * (dF1 * a + F1 * kp) + dF3) / L0
    dFdv = F0 * F1 * (dF2 * a + F2 * kd) / V0
    return dFdl, dFdv
