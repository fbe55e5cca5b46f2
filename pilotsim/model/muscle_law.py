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

import functools
import math
from dataclasses import dataclass, replace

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


def make_law_lean(m, *, np_mode: bool):
    """The Pennestri law as one function ``law(xi, vn, a) = f1 f2 a + f3`` of xi = l/L0 - 1 and
    vn = ldot/V0, written so that each argument enters each factor once (for Exudyn's symbolic
    math ``m``, whose expression trees are evaluated without common-subexpression sharing: the
    plain :func:`make_law` tree has ~150 nodes, this one ~50; issue 15, docs/methods.md 5.2).

    Algebraically identical to :func:`make_law` by completing the squares:
    d^2 - 40 d^4 = 1/160 - 40 (d^2 - 1/80)^2 (d = x - 0.95) and, with w = 1/d2,
    0.1 w - 1.1 w^2 = 1/440 - 1.1 (w - 1/22)^2; (x - 0.22)^10 as one power. The rounding
    differs only at the 1e-16 level (a test compares them)."""
    if np_mode:
        def pw(y, k):
            return np.power(y, k)

        def atan(y):
            return np.arctan(y)

        def floor(y):
            return np.maximum(y, D2_FLOOR)
    else:
        def pw(y, k):
            return m.pow(y, m.Real(float(k)))

        def atan(y):
            return m.atan(y)

        def floor(y):
            return m.max(y, m.Real(D2_FLOOR))

    def law(xi, vn, a):
        f1 = m.exp(1.0 / 160.0 - 40.0 * pw(pw(xi + 0.05, 2) - 1.0 / 80.0, 2))
        w = 1.0 / floor(pw(vn - 1.0, 2))
        f2 = 1.6 - 1.6 * m.exp(1.0 / 440.0 - 1.1 * pw(w - 1.0 / 22.0, 2))
        f3 = 1.3 * atan(0.1 * pw(xi + 0.78, 10))
        return f1 * f2 * a + f3
    return law


def muscle_force(l, ldot, a, F0, L0, V0):
    """Muscle tension [N] (numpy reference)."""
    x, v = np.asarray(l) / L0, np.asarray(ldot) / V0
    return F0 * (f1(x) * f2(v) * a + f3(x))


def reflex_activation(a0, l, ldot, l_ref, L0, V0, kp, kd):
    """Total activation a0 + Kp (l - l_ref)/L0 + Kd ldot/V0, saturated to [0, 1] (docs/methods.md 3)."""
    return np.clip(a0 + kp * (l - l_ref) / L0 + kd * ldot / V0, 0.0, 1.0)


def law_values(x, v):
    """(f1, f2, f3) of the law (numpy), the same arithmetic as the first three outputs of
    :func:`law_derivatives` (bit-identical; ~half its cost where no derivative is needed, e.g. the
    forces of a run's history)."""
    x, v = np.asarray(x, float), np.asarray(v, float)
    d = x - 0.95
    F1 = np.exp(d * d - 40.0 * d ** 4)
    d2 = np.maximum((v - 1.0) ** 2, D2_FLOOR)
    F2 = 1.6 - 1.6 * np.exp(0.1 / d2 - 1.1 / (d2 * d2))
    F3 = 1.3 * np.arctan(0.1 * (x - 0.22) ** 10)
    return F1, F2, F3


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


# =============================================================================== law choice
# (issue 15) A muscle's law is a per-muscle choice in the model file (``law:``): the Pennestri
# law above on the whole musculotendon length, or the Hill model of Thelen (2003) with fibre
# length, pennation at constant thickness and a rigid or compliant tendon. Every law is written
# NORMALISED (force / F0): the backend multiplies by F0 (the connector's ``stiffness``), so
# switching muscles off (F0 = 0) and strength scaling work the same for every law.

#: Thelen 2003 curve constants (D. G. Thelen, "Adjustment of muscle mechanics model parameters to
#: simulate dynamic contractions in older adults", J Biomech Eng 125(1):70-77, 2003,
#: doi:10.1115/1.1531112; young-adult values), as OpenSim 4.6's ``Thelen2003Muscle`` uses them for its
#: defaults (read from the opensim 4.6 wheel: FmaxTendonStrain 0.04, FmaxMuscleStrain 0.6,
#: KshapeActive 0.45, KshapePassive 5, Af 0.25, Flen 1.4). Tendon toe region (Thelen 2003 eq. 3):
#: eps_toe = 0.609 eps0T, k_toe = 3, F_toe = 0.33, k_lin = 1.712 / eps0T.
THELEN2003_DEFAULTS = {"gamma": 0.45, "kPE": 5.0, "eps0M": 0.6, "eps0T": 0.04, "Af": 0.25, "Flen": 1.4}
TENDON_TOE = {"ratio": 0.609, "k_toe": 3.0, "F_toe": 0.33, "k_lin_eps": 1.712}

