"""Issue 17, second part: lab-to-seat registration, subject scaling from marker distances, the
inverse chain along a marker-driven motion against EMG, MVC normalisation, tau(t), bad input.

Known answers: a recording made from the model itself. A posture of the default case's arm (the
inverse chain's at 50 % collective) is rotated rigidly about the glenohumeral centre by a smooth
angle (an exact motion of the free arm: every joint constraint stays satisfied); its markers (the
model's four plus two on the hand) are put into a 'lab' frame by a known rigid transform and
written to a C3D with ezc3d, with three trunk points fixed in the seat frame for the registration,
and 'EMG' = the activations of the chain on the true motion x a noise carrier. The registration
must give the transform back, the tracked chain the true chain's activations, the envelopes the
activations. The real shared trial is run when present (skip otherwise)."""
from __future__ import annotations

import numpy as np
import pytest
from helpers_cli import cli as _cli, one_line_error as _one_line_error
from scipy.spatial.transform import Rotation

from pilotsim.stages import registration as rg
from pilotsim.stages.tau import time_to_closure

from helpers_recordings import HAND, MARKERS, ROOT, SHARED_TRIAL, case_raw, rotated_posture, shoulder_centre, write_c3d

ezc3d = pytest.importorskip("ezc3d")

# the lab frame of the synthetic recording: x_lab = R_LAB x_seat + T_LAB
R_LAB = Rotation.from_rotvec([0.2, -0.4, 1.9]).as_matrix()
T_LAB = np.array([1.2, -0.4, 0.3])
TRUNK = {"STER": [0.12, 0.0, 0.45], "T1": [-0.10, 0.0, 0.52], "XIPH": [0.14, 0.0, 0.28]}   # seat frame [m]
T_S, RATE = 1.2, 20.0


@pytest.fixture(scope="module")
def truth(tmp_path_factory):
    """The true motion, its chain (min_norm), and a C3D of its markers (lab frame) and EMG."""
    from pilotsim.case.load import load_case
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.inverse import _free_arm, lever_path_angles, run_inverse
    from pilotsim.stages.markers import case_extra_markers, chain_along, marker_positions, resolve_markers

    d = tmp_path_factory.mktemp("track")
    case = load_case("collective_left_p50")
    model = model_at(case, None)
    q0 = run_inverse(case, model, np.array([lever_path_angles(model, 50.0)])).q[0]
    s = _free_arm(model)
    o = shoulder_centre(model)
    t = np.arange(int(round(T_S * RATE)) + 1) / RATE
    ang = 0.6 * 0.5 * (1 - np.cos(2 * np.pi * t / T_S))          # 0 -> 34 deg -> 0, at rest at both ends
    axis = np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])
    Q = np.array([rotated_posture(s, o, q0, Rotation.from_rotvec(a * axis).as_matrix()) for a in ang])
    raw = case_raw(file="x.c3d", markers=MARKERS, extra_markers=HAND)
    (d / "probe.yaml").write_text(__import__("yaml").safe_dump(raw))
    probe = load_case(str(d / "probe.yaml"))
    table = resolve_markers(model, list(MARKERS.values()), case_extra_markers(probe, model))
    Xs = np.array([marker_positions(s, q, table) for q in Q])                           # seat frame
    Xs = np.concatenate([Xs, np.broadcast_to(np.array(list(TRUNK.values())), (len(t), 3, 3))], axis=1)
    X = Xs @ R_LAB.T + T_LAB
    s.close_solver()
    chain = chain_along(case, model, t, Q)
    a_true = chain.activation["min_norm"]
    cv = a_true.std(axis=0) / np.maximum(a_true.mean(axis=0), 1e-12)
    cv[a_true.mean(axis=0) < 0.005] = 0
    top = [int(i) for i in np.argsort(-cv)[:3]]
    fa = 2000.0
    ta = np.arange(len(t) * int(fa / RATE)) / fa                 # C3D: analog frames = ratio x point frames
    rng = np.random.default_rng(2)
    carrier = {f"M{k}": rng.standard_normal(len(ta)) for k in range(3)}
    channels = {f"M{k}.EMG{k}": 1e-4 * np.interp(ta, t, a_true[:, i]) * carrier[f"M{k}"] for k, i in enumerate(top)}
    write_c3d(d / "task.c3d", X, list(MARKERS) + list(TRUNK), RATE, channels, fa)
    # MVC trial: every channel at full activation (a = 1), the same carrier statistics
    mvc = {f"M{k}.EMG{k}": 1e-4 * np.random.default_rng(10 + k).standard_normal(len(ta)) for k in range(3)}
    write_c3d(d / "mvc.c3d", X, list(MARKERS) + list(TRUNK), RATE, mvc, fa)
    return {"dir": d, "case": case, "model": model, "t": t, "Q": Q, "ang": ang, "axis": axis, "o": o,
            "chain": chain, "top": top, "X": X, "Xs": Xs}


def _case_file(truth, name="c.yaml", **extra):
    import yaml

    rec = {"file": "task.c3d", "markers": MARKERS, "extra_markers": HAND,
           "registration": {"method": "points", "points": {"ACRO": "acromion", **TRUNK}},
           "emg": {f"M{k}": [truth["model"].muscle_names[i]] for k, i in enumerate(truth["top"])},
           "marker_filter_hz": None}
    rec.update(extra)
    p = truth["dir"] / name
    p.write_text(yaml.safe_dump(case_raw(**rec), sort_keys=False))
    return p


