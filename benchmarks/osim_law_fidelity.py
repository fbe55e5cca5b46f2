"""Numbers of docs/osim_import.md "Muscle laws against OpenSim" (issue 15): arm26 imported with
its Thelen2003 muscles (compliant and rigid tendon) vs OpenSim 4.6 (the opensim wheel): joint
torques and tensions at full activation and at OpenSim's minimum activation over a pose grid,
the law alone at OpenSim's own musculotendon lengths, and the time of both tools.
Usage: python benchmarks/osim_law_fidelity.py (needs ../shared/reference/opensim/arm26.osim)."""
from __future__ import annotations

import itertools
import tempfile
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
ARM26 = ROOT.parent / "shared" / "reference" / "opensim" / "arm26.osim"
C = ["r_shoulder_elev", "r_elbow_flex"]
DEFAULT = {c: 0.0 for c in C}
GRID = [dict(zip(C, v)) for v in itertools.product([0.0, 0.5, 1.0], np.radians([10.0, 45.0, 90.0, 130.0]))]
MODELLED = ["TRIlat", "TRImed", "BICshort", "BRA"]


def main():
    from pilotsim.model.assembly import build_model
    from pilotsim.model.muscle_law import evaluate
    from pilotsim.model.osim_import import import_osim
    from pilotsim.stages import osim_fidelity as of

    models = {}
    with tempfile.TemporaryDirectory() as d:
        for tag, kw in (("compliant", {}), ("rigid", {"tendon": "rigid"}), ("pennestri2007", {"law": "pennestri2007"})):
            m, _ = import_osim(ARM26, **kw)
            f = Path(d) / f"{tag}.yaml"
            f.write_text(yaml.safe_dump(m, sort_keys=False))
            models[tag] = build_model(str(f), side="right", gravity=(0.0, 0.0, 0.0))
    names = [m.name for m in models["compliant"].muscles]
    idx = [names.index(n) for n in MODELLED]
    for a in (1.0, 0.01):
        To, Fo, so = of.opensim_torques(ARM26, names, C, GRID, a)
        res = {tag: of.pilotsim_torques(mdl, C, GRID, DEFAULT, a) for tag, mdl in models.items()}
        print(f"\nactivation {a:g}: OpenSim {so:.2f} s; " + ", ".join(f"pilotsim {k} {v[2]:.2f} s" for k, v in res.items()))
        print("| shoulder, elbow [deg] | OpenSim shoulder, elbow [N m] | " + " | ".join(
            f"pilotsim {k}" for k in res) + " |")
        print("|---|---|" + "---|" * len(res))
        for i, g in enumerate(GRID):
            print(f"| {np.degrees(g[C[0]]):.0f}, {np.degrees(g[C[1]]):.0f} | {To[i, 0]:.2f}, {To[i, 1]:.2f} | "
                  + " | ".join(f"{v[0][i, 0]:.2f}, {v[0][i, 1]:.2f}" for v in res.values()) + " |")
        for k, v in res.items():
            print(f"  {k}: max |dT| shoulder {np.abs(v[0][:, 0] - To[:, 0]).max():.2f}, elbow "
                  f"{np.abs(v[0][:, 1] - To[:, 1]).max():.2f} N m; max |dF| modelled-path muscles "
                  f"{np.abs(v[1][:, idx] - Fo[:, idx]).max():.3f} N, TRIlong/BIClong "
                  f"{np.abs(np.delete(v[1] - Fo, idx, axis=1)).max():.1f} N")
        Lo = of.opensim_table(ARM26, names, C, GRID)[0]
        m = models["compliant"]
        Fl = np.array([[mu.F0 * float(evaluate(mu.law, L[i], 0.0, a, derivatives=False))
                        for i, mu in enumerate(m.muscles)] for L in Lo])
        print(f"  law at OpenSim's lengths: max |dF| {np.abs(Fl - Fo).max():.2e} N (max F {Fo.max():.1f} N)")


if __name__ == "__main__":
    main()
