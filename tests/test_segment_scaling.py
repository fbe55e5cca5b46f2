"""Issue 17: per-segment scaling of the 4-body arm from marker distances
(pilotsim.model.segment_scaling, recording.scaling.mode: per_segment).

Identities: factors 1 give the model back; one factor k on every segment and across
(transverse k) gives the uniform stature-scaled model's arm bodies (CoM, inertia, the laws of the
muscles with all points on the arm). Known answer: a recording made by the test from the model
with its segments scaled by different known factors (static reference posture for 0.2 s, then a
rigid rotation about the shoulder), written to a C3D with ezc3d: the fit gives the factors back
(1e-6 relative: the C3D stores float32 millimetres) and smaller marker residuals than the uniform
factor. The shared real trial is run when present (skip otherwise, slow)."""
from __future__ import annotations

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from pilotsim.errors import CaseError
from pilotsim.model.segment_scaling import scale_segments

from helpers_recordings import HAND, MARKERS, ROOT, SHARED_TRIAL, case_raw, rotated_posture, shoulder_centre, write_c3d

ezc3d = pytest.importorskip("ezc3d")
PAIRS = [{"recorded": ["ACRO", "EPIC"], "model": ["acromion", "lateral_elbow"]},
         {"recorded": ["EPIC", "STYLr"], "model": ["lateral_elbow", "lateral_wrist"]},
         {"recorded": ["EPIC", "STYLu"], "model": ["lateral_elbow", "medial_wrist"]},
         {"recorded": ["STYLr", "HAND1"], "model": ["lateral_wrist", "hand_grip"]}]
TRUE = {"upper_arm": 1.12, "forearm": 0.93, "hand": 1.06}


def _model():
    from pilotsim.case.load import load_case
    from pilotsim.stages.equilibrium import model_at

    case = load_case("collective_left_p50")
    return case, model_at(case, None)


def test_identity_and_uniform_limit():
    case, m = _model()
    m1 = scale_segments(m, {"upper_arm": 1.0, "forearm": 1.0, "hand": 1.0})
    for a, b in zip(m.bodies, m1.bodies):
        assert np.array_equal(a.com, b.com) and np.allclose(a.inertia, b.inertia, atol=1e-18)
    assert m1.inceptor is None                       # the free arm
    k = 1.1
    m2 = scale_segments(m, dict.fromkeys(("upper_arm", "forearm", "hand"), k), transverse=k)
    pilot = case.spec.pilot.model_copy(update={"stature_m": k * (case.spec.pilot.stature_m or 1.741)})
    cs = type(case)(spec=case.spec.model_copy(update={"pilot": pilot}), path=case.path,
                    resolved_text=case.resolved_text)
    from pilotsim.stages.equilibrium import model_at

    m3 = model_at(cs, None)
    o2 = shoulder_centre(m2)
    o3 = shoulder_centre(m3)
    for a, b in zip(m2.bodies, m3.bodies):
        assert np.abs((a.com - o2) - (b.com - o3)).max() < 1e-12
        assert np.abs(a.inertia - b.inertia).max() < 1e-12 * np.abs(b.inertia).max()
        assert a.mass == b.mass
    arm = [(a, b) for a, b in zip(m2.muscles, m3.muscles) if all(bb != "base" for bb, _ in a.path)]
    assert arm and max(abs(a.L0 - b.L0) for a, b in arm) < 1e-12
    # unequal factors: the joints stay closed in the reference posture, lengths as asked
    m4 = scale_segments(m, TRUE)
    from pilotsim.stages.inverse import _free_arm

    s = _free_arm(m4)
    assert np.abs(s.phi(np.zeros(s.n))).max() < 1e-12
    s.close_solver()
    hum0, hum4 = m.body("humerus").points, m4.body("humerus").points
    assert np.linalg.norm(hum4["elbow"] - hum4["gh"]) == pytest.approx(
        TRUE["upper_arm"] * np.linalg.norm(hum0["elbow"] - hum0["gh"]), rel=1e-12)
    rad0, rad4 = m.body("radius").points, m4.body("radius").points
    assert np.linalg.norm(rad4["wrist"] - hum4["elbow"]) == pytest.approx(
        TRUE["forearm"] * np.linalg.norm(rad0["wrist"] - hum0["elbow"]), rel=1e-12)
    assert [b.mass for b in m4.bodies] == [b.mass for b in m.bodies]


