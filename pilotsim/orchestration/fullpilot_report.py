"""The report chain of a case on a composed seated-pilot model (torso/spine + limbs), run by ``pilotsim report CASE``.

Steps (all written into ``DIR/results.h5``):

1. operating point (:mod:`pilotsim.stages.fullpilot`: one arm carried by the torso, both hands on
   the controls, or both 6-body limbs; with the case's ``posture:`` and ``seat:``);
2. linearisation: equivalent impedance at every inceptor axis, the seat-z BDFT of every axis
   and, with two inceptors, the coupling from the cyclic into the collective; next to them the
   whole-body outputs (seat-to-head transmissibilities, apparent mass at the seat elements);
3. direct runs (seat z sine, every axis recorded) at ``CHECK_FREQS_HZ``, against the linear
   model; the first run keeps its body poses for ``DIR/animation.html``;
4. collective bounce of the BO105 with this pilot in the loop (balanced truncation of the pilot
   model, :mod:`pilotsim.vehicle.reduce`): critical gearing and frequency;
5. ``bode.png/.svg``, ``coupling.png/.svg`` (two inceptors), ``wholebody.png/.svg`` and ``report.md``.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from pilotsim.io.markdown import md_table as _md_table
from pilotsim.viz.plots import save_figure

CHECK_FREQS_HZ = (2.0, 5.0)
QUICK_CHECK_FREQS_HZ = (2.0,)
CHECK_AMPLITUDE_M_S2 = 1.0


def posture_data(ps: dict) -> dict:
    """HDF5 datasets of :func:`pilotsim.stages.fullpilot.posture_summary`."""
    from pilotsim.io.hdf5 import Dataset

    data = {"head_rotvec_deg": Dataset(ps["head_rotvec_deg"], "deg"),
            "c1_minus_pelvis_m": Dataset(ps["c1_minus_pelvis_m"], "m"),
            "t3_tilt_deg": Dataset(np.array(ps["t3_tilt_deg"]), "deg")}
    if ps["levels"]:
        data["postural_level"] = ps["levels"]
        data["postural_torque_n_m"] = Dataset(ps["torques_n_m"], "N*m", ("postural_level", ""))
    return data


def _bode_figure(f, H, names, checks, out: Path, title: str):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 6), layout="constrained")
    am, ap = fig.subplots(2, 1, sharex=True)
    from pilotsim.viz.plots import phase_deg  # one phase convention (starts in (-180, 180])

    for k, n in enumerate(names):
        line, = am.semilogx(f, 20 * np.log10(np.abs(H[k])), label=f"{n} (linear)")
        ap.semilogx(f, phase_deg(H[k]), color=line.get_color())
        for fc, Hd in checks:
            ref = np.interp(fc, f, phase_deg(H[k]))
            ph = np.degrees(np.angle(Hd[k]))
            ph = ph + 360 * np.round((ref - ph) / 360)
            am.plot(fc, 20 * np.log10(abs(Hd[k])), "o", color=line.get_color())
            ap.plot(fc, ph, "o", color=line.get_color())
    am.plot([], [], "ko", label="direct runs")
    am.set_ylabel("|rotation / seat z acc.| [dB re 1 rad/(m/s^2)]")
    ap.set_ylabel("phase [deg]")
    ap.set_xlabel("frequency [Hz]")
    am.set_title(title, fontsize=9)
    am.legend(fontsize=7)
    for a in (am, ap):
        a.grid(True, which="both", alpha=0.3)
    return save_figure(fig, out, both=True)


def _coupling_figure(f, G, out: Path, title: str):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    ax.semilogx(f, np.abs(G[0, 1] / G[1, 1]), label="collective per cyclic roll")
    ax.semilogx(f, np.abs(G[0, 2] / G[2, 2]), label="collective per cyclic pitch")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|collective rotation / cyclic rotation| [rad/rad]")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, out, both=True)


def _wholebody_figure(wbo, out: Path, title: str):
    from matplotlib.figure import Figure

    f = wbo["freqs_hz"]
    fig = Figure(figsize=(10, 4), layout="constrained")
    a1, a2 = fig.subplots(1, 2)
    for k, lab in (("T_zz", "vertical -> head vertical"), ("T_zx", "vertical -> head fore-aft"),
                   ("T_xx", "fore-aft -> head fore-aft")):
        a1.semilogx(f, np.abs(wbo[k]), label=lab)
    a1.set_ylabel("seat-to-head transmissibility [1]")
    a2.semilogx(f, np.abs(wbo["AM_z"]))
    a2.axvspan(4.0, 6.0, color="0.9", label="4-6 Hz (seated humans)")
    a2.set_ylabel("vertical apparent mass at the seat [kg]")
    for a in (a1, a2):
        a.set_xlabel("frequency [Hz]")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    a1.set_title(title, fontsize=9)
    return save_figure(fig, out, both=True)


def full_pilot_report(case, out: Path, *, quick: bool, con, command_line) -> Path:
    from pilotsim.io.hdf5 import Dataset, write_stage
    from pilotsim.stages import direct
    from pilotsim.stages import fullpilot as fp
    from pilotsim.stages.linear import equivalent_impedance, frequency_response
    from pilotsim.vehicle import case_pilot, critical_gearing, heave_model, load_vehicle
    from pilotsim.vehicle.reduce import balanced_truncation
    from pilotsim.viz.animation import animation_to_stage, write_animation_html

    c = case
    result = out / "results.h5"
    t_all = time.perf_counter()
    steps = ["operating point", "linearisation", "direct runs vs linear (animation)", "collective bounce",
             "figures and report"]
    state = {"step": 0}

    def begin(name):
        state["step"] += 1
        con.rule(f"[bold]report {c.name}: step {state['step']}/{len(steps)}: {name}")
        return time.perf_counter()

    def done(t0):
        con.print(f"[green]done[/green] in {time.perf_counter() - t0:.1f} s")

    meta = {"case": c.name, "posture": "on" if c.spec.posture is not None else "off",
            "seat_contacts": ",".join(c.spec.seat.contacts) or "none"}
    t0 = begin(steps[0])
    p = fp.point_for_case(c, progress=lambda st: con.print(
        f"  iteration {st['iteration']}: shoulders moved {1e3 * st['shoulder_move_m']:.3f} mm, static residual "
        f"{st['residual_after_n']:.1e} N"))
    t_op = time.perf_counter() - t0
    ps = fp.posture_summary(p)
    pdata = {"static_residual": Dataset(np.array(p.static_residual_n), "N"),
             "force_scale": Dataset(np.array(p.force_scale_n), "N"),
             "iterations": Dataset(np.array(len(p.history)), "1"),
             "mass": Dataset(np.array(sum(b.mass for b in p.model.bodies)), "kg"),
             "seconds": Dataset(np.array(t_op), "s"), **posture_data(ps)}
    write_stage(result, "fullpilot_point", pdata, meta, case_text=c.resolved_text, command_line=command_line)
    done(t0)

    t0 = begin(steps[1])
    # with a collective, the bounce pilot model (step 4) is built from this same linearisation
    cp = case_pilot(c, op=p) if c.spec.inceptor is not None and c.spec.inceptor.kind == "collective" else None
    lm = cp.lm if cp is not None else fp.two_arm_linear(p)[1]
    imp = equivalent_impedance(lm)
    names = list(lm.inceptor_names)
    f = fp.BDFT_FREQS_HZ
    H = np.array([frequency_response(lm, f, input_axis="z", output=k) for k in range(len(names))])
    ldata = {"frequency_hz": Dataset(f, "Hz"), "axis": names,
             "bdft_z": Dataset(H, "rad/(m/s^2)", ("axis", "frequency_hz")),
             "J_kg_m2": Dataset(imp.J, "kg*m^2"), "K_n_m_rad": Dataset(imp.K, "N*m/rad"),
             "R_n_m_s_rad": Dataset(imp.R, "N*m*s/rad"), "f_hz": Dataset(imp.f_hz, "Hz"),
             "zeta": Dataset(imp.zeta, "1"), "dof": Dataset(np.array(lm.dof), "1")}
    G = None
    if len(names) == 3:
        G = fp.cross_coupling(lm, f)["G"]
        ldata["receptance"] = Dataset(G, "rad/(N*m)", ("axis", "axis", "frequency_hz"))
    write_stage(result, "fullpilot_linear", ldata, meta, case_text=c.resolved_text, command_line=command_line)
    wbo = fp.whole_body(p)
    write_stage(result, "fullpilot_wholebody", {
        "frequency_hz": Dataset(wbo["freqs_hz"], "Hz"),
        "T_zz": Dataset(wbo["T_zz"], "1", ("frequency_hz",), "head vertical per seat vertical acceleration"),
        "T_zx": Dataset(wbo["T_zx"], "1", ("frequency_hz",), "head fore-aft per seat vertical acceleration"),
        "T_xx": Dataset(wbo["T_xx"], "1", ("frequency_hz",), "head fore-aft per seat fore-aft acceleration"),
        "apparent_mass_z": Dataset(wbo["AM_z"], "kg", ("frequency_hz",),
                                   "vertical force of the seat elements on the body per seat acceleration")},
        dict(meta, seat_elements=",".join(wbo["seat_elements"])), case_text=c.resolved_text,
        command_line=command_line)
    done(t0)

    t0 = begin(steps[2])
    checks, rows_direct, anim = [], [], None
    for i, fc in enumerate(QUICK_CHECK_FREQS_HZ if quick else CHECK_FREQS_HZ):
        r = direct.sine_run(p, "z", fc, CHECK_AMPLITUDE_M_S2, duration_s=6.0 if quick else 10.0,
                            settle_s=3.0 if quick else 4.0, keep_poses=(i == 0), output_rate_hz=60.0 if i == 0 else 200.0)
        if i == 0:
            anim = direct.run_animation(p, r.history, title=f"pilotsim: {c.name}, seat z {CHECK_AMPLITUDE_M_S2:g} "
                                                            f"m/s^2 at {fc:g} Hz")
        Hl = np.array([frequency_response(lm, [fc], input_axis="z", output=k)[0] for k in range(len(names))])
        checks.append((fc, r.H))
        for k, n in enumerate(names):
            rows_direct.append((fc, n, abs(r.H[k]), 20 * math.log10(abs(r.H[k]) / abs(Hl[k])),
                                math.degrees(np.angle(r.H[k] / Hl[k])), bool(r.settled[k])))
    fcs = np.array([x[0] for x in rows_direct])
    write_stage(result, "fullpilot_direct", {
        "frequency_hz": Dataset(fcs, "Hz"), "axis": [x[1] for x in rows_direct],
        "direct_abs": Dataset(np.array([x[2] for x in rows_direct]), "rad/(m/s^2)"),
        "direct_minus_linear_db": Dataset(np.array([x[3] for x in rows_direct]), "dB"),
        "direct_minus_linear_deg": Dataset(np.array([x[4] for x in rows_direct]), "deg")},
        dict(meta, amplitude_m_s2=CHECK_AMPLITUDE_M_S2), case_text=c.resolved_text, command_line=command_line)
    write_stage(result, "animation", animation_to_stage(anim), {"source": "direct", "freq_hz": checks[0][0]},
                case_text=c.resolved_text, command_line=command_line)
    html = write_animation_html(out / "animation.html", anim)
    done(t0)

    t0 = begin(steps[3])
    bounce = None
    if cp is not None:
        red = balanced_truncation(cp.sys)
        veh = heave_model(load_vehicle("bo105"))
        g, fg = critical_gearing(veh, red.sys)
        bounce = (g, fg, red)
        write_stage(result, "bounce", {"critical_gearing": Dataset(np.array(g), "rad/rad"),
                                       "critical_frequency": Dataset(np.array(fg), "Hz"),
                                       "pilot_order": Dataset(np.array(red.order), "1"),
                                       "reduction_db_error": Dataset(np.array(red.max_db_error), "dB")},
                    dict(meta, vehicle="bo105", inflow="quasi-steady"), case_text=c.resolved_text,
                    command_line=command_line)
        con.print(f"  BO105 critical gearing {g:.4g} rad/rad at {fg:.3f} Hz ({red.describe()})")
    done(t0)

    t0 = begin(steps[4])
    figs = {}
    for q in _bode_figure(f, H, names, checks, out / "bode.png", f"{c.name}: inceptor rotation per seat z acceleration"):
        figs[f"Bode ({q.suffix[1:]})"] = q
    if G is not None:
        for q in _coupling_figure(f, G, out / "coupling.png", f"{c.name}: cyclic arm into the collective"):
            figs[f"coupling ({q.suffix[1:]})"] = q
    for q in _wholebody_figure(wbo, out / "wholebody.png", f"{c.name}: seated body"):
        figs[f"whole body ({q.suffix[1:]})"] = q
    figs["animation"] = html
    lines = [f"# pilotsim report: {c.name}", "", c.spec.description, "",
             f"Model `{c.spec.model}`, DOF {lm.dof}, mass {sum(b.mass for b in p.model.bodies):.2f} kg; posture "
             f"control {meta['posture']}; seat contacts {meta['seat_contacts']}. Results: `results.h5` "
             f"(stages fullpilot_point, fullpilot_linear, fullpilot_direct, bounce, animation).", "",
             "## Operating point", ""]
    lines += _md_table(["quantity", "value"], [
        ("outer iterations", len(p.history)), ("static residual [N]", f"{p.static_residual_n:.2e}"),
        ("largest generalised force [N]", f"{p.force_scale_n:.1f}"),
        ("head rotation from the reference [deg]", " / ".join(f"{x:.4f}" for x in ps["head_rotvec_deg"])),
        ("T3 tilt [deg]", f"{ps['t3_tilt_deg']:.2f}"),
        ("largest postural torque [N m]", f"{np.linalg.norm(ps['torques_n_m'], axis=1).max():.2f}"
         if ps["levels"] else "none (passive torso)"),
        ("time [s]", f"{t_op:.1f}")])
    lines += ["", "## Equivalent impedance (reflex on)", ""]
    lines += _md_table(["axis", "J kg m^2", "K N m/rad", "R N m s/rad", "f Hz", "zeta"],
                       [(n, f"{imp.J[k, k]:.4f}", f"{imp.K[k, k]:.3f}", f"{imp.R[k, k]:.3f}", f"{imp.f_hz[k]:.3f}",
                         f"{imp.zeta[k]:.3f}") for k, n in enumerate(names)])
    if G is not None:
        lines += ["", "## Cyclic arm into the collective (collective rotation per cyclic rotation)", ""]
        rows = []
        for fq in (1.0, 2.0, 5.0):
            i = int(np.argmin(np.abs(f - fq)))
            rows.append((f"{f[i]:.2f}", f"{abs(G[0, 1, i] / G[1, 1, i]):.4f}", f"{abs(G[0, 2, i] / G[2, 2, i]):.4f}"))
        lines += _md_table(["Hz", "roll [rad/rad]", "pitch [rad/rad]"], rows)
    lines += ["", "## Whole body (seat to head, seat interface)", ""]
    lines += _md_table(["response", "peak [Hz]", "peak value"], [
        ("T_zz (head vertical / seat vertical)", f"{wbo['T_zz_peak_hz']:.2f}", f"{np.abs(wbo['T_zz']).max():.3f}"),
        ("T_zx (head fore-aft / seat vertical)", f"{wbo['T_zx_peak_hz']:.2f}", f"{np.abs(wbo['T_zx']).max():.3f}"),
        ("T_xx (head fore-aft / seat fore-aft)", f"{wbo['T_xx_peak_hz']:.2f}", f"{np.abs(wbo['T_xx']).max():.3f}"),
        ("apparent mass z at the seat elements [kg]", f"{wbo['AM_z_peak_hz']:.2f}", f"{np.abs(wbo['AM_z']).max():.1f}")])
    lines += ["", "Seated humans: vertical apparent-mass peak near 5 Hz (Fairley & Griffin 1989, J Biomech "
              "22(2):81-94; docs/fullpilot.md)."]
    lines += ["", f"## Direct runs vs linear (seat z, {CHECK_AMPLITUDE_M_S2:g} m/s^2, dt 1 ms)", ""]
    lines += _md_table(["Hz", "axis", "direct [rad/(m/s^2)]", "direct - linear [dB]", "[deg]", "settled"],
                       [(f"{a:g}", n, f"{b:.4e}", f"{d:+.3f}", f"{e:+.2f}", s) for a, n, b, d, e, s in rows_direct])
    if bounce is not None:
        g, fg, red = bounce
        lines += ["", "## Collective bounce (BO105, hover, quasi-steady inflow)", "",
                  f"Critical gearing **{g:.4g} rad/rad** at {fg:.3f} Hz; pilot model {red.describe()}. "
                  "Vehicle values partly unverified (docs/vehicle.md)."]
    lines += ["", "## Figures", ""] + [f"- {k}: `{v.name}`" for k, v in figs.items()]
    lines += ["", f"Wall time {time.perf_counter() - t_all:.0f} s. FLAGGED model parameters: see the model file's "
              f"notes and docs/fullpilot.md."]
    md = out / "report.md"
    md.write_text("\n".join(lines) + "\n")
    done(t0)
    return md
