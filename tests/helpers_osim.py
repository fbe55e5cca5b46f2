"""Set-up shared by the tests that use OpenSim or OpenSim models (not a test module).

- :func:`opensim_or_skip`: the ``opensim`` wheel through :func:`pilotsim.opensim_lib.import_opensim`
  (its ``opensim.log`` file sink removed, so no test writes one into the working folder or next to
  a model in ../shared), or a skip.
- :func:`imported_model`: an .osim imported, written as a pilotsim model file and built.
- :func:`without_wraps`: the same model with the wrap surfaces of some or all muscles dropped.
- :func:`spline_osim_text`: a small two-body .osim with one muscle over a moving path point.
- :func:`check_path_derivatives` / :func:`check_muscle_stiffness`: the two consistency checks of
  wrapped paths in the backend (moment arms = -dl/dq by central differences along the constraint
  null space; the analytic muscle stiffness = central differences of the muscle forces).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.linalg import null_space

REF = Path(__file__).resolve().parents[2] / "shared" / "reference" / "opensim"
ARM26 = REF / "arm26.osim"
SETH = REF / "ThoracoscapularShoulderModel.osim"


def opensim_or_skip(reason: str | None = None):
    """The ``opensim`` module with its log file off; skips the test without the wheel."""
    pytest.importorskip("opensim", reason=reason)
    from pilotsim.opensim_lib import import_opensim

    return import_opensim()


def imported_model(osim_path, folder: Path, *, muscles=None, side: str = "right"):
    """(model, model-file dict, import report): ``osim_path`` imported, kept to the ``muscles``
    named (all if None), written to ``folder`` and built without gravity."""
    from pilotsim.model.assembly import build_model
    from pilotsim.model.osim_import import import_osim

    d, rep = import_osim(osim_path)
    if muscles is not None:
        d["muscles"] = [m for m in d["muscles"] if m["name"] in muscles]
    f = Path(folder) / f"{Path(osim_path).stem}.yaml"
    f.write_text(yaml.safe_dump(d, sort_keys=False))
    return build_model(str(f), side=side, gravity=(0.0, 0.0, 0.0)), d, rep


def without_wraps(model, names=None):
    """``model`` with no wrap surface on the muscles named (on every muscle if None)."""
    return type(model)(**{**model.__dict__, "muscles": [
        type(m)(**{**m.__dict__, "wraps": []}) if names is None or m.name in names else m
        for m in model.muscles]})


def check_path_derivatives(s, q, *, bv, B, muscles=None, h: float = 1e-6, atol: float = 1e-7):
    """Assert that the path-length derivatives ``bv`` and ``B`` of ``s.muscle_kinematics(q,
    jacobian=True)`` equal central differences of the lengths along every direction of the
    constraint null space at ``q`` (rows ``muscles``, all if None), to ``atol`` (absolute).
    Returns the null-space basis."""
    rows = slice(None) if muscles is None else list(muscles)
    N = null_space(s.C(q))
    for k in range(N.shape[1]):
        dl = (s.muscle_lengths(s.project(q + h * N[:, k])) - s.muscle_lengths(s.project(q - h * N[:, k]))) / (2 * h)
        np.testing.assert_allclose((bv @ N[:, k])[rows], dl[rows], rtol=0, atol=atol, err_msg=f"direction {k}")
        np.testing.assert_allclose((B @ N[:, k])[rows], dl[rows], rtol=0, atol=atol, err_msg=f"direction {k}")
    return N


def check_muscle_stiffness(s, q, N, activations, *, h: float = 1e-6, tol: float = 1e-5):
    """Assert that the analytic muscle stiffness (K_i + K_r of ``s.muscle_linear_parts``) at ``q``
    and ``activations``, reduced to the null space ``N``, equals central differences of the muscle
    forces to ``tol`` times its largest entry (absolute). Returns the reduced stiffness."""
    s.set_activations(np.asarray(activations, float))
    z = np.zeros(s.n)
    p = s.muscle_linear_parts(q, z)

    def fm(qq):
        f = s.forces(qq, z)
        with s.muscles_off():
            return f - s.forces(qq, z)
    KN = np.column_stack([-(fm(q + h * N[:, k]) - fm(q - h * N[:, k])) / (2 * h) for k in range(N.shape[1])])
    K = N.T @ (p["K_i"] + p["K_r"]) @ N
    np.testing.assert_allclose(K, N.T @ KN, atol=tol * np.abs(K).max())
    return K


def body_xml(name):
    """An OpenSim Body element of 1 kg (centre of mass 0.15 m below its origin)."""
    return f"""<Body name="{name}"><mass>1</mass><mass_center>0 -0.15 0</mass_center>
      <inertia>0.01 0.001 0.01 0 0 0</inertia></Body>"""


def spline_xml(tag, xs, ys):
    """An OpenSim function element (``SimmSpline``, ``PiecewiseLinearFunction``) through (xs, ys)."""
    return (f"<{tag}><x>{' '.join(map(str, xs))}</x><y>{' '.join(map(str, ys))}</y></{tag}>")


def muscle_xml(name, points):
    """A Millard2012EquilibriumMuscle (100 N, Lopt 0.1 m, slack 0.2 m) over the path points ``points``."""
    return f"""<Millard2012EquilibriumMuscle name="{name}">
   <GeometryPath name="geometrypath"><PathPointSet><objects>{points}</objects></PathPointSet></GeometryPath>
   <max_isometric_force>100</max_isometric_force><optimal_fiber_length>0.1</optimal_fiber_length>
   <tendon_slack_length>0.2</tendon_slack_length><pennation_angle_at_optimal>0</pennation_angle_at_optimal>
  </Millard2012EquilibriumMuscle>"""


def two_body_osim(forces, *, model_name, default=0.0, upper_orientation="0 0 0", lower_orientation="0 0 0"):
    """A two-body .osim: 'upper' welded to ground, 'lower' on a pin joint 'elbow' 0.3 m below it
    (coordinate 'flex', range -1..3, default ``default``; the joint frames turned by the given
    body-fixed XYZ angles), with the force elements ``forces`` (XML strings)."""
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
<Model name="{model_name}">
 <Ground name="ground" />
 <gravity>0 -9.80665 0</gravity>
 <BodySet name="bodyset"><objects>{body_xml("upper")}{body_xml("lower")}</objects></BodySet>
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
   <coordinates><Coordinate name="flex"><default_value>{default}</default_value><range>-1 3</range></Coordinate></coordinates>
   <frames>
    <PhysicalOffsetFrame name="upper_offset"><socket_parent>/bodyset/upper</socket_parent>
     <translation>0 -0.3 0</translation><orientation>{upper_orientation}</orientation></PhysicalOffsetFrame>
    <PhysicalOffsetFrame name="lower_offset"><socket_parent>/bodyset/lower</socket_parent>
     <translation>0 0 0</translation><orientation>{lower_orientation}</orientation></PhysicalOffsetFrame>
   </frames>
  </PinJoint>
 </objects></JointSet>
 <ForceSet name="forceset"><objects>{''.join(forces)}</objects></ForceSet>
</Model>
</OpenSimDocument>
"""


