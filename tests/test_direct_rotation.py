"""Direct runs with rotational seat motion (roll, pitch, yaw; issue 15) against the linear model.

The backend drives a cockpit body (every base attachment) through the seat angle theta(t) about
the seat axis through ``direct.rotation_point_m``; gravity stays inertial, so it turns in the seat
frame. The linear model linearises the same motion (Euler load -M r_w alpha about the same point
plus the gravity tilt, pilotsim.stages.linear). Reference case: ``cases/lever_antagonist.yaml``
(fast: two muscles, lever hinge about the seat y axis at the origin) with gravity switched on
here, so that the tilt term is exercised, and a rotation point away from the hinge.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from pilotsim.backend.exudyn_backend import Excitation, periodic_double_integral
from pilotsim.case.load import load_case
from pilotsim.case.schema import DirectSpec, MultisineSpec, SweepSpec
from pilotsim.errors import CaseError, ModelError
from pilotsim.stages import direct
from pilotsim.stages.equilibrium import fixed_activation_point
from pilotsim.stages.impedance import equilibrium_multipliers
from pilotsim.stages.linear import frequency_response, linearize

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "lever_antagonist.yaml"
#: a seat point away from the lever hinge (the origin): the Euler load then has a lever arm
POINT = [0.15, 0.05, -0.25]


@pytest.fixture(scope="module")
def op():
    return fixed_activation_point(load_case(CASE, ["gravity_m_s2=[0.0,0.0,-9.81]"]))


def _lm(op, point=None):
    s = op.build()
    q = s.get_q()
    return linearize(s, q, equilibrium_multipliers(s, q), rotation_point=point)


def test_cockpit_follows_the_seat_angle_and_outputs_are_seat_frame(op):
    """The cockpit turns exactly by theta(t) = -A/w^2 sin(w t) about the axis; the stored poses are
    in the seat frame (the built posture at t = 0, small relative motion afterwards)."""
    A, f = 2.0, 2.0
    exc = Excitation(kind="sine", direction=np.array([0.0, 1.0, 0.0]), amplitude=A, freq_hz=f, rotational=True,
                     point=np.array(POINT))
    s = op.build(excitation=exc)
    out = s.simulate(1.0, 1e-3)
    t = out["t"]
    th = Rotation.from_matrix(out["cockpit_R"]).as_rotvec()
    w = 2 * math.pi * f
    np.testing.assert_allclose(th[:, 1], -A / w ** 2 * np.sin(w * t), atol=1e-12)
    assert np.abs(th[:, [0, 2]]).max() < 1e-12
    k = list(s.bodies).index("inceptor")
    np.testing.assert_allclose(out["body_pos"][0, k], s.com["inceptor"], atol=1e-12)
    np.testing.assert_allclose(out["body_rot"][0, k], s.R_ref["inceptor"], atol=1e-12)
    # relative to the seat the lever moves far less than the seat turns (it starts at rest in the seat)
    ang = direct.lever_angle_history(out, s)[:, 0]
    assert np.abs(ang).max() < 0.5 * A / w ** 2


@pytest.mark.parametrize("freq", [0.7, 3.0])
def test_pitch_matches_linear_with_gravity_tilt_and_offset_point(op, freq):
    """Pitch about a point off the hinge, gravity on: at 0.7 Hz the gravity tilt (theta = alpha/s^2)
    dominates the response, at 3 Hz the Euler load; within 1 % / 1 deg of the linear model, as the
    translational lever_antagonist test. Without the tilt term the linear model is far off at 0.7 Hz
    (12 %: so the test sees gravity turning)."""
    lm = _lm(op, POINT)
    r = direct.sine_run(op, "pitch", freq, 1.0, duration_s=6.0, settle_s=3.0, dt_s=1e-3,
                        rotation_point=POINT)
    H = frequency_response(lm, [freq], input_axis="pitch")[0]
    assert r.settled.all()
    assert abs(abs(r.H[0]) / abs(H) - 1) < 0.01, (r.H[0], H)
    assert abs(np.degrees(np.angle(r.H[0] / H))) < 1.0
    if freq < 1:
        H_notilt = frequency_response(lm, [freq], input_axis="pitch", gravity_tilt=False)[0]
        assert abs(abs(r.H[0]) / abs(H_notilt) - 1) > 0.05  # 12 % measured, tolerance 1 %
    assert r.settings["rotation_point_x_m"] == POINT[0]


def test_rotation_point_matters(op):
    """The same pitch about the origin (the hinge) and about POINT give different responses, and
    each matches the linear model about its own point."""
    r0 = direct.sine_run(op, "pitch", 3.0, 1.0, duration_s=5.0, settle_s=3.0)
    H0 = frequency_response(_lm(op), [3.0], input_axis="pitch")[0]
    HP = frequency_response(_lm(op, POINT), [3.0], input_axis="pitch")[0]
    assert abs(abs(r0.H[0]) / abs(H0) - 1) < 0.01
    assert abs(abs(HP) / abs(H0) - 1) > 0.05


def test_rotational_multisine_matches_linear(op):
    """Rotational multisine (seat angle = periodic double integral, theta(0) = 0): H1 on the lines
    within 1 % / 1 deg of the linear model, coherence ~1. At RMS 0.1 rad/s^2 (measured: <= 0.3 %,
    0.1 deg); at RMS 1 rad/s^2 the errors are 10x larger, alternating in sign over the lines: the
    nonlinear run's intermodulation (they scale with the amplitude), not a bias."""
    spec = MultisineSpec(axis="pitch", rms_rad_s2={"pitch": 0.1}, duration_s=20.0, band_hz=[1.0, 6.0])
    res = direct.multisine_run(op, spec, direct=DirectSpec(rotation_point_m=POINT))
    H = frequency_response(_lm(op, POINT), res.freq_hz, input_axis="pitch")
    assert res.coherence.min() > 0.999
    assert np.abs(np.abs(res.H[0]) / np.abs(H) - 1).max() < 0.01
    assert np.abs(np.degrees(np.angle(res.H[0] / H))).max() < 1.0


