"""``pilotsim emg-spm TRIALS.yaml``: 1-D SPM regression of EMG envelopes on a per-trial score.

TRIALS.yaml (paths relative to it)::

    channel: Biceps            # EMG channel of every trial (a trial may name its own)
    window_s: [0.5, 4.5]       # time window normalised to 0-100 % (default: the whole trial)
    normalise_time: true       # false: curves on the trials' own time axis (equal lengths required)
    alpha: 0.05
    processing: {band_hz: [20, 450], envelope_hz: 6}
    trials:
      - {file: trial01.c3d, score: 3}     # e.g. a Bedford workload rating
      - {file: trial02.c3d, score: 7, channel: Biceps.EMG4}
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated

import click
import numpy as np

from pilotsim.commands._common import check_output
from pydantic import Field

from pilotsim.schema import Strict


class _Processing(Strict):
    band_hz: Annotated[list[float], Field(min_length=2, max_length=2)] = [20.0, 450.0]
    order: int = Field(4, ge=1, le=8)
    envelope_hz: float = Field(6.0, gt=0)


class _Trial(Strict):
    file: str
    score: float = Field(allow_inf_nan=False)
    channel: str | None = None
    window_s: Annotated[list[float], Field(min_length=2, max_length=2)] | None = None


class TrialSet(Strict):
    channel: str | None = None
    window_s: Annotated[list[float], Field(min_length=2, max_length=2)] | None = None
    nodes: int = Field(101, ge=11, le=10001)
    normalise_time: bool = Field(True, description="time-normalise each trial's window to 0-100 %; false: "
                                 "the curves are taken on the trials' own time axis, which must then have "
                                 "the same length")
    alpha: float = Field(0.05, gt=0, lt=0.5)
    two_tailed: bool = True
    processing: _Processing = _Processing()
    trials: list[_Trial] = Field(min_length=4)


def load_trials(path: Path):
    """(TrialSet, curves (J, nodes), scores (J,)) with every trial's envelope time-normalised."""
    from pilotsim.errors import CaseError, DataError
    from pilotsim.io.recording import read_recording
    from pilotsim.schema import read_raw, validate
    from pilotsim.stages.emg import EmgProcessing, envelope, time_normalise

    ts = validate(TrialSet, read_raw(path), str(path), error=CaseError)
    proc = EmgProcessing(band_hz=tuple(ts.processing.band_hz), order=ts.processing.order,
                         envelope_hz=ts.processing.envelope_hz)
    curves = []
    first = None
    for i, tr in enumerate(ts.trials):
        ch = tr.channel or ts.channel
        if not ch:
            raise CaseError(f"{path}: trials[{i}].channel: no channel (give 'channel' for the set or the trial)")
        f = Path(tr.file) if Path(tr.file).is_absolute() else path.parent / tr.file
        rec = read_recording(f)
        e = envelope(rec.channel(ch), rec.analog_rate_hz, proc, where=f"{f}: channel {ch}")
        win = tr.window_s or ts.window_s
        if not ts.normalise_time:
            ta = rec.analog_times
            dur = (win[1] - win[0]) if win else float(ta[-1] - ta[0])
            if first is None:
                first = (dur, f, rec.analog_rate_hz)
            elif abs(dur - first[0]) > 0.5 / min(rec.analog_rate_hz, first[2]):
                raise DataError(f"{path}: trials[{i}] ({f}): {dur:g} s long, trials[0] ({first[1]}) {first[0]:g} s: "
                                f"trials of different lengths need normalise_time: true (or a common window_s)")
        try:
            curves.append(time_normalise(rec.analog_times, e, ts.nodes, win))
        except Exception as exc:  # noqa: BLE001 - DataError with the window; name the trial
            raise CaseError(f"{path}: trials[{i}].window_s: {exc}") from None
    return ts, np.array(curves), np.array([t.score for t in ts.trials])


@click.command("emg-spm")
@click.argument("trials", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--plot", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="figure: curves coloured by score, SPM{t} with its critical threshold")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="write the result to this HDF5 file (stage 'emg_spm')")
def command(trials, plot, out):
    """SPM regression of time-normalised EMG envelopes on the trials' scores (spm1d)."""
    from pilotsim.stages.emg import spm_regression

    for p_, where in ((out, "--out"), (plot, "--plot")):
        if p_ is not None:
            check_output(p_, where)   # before any computation: nothing half-done
    ts, Y, x = load_trials(trials)
    r = spm_regression(Y, x, alpha=ts.alpha, two_tailed=ts.two_tailed, where=str(trials))
    click.echo(f"{trials}: {len(x)} trials, scores {x.min():g}-{x.max():g}, {ts.nodes} nodes; SPM{{t}} regression, "
               f"alpha {ts.alpha:g} ({'two' if ts.two_tailed else 'one'}-tailed): t* = {r.zstar:.3f}, "
               f"FWHM {r.fwhm:.2f} nodes, df {r.df[1]:g}")
    if not r.clusters:
        click.echo("  no supra-threshold cluster: no significant relation of the EMG to the score in any part "
                   "of the window")
    else:
        click.echo(f"  {'cluster %':<16}{'p':>10}{'slope /score':>14}{'r':>7}{'p (linear)':>12}")
        for c in r.clusters:
            click.echo(f"  {c.start_pct:5.1f} - {c.end_pct:5.1f}   {c.p:>10.3g}{c.slope:>14.4g}{c.r:>7.3f}{c.p_linear:>12.3g}")
    if plot is not None:
        from pilotsim.viz.plots import save_figure
        from pilotsim.viz.recordings import spm_figure

        save_figure(spm_figure(Y, x, r, two_tailed=ts.two_tailed), plot)
        click.echo(f"figure: {plot}")
    if out is not None:
        from pilotsim.io.hdf5 import Dataset, write_stage

        data = {"node_pct": Dataset(np.linspace(0, 100, Y.shape[1]), "%", ("node_pct",)),
                "z": Dataset(r.z, "1", ("node_pct",), "SPM{t} of the regression on the score"),
                "curves": Dataset(Y, "1", ("trial", "node_pct"), "time-normalised EMG envelopes"),
                "trial": Dataset(np.arange(len(x)), "1", ("trial",)),
                "score": Dataset(x, "1", ("trial",)),
                "cluster_start_pct": Dataset(np.array([c.start_pct for c in r.clusters]), "%"),
                "cluster_end_pct": Dataset(np.array([c.end_pct for c in r.clusters]), "%"),
                "cluster_p": Dataset(np.array([c.p for c in r.clusters]), "1")}
        from pilotsim.runinfo import RERUN_INPUTS_ATTR, rerun_inputs

        recs = [Path(t.file) if Path(t.file).is_absolute() else Path(trials).parent / t.file for t in ts.trials]
        write_stage(out, "emg_spm", data, {"zstar": r.zstar, "alpha": ts.alpha, "fwhm_nodes": r.fwhm,
                                           "source": str(trials),
                                           RERUN_INPUTS_ATTR: rerun_inputs(trials=trials, _recordings=recs)})
        click.echo(f"results: {out}")
