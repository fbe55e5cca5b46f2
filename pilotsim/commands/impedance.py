"""pilotsim impedance CASE: equivalent impedance and linear BDFT at the inceptor."""
import click

from pilotsim.commands._common import (FiniteFloat, check_output, command_line, console, out_option, parse_list,
                                      print_table, result_path, set_option)


@click.command("impedance")
@click.argument("case")
@click.option("--position", default=None, help="lever positions in %% of travel, e.g. 10,50,90")
@click.option("--kp", default=None, help="reflex position gains, e.g. 0,0.8,2")
@click.option("--kd", default=None, help="reflex velocity gains, e.g. 0.003,0.08")
@click.option("--tlam", default=None, help="TLAM levels, e.g. 0,0.2")
@click.option("--delay", "delay_s", type=FiniteFloat(lo=0), default=None,
              help="reflex delay [s] (same as --set reflex.delay_s=...); the default is the case's")
@click.option("--intrinsic/--no-intrinsic", default=True, help="add the no-reflex (Kp = Kd = 0) rows")
@click.option("--bode", default=None, help="write a Bode plot of the linear BDFT (PNG/SVG)")
@set_option
@out_option
def command(case, position, kp, kd, tlam, intrinsic, bode, overrides, out, delay_s=None):
    """Equivalent inceptor impedance (J, K, R, frequency, damping) and linear BDFT."""
    from rich.progress import Progress

    from pilotsim.case.load import load_case
    from pilotsim.io.hdf5 import write_stages
    from pilotsim.orchestration.chains import impedance_run
    from pilotsim.stages.impedance import HEADER, format_rows

    if delay_s is not None:
        overrides = list(overrides or ()) + [f"reflex.delay_s={delay_s!r}"]
    c = load_case(case, overrides)
    check_output(result_path(c, out))
    positions = parse_list(position, "--position", lo=0, hi=100, unit="%")
    kps, kds, tls = parse_list(kp, "--kp", lo=0), parse_list(kd, "--kd", lo=0), parse_list(tlam, "--tlam", lo=0)
    from pilotsim.io.hdf5 import check_replace

    # after the option checks (a bad option is named first)
    check_replace(result_path(c, out), ("impedance", "bdft_linear"), case=c, command_line=command_line())
    with Progress(transient=True) as prog:
        task = prog.add_task("impedance", total=None)
        rows, freqs, stages = impedance_run(
            c, positions=positions, kps=kps, kds=kds, tls=tls, intrinsic=intrinsic,
            progress=lambda total=None: prog.update(task, total=total) if total is not None else prog.advance(task))
    print_table(console(), f"Equivalent impedance at the inceptor: {c.name} ('total' rows: reflex on; "
                           f"Kp = Kd = 0: intrinsic)", HEADER, format_rows(rows))
    n_bad = sum(not x.stable for x in rows)
    if n_bad:
        click.echo(f"Warning: {n_bad} of {len(rows)} settings are statically unstable (K not positive "
                   f"definite): f and zeta are NaN, their linear BDFT is not a steady-state response "
                   f"(stored with stable = 0)", err=True)
    path = result_path(c, out)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_stages(path, stages, case_text=c.resolved_text, command_line=command_line())
    click.echo(f"results: {path}")
    if bode:
        from pilotsim.viz.plots import bode_figure
        labels = stages["bdft_linear"][0]["labels"]
        curves = {lab: row.H for lab, row in zip(labels, rows)}
        paths = bode_figure(freqs, curves, bode, unstable=[lab for lab, row in zip(labels, rows)
                                                           if not row.stable])
        click.echo(f"Bode plot: {', '.join(map(str, paths))}")
