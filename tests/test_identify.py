"""Identification stage: harmonic fit, multisine, H1 estimate, second-order fit, files, CLI."""
import math

import control as ct
import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.errors import DataError
from pilotsim.stages.identify import (
    design_multisine,
    fit_second_order,
    h1_estimate,
    harmonic_fit,
    identify_file,
    transient_check,
)

# Mayo 1989 second body type (docs/methods.md 7): (5.19 s + 452.3)/(s^2 + 13.7 s + 452.3)
B1, B0, A1, A0 = 5.19, 452.3, 13.7, 452.3
FN_TRUE = math.sqrt(A0) / (2 * math.pi)  # 3.385 Hz
ZETA_TRUE = A1 / (2 * math.sqrt(A0))  # 0.322
DT = 0.005
PERIOD = 40.0


@pytest.fixture(scope="module")
def run():
    """Multisine (1-7.5 Hz, RMS 1 m/s^2) through the known system; first period discarded."""
    t, u, freqs = design_multisine((1.0, 7.5), 1.0, duration_s=PERIOD, dt_s=DT, seed=3)
    reps = 4
    T = np.arange(reps * t.size) * DT
    U = np.tile(u, reps)
    y = ct.forced_response(ct.tf([B1, B0], [1.0, A1, A0]), T, U).outputs
    keep = T >= PERIOD
    return T[keep] - PERIOD, U[keep], np.asarray(y)[keep]


# ----------------------------------------------------------------------------- harmonic fit
def test_harmonic_fit_recovers_sine_exactly():
    t = np.arange(0, 10, 0.001)
    f, A, phi, c = 2.5, 1.7, 0.8, 0.3
    y = c + A * np.sin(2 * np.pi * f * t + phi)
    y[t < 2] += 5 * np.exp(-t[t < 2])  # a "transient" excluded by t_start
    fit = harmonic_fit(t, y, f, t_start=2.0)
    assert fit.amplitude == pytest.approx(A, rel=1e-10)
    assert fit.phase_rad == pytest.approx(phi, abs=1e-10)
    assert fit.offset == pytest.approx(c, abs=1e-10)
    assert fit.residual_rms < 1e-10


def test_transient_check_detects_decay():
    t = np.arange(0, 20, 0.002)
    f = 2.0
    y = (1 + 2 * np.exp(-t / 1.5)) * np.sin(2 * np.pi * f * t)
    early = transient_check(t, y, f, t_start=0.0)
    late = transient_check(t, y, f, t_start=12.0)
    assert not early.settled and early.rel_amplitude_change > 0.1
    assert late.settled and late.rel_amplitude_change < 0.02 and abs(late.phase_change_rad) < 1e-3  # e^-8 residual decay


def test_harmonic_fit_window_too_short():
    t = np.arange(0, 1, 0.01)
    with pytest.raises(DataError, match="one period"):
        harmonic_fit(t, np.sin(t), 0.5, t_start=0.0)


# ----------------------------------------------------------------------------- multisine
def test_multisine_properties():
    t, u, freqs = design_multisine((1.0, 7.5), 1.5, duration_s=20.0, dt_s=0.01, seed=7)
    assert t.size == 2000 and t[1] - t[0] == pytest.approx(0.01)
    assert np.sqrt(np.mean(u**2)) == pytest.approx(1.5, rel=1e-12)
    assert freqs.min() >= 1.0 and freqs.max() <= 7.5
    np.testing.assert_allclose(np.diff(freqs), 1 / 20.0)
    spec = np.abs(np.fft.rfft(u))
    fgrid = np.fft.rfftfreq(t.size, 0.01)
    excited = np.isin(np.round(fgrid, 9), np.round(freqs, 9))
    assert excited.sum() == freqs.size
    assert spec[~excited].max() < 1e-9 * spec[excited].max()  # periodic: no leakage
    np.testing.assert_allclose(spec[excited], spec[excited][0], rtol=1e-9)  # flat amplitude
    _, u2, _ = design_multisine((1.0, 7.5), 1.5, duration_s=20.0, dt_s=0.01, seed=7)
    _, u3, _ = design_multisine((1.0, 7.5), 1.5, duration_s=20.0, dt_s=0.01, seed=8)
    np.testing.assert_array_equal(u, u2)
    assert not np.allclose(u, u3)


def test_multisine_coarser_grid_and_bad_grid():
    _, _, freqs = design_multisine((1.0, 7.5), duration_s=20.0, dt_s=0.01, seed=0, df_hz=0.25)
    np.testing.assert_allclose(np.diff(freqs), 0.25)
    with pytest.raises(DataError, match="periodic"):
        design_multisine((1.0, 7.5), duration_s=20.0, dt_s=0.01, seed=0, df_hz=0.33)
    with pytest.raises(DataError, match="Nyquist"):
        design_multisine((1.0, 70.0), duration_s=20.0, dt_s=0.01, seed=0)


