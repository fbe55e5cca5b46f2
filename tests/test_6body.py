"""6-body upper limb (models/upper_limb_6body_seth2019.yaml): DOF, muscle lengths, elbow moment arms
against the source geometry (Seth 2019 + arm26 path points through the importer's own forward
kinematics). OpenSim itself is not available here: the check compares with the source's path
points (wrapping surfaces ignored), not with OpenSim's computed moment arms."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.linalg import null_space

from pilotsim.backend.exudyn_backend import ExudynSystem
from pilotsim.model.assembly import build_model
from pilotsim.stages.inverse import angle_jacobian, moment_arms

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "upper_limb_6body_seth2019.yaml"
REF = ROOT.parent / "shared" / "reference" / "opensim"
ELBOW = ("BIC_long", "BIC_brevis", "BRA", "TRIlong", "TRIlat", "TRImed")
TOL_M = 2.5e-3   # elbow moment-arm tolerance against the source path [m]
L_RANGE = (0.5, 1.3)  # l/L0 of every muscle in the reference posture


@pytest.fixture(scope="module")
def limb():
    return ExudynSystem(build_model(str(MODEL), side="right"), inceptor=False)


def test_free_6body_limb_has_13_dof(limb):
    d = limb.dof()
    assert d["degreeOfFreedom"] == 13
    assert d["redundantConstraints"] == 0
    assert len(limb.model.bodies) == 6 and limb.n == 42  # 6 bodies x 7 (Euler parameters)
    q = limb.get_q()
    assert np.abs(limb.phi(q)).max() < 1e-12
    N = null_space(limb.C(q))
    assert N.shape[1] == 13
    assert np.linalg.matrix_rank(angle_jacobian(limb, q) @ N) == 13  # the 13 angles parametrise the limb


def test_muscle_lengths_in_reference_posture(limb):
    assert len(limb.model.muscles) == 36
    x = limb.muscle_lengths(limb.get_q()) / np.array([m.L0 for m in limb.model.muscles])
    bad = {m.name: round(float(v), 3) for m, v in zip(limb.model.muscles, x) if not L_RANGE[0] <= v <= L_RANGE[1]}
    assert not bad, f"l/L0 outside {L_RANGE}: {bad}"


def _builder():
    spec = importlib.util.spec_from_file_location("build_6body_limb", ROOT / "tools" / "build_6body_limb.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.skipif(not (REF / "arm26.osim").exists(), reason="../shared/reference/opensim is absent")
@pytest.mark.parametrize("elbow_deg", [10.0, 45.0, 90.0, 120.0])
def test_elbow_moment_arms_match_source_geometry(tmp_path, elbow_deg):
    """Exudyn model built with the elbow at elbow_deg vs -dL/dtheta of the source's path (all active
    path points, wrap objects ignored) from the importer's forward kinematics of the .osim files."""
    from pilotsim.model.osim_import import OsimModel
    b6 = _builder()
    th = np.radians(elbow_deg)
    d, _ = b6.build({"elbow_flexion": th})
    path = tmp_path / "limb.yaml"
    path.write_text(yaml.safe_dump(d))
    s = ExudynSystem(build_model(str(path), side="right"), inceptor=False)
    r = moment_arms(s, s.get_q())
    ie = s.model.angle_names.index("elbow_flexion")
    seth, arm = OsimModel(b6.SETH), OsimModel(b6.ARM26)
    h = 1e-5
    for name in ELBOW:
        if name in b6.ARM26_MUSCLES:
            o, coord, base = arm, "r_elbow_flex", {}
        else:
            o, coord, base = seth, "elbow_flexion", dict(b6.POSE)
        mu = o.muscle(name)

        def L(t):
            return o.path_length(mu, o.coordinates(dict(base, **{coord: t})))
        r_src = -(L(th + h) - L(th - h)) / (2 * h)
        r_ex = r[s.model.muscle_names.index(name), ie]
        assert abs(r_ex - r_src) < TOL_M, f"{name} at {elbow_deg} deg: model {r_ex:.4f} m, source {r_src:.4f} m"
    # function check: biceps and brachialis flex at 90 deg, the triceps heads extend
    if elbow_deg == 90.0:
        for name in ("BIC_long", "BIC_brevis", "BRA"):
            assert r[s.model.muscle_names.index(name), ie] > 0.01
        for name in ("TRIlat", "TRImed"):
            assert r[s.model.muscle_names.index(name), ie] < -0.005


