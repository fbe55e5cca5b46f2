"""Write the muscle section of models/upper_limb_pennestri2007.yaml (the default 4-body arm).

Developer tool: needs ../shared/reference/tables/ (pennestri2007_25muscle_reconstructed.csv,
pennestri_to_holzbaur_mapping.csv, holzbaur2005_upper_limb_muscles.csv,
seth2019_thoracoscapular_pathpoints.csv, wrist_gonzalez_pathpoints.csv) and the project's own
models/upper_limb_6body_seth2019.yaml. Run ``python tools/transcribe_pennestri.py --write``; the
model file's header (bodies, joints, angles) is hand-written and kept, everything from
``muscles:`` on is regenerated. Every decision below is stated next to its evidence, and the
generated file carries it in each muscle's ``source`` and ``notes``.

Geometry. The attachment points are those of the secondary transcription of Pennestri et al.
(2007) (frames inferred from the numbers: "thorax(shoulder)" points x anterior, y medial, z
superior from the glenohumeral centre; humerus points in a bone frame x proximal->distal, y
medial, z anterior from the glenohumeral centre; ulna/radius/hand in bone frames x
proximal->distal from the humero-ulnar joint, the humero-radial joint and the wrist). Reference
posture: upper arm hanging, elbow flexed 90 deg, forearm forward and supinated (palm up), so the
forearm and hand bone frames coincide with the model frame and the humerus frame is
x_P -> -z, y_P -> y, z_P -> x. Corrections (CORRECTIONS / REPLACED below) are applied one by
one, each to a point whose transcribed position gives the muscle a function it does not have;
tests/test_muscle_validation.py checks the resulting signs against the ``function`` table.

Strength. F0 are Holzbaur, Murray & Delp (2005) values (PCSA-based, specific tension 140 N/cm^2
for shoulder/elbow and 45 N/cm^2 for forearm muscles as stated in the model's SIMM file) through
the Pennestri -> Holzbaur mapping table; where a Pennestri muscle has no counterpart its
transcribed F0 is kept and FLAGGED. L0 (the musculotendon length at which the Pennestri law's
f1 peaks) is the transcribed Pennestri L0, rescaled by l_new / l_old (reference posture) where a
correction changes the path length, so each muscle keeps the operating point of the source.
Exception (L0_FROM_SETH): latissimus dorsi, whose transcribed L0 puts it at l/L0 = 1.15 with the
arm hanging and 1.55 at 90 deg of flexion (a 1400 N passive force: docs/validation.md "Passive
shoulder moments"); its L0 keeps instead the operating point of Seth et al. (2019), from whom its
insertion already comes: l/(Lopt cos(alpha) + Lts) in the same thorax-humerus posture, the rule
the added deltoids follow. That step needs the opensim wheel and the Seth .osim in
../shared/reference/opensim/.
"""
from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
TABLES = ROOT.parent / "shared/reference/tables"
OUT = ROOT / "models/upper_limb_pennestri2007.yaml"
SIX_BODY = ROOT / "models/upper_limb_6body_seth2019.yaml"

# joint centres of the right arm in the reference posture [m] (model frame x fwd, y left, z up)
GH = np.array([0.0, 0.0, 0.0])
L_HUM = 0.28            # CusToM's Pennestri humerus: joints at x = -0.14/+0.14 (length 0.28 m)
L_RAD = 0.230           # radius length cr + dr = 0.230 m (same source)
HU = np.array([0.0, 0.010, -L_HUM])   # humero-ulnar (trochlea, medial) - elbow axis along y
HR = np.array([0.0, -0.010, -L_HUM])  # humero-radial (capitulum, lateral), on the elbow axis
ELBOW = np.array([0.0, 0.0, -L_HUM])  # elbow centre (midpoint of HU and HR)
WRIST = np.array([L_RAD, 0.0, -L_HUM])

R_HUM = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # model = R p
ORIGIN = {"thorax(shoulder)": ("base", GH, np.eye(3)), "humerus": ("humerus", GH, R_HUM),
          "ulna": ("ulna", HU, np.eye(3)), "radius": ("radius", HR, np.eye(3)), "hand": ("hand", WRIST, np.eye(3))}

