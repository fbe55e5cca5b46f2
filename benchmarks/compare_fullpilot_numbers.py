"""Numbers of the full-pilot paths as JSON, to compare two checkouts (run on demand).

``python benchmarks/compare_fullpilot_numbers.py OUT.json`` in each checkout (e.g. with
``PYTHONPATH=<other checkout>``), then compare the files. Used for the issue-18 before/after
table in docs/status.md: the single arm carried vs clamped (J, K, R, f, zeta, |H| at 3 Hz), the
two-arm pilots' 3 x 3 impedance diagonal, activations, shoulder, collective BDFT and cyclic-to-
collective coupling at 1/2/5 Hz.
"""
import json, sys, time, warnings
warnings.filterwarnings("ignore")
import numpy as np
from pilotsim.case.load import load_case
from pilotsim.stages import fullpilot as fp
from pilotsim.stages.linear import equivalent_impedance
out = {}
t = time.perf_counter()
r = fp.compare("collective_left_p50_torso", "collective_left_p50")
for k in ("carried", "clamped_case", "clamped_same"):
    b = r[k]
    out[f"single_{k}"] = dict(J=b.J, K=b.K, R=b.R, f=b.f_hz, zeta=b.zeta, H3=float(abs(b.H[np.argmin(abs(b.freqs_hz-3))])))
out["single_shoulder"] = r["point"].shoulder_position.tolist()
for name in ("full_pilot_two_arms", "full_pilot_two_arms_6body"):
    p = fp.point_for_case(load_case(name))
    _, lm = fp.two_arm_linear(p)
    imp = equivalent_impedance(lm)
    cc = fp.cross_coupling(lm, np.array([1.0, 2.0, 5.0]))
    out[name] = dict(f=imp.f_hz.tolist(), zeta=imp.zeta.tolist(), K=np.diag(imp.K).tolist(), J=np.diag(imp.J).tolist(),
                     sum_a=float(np.sum(p.activations)), shoulder=np.asarray(p.shoulder_position).tolist(),
                     bdft_abs=np.abs(cc["bdft_z"][0]).tolist(), coupling=np.abs(cc["G"][0, 1]).tolist(),
                     residual=p.static_residual_n)
out["seconds"] = time.perf_counter() - t
json.dump(out, open(sys.argv[1], "w"), indent=1)
print("done", out["seconds"])
