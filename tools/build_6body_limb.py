"""Write models/upper_limb_6body_seth2019.yaml: the 6-body right upper limb of docs/methods.md 1.2;
with ``--full --mobl MOBL_ARMS_41.osim``: models/upper_limb_6body_seth2019_full.yaml, the same limb
with its full muscle set (issue 15; see ``add_full_muscles`` and docs/validation.md).

Developer tool; needs ../shared/reference/opensim/{ThoracoscapularShoulderModel,arm26}.osim (and for
``--full`` ../shared/reference/tables/{wrist_gonzalez_*,holzbaur2005_upper_limb_muscles}.csv and the
MoBL-ARMS file of github aikkala/user-in-the-box @ edc205d UIB/envs/mobl_arms/models/MOBL_ARMS_41.osim).

The full limb (``--full``), all approximations listed in the file's notes:
- Seth 2019's 33 muscles with their via points and WrapCylinder surfaces (TeresMajor, Infraspinatus,
  Subscapularis); its ellipsoid and sphere wraps are dropped (the backend has cylinders only);
- arm26's TRIlat, TRImed, BRA with all their path points and the TRI cylinder (frames shared);
- MoBL-ARMS paths for the forearm muscles Gonzalez 1997 lacks: ANC, SUP, BRD, PT, PQ (MoBL's humerus,
  ulna, radius frames are Seth's: the elbow, radioulnar and radiocarpal offsets and axes are equal
  to all printed digits), conditional points evaluated and moving points frozen at the reference
  posture; their cylinders kept (SUP, PQ1, PQ2), ellipsoids dropped;
- Gonzalez 1997 paths for the wrist and extrinsic hand muscles (ECRL, ECRB, ECU (pre-surgery), FCR,
  FCU, PL, FDS x4, FDP x4, EDC x4, EDM, EIP, EPL, EPB, FPL, APL). Its frames are NOT Holzbaur's (in
  the raw frames the elbow axes are 13.7 deg, the pronation axes 5.1 deg and the wrist centres, from
  the elbow centre, 5.3 cm apart): one rigid map of the Gonzalez humerus frame onto Seth's, fitted
  to the joint landmarks at elbow 0 / pro_sup 0 / neutral wrist
  (``gonzalez_to_seth``); points on carpal, metacarpal, finger and thumb bodies are rigid with the
  6-body hand at the neutral wrist and the zero finger posture; conditional points active at the
  neutral wrist are fixed via points, the others are dropped;
- every forearm/wrist muscle gets Holzbaur 2005's F0, optimal fibre length, tendon slack length and
  pennation (Pennestri law as the importer maps it: L0 = Lopt cos(alpha) + Lts, V0 = 10 Lopt/s).
Geometry, inertia and muscles are transcribed by pilotsim.model.osim_import from
  Seth A, Dong M, Matias R, Delp S (2019) Muscle contributions to upper-extremity movement and work
  from a musculoskeletal model of the human shoulder. Front Neurorobot 13:90
  (opensim-core OpenSim/Tests/shared/ThoracoscapularShoulderModel.osim; parameters from van der
  Helm 1994 and Klein Breteler et al. 1999 (DSEM), arm frames of Holzbaur et al. 2005)
and the uni-articular elbow muscles TRIlat, TRImed, BRA of arm26 (straight from a distal humerus via
point, so their elbow moment arm follows the source path's) (opensim-models, Models/Arm26;
The OpenSim Development Team (Reinbolt, Seth, Habib, Hamner) adapted from Holzbaur et al. 2005,
Ann Biomed Eng 33:829-840; CC BY 3.0), whose r_humerus and r_ulna_radius_hand frames are the
Seth model's humerus and ulna frames (same elbow offset and axis).

Changes to the source's joints (docs/methods.md 1.2, 13 DOF per limb):
- sternoclavicular: the source's 2-rotation joint (no axial clavicle rotation) -> spherical (33-muscle
  limb); the full limb (``--full``) keeps the source's 2 rotations (universal about clav_prot, clav_elev:
  12 DOF per limb), because the spherical joint's clavicle spin about its SC-AC axis has next to no
  stiffness (docs/fullpilot.md, "Both hands");
- acromioclavicular: the source's PointConstraint -> spherical;
- scapulothoracic: the source's ellipsoid joint -> 6-D bushing (no kinematic constraint) at the
  scapula's contact point on the thoracic ellipsoid, PLACEHOLDER stiffness/damping (UNVERIFIED);
- radioulnar: the source's revolute (pro_sup) -> humeroradial spherical at the point of the
  pronation axis nearest to the elbow axis + distal radioulnar point-on-line on the pronation axis;
- radiocarpal: the source's weld -> universal (axes: the hand frame's z (flexion) and x
  (deviation) axes; a modelling choice, the source has no wrist motion).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from pilotsim.model.osim_import import A, OsimModel, _plain, to_model_dict  # noqa: E402

REF = ROOT.parent / "shared" / "reference" / "opensim"
SETH = REF / "ThoracoscapularShoulderModel.osim"
ARM26 = REF / "arm26.osim"
OUT = ROOT / "models" / "upper_limb_6body_seth2019.yaml"
ARM26_MUSCLES = ("TRIlat", "TRImed", "BRA")
MIN_LINE_FRACTION = 0.3  # modelling choice: see the arm26 muscles in build()

# reference posture: the Seth model's default coordinates with the thorax upright (ground_thorax = 0)
POSE = {"ground_thorax_rot_x": 0.0, "ground_thorax_rot_y": 0.0, "ground_thorax_rot_z": 0.0,
        "ground_thorax_tx": 0.0, "ground_thorax_ty": 0.0, "ground_thorax_tz": 0.0}

# ranges of the added motor angles (documented parameters): wrist ranges as in
# models/upper_limb_pennestri2007.yaml (AAOS 1965 clinical norms); shoulder-girdle ranges are
# PLACEHOLDERS (+-30 deg about the reference posture, unverified), weight 0 so the ergonomy
# potential does not rely on them
WRIST_FLEX_DEG = (-70.0, 80.0)
WRIST_DEV_DEG = (-20.0, 30.0)
GIRDLE_DEG = (-30.0, 30.0)
GRIP_FROM_WRIST_M = 0.07  # as upper_limb_pennestri2007 (grip 0.30 m, wrist 0.23 m on the hand axis)


def _r(v, nd=6):
    return [round(float(x), nd) + 0.0 for x in np.ravel(v)]


def _closest(p1, d1, p2, d2):
    """Points of two lines nearest to each other."""
    d1, d2 = d1 / np.linalg.norm(d1), d2 / np.linalg.norm(d2)
    w = p1 - p2
    b = d1 @ d2
    den = 1 - b * b
    s = (b * (d2 @ w) - (d1 @ w)) / den
    t = ((d2 @ w) - b * (d1 @ w)) / den
    return p1 + s * d1, p2 + t * d2


def build(coords: dict | None = None, full: bool = False, mobl: str | Path | None = None):
    """Model dict and a list of notes, at the reference posture POSE (+ ``coords``). ``full``: the
    limb with via points, cylinder wraps and its forearm and wrist muscles (``add_full_muscles``;
    needs the MoBL-ARMS file ``mobl``)."""
    seth = OsimModel(SETH)
    arm = OsimModel(ARM26)
    pose = dict(POSE, **(coords or {}))
    # free_locked / rescale_l0=False: the import as the shipped model file was generated (Seth 2019 locks
    # elbow_flexion and pro_sup; its straight-line L0 not rescaled); issue 15 changed these defaults and the
    # law: the shipped limbs keep the Pennestri law
    model, rep = to_model_dict(seth, coords=pose, straight_lines=not full, base="thorax", origin="sternoclavicular",
                               name="upper_limb_6body_seth2019" + ("_full" if full else ""), free_locked=True,
                               rescale_l0=False, law="pennestri2007")
    q = seth.coordinates(pose)
    poses = seth.forward_kinematics(q)
    O = seth.frame_pose(poses, next(j for j in seth.joints if j.name == "sternoclavicular").child).p

    def P(x):
        return A @ (np.asarray(x, float) - O)

    def V(v):
        return A @ np.asarray(v, float)

    notes = list(rep.lines())
    joints = {j["name"]: j for j in model["joints"]}
    angles = {a["name"]: a for a in model["angles"]}
    out_joints, out_angles = [], []

    # sternoclavicular: the full limb keeps the source's 2-rotation joint (clav_prot, clav_elev; no
    # axial clavicle rotation, Seth 2019), as the importer maps it (universal); the 33-muscle limb
    # has a spherical one. acromioclavicular (PointConstraint AC) -> spherical
    sc = joints["sternoclavicular"]
    if full:
        # between two ball joints (SC, AC) the clavicle's spin about its own SC-AC axis is resisted
        # only by the few muscles on the clavicle: near-zero (with the torso: negative) stiffness,
        # the two-arm full-limb pilot's stall (docs/fullpilot.md). The source has no such freedom.
        out_joints.append(dict(sc, name="sternoclavicular", parent="base", child="clavicle"))
    else:
        out_joints.append({"name": "sternoclavicular", "type": "spherical", "parent": "base", "child": "clavicle",
                           "position_m": sc["position_m"]})
    ac = joints["AC"]
    out_joints.append({"name": "acromioclavicular", "type": "spherical", "parent": "clavicle", "child": "scapula",
                       "position_m": ac["position_m"]})
    st = joints["scapulothoracic"]
    st["name"] = "scapulothoracic"
    out_joints.append(st)
    gh = joints["GlenoHumeral"]
    gh["name"] = "glenohumeral"
    out_joints.append(gh)
    el = joints["elbow"]
    el["name"] = "humeroulnar"
    out_joints.append(el)

    # humeroradial + distal radioulnar from the source's pronation axis
    ru = next(j for j in seth.joints if j.name == "radioulnar")
    elb = next(j for j in seth.joints if j.name == "elbow")
    XF_ru = seth.frame_pose(poses, ru.parent)
    pro_axis = XF_ru.R @ ru.axes[1] / np.linalg.norm(ru.axes[1])
    pro_pt = XF_ru.p
    XF_el = seth.frame_pose(poses, elb.parent)
    flex_axis = XF_el.R @ elb.axes[2] / np.linalg.norm(elb.axes[2])
    on_pro, on_flex = _closest(pro_pt, pro_axis, XF_el.p, flex_axis)
    miss = float(np.linalg.norm(on_pro - on_flex))
    hr = on_pro
    wrist = seth.frame_pose(poses, next(j for j in seth.joints if j.name == "rc").parent).p
    distal = pro_pt + ((wrist - pro_pt) @ pro_axis) * pro_axis  # axis point at the level of the wrist
    out_joints.append({"name": "humeroradial", "type": "spherical", "parent": "humerus", "child": "radius",
                       "position_m": _r(P(hr))})
    out_joints.append({"name": "radioulnar", "type": "point_on_line", "parent": "ulna", "child": "radius",
                       "position_m": _r(P(distal)), "direction": _r(V(pro_axis))})
    notes.append(f"humeroradial centre = point of the pronation axis nearest to the elbow axis (the axes miss each "
                 f"other by {miss * 1000:.2f} mm); distal radioulnar point on the pronation axis at the wrist level, "
                 f"{np.linalg.norm(distal - hr):.4f} m from it")

    # radiocarpal universal: hand frame z (flexion) in the radius, hand frame x (deviation) in the hand
    Rh = poses["hand"].R
    a1, a2 = V(Rh[:, 2]), V(Rh[:, 0])
    out_joints.append({"name": "radiocarpal", "type": "universal", "parent": "radius", "child": "hand",
                       "position_m": _r(P(wrist)), "axis1": _r(a1), "axis2": _r(a2)})

    # ---- 13 motor angles (the full limb: 12, Seth's clav_prot and clav_elev at the SC joint)
    if full:
        for c in ("clav_prot", "clav_elev"):
            off = float(angles[c]["offset_deg"])
            out_angles.append(dict(angles[c], range_deg=[round(off + GIRDLE_DEG[0], 4), round(off + GIRDLE_DEG[1], 4)],
                                   weight=0.0, comfort_deg=off))
    for nm, parent, child in (("sc", "base", "clavicle"), ("ac", "clavicle", "scapula")):
        if nm == "sc" and full:
            continue
        for i, ax in enumerate("xyz"):
            out_angles.append({"name": f"{nm}_rot_{ax}", "parent": parent, "child": child, "sequence": "XYZ",
                               "index": i, "range_deg": list(GIRDLE_DEG), "weight": 0.0, "comfort_deg": 0.0})
    for c in ("plane_elv", "shoulder_elv", "axial_rot"):
        out_angles.append(angles[c])
    out_angles.append(dict(angles["elbow_flexion"], name="elbow_flexion"))
    fr = np.vstack([np.cross(V(pro_axis), [0, 0, 1.0]), [0, 0, 0], V(pro_axis)])
    fr[0] /= np.linalg.norm(fr[0])
    fr[1] = np.cross(fr[2], fr[0])
    lo, hi = np.degrees(seth.coord_range["pro_sup"])
    out_angles.append({"name": "pro_sup", "parent": "ulna", "child": "radius", "sequence": "ZXY", "index": 0,
                       "frame": [_r(r) for r in fr], "range_deg": [round(lo, 3), round(hi, 3)],
                       "offset_deg": round(math.degrees(q["pro_sup"]), 4)})
    frw = [_r(a1), _r(a2), _r(np.cross(a1, a2))]
    out_angles.append({"name": "wrist_flexion", "parent": "radius", "child": "hand", "sequence": "XYZ", "index": 0,
                       "frame": frw, "range_deg": list(WRIST_FLEX_DEG), "comfort_deg": 0.0})
    out_angles.append({"name": "wrist_deviation", "parent": "radius", "child": "hand", "sequence": "XYZ", "index": 1,
                       "frame": frw, "range_deg": list(WRIST_DEV_DEG), "comfort_deg": 0.0})

    # ---- muscles: Seth 2019 (33) + arm26 TRIlat, TRImed, BRA (humerus/ulna frames shared)
    muscles = model["muscles"]
    for mu in arm.muscles:
        if mu.name not in ARM26_MUSCLES or full:
            continue
        pts = []
        for p in mu.points:
            body = {"r_humerus": "humerus", "r_ulna_radius_hand": "ulna"}[p.frame.body]
            pts.append((body, seth.frame_pose(poses, seth.frames[body]).apply(p.frame.X.apply(p.location))))
        # the points on the humerus before the last one never move relative to each other: the line from
        # the LAST humerus point to the ulna point has the source path's moment arm (wrapping aside); L0 is
        # scaled so that l/L0 in the reference posture equals the source path's l/L0
        Lp = sum(np.linalg.norm(b[1] - a[1]) for a, b in zip(pts[:-1], pts[1:]))
        # ... but a very short line makes the force-length relation steep (x = l/L0 with L0 scaled by
        # line/path): use the last humerus point whose line is at least MIN_LINE_FRACTION of the path
        k = max(i for i, (b, x) in enumerate(pts)
                if b == "humerus" and np.linalg.norm(pts[-1][1] - x) >= MIN_LINE_FRACTION * Lp)
        Ll = float(np.linalg.norm(pts[-1][1] - pts[k][1]))
        L0 = mu.Lopt * math.cos(mu.pennation) + mu.Lts
        notes.append(f"APPROXIMATED: arm26 muscle {mu.name}: straight line from its humerus point "
                     f"({mu.points[k].name}) to the insertion ({Ll:.4f} m; path {Lp:.4f} m), L0 scaled by "
                     f"{Ll / Lp:.3f}; wrap objects {', '.join(mu.wraps) or 'none'} ignored")
        muscles.append({"name": mu.name, "origin": {"body": pts[k][0], "point_m": _r(P(pts[k][1]))},
                        "insertion": {"body": pts[-1][0], "point_m": _r(P(pts[-1][1]))}, "F0_N": mu.F0,
                        "L0_m": round(L0 * Ll / Lp, 6),
                        "V0_m_s": round(mu.vmax * mu.Lopt, 6), "group": "elbow (arm26)"})
    for m in muscles:
        if m["group"] != "elbow (arm26)":
            g = m["group"]
            m["group"] = ("shoulder girdle" if "humerus" not in g and "radius" not in g and "ulna" not in g
                          else "elbow" if ("ulna" in g or "radius" in g) else "shoulder")
    if full:
        add_full_muscles(model, notes, seth, q, poses, P, V, mobl)

    # grip point as in the 4-body model (models/upper_limb_pennestri2007.yaml: 0.07 m distal to the
    # wrist centre on the hand's long axis; a modelling choice of that model). The long axis is the
    # source hand frame's -y (OpenSim arm frames: y proximal), i.e. -(axis1 x axis2) of the wrist.
    hand = next(b for b in model["bodies"] if b["name"] == "hand")
    e_long = -np.cross(a1, a2) / np.linalg.norm(np.cross(a1, a2))
    hand["points"]["grip"] = _r(P(wrist) + GRIP_FROM_WRIST_M * e_long)
    notes.append(f"grip: {GRIP_FROM_WRIST_M} m distal to the radiocarpal centre on the hand's long axis (source hand "
                 f"frame -y), as the 4-body model's grip")
    if full:
        nm = len(model["muscles"])
        desc_mus = (f"{nm} muscles with via points and cylinder wraps where the sources have them (Seth 2019: 33; "
                    f"arm26: TRIlat, TRImed, BRA; MoBL-ARMS paths: ANC, SUP, BRD, PT, PQ; Gonzalez 1997 paths: the "
                    f"wrist and extrinsic hand muscles; forearm/wrist parameters Holzbaur 2005)")
        cite_extra = " Forearm and wrist muscles: " + "; ".join((HOLZBAUR_SOURCE, GONZALEZ_SOURCE, MOBL_SOURCE)) + "."
    else:
        desc_mus = "36 straight-line muscles (Seth 2019: 33, arm26: TRIlat, TRImed, BRA)"
        cite_extra = ""
    sc_desc = ("universal sternoclavicular (Seth 2019's clav_prot, clav_elev; no axial clavicle rotation), spherical "
               "acromioclavicular joint" if full else "spherical sternoclavicular and acromioclavicular joints")
    model.update(
        description=("6-body right upper limb (clavicle, scapula, humerus, ulna, radius, hand) on the thorax "
                     f"(base): {sc_desc}, 6-D scapulothoracic bushing, "
                     "spherical glenohumeral, revolute humeroulnar, spherical humeroradial, point-on-line "
                     f"radioulnar, universal radiocarpal (docs/methods.md 1.2: 36 coordinates, {12 if full else 13} "
                     "DOF); " + desc_mus + "."),
        citation=("Seth A, Dong M, Matias R, Delp S (2019) Muscle contributions to upper-extremity movement and work "
                  "from a musculoskeletal model of the human shoulder. Front Neurorobot 13:90 "
                  "(ThoracoscapularShoulderModel.osim, opensim-core; parameters from van der Helm 1994 and Klein "
                  "Breteler et al. 1999). Elbow muscles TRIlat, TRImed, BRA: arm26 (opensim-models), The OpenSim "
                  "Development Team (Reinbolt J, Seth A, Habib A, Hamner S) adapted from Holzbaur KRS, Murray WM, "
                  "Delp SL (2005) Ann Biomed Eng 33:829-840; CC BY 3.0." + cite_extra),
        side="right",
        reference_subject={"sex": "male", "stature_m": 1.741, "body_mass_kg": 73.0,
                           "source": ("ASSUMED: the source models do not state the subject's stature and mass "
                                      "(Holzbaur 2005 geometry: a 50th-percentile male); de Leva 1996 reference "
                                      "male used as in upper_limb_pennestri2007")},
        joints=out_joints, angles=out_angles, grip={"body": "hand", "point_m": "grip"},
    )
    model["notes"] = " | ".join(notes)
    return _plain(model), notes


# ------------------------------------------------------------------------------------------------
# --full: the limb with its forearm and wrist muscles (issue 15), models/upper_limb_6body_seth2019_full.yaml
# ------------------------------------------------------------------------------------------------
TABLES = ROOT.parent / "shared" / "reference" / "tables"
OUT_FULL = ROOT / "models" / "upper_limb_6body_seth2019_full.yaml"
#: MoBL-ARMS (Saul et al. 2015), the OpenSim 4 file of github aikkala/user-in-the-box
#: @ edc205d70577b3b3af832da2af494d71bf03bedc UIB/envs/mobl_arms/models/MOBL_ARMS_41.osim
#: (not in ../shared/reference; pass its path with --mobl)
MOBL_SOURCE = ("Saul KR, Hu X, Goehler CM, Vidt ME, Daly M, Velisar A, Murray WM (2015) Benchmarking of dynamic "
               "simulation predictions in two software platforms using an upper limb musculoskeletal model. Comput "
               "Methods Biomech Biomed Engin 18:1445-1458 (MoBL-ARMS; MOBL_ARMS_41.osim of github "
               "aikkala/user-in-the-box @ edc205d)")
GONZALEZ_SOURCE = ("Gonzalez RV, Buchanan TS, Delp SL (1997) How muscle architecture and moment arms affect wrist "
                   "flexion-extension moments. J Biomech 30:705-712 (wrist.osim of opensim-org/opensim-models @ "
                   "20a888b; ../shared/reference/tables/wrist_gonzalez_*.csv)")
HOLZBAUR_SOURCE = ("Holzbaur KRS, Murray WM, Delp SL (2005) A model of the upper extremity for simulating "
                   "musculoskeletal surgery and analyzing neuromuscular control. Ann Biomed Eng 33:829-840 (F0, "
                   "optimal fibre length, tendon slack length, pennation: the model's SIMM muscle file, "
                   "../shared/reference/tables/holzbaur2005_upper_limb_muscles.csv)")
#: forearm muscles Gonzalez 1997 lacks (its model has no pronation/supination or elbow-only muscles): paths from MoBL
MOBL_MUSCLES = ("ANC", "SUP", "BRD", "PT", "PQ")
#: Gonzalez muscle -> Holzbaur compartment (ECU: the intact, pre-surgery path of the tutorial model)
GONZALEZ_RENAME = {"ECU_pre-surgery": "ECU"}
GONZALEZ_SKIP = ("ECU_post-surgery",)
#: Gonzalez bodies -> 6-body bodies: ground is its humerus; every carpal, metacarpal, finger and thumb body
#: is rigid with the 6-body hand at the reference posture (APPROXIMATION, stated in the notes)
GONZALEZ_BODY = {"ground": "humerus", "ulna": "ulna", "radius": "radius"}
VMAX_LOPT_PER_S = 10.0  # max contraction velocity [Lopt/s] of the Gonzalez (Schutte1993), MoBL and arm26 files


def _csv_rows(name):
    import csv
    with (TABLES / name).open() as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def _vecs(text):
    return np.array([float(v) for v in text.split()])


def gonzalez_zero_pose():
    """Poses (R, p) of every Gonzalez 1997 body in its ground (humerus) frame with all coordinates 0
    (elbow extended, pro_sup 0, wrist neutral, fingers and thumb at 0): each joint's child frame is
    the parent offset frame (translation, body-fixed XYZ orientation) times the inverse child offset."""
    from pilotsim.model.osim_import import Xf, _rot_xyz
    poses = {"ground": Xf()}
    rows = _csv_rows("wrist_gonzalez_joints.csv")
    pending = list(rows)
    while pending:
        left = []
        for r in pending:
            if r["parent_body"] not in poses:
                left.append(r)
                continue
            po = Xf(_rot_xyz(_vecs(r["parent_offset_orientation"])), _vecs(r["parent_offset_translation"]))
            co = Xf(_rot_xyz(_vecs(r["child_offset_orientation"])), _vecs(r["child_offset_translation"]))
            poses[r["child_body"]] = poses[r["parent_body"]] * po * co.inv()
        if len(left) == len(pending):
            raise ValueError(f"wrist_gonzalez_joints.csv: bodies not connected: {[r['child_body'] for r in left]}")
        pending = left
    axes = {}
    for r in rows:
        if r["joint"] in ("elbow", "radioulnar"):
            ax = _vecs(r["transform_axes"].split("axis(")[1].split(")")[0])
            axes[r["joint"]] = poses[r["parent_body"]].R @ (ax / np.linalg.norm(ax))
    return poses, axes


def _kabsch(X, Y):
    """Rigid (R, t) minimising |R X + t - Y| over the rows of X, Y."""
    cx, cy = X.mean(0), Y.mean(0)
    U, _, Vt = np.linalg.svd((X - cx).T @ (Y - cy))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return R, cy - R @ cx


def gonzalez_to_seth(seth, zero_q):
    """Rigid map of Gonzalez's humerus (ground) frame onto the Seth humerus frame, both at elbow 0 /
    pro_sup 0 / wrist neutral, fitted to the joint landmarks: elbow centre, 5 cm along the elbow axis,
    the proximal radioulnar point (radius origin), 5 cm along the pronation axis from it, the wrist
    centre. Returns (R, t, residuals in m per landmark, angle between the elbow axes and between the
    pronation axes in deg)."""
    gp, gax = gonzalez_zero_pose()
    poses = seth.forward_kinematics(zero_q)
    H = poses["humerus"].inv()
    el = next(j for j in seth.joints if j.name == "elbow")
    ru = next(j for j in seth.joints if j.name == "radioulnar")
    rc = next(j for j in seth.joints if j.name == "rc")
    E = (H * seth.frame_pose(poses, el.parent)).p
    ae = (H * seth.frame_pose(poses, el.parent)).R @ el.axes[2]
    R0 = (H * seth.frame_pose(poses, ru.parent)).p
    ap = (H * seth.frame_pose(poses, ru.parent)).R @ ru.axes[1]
    W = (H * seth.frame_pose(poses, rc.parent)).p
    ae, ap = ae / np.linalg.norm(ae), ap / np.linalg.norm(ap)
    gE, gR0, gW = gp["ulna"].p, gp["radius"].p, gp["rotaxis"].p
    X = np.array([gE, gE + 0.05 * gax["elbow"], gR0, gR0 + 0.05 * gax["radioulnar"], gW])
    Y = np.array([E, E + 0.05 * ae, R0, R0 + 0.05 * ap, W])
    R, t = _kabsch(X, Y)
    res = np.linalg.norm(X @ R.T + t - Y, axis=1)
    ang = [math.degrees(math.acos(min(1.0, abs(float(R @ a @ b))))) for a, b in
           ((gax["elbow"], ae), (gax["radioulnar"], ap))]
    return R, t, res, ang, gp


def holzbaur_parameters():
    return {r["muscle"]: r for r in _csv_rows("holzbaur2005_upper_limb_muscles.csv")}


def _holzbaur_law(name, hz):
    """F0, L0, V0 of a Holzbaur 2005 compartment (Pennestri law as the osim importer maps it:
    L0 = Lopt cos(pennation) + tendon slack, V0 = vmax Lopt)."""
    r = hz[name]
    F0, lopt, lts, pen = (float(r[k]) for k in ("F0_N", "optimal_fiber_length_m", "tendon_slack_length_m",
                                                "pennation_deg"))
    return {"F0_N": F0, "L0_m": round(lopt * math.cos(math.radians(pen)) + lts, 6),
            "V0_m_s": round(VMAX_LOPT_PER_S * lopt, 6)}


def _polyline_with_wrap(points, wrap):
    """Length of a path through ``points`` (model frame) with its segments wrapped over one cylinder
    (the backend's rule, pilotsim.model.wrapping), at the reference posture."""
    from pilotsim.model.wrapping import cylinder_wrap
    z = np.asarray(wrap["axis"], float)
    z = z / np.linalg.norm(z)
    x = np.asarray(wrap["x_axis"], float)
    x = x - (x @ z) * z
    x = x / np.linalg.norm(x)
    R = np.vstack([x, np.cross(z, x), z])
    c = np.asarray(wrap["center_m"], float)
    loc = [R @ (np.asarray(p, float) - c) for p in points]
    total = 0.0
    for a, b in zip(loc[:-1], loc[1:]):
        w = cylinder_wrap(a, b, wrap["radius_m"], wrap["quadrant"])
        total += w.length if w is not None else float(np.linalg.norm(b - a))
    return total


def add_full_muscles(model, notes, seth, q, poses, P, V, mobl_path):
    """Replace the arm26 straight lines by their paths with via points and the TRI cylinder, and add the
    forearm and wrist muscles: Gonzalez 1997 paths (24 muscles) and MoBL paths (ANC, SUP, BRD, PT, PQ),
    all with Holzbaur 2005 parameters."""
    from pilotsim.model.osim_import import OsimModel
    hz = holzbaur_parameters()
    muscles = [m for m in model["muscles"] if m["group"] != "elbow (arm26)"]

    def seth_point(body, local_in_seth_body):
        return {"body": body, "point_m": _r(P(seth.frame_pose(poses, seth.frames[body]).apply(local_in_seth_body)))}

    # ---- arm26 TRIlat, TRImed, BRA: every path point (humerus, ulna frames = Seth's) and the TRI cylinder
    arm = OsimModel(ARM26)
    aq = arm.coordinates({"r_elbow_flex": q["elbow_flexion"]})
    aposes = arm.forward_kinematics(aq)
    amap = {"r_humerus": "humerus", "r_ulna_radius_hand": "ulna"}
    for mu in arm.muscles:
        if mu.name not in ARM26_MUSCLES:
            continue
        pts = arm.path_points(mu, aq, aposes)
        att = [seth_point(amap[p.frame.body], aposes[p.frame.body].inv().apply(x)) for p, x in pts]
        md = {"name": mu.name, "origin": att[0], "via": att[1:-1], "insertion": att[-1]}
        wraps = []
        for w in mu.wraps:
            wo = arm.wrap_objects[w]
            if wo["kind"] == "WrapCylinder":
                # the wrap frame in the arm26 body = in the Seth body (shared frames): place it through the Seth pose
                Xw_local = wo["X"]
                Xw = seth.frame_pose(poses, seth.frames[amap[wo["body"]]]) * Xw_local
                quad = wo["quadrant"].lower()
                wraps.append({"name": w, "body": amap[wo["body"]], "kind": "cylinder", "center_m": _r(P(Xw.p)),
                              "axis": _r(V(Xw.R[:, 2])), "x_axis": _r(V(Xw.R[:, 0])),
                              "radius_m": round(wo["radius"], 8),
                              "quadrant": "all" if quad in ("all", "") else quad})
            else:
                notes.append(f"APPROXIMATED: {mu.name}: wrap {w} ({wo['kind']}) dropped (backend: cylinders only)")
        if wraps:
            md["wrap"] = wraps
        md.update(F0_N=mu.F0, L0_m=round(mu.Lopt * math.cos(mu.pennation) + mu.Lts, 6),
                  V0_m_s=round(mu.vmax * mu.Lopt, 6), group="elbow (arm26)")
        dropped = [p.name for p in mu.points if not any(pp is p for pp, _ in pts)]
        notes.append(f"arm26 {mu.name}: {len(pts)} path points (conditional points inactive at the pose: "
                     f"{', '.join(dropped) or 'none'}), wraps {', '.join(w['name'] for w in wraps) or 'none'}; "
                     f"arm26 parameters (= Holzbaur 2005 F0/Lopt/Lts/pennation)")
        muscles.append(md)

    # ---- Seth's TRIlong is a straight ulna -> scapula line: OpenSim's own Seth 2019 model gives it an elbow
    # moment arm of +27.4 mm at 90 deg (a flexor beyond ~35 deg). MODELLING CHOICE: Seth's scapular origin,
    # then Holzbaur's long-head path on the humerus and ulna as arm26 has it (via points TRIlong-P2..P4 on
    # the posterior humerus, insertion TRIlong-P5 on the olecranon, the TRI cylinder), Seth's F0 and
    # L0 scaled so that l/L0 at the reference posture (elbow extended) is the source's
    tlong = next(m for m in muscles if m["name"] == "TRIlong")
    origin = tlong["origin"] if tlong["origin"]["body"] == "scapula" else tlong["insertion"]
    mu = arm.muscle("TRIlong")
    apts = arm.path_points(mu, aq, aposes)
    att = [seth_point(amap[p.frame.body], aposes[p.frame.body].inv().apply(x)) for p, x in apts
           if p.frame.body in amap]
    tri = next(w for m in muscles if m["name"] == "TRIlat" for w in m.get("wrap", []) if w["name"] == "TRI")
    l_old = float(np.linalg.norm(np.subtract(tlong["origin"]["point_m"], tlong["insertion"]["point_m"])))
    l_new = _polyline_with_wrap([origin["point_m"]] + [a["point_m"] for a in att], tri)
    tlong.update(origin=origin, via=att[:-1], insertion=att[-1], wrap=[dict(tri)],
                 L0_m=round(tlong["L0_m"] * l_new / l_old, 6))
    notes.append(f"MODELLING CHOICE: TRIlong = Seth's scapular origin + arm26's (Holzbaur's) long-head points on the "
                 f"humerus and ulna ({', '.join(p.name for p, _ in apts if p.frame.body in amap)}) + the TRI "
                 f"cylinder (Seth's straight line flexes the elbow beyond ~35 deg, +27.4 mm at 90 deg in OpenSim); "
                 f"Seth's F0, L0 scaled by {l_new / l_old:.4f} (path {l_new:.4f} m / line {l_old:.4f} m at the pose)")

    # ---- MoBL: ANC, SUP, BRD, PT, PQ (humerus, ulna, radius frames = Seth's: same joint offsets and axes)
    mob = OsimModel(mobl_path)
    mq = mob.coordinates({"elbow_flexion": q["elbow_flexion"], "pro_sup": q["pro_sup"]})
    mposes = mob.forward_kinematics(mq)
    for name in MOBL_MUSCLES:
        mu = mob.muscle(name)
        pts = mob.path_points(mu, mq, mposes)
        att = [seth_point(p.frame.body, mposes[p.frame.body].inv().apply(x)) for p, x in pts]
        md = {"name": name, "origin": att[0], "via": att[1:-1], "insertion": att[-1]}
        wraps, dropped_w = [], []
        for w in mu.wraps:
            wo = mob.wrap_objects[w]
            if wo["kind"] != "WrapCylinder":
                dropped_w.append(f"{w} ({wo['kind']})")
                continue
            Xw = seth.frame_pose(poses, seth.frames[wo["body"]]) * wo["X"]
            quad = wo["quadrant"].lower()
            quad = "all" if quad in ("all", "") else (quad if quad[0] in "+-" else "+" + quad)
            wraps.append({"name": w, "body": wo["body"], "kind": "cylinder", "center_m": _r(P(Xw.p)),
                          "axis": _r(V(Xw.R[:, 2])), "x_axis": _r(V(Xw.R[:, 0])), "radius_m": round(wo["radius"], 8),
                          "quadrant": quad})
        if wraps:
            md["wrap"] = wraps
        md.update(_holzbaur_law(name, hz), group="forearm")
        md["source"] = f"path: MoBL-ARMS {name}; parameters: Holzbaur 2005 {name}"
        inactive = [p.name for p in mu.points if not any(pp is p for pp, _ in pts)]
        moving = [p.name for p in mu.points if p.funcs is not None]
        notes.append(f"MoBL {name}: {len(pts)} points at the pose (inactive conditional: "
                     f"{', '.join(inactive) or 'none'}; moving frozen: {', '.join(moving) or 'none'}); cylinders "
                     f"{', '.join(w['name'] for w in wraps) or 'none'}"
                     + (f"; APPROXIMATED: {', '.join(dropped_w)} dropped" if dropped_w else ""))
        muscles.append(md)

    # ---- Gonzalez 1997: the wrist and extrinsic hand muscles
    zero_q = seth.coordinates(dict(POSE, elbow_flexion=0.0, pro_sup=0.0))
    Rg, tg, res, ang, gp = gonzalez_to_seth(seth, zero_q)
    zposes = seth.forward_kinematics(zero_q)
    Hz = zposes["humerus"]
    notes.append(f"Gonzalez 1997 frames -> Seth: rigid fit of the joint landmarks (elbow centre and axis, proximal "
                 f"radioulnar point and pronation axis, wrist centre) at elbow 0 / pro_sup 0 / wrist 0: residuals "
                 f"{', '.join(f'{1000 * r:.1f}' for r in res)} mm; elbow axes {ang[0]:.1f} deg, pronation axes "
                 f"{ang[1]:.1f} deg apart after the fit (the frames are NOT Holzbaur's)")
    cond = {}
    by_muscle = {}
    for r in _csv_rows("wrist_gonzalez_pathpoints.csv"):
        by_muscle.setdefault(r["muscle"], []).append(r)
    for gname, rows in by_muscle.items():
        if gname in GONZALEZ_SKIP:
            continue
        name = GONZALEZ_RENAME.get(gname, gname)
        att, skipped = [], []
        for r in rows:
            if r["point_type"] == "ConditionalPathPoint":
                c = r["condition_coordinate"]
                lo, hi = (float(v) for v in r["condition_range_rad"].split())
                if not lo <= 0.0 <= hi:  # every Gonzalez condition coordinate is 0 at the neutral wrist
                    skipped.append(r["point"])
                    continue
                cond.setdefault(name, []).append(f"{r['point']} ({c} in [{lo:g}, {hi:g}])")
            x_g = gp[r["body"]].apply(np.array([float(r[k]) for k in ("x_m", "y_m", "z_m")]))
            x_h = Rg @ x_g + tg  # Seth humerus frame, zero pose
            body = GONZALEZ_BODY.get(r["body"], "hand")
            x_ground0 = Hz.apply(x_h)
            local = zposes[body].inv().apply(x_ground0)
            att.append(seth_point(body, local))
        md = {"name": name, "origin": att[0], "via": att[1:-1], "insertion": att[-1]}
        md.update(_holzbaur_law(name, hz), group="wrist" if name in ("ECRL", "ECRB", "ECU", "FCR", "FCU", "PL")
                  else "extrinsic hand")
        md["source"] = f"path: Gonzalez 1997 {gname}; parameters: Holzbaur 2005 {name}"
        if skipped:
            notes.append(f"Gonzalez {gname}: conditional points inactive at the neutral wrist dropped: "
                         f"{', '.join(skipped)}")
        muscles.append(md)
    for name, c in cond.items():
        notes.append(f"APPROXIMATED: Gonzalez {name}: conditional point(s) active at the neutral wrist kept as fixed "
                     f"via points: {', '.join(c)}")
    notes.append("APPROXIMATED: Gonzalez's carpal, metacarpal, finger and thumb bodies are rigid with the 6-body "
                 "hand at the neutral wrist and zero finger/thumb angles (the source moves each carpal row by half the "
                 "wrist "
                 "angle; fingers extended and fixed)")
    notes.append("APPROXIMATED: Gonzalez's wrist axes (rotaxis x, z) are not the 6-body model's radiocarpal axes "
                 "(the hand frame's z and x): only the paths are taken from Gonzalez")
    model["muscles"] = muscles
    return muscles


def main(argv=None):
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true",
                    help=f"write {OUT_FULL.relative_to(ROOT)}: via points, cylinder wraps, forearm and wrist muscles")
    ap.add_argument("--mobl", default=None, help="path of MOBL_ARMS_41.osim (MoBL-ARMS, needed with --full)")
    a = ap.parse_args(argv)
    if a.full and not a.mobl:
        ap.error("--full needs --mobl PATH (MOBL_ARMS_41.osim of github aikkala/user-in-the-box @ edc205d)")
    model, notes = build(full=a.full, mobl=a.mobl)
    out = OUT_FULL if a.full else OUT
    if a.full:
        head = ["# 6-body right upper limb with its forearm and wrist muscles (issue 15), Seth et al. 2019 + arm26",
                "# + MoBL-ARMS (ANC, SUP, BRD, PT, PQ) + Gonzalez et al. 1997 paths, forearm/wrist parameters",
                "# Holzbaur 2005. GENERATED by tools/build_6body_limb.py --full --mobl MOBL_ARMS_41.osim (edit the",
                "# tool, not this file).",
                "# Notes of the transcription:"]
    else:
        head = ["# 6-body right upper limb, Seth et al. 2019 + arm26 elbow muscles (docs/methods.md 1.2).",
                "# GENERATED by tools/build_6body_limb.py from ../shared/reference/opensim (edit the tool, not this file).",
                "# Notes of the transcription:"]
    head += [f"#   {n}" for n in notes]
    out.write_text("\n".join(head) + "\n" + yaml.safe_dump(model, sort_keys=False, width=110))
    print(f"wrote {out}: {len(model['bodies'])} bodies, {len(model['joints'])} joints, {len(model['angles'])} angles, "
          f"{len(model['muscles'])} muscles")


if __name__ == "__main__":
    main()