def test_rigid_fit_recovers_a_known_transform():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((6, 3))
    R = Rotation.from_rotvec([0.3, -1.2, 2.0]).as_matrix()
    y = 1.3 * x @ R.T + [0.1, 2.0, -0.5]
    R1, t1, s1 = rg.rigid_fit(x, y, scale=True)
    np.testing.assert_allclose(R1, R, atol=1e-12)
    assert s1 == pytest.approx(1.3, abs=1e-12) and np.allclose(t1, [0.1, 2.0, -0.5], atol=1e-12)
    R2, _, s2 = rg.rigid_fit(x, x @ R.T)
    assert s2 == 1.0 and np.allclose(R2, R, atol=1e-12)
    # a reflection is not a rotation: the fit stays proper
    R3, *_ = rg.rigid_fit(x, x * [1, 1, -1])
    assert np.linalg.det(R3) == pytest.approx(1.0)
    # ISB thorax frame of landmarks placed on the seat axes: the identity
    Rt = rg.isb_thorax_rotation([0.1, 0, 0.5], [-0.1, 0, 0.55], [0.12, 0, 0.3], [-0.12, 0, 0.32])
    assert np.allclose(Rt @ [1, 0, 0], [0.999, 0, -0.04], atol=0.05) and np.linalg.det(Rt) == pytest.approx(1.0)
    Rb = rg.isb_thorax_rotation(*(np.array(p) @ R.T for p in ([0.1, 0, 0.5], [-0.1, 0, 0.55], [0.12, 0, 0.3],
                                                              [-0.12, 0, 0.32])))
    np.testing.assert_allclose(Rb, Rt @ R.T, atol=1e-12)       # follows the lab rotation


def test_tau_of_a_known_motion():
    """x = 50 - 40 cos(w t): the rise to 90 has gap 40 (1 + cos w t) and tau = -cot(w t / 2) / w."""
    T = 4.0
    w = 2 * np.pi / T
    t = np.linspace(0, T, 801)
    x = 50 - 40 * np.cos(w * t)
    r = time_to_closure(t, x)
    assert len(r.movements) == 2
    mid = (t > 0.6) & (t < 1.6)
    np.testing.assert_allclose(r.tau_s[mid], -1 / np.tan(w * t[mid] / 2) / w, rtol=0.02, atol=2e-3)
    # constant deceleration to rest: tau_dot = 0.5 (Lee 1998; Padfield 2011)
    t2 = np.linspace(0, 1, 201)
    y = 1 - (1 - t2) ** 2
    r2 = time_to_closure(t2, np.column_stack([y, 0 * y]))
    sel = (t2 > 0.1) & (t2 < 0.85)
    np.testing.assert_allclose(r2.tau_dot[sel], 0.5, atol=0.02)
    assert np.isnan(time_to_closure(t2, 0 * t2).tau_s).all()


def test_registration_and_chain_on_a_model_recording(truth):
    from pilotsim.case.load import load_case
    from pilotsim.stages.markers import chain_along, compare_with_emg, track_markers

    case = load_case(str(_case_file(truth)))
    ik = track_markers(case)
    reg = ik.info["registration"]
    np.testing.assert_allclose(reg.R, R_LAB.T, atol=1e-6)          # seat = R^T (lab - T); C3D: float32
    np.testing.assert_allclose(reg.t, -R_LAB.T @ T_LAB, atol=1e-6)
    assert reg.rms_mm.max() < 1e-3
    # IK on the registered markers: the true motion (all seven angles: hand markers see the wrist)
    from pilotsim.stages.inverse import _free_arm, joint_angles

    s = _free_arm(truth["model"])
    TH = np.array([joint_angles(s, q) for q in truth["Q"]])
    s.close_solver()
    assert np.degrees(np.abs(ik.theta - TH)).max() < 0.5      # the prior's bias (docs/recordings.md)
    assert ik.rms_mm.max() < 0.3                               # ditto: 0.14 mm measured
    # velocities of the tracked motion: the rigid rotation's angular velocity at the grip point
    ch = chain_along(case, truth["model"], ik.t, ik.q, objectives=["min_norm", "min_force"])
    assert ch.velocity_constraint_residual.max() < 1e-10
    g = ch.info["grip_path"]
    wdot = np.gradient(truth["ang"], truth["t"])
    v_true = wdot[:, None] * np.cross(truth["axis"], g - truth["o"])
    v_est = np.gradient(g, ik.t, axis=0)
    inner = slice(2, -2)
    assert np.abs(v_est - v_true)[inner].max() < 0.02 * np.abs(v_true).max()
    # the chain on the tracked motion reproduces the chain on the true motion
    a_true = truth["chain"].activation["min_norm"]
    assert ch.failed == {"min_norm": 0, "min_force": 0}
    assert np.abs(ch.torque - truth["chain"].torque).max() < 0.05 * np.abs(truth["chain"].torque).max()
    assert np.abs(ch.activation["min_norm"] - a_true).max() < 0.01
    assert not np.allclose(ch.activation["min_force"], ch.activation["min_norm"], atol=1e-3)  # objectives differ
    # against the EMG made from the true activations: the modulated muscles correlate
    runs = compare_with_emg(case, truth["model"], ch, ik.info["recording"], where="task.c3d")
    assert [r.objective for r in runs] == ["min_norm", "min_force"] and runs[0].normalisation == "peak"
    # the ceiling: the true activations against the same envelopes (the envelope of a noise
    # carrier scatters by ~20 % at 6 Hz, so weakly modulated muscles cannot reach r = 1)
    from pilotsim.stages.emg import compare

    env = runs[0].envelope
    for k, (chn, a) in enumerate(runs[0].agreement.items()):
        ceiling = compare(ik.t, a_true[:, truth["top"][k]], env[chn])
        assert abs(a.r - ceiling.r) < 0.02 and abs(a.rms - ceiling.rms) < 0.02, (chn, a, ceiling)
        assert abs(a.lag_s) <= 0.1
    assert runs[0].agreement["M0"].r > 0.85, runs[0].agreement      # the most modulated muscle
    # tau(t) of the grip path: two movements (out and back), closing (tau < 0)
    tau = ch.info["tau"]
    assert len(tau.movements) == 2 and np.nanmax(tau.tau_s) <= 0
    # the rotation angle rises as 0.3 (1 - cos w t): the gap (a chord, ~ the angle still to go)
    # closes with tau = -cot(w t / 2) / w (test_tau_of_a_known_motion)
    w = 2 * np.pi / T_S
    sel = (ik.t > 0.2 * T_S) & (ik.t < 0.42 * T_S)
    np.testing.assert_allclose(tau.tau_s[sel], -1 / np.tan(w * ik.t[sel] / 2) / w, rtol=0.06)


