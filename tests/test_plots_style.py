"""One plotting module, one style (issue 16 point 6): every ``plot --what`` renders with axis
labels and a legend; Bode plots in dB re a stated unit with references dashed in colours of their
own and the phase starting within (-180, 180]; one impedance curve per gain setting; every time
history and muscle labelled with distinct colours."""
from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib.colors import to_rgba

from pilotsim.cli import main
from pilotsim.io.hdf5 import Dataset, write_stages
from pilotsim.viz.plots import WHAT, bode_figure, figure_for, phase_deg

MUSCLES = [f"muscle{i:02d}" for i in range(24)]


def _second_order(f, fn, zeta, gain, delay_s=0.0):
    s = 2j * np.pi * f
    wn = 2 * np.pi * fn
    return gain * wn**2 / (s**2 + 2 * zeta * wn * s + wn**2) * np.exp(-s * delay_s)


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    f = np.logspace(-1, 1, 60)
    t = np.arange(0, 2, 0.01)
    runs = np.array([1.0, 2.0, 4.0])
    pos = np.array([10.0, 10.0, 50.0, 50.0, 90.0, 90.0])
    kp = np.array([0.0, 0.8] * 3)
    K = np.array([5.0, 40.0, -2.0, 35.0, 4.0, 30.0])  # one unstable intrinsic setting
    # a response with a long delay: its unwrapped phase runs far below -180 deg
    H = np.array([_second_order(f, fn, 0.3, 0.01, delay_s=0.15) for fn in (2.0, 2.5)])
    stages = {
        "impedance": ({"setting": Dataset(np.arange(6), "1"), "position_pct": Dataset(pos, "%", ("setting",)),
                       "kp": Dataset(kp, "1", ("setting",)), "kd": Dataset(np.zeros(6), "1", ("setting",)),
                       "K_n_m_rad": Dataset(K, "N*m/rad", ("setting",)),
                       "f_hz": Dataset(np.where(K > 0, np.sqrt(np.abs(K) / 0.1) / 6.28, np.nan), "Hz", ("setting",)),
                       "stable": Dataset((K > 0).astype(np.int8), "1", ("setting",))}, None),
        "bdft_linear": ({"frequency_hz": Dataset(f, "Hz"),
                         "lever_rotation": Dataset(H, "rad/(m/s^2)", ("", "frequency_hz")),
                         "labels": ["relaxed", "stiff"]}, None),
        "comparison": ({"references": {
            "mayo1989": {"frequency_hz": Dataset(f, "Hz"),
                         "H": Dataset(_second_order(f, 3.0, 0.4, 0.012), "rad/(m/s^2)")}}}, None),
        "sweep": ({"time_s": Dataset(t, "s"), "frequency_hz": Dataset(runs, "Hz"), "inceptor_axis": ["lever"],
                   "lever_angle_rad": Dataset(np.sin(2 * np.pi * runs[:, None, None] * t[None, :, None]), "rad",
                                              ("frequency_hz", "time_s", "inceptor_axis"))}, None),
        "activation": ({"position_pct": Dataset(np.linspace(0, 100, 11), "%"), "muscle": MUSCLES,
                        "a": Dataset(np.random.default_rng(1).random((11, 24)), "1", ("position_pct", "muscle"))},
                       None),
    }
    p = tmp_path_factory.mktemp("style") / "r.h5"
    write_stages(p, stages, case_text="name: synthetic\n", command_line=["pytest"])
    return p


def _legend(ax):
    leg = ax.get_legend()
    assert leg is not None
    return [t.get_text() for t in leg.get_texts()]


@pytest.mark.parametrize("what", WHAT)
def test_every_what_renders_with_labels_and_legend(result, tmp_path, what):
    out = tmp_path / f"{what}.png"
    r = CliRunner().invoke(main, ["plot", str(result), "--what", what, "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert out.stat().st_size > 1000
    fig = figure_for(result, what)
    for ax in fig.axes:
        assert ax.get_ylabel()
    assert fig.axes[-1].get_xlabel()
    assert _legend(fig.axes[0])


def test_bode_style(result):
    fig = figure_for(result, "bode")
    ax_m, ax_p = fig.axes[:2]
    assert ax_m.get_ylabel() == "|lever_rotation| [dB re 1 rad/(m/s^2)]"
    lines = {ln.get_label(): ln for ln in ax_m.get_lines()}
    assert lines["ref: mayo1989"].get_linestyle() == "--"
    assert lines["relaxed"].get_linestyle() == "-" and lines["stiff"].get_linestyle() == "-"
    colours = [to_rgba(ln.get_color()) for ln in lines.values()]
    assert len(set(colours)) == len(colours)  # the reference does not share a model's colour
    for ln in ax_p.get_lines():
        assert -180 < ln.get_ydata()[0] <= 180


def test_phase_convention():
    f = np.linspace(0.1, 10, 200)
    H = np.exp(-2j * np.pi * f * 0.3) * -1  # starts at 180 deg, falls by 1080 deg
    ph = phase_deg(H)
    assert -180 < ph[0] <= 180 and np.all(np.diff(ph) < 0)
    assert ph[-1] == pytest.approx(ph[0] - 360 * 0.3 * (f[-1] - f[0]), abs=1e-6)


def test_impedance_one_curve_per_gain_and_unstable_marked(result):
    fig = figure_for(result, "impedance")
    texts = _legend(fig.axes[0])
    assert "Kp=0" in texts and "Kp=0.8" in texts
    assert any("unstable" in t for t in texts)
    curve = next(ln for ln in fig.axes[0].get_lines() if ln.get_label() == "Kp=0.8")
    assert list(curve.get_xdata()) == [10.0, 50.0, 90.0]  # no sawtooth through all settings


def test_time_and_activation_lines_labelled(result):
    fig = figure_for(result, "time")
    assert _legend(fig.axes[0]) == ["1 Hz, lever", "2 Hz, lever", "4 Hz, lever"]
    fig = figure_for(result, "activation")
    lines = fig.axes[0].get_lines()
    assert [ln.get_label() for ln in lines] == MUSCLES
    assert len({to_rgba(ln.get_color()) for ln in lines}) == 24


def test_bode_figure_of_lti_and_arrays(tmp_path):
    import control as ct

    f = np.logspace(0, 1, 20)
    png, svg = bode_figure(f, {"model": _second_order(f, 3.0, 0.3, 1.0), "ref": ct.tf([1.0], [1.0, 1.0])},
                           tmp_path / "b.png", references=["ref"], unstable=[])
    assert png.is_file() and svg.is_file()
