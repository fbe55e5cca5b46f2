"""``pilotsim track CASE``: marker-driven inverse kinematics of the arm on the case's recording."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from pilotsim.commands._common import FiniteFloat, check_output, command_line, set_option


@click.command("track")
@click.argument("case")
@click.option("--ergonomy-weight", type=FiniteFloat(lo=0, lo_open=True), default=None,
              help="regularisation weight w_reg [m^2] of the ergonomy prior (default: "
                   "pilotsim.stages.markers.ERGONOMY_WEIGHT_M2)")
@click.option("--every", type=click.IntRange(min=1), default=1, show_default=True,
              help="track every N-th marker frame")
@click.option("--plot", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="figure: joint angles and marker residuals over time (PNG/SVG/PDF by suffix)")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="write the result to this HDF5 file (stage 'marker_ik')")
@set_option
def command(case, ergonomy_weight, every, plot, out, overrides):
    """Joint angles of the free arm from the recorded markers (recording.markers of the case)."""
    from rich.progress import Progress

    from pilotsim.case.load import load_case
    from pilotsim.stages.markers import ERGONOMY_WEIGHT_M2, track_markers

    c = load_case(case, overrides)
    for p, where in ((out, "--out"), (plot, "--plot")):
        if p is not None:
            check_output(p, where)
    w = ERGONOMY_WEIGHT_M2 if ergonomy_weight is None else ergonomy_weight
    with Progress(transient=True) as prog:
        task = prog.add_task("marker IK", total=None)
        ik = track_markers(c, ergonomy_weight_m2=w, every=every,
                           progress=lambda k: prog.update(task, completed=k + 1))
    click.echo(f"{c.path}: recording {ik.info['source']}, {len(ik.t)} frames {ik.t[0]:.2f}-{ik.t[-1]:.2f} s; "
               f"{len(ik.recorded)} markers, ergonomy weight {w:g} m^2; max constraint residual "
               f"{ik.constraint_residual.max():.1e}")
    click.echo(f"  {'recorded':<20}{'model marker':<18}{'RMS mm':>8}{'max mm':>9}")
    for k, (r, m) in enumerate(zip(ik.recorded, ik.model_markers)):
        click.echo(f"  {r:<20}{m:<18}{ik.rms_mm[k]:>8.2f}{1e3 * np.nanmax(ik.residual[:, k]):>9.2f}")
    click.echo(f"  {'angle':<22}{'min deg':>9}{'max deg':>9}")
    th = np.degrees(ik.theta)
    for k, n in enumerate(ik.angle_names):
        click.echo(f"  {n:<22}{th[:, k].min():>9.2f}{th[:, k].max():>9.2f}")
    if plot is not None:
        from pilotsim.viz.plots import save_figure
        from pilotsim.viz.recordings import marker_ik_figure

        save_figure(marker_ik_figure(ik, f"{c.name}: marker IK on {Path(ik.info['source']).name}"), plot)
        click.echo(f"figure: {plot}")
    if out is not None:
        from pilotsim.io.hdf5 import Dataset, write_stage

        data = {"time": Dataset(ik.t, "s", ("time",), "marker frame times"),
                "angle": list(ik.angle_names),
                "marker": list(ik.recorded),
                "model_marker": list(ik.model_markers),
                "theta": Dataset(ik.theta, "rad", ("time", "angle"), "joint angles (anatomical, incl. offsets)"),
                "q": Dataset(ik.q, "1", (), "coordinates of the free arm (Exudyn ODE2)"),
                "residual": Dataset(ik.residual, "m", ("time", "marker"), "|model marker - recorded marker|"),
                "rms_residual": Dataset(1e-3 * ik.rms_mm, "m", ("marker",), "RMS of the residual over the frames"),
                "constraint_residual": Dataset(ik.constraint_residual, "1", ("time",), "max |phi(q)|")}
        write_stage(out, "marker_ik", data, {"source": ik.info["source"], "ergonomy_weight_m2": float(w),
                                              "every": int(every)},
                    case_text=c.resolved_text, command_line=command_line())
        click.echo(f"results: {out}")