def test_per_segment_factors_from_a_model_recording(tmp_path):
    from pilotsim.case.load import load_case
    from pilotsim.stages.inverse import _free_arm
    from pilotsim.stages.markers import case_extra_markers, marker_positions, resolve_markers, track_markers

    _, m = _model()
    truth = scale_segments(m, TRUE)
    raw = case_raw(file="seg.c3d", markers=MARKERS, extra_markers=HAND)
    (tmp_path / "probe.yaml").write_text(yaml.safe_dump(raw))
    probe = load_case(str(tmp_path / "probe.yaml"))
    s = _free_arm(truth)
    table = resolve_markers(truth, list(MARKERS.values()), case_extra_markers(probe, truth))
    o = shoulder_centre(truth)
    rate = 10.0
    t = np.arange(16) / rate
    ang = np.where(t < 0.25, 0.0, 0.5 * np.sin(np.pi * (t - 0.2) / 1.3))     # static 0-0.2 s, then moving
    axis = np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])
    Q = [rotated_posture(s, o, np.zeros(s.n), Rotation.from_rotvec(a * axis).as_matrix()) for a in ang]
    X = np.array([marker_positions(s, q, table) for q in Q])
    s.close_solver()
    write_c3d(tmp_path / "seg.c3d", X, list(MARKERS), rate)

    def track(mode):
        r = yaml.safe_load(yaml.safe_dump(raw))
        r["recording"]["scaling"] = {"segments": PAIRS, "mode": mode, "window_s": [0.0, 0.2]}
        (tmp_path / f"{mode}.yaml").write_text(yaml.safe_dump(r))
        return track_markers(load_case(str(tmp_path / f"{mode}.yaml")))

    ik = track("per_segment")
    sc = ik.info["scaling"]
    for seg, k in TRUE.items():
        assert sc.factors[seg] == pytest.approx(k, rel=1e-6), seg
        assert sc.observed[seg]
    assert np.abs(sc.d_scaled - [p[4] for p in sc.pairs]).max() < 1e-6
    ik_u = track("uniform")
    # the uniform factor cannot fit three lengths: larger residuals (measured: docs/recordings.md)
    assert ik.rms_mm.max() < 1.0
    assert ik_u.rms_mm.max() > 3.0 * ik.rms_mm.max() and ik_u.rms_mm.max() > 3.0
    # the tracked (per-segment) model is the one the chain gets
    assert ik.info["model"].body("humerus").points["elbow"][2] == pytest.approx(
        truth.body("humerus").points["elbow"][2], abs=1e-6)


def test_pairs_that_do_not_separate_the_segments(tmp_path):
    """Two pairs that both span the forearm and the hand only: the hand is not separable from the
    forearm when no pair bounds the hand alone -> CaseError naming the segments."""
    from types import SimpleNamespace

    from pilotsim.stages.registration import segment_scale

    _, m = _model()
    spec = SimpleNamespace(segments=[SimpleNamespace(recorded=["A", "B"], model=["lateral_elbow", "grip"])],
                           window_s=None)
    table = {**m.markers, "grip": ("hand", m.grip_point)}

    class Rec:
        path = "r.c3d"
        marker_times = np.array([0.0, 0.1])

        def marker(self, n):
            return np.array([[0.0, 0.0, 0.0]] * 2) if n == "A" else np.array([[0.0, 0.0, 0.3]] * 2)

    with pytest.raises(CaseError, match="do not determine the factors of forearm, hand"):
        segment_scale(spec, m, Rec(), 1.741, markers=table, where="c.yaml: recording.scaling")


@pytest.mark.slow
def test_the_real_trial_per_segment(tmp_path):
    """The shared trial with an upper-arm pair added and the static window before the task
    (0-0.3 s): plausible per-segment factors that reproduce the pair distances better than the
    uniform factor; the IK runs (every 10th frame). The marker residuals are NOT lower than under
    the uniform factor on this trial (docs/recordings.md: the model's fixed shoulder girdle)."""
    if not SHARED_TRIAL.is_file():
        pytest.skip(f"{SHARED_TRIAL} not present")
    from pilotsim.case.load import load_case
    from pilotsim.stages.markers import track_markers

    raw = yaml.safe_load((ROOT / "tools" / "pyomeca_trial_case.yaml").read_text())
    raw["recording"]["file"] = str(SHARED_TRIAL)
    raw["recording"]["scaling"]["segments"].insert(
        0, {"recorded": ["ACRO_tip", "EPICl"], "model": ["acromion", "lateral_elbow"]})
    raw["recording"]["scaling"].update({"mode": "per_segment", "window_s": [0.0, 0.3]})
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(raw))
    ik = track_markers(load_case(str(tmp_path / "c.yaml")), every=10)
    sc = ik.info["scaling"]
    assert 0.8 < sc.factors["upper_arm"] < 1.5 and 0.8 < sc.factors["forearm"] < 1.5
    assert not sc.observed["hand"] and sc.factors["hand"] == pytest.approx(sc.uniform.k)
    dr = np.array([p[4] for p in sc.pairs])
    assert np.abs(sc.d_scaled - dr).max() < 0.005                       # 1.7 mm measured
    assert np.sum((sc.d_scaled - dr) ** 2) < np.sum((sc.d_uniform - dr) ** 2)
    assert np.isfinite(ik.rms_mm).all() and ik.rms_mm.max() < 100.0
