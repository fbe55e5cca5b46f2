"""Figures and tables of docs/fullpilot_assembly.md: the left arm carried by the torso vs clamped.

Runs :func:`pilotsim.stages.fullpilot.compare` on ``cases/collective_left_p50_torso.yaml`` (the
pilot composed at load time from ``models/pilot_torso_left_arm.yaml``) and the clamped
``cases/collective_left_p50.yaml``; writes ``docs/figures/fullpilot_*.png`` and prints the
markdown tables (about 15 s). Until 2026-12-17 this lived in ``tools/compose_full_pilot.py``,
which also wrote the composed model files; the composition is now ``pilotsim.model.compose``.

Run: ``python docs/make_fullpilot_assembly_figures.py``
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"


def _numbers(r) -> str:
    """Markdown tables of the comparison (printed by --figures, copied into the docs)."""
    from pilotsim.stages import fullpilot as fpm
    from pilotsim.stages.inverse import joint_angles

    fp = r["point"]
    lines = ["| setting | J kg m^2 | K N m/rad | R N m s/rad | f Hz | zeta | DOF |", "|---|---|---|---|---|---|---|"]
    for k in ("clamped_case", "clamped_same", "carried"):
        b = r[k]
        lines.append(f"| {b.label} | {b.J:.4f} | {b.K:.3f} | {b.R:.3f} | {b.f_hz:.3f} | {b.zeta:.3f} | {b.dof} |")
    lines += ["", "| carried minus | dB max (at Hz) | dB min (at Hz) | dB RMS | deg max | deg min | deg RMS |",
              "|---|---|---|---|---|---|---|"]
    for k in ("clamped_case", "clamped_same"):
        d = fpm.band_difference(r["carried"], r[k], 0.5, 10.0)
        lines.append(f"| {r[k].label} | {d['db_max']:+.2f} ({d['f_at_db_max']:.2f}) | {d['db_min']:+.2f} "
                     f"({d['f_at_db_min']:.2f}) | {d['db_rms']:.2f} | {d['deg_max']:+.1f} | {d['deg_min']:+.1f} | "
                     f"{d['deg_rms']:.1f} |")
    lines += ["", "| iteration | shoulder (IK) m | shoulder (equilibrium) m | moved mm | residual before N | "
              "residual after N | lever change deg | T3 tilt deg |", "|---|---|---|---|---|---|---|---|"]
    for h in fp.history:
        lines.append(f"| {h['iteration']} | {np.round(h['shoulder_ik_m'], 4).tolist()} | "
                     f"{np.round(h['shoulder_eq_m'], 4).tolist()} | {1e3 * h['shoulder_move_m']:.3f} | "
                     f"{h['residual_before_n']:.3f} | {h['residual_after_n']:.1e} | "
                     f"{h['lever_angle_change_deg']:+.3f} | "
                     f"{h['t3_tilt_deg']:.2f} |")
    s = fp.build()
    th_c = np.degrees(joint_angles(s, s.get_q()))
    sa = fp.arm_op.build()
    th_a = np.degrees(joint_angles(sa, sa.get_q()))
    lines += ["", "| angle | arm-only IK (relative to the turned thorax) deg | composed at equilibrium (relative to T3) deg |",
              "|---|---|---|"]
    for a, x, y in zip(fp.arm_op.model.angles, th_a, th_c):
        lines.append(f"| {a.name} | {x:.2f} | {y:.2f} |")
    from scipy.spatial.transform import Rotation
    lines += ["", "| setting | damped modes below 6 Hz: f Hz (zeta) |", "|---|---|"]
    for k in ("clamped_case", "clamped_same", "carried"):
        b = r[k]
        sel = b.modes_hz < 6.0
        lines.append(f"| {b.label} | " + ", ".join(f"{f:.2f} ({z:.2f})" for f, z in
                                                   zip(b.modes_hz[sel], b.modes_zeta[sel])) + " |")
    rv = np.degrees(Rotation.from_matrix(fp.poses["T3"][1]).as_rotvec())
    lines += ["", f"T3 rotation vector at the equilibrium: {np.round(rv, 3).tolist()} deg; "
              f"operating point {fp.info['seconds']:.2f} s; masses: "
              f"{sum(b.mass for b in fp.model.bodies):.3f} kg (arm "
              f"{sum(b.mass for b in fp.model.bodies if b.name.startswith('l_')):.3f} kg)"]
    s.close_solver()
    sa.close_solver()
    return "\n".join(lines)


def figures():
    """docs/figures/fullpilot_*.png and the numbers of docs/fullpilot_assembly.md."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pilotsim.stages import fullpilot as fpm

    r = fpm.compare(ROOT / "cases" / "collective_left_p50_torso.yaml", ROOT / "cases" / "collective_left_p50.yaml")
    styles = {"clamped_case": ("C0", "--"), "clamped_same": ("C2", "-."), "carried": ("C3", "-")}
    fig, ax = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True)
    for k, (c, ls) in styles.items():
        b = r[k]
        ax[0].semilogx(b.freqs_hz, b.db, color=c, ls=ls, label=f"{b.label}: f {b.f_hz:.2f} Hz, zeta {b.zeta:.2f}")
        ax[1].semilogx(b.freqs_hz, b.phase_deg, color=c, ls=ls)
    ax[0].set_ylabel("|lever rotation / seat z acc| dB re 1 rad/(m/s^2)")
    ax[1].set_ylabel("phase deg")
    ax[1].set_xlabel("frequency Hz")
    ax[0].legend(fontsize=8)
    ax[0].set_title("Collective BDFT, left arm at 50 %, reflex Kp 0.8 / Kd 0.08")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(FIG / "fullpilot_bdft.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(2, 1, figsize=(7.5, 5.5), sharex=True)
    for k in ("clamped_case", "clamped_same"):
        c, ls = styles[k]
        b, a = r[k], r["carried"]
        dph = (a.phase_deg - b.phase_deg + 180.0) % 360.0 - 180.0
        ax[0].semilogx(a.freqs_hz, a.db - b.db, color=c, ls=ls, label=f"carried - {b.label}")
        ax[1].semilogx(a.freqs_hz, dph, color=c, ls=ls)
    ax[0].set_ylabel("magnitude difference dB")
    ax[1].set_ylabel("phase difference deg")
    ax[1].set_xlabel("frequency Hz")
    ax[0].legend(fontsize=8)
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        a.axhline(0.0, color="k", lw=0.5)
    fig.tight_layout()
    fig.savefig(FIG / "fullpilot_bdft_difference.png", dpi=120)
    plt.close(fig)

    # geometry: reference posture vs seated equilibrium with the hand on the collective
    fp = r["point"]
    m = fp.model
    s_eq = fp.build()
    fig, ax = plt.subplots(1, 2, figsize=(10, 6))
    chains = [["pelvis", "L5", "L4", "L3", "L2", "L1", "T12", "T11", "T10", "T9", "T8", "T7", "T6", "T5", "T4",
               "T3", "T2", "T1", "C7", "C6", "C5", "C4", "C3", "C2", "C1", "head"]]
    for j, (i0, i1, lab) in enumerate(((0, 2, "side view (x-z)"), (1, 2, "front view (y-z)"))):
        a = ax[j]
        for ch in chains:
            ref = np.array([m.body(b).com for b in ch])
            eq = np.array([fp.poses[b][0] for b in ch])
            a.plot(ref[:, i0], ref[:, i1], "o-", color="0.7", ms=3, label="torso reference posture" if j == 0 else None)
            a.plot(eq[:, i0], eq[:, i1], "o-", color="C0", ms=3, label="torso at equilibrium" if j == 0 else None)
        for op_, s_, col, lab_ in ((r["arm_op_case"], None, "C2", "arm, clamped case"),
                                   (fp, s_eq, "C3", "arm at equilibrium (carried)")):
            if s_ is None:
                s_ = op_.build()
            pre = "l_" if op_ is fp else ""
            q_ = s_.get_q()
            mm = s_.model
            pts = np.array([s_.point(q_, pre + "humerus", mm.body(pre + "humerus").points["gh"]),
                            s_.point(q_, pre + "humerus", mm.body(pre + "humerus").points["elbow"]),
                            s_.point(q_, pre + "radius", mm.body(pre + "radius").points["wrist"]),
                            s_.point(q_, pre + "hand", mm.body(pre + "hand").points["grip"])])
            a.plot(pts[:, i0], pts[:, i1], "s-", color=col, ms=4, label=lab_ + " (GH, elbow, wrist, grip)"
                   if j == 0 else None)
        inc = m.inceptor
        lever = np.array([inc.pivot, inc.grip_point])
        a.plot(lever[:, i0], lever[:, i1], "-", color="k", lw=3, label="collective" if j == 0 else None)
        a.set_aspect("equal")
        a.set_title(lab)
        a.set_xlabel("x m" if i0 == 0 else "y m")
        a.set_ylabel("z m")
        a.grid(True, alpha=0.3)
    fig.legend(loc="lower center", ncol=3, fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(FIG / "fullpilot_geometry.png", dpi=120)
    plt.close(fig)
    print(_numbers(r))


if __name__ == "__main__":
    figures()
