"""OpenSim function evaluation in the importer (issue 15): SimmSpline (Forsythe-Malcolm-Moler
cubic, linear beyond the knots), 2-knot SimmSpline and PiecewiseLinearFunction extrapolated as
OpenSim does, checked against OpenSim's own ``calcValue`` and against a moving path point whose
location follows a coordinate through splines, in a small .osim the test writes with the
``opensim`` wheel (an optional extra: skipped without it)."""
from __future__ import annotations

import numpy as np
import pytest

from pilotsim.model.osim_import import SimmSpline, _piecewise_linear

from helpers_osim import opensim_or_skip, spline_osim_text, spline_xml

osim = opensim_or_skip()


def _osim_value(f, t):
    return f.calcValue(osim.Vector(1, float(t)))


@pytest.mark.parametrize("n", [2, 3, 4, 5, 8])
def test_simmspline_and_piecewise_linear_equal_opensim(n):
    rng = np.random.default_rng(n)
    x = np.sort(rng.uniform(-1.0, 2.0, n))
    y = rng.normal(0.0, 1.0, n)
    sp, pl = osim.SimmSpline(), osim.PiecewiseLinearFunction()
    for a, b in zip(x, y):
        sp.addPoint(float(a), float(b))
        pl.addPoint(float(a), float(b))
    ours_s, ours_l = SimmSpline(x, y), _piecewise_linear(x, y)
    for t in np.linspace(x[0] - 0.5, x[-1] + 0.5, 41):       # inside and beyond both ends
        assert abs(ours_s(t) - _osim_value(sp, t)) < 1e-12
        assert abs(ours_l(t) - _osim_value(pl, t)) < 1e-12
    # the importer's old evaluation (natural spline, clamped ends) differs: the test can fail
    from scipy.interpolate import CubicSpline
    if n > 3:
        nat = CubicSpline(x, y, bc_type="natural")
        assert max(abs(float(nat(t)) - _osim_value(sp, t)) for t in np.linspace(x[0], x[-1], 41)) > 1e-4
    assert abs(float(np.interp(x[0] - 0.5, x, y)) - _osim_value(pl, x[0] - 0.5)) > 1e-6


def test_moving_path_point_follows_its_coordinate_like_opensim(tmp_path):
    """A two-body .osim (written here) with a MovingPathPoint whose x/y locations are a 5-knot
    and a 2-knot SimmSpline of the elbow coordinate and z a 3-knot PiecewiseLinearFunction: the
    importer's location of the point equals OpenSim's inside and beyond the knots."""
    from pilotsim.model.osim_import import OsimModel

    f = tmp_path / "spline_test.osim"
    f.write_text(spline_osim_text(
        fx=spline_xml("SimmSpline", [0.0, 0.4, 1.0, 1.7, 2.2], [0.01, 0.025, 0.02, -0.01, 0.005]),
        fy=spline_xml("SimmSpline", [0.0, 2.0], [-0.28, -0.25]),
        fz=spline_xml("PiecewiseLinearFunction", [0.0, 1.0, 2.0], [0.0, 0.01, 0.015])))
    mo = osim.Model(str(f))
    st = mo.initSystem()
    pt = mo.getMuscles().get("mus").getGeometryPath().getPathPointSet().get(1)
    ours = OsimModel(f)
    mu = ours.muscle("mus")
    for q in (-0.8, -0.2, 0.0, 0.3, 0.9, 1.5, 2.1, 2.6):     # the knots span 0..2.2 (x), 0..2 (y, z)
        mo.getCoordinateSet().get("flex").setValue(st, q)
        mo.realizePosition(st)
        loc = pt.getLocation(st)
        want = np.array([loc.get(k) for k in range(3)])
        pts = ours.path_points(mu, ours.coordinates({"flex": q}))
        got = next(x for p, x in pts if p.name == "moving")   # in ground = in 'upper' (welded at the origin)
        np.testing.assert_allclose(got, want, atol=1e-12)
