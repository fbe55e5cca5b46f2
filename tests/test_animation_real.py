"""Animation of the real pipeline: `pilotsim inverse` on the default case writes /animation whose
geometry matches the Exudyn free arm, and `pilotsim animate` gives a page that loads in headless
Chromium with the expected named objects and frame count."""
from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.io.hdf5 import read_stage
from pilotsim.viz.animation import animation_from_stage, frame_times

CASE = "collective_left_p50"
BODIES = ["seat", "humerus", "ulna", "radius", "hand", "inceptor"]  # no backrest in the arm cases


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    path = tmp_path_factory.mktemp("anim") / "results.h5"
    r = CliRunner().invoke(main, ["inverse", CASE, "--out", str(path)])
    assert r.exit_code == 0, r.output
    return path


@pytest.fixture(scope="module")
def model():
    from pilotsim.case.load import load_case
    from pilotsim.stages.equilibrium import model_at

    return model_at(load_case(CASE), None)


def _far_end(anim, name, k):
    """Seat-frame end point (display z = +L/2 from the centre) of cylinder ``name`` at sample k."""
    j = [b.name for b in anim.bodies].index(name)
    b = anim.bodies[j]
    R, c = anim.body_rot[k, j], anim.body_pos[k, j]
    centre = c + R @ np.asarray(b.offset_m)
    return centre + R[:, 2] * b.size[0] / 2, centre - R[:, 2] * b.size[0] / 2


def test_inverse_writes_animation(result, model):
    anim = animation_from_stage(read_stage(result, "animation"))
    kin = read_stage(result, "kinematics")
    act = read_stage(result, "activation")
    T = len(kin["position_pct"])
    assert T == 3  # the case's impedance positions 10/50/90 %
    assert [b.name for b in anim.bodies] == BODIES
    assert anim.muscle_names == list(model.muscle_names) and len(anim.muscle_names) == 27
    np.testing.assert_allclose(anim.time_s, [0.0, 1.0, 2.0])  # static postures 1 s apart
    np.testing.assert_allclose(anim.activation, act["a"])


def test_geometry_matches_the_free_arm(result, model):
    from pilotsim.stages.inverse import _free_arm, grip_target

    anim = animation_from_stage(read_stage(result, "animation"))
    kin = read_stage(result, "kinematics")
    s = _free_arm(model)
    names = [b.name for b in anim.bodies]
    for k, q in enumerate(kin["q"]):
        tgt = grip_target(model, kin["lever_angle"][k])
        # the lever's far end is the grip target, its near end the pivot
        end, start = _far_end(anim, "inceptor", k)
        np.testing.assert_allclose(end, tgt.point, atol=1e-9)
        np.testing.assert_allclose(start, model.inceptor.pivot, atol=1e-9)
        # and the hand's grip point is there too (IK solution)
        np.testing.assert_allclose(s.point(q, model.grip_body, model.grip_point), end, atol=1e-9)
        # the humerus cylinder runs from the shoulder (fixed) to the elbow
        b = model.bodies[0]
        top, _ = _far_end(anim, b.name, k)
        np.testing.assert_allclose(_far_end(anim, b.name, k)[1], s.point(q, b.name, b.shape["p0_m"]), atol=1e-9)
        np.testing.assert_allclose(top, s.point(q, b.name, b.shape["p1_m"]), atol=1e-9)
        # muscle end points are the backend's marker points
        for i, m in enumerate(model.muscles):
            (b0, p0), (b1, p1) = m.path[0], m.path[-1]
            np.testing.assert_allclose(anim.muscle_p0[k, i], s.point(q, b0, p0), atol=1e-12)
            np.testing.assert_allclose(anim.muscle_p1[k, i], s.point(q, b1, p1), atol=1e-12)
        # rotations are proper
        for j in range(len(names)):
            R = anim.body_rot[k, j]
            np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
            assert np.linalg.det(R) == pytest.approx(1.0)
    # the lever really moves between 10 % and 90 %
    assert np.linalg.norm(_far_end(anim, "inceptor", 0)[0] - _far_end(anim, "inceptor", 2)[0]) > 0.05


