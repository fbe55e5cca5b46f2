"""Numbers of docs/validation.md, section "The 6-body limb with its full muscle set (issue 15)".

    python docs/make_6body_full_validation.py [--mobl MOBL_ARMS_41.osim] [--no-operating]

Prints markdown tables: maximal isometric moments of models/upper_limb_6body_seth2019_full.yaml
(and, for comparison, of the 33+3-muscle upper_limb_6body_seth2019) against the published norms
(pilotsim/data/strength/upper_limb_isometric_norms.csv) in the free limb's reference posture with
the elbow at 90 deg (the posture of Delp et al. 1996's wrist measurements) and at the
collective_left_p50_6body_full operating points (10/50/90 %); the elbow extensors' l/L0 there;
elbow, forearm and wrist moment arms against OpenSim 4 on the source models (arm26 for TRIlat,
TRImed, BRA; MoBL-ARMS for the forearm muscles and, as Holzbaur 2005's version of the Gonzalez
1997 paths, the wrist muscles). The OpenSim part needs the ``opensim`` wheel, ../shared/reference
and (for MoBL) ``--mobl``. Nothing here is fitted.
"""
from __future__ import annotations

import argparse
import csv
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pilotsim.case.load import load_case  # noqa: E402
from pilotsim.model.assembly import build_model  # noqa: E402
from pilotsim.stages.inverse import _free_arm, operating_point  # noqa: E402
from pilotsim.stages.validation import free_arm_at_elbow, max_isometric_moments, moment_arms_about  # noqa: E402

FULL = "upper_limb_6body_seth2019_full"
BASE = "upper_limb_6body_seth2019"
CASE = "collective_left_p50_6body_full"
NORMS = ROOT / "pilotsim/data/strength/upper_limb_isometric_norms.csv"
SHARED = ROOT.parent / "shared/reference/opensim"
#: the 4-body norm table's angle names -> the 6-body limb's
ANGLE = {"pronation": "pro_sup"}
ELBOW_EXTENSORS = ("TRIlong", "TRIlat", "TRImed", "ANC")
PRO_SEP = 0.5989969992844539  # Seth 2019's default pro_sup [rad] = the 6-body reference posture


def norms():
    rows = list(csv.DictReader(line for line in NORMS.open() if not line.startswith("#")))
    return [r for r in rows if ANGLE.get(r["angle"], r["angle"]) in ("elbow_flexion", "pro_sup", "wrist_flexion",
                                                                     "wrist_deviation")]


DISTAL = ("elbow_flexion", "pro_sup", "wrist_flexion", "wrist_deviation")


def strength_at(model, s, q):
    st = max_isometric_moments(model, s.muscle_lengths(q), moment_arms_about(s, q, DISTAL))
    st.angles = list(DISTAL)
    out = {}
    for r in norms():
        j = st.angles.index(ANGLE.get(r["angle"], r["angle"]))
        out[(r["direction"], r["sex"], r["mean_Nm"])] = float(st.positive[j] if int(r["sign"]) > 0 else -st.negative[j])
    return out, st


def postures(operating=True):
    """{label: (model, system, q)} for the full limb: free limb at elbow 90 deg, and the case's
    operating points."""
    out = {}
    for name in (BASE, FULL):
        model = build_model(name, side="right")
        s, q = free_arm_at_elbow(model, 90.0)
        out[(name, "elbow 90")] = (model, s, q)
    if operating:
        case = load_case(CASE)
        for pct in (10, 50, 90):
            op = operating_point(case, pct)
            out[(FULL, f"{pct} %")] = (op.model, _free_arm(op.model), op.info["inverse"].q[0])
    return out


def strength_table(ps):
    cols = list(ps)
    res = {k: strength_at(*v) for k, v in ps.items()}
    head = "| direction | norm N m (sex, n) | " + " | ".join(
        f"{'33+3' if m == BASE else 'full'} {lab}" for m, lab in cols) + " | full/norm |"
    lines = [head, "|" + "---|" * (len(cols) + 3)]
    for r in norms():
        key = (r["direction"], r["sex"], r["mean_Nm"])
        vals = [res[c][0][key] for c in cols]
        full = [v for c, v in zip(cols, vals) if c[0] == FULL]
        ratio = f"{min(full) / float(r['mean_Nm']):.2f}-{max(full) / float(r['mean_Nm']):.2f}"
        sd = f" +/- {r['sd_Nm']}" if r["sd_Nm"] else ""
        lines.append(f"| {r['direction']} | {r['mean_Nm']}{sd} ({r['sex']}, {r['n']}) | "
                     + " | ".join(f"{v:.1f}" for v in vals) + f" | {ratio} |")
    return "\n".join(lines), res


