"""Operating points: the static equilibrium of arm + muscles + inceptor at a lever position.

Two ways to get the activations that hold the inceptor:

* fixed activations from the case (``muscle_activation``/``default_activation``), e.g. the
  ``lever_antagonist`` case: the equilibrium is found by Exudyn's static solver with the lever
  free to move;
* the inverse chain (:mod:`pilotsim.stages.inverse`): posture by inverse kinematics, activations
  by static optimisation; the system is then built in that posture, which is an equilibrium by
  construction (checked: the static residual is reported).

The reflex reference lengths are the muscle lengths at the equilibrium, so the reflex adds
stiffness and damping but no static force. The operating point carries the case's reflex delay
(``reflex.delay_s``) and the per-muscle delays (``reflex.delays_s``), which the systems it builds
use (linear stage and direct runs).
"""
from __future__ import annotations

import dataclasses

from dataclasses import dataclass, field

import numpy as np

from pilotsim.backend.exudyn_backend import ExudynSystem, Excitation
from pilotsim.errors import CaseError


@dataclass
class OperatingPoint:
    """Everything a linear or direct run needs to start from an equilibrium."""

    model: object                 # PilotModel (inceptor at this position)
    position_pct: float | None
    poses: dict                   # body -> (CoM, R) of the equilibrium posture
    activations: np.ndarray       # baseline a0 (+ TLAM) per muscle
    l_ref: np.ndarray             # reflex reference lengths [m]
    kp: float
    kd: float
    info: dict = field(default_factory=dict)
    reserves: dict = field(default_factory=dict)  # body -> constant reserve torque (global) [N m]
    reflex_delay_s: float = 0.0   # reflex delay tau [s] (case reflex.delay_s)
    reflex_delays_s: tuple | None = None  # per muscle [s] (case reflex.delays_s over delay_s); None: all delay_s

    def build(self, *, excitation: Excitation | None = None, gravity_ramp_s: float = 0.0,
              kd_transient: float | None = None, t_transient: float = -1.0, symbolic: bool = True,
              kp: float | None = None, kd: float | None = None) -> ExudynSystem:
        """Exudyn system in the equilibrium posture with activations and reflex set."""
        return build_at(self, excitation=excitation, gravity_ramp_s=gravity_ramp_s, kd_transient=kd_transient,
                        t_transient=t_transient, symbolic=symbolic, kp=kp, kd=kd)


def build_at(point, *, excitation=None, gravity_ramp_s=0.0, kd_transient=None, t_transient=-1.0,
             symbolic=True, kp=None, kd=None) -> ExudynSystem:
    """Exudyn system of any operating point (``model``, ``poses``, ``activations``, ``l_ref``,
    ``reserves``, ``kp``, ``kd``) built in its posture, with activations, reserves and reflex set.
    At a gain-scheduled point (``info['gain_schedule']``, :func:`pilotsim.stages.gain_schedule.scheduled_point`)
    explicit ``kp``/``kd`` (nominal gains, e.g. an impedance study's) are multiplied by its K, as the
    point's own ``kp``/``kd`` already are: every reflex gain at that point is K x nominal. The start
    transient's ``kd_transient`` (the gravity ramp of direct runs) is not scheduled."""
    K = float(getattr(point, "info", {}).get("gain_schedule", {}).get("gain", 1.0))
    kp = None if kp is None else K * kp
    kd = None if kd is None else K * kd
    sysm = ExudynSystem(point.model, poses=point.poses, excitation=excitation, gravity_ramp_s=gravity_ramp_s,
                        symbolic=symbolic, reserve_bodies=tuple(point.reserves), reflex_lengths=point.l_ref,
                        reflex_delay_s=float(getattr(point, "reflex_delay_s", 0.0)),
                        reflex_delays_s=getattr(point, "reflex_delays_s", None))
    for b, tau in point.reserves.items():
        sysm.set_reserve(b, tau)
    sysm.set_activations(point.activations)
    sysm.set_reflex(point.kp if kp is None else kp, point.kd if kd is None else kd,
                    kd_transient=kd_transient, t_transient=t_transient)
    return sysm


