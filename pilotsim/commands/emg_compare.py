"""``pilotsim emg-compare CASE``: the model on a recorded collective task against the recorded EMG."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from pilotsim.commands._common import check_output, command_line, gain_schedule_line, set_option

OBJECTIVES = ("min_norm", "min_total_activation", "metabolic", "min_force")


@click.command("emg-compare")
@click.argument("case")
@click.option("--objective", "objectives", multiple=True, type=click.Choice(OBJECTIVES + ("all",)),
              help="activation objective(s) to run the chain with (repeatable; 'all': the four; default: the case's)")
@click.option("--reflex/--no-reflex", default=None,
              help="also each run with the case's reflex term along the lever motion (variants "
                   "'<label>+reflex'; default: the case's recording.reflex)")
@click.option("--plot", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="figure: model activation and EMG envelope per channel on one time axis")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="write the comparison to this HDF5 file (stage 'emg_compare')")
@set_option
def command(case, objectives, reflex, plot, out, overrides):
    """Inverse chain along the case's recorded lever motion; model activations vs EMG envelopes."""
    from rich.progress import Progress

    from pilotsim.case.load import load_case
    from pilotsim.stages.emg import track_collective

    for p_, where in ((out, "--out"), (plot, "--plot")):
        if p_ is not None:
            check_output(p_, where)   # before any computation: nothing half-done
    c = load_case(case, overrides)
    use_reflex = bool(c.spec.recording and c.spec.recording.reflex) if reflex is None else reflex
    if use_reflex and not c.spec.reflex.enabled:
        from pilotsim.errors import CaseError

        raise CaseError(f"{c.path}: reflex.enabled: false, but the reflex along the motion is asked "
                        f"(--reflex or recording.reflex): no reflex gains to apply")
    objs = list(OBJECTIVES) if "all" in objectives else (list(objectives) or [None])
    variants = [None] + list(c.spec.recording.tlam_variants if c.spec.recording else {})
    runs = []
    with Progress(transient=True) as prog:
        for o in objs:
            for v in variants:
                task = prog.add_task(f"inverse chain on the recording ({o or c.spec.activation.objective}"
                                     f"{'' if v is None else '+' + v})", total=None)
                runs.append(track_collective(c, objective=o, tlam_variant=v,
                                             progress=lambda k, task=task: prog.update(task, completed=k + 1)))
    if use_reflex:
        from pilotsim.stages.emg import reflex_tracking

        runs = [r for tr in runs for r in (tr, reflex_tracking(c, tr))]
    tr0 = runs[0]
    click.echo(f"{c.path}: recording {tr0.info['source']}, {tr0.t[0]:.2f}-{tr0.t[-1]:.2f} s at "
               f"{1 / np.mean(np.diff(tr0.t)):g} Hz; lever {np.degrees(tr0.lever_angle.min()):.2f} to "
               f"{np.degrees(tr0.lever_angle.max()):.2f} deg")
    tau = tr0.tau
    if tau is not None:
        click.echo(f"  tau(t) of the lever motion: {len(tau.movements)} movement(s)" +
                   (f", tau_dot median {np.nanmedian(tau.tau_dot):.2f}" if np.isfinite(tau.tau_dot).any() else ""))
    sched = tr0.info.get("gain_schedule")
    if sched is not None:
        click.echo(gain_schedule_line(sched, "lever", sum(r.info.get("gain_clipped", 0) for r in runs)))
    click.echo(f"  EMG envelopes normalised to {'the MVC trial' if tr0.normalisation == 'mvc' else 'their peak'}")
    if use_reflex:
        rx = runs[1].info["reflex"]
        click.echo(f"  reflex along the motion (kp {c.spec.reflex.kp:g}, kd {c.spec.reflex.kd:g}, delay "
                   f"{rx.delay_s.min():g}-{rx.delay_s.max():g} s, reference posture t = {rx.t_ref:.2f} s): "
                   f"|a_r| max {np.abs(rx.term).max():.3f}")
    click.echo(f"  {'channel':<16}{'variant':<30}{'r':>7}{'RMS':>7}{'lag s':>8}{'onset model/EMG s':>20}"
               f"{'offset model/EMG s':>20}" + (f"{'reflex mean/max':>18}" if use_reflex else ""))
    for i, tr in enumerate(runs):
        base = runs[i - 1] if use_reflex and i % 2 == 1 else None
        for ch, a in tr.agreement.items():
            extra = ""
            if base is not None:     # the reflex's share of the channel activation
                d = tr.activation[ch] - base.activation[ch]
                extra = f"{d.mean():>10.3f} / {np.abs(d).max():<6.3f}"
            click.echo(f"  {ch:<16}{tr.objective:<30}{a.r:>7.3f}{a.rms:>7.3f}{a.lag_s:>8.3f}"
                       f"{a.onset_s[0]:>10.2f} / {a.onset_s[1]:<7.2f}{a.offset_s[0]:>10.2f} / {a.offset_s[1]:<7.2f}"
                       f"{extra}")
    if plot is not None:
        from pilotsim.viz.plots import save_figure
        from pilotsim.viz.recordings import emg_compare_figure

        save_figure(emg_compare_figure(runs, f"{c.name}: model activation vs EMG (each normalised to its peak)"), plot)
        click.echo(f"figure: {plot}")
    if out is not None:
        from pilotsim.io.hdf5 import write_stage
        from pilotsim.orchestration.chains import emg_compare_stage

        data, attrs = emg_compare_stage(runs)
        write_stage(out, "emg_compare", data, attrs, case_text=c.resolved_text,
                    command_line=command_line())
        click.echo(f"results: {out}")
