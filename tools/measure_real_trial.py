"""Marker residuals and the chain on the shared real trial (docs/recordings.md, issue 17).

    python tools/measure_real_trial.py [--every N] [--chain]

Runs ``pilotsim track`` stages on tools/pyomeca_trial_case.yaml (the shared trial of
../shared/reference/emg/) with registration/scaling variants and prints the RMS marker residual
per marker [mm]; with --chain also the inverse dynamics, activations per objective and TLAM
variant, and the EMG agreement per channel. Skips with a message when the trial is absent."""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "reference" / "emg" / "pyomeca_markers_analogs.c3d"
STATIC = [0.0, 0.3]     # the subject at rest (elbow marker speed < 0.02 m/s) before the task
UPPER = {"recorded": ["ACRO_tip", "EPICl"], "model": ["acromion", "lateral_elbow"]}   # the upper-arm pair


def scale_text(s):
    if hasattr(s, "factors"):
        return ", ".join(f"{k} {v:.3f}{'' if s.observed[k] else ' (uniform)'}" for k, v in s.factors.items())
    return f"{s.k:.3f} ({s.stature_m:.3f} m)"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--every", type=int, default=5)
    ap.add_argument("--chain", action="store_true")
    ap.add_argument("--only", default=None, help="run only the variants whose name contains this text "
                    "(e.g. 'scaling')")
    a = ap.parse_args()
    if not SHARED.is_file():
        print(f"skip: {SHARED} not present")
        return 0
    from pilotsim.case.load import load_case
    from pilotsim.stages.markers import chain_along, compare_with_emg, track_markers

    base = yaml.safe_load((ROOT / "tools" / "pyomeca_trial_case.yaml").read_text())
    base["recording"]["file"] = str(SHARED)
    reg = base["recording"].pop("registration")
    sc = base["recording"].pop("scaling")
    variants = {
        "none (lab frame as seat frame)": {},
        "ISB thorax, one transform (whole trial)": {"registration": {**reg, "per_frame": False}},
        "ISB thorax, per frame": {"registration": reg},
        "ISB thorax, per frame + scaling": {"registration": reg, "scaling": sc},
        "ISB thorax, per frame + uniform scaling, 3 pairs (+ ACRO_tip-EPICl)": {
            "registration": reg, "scaling": {**sc, "segments": [UPPER] + sc["segments"]}},
        "ISB thorax, per frame + per-segment scaling, 3 pairs": {
            "registration": reg, "scaling": {**sc, "segments": [UPPER] + sc["segments"], "mode": "per_segment"}},
        "ISB thorax, per frame + uniform scaling, 3 pairs, static window 0-0.3 s": {
            "registration": reg, "scaling": {**sc, "segments": [UPPER] + sc["segments"], "window_s": STATIC}},
        "ISB thorax, per frame + per-segment scaling, 3 pairs, static window 0-0.3 s": {
            "registration": reg, "scaling": {**sc, "segments": [UPPER] + sc["segments"], "mode": "per_segment",
                                             "window_s": STATIC}},
    }
    chain_variant = "ISB thorax, per frame + scaling"
    d = Path(tempfile.mkdtemp())
    last = None
    for name, extra in variants.items():
        if a.only and a.only not in name:
            continue
        raw = yaml.safe_load(yaml.safe_dump(base))
        raw["recording"].update(extra)
        (d / "c.yaml").write_text(yaml.safe_dump(raw))
        case = load_case(str(d / "c.yaml"))
        t0 = time.perf_counter()
        ik = track_markers(case, every=a.every, for_chain=a.chain and name == chain_variant)
        dt = time.perf_counter() - t0
        r = ik.info["registration"]
        s = ik.info["scaling"]
        print(f"| {name} | " + " | ".join(f"{v:.1f}" for v in ik.rms_mm) +
              f" | {'' if r is None else ', '.join(f'{v:.1f}' for v in r.rms_mm)} | "
              f"{'' if s is None else scale_text(s)} | {len(ik.t)} frames, {dt:.0f} s |")
        if hasattr(s, "factors"):
            for (ra, rb, ma, mb, dr, dm), du, ds in zip(s.pairs, s.d_uniform, s.d_scaled):
                print(f"    pair {ra}-{rb}: recorded {1e3 * dr:.1f} mm, model {1e3 * dm:.1f}, uniform {1e3 * du:.1f}, "
                      f"per segment {1e3 * ds:.1f}")
        if name == chain_variant:
            last = (case, ik)
    if last is None:
        return 0
    print("markers:", ", ".join(f"{k} -> {v}" for k, v in zip(last[1].recorded, last[1].model_markers)))
    th = np.degrees(last[1].theta)
    print("angle ranges [deg]:", ", ".join(f"{n} {lo:.0f}..{hi:.0f}" for n, lo, hi in
                                          zip(last[1].angle_names, th.min(0), th.max(0))))
    if not a.chain:
        return 0
    case, ik = last
    cs = ik.info["case"]
    model = ik.info["model"]
    t0 = time.perf_counter()
    ch = chain_along(cs, model, ik.t, ik.q, objectives=["min_norm", "min_total_activation", "metabolic", "min_force"])
    print(f"chain: {len(ik.t)} frames, {time.perf_counter() - t0:.0f} s; peak |torque| [N m]: " +
          ", ".join(f"{n} {v:.2f}" for n, v in zip(ch.angle_names, np.abs(ch.torque).max(0))))
    print("failed frames:", ch.failed)
    runs = compare_with_emg(cs, model, ch, ik.info["recording"], where=str(SHARED))
    chans = list(runs[0].agreement)
    print("| variant | " + " | ".join(chans) + " |")
    for tr in runs:
        print(f"| {tr.objective} | " + " | ".join(f"{tr.agreement[c].r:.2f} / {tr.agreement[c].rms:.2f}"
                                                  for c in chans) + " |")
    print("onset/offset model vs EMG [s] (min_norm): " + "; ".join(
        f"{c} {runs[0].agreement[c].onset_s[0]:.2f}/{runs[0].agreement[c].onset_s[1]:.2f}, "
        f"{runs[0].agreement[c].offset_s[0]:.2f}/{runs[0].agreement[c].offset_s[1]:.2f}" for c in chans))
    tau = ch.info["tau"]
    print(f"tau: {len(tau.movements)} movements of the grip point; tau_dot median "
          f"{np.nanmedian(tau.tau_dot) if np.isfinite(tau.tau_dot).any() else float('nan'):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
