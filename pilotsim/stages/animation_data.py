"""Animation data (:class:`pilotsim.viz.animation.AnimationData`) from a pilotsim model and poses.

Two sources:

* the **inverse chain** (:func:`inverse_animation`): Exudyn ODE2 coordinates ``q`` of the free
  arm per sample (stage ``kinematics``), the inceptor angles and the activations; body poses
  come from ``ExudynSystem.pose(q, body)`` of the free arm (``pilotsim.stages.inverse._free_arm``),
  muscle end points from ``ExudynSystem.point(q, body, p)``, the inceptor pose from
  ``model.inceptor.rotation(angles)`` about its pivot;
* a **direct run** (:func:`direct_animation`): body CoM positions and rotation matrices as
  recorded by ``ExudynSystem.simulate`` (``body_pos`` (T, nb, 3), ``body_rot`` (T, nb, 3, 3) in
  the order of ``system.bodies``), incl. the inceptor body.

What is drawn (display only, no physical meaning beyond the geometry of the model):

* every model body with its ``shape`` (``cylinder``/``box`` from ``p0_m`` to ``p1_m`` with
  ``radius_m``, ``sphere`` of ``radius_m`` at ``p0_m`` or the CoM; points in the model's reference
  posture, mapped to body coordinates as ``ExudynSystem.local`` does);
* the inceptor as a cylinder from the pivot to the grip point (radius :data:`INCEPTOR_RADIUS_M`);
* a seat (pan and back rest boxes, :data:`SEAT_PAN` / :data:`SEAT_BACK`): an illustrative
  layout under the seat-frame origin, NOT cockpit data;
* the muscles as straight lines from origin to insertion (the backend's straight-line muscles),
  coloured by activation.

Each drawn solid gets its own display frame: origin at the body's frame origin (CoM), rotation
``R_body @ R_shape`` where ``R_shape`` turns the display z axis onto the solid's long axis.
Static inverse samples (no time axis) are shown one after the other, :data:`STATIC_STEP_S`
apart.
"""
from __future__ import annotations

import numpy as np

from pilotsim.errors import DataError
from pilotsim.io.animation import AnimationData, BodyShape

#: seconds between static postures in an animation of static inverse samples
STATIC_STEP_S = 1.0
#: inceptor display radius [m] (display only)
INCEPTOR_RADIUS_M = 0.012
#: seat pan and back rest (centre m, size m) in the seat frame; illustrative display geometry
SEAT_PAN = ((0.08, 0.0, -0.03), (0.42, 0.42, 0.06))
SEAT_BACK = ((-0.16, 0.0, 0.25), (0.06, 0.42, 0.50))

BONE = (0.88, 0.83, 0.70)
HAND = (0.93, 0.72, 0.60)
LEVER = (0.12, 0.12, 0.14)
SEAT = (0.32, 0.33, 0.36)


