"""Muscle-path wrapping over cylinders (issue 15.3), as OpenSim's ``WrapCylinder`` defines the
surface: an infinite cylinder along the z axis of its wrap frame, radius R, optionally one-sided
('quadrant' +x, -x, +y, -y: the path must pass on that side). Written from the geometry (the
obstacle-set method of Garner & Pandy 2000, Comput Methods Biomech Biomed Engin 3:1-30; the
one-sided decision as OpenSim 4.6's WrapCylinder makes it: the rule read from its public source,
reimplemented here, and measured against OpenSim 4.6 itself, see below).

For a straight segment P -> S (in the wrap frame):
- no wrap if P or S is inside the radius;
- two-sided ('all'): no wrap if the segment's projection on the cross-section misses the circle;
  otherwise the shorter of the two arcs;
- one-sided: OpenSim 4.6's WrapCylinder decision (:func:`_one_sided_direction`), which also wraps
  segments that miss the circle on the forbidden side (the path is pulled round the allowed
  side) and can give arcs over half the circumference. Measured against OpenSim 4.6 itself
  (~1100 random segments while developing it, 120 per quadrant in tests/test_wrap_cylinder_quadrant.py; P and S in
  one cross-section): same wrap / no-wrap and the same side everywhere, lengths equal to 1e-9 m,
  except where OpenSim's path goes counter-clockwise over more than half the circle: there
  OpenSim 4.6 reports a length longer by R (4 pi - 2 phi), i.e. more than a full extra turn (cause
  not examined), which is not reproduced here (pilotsim keeps the
  geodesic of the chosen side). Out of the cross-section OpenSim's tangent points are found by
  iteration to 0.1 deg of tangency (differences up to ~1e-4 m for arcs below 90 deg);
- the path is the geodesic P -> T1 -> helix -> T2 -> S: in the cross-section the tangent points
  from P and S and the arc between them on the chosen side, and along the axis z grows linearly
  with the unrolled length U = l_P + R phi + l_S, so the length is sqrt(U^2 + dz^2);
- a finite cylinder (``length``): no wrap only if BOTH tangent points lie beyond its ends (as
  OpenSim 4.6: measured on a 30 mm cylinder, tests/test_wrap_cylinder_quadrant.py; until this
  change one tangent point beyond an end sufficed here).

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


def _dsign(v: float) -> float:
    return 1.0 if v >= 0.0 else -1.0


def _one_sided_direction(p, s, R: float, a1, b1, a2, b2, quadrant: str) -> bool | None:
    """Side of a one-sided cylinder's wrap, in the cross-section (OpenSim 4.6's WrapCylinder
    rule, measured point by point against OpenSim 4.6, see the module docstring): True = the path
    turns counter-clockwise about +z (tangent points a1 of p, b2 of s), False = clockwise (b1,
    a2), None = no wrap. a1/b1 (a2/b2): angles of the two tangent points of p (s), a = ccw one.

    'Active' = on the allowed side (sign of the quadrant's coordinate, 0 counting as +). No wrap
    if p or s is active and the segment misses the circle, unless p and s are on opposite sides
    and the line's closest point to the axis is on the forbidden side (then the path is pulled
    round the allowed side). p and s both on the forbidden side: always wrapped. The side: the
    pair of tangent points with one on the allowed side, judged first by p's pair, then by s's;
    none allowed: the pair whose tangent points are farther apart."""
    k = 0 if quadrant[1] == "x" else 1
    side = 1.0 if quadrant[0] == "+" else -1.0
    if _dsign(p[k]) == side or _dsign(s[k]) == side:
        d = s - p
        dd = float(d @ d)
        t = 0.0 if dd == 0.0 else -float(p @ d) / dd
        c = p + t * d
        hits = 0.0 < t < 1.0 and math.hypot(*c) < R
        if not hits and not (_dsign(p[k]) != _dsign(s[k]) and _dsign(c[k]) != side):
            return None

    def active(a):
        return _dsign(math.cos(a) if k == 0 else math.sin(a)) == side

    def gap(x, y):   # unsigned angle between two directions, [0, pi]
        return math.acos(max(-1.0, min(1.0, math.cos(x - y))))

    if active(a1) and active(b1):
        ccw = not active(a2)
    elif active(a1) or active(b1):
        ccw = active(a1)
    elif active(a2) or active(b2):
        ccw = not active(a2)
    else:
        ccw = gap(a1, b2) > gap(b1, a2)
    return ccw


def cylinder_wrap_reference(P, S, radius: float, quadrant: str = "all",
                            length: float | None = None) -> CylinderWrap | None:
    """The original numpy/math implementation of :func:`cylinder_wrap`, kept as the reference
    its scalar kernel is tested against (tests/test_wrap_fast.py).

    Wrap of the segment P -> S (wrap-frame coordinates) over the cylinder, or None.

    ``length``: the cylinder's length (centred on the frame origin); a path whose two tangent
    points both fall beyond the ends is not wrapped (OpenSim 4.6's rule). None: infinite."""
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
    ap, as_ = math.atan2(p[1], p[0]), math.atan2(s[1], s[0])
    bp, bs = math.acos(R / rp), math.acos(R / rs)
    if quadrant == "all":
        if dist >= R:
            return None
        ccw = (as_ - bs - ap - bp) % (2 * math.pi) <= (ap - bp - as_ - bs) % (2 * math.pi)
    else:
        ccw = _one_sided_direction(p, s, R, ap + bp, ap - bp, as_ + bs, as_ - bs, quadrant)
        if ccw is None:
            return None
    if ccw:
        th1, th2 = ap + bp, as_ - bs
        phi = (th2 - th1) % (2 * math.pi)
    else:
        th1, th2 = ap - bp, as_ + bs
        phi = (th1 - th2) % (2 * math.pi)
    lp, ls = math.sqrt(rp * rp - R * R), math.sqrt(rs * rs - R * R)
    U = lp + R * phi + ls
    dz = float(S[2] - P[2])
    L = math.hypot(U, dz)
    z1 = P[2] + dz * lp / U
    z2 = P[2] + dz * (lp + R * phi) / U
    if length is not None and min(abs(z1), abs(z2)) > 0.5 * length:
        return None
    T1 = np.array([R * math.cos(th1), R * math.sin(th1), z1])
    T2 = np.array([R * math.cos(th2), R * math.sin(th2), z2])
    return CylinderWrap(T1, T2, L, R * phi * L / U)


# ------------------------------------------------------------------------- spheres and ellipsoids
QUADRANTS_3D = ("all", "+x", "-x", "+y", "-y", "+z", "-z")


def _side_vector(quadrant: str) -> np.ndarray | None:
    """Unit vector of a one-sided quadrant ('+x' ... '-z') in the wrap frame, None for 'all'."""
    if quadrant == "all":
        return None
    v = np.zeros(3)
    v["xyz".index(quadrant[1])] = 1.0 if quadrant[0] == "+" else -1.0
    return v


def _great_circle(p, s, quadrant: str, scale=None):
    """Wrap of the segment p -> s over the UNIT sphere: (t1, t2, phi, plane normal) or None.

    The path lies in the plane through the centre, p and s (a great circle, the geodesic): tangent
    points t1 (from p) and t2 (towards s) and the arc angle phi between them; of the two arcs the
    shorter, or for a one-sided surface the one whose middle lies on the allowed side (measured
    after ``scale``, the radii of an ellipsoid mapped onto this sphere). None if p or s is inside
    or the straight segment misses the sphere. The arc runs from t1 to t2 positively about the
    returned plane normal."""
    rp, rs = float(np.linalg.norm(p)), float(np.linalg.norm(s))
    if rp <= 1.0 or rs <= 1.0:
        return None
    d = s - p
    dd = float(d @ d)
    t = 0.0 if dd == 0.0 else min(max(-float(p @ d) / dd, 0.0), 1.0)
    if float(np.linalg.norm(p + t * d)) >= 1.0:
        return None
    n = np.cross(p, s)
    if np.linalg.norm(n) < 1e-12 * rp * rs:   # p, centre, s collinear: any plane through them
        a = np.eye(3)[int(np.argmin(np.abs(p)))]
        n = np.cross(p, a)
    n = n / np.linalg.norm(n)
    e1 = p / rp
    e2 = np.cross(n, e1)                      # in-plane, 90 deg from p towards s (ccw about n)
    ang_s = math.atan2(float(s @ e2), float(s @ e1))
    bp, bs = math.acos(1.0 / rp), math.acos(1.0 / rs)
    side = _side_vector(quadrant)
    cands = []
    for ccw in (True, False):
        if ccw:   # about +n: from p's tangent point at +bp to s's at ang_s - bs
            th1, th2 = bp, ang_s - bs
            phi = (th2 - th1) % (2 * math.pi)
            mid = th1 + 0.5 * phi
        else:
            th1, th2 = -bp, ang_s + bs
            phi = (th1 - th2) % (2 * math.pi)
            mid = th1 - 0.5 * phi
        cands.append((phi, th1, th2, mid, 1.0 if ccw else -1.0))
    if side is None:
        phi, th1, th2, _, sg = min(cands, key=lambda x: x[0])
    else:
        sc = np.ones(3) if scale is None else np.asarray(scale, float)
        ok = [x for x in cands if float((sc * (math.cos(x[3]) * e1 + math.sin(x[3]) * e2)) @ side) > 0.0]
        phi, th1, th2, _, sg = min(ok or cands, key=lambda x: x[0])
    t1 = math.cos(th1) * e1 + math.sin(th1) * e2
    t2 = math.cos(th2) * e1 + math.sin(th2) * e2
    return t1, t2, phi, sg * n


@dataclass
class SurfaceWrap:
    """Wrap over a sphere or ellipsoid in the wrap frame: tangent points T1, T2, the length of the
    surface path between them (``arc``) and the total P -> S length."""

    T1: np.ndarray
    T2: np.ndarray
    length: float
    arc: float


def sphere_wrap(P, S, radius: float, quadrant: str = "all") -> SurfaceWrap | None:
    """Shortest path P -> S over a sphere of ``radius`` centred at the wrap-frame origin (exact:
    the great circle in the plane of the centre, P and S), or None (see :func:`_great_circle`)."""
    P, S = np.asarray(P, float), np.asarray(S, float)
    R = float(radius)
    g = _great_circle(P / R, S / R, quadrant)
    if g is None:
        return None
    t1, t2, phi, _ = g
    T1, T2 = R * t1, R * t2
    arc = R * phi
    return SurfaceWrap(T1, T2, float(np.linalg.norm(T1 - P) + arc + np.linalg.norm(S - T2)), arc)


#: RK4 steps of the ellipsoid geodesic (fixed, so the length is a smooth function of P and S;
#: 32 steps: length within 2e-10 m of 400 steps on a 35 x 20 x 25 mm ellipsoid, 0.018 m arc)
GEODESIC_STEPS = 32


def _geodesic(x, v, s, r2inv, steps=GEODESIC_STEPS):
    """Integrate the unit-speed geodesic x'' = -(v' D^-2 v / |D^-2 x|^2) D^-2 x on the ellipsoid
    sum x_i^2 / r_i^2 = 1 from (x, v) over arc length s (RK4); returns (x, v) at the end."""
    a0, a1, a2 = r2inv
    x0, x1, x2 = x
    v0, v1, v2 = v
    h = s / steps

    def acc(x0, x1, x2, v0, v1, v2):
        g0, g1, g2 = a0 * x0, a1 * x1, a2 * x2
        k = (a0 * v0 * v0 + a1 * v1 * v1 + a2 * v2 * v2) / (g0 * g0 + g1 * g1 + g2 * g2)
        return -k * g0, -k * g1, -k * g2

    for _ in range(steps):
        k1 = acc(x0, x1, x2, v0, v1, v2)
        h2 = 0.5 * h
        y0, y1, y2 = x0 + h2 * v0, x1 + h2 * v1, x2 + h2 * v2
        w0, w1, w2 = v0 + h2 * k1[0], v1 + h2 * k1[1], v2 + h2 * k1[2]
        k2 = acc(y0, y1, y2, w0, w1, w2)
        z0, z1, z2 = x0 + h2 * w0, x1 + h2 * w1, x2 + h2 * w2
        u0, u1, u2 = v0 + h2 * k2[0], v1 + h2 * k2[1], v2 + h2 * k2[2]
        k3 = acc(z0, z1, z2, u0, u1, u2)
        c0, c1, c2 = x0 + h * u0, x1 + h * u1, x2 + h * u2
        d0, d1, d2 = v0 + h * k3[0], v1 + h * k3[1], v2 + h * k3[2]
        k4 = acc(c0, c1, c2, d0, d1, d2)
        x0 += h / 6 * (v0 + 2 * w0 + 2 * u0 + d0)
        x1 += h / 6 * (v1 + 2 * w1 + 2 * u1 + d1)
        x2 += h / 6 * (v2 + 2 * w2 + 2 * u2 + d2)
        v0 += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v1 += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        v2 += h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
    return np.array([x0, x1, x2]), np.array([v0, v1, v2])


#: recent solutions [(P, S, (theta, s), reference axis)] per (radii, quadrant): the warm starts.
#: Several muscles wrap the same surface (Seth 2019: 13 over the thoracic ellipsoid); with one
#: entry per surface each muscle overwrote the others' start and every evaluation started cold
#: from the great circle (~8 Newton steps instead of 1-2). Up to _LAST_KEEP entries, newest first.
_LAST: dict = {}
_LAST_REF: dict = {}   # the reference implementation's
_LAST_KEEP = 64


def scale_of(r) -> float:
    return float(np.max(r))



# ---------------------------------------------------------------- ellipsoid kernel (numba optional)
# Issue 15 (speed): the ellipsoid's shooting Newton iteration in scalar code, compiled by numba
# when it is installed (the optional extra ``fast``) and plain Python otherwise. Same arithmetic
# as ellipsoid_wrap_reference's numpy code (the 2 x 2 Newton system by Cramer's rule instead of
# LAPACK): equal to 1e-12 m (tests/test_wrap_fast.py). Measured (docs/osim_import.md, "Speed of
# the imported arm26"): a cold-started ellipsoid wrap 7.4 ms (numpy reference), 0.4 ms (this
# kernel as plain Python), 26 us (numba); warm-started as in a drop ~1.3 ms -> ~12 us.
from pilotsim import jit as _jit  # noqa: E402

HAVE_NUMBA, _njit = _jit.HAVE_NUMBA, _jit.njit


def cylinder_wrap(P, S, radius: float, quadrant: str = "all", length: float | None = None) -> CylinderWrap | None:
    """Wrap of the segment P -> S (wrap-frame coordinates) over the cylinder, or None.

    ``length``: the cylinder's length (centred on the frame origin); a path whose two tangent
    points both fall beyond the ends is not wrapped (OpenSim 4.6's rule). None: infinite.
    Evaluated by the scalar kernel :func:`_cylinder_core` (numba where installed; the same
    arithmetic as :func:`cylinder_wrap_reference`)."""
    Pt = (float(P[0]), float(P[1]), float(P[2]))
    St = (float(S[0]), float(S[1]), float(S[2]))
    st, T1, T2, L, arc = _cylinder_core(Pt, St, float(radius), _QCODE[quadrant],
                                        -1.0 if length is None else float(length))
    if st == 0:
        return None
    return CylinderWrap(np.array(T1), np.array(T2), L, arc)


_QCODE = {q: k for k, q in enumerate(QUADRANTS)}


@_njit(cache=True)
def _dsign_nb(v):
    return 1.0 if v >= 0.0 else -1.0


@_njit(cache=True)
def _one_sided_code(p0, p1, s0, s1, R, a1, b1, a2, b2, qcode):
    """:func:`_one_sided_direction` on scalars (qcode: index in QUADRANTS): 0 no wrap, 1 ccw, 2 cw."""
    k = 0 if qcode <= 2 else 1
    side = 1.0 if qcode % 2 == 1 else -1.0
    pk, sk = (p0, s0) if k == 0 else (p1, s1)
    if _dsign_nb(pk) == side or _dsign_nb(sk) == side:
        d0, d1 = s0 - p0, s1 - p1
        dd = d0 * d0 + d1 * d1
        t = 0.0 if dd == 0.0 else -(p0 * d0 + p1 * d1) / dd
        c0, c1 = p0 + t * d0, p1 + t * d1
        hits = 0.0 < t < 1.0 and math.hypot(c0, c1) < R
        ck = c0 if k == 0 else c1
        if not hits and not (_dsign_nb(pk) != _dsign_nb(sk) and _dsign_nb(ck) != side):
            return 0
    act_a1 = _dsign_nb(math.cos(a1) if k == 0 else math.sin(a1)) == side
    act_b1 = _dsign_nb(math.cos(b1) if k == 0 else math.sin(b1)) == side
    act_a2 = _dsign_nb(math.cos(a2) if k == 0 else math.sin(a2)) == side
    act_b2 = _dsign_nb(math.cos(b2) if k == 0 else math.sin(b2)) == side
    if act_a1 and act_b1:
        ccw = not act_a2
    elif act_a1 or act_b1:
        ccw = act_a1
    elif act_a2 or act_b2:
        ccw = not act_a2
    else:
        ccw = (math.acos(max(-1.0, min(1.0, math.cos(a1 - b2))))
               > math.acos(max(-1.0, min(1.0, math.cos(b1 - a2)))))
    return 1 if ccw else 2


@_njit(cache=True)
def _cylinder_core(P, S, R, qcode, length):
    """:func:`cylinder_wrap_reference` on scalars (length < 0: infinite):
    (status 0 no wrap / 1 wrapped, T1, T2, length, arc)."""
    z3 = (0.0, 0.0, 0.0)
    p0, p1, s0, s1 = P[0], P[1], S[0], S[1]
    rp, rs = math.hypot(p0, p1), math.hypot(s0, s1)
    if rp <= R or rs <= R:
        return 0, z3, z3, 0.0, 0.0
    d0, d1 = s0 - p0, s1 - p1
    dd = d0 * d0 + d1 * d1
    t = 0.0 if dd == 0.0 else min(max(-(p0 * d0 + p1 * d1) / dd, 0.0), 1.0)
    dist = math.hypot(p0 + t * d0, p1 + t * d1)
    ap, as_ = math.atan2(p1, p0), math.atan2(s1, s0)
    bp, bs = math.acos(R / rp), math.acos(R / rs)
    two_pi = 2 * math.pi
    if qcode == 0:
        if dist >= R:
            return 0, z3, z3, 0.0, 0.0
        ccw = (as_ - bs - ap - bp) % two_pi <= (ap - bp - as_ - bs) % two_pi
    else:
        c = _one_sided_code(p0, p1, s0, s1, R, ap + bp, ap - bp, as_ + bs, as_ - bs, qcode)
        if c == 0:
            return 0, z3, z3, 0.0, 0.0
        ccw = c == 1
    if ccw:
        th1, th2 = ap + bp, as_ - bs
        phi = (th2 - th1) % two_pi
    else:
        th1, th2 = ap - bp, as_ + bs
        phi = (th1 - th2) % two_pi
    lp, ls = math.sqrt(rp * rp - R * R), math.sqrt(rs * rs - R * R)
    U = lp + R * phi + ls
    dz = S[2] - P[2]
    L = math.hypot(U, dz)
    z1 = P[2] + dz * lp / U
    z2 = P[2] + dz * (lp + R * phi) / U
    if length >= 0.0 and min(abs(z1), abs(z2)) > 0.5 * length:
        return 0, z3, z3, 0.0, 0.0
    return 1, (R * math.cos(th1), R * math.sin(th1), z1), (R * math.cos(th2), R * math.sin(th2), z2), L, R * phi * L / U


@_njit(cache=True)
def _geo_acc(a0, a1, a2, x0, x1, x2, v0, v1, v2):
    g0, g1, g2 = a0 * x0, a1 * x1, a2 * x2
    k = (a0 * v0 * v0 + a1 * v1 * v1 + a2 * v2 * v2) / (g0 * g0 + g1 * g1 + g2 * g2)
    return -k * g0, -k * g1, -k * g2


@_njit(cache=True)
def _geodesic_scalar(x0, x1, x2, v0, v1, v2, s, a0, a1, a2, steps):
    """:func:`_geodesic` on scalars (the same RK4 steps)."""
    h = s / steps
    for _ in range(steps):
        k10, k11, k12 = _geo_acc(a0, a1, a2, x0, x1, x2, v0, v1, v2)
        h2 = 0.5 * h
        y0, y1, y2 = x0 + h2 * v0, x1 + h2 * v1, x2 + h2 * v2
        w0, w1, w2 = v0 + h2 * k10, v1 + h2 * k11, v2 + h2 * k12
        k20, k21, k22 = _geo_acc(a0, a1, a2, y0, y1, y2, w0, w1, w2)
        z0, z1, z2 = x0 + h2 * w0, x1 + h2 * w1, x2 + h2 * w2
        u0, u1, u2 = v0 + h2 * k20, v1 + h2 * k21, v2 + h2 * k22
        k30, k31, k32 = _geo_acc(a0, a1, a2, z0, z1, z2, u0, u1, u2)
        c0, c1, c2 = x0 + h * u0, x1 + h * u1, x2 + h * u2
        d0, d1, d2 = v0 + h * k30, v1 + h * k31, v2 + h * k32
        k40, k41, k42 = _geo_acc(a0, a1, a2, c0, c1, c2, d0, d1, d2)
        x0 += h / 6 * (v0 + 2 * w0 + 2 * u0 + d0)
        x1 += h / 6 * (v1 + 2 * w1 + 2 * u1 + d1)
        x2 += h / 6 * (v2 + 2 * w2 + 2 * u2 + d2)
        v0 += h / 6 * (k10 + 2 * k20 + 2 * k30 + k40)
        v1 += h / 6 * (k11 + 2 * k21 + 2 * k31 + k41)
        v2 += h / 6 * (k12 + 2 * k22 + 2 * k32 + k42)
    return x0, x1, x2, v0, v1, v2


@_njit(cache=True)
def _ellipsoid_shoot(theta, sl, P, S, r, r2inv, c0, rho, e1, e2):
    """The shooting residual of :func:`ellipsoid_wrap` at (theta, s): (f0, f1, T1, T2, ahead)."""
    ct, st = math.cos(theta), math.sin(theta)
    t0 = r[0] * (c0[0] + rho * (ct * e1[0] + st * e2[0]))
    t1 = r[1] * (c0[1] + rho * (ct * e1[1] + st * e2[1]))
    t2 = r[2] * (c0[2] + rho * (ct * e1[2] + st * e2[2]))
    v0, v1, v2 = t0 - P[0], t1 - P[1], t2 - P[2]
    nv = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    v0, v1, v2 = v0 / nv, v1 / nv, v2 / nv
    a0, a1, a2 = r2inv
    x0, x1, x2, w0, w1, w2 = _geodesic_scalar(t0, t1, t2, v0, v1, v2, sl, a0, a1, a2, GEODESIC_STEPS)
    sc = math.sqrt(x0 * x0 * a0 + x1 * x1 * a1 + x2 * x2 * a2)   # remove the integration drift (~1e-9)
    x0, x1, x2 = x0 / sc, x1 / sc, x2 / sc
    n0, n1, n2 = a0 * x0, a1 * x1, a2 * x2
    nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 / nn, n1 / nn, n2 / nn
    vn = w0 * n0 + w1 * n1 + w2 * n2
    w0, w1, w2 = w0 - vn * n0, w1 - vn * n1, w2 - vn * n2
    nw = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    w0, w1, w2 = w0 / nw, w1 / nw, w2 / nw
    d0, d1, d2 = S[0] - x0, S[1] - x1, S[2] - x2
    ahead = d0 * w0 + d1 * w1 + d2 * w2
    q0, q1, q2 = d0 - ahead * w0, d1 - ahead * w1, d2 - ahead * w2   # the part not along the tangent
    b0, b1, b2 = w1 * n2 - w2 * n1, w2 * n0 - w0 * n2, w0 * n1 - w1 * n0
    return (q0 * n0 + q1 * n1 + q2 * n2, q0 * b0 + q1 * b1 + q2 * b2, (t0, t1, t2), (x0, x1, x2), ahead)


@_njit(cache=True)
def _ellipsoid_newton(z0, z1, P, S, r, r2inv, c0, rho, e1, e2, tol, max_iter, scale):
    """Damped Newton on (theta, s) of :func:`ellipsoid_wrap` (as ellipsoid_wrap_reference):
    (converged-or-stopped flag (False: singular Jacobian), theta, s, |f|, T1, T2, ahead)."""
    f0, f1, T1, T2, ahead = _ellipsoid_shoot(z0, z1, P, S, r, r2inv, c0, rho, e1, e2)
    fn = math.sqrt(f0 * f0 + f1 * f1)
    for _ in range(max_iter):
        if fn < tol * max(scale, 1.0):
            break
        h0, h1 = 1e-7, 1e-7 * max(z1, scale)
        g0, g1, _, _, _ = _ellipsoid_shoot(z0 + h0, z1, P, S, r, r2inv, c0, rho, e1, e2)
        j00, j10 = (g0 - f0) / h0, (g1 - f1) / h0
        g0, g1, _, _, _ = _ellipsoid_shoot(z0, z1 + h1, P, S, r, r2inv, c0, rho, e1, e2)
        j01, j11 = (g0 - f0) / h1, (g1 - f1) / h1
        det = j00 * j11 - j01 * j10
        if det == 0.0 or not math.isfinite(det):
            return False, z0, z1, fn, T1, T2, ahead
        d0 = -(j11 * f0 - j01 * f1) / det
        d1 = -(-j10 * f0 + j00 * f1) / det
        lam = 1.0
        accepted = False
        while lam > 1e-4:
            y0, y1 = z0 + lam * d0, z1 + lam * d1
            if y1 > 0:
                q0, q1, U1, U2, an = _ellipsoid_shoot(y0, y1, P, S, r, r2inv, c0, rho, e1, e2)
                qn = math.sqrt(q0 * q0 + q1 * q1)
                if qn < fn:
                    z0, z1, f0, f1, fn, T1, T2, ahead = y0, y1, q0, q1, qn, U1, U2, an
                    accepted = True
                    break
            lam *= 0.5
        if not accepted:
            break
    return True, z0, z1, fn, T1, T2, ahead


def ellipsoid_wrap(P, S, radii, quadrant: str = "all", *, tol: float = 1e-13,
                   max_iter: int = 40) -> SurfaceWrap | None:
    """Shortest path P -> S over the ellipsoid sum (x_i / r_i)^2 = 1 (wrap-frame coordinates,
    ``radii`` along the frame's x, y, z), or None.

    Method (written for pilotsim; OpenSim's WrapEllipsoid computes a different, planar path): the
    path is straight from P to a tangent point T1, a geodesic of the ellipsoid from T1 to T2, and
    straight from T2 to S; such a path is the shortest when it is tangent at both ends (the first
    variation of its length vanishes). Under x = D u (D = diag(radii)) the points from which the
    line to P touches the ellipsoid map onto a circle of the unit sphere ({u : u . D^-1 P = 1});
    T1 is parametrised by its angle theta on that circle, the geodesic leaves T1 along
    (T1 - P)/|T1 - P| and is integrated for an arc length s (RK4, :data:`GEODESIC_STEPS` fixed
    steps, so the result is a smooth function of P and S); theta and s are solved by Newton
    (finite-difference Jacobian, damped) so that the geodesic's end T2 sees S along its tangent.
    Start: the great-circle wrap of D^-1 P -> D^-1 S over the unit sphere (exact for a sphere).
    Wrap or not, and which side, as for :func:`sphere_wrap` in the mapped coordinates (no wrap if
    P or S is inside or the straight segment misses the ellipsoid; one-sided: the side whose
    middle lies in the allowed half-space)."""
    Pt = (float(P[0]), float(P[1]), float(P[2]))
    St = (float(S[0]), float(S[1]), float(S[2]))
    rt = (float(radii[0]), float(radii[1]), float(radii[2]))
    rmax = max(rt)
    if max(rt) - min(rt) <= 1e-12 * rmax:
        return sphere_wrap(P, S, float(np.mean(rt)), quadrant)
    a = [abs(Pt[k] / rt[k]) for k in range(3)]
    iref = a.index(min(a))                    # the in-plane reference axis (see the kernel)
    # start: a recent solution of this surface and side where P and S moved little (Newton then
    # needs one or two steps; up to _LAST_KEEP per surface, newest first), else the mapped great
    # circle; a stalled Newton restarts from 12 tangent-point angles (ellipsoid_wrap_reference)
    key = (rt, quadrant)
    recent = _LAST.setdefault(key, [])
    near = 1e-3 * rmax
    hit, z0, z1 = None, 0.0, 0.0
    for m, last in enumerate(recent):
        if last[3] == iref and max(abs(x - y) for x, y in zip(last[0], Pt)) < near \
                and max(abs(x - y) for x, y in zip(last[1], St)) < near:
            (z0, z1), hit = last[2], m
            break
    code = _SIDE_CODE[quadrant]
    st, z0n, z1n, fn, T1, T2, ahead, zs0, zs1 = _ellipsoid_core(Pt, St, rt, code, hit is not None, z0, z1, tol, max_iter)
    if st == 0:
        return None
    if st != 1 or ahead <= 0.0 or z1n <= 0.0 or fn > 1e-9 * rmax:
        best = None
        for k in range(1, 12):
            sk = _ellipsoid_core(Pt, St, rt, code, True, zs0 + k * math.pi / 6, zs1, tol, max_iter)
            if sk[0] == 1 and sk[6] > 0.0 and sk[2] > 0.0 and sk[3] <= 1e-9 * rmax:
                Lk = (math.sqrt(sum((a_ - b_) ** 2 for a_, b_ in zip(sk[4], Pt))) + sk[2]
                      + math.sqrt(sum((a_ - b_) ** 2 for a_, b_ in zip(St, sk[5]))))
                if best is None or Lk < best[0]:
                    best = (Lk, sk)
        if best is None:
            return None
        _, z0n, z1n, fn, T1, T2, ahead, _, _ = best[1]
    if hit is not None:
        del recent[hit]
    recent.insert(0, (Pt, St, (z0n, z1n), iref))
    del recent[_LAST_KEEP:]
    l1 = math.sqrt((T1[0] - Pt[0]) ** 2 + (T1[1] - Pt[1]) ** 2 + (T1[2] - Pt[2]) ** 2)
    l2 = math.sqrt((St[0] - T2[0]) ** 2 + (St[1] - T2[1]) ** 2 + (St[2] - T2[2]) ** 2)
    return SurfaceWrap(np.array(T1), np.array(T2), l1 + z1n + l2, float(z1n))


_SIDE_CODE = {q: k for k, q in enumerate(QUADRANTS_3D)}


@_njit(cache=True)
def _great_circle_scalar(p, s, side_code, sc):
    """:func:`_great_circle` on 3-tuples (side_code: index in QUADRANTS_3D; sc: the scale):
    (ok, t1, t2, phi, signed plane normal)."""
    z3 = (0.0, 0.0, 0.0)
    rp = math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
    rs = math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
    if rp <= 1.0 or rs <= 1.0:
        return False, z3, z3, 0.0, z3
    d0, d1, d2 = s[0] - p[0], s[1] - p[1], s[2] - p[2]
    dd = d0 * d0 + d1 * d1 + d2 * d2
    t = 0.0 if dd == 0.0 else min(max(-(p[0] * d0 + p[1] * d1 + p[2] * d2) / dd, 0.0), 1.0)
    c0, c1, c2 = p[0] + t * d0, p[1] + t * d1, p[2] + t * d2
    if math.sqrt(c0 * c0 + c1 * c1 + c2 * c2) >= 1.0:
        return False, z3, z3, 0.0, z3
    n0, n1, n2 = p[1] * s[2] - p[2] * s[1], p[2] * s[0] - p[0] * s[2], p[0] * s[1] - p[1] * s[0]
    if math.sqrt(n0 * n0 + n1 * n1 + n2 * n2) < 1e-12 * rp * rs:   # p, centre, s collinear
        ap = (abs(p[0]), abs(p[1]), abs(p[2]))
        k = 0 if ap[0] <= ap[1] and ap[0] <= ap[2] else (1 if ap[1] <= ap[2] else 2)
        a0, a1, a2 = (1.0 if k == 0 else 0.0), (1.0 if k == 1 else 0.0), (1.0 if k == 2 else 0.0)
        n0, n1, n2 = p[1] * a2 - p[2] * a1, p[2] * a0 - p[0] * a2, p[0] * a1 - p[1] * a0
    nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 / nn, n1 / nn, n2 / nn
    e10, e11, e12 = p[0] / rp, p[1] / rp, p[2] / rp
    e20, e21, e22 = n1 * e12 - n2 * e11, n2 * e10 - n0 * e12, n0 * e11 - n1 * e10
    ang_s = math.atan2(s[0] * e20 + s[1] * e21 + s[2] * e22, s[0] * e10 + s[1] * e11 + s[2] * e12)
    bp, bs = math.acos(1.0 / rp), math.acos(1.0 / rs)
    two_pi = 2 * math.pi
    # candidate ccw (about +n) and cw
    th1a, th2a = bp, ang_s - bs
    phia = (th2a - th1a) % two_pi
    mida = th1a + 0.5 * phia
    th1b, th2b = -bp, ang_s + bs
    phib = (th1b - th2b) % two_pi
    midb = th1b - 0.5 * phib
    if side_code == 0:
        ccw = phia <= phib
    else:
        k = (side_code - 1) // 2
        sg = 1.0 if side_code % 2 == 1 else -1.0
        oka = sg * sc[k] * (math.cos(mida) * (e10, e11, e12)[k] + math.sin(mida) * (e20, e21, e22)[k]) > 0.0
        okb = sg * sc[k] * (math.cos(midb) * (e10, e11, e12)[k] + math.sin(midb) * (e20, e21, e22)[k]) > 0.0
        if oka and not okb:
            ccw = True
        elif okb and not oka:
            ccw = False
        else:
            ccw = phia <= phib
    if ccw:
        th1, th2, phi, sgn = th1a, th2a, phia, 1.0
    else:
        th1, th2, phi, sgn = th1b, th2b, phib, -1.0
    c1_, s1_, c2_, s2_ = math.cos(th1), math.sin(th1), math.cos(th2), math.sin(th2)
    t1 = (c1_ * e10 + s1_ * e20, c1_ * e11 + s1_ * e21, c1_ * e12 + s1_ * e22)
    t2 = (c2_ * e10 + s2_ * e20, c2_ * e11 + s2_ * e21, c2_ * e12 + s2_ * e22)
    return True, t1, t2, phi, (sgn * n0, sgn * n1, sgn * n2)


@_njit(cache=True)
def _ellipsoid_core(P, S, r, side_code, warm, z0, z1, tol, max_iter):
    """The whole of :func:`ellipsoid_wrap` after the warm-start look-up (scalar, numba where
    installed): (status 0 no wrap / 1 solved / 2 singular, theta, s, |f|, T1, T2, ahead, start
    theta, start s)."""
    z3 = (0.0, 0.0, 0.0)
    p = (P[0] / r[0], P[1] / r[1], P[2] / r[2])
    s = (S[0] / r[0], S[1] / r[1], S[2] / r[2])
    ok, t1, t2, phi, n = _great_circle_scalar(p, s, side_code, r)
    if not ok:
        return 0, 0.0, 0.0, 0.0, z3, z3, 0.0, 0.0, 0.0
    r2inv = (1.0 / r[0] ** 2, 1.0 / r[1] ** 2, 1.0 / r[2] ** 2)
    rp = math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
    c0 = (p[0] / rp ** 2, p[1] / rp ** 2, p[2] / rp ** 2)
    rho = math.sqrt(max(1.0 - 1.0 / rp ** 2, 0.0))
    ph = (p[0] / rp, p[1] / rp, p[2] / rp)
    ap = (abs(ph[0]), abs(ph[1]), abs(ph[2]))
    k = 0 if ap[0] <= ap[1] and ap[0] <= ap[2] else (1 if ap[1] <= ap[2] else 2)
    rf = ((1.0 if k == 0 else 0.0), (1.0 if k == 1 else 0.0), (1.0 if k == 2 else 0.0))
    dot = rf[0] * ph[0] + rf[1] * ph[1] + rf[2] * ph[2]
    e1 = (rf[0] - dot * ph[0], rf[1] - dot * ph[1], rf[2] - dot * ph[2])
    ne = math.sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2])
    e1 = (e1[0] / ne, e1[1] / ne, e1[2] / ne)
    e2 = (ph[1] * e1[2] - ph[2] * e1[1], ph[2] * e1[0] - ph[0] * e1[2], ph[0] * e1[1] - ph[1] * e1[0])
    scale = max(r[0], max(r[1], r[2]))
    if not warm:
        # the mapped great circle's arc, its length measured on the ellipsoid (32 chords)
        m = (n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2], n[0] * t1[1] - n[1] * t1[0])
        L = 0.0
        x_0, x_1, x_2 = r[0] * t1[0], r[1] * t1[1], r[2] * t1[2]
        for i in range(1, 33):
            kk = i / 32.0
            ck, sk = math.cos(kk * phi), math.sin(kk * phi)
            y0, y1, y2 = r[0] * (ck * t1[0] + sk * m[0]), r[1] * (ck * t1[1] + sk * m[1]), r[2] * (ck * t1[2] + sk * m[2])
            L += math.sqrt((y0 - x_0) ** 2 + (y1 - x_1) ** 2 + (y2 - x_2) ** 2)
            x_0, x_1, x_2 = y0, y1, y2
        d0, d1, d2 = t1[0] - c0[0], t1[1] - c0[1], t1[2] - c0[2]
        z0 = math.atan2(d0 * e2[0] + d1 * e2[1] + d2 * e2[2], d0 * e1[0] + d1 * e1[1] + d2 * e1[2])
        z1 = L
    ok2, y0, y1, fn, T1, T2, ahead = _ellipsoid_newton(z0, z1, P, S, r, r2inv, c0, rho, e1, e2, tol, max_iter, scale)
    return (1 if ok2 else 2), y0, y1, fn, T1, T2, ahead, z0, z1


