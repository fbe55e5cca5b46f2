"""``pilotsim bounce``: collective-bounce stability of a helicopter with a pilot BDFT in the loop.

Linear analysis (docs/vehicle.md): hover heave/coning model of the vehicle, a pilot model
(seat acceleration -> collective lever rotation) and the gearing G (rad of collective per rad
of lever). Prints the verdict and margins per gearing, the critical gearing and frequency, and
writes the Nyquist and root-locus PNGs. ``--pilot case`` uses the linearised musculoskeletal
BDFT of CASE (:func:`pilotsim.vehicle.case_pilot`; ``--set``, ``--position``, ``--intrinsic``).
"""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from pilotsim.commands._common import FiniteFloat, check_output, overwrite_option
from pilotsim.errors import CaseError

#: case pilots with more states are reduced by default (balanced truncation)
REDUCE_ABOVE_STATES = 40


def _gearings(text: str | None) -> list[float]:
    if text is None:
        return []
    try:
        vals = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise click.BadParameter(f"expected comma-separated numbers [rad/rad], got {text!r}",
                                 param_hint="--gearing") from None
    if not vals or any(not np.isfinite(v) or v <= 0 for v in vals):
        raise click.BadParameter(f"expected positive gearings [rad/rad], got {text!r}",
                                 param_hint="--gearing")
    return vals


def _pilot(name: str, lever_length_m: float, case, overrides=(), position_pct=None,
           intrinsic=False):
    """Pilot model az_seat [m/s^2] -> lever rotation [rad] as a control LTI, its tag and a
    one-line description."""
    if name == "case":
        if case is None:
            raise CaseError("--pilot case: no CASE given; expected a case file or shipped case name, "
                            "e.g. 'pilotsim bounce collective_left_p50 --pilot case'")
        from pilotsim.case.load import load_case
        from pilotsim.vehicle import case_pilot

        c = load_case(case, overrides)
        kw = dict(kp=0.0, kd=0.0) if intrinsic else {}
        cp = case_pilot(c, position_pct, **kw)
        tag = f"{c.name}_p{cp.position_pct:g}" + ("_intrinsic" if intrinsic else "")
        desc = (f"pilot: case {cp.label}, linear BDFT of the Exudyn model (lever length "
                f"{cp.lever_length_m:g} m from the case; --lever-length not used), static gain "
                f"{cp.static_gain:.4g} rad/(m/s^2), {cp.sys.nstates} states")
        return cp.sys, tag, desc
    if overrides or position_pct is not None or intrinsic:
        raise CaseError(f"--set/--position/--intrinsic apply to --pilot case only, got --pilot {name}")
    from pilotsim.references import load_reference, to_lever_rotation  # lazy: optional module

    ref = load_reference(name)
    alpha = tuple(ref.params.get("alpha_rad_s", (-0.05, -0.1)))
    sign = int(ref.params.get("axis_sign", 1))
    desc = f"pilot {ref.name} (lever length {lever_length_m} m): {' '.join(ref.citation.split())}"
    return (to_lever_rotation(ref, lever_length_m, alpha=alpha, sign=sign),
            f"{ref.name}_L{lever_length_m:g}", desc)


@click.command("bounce")
@click.argument("case", required=False)  # used by --pilot case
@click.option("--gearing", "gearing_text", default=None,
              help="gearing(s) G [rad/rad], comma-separated, e.g. 0.5,1.0")
@click.option("--pilot", default="mayo-meso", show_default=True,
              help="pilot model: mayo-meso, mayo-ecto (or another registry name), or case")
@click.option("--lever-length", type=FiniteFloat(lo=0, lo_open=True), default=0.35, show_default=True,
              help="collective lever length L [m]")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="--pilot case: override a case key, e.g. --set inceptor.position_pct=10")
@click.option("--position", "position_pct", type=FiniteFloat(lo=0, hi=100), default=None,
              help="--pilot case: lever position [% of travel] (default: the case's)")
