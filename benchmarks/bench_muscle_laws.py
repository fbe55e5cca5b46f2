"""Cost of the muscle laws in direct runs (issue 15): the antagonist lever (2 two-point muscles,
3 Hz vertical seat sine, A = 0.4 m/s^2, 10 s at dt 1 ms) with Pennestri 2007 (symbolic C++ user
function), Thelen 2003 with rigid tendons (symbolic C++) and Thelen 2003 with compliant tendons
(Python user function: an equilibrium solve per evaluation), and each run's lever response against
the linear model. Usage: python benchmarks/bench_muscle_laws.py [--duration 10] [--repeat 2]"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]


def variant(tendon: str, out: Path) -> Path:
    """tests/cases/lever_thelen.yaml with both muscles' tendons set to ``tendon``."""
    m = yaml.safe_load((ROOT / "tests" / "models" / "lever_thelen.yaml").read_text())
    for mu in m["muscles"]:
        mu["hill"]["tendon"] = tendon
    (out / f"lever_{tendon}.yaml").write_text(yaml.safe_dump(m, sort_keys=False))
    c = (ROOT / "tests" / "cases" / "lever_thelen.yaml").read_text().replace(
        "model: ../models/lever_thelen.yaml", f"model: lever_{tendon}.yaml")
    p = out / f"case_{tendon}.yaml"
    p.write_text(c)
    return p


def main():
    from pilotsim.case.load import load_case
    from pilotsim.stages import direct
    from pilotsim.stages.equilibrium import fixed_activation_point
    from pilotsim.stages.linear import frequency_response, linearize

    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        cases = {"pennestri2007 (symbolic)": ROOT / "cases" / "lever_antagonist.yaml",
                 "thelen2003 rigid (symbolic)": variant("rigid", Path(d)),
                 "thelen2003 compliant (Python)": variant("compliant", Path(d))}
        print(f"| law | {args.duration:g} s run at dt 1 ms [s] (best of {args.repeat}) | per step [us] "
              f"| direct / linear at 3 Hz: amplitude, phase [deg] |")
        print("|---|---|---|---|")
        for name, case in cases.items():
            op = fixed_activation_point(load_case(case))
            s = op.build()
            q, lam = s.solve_static()
            H_lin = frequency_response(linearize(s, q, lam), [3.0], input_axis="z")[0]
            best, r = np.inf, None
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                r = direct.sine_run(op, "z", 3.0, 0.4, duration_s=args.duration, settle_s=0.4 * args.duration,
                                    dt_s=1e-3)
                best = min(best, time.perf_counter() - t0)
            ratio = r.H[0] / H_lin
            print(f"| {name} | {best:.2f} | {1e6 * best / (args.duration / 1e-3):.0f} | "
                  f"{abs(ratio):.4f}, {np.degrees(np.angle(ratio)):+.3f} |")


if __name__ == "__main__":
    main()