def _z_to(d) -> np.ndarray:
    """Rotation matrix whose third column is the unit vector along ``d`` (first column as close
    to the seat x axis as possible, for a stable box orientation)."""
    ez = np.asarray(d, float) / np.linalg.norm(d)
    helper = np.array([1.0, 0.0, 0.0]) if abs(ez[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    ex = helper - ez * (helper @ ez)
    ex /= np.linalg.norm(ex)
    return np.column_stack([ex, np.cross(ez, ex), ez])


def _model_frames(model) -> dict:
    """Model frame (CoM, orientation) of each body in the reference posture, as the backend uses
    (arm bodies: identity; inceptor: ``inc.rotation(inc.angles0)`` at the operating position)."""
    frames = {b.name: (np.asarray(b.com, float), np.eye(3)) for b in model.bodies}
    for inc in model.inceptors:
        frames[inc.name] = (np.asarray(inc.com, float), inc.rotation(inc.angles0))
    return frames


def _solid(name, shape, local, color):
    """-> (BodyShape, R_shape) for a body whose model-frame points map to body coordinates by
    ``local``; R_shape is the rotation body frame -> display frame."""
    kind = shape.get("kind", "sphere")
    p0, p1 = shape.get("p0_m"), shape.get("p1_m")
    r = float(shape.get("radius_m") or 0.02)
    size_m = shape.get("size_m")
    if kind in ("cylinder", "box") and p0 is not None and p1 is not None:
        l0, l1 = local(p0), local(p1)
        d = l1 - l0
        length = float(np.linalg.norm(d))
        if length < 1e-9:
            raise DataError(f"body '{name}': shape p0_m and p1_m coincide")
        Rs = _z_to(d)
        off = tuple(Rs.T @ (0.5 * (l0 + l1)))
        if kind == "cylinder":
            return BodyShape(name, "cylinder", (length, r), color, "z", off), Rs
        size = tuple(size_m) if size_m is not None else (2 * r, 2 * r, length)
        return BodyShape(name, "box", size, color, "z", off), Rs
    centre = local(p0) if p0 is not None else np.zeros(3)
    if kind == "box" and size_m is not None:
        return BodyShape(name, "box", tuple(size_m), color, "z", tuple(centre)), np.eye(3)
    return BodyShape(name, "sphere", (r,), color, "z", tuple(centre)), np.eye(3)


def has_backrest(model) -> bool:
    """True when the model was built with backrest contact elements (case ``seat.backrest``)."""
    return any(getattr(j, "contact", None) == "backrest" for j in model.joints)


def _seat(T, backrest: bool):
    """The seat pan (the seat frame the excitation moves; always shown) and, only when the model
    has backrest contacts, the seat back."""
    bodies, pos, rot = [], [], []
    parts = (("seat", SEAT_PAN),) + ((("seat_back", SEAT_BACK),) if backrest else ())
    for name, (c, size) in parts:
        bodies.append(BodyShape(name, "box", size, SEAT))
        pos.append(np.tile(c, (T, 1)))
        rot.append(np.tile(np.eye(3), (T, 1, 1)))
    return bodies, pos, rot


def _assemble(model, t, poses, activation, frames, title) -> AnimationData:
    """``poses``: body name -> (c (T, 3), R (T, 3, 3)) for the model bodies and 'inceptor'."""
    T = len(t)

    def local_of(body):
        c0, R0 = frames[body]
        return lambda p: R0.T @ (np.asarray(p, float) - c0)

    bodies, pos, rot = _seat(T, has_backrest(model))
    hands = {model.grip_body} | {inc.grip_body for inc in model.inceptors}
    for b in model.bodies:
        shp, Rs = _solid(b.name, b.shape or {}, local_of(b.name), HAND if b.name in hands else BONE)
        c, R = poses[b.name]
        bodies.append(shp)
        pos.append(c)
        rot.append(R @ Rs)
    for inc in model.inceptors:          # every inceptor the pilot holds (collective, cyclic)
        if inc.name not in poses:
            continue
        shp, Rs = _solid(inc.name, {"kind": "cylinder", "p0_m": inc.pivot, "p1_m": inc.grip_point,
                                    "radius_m": INCEPTOR_RADIUS_M}, local_of(inc.name), LEVER)
        c, R = poses[inc.name]
        bodies.append(shp)
        pos.append(c)
        rot.append(R @ Rs)
    nm = len(model.muscles)
    p0 = np.zeros((T, nm, 3))
    p1 = np.zeros((T, nm, 3))
    for i, m in enumerate(model.muscles):
        for arr, (body, p) in ((p0, m.path[0]), (p1, m.path[-1])):
            if body == "base":
                arr[:, i] = np.asarray(p, float)
            else:
                c, R = poses[body]
                arr[:, i] = c + R @ local_of(body)(p)
    a = np.zeros((T, nm)) if activation is None else np.asarray(activation, float).reshape(T, nm)
    return AnimationData(time_s=t, bodies=bodies, body_pos=np.stack(pos, axis=1),
                         body_rot=np.stack(rot, axis=1), muscle_names=list(model.muscle_names),
                         muscle_p0=p0, muscle_p1=p1, activation=a, title=title)


def inceptor_poses(model, lever_angle) -> tuple[np.ndarray, np.ndarray]:
    """Inceptor body CoM (T, 3) and rotation (T, 3, 3) for absolute inceptor angles (T, k) [rad]:
    rotation ``inc.rotation(angles)`` about the pivot (the backend's inceptor body frame)."""
    inc = model.inceptor
    ang = np.asarray(lever_angle, float).reshape(len(lever_angle), -1)
    R0 = inc.rotation(inc.angles0)
    Rs = np.array([inc.rotation(a) for a in ang])
    c = np.array([inc.pivot + R @ R0.T @ (inc.com - inc.pivot) for R in Rs])
    return c, Rs


def inverse_animation(model, q, lever_angle, activation=None, t=None, *, system=None,
                      title: str | None = None) -> AnimationData:
    """AnimationData of inverse-chain samples.

    Parameters
    ----------
    model : PilotModel (the one the inverse chain ran on, ``model_at(case, None)``)
    q : (T, n) Exudyn ODE2 coordinates of the free arm (stage ``kinematics/q``)
    lever_angle : (T, k) absolute inceptor angles [rad] (stage ``kinematics/lever_angle``)
    activation : (T, nm) muscle activations 0..1 (stage ``activation/a``), optional
    t : (T,) sample times [s]; None or not increasing (static samples): ``STATIC_STEP_S`` apart
    system : the free-arm ExudynSystem (built with ``_free_arm(model)`` when None)
    """
    q = np.atleast_2d(np.asarray(q, float))
    T = q.shape[0]
    if t is None or len(t) != T or (T > 1 and np.any(np.diff(np.asarray(t, float)) <= 0)):
        t = np.arange(T) * STATIC_STEP_S
    if system is None:
        from pilotsim.stages.inverse import _free_arm

        system = _free_arm(model)
    if q.shape[1] != system.n:
        raise DataError(f"inverse_animation: q has {q.shape[1]} coordinates per sample, the free arm of "
                        f"model '{model.name}' has {system.n}")
    poses = {}
    for b in model.bodies:
        cs, Rs = zip(*(system.pose(qk, b.name) for qk in q))
        poses[b.name] = (np.array(cs), np.array(Rs))
    if model.inceptor is not None:
        poses["inceptor"] = inceptor_poses(model, lever_angle)
    frames = dict(system.model_frame)
    frames.update({k: v for k, v in _model_frames(model).items() if k not in frames})
    return _assemble(model, np.asarray(t, float), poses, activation, frames,
                     title or f"pilotsim inverse: {model.name}")


def direct_animation(model, body_names, t, body_pos, body_rot, activation=None, *,
                     title: str | None = None) -> AnimationData:
    """AnimationData of a direct run from recorded body poses.

    ``body_names`` (nb) label the second axis of ``body_pos`` (T, nb, 3) [m] and ``body_rot``
    (T, nb, 3, 3) (body -> seat frame), e.g. ``list(system.bodies)`` and the ``body_pos`` /
    ``body_rot`` outputs of ``ExudynSystem.simulate``. Model bodies and the inceptor must be
    among them (other bodies, e.g. the cyclic's gimbal, are ignored).
    """
    body_pos = np.asarray(body_pos, float)
    body_rot = np.asarray(body_rot, float)
    names = list(body_names)
    T = len(np.asarray(t).reshape(-1))
    if body_pos.shape != (T, len(names), 3) or body_rot.shape != (T, len(names), 3, 3):
        raise DataError(f"direct_animation: body_pos {body_pos.shape} / body_rot {body_rot.shape} do not match "
                        f"{T} times x {len(names)} bodies")
    incs = [inc.name for inc in model.inceptors]
    need = [b.name for b in model.bodies] + incs
    missing = [n for n in need if n not in names and n not in incs]
    if missing:
        raise DataError(f"direct_animation: no recorded pose for bodies {missing}; recorded: {names}")
    poses = {n: (body_pos[:, names.index(n)], body_rot[:, names.index(n)]) for n in need if n in names}
    return _assemble(model, np.asarray(t, float), poses, activation, _model_frames(model),
                     title or f"pilotsim direct run: {model.name}")


def direct_animation_from_stage(model, data: dict, run: int = 0, *, title: str | None = None) -> AnimationData:
    """AnimationData of run ``run`` of a stage group (e.g. ``read_stage(path, 'sweep')``) when it
    holds ``body``, ``body_pos``, ``body_rot`` (and ``activation``); DataError otherwise."""
    missing = [k for k in ("time_s", "body", "body_pos", "body_rot") if k not in data]
    if missing:
        raise DataError(f"direct_animation_from_stage: the group has no {missing} (body poses were not recorded)")
    pos, rot = np.asarray(data["body_pos"]), np.asarray(data["body_rot"])
    act = data.get("activation")
    if pos.ndim == 4:  # one run per frequency
        pos, rot = pos[run], rot[run]
        act = None if act is None else np.asarray(act)[run]
    return direct_animation(model, list(data["body"]), data["time_s"], pos, rot, act, title=title)


__all__ = ["inverse_animation", "direct_animation", "direct_animation_from_stage", "inceptor_poses",
           "STATIC_STEP_S", "SEAT_PAN", "SEAT_BACK", "INCEPTOR_RADIUS_M"]
