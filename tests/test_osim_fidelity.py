"""Import fidelity against OpenSim 4.6 on arm26 (issue 15.4) and wrapped-path derivatives.

Needs ../shared/reference/opensim/arm26.osim (skips without it); the OpenSim comparison also
needs the ``opensim`` wheel (optional extra; skips without it). Targets (issue 15): musculotendon
length within 1 mm and moment arm within 2 mm where OpenSim's computeMomentArm equals -dl/dq of
its own length, no sign flips. Every arm26 wrap surface (cylinders and the humeral-head
ellipsoids) is modelled; TRIlong at shoulder elevation 1.5 rad, where its path wraps over an
ellipsoid and a cylinder at once and OpenSim's (planar, not geodesic) ellipsoid arc is 45 % longer
than its chord, is held to 5 mm there (measured 3.6 mm; table: docs/osim_import.md)."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
import yaml

from pilotsim.backend.exudyn_backend import ExudynSystem
from pilotsim.model.assembly import build_model
from pilotsim.stages.osim_fidelity import opensim_table, pilotsim_table, revolute_chain_q
from pilotsim.model.osim_import import import_osim

from helpers_osim import (ARM26, SETH, check_muscle_stiffness, check_path_derivatives, imported_model,
                          opensim_or_skip, without_wraps)

if not ARM26.exists():
    pytest.skip("../shared/reference/opensim is absent", allow_module_level=True)
COORDS = ["r_shoulder_elev", "r_elbow_flex"]
#: arm26 coordinate ranges: shoulder -90..180 deg, elbow 0..130 deg (the .osim file)
GRID = [dict(zip(COORDS, v)) for v in itertools.product([-0.5, 0.0, 0.5, 1.0, 1.5], [0.05, 0.5, 1.0, 1.5, 2.0, 2.25])]
#: (muscle, shoulder elevation [rad]) where the length target is relaxed to 5 mm (see the docstring)
RELAXED = {("TRIlong", 1.5)}


@pytest.fixture(scope="module")
def arm26(tmp_path_factory):
    return imported_model(ARM26, tmp_path_factory.mktemp("arm26"))


def test_import_keeps_via_points_and_cylinders_and_reports_the_rest(arm26):
    model, d, rep = arm26
    mus = {m["name"]: m for m in d["muscles"]}
    assert [(w["name"], w["kind"]) for w in mus["TRIlong"]["wrap"]] == [
        ("TRI", "cylinder"), ("TRIlonghh", "ellipsoid"), ("TRIlongglen", "cylinder")]
    assert mus["BIClong"]["wrap"][0]["radii_m"] == [0.025, 0.02, 0.02]          # arm26.osim BIClonghh
    assert mus["TRIlong"]["wrap"][2]["length_m"] == 0.03 and mus["TRIlong"]["wrap"][1]["quadrant"] == "+z"
    assert any(len(m.path) > 2 for m in model.muscles)
    txt = "\n".join(rep.lines())
    assert "ignored" not in txt and "geodesic" in txt


def test_wrapped_moment_arms_and_stiffness_are_consistent(arm26):
    """Wrapped paths: moment arm -dl/dtheta equals the force Exudyn applies per unit tension
    (N^T b), and the analytic muscle stiffness equals central differences of the forces."""
    model = arm26[0]
    s = ExudynSystem(model, inceptor=False, gravity=False)
    names = [m.name for m in model.muscles]
    i = names.index("TRIlat")
    q = revolute_chain_q(s, model, {"r_shoulder_elev": 0.3, "r_elbow_flex": 2.0})   # TRI cylinder wraps here
    pk, _ = s._geo_arrays()
    assert i in pk.wrapped
    l, _, B, bv = s.muscle_kinematics(q, jacobian=True)
    N = check_path_derivatives(s, q, bv=bv, B=B)
    # the arc is in the path: longer than the straight via-point path
    straight = ExudynSystem(without_wraps(model), inceptor=False, gravity=False)
    assert l[i] > straight.muscle_lengths(q)[i] + 5e-4
    check_muscle_stiffness(s, q, N, np.full(len(names), 0.3))


def test_lengths_and_moment_arms_match_opensim(arm26):
    opensim_or_skip()
    model = arm26[0]
    names = [m.name for m in model.muscles]
    Lp, Rp, _ = pilotsim_table(model, COORDS, GRID, {c: 0.0 for c in COORDS})
    Lo, Ro, Rfd, _ = opensim_table(ARM26, names, COORDS, GRID)
    valid = np.abs(Ro - Rfd) < 1e-4                      # OpenSim's moment arm = -dl/dq of its length
    assert valid.mean() > 0.9
    sh = np.array([g["r_shoulder_elev"] for g in GRID])
    for j, n in enumerate(names):
        relaxed = np.isin(sh, [s for m, s in RELAXED if m == n])
        err = np.abs(Lp[:, j] - Lo[:, j])
        assert err[~relaxed].max() < 1e-3, n
        assert err.max() < 5e-3, n
        v = valid[:, j]
        assert np.abs(Rp[:, j][v] - Ro[:, j][v]).max() < 2e-3, n
        big = np.abs(Ro[:, j]) > 1e-3
        assert np.all(np.sign(Rp[:, j][big & v]) == np.sign(Ro[:, j][big & v])), n
        # and against OpenSim's -dl/dq where OpenSim's own moment arm disagrees with it: no sign flip
        bigfd = np.abs(Rfd[:, j]) > 1e-3
        assert np.all(np.sign(Rp[:, j][bigfd]) == np.sign(Rfd[:, j][bigfd])), n


SETH_COORDS = ["plane_elv", "shoulder_elv", "axial_rot"]
#: 12 poses inside the .osim's ranges (plane_elv -1.5..3.14, shoulder_elv -0.78..2.53, axial_rot -1.57..1.57)
SETH_GRID = [dict(zip(SETH_COORDS, v)) for v in itertools.product([0.0, 0.8], [0.3, 0.9, 1.5], [0.3, 1.0])]
#: muscles outside the targets, and why (docs/osim_import.md): paths over a one-sided cylinder and an ellipsoid
#: where OpenSim's answer depends on the order of the two wraps (Infraspinatus_*: each surface alone agrees to
#: 0.01 mm; swapping them moves OpenSim by 12.4 mm). LatissimusDorsi_* (moving path points) were exceptions until
#: the moving points followed shoulder_elv (test_seth2019_latissimus_moving_points_match_opensim)
SETH_EXCEPTIONS = {"Infraspinatus_I", "Infraspinatus_S"}


def _seth_tables(folder, edit=None):
    """Seth 2019 imported (its model-file dict changed by ``edit`` first, if given) and built
    without gravity; pilotsim's and OpenSim's musculotendon lengths and moment arms over
    SETH_GRID: (model, names, OpenSim model reader, model origin, Lp, Rp, Lo, Ro, Rfd)."""
    from pilotsim.model.osim_import import OsimModel
    from pilotsim.stages.osim_fidelity import pilotsim_table_osim

    om = OsimModel(SETH)
    d, _ = import_osim(SETH)
    if edit is not None:
        edit(d)
    f = folder / "seth.yaml"
    f.write_text(yaml.safe_dump(d, sort_keys=False))
    model = build_model(str(f), side=d["side"], gravity=(0.0, 0.0, 0.0))
    names = [m.name for m in model.muscles]
    poses = om.forward_kinematics(om.coordinates())
    oj = next(j for j in om.joints if j.parent.body == "ground")
    origin = om.frame_pose(poses, oj.child).p
    Lp, Rp, _ = pilotsim_table_osim(model, om, origin, SETH_COORDS, SETH_GRID)
    Lo, Ro, Rfd, _ = opensim_table(SETH, names, SETH_COORDS, SETH_GRID)
    return model, names, om, origin, Lp, Rp, Lo, Ro, Rfd


@pytest.mark.skipif(not SETH.exists(), reason="../shared/reference/opensim/ThoracoscapularShoulderModel.osim is absent")
def test_seth2019_latissimus_moving_points_match_opensim(tmp_path):
    """LatissimusDorsi_S/M/I of Seth 2019: two MovingPathPoints each on the thorax that follow
    shoulder_elv (GlenoHumeral, scapula -> humerus; recovered from the bodies' rotations) and the
    thoracic ellipsoid. Lengths within 1 mm (frozen at the import pose: up to 4.2 mm), moment
    arms within 2 mm of OpenSim's -dl/dq (OpenSim's computeMomentArm differs from its own -dl/dq
    about shoulder_elv by up to 3.6 mm for these muscles: compared where they agree)."""
    opensim_or_skip()
    from pilotsim.stages.osim_fidelity import pilotsim_table_osim

    def latissimus(d):
        d["muscles"] = [m for m in d["muscles"] if m["name"].startswith("LatissimusDorsi")]
        assert len(d["muscles"]) == 3 and [c["name"] for c in d["coordinates"]] == ["GlenoHumeral"]
        assert all("moving" in v for m in d["muscles"] for v in m["via"][2:4])

    model, names, om, origin, Lp, Rp, Lo, Ro, Rfd = _seth_tables(tmp_path, latissimus)
    assert np.abs(Lp - Lo).max() < 1e-3
    assert np.abs(Rp - Rfd).max() < 2e-3
    v = np.abs(Ro - Rfd) < 1e-4
    assert np.abs(Rp[v] - Ro[v]).max() < 2e-3
    big = np.abs(Rfd) > 1e-3
    assert np.all(np.sign(Rp[big]) == np.sign(Rfd[big]))
    # frozen at the pose (the import before), the same muscles miss by millimetres: the test can fail
    frozen = type(model)(**{**model.__dict__, "muscles": [type(m)(**{**m.__dict__, "moving": {}}) for m in model.muscles]})
    Lf, _, _ = pilotsim_table_osim(frozen, om, origin, SETH_COORDS, SETH_GRID[:6])
    assert np.abs(Lf - Lo[:6]).max() > 2e-3


@pytest.mark.slow
@pytest.mark.skipif(not SETH.exists(), reason="../shared/reference/opensim/ThoracoscapularShoulderModel.osim is absent")
def test_seth2019_lengths_and_moment_arms_match_opensim(tmp_path):
    """Seth 2019 thoracoscapular model (33 muscles, 37 wrap uses over cylinders, spheres and
    ellipsoids): poses from OpenSim's forward kinematics (also through the joints the import
    approximates), 12 poses x 3 shoulder coordinates. ~2 min on the 2-core machine."""
    opensim_or_skip()
    model, names, om, origin, Lp, Rp, Lo, Ro, Rfd = _seth_tables(tmp_path)
    valid = np.abs(Ro - Rfd) < 1e-4
    for j, n in enumerate(names):
        if n in SETH_EXCEPTIONS:
            continue
        assert np.abs(Lp[:, j] - Lo[:, j]).max() < 1e-3, n
        v = valid[:, j]
        assert np.abs(Rp[:, j][v] - Ro[:, j][v]).max() < 2e-3, n
        big = np.abs(Ro[:, j]) > 1e-3
        assert np.all(np.sign(Rp[:, j][big & v]) == np.sign(Ro[:, j][big & v])), n
    # the exceptions are what the docs say: within 10 mm, and wrong where they are said to be
    for n in SETH_EXCEPTIONS:
        j = names.index(n)
        assert np.abs(Lp[:, j] - Lo[:, j]).max() < 1e-2, n
    assert max(np.abs(Lp[:, names.index(n)] - Lo[:, names.index(n)]).max() for n in SETH_EXCEPTIONS) > 1e-3
