"""``pilotsim refs [NAME]``: the registry of published pilot models and their lever rotation."""
from __future__ import annotations

import click
import numpy as np

from pilotsim.commands._common import FiniteFloat
from pilotsim.references import list_references, load_reference, reference_metadata, to_lever_rotation


@click.command("refs")
@click.argument("name", required=False)
@click.option("--lever-length", type=FiniteFloat(lo=0, lo_open=True), default=None,
              help="lever length L [m] for the lever-rotation response (hand-acceleration models)")
@click.option("--alpha", type=(float, float), default=None,
              help="the two stable poles replacing the integrators [rad/s] (default: the reference's "
                   "params.alpha_rad_s, else -0.05 -0.1)")
@click.option("--input", "input_", type=click.Choice(["acceleration", "displacement"]),
              default="acceleration", show_default=True, help="seat input quantity")
@click.option("--freq", "freqs", type=FiniteFloat(lo=0, lo_open=True), multiple=True, default=(1.0, 3.0, 6.0), show_default=True,
              help="frequency [Hz] to print (repeatable)")
def command(name, lever_length, alpha, input_, freqs):
    """List the published pilot models, or show NAME (a registry name or a YAML file)."""
    if name is None:
        for n in list_references():
            meta = reference_metadata(n)
            click.echo(f"{n:<16} [{meta.get('status')}] {' '.join(str(meta.get('citation', '')).split())}")
        return
    ref = load_reference(name)
    click.echo(f"{ref.name}: {ref.citation}")
    click.echo(f"  {ref.kind}: {ref.input} -> {ref.output} [{ref.units}]")
    click.echo(f"  tf: num {np.asarray(ref.tf.num[0][0]).tolist()}, den {np.asarray(ref.tf.den[0][0]).tolist()}")
    if ref.verified:
        click.echo(f"  verified: {ref.verified}")
    if lever_length is None and ref.kind != "lever_rotation":
        click.echo("  (give --lever-length L [m] for the lever-rotation response)")
        return
    if alpha is None:
        alpha = tuple(ref.params.get("alpha_rad_s", (-0.05, -0.1)))
    sign = int(ref.params.get("axis_sign", 1))
    g = to_lever_rotation(ref, lever_length, alpha=alpha, input=input_, sign=sign)
    units = "rad/(m/s^2)" if input_ == "acceleration" else "rad/m"
    conv = ("as published" if ref.kind == "lever_rotation"
            else f"L = {lever_length} m, alpha = {list(alpha)} rad/s")
    click.echo(f"  lever rotation per seat {input_} ({conv}, sign {sign:+d}):")
    click.echo(f"  {'f [Hz]':>8}{'|H| [' + units + ']':>22}{'|H| [dB]':>10}{'phase [deg]':>13}")
    for f in freqs:
        h = complex(g(2j * np.pi * f))
        click.echo(f"  {f:>8g}{abs(h):>22.6g}{20 * np.log10(abs(h)):>10.2f}{np.degrees(np.angle(h)):>13.2f}")