#: the rigid-tendon fibre projection w = l - Lts is floored at this fraction of Lopt (a fibre
#: shorter than 1 % of its optimal length is outside every curve's range; there fl ~ 0)
W_FLOOR = 0.01


@dataclass(frozen=True)
class Pennestri2007:
    """Pennestri et al. 2007 on the musculotendon length: x = l / L0, v = ldot / V0."""

    L0: float
    V0: float
    kind: str = "pennestri2007"

    def scaled(self, kL: float) -> "Pennestri2007":
        return Pennestri2007(self.L0 * kL, self.V0)


@dataclass(frozen=True)
class Thelen2003:
    """Thelen 2003 Hill model: contractile element with the Gaussian active force-length curve,
    the exponential passive curve and Thelen's force-velocity curve (inverted to give force from
    velocity), pennation at constant thickness h = Lopt sin(alpha0), and a tendon (``rigid``: its
    length is Lts; ``compliant``: Thelen's toe + linear force-strain curve, the fibre length from
    the force equilibrium at each evaluation, no fibre state).

    Lopt, Lts [m]; alpha0 pennation at Lopt [rad]; vmax [Lopt/s]."""

    Lopt: float
    Lts: float
    alpha0: float
    vmax: float
    tendon: str = "rigid"
    gamma: float = THELEN2003_DEFAULTS["gamma"]
    kPE: float = THELEN2003_DEFAULTS["kPE"]
    eps0M: float = THELEN2003_DEFAULTS["eps0M"]
    eps0T: float = THELEN2003_DEFAULTS["eps0T"]
    Af: float = THELEN2003_DEFAULTS["Af"]
    Flen: float = THELEN2003_DEFAULTS["Flen"]
    kind: str = "thelen2003"

    @property
    def h(self) -> float:
        return self.Lopt * math.sin(self.alpha0)

    @property
    def L0(self) -> float:
        """Musculotendon length with the fibre at Lopt and a slack tendon (reflex/normalisation)."""
        return self.Lopt * math.cos(self.alpha0) + self.Lts

    @property
    def V0(self) -> float:
        return self.vmax * self.Lopt

    def scaled(self, kL: float) -> "Thelen2003":
        return replace(self, Lopt=self.Lopt * kL, Lts=self.Lts * kL)


def _wh(m, np_mode):
    """where(cond, a, b) for numpy or exudyn.symbolic (IfThenElse needs symbolic Reals)."""
    if np_mode:
        return np.where

    def w(c, a, b):
        a = m.Real(a) if isinstance(a, (int, float)) else a
        b = m.Real(b) if isinstance(b, (int, float)) else b
        return m.IfThenElse(c, a, b)
    return w


def thelen_curves(m, law: Thelen2003, *, np_mode: bool):
    """(fl, fpe, fv, ft) of a Thelen2003 law written with math module ``m`` (one definition for
    numpy and Exudyn symbolic). fl(lm~) = exp(-(lm~ - 1)^2 / gamma);
    fpe(lm~) = (exp(kPE (lm~ - 1)/eps0M) - 1) / (exp(kPE) - 1) for lm~ > 1, else 0;
    fv(v~), v~ = fibre velocity / (vmax Lopt), from Thelen's eq. solved for the force:
    shortening f = (1 + v~)/(1 - v~/Af) (>= 0; 0 beyond vmax), lengthening
    f = (Flen v~ + c)/(v~ + c), c = (Flen - 1)/(2 + 2/Af) (-> Flen for fast stretch);
    ft(eps) = F_toe (exp(k_toe eps/eps_toe) - 1)/(exp(k_toe) - 1) for 0 < eps <= eps_toe,
    k_lin (eps - eps_toe) + F_toe above, 0 for a slack tendon."""
    wh = _wh(m, np_mode)
    g, kPE, e0, Af, Flen = law.gamma, law.kPE, law.eps0M, law.Af, law.Flen
    c = (Flen - 1.0) / (2.0 + 2.0 / Af)
    etoe = TENDON_TOE["ratio"] * law.eps0T
    ktoe, Ftoe, klin = TENDON_TOE["k_toe"], TENDON_TOE["F_toe"], TENDON_TOE["k_lin_eps"] / law.eps0T
    mx = np.maximum if np_mode else (lambda a, b: m.max(a, m.Real(b) if isinstance(b, float) else b))

    def fl(x):
        return m.exp(-(x - 1.0) * (x - 1.0) / g)

    def fpe(x):
        return wh(x > 1.0, (m.exp(kPE * (x - 1.0) / e0) - 1.0) / (math.exp(kPE) - 1.0), 0.0)

    def fv(v):
        vs = mx(v, -1.0)  # beyond vmax in shortening: no force
        return wh(v > 0.0, (Flen * v + c) / (v + c), (1.0 + vs) / (1.0 - vs / Af))

    def ft(e):
        toe = Ftoe * (m.exp(ktoe * e / etoe) - 1.0) / (math.exp(ktoe) - 1.0)
        return wh(e > etoe, klin * (e - etoe) + Ftoe, wh(e > 0.0, toe, 0.0))

    return fl, fpe, fv, ft