# ----------------------------------------------------------------------------- H1 + fit
def test_h1_and_fit_recover_known_system(run):
    t, u, y = run
    frf = h1_estimate(t, u, y, band=(1.0, 7.5))
    assert frf.freq_hz.min() >= 1.0 and frf.freq_hz.max() <= 7.5
    assert frf.mean_coherence() > 0.99
    fit = fit_second_order(frf.freq_hz, frf.H)
    assert fit.f_n_hz == pytest.approx(FN_TRUE, rel=0.02)
    assert fit.zeta == pytest.approx(ZETA_TRUE, rel=0.02)
    assert fit.rms_db_error < 0.1


def test_h1_with_output_noise(run):
    t, u, y = run
    rng = np.random.default_rng(11)
    yn = y + 0.3 * np.std(y) * rng.standard_normal(y.size)
    frf = h1_estimate(t, u, yn, band=(1.0, 7.5))
    assert frf.mean_coherence() < 0.99
    fit = fit_second_order(frf.freq_hz, frf.H, weights=frf.coherence)
    assert fit.f_n_hz == pytest.approx(FN_TRUE, rel=0.05)
    assert fit.zeta == pytest.approx(ZETA_TRUE, rel=0.05)


def test_h1_rejects_nonuniform_time(run):
    t, u, y = run
    t2 = t.copy()
    t2[100:] += 0.001
    with pytest.raises(DataError, match="uniformly sampled"):
        h1_estimate(t2, u, y)


def test_fit_second_order_exact_and_with_known_factor():
    f = np.linspace(0.5, 10, 80)
    s = 2j * np.pi * f
    G = (B1 * s + B0) / (s**2 + A1 * s + A0)
    fit = fit_second_order(f, G)
    np.testing.assert_allclose([fit.b1, fit.b0, fit.a1, fit.a0], [B1, B0, A1, A0], rtol=1e-8)
    assert fit.rms_db_error < 1e-8
    K = ct.tf([1.0], [1.0, 2.0, 0.0])  # a known 1/(s (s + 2)) factor
    fit_k = fit_second_order(f, G * K(s), known=K)
    np.testing.assert_allclose([fit_k.b1, fit_k.b0, fit_k.a1, fit_k.a0], [B1, B0, A1, A0], rtol=1e-8)
    fit_band = fit_second_order(f, G, band=(1.0, 7.5))
    assert fit_band.f_n_hz == pytest.approx(FN_TRUE, rel=1e-8)


# ----------------------------------------------------------------------------- files
def _write_csv(path, t, u, y):
    with open(path, "w") as fh:
        fh.write("time,platform_acceleration,lever_rotation\n")
        for row in zip(t, u, y):
            fh.write(",".join(f"{v:.12g}" for v in row) + "\n")


def test_identify_file_csv_and_hdf5(run, tmp_path):
    t, u, y = run
    csv_path = tmp_path / "run.csv"
    _write_csv(csv_path, t, u, y)
    res = identify_file(csv_path)
    assert res.fit.f_n_hz == pytest.approx(FN_TRUE, rel=0.02)
    h5_path = tmp_path / "run.h5"
    with h5py.File(h5_path, "w") as fh:
        g = fh.create_group("sweep")
        g["t"], g["a"], g["theta"] = t, u, y
    res2 = identify_file(h5_path, time_key="t", input_key="a", output_key="theta", group="sweep")
    assert res2.fit.zeta == pytest.approx(ZETA_TRUE, rel=0.02)
    with pytest.raises(DataError) as exc:
        identify_file(h5_path, time_key="t", input_key="acc", output_key="theta", group="sweep")
    assert "acc" in str(exc.value) and str(h5_path) in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(DataError, match="column 'acc' not found"):
        identify_file(csv_path, input_key="acc")


