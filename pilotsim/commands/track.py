"""``pilotsim track CASE``: marker-driven inverse kinematics of the arm on the case's recording,
optionally registered to the seat frame and scaled to the subject, and (``--chain``) the inverse
dynamics and activations along it compared with the recorded EMG."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from pilotsim.commands._common import FiniteFloat, check_output, command_line, gain_schedule_line, set_option

OBJECTIVES = ("min_norm", "min_total_activation", "metabolic", "min_force")


@click.command("track")
@click.argument("case")
@click.option("--ergonomy-weight", type=FiniteFloat(lo=0, lo_open=True), default=None,
              help="regularisation weight w_reg [m^2] of the ergonomy prior (default: "
                   "pilotsim.stages.markers.ERGONOMY_WEIGHT_M2)")
@click.option("--every", type=click.IntRange(min=1), default=1, show_default=True,
              help="track every N-th marker frame")
@click.option("--chain", is_flag=True, help="inverse dynamics and activations along the tracked motion, "
              "compared with the recording's mapped EMG channels (recording.emg)")
@click.option("--objective", "objectives", multiple=True, type=click.Choice(OBJECTIVES + ("all",)),
              help="with --chain: activation objective(s) (repeatable; 'all': the four; default: the case's)")
@click.option("--reflex/--no-reflex", default=None,
              help="with --chain: also the activations with the case's reflex term along the motion "
                   "(variants '<label>+reflex'; default: the case's recording.reflex)")
@click.option("--plot", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="figure: joint angles and marker residuals over time (PNG/SVG/PDF by suffix)")
@click.option("--emg-plot", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="with --chain: figure of model activation vs EMG per channel, variants overlaid")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="write the result to this HDF5 file (stages 'marker_ik', with --chain 'marker_chain')")
@set_option
def command(case, ergonomy_weight, every, chain, objectives, reflex, plot, emg_plot, out, overrides):
    """Joint angles of the free arm from the recorded markers (recording.markers of the case)."""
    from rich.progress import Progress

    from pilotsim.case.load import load_case
    from pilotsim.errors import CaseError
    from pilotsim.stages.markers import ERGONOMY_WEIGHT_M2, chain_along, compare_with_emg, track_markers

    c = load_case(case, overrides)
    for p, where in ((out, "--out"), (plot, "--plot"), (emg_plot, "--emg-plot")):
        if p is not None:
            check_output(p, where)
    if (objectives or emg_plot or reflex is not None) and not chain:
        raise CaseError("--objective/--emg-plot/--reflex: need --chain")
    if chain and (reflex or (reflex is None and c.spec.recording and c.spec.recording.reflex)) \
            and not c.spec.reflex.enabled:
        raise CaseError(f"{c.path}: reflex.enabled: false, but the reflex along the motion is asked "
                        f"(--reflex or recording.reflex): no reflex gains to apply")
    if chain and not (c.spec.recording and c.spec.recording.emg) and emg_plot:
        raise CaseError(f"{c.path}: recording.emg: --emg-plot needs mapped EMG channels")
    w = ERGONOMY_WEIGHT_M2 if ergonomy_weight is None else ergonomy_weight
    with Progress(transient=True) as prog:
        task = prog.add_task("marker IK", total=None)
        ik = track_markers(c, ergonomy_weight_m2=w, every=every, for_chain=chain,
                           progress=lambda k: prog.update(task, completed=k + 1))
    reg, sc = ik.info["registration"], ik.info["scaling"]
    if sc is not None and hasattr(sc, "factors"):
        u = sc.uniform
        click.echo(f"{c.path}: per-segment scaling from {len(sc.pairs)} marker distance(s): length factors " +
                   ", ".join(f"{s} {k:.3f}{'' if sc.observed[s] else ' (no pair: uniform factor)'}"
                             for s, k in sc.factors.items()) + f" (uniform fit: {u.k:.3f})")
        click.echo(f"  {'pair (recorded / model)':<44}{'recorded':>9}{'model':>9}{'uniform':>9}{'segments':>9}  mm")
        for (a, b, ma, mb, dr, dm), du, ds in zip(sc.pairs, sc.d_uniform, sc.d_scaled):
            click.echo(f"  {a + '-' + b + ' / ' + ma + '-' + mb:<44}{1e3 * dr:>9.1f}{1e3 * dm:>9.1f}"
                       f"{1e3 * du:>9.1f}{1e3 * ds:>9.1f}")
    elif sc is not None:
        click.echo(f"{c.path}: subject scaling from {len(sc.pairs)} marker distance(s): length factor "
                   f"{sc.k:.3f} -> stature {sc.stature_m:.3f} m")
        for a, b, ma, mb, dr, dm in sc.pairs:
            click.echo(f"  {a}-{b}: {1e3 * dr:.1f} mm recorded, {ma}-{mb}: {1e3 * dm:.1f} mm model "
                       f"(ratio {dr / dm:.3f})")
    if reg is not None:
        click.echo(f"{c.path}: registration ({reg.method}{', per frame' if reg.per_frame else ''}"
                   f"{f', scale {reg.s:.4f}' if reg.s != 1.0 else ''}): residual per point [mm] " +
                   ", ".join(f"{n} {r:.1f}" for n, r in zip(reg.points, reg.rms_mm)))
        if "frame_residual" in reg.info:
            fr = 1e3 * np.sqrt(np.nanmean(reg.info["frame_residual"] ** 2, axis=0))
            click.echo("  same transform on every frame, RMS [mm]: " +
                       ", ".join(f"{n} {r:.1f}" for n, r in zip(reg.points, fr)))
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
    ch = runs = None
    if chain:
        cs = ik.info["case"]
        model = ik.info["model"]           # the tracked model (per-segment scaling is not in the case)
        objs = list(OBJECTIVES) if "all" in objectives else (list(objectives) or None)
        with Progress(transient=True) as prog:
            task = prog.add_task("inverse dynamics + activations", total=len(ik.t))
            from pilotsim.stages.markers import hand_load_series

            series = hand_load_series(cs, ik.info["recording"], reg, ik.t, where=ik.info["source"])
            ch = chain_along(cs, model, ik.t, ik.q, objectives=objs, reflex=reflex, load_series=series,
                             progress=lambda k: prog.update(task, completed=k + 1))
        ld = ch.info["hand_load"]
        if ld is not None and ch.info["hand_load_series"] is None:
            click.echo(f"  hand load (recording.hand_load) on {ld.body}: force {np.round(ld.force_n, 3).tolist()} N, "
                       f"moment {np.round(ld.moment_n_m, 3).tolist()} N m (seat frame)")
        elif ld is not None:
            hs = ch.info["hand_load_series"]
            fn, mn = np.linalg.norm(hs[:, :3], axis=1), np.linalg.norm(hs[:, 3:], axis=1)
            click.echo(f"  hand load (recording.hand_load, from the recording's channels) on {ld.body}: |F| "
                       f"{fn.min():.3g}-{fn.max():.3g} N, |M| {mn.min():.3g}-{mn.max():.3g} N m")
        click.echo("  inverse dynamics: peak |torque| [N m] " +
                   ", ".join(f"{n} {v:.2f}" for n, v in zip(ch.angle_names, np.abs(ch.torque).max(axis=0))))
        for lb, nf in ch.failed.items():
            if nf:
                click.echo(f"  {lb}: the muscles cannot produce the torques in {nf} of {len(ch.t)} frames "
                           f"(NaN there; activation.shoulder_reserve: true adds reserve torques)")
        rx = ch.info["reflex"]
        if rx is not None:
            fin = np.isfinite(rx.term)
            click.echo(f"  reflex along the motion (kp {cs.spec.reflex.kp:g}, kd {cs.spec.reflex.kd:g}, delay "
                       f"{rx.delay_s.min():g}-{rx.delay_s.max():g} s, reference posture t = {rx.t_ref:.2f} s): "
                       f"|a_r| max {np.abs(rx.term[fin]).max():.3f}, RMS over muscles and frames "
                       f"{np.sqrt(np.mean(rx.term[fin] ** 2)):.3f}")
        tau = ch.info["tau"]
        click.echo(f"  tau(t) of the hand's grip-point path: {len(tau.movements)} movement(s)" +
                   (f", tau_dot median {np.nanmedian(tau.tau_dot):.2f}" if np.isfinite(tau.tau_dot).any() else ""))
        if ch.info["gain_schedule"] is not None:
            click.echo(gain_schedule_line(ch.info["gain_schedule"], "grip-point path", ch.info["gain_clipped"]))
        if cs.spec.recording.emg:
            runs = compare_with_emg(cs, model, ch, ik.info["recording"], where=ik.info["source"])
            click.echo(f"  EMG envelopes normalised to {'the MVC trial' if runs[0].normalisation == 'mvc' else 'their peak'}")
            click.echo(f"  {'channel':<16}{'variant':<30}{'r':>7}{'RMS':>7}{'lag s':>8}{'onset model/EMG s':>20}"
                       f"{'offset model/EMG s':>20}" + (f"{'reflex mean/max':>18}" if rx is not None else ""))
            by_label = {tr.objective: tr for tr in runs}
            for tr in runs:
                base = by_label.get(tr.objective[:-len("+reflex")]) if tr.objective.endswith("+reflex") else None
                for chn, a in tr.agreement.items():
                    extra = ""
                    if base is not None:      # the reflex's share of the channel activation
                        d = tr.activation[chn] - base.activation[chn]
                        d = d[np.isfinite(d)]
                        extra = f"{d.mean():>10.3f} / {np.abs(d).max():<6.3f}" if d.size else f"{'':>18}"
                    click.echo(f"  {chn:<16}{tr.objective:<30}{a.r:>7.3f}{a.rms:>7.3f}{a.lag_s:>8.3f}"
                               f"{a.onset_s[0]:>10.2f} / {a.onset_s[1]:<7.2f}{a.offset_s[0]:>10.2f} / "
                               f"{a.offset_s[1]:<7.2f}{extra}")
    if plot is not None:
        from pilotsim.viz.plots import save_figure
        from pilotsim.viz.recordings import marker_ik_figure

        save_figure(marker_ik_figure(ik, f"{c.name}: marker IK on {Path(ik.info['source']).name}"), plot)
        click.echo(f"figure: {plot}")
    if emg_plot is not None and runs:
        from pilotsim.viz.plots import save_figure
        from pilotsim.viz.recordings import emg_compare_figure

        save_figure(emg_compare_figure(runs, f"{c.name}: model activation along the tracked motion vs EMG"), emg_plot)
        click.echo(f"figure: {emg_plot}")
    if out is not None:
        from pilotsim.io.hdf5 import Dataset, write_stages

        data = {"time": Dataset(ik.t, "s", ("time",), "marker frame times"),
                "angle": list(ik.angle_names),
                "marker": list(ik.recorded),
                "model_marker": list(ik.model_markers),
                "theta": Dataset(ik.theta, "rad", ("time", "angle"), "joint angles (anatomical, incl. offsets)"),
                "q": Dataset(ik.q, "1", (), "coordinates of the free arm (Exudyn ODE2)"),
                "residual": Dataset(ik.residual, "m", ("time", "marker"), "|model marker - recorded marker|"),
                "rms_residual": Dataset(1e-3 * ik.rms_mm, "m", ("marker",), "RMS of the residual over the frames"),
                "constraint_residual": Dataset(ik.constraint_residual, "1", ("time",), "max |phi(q)|")}
        attrs = {"source": ik.info["source"], "ergonomy_weight_m2": float(w), "every": int(every)}
        if reg is not None:
            data["registration"] = {
                "R": Dataset(reg.R, "1", (), "x_seat = s R x_lab + t"), "t": Dataset(reg.t, "m", ()),
                "point": list(reg.points),
                "residual": Dataset(reg.residual, "m", (), "|s R x + t - seat point| per registration point"),
                "_attrs": {"method": reg.method, "scale": float(reg.s), "per_frame": int(reg.per_frame)}}
        if sc is not None and hasattr(sc, "factors"):
            attrs.update({"scaling_mode": "per_segment", "uniform_length_factor": float(sc.uniform.k)})
            attrs.update({f"length_factor_{s}": float(k) for s, k in sc.factors.items()})
        elif sc is not None:
            attrs.update({"length_factor": float(sc.k), "scaled_stature_m": float(sc.stature_m)})
        stages = {"marker_ik": (data, attrs)}
        if ch is not None:
            tau = ch.info["tau"]
            cd = {"time": Dataset(ch.t, "s", ("time",)), "angle": list(ch.angle_names),
                  "muscle": list(ch.muscle_names),
                  "torque": Dataset(ch.torque, "N*m", ("time", "angle"), "motor-joint torques (free arm, " +
                                    ("with recording.hand_load)" if ch.info["hand_load"] is not None else "no hand load)")),
                  "tau": Dataset(tau.tau_s, "s", ("time",), "time to closure of the grip-point path"),
                  "tau_dot": Dataset(tau.tau_dot, "1", ("time",)),
                  "gap": Dataset(tau.gap, "m", ("time",))}
            for lb, A in ch.activation.items():
                g = {"activation": Dataset(A, "1", (), "(time, muscle)"), "_attrs": {"failed_frames": int(ch.failed[lb])}}
                tr = next((r for r in (runs or []) if r.objective == lb), None)
                if tr is not None:
                    names = list(tr.agreement)
                    g.update({"channel": names,
                              "channel_activation": Dataset(np.array([tr.activation[k] for k in names]), "1", ()),
                              "envelope": Dataset(np.array([tr.envelope[k] for k in names]), "1", (),
                                                  f"EMG envelope normalised to {tr.normalisation}"),
                              "r": Dataset(np.array([a.r for a in tr.agreement.values()]), "1"),
                              "rms": Dataset(np.array([a.rms for a in tr.agreement.values()]), "1"),
                              "lag_s": Dataset(np.array([a.lag_s for a in tr.agreement.values()]), "s"),
                              "onset_s": Dataset(np.array([a.onset_s for a in tr.agreement.values()]), "s", (),
                                                 "(model, EMG)"),
                              "offset_s": Dataset(np.array([a.offset_s for a in tr.agreement.values()]), "s", (),
                                                  "(model, EMG)")})
                cd[lb.replace("+", "__")] = g
            rx = ch.info["reflex"]
            if rx is not None:
                cd["reflex"] = {
                    "term": Dataset(rx.term, "1", (), "(time, muscle) unclipped reflex activation a_r"),
                    "length": Dataset(rx.lengths, "m", (), "(time, muscle) musculotendon lengths"),
                    "reference_length": Dataset(rx.l_ref, "m", (), "(muscle) l_ref, posture at reference_time_s"),
                    "kp": Dataset(rx.kp, "1", (), "(muscle)"), "kd": Dataset(rx.kd, "1", (), "(muscle)"),
                    "delay_s": Dataset(rx.delay_s, "s", (), "(muscle)"),
                    "_attrs": {"reference_time_s": float(rx.t_ref)}}
            ch_attrs = {"variants": list(ch.activation)}
            if ch.info["gain_schedule"] is not None:
                from pilotsim.stages.gain_schedule import schedule_attrs

                cd["gain_schedule"] = schedule_attrs(ch.info["gain_schedule"])
                cd["baseline_activation"] = {o: Dataset(a, "1", (), "(time, muscle) a0 of the objective")
                                             for o, a in ch.info["baseline"].items()}
                ch_attrs["gain_schedule_source"] = ch.info["gain_schedule"].source
            ld = ch.info["hand_load"]
            if ld is not None:
                hs = ch.info["hand_load_series"]      # (T, 6) from the channels, else the constant load
                fm = np.concatenate([ld.force_n, ld.moment_n_m]) if hs is None else hs
                what = "on the hand, seat frame" + ("" if hs is None else " (time, xyz)")
                cd["hand_load"] = {"force": Dataset(fm[..., :3], "N", (), what),
                                   "moment": Dataset(fm[..., 3:], "N*m", (), what),
                                   "point": Dataset(ld.point, "m", (), "reference-posture point of the body"),
                                   "_attrs": {"body": ld.body}}
            stages["marker_chain"] = (cd, ch_attrs)
        write_stages(out, stages, case_text=c.resolved_text, command_line=command_line())
        click.echo(f"results: {out}")