# ---------------------------------------------------------------------------- the limb on the inceptors
CASE6 = ROOT / "cases" / "collective_left_p50_6body.yaml"
CASE4 = ROOT / "cases" / "collective_left_p50.yaml"
CYC6 = ROOT / "cases" / "cyclic_right_neutral_6body.yaml"
CYC4 = ROOT / "cases" / "cyclic_right_neutral.yaml"


def _hand_frame_6(model_file_dict):
    """[long axis, palm normal, radial direction] of the 6-body hand in the reference posture
    (right limb): source hand frame -y, x, z, from the radiocarpal universal axes (z, x)."""
    rc = next(j for j in model_file_dict["joints"] if j["name"] == "radiocarpal")
    a1 = np.array(rc["axis1"], float)
    a1 /= np.linalg.norm(a1)
    a2 = np.array(rc["axis2"], float)
    a2 -= (a1 @ a2) * a1
    a2 /= np.linalg.norm(a2)
    return np.column_stack([-np.cross(a1, a2), a2, a1])


@pytest.mark.parametrize("case6, case4", [(CASE6, CASE4), (CYC6, CYC4)])
def test_6body_cases_match_the_4body_shoulder_and_hand(case6, case4):
    """The arm-only 6-body cases put the glenohumeral centre of the reference girdle posture at the
    4-body case's shoulder_position_m, and the hand's anatomical frame in the 4-body hand's target
    orientation on the grip; the grip point is 0.07 m distal to the wrist on the hand's long axis."""
    from scipy.spatial.transform import Rotation

    from pilotsim.case.load import load_case
    from pilotsim.model.assembly import build_from_case

    c6, c4 = load_case(str(case6)), load_case(str(case4))
    m6, m4 = build_from_case(c6), build_from_case(c4)
    gh = next(j for j in m6.joints if j.name == "glenohumeral").position
    assert np.abs(gh - np.asarray(c4.spec.shoulder_position_m)).max() < 2e-6
    assert c6.spec.side == c4.spec.side
    # hand frames: 4-body reference hand = supinated, long axis +x, palm +z, radial -y (right limb)
    d = yaml.safe_load(MODEL.read_text())
    F6 = _hand_frame_6(d)
    F4 = np.column_stack([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])
    S = np.diag([1.0, -1.0, 1.0]) if c6.spec.side == "left" else np.eye(3)
    R6 = m6.inceptor.hand_rotation
    R4 = m4.inceptor.hand_rotation
    assert np.abs(R6 @ (S @ F6 @ S) - R4 @ (S @ F4 @ S)).max() < 1e-5
    assert np.abs(Rotation.from_matrix(R6).as_matrix() - R6).max() < 1e-9
    # grip point on the hand's long axis, 0.07 m from the radiocarpal centre (as the 4-body grip)
    wrist = next(j for j in m6.joints if j.name == "radiocarpal").position
    off = m6.grip_point - wrist
    assert abs(np.linalg.norm(off) - 0.07) < 2e-6
    assert np.abs(off / 0.07 - S @ F6[:, 0]).max() < 2e-5


def test_bushing_energy_gradient_is_the_connector_force(limb):
    """-dE/dq of pilotsim.stages.inverse.bushing_energy equals Exudyn's scapulothoracic connector
    force on the constraint manifold (muscles and gravity off) to first order in the deflection."""
    from pilotsim.stages.inverse import bushing_energy

    s = ExudynSystem(limb.model, inceptor=False, muscles=False, gravity=False)
    q0 = s.get_q()
    assert bushing_energy(s, q0) == 0.0
    N = null_space(s.C(q0))
    rng = np.random.default_rng(3)
    for scale in (0.02, 0.04):
        q = s.project(q0 + N @ (scale * rng.standard_normal(N.shape[1])))
        Nq = null_space(s.C(q))
        f = s.forces(q)
        assert np.abs(f).max() > 1.0  # the bushing is loaded
        h = 1e-6
        gE = np.zeros(s.n)
        for j in range(s.n):
            e = np.zeros(s.n)
            e[j] = h
            gE[j] = (bushing_energy(s, q + e) - bushing_energy(s, q - e)) / (2 * h)
        a, b = Nq.T @ f, -Nq.T @ gE
        # the Euler-angle (Exudyn) and rotation-vector (energy) measures differ at second order
        assert np.abs(a - b).max() < 0.03 * np.abs(a).max(), (scale, np.abs(a - b).max(), np.abs(a).max())
    s.close_solver()


@pytest.fixture(scope="module")
def collective_6body():
    from pilotsim.case.load import load_case
    from pilotsim.stages.inverse import operating_point

    case = load_case(str(CASE6))
    return case, operating_point(case)