def test_subject_scaling_from_marker_distances(truth, tmp_path):
    """Markers of the model scaled to a 1.85 m subject, tracked with the default (1.741 m) case and
    recording.scaling: the stature comes back, and the IK residuals stay small."""
    import yaml

    from pilotsim.case.load import load_case
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.inverse import _free_arm
    from pilotsim.stages.markers import case_extra_markers, marker_positions, resolve_markers, track_markers

    raw = case_raw(file="big.c3d", markers=MARKERS, extra_markers=HAND)
    raw["pilot"] = {"sex": "male", "stature_m": 1.85}
    (tmp_path / "big.yaml").write_text(yaml.safe_dump(raw))
    big = load_case(str(tmp_path / "big.yaml"))
    model = model_at(big, None)
    s = _free_arm(model)
    table = resolve_markers(model, list(MARKERS.values()), case_extra_markers(big, model))
    # the truth's posture sequence, expressed on the bigger arm: scale the coordinates' positions
    # is not a posture; instead take the reference posture rotated, as the truth does
    o = shoulder_centre(model)
    Q = np.array([rotated_posture(s, o, np.zeros(s.n), Rotation.from_rotvec(a * truth["axis"]).as_matrix())
                  for a in truth["ang"][::4]])
    X = np.array([marker_positions(s, q, table) for q in Q])
    s.close_solver()
    write_c3d(tmp_path / "big.c3d", X, list(MARKERS), RATE / 4)
    raw["pilot"] = {"sex": "male"}
    raw["recording"]["scaling"] = {"segments": [
        {"recorded": ["EPIC", "STYLr"], "model": ["lateral_elbow", "lateral_wrist"]},
        {"recorded": ["EPIC", "STYLu"], "model": ["lateral_elbow", "medial_wrist"]}]}
    (tmp_path / "scaled.yaml").write_text(yaml.safe_dump(raw))
    ik = track_markers(load_case(str(tmp_path / "scaled.yaml")))
    sc = ik.info["scaling"]
    assert sc.stature_m == pytest.approx(1.85, rel=1e-6)       # reference posture: exact distances
    assert ik.rms_mm.max() < 1.0                   # the prior's bias (0.35 mm measured)
    # without the scaling the same markers leave residuals of centimetres
    del raw["recording"]["scaling"]
    (tmp_path / "unscaled.yaml").write_text(yaml.safe_dump(raw))
    ik0 = track_markers(load_case(str(tmp_path / "unscaled.yaml")))
    assert ik0.rms_mm.max() > 5.0


def test_mvc_normalisation(truth):
    from pilotsim.case.load import load_case
    from pilotsim.io.recording import read_recording
    from pilotsim.stages import emg

    t = truth["t"][2:-2]
    rec = read_recording(truth["dir"] / "task.c3d")
    c_peak = load_case(str(_case_file(truth, "peak.yaml")))
    env_p, norm_p = emg.mapped_envelopes(c_peak, rec, t, where="task.c3d")
    c_mvc = load_case(str(_case_file(truth, "mvc.yaml", mvc={"file": "mvc.c3d"})))
    env_m, norm_m = emg.mapped_envelopes(c_mvc, rec, t, where="task.c3d")
    assert (norm_p, norm_m) == ("peak", "mvc")
    proc = emg.EmgProcessing(normalise="mvc", mvc=1.0)
    mv = read_recording(truth["dir"] / "mvc.c3d")
    a_true = truth["chain"].activation["min_norm"][2:-2]
    for k, i in enumerate(truth["top"]):
        ch = f"M{k}"
        raw = emg.resample(rec.analog_times, emg.envelope(rec.channel(ch), rec.analog_rate_hz, proc), t)
        peak = emg.envelope(mv.channel(ch), mv.analog_rate_hz, proc).max()
        np.testing.assert_allclose(env_m[ch], raw / peak, rtol=1e-12)          # divided by the MVC peak
        assert env_p[ch].max() == pytest.approx(1.0)
        # the MVC trial is the same carrier at a = 1: the normalised envelope is the activation times
        # (mean / peak of an envelope of noise), 0.6-1.0
        a = a_true[:, i]
        ratio = float(env_m[ch] @ a / (a @ a))                  # least-squares gain of envelope on activation
        assert 0.6 < ratio < 1.0, ratio
    # a twice as strong MVC trial halves the normalised envelopes
    mvc2 = {lab: 2 * mv.channel(lab) for lab in mv.analog_names}
    write_c3d(truth["dir"] / "mvc2.c3d", truth["X"], list(MARKERS) + list(TRUNK), RATE, mvc2)
    c2 = load_case(str(_case_file(truth, "mvc2.yaml", mvc={"file": "mvc2.c3d"})))
    env2, _ = emg.mapped_envelopes(c2, rec, t, where="task.c3d")
    for ch in env2:
        np.testing.assert_allclose(env2[ch], 0.5 * env_m[ch], rtol=1e-9)


