"""Time-domain (Exudyn, nonlinear, reflex on) vs linear BDFT on the default collective case
(issue 5: within 1 dB and 5 degrees over 2-8 Hz at the docs/methods.md amplitude 0.399 m/s^2)."""
import math

import numpy as np
import pytest

from pilotsim.case.load import load_case
from pilotsim.stages.direct import sine_run
from pilotsim.stages.impedance import impedance_at
from pilotsim.stages.inverse import operating_point

A = 0.0101 * (2 * math.pi) ** 2  # docs/methods.md 5: 0.0101 m displacement amplitude at 1 Hz


@pytest.fixture(scope="module")
def op():
    return operating_point(load_case("cases/collective_left_p50.yaml"))


def _check(op, freqs, duration):
    _, _, H_lin = impedance_at(op, freqs_hz=freqs)
    for f, hl in zip(freqs, H_lin):
        r = sine_run(op, "z", f, A, duration_s=duration, settle_s=duration - 3.0, dt_s=1e-3)
        assert r.settled, f"transient not settled at {f} Hz"
        ht = r.H[0]
        assert abs(20 * math.log10(abs(ht) / abs(hl))) < 1.0, f"{f} Hz"
        assert abs(math.degrees(np.angle(ht / hl))) < 5.0, f"{f} Hz"


def test_time_domain_matches_linear_two_frequencies(op):
    _check(op, [3.0, 6.0], duration=6.0)


@pytest.mark.slow
def test_time_domain_matches_linear_2_to_8_hz(op):
    _check(op, [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0], duration=10.0)
