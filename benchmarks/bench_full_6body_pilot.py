"""Benchmark (run on demand) of the seated pilot with the full-muscle 6-body limb (issue 15):

    python benchmarks/bench_full_6body_pilot.py [--only NAME ...] [--json PATH]

For each case, in a fresh interpreter: the composed operating point
(:func:`pilotsim.stages.fullpilot.point_for_case`: time, iterations, static residual absolute and
relative to the force scale, whether the attachment points converged) and the Guyan impedance
at every inceptor axis (:func:`pilotsim.stages.linear.equivalent_impedance` of
:func:`pilotsim.stages.fullpilot.two_arm_linear`: J, K, R, f, zeta of the diagonal terms).

* ``left_full``: cases/full_pilot_left_arm_6body_full.yaml (torso + left full limb, collective);
* ``two_arm_full``: cases/full_pilot_two_arms_6body_full.yaml (both full limbs);
* ``two_arm_33``: cases/full_pilot_two_arms_6body.yaml (33-muscle limbs, the reference) - run
  under the same load for the comparison.

The machine is shared: the load average before and after each case is printed with its numbers.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = {"left_full": "full_pilot_left_arm_6body_full", "two_arm_full": "full_pilot_two_arms_6body_full",
         "two_arm_33": "full_pilot_two_arms_6body"}


def _run_one(name: str) -> dict:
    import time
    import warnings

    warnings.filterwarnings("ignore")
    from pilotsim.case.load import load_case
    from pilotsim.stages import fullpilot as fp
    from pilotsim.stages.linear import equivalent_impedance

    from pilotsim.errors import SolveError

    case = load_case(CASES[name])
    t0 = time.perf_counter()
    try:
        p = _point(fp, case, name)
    except SolveError as exc:   # e.g. the two-arm full-limb pilot (docs/fullpilot.md)
        return {"case": CASES[name], "error": str(exc), "seconds_to_error": time.perf_counter() - t0}
    t_point = time.perf_counter() - t0
    return _linear(fp, equivalent_impedance, p, name, t_point)


def _point(fp, case, name):
    return fp.point_for_case(case, progress=lambda st: print(
        f"  [{name}] iteration {st['iteration']}: attachment moved {1e3 * st['shoulder_move_m']:.3f} mm, "
        f"residual {st['residual_after_n']:.2e} N ({st['residual_after_rel']:.1e} rel), "
        f"arm IK {st['arm_op_s']:.1f} s", file=sys.stderr, flush=True))


def _linear(fp, equivalent_impedance, p, name, t_point):
    import time

    import numpy as np

    t1 = time.perf_counter()
    _, lm = fp.two_arm_linear(p)
    imp = equivalent_impedance(lm)
    t_lin = time.perf_counter() - t1
    h = p.history[-1]
    return {"case": CASES[name], "point_s": t_point, "linear_s": t_lin, "iterations": len(p.history),
            "converged": bool(p.info["converged"]), "static_residual_n": float(p.static_residual_n),
            "static_residual_rel": float(h["residual_after_rel"]), "force_scale_n": float(p.force_scale_n),
            "muscles": len(p.model.muscles), "dof": int(lm.dof), "axes": list(lm.inceptor_names),
            "K_diag": np.diag(imp.K).tolist(), "J_diag": np.diag(imp.J).tolist(), "R_diag": np.diag(imp.R).tolist(),
            "f_hz": [float(x) for x in imp.f_hz], "zeta": [float(x) for x in imp.zeta],
            "lever_angle_change_deg": float(h["lever_angle_change_deg"]),
            "reserves_max_n_m": float(max((np.abs(np.asarray(v, float)).max() for v in p.reserves.values()),
                                          default=0.0)),
            "activation_max": float(np.max(p.activations))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", choices=sorted(CASES), default=None)
    ap.add_argument("--json", default=None, help="write the results to this JSON file")
    ap.add_argument("--_one", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a._one:
        print(json.dumps(_run_one(a._one)))
        return 0
    out = {}
    for name in a.only or list(CASES):
        load0 = os.getloadavg()[0]
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        r = subprocess.run([sys.executable, __file__, "--_one", name], env=env, capture_output=False,
                           stdout=subprocess.PIPE, text=True, cwd=ROOT)
        if r.returncode != 0:
            print(f"{name}: failed (exit {r.returncode})")
            out[name] = {"failed": r.returncode}
            continue
        res = json.loads(r.stdout.strip().splitlines()[-1])
        res["load_before"], res["load_after"] = load0, os.getloadavg()[0]
        out[name] = res
        print(f"{name}: {json.dumps(res)}", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