# OpenSim right-arm humerus frame (x anterior, y superior, z lateral) -> model frame with the
# humerus hanging (x forward, y medial = left, z up)
OSIM_TO_MODEL = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

# ----------------------------------------------------------------------------------------------
# Point corrections in the Pennestri frames: (muscle, point) -> (new coordinates, evidence).
CORRECTIONS = {
    # (kept from the first transcription) triceps insert on the olecranon, PROXIMAL to the elbow
    # centre: x as transcribed (+0.038, distal) makes both heads elbow flexors; sign of x flipped
    ("TricepsBrachii1", "p2"): ([-0.038, -0.027, -0.015],
                                "insertion x sign flipped (olecranon is proximal to the elbow centre)"),
    ("TricepsBrachii2", "p2"): ([-0.038, 0.027, -0.02],
                                "insertion x sign flipped (olecranon is proximal to the elbow centre)"),
    # anconeus inserts on the POSTERIOR proximal ulna: z as transcribed (+0.029, anterior)
    ("Anconeus", "p2"): ([0.042, 0.012, -0.029], "insertion z sign flipped (posterior ulna)"),
    # infraspinatus inserts on the posterior facet of the greater tubercle; transcribed z = +0.027
    # (anterior) makes it an internal rotator. Seth 2019's infraspinatus humerus points are
    # posterior (x = -0.017 / -0.014 m in the OpenSim humerus frame).
    ("Infraspinatus", "p2"): ([0.028, -0.019, -0.027],
                              "insertion z sign flipped: posterior greater tubercle (Seth 2019 points posterior)"),
    # supraspinatus inserts on the superior facet of the greater tubercle, LATERAL to the head
    # centre; transcribed y = +0.017 (medial). Seth 2019's points are lateral (z = +0.020/+0.010).
    ("Supraspinatus", "p2"): ([-0.014, -0.017, 0.027],
                              "insertion y sign flipped: greater tubercle is lateral (Seth 2019 points lateral)"),
    # flexor carpi radialis inserts on the base of the 2nd metacarpal (radial side; Holzbaur
    # distal body 'secondmc'); transcribed y = +0.012 (medial/ulnar) makes it an ulnar deviator
    ("FlexorCarpiRadialis", "p2"): ([0.003, -0.012, 0.005],
                                    "insertion y sign flipped: 2nd metacarpal is radial (Holzbaur 2005 'secondmc')"),
    # flexor digitorum superficialis tendons run on the PALMAR side of the wrist; transcribed
    # z = -0.006 (dorsal) makes it a wrist extensor
    ("FlexorDigitorumSuperficialis", "p2"): ([0.005, -0.018, 0.006],
                                             "insertion z sign flipped: FDS tendons are palmar"),
}

# Points replaced by the model frames' positions of another published model (model frame, m)
GONZ_ELBOW = np.array([0.0127, 1.0, 0.0389])  # wrist.osim elbow joint in its humerus (ground) frame


def _gonzalez_p1(muscle: str, point: str | None = None) -> np.ndarray:
    """A Gonzalez et al. (1997) humerus path point relative to its elbow joint, in the model frame."""
    rows = [r for r in csv.reader(line for line in (TABLES / "wrist_gonzalez_pathpoints.csv").open()
                                  if not line.startswith("#"))]
    for r in rows[1:]:
        if r[0] == muscle and r[3] == "ground" and (point is None or r[1] == point):
            d = np.array([float(v) for v in r[4:7]]) - GONZ_ELBOW
            return ELBOW + OSIM_TO_MODEL @ d
    raise KeyError(muscle)


def _seth_humerus_point(muscle: str) -> np.ndarray:
    """The last humerus path point of a Seth et al. (2019) muscle in the model frame (humerus
    hanging), scaled from Seth's humerus length to the model's 0.28 m."""
    _, _, lhum6 = _six_body()
    hp = [p for p in _csv("seth2019_thoracoscapular_pathpoints.csv") if p["muscle"] == muscle and p["body"] == "humerus"]
    return OSIM_TO_MODEL @ np.array([float(hp[-1][k]) for k in ("x_m", "y_m", "z_m")]) * (L_HUM / lhum6)