def test_identify_file_bad_files(tmp_path):
    with pytest.raises(DataError, match="not found"):
        identify_file(tmp_path / "missing.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("time,platform_acceleration,lever_rotation\n0,1,x\n0.1,2,3\n")
    with pytest.raises(DataError, match="non-numeric"):
        identify_file(bad)
    noth5 = tmp_path / "x.h5"
    noth5.write_text("not hdf5")
    with pytest.raises(DataError, match="HDF5"):
        identify_file(noth5)


# ----------------------------------------------------------------------------- CLI
def test_cli_identify(run, tmp_path):
    t, u, y = run
    csv_path = tmp_path / "run.csv"
    _write_csv(csv_path, t, u, y)
    out, plot = tmp_path / "res.h5", tmp_path / "bode.png"
    res = CliRunner().invoke(main, ["identify", str(csv_path), "--band", "1:7.5", "--out", str(out),
                                    "--plot", str(plot)])
    assert res.exit_code == 0, res.output
    line = next(ln for ln in res.output.splitlines() if ln.startswith("f_n ="))
    assert float(line.split("=")[1].split()[0]) == pytest.approx(FN_TRUE, rel=0.02)
    assert "zeta =" in res.output and "mean coherence =" in res.output
    with h5py.File(out, "r") as fh:
        assert fh["identification"].attrs["zeta"] == pytest.approx(ZETA_TRUE, rel=0.02)
        assert fh["identification/coherence"].shape == fh["identification/frequency_hz"].shape
    assert plot.stat().st_size > 0 and plot.with_suffix(".svg").stat().st_size > 0


@pytest.mark.parametrize("args", [["nope.csv"], ["DATA", "--output-key", "stick"]])
def test_cli_identify_errors_exit_2_one_line(run, tmp_path, args):
    t, u, y = run
    csv_path = tmp_path / "run.csv"
    _write_csv(csv_path, t[:400], u[:400], y[:400])
    args = [str(tmp_path / a) if a.endswith(".csv") else (str(csv_path) if a == "DATA" else a) for a in args]
    res = CliRunner().invoke(main, ["identify", *args])
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error:")
    assert ("nope.csv" in lines[0]) or ("'stick'" in lines[0])


# ----------------------------------------------------------------------------- pilotsim's own multisine
def _numbers(output, prefix):
    line = next(ln for ln in output.splitlines() if prefix in ln and "f_n =" in ln)
    f_n = float(line.split("f_n =")[1].split()[0])
    zeta = float(line.split("zeta =")[1].split()[0].rstrip(",")) if "zeta =" in line else None
    return f_n, zeta


def test_identify_reproduces_pilotsims_multisine(tmp_path):
    res = tmp_path / "ms.h5"
    r = CliRunner().invoke(main, ["multisine", "lever_antagonist", "--set", "multisine.duration_s=20",
                                  "--out", str(res)])
    assert r.exit_code == 0, r.output
    f_ms, z_ms = _numbers(r.output, "lever:")
    with h5py.File(res, "r") as fh:
        f_stored, z_stored = fh["multisine/f_n_hz"][0], fh["multisine/zeta"][0]
    out, plot = tmp_path / "id.h5", tmp_path / "id.png"
    r = CliRunner().invoke(main, ["identify", str(res), "--out", str(out), "--plot", str(plot)])  # no keys
    assert r.exit_code == 0, r.output
    f_id = float(next(ln for ln in r.output.splitlines() if ln.startswith("f_n =")).split()[2])
    z_id = float(next(ln for ln in r.output.splitlines() if ln.startswith("zeta =")).split()[2])
    assert f_id == pytest.approx(f_ms, abs=1e-4) and z_id == pytest.approx(z_ms, abs=1e-4)
    with h5py.File(out, "r") as fh:
        a = fh["identification"].attrs
        assert a["f_n_hz"] == pytest.approx(f_stored, rel=1e-9) and a["zeta"] == pytest.approx(z_stored, rel=1e-9)
        assert list(a["band_hz"]) == [1.0, 7.5] and a["fit_weights"] == "coherence"
    # this lever is over-damped with its mode at the band's upper edge: both commands say so
    assert "zeta" in r.output and "> 1" in r.output and "edge of the band" in r.output
    assert plot.is_file() and plot.with_suffix(".svg").is_file()


def test_identification_figure_has_a_coherence_panel(run):
    from pilotsim.stages.identify import Identification, fit_second_order
    from pilotsim.viz.plots import plot_identification

    t, u, y = run
    frf = h1_estimate(t, u, y, band=(1.0, 7.5))
    ident = Identification(frf, fit_second_order(frf.freq_hz, frf.H), "x", "a", "theta", (1.0, 7.5))
    fig = plot_identification(ident)
    assert len(fig.axes) == 3 and fig.axes[2].get_ylabel() == "coherence [1]"
    assert "dB re" in fig.axes[0].get_ylabel()
    assert {t.get_text().split(" (")[0] for t in fig.axes[0].get_legend().get_texts()} == {"H1 estimate", "second-order fit"}


def test_identify_csv_with_units_in_the_header(run, tmp_path):
    t, u, y = run
    p = tmp_path / "units.csv"
    with p.open("w") as fh:
        fh.write("time [s],platform_acceleration [m/s^2],lever_rotation [rad]\n")
        for row in zip(t, u, y):
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    res = identify_file(p)
    assert res.fit.f_n_hz == pytest.approx(FN_TRUE, rel=0.02)
    # the keys may be given with their units too
    assert identify_file(p, time_key="time [s]").fit.f_n_hz == pytest.approx(res.fit.f_n_hz)


def test_fit_warnings_band_edge_and_overdamped():
    from pilotsim.stages.identify import SecondOrderFit, fit_warnings

    ok = SecondOrderFit(0, 1, 2 * 0.3 * 20, 400, 20 / (2 * math.pi), 0.3, 0.0)  # 3.18 Hz, zeta 0.3
    assert fit_warnings(ok, (1.0, 7.5)) == []
    edge = SecondOrderFit(0, 1, 1, 1, 7.45, 0.3, 0.0)
    assert "edge of the band" in fit_warnings(edge, (1.0, 7.5))[0]
    over = SecondOrderFit(0, 1, 1, 1, 3.0, 1.5, 0.0)
    assert "over-damped" in fit_warnings(over, (1.0, 7.5))[0]
