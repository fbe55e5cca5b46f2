"""Marker-driven IK (issue 17): known answers.

Markers are generated from known motions of the model itself and fed back:
(1) the inverse chain's postures along a collective path (``run_inverse``, default case, left
arm); (2) a large shoulder motion: one such posture rotated rigidly about the glenohumeral centre
(every joint constraint stays satisfied, so it is an exact posture of the arm), which sweeps the
three shoulder angles by tens of degrees. Without noise the observable angles (shoulder 3, elbow
flexion, pronation) come back to the bias of the regularisation and the residuals are ~0; with
1 mm noise per coordinate the residuals are ~1 mm and the angles scatter by the noise's effect.
The wrist is not observable with the model's four markers (none on the hand): it is not checked
against the truth (the prior puts it where the ergonomy wants it). A C3D written with ezc3d runs
through ``read_recording`` and ``pilotsim track``."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from pilotsim.errors import CaseError
from pilotsim.stages import markers as mk

from helpers_recordings import rotated_posture, shoulder_centre, write_c3d

ezc3d = pytest.importorskip("ezc3d")

OBSERVABLE = ["shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion", "pronation"]


@pytest.fixture(scope="module")
def truth():
    """Model, the collective-path motion (10 frames/s, 2 s) and its marker positions."""
    from pilotsim.case.load import load_case
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.inverse import _free_arm, lever_path_angles, run_inverse

    case = load_case("collective_left_p50")
    model = model_at(case, None)
    t = np.arange(20) / 10.0
    pct = 50 - 40 * np.cos(2 * np.pi * t / 2.0)
    res = run_inverse(case, model, np.array([lever_path_angles(model, p) for p in pct]), t)
    s = _free_arm(model)
    table = {n: model.markers[n] for n in model.markers}
    X = np.array([mk.marker_positions(s, q, table) for q in res.q])
    return {"case": case, "model": model, "system": s, "t": t, "q": res.q, "theta": res.theta, "X": X,
            "names": list(table)}


def _rotated_about_shoulder(s, model, q, R):
    """Coordinates of posture q with the whole arm rotated by R about the glenohumeral centre."""
    return rotated_posture(s, shoulder_centre(model), q, R)


def _angle_index(model, names):
    return [model.angle_names.index(n) for n in names]


def _ik(truth, X, **kw):
    return mk.marker_ik(truth["model"], truth["t"][:len(X)], X, {n: n for n in truth["names"]}, **kw)


def test_collective_path_without_and_with_noise(truth):
    model, th = truth["model"], truth["theta"]
    obs = _angle_index(model, OBSERVABLE)
    ik = _ik(truth, truth["X"])
    err = np.degrees(np.abs(ik.theta - th))[:, obs]
    # noise-free: only the regularisation's bias (documented weight 1e-5 m^2)
    assert err.max() < 0.1, err.max(axis=0)
    assert ik.rms_mm.max() < 0.05 and ik.constraint_residual.max() < 1e-10
    assert ik.rms_mm[truth["names"].index("acromion")] < 1e-9          # a base marker: exact
    # 1 mm noise per coordinate
    rng = np.random.default_rng(7)
    ikn = _ik(truth, truth["X"] + 1e-3 * rng.standard_normal(truth["X"].shape))
    rms = np.degrees(np.sqrt(((ikn.theta - th) ** 2).mean(axis=0)))
    r = dict(zip(model.angle_names, rms))
    for n in ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion"):
        assert r[n] < 0.5, r
    assert r["pronation"] < 3.0, r        # lateral_wrist is ~3 cm off the pronation axis
    # residual of a 1 mm-per-axis noise: sqrt(3) mm for the fixed acromion, less for markers the fit follows
    assert 0.6 < ikn.rms_mm.min() and ikn.rms_mm.max() < 2.2, ikn.rms_mm
    # the ergonomy weight: a 10x larger weight biases the noise-free fit more (prior pulls)
    ik10 = _ik(truth, truth["X"], ergonomy_weight_m2=10 * mk.ERGONOMY_WEIGHT_M2)
    err10 = np.degrees(np.abs(ik10.theta - th))[:, obs]
    assert err10.max() > 3 * err.max()


def test_large_shoulder_motion(truth):
    """A rigid rotation of the arm about the shoulder: +-35 deg about two axes over 15 frames."""
    s, model = truth["system"], truth["model"]
    q0 = truth["q"][10]
    n = 15
    u = np.linspace(0, 1, n)
    rv = np.column_stack([0.6 * np.sin(np.pi * u), 0.3 * np.sin(2 * np.pi * u), -0.4 * u])
    Q = np.array([_rotated_about_shoulder(s, model, q0, Rotation.from_rotvec(v).as_matrix()) for v in rv])
    from pilotsim.stages.inverse import joint_angles

    assert np.abs(s.phi(Q[7])).max() < 1e-12        # still a posture of the arm
    TH = np.array([joint_angles(s, q) for q in Q])
    obs = _angle_index(model, OBSERVABLE)
    assert np.degrees(np.ptp(TH[:, obs[:3]], axis=0)).min() > 15      # the shoulder really moves
    table = {k: model.markers[k] for k in truth["names"]}
    X = np.array([mk.marker_positions(s, q, table) for q in Q])
    t = np.arange(n) / 10.0
    ik = mk.marker_ik(model, t, X, {k: k for k in truth["names"]})
    err = np.degrees(np.abs(ik.theta - TH))[:, obs]
    assert err.max() < 0.1, err.max(axis=0)
    assert ik.rms_mm.max() < 0.05
    rng = np.random.default_rng(3)
    ikn = mk.marker_ik(model, t, X + 1e-3 * rng.standard_normal(X.shape), {k: k for k in truth["names"]})
    rms = np.degrees(np.sqrt(((ikn.theta - TH)[:, obs] ** 2).mean(axis=0)))
    assert rms[:4].max() < 0.6 and rms[4] < 3.0, rms


def test_extra_marker_makes_the_wrist_observable(truth):
    """A caller-defined marker on the hand (body + point) fixes the wrist angles the four model
    markers cannot see."""
    model = truth["model"]
    # the hand's grip point and a point 3 cm off it (reference posture, model frame)
    s = truth["system"]
    g = model.grip_point
    extra = {"hand_a": ("hand", g), "hand_b": ("hand", g + np.array([0.0, 0.0, 0.03]))}
    table = {**{k: model.markers[k] for k in truth["names"]}, **extra}
    X = np.array([mk.marker_positions(s, q, table) for q in truth["q"][:8]])
    ik = mk.marker_ik(model, truth["t"][:8], X, {k: k for k in table}, extra_markers=extra)
    err = np.degrees(np.abs(ik.theta - truth["theta"][:8]))
    # markers 7 cm from the wrist: the prior's bias at the default weight is a few tenths of a
    # degree; it shrinks with the weight
    assert err.max() < 0.6, err.max(axis=0)
    ik_small = mk.marker_ik(model, truth["t"][:8], X, {k: k for k in table}, extra_markers=extra,
                            ergonomy_weight_m2=1e-8)
    assert np.degrees(np.abs(ik_small.theta - truth["theta"][:8])).max() < 0.05 * err.max() + 1e-3
    ik4 = _ik(truth, truth["X"][:8])
    wr = _angle_index(model, ["wrist_flexion", "wrist_deviation"])
    assert np.degrees(np.abs(ik4.theta - truth["theta"][:8])[:, wr]).max() > 1.0   # unseen without them
    with pytest.raises(CaseError, match="unknown model marker 'nope'"):
        mk.marker_ik(model, truth["t"][:2], X[:2, :1], {"acromion": "nope"})
    with pytest.raises(CaseError, match="unknown body 'femur'"):
        mk.marker_ik(model, truth["t"][:2], X[:2, :1], {"a": "a"}, extra_markers={"a": ("femur", g)})


def _cli(*args):
    from pilotsim.cli import main
    return CliRunner().invoke(main, list(args))


def test_c3d_round_trip_and_track_command(truth, tmp_path):
    import yaml

    from pilotsim.io.hdf5 import read_stage
    from pilotsim.io.recording import read_recording

    rec_names = ["Sub:ACRO", "Sub:EPIC_lat", "Sub:ULNA_st", "Sub:RAD_st"]
    X = truth["X"]
    rng = np.random.default_rng(11)
    Xn = X + 1e-3 * rng.standard_normal(X.shape)
    write_c3d(tmp_path / "arm.c3d", Xn, rec_names, 10.0)
    rec = read_recording(tmp_path / "arm.c3d")
    assert rec.marker_names == rec_names
    np.testing.assert_allclose(rec.markers, Xn, atol=1e-6)
    raw = yaml.safe_load((Path(__file__).resolve().parents[1] / "cases" / "collective_left_p50.yaml").read_text())
    raw["recording"] = {"file": "arm.c3d",
                        "markers": dict(zip([n.split(":")[1] for n in rec_names], truth["names"]))}
    case_file = tmp_path / "track.yaml"
    case_file.write_text(yaml.safe_dump(raw, sort_keys=False))
    out = tmp_path / "ik.h5"
    r = _cli("track", str(case_file), "--out", str(out), "--plot", str(tmp_path / "ik.png"))
    assert r.exit_code == 0, r.output
    assert "EPIC_lat" in r.output and "shoulder_flexion" in r.output and (tmp_path / "ik.png").exists()
    d = read_stage(out, "marker_ik")
    th = np.asarray(d["theta"])
    obs = _angle_index(truth["model"], OBSERVABLE)
    rms = np.degrees(np.sqrt(((th - truth["theta"]) ** 2).mean(axis=0)))[obs]
    assert rms[:4].max() < 0.5 and rms[4] < 3.0, rms
    assert 0.6 < 1e3 * np.asarray(d["rms_residual"]).min() and 1e3 * np.asarray(d["rms_residual"]).max() < 2.2
    # bad input: one line naming the file and the item, exit 2, nothing written
    out2 = tmp_path / "bad.h5"
    r = _cli("track", str(case_file), "--set", "recording.markers={ACRO: acromion, WRIST: lateral_wrist}",
             "--out", str(out2))
    assert r.exit_code == 2 and "arm.c3d" in r.output and "WRIST" in r.output, r.output
    err = [ln for ln in r.output.splitlines() if ln.strip() and not ln.startswith("using ")]  # info lines
    assert not out2.exists() and len(err) == 1
    r = _cli("track", str(case_file), "--set", "recording.markers={ACRO: shoulder_tip}", "--out", str(out2))
    assert r.exit_code == 2 and "track.yaml" in r.output and "shoulder_tip" in r.output, r.output
    err = [ln for ln in r.output.splitlines() if ln.strip() and not ln.startswith("using ")]  # info lines
    assert not out2.exists() and len(err) == 1
