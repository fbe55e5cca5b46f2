"""Numbers of docs/validation.md "Passive shoulder moments": the default arm's passive joint moments
(every muscle at a = 0, no gravity) over a posture grid, per muscle, against the Seth et al. 2019
thoracoscapular model in OpenSim (the opensim wheel; shoulder girdle at its default pose, the
humerus placed by the same thorax-fixed angles; pilotsim/stages/passive.py), and at the elbow
against OpenSim's arm26 (Holzbaur 2005 elbow muscles).
Usage: python benchmarks/passive_moments.py [CASE] (default cases/collective_left_p50.yaml; needs
../shared/reference/opensim/ThoracoscapularShoulderModel.osim and arm26.osim for the OpenSim
columns). About 15 s on the 2-core machine under load."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SETH = ROOT.parent / "shared" / "reference" / "opensim" / "ThoracoscapularShoulderModel.osim"
ARM26 = ROOT.parent / "shared" / "reference" / "opensim" / "arm26.osim"
ELBOW_DEG = (0, 20, 45, 90, 130)
#: (flexion, abduction, rotation, elbow) deg; the other angles at the reference posture (abduction
#: below 90 deg: the Cardan sequence is singular there; rotations that Seth's axial_rot range
#: [-90, 90] deg reaches: no external rotation with the arm raised, internal up to ~25 deg hanging)
GRID = ([(f, 0, 0, 90) for f in (0, 30, 60, 90, 120, 140)] + [(0, a, 0, 90) for a in (30, 60, 80)]
        + [(0, 0, r, 90) for r in (-45, 20)] + [(90, 0, r, 90) for r in (20, 45)]
        + [(45, 45, 0, 90)] + [(0, 0, 0, e) for e in (20, 130)])
ANG = ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion")


def main(argv=None):
    from pilotsim.case.load import load_case
    from pilotsim.stages.passive import (ARM26_COUNTERPART, SETH_COUNTERPART, Arm26Elbow, SethShoulder, grouped,
                                         pilotsim_passive)

    argv = sys.argv[1:] if argv is None else argv
    case = load_case(argv[0] if argv else str(ROOT / "cases/collective_left_p50.yaml"))
    seth = None
    if SETH.exists():
        try:
            seth = SethShoulder(SETH)
        except ImportError:
            print("opensim wheel not installed: pilotsim columns only")
    t0 = time.perf_counter()
    rows = []
    for f, a, r, e in GRID:
        p = pilotsim_passive(case, dict(zip(ANG, (f, a, r, e))))
        o = seth.passive(f, a, r, e) if seth else None
        rows.append(((f, a, r, e), p, o))
    print(f"{len(GRID)} postures in {time.perf_counter() - t0:.1f} s")
    print("\nTotal passive moments [N m] (pilotsim / Seth 2019), + = increases the angle")
    print("| flex | abd | rot | elbow | M_flex | M_abd | M_rot | M_elbow | pilotsim largest about flexion (N m, l/L0) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for post, p, o in rows:
        cells = [f"{p.about(n):.1f} / {o.about(n):.1f}" if o else f"{p.about(n):.1f}" for n in ANG]
        top = ", ".join(f"{n} {v:.1f} ({x:.2f})" for n, v, x in p.top("shoulder_flexion", 2))
        print("| " + " | ".join(str(v) for v in post) + " | " + " | ".join(cells) + f" | {top} |")
    if seth:
        print("\nPer corresponding muscle, moment about flexion [N m] (pilotsim / Seth), flexion grid; "
              "x = pilotsim l/L0 ; Seth l/(Lopt cos a + Lts) F0-weighted")
        flex = [row for row in rows if row[0][1:] == (0, 0, 90)]
        print("| muscle | " + " | ".join(f"{row[0][0]} deg" for row in flex) + " |")
        print("|---|" + "---|" * len(flex))
        for pm, sm in SETH_COUNTERPART.items():
            cells = []
            for _, p, o in flex:
                cells.append(f"{grouped(p, (pm,), 'shoulder_flexion'):.2f} / {grouped(o, sm, 'shoulder_flexion'):.2f}")
            print(f"| {pm} | " + " | ".join(cells) + " |")
        print("\nOperating lengths in the reference posture (arm hanging, elbow 90): pilotsim l/L0 vs Seth "
              "l/(Lopt cos(alpha) + Lts) (F0-weighted mean of the compartments)")
        _, p0, o0 = rows[0]
        seth.passive(0, 0, 0, 90)
        F0 = np.array([m.getMaxIsometricForce() for m in seth.muscles])
        for pm, sm in SETH_COUNTERPART.items():
            idx = [seth.muscle_names.index(n) for n in sm]
            xs = float((F0[idx] * seth.lmt_ratio[idx]).sum() / F0[idx].sum())
            print(f"  {pm:18s} pilotsim {p0.x[p0.muscle_names.index(pm)]:.3f}   Seth {xs:.3f}")
    if seth and ARM26.exists():
        a26 = Arm26Elbow(ARM26)
        print("\nElbow (shoulder at 0), passive moment about elbow flexion [N m], pilotsim / arm26; "
              "x: pilotsim l/L0, arm26 normalised fibre length")
        print("| elbow deg | total | " + " | ".join(ARM26_COUNTERPART) + " |")
        print("|---|---|" + "---|" * len(ARM26_COUNTERPART))
        for e in ELBOW_DEG:
            p = pilotsim_passive(case, {"elbow_flexion": e})
            o = a26.passive(e)
            cells = []
            for pm, om in ARM26_COUNTERPART.items():
                xo = "/".join(f"{o.x[o.muscle_names.index(n)]:.2f}" for n in om)
                cells.append(f"{grouped(p, (pm,), 'elbow_flexion'):.2f} / {grouped(o, om, 'elbow_flexion'):.2f} "
                             f"(x {p.x[p.muscle_names.index(pm)]:.2f} / {xo})")
            print(f"| {e} | {p.about('elbow_flexion'):.2f} / {o.about('elbow_flexion'):.2f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    from pilotsim.errors import PilotsimError

    try:
        main()
    except PilotsimError as e:  # one line, the CLI's exit codes
        print(f"Error: {e}", file=sys.stderr)
        sys.exit(getattr(e, "exit_code", 2))
