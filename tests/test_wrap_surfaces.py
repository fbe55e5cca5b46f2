"""Sphere and ellipsoid wrapping (issue 15; pilotsim.model.wrapping): the geodesic's defining
properties (tangent at both ends, length stationary in the tangent points, so dl/dP is the unit
vector T1 -> P), the sphere limit, one-sided surfaces, no wrap when the line misses; and in the
backend an ellipsoid-wrapped muscle of the imported arm26 (BIClong over BIClonghh) with
moment arms = -dl/dq, the force direction = dl/dq, and the analytic stiffness = central
differences of the generalised forces (as the cylinder test in test_osim_fidelity.py)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pilotsim.model.wrapping import _great_circle, ellipsoid_wrap, sphere_wrap, surface_wrap

from helpers_osim import ARM26, check_muscle_stiffness, check_path_derivatives, imported_model

RADII = np.array([0.035, 0.02, 0.025])
P0, S0 = np.array([0.05, 0.01, 0.004]), np.array([-0.04, -0.03, 0.012])


def _normal(x, r):
    n = x / r ** 2
    return n / np.linalg.norm(n)


def test_ellipsoid_path_is_tangent_and_its_length_is_stationary():
    w = ellipsoid_wrap(P0, S0, RADII)
    assert w is not None and w.arc > 0.01
    for T, X in ((w.T1, P0), (w.T2, S0)):
        assert abs(np.sum((T / RADII) ** 2) - 1.0) < 1e-9            # on the surface
        assert abs(_normal(T, RADII) @ (X - T)) < 1e-9 * np.linalg.norm(X - T)   # tangent there
    h = 1e-6
    for X, T, which in ((P0, w.T1, 0), (S0, w.T2, 1)):
        u = (X - T) / np.linalg.norm(X - T)
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            args_p = (X + e, S0) if which == 0 else (P0, X + e)
            args_m = (X - e, S0) if which == 0 else (P0, X - e)
            d = (ellipsoid_wrap(*args_p, RADII).length - ellipsoid_wrap(*args_m, RADII).length) / (2 * h)
            assert abs(d - u[k]) < 1e-6


def test_ellipsoid_is_shorter_than_any_path_over_its_surface_curves():
    """The geodesic wrap is shorter than the straight-chord-free path through the plane of the
    mapped great circle (the starting guess), and longer than the straight line."""
    w = ellipsoid_wrap(P0, S0, RADII)
    t1, t2, phi, n = _great_circle(P0 / RADII, S0 / RADII, "all")
    ks = np.linspace(0.0, 1.0, 2001)
    pts = np.array([RADII * (math.cos(k * phi) * t1 + math.sin(k * phi) * np.cross(n, t1)) for k in ks])
    planar = np.linalg.norm(pts[0] - P0) + np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)) \
        + np.linalg.norm(S0 - pts[-1])
    assert np.linalg.norm(S0 - P0) < w.length < planar


def test_ellipsoid_tends_to_the_exact_sphere_and_sides_and_misses():
    s = sphere_wrap(P0, S0, 0.02)
    e = ellipsoid_wrap(P0, S0, [0.02, 0.02 * (1 + 1e-6), 0.02])
    assert abs(e.length - s.length) < 1e-7
    # sphere: the analytic length (tangent lengths + R * angle between the tangent points)
    R = 0.02
    lp, ls = math.sqrt(P0 @ P0 - R * R), math.sqrt(S0 @ S0 - R * R)
    ang = math.acos(P0 @ S0 / np.linalg.norm(P0) / np.linalg.norm(S0)) - math.acos(R / np.linalg.norm(P0)) \
        - math.acos(R / np.linalg.norm(S0))
    assert abs(s.length - (lp + ls + R * ang)) < 1e-12
    # one-sided: the long way round when the short arc is on the forbidden side
    short = ellipsoid_wrap(P0, S0, RADII, "all")
    mid = 0.5 * (short.T1 + short.T2)
    forbid = "-y" if mid[1] > 0 else "+y"
    longer = ellipsoid_wrap(P0, S0, RADII, forbid)
    assert longer.length > short.length + 0.01
    assert ellipsoid_wrap(P0, S0, RADII, forbid.replace("-", "#").replace("+", "-").replace("#", "+")).length \
        == pytest.approx(short.length, abs=1e-12)
    # no wrap: the line misses, or an end point is inside
    assert ellipsoid_wrap(P0 + [0, 0, 0.1], S0 + [0, 0, 0.1], RADII) is None
    assert ellipsoid_wrap(np.array([0.0, 0.0, 0.01]), S0, RADII) is None
    assert surface_wrap("cylinder", P0, S0, (0.02, 0.001)) is None        # tangent points beyond a 1 mm cylinder
    assert surface_wrap("cylinder", P0, S0, (0.02, None)) is not None


@pytest.mark.skipif(not ARM26.exists(), reason="../shared/reference/opensim is absent")
def test_ellipsoid_wrapped_muscle_in_the_backend(tmp_path):
    from pilotsim.backend.exudyn_backend import ExudynSystem
    from pilotsim.stages.osim_fidelity import revolute_chain_q

    model, d, _ = imported_model(ARM26, tmp_path, muscles={"BIClong"})
    assert [w["kind"] for w in d["muscles"][0]["wrap"]] == ["ellipsoid"]
    s = ExudynSystem(model, inceptor=False, gravity=False)
    q = revolute_chain_q(s, model, {"r_shoulder_elev": -0.3, "r_elbow_flex": 1.2})
    pk, _ = s._geo_arrays()
    straight = sum(np.linalg.norm(np.diff([s.point(q, b, p) for b, p in model.muscles[0].path], axis=0), axis=1))
    l, _, B, bv = s.muscle_kinematics(q, jacobian=True)
    assert l[0] > straight + 1e-3                 # the ellipsoid wraps at this pose
    N = check_path_derivatives(s, q, bv=bv, B=B)
    check_muscle_stiffness(s, q, N, np.array([0.3]))


def test_ellipsoid_wrap_restarts_where_newton_stalls():
    """Issue 15 (Seth 2019 Infraspinatus_I over hheadInfra, radii 29.8 x 23.4 x 30.2 mm, at
    plane_elv 0.8, shoulder_elv 0.3, axial_rot 1.0; P = the Infra cylinder's exit point, S = the
    insertion, in the ellipsoid's frame): the damped Newton from the great-circle start stalled at
    |f| = 2.8e-5 m and the segment was left straight through the ellipsoid (closest point at 0.25
    of the surface's scale). Now: a wrap that is tangent at both ends, and the shorter of the two
    geodesics found from other starts (0.11785 m; the other 0.13790 m)."""
    from pilotsim.model import wrapping as W

    r = np.array([0.0298252, 0.0233659, 0.0302255])
    P = np.array([0.05906097016593096, -0.01429841833714663, -0.04230315053350885])
    S = np.array([-0.021026132432009657, 0.003496435038051837, 0.02766818461496161])
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    assert np.sqrt((((P + t * (S - P)) / r) ** 2).sum(axis=1)).min() < 0.3    # the straight path penetrates
    W._LAST.clear()
    res = W.ellipsoid_wrap(P, S, r)
    assert res is not None
    for T, Q in ((res.T1, P), (res.T2, S)):
        assert abs(float(np.sum((T / r) ** 2)) - 1.0) < 1e-9                 # on the surface
        nrm = T / r ** 2
        assert abs(float(nrm @ (Q - T))) / (np.linalg.norm(nrm) * np.linalg.norm(Q - T)) < 1e-6   # tangent
    assert res.length == pytest.approx(0.117846, abs=2e-6)