def test_periodic_double_integral():
    from pilotsim.stages.identify import design_multisine

    dt = 1e-3
    _, u, _ = design_multisine((1.0, 7.5), 1.0, duration_s=4.0, dt_s=dt, seed=3)
    a, th, om = periodic_double_integral(u, dt)
    w0 = om[0]
    assert abs(th[0]) < 1e-15 and abs(np.sqrt(np.mean(a ** 2)) - 1.0) < 1e-12
    # the same lines' magnitudes (a time shift), theta'' = a (second difference, O(dt^2))
    np.testing.assert_allclose(np.abs(np.fft.rfft(a)), np.abs(np.fft.rfft(u)), atol=1e-9)
    d2 = (np.roll(th, -1) - 2 * th + np.roll(th, 1)) / dt ** 2
    assert np.abs(d2 - a).max() < 1e-3 * np.abs(a).max()
    assert abs(w0 - (th[1] - th[-1]) / (2 * dt)) < 1e-4
    np.testing.assert_allclose(om, (np.roll(th, -1) - np.roll(th, 1)) / (2 * dt), atol=1e-4)
    with pytest.raises(ValueError, match="mean"):
        periodic_double_integral(u + 1.0, dt)


def test_rotational_errors(op):
    with pytest.raises(CaseError, match="rotation_amplitude_rad_s2"):
        direct.sweep_amplitude(SweepSpec(axis="roll"))
    assert direct.sweep_amplitude(SweepSpec(axis="roll", rotation_amplitude_rad_s2=2.0)) == 2.0
    assert direct.sweep_amplitude(SweepSpec(axis="z", amplitude_m_s2=0.4)) == 0.4
    with pytest.raises(CaseError, match="'spin' is not a seat axis"):
        direct.sine_run(op, "spin", 3.0, 0.4, duration_s=3.0, settle_s=1.0)
    with pytest.raises(CaseError, match="rms_rad_s2"):
        direct.multisine_run(op, MultisineSpec(axis="yaw"))
    delayed = dataclasses.replace(op, reflex_delay_s=0.02)
    with pytest.raises(ModelError, match="delayed reflex"):
        direct.sine_run(delayed, "roll", 3.0, 1.0, duration_s=3.0, settle_s=1.0)