def test_track_chain_command_and_bad_input(truth):
    from pilotsim.io.hdf5 import read_stage

    d = truth["dir"]
    cf = _case_file(truth, "cli.yaml", tlam_variants={"forearm": {"tlam_level": 0.2,
                                                                  "tlam_weights": {"forearm": 3.0}}})
    out = d / "track.h5"
    r = _cli("track", str(cf), "--chain", "--every", "2", "--out", str(out), "--emg-plot", str(d / "emg.png"),
             "--set", "recording.mvc={file: mvc.c3d}", "--reflex")
    assert r.exit_code == 0, r.output
    assert "registration (points)" in r.output and "min_norm+forearm" in r.output and (d / "emg.png").exists()
    assert "normalised to the MVC trial" in r.output
    assert "min_norm+forearm+reflex" in r.output and "reflex mean/max" in r.output and "|a_r| max" in r.output
    ik = read_stage(out, "marker_ik")
    assert "registration" in ik
    ch = read_stage(out, "marker_chain")
    rx = ch["reflex"]
    a_rx = np.clip(np.asarray(ch["min_norm"]["activation"]) + np.asarray(rx["term"]), 0, 1)
    np.testing.assert_allclose(np.asarray(ch["min_norm__reflex"]["activation"]), a_rx, atol=1e-12)
    a0, a1 = np.asarray(ch["min_norm"]["activation"]), np.asarray(ch["min_norm__forearm"]["activation"])
    # the TLAM variant adds the requested weighted co-contraction sum_i g_i (a_i - a0_i) = K_TLAM
    g = np.array([3.0 if m.group == "forearm" else 1.0 for m in truth["model"].muscles])
    np.testing.assert_allclose((a1 - a0) @ g, 0.2, atol=1e-6)
    # the most modulated muscle, every 2nd frame: r 0.81 since the latissimus dorsi L0 correction
    # (2026-12-17; 0.85 held before) changed the free arm's activations; a wrong mapping gives ~0
    assert np.asarray(ch["min_norm"]["r"])[0] > 0.75
    # bad input: one line naming the file and the item, exit 2, nothing written
    bad = d / "bad.h5"
    r = _cli("track", str(cf), "--chain", "--reflex", "--set", "reflex.enabled=false", "--out", str(bad))
    _one_line_error(r, bad, "cli.yaml", "reflex.enabled")
    r = _cli("track", str(cf), "--chain", "--set", "recording.emg={Nope: [Deltoid]}", "--out", str(bad))
    _one_line_error(r, bad, "task.c3d", "Nope")
    r = _cli("track", str(cf), "--set", "recording.registration.points={ACRO: acromion, ZZZ: [0, 0, 1], "
             "STER: [0.1, 0, 0.4]}", "--out", str(bad))
    _one_line_error(r, bad, "task.c3d", "ZZZ")
    r = _cli("track", str(cf), "--set", "recording.registration.points={ACRO: lateral_elbow, STER: [0, 0, 1], "
             "T1: [0.1, 0, 0.4]}", "--out", str(bad))
    _one_line_error(r, bad, "cli.yaml", "lateral_elbow")
    # an EMG band edge above half the sampling rate
    r = _cli("track", str(cf), "--chain", "--set", "recording.processing.band_hz=[20, 1200]", "--out", str(bad))
    _one_line_error(r, bad, "task.c3d", "twice the band-pass upper edge")
    # an MVC trial without the channel
    write_c3d(d / "mvc_other.c3d", truth["X"], list(MARKERS) + list(TRUNK), RATE,
               {"Other.EMG1": np.random.default_rng(0).standard_normal(len(truth["t"]) * 100)})
    r = _cli("track", str(cf), "--chain", "--set", "recording.mvc={file: mvc_other.c3d}", "--out", str(bad))
    _one_line_error(r, bad, "mvc_other.c3d", "M0")
    r = _cli("track", str(cf), "--chain", "--set", "recording.marker_filter_hz=20", "--out", str(bad))
    _one_line_error(r, bad, "marker_filter_hz", "20 Hz")


