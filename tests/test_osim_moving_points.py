"""OpenSim MovingPathPoint and ConditionalPathPoint in the import and the Exudyn backend (issue 15).

A small two-body .osim written here (an upper body welded to ground, a lower body on a PinJoint
``flex``) carries three muscles: a moving point on the base that follows ``flex`` through splines,
a moving point on the moving body, and a conditional point active for flex in [0.8, 2.5]. Checked:
the model file keeps them (and the joint they follow), the path length against OpenSim 4.6 (skips
without the ``opensim`` wheel), moment arm = -dl/dq, the force direction b and dl/dq B against
central differences (the moving point's d(point)/dq included), the muscle stiffness of the
linearisation against central differences of Exudyn's generalised forces, and bad input (one line,
the file, the muscle and the key)."""
from __future__ import annotations

import numpy as np
import pytest
import yaml
from scipy.linalg import null_space

from helpers_osim import (check_muscle_stiffness, check_path_derivatives, muscle_xml, opensim_or_skip, spline_xml,
                          two_body_osim)
from pilotsim.backend.exudyn_backend import ExudynSystem
from pilotsim.errors import ModelError
from pilotsim.model.assembly import build_model
from pilotsim.model.osim_import import import_osim
from pilotsim.stages.osim_fidelity import revolute_chain_q


def _pp(name, body, loc):
    return (f'<PathPoint name="{name}"><socket_parent_frame>/bodyset/{body}</socket_parent_frame>'
            f"<location>{loc}</location></PathPoint>")


def _moving(name, body, coord="/jointset/elbow/flex"):
    fx = spline_xml("SimmSpline", [0.0, 0.4, 1.0, 1.7, 2.2], [0.03, 0.045, 0.04, 0.01, 0.025])
    fy = spline_xml("SimmSpline", [0.0, 2.0], [-0.28, -0.25])
    fz = spline_xml("PiecewiseLinearFunction", [0.0, 1.0, 2.0], [0.0, 0.01, 0.015])
    return (f'<MovingPathPoint name="{name}"><socket_parent_frame>/bodyset/{body}</socket_parent_frame>'
            f"<x_location>{fx}</x_location><socket_x_coordinate>{coord}</socket_x_coordinate>"
            f"<y_location>{fy}</y_location><socket_y_coordinate>{coord}</socket_y_coordinate>"
            f"<z_location>{fz}</z_location><socket_z_coordinate>{coord}</socket_z_coordinate></MovingPathPoint>")


def _conditional(name, body, loc, rng="0.8 2.5", coord="/jointset/elbow/flex"):
    return (f'<ConditionalPathPoint name="{name}"><socket_parent_frame>/bodyset/{body}</socket_parent_frame>'
            f"<location>{loc}</location><socket_coordinate>{coord}</socket_coordinate><range>{rng}</range>"
            f"</ConditionalPathPoint>")


def _osim(muscles, default=0.3):
    return two_body_osim(muscles, model_name="moving_test", default=default,
                         upper_orientation="0.1 0 0.2", lower_orientation="0 0.3 0")


MUSCLES = [
    muscle_xml("mov_base", _pp("o", "upper", "0.02 -0.05 0") + _moving("m", "upper") + _pp("i", "lower", "0.02 -0.05 0")),
    muscle_xml("mov_lower", _pp("o", "upper", "0.03 -0.1 0.01") + _moving("m", "lower") + _pp("i", "lower", "0.01 -0.35 0")),
    muscle_xml("cond", _pp("o", "upper", "0.03 -0.1 0") + _conditional("c", "lower", "0.06 0.03 0")
            + _pp("i", "lower", "0.02 -0.1 0")),
]
FLEX = [-0.6, 0.0, 0.3, 0.7, 1.2, 1.9, 2.4, 2.8]   # the conditional point is on the path for 0.8..2.5


@pytest.fixture(scope="module")
def moving(tmp_path_factory):
    d = tmp_path_factory.mktemp("moving")
    f = d / "moving_test.osim"
    f.write_text(_osim(MUSCLES))
    md, rep = import_osim(f)
    y = d / "moving_test.yaml"
    y.write_text(yaml.safe_dump(md, sort_keys=False))
    model = build_model(str(y), side=md["side"], gravity=(0.0, 0.0, 0.0))
    return f, md, rep, model


def _lengths(model, flex):
    s = ExudynSystem(model, inceptor=False, gravity=False)
    return s, np.array([s.muscle_lengths(revolute_chain_q(s, model, {"flex": t - 0.3})) for t in flex])


def test_import_keeps_moving_and_conditional_points(moving):
    _, md, rep, model = moving
    mus = {m["name"]: m for m in md["muscles"]}
    assert mus["mov_base"]["via"][0]["moving"]["x"]["function"]["kind"] == "SimmSpline"
    assert mus["mov_lower"]["via"][0]["body"] == "lower"
    assert mus["cond"]["via"][0]["condition"] == {"coordinate": "flex", "range": [0.8, 2.5]}
    assert [c["name"] for c in md["coordinates"]] == ["elbow"]
    txt = "\n".join(rep.lines())
    assert "frozen" not in txt and "follows flex" in txt and "on the path while flex" in txt
    # the frozen point (the old import) differs away from the pose: the comparisons below can fail
    _, L = _lengths(model, FLEX)
    frozen = type(model)(**{**model.__dict__, "muscles": [
        type(m)(**{**m.__dict__, "moving": {}, "conditions": {}}) for m in model.muscles]})
    _, Lf = _lengths(frozen, FLEX)
    assert np.abs(L - Lf)[:, :2].max() > 5e-3
    # (the conditional point is on the path at 1.2 rad, off at 0 rad: without its condition it is always on)
    assert np.abs(L - Lf)[FLEX.index(1.2), 2] < 1e-12 and np.abs(L - Lf)[FLEX.index(0.0), 2] > 1e-3
    # the model pickles (batch workers) with its functions and coordinate joints
    import pickle
    np.testing.assert_allclose(_lengths(pickle.loads(pickle.dumps(model)), FLEX)[1], L, atol=1e-12)