def ellipsoid_wrap_reference(P, S, radii, quadrant: str = "all", *, tol: float = 1e-13,
                             max_iter: int = 40) -> SurfaceWrap | None:
    """The original numpy implementation of :func:`ellipsoid_wrap` (kept as the reference its
    fast kernel is tested against, tests/test_wrap_fast.py): the same method, problem and
    result (see :func:`ellipsoid_wrap`)."""
    P, S = np.asarray(P, float), np.asarray(S, float)
    r = np.asarray(radii, float)
    if np.ptp(r) <= 1e-12 * r.max():
        return sphere_wrap(P, S, float(r.mean()), quadrant)
    p, s = P / r, S / r
    g = _great_circle(p, s, quadrant, scale=r)
    if g is None:
        return None
    t1, t2, phi, n = g
    r2inv = tuple(1.0 / r ** 2)
    rp = float(np.linalg.norm(p))
    c0 = p / rp ** 2
    rho = math.sqrt(max(1.0 - 1.0 / rp ** 2, 0.0))
    ph = p / rp
    ref = np.eye(3)[int(np.argmin(np.abs(ph)))]
    e1 = ref - (ref @ ph) * ph                # a fixed in-plane reference, so theta is a smooth coordinate
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(ph, e1)

    def tangent_point(theta):
        u = c0 + rho * (math.cos(theta) * e1 + math.sin(theta) * e2)
        return r * u

    def shoot(z):
        theta, sl = z
        T1 = tangent_point(theta)
        v = T1 - P
        v /= np.linalg.norm(v)
        T2, v2 = _geodesic(T1, v, sl, r2inv)
        T2 = T2 / math.sqrt(float(np.sum(T2 * T2 * np.asarray(r2inv))))   # remove the integration drift (~1e-9)
        nrm = np.asarray(r2inv) * T2
        nrm /= np.linalg.norm(nrm)
        v2 = v2 - (v2 @ nrm) * nrm
        v2 = v2 / np.linalg.norm(v2)
        w = S - T2
        res = w - (w @ v2) * v2          # the part of T2 -> S not along the geodesic's tangent
        b = np.cross(v2, nrm)
        return np.array([res @ nrm, res @ b]), T1, T2, float(w @ v2)

    # start: the last solution of this surface and side if P and S moved little (Newton then needs
    # one or two steps), else the mapped great circle, its arc length measured on the ellipsoid
    key = (tuple(r), quadrant)
    recent = _LAST_REF.setdefault(key, [])
    z = None
    near = 1e-3 * scale_of(r)
    hit = None
    for m, last in enumerate(recent):
        if np.abs(last[0] - P).max() < near and np.abs(last[1] - S).max() < near \
                and np.abs(last[3] - ref).max() == 0.0:
            z, hit = last[2].copy(), m
            break
    if z is None:
        ks = np.linspace(0.0, 1.0, 33)
        arc_pts = np.array([r * (math.cos(k * phi) * t1 + math.sin(k * phi) * np.cross(n, t1)) for k in ks])
        d1 = t1 - c0
        z = np.array([math.atan2(float(d1 @ e2), float(d1 @ e1)),
                      float(np.sum(np.linalg.norm(np.diff(arc_pts, axis=0), axis=1)))])
    scale = float(r.max())

    def newton(z):
        f, T1, T2, ahead = shoot(z)
        for _ in range(max_iter):
            if np.linalg.norm(f) < tol * max(scale, 1.0):
                break
            J = np.zeros((2, 2))
            hs = (1e-7, 1e-7 * max(z[1], scale))
            for k in range(2):
                zp = z.copy()
                zp[k] += hs[k]
                J[:, k] = (shoot(zp)[0] - f) / hs[k]
            try:
                dz = -np.linalg.solve(J, f)
            except np.linalg.LinAlgError:
                return None
            lam = 1.0
            while lam > 1e-4:
                zn = z + lam * dz
                if zn[1] > 0:
                    fn, T1n, T2n, an = shoot(zn)
                    if np.linalg.norm(fn) < np.linalg.norm(f):
                        z, f, T1, T2, ahead = zn, fn, T1n, T2n, an
                        break
                lam *= 0.5
            else:
                break
        if ahead <= 0.0 or z[1] <= 0.0 or np.linalg.norm(f) > 1e-9 * scale:
            return None
        return z, T1, T2

    sol = newton(z)
    if sol is None:
        # the damped Newton can stall at a minimum of |f| that is not a root (issue 15: Seth's
        # Infraspinatus_I over hheadInfra at plane_elv 0.8, shoulder_elv 0.3, axial_rot 1.0, where the
        # path was then left straight THROUGH the ellipsoid): restart from 12 tangent-point angles
        # on the circle and keep the shortest path among the converged ones
        best = None
        for k in range(1, 12):
            sk = newton(np.array([z[0] + k * math.pi / 6, z[1]]))
            if sk is not None:
                Lk = float(np.linalg.norm(sk[1] - P) + sk[0][1] + np.linalg.norm(S - sk[2]))
                if best is None or Lk < best[0]:
                    best = (Lk, sk)
        if best is None:
            return None
        sol = best[1]
    z, T1, T2 = sol
    if hit is not None:
        del recent[hit]
    recent.insert(0, (P.copy(), S.copy(), z.copy(), ref))
    del recent[_LAST_KEEP:]
    arc = float(z[1])
    return SurfaceWrap(T1, T2, float(np.linalg.norm(T1 - P) + arc + np.linalg.norm(S - T2)), arc)


