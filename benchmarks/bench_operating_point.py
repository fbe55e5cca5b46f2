"""Benchmark of the operating point of every kind of shipped pilot (run on demand):
``python benchmarks/bench_operating_point.py [--reference] [--cases a,b]``.

Times :func:`pilotsim.stages.operating.operating_point` (the one entry point for arm-only and
composed pilots) after a warm-up (imports, first Exudyn build), and counts the expensive
operations: static residual evaluations, constraint Jacobians, stiffness matrices.

``--reference`` runs the numerics as they were before 2026-12-17 (issue 18), to measure the
change on the same machine and load: least-squares multipliers from one residual evaluation per
constraint row (:func:`pilotsim.numerics.lambda_columns`), the finite-difference stiffness one
column at a time (``_stiffness_fd(dense=True)``) and the arms' inverse chains started from the
reference posture at every full-pilot iteration (``warm_start=False``). The results agree to
~1e-9 (printed: shoulder position and summed activations). The projection's SVD least squares
and the einsum Hessian are not switched back (they are numerically the same operation).

Issue 18 target: the two-arm pilot's operating point under 10 s on this 2-core machine.
"""
from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np

warnings.filterwarnings("ignore", category=DeprecationWarning)
CASES = ("collective_left_p50", "collective_left_p50_torso", "full_pilot_two_arms", "full_pilot_two_arms_6body")


def _reference_numerics():
    """Switch pilotsim to the pre-issue-18 numerics (see the module docstring)."""
    from scipy.linalg import qr, solve_triangular

    from pilotsim import numerics
    from pilotsim.backend import exudyn_backend as eb
    from pilotsim.stages import fullpilot

    def lsq_rows(system, q):
        f, _ = system.residual(q)
        rows = system.active_rows()
        B = numerics.lambda_columns(system, q)
        Q, R = qr(B, mode="economic")
        lam = np.zeros(system.nAE)
        lam[rows] = solve_triangular(R, -(Q.T @ f))
        return lam, float(np.abs(f + B @ lam[rows]).max())

    numerics.lsq_multipliers = lsq_rows
    fullpilot.lsq_multipliers = lsq_rows
    dense = eb.ExudynSystem._stiffness_fd
    eb.ExudynSystem._stiffness_fd = lambda self, q, lam, eps, dense_=True: dense(self, q, lam, eps, dense=True)
    two = fullpilot.two_arm_point
    fullpilot.two_arm_point = lambda *a, **k: two(*a, **{**k, "warm_start": k.get("warm_start", False)})


def _counters():
    from pilotsim.backend import exudyn_backend as eb

    cnt = {"residual": 0, "jacobian": 0, "stiffness": 0}
    E = eb.ExudynSystem
    wrapped = {"residual": E.residual, "jacobian": E.constraint_jacobian, "stiffness": E._stiffness_fd}

    def wrap(key, fn):
        def f(self, *a, **k):
            cnt[key] += 1
            return fn(self, *a, **k)
        return f
    E.residual = wrap("residual", wrapped["residual"])
    E.constraint_jacobian = wrap("jacobian", wrapped["jacobian"])
    E._stiffness_fd = wrap("stiffness", wrapped["stiffness"])
    return cnt


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", action="store_true", help="the numerics before 2026-12-17 (module docstring)")
    ap.add_argument("--cases", default=",".join(CASES))
    args = ap.parse_args(argv)
    if args.reference:
        _reference_numerics()
    from pilotsim.case.load import load_case
    from pilotsim.stages.operating import operating_point

    cnt = _counters()
    operating_point(load_case("collective_left_p50"))      # warm-up: imports, first build
    import pilotsim.stages.linear  # noqa: F401 - python-control's import (~2 s) out of the timing

    print(f"numerics: {'reference (before 2026-12-17)' if args.reference else 'current'}; load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'case':32s} {'wall s':>7s} {'cpu s':>7s} {'iter':>4s} {'residuals':>9s} {'jacobians':>9s} "
          f"{'stiffness':>9s}  result")
    for name in args.cases.split(","):
        case = load_case(name)
        for k in cnt:
            cnt[k] = 0
        t, tc = time.perf_counter(), time.process_time()
        p = operating_point(case)
        wall, cpu = time.perf_counter() - t, time.process_time() - tc
        it = len(getattr(p, "history", [])) or 1
        sh = getattr(p, "shoulder_position", None)
        res = f"sum(a) {float(np.sum(p.activations)):.9f}" + (
            f", shoulder {np.round(np.asarray(sh), 7).tolist()}" if sh is not None else "")
        print(f"{name:32s} {wall:7.2f} {cpu:7.2f} {it:4d} {cnt['residual']:9d} {cnt['jacobian']:9d} "
              f"{cnt['stiffness']:9d}  {res}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
