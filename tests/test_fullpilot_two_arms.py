"""Both hands on the controls: torso/spine + left arm on the collective + right arm on the cyclic,
shoulders on T3 (issue 10): several inceptors in one system, the seated equilibrium, the 3x3
impedance and the coupling of the cyclic arm into the collective."""
import numpy as np
import pytest

from pilotsim.backend.exudyn_backend import ExudynSystem
from pilotsim.case.load import load_case
from pilotsim.model.assembly import build_from_case
from pilotsim.stages import fullpilot as fp
from pilotsim.stages.linear import equivalent_impedance


def test_two_inceptors_build_and_dof():
    case = load_case("full_pilot_two_arms")
    model = build_from_case(case)
    assert [i.kind for i in model.inceptors] == ["collective", "cyclic"]
    assert [i.grip_body for i in model.inceptors] == ["l_hand", "r_hand"]
    s = ExudynSystem(model)
    d = s.dof()
    # torso 132 + 2 arms x 7 + collective 1 + cyclic 2 - 2 weld grips x 6
    assert d["degreeOfFreedom"] == 132 + 14 + 3 - 12 == 137
    assert d["redundantConstraints"] == 0


def test_extra_inceptor_needs_a_known_hand():
    from pilotsim.errors import ModelError

    with pytest.raises(ModelError, match="names hand 'rihgt', but the model's grips are"):
        build_from_case(load_case("tests/cases/two_arms_bad_hand.yaml"))


@pytest.fixture(scope="module")
def linear():
    return fp.two_arm_linear()


def test_seated_equilibrium_with_both_hands(linear):
    p, lm = linear
    assert p.static_residual_n < 1e-6
    assert p.history[-1]["shoulder_move_m"] < 2e-5
    assert lm.static_residual < 1e-6  # measured 1.8e-7 (relative to the largest generalised force)
    assert lm.inceptor_names == ["lever", "cyclic_roll", "cyclic_pitch"]


def test_impedance_3x3_and_cross_coupling(linear):
    p, lm = linear
    imp = equivalent_impedance(lm)
    assert imp.K.shape == (3, 3)
    # stiffness nearly symmetric (the non-conservative reflex part aside; measured 8e-4 of the largest)
    assert np.abs(imp.K - imp.K.T).max() < 0.05 * np.abs(imp.K).max()
    # the collective diagonal is a static (Guyan) condensation: with the issue-14 arm (K 48 N m/rad
    # clamped) a lever rotation statically drags the torso, so it is not a mode of the pilot
    # (measured: K 31.4 N m/rad, J 0.357 kg m^2, 1.49 Hz; modes 0.87 / 1.06 Hz torso rocking,
    # then 2.54 Hz...; old arm 1.115 Hz). Physical checks: the torso's compliance in series lowers
    # the lever's static stiffness below the left arm's clamped at the same shoulder, and the
    # condensed frequency lies between the torso rocking modes and the clamped lever mode
    clamped = fp.clamped_bdft(p.arm_op, "left arm clamped at the same shoulder")
    assert imp.K[0, 0] < clamped.K
    f_m, _ = fp.modes(lm)
    assert np.all(f_m[:2] < 1.3)
    assert f_m[1] < imp.f_hz[0] < clamped.modes_hz[0]
    assert all(k > 0 for k in np.linalg.eigvalsh(0.5 * (imp.K + imp.K.T)))
    cc = fp.cross_coupling(lm, [1.0, 2.0, 5.0])
    G = cc["G"]
    ratio = np.abs(G[0, 1:, :] / np.stack([G[1, 1], G[2, 2]]))  # collective per cyclic rotation
    # measured 0.90/1.69 at 1 Hz (torso rocking modes near 1 Hz), 0.43/0.47 at 2 Hz, 0.09/0.07 at
    # 5 Hz (old arm: 0.37/0.60, ~0.1, ~0.03)
    assert np.all(ratio[:, 0] > 0.2) and np.all(ratio[:, 2] < 0.1)
    assert np.all(np.diff(ratio, axis=1) < 0)  # decreasing with frequency


def test_posture_of_the_seated_pilot(linear):
    # the case's postural control: head level and looking ahead, C1 over the pelvis as in the
    # reference posture, held by intervertebral torques (passive torso: head pitched 7.5 deg,
    # T3 tilted 4.8 deg)
    p, _ = linear
    ps = fp.posture_summary(p)
    assert len(ps["levels"]) == 25
    # targets to 1e-4 deg / 1 um: the solve may finish with the torques frozen (posture.solve), measured
    # 9e-6 deg and 1.2e-7 m
    assert np.abs(ps["head_rotvec_deg"]).max() < 1e-4
    ref = p.model.body("C1").com - p.model.body("pelvis").com
    assert np.abs(ps["c1_minus_pelvis_m"][:2] - ref[:2]).max() < 1e-6
    tn = np.linalg.norm(ps["torques_n_m"], axis=1)
    assert 1.0 < tn.max() < 50.0          # measured 12.8 N m (C7-T1)
    assert ps["t3_tilt_deg"] < 3.5        # measured 2.37 deg


