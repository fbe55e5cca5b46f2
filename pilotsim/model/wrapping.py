"""Muscle-path wrapping over cylinders (issue 15.3), as OpenSim's ``WrapCylinder`` defines the
surface: an infinite cylinder along the z axis of its wrap frame, radius R, optionally one-sided
('quadrant' +x, -x, +y, -y: the path must pass on that side). Written from the geometry (the
obstacle-set method of Garner & Pandy 2000, Comput Methods Biomech Biomed Engin 3:1-30; the
quadrant rule of the OpenSim documentation of WrapObject), not from OpenSim's code.

For a straight segment P -> S (in the wrap frame):
- no wrap if P or S is inside the radius, or if the segment's projection on the cross-section
  misses the circle (also for a one-sided cylinder: measured against OpenSim 4.6 on arm26's
  TRIlongglen, a '+x' cylinder, a segment that misses the circle on the -x side is not wrapped);
- otherwise the path is the geodesic P -> T1 -> helix -> T2 -> S: in the cross-section the tangent
  points from P and S and the arc between them (the shorter one; one-sided: the one whose middle
  lies on the allowed side), and along the axis z grows linearly with the unrolled length
  U = l_P + R phi + l_S, so the length is sqrt(U^2 + dz^2). The cylinder's length is not used.

Derivatives: the geodesic length is stationary with respect to where the tangent points lie on
the surface, so dl/dq is that of the path P -> T1, T2 -> S with T1 and T2 held fixed in the wrap
body (the arc between two points of one rigid body does not change): the tension acts at P and S
along the straight parts and on the wrap body at T1 and T2 (its net wrench).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

QUADRANTS = ("all", "+x", "-x", "+y", "-y")


@dataclass
class CylinderWrap:
    """Result in the wrap frame: tangent points T1, T2 (3,), total length P -> S over the surface,
    and the helical arc length between T1 and T2."""

    T1: np.ndarray
    T2: np.ndarray
    length: float
    arc: float


def cylinder_wrap(P, S, radius: float, quadrant: str = "all") -> CylinderWrap | None:
    """Wrap of the segment P -> S (wrap-frame coordinates) over the cylinder, or None."""
    P, S = np.asarray(P, float), np.asarray(S, float)
    R = float(radius)
    p, s = P[:2], S[:2]
    rp, rs = math.hypot(*p), math.hypot(*s)
    if rp <= R or rs <= R:
        return None
    d = s - p
    dd = float(d @ d)
    t = 0.0 if dd == 0.0 else min(max(-float(p @ d) / dd, 0.0), 1.0)
    c = p + t * d
    dist = math.hypot(*c)
    if dist >= R:
        return None
    side = None
    if quadrant != "all":
        k = 0 if quadrant[1] == "x" else 1
        side = np.zeros(2)
        side[k] = 1.0 if quadrant[0] == "+" else -1.0
    ap, as_ = math.atan2(p[1], p[0]), math.atan2(s[1], s[0])
    bp, bs = math.acos(R / rp), math.acos(R / rs)
    cands = []
    for ccw in (True, False):
        if ccw:
            th1, th2 = ap + bp, as_ - bs
            phi = (th2 - th1) % (2 * math.pi)
            mid = th1 + 0.5 * phi
        else:
            th1, th2 = ap - bp, as_ + bs
            phi = (th1 - th2) % (2 * math.pi)
            mid = th1 - 0.5 * phi
        cands.append((phi, th1, th2, mid))
    if side is None:
        phi, th1, th2, _ = min(cands, key=lambda x: x[0])
    else:
        ok = [x for x in cands if math.cos(x[3]) * side[0] + math.sin(x[3]) * side[1] > 0.0]
        phi, th1, th2, _ = min(ok or cands, key=lambda x: x[0])
    lp, ls = math.sqrt(rp * rp - R * R), math.sqrt(rs * rs - R * R)
    U = lp + R * phi + ls
    dz = float(S[2] - P[2])
    L = math.hypot(U, dz)
    z1 = P[2] + dz * lp / U
    z2 = P[2] + dz * (lp + R * phi) / U
    T1 = np.array([R * math.cos(th1), R * math.sin(th1), z1])
    T2 = np.array([R * math.cos(th2), R * math.sin(th2), z2])
    return CylinderWrap(T1, T2, L, R * phi * L / U)
