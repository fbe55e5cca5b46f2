"""Direct (time-domain) stage: sine runs, activation ramps, multisine identification, parallel
sweep, CLI. Reference case: ``cases/lever_antagonist.yaml`` (bare lever held by two muscles at
activation 0.2, no gravity, no reflex), whose linear model comes from pilotsim.stages.linear."""
from __future__ import annotations

import dataclasses
import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from pilotsim.case.load import load_case
from pilotsim.case.schema import MultisineSpec, SweepSpec
from pilotsim.errors import CaseError
from pilotsim.stages import direct
from pilotsim.stages.equilibrium import fixed_activation_point
from pilotsim.stages.linear import equivalent_impedance, frequency_response, linearize

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "lever_antagonist.yaml"



@pytest.fixture(scope="module")
def op():
    return fixed_activation_point(load_case(CASE))


@pytest.fixture(scope="module")
def lm(op):
    s = op.build()
    q, lam = s.solve_static()
    return linearize(s, q, lam)


# ------------------------------------------------------------------ lever angles
def test_lever_angle_history_recovers_hinge_rotation(op):
    s = op.build()
    axis = np.asarray(s.inceptor.axes[0])
    angles = np.array([-0.3, -0.01, 0.0, 0.02, 0.5])
    R = np.stack([Rotation.from_rotvec(a * axis).as_matrix() @ s.R_ref["inceptor"] for a in angles])
    got = direct.lever_angle_history({"inceptor_R": R}, s)
    np.testing.assert_allclose(got[:, 0], angles, atol=1e-12)
    # at the operating point the angle is zero
    assert abs(direct.lever_angles_at(s, s.get_q())[0]) < 1e-12


# ------------------------------------------------------------------ sine run vs linear
def test_sine_3hz_matches_linear(op, lm):
    """3 Hz vertical, A = 0.4 m/s^2, 10 s, dt 1 ms: amplitude within 1 %, phase within 1 deg."""
    r = direct.sine_run(op, "z", 3.0, 0.4, duration_s=10.0, settle_s=4.0, dt_s=1e-3)
    H_lin = frequency_response(lm, [3.0], input_axis="z")[0]
    assert abs(abs(r.H[0]) / abs(H_lin) - 1) < 0.01
    assert abs(np.degrees(np.angle(r.H[0] / H_lin))) < 1.0
    assert r.settled.all()
    # decimated histories: 200 Hz, seat acceleration is the applied sine
    h = r.history
    assert np.allclose(np.diff(h.t), 5e-3)
    np.testing.assert_allclose(h.seat_acc, 0.4 * np.sin(2 * np.pi * 3.0 * h.t), atol=1e-12)
    assert h.muscle_force.shape == (len(h.t), 2) and h.lever_angle.shape == (len(h.t), 1)
    assert r.muscle_names == ["upper", "lower"]


def test_unknown_axis_is_a_case_error(op):
    with pytest.raises(CaseError, match="'spin' is not a seat axis"):
        direct.sine_run(op, "spin", 3.0, 0.4, duration_s=3.0, settle_s=1.0)