def replaced_points():
    """Humeral epicondyle origins of the forearm muscles from Gonzalez, Buchanan & Delp (1997)
    (wrist.osim, opensim-models): the transcribed origins lie 3.1-5.3 cm PROXIMAL to the elbow
    centre, which gives every epicondylar muscle a ~3 cm flexion moment arm at 90 deg; in the
    Gonzalez model the common flexor/extensor origins are within 0.4-0.6 cm of the elbow centre's
    level. ECU/ED were also transcribed on the MEDIAL (flexor) epicondyle."""
    why = "origin: Gonzalez et al. 1997 {m} path point relative to the elbow centre (epicondyle)"
    return {
        ("FlexorCarpiUlnaris", "p1"): (_gonzalez_p1("FCU"), why.format(m="FCU-P1")),
        ("FlexorCarpiRadialis", "p1"): (_gonzalez_p1("FCR"), why.format(m="FCR-P1")),
        ("CubitalisAnterior", "p1"): (_gonzalez_p1("PL"), why.format(m="PL-P1") +
                                      "; transcribed x = 0.149 (mid-humerus) fits no forearm muscle"),
        # FDS's Gonzalez first point is its humero-ulnar head (2 cm distal of the elbow centre at the
        # model's extended elbow); its humeral head arises from the common flexor origin: FCR-P1
        ("FlexorDigitorumSuperficialis", "p1"): (_gonzalez_p1("FCR"), why.format(m="FCR-P1") +
                                                 " (common flexor origin; FDS humeral head)"),
        # pronator teres' humeral head arises just above the medial epicondyle with the common flexor
        # tendon; transcribed 6 cm proximal of the elbow centre (a 3.9 cm flexion moment arm)
        ("PronatorTeres", "p1"): (_gonzalez_p1("FCR"), why.format(m="FCR-P1") +
                                  " (common flexor origin; PT humeral head)"),
        # latissimus dorsi inserts on the floor of the intertubercular groove, ANTERIOR and 2-5 cm below
        # the head centre (Seth 2019 LatissimusDorsi_S/M/I humerus points); transcribed at the head
        # centre's level, 1.3 cm posterior, which makes it a shoulder flexor and external rotator
        ("LatissimusDorsi", "p2"): (_seth_humerus_point("LatissimusDorsi_M"),
                                    "insertion: Seth et al. 2019 LatissimusDorsi_M humerus point (scaled to the "
                                    "0.28 m humerus): intertubercular groove, anterior"),
        ("ExtensorCarpiUlnaris", "p1"): (_gonzalez_p1("ECU_pre-surgery"), why.format(m="ECU-P1") +
                                         "; transcribed on the medial (flexor) epicondyle"),
        ("ExtensorDigitorum", "p1"): (_gonzalez_p1("EDCM"), why.format(m="EDCM-P1") +
                                      "; transcribed on the medial side"),
    }