def thelen_curve_derivatives(law: Thelen2003, x, v, e=None):
    """Closed-form d/dx of fl and fpe, d/dv of fv (at v = 0 exactly the MEAN of the one-sided
    slopes 1 + 1/Af and 2 + 2/Af: the fundamental of a small sine through the kink, its describing
    function), d/de of ft (numpy)."""
    g, kPE, e0, Af, Flen = law.gamma, law.kPE, law.eps0M, law.Af, law.Flen
    c = (Flen - 1.0) / (2.0 + 2.0 / Af)
    x, v = np.asarray(x, float), np.asarray(v, float)
    dfl = -2.0 * (x - 1.0) / g * np.exp(-(x - 1.0) ** 2 / g)
    dfpe = np.where(x > 1.0, kPE / e0 * np.exp(kPE * (x - 1.0) / e0) / (math.exp(kPE) - 1.0), 0.0)
    d_short = np.where(v > -1.0, (1.0 + 1.0 / Af) / (1.0 - np.maximum(v, -1.0) / Af) ** 2, 0.0)
    d_long = c * (Flen - 1.0) / (np.maximum(v, 0.0) + c) ** 2
    dfv = np.where(v > 0.0, d_long, np.where(v < 0.0, d_short, 0.5 * (d_short + d_long)))
    if e is None:
        return dfl, dfpe, dfv
    e = np.asarray(e, float)
    etoe = TENDON_TOE["ratio"] * law.eps0T
    ktoe, Ftoe, klin = TENDON_TOE["k_toe"], TENDON_TOE["F_toe"], TENDON_TOE["k_lin_eps"] / law.eps0T
    dft = np.where(e > etoe, klin, np.where(e > 0.0, Ftoe * ktoe / etoe * np.exp(ktoe * e / etoe)
                                            / (math.exp(ktoe) - 1.0), 0.0))
    return dfl, dfpe, dfv, dft


def thelen_rigid_symbolic(m, law: Thelen2003, l, ldot, a, *, np_mode: bool):
    """Normalised force F/F0 of a rigid-tendon Thelen2003 muscle at musculotendon length ``l`` and
    rate ``ldot``, activation ``a``: w = max(l - Lts, 0.01 Lopt), lm = sqrt(w^2 + h^2), cos(alpha)
    = w/lm, fibre velocity = ldot cos(alpha), f = (a fl fv + fpe) cos(alpha) (force along the
    tendon). Written once for numpy and Exudyn symbolic."""
    fl, fpe, fv, _ = thelen_curves(m, law, np_mode=np_mode)
    mx = np.maximum if np_mode else (lambda p, q: m.max(p, m.Real(q)))
    w = mx(l - law.Lts, W_FLOOR * law.Lopt)
    lm = m.sqrt(w * w + law.h * law.h)
    ca = w / lm
    x = lm / law.Lopt
    v = ldot * ca / law.V0
    return (a * fl(x) * fv(v) + fpe(x)) * ca


