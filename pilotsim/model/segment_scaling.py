"""Per-segment length scaling of the 4-body arm (issue 17).

Each segment s of the arm (upper arm, forearm, hand) is stretched along its long axis u_s by its own
factor k_s about its proximal joint centre o_s, which moves with the segment above it:

    x' = o_s' + A_s (x - o_s),   A_s = k_t I + (k_s - k_t) u_s u_s^T,   o_s' = map of the parent segment (o_s)

``u_s`` is the unit vector from the segment's proximal to its distal landmark in the reference
posture (upper arm: glenohumeral centre -> elbow centre; forearm: elbow centre -> wrist centre,
shared by ulna and radius; hand: wrist -> third metacarpal head), ``k_t`` the transverse factor.
``k_t`` is 1 (the case's widths): marker distances along a segment measure its LENGTH, nothing in
them measures its width; and a common transverse factor keeps every joint consistent (the elbow's
humero-ulnar and humero-radial centres are 2 cm apart across the humerus, so two different
isotropic factors on the upper arm and the forearm would pull them apart; with a common k_t they
map to the same points from both sides, which :func:`scale_segments` checks to 1e-12 m).
The base (trunk, shoulder girdle: the muscles' origins there, the acromion marker) is not changed.

What scales with it (as the uniform stature factor does it, :mod:`pilotsim.model.assembly`):
every point of a body of the segment (muscle attachment and via points, joint centres, markers,
named points, the grip), its centre of mass (the mass distribution is deformed by the same linear
map, so the inertia about the CoM is I' = tr(S') 1 - S' with S' = A S A^T, S = tr(I)/2 1 - I the
second moment of the mass; for k_t = k_s = k this is k^2 I, the uniform rule); joint axes and
directions (A d, renormalised); the segment's shape. The segment's MASS is unchanged (it comes
from the body mass, which marker distances do not measure; the uniform rule keeps it too). Each
muscle's law is scaled by l'/l, the ratio of its path length after and before in the reference
posture, so that optimal fibre and tendon slack lengths stay the same fraction of the
musculotendon length (the rule of OpenSim's Scale Tool, "How Scaling Works", OpenSim
documentation); with one factor for everything this is the uniform factor. Maximal forces are
unchanged (they scale with body mass and strength, not with lengths).

Not supported (ModelError): models without the four bodies, wrap surfaces on a scaled body
(their radii would need the transverse factor; the 4-body arm has none), generic or bushing joints
on a scaled body. The inceptor is dropped: the scaled model is the free arm of the marker-driven
stages (a held inceptor would have to be re-placed on the new hand).
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from pilotsim.errors import ModelError

#: the segments of the 4-body arm, proximal to distal: bodies, proximal and distal landmark
#: (body, named point of that body in the model file)
ARM_SEGMENTS = {
    "upper_arm": (("humerus",), ("humerus", "gh"), ("humerus", "elbow")),
    "forearm": (("ulna", "radius"), ("humerus", "elbow"), ("radius", "wrist")),
    "hand": (("hand",), ("hand", "wrist"), ("hand", "mc3")),
}
SEGMENT_NAMES = tuple(ARM_SEGMENTS)


@dataclass(frozen=True)
class SegmentMap:
    """x -> origin_new + A (x - origin) (seat frame, reference posture)."""

    origin: np.ndarray
    origin_new: np.ndarray
    A: np.ndarray

    def __call__(self, x) -> np.ndarray:
        return self.origin_new + (np.asarray(x, float) - self.origin) @ self.A.T


IDENTITY = SegmentMap(np.zeros(3), np.zeros(3), np.eye(3))


def _point(model, body, name, where):
    try:
        b = model.body(body)
    except Exception:
        raise ModelError(f"{where}: per-segment scaling needs body '{body}' (the 4-body arm: bodies "
                         f"{', '.join(sorted({x for v in ARM_SEGMENTS.values() for x in v[0]}))})") from None
    if name not in b.points:
        raise ModelError(f"{where}: per-segment scaling needs point '{name}' on body '{body}'")
    return np.asarray(b.points[name], float)


def segment_maps(model, factors: dict, *, transverse: float = 1.0, where: str = "per-segment scaling") -> dict:
    """{body: SegmentMap} for ``factors`` ({segment: k}, every one of :data:`SEGMENT_NAMES`);
    bodies outside the arm's segments (the base) get the identity."""
    missing = [s for s in SEGMENT_NAMES if s not in factors]
    if missing or set(factors) - set(SEGMENT_NAMES):
        raise ModelError(f"{where}: expected factors for {list(SEGMENT_NAMES)}, got {sorted(factors)}")
    maps: dict = {}
    for s in SEGMENT_NAMES:
        bodies, (pb, pp), (db, dp) = ARM_SEGMENTS[s]
        o = _point(model, pb, pp, where)
        d = _point(model, db, dp, where)
        u = (d - o) / np.linalg.norm(d - o)
        k = float(factors[s])
        if not (np.isfinite(k) and k > 0):
            raise ModelError(f"{where}: factor of '{s}' must be positive, got {k!r}")
        A = transverse * np.eye(3) + (k - transverse) * np.outer(u, u)
        parent = next((j.parent for j in model.joints if j.child == bodies[0]), "base")
        o_new = maps.get(parent, IDENTITY)(o)
        for b in bodies:
            maps[b] = SegmentMap(o, o_new, A)
    return maps