# ----------------------------------------------------------------------------------------------
# F0: Pennestri muscle -> (Holzbaur 2005 compartments, confidence, note). None: keep Pennestri F0.
F0_MAP = {
    "Coracobrachialis": (["CORB"], "high", ""),
    "Deltoid": (["DELT3"], "medium", "the transcribed single deltoid line runs from a posterior-medial origin: "
                "taken as the POSTERIOR deltoid (DELT3), as CusToM did; anterior and middle parts added"),
    "LatissimusDorsi": (["LAT1", "LAT2", "LAT3"], "high", ""),
    "PectoralisMajor": (["PECM1", "PECM2", "PECM3"], "high", ""),
    "Supraspinatus": (["SUPSP"], "high", ""),
    "Infraspinatus": (["INFSP"], "medium", "teres minor (TMIN 354 N) not lumped in"),
    "Trapezius": (None, "none", "no counterpart in Holzbaur 2005 (no scapulothoracic muscles); the "
                  "transcribed line attaches thorax -> humerus, which is not anatomical: F0 UNVERIFIED"),
    "BicepsBrachii2": (None, "low", "shoulder-only line ending above the elbow: no Holzbaur compartment has "
                       "this course; F0 UNVERIFIED (the whole biceps is BicepsBrachii1)"),
    "TricepsBrachii2": (["TRIlong"], "high", ""),
    "BicepsBrachii1": (["BIClong", "BICshort"], "medium", "the two-joint line = the whole biceps"),
    "Anconeus": (["ANC"], "high", ""),
    "TricepsBrachii1": (["TRIlat", "TRImed"], "medium", "one-joint heads lumped"),
    "CubitalisAnterior": (["PL"], "low", "mapped to palmaris longus (the only mapping evidence: CusToM)"),
    "FlexorCarpiUlnaris": (["FCU"], "high", ""),
    "ExtensorCarpiUlnaris": (["ECU"], "high", ""),
    "ExtensorDigitorum": (["EDCL", "EDCR", "EDCM", "EDCI"], "medium", "four slips lumped"),
    "FlexorDigitorumSuperficialis": (["FDSL", "FDSR", "FDSM", "FDSI"], "high", "four slips lumped"),
    "FlexorCarpiRadialis": (["FCR"], "high", ""),
    "PronatorQuadratus": (["PQ"], "high", ""),
    "SupinatorBrevis": (["SUP"], "high", ""),
    "AbductorDigitiV": (None, "none", "no intrinsic hand muscles in Holzbaur 2005; F0 UNVERIFIED"),
    "Brachialis": (["BRA"], "high", ""),
    "Brachioradialis": (["BRD"], "high", ""),
    "PronatorTeres": (["PT"], "high", ""),
}

# Anatomical function at the reference posture, per motor angle: +1 / -1 = the sign of the
# moment arm (positive: tension increases the angle: flexion, abduction, internal rotation,
# elbow flexion, pronation, wrist flexion, ULNAR deviation). Angles not listed are not checked
# (minor or posture-dependent action). Sources: standard anatomy (e.g. Kapandji, The Physiology of
# the Joints, vol. 1) and the signs of the Holzbaur 2005 / Gonzalez 1997 model moment arms.
FUNCTION = {
    "Coracobrachialis": {"shoulder_flexion": 1, "shoulder_abduction": -1},
    "Deltoid": {"shoulder_flexion": -1, "shoulder_rotation": -1},
    "DeltoidAnterior": {"shoulder_flexion": 1, "shoulder_rotation": 1},
    "DeltoidMiddle": {"shoulder_abduction": 1},
    "LatissimusDorsi": {"shoulder_flexion": -1, "shoulder_abduction": -1, "shoulder_rotation": 1},
    "PectoralisMajor": {"shoulder_abduction": -1, "shoulder_rotation": 1},
    "Supraspinatus": {"shoulder_abduction": 1},
    "Infraspinatus": {"shoulder_rotation": -1},
    "Trapezius": {},
    "BicepsBrachii2": {},  # identity unverified (see F0_MAP): no function declared
    "TricepsBrachii2": {"shoulder_flexion": -1, "elbow_flexion": -1},
    "BicepsBrachii1": {"shoulder_flexion": 1, "elbow_flexion": 1, "pronation": -1},
    "Anconeus": {"elbow_flexion": -1},
    "TricepsBrachii1": {"elbow_flexion": -1},
    "CubitalisAnterior": {"wrist_flexion": 1},
    "FlexorCarpiUlnaris": {"wrist_flexion": 1, "wrist_deviation": 1},
    "ExtensorCarpiUlnaris": {"wrist_flexion": -1, "wrist_deviation": 1},
    "ExtensorDigitorum": {"wrist_flexion": -1},
    "FlexorDigitorumSuperficialis": {"wrist_flexion": 1},
    "FlexorCarpiRadialis": {"wrist_flexion": 1, "wrist_deviation": -1},
    "ExtensorCarpiRadialisLongus": {"elbow_flexion": 1, "wrist_flexion": -1, "wrist_deviation": -1},
    "PronatorQuadratus": {"pronation": 1},
    "SupinatorBrevis": {"pronation": -1},
    "AbductorDigitiV": {},
    "Brachialis": {"elbow_flexion": 1},
    "Brachioradialis": {"elbow_flexion": 1},
    "PronatorTeres": {"elbow_flexion": 1, "pronation": 1},
}

