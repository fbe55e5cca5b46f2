"""The operating point of any case: one entry point for report, bounce, batch and the API.

A case's pilot is either an arm (or limb) hanging from the seat (``base``), whose operating point
is the inverse chain (:func:`pilotsim.stages.inverse.operating_point`: IK with the ergonomy
potential, inverse dynamics, activations, TLAM, reflex references), or a pilot composed with a
torso (:mod:`pilotsim.model.compose`), whose operating point is the seated equilibrium of
:func:`pilotsim.stages.fullpilot.composed_point` (torso equilibrium and each limb's inverse chain
on the thorax, the limb's arm-only case derived from the composition, iterated until the
attachment points stop moving).

The composed pilot's point alternates the limbs' inverse chains and the torso's static
equilibrium; issue 18's single joint minimisation is open (docs/architecture.md says why it is
not a drop-in). Both kinds of point have the same ``build``
signature, ``model``, ``poses``, ``activations``, ``l_ref``, ``reserves``, ``kp`` and ``kd``,
so the linear and direct stages take either.
"""
from __future__ import annotations


def is_composed(case) -> bool:
    """True when the case's pilot has a torso (a composed seated pilot): its operating point is
    the seated equilibrium, not the arm-only inverse chain."""
    from pilotsim.model.assembly import load_model_file

    mf, _ = load_model_file(case.spec.model, case.path.parent if case.path else None)  # cached, no build
    return any(b.name == "pelvis" for b in mf.bodies)   # a composition has its torso's pelvis


def operating_point(case, position_pct: float | None = None, *, kp: float | None = None,
                    kd: float | None = None, progress=None):
    """The operating point of ``case`` (a loaded case) at ``position_pct`` of the collective
    travel (None: the case's own position): an :class:`~pilotsim.stages.equilibrium.OperatingPoint`
    for an arm on the seat, a :class:`~pilotsim.stages.fullpilot.FullPilotPoint` for a composed
    pilot. ``kp``/``kd`` override the case's reflex gains (arm-only points; a composed pilot's
    point uses the case's gains, override them at ``build(kp=..., kd=...)``)."""
    if is_composed(case):
        from pilotsim.stages.fullpilot import point_for_case

        return point_for_case(case, position_pct, progress=progress)
    from pilotsim.stages.inverse import operating_point as arm_point

    return arm_point(case, position_pct, kp=kp, kd=kd)