def test_emg_compare_bad_channels_and_rate(tmp_path):
    """emg-compare: a mapped channel missing in the C3D, and a band edge above the Nyquist limit."""
    import yaml

    fa = 2000.0
    n = 201 * 20
    rng = np.random.default_rng(1)
    write_c3d(tmp_path / "lever.c3d", np.zeros((201, 1, 3)), ["X"], 100.0,
               {"Lever": np.full(n, 50.0), "Biceps.EMG1": 1e-4 * rng.standard_normal(n)}, fa)
    raw = yaml.safe_load((ROOT / "cases" / "collective_left_p50.yaml").read_text())
    raw["recording"] = {"file": "lever.c3d", "lever": {"channel": "Lever"}, "emg": {"Triceps": ["TricepsBrachii1"]}}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(raw))
    out = tmp_path / "o.h5"
    _one_line_error(_cli("emg-compare", str(tmp_path / "c.yaml"), "--out", str(out)), out, "lever.c3d", "Triceps")
    r = _cli("emg-compare", str(tmp_path / "c.yaml"), "--set", "recording.emg={Biceps: [BicepsBrachii1]}",
             "--set", "recording.processing.band_hz=[20, 1000]", "--out", str(out))
    _one_line_error(r, out, "lever.c3d", "Biceps", "twice the band-pass upper edge")


@pytest.mark.slow
@pytest.mark.skipif(not SHARED_TRIAL.is_file(), reason="../shared/reference/emg/ not available")
def test_the_real_trial(tmp_path):
    """The shared box-handling trial: ISB-thorax registration, scaling, IK, chain (every 10th
    frame). Residuals are what they are (docs/recordings.md); checked: it runs, the registration
    and scaling are plausible, the residuals are finite and below 10 cm."""
    import yaml

    raw = yaml.safe_load((ROOT / "tools" / "pyomeca_trial_case.yaml").read_text())
    raw["recording"]["file"] = str(SHARED_TRIAL)
    (tmp_path / "real.yaml").write_text(yaml.safe_dump(raw))
    out = tmp_path / "real.h5"
    r = _cli("track", str(tmp_path / "real.yaml"), "--every", "10", "--chain", "--out", str(out))
    assert r.exit_code == 0, r.output
    from pilotsim.io.hdf5 import read_stage

    ik = read_stage(out, "marker_ik")
    rms = 1e3 * np.asarray(ik["rms_residual"])
    assert np.isfinite(rms).all() and rms.max() < 100
    assert 1.5 < float(ik["_attrs"]["scaled_stature_m"]) < 2.2


def test_emg_spm_trials_of_different_lengths(tmp_path):
    """Without time normalisation, trials of different lengths are refused (one line naming the
    trial file, exit 2, nothing written); with it (the default) they run."""
    rng = np.random.default_rng(4)
    lines = ["channel: Biceps", "normalise_time: false", "trials:"]
    for k in range(5):
        dur = 2.0 if k != 3 else 1.5
        n = int(100 * dur)
        write_c3d(tmp_path / f"t{k}.c3d", np.zeros((n, 1, 3)), ["X"], 100.0,
                   {"Biceps.EMG1": 1e-4 * rng.standard_normal(20 * n)}, 2000.0)
        lines.append(f"  - {{file: t{k}.c3d, score: {k + 1}}}")
    f = tmp_path / "trials.yaml"
    f.write_text("\n".join(lines) + "\n")
    out = tmp_path / "spm.h5"
    _one_line_error(_cli("emg-spm", str(f), "--out", str(out)), out, "trials[3]", "t3.c3d", "different lengths")
    f.write_text("\n".join(lines).replace("normalise_time: false", "normalise_time: true") + "\n")
    r = _cli("emg-spm", str(f), "--out", str(out))
    assert r.exit_code == 0, r.output
    assert out.exists()


