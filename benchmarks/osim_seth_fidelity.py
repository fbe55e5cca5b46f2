"""Numbers of docs/osim_import.md "Fidelity against OpenSim 4.6 on Seth 2019" (issue 15): every
muscle's length and moment arms against OpenSim 4.6 (the opensim wheel) over the 12-pose grid of
tests/test_osim_fidelity.py, the time of both tools, and (``--infra``) the Infraspinatus
diagnosis: per pose pilotsim - OpenSim, and OpenSim's Infra-cylinder wrap length against the
shortest path on the cylinder between OpenSim's own two tangent points (a helix).
Usage: python benchmarks/osim_seth_fidelity.py [--infra]
(needs ../shared/reference/opensim/ThoracoscapularShoulderModel.osim)."""
from __future__ import annotations

import itertools
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
SETH = ROOT.parent / "shared" / "reference" / "opensim" / "ThoracoscapularShoulderModel.osim"
C = ["plane_elv", "shoulder_elv", "axial_rot"]
GRID = [dict(zip(C, v)) for v in itertools.product([0.0, 0.8], [0.3, 0.9, 1.5], [0.3, 1.0])]


def table():
    from pilotsim.model.assembly import build_model
    from pilotsim.model.osim_import import OsimModel, import_osim
    from pilotsim.stages.osim_fidelity import opensim_table, pilotsim_table_osim

    om = OsimModel(SETH)
    d, _ = import_osim(SETH)
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "seth.yaml"
        f.write_text(yaml.safe_dump(d, sort_keys=False))
        model = build_model(str(f), side=d["side"], gravity=(0.0, 0.0, 0.0))
    names = [m.name for m in model.muscles]
    poses = om.forward_kinematics(om.coordinates())
    oj = next(j for j in om.joints if j.parent.body == "ground")
    t0, w0 = time.process_time(), time.perf_counter()
    Lp, Rp, _ = pilotsim_table_osim(model, om, om.frame_pose(poses, oj.child).p, C, GRID)
    print(f"pilotsim: {time.process_time() - t0:.1f} s CPU, {time.perf_counter() - w0:.1f} s wall")
    t0, w0 = time.process_time(), time.perf_counter()
    Lo, Ro, Rfd, _ = opensim_table(SETH, names, C, GRID)
    print(f"OpenSim: {time.process_time() - t0:.1f} s CPU, {time.perf_counter() - w0:.1f} s wall")
    valid = np.abs(Ro - Rfd) < 1e-4          # OpenSim's computeMomentArm = -dl/dq of its own length
    print(f"OpenSim's moment arm = its -dl/dq at {valid.mean():.1%} of the pose x coordinate pairs")
    print("muscle | length [mm] | MA vs computeMomentArm (valid) per coordinate [mm] | MA vs -dl/dq [mm] | flips")
    ok = 0
    for j, n in enumerate(names):
        v = valid[:, j]
        le = 1e3 * np.abs(Lp[:, j] - Lo[:, j]).max()
        ma = [1e3 * np.abs(Rp[v[:, k], j, k] - Ro[v[:, k], j, k]).max() if v[:, k].any() else np.nan for k in range(3)]
        mfd = 1e3 * np.abs(Rp[:, j] - Rfd[:, j]).max()
        big, bigfd = np.abs(Ro[:, j]) > 1e-3, np.abs(Rfd[:, j]) > 1e-3
        f1 = int(np.sum((np.sign(Rp[:, j]) != np.sign(Ro[:, j])) & big & v))
        f2 = int(np.sum((np.sign(Rp[:, j]) != np.sign(Rfd[:, j])) & bigfd))
        good = le < 1 and np.nanmax(ma) < 2 and f1 == 0
        ok += good
        print(f"{n:26s} {le:6.2f} | {ma[0]:5.2f} {ma[1]:5.2f} {ma[2]:5.2f} | {mfd:6.2f} | {f1}/{f2} "
              f"{'' if good else 'OUTSIDE'}")
    print(f"within 1 mm / 2 mm, no flips: {ok} of {len(names)}")
    for i, g in enumerate(GRID):
        print(g, " ".join(f"{n} {1e3 * (Lp[i, names.index(n)] - Lo[i, names.index(n)]):+.2f} mm"
                          for n in ("Infraspinatus_I", "Infraspinatus_S")))


def infra_cylinder():
    """OpenSim's wrap length on the Infra cylinder vs the helix between its tangent points."""
    from pilotsim.opensim_lib import import_opensim

    osm = import_opensim()
    from scipy.spatial.transform import Rotation

    text = SETH.read_text()
    blk = text[text.index('name="Infra"'):][:4000]
    rot = [float(x) for x in re.search(r"<xyz_body_rotation>(.*?)</", blk).group(1).split()]
    tr = np.array([float(x) for x in re.search(r"<translation>(.*?)</", blk).group(1).split()])
    R0 = float(re.search(r"<radius>(.*?)</", blk).group(1))
    Rw = Rotation.from_euler("XYZ", rot).as_matrix()
    mo = osm.Model(str(SETH))
    st = mo.initSystem()
    for g in GRID:
        for c, x in g.items():
            mo.getCoordinateSet().get(c).setValue(st, x)
        mo.realizePosition(st)
        X = mo.getBodySet().get("scapula").getTransformInGround(st)
        R = np.array([[X.R().get(i, j) for j in range(3)] for i in range(3)])
        o = np.array([X.p().get(i) for i in range(3)])
        out = []
        for mn in ("Infraspinatus_I", "Infraspinatus_S"):
            cp = mo.getMuscles().get(mn).getGeometryPath().getCurrentPath(st)
            w = [k for k in range(cp.getSize())
                 if cp.get(k).getWrapObject() is not None and cp.get(k).getWrapObject().getName() == "Infra"]
            if not w:
                out.append(f"{mn}: no Infra wrap")
                continue
            loc = []
            for k in w:
                p = cp.get(k).getLocationInGround(st)
                loc.append(Rw.T @ (R.T @ (np.array([p.get(0), p.get(1), p.get(2)]) - o) - tr))
            a, b = loc
            dphi = (np.arctan2(b[1], b[0]) - np.arctan2(a[1], a[0]) + np.pi) % (2 * np.pi) - np.pi
            helix = float(np.hypot(R0 * dphi, b[2] - a[2]))
            wl = osm.PathWrapPoint.safeDownCast(cp.get(w[1])).getWrapLength(st)
            out.append(f"{mn}: OpenSim {1e3 * wl:.2f} mm, helix {1e3 * helix:.2f} mm, deficit {1e3 * (helix - wl):+.2f} mm")
        print(g, " | ".join(out))


if __name__ == "__main__":
    table()
    if "--infra" in sys.argv:
        infra_cylinder()
