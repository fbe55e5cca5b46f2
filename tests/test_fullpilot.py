"""Seated pilot with the left arm carried by the torso (issue 10 part 3, single arm).

Composed model models/pilot_torso_left_arm.yaml (composed at load time, pilotsim.model.compose), case
cases/collective_left_p50_torso.yaml, stage pilotsim.stages.fullpilot; numbers in
docs/fullpilot_assembly.md.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pilotsim.backend.exudyn_backend import ExudynSystem
from pilotsim.case.load import load_case
from pilotsim.model.assembly import build_from_case, build_model, load_model_file
from pilotsim.stages import fullpilot as fpm
from pilotsim.stages.inverse import joint_angles
from pilotsim.stages.inverse import operating_point as arm_operating_point

ROOT = Path(__file__).resolve().parents[1]
TORSO_CASE = ROOT / "cases" / "collective_left_p50_torso.yaml"
ARM_CASE = ROOT / "cases" / "collective_left_p50.yaml"
TORSO_DOF = 132  # docs/fullpilot.md


def test_composed_model_dof_and_mass():
    """Torso 132 + free arm 7 = 139; with the collective: + lever 1 - weld grip 6 = 134."""
    model = build_from_case(load_case(str(TORSO_CASE)))
    torso = build_model("torso_spine_kitazaki1997")
    arm = build_model("upper_limb_pennestri2007", side="left")
    assert len(model.bodies) == len(torso.bodies) + len(arm.bodies) == 39
    assert not model.mirrored and model.side == "left"
    m_total = sum(b.mass for b in model.bodies)
    assert m_total == pytest.approx(sum(b.mass for b in torso.bodies) + sum(b.mass for b in arm.bodies), rel=1e-12)
    free = ExudynSystem(model, inceptor=False).dof()
    assert (free["degreeOfFreedom"], free["redundantConstraints"]) == (TORSO_DOF + 7, 0)
    s = ExudynSystem(model)
    d = s.dof()
    assert (d["degreeOfFreedom"], d["redundantConstraints"]) == (TORSO_DOF + 7 + 1 - 6, 0)
    assert np.abs(s.phi(s.get_q())).max() < 1e-12


def test_composed_model_carries_both_citations():
    """The pilot composed at load time (pilotsim.model.compose; identities in tests/test_compose.py)
    keeps the sources' citations and says where the arm is attached."""
    mf, _ = load_model_file("pilot_torso_left_arm")
    for key in ("Kitazaki", "Bruno", "de Leva", "upper_limb_pennestri2007"):
        assert key in mf.citation + mf.notes, key
    assert "COMPOSED AT LOAD TIME" in mf.notes


@pytest.mark.parametrize("case_name", ["collective_left_p50", "cyclic_right_neutral"])
def test_turned_thorax_orientation_travels_in_the_limb_file(tmp_path, case_name):
    """arm_case_on_thorax writes the thorax rotation R3 into the limb file it writes (``base_axes``,
    in the file's frame); the model built from the turned case has exactly R3 as its base
    orientation, for the mirrored (left) and the unmirrored (right) limb of the right-arm file."""
    import yaml

    from pilotsim.errors import ModelError

    case = load_case(case_name)
    R3 = Rotation.from_rotvec([0.03, -0.08, 0.05]).as_matrix()
    turned = fpm.arm_case_on_thorax(case, np.asarray(case.spec.shoulder_position_m, float), R3, tmp_path)
    raw = yaml.safe_load(Path(turned.spec.model).read_text())
    M = np.diag([1.0, -1.0, 1.0]) if case.spec.side != raw["side"] else np.eye(3)
    assert np.array_equal(np.asarray(raw["base_axes"]).T, M @ R3 @ M)
    model = build_from_case(turned)
    assert np.array_equal(model.base_rotation, R3)
    assert build_from_case(case).base_rotation is None
    # the key is checked: not a rotation -> one-line ModelError naming the file and key
    raw["base_axes"] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.1, 1.0]]
    bad = tmp_path / "bad_axes.yaml"
    bad.write_text(yaml.safe_dump(raw))
    with pytest.raises(ModelError, match="bad_axes.yaml.*base_axes: .*orthonormal"):
        load_model_file(str(bad))


def test_turned_thorax_refuses_moving_path_points_on_the_thorax(tmp_path):
    """A moving path point on base (OpenSim MovingPathPoint, issue 15) has a frame that would have
    to turn with the thorax: arm_case_on_thorax refuses it (one line naming the muscle) rather than
    turning its place and leaving its frame."""
    import yaml

    from pilotsim.errors import SolveError

    case = load_case("collective_left_p50")
    mf, path = load_model_file(case.spec.model, case.path.parent)
    raw = yaml.safe_load(path.read_text())
    m = next(mu for mu in raw["muscles"] if mu["origin"]["body"] == "base")
    m["origin"]["moving"] = {"origin_m": [0.0, 0.0, 0.0], "axes": [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]],
                             **{ax: {"coordinate": "", "function": {"kind": "Constant", "value": 0.0}}
                                for ax in "xyz"}}
    f = tmp_path / "arm_moving.yaml"
    f.write_text(yaml.safe_dump(raw))
    moved = fpm.case_with(case, model=str(f))
    with pytest.raises(SolveError) as e:
        fpm.arm_case_on_thorax(moved, np.asarray(case.spec.shoulder_position_m, float), np.eye(3), tmp_path / "out")
    assert "\n" not in str(e.value) and f"muscle {m['name']}" in str(e.value) and "moving" in str(e.value)


