"""OpenSim function evaluation in the importer (issue 15): SimmSpline (Forsythe-Malcolm-Moler
cubic, linear beyond the knots), 2-knot SimmSpline and PiecewiseLinearFunction extrapolated as
OpenSim does, checked against OpenSim's own ``calcValue`` and against a moving path point whose
location follows a coordinate through splines, in a small .osim the test writes with the
``opensim`` wheel (an optional extra: skipped without it)."""
from __future__ import annotations

import numpy as np
import pytest

from pilotsim.model.osim_import import SimmSpline, _piecewise_linear

osim = pytest.importorskip("opensim")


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


def _body(name):
    return f"""<Body name="{name}"><mass>1</mass><mass_center>0 -0.15 0</mass_center>
      <inertia>0.01 0.001 0.01 0 0 0</inertia></Body>"""


def _spline(tag, xs, ys):
    return (f"<{tag}><x>{' '.join(map(str, xs))}</x><y>{' '.join(map(str, ys))}</y></{tag}>")


SPLINE_OSIM = """<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
<Model name="spline_test">
 <Ground name="ground" />
 <gravity>0 -9.80665 0</gravity>
 <BodySet name="bodyset"><objects>{upper}{lower}</objects></BodySet>
 <JointSet name="jointset"><objects>
  <WeldJoint name="ground_upper">
   <socket_parent_frame>ground_offset</socket_parent_frame><socket_child_frame>upper_offset</socket_child_frame>
   <frames>
    <PhysicalOffsetFrame name="ground_offset"><socket_parent>/ground</socket_parent>
     <translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
    <PhysicalOffsetFrame name="upper_offset"><socket_parent>/bodyset/upper</socket_parent>
     <translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
   </frames>
  </WeldJoint>
  <PinJoint name="elbow">
   <socket_parent_frame>upper_offset</socket_parent_frame><socket_child_frame>lower_offset</socket_child_frame>
   <coordinates><Coordinate name="flex"><default_value>0</default_value><range>-1 3</range></Coordinate></coordinates>
   <frames>
    <PhysicalOffsetFrame name="upper_offset"><socket_parent>/bodyset/upper</socket_parent>
     <translation>0 -0.3 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
    <PhysicalOffsetFrame name="lower_offset"><socket_parent>/bodyset/lower</socket_parent>
     <translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
   </frames>
  </PinJoint>
 </objects></JointSet>
 <ForceSet name="forceset"><objects>
  <Millard2012EquilibriumMuscle name="mus">
   <GeometryPath name="geometrypath"><PathPointSet><objects>
    <PathPoint name="origin"><socket_parent_frame>/bodyset/upper</socket_parent_frame>
     <location>0.02 -0.05 0</location></PathPoint>
    <MovingPathPoint name="moving"><socket_parent_frame>/bodyset/upper</socket_parent_frame>
     <x_location>{fx}</x_location><socket_x_coordinate>/jointset/elbow/flex</socket_x_coordinate>
     <y_location>{fy}</y_location><socket_y_coordinate>/jointset/elbow/flex</socket_y_coordinate>
     <z_location>{fz}</z_location><socket_z_coordinate>/jointset/elbow/flex</socket_z_coordinate>
    </MovingPathPoint>
    <PathPoint name="insertion"><socket_parent_frame>/bodyset/lower</socket_parent_frame>
     <location>0.02 -0.05 0</location></PathPoint>
   </objects></PathPointSet></GeometryPath>
   <max_isometric_force>100</max_isometric_force><optimal_fiber_length>0.1</optimal_fiber_length>
   <tendon_slack_length>0.2</tendon_slack_length><pennation_angle_at_optimal>0</pennation_angle_at_optimal>
  </Millard2012EquilibriumMuscle>
 </objects></ForceSet>
</Model>
</OpenSimDocument>
"""


def test_moving_path_point_follows_its_coordinate_like_opensim(tmp_path):
    """A two-body .osim (written here) with a MovingPathPoint whose x/y locations are a 5-knot
    and a 2-knot SimmSpline of the elbow coordinate and z a 3-knot PiecewiseLinearFunction: the
    importer's location of the point equals OpenSim's inside and beyond the knots."""
    from pilotsim.model.osim_import import OsimModel

    f = tmp_path / "spline_test.osim"
    f.write_text(SPLINE_OSIM.format(
        upper=_body("upper"), lower=_body("lower"),
        fx=_spline("SimmSpline", [0.0, 0.4, 1.0, 1.7, 2.2], [0.01, 0.025, 0.02, -0.01, 0.005]),
        fy=_spline("SimmSpline", [0.0, 2.0], [-0.28, -0.25]),
        fz=_spline("PiecewiseLinearFunction", [0.0, 1.0, 2.0], [0.0, 0.01, 0.015])))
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
