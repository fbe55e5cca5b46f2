"""The gain-schedule mechanism on a collective path (docs/recordings.md, "Time-to-target gain
scheduling"): the default arm's inverse chain along a hold - cosine move - hold of the collective
(20 -> 80 % in 1.5 s, 0.5 s holds, 20 frames/s), tau(t) of the lever angle, K(tau(t)) of an
ILLUSTRATIVE schedule and the activations of the three muscles the TLAM changes most, with and
without the schedule (TLAM level 0.1 and the case's reflex along the motion).

The schedule here illustrates the mechanism; it is NOT a physiological value (no published K(tau)
exists for these gains). Writes docs/figures/gain_schedule_collective.png and prints the numbers.

    PYTHONPATH=. python docs/make_gain_schedule_figure.py
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from pilotsim.case.load import load_case
from pilotsim.stages.emg import reflex_along
from pilotsim.stages.equilibrium import model_at
from pilotsim.stages.gain_schedule import apply_gain, gain_along
from pilotsim.stages.inverse import lever_path_angles, run_inverse
from pilotsim.stages.tau import time_to_closure
from pilotsim.viz.plots import save_figure
from pilotsim.viz.recordings import gain_schedule_figure

SOURCE = "ILLUSTRATION of the mechanism (docs/make_gain_schedule_figure.py), not a physiological value"
SCHEDULE = (f"gain_schedule={{variable: tau, table: [[-1.0, 1.0], [-0.2, 2.0]], source: '{SOURCE}'}}")


def main():
    case = load_case("collective_left_p50", ["activation.tlam_level=0.1", "recording={file: none.c3d}", SCHEDULE])
    model = model_at(case, None)
    rate, hold, move = 20.0, 0.5, 1.5
    t = np.arange(int(round((2 * hold + move) * rate)) + 1) / rate
    s = np.clip((t - hold) / move, 0.0, 1.0)
    pct = 20.0 + 60.0 * 0.5 * (1 - np.cos(np.pi * s))
    lever = np.array([lever_path_angles(model, p) for p in pct])
    t0 = time.process_time()
    res = run_inverse(case, model, lever, t)
    tau = time_to_closure(t, lever[:, 0], where="lever")
    g = gain_along(case.spec.gain_schedule, tau)
    rx = reflex_along(case, model, t, res.muscle_length)
    a0, a = res.activation_a0, res.activation
    a_s, n_clip = apply_gain(a0, a, g.gain, rx.term)
    a_u = np.clip(a + rx.term, 0.0, 1.0)
    cpu = time.process_time() - t0
    top = np.argsort(-np.abs(a - a0).max(axis=0))[:3]
    acts = {}
    for i in top:
        n = model.muscle_names[i]
        acts[f"{n} unscheduled"] = a_u[:, i]
        acts[f"{n} K(tau)"] = a_s[:, i]
    fig = gain_schedule_figure(t, np.degrees(lever[:, 0]), "lever angle [deg]", g, acts,
                               "gain schedule on a collective path (illustrative schedule, not physiological)")
    out = Path(__file__).resolve().parent / "figures" / "gain_schedule_collective.png"
    save_figure(fig, out)
    fin = np.isfinite(tau.tau_s)
    print(f"{len(t)} frames, {len(tau.movements)} movement(s), tau defined in {fin.sum()} frames "
          f"({tau.tau_s[fin].min():.2f} to {tau.tau_s[fin].max():.3f} s), K {g.gain.min():.3f}-{g.gain.max():.3f}, "
          f"rest gain {g.rest_gain:g} in {g.at_rest.sum()} frames; clipped entries {n_clip}; chain CPU {cpu:.1f} s")
    for i in top:
        d_u, d_s = a_u[:, i] - a0[:, i], a_s[:, i] - a0[:, i]
        print(f"  {model.muscle_names[i]:<22} max |a - a0| unscheduled {np.abs(d_u).max():.4f}, "
              f"scheduled {np.abs(d_s).max():.4f}")
    print(f"figure: {out}")


if __name__ == "__main__":
    main()
