"""Passive shoulder moments of the default arm (docs/validation.md, "Passive shoulder moments").

Every muscle at a = 0, no gravity, the case's left arm posed by its motor angles
(pilotsim/stages/passive.py). Checked against
- the arm's own gravity moment held horizontal (no external data): a person holds the arm raised,
  so the passive elastic elements must not dominate it. The transcribed latissimus dorsi L0 gave
  -41 N m about flexion at 90 deg against a 9-10 N m gravity moment (docs/recordings.md);
- the Seth et al. (2019) thoracoscapular model in OpenSim (optional: the opensim wheel and
  ../shared/reference/opensim/ThoracoscapularShoulderModel.osim), its girdle at its default pose
  and the humerus placed by the same thorax-fixed angles. The latissimus dorsi L0 keeps Seth's
  operating point IN THE REFERENCE POSTURE only (tools/transcribe_pennestri.py); the postures
  compared here are the raised ones, where the moments follow from the moment arms and L0, not
  from that mapping.

Tolerances and why:
- total moment about each shoulder angle within 10 N m of Seth's: the 4-body arm has no teres
  major or minor and no subscapularis, and Seth's scapula stays in its default abducted pose; the
  measured differences at the raised postures are up to 6.1 N m (abduction at 90 deg of flexion
  and 45 deg of internal rotation), and 4.5-10 N m with the arm hanging (Seth's stretched supraspinatus;
  not in GRID). 10 N m is about the arm's gravity moment held horizontal (7.6 N m), so a passive
  moment this far off changes what the arm can hold. The transcribed L0 was up to 49 N m off (38
  about flexion at 90 deg);
- elbow: the total passive elbow moment within the forearm and hand's gravity moment (2.5 N m)
  of arm26's (Holzbaur 2005 elbow muscles) at 0-130 deg, except KNOWN_ELBOW;
- each corresponding muscle (SETH_COUNTERPART) within 5 N m about flexion and abduction, except
  the known disagreements in KNOWN_MUSCLE, asserted to still disagree (so a fix shows up).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pilotsim.case.load import load_case
from pilotsim.model.muscle_law import f3
from pilotsim.stages.passive import SETH_COUNTERPART, grouped, pilotsim_passive

from helpers_osim import opensim_or_skip

ROOT = Path(__file__).resolve().parents[1]
SETH = ROOT.parent / "shared/reference/opensim/ThoracoscapularShoulderModel.osim"
ANG = ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion")
SHOULDER = ANG[:3]
#: (flexion, abduction, rotation, elbow) deg: the raised postures of the benchmark's grid
#: (rotations Seth's axial_rot range reaches; benchmarks/passive_moments.py)
GRID = [(f, 0, 0, 90) for f in (60, 90, 120, 140)] + [(0, a, 0, 90) for a in (60, 80)] + \
       [(90, 0, 20, 90), (90, 0, 45, 90), (45, 45, 0, 90)]
TOTAL_TOL_N_M = 10.0
MUSCLE_TOL_N_M = 5.0
#: infraspinatus about abduction with the arm raised and rotated internally: the straight line
#: passes below the abduction axis (moment arm -14 mm) where Seth's path, wrapped over the humeral
#: head, passes above it (+15 to +19 mm), and it is stretched further (l/L0 1.29): -4.1 N m against
#: Seth's +2.0 N m. A path defect (no wrap surface on the 4-body arm), not corrected here.
KNOWN_MUSCLE = {((90, 0, 45, 90), "Infraspinatus", "shoulder_abduction")}
#: l/L0 of the latissimus dorsi with the arm hanging under the transcribed L0 (0.11275 m; the
#: model file's source note of the muscle)
OLD_LD_X_REF = 1.153


@pytest.fixture(scope="module")
def case():
    return load_case("collective_left_p50")


@pytest.fixture(scope="module")
def ours(case):
    return {post: pilotsim_passive(case, dict(zip(ANG, post))) for post in GRID}


def _gravity_moment_horizontal(case) -> float:
    """|moment| of the arm's weight about the glenohumeral centre with the arm flexed 90 deg."""
    from pilotsim.stages.pose import pose

    r = pose(case, {"shoulder_flexion": 90.0})
    model = r.model
    gh = next(j for j in model.joints if j.name == "glenohumeral").position
    mass = {b.name: b.mass for b in model.bodies}
    g = np.array([0.0, 0.0, -9.81])
    M = sum(np.cross(p - gh, mass[n] * g) for n, p in zip(r.body_names, r.body_pos) if n in mass)
    return float(np.linalg.norm(M))


def test_passive_shoulder_moments_below_the_arms_gravity_moment(case, ours):
    mg = _gravity_moment_horizontal(case)
    assert 5.0 < mg < 20.0, f"gravity moment of the horizontal arm {mg:.1f} N m (a 4-kg arm: ~10)"
    worst = {post: max(abs(p.about(a)) for a in SHOULDER) for post, p in ours.items()}
    bad = {k: round(v, 1) for k, v in worst.items() if v >= mg}
    assert not bad, f"passive shoulder moments above the arm's gravity moment {mg:.1f} N m: {bad}"


