"""``pilotsim simulate CASE``: a free forward run (the limb released under gravity)."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from pilotsim.commands._common import check_output, command_line, set_option


@click.command("simulate")
@click.argument("case")
@click.option("--duration", type=float, default=1.0, show_default=True, help="simulated time [s] (0-60)")
@click.option("--dt", type=float, default=1e-3, show_default=True, help="fixed time step [s]")
@click.option("--activation", type=float, default=None,
              help="one activation for every muscle (default: the case's muscle_activation/default_activation)")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="write the run to this HDF5 file (stage 'free_run')")
@click.option("--animate", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="also write the run as a meshcat animation (one self-contained HTML file)")
@set_option
def command(case, duration, dt, activation, out, animate, overrides):
    """Release the case's limb from its reference posture under gravity (muscles at fixed activations, no
    reflex, no inceptor) and integrate; joint angles over time."""
    from rich.progress import Progress

    from pilotsim.case.load import load_case
    from pilotsim.stages.free_run import free_run

    for p_, where in ((out, "--out"), (animate, "--animate")):
        if p_ is not None:
            check_output(p_, where)   # before any computation: nothing half-done
    c = load_case(case, overrides)
    with Progress(transient=True) as prog:
        task = prog.add_task("free run", total=duration)
        run = free_run(c, duration_s=duration, dt_s=dt, activation=activation,
                       progress=lambda t: prog.update(task, completed=min(float(t), duration)))
    click.echo(f"{c.path}: free run {duration:g} s at dt {dt:g} s from the reference posture, activations "
               f"{run.activation.min():.3g}-{run.activation.max():.3g}, no reflex")
    click.echo(f"  {'angle':<24}{'start deg':>10}{'end deg':>10}{'min deg':>10}{'max deg':>10}")
    for i, n in enumerate(run.angle_names):
        th = np.degrees(run.theta[:, i])
        click.echo(f"  {n:<24}{th[0]:>10.2f}{th[-1]:>10.2f}{th.min():>10.2f}{th.max():>10.2f}")
    if out is not None:
        from pilotsim.io.hdf5 import Dataset, write_stage

        data = {"time_s": Dataset(run.t, "s", ("time_s",)), "angle": list(run.angle_names),
                "theta": Dataset(run.theta, "rad", ("time_s", "angle")), "body": list(run.body_names),
                "body_pos": Dataset(run.body_pos, "m", ("time_s", "body", "")),
                "body_rot": Dataset(run.body_rot, "1", ("time_s", "body", "", "")),
                "activation": Dataset(run.activation, "1")}
        write_stage(out, "free_run", data, {"duration_s": float(duration), "dt_s": float(dt), "reflex": "off",
                                            "start": "reference posture"},
                    case_text=c.resolved_text, command_line=command_line())
        click.echo(f"results: {out}")
    if animate is not None:
        from pilotsim.stages.animation_data import direct_animation
        from pilotsim.viz.animation import write_animation_html

        act = np.tile(run.activation, (len(run.t), 1)) if run.activation.size else None
        anim = direct_animation(run.model, run.body_names, run.t, run.body_pos, run.body_rot, act,
                                title=f"{c.name}: free run")
        animate.parent.mkdir(parents=True, exist_ok=True)
        write_animation_html(animate, anim)
        click.echo(f"animation: {animate}")
