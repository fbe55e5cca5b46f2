"""Generate ``models/torso_spine_kitazaki1997.yaml``: seated torso and spine, 35 bodies (issue 10).

Run from the repository root::

    python tools/build_spine_model.py            # writes the model file
    python tools/build_spine_model.py --figures  # also docs/figures/spine_*.png (needs the model)

Bodies (35): head (1); C1-C7, T1-T12, L1-L5 (24) plus the sacrum/pelvis as the 25th "vertebra"
(the science brief, docs/methods.md 1.3, counts 25 vertebrae; the 25 intervertebral levels of the Kitazaki & Griffin 1997
stiffness table, HEAD-C1 ... L5-S1, then join 26 bodies in a chain); 8 viscera in front of
T10-L5; buttocks (1).

Seat contacts: besides the 6-D seat-pan element, optional backrest (L3, T5) and shoulder-belt (two
straps on T3) bushings to the seat, tagged ``contact: backrest`` / ``contact: belt``; pilotsim
builds them only when the case enables them (``seat: {backrest: true, belt: true}``). No
published values were found for them, so all their numbers are FLAGGED (one rule: the pan's
Kumar & Saran stiffness and damping per unit contact area, see ``seat_contacts``).

Every number below is either transcribed from a cited table (the ``# SOURCE`` blocks) or is a
modelling parameter WITHOUT a verified source (the ``# FLAGGED`` blocks); the generated file
repeats both in its ``notes:`` and comments. Edit this tool, not the generated file.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "models" / "torso_spine_kitazaki1997.yaml"

# ----------------------------------------------------------------------------------------- SOURCE
# Kitazaki S, Griffin MJ (1997) A modal analysis of whole-body vertical vibration, using a finite
# element model of the human body. J Sound Vib 200(1):83-103, Table 4 "axial stiffness"; as
# transcribed by hyperknot/spine-sim (MIT), whose code calls it the "Raj/Kitazaki distribution"
# (Raj & Krishnapillai 2019, doi 10.1002/cnm.3307): the cervical levels may come from Raj.
# UNVERIFIED against the paper's Table 4. [N/m], joint name = lower-upper as in the table.
AXIAL_STIFFNESS_N_M = {
    "HEAD-C1": 550000.0, "C1-C2": 300000.0, "C2-C3": 700000.0, "C3-C4": 760000.0,
    "C4-C5": 794000.0, "C5-C6": 967000.0, "C6-C7": 1014000.0, "C7-T1": 1334000.0,
    "T1-T2": 700000.0, "T2-T3": 1200000.0, "T3-T4": 1500000.0, "T4-T5": 2100000.0,
    "T5-T6": 1900000.0, "T6-T7": 1800000.0, "T7-T8": 1500000.0, "T8-T9": 1500000.0,
    "T9-T10": 1500000.0, "T10-T11": 1500000.0, "T11-T12": 1500000.0, "T12-L1": 1800000.0,
    "L1-L2": 2130000.0, "L2-L3": 2000000.0, "L3-L4": 2000000.0, "L4-L5": 1870000.0,
    "L5-S1": 1470000.0,
}
# Raj & Krishnapillai 2019: all translational (disc) damping 1200 N s/m (via hyperknot/spine-sim).
DISC_DAMPING_N_S_M = 1200.0

# Bruno AG, Bouxsein ML, Anderson DE (2015) Development and validation of a musculoskeletal model
# of the fully articulated thoracolumbar spine and rib cage. J Biomech Eng 137(8):081003
# (OpenSim "Male_Thoracolumbar_Spine_Model_FullBody_v2.0", total mass 77.97 kg), extracted by
# hyperknot/spine-sim. Masses [kg] lump the trunk tissue of each level; heights [mm] of the body
# origins above the pelvis origin (an OpenSim body origin is its joint with the body below:
# lumbar5 = L5-S1, ..., thoracic1 = T1-T2, head_neck = C7-T1).
BRUNO_TOTAL_KG = 77.97
BRUNO = [  # (body, mass_kg, origin height above the pelvis origin [mm], joint at that origin)
    ("pelvis", 8.3429, 0.0, None),
    ("L5", 2.1966, 22.0, "L5-S1"), ("L4", 2.0845, 59.0, "L4-L5"), ("L3", 2.0278, 95.7, "L3-L4"),
    ("L2", 1.9758, 132.0, "L2-L3"), ("L1", 2.0128, 164.7, "L1-L2"),
    ("T12", 1.9864, 197.7, "T12-L1"), ("T11", 1.6049, 229.5, "T11-T12"), ("T10", 1.5490, 257.9, "T10-T11"),
    ("T9", 1.3016, 286.3, "T9-T10"), ("T8", 1.2259, 311.3, "T8-T9"), ("T7", 1.2660, 335.9, "T7-T8"),
    ("T6", 1.1356, 361.7, "T6-T7"), ("T5", 1.1680, 387.0, "T5-T6"), ("T4", 1.0469, 412.3, "T4-T5"),
    ("T3", 1.1314, 435.0, "T3-T4"), ("T2", 0.9492, 454.9, "T2-T3"), ("T1", 0.89347, 472.7, "T1-T2"),
    ("head_neck", 5.4132, 493.6, "C7-T1"),
]

# de Leva P (1996) Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters. J Biomech
# 29(9):1223-1230, Table 4, male reference subjects (stature 1.741 m, mass 73.0 kg):
DELEVA_STATURE_M, DELEVA_MASS_KG = 1.741, 73.0
TRUNK2_C7_TO_HIP_M = 0.6033          # "trunk2": C7 - mid hip joint centre
HEAD2_VERTEX_TO_C7_M = 0.2429        # "head_neck (head2)": vertex - C7
HEAD_LENGTH_M, HEAD_COM_FRAC = 0.2033, 0.5976   # "head": vertex - mid gonion, CoM from vertex
HEAD_RGYR = (0.362, 0.376, 0.312)    # r_sag, r_trans, r_long / length (x, y, z; Gurchiek's reading)

# Seat interface (../shared/reference/tables/seated_interface_and_lumped_values.csv, secondary):
# Van Toen C et al. (2012) Spine 37(9):E519 (doi 10.1097/BRS.0b013e31823ecae0), buttocks tissue,
# across-subject mean; Kumar & Saran (2019) Table 2, pelvis-seat element K8/C8, upright hard seat.
BUTTOCKS_K_N_M, BUTTOCKS_C_N_S_M = 180500.0, 3130.0      # Van Toen 2012 (buttocks-pelvis here)
SEAT_K_N_M, SEAT_C_N_S_M = 101000.0, 2762.0              # Kumar & Saran 2019 (buttocks-seat here)

# ---------------------------------------------------------------------------------------- FLAGGED
# Modelling parameters WITHOUT a verified source. Each is repeated in the model file's notes.
FLAGGED = {
    "hip_jc_m": (np.array([0.0, 0.0, 0.09]),
                 "mid hip joint centre 9 cm above the seat-pan surface, above the seat origin"),
    "l5s1_from_hip_m": (np.array([-0.05, 0.0, 0.10]),
                        "L5-S1 joint 5 cm posterior, 10 cm superior of the mid hip joint centre (seated pelvis)"),
    "kyphosis_m": (0.03, "thoracolumbar curve: posterior bulge A sin(pi u) of the L5-S1..C7-T1 chord, "
                         "A = 3 cm (seated, flattened lordosis)"),
    "head_com_forward_m": (0.04, "head CoM 4 cm anterior of the C7-T1 joint"),
    "head_c1_from_head_com_m": (np.array([-0.01, 0.0, -0.03]),
                                "occipital condyles (HEAD-C1 joint) 1 cm posterior, 3 cm inferior of the head CoM"),
    "neck_mass_fraction": (0.20, "share of Bruno's head_neck mass given to C1-C7 (equal per level); "
                                 "the rest is the head"),
    "viscera_mass_fraction": (0.50, "share of the Bruno T10-L5 level masses moved to the viscera body "
                                    "of that level (total mass unchanged)"),
    "viscera_forward_m": (0.08, "viscera CoM 8 cm anterior of the spine curve at its level"),
    "buttocks_mass_fraction": (0.25, "share of the Bruno pelvis mass moved to the buttocks body "
                                     "(gluteal soft tissue under the pelvis)"),
    "trunk_section_m": ((0.20, 0.30), "vertebral level inertia: uniform box, 0.20 m deep x 0.30 m wide x "
                                      "level height"),
    "viscera_radius_m": (0.05, "viscera inertia: uniform sphere of radius 5 cm"),
    "rot_stiffness_n_m_rad": ({"C": 200.0, "T": 3000.0, "L": 3000.0, "HEAD": 200.0},
                              "intervertebral rotational stiffness (all 3 axes, equal), by region: "
                              "stands for disc, ligaments AND the muscle tone that keeps the seated "
                              "spine upright; no per-level source available here"),
    "rot_damping_s": (0.02, "intervertebral rotational damping = rot. stiffness x 0.02 s"),
    "viscera_f_hz": (6.0, "vertebra-viscera and viscera-viscera translational stiffness set so that one "
                          "viscera mass on one element resonates at 6 Hz"),
    "viscera_zeta": (0.3, "damping ratio of the same elements"),
    "seat_shear_fraction": (0.5, "buttocks-seat fore-aft/lateral stiffness and damping = 0.5 x vertical"),
    "contact_patch_m": ((0.30, 0.35), "seat contact patch 0.30 m (fore-aft) x 0.35 m (lateral): "
                                      "rotational stiffness of a uniform spring bed, k_z L^2/12"),
    "it_height_m": (0.04, "pelvis-buttocks interface (ischial tuberosities) 4 cm above the seat surface"),
    # ---- seat contacts (issue 10 part 2), built only when a case enables them (seat: {backrest, belt})
    "backrest_levels": (("L3", "T5"), "backrest contact bodies: a lumbar (L3, mid-lumbar) and a thoracic (T5) "
                                      "contact; the levels of the lumbar and thoracic supports of Yang, Qiu & "
                                      "Griffin's backrest apparent-mass study (thoracic support at T5 seen in its "
                                      "abstract; the lumbar level not legible there, L3 chosen here)"),
    "backrest_depth_m": (0.06, "contact point 6 cm posterior of the spine curve at the level's centre, along the "
                               "local sagittal normal (vertebral body + spinous process + skin)"),
    "backrest_patch_m": (((0.30, 0.10), (0.30, 0.15)),
                         "backrest contact patches (width y x height z): lumbar 0.30 x 0.10 m, thoracic 0.30 x "
                         "0.15 m"),
    "contact_stiffness_rule": ("pan", "backrest and belt normal stiffness = the seat pan's vertical stiffness per "
                                      "unit contact area (Kumar & Saran K8 over the 0.30 x 0.35 m pan patch, "
                                      "0.962 MN/m^3) x the patch area; damping = stiffness x C8/K8 (0.0273 s); "
                                      "shear = seat_shear_fraction x normal; rotations of a patch k L^2/12 as "
                                      "for the pan. No published backrest/belt value was found (docs/fullpilot.md)"),
    "belt_body": ("T3", "shoulder-belt (harness) elements act on T3, the body that carries the shoulder girdle "
                        "in the composed full-pilot models"),
    "belt_lateral_m": (0.15, "one strap over each shoulder, 15 cm left and right of the midline, at T3's centre "
                             "(the reference posture of the strap-shoulder contact)"),
    "belt_patch_m": ((0.05, 0.15), "strap contact patch 0.05 m wide x 0.15 m long per strap: fore-aft and "
                                   "vertical stiffness from the area rule, lateral = seat_shear_fraction x that; "
                                   "a linear element stands for a pretensioned strap (no slack, no pretension force)"),
}


def F(key):
    return FLAGGED[key][0]


def spine_geometry():
    """Joint positions (model frame, x forward, z up, origin on the seat pan) and body CoMs."""
    H = F("hip_jc_m")
    ls = H + F("l5s1_from_hip_m")
    # C7-T1 on the chord from the hip joint centre at the de Leva trunk2 length, upright trunk
    dx = ls[0] - H[0]
    c7 = H + np.array([dx, 0.0, math.sqrt(TRUNK2_C7_TO_HIP_M ** 2 - dx ** 2)])
    h = {j: hh for (_, _, hh, j) in BRUNO if j}
    h0, h1 = h["L5-S1"], h["C7-T1"]
    joints = {}
    A = F("kyphosis_m")
    for j, hh in h.items():
        u = (hh - h0) / (h1 - h0)
        p = ls + u * (c7 - ls)
        p[0] -= A * math.sin(math.pi * u)
        joints[j] = p
    head_com = np.array([c7[0] + F("head_com_forward_m"), 0.0,
                         c7[2] + HEAD2_VERTEX_TO_C7_M - HEAD_COM_FRAC * HEAD_LENGTH_M])
    hc1 = head_com + F("head_c1_from_head_com_m")
    cerv = ["C7-T1", "C6-C7", "C5-C6", "C4-C5", "C3-C4", "C2-C3", "C1-C2", "HEAD-C1"]
    for k, j in enumerate(cerv):
        joints[j] = c7 + k / 7.0 * (hc1 - c7)
    return H, joints, head_com


CHAIN = ["pelvis", "L5", "L4", "L3", "L2", "L1", "T12", "T11", "T10", "T9", "T8", "T7", "T6", "T5",
         "T4", "T3", "T2", "T1", "C7", "C6", "C5", "C4", "C3", "C2", "C1", "head"]
VISCERA_LEVELS = ["T10", "T11", "T12", "L1", "L2", "L3", "L4", "L5"]


def level_joint(lower: str, upper: str) -> str:
    """Table name of the joint between two chain bodies."""
    lo = "S1" if lower == "pelvis" else lower
    up = "HEAD" if upper == "head" else upper
    return f"{up}-{lo}" if up != "HEAD" else "HEAD-C1"


def build():
    H, J, head_com = spine_geometry()
    kscale = DELEVA_MASS_KG / BRUNO_TOTAL_KG
    bruno_mass = {b: m * kscale for (b, m, _, _) in BRUNO}
    names = CHAIN
    # joint below / above each chain body
    below = {names[i]: level_joint(names[i - 1], names[i]) for i in range(1, len(names))}
    above = {names[i]: level_joint(names[i], names[i + 1]) for i in range(len(names) - 1)}
    bodies = []
    fvis = F("viscera_mass_fraction")
    dep, wid = F("trunk_section_m")

    def box(m, hgt):
        return [m / 12 * (wid ** 2 + hgt ** 2), m / 12 * (dep ** 2 + hgt ** 2), m / 12 * (dep ** 2 + wid ** 2)]

    # pelvis (sacrum): CoM midway between the hip joint centre and L5-S1
    m_pelvis_total = bruno_mass["pelvis"]
    m_butt = F("buttocks_mass_fraction") * m_pelvis_total
    it = np.array([H[0], 0.0, F("it_height_m")])
    pc = 0.5 * (H + J["L5-S1"])
    bodies.append(dict(name="pelvis", mass=m_pelvis_total - m_butt, com=pc,
                       inertia=box(m_pelvis_total - m_butt, 0.15),
                       points={"L5-S1": J["L5-S1"], "hip_jc": H, "ischial": it},
                       src="Bruno 2015 pelvis x 73/77.97, minus the buttocks share (FLAGGED)"))
    viscera = []
    neck_m = F("neck_mass_fraction") * bruno_mass["head_neck"]
    for b in names[1:-1]:
        p0, p1 = J[below[b]], J[above[b]]
        com = 0.5 * (p0 + p1)
        if b.startswith("C"):
            m = neck_m / 7.0
            src = f"Bruno 2015 head_neck x 73/77.97 x {F('neck_mass_fraction')} / 7 (FLAGGED split)"
        else:
            m = bruno_mass[b]
            src = f"Bruno 2015 {b} x 73/77.97"
            if b in VISCERA_LEVELS:
                mv = fvis * m
                m -= mv
                src += f" x {1 - fvis} (rest: viscera, FLAGGED)"
                t = (p1 - p0) / np.linalg.norm(p1 - p0)
                n = np.array([t[2], 0.0, -t[0]])  # anterior normal in the sagittal plane
                viscera.append(dict(name=f"viscera_{b}", mass=mv, com=com + F("viscera_forward_m") * n,
                                    inertia=[0.4 * mv * F("viscera_radius_m") ** 2] * 3, points={}, level=b,
                                    src=f"Bruno 2015 {b} x 73/77.97 x {fvis} (FLAGGED split)"))
        hgt = float(np.linalg.norm(p1 - p0))
        bodies.append(dict(name=b, mass=m, com=com, inertia=box(m, hgt),
                           points={below[b]: p0, above[b]: p1}, src=src))
    m_head = bruno_mass["head_neck"] - neck_m
    L = HEAD_LENGTH_M
    bodies.append(dict(name="head", mass=m_head, com=head_com,
                       inertia=[m_head * (r * L) ** 2 for r in HEAD_RGYR], points={"HEAD-C1": J["HEAD-C1"]},
                       src=f"Bruno 2015 head_neck x 73/77.97 x {1 - F('neck_mass_fraction')}; inertia de Leva 1996 head"))
    bodies += viscera
    bodies.append(dict(name="buttocks", mass=m_butt, com=np.array([H[0], 0.0, 0.5 * F("it_height_m")]),
                       inertia=box(m_butt, F("it_height_m")), points={"seat": np.array([H[0], 0.0, 0.0]),
                                                                      "ischial": it},
                       src="Bruno 2015 pelvis x 73/77.97 x buttocks share (FLAGGED)"))

    # ---- joints
    joints = []
    kr = F("rot_stiffness_n_m_rad")
    for i in range(1, len(names)):
        lo, up = names[i - 1], names[i]
        jn = level_joint(lo, up)
        p = J[jn]
        # local spine tangent: towards the next joint up (or from the previous one at the top)
        jn_up = above.get(up)
        q = J[jn_up] if jn_up else head_com
        t = (q - p) / np.linalg.norm(q - p)
        n = np.array([t[2], 0.0, -t[0]])
        region = "HEAD" if up == "head" else up[0]
        kax = AXIAL_STIFFNESS_N_M[jn]
        k_r = kr["L" if region == "L" else region]
        c_r = k_r * F("rot_damping_s")
        joints.append(dict(name=f"iv_{jn}", type="generic", parent=lo, child=up, pos=p,
                           locked=[1, 1, 0, 0, 0, 0], axes=[n, np.array([0.0, 1.0, 0.0]), t],
                           comment="AP (x') and lateral (y') relative translation locked; axial z' free"))
        joints.append(dict(name=f"disc_{jn}", type="bushing", parent=lo, child=up, pos=p,
                           stiffness=[kax] * 3 + [k_r] * 3, damping=[DISC_DAMPING_N_S_M] * 3 + [c_r] * 3,
                           comment=f"axial {kax:.4g} N/m (Kitazaki 1997 T4 {jn}); isotropic translation "
                                   f"= axial because the other two are locked; rotation FLAGGED"))
    w = 2 * math.pi * F("viscera_f_hz")
    zeta = F("viscera_zeta")
    prev = None
    for v in viscera:
        k = v["mass"] * w ** 2
        c = 2 * zeta * v["mass"] * w
        joints.append(dict(name=f"vv_lock_{v['level']}", type="generic", parent=v["level"], child=v["name"],
                           pos=v["com"], locked=[0, 0, 0, 1, 1, 1], axes=None,
                           comment="vertebra-viscera: all relative rotations locked"))
        joints.append(dict(name=f"vv_spring_{v['level']}", type="bushing", parent=v["level"], child=v["name"],
                           pos=v["com"], stiffness=[k] * 3 + [0.0] * 3, damping=[c] * 3 + [0.0] * 3,
                           comment="vertebra-viscera translations (FLAGGED values)"))
        if prev is not None:
            mid = 0.5 * (prev["com"] + v["com"])
            joints.append(dict(name=f"visc_{prev['level']}_{v['level']}", type="bushing", parent=prev["name"],
                               child=v["name"], pos=mid, stiffness=[k] * 3 + [0.0] * 3,
                               damping=[c] * 3 + [0.0] * 3, comment="viscera-viscera translations (FLAGGED values)"))
        prev = v
    Lx, Ly = F("contact_patch_m")
    joints.append(dict(name="buttocks_pelvis_lock", type="generic", parent="pelvis", child="buttocks", pos=it,
                       locked=[1, 1, 0, 1, 0, 1], axes=None,
                       comment="all relative motions locked except vertical translation and pitch"))
    joints.append(dict(name="buttocks_pelvis", type="bushing", parent="pelvis", child="buttocks", pos=it,
                       stiffness=[0.0, 0.0, BUTTOCKS_K_N_M, 0.0, BUTTOCKS_K_N_M * Lx ** 2 / 12, 0.0],
                       damping=[0.0, 0.0, BUTTOCKS_C_N_S_M, 0.0, BUTTOCKS_C_N_S_M * Lx ** 2 / 12, 0.0],
                       comment="Van Toen 2012 buttocks tissue (vertical); pitch = k L_x^2/12 (FLAGGED patch)"))
    s = F("seat_shear_fraction")
    kz, cz = SEAT_K_N_M, SEAT_C_N_S_M
    joints.append(dict(name="seat_pan", type="bushing", parent="base", child="buttocks", pos=np.array([H[0], 0, 0]),
                       stiffness=[s * kz, s * kz, kz, kz * Ly ** 2 / 12, kz * Lx ** 2 / 12, s * kz * (Lx ** 2 + Ly ** 2) / 12],
                       damping=[s * cz, s * cz, cz, cz * Ly ** 2 / 12, cz * Lx ** 2 / 12, s * cz * (Lx ** 2 + Ly ** 2) / 12],
                       comment="Kumar & Saran 2019 K8/C8 (vertical); shear and rotations FLAGGED"))
    joints += seat_contacts(J, bodies)
    return bodies, joints


def contact_stiffness_per_area() -> tuple[float, float]:
    """(normal stiffness per unit contact area [N/m^3], damping/stiffness [s]) of the FLAGGED rule
    ``contact_stiffness_rule``: the seat pan's (Kumar & Saran 2019 K8/C8 over the FLAGGED pan patch)."""
    Lx, Ly = F("contact_patch_m")
    return SEAT_K_N_M / (Lx * Ly), SEAT_C_N_S_M / SEAT_K_N_M