def test_latissimus_passive_force_was_the_defect(ours):
    """Non-vacuity: with the transcribed L0 the latissimus alone exceeds the tolerance at 90 deg."""
    p = ours[(90, 0, 0, 90)]
    i = p.muscle_names.index("LatissimusDorsi")
    ref = pilotsim_passive(load_case("collective_left_p50"), {})
    x_old = p.x[i] * OLD_LD_X_REF / ref.x[i]
    from pilotsim.model.assembly import build_from_case

    F0 = build_from_case(load_case("collective_left_p50")).muscles[i].F0
    m_old = float(p.arms[i, p.angle_names.index("shoulder_flexion")] * F0 * f3(x_old))
    assert m_old < -TOTAL_TOL_N_M < p.about("shoulder_flexion")


@pytest.fixture(scope="module")
def seth():
    if not SETH.exists():
        pytest.skip("needs ../shared/reference/opensim/ThoracoscapularShoulderModel.osim")
    opensim_or_skip(reason="optional test extra: pip install opensim")
    from pilotsim.stages.passive import SethShoulder

    s = SethShoulder(SETH)
    return {post: s.passive(*post) for post in GRID}


def test_total_passive_moments_against_seth2019(ours, seth):
    diff = {(post, a): ours[post].about(a) - seth[post].about(a) for post in GRID for a in SHOULDER}
    bad = {k: round(v, 1) for k, v in diff.items() if abs(v) > TOTAL_TOL_N_M}
    assert not bad, f"pilotsim - Seth 2019 passive moments beyond {TOTAL_TOL_N_M} N m: {bad}"


def test_corresponding_muscles_against_seth2019(ours, seth):
    bad = {}
    for post in GRID:
        for pm, sm in SETH_COUNTERPART.items():
            for a in ("shoulder_flexion", "shoulder_abduction"):
                d = grouped(ours[post], (pm,), a) - grouped(seth[post], sm, a)
                if abs(d) > MUSCLE_TOL_N_M:
                    bad[(post, pm, a)] = round(d, 1)
    found = set(bad)
    assert found == KNOWN_MUSCLE, (f"per-muscle passive moment differences beyond {MUSCLE_TOL_N_M} N m: new "
                                   f"{ {k: bad[k] for k in found - KNOWN_MUSCLE} }; fixed (update KNOWN_MUSCLE): "
                                   f"{sorted(KNOWN_MUSCLE - found)}")


ARM26 = ROOT.parent / "shared/reference/opensim/arm26.osim"
ELBOW_DEG = (0, 20, 45, 90, 130)
#: elbow angles where the pilotsim total exceeds arm26's by more than the forearm's gravity moment:
#: the brachialis line (l/L0 1.21-1.31 in extension where arm26's BRA fibres are at 0.97-1.09)
#: and the one-line biceps give 4.5-4.9 N m more than arm26 at 20-45 deg. The brachialis' L0 is
#: the transcription's (rescaled for its ulnar insertion); not corrected (docs/validation.md).
KNOWN_ELBOW = {20, 45}


def _forearm_gravity_moment(case) -> float:
    """|moment| of the forearm and hand's weight about the humero-ulnar joint, elbow at 90 deg."""
    from pilotsim.stages.pose import pose

    r = pose(case, {})
    hu = next(j for j in r.model.joints if j.name == "humeroulnar").position
    mass = {b.name: b.mass for b in r.model.bodies if b.name != "humerus"}
    g = np.array([0.0, 0.0, -9.81])
    return float(np.linalg.norm(sum(np.cross(p - hu, mass[n] * g) for n, p in zip(r.body_names, r.body_pos)
                                    if n in mass)))


def test_elbow_passive_moments_against_arm26(case):
    if not ARM26.exists():
        pytest.skip("needs ../shared/reference/opensim/arm26.osim")
    opensim_or_skip(reason="optional test extra: pip install opensim")
    from pilotsim.stages.passive import Arm26Elbow

    tol = _forearm_gravity_moment(case)
    assert 1.5 < tol < 4.0, f"forearm gravity moment {tol:.2f} N m"
    a26 = Arm26Elbow(ARM26)
    diff = {e: pilotsim_passive(case, {"elbow_flexion": e}).about("elbow_flexion") - a26.passive(e).about("elbow_flexion")
            for e in ELBOW_DEG}
    found = {e for e, d in diff.items() if abs(d) > tol}
    assert found == KNOWN_ELBOW, (f"elbow passive moment pilotsim - arm26 beyond {tol:.2f} N m: "
                                  f"{ {e: round(d, 2) for e, d in diff.items()} }")


def test_both_models_use_the_same_angle_convention(ours, seth):
    """The thorax-fixed sequence placed on Seth's model means the pilotsim angles: the anterior and
    middle deltoids, whose lines are Seth's own path points (tools/transcribe_pennestri.py), have
    the same moment arms in both models to 3 mm or 20 % at every raised posture (a sign or axis
    mix-up of the posture mapping would flip or swap them)."""
    for post in GRID:
        p, o = ours[post], seth[post]
        for pm, sm, angle in (("DeltoidAnterior", "DeltoideusClavicle_A", "shoulder_flexion"),
                              ("DeltoidMiddle", "DeltoideusScapula_M", "shoulder_flexion"),
                              ("DeltoidMiddle", "DeltoideusScapula_M", "shoulder_abduction")):
            r_p = p.arms[p.muscle_names.index(pm), p.angle_names.index(angle)]
            r_o = o.arms[o.muscle_names.index(sm), o.angle_names.index(angle)]
            assert abs(r_p - r_o) <= max(3e-3, 0.2 * abs(r_o)), \
                f"{post} {pm} about {angle}: pilotsim {1e3 * r_p:+.1f} mm, Seth 2019 {1e3 * r_o:+.1f} mm"
