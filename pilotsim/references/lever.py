"""Conversion of a published pilot model to a lever-rotation transfer function (docs/methods.md 7).

A hand-acceleration model H(s) (seat acceleration a -> absolute hand acceleration) gives the
hand acceleration relative to the seat, (H - 1) a; divided by the lever length L and
integrated twice it is the lever rotation. The pilot compensates slow drift, so the two
integrators are replaced by stable real poles alpha1, alpha2 close to zero [rad/s]:

    Delta theta(s) / a(s) = (1/L) (H(s) - 1) / ((s - alpha1) (s - alpha2))   [rad/(m/s^2)]

theta is positive when the hand moves up relative to the seat (collective raised).
"""
from __future__ import annotations

import control as ct
import numpy as np

from pilotsim.errors import DataError

from .registry import Reference

_INPUTS = ("acceleration", "displacement")


def to_lever_rotation(ref: Reference, lever_length_m: float, *, alpha=(-0.05, -0.1),
                      input: str = "acceleration", sign: int = +1) -> ct.TransferFunction:
    """Seat acceleration (or displacement) -> lever rotation for a reference model.

    Parameters
    ----------
    ref : Reference
        ``kind`` ``hand_acceleration_ratio`` (converted as in the module docstring) or
        ``lever_rotation`` (returned as is, up to ``input`` and ``sign``).
    lever_length_m : float
        Pivot-to-grip length L [m] (> 0). Unused for ``lever_rotation`` references.
    alpha : (float, float)
        The two real poles replacing the integrators [rad/s], both < 0. pilotsim's default
        (-0.05, -0.1) is a modelling choice, not a published value; a reference file may carry
        its own under ``params.alpha_rad_s``.
    input : 'acceleration' or 'displacement'
        ``'displacement'`` multiplies by s^2: response to seat displacement [rad/m] (at s = jw a
        factor -w^2, i.e. 180 deg from the acceleration response).
    sign : +1 or -1
        -1 for an opposite axis convention (e.g. Parham's lateral axis, ``params.axis_sign``).

    Returns
    -------
    control.TransferFunction
        rad/(m/s^2) (acceleration input) or rad/m (displacement input).
    """
    if input not in _INPUTS:
        raise DataError(f"to_lever_rotation({ref.name}): input must be one of {_INPUTS}, got {input!r}")
    if sign not in (1, -1):
        raise DataError(f"to_lever_rotation({ref.name}): sign must be +1 or -1, got {sign!r}")
    s = ct.tf("s")
    if ref.kind == "lever_rotation":
        g = ref.tf
    elif ref.kind == "hand_acceleration_ratio":
        try:
            length = float(lever_length_m)
        except (TypeError, ValueError):
            length = float("nan")
        if not np.isfinite(length) or length <= 0:
            raise DataError(f"to_lever_rotation({ref.name}): lever_length_m must be a positive length "
                            f"[m], got {lever_length_m!r}")
        try:
            a1, a2 = (float(a) for a in alpha)
        except (TypeError, ValueError):
            raise DataError(f"to_lever_rotation({ref.name}): alpha must be two real poles [rad/s], "
                            f"got {alpha!r}") from None
        if not (a1 < 0 and a2 < 0):
            raise DataError(f"to_lever_rotation({ref.name}): alpha poles must be < 0 rad/s (stable), "
                            f"got {alpha!r}")
        num = np.asarray(ref.tf.num[0][0], dtype=float)
        den = np.asarray(ref.tf.den[0][0], dtype=float)
        # H - 1 = (num - den)/den, polynomials aligned on the low powers
        n = max(num.size, den.size)
        rel = np.pad(num, (n - num.size, 0)) - np.pad(den, (n - den.size, 0))
        rel = np.trim_zeros(rel, "f")
        if rel.size == 0:
            rel = np.array([0.0])
        integ = np.polymul([1.0, -a1], [1.0, -a2])
        g = ct.tf((rel / length).tolist(), np.polymul(den, integ).tolist())
    else:  # pragma: no cover - Reference kinds are validated on loading
        raise DataError(f"to_lever_rotation({ref.name}): unsupported kind {ref.kind!r}")
    if input == "displacement":
        g = g * s**2
    return sign * g
