"""Seated torso/spine model (35 bodies) and the whole-body response stage (issue 10 parts 2, 4).

Layers: counts and identities (bodies, DOF, mass), static equilibrium in gravity (seat force =
weight), frequency-response identities (low-frequency limits, apparent mass = seat element
force, state space = direct solve), and the published comparison (vertical apparent-mass
resonance of seated humans in 4-6 Hz).
"""
from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from scipy.linalg import null_space
from scipy.spatial.transform import Rotation

from pilotsim.model.assembly import build_model, load_model_file
from pilotsim.stages import wholebody as wb

MODEL = "torso_spine_kitazaki1997"
G = 9.81


@pytest.fixture(scope="module")
def seated():
    s = wb.build_seated(MODEL)
    q, lam, res = wb.static_equilibrium(s)
    lin = wb.linearize_seated(s, q, lam, static_residual=res)
    yield s, q, lam, lin
    s.close_solver()


def test_35_bodies_and_dof_count(seated):
    """35 bodies (head, C1-C7, T1-T12, L1-L5, pelvis as the 25th, 8 viscera, buttocks); the
    constraints of docs/methods.md 1.3 remove 25 x 2 (intervertebral AP + lateral) + 8 x 3 (viscera
    rotations) + 4 (buttocks-pelvis) = 78 of 210 coordinates: 132 DOF (the science brief states 79, docs/methods.md 1.3;
    which this constraint list cannot produce; see docs/fullpilot.md)."""
    s, q, _, lin = seated
    names = [b.name for b in s.model.bodies]
    assert len(names) == 35
    assert sum(n.startswith(("C", "T", "L")) and len(n) <= 3 for n in names) == 24
    assert sum(n.startswith("viscera_") for n in names) == 8
    assert {"head", "pelvis", "buttocks"} <= set(names)
    locked = sum(sum(j.locked) for j in s.model.joints if j.type == "generic")
    assert locked == 25 * 2 + 8 * 3 + 4
    d = s.dof()
    assert d["degreeOfFreedom"] == 6 * 35 - locked == 132
    assert d["redundantConstraints"] == 0
    assert null_space(s.C(q)).shape[1] == lin.dof == 132


def test_total_mass_is_sum_of_bodies_and_of_the_bruno_levels(seated):
    s, _, _, lin = seated
    mf, _ = load_model_file(MODEL)
    total_file = sum(b.mass_kg for b in mf.bodies)
    assert lin.total_mass == pytest.approx(sum(b.mass for b in s.model.bodies), rel=1e-12)
    assert lin.total_mass == pytest.approx(total_file, rel=1e-5)  # file rounded to 6 digits
    # the viscera, neck and buttocks shares are split off the Bruno 2015 level masses, so the sum
    # is Bruno's pelvis + L5..T1 + head_neck (../shared/reference tables), scaled by 73.0/77.97
    bruno = 8.3429 + 2.1966 + 2.0845 + 2.0278 + 1.9758 + 2.0128 + 1.9864 + 1.6049 + 1.5490 + 1.3016 \
        + 1.2259 + 1.2660 + 1.1356 + 1.1680 + 1.0469 + 1.1314 + 0.9492 + 0.89347 + 5.4132
    assert lin.total_mass == pytest.approx(bruno * 73.0 / 77.97, rel=1e-5)


def test_static_equilibrium_seated_in_gravity(seated):
    s, q, lam, lin = seated
    scale = np.abs(s.forces(q)).max()
    assert lin.static_residual < 1e-8 * scale
    assert np.abs(s.phi(q)).max() < 1e-10
    # the seat pan carries the whole weight, no shear
    F = wb.seat_element_force(s, q)
    assert F[2] == pytest.approx(lin.total_mass * G, rel=1e-8)
    assert np.abs(F[:2]).max() < 1e-6 * F[2]
    # upright: the head settles by less than 3 cm, no level rotates by more than 3 deg
    c, _ = s.pose(q, "head")
    assert np.linalg.norm(c - s.com["head"]) < 0.03
    for j in s.model.joints:
        if j.type == "generic" and j.name.startswith("iv_"):
            ang = np.linalg.norm(Rotation.from_matrix(s.relative_rotation(q, j.parent, j.child)).as_rotvec())
            assert math.degrees(ang) < 3.0, j.name
    # stable in gravity: the reduced stiffness (incl. geometric/constraint terms) is positive definite
    assert wb.undamped_frequencies(lin)[0] > 0.3


def test_low_frequency_limits(seated):
    *_, lin = seated
    f = np.array([0.01])
    assert abs(wb.apparent_mass(lin, f, "z")[0] - lin.total_mass) < 1e-3 * lin.total_mass
    assert abs(wb.apparent_mass(lin, f, "x")[0] - lin.total_mass) < 1e-2 * lin.total_mass
    assert abs(wb.transmissibility(lin, f, "z", "z")[0] - 1.0) < 1e-3
    assert abs(wb.transmissibility(lin, f, "x", "x")[0] - 1.0) < 1e-2
    assert abs(wb.transmissibility(lin, f, "z", "x")[0]) < 1e-3


