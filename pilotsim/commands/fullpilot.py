"""pilotsim fullpilot: the collective BDFT with the shoulder carried by the torso vs clamped."""
import click
import numpy as np

from pilotsim.commands._common import console, print_table, command_line, set_option, overwrite_option


@click.command("fullpilot")
@overwrite_option
@click.option("--torso-case", default="collective_left_p50_torso", show_default=True,
              help="case with the composed torso + arm model")
@click.option("--arm-case", default="collective_left_p50", show_default=True,
              help="the same arm clamped to the seat")
@click.option("--out", default="results/fullpilot/results.h5", show_default=True)
@click.option("--bode", default=None, help="Bode plot of the three BDFTs (PNG + SVG)")
@click.option("--two-arms", "two_arms", is_flag=True,
              help="both hands on the controls (cases/full_pilot_two_arms.yaml): 3x3 impedance at the collective "
                   "and cyclic, cross-coupling from the cyclic arm into the collective")
@click.option("--six-body", "six_body", is_flag=True,
              help="with --two-arms: the pilot with both 6-body limbs (cases/full_pilot_two_arms_6body.yaml; "
                   "about 3 min)")
@click.option("--animate", "animate", default=None, metavar="HTML",
              help="with --two-arms: also run the seat z sine below from the operating point and write it as a "
                   "meshcat HTML animation")
@click.option("--anim-freq", "anim_freq", type=click.FloatRange(min=0.1, max=30.0), default=1.0, show_default=True,
              help="animation run: seat z frequency [Hz]")
@click.option("--anim-amp", "anim_amp", type=click.FloatRange(min=1e-3, max=20.0), default=1.0, show_default=True,
              help="animation run: seat z acceleration amplitude [m/s^2]")
@click.option("--case", "two_arm_case", default=None, metavar="CASE",
              help="with --two-arms: any composed case with both hands on inceptors (default "
                   "full_pilot_two_arms, with --six-body full_pilot_two_arms_6body)")
@set_option
def command(torso_case, arm_case, out, bode, two_arms, six_body, animate, anim_freq, anim_amp, overrides,
            two_arm_case=None):
    """Operating point of the seated pilot (torso + left arm on the collective) and its linear BDFT
    against the clamped-shoulder arm (pilotsim.stages.fullpilot, docs/fullpilot_assembly.md).
    ``--set`` overrides apply to the torso case (or the two-arm case), e.g. ``--set seat.backrest=true``."""
    from pathlib import Path

    from pilotsim import paths
    from pilotsim.errors import CaseError
    from pilotsim.io.hdf5 import Dataset, write_stage
    from pilotsim.stages import fullpilot as fp

    from pilotsim.case.load import load_case

    if six_body and not two_arms:
        raise click.UsageError("--six-body needs --two-arms")
    if animate and not two_arms:
        raise click.UsageError("--animate needs --two-arms")
    if two_arm_case and not two_arms:
        raise click.UsageError("--case needs --two-arms (the single-arm comparison takes --torso-case)")
    if two_arms:
        return _two_arms(out, overrides, six_body, animate, anim_freq, anim_amp, case_name=two_arm_case)
    cases = []
    for c in (torso_case, arm_case):
        p = paths.resolve(c, "cases")
        if p is None:
            raise CaseError(f"{c}: case file not found")
        cases.append(p)
    tc = load_case(cases[0], overrides)
    res = fp.compare(tc, cases[1])
    keys = ("clamped_case", "clamped_same", "carried")
    con = console()
    print_table(con, "collective: shoulder carried by the torso vs clamped to the seat (reflex on)",
                ("setting", "J kg m^2", "K N m/rad", "R N m s/rad", "f Hz", "zeta", "DOF"),
                [[res[k].label, f"{res[k].J:.4f}", f"{res[k].K:.2f}", f"{res[k].R:.3f}", f"{res[k].f_hz:.3f}",
                  f"{res[k].zeta:.3f}", str(res[k].dof)] for k in keys])
    d = fp.band_difference(res["carried"], res["clamped_same"])
    con.print(f"carried - clamped (same shoulder pose), 0.5-10 Hz: {d['db_min']:+.2f} .. {d['db_max']:+.2f} dB "
              f"(RMS {d['db_rms']:.2f} dB); static residual of the seated pilot "
              f"{res['point'].static_residual_n:.1e} N")
    f = res["carried"].freqs_hz
    data = {"frequency_hz": Dataset(f, "Hz"), "setting": [res[k].label for k in keys],
            "lever_rotation": Dataset(np.array([res[k].H for k in keys]), "rad/(m/s^2)",
                                      ("setting", "frequency_hz")),
            "J_kg_m2": Dataset(np.array([res[k].J for k in keys]), "kg*m^2"),
            "K_n_m_rad": Dataset(np.array([res[k].K for k in keys]), "N*m/rad"),
            "R_n_m_s_rad": Dataset(np.array([res[k].R for k in keys]), "N*m*s/rad"),
            "f_hz": Dataset(np.array([res[k].f_hz for k in keys]), "Hz"),
            "zeta": Dataset(np.array([res[k].zeta for k in keys]), "1"),
            "static_residual": Dataset(np.array(res["point"].static_residual_n), "N")}
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    from pilotsim.runinfo import RERUN_INPUTS_ATTR, rerun_inputs

    arm_files = load_case(cases[1]).input_files()["model_files"]   # the clamped arm's case and model
    write_stage(out, "fullpilot", data, {"torso_case": str(cases[0]), "arm_case": str(cases[1]),
                                         "seat_contacts": ",".join(tc.spec.seat.contacts) or "none",
                                         RERUN_INPUTS_ATTR: rerun_inputs(arm_case=cases[1],
                                                                         _arm_model_files=arm_files)},
                case_text=tc.resolved_text, command_line=command_line())
    click.echo(f"results: {out}")
    if bode:
        from pilotsim.viz.plots import bode_figure
        paths_ = bode_figure(f, {res[k].label: res[k].H for k in keys}, bode)
        click.echo(f"Bode plot: {', '.join(map(str, paths_))}")


