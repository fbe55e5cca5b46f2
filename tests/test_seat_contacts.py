"""Backrest and shoulder-belt contacts of the seated torso (issue 10 part 2): case switch, model
elements, statics and frequency-response identities, and what they change in the seated body
and in the full pilot. Numbers in docs/fullpilot.md ("Backrest and shoulder belt").

The contact values are FLAGGED (no published backrest/belt stiffness found; see the builder
``tools/build_spine_model.py``), so these tests check physical identities and directions (force
balance, Newton's law against the element forces, adding stiffness cannot lower a natural
frequency, series compliance), not the FLAGGED numbers themselves.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from pilotsim.backend.exudyn_backend import ExudynSystem
from pilotsim.case.load import load_case
from pilotsim.errors import CaseError, ModelError
from pilotsim.model.assembly import build_from_case, build_model, load_model_file
from pilotsim.stages import wholebody as wb

MODEL = "torso_spine_kitazaki1997"
G = 9.81
ALL = ("backrest", "belt")


# ------------------------------------------------------------------ case switch and model elements
def test_seat_section_defaults_off_and_is_strict(tmp_path):
    case = load_case("seated_torso")
    assert case.spec.seat.contacts == ()
    on = load_case("seated_torso", ["seat.backrest=true", "seat.belt=true"])
    assert on.spec.seat.contacts == ALL
    assert on.hash != case.hash
    for bad, expect in ((["seat.backrst=true"], "did you mean"), (["seat.belt=maybe"], "seat.belt")):
        with pytest.raises(CaseError) as ei:
            load_case("seated_torso", bad)
        msg = str(ei.value)
        assert "\n" not in msg and expect in msg, msg


def test_contact_tag_on_a_model_without_such_elements_is_a_one_line_error():
    case = load_case("collective_left_p50", ["seat.backrest=true"])  # the arm-only model has no backrest
    with pytest.raises(ModelError) as ei:
        build_from_case(case)
    msg = str(ei.value)
    assert "\n" not in msg and "seat.backrest" in msg and "contact: backrest" in msg


def test_contact_elements_are_tagged_bushings_to_the_seat():
    mf, _ = load_model_file(MODEL)
    tagged = {j.name: j for j in mf.joints if getattr(j, "contact", None)}
    assert {n: j.contact for n, j in tagged.items()} == {
        "backrest_L3": "backrest", "backrest_T5": "backrest", "belt_left": "belt", "belt_right": "belt"}
    for j in tagged.values():
        assert j.type == "bushing" and j.parent == "base"
        assert min(j.stiffness) >= 0 and min(j.damping) >= 0 and j.stiffness[0] > 0
    # the back contacts lie behind the spine, the belt points left/right of the midline on T3
    com = {b.name: b.com_m for b in mf.bodies}
    assert tagged["backrest_L3"].position_m[0] < com["L3"][0] - 0.05
    assert tagged["backrest_T5"].position_m[0] < com["T5"][0] - 0.05
    assert tagged["belt_left"].position_m[1] == -tagged["belt_right"].position_m[1] > 0.1
    # default: left out; enabled: built, and nothing else changes
    off, on = build_model(MODEL), build_model(MODEL, contacts=ALL)
    assert {j.name for j in on.joints} - {j.name for j in off.joints} == set(tagged)
    assert all(j.contact is None for j in off.joints)


def test_bushings_add_no_constraints_dof_unchanged():
    s = ExudynSystem(build_model(MODEL, contacts=ALL), inceptor=False, muscles=False)
    d = s.dof()
    assert (d["degreeOfFreedom"], d["redundantConstraints"]) == (132, 0)
    s.close_solver()
    # the composed one-arm pilot with the backrest and belt: still 134 (docs/fullpilot_assembly.md)
    s = ExudynSystem(build_from_case(load_case("collective_left_p50_torso", ["seat.backrest=true",
                                                                             "seat.belt=true"])))
    d = s.dof()
    assert (d["degreeOfFreedom"], d["redundantConstraints"]) == (134, 0)
    s.close_solver()


def test_contacts_unloaded_in_the_reference_posture():
    """Exudyn's own residual without gravity vanishes in the reference posture with every contact
    built: the springs are at zero force there (the weight-sharing comes only from gravity)."""
    s = ExudynSystem(build_model(MODEL, gravity=(0.0, 0.0, 0.0), contacts=ALL), inceptor=False, muscles=False)
    q0 = s.get_q()
    assert np.abs(s.forces(q0)).max() < 1e-9
    assert all(np.abs(F).max() == 0.0 for F in wb.base_element_forces(s, q0).values())
    s.close_solver()


# ------------------------------------------------------------------ seated statics and dynamics
@pytest.fixture(scope="module")
def seated():
    out = {}
    for key, c in (("none", ()), ("backrest", ("backrest",)), ("both", ALL)):
        s = wb.build_seated(MODEL, contacts=c)
        q, lam, res = wb.static_equilibrium(s)
        out[key] = (s, q, wb.linearize_seated(s, q, lam, static_residual=res))
    yield out
    for s, _, _ in out.values():
        s.close_solver()


@pytest.mark.parametrize("key", ["backrest", "both"])
def test_static_equilibrium_shares_the_weight(seated, key):
    s, q, lin = seated[key]
    assert lin.static_residual < 1e-8 * np.abs(s.forces(q)).max()
    F = wb.contact_forces(s, q)
    total = sum(F.values())
    W = lin.total_mass * G
    assert total[2] == pytest.approx(W, rel=1e-8)          # pan + backrest (+ belt) = weight
    assert np.abs(total[:2]).max() < 1e-8 * W               # no net horizontal force
    assert 0.0 < F["backrest"][2] < F["pan"][2] < W         # the pan no longer carries it all
    # the backrest pushes the (settling, backward-leaning) trunk forward
    assert F["backrest"][0] > 0.0


def test_apparent_mass_equals_the_sum_of_the_seat_element_forces(seated):
    """Newton's law for the whole body (the stage's apparent mass) against the dynamic forces of
    every element to the seat, -(K + i w C) delta: pan + backrest + belt."""
    s, _, lin = seated["both"]
    f = np.array([1.0, 3.0, 5.0, 8.0, 15.0])
    for axis in "zx":
        k = "xyz".index(axis)
        F = sum(wb.element_dynamic_force(s, lin, j.name, f, axis) for j in wb.base_elements(s))
        np.testing.assert_allclose(F[:, k], wb.apparent_mass(lin, f, axis), rtol=1e-5)
    # and the pan alone is not the whole: the backrest takes a real share of the dynamic force
    pan = wb.element_dynamic_force(s, lin, "seat_pan", f, "z")[:, 2]
    assert np.abs(pan[2]) < 0.9 * np.abs(wb.apparent_mass(lin, f[2:3], "z")[0])


def test_adding_contacts_cannot_lower_a_natural_frequency(seated):
    """Rayleigh: a positive semi-definite added stiffness raises (or keeps) every undamped natural
    frequency. The equilibrium moves a little, which changes the gravity (geometric) stiffness, so
    equality is to 1e-4 (measured: the smallest ratio is 0.999998)."""
    u0 = wb.undamped_frequencies(seated["none"][2])
    for key in ("backrest", "both"):
        u1 = wb.undamped_frequencies(seated[key][2])
        assert np.all(u1 >= u0 * (1 - 1e-4)), key


def test_backrest_raises_and_damps_the_rocking_modes(seated):
    """Without backrest the whole trunk rocks on the pan at 0.83 Hz (fore-aft, zeta 0.10) and
    1.11 Hz (lateral); with the backrest the lowest mode of each direction is well above 2 Hz and
    at least 1.5 times as damped. Fore-aft transmissibility to the head loses its 8x peak."""
    lin0 = seated["none"][2]
    fx0, zx0 = wb.rocking_mode(lin0, "x")
    fy0, zy0 = wb.rocking_mode(lin0, "y")
    assert fx0 == pytest.approx(0.83, abs=0.02) and zx0 == pytest.approx(0.10, abs=0.02)
    assert fy0 == pytest.approx(1.11, abs=0.02)
    f = wb.DEFAULT_FREQS_HZ
    txx0 = np.abs(wb.transmissibility(lin0, f, "x", "x")).max()
    for key in ("backrest", "both"):
        lin = seated[key][2]
        fx, zx = wb.rocking_mode(lin, "x")
        fy, zy = wb.rocking_mode(lin, "y")
        assert fx > 2.0 * fx0 and zx > 1.5 * zx0, key
        assert fy > 2.0 * fy0 and zy > 1.5 * zy0, key
        assert np.abs(wb.transmissibility(lin, f, "x", "x")).max() < 0.5 * txx0, key


def test_vertical_apparent_mass_peak_stays_in_the_seated_band(seated):
    """The whole-body vertical resonance stays in 4-6 Hz (the band of Fairley & Griffin 1989, a
    no-backrest study; see test_spine.py) and moves up with the added stiffness."""
    f = wb.DEFAULT_FREQS_HZ
    p0 = wb.peak_frequency(f, wb.apparent_mass(seated["none"][2], f, "z"))
    for key in ("backrest", "both"):
        p = wb.peak_frequency(f, wb.apparent_mass(seated[key][2], f, "z"))
        assert 4.0 <= p <= 6.0 and p >= p0, key


# ------------------------------------------------------------------ full pilot with the backrest
@pytest.mark.slow
def test_one_arm_pilot_with_backrest():
    """Collective on the torso-carried arm (fullpilot.compare), with and without backrest (about
    25 s). The backrest removes most of the torso's lean under the arm; the conservative
    (reflex-off) Guyan stiffness of the carried arm is at most the clamped one (series
    compliance); with the torso held by the backrest the carried lever inertia is nearly the
    clamped one."""
    from pilotsim.stages import fullpilot as fpm

    res = {}
    for key, ov in (("none", []), ("backrest", ["seat.backrest=true"])):
        r = fpm.compare(load_case("collective_left_p50_torso", ov))
        fp = r["point"]
        assert fp.static_residual_n < 1e-8 * fp.force_scale_n
        assert fp.history[-1]["shoulder_move_m"] < 2e-5
        s = fp.build(kp=0.0, kd=0.0)
        c0 = fpm.linear_bdft(s, label="carried, reflex off")
        s.close_solver()
        s = fp.arm_op.build(kp=0.0, kd=0.0)
        a0 = fpm.linear_bdft(s, label="clamped, reflex off")
        s.close_solver()
        assert c0.K <= a0.K * (1 + 1e-3), key
        res[key] = r
    assert res["backrest"]["point"].info["t3_tilt_deg"] < 0.6 * res["none"]["point"].info["t3_tilt_deg"]
    dj = {k: abs(r["carried"].J - r["clamped_same"].J) for k, r in res.items()}
    assert dj["backrest"] < 0.25 * dj["none"]
    assert res["backrest"]["carried"].f_hz > res["none"]["carried"].f_hz


@pytest.mark.slow
def test_backrest_cuts_the_cyclic_to_collective_coupling():
    """Both hands on the controls (about 20 s): the coupling of the cyclic into the collective
    runs through the torso's rocking modes, which the backrest removes; at 1 Hz it falls by more
    than a factor of 5 (measured, issue-14 arm: 0.91/1.70 -> 0.065/0.069 rad/rad; old arm
    0.37/0.60 -> 0.023/0.020)."""
    from pilotsim.stages import fullpilot as fpm

    ratios = {}
    for key, ov in (("none", []), ("backrest", ["seat.backrest=true"])):
        p, lm = fpm.two_arm_linear(fpm.two_arm_point(load_case("full_pilot_two_arms", ov)))
        assert p.static_residual_n < 1e-6 and lm.dof == 137
        G = fpm.cross_coupling(lm, [1.0, 5.0])["G"]
        ratios[key] = np.abs(G[0, 1:, :] / np.stack([G[1, 1], G[2, 2]]))
    assert np.all(ratios["backrest"][:, 0] < 0.2 * ratios["none"][:, 0])
    assert np.all(ratios["backrest"] < 0.1)


def test_fullpilot_cli_takes_the_seat_switch_and_rejects_a_typo():
    from click.testing import CliRunner

    from pilotsim.cli import main

    r = CliRunner().invoke(main, ["fullpilot", "--set", "seat.backrst=true", "--out", "unused.h5"])
    assert r.exit_code != 0 and "did you mean 'backrest'" in r.output and "Traceback" not in r.output


def test_whole_body_stage_takes_the_contacts_from_the_case():
    r = wb.seated_response_from_case(load_case("seated_torso", ["seat.backrest=true"]), np.array([1.0, 5.0]))
    assert r.contacts == ("backrest",)
    assert set(r.static_contact_forces_n) == {"pan", "backrest"}
    assert sum(r.static_contact_forces_n.values())[2] == pytest.approx(r.total_mass_kg * G, rel=1e-8)


@pytest.mark.slow
def test_direct_run_with_backrest_matches_linear():
    """Exudyn time integration of the one-arm pilot with the backrest (seat z sine 5 Hz,
    0.2 m/s^2, 10 s, dt 1 ms; about 15 s) against the linear BDFT at the same operating point:
    measured 0.04 dB / 0.01 deg (2 Hz: 0.06 dB / 0.5 deg)."""
    from pilotsim.stages import fullpilot as fpm
    from pilotsim.stages.direct import sine_run

    fp = fpm.operating_point(load_case("collective_left_p50_torso", ["seat.backrest=true"]))
    hl = fpm.carried_bdft(fp, freqs_hz=np.array([5.0])).H[0]
    with fpm.single_thread_blas():
        r = sine_run(fp, "z", 5.0, 0.2, duration_s=10.0, settle_s=4.0, dt_s=1e-3)
    assert np.all(r.settled)
    ht = r.H[0]
    assert abs(20 * math.log10(abs(hl) / abs(ht))) < 0.2
    assert abs(math.degrees(np.angle(hl / ht))) < 1.0
