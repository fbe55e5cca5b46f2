"""Time-domain (Exudyn, nonlinear, reflex on) vs linear BDFT on the default collective case
(issue 5: within 1 dB and 5 degrees over 2-8 Hz at the docs/methods.md amplitude 0.399 m/s^2),
and with rotational seat motion (issue 15: roll, pitch, yaw about the seat origin, the linear
stage's rotation centre, at 1 rad/s^2, within the same 1 dB / 5 deg; the cyclic case too)."""
import math

import numpy as np
import pytest

from pilotsim.case.load import load_case
from pilotsim.stages.direct import sine_run
from pilotsim.stages.impedance import impedance_at
from pilotsim.stages.inverse import operating_point

A = 0.0101 * (2 * math.pi) ** 2  # docs/methods.md 5: 0.0101 m displacement amplitude at 1 Hz
#: rotational test amplitude [rad/s^2]: small (seat angle 2.8 mrad at 3 Hz, 25 mrad at 1 Hz) so
#: that the nonlinear run stays in the linear range; not a published value (a test setting)
ALPHA = 1.0
#: the translational test's tolerance (issue 5), used for the rotations too
TOL_DB, TOL_DEG = 1.0, 5.0


@pytest.fixture(scope="module")
def op():
    return operating_point(load_case("cases/collective_left_p50.yaml"))


@pytest.fixture(scope="module")
def op_cyclic():
    return operating_point(load_case("cases/cyclic_right_neutral.yaml"))


def _check(op, freqs, duration, axis="z", amp=A):
    _, _, H_lin = impedance_at(op, freqs_hz=freqs, axis=axis)
    for f, hl in zip(freqs, H_lin):
        r = sine_run(op, axis, f, amp, duration_s=duration, settle_s=duration - 3.0, dt_s=1e-3)
        assert r.settled, f"transient not settled at {f} Hz"
        ht = r.H[0]
        assert abs(20 * math.log10(abs(ht) / abs(hl))) < TOL_DB, f"{axis} {f} Hz"
        assert abs(math.degrees(np.angle(ht / hl))) < TOL_DEG, f"{axis} {f} Hz"


def test_time_domain_matches_linear_two_frequencies(op):
    _check(op, [3.0, 6.0], duration=6.0)


def test_time_domain_matches_linear_roll_3hz(op):
    """Quick rotational check: roll at 3 Hz (measured 2026-12-17: -0.06 dB, -4.1 deg, as z: -0.06 dB,
    -4.3 deg; the phase gap is the linear/direct gap of the translational runs, not the rotation)."""
    _check(op, [3.0], duration=6.0, axis="roll", amp=ALPHA)


@pytest.mark.slow
@pytest.mark.parametrize("axis", ["roll", "pitch", "yaw"])
def test_time_domain_matches_linear_rotations(op, axis):
    _check(op, [2.0, 3.0, 6.0], duration=10.0, axis=axis, amp=ALPHA)


@pytest.mark.slow
def test_cyclic_rotations_match_linear(op_cyclic):
    """Right arm on the cyclic, roll and pitch seat rotation; both stick axes (first: roll)."""
    for axis in ("roll", "pitch"):
        _, _, H_lin = impedance_at(op_cyclic, freqs_hz=[2.0, 4.0], axis=axis)
        from pilotsim.stages.linear import frequency_response  # noqa: F401 (same model, both outputs below)
        for f, hl in zip([2.0, 4.0], H_lin):
            r = sine_run(op_cyclic, axis, f, ALPHA, duration_s=8.0, settle_s=5.0, dt_s=1e-3)
            assert r.settled.all(), f"{axis} {f} Hz"
            assert abs(20 * math.log10(abs(r.H[0]) / abs(hl))) < TOL_DB, f"{axis} {f} Hz"
            assert abs(math.degrees(np.angle(r.H[0] / hl))) < TOL_DEG, f"{axis} {f} Hz"


@pytest.mark.slow
def test_time_domain_matches_linear_2_to_8_hz(op):
    _check(op, [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0], duration=10.0)


def test_coordinate_channels_equal_exudyn_sensors_arm(op):
    """The default output path (node coordinates -> poses, lever rotation, muscle lengths in numpy)
    equals Exudyn's own sensors on the arm too (25 muscles, some on the base, a weld grip), for a
    rotational run about a point off the origin."""
    from pilotsim.backend.exudyn_backend import Excitation

    exc = Excitation(kind="sine", direction=np.array([1.0, 0.0, 0.0]), amplitude=ALPHA, freq_hz=3.0,
                     rotational=True, point=np.array([0.1, 0.2, 0.3]))
    a = op.build(excitation=exc).simulate(0.3, 1e-3)
    b = op.build(excitation=exc).simulate(0.3, 1e-3, channels="sensors")
    for k in ("t", "body_pos", "body_rot", "inceptor_R", "muscle_length", "grip_force"):
        np.testing.assert_allclose(a[k], b[k], atol=1e-9, err_msg=k)
