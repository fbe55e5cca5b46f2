"""The seated pilot with the full-muscle 6-body limb(s) (issue 15; docs/fullpilot.md, section
"The full 6-body limb in the seated pilot"): models/pilot_torso_left_arm_6body_full.yaml and
models/pilot_torso_two_arms_6body_full.yaml, cases full_pilot_left_arm_6body_full /
full_pilot_two_arms_6body_full.

Fast: the compositions build with the limb file's muscle count per limb; the composed limb's
muscle paths AND wrap surfaces equal those of the arm-only limb mirrored by a case (side: left)
and placed at the same SC point (the composition and the case-level mirroring agree; before
issue 15 the composition dropped the wraps' body mapping and could not build the full limb).
Slow: the one-arm pilot's operating point has a static residual below 1e-6 of its force scale,
converged attachment points and a positive collective stiffness K (it is stable with reflex).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from pathlib import Path

from pilotsim.model.assembly import build_model, load_model_file

ROOT = Path(__file__).resolve().parents[1]
FULL = "upper_limb_6body_seth2019_full"
ONE = "pilot_torso_left_arm_6body_full"
TWO = "pilot_torso_two_arms_6body_full"


def _n_limb_muscles():
    mf, _ = load_model_file(FULL)
    return len(mf.muscles)


def _n_torso_muscles():
    mf, _ = load_model_file("torso_spine_kitazaki1997")
    return len(mf.muscles)


@pytest.mark.parametrize("pilot, n_limbs", [(ONE, 1), (TWO, 2)])
def test_composition_builds_with_the_full_muscle_set(pilot, n_limbs):
    n = _n_limb_muscles()
    assert n == 65   # the full limb of issue 15 (docs/validation.md)
    m = build_model(pilot)
    assert len(m.muscles) == _n_torso_muscles() + n_limbs * n
    names = {mu.name for mu in m.muscles}
    for pf in ("l_", "r_")[:n_limbs]:
        assert sum(nm.startswith(pf) for nm in names) == n
    assert sum(len(mu.wraps) for mu in m.muscles) > 0


def test_composed_full_limb_equals_mirrored_arm_only_limb():
    """Path points and wrap surfaces of every composed muscle = the arm-only limb's mirrored by
    side: left with its origin at the SC attachment point (bodies renamed, 'base' -> T3)."""
    pilot = build_model(ONE)
    raw = yaml.safe_load((ROOT / "models" / f"{ONE}.yaml").read_text())
    point = np.asarray(raw["compose"]["limbs"][0]["attach"]["point_m"], float)
    arm = build_model(FULL, side="left", origin=point)
    rename = lambda b: "T3" if b == "base" else "l_" + b  # noqa: E731
    pm = {m.name: m for m in pilot.muscles}
    n_wraps = 0
    for m in arm.muscles:
        c = pm["l_" + m.name]
        assert len(c.path) == len(m.path)
        for (b_arm, p_arm), (b_pil, p_pil) in zip(m.path, c.path):
            assert b_pil == rename(b_arm)
            assert np.allclose(p_arm, p_pil, atol=1e-12, rtol=0), m.name
        assert len(c.wraps) == len(m.wraps), m.name
        for wa, wc in zip(m.wraps, c.wraps):
            assert wc.body == rename(wa.body), (m.name, wa.name)
            assert (wc.kind, wc.quadrant, wc.range, wc.name) == (wa.kind, wa.quadrant, wa.range, wa.name)
            for k in ("center", "axis", "x_axis"):
                assert np.allclose(getattr(wa, k), getattr(wc, k), atol=1e-12, rtol=0), (m.name, wa.name, k)
            assert math.isclose(wa.radius, wc.radius, abs_tol=1e-15)
            assert (wa.radii is None) == (wc.radii is None)
            if wa.radii is not None:
                assert np.allclose(wa.radii, wc.radii, atol=1e-15)
            n_wraps += 1
        assert (c.F0, c.L0) == (m.F0, m.L0)
    assert n_wraps > 10
    # a quadrant on y must flip in the mirror: the test above only shows agreement with the
    # assembly's case-level mirroring if some composed wrap actually has one
    assert any(w.quadrant[1:] == "y" for m in arm.muscles for w in m.wraps)


@pytest.mark.slow
def test_one_arm_full_pilot_operating_point():
    """The one-arm full-limb pilot converges: static residual < 1e-6 relative, K > 0 (stable)."""
    from pilotsim.case.load import load_case
    from pilotsim.stages import fullpilot as fp
    from pilotsim.stages.linear import equivalent_impedance

    p = fp.point_for_case(load_case("full_pilot_left_arm_6body_full"))
    assert p.info["converged"]
    assert p.history[-1]["residual_after_rel"] < 1e-6
    assert len(p.model.muscles) == _n_torso_muscles() + 65
    _, lm = fp.two_arm_linear(p)
    imp = equivalent_impedance(lm)
    K = float(np.atleast_2d(imp.K)[0, 0])
    assert K > 0.0
    assert 0.0 < float(imp.zeta[0]) < 1.0


def test_wrapped_muscle_derivatives_only_over_their_bodies_coordinates():
    """The wrapped muscles' finite-difference B and db/dq, taken only over the coordinates of
    their path and wrap bodies (the issue-15 speed-up), equal those over every coordinate."""
    from pilotsim.backend.exudyn_backend import ExudynSystem

    model = build_model(FULL, side="right", gravity=(0.0, 0.0, 0.0))
    s = ExudynSystem(model, inceptor=False, gravity=False)
    q = s.get_q() + 1e-3 * np.sin(np.arange(s.n))    # off the reference posture, EP unnormalised a bit
    pk, _ = s._geo_arrays()
    assert pk.wrapped
    some = pk.wrapped[:4]
    fast = {i: pk._wrap_full(i, q, None, True) for i in some}
    pk._deps = {i: np.arange(s.n) for i in some}
    for i in some:
        ref = pk._wrap_full(i, q, None, True)
        assert len(fast[i][4]) == s.n
        for a, b in zip(fast[i], ref):
            np.testing.assert_array_equal(a, b)
    s.close_solver()


#: the two-arm full pilot's Guyan impedance diagonal (lever, cyclic roll, cyclic pitch), measured
#: 2026-12-25 (docs/fullpilot.md, "Both hands")
TWO_ARM_K_DIAG = (20.36, 190.53, 205.51)   # N m/rad
TWO_ARM_F_HZ = (1.345, 2.490, 2.112)


@pytest.mark.slow
def test_two_arm_full_pilot_operating_point():
    """Both full limbs on the torso (149 -> 147 DOF with Seth's 2-rotation SC joints) converge:
    static residual < 1e-6 relative, the reduced stiffness positive definite (no soft clavicle
    spin; until 2026-12-25 the 2nd iteration stalled with an eigenvalue of -0.019 there,
    docs/fullpilot.md), stable 3x3 impedance with the numbers of docs/fullpilot.md (5 %)."""
    from pilotsim.case.load import load_case
    from pilotsim.numerics import softest_mode
    from pilotsim.stages import fullpilot as fp
    from pilotsim.stages.linear import equivalent_impedance

    p = fp.point_for_case(load_case("full_pilot_two_arms_6body_full"))
    assert p.info["converged"]
    assert p.history[-1]["residual_after_rel"] < 1e-6
    _, lm = fp.two_arm_linear(p)
    assert lm.dof == 147
    w, _ = softest_mode(lm.Kr, lm.N, {})
    assert w > 1.0, w      # 7.36 (docs/fullpilot.md)
    imp = equivalent_impedance(lm)
    np.testing.assert_allclose(np.diag(imp.K), TWO_ARM_K_DIAG, rtol=0.05)
    np.testing.assert_allclose(imp.f_hz, TWO_ARM_F_HZ, rtol=0.05)


def _clavicle_spun(s, q, delta):
    """q with the clavicle alone turned by ``delta`` [rad] about its SC-AC axis (the line through
    the two joint centres), every other body unchanged."""
    from scipy.spatial.transform import Rotation

    from pilotsim.backend.exudyn_backend import matrix_to_quat

    joints = {j.name: j for j in s.model.joints}
    sc, ac = joints["sternoclavicular"].position, joints["acromioclavicular"].position
    u = (ac - sc) / np.linalg.norm(ac - sc)
    Rot = Rotation.from_rotvec(delta * u).as_matrix()
    p, R = s.pose(q, "clavicle")
    ep = matrix_to_quat(Rot @ R)
    ref = s.ref["clavicle"]
    if ep @ (q[s.ltg["clavicle"]][3:7] + ref[3:7]) < 0:
        ep = -ep
    q2 = q.copy()
    q2[s.ltg["clavicle"]] = np.concatenate([sc + Rot @ (p - sc), ep]) - ref
    return q2


@pytest.mark.parametrize("limb, spins", [(FULL, False), ("upper_limb_6body_seth2019", True)])
def test_clavicle_spin_about_its_own_axis(limb, spins):
    """The full limb's sternoclavicular joint is Seth 2019's 2-rotation joint (clav_prot,
    clav_elev; no axial clavicle rotation): turning the clavicle alone about its SC-AC axis
    violates the constraints, and the free limb has 12 DOF. The 33-muscle limb's spherical SC
    joint allows that spin (13 DOF): the near-zero-stiffness mode of docs/fullpilot.md."""
    from scipy.linalg import null_space

    from pilotsim.backend.exudyn_backend import ExudynSystem

    model = build_model(limb, side="right", gravity=(0.0, 0.0, 0.0))
    s = ExudynSystem(model, inceptor=False, muscles=False, gravity=False)
    q = s.get_q()
    assert np.abs(s.phi(q)).max() < 1e-12
    gap = np.abs(s.phi(_clavicle_spun(s, q, 0.05))).max()
    if spins:
        assert gap < 1e-12
    else:
        assert gap > 1e-3        # ~ sin(0.05) times the axes' misalignment from the spin axis
    assert null_space(s.C(q), rcond=1e-10).shape[1] == (13 if spins else 12)
    s.close_solver()


def test_universal_sc_joint_turns_with_the_thorax_in_the_arm_only_step(tmp_path):
    """fullpilot.arm_case_on_thorax with the full limb's universal SC joint: its thorax-side axis
    turns with the thorax (``parent_axis1``), the clavicle's stays, so the limb turned rigidly by
    R3 about the SC joint satisfies every constraint (as in the composed model with T3 turned by
    R3), and the limb in its unturned reference posture does not."""
    from scipy.spatial.transform import Rotation

    from pilotsim.backend.exudyn_backend import ExudynSystem
    from pilotsim.case.load import load_case
    from pilotsim.model.assembly import build_from_case
    from pilotsim.stages import fullpilot as fpm

    for name in ("collective_left_p50_6body_full", "cyclic_right_neutral_6body_full"):
        case = load_case(name)
        R3 = Rotation.from_rotvec([0.04, -0.07, 0.02]).as_matrix()
        p_sc = np.asarray(case.spec.shoulder_position_m, float) + np.array([0.01, 0.0, -0.02])
        model = build_from_case(fpm.arm_case_on_thorax(case, p_sc, R3, tmp_path))
        sc = next(j for j in model.joints if j.name == "sternoclavicular")
        assert sc.type == "universal" and np.allclose(sc.parent_axis1, R3 @ sc.axis1, atol=1e-12)
        poses = {b.name: (p_sc + R3 @ (b.com - p_sc), R3) for b in model.bodies}
        s = ExudynSystem(model, inceptor=False, muscles=False, gravity=False, poses=poses)
        assert np.abs(s.phi(s.get_q())).max() < 1e-12, name
        assert np.abs(s.forces(s.get_q())).max() < 1e-9, name    # bushing unloaded too
        s0 = ExudynSystem(model, inceptor=False, muscles=False, gravity=False)
        assert np.abs(s0.phi(s0.get_q())).max() > 1e-3, name
        # every muscle path (thorax-side points AND Seth's thorax ellipsoid on base) turns with the
        # thorax: the turned limb's lengths are the unturned limb's in its reference posture
        ref = ExudynSystem(build_from_case(case), inceptor=False, gravity=False)
        sm = ExudynSystem(model, inceptor=False, gravity=False, poses=poses)
        l_ref, l_turned = ref.muscle_lengths(ref.get_q()), sm.muscle_lengths(sm.get_q())
        assert any(w.body == "base" for m in model.muscles for w in m.wraps)
        np.testing.assert_allclose(l_turned, l_ref, rtol=0, atol=1e-9, err_msg=name)
        for x in (s, s0, ref, sm):
            x.close_solver()