def _two_arms(out, overrides=(), six_body=False, animate=None, anim_freq=1.0, anim_amp=1.0, case_name=None):
    from pathlib import Path

    from pilotsim.case.load import load_case
    from pilotsim.orchestration.fullpilot_report import posture_data
    from pilotsim.io.hdf5 import Dataset, write_stage
    from pilotsim.stages import fullpilot as fp
    from pilotsim.stages.linear import equivalent_impedance

    con = console()
    case_name = case_name or (fp.TWO_ARM_6BODY_CASE if six_body else fp.TWO_ARM_CASE)
    case = load_case(case_name, overrides)
    if len(case.spec.extra_inceptors) != 1:
        from pilotsim.errors import CaseError
        raise CaseError(f"{case.path}: extra_inceptors: --two-arms needs a case with both hands on inceptors "
                        f"(one extra inceptor), got {len(case.spec.extra_inceptors)}")
    p = fp.point_for_case(case, progress=lambda st: con.print(
        f"iteration {st['iteration']}: shoulders moved {1e3 * st['shoulder_move_m']:.3f} mm, static residual "
        f"{st['residual_after_n']:.1e} N"))
    _, lm = fp.two_arm_linear(p)
    imp = equivalent_impedance(lm)
    names = lm.inceptor_names
    con.print(f"seated pilot, both hands on the controls: DOF {lm.dof}, static residual {p.static_residual_n:.1e} N, "
              f"T3 tilt {p.info['t3_tilt_deg']:.2f} deg, {p.info['seconds']:.1f} s")
    ps = fp.posture_summary(p)
    if ps["levels"]:
        tn = np.linalg.norm(ps["torques_n_m"], axis=1)
        con.print(f"postural control (head orientation, C1 alignment): head rotation "
                  f"{np.round(ps['head_rotvec_deg'], 6).tolist()} deg; largest postural torque {tn.max():.2f} N m "
                  f"at {ps['levels'][int(np.argmax(tn))]}")
    else:
        con.print(f"passive torso (no posture: section): head rotation {np.round(ps['head_rotvec_deg'], 2).tolist()} deg")
    np_ = np.get_printoptions()
    np.set_printoptions(precision=4, suppress=True, linewidth=120)
    click.echo(f"axes {names}\nJ [kg m^2] =\n{imp.J}\nK [N m/rad] =\n{imp.K}\nR [N m s/rad] =\n{imp.R}")
    np.set_printoptions(**np_)
    for n, f, z in zip(names, imp.f_hz, imp.zeta):
        con.print(f"  {n}: f = {f:.3f} Hz, zeta = {z:.3f} (diagonal terms)")
    cc = fp.cross_coupling(lm)
    f = cc["freqs_hz"]
    G = cc["G"]
    for fq in (1.0, 2.0, 5.0):
        i = int(np.argmin(np.abs(f - fq)))
        con.print(f"  {f[i]:.2f} Hz: collective rotation per cyclic rotation (torque-driven): roll "
                  f"{abs(G[0, 1, i] / G[1, 1, i]):.4f}, pitch {abs(G[0, 2, i] / G[2, 2, i]):.4f} rad/rad")
    data = {"frequency_hz": Dataset(f, "Hz"), "axis": names,
            "receptance": Dataset(G, "rad/(N*m)", ("axis", "axis", "frequency_hz")),
            "bdft_z": Dataset(cc["bdft_z"], "rad/(m/s^2)", ("axis", "frequency_hz")),
            "J_kg_m2": Dataset(imp.J, "kg*m^2"), "K_n_m_rad": Dataset(imp.K, "N*m/rad"),
            "R_n_m_s_rad": Dataset(imp.R, "N*m*s/rad"),
            "static_residual": Dataset(np.array(p.static_residual_n), "N"), **posture_data(ps)}
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    write_stage(out, "fullpilot_two_arms", data, {"case": case_name,
                                                  "seat_contacts": ",".join(case.spec.seat.contacts) or "none"},
                case_text=case.resolved_text, command_line=command_line())
    click.echo(f"results: {out}")
    if animate:
        from pilotsim.stages import direct
        from pilotsim.viz.animation import write_animation_html

        periods = max(2.0, round(4.0 * anim_freq))
        r = direct.sine_run(p, "z", anim_freq, anim_amp, duration_s=periods / anim_freq + 2.0, settle_s=2.0,
                            keep_poses=True, output_rate_hz=60.0)
        anim = direct.run_animation(p, r.history, title=f"pilotsim: seated pilot, both hands on the controls, "
                                                        f"seat z {anim_amp:g} m/s^2 at {anim_freq:g} Hz")
        Path(animate).parent.mkdir(parents=True, exist_ok=True)
        write_animation_html(animate, anim)
        click.echo(f"animation: {animate} ({len(anim.time_s)} frames, lever {1e3 * abs(r.H[0]) * anim_amp:.2f} mrad "
                   f"amplitude)")
