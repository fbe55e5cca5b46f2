"""``pilotsim recording FILE``: what a C3D/CSV recording holds, and its EMG envelopes."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from pilotsim.commands._common import FiniteFloat, check_output


def _emg_channels(rec) -> list[str]:
    """Labelled EMG channels: label mentions EMG and the first part is not a generic sensor name."""
    out = []
    for n in rec.analog_names:
        head = n.split(".")[0]
        if "EMG" in n.upper() and not head.lower().startswith("sensor"):
            out.append(n)
    return out


@click.command("recording")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--emg", "channels", multiple=True, help="EMG channel to process (repeatable; default: every "
              "labelled EMG channel)")
@click.option("--band", type=(float, float), default=(20.0, 450.0), show_default=True,
              help="band-pass edges [Hz] (pilotsim.stages.emg: De Luca 2010 high-pass, SENIAM band)")
@click.option("--envelope-hz", type=FiniteFloat(lo=0, lo_open=True), default=6.0, show_default=True, help="linear-envelope low-pass [Hz]")
@click.option("--plot", "plot", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="figure of the normalised EMG envelopes (PNG/SVG/PDF by suffix)")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="write the envelopes to this HDF5 file (stage 'emg_envelopes')")
def command(file, channels, band, envelope_hz, plot, out):
    """Markers, analog channels and the EMG envelopes of a recording (C3D or CSV)."""
    from pilotsim.io.recording import read_recording
    from pilotsim.stages.emg import EmgProcessing, envelope

    for p_, where in ((out, "--out"), (plot, "--plot")):
        if p_ is not None:
            check_output(p_, where)   # before any computation: nothing half-done
    rec = read_recording(file)
    click.echo(f"{rec.path}: {rec.duration_s:.2f} s")
    nan = np.isnan(rec.markers[..., 0]).mean() * 100 if rec.markers.size else 0.0
    click.echo(f"  markers : {len(rec.marker_names)} at {rec.marker_rate_hz:g} Hz ({rec.markers.shape[0]} frames, "
               f"{nan:.1f} % missing samples)")
    if rec.marker_names:
        click.echo("            " + ", ".join(rec.marker_names[:10]) + (", ..." if len(rec.marker_names) > 10 else ""))
    click.echo(f"  analogs : {len(rec.analog_names)} at {rec.analog_rate_hz:g} Hz")
    names = list(channels) or _emg_channels(rec)
    if not names:
        click.echo("  EMG     : no labelled EMG channel (name one with --emg)")
        return
    p = EmgProcessing(band_hz=tuple(band), envelope_hz=envelope_hz)
    env = {}
    click.echo(f"  EMG     : {len(names)} channel(s), band {band[0]:g}-{band[1]:g} Hz, envelope {envelope_hz:g} Hz, "
               f"normalised to the trial's peak")
    click.echo(f"  {'channel':<22}{'raw RMS':>12}{'peak at s':>11}{'mean env':>10}")
    t = rec.analog_times
    for n in names:
        x = rec.channel(n)
        e = envelope(x, rec.analog_rate_hz, p, where=f"{rec.path}: channel {n}")
        env[n] = e
        unit = rec.analog_units[rec.analog_names.index(n)] if n in rec.analog_names else ""
        rms = float(np.sqrt(np.nanmean((x - np.nanmean(x)) ** 2)))
        click.echo(f"  {n:<22}{rms:>10.3g} {unit or '?':<2}{t[int(np.argmax(e))]:>9.2f}{float(e.mean()):>10.3f}")
    if plot is not None:
        from pilotsim.viz.plots import save_figure
        from pilotsim.viz.recordings import emg_envelopes_figure

        save_figure(emg_envelopes_figure(t, env, f"{rec.path.name}: EMG linear envelopes (each normalised to its peak)"), plot)
        click.echo(f"figure: {plot}")
    if out is not None:
        from pilotsim.io.hdf5 import Dataset, write_stage

        data = {"time": Dataset(t, "s", ("time",), "analog time base"),
                "channel": list(env),
                "envelope": Dataset(np.array(list(env.values())), "1", ("channel", "time"),
                                    "EMG linear envelope normalised to the trial's peak")}
        from pilotsim.runinfo import RERUN_INPUTS_ATTR, rerun_inputs

        write_stage(out, "emg_envelopes", data, {"source": str(rec.path), "band_hz": list(band),
                                                  "envelope_hz": float(envelope_hz), "normalise": "peak",
                                                  RERUN_INPUTS_ATTR: rerun_inputs(file=file)})
        click.echo(f"results: {out}")