def _thelen_rigid(law, l, ld, a):
    """(f, df/dl, df/dldot, df/da) of the rigid-tendon law (numpy, closed form)."""
    fl, fpe, fv, _ = thelen_curves(np, law, np_mode=True)
    l, ld, a = np.broadcast_arrays(np.asarray(l, float), np.asarray(ld, float), np.asarray(a, float))
    wraw = l - law.Lts
    floor = wraw <= W_FLOOR * law.Lopt
    w = np.maximum(wraw, W_FLOOR * law.Lopt)
    lm = np.sqrt(w * w + law.h ** 2)
    ca = w / lm
    x = lm / law.Lopt
    v = ld * ca / law.V0
    FL, FPE, FV = fl(x), fpe(x), fv(v)
    dfl, dfpe, dfv = thelen_curve_derivatives(law, x, v)
    P = a * FL * FV + FPE
    f = P * ca
    # d/dl: dlm/dl = cos(alpha), dcos/dl = h^2/lm^3 (0 on the floor, where w does not move)
    dca = np.where(floor, 0.0, law.h ** 2 / lm ** 3)
    dlm = np.where(floor, 0.0, ca)
    dx = dlm / law.Lopt
    dv = ld * dca / law.V0
    dPdl = (a * dfl * FV + dfpe) * dx + a * FL * dfv * dv
    dfdl = dPdl * ca + P * dca
    dfdld = a * FL * dfv * ca * ca / law.V0
    dfda = FL * FV * ca
    return f, dfdl, dfdld, dfda


def _thelen_rigid_force_scalar(law, l, ld, a, curves=None):
    """f of :func:`_thelen_rigid` for ONE muscle in plain floats (the user functions' force-only
    call: 2.3 us against 63 us for the numpy form on size-1 arrays; equal to 1e-14,
    tests/test_wrap_fast.py)."""
    fl, _, fpe, _, fv, _, _, _ = curves or _scalar_curves(law)
    w = max(l - law.Lts, W_FLOOR * law.Lopt)
    lm = math.sqrt(w * w + law.h ** 2)
    ca = w / lm
    x = lm / law.Lopt
    return (a * fl(x) * fv(ld * ca / law.V0) + fpe(x)) * ca


#: compliant tendon: equilibrium solved to |residual| < COMPLIANT_TOL (normalised force) by a
#: safeguarded Newton iteration in the fibre projection w (bisection when Newton leaves the bracket)
COMPLIANT_TOL = 1e-12
COMPLIANT_ITERS = 80


@functools.lru_cache(maxsize=256)
def _scalar_curves(law):
    """(fl, fpe, fv, ft) and their derivatives as plain-float functions (the compliant tendon's
    equilibrium is solved per muscle in scalar arithmetic: 10-50x faster than numpy on size-1
    arrays); the same formulas as :func:`thelen_curves` / :func:`thelen_curve_derivatives`, which a
    test checks them against."""
    g, kPE, e0, Af, Flen = law.gamma, law.kPE, law.eps0M, law.Af, law.Flen
    c = (Flen - 1.0) / (2.0 + 2.0 / Af)
    etoe = TENDON_TOE["ratio"] * law.eps0T
    ktoe, Ftoe, klin = TENDON_TOE["k_toe"], TENDON_TOE["F_toe"], TENDON_TOE["k_lin_eps"] / law.eps0T
    ekpe, ektoe = math.exp(kPE) - 1.0, math.exp(ktoe) - 1.0
    exp = math.exp

    def fl(x):
        return exp(-(x - 1.0) ** 2 / g)

    def dfl(x):
        return -2.0 * (x - 1.0) / g * exp(-(x - 1.0) ** 2 / g)

    def fpe(x):
        return (exp(kPE * (x - 1.0) / e0) - 1.0) / ekpe if x > 1.0 else 0.0

    def dfpe(x):
        return kPE / e0 * exp(kPE * (x - 1.0) / e0) / ekpe if x > 1.0 else 0.0

    def fv(v):
        if v > 0.0:
            return (Flen * v + c) / (v + c)
        vs = max(v, -1.0)
        return (1.0 + vs) / (1.0 - vs / Af)

    def dfv(v):
        if v > 0.0:
            return c * (Flen - 1.0) / (v + c) ** 2
        if v < 0.0:
            return (1.0 + 1.0 / Af) / (1.0 - v / Af) ** 2 if v > -1.0 else 0.0
        return 0.5 * ((1.0 + 1.0 / Af) + (Flen - 1.0) / c)

    def ft(e):
        if e > etoe:
            return klin * (e - etoe) + Ftoe
        return Ftoe * (exp(ktoe * e / etoe) - 1.0) / ektoe if e > 0.0 else 0.0

    def dft(e):
        if e > etoe:
            return klin
        return Ftoe * ktoe / etoe * exp(ktoe * e / etoe) / ektoe if e > 0.0 else 0.0

    return fl, dfl, fpe, dfpe, fv, dfv, ft, dft


