"""Accuracy and speed of the direct runs' integrator settings (run on demand; issue 15):
``python benchmarks/bench_direct_accuracy.py [--quick | --table] [--axis z] [--freq 3 | --freqs 1,3,6]``.

The default arm (``cases/collective_left_p50.yaml``, inverse-chain operating point, reflex on; or
with ``--via`` the via-point lever ``tests/cases/lever_via.yaml``, no reflex) is run 10 s with a 3 Hz seat sine (z: the docs/methods.md 5 amplitude 0.399 m/s^2; roll/pitch/yaw:
1 rad/s^2), settle 4 s, for each integrator setting of :data:`SETTINGS`; the response H (lever
rotation per seat acceleration, harmonic fit over 4-10 s) is compared with a converged reference
(generalized-alpha, rho_inf 1, dt 0.125 ms, Newton relative tolerance 1e-10; its own convergence
is printed: the difference to dt 0.25 ms). Prints per setting the error in dB and degrees, Newton
iterations per step, the wall and CPU time of the Exudyn run and the real-time factor
(simulated time / wall time; the CPU-time factor in brackets: on this shared 2-core machine the
wall time depends on the other work, CPU time less, but also: measure at low load). With
``--freqs`` one column per frequency; newton/step and the times are means over the frequencies,
the CPU time is that of the whole run (build, integration, post-processing), as in
``bench_direct.py``.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
warnings.filterwarnings("ignore", category=DeprecationWarning)

#: (label, dt [s], solver settings)
SETTINGS = [
    ("GA rho 0.8, dt 1 ms (default)", 1e-3, {}),
    ("GA rho 0.8, dt 0.5 ms", 5e-4, {}),
    ("GA rho 0.8, dt 2 ms", 2e-3, {}),
    ("GA rho 0.8, dt 5 ms", 5e-3, {}),
    ("GA rho 0.8, dt 10 ms", 1e-2, {}),
    ("GA rho 1.0, dt 5 ms", 5e-3, {"spectral_radius": 1.0}),
    ("GA rho 1.0, dt 10 ms", 1e-2, {"spectral_radius": 1.0}),
    ("GA rho 0.5, dt 5 ms", 5e-3, {"spectral_radius": 0.5}),
    ("GA rho 0, dt 5 ms", 5e-3, {"spectral_radius": 0.0}),
    ("Newmark (trapezoidal), dt 5 ms", 5e-3, {"integrator": "newmark"}),
    ("TrapezoidalIndex2, dt 5 ms", 5e-3, {"integrator": "trapezoidal_index2"}),
    ("GA rho 0.8, dt 5 ms, Newton rtol 1e-4", 5e-3, {"newton_rel_tol": 1e-4}),
    ("GA rho 0.8, dt 5 ms, Newton rtol 1e-3", 5e-3, {"newton_rel_tol": 1e-3}),
    ("GA rho 0.8, dt 5 ms, Newton rtol 1e-8", 5e-3, {"newton_rel_tol": 1e-8}),
    ("GA rho 0.8, dt 1 ms, Newton rtol 1e-4", 1e-3, {"newton_rel_tol": 1e-4}),
    ("GA rho 0.8, dt 5 ms, full Newton", 5e-3, {"modified_newton": False}),
    ("GA rho 0.8, dt 2 ms, Newton rtol 1e-4", 2e-3, {"newton_rel_tol": 1e-4}),
    ("GA rho 0.8, dt 4 ms, Newton rtol 1e-4", 4e-3, {"newton_rel_tol": 1e-4}),
    ("GA rho 0.8, dt 8 ms, Newton rtol 1e-4", 8e-3, {"newton_rel_tol": 1e-4}),
    ("GA rho 0.8, dt 8 ms, Newton rtol 2e-4", 8e-3, {"newton_rel_tol": 2e-4}),
    ("GA rho 0.8, dt 9 ms, Newton rtol 1e-4", 9e-3, {"newton_rel_tol": 1e-4}),
    ("GA rho 0.8, dt 8 ms", 8e-3, {}),
    ("GA rho 0.8, dt 20 ms", 2e-2, {}),
    ("GA rho 0.8, dt 5 ms, Python path forces", 5e-3, {"path_forces": "python"}),
    ("GA rho 0.8, dt 8 ms, rtol 1e-4, Jacobian refresh", 8e-3, {"newton_rel_tol": 1e-4, "jacobian_refresh": True}),
    ("GA rho 0.8, dt 8 ms, rtol 1e-5, Jacobian refresh", 8e-3, {"newton_rel_tol": 1e-5, "jacobian_refresh": True}),
    ("GA rho 0.8, dt 5 ms, rtol 1e-4, Jacobian refresh", 5e-3, {"newton_rel_tol": 1e-4, "jacobian_refresh": True}),
    ("GA rho 0.8, dt 4 ms, rtol 1e-4, Jacobian refresh", 4e-3, {"newton_rel_tol": 1e-4, "jacobian_refresh": True}),
    ("GA rho 0.8, dt 10 ms, rtol 1e-4, Jacobian refresh", 1e-2, {"newton_rel_tol": 1e-4, "jacobian_refresh": True}),
    ("GA rho 0.8, dt 8 ms, rtol 1e-8 (converged)", 8e-3, {"newton_rel_tol": 1e-8}),
]
QUICK = [0, 3, 11, 16, 17, 18, 24, 25]
#: --table: the settings of the docs/methods.md 5.3 speed/accuracy table
TABLE = [0, 17, 11, 18, 27, 26, 24, 28, 29]
#: the settings of --via (tests/cases/lever_via.yaml: no reflex, Newton 1e-4 is too loose there)
VIA = [0, 3, 4, 11, 21, 22, 23]


def main(argv=None):
    from pilotsim.case.load import load_case
    from pilotsim.stages.direct import sine_run, sweep_amplitude
    from pilotsim.commands.sweep import operating_point_for

    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="only a few settings")
    ap.add_argument("--via", action="store_true", help="the via-point lever tests/cases/lever_via.yaml instead "
                    "of the default arm (its own settings list)")
    ap.add_argument("--axis", default="z")
    ap.add_argument("--freq", type=float, default=3.0)
    ap.add_argument("--freqs", default=None, help="comma-separated frequencies [Hz] (e.g. 1,3,6): one column "
                    "each, a reference run per frequency; overrides --freq")
    ap.add_argument("--table", action="store_true", help="only the settings of the docs/methods.md 5.3 table")
    ap.add_argument("--no-reference", action="store_true", help="reference = the first setting")
    ap.add_argument("--reference-dt", type=float, default=1.25e-4, help="step of the reference run [s]")
    a = ap.parse_args(argv)
    case = load_case(ROOT / ("tests/cases/lever_via.yaml" if a.via else "cases/collective_left_p50.yaml"))
    op = operating_point_for(case, None)
    amp = 1.0 if a.axis in ("roll", "pitch", "yaw") else sweep_amplitude(case.spec.sweep)
    r = case.spec.reflex
    kw = dict(kd_transient=r.transient_kd, t_transient=r.transient_s) if r.enabled else {}

    freqs = [float(x) for x in a.freqs.split(",")] if a.freqs else [a.freq]

    def run(dt, solver, freq):
        t0 = time.perf_counter()
        c0 = time.process_time()
        res = sine_run(op, a.axis, freq, amp, duration_s=10.0, settle_s=4.0, dt_s=dt, solver=solver, **kw)
        return res, time.perf_counter() - t0, time.process_time() - c0

    refs = {}
    for f in freqs:
        if a.no_reference:
            refs[f], _, _ = run(1e-3, {}, f)
            continue
        ref, w, _ = run(a.reference_dt, {"spectral_radius": 1.0, "newton_rel_tol": 1e-10}, f)
        ref2, _, _ = run(2 * a.reference_dt, {"spectral_radius": 1.0, "newton_rel_tol": 1e-10}, f)
        refs[f] = ref
        d = ref2.H[0] / ref.H[0]
        print(f"{a.axis} {f:g} Hz: reference dt {1e3 * a.reference_dt:g} ms (wall {w:.1f} s): |H| = "
              f"{1e3 * abs(ref.H[0]):.5f} mrad/unit, "
              f"phase {math.degrees(np.angle(ref.H[0])):.3f} deg; dt {2e3 * a.reference_dt:g} ms differs by "
              f"{20 * math.log10(abs(d)):+.4f} dB, {math.degrees(np.angle(d)):+.4f} deg", flush=True)
    cols = " ".join(f"{f'{f:g} Hz dB, deg':>17}" for f in freqs)
    print(f"{'setting':50s} {cols} {'newton/step':>11} {'sim wall s':>10} {'cpu s':>6} {'x real time (cpu)':>17}")
    for i, (label, dt, solver) in enumerate(SETTINGS):
        if (a.quick and i not in QUICK) or (a.via and i not in VIA) or (a.table and i not in TABLE):
            continue
        errs, stats = [], []
        try:
            for f in freqs:
                res, w, c = run(dt, solver, f)
                d = res.H[0] / refs[f].H[0]
                errs.append(f"{20 * math.log10(abs(d)):+8.4f} {math.degrees(np.angle(d)):+7.3f}")
                stats.append((res.settings.get("newton_per_step", float("nan")), res.settings.get("sim_wall_s", w), c))
        except Exception as exc:  # noqa: BLE001 - a benchmark reports and goes on
            print(f"{label:50s} failed: {str(exc)[:100]}", flush=True)
            continue
        nps, sw, c = (float(np.mean(x)) for x in zip(*stats))  # mean over the frequencies
        print(f"{label:50s} {' '.join(errs)} {nps:11.2f} {sw:10.3f} {c:6.3f} {10.0 / sw:8.1f} ({10.0 / c:5.1f})",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