def seat_contacts(J, bodies) -> list:
    """Backrest (tag ``contact: backrest``) and shoulder-belt (``contact: belt``) bushings from the
    seat (``base``) to the trunk, all FLAGGED (no published values found). Unloaded in the reference
    posture like every element of the model, so the seated equilibrium shares the weight between
    pan, backrest and belt."""
    kA, tau = contact_stiffness_per_area()
    s = F("seat_shear_fraction")
    com = {b["name"]: np.asarray(b["com"], float) for b in bodies}
    out = []
    idx = {b: i for i, b in enumerate(CHAIN)}
    for level, (w, h) in zip(F("backrest_levels"), F("backrest_patch_m")):
        lo, up = CHAIN[idx[level] - 1], CHAIN[idx[level] + 1]
        p0, p1 = J[level_joint(lo, level)], J[level_joint(level, up)]
        t = (p1 - p0) / np.linalg.norm(p1 - p0)
        n = np.array([t[2], 0.0, -t[0]])  # anterior normal
        p = 0.5 * (p0 + p1) - F("backrest_depth_m") * n
        kn = kA * w * h
        # normal = fore-aft (x); shear = lateral (y) and vertical (z); rotations k L^2/12 of the patch
        k = [kn, s * kn, s * kn, s * kn * (w ** 2 + h ** 2) / 12, kn * h ** 2 / 12, kn * w ** 2 / 12]
        out.append(dict(name=f"backrest_{level}", type="bushing", parent="base", child=level, pos=p,
                        stiffness=k, damping=[tau * x for x in k], contact="backrest",
                        comment=f"backrest at {level}: {w} x {h} m patch, area rule (FLAGGED; "
                                f"{kn:.4g} N/m normal)"))
    w, L = F("belt_patch_m")
    kn = kA * w * L
    c = com[F("belt_body")]
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        p = c + np.array([0.0, sgn * F("belt_lateral_m"), 0.0])
        k = [kn, s * kn, kn, 0.0, 0.0, 0.0]
        out.append(dict(name=f"belt_{side}", type="bushing", parent="base", child=F("belt_body"), pos=p,
                        stiffness=k, damping=[tau * x for x in k], contact="belt",
                        comment=f"shoulder strap ({side}) on {F('belt_body')}: fore-aft and vertical {kn:.4g} N/m "
                                "(area rule, FLAGGED)"))
    return out


