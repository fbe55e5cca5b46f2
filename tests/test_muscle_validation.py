"""Physiological validation of the default arm (issue 14; docs/validation.md).

Independent data the muscle parameters were NOT fitted to: published maximal isometric joint
moments (pilotsim/data/strength/upper_limb_isometric_norms.csv, with citations), the anatomical
function of every muscle (the ``function`` table of the model file, from anatomy), elbow moment
arms of OpenSim's arm26 model (Holzbaur 2005 geometry with wrapping; optional: needs the
``opensim`` wheel and ../shared/reference), the force-length operating range, and holding the
inceptors without reserve torques.

Tolerances and why:
- strength: model / published mean within [0.5, 2.0]. The norms are means of 10-26 subjects with
  coefficients of variation of 16-42 %, measured in postures that differ from the model's; the
  band rejects the factor 4-10 error of the first transcription without claiming that a
  straight-line model matches a population to better than its geometry allows;
- OpenSim moment arms: model / OpenSim within [0.5, 2.5] at 20-120 deg of elbow flexion and the
  same sign: straight lines without the triceps' wrapping cylinder are not expected to match the
  curves' shapes; the band catches gross path errors (the first transcription's CubitalisAnterior
  had a 117 mm elbow moment arm).
Known disagreements are listed with their reasons and asserted to STILL disagree (strict xfail /
exact sets), so a fix shows up as a test to update, not as silent drift.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from pilotsim.case.load import load_case
from pilotsim.model.assembly import build_model, load_model_file
from pilotsim.stages.validation import (PLATEAU_MAX_X, free_arm_at_elbow, max_isometric_moments,
                                       reference_posture_checks, sign_violations, specific_tension_warnings)
from pilotsim.stages.inverse import _free_arm, moment_arms, operating_point

from helpers_osim import opensim_or_skip

ROOT = Path(__file__).resolve().parents[1]
ARM = "upper_limb_pennestri2007"
NORMS = ROOT / "pilotsim/data/strength/upper_limb_isometric_norms.csv"
SHARED = ROOT.parent / "shared/reference"
STRENGTH_BAND = (0.5, 2.0)
ARM_BAND = (0.5, 2.5)

#: wrist flexion/extension: the straight lines run from the epicondyles to hand points 5 mm distal
#: to the wrist centre, so the tendons pass 5-8 mm from it instead of the 15-20 mm the carpal
#: tunnel and the extensor retinaculum keep (needs via points: issue 15). Measured ratio 0.2-0.4.
KNOWN_WEAK = {("wrist_flexion", "wrist flexion"), ("wrist_flexion", "wrist extension")}

#: sign disagreements that remain, per posture, with their reasons:
#: Anconeus: the transcribed line passes 1-2.5 mm anterior to the elbow axis (no verified point);
#: PronatorTeres at the elbow: with its origin moved to the common flexor origin (Gonzalez 1997
#:   level) the straight line passes within 5 mm of the axis (a weak flexor in anatomy);
#: SupinatorBrevis: in full supination (the reference posture) the straight line cannot wrap
#:   around the radius and pronates; DeltoidAnterior rotation and BicepsBrachii1 shoulder flexion:
#:   below the 1 mm threshold (lines through the joint centre).
KNOWN_SIGN = {
    "reference": {"Anconeus at elbow_flexion", "SupinatorBrevis at pronation", "PronatorTeres at elbow_flexion",
                  "DeltoidAnterior at shoulder_rotation"},
    10: {"PronatorTeres at elbow_flexion", "DeltoidAnterior at shoulder_rotation"},
    50: {"SupinatorBrevis at pronation", "PronatorTeres at elbow_flexion", "DeltoidAnterior at shoulder_rotation"},
    90: {"BicepsBrachii1 at shoulder_flexion", "Anconeus at elbow_flexion", "SupinatorBrevis at pronation",
         "PronatorTeres at elbow_flexion", "DeltoidAnterior at shoulder_rotation"},
}

#: beyond the plateau, with reasons: ExtensorDigitorum keeps the source's l/L0 (1.27-1.30 in every
#: posture; the transcribed L0 0.225 m is shorter than the line to its hand point and no source
#: gives an L0 for this path); PronatorTeres in the reference posture's full supination.
KNOWN_STRETCHED = {"reference": {"ExtensorDigitorum", "PronatorTeres"}, 10: {"ExtensorDigitorum"},
                   50: {"ExtensorDigitorum"}, 90: {"ExtensorDigitorum"}}


def _norms():
    rows = list(csv.DictReader(line for line in NORMS.open() if not line.startswith("#")))
    assert rows, "no norms"
    return rows


@pytest.fixture(scope="module")
def spec():
    return load_model_file(ARM)[0]


@pytest.fixture(scope="module")
def functions(spec):
    return {m.name: dict(m.function) for m in spec.muscles}


@pytest.fixture(scope="module")
def postures():
    """(model, lengths, moment arms) of the left arm in its reference posture and at the default
    case's 10/50/90 % operating points."""
    model = build_model(ARM, side="left")
    ref = reference_posture_checks(model, load_model_file(ARM)[0].muscles)
    out = {"reference": (model, ref["lengths"], ref["arms"])}
    case = load_case("collective_left_p50")
    for pct in (10, 50, 90):
        op = operating_point(case, pct)
        s = _free_arm(op.model)
        q = op.info["inverse"].q[0]
        out[pct] = (op.model, s.muscle_lengths(q), moment_arms(s, q))
    return out