def test_cli_rotational_sweep(tmp_path):
    from pilotsim.cli import main
    from pilotsim.io.hdf5 import read_stage

    r = CliRunner().invoke(main, ["sweep", str(CASE), "--axis", "pitch", "--no-progress"])
    assert r.exit_code == 2 and "sweep.rotation_amplitude_rad_s2: required" in r.output
    assert str(CASE) in r.output and "Traceback" not in r.output
    out = tmp_path / "r.h5"
    r = CliRunner().invoke(main, ["sweep", str(CASE), "--axis", "pitch", "--freqs", "3", "--workers", "1",
                                  "--no-progress", "--out", str(out), "--set", "sweep.rotation_amplitude_rad_s2=1",
                                  "--set", "sweep.duration_s=4", "--set", "sweep.settle_s=2",
                                  "--set", "direct.spectral_radius=0.9"])
    assert r.exit_code == 0, r.output
    assert "rad/s^2" in r.output
    g = read_stage(out, "sweep")
    assert g["_attrs"]["axis"] == "pitch" and g["_attrs"]["amplitude_rad_s2"] == 1.0
    assert g["_attrs"]["solver_spectral_radius"] == 0.9


@pytest.mark.parametrize("rotational", [False, True])
def test_coordinate_channels_equal_exudyn_sensors(op, rotational):
    """The default output path (one node-coordinate sensor per body; poses, lever rotation and muscle
    lengths in numpy) gives Exudyn's own sensor values (Position, RotationMatrix, Distance)."""
    kw = dict(rotational=True, point=np.array(POINT)) if rotational else {}
    exc = Excitation(kind="sine", direction=np.array([0.0, 1.0, 0.0] if rotational else [0.0, 0.0, 1.0]),
                     amplitude=2.0, freq_hz=3.0, **kw)
    a = op.build(excitation=exc).simulate(0.5, 1e-3)
    b = op.build(excitation=exc).simulate(0.5, 1e-3, channels="sensors")
    np.testing.assert_allclose(a["t"], b["t"], atol=1e-12)
    assert a["grip_force"] is None and b["grip_force"] is None  # the bare lever has no grip
    for k in ("body_pos", "body_rot", "inceptor_R", "muscle_length"):
        np.testing.assert_allclose(a[k], b[k], atol=1e-10, err_msg=k)


def test_integrator_settings_reach_exudyn(op):
    """Case ``direct:`` settings change the integration as documented: Newmark (beta 1/4, gamma 1/2)
    and TrapezoidalIndex2 are the trapezoidal rule, i.e. generalized-alpha at rho_inf = 1 (about the
    same response); rho_inf = 0 damps numerically (a different response at a coarse step); a looser
    Newton tolerance needs fewer iterations. Bare lever, 3 Hz pitch, dt 10 ms."""
    def H(**kw):
        r = direct.sine_run(op, "pitch", 3.0, 1.0, duration_s=5.0, settle_s=3.0, dt_s=1e-2,
                            solver=DirectSpec(**kw))
        return r.H[0], r.settings["newton_per_step"]
    h1, _ = H(spectral_radius=1.0)
    hn, _ = H(integrator="newmark")
    ht, _ = H(integrator="trapezoidal_index2")
    h0, _ = H(spectral_radius=0.0)
    h8, _ = H()
    # measured: Newmark = rho_inf 1 to round-off; TrapezoidalIndex2 (velocity-level constraints, the
    # seat angle's rate drives the cockpit) 0.3 % off at this coarse step; rho_inf 0 / 0.8 differ
    assert abs(hn / h1 - 1) < 1e-6 and abs(ht / h1 - 1) < 1e-2
    assert abs(h0 / h1 - 1) > 1e-3 and abs(h8 / h1 - 1) > 1e-5
    _, n_tight = H(newton_rel_tol=1e-8)
    _, n_loose = H(newton_rel_tol=1e-3)
    assert n_loose < n_tight


@pytest.mark.parametrize("key, value", [("direct.spectral_radius", "2"), ("direct.integrator", "rk4"),
                                        ("direct.newton_rel_tol", "0"), ("direct.rotation_point_m", "[0,0]"),
                                        ("sweep.rotation_amplitude_rad_s2", "-1"),
                                        ("multisine.rms_rad_s2", "{x: 1}")])
def test_bad_direct_keys_are_one_line_errors(key, value, tmp_path):
    from pilotsim.cli import main

    out = tmp_path / "r.h5"
    r = CliRunner().invoke(main, ["sweep", str(CASE), "--no-progress", "--out", str(out), "--set", f"{key}={value}"])
    assert r.exit_code == 2, r.output
    err = [ln for ln in r.output.splitlines() if ln.startswith("Error")]
    assert len(err) == 1 and key.split(".")[0] in err[0] and "Traceback" not in r.output
    assert not out.exists()