def _compliant_solve_scalar(law, l, a, share, ld, curves=None):
    """(w, slack, G_w) for ONE muscle: the fibre projection w solving
    ft((l - w - Lts)/Lts) = (a fl fv(v) + fpe) cos(alpha), v = share ldot cos(alpha) / V0, by
    Newton's method with the analytic slope G_w, safeguarded by bisection in the bracket
    [0.01 Lopt, l - Lts] (slack tendon at the top: residual <= 0; near-zero fibre at the bottom:
    residual > 0). A path shorter than Lts + 0.01 Lopt leaves the tendon slack: no force."""
    fl, dfl, fpe, dfpe, fv, dfv, ft, dft = curves or _scalar_curves(law)
    Lopt, Lts, V0 = law.Lopt, law.Lts, law.V0
    h2 = law.h ** 2
    lo, hi = W_FLOOR * Lopt, l - Lts
    if hi <= lo:
        return lo, True, -1.0
    sv = share * ld / V0

    def G(w):
        lm = math.sqrt(w * w + h2)
        ca = w / lm
        x = lm / Lopt
        v = sv * ca
        e = (l - w - Lts) / Lts
        FL, FV, FP = fl(x), fv(v), fpe(x)
        P = a * FL * FV + FP
        dca = h2 / lm ** 3
        dP = (a * dfl(x) * FV + dfpe(x)) * ca / Lopt + a * FL * dfv(v) * sv * dca
        return ft(e) - P * ca, -dft(e) / Lts - (dP * ca + P * dca)

    # start: fibre at the length where the tendon carries the isometric fibre force at Lopt
    w = min(max(hi - Lts * law.eps0T * min(a + 0.05, 1.0), lo), hi)
    gw = -1.0
    for _ in range(COMPLIANT_ITERS):
        g, gw = G(w)
        if abs(g) < COMPLIANT_TOL:
            break
        if g > 0:
            lo = w
        else:
            hi = w
        wn = w - g / gw if gw != 0.0 else 0.5 * (lo + hi)
        if not (lo < wn < hi):
            wn = 0.5 * (lo + hi)
        if hi - lo < 1e-16:
            break
        w = wn
    return w, False, gw


def _compliant_scalar(law, l, ld, a, curves=None, derivatives=True):
    """(f, df/dl, df/dldot, df/da) of the compliant law for ONE muscle (plain floats). The
    derivatives follow from the implicit function theorem at the solved equilibrium G(w) = 0:
    dw/dx = -G_x / G_w with G_l = ft'/Lts, G_ldot = -a fl fv' (s cos(alpha)/V0) cos(alpha),
    G_a = -fl fv cos(alpha), and f = ft(e), e = (l - w - Lts)/Lts. The velocity share s is held
    fixed in these partials; at ldot != 0 its own change with l and a is added (df/ds times ds/dl,
    ds/da by central differences of the static share), so the derivatives are exact everywhere up
    to that difference's error."""
    curves = curves or _scalar_curves(law)
    fl, dfl, fpe, dfpe, fv, dfv, ft, dft = curves
    Lts = law.Lts

    def static_share(ll, aa):
        # the fibre's share of the path velocity from the static equilibrium: dw/dl = -G_l / G_w,
        # G_l = ft'/Lts (implicit function theorem), clipped to [0, 1]
        ws_, slack_, gw_ = _compliant_solve_scalar(law, ll, aa, 0.0, 0.0, curves)
        e_ = (ll - ws_ - Lts) / Lts
        return ws_, slack_, gw_, (min(max((dft(e_) / Lts) / -gw_, 0.0), 1.0) if gw_ < 0 else 1.0)
    ws, slack, gw, share = static_share(l, a)
    if slack:
        return 0.0, 0.0, 0.0, 0.0
    w = ws
    if ld != 0.0:
        w, _, gw = _compliant_solve_scalar(law, l, a, share, ld, curves)
    e = (l - w - Lts) / Lts
    f = ft(e)
    if not derivatives:
        return f, 0.0, 0.0, 0.0
    if gw == 0.0:
        gw = -1e-300
    lm = math.sqrt(w * w + law.h ** 2)
    ca = w / lm
    x = lm / law.Lopt
    v = share * ld * ca / law.V0
    FL, FV = fl(x), fv(v)
    kt = dft(e) / Lts
    G_l = kt
    G_ld = -a * FL * dfv(v) * (share * ca / law.V0) * ca
    G_a = -FL * FV * ca
    dfdl, dfdld, dfda = kt * (1.0 + G_l / gw), kt * (G_ld / gw), kt * (G_a / gw)
    if ld != 0.0:
        # the share's own change with l and a (central differences of the static share, step
        # 1e-7 Lopt / 1e-7): df/ds = kt G_s / G_w, G_s = -a fl fv' (ldot cos(alpha)/V0) cos(alpha)
        G_s = -a * FL * dfv(v) * (ld * ca / law.V0) * ca
        dfds = kt * G_s / gw
        hl, ha = 1e-7 * law.Lopt, 1e-7
        dsdl = (static_share(l + hl, a)[3] - static_share(l - hl, a)[3]) / (2 * hl)
        dsda = (static_share(l, a + ha)[3] - static_share(l, a - ha)[3]) / (2 * ha)
        dfdl += dfds * dsdl
        dfda += dfds * dsda
    return f, dfdl, dfdld, dfda