def plateau_table(ps, res):
    lines = ["| muscle | " + " | ".join(lab for m, lab in ps if m == FULL) + " |",
             "|" + "---|" * (1 + sum(1 for m, _ in ps if m == FULL))]
    for mu in ELBOW_EXTENSORS:
        xs = []
        for key, (model, _, _) in ps.items():
            if key[0] == FULL:
                xs.append(res[key][1].x[model.muscle_names.index(mu)])
        lines.append(f"| {mu} | " + " | ".join(f"{x:.3f}" for x in xs) + " |")
    return "\n".join(lines)


def opensim_moment_arms(mobl: str | None, degs=(20, 60, 90, 120)):
    """(muscle, elbow deg, coordinate) -> (model mm, OpenSim mm)."""
    from pilotsim.opensim_lib import import_opensim
    osim = import_opensim()
    model = build_model(FULL, side="right")
    idx = {c: i for i, c in enumerate(DISTAL)}
    sources = [(str(SHARED / "arm26.osim"), "r_elbow_flex", {"r_shoulder_elev": 0.0},
                {"TRIlong": "TRIlong", "TRIlat": "TRIlat", "TRImed": "TRImed", "BRA": "BRA"},
                {"elbow_flexion": "r_elbow_flex"})]
    if mobl:
        sources.append((mobl, "elbow_flexion", {"pro_sup": PRO_SEP},
                        {m: m for m in ("ANC", "SUP", "BRD", "PT", "PQ", "ECRL", "ECRB", "ECU", "FCR", "FCU", "PL")},
                        {"elbow_flexion": "elbow_flexion", "pro_sup": "pro_sup", "wrist_flexion": "flexion",
                         "wrist_deviation": "deviation"}))
    out = {}
    for deg in degs:
        s, q = free_arm_at_elbow(model, deg)
        r = moment_arms_about(s, q, DISTAL)
        for path, elbow, extra, pairs, coords in sources:
            m = osim.Model(path)
            st = m.initSystem()
            cs = m.getCoordinateSet()
            for k, v in extra.items():
                cs.get(k).setValue(st, v, False)
            cs.get(elbow).setValue(st, np.radians(deg), False)
            m.assemble(st)
            m.realizePosition(st)
            for ours, theirs in pairs.items():
                for c6, co in coords.items():
                    ro = m.getMuscles().get(theirs).computeMomentArm(st, cs.get(co))
                    out[(ours, deg, c6)] = (1000 * float(r[model.muscle_names.index(ours), idx[c6]]), 1000 * ro)
    return out


def moment_arm_table(ma):
    muscles = list(dict.fromkeys(k[0] for k in ma))
    coords = list(dict.fromkeys(k[2] for k in ma))
    degs = sorted({k[1] for k in ma})
    lines = ["| muscle | coordinate | " + " | ".join(f"{d} deg" for d in degs) + " |",
             "|" + "---|" * (2 + len(degs))]
    for mu in muscles:
        for c in coords:
            if (mu, degs[0], c) not in ma:
                continue
            vals = [ma[(mu, d, c)] for d in degs]
            if max(abs(a) for a, b in vals) < 1.0 and max(abs(b) for a, b in vals) < 1.0:
                continue
            lines.append(f"| {mu} | {c} | " + " | ".join(f"{a:.1f} / {b:.1f}" for a, b in vals) + " |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mobl", default=None)
    ap.add_argument("--no-operating", action="store_true")
    a = ap.parse_args()
    warnings.simplefilter("ignore")
    ps = postures(operating=not a.no_operating)
    table, res = strength_table(ps)
    print("## strength\n" + table + "\n")
    print("## elbow extensors l/L0\n" + plateau_table(ps, res) + "\n")
    try:
        ma = opensim_moment_arms(a.mobl)
    except ImportError:
        print("(opensim not installed: no moment-arm table)")
        return
    print("## moment arms, model / OpenSim [mm]\n" + moment_arm_table(ma))


if __name__ == "__main__":
    main()