def test_reflex_activation_and_muscle_force_balance_the_lever(op):
    """With the reflex on, the reconstructed activation is modulated; at the end of an activation
    ramp (static again) the moment of the muscle forces about the hinge balances the hinge
    spring: an independent check of the reconstructed activation and force channels."""
    opr = dataclasses.replace(op, kp=0.8, kd=0.08)
    r = direct.sine_run(opr, "z", 4.0, 2.0, duration_s=3.0, settle_s=1.0, dt_s=1e-3)
    assert np.ptp(r.history.activation) > 1e-3
    np.testing.assert_allclose(r.history.activation.mean(axis=0), op.activations, atol=0.02)

    h = direct.ramp_run(opr, [direct.ActivationRamp("lower", 0.2, 0.3, 0.5, 0.6)], duration_s=4.0)
    s = opr.build()
    inc = s.inceptor
    axis, pivot = np.asarray(inc.axes[0]), np.asarray(inc.pivot)
    theta = h.lever_angle[-1, 0] + direct.operating_angles(s)[0]  # about the model's reference
    R = Rotation.from_rotvec(h.lever_angle[-1, 0] * axis).as_matrix()
    torque = 0.0
    for i, m in enumerate(op.model.muscles):
        (b0, p0), (b1, p1) = m.path
        ends = []
        for b, p in ((b0, p0), (b1, p1)):
            x = s.now(b, p)
            ends.append(pivot + R @ (x - pivot) if b == "inceptor" else x)
        k = 0 if b0 == "inceptor" else 1
        u = ends[1 - k] - ends[k]
        torque += np.cross(ends[k] - pivot, h.muscle_force[-1, i] * u / np.linalg.norm(u)) @ axis
    spring = -float(inc.stiffness[0]) * (theta + inc.angles0[0] - inc.spring_neutral[0])
    assert abs(h.lever_angle[-1, 0]) > 0.01
    assert abs(torque + spring) < 1e-4 * abs(spring)


# ------------------------------------------------------------------ activation ramp
def test_activation_ramp_reaches_static_solution(op):
    """Upper muscle 0.2 -> 0.4 over t = 1.0-1.1 s: the final lever angle is the static
    equilibrium at activation (0.4, 0.2)."""
    ramp = direct.ActivationRamp("upper", 0.2, 0.4, 1.0, 1.1)
    h = direct.ramp_run(op, [ramp], duration_s=4.0, dt_s=1e-3)
    s = op.build()
    s.set_activations([0.4, 0.2])
    q, _ = s.solve_static()
    theta_static = direct.lever_angles_at(s, q)[0]
    assert abs(theta_static) > 0.05  # a real change
    assert np.all(np.abs(h.lever_angle[h.t < 1.0, 0]) < 1e-9)  # still at the operating point
    assert abs(h.lever_angle[-1, 0] / theta_static - 1) < 1e-4
    np.testing.assert_allclose(h.activation[-1], [0.4, 0.2], atol=1e-9)


# ------------------------------------------------------------------ multisine
#: identification tolerance for f_n and zeta: the lever_antagonist is strongly over-damped
#: (zeta ~ 5), its fast pole (~78 Hz) lies far above the 1-7.5 Hz band, so the fitted J (the
#: s^2 term) is ill-conditioned: a 0.02 % error of H moves f_n and zeta by ~1 %.
FN_ZETA_RTOL = 0.03


def test_multisine_identifies_linear_model(op, lm):
    res = direct.multisine_run(op, MultisineSpec())  # 40 s, 1-7.5 Hz, RMS 1 m/s^2 vertical
    imp = equivalent_impedance(lm)
    H_lin = frequency_response(lm, res.freq_hz, input_axis="z")
    assert res.coherence.min() > 0.999
    np.testing.assert_allclose(res.H[0], H_lin, rtol=2e-3)
    assert abs(res.f_n_hz[0] / imp.f_hz[0] - 1) < FN_ZETA_RTOL
    assert abs(res.zeta[0] / imp.zeta[0] - 1) < FN_ZETA_RTOL
    np.testing.assert_allclose(res.freq_hz, res.excited_hz)


# ------------------------------------------------------------------ sweep
def _spec(freqs, duration=6.0, settle=3.0):
    return SweepSpec(freqs_hz=list(freqs), duration_s=duration, settle_s=settle, amplitude_m_s2=0.4,
                     gravity_ramp_s=0.0)


def test_sweep_two_workers_equals_serial(op):
    spec = _spec([1.5, 3.0, 4.5, 6.0])
    serial = direct.sweep(op, spec, workers=1, progress=False)
    par = direct.sweep(op, spec, workers=2, progress=False)
    assert par.workers == 2 and serial.workers == 1
    np.testing.assert_allclose(par.H, serial.H, rtol=1e-10, atol=0)
    np.testing.assert_array_equal(par.settled, serial.settled)
    np.testing.assert_allclose(par.runs[2].history.lever_angle, serial.runs[2].history.lever_angle,
                               rtol=1e-10, atol=1e-15)