@click.option("--intrinsic", is_flag=True, help="--pilot case: reflex gains kp = kd = 0")
@click.option("--vehicle", default="bo105", show_default=True,
              help="vehicle name (pilotsim/data/vehicles) or YAML path")
@click.option("--inflow", type=click.Choice(["quasi-steady", "dynamic"]), default="quasi-steady",
              show_default=True, help="uniform inflow model")
@click.option("--no-coning", is_flag=True, help="heave only (no rotor coning)")
@click.option("--servo-tau", type=FiniteFloat(lo=0), default=None, help="collective servo time constant [s]")
@click.option("--g-max", type=FiniteFloat(lo=0, lo_open=True), default=10.0, show_default=True,
              help="upper end of the gearing search [rad/rad]")
@click.option("--reduce/--no-reduce", "reduce_", default=None,
              help="balanced truncation of the pilot model before the loop analysis (default: on for case "
                   "pilots with more than 40 states, e.g. the full pilot; the order is the smallest within "
                   "0.1 dB / 1 deg of the full model over 0.1-30 Hz)")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default="results/bounce",
              show_default=True, help="folder for the PNG figures")
@click.option("--result", "result", type=click.Path(dir_okay=False), default=None,
              help="also write the numbers (critical gearing, margins per gearing) to this HDF5 result file, "
                   "stage 'bounce_stability' (pilotsim rerun repeats it)")
@overwrite_option
def command(case, gearing_text, pilot, lever_length, overrides, position_pct, intrinsic, vehicle,
            inflow, no_coning, servo_tau, g_max, reduce_, out_dir, result=None):
    """Collective-bounce stability (eigenvalues and Nyquist) of VEHICLE with PILOT in the loop."""
    from pilotsim.vehicle import (coning_mode, critical_gearing, heave_model, hover_trim,
                                  load_vehicle, nyquist_figure, root_locus_figure, stability)

    if not (np.isfinite(lever_length) and lever_length > 0):
        raise click.BadParameter(f"expected a positive length [m], got {lever_length}",
                                 param_hint="--lever-length")
    gearings = _gearings(gearing_text)
    if result is not None:
        check_output(Path(result), "--result")   # before any computation
    params = load_vehicle(vehicle)
    trim = hover_trim(params)
    veh = heave_model(params, coning=not no_coning, inflow=inflow, servo_tau_s=servo_tau)
    from pilotsim.commands._common import console

    con = console()
    with con.status(f"pilot model '{pilot}'" + (" of the case (operating point, linearisation; a seated pilot "
                                                "takes ~30 s)" if pilot == "case" else "") + " ..."):
        pil, ptag, pdesc = _pilot(pilot, lever_length, case, overrides, position_pct, intrinsic)

    click.echo(f"vehicle {params.name}: Z_w = {trim.z_w_per_s:.4g} 1/s, "
               f"Z_theta0 = {trim.z_theta0_m_s2_rad:.4g} m/s^2/rad, Lock number "
               f"{trim.lock_number:.3g}, model states {list(veh.state_labels)}")
    if not no_coning:
        f_c, z_c = coning_mode(veh)
        click.echo(f"coning mode: {f_c:.3f} Hz, damping {z_c:.3f}")
    click.echo(pdesc)
    if reduce_ or (reduce_ is None and pilot == "case" and pil.nstates > REDUCE_ABOVE_STATES):
        from pilotsim.vehicle.reduce import balanced_truncation

        with con.status(f"balanced truncation of the {pil.nstates}-state pilot model ..."):
            red = balanced_truncation(pil)
        pil = red.sys
        click.echo(f"pilot model: {red.describe()}")
    with con.status("critical gearing ..."):
        g_crit, f_crit = critical_gearing(veh, pil, g_max=g_max)
    if np.isfinite(g_crit):
        click.echo(f"critical gearing G_crit = {g_crit:.6g} rad/rad at {f_crit:.4g} Hz")
    else:
        click.echo(f"no loss of stability for G in (0, {g_max:g}] rad/rad")
    rows = []
    for g in gearings:
        r = stability(veh, pil, g)
        rows.append(r)
        click.echo(f"G = {g:g}: {r.verdict.upper()} (eigenvalues: max Re {r.max_real_part:.4g} 1/s, "
                   f"least damped {r.least_damped_freq_hz:.3f} Hz / zeta {r.least_damped_damping:.4f};"
                   f" Nyquist: N = {r.encirclements_cw}, P = {r.open_loop_unstable_poles}) "
                   f"gain margin {r.gain_margin_db:.2f} dB, phase margin {r.phase_margin_deg:.2f} deg,"
                   f" critical frequency {r.critical_frequency_hz:.4g} Hz")

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    shown = gearings or ([0.8 * g_crit, g_crit * 1.2] if np.isfinite(g_crit) else [1.0])
    tag = f"{params.name}_{ptag}"
    ny = out / f"nyquist_{tag}.png"
    rl = out / f"root_locus_{tag}.png"
    import matplotlib.pyplot as plt

    plt.close(nyquist_figure(veh, pil, shown, path=ny, title=f"Nyquist, {tag}"))
    g_top = 1.5 * max([g_crit if np.isfinite(g_crit) else 1.0] + shown)
    plt.close(root_locus_figure(veh, pil, g_max=min(g_top, g_max), path=rl,
                                title=f"Root locus, {tag}"))
    click.echo(f"wrote {ny} and {rl}")
    if result is not None:
        _write_result(result, case if pilot == "case" else None, overrides, vehicle, g_crit, f_crit,
                      gearings, rows, dict(vehicle=params.name, pilot=ptag, inflow=inflow,
                                                coning="off" if no_coning else "on", g_max=float(g_max),
                                                lever_length_m=float(lever_length)))
        click.echo(f"results: {result}")


