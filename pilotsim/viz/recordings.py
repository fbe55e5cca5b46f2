"""Figures of recordings, EMG and tracking (the style of :mod:`pilotsim.viz.plots`: matplotlib
without pyplot, every line labelled, references (recorded data) dashed). Each function returns a
:class:`matplotlib.figure.Figure`; save it with :func:`pilotsim.viz.plots.save_figure`."""
from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure


def emg_envelopes_figure(t, envelopes: dict, title: str) -> Figure:
    """Normalised EMG envelopes {channel: (T,)} stacked on one time axis."""
    fig = Figure(figsize=(8, 0.5 + 0.45 * len(envelopes)), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    for k, e in enumerate(envelopes.values()):
        ax.plot(t, k + 0.9 * np.asarray(e), lw=1)
    ax.set_yticks(range(len(envelopes)), [n.split(".")[0] for n in envelopes])
    ax.set_xlabel("time [s]")
    ax.set_title(title, fontsize=9)
    ax.grid(True, axis="x", alpha=0.3)
    return fig


def spm_figure(curves, scores, result, *, two_tailed: bool = True) -> Figure:
    """Trial curves coloured by score and the SPM{t} with its threshold and clusters
    (``result``: :class:`pilotsim.stages.emg.SpmRegression`)."""
    Y, x = np.asarray(curves), np.asarray(scores)
    q = np.linspace(0, 100, Y.shape[1])
    fig = Figure(figsize=(7, 6), layout="constrained")
    ax = fig.subplots(2, 1, sharex=True)
    cmap = colormaps["viridis"]
    span = max(np.ptp(x), 1e-12)
    for y, s in zip(Y, x):
        ax[0].plot(q, y, color=cmap((s - x.min()) / span), lw=1)
    ax[0].set_ylabel("EMG envelope [1, trial peak]")
    ax[0].set_title("trials coloured by score (dark: low, light: high)", fontsize=9)
    ax[1].plot(q, result.z, "k", lw=1.5, label="SPM{t}")
    for z in ((result.zstar, -result.zstar) if two_tailed else (result.zstar,)):
        ax[1].axhline(z, color="C3", ls="--", lw=1, label=f"t* = {result.zstar:.2f}" if z > 0 else None)
    for c in result.clusters:
        ax[1].axvspan(c.start_pct, c.end_pct, color="C3", alpha=0.15)
    ax[1].set_xlabel("time [% of window]")
    ax[1].set_ylabel("SPM{t}")
    ax[1].legend(fontsize=8)
    for a in ax:
        a.grid(True, alpha=0.3)
    return fig


def emg_compare_figure(runs, title: str) -> Figure:
    """Per channel, the recorded EMG envelope (dashed) and each run's model activation, both
    normalised to their peak, or, for MVC-normalised envelopes, the activation as it is
    (``runs``: :class:`pilotsim.stages.emg.Tracking` per objective / TLAM variant)."""
    tr0 = runs[0]
    chans = list(tr0.agreement)
    mvc = getattr(tr0, "normalisation", "peak") == "mvc"
    fig = Figure(figsize=(8, 1.2 + 1.6 * len(chans)), layout="constrained")
    axes = fig.subplots(len(chans), 1, sharex=True, squeeze=False)
    for ax, ch in zip(axes[:, 0], chans):
        ax.plot(tr0.t, tr0.envelope[ch], "k--", lw=1.2, label="EMG envelope (recorded)")
        for k, tr in enumerate(runs):
            a = tr.activation[ch]
            peak = np.nanmax(a) if np.isfinite(a).any() else 0.0
            ax.plot(tr.t, a if mvc or not peak > 0 else a / peak, color=f"C{k}", lw=1.2,
                    label=f"model, {tr.objective}: r {tr.agreement[ch].r:.2f}")
        ax.set_ylabel(f"{ch}\n[1, {'MVC' if mvc else 'peak'}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=9)
    return fig


def marker_ik_figure(ik, title: str) -> Figure:
    """Joint angles and marker residuals over time of a marker-IK result
    (:class:`pilotsim.stages.markers` result with t, theta, angle_names, recorded, residual, rms_mm)."""
    th = np.degrees(ik.theta)
    fig = Figure(figsize=(8, 6), layout="constrained")
    a1, a2 = fig.subplots(2, 1, sharex=True)
    for k, n in enumerate(ik.angle_names):
        a1.plot(ik.t, th[:, k], lw=1.2, label=n)
    a1.set_ylabel("angle [deg]")
    a1.legend(fontsize=7, ncol=2)
    a1.grid(True, alpha=0.3)
    for k, r in enumerate(ik.recorded):
        a2.plot(ik.t, 1e3 * ik.residual[:, k], lw=1, label=f"{r} (RMS {ik.rms_mm[k]:.2f} mm)")
    a2.set_ylabel("marker residual [mm]")
    a2.set_xlabel("time [s]")
    a2.legend(fontsize=7)
    a2.grid(True, alpha=0.3)
    fig.suptitle(title, fontsize=9)
    return fig


def gain_schedule_figure(t, motion, motion_label: str, sched, activations: dict, title: str) -> Figure:
    """A gain schedule along a motion (:class:`pilotsim.stages.gain_schedule.ScheduledGain`): the
    motion, its tau(t) (or tau_dot), K(t), and activations {label: (T,)} (unscheduled dashed)."""
    fig = Figure(figsize=(8, 8), layout="constrained")
    ax = fig.subplots(4, 1, sharex=True)
    ax[0].plot(t, motion, "k", lw=1.5)
    ax[0].set_ylabel(motion_label)
    ax[1].plot(t, sched.value, "C0", lw=1.5)
    ax[1].set_ylabel("tau [s]" if sched.variable == "tau" else "tau_dot [1]")
    rest = sched.at_rest
    if rest.any():
        ax[1].plot(t[rest], np.zeros(rest.sum()), "x", color="0.5", label="undefined (rest gain)")
        ax[1].legend(fontsize=8)
    ax[2].plot(t, sched.gain, "C3", lw=1.5)
    ax[2].set_ylabel("K")
    ax[2].set_title(f"schedule source: {sched.source}", fontsize=8)
    for k, (lb, a) in enumerate(activations.items()):
        ax[3].plot(t, a, lw=1.2, ls="--" if "unscheduled" in lb else "-", color=f"C{k // 2}", label=lb)
    ax[3].set_ylabel("activation [1]")
    ax[3].set_xlabel("time [s]")
    ax[3].legend(fontsize=7, ncol=2)
    ax[0].set_title(title, fontsize=9)
    for a in ax:
        a.grid(True, alpha=0.3)
    return fig