def test_sweep_result_file(op, tmp_path):
    from pilotsim.io.hdf5 import read_stage

    res = direct.sweep(op, _spec([2.0, 5.0]), workers=1, progress=False)
    p = direct.write_sweep(tmp_path / "r.h5", res, op, case_text="name: x\n")
    g = read_stage(p, "sweep")
    np.testing.assert_allclose(g["frequency_hz"], [2.0, 5.0])
    np.testing.assert_allclose(g["lever_rotation"], res.H)
    np.testing.assert_allclose(g["phase_deg"], np.degrees(np.angle(res.H)))
    assert g["lever_angle_rad"].shape == (2, len(res.runs[0].history.t), 1)
    assert g["muscle"] == ["upper", "lower"] and g["settled"].dtype == bool
    assert g["_attrs"]["axis"] == "z"


@pytest.mark.slow
def test_full_sweep_matches_linear(op, lm):
    """1-8 Hz (15 frequencies), 10 s runs, 2 workers: within 1 % / 1 deg of the linear model."""
    spec = SweepSpec(amplitude_m_s2=0.4, gravity_ramp_s=0.0)
    res = direct.sweep(op, spec, workers=2, progress=False)
    H_lin = frequency_response(lm, res.freqs_hz, input_axis="z")
    assert np.all(np.abs(np.abs(res.H[0]) / np.abs(H_lin) - 1) < 0.01)
    assert np.all(np.abs(np.degrees(np.angle(res.H[0] / H_lin))) < 1.0)
    assert res.settled.all()


# ------------------------------------------------------------------ CLI
def test_cli_sweep(tmp_path):
    from pilotsim.cli import main
    from pilotsim.io.hdf5 import read_stage

    out = tmp_path / "res.h5"
    r = CliRunner().invoke(main, ["sweep", str(CASE), "--freqs", "2:3:1", "--amplitude", "0.4", "--workers", "1",
                                  "--out", str(out), "--no-progress", "--set", "sweep.duration_s=6",
                                  "--set", "sweep.settle_s=3"])
    assert r.exit_code == 0, r.output
    assert "|theta/a|" in r.output and "settled" in r.output
    rows = [ln.split() for ln in r.output.splitlines() if ln.strip().startswith(("2.000", "3.000"))]
    assert len(rows) == 2 and all(row[-1] == "yes" for row in rows)
    g = read_stage(out, "sweep")
    np.testing.assert_allclose(1e3 * np.abs(g["lever_rotation"][0]), [float(row[1]) for row in rows], rtol=1e-4)