def _v(x, nd=6):
    return "[" + ", ".join(f"{float(v):.{nd}g}" if abs(v) > 1e-15 else "0.0" for v in x) + "]"


def write(path=OUT):
    bodies, joints = build()
    total = sum(b["mass"] for b in bodies)
    def val(x):
        return _v(x) if isinstance(x, np.ndarray) else str(x)
    flagged = "\n".join(f"  - FLAGGED {k} = {val(v[0])}: {v[1]}" for k, v in FLAGGED.items())
    lines = [
        "# Seated torso and spine, 35 bodies (docs/methods.md 1.3, issue 10 part 2).",
        "# GENERATED by tools/build_spine_model.py: edit the tool, not this file.",
        "# Frame: x forward, y left, z up; origin on the seat-pan surface below the hip joint centres.",
        "# Bodies: head, C1-C7, T1-T12, L1-L5, pelvis/sacrum (25th 'vertebra'), 8 viscera (T10-L5), buttocks.",
        "name: torso_spine_kitazaki1997",
        "description: >-",
        "  Seated torso/spine: 26-body chain pelvis-L5-...-T1-C7-...-C1-head with intervertebral joints",
        "  (antero-posterior and lateral translations locked, axial + rotations viscoelastic), 8 viscera",
        "  (rotations locked to their vertebra, translations viscoelastic, chained viscera-viscera),",
        "  buttocks (vertical + pitch relative to the pelvis, viscoelastic) on a 6-D seat-pan element;",
        "  optional backrest (L3, T5) and shoulder-belt (T3) elements to the seat, switched by the case.",
        "citation: >-",
        "  Kitazaki S, Griffin MJ (1997) J Sound Vib 200(1):83-103 (axial stiffness per level, Table 4,",
        "  secondary transcription; cervical levels possibly Raj & Krishnapillai 2019 doi 10.1002/cnm.3307);",
        "  Bruno AG, Bouxsein ML, Anderson DE (2015) J Biomech Eng 137(8):081003 (segment masses, level",
        "  heights); de Leva P (1996) J Biomech 29(9):1223-1230 Table 4 (trunk2 and head lengths, head",
        "  inertia); Van Toen C et al. (2012) Spine (buttocks tissue k, c); Kumar & Saran (2019) Table 2",
        "  (pelvis-seat K8, C8); Raj & Krishnapillai 2019 (disc damping 1200 N s/m).",
        "notes: |-",
        f"  Masses: Bruno 2015 x {DELEVA_MASS_KG}/{BRUNO_TOTAL_KG} (scaled to the de Leva reference male);",
        f"  total {total:.3f} kg (no arms, no thighs: the seat carries only this torso).",
        "  Level heights: Bruno 2015 body-origin heights, mapped linearly onto the chord L5-S1 .. C7-T1",
        "  whose upper end lies at the de Leva trunk2 length (C7 - mid hip JC, 0.6033 m) from the hip JC.",
        "  Intervertebral bushings: the translational stiffness is isotropic (= the axial value) because",
        "  the joint locks the other two translations in the local spine frame; rotational stiffness is",
        "  equal about the three axes so that the model-axis bushing is frame independent.",
        "  UNVERIFIED (secondary transcription): the axial stiffness table, the seat-interface values.",
        "  Seat contacts: the bushings tagged 'contact: backrest' (lumbar L3 and thoracic T5 to the seat back)",
        "  and 'contact: belt' (one shoulder strap each side, on T3) are built only when the case enables",
        "  them (seat: {backrest: true, belt: true}); without them the seat pan carries the whole weight.",
        "  All their values are FLAGGED (area rule from the pan's Kumar & Saran K8/C8; see below).",
        "  Parameters WITHOUT a verified source (modelling choices, to be identified or replaced):",
        flagged,
        "side: left",
        f"reference_subject: {{sex: male, stature_m: {DELEVA_STATURE_M}, body_mass_kg: {DELEVA_MASS_KG},",
        "                    source: \"de Leva 1996 reference male (geometry); Bruno 2015 masses scaled to 73.0 kg\"}",
        "bodies:",
    ]
    for b in bodies:
        lines.append(f"  # {b['src']}")
        pts = ", ".join(f"{k}: {_v(v)}" for k, v in b["points"].items())
        lines.append(f"  - {{name: {b['name']}, mass_kg: {b['mass']:.6g}, com_m: {_v(b['com'])},")
        lines.append(f"     inertia_kg_m2: {_v(b['inertia'])}, points: {{{pts}}}}}")
    lines.append("joints:")
    for j in joints:
        lines.append(f"  # {j['comment']}")
        head = f"  - {{name: {j['name']}, type: {j['type']}, parent: {j['parent']}, child: {j['child']}, position_m: {_v(j['pos'])},"
        if j["type"] == "generic":
            ax = "" if j["axes"] is None else ", axes: [" + ", ".join(_v(a) for a in j["axes"]) + "]"
            lines.append(head)
            lines.append(f"     locked: {j['locked']}{ax}}}")
        else:
            lines.append(head)
            lines.append(f"     stiffness: {_v(j['stiffness'])},")
            tag = f", contact: {j['contact']}" if j.get("contact") else ""
            lines.append(f"     damping: {_v(j['damping'])}{tag}}}")
    lines.append("markers:")
    lines.append("  - {name: head_com, body: head, point_m: " + _v(next(b for b in bodies if b['name'] == 'head')['com']) + "}")
    path.write_text("\n".join(lines) + "\n")
    return path, len(bodies), len(joints), total


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figures", action="store_true", help="also write docs/figures/spine_*.png")
    args = ap.parse_args(argv)
    path, nb, nj, total = write()
    print(f"wrote {path.relative_to(ROOT)}: {nb} bodies, {nj} joints, {total:.3f} kg")
    if args.figures:
        make_figures()


