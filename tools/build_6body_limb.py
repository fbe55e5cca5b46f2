"""Write models/upper_limb_6body_seth2019.yaml: the 6-body right upper limb of docs/methods.md 1.2.

Developer tool; needs ../shared/reference/opensim/{ThoracoscapularShoulderModel,arm26}.osim.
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
- sternoclavicular: the source's 2-rotation joint (no axial clavicle rotation) -> spherical;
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


def build(coords: dict | None = None):
    """Model dict and a list of notes, at the reference posture POSE (+ ``coords``)."""
    seth = OsimModel(SETH)
    arm = OsimModel(ARM26)
    pose = dict(POSE, **(coords or {}))
    # free_locked / rescale_l0=False: the import as the shipped model file was generated (Seth 2019 locks
    # elbow_flexion and pro_sup; its straight-line L0 not rescaled); issue 15 changed these defaults and the law
    model, rep = to_model_dict(seth, coords=pose, straight_lines=True, base="thorax", origin="sternoclavicular",
                               name="upper_limb_6body_seth2019", free_locked=True, rescale_l0=False,
                               law="pennestri2007")  # the shipped limb keeps the Pennestri law (issue 15)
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

    # sternoclavicular -> spherical; acromioclavicular (PointConstraint AC) -> spherical
    sc = joints["sternoclavicular"]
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

    # ---- 13 motor angles
    for nm, parent, child in (("sc", "base", "clavicle"), ("ac", "clavicle", "scapula")):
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
        if mu.name not in ARM26_MUSCLES:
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

    # grip point as in the 4-body model (models/upper_limb_pennestri2007.yaml: 0.07 m distal to the
    # wrist centre on the hand's long axis; a modelling choice of that model). The long axis is the
    # source hand frame's -y (OpenSim arm frames: y proximal), i.e. -(axis1 x axis2) of the wrist.
    hand = next(b for b in model["bodies"] if b["name"] == "hand")
    e_long = -np.cross(a1, a2) / np.linalg.norm(np.cross(a1, a2))
    hand["points"]["grip"] = _r(P(wrist) + GRIP_FROM_WRIST_M * e_long)
    notes.append(f"grip: {GRIP_FROM_WRIST_M} m distal to the radiocarpal centre on the hand's long axis (source hand "
                 f"frame -y), as the 4-body model's grip")
    model.update(
        description=("6-body right upper limb (clavicle, scapula, humerus, ulna, radius, hand) on the thorax "
                     "(base): spherical sternoclavicular and acromioclavicular joints, 6-D scapulothoracic bushing, "
                     "spherical glenohumeral, revolute humeroulnar, spherical humeroradial, point-on-line "
                     "radioulnar, universal radiocarpal (docs/methods.md 1.2: 36 coordinates, 13 DOF); 36 straight-line "
                     "muscles (Seth 2019: 33, arm26: TRIlat, TRImed, BRA)."),
        citation=("Seth A, Dong M, Matias R, Delp S (2019) Muscle contributions to upper-extremity movement and work "
                  "from a musculoskeletal model of the human shoulder. Front Neurorobot 13:90 "
                  "(ThoracoscapularShoulderModel.osim, opensim-core; parameters from van der Helm 1994 and Klein "
                  "Breteler et al. 1999). Elbow muscles TRIlat, TRImed, BRA: arm26 (opensim-models), The OpenSim "
                  "Development Team (Reinbolt J, Seth A, Habib A, Hamner S) adapted from Holzbaur KRS, Murray WM, "
                  "Delp SL (2005) Ann Biomed Eng 33:829-840; CC BY 3.0."),
        side="right",
        reference_subject={"sex": "male", "stature_m": 1.741, "body_mass_kg": 73.0,
                           "source": ("ASSUMED: the source models do not state the subject's stature and mass "
                                      "(Holzbaur 2005 geometry: a 50th-percentile male); de Leva 1996 reference "
                                      "male used as in upper_limb_pennestri2007")},
        joints=out_joints, angles=out_angles, grip={"body": "hand", "point_m": "grip"},
    )
    model["notes"] = " | ".join(notes)
    return _plain(model), notes


def main():
    model, notes = build()
    head = ["# 6-body right upper limb, Seth et al. 2019 + arm26 elbow muscles (docs/methods.md 1.2).",
            "# GENERATED by tools/build_6body_limb.py from ../shared/reference/opensim (edit the tool, not this file).",
            "# Notes of the transcription:"] + [f"#   {n}" for n in notes]
    OUT.write_text("\n".join(head) + "\n" + yaml.safe_dump(model, sort_keys=False, width=110))
    print(f"wrote {OUT}: {len(model['bodies'])} bodies, {len(model['joints'])} joints, {len(model['angles'])} angles, "
          f"{len(model['muscles'])} muscles")


if __name__ == "__main__":
    main()
