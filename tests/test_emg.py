"""Recordings and EMG (issue 17, first part): C3D/CSV reading, EMG envelopes, model vs EMG
agreement, and the 1-D SPM regression of EMG on a workload score.

Known answers: C3D and CSV files written here (ezc3d) from known markers and signals; an
amplitude-modulated noise carrier whose envelope is known; a lagged copy; spm1d's own shipped
regression example (SpeedGRF, Pataky et al. 2008) through pilotsim's wrapper equals spm1d called
directly; synthetic trial sets with and without a planted score effect. The real recording of
../shared/reference/emg/ is read when present (skip otherwise)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.errors import DataError
from pilotsim.io.recording import read_recording
from pilotsim.stages import emg

import helpers_recordings

ezc3d = pytest.importorskip("ezc3d")
SHARED = helpers_recordings.SHARED_TRIAL


def _modulation(t, T):
    return 0.2 + 0.8 * np.sin(np.pi * t / T) ** 2


def write_c3d(path, *, markers_m=None, names=("ACRO", "EPIC"), rate=100.0, analog_rate=2000.0,
              channels=None, duration=2.0):
    """A C3D with markers (stored in mm) and analog channels {label: signal}."""
    T = int(round(duration * rate))
    if markers_m is None:
        t = np.arange(T) / rate
        markers_m = np.stack([np.column_stack([0.1 * k + 0.01 * t, 0.2 + 0 * t, 1.0 - 0.05 * t])
                              for k in range(len(names))], axis=1)
    helpers_recordings.write_c3d(path, markers_m, names, rate, channels, analog_rate)
    return markers_m


def _emg_signal(n, rate, T, seed=0, scale=1e-4):
    t = np.arange(n) / rate
    return scale * _modulation(t, T) * np.random.default_rng(seed).standard_normal(n)


def test_c3d_round_trip(tmp_path):
    sig = _emg_signal(4000, 2000.0, 2.0)
    mk = write_c3d(tmp_path / "a.c3d", channels={"Biceps.EMG1": sig, "Sensor 2.EMG2": 0 * sig})
    rec = read_recording(tmp_path / "a.c3d")
    assert rec.marker_names == ["ACRO", "EPIC"] and rec.marker_rate_hz == 100.0
    np.testing.assert_allclose(rec.markers, mk, atol=1e-6)          # mm -> m
    assert rec.analog_rate_hz == 2000.0
    np.testing.assert_allclose(rec.channel("Biceps"), sig, rtol=1e-6, atol=1e-12)  # label up to the suffix
    with pytest.raises(DataError, match="analog channel 'Triceps' not in the recording"):
        rec.channel("Triceps")


def test_csv_round_trip(tmp_path):
    t = np.arange(200) / 100.0
    p = tmp_path / "r.csv"
    rows = ["time [s],ACRO_x [mm],ACRO_y [mm],ACRO_z [mm],Biceps [V]"]
    rows += [f"{a},{1000 * a},{2.0},{3.0},{np.sin(a)}" for a in t]
    p.write_text("\n".join(rows) + "\n")
    rec = read_recording(p)
    np.testing.assert_allclose(rec.marker("ACRO")[:, 0], t, atol=1e-12)
    np.testing.assert_allclose(rec.channel("Biceps"), np.sin(t), atol=1e-12)
    assert rec.analog_units == ["V"]
    p.write_text("t,Biceps\n0,1\n0.01,2\n0.02,3\n")
    with pytest.raises(DataError, match=r"column 1 't': expected 'name \[unit\]'"):
        read_recording(p)


def test_envelope_recovers_a_known_modulation():
    rate, T = 2000.0, 4.0
    n = int(rate * T)
    e = emg.envelope(_emg_signal(n, rate, T, seed=3), rate)
    m = _modulation(np.arange(n) / rate, T)
    assert e.max() == pytest.approx(1.0)
    assert np.corrcoef(e, m)[0, 1] > 0.97
    # Nyquist: a 450 Hz band edge needs more than 900 Hz
    with pytest.raises(DataError, match="not above twice the band-pass upper edge 450 Hz"):
        emg.envelope(np.ones(1000), 800.0, where="x.c3d: channel Biceps")


def test_compare_finds_the_lag_and_onsets():
    t = np.linspace(0, 4, 801)
    model = np.exp(-((t - 2.0) / 0.3) ** 2)
    emg_env = np.exp(-((t - 1.95) / 0.3) ** 2)       # EMG 50 ms before the model
    a = emg.compare(t, model, emg_env)
    assert a.lag_s == pytest.approx(0.05, abs=0.006)
    assert a.r > 0.95
    assert a.onset_s[0] - a.onset_s[1] == pytest.approx(0.05, abs=0.006)
    same = emg.compare(t, model, model)
    assert same.r == pytest.approx(1.0) and same.rms == 0.0 and same.lag_s == 0.0


def test_spm_regression_equals_spm1d_on_its_shipped_example():
    """spm1d's regression example (SpeedGRF) through the wrapper: the same SPM{t}, threshold and
    clusters as spm1d called directly."""
    spm1d = pytest.importorskip("spm1d")
    Y, x = spm1d.data.uv1d.regress.SpeedGRF().get_data()
    r = emg.spm_regression(Y, x)
    t = spm1d.stats.regress(Y, x)
    ti = t.inference(alpha=0.05, two_tailed=True)
    np.testing.assert_array_equal(r.z, t.z)
    assert r.zstar == ti.zstar and len(r.clusters) == len(ti.clusters) == 4
    for c, d in zip(r.clusters, ti.clusters):
        assert c.start_pct == pytest.approx(100 * d.endpoints[0] / (Y.shape[1] - 1))
        assert c.p == d.P
    # the walking-speed effect on the vertical GRF is large: the first three clusters have p < 1e-3
    assert all(c.p < 1e-3 for c in r.clusters[:3])


def _trial_set(effect, n_trials=20, q=101, seed=11):
    rng = np.random.default_rng(seed)
    s = np.linspace(1, 10, n_trials)
    node = np.linspace(0, 100, q)
    bump = np.exp(-((node - 50) / 8) ** 2)
    base = 0.5 + 0.3 * np.sin(np.pi * node / 100)
    noise = np.array([np.convolve(rng.standard_normal(q + 20), np.ones(9) / 9, mode="same")[10:-10]
                      for _ in s]) * 0.15
    return base + effect * s[:, None] * bump + noise, s


def test_spm_finds_a_planted_effect_and_none_without_it():
    Y, s = _trial_set(effect=0.05)
    r = emg.spm_regression(Y, s)
    assert len(r.clusters) == 1
    c = r.clusters[0]
    assert 30 < c.start_pct < 50 < c.end_pct < 70 and c.p < 0.05
    assert c.slope > 0 and c.p_linear < 0.05
    Y0, s0 = _trial_set(effect=0.0)
    assert emg.spm_regression(Y0, s0).clusters == []
    with pytest.raises(DataError, match="one score per trial"):
        emg.spm_regression(Y, s[:-1])


def _cli(*args):
    from pilotsim.cli import main
    return CliRunner().invoke(main, list(args))


def test_recording_and_emg_spm_commands(tmp_path):
    rate, T = 2000.0, 2.0
    n = int(rate * T)
    lines = ["channel: Biceps", "trials:"]
    for k, score in enumerate(np.linspace(1, 10, 8)):
        sig = _emg_signal(n, rate, T, seed=k) * (1 + 0.1 * score)
        write_c3d(tmp_path / f"t{k}.c3d", channels={"Biceps.EMG1": sig})
        lines.append(f"  - {{file: t{k}.c3d, score: {score}}}")
    r = _cli("recording", str(tmp_path / "t0.c3d"))
    assert r.exit_code == 0, r.output
    assert "Biceps.EMG1" in r.output and "2 at 100 Hz" in r.output
    (tmp_path / "trials.yaml").write_text("\n".join(lines) + "\n")
    out = tmp_path / "spm.h5"
    r = _cli("emg-spm", str(tmp_path / "trials.yaml"), "--out", str(out))
    assert r.exit_code == 0, r.output
    assert "t* =" in r.output and out.exists()
    # peak-normalised envelopes remove a pure gain: no relation to the score may be found
    assert "no supra-threshold cluster" in r.output
    # bad input: one line, exit 2, nothing written
    bad = tmp_path / "bad.yaml"
    bad.write_text("\n".join(lines[:-1] + ["  - {file: t7.c3d}"]) + "\n")
    out2 = tmp_path / "bad.h5"
    r = _cli("emg-spm", str(bad), "--out", str(out2))
    assert r.exit_code == 2 and str(bad) in r.output and "score" in r.output and "Traceback" not in r.output
    assert not out2.exists()
    bad.write_text("\n".join(lines).replace("channel: Biceps", "channel: Triceps") + "\n")
    r = _cli("emg-spm", str(bad), "--out", str(out2))
    assert r.exit_code == 2 and "t0.c3d" in r.output and "Triceps" in r.output and not out2.exists()
    assert len(r.output.strip().splitlines()) == 1


@pytest.mark.skipif(not SHARED.is_file(), reason="../shared/reference/emg/ not available")
def test_the_real_recording():
    rec = read_recording(SHARED)
    assert len(rec.marker_names) == 51 and rec.marker_rate_hz == 100.0 and rec.analog_rate_hz == 2000.0
    assert 0.5 < np.nanmax(np.abs(rec.marker("ACRO_tip"))) < 3.0        # metres, not mm
    e = emg.envelope(rec.channel("Biceps"), rec.analog_rate_hz)
    assert np.isfinite(e).all() and e.max() == pytest.approx(1.0)


# ---------------------------------------------------------------------------- model on a recording
def _synthetic_collective_recording(tmp_path, rate_model=12.5, T=2.0):
    """A recording made from the model itself: the default case's inverse chain along a smooth
    10 -> 90 -> 10 % collective motion in 2 s; the lever position as an analog channel and, for the
    three muscles whose activation varies most, 'EMG' = activation x a noise carrier (2000 Hz)."""
    import yaml

    from pilotsim.case.load import load_case
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.inverse import lever_path_angles, run_inverse

    case = load_case("collective_left_p50")
    model = model_at(case, None)
    t = np.arange(int(round(T * rate_model))) / rate_model
    pct = 50 - 40 * np.cos(2 * np.pi * t / T)
    res = run_inverse(case, model, np.array([lever_path_angles(model, p) for p in pct]), t)
    # the three muscles whose activation varies most relative to its mean (and is not ~0): an
    # envelope of a noise carrier has a relative scatter of ~0.2 at 6 Hz, so weakly modulated
    # muscles cannot correlate well, whatever the model
    A = res.activation
    cv = np.where(A.mean(axis=0) > 0.005, A.std(axis=0) / np.maximum(A.mean(axis=0), 1e-12), 0.0)
    top = np.argsort(-cv)[:3]
    assert cv[top].min() > 0.3
    fa = 2000.0
    ta = np.arange(int(round(T * fa))) / fa
    rng = np.random.default_rng(5)
    channels = {"Lever": np.interp(ta, t, pct)}
    mapping = {}
    for k, i in enumerate(top):
        ch = f"M{k}"
        channels[f"{ch}.EMG{k}"] = 1e-4 * np.interp(ta, t, res.activation[:, i]) * rng.standard_normal(len(ta))
        mapping[ch] = [model.muscle_names[i]]
    write_c3d(tmp_path / "task.c3d", channels=channels, duration=T, analog_rate=fa)
    raw = yaml.safe_load((Path(__file__).resolve().parents[1] / "cases" / "collective_left_p50.yaml").read_text())
    raw["model"] = "upper_limb_pennestri2007"
    raw["recording"] = {"file": "task.c3d", "lever": {"channel": "Lever", "unit": "pct"}, "emg": mapping,
                        "rate_hz": rate_model}
    (tmp_path / "task_case.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    return tmp_path / "task_case.yaml", res, top


def test_model_on_its_own_recording_agrees_with_its_emg(tmp_path):
    from pilotsim.case.load import load_case

    case_file, res, top = _synthetic_collective_recording(tmp_path)
    tr = emg.track_collective(load_case(str(case_file)))
    # the chain along the recorded lever reproduces the generating run's activations
    for k, i in enumerate(top):
        np.testing.assert_allclose(tr.activation[f"M{k}"], res.activation[:, i], atol=1e-6)
    # r of a noise carrier's envelope against its activation: 0.85 held for the muscles the arm
    # modulated most until the latissimus dorsi L0 correction (docs/validation.md, 2026-12-17)
    # made the trapezius the second (cv 0.55, activation 0.002-0.014): its carrier envelopes
    # correlate at r 0.76-0.86 over 30 carrier seeds (median 0.81; 0.79 with this one). 0.75 keeps
    # the check that matters: a wrong channel mapping or time base gives r near 0 (lag checked below)
    for ch, a in tr.agreement.items():
        assert a.r > 0.75, (ch, a)
        assert abs(a.lag_s) <= 0.08
    # tau(t) of the recorded lever motion 50 - 40 cos(w t): on the rise, -cot(w t / 2) / w
    w = 2 * np.pi / 2.0
    rise = (tr.t > 0.3) & (tr.t < 0.8)
    np.testing.assert_allclose(tr.tau.tau_s[rise], -1 / np.tan(w * tr.t[rise] / 2) / w, rtol=0.05)
    assert len(tr.tau.movements) == 2 and tr.normalisation == "peak"
    # the reflex along the lever motion: the case's law (kp 0.8, kd 0.08, no delay) evaluated here
    # on the chain's muscle lengths, reference = the first frame
    case = load_case(str(case_file))
    rt = emg.reflex_tracking(case, tr)
    model, A, L = tr.info["chain"]
    k, dt = 20, float(tr.t[1] - tr.t[0])
    L0 = np.array([m.L0 for m in model.muscles])
    V0 = np.array([m.V0 for m in model.muscles])
    by_hand = 0.8 * (L[k] - L[0]) / L0 + 0.08 * (L[k + 1] - L[k - 1]) / (2 * dt) / V0
    np.testing.assert_allclose(rt.info["reflex"].term[k], by_hand, rtol=1e-9, atol=1e-12)
    assert np.abs(by_hand).max() > 0.01 and rt.objective == "min_norm+reflex"
    i = top[0]
    assert rt.activation["M0"][k] == pytest.approx(np.clip(A[k, i] + by_hand[i], 0, 1), abs=1e-12)
    # at the reference frame only the velocity part is left (one-sided difference at the start)
    np.testing.assert_allclose(rt.info["reflex"].term[0], 0.08 * (L[1] - L[0]) / dt / V0, rtol=1e-9, atol=1e-12)
    # the command: table, figure, HDF5; bad mapping -> one line, exit 2, nothing written
    out = tmp_path / "cmp.h5"
    r = _cli("emg-compare", str(case_file), "--out", str(out), "--plot", str(tmp_path / "cmp.png"), "--reflex")
    assert r.exit_code == 0, r.output
    assert "M0" in r.output and out.exists() and (tmp_path / "cmp.png").exists()
    assert "min_norm+reflex" in r.output and "reflex mean/max" in r.output, r.output
    # the report's section (pilotsim report on a case with a recording) from the stage read back
    from pilotsim.io.hdf5 import read_stage
    from pilotsim.orchestration.report import emg_markdown

    md = "\n".join(emg_markdown(read_stage(out, "emg_compare")))
    for ch, a in tr.agreement.items():
        assert f"| {ch} | min_norm | {a.r:.3f} | {a.rms:.3f} |" in md, md
    # the stage is reproducible from the file alone (pilotsim rerun: case text, model and recording)
    r = _cli("rerun", str(out))
    assert r.exit_code == 0, r.output
    out2 = tmp_path / "bad.h5"
    r = _cli("emg-compare", str(case_file), "--set", "recording.emg={M0: [NoSuchMuscle]}", "--out", str(out2))
    assert r.exit_code == 2 and "recording.emg" in r.output and "NoSuchMuscle" in r.output, r.output
    assert not out2.exists() and "Traceback" not in r.output
    r = _cli("emg-compare", str(case_file), "--set", "recording.lever.scale=3", "--out", str(out2))
    assert r.exit_code == 2 and "outside 0-100 %" in r.output and not out2.exists()


@pytest.mark.slow
def test_emg_compare_tlam_variant_and_tau_in_hdf5(tmp_path):
    """emg-compare with a recording.tlam_variants entry: one more run per objective, labelled
    'objective+variant' (HDF5 'objective__variant'), and tau(t) of the lever in the HDF5 group."""
    from pilotsim.io.hdf5 import read_stage

    case_file, _, _ = _synthetic_collective_recording(tmp_path)
    out = tmp_path / "cmp.h5"
    r = _cli("emg-compare", str(case_file), "--out", str(out), "--set", "recording.tlam_variants={cc: {tlam_level: 0.1}}")
    assert r.exit_code == 0, r.output
    d = read_stage(out, "emg_compare")
    assert "min_norm+cc" in r.output and "min_norm__cc" in d and np.isfinite(d["tau"]).any()
    # the variant's torque-less co-contraction changes the channel activations
    assert np.abs(np.asarray(d["min_norm__cc"]["activation"]) - np.asarray(d["min_norm"]["activation"])).max() > 1e-4


@pytest.mark.slow
def test_report_of_a_case_with_a_recording(tmp_path):
    """`pilotsim report` on a case with a recording adds the model-vs-EMG step: stage emg_compare,
    emg.png and its section in report.md (issue 17's report section)."""
    from pilotsim.io.hdf5 import list_stages

    case_file, _, _ = _synthetic_collective_recording(tmp_path)
    out = tmp_path / "report"
    r = _cli("report", str(case_file), "--quick", "--out", str(out), "--workers", "1")
    assert r.exit_code == 0, r.output
    assert "emg_compare" in list_stages(out / "results.h5")
    assert (out / "emg.png").exists()
    md = (out / "report.md").read_text()
    assert "## Model vs EMG on the recording" in md and "| M0 | min_norm |" in md