# ------------------------------------------------ compliant tendon, force only (numba optional)
# Issue 15 (speed): the force-only evaluation of the compliant law (the path object's force user
# function calls it for every muscle at every Newton iteration) as one scalar kernel, compiled by
# numba where it is installed: the same formulas and iteration as _compliant_scalar(derivatives=
# False) with _scalar_curves (equal to 1e-12, tests/test_wrap_fast.py): 1.8 us per muscle with
# numba against 39 us for _compliant_scalar.
from pilotsim.jit import njit as _njit  # noqa: E402


@functools.lru_cache(maxsize=256)
def _compliant_params(law):
    g, kPE, e0, Af, Flen = law.gamma, law.kPE, law.eps0M, law.Af, law.Flen
    c = (Flen - 1.0) / (2.0 + 2.0 / Af)
    etoe = TENDON_TOE["ratio"] * law.eps0T
    return (g, kPE, e0, Af, Flen, c, etoe, TENDON_TOE["k_toe"], TENDON_TOE["F_toe"],
            TENDON_TOE["k_lin_eps"] / law.eps0T, math.exp(kPE) - 1.0, math.exp(TENDON_TOE["k_toe"]) - 1.0,
            law.Lopt, law.Lts, law.V0, law.h ** 2, law.eps0T, W_FLOOR * law.Lopt, COMPLIANT_TOL, COMPLIANT_ITERS)


@_njit(cache=True)
def _cmp_G(pr, w, l, a, sv):
    g, kPE, e0, Af, Flen, c, etoe, ktoe, Ftoe, klin, ekpe, ektoe, Lopt, Lts, V0, h2 = pr[:16]
    lm = math.sqrt(w * w + h2)
    ca = w / lm
    x = lm / Lopt
    v = sv * ca
    e = (l - w - Lts) / Lts
    FL = math.exp(-(x - 1.0) ** 2 / g)
    dFL = -2.0 * (x - 1.0) / g * math.exp(-(x - 1.0) ** 2 / g)
    FP = (math.exp(kPE * (x - 1.0) / e0) - 1.0) / ekpe if x > 1.0 else 0.0
    dFP = kPE / e0 * math.exp(kPE * (x - 1.0) / e0) / ekpe if x > 1.0 else 0.0
    if v > 0.0:
        FV = (Flen * v + c) / (v + c)
        dFV = c * (Flen - 1.0) / (v + c) ** 2
    else:
        vs = max(v, -1.0)
        FV = (1.0 + vs) / (1.0 - vs / Af)
        if v < 0.0:
            dFV = (1.0 + 1.0 / Af) / (1.0 - v / Af) ** 2 if v > -1.0 else 0.0
        else:
            dFV = 0.5 * ((1.0 + 1.0 / Af) + (Flen - 1.0) / c)
    if e > etoe:
        FT, dFT = klin * (e - etoe) + Ftoe, klin
    elif e > 0.0:
        FT = Ftoe * (math.exp(ktoe * e / etoe) - 1.0) / ektoe
        dFT = Ftoe * ktoe / etoe * math.exp(ktoe * e / etoe) / ektoe
    else:
        FT, dFT = 0.0, 0.0
    P = a * FL * FV + FP
    dca = h2 / lm ** 3
    dP = (a * dFL * FV + dFP) * ca / Lopt + a * FL * dFV * sv * dca
    return FT - P * ca, -dFT / Lts - (dP * ca + P * dca), dFT, FT


