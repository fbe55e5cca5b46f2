"""Physiological checks of a limb model's muscles: strength, moment-arm signs, operating lengths.

These are the checks of ``docs/validation.md`` (issue 14): maximal isometric joint moments
(a = 1 on every muscle of one side of a joint) against published norms, the sign of every
muscle's moment arm at every motor angle against its declared anatomical ``function``, the
muscles' operating range on the Pennestri force-length curve, and the specific tension
F0 / PCSA. ``pilotsim check`` reports the warnings; the tests assert them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pilotsim.model.muscle_law import make_law

#: plausible range of specific tension F0 / PCSA [N/cm^2]. Reported values for human muscle range
#: from about 20 to 100 N/cm^2 (Buchanan 1995 J Biomech 28:1401 discusses the spread); Holzbaur
#: et al. 2005 used 140 N/cm^2 for the shoulder and elbow (stated in their SIMM muscle file) to
#: reach measured moments. The check flags values outside [10, 150] N/cm^2: a factor-of-ten error
#: (a transcription in the wrong units, or F0 from a different muscle) falls outside it.
SPECIFIC_TENSION_RANGE_N_CM2 = (10.0, 150.0)

#: moment arms smaller than this are not given a sign (a straight line passing within 1 mm of
#: the joint centre has no defined function)
SIGN_THRESHOLD_M = 1e-3

#: the descending limb of the Pennestri force-length curve: f1(x) < 0.9 for x above this value
#: (f1(1.2) = 0.91, f1(1.25) = 0.84)
PLATEAU_MAX_X = 1.2

_F1, _F2, _F3 = make_law(np, np_mode=True)


@dataclass
class Strength:
    """Maximal isometric moments at one posture: per motor angle, the moment of all muscles with a
    positive (negative) moment arm at a = 1, plus the passive moment of all muscles [N m]."""
    angles: list[str]
    positive: np.ndarray
    negative: np.ndarray
    passive: np.ndarray
    x: np.ndarray  # l / L0 per muscle


def max_isometric_moments(model, lengths, arms) -> Strength:
    """From muscle lengths (n_m,) and moment arms (n_m, n_angles) [m] at one posture."""
    from pilotsim.model.muscle_law import evaluate, law_of

    F0 = np.array([m.F0 for m in model.muscles])
    L0 = np.array([m.L0 for m in model.muscles])
    x = np.asarray(lengths) / L0
    # each muscle's own law, isometric: passive at a = 0, active = (a = 1) - passive
    # (Pennestri: F0 f1(x) and F0 f3(x))
    fp = F0 * np.array([float(evaluate(law_of(m), li, 0.0, 0.0, derivatives=False))
                        for m, li in zip(model.muscles, np.asarray(lengths, float))])
    fa = F0 * np.array([float(evaluate(law_of(m), li, 0.0, 1.0, derivatives=False))
                        for m, li in zip(model.muscles, np.asarray(lengths, float))]) - fp
    r = np.asarray(arms)
    return Strength(list(model.angle_names), (np.clip(r, 0, None) * fa[:, None]).sum(0),
                    (np.clip(r, None, 0) * fa[:, None]).sum(0), (r * fp[:, None]).sum(0), x)


def sign_violations(model, arms, functions: dict[str, dict[str, int]]) -> list[str]:
    """'muscle at angle: r = ... mm, expected +/-' for every declared function the moment arm
    contradicts (|r| >= SIGN_THRESHOLD_M with the wrong sign, or |r| below it)."""
    out = []
    names, angles = model.muscle_names, list(model.angle_names)
    for i, m in enumerate(names):
        for a, sgn in functions.get(m, {}).items():
            if a not in angles:
                out.append(f"{m}: function at unknown angle '{a}'")
                continue
            r = float(arms[i, angles.index(a)])
            if r * sgn < SIGN_THRESHOLD_M:
                out.append(f"{m} at {a}: moment arm {1000 * r:+.1f} mm, expected {'+' if sgn > 0 else '-'} "
                           f"(|r| >= {1000 * SIGN_THRESHOLD_M:g} mm)")
    return out


def specific_tension_warnings(muscle_specs) -> list[str]:
    lo, hi = SPECIFIC_TENSION_RANGE_N_CM2
    out = []
    for m in muscle_specs:
        if m.pcsa_cm2:
            st = m.F0_N / m.pcsa_cm2
            if not lo <= st <= hi:
                out.append(f"{m.name}: F0 {m.F0_N:g} N / PCSA {m.pcsa_cm2:g} cm^2 = {st:.0f} N/cm^2, outside the "
                           f"plausible {lo:g}-{hi:g} N/cm^2")
    return out


def beyond_plateau(model, x) -> list[str]:
    """Pennestri muscles beyond the plateau of f1 (the check is defined on that law's curve; a
    thelen2003 muscle's l/L0 is a musculotendon ratio, not its fibre length, and is not checked)."""
    from pilotsim.model.muscle_law import law_of

    return [f"{m} at l/L0 {xi:.2f} (f1 {float(_F1(xi)):.2f})" for m, mu, xi in zip(model.muscle_names, model.muscles, x)
            if xi > PLATEAU_MAX_X and law_of(mu).kind == "pennestri2007"]


def reference_posture_checks(model, muscle_specs):
    """Moment arms, lengths and the warnings of a limb model in its reference posture (free limb)."""
    from pilotsim.backend.exudyn_backend import ExudynSystem
    from pilotsim.stages.inverse import moment_arms

    s = ExudynSystem(model, inceptor=False)
    q = s.get_q()
    r = moment_arms(s, q)
    lengths = s.muscle_lengths(q)
    functions = {m.name: dict(m.function) for m in muscle_specs}
    x = lengths / np.array([m.L0 for m in model.muscles])
    return {"arms": r, "lengths": lengths, "sign": sign_violations(model, r, functions),
            "tension": specific_tension_warnings(muscle_specs), "plateau": beyond_plateau(model, x)}


def free_arm_at_elbow(model, elbow_deg: float):
    """The free limb in its reference posture with the forearm (every body distal to the
    humero-ulnar joint) turned about the elbow axis to ``elbow_deg`` of elbow flexion; returns
    (system, q). Used for moment-arm curves against elbow flexion."""
    from scipy.spatial.transform import Rotation

    from pilotsim.backend.exudyn_backend import ExudynSystem
    from pilotsim.stages.inverse import joint_angles

    s0 = ExudynSystem(model, inceptor=False)
    q0 = s0.get_q()
    hu = next(j for j in model.joints if j.name == "humeroulnar")
    ie = model.angle_names.index("elbow_flexion")
    th0 = float(joint_angles(s0, q0)[ie])
    axis = np.asarray(hu.axis, float) / np.linalg.norm(hu.axis)
    centre = np.asarray(hu.position, float)
    # the bodies on the ulna's side of the humero-ulnar joint (a 6-body limb's clavicle and scapula stay)
    adj = {}
    for j in model.joints:
        adj.setdefault(j.parent, set()).add(j.child)
        adj.setdefault(j.child, set()).add(j.parent)
    distal, todo = {hu.child}, [hu.child]
    while todo:
        for nb in adj.get(todo.pop(), ()):
            if nb != hu.parent and nb not in distal and nb in s0.body_names:
                distal.add(nb)
                todo.append(nb)

    def build(delta):
        Rd = Rotation.from_rotvec(axis * delta).as_matrix()
        poses = {}
        for b in s0.body_names:
            c, R = s0.pose(q0, b)
            poses[b] = (centre + Rd @ (c - centre), Rd @ R) if b in distal else (c, R)
        s = ExudynSystem(model, inceptor=False, poses=poses)
        return s, s.get_q()

    target = np.radians(elbow_deg)
    s, q = build(1e-3)
    sign = 1.0 if float(joint_angles(s, q)[ie]) > th0 else -1.0
    s, q = build(sign * (target - th0))
    return s, q


def moment_arms_about(system, q, angles, h=1e-7) -> np.ndarray:
    """Moment arms r = -dL/dtheta [m] (n_muscles x len(angles)) of the free limb about the named
    motor angles only: the same quantity as :func:`pilotsim.stages.inverse.moment_arms` (the
    columns of -dL/dq N (Theta N)^-1), as central differences of the muscle lengths along each
    angle's direction N (Theta N)^-1 e_k on the manifold: two length evaluations per angle
    instead of two per coordinate (a 65-muscle limb with wrapped paths: 8 instead of 84)."""
    from scipy.linalg import null_space

    from pilotsim.stages.inverse import angle_jacobian

    names = list(system.model.angle_names)
    N = null_space(system.C(q))
    V = N @ np.linalg.inv(angle_jacobian(system, q) @ N)
    out = np.empty((len(system.model.muscles), len(angles)))
    for k, a in enumerate(angles):
        v = V[:, names.index(a)]
        out[:, k] = -(system.muscle_lengths(q + h * v) - system.muscle_lengths(q - h * v)) / (2 * h)
    return out