def make_figures():
    """Seated-body responses (docs/figures/spine_*.png)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pilotsim.stages.wholebody import seated_response

    res = seated_response("torso_spine_kitazaki1997")
    f = res.freqs_hz
    figdir = ROOT / "docs" / "figures"
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax[0].plot(f, np.abs(res.apparent_mass_z))
    ax[0].axvspan(4, 6, color="0.9", label="4-6 Hz (seated humans, Fairley & Griffin 1989)")
    ax[0].set_ylabel("|vertical apparent mass| [kg]")
    ax[0].legend()
    ax[1].plot(f, np.degrees(np.angle(res.apparent_mass_z)))
    ax[1].set_ylabel("phase [deg]")
    ax[1].set_xlabel("frequency [Hz]")
    ax[0].set_title(f"torso_spine_kitazaki1997: vertical apparent mass (peak {res.am_peak_hz:.2f} Hz)")
    for a in ax:
        a.grid(True, which="both", alpha=0.4)
        a.set_xscale("log")
    fig.tight_layout()
    fig.savefig(figdir / "spine_apparent_mass.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(f, np.abs(res.T_zz), label="vertical seat -> head vertical")
    ax.plot(f, np.abs(res.T_zx), label="vertical seat -> head fore-aft")
    ax.plot(f, np.abs(res.T_xx), label="fore-aft seat -> head fore-aft")
    ax.axvspan(4, 6, color="0.9")
    ax.set_xscale("log")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|transmissibility| [-]")
    ax.set_title(f"seat-to-head transmissibility (vertical peak {res.tzz_peak_hz:.2f} Hz)")
    ax.grid(True, which="both", alpha=0.4)
    ax.legend()
    fig.tight_layout()
    fig.savefig(figdir / "spine_transmissibility.png", dpi=110)
    plt.close(fig)

    # seat contacts: seat-pan only vs backrest vs backrest + shoulder belt
    variants = [((), "seat pan only", "C0", "-"), (("backrest",), "+ backrest (L3, T5)", "C3", "--"),
                (("backrest", "belt"), "+ backrest + shoulder belt (T3)", "C2", "-.")]
    fig, ax = plt.subplots(3, 1, figsize=(7, 8.5), sharex=True)
    for contacts, label, col, ls in variants:
        r = res if not contacts else seated_response("torso_spine_kitazaki1997", contacts=contacts)
        ax[0].plot(r.freqs_hz, np.abs(r.apparent_mass_z), color=col, ls=ls,
                   label=f"{label}: peak {r.am_peak_hz:.2f} Hz")
        ax[1].plot(r.freqs_hz, np.abs(r.T_zz), color=col, ls=ls)
        ax[2].plot(r.freqs_hz, np.abs(r.T_xx), color=col, ls=ls)
    ax[0].set_ylabel("|vertical apparent mass| kg\n(pan + backrest + belt)")
    ax[1].set_ylabel("|T_zz| seat z -> head z")
    ax[2].set_ylabel("|T_xx| seat x -> head x")
    ax[2].set_xlabel("frequency [Hz]")
    ax[0].legend(fontsize=8)
    ax[0].set_title("seat contacts (FLAGGED values): whole-body responses")
    for a in ax:
        a.set_xscale("log")
        a.grid(True, which="both", alpha=0.4)
    fig.tight_layout()
    fig.savefig(figdir / "spine_seat_contacts.png", dpi=110)
    plt.close(fig)

    # geometry: sagittal view of the reference posture
    bodies, joints = build()
    fig, ax = plt.subplots(figsize=(4, 7))
    for b in bodies:
        c = b["com"]
        mk = "s" if b["name"].startswith("viscera") else "o"
        ax.plot(c[0], c[2], mk, ms=3 + 1.5 * b["mass"])
    for j in joints:
        if j["type"] == "generic" and j["name"].startswith("iv_"):
            ax.plot(j["pos"][0], j["pos"][2], "k+", ms=5)
    for j in joints:
        if j.get("contact"):
            mk, col = ("s", "C3") if j["contact"] == "backrest" else ("^", "C2")
            ax.plot(j["pos"][0], j["pos"][2], mk, color=col, ms=6, mfc="none")
    ax.plot([], [], "s", color="C3", mfc="none", label="backrest contacts")
    ax.plot([], [], "^", color="C2", mfc="none", label="belt (both straps)")
    ax.legend(fontsize=7, loc="lower right")
    ax.axhline(0, color="k", lw=2)
    ax.set_aspect("equal")
    ax.set_xlabel("x forward [m]")
    ax.set_ylabel("z up [m]")
    ax.set_title("reference posture (CoMs; + joints)")
    fig.tight_layout()
    fig.savefig(figdir / "spine_geometry.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
