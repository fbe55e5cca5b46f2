"""``pilotsim multisine CASE``: multisine seat excitation and identification (docs/methods.md 9).

A periodic random-phase multisine over ``multisine.band_hz`` with the axis's RMS acceleration;
H1 estimate and coherence of the lever rotation per seat acceleration, second-order fit ->
natural frequency and damping. Prints the estimate table and the fit, writes ``/multisine``.
"""
from __future__ import annotations

import click

from pilotsim.commands._common import FiniteFloat, check_output
from pilotsim.commands._common import animate_option, overwrite_option, write_run_animation
from pilotsim.commands.sweep import default_out, load, operating_point_for, print_table
from pilotsim.errors import CaseError


@click.command("multisine")
@overwrite_option
@click.argument("case")
@click.option("--axis", type=click.Choice(["x", "y", "z", "roll", "pitch", "yaw"]), default=None,
              help="seat axis: translation x|y|z or rotation roll|pitch|yaw about direct.rotation_point_m "
              "(default: case multisine.axis)")
@click.option("--rms", type=FiniteFloat(lo=0, lo_open=True), default=None, help="RMS seat acceleration [m/s^2; rad/s^2 "
              "for rotations] (default: the case's multisine.rms_m_s2 / rms_rad_s2 of the axis)")
@click.option("--duration", type=FiniteFloat(lo=0, lo_open=True), default=None, help="run length [s] (default: case multisine.duration_s)")
@click.option("--position", type=FiniteFloat(lo=0, hi=100), default=None, help="collective position [%] (default: the case's)")
@click.option("--out", type=click.Path(dir_okay=False), default=None,
              help="result file (default results/<case name>/results.h5)")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="override a case key")
@animate_option
def command(case, axis, rms, duration, position, out, overrides, animate):
    """Multisine run of CASE: H1 estimate, coherence and second-order fit (f_n, zeta)."""
    from pilotsim.stages.direct import input_unit, is_rotational, multisine_run, write_multisine

    c = load(case, overrides)
    check_output(default_out(c, out))
    spec = c.spec.multisine
    upd = {}
    if axis is not None:
        upd["axis"] = axis
    if duration is not None:
        upd["duration_s"] = duration
    ax = axis or spec.axis
    if rms is not None:
        if not rms > 0:
            raise click.BadParameter(f"expected > 0 [m/s^2], got {rms!r}", param_hint="--rms")
        key = "rms_rad_s2" if is_rotational(ax) else "rms_m_s2"
        upd[key] = {**getattr(spec, key), ax: rms}
    spec = spec.model_copy(update=upd)
    table, key = (spec.rms_rad_s2, "rms_rad_s2") if is_rotational(ax) else (spec.rms_m_s2, "rms_m_s2")
    if ax not in table:  # before the operating point
        raise CaseError(f"{c.path}: multisine.{key}: no RMS for axis {ax!r} (given: {sorted(table)}); set it "
                        f"or use --rms")
    from pilotsim.io.hdf5 import check_replace

    # after the option checks (a bad option is named first), before the operating point
    check_replace(default_out(c, out), ("multisine",), case=c)
    op = operating_point_for(c, position)
    res = multisine_run(op, spec, reflex=c.spec.reflex, gravity_ramp_s=c.spec.sweep.gravity_ramp_s,
                        keep_poses=bool(animate), direct=c.spec.direct)
    u = input_unit(ax)
    print_table(res.freq_hz, res.H, None, res.angle_names,
                f"{c.name}: multisine {ax}, RMS {res.rms_m_s2:g} {u}, {res.band_hz[0]:g}-{res.band_hz[1]:g} Hz, "
                f"{res.freq_hz.size} lines, run {spec.duration_s:g} s in {res.wall_s:.1f} s", unit=u)
    for j, name in enumerate(res.angle_names):
        fit = res.fit[j]
        if fit.f_n_hz != fit.f_n_hz:  # NaN: a rotational input's response with the gravity tilt
            click.echo(f"{name}: no second-order fit (the response to a seat rotation includes the gravity "
                       f"tilt, alpha/s^2; not second-order-like), min coherence {res.coherence[j].min():.4f}")
            continue
        click.echo(f"{name}: f_n = {fit.f_n_hz:.4f} Hz, zeta = {fit.zeta:.4f}, min coherence "
                   f"{res.coherence[j].min():.4f}, fit RMS error {fit.rms_db_error:.3f} dB")
        from pilotsim.stages.identify import fit_warnings

        for w in fit_warnings(fit, res.band_hz):
            click.echo(f"Warning: {name}: {w}", err=True)
    path = default_out(c, out)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_multisine(path, res, op, case_text=c.resolved_text)
    click.echo(f"wrote {path} (/multisine)")
    if animate:
        write_run_animation(op, res.history, animate,
                            f"pilotsim multisine: {c.name}, seat {ax}, RMS {res.rms_m_s2:g} {u}")
