"""Recovery accuracy of the marker IK (docs/recordings.md table): the known-answer motions of
tests/test_markers.py at three regularisation weights, without noise and with 1 mm noise (5 seeds).
Run from the repository: python tools/measure_marker_ik.py"""
import sys, time; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'tests'))
import numpy as np
from scipy.spatial.transform import Rotation
import test_markers as T
from pilotsim.stages import markers as mk
from pilotsim.stages.inverse import joint_angles
tr = T.truth.__wrapped__()
model, s = tr["model"], tr["system"]
obs = T._angle_index(model, T.OBSERVABLE)
names = tr["names"]
def motions():
    yield "collective", tr["t"], tr["X"], tr["theta"]
    q0 = tr["q"][10]; n = 15; u = np.linspace(0, 1, n)
    rv = np.column_stack([0.6*np.sin(np.pi*u), 0.3*np.sin(2*np.pi*u), -0.4*u])
    Q = np.array([T._rotated_about_shoulder(s, model, q0, Rotation.from_rotvec(v).as_matrix()) for v in rv])
    TH = np.array([joint_angles(s, q) for q in Q])
    table = {k: model.markers[k] for k in names}
    yield "shoulder", np.arange(n)/10, np.array([mk.marker_positions(s, q, table) for q in Q]), TH
for name, t, X, TH in motions():
    print(name, "truth range deg", np.degrees(np.ptp(TH, axis=0)).round(1))
    for w in (1e-6, 1e-5, 1e-4):
        t0 = time.time()
        ik = mk.marker_ik(model, t, X, {k: k for k in names}, ergonomy_weight_m2=w)
        dt = (time.time()-t0)/len(t)
        print(f"  w={w:g} noise-free max err deg", np.degrees(np.abs(ik.theta-TH)).max(0)[obs].round(4), "rms mm", ik.rms_mm.round(4), f"{dt*1e3:.0f} ms/frame")
    errs = []; rr = []
    for seed in range(5):
        rng = np.random.default_rng(100+seed)
        ik = mk.marker_ik(model, t, X + 1e-3*rng.standard_normal(X.shape), {k: k for k in names})
        errs.append((ik.theta-TH)**2); rr.append(ik.rms_mm)
    print("  1mm noise (5 seeds) RMS err deg", np.degrees(np.sqrt(np.concatenate(errs).mean(0)))[obs].round(3), "rms mm", np.mean(rr,0).round(2))
