"""``pilotsim pose CASE --set-coord NAME=DEG ...``: the limb at given joint angles."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from pilotsim.commands._common import check_output, command_line, set_option
from pilotsim.errors import CaseError


@click.command("pose")
@click.argument("case")
@click.option("--set-coord", "coords", multiple=True, metavar="NAME=DEG",
              help="motor angle value [deg] (repeatable); the other angles keep their reference values")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="write the posture, muscle lengths and moment arms to this HDF5 file (stage 'pose')")
@click.option("--animate", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="also write the posture as a (one-frame) meshcat animation HTML file")
@set_option
def command(case, coords, out, animate, overrides):
    """Set joint angles of the case's limb (no inceptor) and print the muscle lengths and moment arms there."""
    from pilotsim.case.load import load_case
    from pilotsim.stages.pose import pose

    values = {}
    for c in coords:
        key, sep, val = c.partition("=")
        try:
            if not sep or not key.strip():
                raise ValueError
            values[key.strip()] = float(val)
        except ValueError:
            raise CaseError(f"--set-coord {c!r}: expected NAME=DEG with a number") from None
    for p_, where in ((out, "--out"), (animate, "--animate")):
        if p_ is not None:
            check_output(p_, where)
    cs = load_case(case, overrides)
    r = pose(cs, values)
    click.echo(f"{cs.path}: pose of model '{r.model.name}' ({r.dof} DOF), residual {r.residual:.1e}")
    click.echo(f"  {'angle':<24}{'reference deg':>14}{'pose deg':>10}")
    for i, n in enumerate(r.angle_names):
        click.echo(f"  {n:<24}{np.degrees(r.theta_reference[i]):>14.3f}{np.degrees(r.theta[i]):>10.3f}")
    head = "".join(f"{n[:12]:>13}" for n in r.angle_names)
    click.echo(f"  {'muscle':<20}{'l ref mm':>10}{'l mm':>10}   moment arm -dl/dtheta [mm]:{head}")
    for j, n in enumerate(r.muscle_names):
        arms = "".join(f"{1000 * x:>13.2f}" for x in r.moment_arms[j])
        click.echo(f"  {n:<20}{1000 * r.lengths_reference[j]:>10.2f}{1000 * r.lengths[j]:>10.2f}"
                   f"{'':>29}{arms}")
    if out is not None:
        from pilotsim.io.hdf5 import Dataset, write_stage

        data = {"angle": list(r.angle_names), "theta": Dataset(r.theta, "rad", ("angle",)),
                "theta_reference": Dataset(r.theta_reference, "rad", ("angle",)),
                "muscle": list(r.muscle_names), "length": Dataset(r.lengths, "m", ("muscle",)),
                "length_reference": Dataset(r.lengths_reference, "m", ("muscle",)),
                "moment_arm": Dataset(r.moment_arms, "m", ("muscle", "angle")),
                "body": list(r.body_names), "body_pos": Dataset(r.body_pos, "m", ("body", "")),
                "body_rot": Dataset(r.body_rot, "1", ("body", "", ""))}
        write_stage(out, "pose", data, {"set_coord_deg": ", ".join(f"{k}={v:g}" for k, v in values.items()) or "none",
                                        "moment_arm": "-dl/dtheta on the constraint manifold"},
                    case_text=cs.resolved_text, command_line=command_line())
        click.echo(f"results: {out}")
    if animate is not None:
        from pilotsim.stages.animation_data import direct_animation
        from pilotsim.viz.animation import write_animation_html

        t = np.array([0.0, 1.0])
        anim = direct_animation(r.model, r.body_names, t, np.stack([r.body_pos] * 2), np.stack([r.body_rot] * 2),
                                None, title=f"{cs.name}: pose")
        animate.parent.mkdir(parents=True, exist_ok=True)
        write_animation_html(animate, anim)
        click.echo(f"animation: {animate}")
