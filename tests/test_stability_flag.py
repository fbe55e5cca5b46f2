"""Statically unstable settings (equivalent stiffness K not positive definite): f and zeta are NaN
(not 0 Hz / inf), a ``stable`` flag is stored per setting, and impedance, plot and compare say so."""
from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.io.hdf5 import read_stage
from pilotsim.stages.linear import Impedance, stiffness_stable
from pilotsim.viz.plots import figure_for

# lever_antagonist with passive muscles, no hinge spring, a 20 kg lever and the "gravity" along -x
# (the lever points along +x: an inverted pendulum, gravity stiffness -m g L/2 = -70 N m/rad, more
# than the passive muscles' ~55 N m/rad): a synthetic test rig, not a cockpit
UNSTABLE = ["--set", "gravity_m_s2=[-20.0,0.0,0.0]", "--set", "inceptor.stiffness_n_m_rad=0",
            "--set", "inceptor.mass_kg=20", "--set", "muscle_activation={upper: 0.0, lower: 0.0}"]


def _imp(K, J=0.05, R=0.3):
    K, J, R = (np.atleast_2d(np.asarray(x, float)) for x in (K, J, R))
    return Impedance(["lever"] * len(K), J, K, R, J, K, R)


def test_natural_frequency_nan_when_k_not_positive():
    ok, bad = _imp(10.0), _imp(-5.0)
    assert ok.f_hz[0] == pytest.approx(math.sqrt(10 / 0.05) / (2 * math.pi))
    assert ok.zeta[0] == pytest.approx(0.3 / (2 * math.sqrt(10 * 0.05)))
    assert ok.stable and not bad.stable
    assert np.isnan(bad.f_hz[0]) and np.isnan(bad.zeta[0])
    # positive diagonal but indefinite: f, zeta defined per axis, the setting is not stable
    assert not stiffness_stable([[1.0, 2.0], [2.0, 1.0]]) and stiffness_stable([[2.0, 1.0], [1.0, 2.0]])


@pytest.fixture(scope="module")
def unstable_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("unst") / "r.h5"
    r = CliRunner().invoke(main, ["impedance", "lever_antagonist", *UNSTABLE, "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "1 of 1 settings are statically unstable" in r.output and "(K<=0)" in r.output  # table cell
    return out


def test_unstable_setting_stored_as_nan_with_flag(unstable_result):
    imp = read_stage(unstable_result, "impedance", with_units=True)
    assert np.asarray(imp["K_n_m_rad"].data).ravel()[0] < 0
    assert np.isnan(imp["f_hz"].data).all() and np.isnan(imp["zeta"].data).all()
    assert list(imp["stable"].data) == [0] and imp["stable"].dims == ("setting",)
    assert list(read_stage(unstable_result, "bdft_linear")["stable"]) == [0]


def test_plots_mark_unstable_settings(unstable_result):
    fig = figure_for(unstable_result, "impedance")
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("unstable" in t for t in texts), texts
    fig = figure_for(unstable_result, "bode")
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("UNSTABLE" in t for t in texts), texts


def test_compare_says_the_setting_is_unstable(unstable_result):
    r = CliRunner().invoke(main, ["compare", str(unstable_result), "--ref", "mayo-meso", "--lever-length", "0.35"])
    assert r.exit_code == 0, r.output
    assert "UNSTABLE setting" in r.output
    from pilotsim.orchestration.compare import default_compare_path, metric_rows

    m = read_stage(default_compare_path(unstable_result), "comparison")["metrics"]
    assert [r["stable"] for r in metric_rows(m)] == [0] and list(m["stable"]) == [0]


def test_stable_setting_has_flag_one_and_no_warning(tmp_path):
    out = tmp_path / "s.h5"
    r = CliRunner().invoke(main, ["impedance", "lever_antagonist", "--out", str(out)])
    assert r.exit_code == 0 and "unstable" not in r.output
    assert list(read_stage(out, "impedance")["stable"]) == [1]
    r = CliRunner().invoke(main, ["compare", str(out), "--ref", "mayo-meso"])
    assert r.exit_code == 0 and "UNSTABLE" not in r.output


def test_show_says_unstable(unstable_result):
    r = CliRunner().invoke(main, ["show", str(unstable_result)])
    assert r.exit_code == 0, r.output
    lines = r.output.splitlines()
    head = next(i for i, ln in enumerate(lines) if "f_hz [Hz]" in ln and "position_pct [%]" in ln)
    assert lines[head + 1].split()[-2:] == ["unstable", "-"] and "nan" not in lines[head + 1]
