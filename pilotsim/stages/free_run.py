"""Free forward run: the case's limb (or pilot) released from its reference posture under gravity,
muscles at fixed activations, no inceptor, no reflex (issue 15: "a free, non-equilibrium forward
run, e.g. a drop").

This is not an operating point: the limb starts at rest in the model's reference posture (the
posture its file is written in), the activations stay constant (the case's ``muscle_activation``
/ ``default_activation``, or one value for every muscle), and the reflex is off (a reflex needs
reference lengths, i.e. an operating point). Joint angles over the run come from the recorded
body rotations with the model's own angle definitions
(:func:`pilotsim.stages.inverse.joint_angles`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pilotsim.errors import CaseError


@dataclass
class FreeRun:
    t: np.ndarray                 # (T,) s
    angle_names: list
    theta: np.ndarray             # (T, n_angles) rad (anatomical, with offsets)
    body_names: list
    body_pos: np.ndarray          # (T, nb, 3) m
    body_rot: np.ndarray          # (T, nb, 3, 3)
    activation: np.ndarray        # (nm,) constant
    model: object = None


class _PoseView:
    """``joint_angles`` reads poses through ``system.pose(q, body)``; this view answers from the
    recorded poses, with ``q`` the sample index."""

    def __init__(self, system, body_pos, body_rot):
        self.model = system.model
        self.model_frame = system.model_frame
        self._idx = {b: i for i, b in enumerate(system.bodies)}
        self._pos, self._rot = body_pos, body_rot

    def pose(self, k, body):
        if body == "base":
            return np.zeros(3), np.eye(3)
        i = self._idx[body]
        return self._pos[k, i], self._rot[k, i]


def case_activations_or(case, model, value: float | None) -> np.ndarray:
    """One activation for every muscle (``value``) or the case's fixed activations
    (:func:`pilotsim.stages.equilibrium.case_activations`; without ``muscle_activation`` every
    muscle at ``default_activation``)."""
    from pilotsim.stages.equilibrium import case_activations

    if value is not None:
        if not 0.0 <= value <= 1.0:
            raise CaseError(f"--activation: expected a value in [0, 1], got {value}")
        return np.full(len(model.muscles), float(value))
    a = case_activations(case, model)
    return np.full(len(model.muscles), float(case.spec.default_activation)) if a is None else a


def free_run(case, *, duration_s: float, dt_s: float = 1e-3, activation: float | None = None,
             output_rate_hz: float = 100.0, progress=None) -> FreeRun:
    """Release the case's model from its reference posture and integrate ``duration_s``."""
    from pilotsim.backend.exudyn_backend import ExudynSystem
    from pilotsim.model.assembly import build_from_case
    from pilotsim.stages.inverse import joint_angles

    if not (0 < duration_s <= 60):
        raise CaseError(f"--duration: expected 0 < T <= 60 s, got {duration_s}")
    if not (0 < dt_s <= 0.01) or dt_s > duration_s:
        raise CaseError(f"--dt: expected 0 < dt <= 0.01 s and <= the duration, got {dt_s}")
    model = build_from_case(case)
    a = case_activations_or(case, model, activation)
    s = ExudynSystem(model, inceptor=False, muscles=True, gravity=True)
    try:
        s.set_activations(a)
        s.set_reflex(0.0, 0.0)
        out = s.simulate(duration_s, dt_s, progress=progress)
        step = max(1, int(round(1.0 / (dt_s * output_rate_hz))))
        t = np.asarray(out["t"])[::step]
        pos = np.asarray(out["body_pos"])[::step]
        rot = np.asarray(out["body_rot"])[::step]
        view = _PoseView(s, pos, rot)
        theta = np.array([joint_angles(view, k) for k in range(len(t))]) if model.angles else np.zeros((len(t), 0))
        return FreeRun(t, list(model.angle_names), theta, list(s.bodies), pos, rot, a, model)
    finally:
        s.close_solver()