def test_lengths_and_moment_arms_equal_opensim(moving):
    osim = opensim_or_skip()
    f, _, _, model = moving
    mo = osim.Model(str(f))
    st = mo.initSystem()
    cs = mo.getCoordinateSet().get("flex")
    names = [m.name for m in model.muscles]

    def lo(t):
        cs.setValue(st, t)
        mo.realizePosition(st)
        return np.array([mo.getMuscles().get(n).getLength(st) for n in names])
    h = 1e-6
    Lo = np.array([lo(t) for t in FLEX])
    Ro = np.array([-(lo(t + h) - lo(t - h)) / (2 * h) for t in FLEX])
    _, Lp = _lengths(model, FLEX)
    Rp = np.array([-(a - b) / (2 * h) for a, b in zip(_lengths(model, [t + h for t in FLEX])[1],
                                                        _lengths(model, [t - h for t in FLEX])[1])])
    np.testing.assert_allclose(Lp, Lo, atol=2e-6)      # the model file's points are rounded to 1e-6 m
    np.testing.assert_allclose(Rp, Ro, atol=2e-5)


def test_force_direction_and_stiffness_include_the_moving_points(moving):
    """b (the force Exudyn applies per unit tension) and B = dl/dq equal central differences of the
    length along the system's freedom, with the points moving; the analytic muscle stiffness
    equals central differences of Exudyn's generalised forces (the linearisation's path term)."""
    model = moving[3]
    s = ExudynSystem(model, inceptor=False, gravity=False)
    pk, _ = s._geo_arrays()
    assert sorted(pk.wrapped) == [0, 1, 2]
    for t in (0.5, 1.4):    # conditional point off / on
        q = revolute_chain_q(s, model, {"flex": t - 0.3})
        _, _, B, bv = s.muscle_kinematics(q, jacobian=True)
        N = check_path_derivatives(s, q, bv=bv, B=B, atol=1e-8)
        check_muscle_stiffness(s, q, N, np.full(len(model.muscles), 0.4))


def test_moving_share_of_the_moment_arm_is_measured(moving):
    """The same paths with the points' motion left out of b: b then misses -dl/dq (so the
    consistency above tests the moving-point term)."""
    model = moving[3]
    s = ExudynSystem(model, inceptor=False, gravity=False)
    q = revolute_chain_q(s, model, {"flex": 1.1})
    pk, _ = s._geo_arrays()
    _, _, b_full = pk._wrap_eval(0, q)
    cv = pk._coordinate_values
    pk._coordinate_values = lambda qx: {k: (v, 0.0 * g) for k, (v, g) in cv(qx).items()}
    try:
        _, _, b_fixed = pk._wrap_eval(0, q)
    finally:
        del pk._coordinate_values
    N = null_space(s.C(q))
    assert abs((b_full - b_fixed) @ N[:, 0]) > 1e-3


@pytest.mark.parametrize("muscles, expected", [
    ([muscle_xml("bad", _pp("o", "upper", "0 -0.05 0") + _moving("m", "upper", "/jointset/elbow/nope")
              + _pp("i", "lower", "0 -0.05 0"))], "muscle bad: path point m: socket_x_coordinate"),
    ([muscle_xml("bad", _pp("o", "upper", "0 -0.05 0") + _conditional("c", "lower", "0 0 0", coord="/jointset/x/nope")
              + _pp("i", "lower", "0 -0.05 0"))], "muscle bad: path point c: socket_coordinate"),
    ([muscle_xml("bad", _pp("o", "upper", "0 -0.05 0") + _conditional("c", "lower", "0 0 0", rng="2 1")
              + _pp("i", "lower", "0 -0.05 0"))], "muscle bad: path point c: range"),
])
def test_bad_moving_or_conditional_point_is_one_line(tmp_path, muscles, expected):
    from click.testing import CliRunner
    from pilotsim.cli import main

    f = tmp_path / "bad.osim"
    f.write_text(_osim(muscles))
    out = tmp_path / "bad.yaml"
    r = CliRunner().invoke(main, ["import-osim", str(f), "--out", str(out)])
    assert r.exit_code == 2, r.output
    lines = [x for x in r.output.strip().splitlines() if x.strip()]
    assert len(lines) == 1 and str(f.name) in lines[0] and expected in lines[0], r.output
    assert "Traceback" not in r.output and not out.exists()


def test_model_file_with_unknown_coordinate_is_one_error(moving, tmp_path):
    md = moving[1]
    bad = yaml.safe_load(yaml.safe_dump(md))
    bad["muscles"][0]["via"][0]["moving"]["y"]["coordinate"] = "nope"
    y = tmp_path / "bad.yaml"
    y.write_text(yaml.safe_dump(bad, sort_keys=False))
    with pytest.raises(ModelError) as e:
        build_model(str(y), side=md["side"])
    msg = str(e.value)
    assert "bad.yaml" in msg and "mov_base" in msg and "via[0].moving.y.coordinate" in msg and "nope" in msg
    assert "\n" not in msg