GROUPS = {"shoulder": ["Coracobrachialis", "Deltoid", "DeltoidAnterior", "DeltoidMiddle", "LatissimusDorsi",
                       "PectoralisMajor", "Supraspinatus", "Infraspinatus", "Trapezius"],
          "elbow": ["BicepsBrachii1", "BicepsBrachii2", "TricepsBrachii1", "TricepsBrachii2", "Anconeus",
                    "Brachialis", "Brachioradialis"],
          "forearm": ["PronatorQuadratus", "SupinatorBrevis", "PronatorTeres", "CubitalisAnterior",
                      "FlexorCarpiUlnaris", "ExtensorCarpiUlnaris", "ExtensorDigitorum",
                      "ExtensorCarpiRadialisLongus", "FlexorDigitorumSuperficialis", "FlexorCarpiRadialis",
                      "AbductorDigitiV"]}

# insertion bodies changed (Holzbaur 2005 distal bodies)
BODY_CHANGES = {
    ("BicepsBrachii1", "p2"): ("radius", "insertion body ulna -> radius (bicipital tuberosity; Holzbaur 2005 "
                               "BIClong/BICshort insert on the radius); same point in the reference posture"),
    ("TricepsBrachii2", "p2"): ("ulna", "insertion body radius -> ulna (olecranon; Holzbaur 2005 TRIlong inserts "
                                "on the ulna); same point in the reference posture"),
    ("Brachialis", "p2"): ("ulna", "insertion body radius -> ulna (coronoid process; Holzbaur 2005 BRA inserts on "
                           "the ulna); same point in the reference posture"),
}


#: Pennestri muscles whose L0 keeps the Seth et al. (2019) muscles' operating point instead of the
#: transcription's: l_line / L0 = the F0-weighted mean of Seth's l / (Lopt cos(alpha) + Lts) (path
#: with its wrap surfaces, OpenSim) in the model's reference posture (humerus frame aligned with
#: the thorax frame: arm hanging), shoulder girdle at Seth's default pose.
#: Why latissimus dorsi: the transcribed L0 0.135 m is that of a 13 cm line from the inferior angle
#: of the scapula to the humerus, i.e. the muscle's distal part; with it the muscle sits at
#: l/L0 = 1.15 with the arm hanging (Seth 2019: 0.69; Holzbaur 2005 fibres 0.23-0.28 m) and its
#: parallel elastic element gives -39 N m about shoulder flexion at 90 deg (Seth 2019: 0.0 N m).
L0_FROM_SETH = {"LatissimusDorsi": ("LatissimusDorsi_S", "LatissimusDorsi_M", "LatissimusDorsi_I")}


def _seth_operating_ratio(names) -> tuple[float, list[float]]:
    """F0-weighted l/(Lopt cos(alpha) + Lts) of the named Seth 2019 muscles, arm hanging (opensim)."""
    from pilotsim.stages.passive import SethShoulder

    s = SethShoulder(ROOT.parent / "shared/reference/opensim/ThoracoscapularShoulderModel.osim")
    s.passive(0.0, 0.0, 0.0, 90.0)
    idx = [s.muscle_names.index(n) for n in names]
    F0 = np.array([s.muscles[i].getMaxIsometricForce() for i in idx])
    x = np.array([s.lmt_ratio[i] for i in idx])
    return float((F0 * x).sum() / F0.sum()), [float(v) for v in x]


def _csv(name):
    rows = list(csv.reader(line for line in (TABLES / name).open() if not line.startswith("#")))
    return [dict(zip(rows[0], r)) for r in rows[1:]]


def r5(v):
    return [round(float(x), 5) for x in v]


def _six_body():
    d = yaml.safe_load(SIX_BODY.read_text())
    gh = np.array(next(j for j in d["joints"] if j["name"] == "glenohumeral")["position_m"])
    hu = np.array(next(j for j in d["joints"] if j["name"] == "humeroulnar")["position_m"])
    return d, gh, float(np.linalg.norm(hu - gh))


