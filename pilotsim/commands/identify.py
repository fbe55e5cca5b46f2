"""``pilotsim identify DATA``: H1 estimate and second-order fit of a measured/simulated run."""
from __future__ import annotations

import click

from pilotsim.commands._common import overwrite_option
from pilotsim.stages.identify import BASIS_POWER


def parse_band(ctx, param, value):
    """``'1:7.5'`` -> (1.0, 7.5) [Hz]."""
    if value is None:
        return None
    try:
        lo, hi = (float(v) for v in value.split(":"))
    except ValueError:
        raise click.BadParameter(f"expected F_LO:F_HI in Hz (e.g. 1:7.5), got {value!r}") from None
    if not 0 <= lo < hi < float("inf"):
        raise click.BadParameter(f"expected 0 <= F_LO < F_HI, got {value!r}")
    return lo, hi


def _write_result(out, ident, source) -> None:
    from pilotsim.io.hdf5 import Dataset, write_stage
    from pilotsim.runinfo import RERUN_INPUTS_ATTR, rerun_inputs

    fit = ident.fit
    data = {
        "frequency_hz": Dataset(ident.frf.freq_hz, "Hz", description="H1 estimate frequencies"),
        "H": Dataset(ident.frf.H, "output/input", dims=("frequency_hz",),
                     description=f"H1 estimate {ident.output_key} per {ident.input_key}"),
        "coherence": Dataset(ident.frf.coherence, "1", dims=("frequency_hz",)),
    }
    attrs = {
        "source": ident.source, "input_key": ident.input_key, "output_key": ident.output_key,
        "band_hz": list(ident.band), "fit_model": "(b1 s + b0)/(s^2 + a1 s + a0)", "basis": ident.basis,
        "method": ident.method, "fit_weights": "coherence",
        "b1": fit.b1, "b0": fit.b0, "a1": fit.a1, "a0": fit.a0, "f_n_hz": fit.f_n_hz,
        "zeta": fit.zeta, "rms_db_error": fit.rms_db_error, "mean_coherence": ident.mean_coherence,
        RERUN_INPUTS_ATTR: rerun_inputs(data=source),
    }
    write_stage(out, "identification", data, attrs)


@click.command("identify")
@overwrite_option
@click.argument("data", type=click.Path(dir_okay=False))
@click.option("--time-key", default=None, help="time column/dataset [s] (default: time)")
@click.option("--input-key", default=None,
              help="input column/dataset, e.g. platform acceleration, m/s^2 (default: platform_acceleration)")
@click.option("--output-key", default=None,
              help="output column/dataset, e.g. lever rotation, rad (default: lever_rotation)")
@click.option("--group", default=None, help="HDF5 group holding the datasets (default: root)")
@click.option("--axis", default="0", show_default=True,
              help="inceptor axis (name or index) of a pilotsim multisine result")
@click.option("--band", default=None, callback=parse_band,
              help="frequency band F_LO:F_HI [Hz] of the estimate and the fit (default: a multisine "
                   "result's band, else 1:7.5)")
@click.option("--nperseg", type=click.IntRange(min=2), default=None, help="Welch segment length [samples] (default N/8)")
@click.option("--basis", type=click.Choice(sorted(BASIS_POWER)), default="acceleration", show_default=True,
              help="fit the response per seat acceleration, velocity or displacement (another basis is "
                   "another second-order model: its f_n differs)")
@click.option("--out", type=click.Path(dir_okay=False), default=None,
              help="write the estimate and fit to this HDF5 result file (group /identification)")
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="write a Bode plot of estimate and fit with the coherence (PNG and SVG)")
def command(data, time_key, input_key, output_key, group, axis, band, nperseg, basis, out, plot):
    """Identify natural frequency and damping from a time history DATA (CSV with a header row, or
    HDF5): H1 estimate over the band, then a coherence-weighted fit (b1 s + b0)/(s^2 + a1 s + a0).

    A result file of ``pilotsim multisine`` needs no keys: its analysed window is read and analysed
    as the multisine run did (excited lines, two-period segments), which reproduces its f_n and zeta."""
    from pilotsim.stages.identify import identify_file, identify_multisine_result, multisine_group

    if multisine_group(data) and not (time_key or input_key or output_key or group) and nperseg is None:
        ident = identify_multisine_result(data, axis=int(axis) if axis.isdigit() else axis, band=band, basis=basis)
    else:
        ident = identify_file(data, time_key=time_key or "time", input_key=input_key or "platform_acceleration",
                              output_key=output_key or "lever_rotation", band=band or (1.0, 7.5), group=group,
                              nperseg=nperseg, basis=basis)
    fit, band = ident.fit, ident.band
    click.echo(f"{data}: {ident.output_key} per {ident.input_key}, {band[0]:g}-{band[1]:g} Hz, "
               f"{ident.frf.freq_hz.size} frequencies ({ident.method})")
    click.echo(f"f_n = {fit.f_n_hz:.4f} Hz")
    click.echo(f"zeta = {fit.zeta:.4f}")
    click.echo(f"mean coherence = {ident.mean_coherence:.4f}")
    click.echo(f"fit: b1 = {fit.b1:.6g}, b0 = {fit.b0:.6g}, a1 = {fit.a1:.6g}, a0 = {fit.a0:.6g} "
               f"(per seat {basis}, coherence-weighted), RMS error {fit.rms_db_error:.3f} dB")
    for w in ident.warnings:
        click.echo(f"Warning: {w}", err=True)
    if out:
        _write_result(out, ident, data)
        click.echo(f"wrote {out}")
    if plot:
        from pilotsim.viz.plots import plot_identification, save_figure

        paths = save_figure(plot_identification(ident), plot, both=True)
        click.echo(f"wrote {' and '.join(map(str, paths))}")
