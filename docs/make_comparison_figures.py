"""Regenerate docs/figures/comparison_*.png/.svg and docs/comparison.md.

    python docs/make_comparison_figures.py [RESULT.h5]

Without arguments: runs ``pilotsim impedance collective_left_p50`` (the default case, 10/50/90 %,
with and without reflex) into a temporary result file, then ``pilotsim compare`` against Mayo 1989
mesomorphic and ectomorphic (lever length and band from the case). With RESULT (holding
bdft_linear and its provenance) that file is compared. The metrics table of docs/comparison.md
is written from the comparison stage read back from the file; nothing is typed by hand.
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

DOCS = Path(__file__).parent
FIG = DOCS / "figures"
MD = DOCS / "comparison.md"
CASE = "collective_left_p50"
REFS = ("mayo-meso", "mayo-ecto")


def _run(*args):
    subprocess.run([sys.executable, "-m", "pilotsim", *map(str, args)], check=True, stdout=subprocess.DEVNULL)


def main(argv):
    from pilotsim.orchestration.compare import run_compare
    from pilotsim.io.hdf5 import read_provenance, read_stage
    from pilotsim.viz.plots import bode_figure

    if argv:
        result = Path(argv[0])
    else:
        result = Path(tempfile.mkdtemp()) / "results.h5"
        _run("impedance", CASE, "--out", result)
    out = run_compare(str(result), refs=REFS, echo=lambda *a: None)
    b = read_stage(result, "bdft_linear")
    cmp = read_stage(result, "comparison")
    imp = read_stage(result, "impedance")
    f, H, labels = b["frequency_hz"], np.atleast_2d(b["lever_rotation"]), list(b["labels"])
    K = np.array([float(np.ravel(k)[0]) for k in imp["K_n_m_rad"]])
    refs = {n: (cmp["references"][n]["frequency_hz"], cmp["references"][n]["response"]) for n in REFS}
    FIG.mkdir(parents=True, exist_ok=True)
    figs = []
    # (1) every setting against both references; (2) the case position with reflex only
    stable = {labels[i]: H[i] for i in range(len(labels)) if K[i] > 0}
    figs += bode_figure(f, {**stable, **refs}, FIG / "comparison_all_settings.png",
                        title=f"{CASE}: stable settings vs Mayo 1989 (L = {out['lever_length_m']:g} m)")
    prov = read_provenance(result)
    main_label = next(lab for i, lab in enumerate(labels) if lab.startswith("50%") and K[i] > 0 and "Kp=0 " not in lab)
    figs += bode_figure(f, {main_label: H[labels.index(main_label)], **refs}, FIG / "comparison_default.png",
                        title=f"{CASE} at 50 % with reflex vs Mayo 1989")
    figs += bode_figure(f, {main_label: H[labels.index(main_label)], **refs}, FIG / "comparison_default_db.png",
                        units="dB", title=f"{CASE} at 50 % with reflex vs Mayo 1989 (dB)")
    # metrics table from the stored stage
    at = cmp["_attrs"]
    rows = []
    from pilotsim.orchestration.compare import metric_rows

    for m in metric_rows(cmp["metrics"]):
        a = m
        i = int(a["setting"])
        rows.append((i, a["reference"], "| " + " | ".join([
            a["label"] + ("" if K[i] > 0 else " (unstable, K < 0)"), a["reference"],
            f"{float(m['peak_hz_model']):.2f} / {float(m['peak_hz_ref']):.2f}", f"{float(m['peak_ratio']):.3f}",
            f"{float(m['rms_db_error']):.2f}", f"{float(m['mean_phase_error_deg']):.1f}",
            f"{float(m['f_n_hz_model']):.2f} / {float(m['f_n_hz_ref']):.2f}",
            f"{float(m['zeta_model']):.3f} / {float(m['zeta_ref']):.3f}"]) + " |"))
    rows.sort(key=lambda r: (r[0], REFS.index(r[1]) if r[1] in REFS else 99))
    st = [m for m in metric_rows(cmp["metrics"]) if K[int(m["setting"])] > 0]
    rng = lambda key, ms=st: (min(float(m[key]) for m in ms), max(float(m[key]) for m in ms))  # noqa: E731
    fm, fr, db, pr = rng("f_n_hz_model"), rng("f_n_hz_ref"), rng("rms_db_error"), rng("peak_ratio")
    zr = rng("zeta_ref")
    # the settings with the case's reflex (label without "Kp=0 ") and the intrinsic ones, apart
    refl = [m for m in st if "Kp=0 " not in labels[int(m["setting"])]]
    intr = [m for m in st if "Kp=0 " in labels[int(m["setting"])]]
    fx, zx, px, dx = rng("f_n_hz_model", refl), rng("zeta_model", refl), rng("peak_ratio", refl), rng("rms_db_error", refl)
    fi = rng("f_n_hz_model", intr) if intr else (float("nan"), float("nan"))
    unstable = [labels[i] for i in range(len(labels)) if not K[i] > 0]
    reading = (
        f"Reading (ranges over the stable settings). With the case's reflex the fitted resonance is "
        f"{fx[0]:.2f}-{fx[1]:.2f} Hz against Mayo's body mode {fr[0]:.2f}-{fr[1]:.2f} Hz "
        f"({'below' if fx[1] < fr[0] else 'overlapping'} it: "
        f"{100 * min(1 - fx[1] / fr[0], 1 - fx[0] / fr[1]):.0f}-{100 * max(1 - fx[1] / fr[0], 1 - fx[0] / fr[1]):.0f} % "
        f"lower), with a damping ratio of {zx[0]:.2f}-{zx[1]:.2f} against Mayo's {zr[0]:.2f}-{zr[1]:.2f}: the "
        f"model's lever mode is {'less' if zx[1] < zr[0] else 'not less'} damped than the measured pilots', its peak is {px[0]:.2f}-{px[1]:.2f} "
        f"times Mayo's, and the RMS dB error over the band is {dx[0]:.2f}-{dx[1]:.2f} dB. Intrinsic "
        f"(Kp = Kd = 0) the resonance is {fi[0]:.2f}-{fi[1]:.2f} Hz, far below Mayo's. Over all stable "
        f"settings: peak ratio {pr[0]:.2f}-{pr[1]:.2f}, RMS dB error {db[0]:.2f}-{db[1]:.2f} dB. No parameter "
        f"was fitted to Mayo (docs/validation.md discusses the remaining gap).")
    if unstable:
        reading += (" Settings marked unstable (negative stiffness) have no physical steady response; "
                    "their metrics are listed for completeness only.")
    text = f"""# Comparison of the default case with Mayo 1989

