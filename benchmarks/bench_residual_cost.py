"""What one residual evaluation of the default arm costs, and what the muscles' share of it is
(issue 15; docs/methods.md 5.3). Run on demand: ``python benchmarks/bench_residual_cost.py``.

The default arm (``cases/collective_left_p50.yaml``, its operating point, reflex on, 3 Hz z sine
excitation) is built once; Exudyn's static solver evaluates the residual
(``ComputeNewtonResidual``: every object's forces at the current state, the quantity a direct run
evaluates Newton iterations + 1 times per step) ``N`` times, CPU time per call, best of 5:

* as built (27 two-point muscles, each an ObjectConnectorSpringDamper with its symbolic law);
* the muscles' law replaced by a trivial symbolic function (stiffness * force): the connector
  machinery without the law;
* the muscles as plain linear spring-dampers (no user function);
* the muscle connectors inactive (bodies, joints, lever spring, loads only);
* the 10 base-humerus muscles evaluated by ONE symbolic vector function instead (the via-point
  path function on the humerus node, ObjectGenericODE2, 7 coordinates: each of those muscles gets
  a base via point 1 mm from its origin along the line, so the path machinery takes it over;
  the other 17 stay connectors): whether grouping muscles into one function per body pays.
"""
from __future__ import annotations

import copy
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
warnings.filterwarnings("ignore", category=DeprecationWarning)
N = 3000


def per_call_us(system, n=N, repeat=5) -> float:
    sol, s = system._solver()
    best = float("inf")
    for _ in range(repeat):
        c0 = time.process_time()
        for _ in range(n):
            sol.ComputeNewtonResidual(system.mbs, s)
        best = min(best, (time.process_time() - c0) / n)
    return 1e6 * best


def main() -> int:
    from pilotsim.backend.exudyn_backend import CreateSymbolicUserFunction  # Exudyn through the backend

    from pilotsim.case.load import load_case
    from pilotsim.commands.sweep import operating_point_for
    from pilotsim.stages.direct import _check_axis, _excitation, sweep_amplitude

    print(f"load average {os.getloadavg()[0]:.2f} (2-core shared machine; CPU time per call)", flush=True)
    case = load_case(ROOT / "cases" / "collective_left_p50.yaml")
    op = operating_point_for(case, None)
    r = case.spec.reflex
    exc = _excitation("z", _check_axis("z"), kind="sine", amplitude=float(sweep_amplitude(case.spec.sweep)),
                      freq_hz=3.0)

    def build(point):
        return point.build(excitation=exc, kd_transient=r.transient_kd, t_transient=r.transient_s)

    system = build(op)
    mbs = system.mbs
    rows = [("as built (27 connectors, symbolic law)", per_call_us(system))]

    def trivial(mbs, t, itemNumber, deltaL, deltaL_t, stiffness, damping, force):
        return stiffness * force
    keep = []
    for co in system.muscle_items:
        sf = CreateSymbolicUserFunction(mbs, trivial, "springForceUserFunction", co)
        keep.append(sf)
        mbs.SetObjectParameter(co, "springForceUserFunction", sf)
    rows.append(("muscle law -> trivial symbolic function", per_call_us(system)))
    for co in system.muscle_items:
        mbs.SetObjectParameter(co, "springForceUserFunction", 0)
    rows.append(("muscles as linear spring-dampers (no user function)", per_call_us(system)))
    for co in system.muscle_items:
        mbs.SetObjectParameter(co, "activeConnector", False)
    rows.append(("muscle connectors inactive", per_call_us(system)))

    op2 = copy.deepcopy(op)
    sel = [m for m in op2.model.muscles if [b for b, _ in m.path] == ["base", "humerus"]]
    for m in sel:
        (b0, p0), (b1, p1) = m.path
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        object.__setattr__(m, "path", [(b0, p0), ("base", p0 + 1e-3 * (p1 - p0) / np.linalg.norm(p1 - p0)),
                                       (b1, p1)])
    s2 = build(op2)
    sp = s2._symbolic_path_function()
    if sp is None:
        print("grouped variant: the path function is not symbolic here (skipped)")
    else:
        s2._sync_path_variables()
        s2.mbs.SetObjectParameter(s2.path_object, "forceUserFunction", sp)
        s2.mbs.SetObjectParameter(s2.path_object, "jacobianUserFunction", 0)
        rows.append((f"{len(sel)} base-humerus muscles as one symbolic vector function", per_call_us(s2)))
    for label, us in rows:
        print(f"{label:58s} {us:7.1f} us per residual", flush=True)
    print(f"load average {os.getloadavg()[0]:.2f}")
    del keep   # the symbolic functions lived while their connectors were evaluated
    return 0


if __name__ == "__main__":
    sys.exit(main())