@_njit(cache=True)
def _cmp_solve(pr, l, a, share, ld):
    """_compliant_solve_scalar: (w, slack, G_w, ft'(e), ft(e))."""
    Lts, V0, eps0T, wfloor, tol, iters = pr[13], pr[14], pr[16], pr[17], pr[18], pr[19]
    lo, hi = wfloor, l - Lts
    if hi <= lo:
        return lo, True, -1.0, 0.0, 0.0
    sv = share * ld / V0
    w = min(max(hi - Lts * eps0T * min(a + 0.05, 1.0), lo), hi)
    gw, dft, ft = -1.0, 0.0, 0.0
    for _ in range(int(iters)):
        gg, gw, dft, ft = _cmp_G(pr, w, l, a, sv)
        if abs(gg) < tol:
            break
        if gg > 0:
            lo = w
        else:
            hi = w
        wn = w - gg / gw if gw != 0.0 else 0.5 * (lo + hi)
        if not (lo < wn < hi):
            wn = 0.5 * (lo + hi)
        if hi - lo < 1e-16:
            break
        w = wn
    return w, False, gw, dft, ft


@_njit(cache=True)
def _compliant_force_kernel(pr, l, ld, a):
    """f of _compliant_scalar(..., derivatives=False)."""
    Lts = pr[13]
    ws, slack, gw, _, _ = _cmp_solve(pr, l, a, 0.0, 0.0)
    if slack:
        return 0.0
    e_ = (l - ws - Lts) / Lts
    etoe, ktoe, Ftoe, klin, ektoe = pr[6], pr[7], pr[8], pr[9], pr[11]
    if e_ > etoe:
        dft = klin
    elif e_ > 0.0:
        dft = Ftoe * ktoe / etoe * math.exp(ktoe * e_ / etoe) / ektoe
    else:
        dft = 0.0
    share = min(max((dft / Lts) / -gw, 0.0), 1.0) if gw < 0 else 1.0
    w = ws
    if ld != 0.0:
        w, _, _, _, _ = _cmp_solve(pr, l, a, share, ld)
    e = (l - w - Lts) / Lts
    if e > etoe:
        return klin * (e - etoe) + Ftoe
    return Ftoe * (math.exp(ktoe * e / etoe) - 1.0) / ektoe if e > 0.0 else 0.0


def _thelen_compliant_force(law, l, ld, a):
    """Normalised force of the compliant-tendon law (no fibre state), per element: the fibre takes
    the share s = dw/dl of the musculotendon velocity that the static (fv = 1) equilibrium implies
    (s = kT / (kT + kF), the tendon and fibre stiffnesses in series at the static solution, from
    the implicit function theorem, clipped to [0, 1]), fibre velocity = s ldot cos(alpha); the
    equilibrium is then solved again with fv at that velocity and the force is the tendon's."""
    l, ld, a = np.broadcast_arrays(np.asarray(l, float), np.asarray(ld, float), np.asarray(a, float))
    curves = _scalar_curves(law)
    out = np.array([_compliant_scalar(law, float(x), float(y), float(z), curves, derivatives=False)[0]
                    for x, y, z in zip(l.ravel(), ld.ravel(), a.ravel())])
    return out.reshape(l.shape) if l.shape else out[0]


def _thelen_compliant(law, l, ld, a):
    """(f, df/dl, df/dldot, df/da) of the compliant law (per element; implicit-function-theorem
    derivatives, :func:`_compliant_scalar`)."""
    l, ld, a = np.broadcast_arrays(np.asarray(l, float), np.asarray(ld, float), np.asarray(a, float))
    curves = _scalar_curves(law)
    out = np.array([_compliant_scalar(law, float(x), float(y), float(z), curves)
                    for x, y, z in zip(l.ravel(), ld.ravel(), a.ravel())]).reshape(*l.shape, 4)
    return tuple(np.moveaxis(out, -1, 0))


def _pennestri(law, l, ld, a):
    F1, F2, F3, dF1, dF2, dF3 = law_derivatives(np.asarray(l, float) / law.L0, np.asarray(ld, float) / law.V0)
    a = np.asarray(a, float)
    return (F1 * F2 * a + F3, (F2 * dF1 * a + dF3) / law.L0, F1 * dF2 * a / law.V0, F1 * F2)


