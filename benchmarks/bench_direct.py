"""Benchmark of the direct stage (run on demand): ``python benchmarks/bench_direct.py [--arm-only]
[--repeat N]``.

* one 10 s sine run (3 Hz vertical, dt 1 ms) of ``cases/lever_antagonist.yaml``;
* 10 s runs of ``cases/collective_left_p50.yaml`` (3 Hz vertical) with the integrator settings of
  :data:`ARM_SETTINGS` (best of :data:`REPEAT`), incl. the output path before 2026-12-17 (Exudyn
  sensors per body and muscle) for comparison;
* 10 s runs of the via-point lever ``tests/cases/lever_via.yaml`` (3 Hz vertical) with the path
  forces in Python (before) and as Exudyn symbolic function (:data:`VIA_SETTINGS`);
* a 15-frequency sweep (1-8 Hz, 10 s runs) of the lever_antagonist with 2 worker processes.

Prints wall and CPU times, Newton iterations per step and real-time factors (simulated time / wall
time; also of the integration alone and per CPU second).
"""
from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's pilotsim, also when another one is installed
warnings.filterwarnings("ignore", category=DeprecationWarning)


def _op(case_path):
    from pilotsim.case.load import load_case
    from pilotsim.commands.sweep import operating_point_for

    case = load_case(case_path)
    t0 = time.perf_counter()
    op = operating_point_for(case, None)
    return case, op, time.perf_counter() - t0


#: (label, dt [s], case ``direct:`` settings, backend output channels) of the default-arm runs;
#: the accuracy of each against a converged reference: benchmarks/bench_direct_accuracy.py
ARM_SETTINGS = [
    ("dt 1 ms, rtol 1e-6, Exudyn sensors (before)", 1e-3, {}, "sensors"),
    ("dt 1 ms, rtol 1e-6 (default)", 1e-3, {}, "coordinates"),
    ("dt 5 ms, rtol 1e-4", 5e-3, {"newton_rel_tol": 1e-4}, "coordinates"),
    ("dt 4 ms, rtol 1e-4", 4e-3, {"newton_rel_tol": 1e-4}, "coordinates"),
    ("dt 8 ms, rtol 1e-4", 8e-3, {"newton_rel_tol": 1e-4}, "coordinates"),
    ("dt 8 ms, rtol 1e-4, Jacobian refresh", 8e-3, {"newton_rel_tol": 1e-4, "jacobian_refresh": True}, "coordinates"),
    ("dt 8 ms, rtol 1e-5, Jacobian refresh", 8e-3, {"newton_rel_tol": 1e-5, "jacobian_refresh": True}, "coordinates"),
    ("dt 5 ms, rtol 1e-4, Jacobian refresh", 5e-3, {"newton_rel_tol": 1e-4, "jacobian_refresh": True}, "coordinates"),
    ("dt 10 ms, rtol 1e-4, Jacobian refresh", 1e-2, {"newton_rel_tol": 1e-4, "jacobian_refresh": True}, "coordinates"),
]

#: (label, dt [s], case ``direct:`` settings) of the via-point lever runs (tests/cases/lever_via.yaml;
#: accuracy: benchmarks/bench_direct_accuracy.py --via)
VIA_SETTINGS = [
    ("dt 1 ms, Python path forces (before)", 1e-3, {"path_forces": "python"}),
    ("dt 1 ms, symbolic path forces (default)", 1e-3, {}),
    ("dt 10 ms, symbolic path forces", 1e-2, {}),
]


def single(case_path, label, dt=1e-3, solver=None, channels="coordinates", repeat=1):
    """One 10 s sine run at 3 Hz (z); the best of ``repeat`` runs (wall and CPU time of the Exudyn
    integration, ``sim_wall_s``, and of the whole run incl. build and post-processing)."""
    from pilotsim.stages.direct import sine_run, sweep_amplitude

    case, op, t_op = _op(case_path)
    A = sweep_amplitude(case.spec.sweep)
    r = case.spec.reflex
    kw = dict(kd_transient=r.transient_kd, t_transient=r.transient_s) if r.enabled else {}
    best = None
    for _ in range(repeat):
        c0 = time.process_time()
        res = sine_run(op, "z", 3.0, A, duration_s=10.0, settle_s=4.0, dt_s=dt,
                       gravity_ramp_s=case.spec.sweep.gravity_ramp_s, solver={**(solver or {}), "channels": channels},
                       **kw)
        cpu = time.process_time() - c0
        if best is None or res.wall_s < best[0].wall_s:
            best = (res, cpu)
    res, cpu = best
    sim = res.settings.get("sim_wall_s", res.wall_s)
    print(f"{label}: operating point {t_op:.2f} s; 10 s run at 3 Hz: wall {res.wall_s:.2f} s (integration "
          f"{sim:.2f} s), CPU {cpu:.2f} s, real-time factor {10.0 / res.wall_s:.1f} (integration {10.0 / sim:.1f}, "
          f"CPU {10.0 / cpu:.1f}); Newton {res.settings.get('newton_per_step', float('nan')):.2f}/step; "
          f"|theta/a| = {1e3 * abs(res.H[0]):.5f} mrad/(m/s^2), settled {bool(res.settled.all())}", flush=True)
    return res


def sweep15():
    from pilotsim.case.schema import SweepSpec
    from pilotsim.stages.direct import sweep

    case, op, _ = _op(ROOT / "cases" / "lever_antagonist.yaml")
    spec = SweepSpec(amplitude_m_s2=0.4, gravity_ramp_s=0.0)
    res = sweep(op, spec, workers=2, progress=False)
    sim = len(res.freqs_hz) * spec.duration_s
    busy = sum(r.wall_s for r in res.runs)
    print(f"lever_antagonist sweep: {len(res.freqs_hz)} frequencies x {spec.duration_s:g} s, 2 workers: "
          f"wall {res.wall_s:.2f} s (incl. worker start-up), real-time factor {sim / res.wall_s:.1f}; "
          f"sum of per-run wall times {busy:.2f} s")


REPEAT = 2


def main(argv=None):
    import argparse
    import os

    ap = argparse.ArgumentParser()
    ap.add_argument("--arm-only", action="store_true", help="only the default-arm rows (ARM_SETTINGS)")
    ap.add_argument("--repeat", type=int, default=REPEAT, help="runs per arm setting (the best counts)")
    a = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f} (shared machine: wall times depend on it)", flush=True)
    if not a.arm_only:
        single(ROOT / "cases" / "lever_antagonist.yaml", "lever_antagonist")
    arm = ROOT / "cases" / "collective_left_p50.yaml"
    if not arm.exists():
        print(f"collective_left_p50: skipped ({arm.name} not found)")
    else:
        for label, dt, solver, channels in ARM_SETTINGS:
            try:
                single(arm, f"collective_left_p50, {label}", dt, solver, channels, repeat=a.repeat)
            except Exception as exc:  # noqa: BLE001 - a benchmark reports and goes on
                print(f"collective_left_p50 {label}: skipped ({type(exc).__name__}: {exc})")
    if not a.arm_only:
        via = ROOT / "tests" / "cases" / "lever_via.yaml"
        for label, dt, solver in VIA_SETTINGS:
            single(via, f"lever_via, {label}", dt, solver, repeat=a.repeat)
        sweep15()
    print(f"load average {os.getloadavg()[0]:.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