def test_reflex_along_the_motion(truth):
    """recording.reflex: on a static model-made recording the reflex term is zero; on the true
    motion it is the reflex law evaluated by hand (own path lengths, delay by interpolation, the
    reference posture between two frames, a per-muscle gain scale), and the '+reflex' variant is
    clip(a0 + a_r, 0, 1)."""
    import yaml

    from pilotsim.case.load import load_case
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.markers import chain_along, track_markers

    # (a) static: the first posture held for 10 frames
    X0 = np.broadcast_to(truth["X"][0], (10,) + truth["X"].shape[1:])
    write_c3d(truth["dir"] / "static.c3d", X0, list(MARKERS) + list(TRUNK), RATE)
    p = _case_file(truth, "static.yaml", file="static.c3d", emg={}, reflex=True)
    case = load_case(str(p))
    ik = track_markers(case, for_chain=True)
    ch = chain_along(ik.info["case"], ik.info["model"], ik.t, ik.q)
    rx = ch.info["reflex"]
    assert rx is not None and np.abs(rx.term).max() < 1e-6       # the IK's warm start moves q by < 1e-9
    assert np.abs(ch.activation["min_norm+reflex"] - ch.activation["min_norm"]).max() < 1e-6
    # (b) the true motion, delay 30 ms (between the 50 ms frames), reference at 0.325 s, one muscle's
    # gains scaled [1.5, 0.5]
    p = _case_file(truth, "rx.yaml", reflex=True, reflex_reference_s=0.325)
    raw = yaml.safe_load(p.read_text())
    raw["reflex"] = {"enabled": True, "kp": 0.8, "kd": 0.08, "delay_s": 0.03,
                     "scale": {"BicepsBrachii1": [1.5, 0.5]}}
    p.write_text(yaml.safe_dump(raw))
    case = load_case(str(p))
    model = model_at(case, None)
    t, Q = truth["t"], truth["Q"]
    ch = chain_along(case, model, t, Q, objectives=["min_norm"])
    assert set(ch.activation) == {"min_norm", "min_norm+reflex"}
    rx = ch.info["reflex"]
    from pilotsim.stages.inverse import _free_arm

    s = _free_arm(model)

    def lengths(q):        # polyline path length, computed here from the body points
        out = []
        for m in model.muscles:
            P = np.array([s.point(q, b, pt) for b, pt in m.path])
            out.append(np.linalg.norm(np.diff(P, axis=0), axis=1).sum())
        return np.array(out)

    Lh = {k: lengths(Q[k]) for k in (6, 7, 10, 11, 12, 13)}
    s.close_solver()
    l_ref = 0.5 * (Lh[6] + Lh[7])                                  # t = 0.325 s: halfway 0.30 / 0.35
    k, dt = 12, 1 / RATE                                            # t = 0.60 s, delayed to 0.57 s
    w = (t[k] - 0.03 - t[k - 1]) / dt                               # 0.4
    l_d = (1 - w) * Lh[11] + w * Lh[12]
    ld11, ld12 = (Lh[12] - Lh[10]) / (2 * dt), (Lh[13] - Lh[11]) / (2 * dt)
    ld_d = (1 - w) * ld11 + w * ld12
    sc = np.ones((len(model.muscles), 2))
    sc[model.muscle_names.index("BicepsBrachii1")] = [1.5, 0.5]
    L0 = np.array([m.L0 for m in model.muscles])
    V0 = np.array([m.V0 for m in model.muscles])
    by_hand = 0.8 * sc[:, 0] * (l_d - l_ref) / L0 + 0.08 * sc[:, 1] * ld_d / V0
    np.testing.assert_allclose(rx.term[k], by_hand, rtol=1e-9, atol=1e-12)
    assert np.abs(by_hand).max() > 0.01                             # a real contribution at that frame
    np.testing.assert_allclose(ch.activation["min_norm+reflex"][k],
                               np.clip(ch.activation["min_norm"][k] + by_hand, 0, 1), atol=1e-12)
    # the reflex disabled in the case: one line
    raw["reflex"]["enabled"] = False
    p.write_text(yaml.safe_dump(raw))
    from pilotsim.errors import CaseError

    with pytest.raises(CaseError, match="reflex is disabled"):
        chain_along(load_case(str(p)), model, t[:4], Q[:4], objectives=["min_norm"])


ILLUSTRATION = "illustration of the mechanism (tests), not a physiological value"


def test_gain_schedule_along_the_tracked_motion(truth):
    """track --chain with a gain schedule: K(tau) of the grip-point path's tau on the TLAM and reflex
    contributions (pilotsim.stages.gain_schedule). Known answers on the true rigid-rotation motion:
    a constant K = c gives a0 + c (a - a0) and a0 + c (a - a0 + a_r); a two-knot schedule gives the
    interpolated K at the measured tau, the rest gain where tau is undefined (the turning frame);
    no schedule: the chain of the fixture to 1e-12."""
    import dataclasses

    from pilotsim.case.schema import GainScheduleSpec, RecordingSpec
    from pilotsim.stages.markers import chain_along

    case, model, t, Q = truth["case"], truth["model"], truth["t"], truth["Q"]
    rec = RecordingSpec(file="x.c3d", tlam_variants={"cc": {"tlam_level": 0.1}}, reflex=True)

    def with_(sched):
        spec = case.spec.model_copy(update={"recording": rec, "gain_schedule": None if sched is None else
                                            GainScheduleSpec(variable="tau", source=ILLUSTRATION, **sched)})
        return dataclasses.replace(case, spec=spec)

    c0 = chain_along(with_(None), model, t, Q)
    np.testing.assert_allclose(c0.activation["min_norm"], truth["chain"].activation["min_norm"], atol=1e-12)
    a0, a = c0.info["baseline"]["min_norm"], c0.activation["min_norm+cc"]
    a_r = c0.info["reflex"].term
    assert np.abs(a - a0).max() > 1e-3 and np.abs(a_r).max() > 1e-3
    c1 = chain_along(with_({"table": [[-1.0, 0.6]]}), model, t, Q)
    np.testing.assert_allclose(c1.activation["min_norm+cc"], a0 + 0.6 * (a - a0), atol=1e-12)
    np.testing.assert_allclose(c1.activation["min_norm+cc+reflex"], np.clip(a0 + 0.6 * (a - a0 + a_r), 0, 1),
                               atol=1e-12)
    np.testing.assert_allclose(c1.activation["min_norm+reflex"], np.clip(a0 + 0.6 * a_r, 0, 1), atol=1e-12)
    c2 = chain_along(with_({"table": [[-0.6, 0.5], [-0.15, 1.4]]}), model, t, Q)
    g = c2.info["gain_schedule"]
    tau = c2.info["tau"].tau_s
    fin = np.isfinite(tau)
    assert (~fin).sum() >= 1 and ((tau > -0.6) & (tau < -0.15)).sum() >= 2   # undefined at the turn
    np.testing.assert_allclose(g.gain[fin], np.interp(tau[fin], [-0.6, -0.15], [0.5, 1.4]), atol=1e-15)
    np.testing.assert_allclose(g.gain[~fin], 0.5, atol=1e-15)     # rest gain: saturation towards tau -> -inf
    np.testing.assert_allclose(c2.activation["min_norm+cc"], a0 + g.gain[:, None] * (a - a0), atol=1e-12)
    # the command: the line, K(t), the table and the source in marker_chain
    from pilotsim.io.hdf5 import read_stage

    cf = _case_file(truth, "sched.yaml")
    out = truth["dir"] / "sched.h5"
    r = _cli("track", str(cf), "--chain", "--every", "4", "--out", str(out), "--set",
             f"gain_schedule={{variable: tau, table: [[-0.6, 0.5], [-0.15, 1.4]], source: '{ILLUSTRATION}'}}")
    assert r.exit_code == 0, r.output
    assert "gain schedule K(tau) of the grip-point path" in r.output and ILLUSTRATION in r.output
    ch = read_stage(out, "marker_chain")
    assert ch["_attrs"]["gain_schedule_source"] == ILLUSTRATION
    assert ch["gain_schedule"]["_attrs"]["source"] == ILLUSTRATION
    K = np.asarray(ch["gain_schedule"]["gain"])
    tau_h5 = np.asarray(ch["tau"])
    np.testing.assert_allclose(K, np.where(np.isfinite(tau_h5), np.interp(tau_h5, [-0.6, -0.15], [0.5, 1.4]), 0.5),
                               atol=1e-15)


