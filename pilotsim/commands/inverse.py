"""pilotsim inverse CASE: IK -> ID -> activations at lever positions (or along a path)."""
import click
import numpy as np

from pilotsim.commands._common import (FiniteFloat, check_output, command_line, console,
                                      out_option, parse_list, print_table, result_path, set_option)


@click.command("inverse")
@click.argument("case")
@click.option("--position", default=None, help="static lever positions in %% of travel, e.g. 10,50,90")
@click.option("--path", "path_spec", default=None,
              help="collective path FROM:TO:DURATION_S (%%, %%, s): from -> to -> back, sampled at --rate")
@click.option("--rate", type=FiniteFloat(lo=0, lo_open=True), default=100.0, show_default=True, help="path sample rate [Hz]")
@set_option
@out_option
def command(case, position, path_spec, rate, overrides, out):
    """Inverse kinematics, inverse dynamics and muscle activations holding the inceptor."""
    from rich.progress import Progress

    from pilotsim.case.load import load_case
    from pilotsim.io.hdf5 import write_stages
    from pilotsim.orchestration.chains import inverse_samples, inverse_stages
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.inverse import run_inverse

    c = load_case(case, overrides)
    check_output(result_path(c, out))
    model = model_at(c, None)
    pct, ang, t = inverse_samples(c, model, parse_list(position, "--position", lo=0, hi=100, unit="%"),
                                  path_spec, rate)
    from pilotsim.io.hdf5 import check_replace

    # after the option checks (a bad option is named first)
    check_replace(result_path(c, out), ("kinematics", "dynamics", "activation"), case=c,
                  command_line=command_line())
    with Progress(transient=True) as prog:
        task = prog.add_task("inverse chain", total=len(ang))
        res = run_inverse(c, model, ang, t, progress=lambda k: prog.update(task, completed=k + 1))
    con = console()
    idx = range(len(pct)) if t is None else np.linspace(0, len(pct) - 1, 5).astype(int)
    rows, tops = [], []
    for k in idx:
        top = np.argsort(-res.activation[k])[:3]
        rows.append([f"{pct[k]:.1f}", *[f"{np.degrees(v):.1f}" for v in res.theta[k]],
                     f"{np.abs(res.torque[k]).max():.2f}", f"{res.constraint_residual[k]:.1e}"])
        tops.append(f"  {pct[k]:.1f} %: " + ", ".join(f"{model.muscle_names[i]} {res.activation[k, i]:.2f}"
                                                     for i in top))
    print_table(con, f"Inverse chain: {c.name} (joint angles in deg)", ["pos %"] + model.angle_names
                + ["max |c| N m", "resid m"], rows)
    con.print("top activations:")
    for line in tops:
        con.print(line)
    rz = res.info["reserve_torque"]
    if rz.size:
        con.print(f"reserve torques used (max |tau|): {np.abs(rz).max():.3f} N m "
                  f"(activation.shoulder_reserve; the muscle set alone cannot hold the posture)")
    con.print(f"max constraint residual {res.constraint_residual.max():.1e} m, "
              f"max torque residual {res.torque_residual.max():.1e} N m")
    stages = inverse_stages(c, model, pct, t, res)
    path = result_path(c, out)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_stages(path, stages, case_text=c.resolved_text, command_line=command_line())
    click.echo(f"results: {path}")