def added_muscles(holz):
    """Muscles whose function the transcription lacks, from the same source (Holzbaur 2005 F0)."""
    from pilotsim.model.osim_import import OsimModel

    _, _, lhum6 = _six_body()
    scale = L_HUM / lhum6
    seth = OsimModel(ROOT.parent / "shared/reference/opensim/ThoracoscapularShoulderModel.osim")
    q = seth.coordinates({k: 0.0 for k in ("ground_thorax_rot_x", "ground_thorax_rot_y", "ground_thorax_rot_z",
                                          "ground_thorax_tx", "ground_thorax_ty", "ground_thorax_tz")})
    poses = seth.forward_kinematics(q)
    gh = poses["humerus"].p
    out = []
    for name, sname, hz in (("DeltoidAnterior", "DeltoideusClavicle_A", "DELT1"),
                            ("DeltoidMiddle", "DeltoideusScapula_M", "DELT2")):
        mus = next(m for m in seth.muscles if m.name == sname)
        pts = seth.path_points(mus, q, poses)
        ground = [np.asarray(x, float) for _, x in pts]
        k = max(i for i, (pp, _) in enumerate(pts) if pp.frame.body != "humerus")  # last point before the humerus
        origin = OSIM_TO_MODEL @ (ground[k] - gh) * scale
        hum_local = poses["humerus"].R.T @ (ground[-1] - gh)
        ins = OSIM_TO_MODEL @ hum_local * scale
        l_path = sum(float(np.linalg.norm(b - a)) for a, b in zip(ground[:-1], ground[1:]))
        lmt0 = mus.Lopt * np.cos(mus.pennation) + mus.Lts
        l_new = float(np.linalg.norm(ins - origin))
        out.append(dict(
            name=name, origin={"body": "base", "point_m": r5(origin)}, insertion={"body": "humerus", "point_m": r5(ins)},
            F0_N=float(holz[hz]["F0_N"]), L0_m=round(float(l_new * lmt0 / l_path), 5), V0_m_s=2.5,
            pcsa_cm2=float(holz[hz]["PCSA_cm2_derived"]),
            source=(f"ADDED (the transcription's single deltoid line is posterior: no flexing/abducting deltoid): "
                    f"F0 = Holzbaur 2005 {hz}; Seth et al. 2019 {sname} path at the model's default pose: "
                    f"origin = its last shoulder-girdle point ({pts[k][0].name}, the acromial via point) relative "
                    f"to the glenohumeral centre, insertion = its humerus point, both scaled by {scale:.4f} "
                    f"(humerus 0.28 m / {lhum6:.4f} m); straight line (wrap surface ignored); L0 keeps the "
                    f"source's l/(Lopt cos(alpha) + Lts) = {l_path / lmt0:.3f} at its default pose"),
            confidence="medium"))
    # radial wrist extensor: ECRL (Holzbaur F0). Origin: Gonzalez 1997 ECRL humerus via point
    # (the last humeral point: it sets the line across the elbow); insertion: the dorsal base of the
    # 2nd metacarpal, taken as the corrected FCR palmar insertion mirrored to the dorsal side.
    ecrl_o = _gonzalez_p1("ECRL", "ECRL-P2")
    ecrl_i = WRIST + np.array([0.003, -0.012, -0.005])
    l_ecrl = float(np.linalg.norm(ecrl_i - ecrl_o))
    # L0: Holzbaur lopt cos(alpha) + lts (0.081 + 0.224 m) scaled by the radius length ratio is
    # longer than this straight line; L0 = l at the reference posture (x = 1), documented.
    out.append(dict(
        name="ExtensorCarpiRadialisLongus", origin={"body": "humerus", "point_m": r5(ecrl_o)},
        insertion={"body": "hand", "point_m": r5(ecrl_i)}, F0_N=float(holz["ECRL"]["F0_N"]),
        L0_m=round(l_ecrl, 5), V0_m_s=2.5, pcsa_cm2=float(holz["ECRL"]["PCSA_cm2_derived"]),
        source=("ADDED (the transcription has no radial wrist extensor: 25th muscle): F0 = Holzbaur 2005 ECRL; "
                "origin = Gonzalez et al. 1997 ECRL-P2 (lateral supracondylar ridge) relative to the elbow centre; "
                "insertion CONSTRUCTED: dorsal base of the 2nd metacarpal as the mirror of the corrected FCR palmar "
                "insertion (no transcribed point exists); L0 = straight-line length in the reference posture "
                "(x = 1 there; the source's optimal length is not transferable to a straight line)"),
        confidence="low"))
    return out


