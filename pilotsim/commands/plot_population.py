"""``pilotsim plot-population SUMMARY --out FILE``: BDFT band and frequency vs stature of a batch."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np


def population_band(summary, percentiles=(5.0, 50.0, 95.0)) -> dict:
    """BDFT magnitude band over the cases of ``summary.h5`` (stage ``batch_bdft``).

    Returns ``frequency_hz``, ``position_pct``, ``n_cases`` and ``bands``: an array
    (len(percentiles), n_positions, n_freq) of percentiles of |lever rotation / seat
    acceleration| over the cases [rad/(m/s^2)].
    """
    from pilotsim.errors import DataError
    from pilotsim.io.hdf5 import list_stages, read_stage
    from pilotsim.orchestration.batch import SUMMARY_BDFT_STAGE

    if SUMMARY_BDFT_STAGE not in list_stages(summary):
        raise DataError(f"{summary}: no '{SUMMARY_BDFT_STAGE}' stage (no successful case, or cases with "
                        f"different frequency grids/positions); expected a pilotsim batch summary.h5")
    b = read_stage(summary, SUMMARY_BDFT_STAGE)
    mag = np.abs(np.asarray(b["lever_rotation"]))  # (case, position, freq)
    return {"frequency_hz": np.asarray(b["frequency_hz"]), "position_pct": np.asarray(b["position_pct"]),
            "n_cases": mag.shape[0], "percentiles": list(percentiles),
            "bands": np.percentile(mag, list(percentiles), axis=0), "case_index": np.asarray(b["case_index"])}


def frequency_vs_stature(summary, which: str = "reflex") -> dict:
    """position_pct -> (stature_m, f_hz) of the ok cases (``which``: 'reflex' or 'intrinsic')."""
    from pilotsim.errors import DataError
    from pilotsim.io.hdf5 import read_stage
    from pilotsim.orchestration.batch import SUMMARY_STAGE

    t = read_stage(summary, SUMMARY_STAGE)
    if "param_pilot.stature_m" not in t:
        raise DataError(f"{summary}: batch table has no pilot.stature_m column (not a population batch); "
                        f"expected a summary of a grid with 'population:'")
    st = np.asarray(t["param_pilot.stature_m"], dtype=float)
    ok = np.array([s == "ok" for s in t["status"]])
    out = {}
    for k in t:
        if k.startswith("metric_f_hz_p") and k.endswith(f"_{which}"):
            pos = float(k[len("metric_f_hz_p"):-len(which) - 1])
            f = np.asarray(t[k], dtype=float)
            m = ok & np.isfinite(f)
            out[pos] = (st[m], f[m])
    return dict(sorted(out.items()))


def plot_population(summary, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    band = population_band(summary)
    fvs = None
    try:
        fvs = frequency_vs_stature(summary)
    except Exception:  # noqa: BLE001 - non-population batches: band only
        fvs = None
    ncol = 2 if fvs else 1
    fig, axes = plt.subplots(1, ncol, figsize=(6.0 * ncol, 4.2), squeeze=False)
    ax = axes[0, 0]
    f = band["frequency_hz"]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, pos in enumerate(band["position_pct"]):
        c = colors[j % len(colors)]
        lo, med, hi = band["bands"][:, j, :]
        ax.fill_between(f, lo, hi, color=c, alpha=0.25, lw=0)
        ax.plot(f, med, color=c, label=f"{pos:g}% travel: median, 5-95%")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|lever rotation / seat z acc.| [rad/(m/s^2)]")
    ax.set_title(f"linear BDFT over {band['n_cases']} cases (with reflex)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    if fvs:
        ax = axes[0, 1]
        for j, (pos, (s, fr)) in enumerate(fvs.items()):
            ax.plot(s, fr, "o", ms=4, color=colors[j % len(colors)], label=f"{pos:g}% travel")
        ax.set_xlabel("stature [m]")
        ax.set_ylabel("equivalent frequency with reflex [Hz]")
        ax.set_title("frequency vs stature")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


@click.command("plot-population")
@click.argument("summary", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="figure file (.png, .svg or .pdf)")
def command(summary, out):
    """Population figure of a batch SUMMARY (summary.h5): BDFT band (median and 5-95% envelope)
    per lever position and equivalent frequency vs stature."""
    if out.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise click.BadParameter(f"expected a .png, .svg or .pdf file name, got {out}", param_hint="--out")
    plot_population(summary, out)
    click.echo(f"wrote {out}")
