"""Inverse chain: IK round trip, velocity/acceleration levels, inverse dynamics, activations."""
from __future__ import annotations

from pathlib import Path

import re
import numpy as np
import pytest
from scipy.linalg import null_space
from scipy.spatial.transform import Rotation

from pilotsim.backend.exudyn_backend import ExudynSystem, matrix_to_quat
from pilotsim.case.load import load_case
from pilotsim.model.assembly import build_model
from pilotsim.stages.equilibrium import model_at
from pilotsim.stages.inverse import (GripTarget, Kinematics, ergonomy, grip_residual, grip_target,
                                     joint_angles, operating_point, run_inverse, solve_posture,
                                     torque_map)

HERE = Path(__file__).resolve().parent
DEFAULT = "cases/collective_left_p50.yaml"
G = 9.81


@pytest.fixture(scope="module")
def default_case():
    return load_case(DEFAULT)


@pytest.fixture(scope="module")
def op(default_case):
    return operating_point(default_case)


# ----------------------------------------------------------------------------- position level
def _round_trip_target(op):
    model = op.model
    s = ExudynSystem(model, inceptor=False)
    q_star = op.info["inverse"].q[0]
    # the grip pose of the optimal posture (it is the inceptor's grip pose)
    p = s.point(q_star, model.grip_body, model.grip_point)
    R = s.pose(q_star, model.grip_body)[1]
    ref = grip_target(model, model.inceptor.angles0)
    assert np.abs(p - ref.point).max() < 1e-9
    assert np.abs(R - ref.R).max() < 1e-9
    return s, q_star, GripTarget(p, R)


def _check_recovered(s, q0, q_star, target):
    H_star = ergonomy(s.model, joint_angles(s, q_star))
    q, info = solve_posture(s, target, q0=q0)
    assert np.abs(Kinematics(s).g(q, target)).max() < 1e-8
    assert np.abs(grip_residual(s, q, target)).max() < 1e-8
    assert info["ergonomy"] == pytest.approx(H_star, abs=1e-6)
    np.testing.assert_allclose(joint_angles(s, q), joint_angles(s, q_star), rtol=0, atol=1e-6)
    np.testing.assert_allclose(q, q_star, rtol=0, atol=1e-6)


@pytest.mark.parametrize("start", ["continuation", "perturbed"])
def test_ik_round_trip(op, start):
    s, q_star, target = _round_trip_target(op)
    # continuation from the reference posture (q0=None), or q* perturbed off the manifold
    q0 = None if start == "continuation" else q_star + 0.02 * np.random.default_rng(0).standard_normal(s.n)
    _check_recovered(s, q0, q_star, target)


def test_ik_round_trip_from_reference_posture(op):
    s, q_star, target = _round_trip_target(op)
    _check_recovered(s, np.zeros(s.n), q_star, target)


def test_operating_point_residuals(op):
    res = op.info["inverse"]
    assert res.constraint_residual.max() < 1e-8
    assert res.torque_residual.max() < 1e-6
    assert np.all((res.activation >= 0) & (res.activation <= 1))
    # the system built in that posture with those activations is a static equilibrium
    s = op.build()
    q = s.get_q()
    f, _ = s.residual(q)
    B = np.array([s.residual(q, lam=e)[0] - f for e in np.eye(s.nAE)]).T
    lam = np.linalg.lstsq(B, -f, rcond=None)[0]
    assert np.abs(B @ lam + f).max() < 1e-8 * max(1.0, np.abs(f).max())


# ----------------------------------------------------------------------------- velocity/acceleration
T_END, N_T = 0.5, 51


@pytest.fixture(scope="module")
def path(default_case):
    model = model_at(default_case, None)
    t = np.linspace(0.0, T_END, N_T)
    th0 = model.inceptor.angles0[0]
    ang = th0 + np.radians(3.0) * np.sin(np.pi * t / T_END) ** 2  # starts and ends at rest
    res = run_inverse(default_case, model, ang[:, None], t)
    kin = Kinematics(ExudynSystem(model, inceptor=False))
    return model, t, ang, res, kin


def _central(res, t):
    """Fourth-order central differences of the position solutions (truncation O(dt^4), ~1e-5
    relative here; the second-order stencil's own error, dt^2 |q^(3)|/6 ~ 2.6e-3 relative for this
    path, would be larger than the tolerances). Row k-1 belongs to sample k (rows 0 and the last
    are not valid)."""
    dt = t[1] - t[0]
    q = res.q
    qd_c = np.full_like(q[1:-1], np.nan)
    qdd_c = np.full_like(q[1:-1], np.nan)
    qd_c[1:-1] = (q[:-4] - 8 * q[1:-3] + 8 * q[3:-1] - q[4:]) / (12 * dt)
    qdd_c[1:-1] = (-q[:-4] + 16 * q[1:-3] - 30 * q[2:-2] + 16 * q[3:-1] - q[4:]) / (12 * dt ** 2)
    return qd_c, qdd_c


INTERIOR = (5, 10, 15, 35, 40, 45)  # away from the start sample and the turning point at t = T/2