def test_cli_sweep_default_out_and_errors(tmp_path, monkeypatch):
    from pilotsim.cli import main

    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(main, ["sweep", str(CASE), "--freqs", "3", "--workers", "1", "--no-progress",
                                  "--set", "sweep.duration_s=4", "--set", "sweep.settle_s=2"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "results" / "lever_antagonist" / "results.h5").is_file()
    r = CliRunner().invoke(main, ["sweep", str(CASE), "--axis", "spin", "--no-progress"])
    assert r.exit_code == 2 and "Error: --axis: 'spin' is not a seat axis" in r.output and "Traceback" not in r.output
    r = CliRunner().invoke(main, ["sweep", str(CASE), "--freqs", "8:1:1"])
    assert r.exit_code == 2 and "START:STOP:STEP" in r.output


def test_cli_multisine(tmp_path):
    from pilotsim.cli import main
    from pilotsim.io.hdf5 import read_stage

    out = tmp_path / "res.h5"
    r = CliRunner().invoke(main, ["multisine", str(CASE), "--duration", "20", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "f_n =" in r.output and "zeta =" in r.output
    g = read_stage(out, "multisine")
    assert g["coherence"].min() > 0.99 and g["f_n_hz"][0] > 0
    assert f"f_n = {g['f_n_hz'][0]:.4f} Hz" in r.output


def test_ctrl_c_cancels_sweep_and_keeps_previous_file(tmp_path):
    """SIGINT during a 2-worker sweep asked to replace a previous result (--overwrite): exit 130,
    the previous result file is intact, the worker processes are gone."""
    out = tmp_path / "res.h5"
    from pilotsim.io.hdf5 import Dataset, write_stage

    write_stage(out, "sweep", {"old": Dataset(np.arange(3.0), "m")})
    before = hashlib.sha256(out.read_bytes()).hexdigest()
    cmd = [sys.executable, "-m", "pilotsim", "sweep", str(CASE), "--freqs", "1:8:0.5", "--workers", "2",
           "--out", str(out), "--no-progress", "--set", "sweep.duration_s=60", "--overwrite"]
    # restore the default SIGINT in the child: a test run started in the background of a
    # non-interactive shell inherits SIGINT = ignored, and Python keeps an inherited SIG_IGN
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    kids: list[str] = []
    deadline = time.monotonic() + 60.0
    while len(kids) < 2 and time.monotonic() < deadline and p.poll() is None:  # wait for the pool
        time.sleep(0.5)
        kids = subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True, text=True).stdout.split()
    time.sleep(2.0)  # workers running
    kids = subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True, text=True).stdout.split()
    assert p.poll() is None and len(kids) >= 2, "the sweep's worker processes did not start"
    os.kill(p.pid, signal.SIGINT)
    try:
        _, err = p.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        p.kill()
        raise
    assert p.returncode == 130, err
    assert "Interrupted" in err and "Traceback" not in err
    assert hashlib.sha256(out.read_bytes()).hexdigest() == before
    time.sleep(0.5)
    alive = [k for k in kids if Path(f"/proc/{k}").exists()
             and "Z" not in Path(f"/proc/{k}/stat").read_text().split()[2]]
    assert not alive, f"worker processes still alive: {alive}"


def test_solver_failure_names_stage_time_and_frequency():
    """A run that cannot converge (absurd amplitude, coarse step) is a one-line SolveError naming
    the stage, the frequency and the time reached, with a hint, and nothing on stdout."""
    import contextlib
    import io

    from pilotsim.errors import SolveError

    op = fixed_activation_point(load_case(CASE))
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), pytest.raises(SolveError) as ei:
        direct.sine_run(op, "z", 3.0, 5000.0, duration_s=3.0, settle_s=1.0, dt_s=0.01)
    msg = str(ei.value)
    assert "\n" not in msg
    assert "3 Hz" in msg and "t = " in msg and "try" in msg
    assert "SOLVER FAILED" not in buf.getvalue()


def test_jacobian_refresh_after_the_reflex_transient(op):
    """direct.jacobian_refresh: one more Jacobian (at the end of the reflex start-up transient), no
    more Newton iterations (on the default arm 28 % fewer, docs/methods.md 5.2), the same converged
    response."""
    opr = dataclasses.replace(op, kp=0.8, kd=0.08)
    out = {}
    for refresh in (False, True):
        r = direct.sine_run(opr, "z", 3.0, 0.4, duration_s=4.0, settle_s=2.0, dt_s=5e-3, kd_transient=0.5,
                            t_transient=1.0, solver={"newton_rel_tol": 1e-9, "jacobian_refresh": refresh})
        out[refresh] = (r.H[0], r.history.solver_stats)
    assert out[True][1]["jacobians"] == out[False][1]["jacobians"] + 1
    assert out[True][1]["newton_iterations"] <= out[False][1]["newton_iterations"]
    assert abs(out[True][0] / out[False][0] - 1) < 1e-6
