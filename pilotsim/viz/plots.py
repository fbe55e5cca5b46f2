"""pilotsim's one plotting module (matplotlib, no pyplot: safe headless, no global state).

One style for every figure:

* Bode plots: magnitude in dB re a stated unit (``|H| [dB re 1 rad/(m/s^2)]``), phase in deg
  unwrapped and shifted by whole turns so that it starts within (-180, 180] (:func:`phase_deg`);
  model curves solid, references dashed, estimates with markers, fits dashed, statically unstable
  settings dotted red and labelled UNSTABLE; one colour per curve across models and references
  (a reference never takes a model's colour); a legend on every figure with more than one curve;
* parameter plots: one curve per setting group with a legend, unstable settings marked;
* time histories and activations: every line labelled (run / axis / muscle), distinct colours.

Each ``plot_*`` function takes group dicts as returned by
``pilotsim.io.hdf5.read_stage(path, stage, with_units=True)`` and returns a
:class:`matplotlib.figure.Figure`; :func:`plot_result` reads the file and saves the figure;
:func:`bode_figure` draws curves given as arrays or ``control`` LTI objects.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pilotsim.errors import DataError

WHAT = ("bode", "time", "activation", "impedance")
_IMPEDANCE = (("J_kg_m2", "inertia J"), ("K_n_m_rad", "stiffness K"),
              ("R_n_m_s_rad", "damping R"), ("f_hz", "natural frequency"), ("zeta", "damping ratio"))


def _v(ds):
    return getattr(ds, "data", ds)


def _u(ds):
    return getattr(ds, "units", "")


def _need(group: dict, names, where: str):
    missing = [n for n in names if n not in group]
    if missing:
        raise DataError(f"{where}: missing dataset(s) {', '.join(missing)} "
                        f"(present: {', '.join(k for k in group if k != '_attrs')})")


def _bode_axes(fig):
    ax_m = fig.add_subplot(2, 1, 1)
    ax_p = fig.add_subplot(2, 1, 2, sharex=ax_m)
    ax_m.set_xscale("log")
    ax_p.set_xlabel("frequency [Hz]")
    ax_p.set_ylabel("phase [deg]")
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    return ax_m, ax_p


def phase_deg(H) -> np.ndarray:
    """Phase [deg] of a frequency response along its frequency axis: unwrapped, then shifted by a
    whole number of turns so that its first value lies in (-180, 180] (no -500 deg curves)."""
    ph = np.rad2deg(np.unwrap(np.angle(np.asarray(H, dtype=complex)), axis=-1))
    if ph.size:
        first = ph[..., :1]
        ph = ph - 360.0 * np.ceil((first - 180.0) / 360.0)
    return ph


#: line style per kind of curve (colour is assigned per curve, see :class:`_Colours`)
CURVE_STYLE = {
    "model": {"linestyle": "-", "linewidth": 1.5},
    "reference": {"linestyle": "--", "linewidth": 1.3},
    "fit": {"linestyle": "--", "linewidth": 1.3},
    "estimate": {"linestyle": "-", "linewidth": 0.8, "marker": "o", "markersize": 3},
    "points": {"linestyle": "none", "marker": "o", "markersize": 5},
    "unstable": {"linestyle": ":", "linewidth": 1.5, "color": "red"},
}


class _Colours:
    """One colour per curve of a figure (tab10, then tab20b/tab20c), models and references alike."""

    def __init__(self):
        import matplotlib

        self._c = [matplotlib.colormaps["tab10"](i) for i in range(10)] + \
            [matplotlib.colormaps[m](i) for m in ("tab20b", "tab20c") for i in range(0, 20, 2)]
        self.i = 0

    def next(self):
        c = self._c[self.i % len(self._c)]
        self.i += 1
        return c


def _plot_frf(ax_m, ax_p, f, H, label, *, kind="model", colours=None, **kw):
    """One curve on the magnitude (dB) and phase axes in the style of ``kind``."""
    H = np.asarray(H)
    style = dict(CURVE_STYLE[kind])
    if "color" not in style and "color" not in kw and colours is not None:
        style["color"] = colours.next()
    style.update(kw)
    line, = ax_m.plot(f, 20 * np.log10(np.maximum(np.abs(H), 1e-300)), label=label, **style)
    style["color"] = line.get_color()
    ax_p.plot(f, phase_deg(H), **style)
    return line


def magnitude_label(units: str, what: str = "|H|") -> str:
    return f"{what} [dB re 1 {units}]" if units and units != "dB" else f"{what} [dB]"


def bode_figure(freq_hz, curves: dict, path=None, units: str = "rad/(m/s^2)", *, title: str | None = None,
                references=(), unstable=(), points: dict | None = None):
    """Bode plot of ``curves`` (label -> complex array on ``freq_hz``, ``(freq_hz, H)`` or a
    ``control`` LTI) in the pilotsim style. ``references``: labels drawn dashed; ``unstable``:
    labels drawn dotted red and marked UNSTABLE; ``points``: label -> (f, H) markers (e.g. direct
    runs). ``units``: the unit of H ('dB' is accepted for a unitless label). With ``path`` the PNG
    and SVG are written next to each other and their paths returned, else the Figure."""
    import control as ct

    f0 = np.asarray(freq_hz, dtype=float)
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax_m, ax_p = _bode_axes(fig)
    colours = _Colours()
    refs, bad = set(map(str, references)), set(map(str, unstable))
    for label, value in curves.items():
        if isinstance(value, ct.LTI):
            f, H = f0, np.asarray(value(2j * np.pi * f0), dtype=complex).reshape(-1)
        elif isinstance(value, tuple):
            f, H = (np.asarray(v) for v in value)
        else:
            f, H = f0, np.asarray(value, dtype=complex)
        if f.shape != H.shape:
            raise DataError(f"bode_figure: curve '{label}': {H.shape} values for {f.shape} frequencies")
        lab = str(label)
        if lab in bad:
            _plot_frf(ax_m, ax_p, f, H, f"{lab} (UNSTABLE: not a steady-state response)", kind="unstable")
        elif lab in refs:
            _plot_frf(ax_m, ax_p, f, H, f"ref: {lab}", kind="reference", colours=colours)
        else:
            _plot_frf(ax_m, ax_p, f, H, lab, colours=colours)
    for label, (fp, Hp) in (points or {}).items():
        _plot_frf(ax_m, ax_p, np.asarray(fp), np.asarray(Hp), str(label), kind="points", colours=colours)
    ax_m.set_ylabel(magnitude_label("" if units == "dB" else units))
    ax_m.legend(fontsize=7, loc="best")
    if title:
        ax_m.set_title(title, fontsize=9)
    if path is None:
        return fig
    return tuple(save_figure(fig, Path(path).with_suffix(".png"), both=True))


def _references(comparison: dict | None):
    """(label, f_hz, H) of the complex references in a 'comparison' group."""
    out = []
    if not comparison or "references" not in comparison:
        return out
    refs = comparison["references"]

    def complex_items(group):
        return [(k, v) for k, v in group.items()
                if k != "_attrs" and not isinstance(v, dict) and np.iscomplexobj(_v(v))]

    f_common = refs.get("frequency_hz", comparison.get("frequency_hz"))
    for name, item in refs.items():
        if name == "_attrs":
            continue
        if isinstance(item, dict):
            if "frequency_hz" not in item:
                continue
            for k, H in complex_items(item):
                label = name if len(complex_items(item)) == 1 else f"{name}/{k}"
                out.append((label, np.asarray(_v(item["frequency_hz"])), _v(H)))
        elif np.iscomplexobj(_v(item)) and f_common is not None:
            out.append((name, np.asarray(_v(f_common)), _v(item)))
    return out


def plot_bode(bdft: dict, comparison: dict | None = None, *, output: str = "lever_rotation",
              title: str = "") -> Figure:
    """Bode plot of ``bdft_linear/<output>`` (n_settings, n_freq) with its ``labels``, overlaid
    with the references of ``comparison/references`` when given."""
    _need(bdft, ["frequency_hz", output], "group 'bdft_linear'")
    f = np.asarray(_v(bdft["frequency_hz"]))
    H = np.atleast_2d(np.asarray(_v(bdft[output])))
    if H.shape[-1] != len(f):
        raise DataError(f"group 'bdft_linear': {output} has shape {H.shape}, expected "
                        f"(n_settings, {len(f)}) like frequency_hz")
    labels = list(_v(bdft["labels"])) if "labels" in bdft else []
    labels = labels if len(labels) == len(H) else [f"{output}[{i}]" for i in range(len(H))]
    from pilotsim.stages.impedance import stable_flags

    stable = stable_flags(bdft)
    stable = np.ones(len(H), bool) if stable is None or len(stable) != len(H) else stable
    fig = Figure(figsize=(7, 6), layout="constrained")
    ax_m, ax_p = _bode_axes(fig)
    colours = _Colours()
    for h, lab, ok in zip(H, labels, stable):
        if ok:
            _plot_frf(ax_m, ax_p, f, h, lab, colours=colours)
        else:
            _plot_frf(ax_m, ax_p, f, h, f"{lab} (UNSTABLE: not a steady-state response)", kind="unstable")
    for lab, fr, Hr in _references(comparison):
        for h in np.atleast_2d(Hr):
            _plot_frf(ax_m, ax_p, fr, h, f"ref: {lab}", kind="reference", colours=colours)
    ax_m.set_ylabel(magnitude_label(_u(bdft[output]), f"|{output}|"))
    ax_m.legend(fontsize=7, loc="best")
    ax_m.set_title(title or f"BDFT {output}", fontsize=9)
    return fig


def _scale_labels(group: dict, name: str, n: int) -> list[str] | None:
    """Text labels of the ``n`` values of the axis scale ``name`` of a group (names as they are,
    numbers with their unit), or None."""
    if not name or name not in group:
        return None
    v = _v(group[name])
    if isinstance(v, list):
        return [str(x) for x in v] if len(v) == n else None
    a = np.atleast_1d(np.asarray(v))
    if a.ndim != 1 or len(a) != n:
        return None
    u = _u(group[name])
    return [f"{x:g} {u}".strip() if u and u != "1" else f"{name} {x:g}" for x in a]


def _time_series(group: dict, t_name: str):
    """(name, units, (n_t, m) array, m column labels) of group datasets with a time axis; the
    columns are every combination of the other axes, labelled by their scales (run frequency,
    inceptor axis, muscle ...), else by index."""
    n_t = len(np.asarray(_v(group[t_name])))
    out = []
    for k, ds in group.items():
        if k in ("_attrs", t_name) or isinstance(ds, dict) or isinstance(_v(ds), (list, str)):
            continue
        a = np.asarray(_v(ds))
        if a.ndim == 0 or a.dtype.kind not in "biuf":
            continue
        dims = tuple(getattr(ds, "dims", ()))
        axis = dims.index(t_name) if t_name in dims else (
            [i for i, s in enumerate(a.shape) if s == n_t] or [None])[-1]
        if axis is None or a.shape[axis] != n_t:
            continue
        other = [i for i in range(a.ndim) if i != axis]
        names = [(dims[i] if i < len(dims) else "") for i in other]
        labels = [(_scale_labels(group, nm, a.shape[i]) or [f"[{j}]" for j in range(a.shape[i])])
                  for nm, i in zip(names, other)]
        a = np.moveaxis(a, axis, 0).reshape(n_t, -1)
        cols = [", ".join(labels[m][j] for m, j in enumerate(idx)) for idx in np.ndindex(*[len(x) for x in labels])] \
            if labels else [k]
        out.append((k, _u(ds), a, cols))
    return out


def plot_time(group: dict, *, stage: str = "sweep", max_panels: int = 6,
              max_lines: int = 16) -> Figure:
    """Time histories of the datasets of ``group`` that have a ``time_s`` axis, every line
    labelled (legend); at most ``max_lines`` lines per panel, the panel title says how many."""
    _need(group, ["time_s"], f"group '{stage}'")
    t = np.asarray(_v(group["time_s"]))
    series = _time_series(group, "time_s")[:max_panels]
    if not series:
        raise DataError(f"group '{stage}': no dataset has an axis of the length of time_s "
                        f"({len(t)})")
    fig = Figure(figsize=(9, 2.1 * len(series) + 0.8), layout="constrained")
    axes = fig.subplots(len(series), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (name, units, a, labels) in zip(axes, series):
        colours = _Colours()
        n = min(a.shape[1], max_lines)
        for j in range(n):
            ax.plot(t, a[:, j], linewidth=0.9, color=colours.next(), label=labels[j])
        ax.set_ylabel(f"{name}\n[{units}]", fontsize=8)
        ax.grid(True, alpha=0.3)
        if a.shape[1] > n:
            ax.set_title(f"first {n} of {a.shape[1]} lines", fontsize=7, loc="right")
        ax.legend(fontsize=6, ncol=1 if n <= 4 else 2, loc="center left", bbox_to_anchor=(1.01, 0.5))
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(f"/{stage}", loc="left")
    return fig


def plot_activation(group: dict) -> Figure:
    """Muscle activations ``a`` (n_steps, n_muscles) over ``path_param`` / ``position_pct``
    (or ``time_s``, or the step index); one colour per muscle (up to 30, then line styles)."""
    _need(group, ["a"], "group 'activation'")
    a = np.atleast_2d(np.asarray(_v(group["a"])))
    names = list(_v(group["muscle"])) if "muscle" in group else [f"m{i}" for i in range(a.shape[1])]
    x_name = next((k for k in ("path_param", "position_pct", "time_s") if k in group), None)
    x = np.asarray(_v(group[x_name])) if x_name else np.arange(len(a))
    if len(x) != len(a):
        raise DataError(f"group 'activation': {x_name} has {len(x)} values but a has {len(a)} rows")
    fig = Figure(figsize=(9, 5.5), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    colours = _Colours()
    n_col = len(colours._c)
    for j in range(a.shape[1]):
        ax.plot(x, a[:, j], color=colours.next(), linestyle=("-", "--", ":")[(j // n_col) % 3],
                marker="o" if len(x) < 8 else None, markersize=3,
                label=names[j] if j < len(names) else f"m{j}")
    ax.set_xlabel(f"{x_name} [{_u(group[x_name])}]" if x_name else "step")
    ax.set_ylabel(f"activation [{_u(group['a']) or '1'}]")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=1 if a.shape[1] <= 20 else 2, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.set_title("muscle activations")
    return fig


def _setting_series(group: dict, n: int):
    """Settings grouped into curves over the position: one curve per (Kp, Kd, TLAM) combination,
    labelled with the values that vary (``[(label, indices sorted by position)]``)."""
    keys = [(k, lab) for k, lab in (("kp", "Kp"), ("kd", "Kd"), ("tlam_level", "TLAM")) if k in group]
    vals = {k: np.atleast_1d(np.asarray(_v(group[k]), float)) for k, _ in keys}
    keys = [(k, lab) for k, lab in keys if len(vals[k]) == n and len(np.unique(vals[k])) > 1]
    pos = np.atleast_1d(np.asarray(_v(group["position_pct"]), float)) if "position_pct" in group else np.arange(n)
    combos: dict = {}
    for i in range(n):
        combos.setdefault(tuple(vals[k][i] for k, _ in keys), []).append(i)
    out = []
    for combo, idx in combos.items():
        label = ", ".join(f"{lab}={v:g}" for (_, lab), v in zip(keys, combo)) or "model"
        out.append((label, sorted(idx, key=lambda i: pos[i])))
    return out


def plot_impedance(group: dict) -> Figure:
    """Impedance parameters (J, K, R, f, zeta) over the inceptor ``position_pct``: one curve per
    gain setting (legend), statically unstable settings (``stable`` = 0: no f, zeta) marked."""
    from pilotsim.stages.impedance import stable_flags

    present = [(k, lab) for k, lab in _IMPEDANCE if k in group]
    if not present:
        raise DataError(f"group 'impedance': none of {', '.join(k for k, _ in _IMPEDANCE)} "
                        f"present (present: {', '.join(k for k in group if k != '_attrs')})")
    x_name = "position_pct" if "position_pct" in group else None
    n = len(np.atleast_1d(np.asarray(_v(group[present[0][0]]))))
    stable = stable_flags(group)
    stable = np.ones(n, bool) if stable is None or len(stable) != n else stable
    series = _setting_series(group, n)
    x_all = np.asarray(_v(group[x_name]), float) if x_name else np.arange(n)
    fig = Figure(figsize=(7, 1.7 * len(present) + 1.0), layout="constrained")
    axes = fig.subplots(len(present), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (k, lab) in zip(axes, present):
        y = np.atleast_1d(np.asarray(_v(group[k]), float))
        y = y.reshape(len(y), -1)[:, :1] if y.ndim > 1 else y[:, None]   # first inceptor axis (diagonal)
        for j, (label, idx) in enumerate(series):
            ax.plot(x_all[idx], y[idx, 0], marker="o", color=f"C{j % 10}", label=label)
        bad = np.nonzero(~stable)[0]
        if bad.size:
            lo, hi = ax.get_ylim()
            ax.plot(x_all[bad], np.full(bad.size, lo), linestyle="none", marker="x", color="red",
                    markersize=8, clip_on=False,
                    label="unstable setting (K <= 0): no f, zeta" if k == present[0][0] else None)
        ax.set_ylabel(f"{lab}\n[{_u(group[k])}]", fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    axes[-1].set_xlabel(f"inceptor position [{_u(group[x_name])}]" if x_name else "setting")
    axes[0].set_title("pilot impedance at the grip (first inceptor axis)")
    return fig


def plot_identification(ident) -> Figure:
    """H1 estimate (markers) and its second-order fit (dashed) as a Bode plot per seat acceleration,
    with the coherence in a third panel (:class:`pilotsim.stages.identify.Identification`)."""
    from pilotsim.stages.identify import BASIS_POWER

    f, H, coh = ident.frf.freq_hz, ident.frf.H, ident.frf.coherence
    fitted = ident.fit.freqresp(f) / (2j * np.pi * f) ** BASIS_POWER[ident.basis]
    fig = Figure(figsize=(7, 7.5), layout="constrained")
    ax_m = fig.add_subplot(3, 1, 1)
    ax_p = fig.add_subplot(3, 1, 2, sharex=ax_m)
    ax_c = fig.add_subplot(3, 1, 3, sharex=ax_m)
    ax_m.set_xscale("log")
    colours = _Colours()
    _plot_frf(ax_m, ax_p, f, H, "H1 estimate", kind="estimate", colours=colours)
    _plot_frf(ax_m, ax_p, f, fitted, f"second-order fit (f_n {ident.fit.f_n_hz:.2f} Hz, "
              f"zeta {ident.fit.zeta:.3f})", kind="fit", colours=colours)
    ax_c.plot(f, coh, marker="o", markersize=3, linewidth=0.8, label="coherence")
    ax_c.set_ylim(0, 1.05)
    ax_c.set_ylabel("coherence [1]")
    ax_c.set_xlabel("frequency [Hz]")
    ax_m.set_ylabel(magnitude_label("output/input"))
    ax_p.set_ylabel("phase [deg]")
    for ax in (ax_m, ax_p, ax_c):
        ax.grid(True, which="both", alpha=0.3)
    ax_m.legend(fontsize=7, loc="best")
    ax_c.legend(fontsize=7, loc="lower left")
    ax_m.set_title(f"{ident.output_key} / {ident.input_key}", fontsize=9)
    return fig


def save_figure(fig: Figure, out, *, both: bool = False, dpi: int = 120) -> list[Path]:
    """Save ``fig`` to ``out`` (.png, .svg or .pdf); ``both``: PNG and SVG next to each other."""
    out = Path(out)
    if out.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise DataError(f"{out}: expected a .png, .svg or .pdf file name")
    out.parent.mkdir(parents=True, exist_ok=True)
    paths = [out.with_suffix(".png"), out.with_suffix(".svg")] if both else [out]
    for p in paths:
        fig.savefig(p, dpi=dpi)
    return paths


def _read(result, stage, *, optional=False):
    from pilotsim.io.hdf5 import list_stages, read_stage

    if stage not in list_stages(result):
        if optional:
            return None
        raise DataError(f"{result}: no group '/{stage}' (stages present: "
                        f"{', '.join(list_stages(result)) or 'none'})")
    return read_stage(result, stage, with_units=True)


def figure_for(result, what: str, *, stage: str | None = None) -> Figure:
    """The figure ``what`` (one of :data:`WHAT`) of the result file ``result``."""
    from pilotsim.io.hdf5 import list_stages

    if what == "bode":
        return plot_bode(_read(result, stage or "bdft_linear"),
                         _read(result, "comparison", optional=True))
    if what == "time":
        if stage is None:
            stages = list_stages(result)
            cand = (["sweep"] if "sweep" in stages else []) + stages
            from pilotsim.io.hdf5 import read_stage

            stage = next((s for s in cand if "time_s" in read_stage(result, s)), None)
            if stage is None:
                raise DataError(f"{result}: no group '/sweep' and no group with a dataset "
                                f"'time_s' (stages present: {', '.join(stages) or 'none'})")
        return plot_time(_read(result, stage), stage=stage)
    if what == "activation":
        return plot_activation(_read(result, stage or "activation"))
    if what == "impedance":
        return plot_impedance(_read(result, stage or "impedance"))
    raise ValueError(f"what must be one of {WHAT}, got {what!r}")


def plot_result(result, what: str, out, *, stage: str | None = None, dpi: int = 120) -> Path:
    """Save the figure ``what`` of ``result`` to ``out`` (format from the suffix: png, svg, pdf)."""
    out = Path(out)
    if out.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise ValueError(f"{out}: expected a .png, .svg or .pdf file name")
    fig = figure_for(result, what, stage=stage)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    return out
