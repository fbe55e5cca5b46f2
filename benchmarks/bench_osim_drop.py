"""Speed of the imported arm26 against OpenSim's forward integration of the same model (issue 15
asks for the ratio): a 1 s gravity drop from the import pose at activation 0.05, OpenSim 4.6 (the
`opensim` wheel) and pilotsim (Thelen2003 muscles with compliant or, with ``rigid``, rigid tendons;
wrapped paths), one after the other in one process. Run on demand:
``python benchmarks/bench_osim_drop.py [rigid]`` (needs ../shared/reference/opensim/arm26.osim).

Measured 2026-12-17 (load average ~0.5, 2-core machine): OpenSim 0.41 s; pilotsim compliant
69.97 s (ratio 171, elbow ends at 14.03 deg vs OpenSim's 9.11 deg), rigid 55.81 s (ratio 153,
27.53 deg). Most of pilotsim's time is the wrapped paths' kinematics in Python (and, compliant,
the Python tendon equilibrium): the issue's target (at least as fast as OpenSim) is NOT met."""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
ARM26 = ROOT.parent / "shared" / "reference" / "opensim" / "arm26.osim"
C = ["r_shoulder_elev", "r_elbow_flex"]


def main():
    from pilotsim.model.assembly import build_model
    from pilotsim.model.osim_import import import_osim
    from pilotsim.stages import osim_fidelity as of

    if not ARM26.is_file():
        sys.exit(f"{ARM26}: not found (../shared/reference/opensim)")
    kw = {"tendon": sys.argv[1]} if len(sys.argv) > 1 else {}
    d, _ = import_osim(ARM26, **kw)
    f = Path(tempfile.mkdtemp()) / "arm26.yaml"
    f.write_text(yaml.safe_dump(d, sort_keys=False))
    model = build_model(str(f), side="right", gravity=(0.0, 0.0, -9.80665))
    pose = {c: 0.0 for c in C}
    t0 = time.perf_counter()
    _, ao, _ = of.opensim_drop(ARM26, C, pose, activation=0.05, duration_s=1.0)
    t_os = time.perf_counter() - t0
    t0 = time.perf_counter()
    _, ap, _ = of.pilotsim_drop(model, C, pose, pose, activation=0.05, duration_s=1.0)
    t_ps = time.perf_counter() - t0
    print(f"OpenSim 1 s drop: {t_os:.2f} s wall, elbow end {np.degrees(ao[-1, 1]):.2f} deg")
    print(f"pilotsim 1 s drop ({kw.get('tendon', 'compliant')} tendon): {t_ps:.2f} s wall, elbow end "
          f"{np.degrees(ap[-1, 1]):.2f} deg; ratio {t_ps / t_os:.1f}")


if __name__ == "__main__":
    main()