@pytest.fixture(scope="module")
def arm_op():
    return arm_operating_point(load_case(str(ARM_CASE)))


def test_arm_angles_and_muscle_lengths_equal_the_arm_only_model(arm_op):
    """Same arm posture relative to the thorax -> the same anatomical angles and muscle lengths:
    the arm-only left case (mirrored at evaluation) vs the composed, unmirrored file (frames
    F S), with T3 in the reference posture and rotated/moved arbitrarily (arm carried along)."""
    model = build_from_case(load_case(str(TORSO_CASE)))
    s_arm = arm_op.build()
    q_arm = s_arm.get_q()
    th_arm = joint_angles(s_arm, q_arm)
    L_arm = s_arm.muscle_lengths(q_arm)
    p_sh = np.asarray(arm_op.model.base_origin, float)
    sh_ref = fpm.shoulder_point(model)
    c3_ref = model.body(fpm.ATTACH).com
    arm_names = [b.name for b in arm_op.model.bodies]
    for R3 in (np.eye(3), Rotation.from_rotvec([0.2, -0.35, 0.15]).as_matrix()):
        c3 = c3_ref + np.array([0.03, -0.02, 0.05])
        gh = c3 + R3 @ (sh_ref - c3_ref)
        poses = {fpm.ATTACH: (c3, R3)}
        for b in arm_names:
            c, R = arm_op.poses[b]
            poses[fpm.PREFIX + b] = (gh + R3 @ (np.asarray(c) - p_sh), R3 @ R)
        s = ExudynSystem(model, inceptor=False, poses=poses)
        q = s.get_q()
        assert np.abs(joint_angles(s, q) - th_arm).max() < 1e-12
        assert np.abs(s.muscle_lengths(q) - L_arm).max() < 1e-12
    assert [a.name for a in model.angles] == [fpm.PREFIX + a.name for a in arm_op.model.angles]


# ---------------------------------------------------------------------------- operating point
@pytest.fixture(scope="module")
def comparison():
    return fpm.compare(str(TORSO_CASE), str(ARM_CASE))


def test_seated_pilot_static_equilibrium(comparison):
    fp = comparison["point"]
    # converged fixed point torso <-> arm: the last static solve moves the shoulder by < 20 um
    # (measured 28.5, 0.95, 0.049, 0.003 mm over 4 iterations)
    assert fp.history[-1]["shoulder_move_m"] < 2e-5
    assert len(fp.history) <= 5
    # ... and the last arm-only operating point is nearly an equilibrium of the whole pilot
    # (measured 0.0027 N before the last static solve, 6.6 N before the first)
    assert fp.history[-1]["residual_before_n"] < 0.02
    # least-squares static residual of the composed system, relative to the largest force
    assert fp.static_residual_n < 1e-8 * fp.force_scale_n
    # before the static solve the arm-only operating point is not an equilibrium of the composed
    # system (the arm's weight and hand load act on the torso): measured 6.3-6.6 N at the start
    assert fp.history[0]["residual_before_n"] > 1.0
    s = fp.build()
    q = s.get_q()
    assert np.abs(s.phi(q)).max() < 1e-10
    r, scale = fpm.projected_residual(s, q)
    assert r < 1e-8 * scale
    # the lever stays at the case position (50 %) to within 0.3 deg; the shoulder sinks and moves
    # to the left and forward (measured: [+13, +18, -17] mm) as the torso bends under the arm
    assert abs(np.degrees(fp.lever_angle_change_rad)) < 0.3
    d = fp.shoulder_position - np.array([-0.05, 0.22, 0.60])
    assert 0.005 < d[0] < 0.025 and 0.01 < d[1] < 0.03 and -0.03 < d[2] < -0.008
    assert 3.0 < fp.info["t3_tilt_deg"] < 6.0
    # the arm posture of the equilibrium is the arm-only IK posture: since 2026-12-17 the arm-only
    # chain measures the shoulder angles from the turned thorax as the composed model does from T3,
    # so all angles agree (before, the shoulder angles differed by T3's rotation, 1.6 / 4.1 deg);
    # what is left is the last static solve's adjustment (< 0.01 deg)
    th_c = np.degrees(joint_angles(s, q))
    sa = fp.arm_op.build()
    th_a = np.degrees(joint_angles(sa, sa.get_q()))
    assert np.abs(th_c - th_a).max() < 0.01
    # identity in every iteration: the composed system built in the arm chain's posture has the
    # arm chain's angles
    assert max(h["limb_angle_gap_rad"] for h in fp.history) < 1e-9