def cylinder_dims(dims) -> tuple[float, float | None]:
    """(radius, length or None: infinite) of a cylinder's ``dims``: a radius or (radius, length or None)."""
    if isinstance(dims, (tuple, list)) or np.ndim(dims):
        return float(dims[0]), None if dims[1] is None else float(dims[1])
    return float(dims), None


def surface_wrap(kind: str, P, S, dims, quadrant: str = "all"):
    """Wrap of the segment P -> S (wrap-frame coordinates) over a surface ``kind`` ('cylinder':
    dims = radius or (radius, length or None); 'sphere': radius; 'ellipsoid': the 3 radii), or None.
    Results have T1, T2 and ``arc`` (the surface part's length)."""
    if kind == "cylinder":
        radius, length = cylinder_dims(dims)
        return cylinder_wrap(P, S, radius, quadrant, length)
    if kind == "sphere":
        return sphere_wrap(P, S, float(dims), quadrant)
    if kind == "ellipsoid":
        return ellipsoid_wrap(P, S, dims, quadrant)
    raise ValueError(f"unknown wrap surface kind {kind!r}")


# ------------------------------------------------------- a whole wrapped path (numba only)
# Issue 15 (speed): _PathKinematics._wrap_eval's algorithm (points, first pass of each surface,
# re-wrap passes over several surfaces, length and virtual-work vector) as ONE compiled kernel,
# used only where numba is installed (plain Python would be slower than the list-based method).
# The ellipsoids' warm starts live in _WARM (one row per (radii, quadrant), as _LAST). Equal to
# _wrap_eval_reference to 1e-12 (tests/test_wrap_fast.py).
_WARM_SLOTS: dict = {}
_WARM = np.zeros((16, _LAST_KEEP, 10))