def _write_result(path, case, overrides, vehicle, g_crit, f_crit, gearings, rows, attrs) -> None:
    """Stage ``bounce_stability``: the critical gearing and, per gearing asked for, the loop's
    eigenvalue and Nyquist numbers; the case text (pilot case) or the vehicle file for rerun."""
    from pilotsim.commands._common import command_line
    from pilotsim.io.hdf5 import Dataset, write_stage
    from pilotsim.runinfo import RERUN_INPUTS_ATTR, rerun_inputs

    text = None
    if case is not None:
        from pilotsim.case.load import load_case

        text = load_case(case, overrides).resolved_text   # the case _pilot loaded (same text)
    vfile = vehicle if Path(vehicle).is_file() else None   # else package data (pilotsim_version)
    col = lambda k: np.array([float(getattr(r, k)) for r in rows])  # noqa: E731
    data = {"critical_gearing": Dataset(np.array(float(g_crit)), "rad/rad"),
            "critical_frequency": Dataset(np.array(float(f_crit)), "Hz"),
            "gearing": Dataset(np.array(gearings, float), "rad/rad", description="gearings asked for (--gearing)"),
            "stable": Dataset(np.array([r.verdict == "stable" for r in rows], dtype=np.uint8), "1", ("gearing",)),
            "max_real_part": Dataset(col("max_real_part"), "1/s", ("gearing",)),
            "least_damped_freq_hz": Dataset(col("least_damped_freq_hz"), "Hz", ("gearing",)),
            "least_damped_damping": Dataset(col("least_damped_damping"), "1", ("gearing",)),
            "encirclements_cw": Dataset(col("encirclements_cw"), "1", ("gearing",)),
            "open_loop_unstable_poles": Dataset(col("open_loop_unstable_poles"), "1", ("gearing",)),
            "gain_margin_db": Dataset(col("gain_margin_db"), "dB", ("gearing",)),
            "phase_margin_deg": Dataset(col("phase_margin_deg"), "deg", ("gearing",)),
            "critical_frequency_hz": Dataset(col("critical_frequency_hz"), "Hz", ("gearing",))}
    attrs[RERUN_INPUTS_ATTR] = rerun_inputs(vehicle=vfile)
    write_stage(path, "bounce_stability", data, attrs, case_text=text, command_line=command_line())
