"""The report chain of an arm (limb) case, run by ``pilotsim report CASE``: the whole chain into a report folder.

Steps (each a pilotsim stage, all written into ``DIR/results.h5``):

1. inverse chain at the case's ``impedance.positions_pct`` (stages kinematics, dynamics,
   activation);
2. inverse chain along the collective path 10 % -> 90 % -> 10 % (stage animation, written as
   ``DIR/animation.html`` too);
3. impedance with and without reflex (stages impedance, bdft_linear);
4. a sine sweep of the seat at the case position (stage sweep; ``--quick``: 3 frequencies,
   shorter runs);
5. comparison with the case's references (stage comparison);
6. with a ``recording:`` in the case (issue 17): the inverse chain along the recorded lever motion
   against the recorded EMG (stage emg_compare, ``emg.png``), as ``pilotsim emg-compare CASE``.

Figures: ``bode.png/.svg`` (linear BDFT, sweep points, references), ``activation.png/.svg``,
``impedance.png/.svg``; and ``report.md`` with the tables (numbers read back from the result
file). Cases without a grip (e.g. ``lever_antagonist``) skip steps 1-2. Cases on a composed
seated-pilot model (``full_pilot_two_arms``, ``collective_left_p50_torso``, ...) get the full-pilot
report instead (:mod:`pilotsim.orchestration.fullpilot_report`).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from pilotsim.io.markdown import md_table as _md_table
from pilotsim.viz.plots import save_figure

QUICK_FREQS_HZ = (1.5, 3.0, 6.0)
QUICK_SWEEP = {"duration_s": 6.0, "settle_s": 3.0}
PATH_FULL = ("10:90:4", 20.0)
PATH_QUICK = ("10:90:1", 10.0)


# ----------------------------------------------------------------------------- figures

def _bode(result, out: Path, title: str):
    """Linear BDFT (all settings), sweep points, references -> PNG + SVG."""
    from pilotsim.io.hdf5 import list_stages, read_stage
    from pilotsim.viz.plots import plot_bode

    stages = list_stages(result)
    bd = read_stage(result, "bdft_linear", with_units=True)
    comp = read_stage(result, "comparison", with_units=True) if "comparison" in stages else None
    fig = plot_bode(bd, comp, title=title)
    if "sweep" in stages:
        sw = read_stage(result, "sweep")
        if "frequency_hz" in sw:
            ax_m, ax_p = fig.axes[0], fig.axes[1]
            fs, Hs = np.asarray(sw["frequency_hz"]), np.atleast_2d(sw["lever_rotation"])[0]
            # phase on the branch of the linear curve nearest to it (the linear curve is unwrapped)
            f_lin = np.asarray(bd["frequency_hz"].data)
            from pilotsim.viz.plots import phase_deg

            ph_lin = phase_deg(np.atleast_2d(bd["lever_rotation"].data)[0])
            ph = np.rad2deg(np.angle(Hs))
            ref = np.interp(fs, f_lin, ph_lin)
            ph = ph + 360 * np.round((ref - ph) / 360)
            ax_m.plot(fs, 20 * np.log10(np.abs(Hs)), "ko", label="sweep (time domain)")
            ax_p.plot(fs, ph, "ko")
            ax_m.legend(fontsize=7, loc="best")
    out.parent.mkdir(parents=True, exist_ok=True)
    return save_figure(fig, out, both=True)


def _impedance_figure(imp: dict, out: Path):
    """K, f, zeta over position, one line per (Kp, Kd) setting, unstable settings marked
    (:func:`pilotsim.viz.plots.plot_impedance`, the one plotting style)."""
    from pilotsim.viz.plots import plot_impedance

    return save_figure(plot_impedance(imp), out, both=True)


# ----------------------------------------------------------------------------- markdown
def _num(v, spec):
    v = float(v)
    return "-" if not np.isfinite(v) else format(v, spec)


def _sweep_pos(sw, case):
    p = float(sw["_attrs"].get("position_pct", np.nan))
    if not np.isfinite(p) and case.spec.inceptor is not None:
        p = float(getattr(case.spec.inceptor, "position_pct", np.nan))  # the cyclic has no % position
    return p


def emg_markdown(d: dict) -> list[str]:
    """Lines of the report section of the stage ``emg_compare`` (read back from the result)."""
    at = d.get("_attrs", {})
    t = np.asarray(d["time"], float)
    L = ["## Model vs EMG on the recording", "",
         f"Recording `{at.get('source', '?')}`, {_num(t[0], '.2f')}-{_num(t[-1], '.2f')} s; model activation of the "
         f"mapped muscle(s) against the EMG envelope normalised to "
         f"{'the MVC trial' if at.get('normalisation') == 'mvc' else 'its peak'} (pilotsim.stages.emg).", ""]
    gsd = d.get("gain_schedule")
    if isinstance(gsd, dict):        # pilotsim.stages.gain_schedule
        ga = gsd.get("_attrs", {})
        K = np.asarray(gsd["gain"], float)
        L += [f"TLAM and reflex contributions scaled by the case's gain schedule K({ga.get('variable', '?')}) of "
              f"the lever motion (source: {ga.get('source', '?')}): K {_num(K.min(), '.3g')}-{_num(K.max(), '.3g')}, "
              f"rest gain {_num(float(ga.get('rest_gain', np.nan)), 'g')}.", ""]
    runs = at.get("runs") or [k for k, v in d.items() if isinstance(v, dict) and "r" in v]
    runs = [runs] if isinstance(runs, str) else list(runs)
    rows = []
    for run in runs:
        g = d.get(str(run).replace("+", "__"))
        if not isinstance(g, dict):
            continue
        for k, ch in enumerate(d["channel"]):
            rows.append([ch, run, _num(np.ravel(g["r"])[k], ".3f"), _num(np.ravel(g["rms"])[k], ".3f"),
                         _num(np.ravel(g["lag_s"])[k], ".3f")])
    return L + _md_table(["channel", "objective", "r", "RMS", "lag s"], rows) + [""]


def write_markdown(result, out_dir: Path, *, case, figures: dict, wall_s: float) -> Path:
    """report.md from the numbers stored in ``result`` (read back, not from memory)."""
    from pilotsim.io.hdf5 import list_stages, read_provenance, read_stage

    stages = list_stages(result)
    prov = read_provenance(result)
    L = [f"# pilotsim report: {case.name}", ""]
    if case.spec.description:
        L += [case.spec.description, ""]
    L += [f"- case file: `{case.path}`", f"- result file: `{Path(result).name}` (stages: {', '.join(stages)})",
          f"- pilotsim {prov.get('pilotsim_version', '?')}, exudyn {prov.get('exudyn_version', '?')}, "
          f"git {prov.get('git_commit') or '-'}, written {prov.get('modified_utc', '?')} UTC, "
          f"chain wall time {wall_s:.0f} s", ""]
    if "kinematics" in stages:
        kin, act, dyn = (read_stage(result, s) for s in ("kinematics", "activation", "dynamics"))
        joints = list(kin["joint"])
        L += ["## Posture and activations (inverse chain)", ""]
        rows = []
        for k, p in enumerate(kin["position_pct"]):
            a = np.asarray(act["a"][k])
            top = np.argsort(-a)[:3]
            rz = np.asarray(dyn["reserve_torque"][k]) if "reserve_torque" in dyn else np.zeros(0)
            rows.append([_num(p, "g")] + [_num(np.degrees(v), ".1f") for v in kin["theta"][k]]
                        + [_num(np.abs(dyn["torque"][k]).max(), ".2f"),
                           _num(np.abs(rz).max() if rz.size else 0.0, ".3f"),
                           ", ".join(f"{act['muscle'][i]} {a[i]:.2f}" for i in top)])
        L += _md_table(["position %"] + [f"{j} deg" for j in joints] +
                       ["max joint torque N m", "max reserve N m", "top activations"], rows) + [""]
    if "impedance" in stages:
        imp = read_stage(result, "impedance")
        L += ["## Impedance at the inceptor", ""]
        rows = []
        for i, p in enumerate(imp["position_pct"]):
            K = float(np.ravel(imp["K_n_m_rad"][i])[0])
            rows.append([_num(p, "g"), _num(imp["kp"][i], "g"), _num(imp["kd"][i], "g"),
                         _num(np.ravel(imp["J_kg_m2"][i])[0], ".4f"), _num(K, ".2f"),
                         _num(np.ravel(imp["R_n_m_s_rad"][i])[0], ".3f"),
                         _num(np.ravel(imp["f_hz"][i])[0], ".3f") if K > 0 else "unstable (K < 0)",
                         _num(np.ravel(imp["zeta"][i])[0], ".3f") if K > 0 else "-"])
        L += _md_table(["position %", "Kp", "Kd", "J kg m^2", "K N m/rad", "R N m s/rad", "f Hz", "zeta"],
                       rows) + [""]
    if "sweep" in stages:
        sw = read_stage(result, "sweep")
        H = np.atleast_2d(sw["lever_rotation"])[0]
        st = np.atleast_2d(sw["settled"])[0]
        L += ["## Sine sweep (direct time-domain runs)", "",
              f"Seat {sw['_attrs'].get('axis', 'z')} acceleration amplitude "
              f"{_num(sw['_attrs'].get('amplitude_m_s2', np.nan), '.4g')} m/s^2, position "
              f"{_num(_sweep_pos(sw, case), 'g')} %, Kp {_num(sw['_attrs'].get('kp', np.nan), 'g')}"
              f", Kd {_num(sw['_attrs'].get('kd', np.nan), 'g')}.", ""]
        rows = [[_num(f, "g"), _num(1e3 * abs(h), ".3f"), _num(np.degrees(np.angle(h)), ".1f"),
                 "yes" if s else "NO"] for f, h, s in zip(sw["frequency_hz"], H, st)]
        L += _md_table(["f Hz", "|theta/a| mrad/(m/s^2)", "phase deg", "settled"], rows) + [""]
    if "comparison" in stages:
        cmp = read_stage(result, "comparison")
        at = cmp["_attrs"]
        band = list(at.get("band_hz", []))
        L += ["## Comparison with reference pilot models", "",
              f"Lever length {_num(at.get('lever_length_m', np.nan), 'g')} m, band "
              f"{'-'.join(_num(b, 'g') for b in band)} Hz, integrator poles "
              f"{', '.join(_num(p, 'g') for p in at.get('integrator_poles_rad_s', []))} rad/s; "
              "fit per seat velocity (pilotsim.stages.compare).", ""]
        refs = cmp.get("references", {})
        for name, g in refs.items():
            if name != "_attrs" and isinstance(g, dict):
                L.append(f"- **{name}**: {g.get('_attrs', {}).get('citation', '')}")
        L.append("")
        unstable = set()
        if "impedance" in stages:
            K = np.asarray(read_stage(result, "impedance")["K_n_m_rad"], float)
            unstable = {i for i in range(len(K)) if not np.ravel(K[i])[0] > 0}
        rows = []
        from pilotsim.orchestration.compare import metric_rows

        for m in metric_rows(cmp.get("metrics", {})):
            label = m["label"] + (" (unstable, K < 0)" if m["setting"] in unstable or m["stable"] == 0 else "")
            rows.append([label, m["reference"],
                         f"{_num(m['peak_hz_model'], '.2f')} / {_num(m['peak_hz_ref'], '.2f')}",
                         _num(m["peak_ratio"], ".3f"), _num(m["rms_db_error"], ".2f"),
                         _num(m["mean_phase_error_deg"], ".1f"),
                         f"{_num(m['f_n_hz_model'], '.2f')} / {_num(m['f_n_hz_ref'], '.2f')}",
                         f"{_num(m['zeta_model'], '.3f')} / {_num(m['zeta_ref'], '.3f')}"])
        L += _md_table(["setting", "reference", "peak Hz model / ref", "peak ratio", "RMS dB error",
                        "mean phase error deg", "f_n Hz model / ref", "zeta model / ref"], rows) + [""]
    if "emg_compare" in stages:
        L += emg_markdown(read_stage(result, "emg_compare"))
    L += ["## Figures", ""]
    for label, p in figures.items():
        p = Path(p)
        L.append(f"![{label}]({p.name})" if p.suffix == ".png" else f"- [{label}]({p.name})")
        L.append("")
    path = out_dir / "report.md"
    path.write_text("\n".join(L), encoding="utf-8")
    return path


# ----------------------------------------------------------------------------- the chain
def run_report(c, out: Path, *, quick: bool = False, workers: int | None = None, con, command_line) -> Path:
    """Run the chain of the module docstring for the loaded case ``c`` into the folder ``out``
    (``out/results.h5`` is replaced: a report is one consistent run); a composed pilot gets the
    full-pilot chain (:func:`pilotsim.orchestration.fullpilot_report.full_pilot_report`). Returns
    the path of ``report.md``. ``con``: a rich console; ``command_line``: recorded in the provenance."""
    from rich.progress import Progress

    from pilotsim.io.hdf5 import read_stage, write_stage, write_stages
    from pilotsim.orchestration.chains import impedance_run, inverse_samples, inverse_stages
    from pilotsim.orchestration.compare import run_compare
    from pilotsim.stages.direct import sweep, write_sweep
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.inverse import run_inverse
    from pilotsim.stages.operating import is_composed, operating_point
    from pilotsim.stages.animation_data import inverse_animation
    from pilotsim.viz.animation import animation_to_stage, write_animation_html
    from pilotsim.viz.plots import plot_result

    out.mkdir(parents=True, exist_ok=True)
    result = out / "results.h5"
    if result.exists():
        result.unlink()  # a report is one consistent run of the chain
    if is_composed(c):
        from pilotsim.orchestration.fullpilot_report import full_pilot_report

        return full_pilot_report(c, out, quick=quick, con=con, command_line=command_line)
    model = model_at(c, None)
    has_grip = model.inceptor is not None and model.grip_body is not None and c.spec.muscle_activation is None
    has_rec = has_grip and c.spec.recording is not None and c.spec.recording.lever is not None
    steps = (["inverse chain at the case positions", "inverse chain along the path (animation)"] if has_grip else []) \
        + ["impedance with and without reflex", "sine sweep (direct runs)", "comparison with references"] \
        + (["model vs EMG on the recording"] if has_rec else []) + ["figures and report"]
    t_all = time.perf_counter()
    figures: dict[str, Path] = {}
    step = 0

    def begin(name):
        nonlocal step
        step += 1
        con.rule(f"[bold]report {c.name}: step {step}/{len(steps)}: {name}")
        return time.perf_counter()

    def done(t0):
        con.print(f"[green]done[/green] in {time.perf_counter() - t0:.1f} s")

    def inverse(path_spec, rate):
        pct, ang, t = inverse_samples(c, model, None, path_spec, rate)
        with Progress(transient=True, console=con) as prog:
            task = prog.add_task("inverse chain", total=len(ang))
            res = run_inverse(c, model, ang, t, progress=lambda k: prog.update(task, completed=k + 1))
        con.print(f"  {len(ang)} postures, max constraint residual {res.constraint_residual.max():.1e} m, "
                  f"max torque residual {res.torque_residual.max():.1e} N m")
        return inverse_stages(c, model, pct, t, res), res

    if has_grip:
        t0 = begin(steps[0])
        write_stages(result, inverse(None, 100.0)[0], case_text=c.resolved_text, command_line=command_line)
        done(t0)
        t0 = begin(steps[1])
        spec, rate = PATH_QUICK if quick else PATH_FULL
        _, res = inverse(spec, rate)
        anim = inverse_animation(model, res.q, res.lever_angle, res.activation, res.t,
                                 title=f"pilotsim inverse: {c.name}, collective path {spec} (%, %, s)")
        write_stage(result, "animation", animation_to_stage(anim), {"source": "inverse", "path": spec},
                    case_text=c.resolved_text, command_line=command_line)
        figures["animation"] = write_animation_html(out / "animation.html", anim)
        done(t0)
    t0 = begin("impedance with and without reflex")
    with Progress(transient=True, console=con) as prog:
        task = prog.add_task("impedance", total=None)
        _, _, st = impedance_run(c, progress=lambda total=None: prog.update(task, total=total)
                                 if total is not None else prog.advance(task))
    write_stages(result, st, case_text=c.resolved_text, command_line=command_line)
    done(t0)
    t0 = begin("sine sweep (direct runs)")
    sspec = c.spec.sweep
    freqs = None
    if quick:
        sspec = sspec.model_copy(update=QUICK_SWEEP)
        freqs = list(QUICK_FREQS_HZ)
    op = operating_point(c, None)
    res = sweep(op, sspec, freqs_hz=freqs, workers=workers, progress=True, reflex=c.spec.reflex,
                direct=c.spec.direct)
    write_sweep(result, res, op, case_text=c.resolved_text, command_line=command_line)
    done(t0)
    t0 = begin("comparison with references")
    run_compare(str(result), echo=con.print, command_line=command_line)
    done(t0)
    if has_rec:
        from pilotsim.orchestration.chains import emg_compare_stage
        from pilotsim.stages.emg import track_collective
        from pilotsim.viz.recordings import emg_compare_figure

        t0 = begin("model vs EMG on the recording")
        runs = [track_collective(c)] + [track_collective(c, tlam_variant=v) for v in c.spec.recording.tlam_variants]
        if c.spec.recording.reflex:          # the reflex term along the motion (docs/recordings.md)
            from pilotsim.stages.emg import reflex_tracking

            runs = [r for tr in runs for r in (tr, reflex_tracking(c, tr))]
        data, attrs = emg_compare_stage(runs)
        write_stage(result, "emg_compare", data, attrs, case_text=c.resolved_text, command_line=command_line)
        for p in save_figure(emg_compare_figure(runs, f"{c.name}: model activation vs EMG"), out / "emg.png",
                             both=True):
            figures[f"model vs EMG ({p.suffix[1:]})"] = p
        done(t0)
    t0 = begin("figures and report")
    for p in _bode(result, out / "bode.png", f"{c.name}: lever rotation per seat acceleration"):
        figures[f"Bode ({p.suffix[1:]})"] = p
    for suf in (".png", ".svg"):
        figures[f"activation ({suf[1:]})"] = plot_result(result, "activation", out / f"activation{suf}") \
            if has_grip else None
    for p in _impedance_figure(read_stage(result, "impedance", with_units=True), out / "impedance.png"):
        figures[f"impedance ({p.suffix[1:]})"] = p
    figures = {k: v for k, v in figures.items() if v is not None}
    md = write_markdown(result, out, case=c, figures=figures, wall_s=time.perf_counter() - t_all)
    done(t0)
    return md
