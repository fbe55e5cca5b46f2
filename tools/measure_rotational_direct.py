"""Linear vs direct (time-domain) lever response to seat rotations (issue 15), the numbers of
docs/methods.md 5: ``python tools/measure_rotational_direct.py``.

Default arm (``collective_left_p50``) roll/pitch/yaw and the cyclic case (``cyclic_right_neutral``,
both stick axes) roll/pitch at 1 rad/s^2 about the seat origin (the linear stage's rotation
centre), 10 s runs, dt 1 ms, settle 7 s; z at 0.399 m/s^2 for comparison. Prints direct minus
linear in dB and degrees per axis, frequency and inceptor axis.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main():
    from pilotsim.case.load import load_case
    from pilotsim.stages.direct import sine_run
    from pilotsim.stages.impedance import equilibrium_multipliers
    from pilotsim.stages.inverse import operating_point
    from pilotsim.stages.linear import frequency_response, linearize

    for case, axes, freqs in (("collective_left_p50", ("z", "roll", "pitch", "yaw"), (2.0, 3.0, 6.0)),
                              ("cyclic_right_neutral", ("roll", "pitch"), (2.0, 4.0))):
        op = operating_point(load_case(ROOT / "cases" / f"{case}.yaml"))
        s = op.build()
        q = s.get_q()
        lm = linearize(s, q, equilibrium_multipliers(s, q))
        for ax in axes:
            amp = 0.0101 * (2 * math.pi) ** 2 if ax == "z" else 1.0
            for f in freqs:
                r = sine_run(op, ax, f, amp, duration_s=10.0, settle_s=7.0, dt_s=1e-3)
                for j, name in enumerate(r.angle_names):
                    hl = frequency_response(lm, [f], input_axis=ax, output=j)[0]
                    d = r.H[j] / hl
                    print(f"{case} {ax:5s} {f:4.1f} Hz {name:10s} |H| direct {1e3 * abs(r.H[j]):9.4f} linear "
                          f"{1e3 * abs(hl):9.4f} mrad/unit: {20 * math.log10(abs(d)):+6.3f} dB "
                          f"{math.degrees(np.angle(d)):+6.2f} deg settled {bool(r.settled[j])}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