def warm_slot(radii, quadrant: str) -> int:
    """Slot of _WARM for an ellipsoid (radii, quadrant): up to _LAST_KEEP rows [valid, P, S, theta,
    s, iref], newest first (ellipsoid_wrap's list of recent solutions)."""
    global _WARM
    key = (tuple(float(x) for x in radii), quadrant)
    if key not in _WARM_SLOTS:
        _WARM_SLOTS[key] = len(_WARM_SLOTS)
        if len(_WARM_SLOTS) > _WARM.shape[0]:
            _WARM = np.concatenate([_WARM, np.zeros_like(_WARM)])
    return _WARM_SLOTS[key]


@_njit(cache=True)
def _surface_nb(kind, P, S, d0, d1, d2, quad, slot, warm):
    """surface_wrap on 3-tuples: (status, T1, T2, arc). kind 0 cylinder (d0 radius, d1 length or
    -1), 1 sphere (d0), 2 ellipsoid (d0, d1, d2); quad: QUADRANTS (cylinder) or QUADRANTS_3D index."""
    z3 = (0.0, 0.0, 0.0)
    if kind == 0:
        st, T1, T2, L, arc = _cylinder_core(P, S, d0, quad, d1)
        return st, T1, T2, arc
    if kind == 2:
        rmax = max(d0, max(d1, d2))
        if rmax - min(d0, min(d1, d2)) > 1e-12 * rmax:
            r = (d0, d1, d2)
            a0, a1, a2 = abs(P[0] / d0), abs(P[1] / d1), abs(P[2] / d2)
            iref = 0 if a0 <= a1 and a0 <= a2 else (1 if a1 <= a2 else 2)
            near = 1e-3 * rmax
            W = warm[slot]
            keep = W.shape[0]
            hit = -1
            z0, z1 = 0.0, 0.0
            for m in range(keep):
                w = W[m]
                if w[0] != 1.0:
                    break
                if (int(w[9]) == iref and max(abs(w[1] - P[0]), max(abs(w[2] - P[1]), abs(w[3] - P[2]))) < near
                        and max(abs(w[4] - S[0]), max(abs(w[5] - S[1]), abs(w[6] - S[2]))) < near):
                    hit, z0, z1 = m, w[7], w[8]
                    break
            st, y0, y1, fn, T1, T2, ahead, zs0, zs1 = _ellipsoid_core(P, S, r, quad, hit >= 0, z0, z1, 1e-13, 40)
            if st == 0:
                return 0, z3, z3, 0.0
            if st != 1 or ahead <= 0.0 or y1 <= 0.0 or fn > 1e-9 * rmax:
                found, bestL = False, 0.0
                for k in range(1, 12):
                    sk, q0, q1, qf, U1, U2, qa, _, _ = _ellipsoid_core(P, S, r, quad, True, zs0 + k * math.pi / 6, zs1,
                                                                       1e-13, 40)
                    if sk == 1 and qa > 0.0 and q1 > 0.0 and qf <= 1e-9 * rmax:
                        Lk = (math.sqrt((U1[0] - P[0]) ** 2 + (U1[1] - P[1]) ** 2 + (U1[2] - P[2]) ** 2) + q1
                              + math.sqrt((S[0] - U2[0]) ** 2 + (S[1] - U2[1]) ** 2 + (S[2] - U2[2]) ** 2))
                        if not found or Lk < bestL:
                            found, bestL, y0, y1, T1, T2 = True, Lk, q0, q1, U1, U2
                if not found:
                    return 0, z3, z3, 0.0
            top = hit if hit >= 0 else keep - 1
            for m in range(top, 0, -1):
                W[m, :] = W[m - 1, :]
            W[0, 0], W[0, 1], W[0, 2], W[0, 3], W[0, 4], W[0, 5], W[0, 6] = 1.0, P[0], P[1], P[2], S[0], S[1], S[2]
            W[0, 7], W[0, 8], W[0, 9] = y0, y1, iref
            return 1, T1, T2, y1
        d0 = (d0 + d1 + d2) / 3.0
    # sphere of radius d0
    R = d0
    ok, t1, t2, phi, _ = _great_circle_scalar((P[0] / R, P[1] / R, P[2] / R), (S[0] / R, S[1] / R, S[2] / R),
                                              quad, (1.0, 1.0, 1.0))
    if not ok:
        return 0, z3, z3, 0.0
    return 1, (R * t1[0], R * t1[1], R * t1[2]), (R * t2[0], R * t2[1], R * t2[2]), R * phi


