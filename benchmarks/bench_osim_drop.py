"""Speed of the imported arm26 against OpenSim's forward integration of the same model (issue 15
asks for the ratio): a 1 s gravity drop from the import pose at activation 0.05, OpenSim 4.6 (the
`opensim` wheel, its default integrator at accuracy 1e-6) and pilotsim (Thelen2003 muscles with
compliant or, with ``rigid``, rigid tendons; wrapped paths), one after the other in one process,
both timed in that run (wall and CPU time: the machine is shared). pilotsim runs at several
integrator settings (dt, Newton relative tolerance) and at a converged reference (dt 0.125 ms,
tolerance 1e-10); each setting's accuracy is its largest deviation from that reference [deg]
over the stored samples (every 10 ms) and at 1 s. Run on demand:
``python benchmarks/bench_osim_drop.py [compliant|rigid] [--no-reference]
[--reference-file=F.npz] [--settings=DT_MS:TOL,...]``
(needs ../shared/reference/opensim/arm26.osim and the `opensim` wheel).

Measured numbers: docs/osim_import.md, "Speed of the imported arm26". Before issue 15's speed
pass (2026-12-17, load ~0.5): OpenSim 0.41 s; pilotsim compliant 69.97 s (ratio 171), rigid
55.81 s (ratio 153) at dt 1 ms. After it (2026-12-25, numba 0.68, load 1.0): OpenSim 0.40-0.63 s
CPU for the whole call, 0.12-0.21 s CPU for its integration (its log's 'CPU time elapsed');
pilotsim compliant / rigid 0.63 / 0.63 s at dt 1 ms, 0.11 / 0.12 s at dt 5 ms (0.001 deg from the
converged run), 0.06 / 0.07 s at dt 10 ms (0.004 deg)."""
from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
ARM26 = ROOT.parent / "shared" / "reference" / "opensim" / "arm26.osim"
C = ["r_shoulder_elev", "r_elbow_flex"]
#: (dt [s], Newton relative tolerance) of the timed runs; the first is the default of pilotsim_drop
SETTINGS = [(1e-3, 1e-6), (2e-3, 1e-6), (5e-3, 1e-6), (1e-2, 1e-6), (1e-2, 1e-5), (1e-2, 1e-4), (2e-2, 1e-6),
            (2e-2, 1e-5)]
REFERENCE = (1.25e-4, 1e-10)


def timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def main():
    from pilotsim.model import wrapping
    from pilotsim.model.assembly import build_model
    from pilotsim.model.osim_import import import_osim
    from pilotsim.stages import osim_fidelity as of

    if not ARM26.is_file():
        sys.exit(f"{ARM26}: not found (../shared/reference/opensim)")
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    tendon = args[0] if args else "compliant"
    d, _ = import_osim(ARM26, tendon=tendon)
    f = Path(tempfile.mkdtemp()) / "arm26.yaml"
    f.write_text(yaml.safe_dump(d, sort_keys=False))
    model = build_model(str(f), side="right", gravity=(0.0, 0.0, -9.80665))
    pose = {c: 0.0 for c in C}
    print(f"arm26, {tendon} tendon; numba {'on' if wrapping.HAVE_NUMBA else 'NOT installed'}; "
          f"load average {os.getloadavg()[0]:.1f} (2 cores)")

    def ps(dt, tol):
        every = max(1, int(round(1e-2 / dt)))
        return of.pilotsim_drop(model, C, pose, pose, activation=0.05, duration_s=1.0, dt_s=dt,
                                simulate_kw={"rel_tol": tol, "sensors_every": every})
    # warm-up: numba's compiled kernels load from its cache (compiled once per installation)
    _, w_s, _ = timed(lambda: of.pilotsim_drop(model, C, pose, pose, activation=0.05, duration_s=0.01))
    print(f"warm-up (numba kernels: cache load, or compilation after a code change): {w_s:.2f} s wall")
    (to, ao, os_i), os_w, os_c = timed(lambda: of.opensim_drop(ARM26, C, pose, activation=0.05, duration_s=1.0))
    print(f"OpenSim 1 s drop: {os_w:.3f} s wall, {os_c:.3f} s CPU (model load, init, integration); integration "
          f"alone {os_i:.3f} s wall; elbow at 1 s {np.degrees(ao[-1, 1]):.3f} deg")
    ref = None
    cache = next((Path(a.split("=", 1)[1]) for a in sys.argv if a.startswith("--reference-file=")), None)
    if cache is not None and cache.is_file():   # exploration: the converged run of an earlier call
        z = np.load(cache)
        ref = (z["t"], z["a"])
        print(f"pilotsim reference read from {cache}")
    elif "--no-reference" not in sys.argv:
        (tr, ar, _), rw, rc = timed(lambda: ps(*REFERENCE))
        ref = (tr, ar)
        if cache is not None:
            np.savez(cache, t=tr, a=ar)
        print(f"pilotsim reference dt {REFERENCE[0] * 1e3:g} ms tol {REFERENCE[1]:g}: {rw:.2f} s wall, {rc:.2f} s CPU; "
              f"elbow at 1 s {np.degrees(ar[-1, 1]):.4f} deg, shoulder {np.degrees(ar[-1, 0]):.4f} deg")
    settings = SETTINGS
    for a in sys.argv:
        if a.startswith("--settings="):
            settings = [(float(x.split(":")[0]) * 1e-3, float(x.split(":")[1])) for x in a.split("=", 1)[1].split(",")]
    print("total = build/load + integration (both tools); integ = the integration alone (wall)")
    print("dt_ms  rel_tol  wall_s  cpu_s  integ_s  ratio_wall  ratio_cpu  ratio_integ  elbow_1s_deg  err_1s_deg  err_max_deg")
    for dt, tol in settings:
        try:
            (tp, ap, pi), pw, pc = timed(lambda: ps(dt, tol))
        except Exception as exc:  # noqa: BLE001 - a setting that fails is a result
            print(f"{dt * 1e3:5g}  {tol:7.0e}  failed: {str(exc)[:100]}")
            continue
        err1 = errm = float("nan")
        if ref is not None:
            tr, ar = ref
            k = [int(np.argmin(np.abs(tr - t))) for t in tp]
            dev = np.degrees(np.abs(ap - ar[k]))
            err1, errm = float(dev[-1].max()), float(dev.max())
        print(f"{dt * 1e3:5g}  {tol:7.0e}  {pw:6.2f}  {pc:5.2f}  {pi:7.2f}  {pw / os_w:10.2f}  {pc / os_c:9.2f}  "
              f"{pi / os_i:11.2f}  "
              f"{np.degrees(ap[-1, 1]):12.4f}  {err1:10.2e}  {errm:11.2e}")
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
