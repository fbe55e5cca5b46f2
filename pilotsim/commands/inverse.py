"""pilotsim inverse CASE: IK -> ID -> activations at lever positions (or along a path)."""
import click
import numpy as np

from pilotsim.commands._common import (MAX_RANGE_VALUES, FiniteFloat, check_output, command_line, console,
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
    from pilotsim.errors import CaseError
    from pilotsim.io.hdf5 import Dataset, write_stages
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.inverse import lever_path_angles, run_inverse

    c = load_case(case, overrides)
    check_output(result_path(c, out))
    model = model_at(c, None)
    if path_spec:
        try:
            a, b, T = (float(x) for x in path_spec.split(":"))
        except ValueError:
            raise CaseError(f"--path: expected FROM:TO:DURATION_S, got {path_spec[:60]!r}") from None
        if not all(np.isfinite([a, b, T])) or not (0 <= a <= 100 and 0 <= b <= 100) or T <= 0:
            raise CaseError(f"--path {path_spec!r}: expected FROM and TO in [0, 100] % and DURATION_S > 0, "
                            f"all finite")
        if T * rate + 1 > MAX_RANGE_VALUES:
            raise CaseError(f"--path {path_spec!r} at --rate {rate:g}: {int(T * rate) + 1} samples; expected at "
                            f"most {MAX_RANGE_VALUES}")
        t = np.arange(0.0, T + 0.5 / rate, 1.0 / rate)
        pct = a + (b - a) * 0.5 * (1 - np.cos(2 * np.pi * t / T))  # smooth there and back
        ang = np.array([lever_path_angles(model, p) for p in pct])
    else:
        pct = np.array(parse_list(position, "--position", lo=0, hi=100, unit="%") or c.spec.impedance.positions_pct)
        ang = np.array([lever_path_angles(model, p) for p in pct])
        t = None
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
    n = len(pct)
    stage = {
        "sample": Dataset(np.arange(n), "1"),
        "time_s": Dataset(res.t, "s", ("sample",)),
        "position_pct": Dataset(pct, "%", ("sample",)),
        "inceptor_axis": list(model.inceptor.axis_names),
        "lever_angle": Dataset(res.lever_angle, "rad", ("sample", "inceptor_axis")),
        "joint": model.angle_names,
        "theta": Dataset(res.theta, "rad", ("sample", "joint")),
        "constraint_residual": Dataset(res.constraint_residual, "m", ("sample",)),
        "ergonomy": Dataset(res.ergonomy, "1", ("sample",)),
        "coordinate": _coordinate_names(model, res.q.shape[1]),
        "q": Dataset(res.q, "m|1 (Exudyn ODE2: position, Euler parameters)", ("sample", "coordinate")),
        "qd": Dataset(res.qd, "m/s|1/s", ("sample", "coordinate")),
        "qdd": Dataset(res.qdd, "m/s^2|1/s^2", ("sample", "coordinate")),
    }
    dyn = {"sample": Dataset(np.arange(n), "1"), "joint": model.angle_names,
           "torque": Dataset(res.torque, "N*m", ("sample", "joint")),
           "reserve_torque": Dataset(rz.reshape(n, -1), "N*m")}
    act = {"sample": Dataset(np.arange(n), "1"), "muscle": model.muscle_names,
           "position_pct": Dataset(pct, "%", ("sample",)),
           "a": Dataset(res.activation, "1", ("sample", "muscle")),
           "a0": Dataset(res.activation_a0, "1", ("sample", "muscle")),
           "muscle_force": Dataset(res.muscle_force, "N", ("sample", "muscle")),
           "muscle_length": Dataset(res.muscle_length, "m", ("sample", "muscle")),
           "torque_residual": Dataset(res.torque_residual, "N*m", ("sample",)),
           "tlam_torque_change": Dataset(res.tlam_torque_change, "N*m", ("sample",))}
    stages = {"kinematics": (stage, None), "dynamics": (dyn, None), "activation": (act, None)}
    if c.spec.output.animation:
        from pilotsim.stages.animation_data import inverse_animation
        from pilotsim.viz.animation import animation_to_stage

        anim = inverse_animation(model, res.q, res.lever_angle, res.activation, None if t is None else res.t,
                                 title=f"pilotsim inverse: {c.name}" + ("" if t is not None else
                                                                         " (static postures, 1 s apart)"))
        stages["animation"] = (animation_to_stage(anim), {"source": "inverse"})
    path = result_path(c, out)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_stages(path, stages, case_text=c.resolved_text, command_line=command_line())
    click.echo(f"results: {path}")


def _coordinate_names(model, n: int) -> list[str]:
    """Names of the ODE2 coordinates of the free arm: ``<body>.x|y|z`` (CoM position) and
    ``<body>.ep0..ep3`` (Euler parameters), 7 per body in the order of the Exudyn system."""
    from pilotsim.stages.inverse import _free_arm

    names = [f"{b}.{c}" for b in _free_arm(model).body_names for c in ("x", "y", "z", "ep0", "ep1", "ep2", "ep3")]
    return names if len(names) == n else [f"q{i}" for i in range(n)]
