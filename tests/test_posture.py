"""Postural control of the seated torso (pilotsim.stages.posture): head orientation and C1
alignment met by minimum-norm intervertebral torques (docs/methods.md 2)."""
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pilotsim.backend.exudyn_backend import ExudynSystem
from pilotsim.case.schema import PostureSpec
from pilotsim.errors import CaseError
from pilotsim.model.assembly import build_model
from pilotsim.stages import posture as pst
from pilotsim.numerics import static_solve
from pilotsim.stages.wholebody import seat_element_force, static_equilibrium

TORSO = "torso_spine_kitazaki1997"


@pytest.fixture(scope="module")
def torso():
    model = build_model(TORSO)
    keys = pst.postural_levels(model)
    s = ExudynSystem(model, inceptor=False, muscles=False, reserve_bodies=tuple(keys))
    q_passive, _, _ = static_equilibrium(s)
    sol = pst.solve(s, pst.PostureTargets.from_spec(PostureSpec(), model), keys, q0=q_passive)
    yield model, keys, s, q_passive, sol
    s.close_solver()


def test_levels():
    model = build_model(TORSO)
    assert len(pst.postural_levels(model)) == 25            # HEAD-C1 ... L5-S1
    assert len(pst.postural_levels(model, "cervical")) == 8  # HEAD-C1 ... C7-T1
    assert len(pst.postural_levels(model, "thoracolumbar")) == 17
    assert pst.postural_levels(model)[-1] == "C1>head"


def test_targets_met_in_equilibrium(torso):
    model, keys, s, q_passive, sol = torso
    # the passive seated torso pitches the head by 1.7 deg and C1 sits 13 mm behind its
    # reference offset: the targets are not trivially met
    _, R0 = s.pose(q_passive, "head")
    assert np.degrees(np.linalg.norm(Rotation.from_matrix(R0).as_rotvec())) > 1.0
    _, R = s.pose(sol.q, "head")
    assert np.linalg.norm(Rotation.from_matrix(R).as_rotvec()) < 1e-9
    c1 = s.pose(sol.q, "C1")[0] - s.pose(sol.q, "pelvis")[0]
    ref = model.body("C1").com - model.body("pelvis").com
    assert np.abs(c1[:2] - ref[:2]).max() < 1e-9
    assert sol.static_residual_n < 1e-8 * sol.force_scale_n
    assert np.abs(s.phi(sol.q)).max() < 1e-10


def test_postural_torques_are_internal(torso):
    # internal torque pairs: the seat still carries exactly the weight
    model, keys, s, q_passive, sol = torso
    mass = sum(b.mass for b in model.bodies)
    F = seat_element_force(s, sol.q)
    assert F[2] == pytest.approx(mass * 9.81, rel=1e-7)
    assert np.abs(F[:2]).max() < 1e-6 * mass * 9.81


def test_no_torques_when_the_passive_posture_meets_the_targets(torso):
    # targets taken from the passive equilibrium itself: the minimum-norm torques are zero
    model, keys, s, q_passive, _ = torso
    _, R0 = s.pose(q_passive, "head")
    c1 = (s.pose(q_passive, "C1")[0] - s.pose(q_passive, "pelvis")[0])[:2]
    sol = pst.solve(s, pst.PostureTargets(R0, c1), keys, q0=q_passive)
    assert max(sol.torque_norms.values()) < 1e-6
    assert np.abs(sol.q - q_passive).max() < 1e-8


def test_round_trip_with_the_torques_fixed(torso):
    # the solved torques applied as constant loads, static solve from the reference posture:
    # back to the same posture
    model, keys, s, q_passive, sol = torso
    s2 = ExudynSystem(model, inceptor=False, muscles=False, reserve_bodies=tuple(keys))
    for k in keys:
        s2.set_reserve(k, sol.torques[k])
    q, _, res, _ = static_solve(s2, tol_rel=1e-11)
    s2.close_solver()
    assert res < 1e-8
    assert np.abs(q - sol.q).max() < 1e-7


def test_head_target_and_free_options():
    model = build_model(TORSO)
    keys = pst.postural_levels(model, "cervical")
    s = ExudynSystem(model, inceptor=False, muscles=False, reserve_bodies=tuple(keys))
    q0, _, _ = static_equilibrium(s)
    # head pitched 5 deg down (positive rotation about y), C1 free, neck torques only
    spec = PostureSpec(head_rotation_deg=[0.0, 5.0, 0.0], c1_alignment=False, levels="cervical")
    t = pst.PostureTargets.from_spec(spec, model)
    assert t.size == 3
    sol = pst.solve(s, t, keys, q0=q0)
    _, R = s.pose(sol.q, "head")
    assert np.degrees(Rotation.from_matrix(R).as_rotvec()) == pytest.approx([0.0, 5.0, 0.0], abs=1e-7)
    assert set(sol.torques) == set(keys)
    s.close_solver()


def test_posture_needs_the_spine_model():
    arm = build_model("upper_limb_pennestri2007")
    with pytest.raises(CaseError, match="no intervertebral levels"):
        pst.postural_levels(arm)
    with pytest.raises(CaseError, match="postural control needs the torso/spine model"):
        pst.PostureTargets.from_spec(PostureSpec(), arm)


def test_bad_posture_key_is_one_line(tmp_path):
    from click.testing import CliRunner

    from pilotsim.cli import main

    bad = tmp_path / "bad.yaml"
    src = Path(__file__).resolve().parents[1] / "cases" / "full_pilot_two_arms.yaml"
    bad.write_text(src.read_text().replace("levels: all", "levels: neck"))
    r = CliRunner().invoke(main, ["check", str(bad)])
    assert r.exit_code == 2
    assert "posture" in r.output and "levels" in r.output and "neck" in r.output
    assert "Traceback" not in r.output and len(r.output.strip().splitlines()) == 1