def test_hand_load_in_the_marker_driven_chain(truth):
    """recording.hand_load: a known force and moment on the hand enter the inverse dynamics; the
    motor-joint torques change by -J_theta^T [F; M] (J_theta: the grip point's and the hand's
    rotation's Jacobians with respect to the motor angles on the constraint manifold, computed here
    by central differences along the manifold's tangent basis) to 1e-9. The CLI run on the
    model-made recording writes the loaded torques and the load."""
    import dataclasses

    from scipy.linalg import null_space

    from pilotsim.case.schema import RecordingSpec
    from pilotsim.io.hdf5 import read_stage
    from pilotsim.stages.inverse import _free_arm, angle_jacobian
    from pilotsim.stages.markers import chain_along

    case, model = truth["case"], truth["model"]
    t, Q = truth["t"], truth["Q"]
    F, Mo = np.array([3.0, -5.0, -40.0]), np.array([0.4, -1.2, 0.7])
    rec = RecordingSpec(file="x.c3d", hand_load={"force_n": F.tolist(), "moment_n_m": Mo.tolist()})
    cl = dataclasses.replace(case, spec=case.spec.model_copy(update={"recording": rec}))
    c0 = chain_along(case, model, t, Q)
    c1 = chain_along(cl, model, t, Q)
    s = _free_arm(model)
    h = 1e-6
    for j, q in list(enumerate(Q))[::3]:
        N = null_space(s.C(q))
        Th = angle_jacobian(s, q) @ N                         # d theta = Th dz (square)
        dp = np.array([(s.point(q + h * n, model.grip_body, model.grip_point)
                        - s.point(q - h * n, model.grip_body, model.grip_point)) / (2 * h) for n in N.T]).T
        dw = np.array([Rotation.from_matrix(s.pose(q + h * n, model.grip_body)[1]
                                            @ s.pose(q - h * n, model.grip_body)[1].T).as_rotvec() / (2 * h)
                       for n in N.T]).T
        J_theta_p, J_theta_w = dp @ np.linalg.inv(Th), dw @ np.linalg.inv(Th)
        expected = -(J_theta_p.T @ F + J_theta_w.T @ Mo)
        np.testing.assert_allclose(c1.torque[j] - c0.torque[j], expected, rtol=0,
                                   atol=1e-9 * max(1.0, np.abs(expected).max()))
        assert np.abs(expected).max() > 1.0
    s.close_solver()
    assert c1.info["hand_load"].body == model.grip_body
    # the command on the model-made recording: HDF5 torques are those of the loaded chain on its IK
    cf = _case_file(truth, "load.yaml", hand_load={"force_n": F.tolist(), "moment_n_m": Mo.tolist()})
    out = truth["dir"] / "load.h5"
    r = _cli("track", str(cf), "--chain", "--every", "4", "--out", str(out))
    assert r.exit_code == 0, r.output
    assert "hand load (recording.hand_load) on hand" in r.output
    ik, ch = read_stage(out, "marker_ik"), read_stage(out, "marker_chain")
    np.testing.assert_allclose(np.asarray(ch["hand_load"]["force"]), F)
    c_free = chain_along(case, model, np.asarray(ik["time"]), np.asarray(ik["q"]))
    c_load = chain_along(cl, model, np.asarray(ik["time"]), np.asarray(ik["q"]))
    np.testing.assert_allclose(np.asarray(ch["torque"]), c_load.torque, atol=1e-9)
    assert np.abs(c_load.torque - c_free.torque).max() > 1.0
    # bad input: one line naming the file and the key, exit 2, nothing written
    bad = truth["dir"] / "bad_load.h5"
    r = _cli("track", str(cf), "--chain", "--set", "recording.hand_load={body: nobody, point: grip}",
             "--out", str(bad))
    _one_line_error(r, bad, "load.yaml", "recording.hand_load.body", "nobody")
    r = _cli("track", str(cf), "--chain", "--set", "recording.hand_load={body: hand, point: nopoint}",
             "--out", str(bad))
    _one_line_error(r, bad, "load.yaml", "recording.hand_load.point", "nopoint")
    r = _cli("track", str(cf), "--chain", "--set", "recording.hand_load={force_n: [0, 0, .nan]}", "--out", str(bad))
    _one_line_error(r, bad, "load.yaml", "recording.hand_load.force_n")
    r = _cli("track", str(cf), "--chain", "--set", "recording.hand_load={body: hand}", "--out", str(bad))
    _one_line_error(r, bad, "load.yaml", "recording.hand_load", "both or neither")