def evaluate(law, l, ld, a, *, derivatives: bool = True):
    """Normalised force f = F/F0 of one muscle's law (numpy; arrays broadcast) and, with
    ``derivatives``, (f, df/dl [1/m], df/dldot [s/m], df/da)."""
    if law.kind == "pennestri2007":
        out = _pennestri(law, l, ld, a)
    elif law.tendon != "rigid" and isinstance(l, float) and isinstance(ld, float) and isinstance(a, float):
        out = _compliant_scalar(law, l, ld, a, _scalar_curves(law), derivatives=derivatives)  # user functions
    elif law.tendon == "rigid":
        out = _thelen_rigid(law, l, ld, a)
    else:
        if not derivatives:
            return _thelen_compliant_force(law, l, ld, a)
        out = _thelen_compliant(law, l, ld, a)
    return out if derivatives else out[0]


def is_linear_in_activation(law) -> bool:
    """F(a) = F(0) + a (F(1) - F(0)) exactly (Pennestri, rigid-tendon Thelen: the inverse chain's
    activation matrix is then exact); a compliant tendon is not."""
    return law.kind == "pennestri2007" or law.tendon == "rigid"


class LawSet:
    """The laws of a list of muscles, evaluated together (vectorised per group of one law kind
    and parameters: every Thelen muscle has its own parameters, so it is its own group)."""

    def __init__(self, laws):
        self.laws = list(laws)
        pen = [i for i, lw in enumerate(self.laws) if lw.kind == "pennestri2007"]
        self.pen = np.array(pen, int)
        self.pL0 = np.array([self.laws[i].L0 for i in pen], float)
        self.pV0 = np.array([self.laws[i].V0 for i in pen], float)
        self.other = [i for i, lw in enumerate(self.laws) if lw.kind != "pennestri2007"]

    def __len__(self):
        return len(self.laws)

    def evaluate(self, l, ld, a, *, derivatives: bool = True):
        """Normalised (f, df/dl, df/dldot, df/da) per muscle (arrays (nm,)); without
        ``derivatives`` only f."""
        l, ld, a = (np.asarray(x, float) for x in (l, ld, a))
        n = len(self.laws)
        out = np.zeros((4, n))
        if len(self.pen):
            p = self.pen
            F1, F2, F3, dF1, dF2, dF3 = law_derivatives(l[p] / self.pL0, ld[p] / self.pV0)
            out[0, p] = F1 * F2 * a[p] + F3
            if derivatives:
                out[1, p] = (F2 * dF1 * a[p] + dF3) / self.pL0
                out[2, p] = F1 * dF2 * a[p] / self.pV0
                out[3, p] = F1 * F2
        for i in self.other:
            if derivatives:
                out[:, i] = [float(np.asarray(y)) for y in evaluate(self.laws[i], l[i], ld[i], a[i])]
            elif self.laws[i].tendon == "rigid":
                out[0, i] = _thelen_rigid_force_scalar(self.laws[i], float(l[i]), float(ld[i]), float(a[i]))
            elif self.laws[i].kind == "thelen2003":
                out[0, i] = _compliant_force_kernel(_compliant_params(self.laws[i]), float(l[i]), float(ld[i]), float(a[i]))
            else:
                out[0, i] = float(evaluate(self.laws[i], l[i], ld[i], a[i], derivatives=False))
        return out if derivatives else out[0]


def law_of(muscle):
    """The law object of an assembled muscle (Pennestri on its L0, V0 when none is attached)."""
    law = getattr(muscle, "law", None)
    return law if law is not None else Pennestri2007(float(muscle.L0), float(muscle.V0))


def force_of(muscle, l, ld, a):
    """Muscle tension [N] of an assembled muscle (numpy)."""
    return muscle.F0 * evaluate(law_of(muscle), l, ld, a, derivatives=False)


def law_from_spec(m):
    """The law of a model-file muscle (:class:`pilotsim.model.spec.MuscleSpec`), unscaled."""
    if m.law == "pennestri2007":
        return Pennestri2007(float(m.L0_m), float(m.V0_m_s))
    h, c = m.hill, m.hill.curves
    return Thelen2003(float(h.Lopt_m), float(h.Lts_m), math.radians(h.pennation_deg), float(h.vmax_Lopt_s),
                      h.tendon, gamma=c.gamma, kPE=c.kPE, eps0M=c.eps0M, eps0T=c.eps0T, Af=c.Af, Flen=c.Flen)
