"""Seated pilot with BOTH 6-body limbs (clavicle, scapula, humerus, ulna, radius, hand) on the torso,
left hand on the collective and right hand on the cyclic (issue 10): composed model
models/pilot_torso_two_arms_6body.yaml (composed at load time, pilotsim.model.compose), case
cases/full_pilot_two_arms_6body.yaml, stage pilotsim.stages.fullpilot.two_arm_point_6body;
numbers in docs/fullpilot_assembly.md."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pilotsim.backend.exudyn_backend import ExudynSystem
from pilotsim.case.load import load_case
from pilotsim.model.assembly import build_from_case, build_model
from pilotsim.stages import fullpilot as fpm
from pilotsim.stages.inverse import bushing_energy, joint_angles

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "full_pilot_two_arms_6body.yaml"
LEFT = ROOT / "cases" / "collective_left_p50_6body.yaml"
TORSO_DOF = 132  # docs/fullpilot.md


def test_two_6body_limbs_dof():
    """Torso 132 + 2 x 13 = 158 free; + collective 1 + cyclic 2 - 2 weld grips x 6 = 149."""
    model = build_from_case(load_case(str(CASE)))
    torso = build_model("torso_spine_kitazaki1997")
    assert len(model.bodies) == len(torso.bodies) + 12
    assert [i.grip_body for i in model.inceptors] == ["l_hand", "r_hand"]
    free = ExudynSystem(model, inceptor=False).dof()
    assert (free["degreeOfFreedom"], free["redundantConstraints"]) == (TORSO_DOF + 26, 0)
    s = ExudynSystem(model)
    d = s.dof()
    assert (d["degreeOfFreedom"], d["redundantConstraints"]) == (TORSO_DOF + 26 + 3 - 12, 0)
    assert np.abs(s.phi(s.get_q())).max() < 1e-12
    # both bushings, every thorax-side muscle origin and both SC joints on T3
    for side in ("l_", "r_"):
        st = next(j for j in model.joints if j.name == side + "scapulothoracic")
        assert (st.type, st.parent, st.child) == ("bushing", fpm.ATTACH, side + "scapula")
        sc = next(j for j in model.joints if j.name == side + "sternoclavicular")
        assert sc.parent == fpm.ATTACH
    assert not any(b == "base" for m in model.muscles for b, _ in m.path)


@pytest.fixture(scope="module")
def left_op():
    from pilotsim.stages.inverse import operating_point

    return operating_point(load_case(str(LEFT)))


def test_left_limb_angles_lengths_and_bushing_equal_the_arm_only_limb(left_op):
    """Same limb posture relative to the thorax -> the same 13 angles, 36 muscle lengths and
    scapulothoracic bushing energy in the composed model (T3 moved and turned, limb carried along)
    as in the arm-only left case (mirrored at evaluation; the composed file has frames F S)."""
    model = build_from_case(load_case(str(CASE)))
    s_arm = left_op.build()
    q_arm = s_arm.get_q()
    th_arm = joint_angles(s_arm, q_arm)
    L_arm = s_arm.muscle_lengths(q_arm)
    E_arm = bushing_energy(s_arm, q_arm)
    assert E_arm > 1e-3
    p_sc = np.asarray(left_op.model.base_origin, float)
    sc_ref = np.asarray(model.body(fpm.ATTACH).points["sc_left"], float)
    c3_ref = model.body(fpm.ATTACH).com
    names = [b.name for b in left_op.model.bodies]
    left = [i for i, a in enumerate(model.angles) if a.name.startswith("l_")]
    lm = [i for i, m in enumerate(model.muscles) if m.name.startswith("l_")]
    # the left bushing only (the torso's discs and the right limb are not posed consistently here)
    sub = type(model)(**{**model.__dict__, "joints": [j for j in model.joints if j.name == "l_scapulothoracic"]})
    for R3 in (np.eye(3), Rotation.from_rotvec([0.2, -0.35, 0.15]).as_matrix()):
        c3 = c3_ref + np.array([0.03, -0.02, 0.05])
        sc = c3 + R3 @ (sc_ref - c3_ref)
        poses = {fpm.ATTACH: (c3, R3)}
        for b in names:
            c, R = left_op.poses[b]
            poses["l_" + b] = (sc + R3 @ (np.asarray(c) - p_sc), R3 @ R)
        s = ExudynSystem(model, inceptor=False, poses=poses)
        q = s.get_q()
        assert np.abs(joint_angles(s, q)[left] - th_arm).max() < 1e-12
        assert np.abs(s.muscle_lengths(q)[lm] - L_arm).max() < 1e-12
        s.model = sub
        assert bushing_energy(s, q) == pytest.approx(E_arm, rel=1e-9)
        s.model = model
    s_arm.close_solver()


@pytest.mark.slow
def test_seated_pilot_with_both_6body_limbs():
    """Static equilibrium with both hands on the inceptors in gravity, the 3x3 impedance and the
    cyclic-to-collective coupling (about 2-3 min on this machine)."""
    from pilotsim.stages.linear import equivalent_impedance

    p = fpm.two_arm_point_6body()
    last = p.history[-1]
    assert last["shoulder_move_m"] < 2e-5
    assert p.static_residual_n < 1e-8 * p.force_scale_n
    # the arm-only points are equilibria of the composed pilot (bushings turned with T3): the
    # inceptors stay at the case angles (measured: residual before the solve 1.5e-3 N, angles < 1e-3 deg)
    assert last["residual_before_n"] < 0.05
    assert np.abs(last["inceptor_angle_change_deg"]).max() < 0.01
    p_, lm = fpm.two_arm_linear(p)
    assert lm.dof == 149
    assert lm.static_residual < 1e-6
    imp = equivalent_impedance(lm)
    assert all(k > 0 for k in np.linalg.eigvalsh(0.5 * (imp.K + imp.K.T)))
    assert all(r > 0 for r in np.linalg.eigvalsh(0.5 * (imp.R + imp.R.T)))
    # the collective diagonal is a static (Guyan) condensation that drags the rocking torso
    # (docs/fullpilot_assembly.md; measured 2026-12-17: K 18.6 N m/rad, 1.326 Hz, with the
    # activation-bound tolerance 1e-4 of the linearisation; 1.176 Hz with central differences):
    # the torso in series lowers the static lever stiffness below the left limb's clamped at the
    # same shoulder, and the condensed f lies between the torso rocking modes and the clamped
    # limb's lever mode
    clamped = fpm.clamped_bdft(p.arm_op, "left 6-body limb clamped at the same shoulder")
    assert imp.K[0, 0] < clamped.K
    f_m, _ = fpm.modes(lm)
    assert np.all(f_m[:2] < 1.3)
    assert f_m[1] < imp.f_hz[0] < clamped.modes_hz[0]
    cc = fpm.cross_coupling(lm, [1.0, 5.0])
    G = cc["G"]
    ratio = np.abs(G[0, 1:, :] / np.stack([G[1, 1], G[2, 2]]))
    assert np.all(ratio[:, 1] < ratio[:, 0])  # the coupling through the torso falls off with frequency


def test_bushing_turns_with_the_thorax_in_the_arm_only_step(tmp_path):
    """fullpilot.arm_case_on_thorax on the 6-body limb: with the thorax turned by R3, the limb turned
    rigidly by R3 about the SC joint leaves the scapulothoracic bushing unloaded (Exudyn force and
    pilotsim.stages.inverse.bushing_energy), as the composed model does."""
    from pilotsim.stages.inverse import bushing_energy as energy

    case = load_case(str(LEFT))
    R3 = Rotation.from_rotvec([0.04, -0.07, 0.02]).as_matrix()
    p_sc = np.asarray(case.spec.shoulder_position_m, float) + np.array([0.01, 0.0, -0.02])
    turned = fpm.arm_case_on_thorax(case, p_sc, R3, tmp_path)
    model = build_from_case(turned)
    st = next(j for j in model.joints if j.type == "bushing")
    assert st.parent_position is not None and np.abs(st.axes - R3).max() < 1e-12
    poses = {b.name: (p_sc + R3 @ (b.com - p_sc), R3) for b in model.bodies}
    s = ExudynSystem(model, inceptor=False, muscles=False, gravity=False, poses=poses)
    q = s.get_q()
    assert np.abs(s.phi(q)).max() < 1e-12
    assert np.abs(s.forces(q)).max() < 1e-9
    assert energy(s, q) < 1e-20
    # the same limb in its (unturned) reference posture is loaded by the thorax rotation
    s0 = ExudynSystem(model, inceptor=False, muscles=False, gravity=False)
    assert np.abs(s0.forces(s0.get_q())).max() > 0.1 and energy(s0, s0.get_q()) > 1e-3
    s.close_solver()
    s0.close_solver()