@pytest.mark.slow
def test_passive_torso_leans_more():
    case = load_case("full_pilot_two_arms")
    passive = fp.two_arm_point(fp.case_with(case, posture=None))
    ps = fp.posture_summary(passive)
    assert ps["levels"] == []
    assert np.linalg.norm(ps["head_rotvec_deg"]) > 3.0    # measured 8.0 deg (mostly pitch)
    assert ps["t3_tilt_deg"] > 4.0                        # measured 4.78 deg


@pytest.mark.slow
def test_full_pilot_scales_with_the_pilot():
    # a 1.85 m / 90 kg male on the same cockpit: every composed body scales (the torso and both
    # arms have the de Leva 1996 reference male, 1.741 m / 73 kg), the arm-only chains get the same
    # pilot, and the seated equilibrium with both hands on the controls still converges
    from pilotsim.case.schema import PilotSpec

    case = load_case("full_pilot_two_arms")
    big = fp.case_with(case, pilot=PilotSpec(stature_m=1.85, body_mass_kg=90.0))
    m_ref = sum(b.mass for b in build_from_case(case).bodies)
    p = fp.two_arm_point(big)
    m_big = sum(b.mass for b in p.model.bodies)
    assert m_big / m_ref == pytest.approx(90.0 / 73.0, rel=1e-3)   # measured 54.27 / 44.02 kg
    assert p.static_residual_n < 1e-6 * p.force_scale_n
    assert p.history[-1]["shoulder_move_m"] < 2e-5
    # the arm-only operating points were computed for the same (scaled) pilot
    assert p.arm_op.model.body("humerus").mass == pytest.approx(p.model.body("l_humerus").mass, rel=1e-9)


def test_direct_run_records_every_inceptor_and_matches_linear(linear):
    # 10 s seat z sine at 2 Hz, 1 m/s^2, dt 1 ms on the 137-DOF pilot: all three inceptor axes are
    # recorded, and each agrees with the linear model (measured with the issue-14 arm and the
    # activation-bound tolerance 1e-4: lever +0.23 dB / -1.4 deg, cyclic roll +0.12 dB / -1.2 deg,
    # cyclic pitch +0.09 dB / -1.1 deg; with the old tolerance 1e-9 the lever was +1.96 dB off;
    # old arm: lever +0.03 dB / +0.9 deg, cyclic
    # roll +0.07 dB / -0.7 deg, cyclic pitch +0.11 dB / +1.3 deg; project target 1 dB / 5 deg)
    from pilotsim.stages import direct
    from pilotsim.stages.linear import frequency_response

    p, lm = linear
    r = direct.sine_run(p, "z", 2.0, 1.0, duration_s=10.0, settle_s=4.0, dt_s=1e-3)
    assert r.angle_names == ["lever", "cyclic_roll", "cyclic_pitch"]
    assert r.history.lever_angle.shape[1] == 3 and r.settled.all()
    for k in range(3):
        H = frequency_response(lm, [2.0], input_axis="z", output=k)[0]
        assert abs(20 * np.log10(abs(r.H[k]) / abs(H))) < 0.5
        assert abs(np.degrees(np.angle(r.H[k] / H))) < 3.0


def test_direct_run_animation_of_both_hands(linear, tmp_path):
    # a run that keeps its body poses becomes a meshcat animation with both inceptors drawn; the
    # recorded poses keep each hand on its grip (weld) to 1e-6 m in every frame
    from pilotsim.stages import direct
    from pilotsim.viz.animation import write_animation_html

    p, _ = linear
    r = direct.sine_run(p, "z", 2.0, 1.0, duration_s=2.5, settle_s=1.0, keep_poses=True, output_rate_hz=50.0)
    h = r.history
    names = h.body_names
    for inc in p.model.inceptors:
        hb = p.model.body(inc.grip_body)
        ih, ii = names.index(inc.grip_body), names.index(inc.name)
        hand = h.body_pos[:, ih] + h.body_rot[:, ih] @ (inc.hand_point - hb.com)
        R0 = inc.rotation(inc.angles0)
        grip = h.body_pos[:, ii] + h.body_rot[:, ii] @ (R0.T @ (inc.grip_point - inc.com))
        assert np.abs(hand - grip).max() < 1e-6
    anim = direct.run_animation(p, h)
    drawn = [b.name for b in anim.bodies]
    assert {*(inc.name for inc in p.model.inceptors), "seat", "head", "l_hand", "r_hand"} <= set(drawn)
    assert len(p.model.inceptors) == 2
    assert anim.body_pos.shape == (len(h.t), len(drawn), 3)
    write_animation_html(tmp_path / "a.html", anim)
    assert (tmp_path / "a.html").stat().st_size > 10_000
