"""``pilotsim sweep CASE``: sine sweep of the seat (direct time-domain runs, docs/methods.md 5).

One sine run per frequency (and axis) in worker processes, steady lever rotation per seat
acceleration by harmonic fit after ``settle_s``; prints a table and writes the group ``/sweep``
of the result file. Ctrl-C stops the workers and writes nothing.
"""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from pilotsim.commands._common import FiniteFloat, check_output
from pilotsim.commands._common import animate_option, overwrite_option, write_run_animation
from pilotsim.errors import CaseError


def parse_freqs(ctx, param, value):
    """``'1:8:0.5'`` (start:stop:step, stop included) or ``'1,2,4'`` -> list of Hz."""
    from pilotsim.commands._common import parse_range

    return parse_range(value, "--freqs", lo=0.0, lo_open=True, unit="Hz")


def operating_point_for(case, position_pct):
    """Fixed-activation equilibrium when the case gives activations, else the inverse chain."""
    from pilotsim.stages.equilibrium import fixed_activation_point

    if case.spec.muscle_activation is not None:
        return fixed_activation_point(case, position_pct)
    try:
        from pilotsim.stages.inverse import operating_point
    except ImportError as exc:
        raise CaseError(f"{case.path}: muscle_activation: not given and the inverse chain "
                        f"(pilotsim.stages.inverse.operating_point) is not available ({exc}); "
                        f"give fixed muscle_activation in the case") from None
    return operating_point(case, position_pct)


def default_out(case, out) -> Path:
    return Path(out) if out else Path("results") / case.name / "results.h5"


def load(case_name, overrides):
    from pilotsim.case.load import load_case

    return load_case(case_name, list(overrides))


def print_table(freqs, H, settled, names, title, unit="m/s^2"):
    click.echo(title)
    for j, name in enumerate(names):
        if len(names) > 1:
            click.echo(f"  {name}:")
        click.echo(f"  {'f [Hz]':>8} {f'|theta/a| [mrad/({unit})]':>26} {'phase [deg]':>12}"
                   + ("" if settled is None else f" {'settled':>8}"))
        for i, f in enumerate(freqs):
            st = "" if settled is None else f" {'yes' if settled[j][i] else 'NO':>8}"
            click.echo(f"  {f:8.3f} {1e3 * abs(H[j][i]):26.5f} {np.degrees(np.angle(H[j][i])):12.2f}{st}")


@click.command("sweep")
@overwrite_option
@click.argument("case")
@click.option("--axis", default=None, help="seat axis x|y|z (translation, m/s^2) or roll|pitch|yaw (rotation about "
              "direct.rotation_point_m, rad/s^2), or several comma-separated (default: case sweep.axis)")
@click.option("--freqs", default=None, callback=parse_freqs,
              help="frequencies START:STOP:STEP or F1,F2,... [Hz] (default: case sweep.freqs_hz)")
@click.option("--amplitude", type=FiniteFloat(lo=0, lo_open=True), default=None,
              help="seat acceleration amplitude [m/s^2; rad/s^2 for roll/pitch/yaw] for every axis (default: case "
              "sweep: 0.0101 m at 1 Hz -> 0.399 m/s^2; sweep.rotation_amplitude_rad_s2 for rotations)")
@click.option("--position", type=FiniteFloat(lo=0, hi=100), default=None, help="collective position [%] (default: the case's)")
@click.option("--workers", type=click.IntRange(min=0), default=None, help="worker processes (0 = all cores, 1 = serial; "
              "default: case sweep.workers)")
@click.option("--out", type=click.Path(dir_okay=False), default=None,
              help="result file (default results/<case name>/results.h5)")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="override a case key")
@click.option("--no-progress", is_flag=True, help="no progress bar")
@animate_option
@click.option("--animate-freq", type=float, default=None, help="frequency [Hz] of the animated run "
              "(default: the first of the sweep)")
def command(case, axis, freqs, amplitude, position, workers, out, overrides, no_progress, animate, animate_freq):
    """Sine sweep of CASE: lever rotation per seat acceleration by direct time-domain runs."""
    from pilotsim.stages.direct import _check_axis, input_unit, sweep, sweep_amplitude, write_sweep

    c = load(case, overrides)
    check_output(default_out(c, out))
    spec = c.spec.sweep
    if amplitude is not None and not amplitude > 0:
        raise click.BadParameter(f"expected > 0 [m/s^2], got {amplitude!r}", param_hint="--amplitude")
    axes = [a.strip() for a in (axis or spec.axis).split(",") if a.strip()]
    for a in axes:  # bad axes and missing amplitudes before the (long) operating point
        _check_axis(a, "--axis")
        if amplitude is None:
            try:
                sweep_amplitude(spec, a)
            except CaseError as e:
                raise CaseError(f"{c.path}: {e}") from None
    from pilotsim.io.hdf5 import check_replace

    # after the option checks (a bad option is named first), before the (long) operating point
    check_replace(default_out(c, out), ("sweep",), case=c)
    op = operating_point_for(c, position)
    res = sweep(op, spec, axes=axes if len(axes) > 1 else axes[0], freqs_hz=freqs, amplitude=amplitude,
                workers=workers, progress=not no_progress, reflex=c.spec.reflex, keep_poses=bool(animate),
                direct=c.spec.direct)
    results = res if isinstance(res, dict) else {axes[0]: res}
    for a, r in results.items():
        print_table(r.freqs_hz, r.H, r.settled, r.angle_names,
                    f"{c.name}: sweep {a}, A = {r.amplitude_m_s2:.4g} {input_unit(a)}, {len(r.freqs_hz)} frequencies, "
                    f"{r.workers} worker(s), {r.wall_s:.1f} s", unit=input_unit(a))
        if not r.settled.all():
            click.echo(f"  warning: {int((~r.settled).sum())} run(s) not settled after settle_s = "
                       f"{spec.settle_s:g} s (increase sweep.duration_s / settle_s)")
    path = default_out(c, out)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_sweep(path, res, op, case_text=c.resolved_text)
    click.echo(f"wrote {path} (/sweep)")
    if animate:
        r = results[axes[0]]
        fa = float(r.freqs_hz[0]) if animate_freq is None else float(animate_freq)
        if not np.any(np.isclose(r.freqs_hz, fa)):
            raise click.BadParameter(f"{fa:g} Hz is not a frequency of this sweep ({', '.join(f'{f:g}' for f in r.freqs_hz)})",
                                     param_hint="--animate-freq")
        run = r.runs[int(np.argmin(np.abs(r.freqs_hz - fa)))]
        write_run_animation(op, run.history, animate,
                            f"pilotsim sweep: {c.name}, seat {axes[0]} {r.amplitude_m_s2:.3g} {input_unit(axes[0])} "
                            f"at {fa:g} Hz")