def test_six_body_limb_refuses_per_segment_scaling(truth):
    """Per-segment scaling exists for the 4-body arm only: the 6-body case refuses it (and the
    marker IK, which does not support bushing joints) with one line before anything is read."""
    import yaml

    raw = yaml.safe_load((ROOT / "cases" / "collective_left_p50_6body.yaml").read_text())
    raw["recording"] = {"file": "task.c3d", "markers": {"ACRO": "acromion"},
                        "scaling": {"mode": "per_segment", "segments": [{"recorded": ["ACRO", "EPIC"],
                                                                         "model": ["acromion", "lateral_elbow"]}]}}
    cf = truth["dir"] / "six.yaml"
    cf.write_text(yaml.safe_dump(raw, sort_keys=False))
    out = truth["dir"] / "six.h5"
    r = _cli("track", str(cf), "--out", str(out))
    _one_line_error(r, out, "six.yaml", "recording.scaling.mode", "4-body arm only")
    r = _cli("track", str(cf), "--out", str(out), "--set", "recording.scaling.mode=uniform")
    _one_line_error(r, out, "six.yaml", "bushing joints")


def test_hand_load_from_the_recordings_channels(truth):
    """recording.hand_load with analog channels (a load cell) in the lab frame: the force and moment
    f(t) x [F; M] (lab components = R_LAB [F; M]) of a model-made C3D, rotated back by the
    registration, give torque changes f(t_k) x those of the constant seat-frame load [F; M] on the
    same tracked motion (the C3D stores float32: 1e-5 relative)."""
    import dataclasses

    from pilotsim.case.schema import RecordingSpec
    from pilotsim.io.hdf5 import read_stage
    from pilotsim.stages.markers import chain_along

    d = truth["dir"]
    F, Mo = np.array([2.0, -4.0, -30.0]), np.array([0.3, -0.9, 0.5])
    fa = 2000.0
    ta = np.arange(len(truth["t"]) * int(fa / RATE)) / fa
    f = 0.5 + 0.5 * np.sin(2 * np.pi * ta / T_S)                   # 0..1, time-varying
    Fl, Ml = R_LAB @ F, R_LAB @ Mo
    ch = {f"F{a}": 10.0 * f * Fl[i] for i, a in enumerate("xyz")}  # channel unit 0.1 N: channel_scale 0.1
    ch.update({f"M{a}": 10.0 * f * Ml[i] for i, a in enumerate("xyz")})
    write_c3d(d / "loadcell.c3d", truth["X"], list(MARKERS) + list(TRUNK), RATE, ch, fa)
    hl = {"force_channels": ["Fx", "Fy", "Fz"], "moment_channels": ["Mx", "My", "Mz"], "channel_scale": 0.1,
          "frame": "lab"}
    cf = _case_file(truth, "loadcell.yaml", file="loadcell.c3d", emg={}, hand_load=hl)
    out = d / "loadcell.h5"
    r = _cli("track", str(cf), "--chain", "--every", "3", "--out", str(out))
    assert r.exit_code == 0, r.output
    assert "from the recording's channels" in r.output
    ik, res = read_stage(out, "marker_ik"), read_stage(out, "marker_chain")
    t, q = np.asarray(ik["time"]), np.asarray(ik["q"])
    fk = 0.5 + 0.5 * np.sin(2 * np.pi * t / T_S)
    np.testing.assert_allclose(np.asarray(res["hand_load"]["force"]), fk[:, None] * F, rtol=1e-5, atol=1e-5)
    case, model = truth["case"], truth["model"]
    cl = dataclasses.replace(case, spec=case.spec.model_copy(update={"recording": RecordingSpec(
        file="x.c3d", hand_load={"force_n": F.tolist(), "moment_n_m": Mo.tolist()})}))
    c_free, c_const = chain_along(case, model, t, q), chain_along(cl, model, t, q)
    dc = np.asarray(res["torque"]) - c_free.torque
    np.testing.assert_allclose(dc, fk[:, None] * (c_const.torque - c_free.torque), rtol=0,
                               atol=1e-5 * np.abs(c_const.torque - c_free.torque).max())
    assert np.ptp(fk) > 0.5
    # a missing load channel, and lab components without a registration: one line, nothing written
    bad = d / "bad_lc.h5"
    r = _cli("track", str(cf), "--chain", "--set", "recording.hand_load.force_channels=[Fx, Fy, Nope]",
             "--out", str(bad))
    _one_line_error(r, bad, "loadcell.c3d", "Nope")
    r = _cli("track", str(cf), "--chain", "--set", "recording.registration=null", "--out", str(bad))
    _one_line_error(r, bad, "loadcell.yaml", "recording.hand_load.frame")