def _strength_params():
    out = []
    for row in _norms():
        key = (row["angle"], row["direction"])
        marks = [pytest.mark.xfail(strict=True, reason="straight-line wrist tendons (see KNOWN_WEAK)")] \
            if key in KNOWN_WEAK else []
        out.append(pytest.param(row, id=f"{row['direction']}-{row['sex']}-{row['mean_Nm']}", marks=marks))
    return out


@pytest.mark.parametrize("row", _strength_params())
def test_maximal_isometric_moments_against_published_norms(postures, row):
    ratios = {}
    for key, (model, lengths, arms) in postures.items():
        if row["model_postures"] == "reference" and key != "reference":
            continue
        st = max_isometric_moments(model, lengths, arms)
        j = st.angles.index(row["angle"])
        m = st.positive[j] if int(row["sign"]) > 0 else -st.negative[j]
        ratios[key] = m / float(row["mean_Nm"])
    bad = {k: round(v, 2) for k, v in ratios.items() if not STRENGTH_BAND[0] <= v <= STRENGTH_BAND[1]}
    assert not bad, f"{row['direction']} model/norm outside {STRENGTH_BAND}: {bad} (all: " \
                    f"{ {k: round(v, 2) for k, v in ratios.items()} })"


def test_old_transcription_strength_would_fail_the_band(postures):
    """The band is not vacuous: with the first transcription's F0 (4-10x lower) the elbow-flexion
    ratio falls below it."""
    model, lengths, arms = postures[50]
    st = max_isometric_moments(model, lengths, arms)
    j = st.angles.index("elbow_flexion")
    old = {"BicepsBrachii1": 90, "Brachialis": 167, "Brachioradialis": 45, "PronatorTeres": 54}
    scale = np.array([old.get(m.name, m.F0) / m.F0 for m in model.muscles])
    from dataclasses import replace
    old_model = replace(model, muscles=[replace(m, F0=m.F0 * k) for m, k in zip(model.muscles, scale)])
    flex_old = float(max_isometric_moments(old_model, lengths, arms).positive[j])
    assert flex_old / 68.5 < STRENGTH_BAND[0] < st.positive[j] / 68.5


@pytest.mark.parametrize("key", ["reference", 10, 50, 90])
def test_moment_arm_signs_match_declared_functions(postures, functions, key):
    model, _, arms = postures[key]
    found = {v.split(":")[0] for v in sign_violations(model, arms, functions)}
    assert found == KNOWN_SIGN[key], (f"new: {sorted(found - KNOWN_SIGN[key])}; "
                                      f"fixed (update KNOWN_SIGN): {sorted(KNOWN_SIGN[key] - found)}")


def test_every_muscle_with_a_counterpart_declares_a_function(spec):
    missing = [m.name for m in spec.muscles if not m.function and m.confidence not in ("none", "low")]
    assert not missing


@pytest.mark.parametrize("key", ["reference", 10, 50, 90])
def test_no_muscle_beyond_the_plateau_without_a_reason(postures, key):
    model, lengths, _ = postures[key]
    x = lengths / np.array([m.L0 for m in model.muscles])
    found = {n for n, xi in zip(model.muscle_names, x) if xi > PLATEAU_MAX_X}
    assert found == KNOWN_STRETCHED[key]


def test_specific_tensions_in_plausible_range(spec):
    assert not specific_tension_warnings(spec.muscles)
    st = [m.F0_N / m.pcsa_cm2 for m in spec.muscles if m.pcsa_cm2]
    assert len(st) >= 20 and min(st) >= 44 and max(st) <= 141  # 45 / 140 N/cm^2 of Holzbaur 2005


@pytest.mark.parametrize("case_name,pcts", [("collective_left_p50", (10, 50, 90)),
                                            ("collective_left_p50_heavy", (10, 50, 90)),
                                            ("cyclic_right_neutral", (None,))])
def test_holds_the_inceptors_without_reserves_or_saturation(case_name, pcts):
    case = load_case(case_name)
    assert case.spec.activation.shoulder_reserve is False
    for pct in pcts:
        op = operating_point(case, pct)
        assert not op.reserves or max(np.abs(v).max() for v in op.reserves.values()) == 0.0
        assert op.activations.max() < 0.9, f"{case_name} {pct}%: max activation {op.activations.max():.2f}"


@pytest.mark.skipif(not (SHARED / "opensim/arm26.osim").exists(), reason="needs ../shared/reference/opensim/arm26.osim")
def test_elbow_moment_arms_against_opensim_arm26():
    osim = opensim_or_skip(reason="optional test extra: pip install opensim")
    m = osim.Model(str(SHARED / "opensim/arm26.osim"))
    st = m.initSystem()
    elb = m.getCoordinateSet().get("r_elbow_flex")
    m.getCoordinateSet().get("r_shoulder_elev").setValue(st, 0.0)
    pairs = {"BicepsBrachii1": "BIClong", "Brachialis": "BRA", "TricepsBrachii2": "TRIlong",
             "TricepsBrachii1": "TRIlat"}
    model = build_model(ARM, side="right")
    ie = model.angle_names.index("elbow_flexion")
    bad = []
    for deg in (20, 45, 60, 90, 120):
        elb.setValue(st, np.radians(deg))
        m.realizePosition(st)
        s, q = free_arm_at_elbow(model, deg)
        r = moment_arms(s, q)[:, ie]
        for ours, theirs in pairs.items():
            ro = m.getMuscles().get(theirs).computeMomentArm(st, elb)
            rm = r[model.muscle_names.index(ours)]
            if not ARM_BAND[0] <= rm / ro <= ARM_BAND[1]:
                bad.append(f"{ours} at {deg} deg: {1000 * rm:.1f} vs OpenSim {theirs} {1000 * ro:.1f} mm")
    assert not bad, bad