def case_activations(case, model) -> np.ndarray | None:
    """Fixed activations from the case, or None when the inverse chain must find them."""
    c = case.spec
    if c.muscle_activation is None:
        return None
    unknown = set(c.muscle_activation) - set(model.muscle_names)
    if unknown:
        raise CaseError(f"{case.path}: muscle_activation: unknown muscle(s) {sorted(unknown)}; "
                        f"model muscles: {', '.join(model.muscle_names)}")
    return np.array([c.muscle_activation.get(n, c.default_activation) for n in model.muscle_names])


def model_at(case, position_pct: float | None):
    """The case's model with the inceptor moved to ``position_pct`` (collective); the hand keeps
    its orientation on the grip (:meth:`CollectiveSpec.at_position`)."""
    from pilotsim.model.assembly import build_from_case

    if position_pct is None or case.spec.inceptor is None or case.spec.inceptor.kind != "collective":
        return build_from_case(case)
    return build_from_case(case_at(case, position_pct))


def case_at(case, position_pct: float):
    """A copy of a loaded case with its collective moved to ``position_pct`` (hand held on the grip)."""
    spec = case.spec.model_copy(update={"inceptor": case.spec.inceptor.at_position(position_pct)})
    return dataclasses.replace(case, spec=spec)


def fixed_activation_point(case, position_pct=None, *, kp=None, kd=None) -> OperatingPoint:
    """Equilibrium with the case's fixed activations (lever free), by Exudyn's static solver."""
    model = model_at(case, position_pct)
    a = case_activations(case, model)
    if a is None:
        raise CaseError(f"{case.path}: muscle_activation: not given (use the inverse chain)")
    r = case.spec.reflex
    kp = (r.kp if r.enabled else 0.0) if kp is None else kp
    kd = (r.kd if r.enabled else 0.0) if kd is None else kd
    sysm = ExudynSystem(model)
    sysm.set_activations(a)
    sysm.set_reflex(0.0, 0.0)
    q = sysm.get_q()
    from scipy.linalg import null_space
    f, _ = sysm.residual(q)
    if np.abs(null_space(sysm.C(q)).T @ f).max() > 1e-9 * max(1.0, np.abs(f).max()):
        # not yet in equilibrium: Exudyn's static solver (lever free)
        q, lam = sysm.solve_static(stage=f"static equilibrium at {position_pct}%")
    sysm.close_solver()
    poses = {b: sysm.pose(q, b) for b in sysm.body_names}
    # model frames are reference-posture frames: convert absolute poses back (body rotation R_abs)
    l_ref = sysm.muscle_lengths(q)
    return OperatingPoint(model, position_pct, poses, a, l_ref, kp, kd,
                          info={"static_q_norm": float(np.linalg.norm(q))}, reflex_delay_s=reflex_delay(case),
                          reflex_delays_s=reflex_delays(case, model))


def reflex_delay(case) -> float:
    """The case's reflex delay [s] (0 when the reflex is disabled)."""
    r = case.spec.reflex
    return float(r.delay_s) if r.enabled else 0.0


def reflex_delays(case, model) -> tuple | None:
    """Per-muscle reflex delays [s] of the case's ``model`` (built by ``build_from_case``): a
    muscle's own ``reflex_delay_s`` (case ``reflex.delays_s``) or the case's ``reflex.delay_s``;
    None when no muscle has its own (every muscle :func:`reflex_delay`) or the reflex is off."""
    if not case.spec.reflex.enabled or all(getattr(m, "reflex_delay_s", None) is None for m in model.muscles):
        return None
    tau = reflex_delay(case)
    return tuple(tau if m.reflex_delay_s is None else float(m.reflex_delay_s) for m in model.muscles)