Written by `python docs/make_comparison_figures.py` (do not edit by hand): the default collective
case `{CASE}` (`pilotsim impedance {CASE}`: 10/50/90 % of travel, intrinsic Kp = Kd = 0 and with
the case's reflex) compared by `pilotsim compare` with Mayo's (1989) hand-acceleration models of a
mesomorphic and an ectomorphic pilot converted to lever rotation per seat acceleration,
(H - 1)/(L (s - a1)(s - a2)), L = {at['lever_length_m']:g} m, integrator poles
{', '.join(f'{p:g}' for p in at['integrator_poles_rad_s'])} rad/s (pilotsim's modelling choice).
Metrics over {at['band_hz'][0]:g}-{at['band_hz'][1]:g} Hz (`pilotsim.stages.compare.compare_frf`):
peak of the lever rotation per seat *velocity* (model / reference and their ratio), RMS of the dB
error 20 log10|H_model/H_ref|, mean phase error, and f_n / zeta of a second-order fit of each curve.
Result file provenance: pilotsim {prov.get('pilotsim_version', '?')}, git {prov.get('git_commit') or '-'},
written {prov.get('modified_utc', '?')} UTC.

| setting | reference | peak Hz model / ref | peak ratio | RMS dB error | mean phase error deg | f_n Hz model / ref | zeta model / ref |
|---|---|---|---|---|---|---|---|
""" + "\n".join(r[2] for r in rows) + f"""

{reading}

![{main_label} vs Mayo 1989](figures/comparison_default.png)

![stable settings vs Mayo 1989](figures/comparison_all_settings.png)

dB version: [figures/comparison_default_db.png](figures/comparison_default_db.png); SVGs next to the PNGs.
"""
    MD.write_text(text, encoding="utf-8")
    print(f"wrote {MD} and {', '.join(str(p.name) for p in figs)}")


if __name__ == "__main__":
    main(sys.argv[1:])
