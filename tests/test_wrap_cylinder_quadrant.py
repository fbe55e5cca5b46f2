"""One-sided (quadrant) cylinders against OpenSim 4.6 itself (issue 15): a two-point path between
two free bodies over a WrapCylinder on ground, the points placed at random in the cylinder's
cross-section; pilotsim.model.wrapping.cylinder_wrap must make the same wrap decision, choose the
same side and give the same length. Skips without the ``opensim`` wheel. The documented
exception (module docstring of pilotsim.model.wrapping): counter-clockwise arcs over half the
circle, where OpenSim 4.6 adds more than a full turn, R (4 pi - 2 phi)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pilotsim.model.wrapping import cylinder_wrap

from helpers_osim import opensim_or_skip

R = 0.02


def _opensim_path(quadrant: str, length: float):
    osim = opensim_or_skip()
    m = osim.Model()
    g = m.getGround()
    bodies = []
    for nm in ("a", "b"):
        b = osim.Body(nm, 1.0, osim.Vec3(0), osim.Inertia(1e-3, 1e-3, 1e-3))
        m.addBody(b)
        m.addJoint(osim.FreeJoint("j" + nm, g, osim.Vec3(0), osim.Vec3(0), b, osim.Vec3(0), osim.Vec3(0)))
        bodies.append(b)
    w = osim.WrapCylinder()
    w.setName("cyl")
    w.set_radius(R)
    w.set_length(length)
    w.set_quadrant(quadrant)
    g.addWrapObject(w)
    act = osim.PathActuator()
    act.setName("m")
    act.addNewPathPoint("p", bodies[0], osim.Vec3(0))
    act.addNewPathPoint("s", bodies[1], osim.Vec3(0))
    m.addForce(act)
    act.updGeometryPath().addPathWrap(w)
    st = m.initSystem()
    cs = m.getCoordinateSet()

    def length_of(P, S):
        for nm, X in (("a", P), ("b", S)):
            for k in range(3):
                cs.get(f"j{nm}_coord_{k + 3}").setValue(st, float(X[k]), False)
        m.realizePosition(st)
        return act.getLength(st)
    return length_of


def _ours(P, S, quadrant, length=None):
    w = cylinder_wrap(P, S, R, quadrant, length)
    return (float(np.linalg.norm(S - P)), None) if w is None else (w.length, w)


@pytest.mark.parametrize("quadrant", ["+x", "-x", "+y", "-y", "all"])
def test_one_sided_cylinder_matches_opensim_in_the_cross_section(quadrant):
    osim_length = _opensim_path(quadrant, 10.0)
    rng = np.random.default_rng(11)
    n = wrapped = far = exception = 0
    for _ in range(120):
        P, S = rng.uniform(-0.08, 0.08, 3), rng.uniform(-0.08, 0.08, 3)
        P[2] = S[2] = 0.0
        if min(math.hypot(*P[:2]), math.hypot(*S[:2])) <= R:
            continue
        n += 1
        lo = osim_length(P, S)
        lm, w = _ours(P, S, quadrant)
        straight = float(np.linalg.norm(S - P))
        assert (lo > straight + 1e-9) == (w is not None), (P, S)          # same wrap / no-wrap
        if w is None:
            continue
        wrapped += 1
        # misses the circle yet wrapped: the one-sided rule (pulled round the allowed side)
        d = S[:2] - P[:2]
        t = min(max(-float(P[:2] @ d) / float(d @ d), 0.0), 1.0)
        far += math.hypot(*(P[:2] + t * d)) >= R
        phi = w.arc / R
        if abs(lo - lm) > 1e-9:
            # the documented exception: OpenSim's extra turn on counter-clockwise long arcs
            cross = float(w.T1[0] * w.T2[1] - w.T1[1] * w.T2[0])      # + : T1 -> T2 short way is ccw
            ccw = cross * (1 if phi < math.pi else -1) > 0
            assert phi > math.pi and ccw and abs(lo - lm - R * (4 * math.pi - 2 * phi)) < 1e-9, (P, S, lo, lm)
            exception += 1
    assert n > 80 and wrapped > 20
    if quadrant == "all":
        assert far == 0 and exception == 0
    else:
        assert far > 5          # segments missing the circle that both programs wrap


def test_one_sided_cylinder_out_of_the_cross_section_within_opensims_tangency():
    """Out of the cross-section OpenSim iterates its tangent points to 0.1 deg: short arcs agree
    to 0.2 mm (measured max 1.5e-4 m for arcs below 90 deg, 2-8e-6 m typically)."""
    osim_length = _opensim_path("-x", 10.0)
    rng = np.random.default_rng(5)
    errs = []
    for _ in range(80):
        P, S = rng.uniform(-0.08, 0.08, 3), rng.uniform(-0.08, 0.08, 3)
        P[2] *= 0.3
        S[2] *= 0.3
        if min(math.hypot(*P[:2]), math.hypot(*S[:2])) <= R:
            continue
        lm, w = _ours(P, S, "-x")
        lo = osim_length(P, S)
        if w is None:
            assert abs(lo - lm) < 1e-12
        elif w.arc / R < 0.5 * math.pi:
            errs.append(abs(lo - lm))
    assert len(errs) > 10 and max(errs) < 2e-4


def test_finite_cylinder_wraps_unless_both_tangent_points_are_beyond_its_ends():
    osim_length = _opensim_path("all", 0.03)
    P = np.array([0.025, 0.002, -0.005])
    seen = set()
    for zS in np.linspace(0.0, 0.2, 41):
        S = np.array([-0.025, 0.002, zS])
        w_inf = cylinder_wrap(P, S, R, "all", None)
        lm, w = _ours(P, S, "all", 0.03)
        beyond = [abs(z) > 0.015 for z in (w_inf.T1[2], w_inf.T2[2])]
        seen.add(tuple(beyond))
        assert (w is None) == all(beyond)
        # OpenSim judges the ends on its first (planar) tangent-point estimate, pilotsim on the
        # geodesic's: the boundary differs (here by ~4 mm of tangent-point height); compare clear of it
        if abs(min(abs(w_inf.T1[2]), abs(w_inf.T2[2])) - 0.015) > 6e-3:
            assert (osim_length(P, S) > np.linalg.norm(S - P) + 1e-9) == (w is not None), zS
    assert {(False, True), (True, True)} <= seen


def test_far_side_wrap_length_gradient_is_that_of_the_fixed_tangent_points():
    """A '-x' cylinder pulling a segment that misses on the +x side round to -x: dl/dP and dl/dS of
    the wrapped length equal the unit vectors from T1 to P and from T2 to S (the tangent points
    held fixed), so moment arms from the backend's T1/T2 rule stay -dl/dq."""
    P, S = np.array([0.03, 0.05, 0.01]), np.array([0.035, -0.06, -0.02])
    w = cylinder_wrap(P, S, R, "-x")
    assert w is not None and w.T1[0] < 0 and w.T2[0] < 0            # round the allowed (-x) side
    straight = cylinder_wrap(P, S, R, "all")
    assert straight is None                                          # a two-sided cylinder: misses
    h = 1e-7
    for X, T, which in ((P, w.T1, 0), (S, w.T2, 1)):
        g = np.zeros(3)
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            a = (X + e, S) if which == 0 else (P, X + e)
            b = (X - e, S) if which == 0 else (P, X - e)
            g[k] = (cylinder_wrap(*a, R, "-x").length - cylinder_wrap(*b, R, "-x").length) / (2 * h)
        np.testing.assert_allclose(g, (X - T) / np.linalg.norm(X - T), atol=1e-6)