def _path_length(path) -> float:
    pts = np.array([p for _, p in path])
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def _deformed_inertia(I, A):
    S = 0.5 * np.trace(I) * np.eye(3) - I          # second moment of the mass about the CoM
    S = A @ S @ A.T
    return np.trace(S) * np.eye(3) - S


def scale_segments(model, factors: dict, *, transverse: float = 1.0, where: str = "per-segment scaling"):
    """A copy of ``model`` (a :class:`~pilotsim.model.assembly.PilotModel` of the 4-body arm)
    with each segment scaled by its factor (module docstring); the inceptor is dropped."""
    maps = segment_maps(model, factors, transverse=transverse, where=where)
    out = copy.deepcopy(model)
    out.inceptor = None
    out.extra_inceptors = []

    def mp(body):
        return maps.get(body, IDENTITY)

    for b in out.bodies:
        m = mp(b.name)
        b.points = {k: m(v) for k, v in b.points.items()}
        b.com = m(b.com)
        b.inertia = _deformed_inertia(np.asarray(b.inertia, float), m.A)
        for key in ("p0_m", "p1_m"):
            if b.shape.get(key) is not None:
                b.shape[key] = m(b.shape[key])
        if b.shape.get("radius_m"):
            b.shape["radius_m"] *= transverse

    def direction(m, v):
        w = m.A @ np.asarray(v, float)
        return w / np.linalg.norm(w)

    for j in out.joints:
        pc, cc = mp(j.parent), mp(j.child)
        if j.child in maps and j.type in ("generic", "bushing"):
            raise ModelError(f"{where}: joint '{j.name}' ({j.type}) on a scaled body is not supported")
        p_par, p_chi = pc(j.position), cc(j.position)
        if np.abs(p_par - p_chi).max() > 1e-12:
            raise ModelError(f"{where}: joint '{j.name}' would be torn apart by the factors "
                             f"({1e3 * np.abs(p_par - p_chi).max():.3f} mm)")
        j.position = p_chi
        if j.axis is not None:
            j.axis = direction(pc, j.axis)
        if j.axis1 is not None:
            j.axis1 = direction(pc, j.axis1)
        if j.axis2 is not None:
            j.axis2 = direction(cc, j.axis2)
            if abs(j.axis1 @ j.axis2) > 1e-9:
                raise ModelError(f"{where}: joint '{j.name}': the factors make its axes non-perpendicular")
    for mu in out.muscles:
        if any(w.body in maps for w in mu.wraps):
            raise ModelError(f"{where}: muscle '{mu.name}' wraps over a scaled body: per-segment scaling of "
                             f"wrap surfaces is not supported")
        if any(mu.path[k][0] in maps for k in mu.moving):
            raise ModelError(f"{where}: muscle '{mu.name}' has moving path points on a scaled body: per-segment "
                             f"scaling of their frames is not supported")
        l_old = _path_length(mu.path)
        mu.path = [(b, mp(b)(p)) for b, p in mu.path]
        r = _path_length(mu.path) / l_old
        law = (mu.law.scaled(r) if mu.law is not None else None)
        mu.law = law
        mu.L0 = law.L0 if law is not None else mu.L0 * r
        mu.V0 = law.V0 if law is not None else mu.V0
    out.markers = {k: (b, mp(b)(p)) for k, (b, p) in out.markers.items()}
    if out.grip_body is not None:
        out.grip_point = mp(out.grip_body)(out.grip_point)
    out.grips = {k: (b, mp(b)(p)) for k, (b, p) in out.grips.items()}
    out.notes = list(out.notes) + ["segments scaled along their long axes: " + ", ".join(
        f"{s} {float(factors[s]):.4f}" for s in SEGMENT_NAMES) + f" (transverse {transverse:g})"]
    return out