def test_apparent_mass_equals_seat_element_force(seated):
    """Newton's law for the whole body (the stage's formula) against the force of the seat-pan
    bushing, -(K + i w C) delta, computed from the motion of its marker point."""
    s, q, _, lin = seated
    j = next(j for j in s.model.joints if j.name == "seat_pan")
    h = 1e-7
    Jp = np.zeros((3, s.n))
    for k in range(s.n):
        qp, qm = q.copy(), q.copy()
        qp[k] += h
        qm[k] -= h
        Jp[:, k] = (s.point(qp, "buttocks", j.position) - s.point(qm, "buttocks", j.position)) / (2 * h)
    f = np.array([1.0, 3.0, 5.0, 8.0, 15.0])
    w = 2 * math.pi * f
    Z = wb.relative_response(lin, f, "z")
    delta = (Jp @ lin.N @ Z.T)[2]
    F = -(j.stiffness[2] + 1j * w * j.damping[2]) * delta
    np.testing.assert_allclose(F, wb.apparent_mass(lin, f, "z"), rtol=1e-5)


def test_state_space_matches_direct_solution(seated):
    *_, lin = seated
    f = np.array([0.7, 2.0, 4.5, 9.0])
    sys_ = wb.state_space(lin)
    resp = ct.frequency_response(sys_, 2 * math.pi * f)
    H = resp.complex  # (outputs, inputs, freqs)
    # outputs: acc_head_x, acc_head_z, force_seat_x, force_seat_z; inputs: acc_seat_x, acc_seat_z
    np.testing.assert_allclose(H[1, 1], wb.transmissibility(lin, f, "z", "z"), rtol=1e-7)
    np.testing.assert_allclose(H[0, 1], wb.transmissibility(lin, f, "z", "x"), rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(H[0, 0], wb.transmissibility(lin, f, "x", "x"), rtol=1e-7)
    np.testing.assert_allclose(H[3, 1], wb.apparent_mass(lin, f, "z"), rtol=1e-7)
    # the modal evaluation used by default equals one complex solve per frequency
    Zm, Zd = wb.relative_response(lin, f, "z"), wb.relative_response(lin, f, "z", method="direct")
    np.testing.assert_allclose(Zm, Zd, rtol=0, atol=1e-8 * np.abs(Zd).max())


def test_vertical_resonance_in_the_range_of_seated_humans(seated):
    """Comparison: Fairley TE, Griffin MJ (1989) The apparent mass of the seated human body:
    vertical vibration. J Biomech 22(2):81-94 - 60 subjects, the characteristic peak of the
    vertical apparent mass at around 5 Hz (their normalised mean is represented by a 1-DOF model
    with f0 = 5 Hz, damping ratio 0.475; as summarised in Brammer & Peterson, Biomedical
    Engineering and Design Handbook vol. 1, ch. 11). Tolerance: the 4-6 Hz band (+-1 Hz around
    5 Hz) that covers the subject and posture spread reported there (muscle tension alone shifts
    the peak by up to a factor 2 in some subjects, so a tighter band would not be meaningful).
    The seat-to-head vertical transmissibility has a local maximum in the same band (the
    whole-body mode); its global maximum is lower (head-neck pitch mode, see docs/fullpilot.md)."""
    *_, lin = seated
    f = wb.DEFAULT_FREQS_HZ
    am = wb.apparent_mass(lin, f, "z")
    f_am = wb.peak_frequency(f, am)
    assert 4.0 <= f_am <= 6.0, f"apparent-mass peak at {f_am:.2f} Hz"
    # a resonance, not a plateau: the peak exceeds the static mass clearly
    assert np.abs(am).max() > 1.2 * lin.total_mass
    t = np.abs(wb.transmissibility(lin, f, "z", "z"))
    band = (f >= 4.0) & (f <= 6.0)
    i = np.nonzero(band)[0]
    k = i[np.argmax(t[i])]
    assert i[0] < k < i[-1] and t[k] > 1.0, "no local maximum of T_zz inside 4-6 Hz"


def test_reference_posture_is_scaled_with_the_pilot():
    """The model carries a reference subject (de Leva 1996 male): a taller, heavier pilot scales
    lengths and masses (pilotsim.model.assembly rule)."""
    from pilotsim.case.schema import PilotSpec

    ref = build_model(MODEL)
    big = build_model(MODEL, pilot=PilotSpec(stature_m=1.741 * 1.1, body_mass_kg=73.0 * 1.2))
    mr = sum(b.mass for b in ref.bodies)
    mb = sum(b.mass for b in big.bodies)
    assert mb == pytest.approx(1.2 * mr, rel=1e-12)
    np.testing.assert_allclose(big.body("head").com, 1.1 * ref.body("head").com, rtol=1e-12)