def test_carried_shoulder_changes_the_collective_impedance_and_bdft(comparison):
    """Carried (torso) vs clamped at the same shoulder pose, issue-14 arm (docs/fullpilot_assembly.md).

    Measured (after the latissimus L0 correction, 2026-12-25): Guyan J 0.145 -> 0.427 kg m^2, K
    44.6 -> 27.6 N m/rad, R 0.94 -> 1.01 N m s/rad, Guyan f 2.79 -> 1.28 Hz; modes of the carried
    pilot 0.81 / 1.08 Hz (torso rocking), 2.58 Hz (lever; clamped 2.75 Hz), ...; BDFT up to +7.9 dB
    at 1.01 Hz, -1.6..+7.9 dB over 0.5-10 Hz, -1.6..+0.15 dB over 6-10 Hz.
    With the stiffer arm the static (Guyan) shape of a lever rotation drags the torso along, so the
    condensed J is not the lever's inertia and the condensed f (1.28 Hz) is no mode of the carried
    pilot: the checks below are on the physics, not on the condensed numbers of the old arm
    (J ratio 1.25-1.45 there)."""
    car, same, case = comparison["carried"], comparison["clamped_same"], comparison["clamped_case"]
    assert car.dof == TORSO_DOF + 2 and same.dof == case.dof == 2
    assert car.static_residual < 1e-7
    # the torso's compliance in series with the arm: the static lever stiffness can only fall, and
    # the static shape moves torso mass (condensed J up, condensed f down)
    assert car.K < same.K
    assert car.J > same.J and car.f_hz < same.f_hz
    # the two lowest modes of the carried pilot are the torso's rocking modes (fore-aft / lateral,
    # docs/fullpilot.md: 0.83 / 1.11 Hz on the seat pan), below the arm's lever mode
    assert np.all(car.modes_hz[:2] < 1.3) and car.modes_hz[2] > 1.5 * car.modes_hz[1]
    # the lever mode survives on the torso: a carried mode between the clamped lever mode and that
    # mode scaled by the static series-compliance ratio sqrt(K_car / K_same)
    f_lever = same.modes_hz[0]
    lo = np.sqrt(car.K / same.K) * f_lever
    assert np.any((car.modes_hz > lo) & (car.modes_hz < f_lever))
    # the condensed frequency is not that mode (it lies between the rocking and the lever modes)
    assert car.modes_hz[0] < car.f_hz < lo
    # the carried arm gains most where the torso rocks (within 20 % of a rocking mode), and above
    # the lever mode the torso no longer follows: within 2 dB of the clamped arm at 6-10 Hz
    diff = fpm.band_difference(car, same, 0.5, 10.0)
    assert diff["db_max"] > 3.0
    assert np.min(np.abs(diff["f_at_db_max"] / car.modes_hz[:2] - 1)) < 0.2
    assert abs(fpm.band_difference(car, same, 6.0, 10.0)["db_max"]) < 2.0
    assert abs(fpm.band_difference(car, same, 6.0, 10.0)["db_min"]) < 2.0
    assert car.f_hz < case.f_hz and car.J > case.J


def test_direct_run_starts_in_equilibrium(comparison):
    """0.2 s of the composed system without excitation from the operating point: the lever and
    the shoulder stay put (the direct-run starting point of benchmarks/bench_fullpilot.py)."""
    fp = comparison["point"]
    s = fp.build()
    with fpm.single_thread_blas():
        out = s.simulate(0.2, 1e-3)
    R0 = s.model_frame["inceptor"][1]
    # the equilibrium lever angle is the case's operating angle + lever_angle_change_rad
    assert Rotation.from_matrix(out["inceptor_R"][0] @ R0.T).magnitude() == pytest.approx(
        abs(fp.lever_angle_change_rad), abs=1e-9)
    dth = [Rotation.from_matrix(R @ out["inceptor_R"][0].T).magnitude() for R in out["inceptor_R"]]
    assert max(dth) < 1e-6
    k = s.body_names.index(fpm.ATTACH)
    assert np.abs(out["body_pos"][:, k] - out["body_pos"][0, k]).max() < 1e-7


def test_reflex_delay_reaches_the_composed_pilot():
    """A case's reflex.delay_s is carried by the composed pilot's point into its systems and
    linear model (it was silently 0 before 2026-12-17); the delay changes the BDFT, not J."""
    from pilotsim.stages.impedance import equilibrium_multipliers
    from pilotsim.stages.linear import linearize

    out = {}
    for tau in (0.0, 0.025):
        p = fpm.operating_point(load_case("collective_left_p50_torso", [f"reflex.delay_s={tau}"]),
                                "collective_left_p50")
        assert p.reflex_delay_s == tau
        s = p.build()
        assert s.reflex_delay_s == tau
        q = s.get_q()
        lm = linearize(s, q, equilibrium_multipliers(s, q))
        assert lm.delay_s == tau
        out[tau] = fpm.linear_bdft(s, label=str(tau), freqs_hz=np.array([1.0, 3.0]))
        s.close_solver()
    assert out[0.025].J == pytest.approx(out[0.0].J, rel=1e-9)
    assert abs(abs(out[0.025].H[1]) / abs(out[0.0].H[1]) - 1.0) > 1e-3
