"""The musculoskeletal pilot BDFT of a pilotsim case as a pilot model for the vehicle loop.

``case_pilot(case, position_pct)`` runs the inverse chain at the lever position (posture,
activations, reflex: :func:`pilotsim.stages.inverse.operating_point`; for a case on a composed
seated-pilot model, e.g. ``full_pilot_two_arms``, the full-pilot operating point of
:mod:`pilotsim.stages.fullpilot` with the case's posture and seat contacts), linearises the Exudyn
arm + inceptor about that static equilibrium (:func:`pilotsim.stages.linear.linearize`, with
the constraint-reaction stiffness) and returns its seat-vertical-acceleration -> collective-lever
rotation transfer as a named ``control.StateSpace`` (input ``az_seat`` [m/s^2], output
``lever_rot`` [rad], positive = grip up; the lever axis of the shipped collective is -y, so a
positive rotation raises the grip). Unlike the Mayo conversion (hand displacement / L with
drift-compensation poles) this model has a real, non-zero static gain: an upward seat
acceleration loads the arm and the lever sags (negative gain).

This module imports the Exudyn stages lazily (inside :func:`case_pilot`), so ``pilotsim.vehicle``
itself stays free of the backend.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import control as ct
import numpy as np

from pilotsim.errors import CaseError, SolveError


@dataclass
class CasePilot:
    """A case's linear pilot BDFT at one lever position and reflex setting."""

    sys: ct.StateSpace          #: az_seat [m/s^2] -> lever_rot [rad]
    case_name: str
    position_pct: float | None
    kp: float
    kd: float
    lever_length_m: float
    op: object = field(repr=False, default=None)   #: OperatingPoint (for time-domain runs)
    lm: object = field(repr=False, default=None)   #: LinearModel
    q: np.ndarray = field(repr=False, default=None)
    lam: np.ndarray = field(repr=False, default=None)

    @property
    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.sys.A)

    @property
    def stable(self) -> bool:
        return bool(self.poles.real.max() < 0)

    @property
    def static_gain(self) -> float:
        """lever rotation per seat acceleration at 0 Hz [rad/(m/s^2)]."""
        return float(np.real(ct.dcgain(self.sys)))

    @property
    def label(self) -> str:
        pos = "" if self.position_pct is None else f" {self.position_pct:g}%"
        refl = "intrinsic" if self.kp == 0 and self.kd == 0 else f"kp={self.kp:g} kd={self.kd:g}"
        return f"{self.case_name}{pos} ({refl})"


def case_pilot(case, position_pct: float | None = None, *, kp: float | None = None,
               kd: float | None = None, op=None, require_stable: bool = True) -> CasePilot:
    """Linear pilot BDFT of ``case`` (a :class:`pilotsim.case.load.Case`) at ``position_pct``.

    Parameters
    ----------
    position_pct : float, optional
        lever position [% of travel]; default: the case's own.
    kp, kd : float, optional
        reflex gains (default: the case's, 0 when its reflex is disabled); ``kp = kd = 0`` is
        the intrinsic (passive + co-contraction) BDFT.
    op : OperatingPoint, optional
        reuse an operating point already computed for this position.
    require_stable : bool
        raise SolveError if the linearised arm itself is unstable (its own poles in the right
        half plane: a gearing margin is then meaningless).
    """
    from pilotsim.numerics import lsq_multipliers
    from pilotsim.stages.impedance import equilibrium_multipliers
    from pilotsim.stages.linear import linearize, state_space
    from pilotsim.stages.operating import is_composed, operating_point

    spec = case.spec
    if spec.inceptor is None or spec.inceptor.kind != "collective":
        kind = None if spec.inceptor is None else spec.inceptor.kind
        raise CaseError(f"{case.path}: inceptor.kind: --pilot case needs a collective case, got {kind!r}")
    pos = spec.inceptor.position_pct if position_pct is None else float(position_pct)
    full = is_composed(case)
    if op is None:
        op = operating_point(case, pos)
    kp_ = op.kp if kp is None else float(kp)
    kd_ = op.kd if kd is None else float(kd)
    system = op.build(kp=kp_, kd=kd_)
    q = system.get_q()
    lam = lsq_multipliers(system, q)[0] if full else equilibrium_multipliers(system, q)
    lm = linearize(system, q, lam)
    ss_all = state_space(lm, inputs=["z"])
    k = ss_all.output_index[f"theta_{lm.inceptor_names[0]}"]
    p = ct.ss(ss_all.A, ss_all.B[:, [0]], ss_all.C[[k], :], ss_all.D[[k]][:, [0]], inputs=["az_seat"],
              outputs=["lever_rot"], name="case_pilot")
    res = CasePilot(p, case.name, pos, kp_, kd_, float(lm.lever_length), op, lm, q, lam)
    if require_stable and not res.stable:
        raise SolveError(f"{case.path}: the linearised pilot at {pos:g}% (kp={kp_:g}, kd={kd_:g}) is "
                         f"itself unstable (max Re pole {res.poles.real.max():.3g} 1/s); no gearing "
                         "margin exists; enable the reflex or choose another position")
    return res