def test_direct_animation_from_poses(model):
    """Direct-run variant: the same poses given as recorded body_pos/body_rot give the same data."""
    from pilotsim.stages.animation_data import direct_animation, inceptor_poses, inverse_animation
    from pilotsim.stages.inverse import _free_arm

    s = _free_arm(model)
    q = np.zeros((2, s.n))
    ang = np.array([[model.inceptor.angles0[0]], [model.inceptor.angles0[0] + 0.1]])
    a = np.full((2, len(model.muscles)), 0.3)
    inv = inverse_animation(model, q, ang, a, [0.0, 0.5], system=s)
    names = [b.name for b in model.bodies] + ["inceptor"]
    c_inc, R_inc = inceptor_poses(model, ang)
    pos = np.stack([np.array([s.pose(qk, b.name)[0] for qk in q]) for b in model.bodies] + [c_inc], axis=1)
    rot = np.stack([np.array([s.pose(qk, b.name)[1] for qk in q]) for b in model.bodies] + [R_inc], axis=1)
    d = direct_animation(model, names, [0.0, 0.5], pos, rot, a)
    np.testing.assert_allclose(d.body_pos, inv.body_pos, atol=1e-12)
    np.testing.assert_allclose(d.body_rot, inv.body_rot, atol=1e-12)
    np.testing.assert_allclose(d.muscle_p1, inv.muscle_p1, atol=1e-12)


_SCENE_JS = """
var p = viewer.scene_tree.find(['meshcat', 'pilot']);
function kids(n) { return n ? Object.keys(n.children) : []; }
var bodies = {}, muscles = [];
kids(p.children['bodies']).forEach(function (k) {
  var shape = p.children['bodies'].children[k].children['shape'];
  var mesh = shape && shape.children['<object>'] ? shape.children['<object>'].object : null;
  bodies[k] = mesh ? mesh.geometry.type : null;
});
kids(p.children['muscles']).forEach(function (k) { muscles.push(k); });
var a = viewer.animator;
return {bodies: bodies, muscles: muscles, n_clips: a.actions.length,
        times: a.actions.map(function (x) { return x._clip.tracks[0].times.length; })};
"""


@pytest.mark.browser
def test_default_case_animation_in_chromium(result, tmp_path):
    from pilotsim.viz.browser import (BrowserUnavailable, chromium_available, headless_chromium,
                                      open_animation, severe_log_entries)

    reason = chromium_available()
    if reason:
        pytest.skip(f"headless Chromium unavailable: {reason}")
    html = tmp_path / "anim.html"
    r = CliRunner().invoke(main, ["animate", str(result), "--out", str(html), "--fps", "10"])
    assert r.exit_code == 0, r.output
    anim = animation_from_stage(read_stage(result, "animation"))
    n_frames = len(frame_times(anim, 10, 1.0))
    assert n_frames == 21 and f"({n_frames} frames" in r.output  # 2 s at 10 frames/s, ends included
    try:
        with headless_chromium(800, 600) as driver:
            info = open_animation(driver, html)
            scene = driver.execute_script(_SCENE_JS)
            errors = severe_log_entries(driver)
    except BrowserUnavailable as exc:
        pytest.skip(str(exc))
    assert errors == []
    assert info["n_frames"] == n_frames
    assert info["bodies"] == BODIES
    assert scene["bodies"] == {"seat": "BoxGeometry", "humerus": "CylinderGeometry",
                               "ulna": "CylinderGeometry", "radius": "CylinderGeometry", "hand": "BoxGeometry",
                               "inceptor": "CylinderGeometry"}
    assert sorted(scene["muscles"]) == sorted(anim.muscle_names)
    assert scene["n_clips"] == len(BODIES) + 2 * len(anim.muscle_names)
    assert set(scene["times"]) == {n_frames}


def test_direct_runs_write_animations(tmp_path):
    """sweep and multisine keep their poses with --animate FILE and write the meshcat HTML; the
    arm-only scene has the seat pan but no backrest (the case has none)."""
    from click.testing import CliRunner

    from pilotsim.cli import main

    for args in (["sweep", "lever_antagonist", "--freqs", "2", "--workers", "1", "--no-progress"],
                 ["multisine", "lever_antagonist", "--set", "multisine.duration_s=20"]):
        html = tmp_path / f"{args[0]}.html"
        r = CliRunner().invoke(main, [*args, "--out", str(tmp_path / f"{args[0]}.h5"), "--animate", str(html)])
        assert r.exit_code == 0, r.output
        text = html.read_text(encoding="utf-8")
        assert html.stat().st_size > 10_000 and "seat_back" not in text and '"seat"' in text
        assert "animation:" in r.output and "frames" in r.output


def test_backrest_drawn_only_when_built():
    from pilotsim.case.load import load_case
    from pilotsim.model.assembly import build_from_case
    from pilotsim.stages.animation_data import has_backrest

    assert not has_backrest(build_from_case(load_case("full_pilot_two_arms")))
    assert has_backrest(build_from_case(load_case("full_pilot_two_arms", ["seat.backrest=true"])))