@_njit(cache=True)
def wrapped_path_kernel(qx, bcols, bref, pt_body, pt_loc, w_body, w_c, w_M, w_kind, w_dims, w_quad, w_lo, w_hi,
                        w_slot, warm, n, passes, pass_tol):
    """Length l and virtual-work vector b (n,) of one wrapped muscle at coordinates qx (n + 1,
    last entry 0); bodies: bcols (nb, 7) columns, bref (nb, 7) reference coordinates; points:
    pt_body (-1: base, pt_loc its position), pt_loc; surfaces: body, centre, axes, kind, dims,
    quadrant code, point range [lo, hi], warm-start row."""
    nb = bcols.shape[0]
    Cb = np.empty((nb, 3))
    Ab = np.empty((nb, 3, 3))
    Rb = np.empty((nb, 3, 3))
    Eb = np.empty((nb, 4))
    for k in range(nb):
        for j in range(3):
            Cb[k, j] = bref[k, j] + qx[bcols[k, j]]
        e0 = bref[k, 3] + qx[bcols[k, 3]]
        e1 = bref[k, 4] + qx[bcols[k, 4]]
        e2 = bref[k, 5] + qx[bcols[k, 5]]
        e3 = bref[k, 6] + qx[bcols[k, 6]]
        Eb[k, 0], Eb[k, 1], Eb[k, 2], Eb[k, 3] = e0, e1, e2, e3
        for t in range(2):
            if t == 1:
                s_ = 1.0 / math.sqrt(e0 * e0 + e1 * e1 + e2 * e2 + e3 * e3)
                e0, e1, e2, e3 = e0 * s_, e1 * s_, e2 * s_, e3 * s_
            M = Ab[k] if t == 0 else Rb[k]
            M[0, 0] = 1 - 2 * (e2 * e2 + e3 * e3)
            M[0, 1] = 2 * (e1 * e2 - e0 * e3)
            M[0, 2] = 2 * (e1 * e3 + e0 * e2)
            M[1, 0] = 2 * (e1 * e2 + e0 * e3)
            M[1, 1] = 1 - 2 * (e1 * e1 + e3 * e3)
            M[1, 2] = 2 * (e2 * e3 - e0 * e1)
            M[2, 0] = 2 * (e1 * e3 - e0 * e2)
            M[2, 1] = 2 * (e2 * e3 + e0 * e1)
            M[2, 2] = 1 - 2 * (e1 * e1 + e2 * e2)
    npt = pt_body.shape[0]
    nw = w_body.shape[0]
    cap = npt + 2 * nw
    lab = np.empty(cap)
    bod = np.empty(cap, np.int64)
    loc = np.empty((cap, 3))
    X = np.empty((cap, 3))
    tag = np.empty(cap, np.int64)
    m = npt
    for k in range(npt):
        lab[k] = k + 1.0
        b = pt_body[k]
        bod[k] = b
        tag[k] = -1
        for j in range(3):
            loc[k, j] = pt_loc[k, j]
        if b < 0:
            for j in range(3):
                X[k, j] = pt_loc[k, j]
        else:
            for j in range(3):
                X[k, j] = Cb[b, j] + Ab[b, j, 0] * pt_loc[k, 0] + Ab[b, j, 1] * pt_loc[k, 1] + Ab[b, j, 2] * pt_loc[k, 2]
    O = np.empty((nw, 3))
    MM = np.empty((nw, 3, 3))
    wr = np.zeros(nw, np.bool_)
    arc = np.zeros(nw)
    Tn = np.empty((2, 3))
    Ln = np.empty((2, 3))

    def tangent(k, T1, T2):   # world positions and body-fixed locations of a surface's tangent points
        b = w_body[k]
        for t in range(2):
            T = T1 if t == 0 else T2
            for j in range(3):
                Tn[t, j] = O[k, j] + MM[k, j, 0] * T[0] + MM[k, j, 1] * T[1] + MM[k, j, 2] * T[2]
            for j in range(3):
                if b < 0:
                    Ln[t, j] = Tn[t, j]
                else:
                    Ln[t, j] = (Rb[b, 0, j] * (Tn[t, 0] - Cb[b, 0]) + Rb[b, 1, j] * (Tn[t, 1] - Cb[b, 1])
                                + Rb[b, 2, j] * (Tn[t, 2] - Cb[b, 2]))

    def local(k, x):
        y0, y1, y2 = x[0] - O[k, 0], x[1] - O[k, 1], x[2] - O[k, 2]
        return (MM[k, 0, 0] * y0 + MM[k, 1, 0] * y1 + MM[k, 2, 0] * y2,
                MM[k, 0, 1] * y0 + MM[k, 1, 1] * y1 + MM[k, 2, 1] * y2,
                MM[k, 0, 2] * y0 + MM[k, 1, 2] * y1 + MM[k, 2, 2] * y2)

    for k in range(nw):
        b = w_body[k]
        if b < 0:
            for j in range(3):
                O[k, j] = w_c[k, j]
                for i in range(3):
                    MM[k, j, i] = w_M[k, j, i]
        else:
            for j in range(3):
                O[k, j] = Cb[b, j] + Ab[b, j, 0] * w_c[k, 0] + Ab[b, j, 1] * w_c[k, 1] + Ab[b, j, 2] * w_c[k, 2]
                for i in range(3):
                    MM[k, j, i] = Rb[b, j, 0] * w_M[k, 0, i] + Rb[b, j, 1] * w_M[k, 1, i] + Rb[b, j, 2] * w_M[k, 2, i]
        for j in range(m - 1):
            if (tag[j] >= 0 and tag[j] == tag[j + 1]) or not (w_lo[k] <= lab[j] and lab[j + 1] <= w_hi[k]):
                continue
            st, T1, T2, a_ = _surface_nb(w_kind[k], local(k, X[j]), local(k, X[j + 1]), w_dims[k, 0], w_dims[k, 1],
                                         w_dims[k, 2], w_quad[k], w_slot[k], warm)
            if st == 0:
                continue
            tangent(k, T1, T2)
            for r in range(m - 1, j, -1):   # shift the entries after j by 2
                lab[r + 2], bod[r + 2], tag[r + 2] = lab[r], bod[r], tag[r]
                for i in range(3):
                    loc[r + 2, i], X[r + 2, i] = loc[r, i], X[r, i]
            for t in range(2):
                lab[j + 1 + t], bod[j + 1 + t], tag[j + 1 + t] = lab[j] + 0.5, b, k
                for i in range(3):
                    loc[j + 1 + t, i], X[j + 1 + t, i] = Ln[t, i], Tn[t, i]
            m += 2
            wr[k] = True
            arc[k] = a_
            break
    nwr = 0
    for k in range(nw):
        nwr += wr[k]
    for _ in range(passes if nwr > 1 else 0):
        moved = 0.0
        for k in range(nw):
            if not wr[k]:
                continue
            j = 0
            while tag[j] != k:
                j += 1
            st, T1, T2, a_ = _surface_nb(w_kind[k], local(k, X[j - 1]), local(k, X[j + 2]), w_dims[k, 0], w_dims[k, 1],
                                         w_dims[k, 2], w_quad[k], w_slot[k], warm)
            if st == 0:
                for r in range(j, m - 2):
                    lab[r], bod[r], tag[r] = lab[r + 2], bod[r + 2], tag[r + 2]
                    for i in range(3):
                        loc[r, i], X[r, i] = loc[r + 2, i], X[r + 2, i]
                m -= 2
                wr[k] = False
                moved = np.inf
                continue
            tangent(k, T1, T2)
            for t in range(2):
                for i in range(3):
                    moved = max(moved, abs(Tn[t, i] - X[j + t, i]))
            for t in range(2):
                bod[j + t], tag[j + t] = w_body[k], k
                for i in range(3):
                    loc[j + t, i], X[j + t, i] = Ln[t, i], Tn[t, i]
            arc[k] = a_
        if moved < pass_tol:
            break
    l = 0.0
    for k in range(nw):
        if wr[k]:
            l += arc[k]
    gen = np.zeros(n + 1)
    for j in range(m - 1):
        if tag[j] >= 0 and tag[j] == tag[j + 1]:
            continue
        d0, d1, d2 = X[j + 1, 0] - X[j, 0], X[j + 1, 1] - X[j, 1], X[j + 1, 2] - X[j, 2]
        lj = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        l += lj
        u0, u1, u2 = d0 / lj, d1 / lj, d2 / lj
        for t in range(2):
            pt = j + 1 if t == 0 else j
            sg = 1.0 if t == 0 else -1.0
            b = bod[pt]
            if b < 0:
                continue
            A = Ab[b]
            gx = A[0, 0] * u0 + A[1, 0] * u1 + A[2, 0] * u2
            gy = A[0, 1] * u0 + A[1, 1] * u1 + A[2, 1] * u2
            gz = A[0, 2] * u0 + A[1, 2] * u1 + A[2, 2] * u2
            rx, ry, rz = loc[pt, 0], loc[pt, 1], loc[pt, 2]
            mx, my, mz = ry * gz - rz * gy, rz * gx - rx * gz, rx * gy - ry * gx
            e0, e1, e2, e3 = Eb[b, 0], Eb[b, 1], Eb[b, 2], Eb[b, 3]
            c = bcols[b]
            gen[c[0]] += sg * u0
            gen[c[1]] += sg * u1
            gen[c[2]] += sg * u2
            gen[c[3]] += sg * 2 * (-e1 * mx - e2 * my - e3 * mz)
            gen[c[4]] += sg * 2 * (e0 * mx - e3 * my + e2 * mz)
            gen[c[5]] += sg * 2 * (e3 * mx + e0 * my - e1 * mz)
            gen[c[6]] += sg * 2 * (-e2 * mx + e1 * my + e0 * mz)
    return l, gen[:n].copy()