def test_inverse_chain_6body_on_the_collective(collective_6body):
    """IK, ID and activations of the 6-body limb holding the collective at 50 %: residuals, grip
    round trip, the torque identity A a + A_res tau = c, and the static equilibrium with the
    inceptor welded to the hand in that posture."""
    from pilotsim.stages.inverse import (_free_arm, activation_matrix, bushing_energy, grip_residual,
                                         grip_target, joint_angles, reserve_bodies, reserve_matrix,
                                         torque_map)
    from pilotsim.numerics import lsq_multipliers

    case, op = collective_6body
    res = op.info["inverse"]
    model = op.model
    assert len(model.angles) == 13 and len(model.muscles) == 36
    assert res.constraint_residual[0] < 1e-12
    assert res.torque_residual[0] < 1e-8
    # round trip: grip point and hand orientation of the IK posture are the inceptor's target
    s = _free_arm(model, reserve_bodies(model, case.spec.activation))
    q = res.q[0]
    assert np.abs(grip_residual(s, q, grip_target(model, model.inceptor.angles0))).max() < 1e-12
    assert np.abs(joint_angles(s, q) - res.theta[0]).max() < 1e-12
    # the girdle stays near its reference: GH centre within 1 cm of the 4-body case's shoulder
    gh = next(j for j in model.joints if j.name == "glenohumeral").position
    assert np.linalg.norm(s.point(q, "humerus", gh) - gh) < 0.01
    assert 0.0 < bushing_energy(s, q) < 0.5
    # torque identity: muscles + reserves give the required motor torques
    tm = torque_map(s, q)
    A, f0, _ = activation_matrix(s, q, np.zeros(s.n), tm)
    A_res = reserve_matrix(s, q, tm)
    x = np.concatenate([res.activation_a0[0], res.info["reserve_torque"][0]])
    assert np.abs(np.hstack([A, A_res]) @ x - res.torque[0]).max() < 1e-8
    assert np.all((res.activation[0] >= 0) & (res.activation[0] <= 1))
    s.close_solver()
    # the operating point with the inceptor is a static equilibrium (8 DOF: 13 + 1 lever - 6 weld)
    sy = op.build()
    d = sy.dof()
    assert d["degreeOfFreedom"] == 8 and d["redundantConstraints"] == 0
    qe = sy.get_q()
    _, r = lsq_multipliers(sy, qe)
    assert r < 1e-8 * max(1.0, np.abs(sy.forces(qe)).max())
    sy.close_solver()


def test_impedance_6body_collective(collective_6body):
    """Equivalent impedance of the 6-body limb on the collective (reflex on): positive definite
    stiffness and damping, measured values (docs/fullpilot_limb.md) within 5 %."""
    from pilotsim.stages.impedance import impedance_at

    _, op = collective_6body
    lm, imp, H = impedance_at(op, freqs_hz=np.geomspace(0.5, 10.0, 20))
    assert lm.dof == 8
    J, K, R = float(imp.J[0, 0]), float(imp.K[0, 0]), float(imp.R[0, 0])
    assert J > 0 and K > 0 and R > 0
    for got, want in ((J, 0.1600), (K, 27.25), (R, 1.866)):  # R: 1.866 with the closed-form muscle damping (half reflex gain on bounds; was 1.727)
        assert abs(got / want - 1) < 0.05, (got, want)
    assert np.all(np.isfinite(H))


def test_inertia_warning_once_per_body():
    # Exudyn's inertia check prints on every build; pilotsim turns it into one DataWarning per body
    import warnings

    from pilotsim.backend import exudyn_backend as eb
    from pilotsim.errors import DataWarning

    eb._INERTIA_WARNED.clear()
    model = build_model(str(MODEL), side="right")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always", DataWarning)
        ExudynSystem(model, inceptor=False)
        ExudynSystem(model, inceptor=False)
    names = sorted(str(x.message).split("'")[1] for x in w if issubclass(x.category, DataWarning))
    # once per body although the model was built twice; only bodies whose inertia really violates
    # the inequality (principal moments; Exudyn checks the diagonal in body axes, measured: the
    # clavicle and the radius; the scapula's principal moments violate it too)
    assert names and len(names) == len(set(names))
    bad = {b.name for b in model.bodies
           if (lambda e: e[2] > e[0] + e[1])(np.sort(np.linalg.eigvalsh(b.inertia)))}
    assert set(names) <= bad and "clavicle" in names
