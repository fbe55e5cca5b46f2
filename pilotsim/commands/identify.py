"""``pilotsim identify DATA``: H1 estimate and second-order fit of a measured/simulated run."""
from __future__ import annotations

import click

from pilotsim.commands._common import overwrite_option

from pilotsim.stages.identify import BASIS_POWER, identify_file


def parse_band(ctx, param, value):
    """``'1:7.5'`` -> (1.0, 7.5) [Hz]."""
    try:
        lo, hi = (float(v) for v in value.split(":"))
    except ValueError:
        raise click.BadParameter(f"expected F_LO:F_HI in Hz (e.g. 1:7.5), got {value!r}") from None
    if not 0 <= lo < hi:
        raise click.BadParameter(f"expected 0 <= F_LO < F_HI, got {value!r}")
    return lo, hi


def _write_result(out, ident) -> None:
    from pilotsim.io.hdf5 import Dataset, write_stage

    fit = ident.fit
    data = {
        "frequency_hz": Dataset(ident.frf.freq_hz, "Hz", description="H1 estimate frequencies"),
        "H": Dataset(ident.frf.H, "output/input", dims=("frequency_hz",),
                     description=f"H1 estimate {ident.output_key} per {ident.input_key}"),
        "coherence": Dataset(ident.frf.coherence, "1", dims=("frequency_hz",)),
    }
    attrs = {
        "source": ident.source, "input_key": ident.input_key, "output_key": ident.output_key,
        "band_hz": list(ident.band), "fit_model": "(b1 s + b0)/(s^2 + a1 s + a0)",
        "b1": fit.b1, "b0": fit.b0, "a1": fit.a1, "a0": fit.a0, "f_n_hz": fit.f_n_hz,
        "zeta": fit.zeta, "rms_db_error": fit.rms_db_error, "mean_coherence": ident.mean_coherence,
    }
    write_stage(out, "identification", data, attrs)


@click.command("identify")
@overwrite_option
@click.argument("data", type=click.Path(dir_okay=False))
@click.option("--time-key", default="time", show_default=True, help="time column/dataset [s]")
@click.option("--input-key", default="platform_acceleration", show_default=True,
              help="input column/dataset (e.g. platform acceleration, m/s^2)")
@click.option("--output-key", default="lever_rotation", show_default=True,
              help="output column/dataset (e.g. lever rotation, rad)")
@click.option("--group", default=None, help="HDF5 group holding the datasets (default: root)")
@click.option("--band", default="1:7.5", show_default=True, callback=parse_band,
              help="frequency band F_LO:F_HI [Hz] of the estimate and the fit")
@click.option("--nperseg", type=int, default=None, help="Welch segment length [samples] (default N/8)")
@click.option("--basis", type=click.Choice(sorted(BASIS_POWER)), default="acceleration", show_default=True,
              help="fit the response per seat acceleration, velocity or displacement")
@click.option("--out", type=click.Path(dir_okay=False), default=None,
              help="write the estimate and fit to this HDF5 result file (group /identification)")
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="write a Bode plot of estimate and fit (PNG and SVG)")
def command(data, time_key, input_key, output_key, group, band, nperseg, basis, out, plot):
    """Identify natural frequency and damping from a time history DATA (CSV with a header row, or
    HDF5): H1 estimate over the band, then a fit (b1 s + b0)/(s^2 + a1 s + a0)."""
    ident = identify_file(data, time_key=time_key, input_key=input_key, output_key=output_key,
                          band=band, group=group, nperseg=nperseg, basis=basis)
    fit = ident.fit
    click.echo(f"{data}: {output_key} per {input_key}, {band[0]:g}-{band[1]:g} Hz, "
               f"{ident.frf.freq_hz.size} frequencies")
    click.echo(f"f_n = {fit.f_n_hz:.4f} Hz")
    click.echo(f"zeta = {fit.zeta:.4f}")
    click.echo(f"mean coherence = {ident.mean_coherence:.4f}")
    click.echo(f"fit: b1 = {fit.b1:.6g}, b0 = {fit.b0:.6g}, a1 = {fit.a1:.6g}, a0 = {fit.a0:.6g} "
               f"(per seat {basis}), RMS error {fit.rms_db_error:.3f} dB")
    if out:
        _write_result(out, ident)
        click.echo(f"wrote {out}")
    if plot:
        import numpy as np

        from pilotsim.stages.compare import bode_figure

        f = ident.frf.freq_hz
        fitted = fit.freqresp(f) / (2j * np.pi * f) ** BASIS_POWER[basis]
        png, svg = bode_figure(f, {"H1 estimate": ident.frf.H, "second-order fit": fitted}, plot,
                               units="dB", title=f"{output_key} / {input_key}")
        click.echo(f"wrote {png} and {svg}")