def spline_osim_text(*, fx: str, fy: str, fz: str) -> str:
    """A two-body .osim (upper welded to ground, lower on a pin joint 'elbow' with coordinate
    'flex') with one Millard2012 muscle 'mus' whose middle path point 'moving' is a MovingPathPoint
    with x/y/z locations given by the function elements ``fx``, ``fy``, ``fz`` of the coordinate."""
    points = ('<PathPoint name="origin"><socket_parent_frame>/bodyset/upper</socket_parent_frame>'
              '<location>0.02 -0.05 0</location></PathPoint>'
              '<MovingPathPoint name="moving"><socket_parent_frame>/bodyset/upper</socket_parent_frame>'
              f'<x_location>{fx}</x_location><socket_x_coordinate>/jointset/elbow/flex</socket_x_coordinate>'
              f'<y_location>{fy}</y_location><socket_y_coordinate>/jointset/elbow/flex</socket_y_coordinate>'
              f'<z_location>{fz}</z_location><socket_z_coordinate>/jointset/elbow/flex</socket_z_coordinate>'
              '</MovingPathPoint>'
              '<PathPoint name="insertion"><socket_parent_frame>/bodyset/lower</socket_parent_frame>'
              '<location>0.02 -0.05 0</location></PathPoint>')
    return two_body_osim([muscle_xml("mus", points)], model_name="spline_test")