def build():
    holz = {r["muscle"]: r for r in _csv("holzbaur2005_upper_limb_muscles.csv")}
    pen = _csv("pennestri2007_25muscle_reconstructed.csv")
    repl = replaced_points()
    muscles = []
    for d in pen:
        name = d["muscle"]
        pts, pts_old, notes = [], [], []
        for k in ("p1", "p2"):
            body, o, R = ORIGIN[d[f"{k}_body"]]
            p_raw = np.array([float(d[f"{k}_x"]), float(d[f"{k}_y"]), float(d[f"{k}_z"])])
            pts_old.append(o + R @ p_raw)
            p = p_raw
            if (name, k) in CORRECTIONS:
                c, why = CORRECTIONS[(name, k)]
                p = np.array(c)
                notes.append(why)
            pm = o + R @ p
            if (name, k) in repl:
                pm, why = repl[(name, k)]
                notes.append(why)
            if (name, k) in BODY_CHANGES:
                body, why = BODY_CHANGES[(name, k)]
                notes.append(why)
            pts.append({"body": body, "point_m": r5(pm)})
        l_old = float(np.linalg.norm(pts_old[1] - pts_old[0]))
        l_new = float(np.linalg.norm(np.array(pts[1]["point_m"]) - np.array(pts[0]["point_m"])))
        L0 = float(d["L0_m"])
        if abs(l_new - l_old) > 1e-6:
            L0 = L0 * l_new / l_old
            notes.append(f"L0 rescaled by the path-length ratio {l_new / l_old:.4f} (reference posture)")
        if name in L0_FROM_SETH:
            xs, parts = _seth_operating_ratio(L0_FROM_SETH[name])
            notes.append(f"L0 = l / {xs:.3f} (reference posture; was {L0:.5f} m, l/L0 {l_new / L0:.3f}): keeps the "
                         f"operating point of Seth et al. 2019 {'/'.join(L0_FROM_SETH[name])} (l/(Lopt cos(alpha) "
                         f"+ Lts) {', '.join(f'{v:.3f}' for v in parts)}, F0-weighted mean, arm hanging, OpenSim); "
                         f"the transcribed L0 is that of the muscle's distal part only (docs/validation.md, "
                         f"passive shoulder moments)")
            L0 = l_new / xs
        comps, conf, note = F0_MAP[name]
        if comps:
            F0 = sum(float(holz[c]["F0_N"]) for c in comps)
            pcsa = sum(float(holz[c]["PCSA_cm2_derived"]) for c in comps)
            src = f"F0 = Holzbaur 2005 {'+'.join(comps)} (Pennestri transcription {float(d['F0_N']):g} N)"
        else:
            F0, pcsa = float(d["F0_N"]), None
            src = "F0 = Pennestri transcription, UNVERIFIED (no Holzbaur 2005 counterpart)"
        if note:
            src += "; " + note
        if notes:
            src += "; PATH: " + "; ".join(notes)
        m = {"name": name, "origin": pts[0], "insertion": pts[1], "F0_N": round(F0, 2), "L0_m": round(L0, 5),
             "V0_m_s": 2.5}
        if pcsa is not None:
            m["pcsa_cm2"] = round(pcsa, 2)
        m.update(source=src, confidence=conf)
        muscles.append(m)
    muscles += added_muscles(holz)
    for m in muscles:
        m["group"] = next((g for g, names in GROUPS.items() if m["name"] in names), "")
        m["function"] = FUNCTION[m["name"]]
    return muscles


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="rewrite the muscle section of the model file in place")
    args = ap.parse_args(argv)
    muscles = build()
    text = yaml.safe_dump({"muscles": muscles}, sort_keys=False, default_flow_style=None, width=110)
    print(len(muscles), "muscles", file=sys.stderr)
    if args.write:
        old = OUT.read_text()
        head = old[:old.index("\nmuscles:") + 1]
        OUT.write_text(head + text)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