def test_path_residuals(path):
    model, t, ang, res, kin = path
    assert res.q.shape == (N_T, kin.s.n)
    assert res.constraint_residual.max() < 1e-8
    assert res.torque_residual.max() < 1e-6
    assert np.all((res.activation >= 0) & (res.activation <= 1))
    # velocity level satisfies the differentiated constraints: G qd = -dg/dt
    for k in INTERIOR:
        Gk = kin.G(res.q[k], grip_target(model, ang[k:k + 1]))
        thd = np.radians(3.0) * np.pi / T_END * np.sin(2 * np.pi * t[k] / T_END)  # exact lever rate
        h = 1e-6
        gt = (kin.g(res.q[k], grip_target(model, [ang[k] + h * thd]))
              - kin.g(res.q[k], grip_target(model, [ang[k] - h * thd]))) / (2 * h)
        assert np.abs(gt).max() > 1e-3  # the grip moves
        # run_inverse differentiates a cubic spline through the path samples: O(dt^3) against the
        # exact rate, ~1e-4 relative at dt = T/50
        np.testing.assert_allclose(Gk @ res.qd[k], -gt, rtol=0, atol=3e-4 * np.abs(gt).max())


def test_velocity_level_constrained_part_vs_central_differences(path):
    """The part of qd the prescribed grip motion determines (orthogonal to the swivel null space
    of G) agrees with central differences of the positions."""
    model, t, ang, res, kin = path
    qd_c, _ = _central(res, t)
    for k in INTERIOR:
        N = null_space(kin.G(res.q[k], grip_target(model, ang[k:k + 1])))
        P = np.eye(len(N)) - N @ N.T
        e = P @ (res.qd[k] - qd_c[k - 1])
        assert np.linalg.norm(e) < 1e-3 * np.linalg.norm(qd_c[k - 1])


def test_velocity_level_vs_central_differences(path):
    """The free (elbow-swivel) part of qd follows docs/methods.md's BDF reference (BDF2 here), whose
    truncation error dt^2 |q^(3)| / 3 is ~5e-3 relative for this path at dt = 0.01 s: tolerance 1e-2."""
    model, t, ang, res, kin = path
    qd_c, _ = _central(res, t)
    for k in INTERIOR:
        assert np.linalg.norm(res.qd[k] - qd_c[k - 1]) < 1e-2 * np.linalg.norm(qd_c[k - 1])


def test_acceleration_level_vs_central_differences(path):
    model, t, ang, res, kin = path
    _, qdd_c = _central(res, t)
    for k in INTERIOR:
        N = null_space(kin.G(res.q[k], grip_target(model, ang[k:k + 1])))
        P = np.eye(len(N)) - N @ N.T
        e = P @ (res.qdd[k] - qdd_c[k - 1])
        # the constrained part of qdd is fixed by gamma, which is quadratic in qd: it inherits twice
        # the ~5e-3 BDF2 error of the free part of qd (test above), hence 2e-2
        assert np.linalg.norm(e) < 2e-2 * np.linalg.norm(P @ qdd_c[k - 1])


# ----------------------------------------------------------------------------- inverse dynamics
def _rotated(s, body, angle, axis):
    """ODE2 coordinates with ``body`` rotated by ``angle`` about ``axis`` through the origin."""
    c0, R0 = s.model_frame[body]
    dR = Rotation.from_rotvec(np.asarray(axis, float) * angle).as_matrix()
    ref = s.ref[body]
    q = np.zeros(s.n)
    idx = s.ltg[body]
    q[idx[:3]] = dR @ c0 - ref[:3]
    q[idx[3:7]] = matrix_to_quat(dR @ R0) - ref[3:7]
    return q


@pytest.mark.parametrize("theta_deg", [-40.0, -5.0, 0.0, 20.0, 60.0])
def test_inverse_dynamics_single_segment(theta_deg):
    model = build_model(str(HERE / "models" / "pendulum.yaml"))
    s = ExudynSystem(model, inceptor=False, muscles=False)
    assert s.dof()["degreeOfFreedom"] == 1
    m, d = model.body("rod").mass, 0.25
    th = np.radians(theta_deg)
    q = _rotated(s, "rod", th, [0.0, 1.0, 0.0])
    assert np.abs(s.phi(q)).max() < 1e-12
    assert joint_angles(s, q)[0] == pytest.approx(th, abs=1e-12)
    tm = torque_map(s, q)
    c = tm.T @ (-s.forces(q))  # static: c = T (M qdd - f) with qdd = 0
    assert c.shape == (1,)
    assert c[0] == pytest.approx(m * G * d * np.sin(th), abs=1e-6)


def test_cardan_angles_match_scipy():
    """The fast Tait-Bryan extraction equals scipy's as_euler for all six sequences."""
    from scipy.spatial.transform import Rotation

    from pilotsim.stages.inverse import cardan_angles

    rng = np.random.default_rng(0)
    for seq in ("XYZ", "YXZ", "YZX", "ZXY", "ZYX", "XZY"):
        for _ in range(100):
            R = Rotation.random(random_state=rng)
            np.testing.assert_allclose(cardan_angles(R.as_matrix(), seq), R.as_euler(seq), atol=1e-12)


def test_infeasible_torques_name_the_joint_and_the_deficit():
    """Without reserve torques an arm at 5 % of the reference strength cannot hold the default
    posture (the full-strength arm can: tests/test_muscle_validation.py): the error names the motor
    joint, the missing torque and what to try, in one line."""
    from pilotsim.errors import SolveError
    from pilotsim.stages.inverse import operating_point

    case = load_case("cases/collective_left_p50.yaml", ["activation.shoulder_reserve=false",
                                                        "pilot.strength_scale=0.05"])
    with pytest.raises(SolveError) as ei:
        operating_point(case)
    msg = str(ei.value)
    assert "\n" not in msg
    assert re.search(r"(shoulder|elbow|wrist|pronation)\w* short by [+-]\d+\.\d+ N m \(of [+-]\d+\.\d+\)", msg), msg
    assert "try" in msg
