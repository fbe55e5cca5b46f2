"""Issue 18: reflex delay per muscle or muscle group (case ``reflex.delays_s``), carried by each
system (``ExudynSystem.reflex_delays_s``): the direct runs read each muscle's reflex from the state
of t - tau_i; the linear stage splits the reflex share per distinct delay (exact e^{-j w tau_g} in
frequency responses, one Pade block per delay in state spaces, R's low-frequency correction per
delay). One delay for every muscle through the new key gives the old ``reflex.delay_s`` results.

The checks are agreements, identities and bounds that must hold; no number of today's muscle data
is asserted."""
from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.backend.exudyn_backend import ExudynSystem
from pilotsim.case.load import load_case
from pilotsim.cli import main
from pilotsim.errors import CaseError, ModelError
from pilotsim.model.assembly import build_from_case
from pilotsim.stages.direct import sine_run
from pilotsim.stages.equilibrium import reflex_delay, reflex_delays
from pilotsim.stages.impedance import equilibrium_multipliers
from pilotsim.stages.inverse import operating_point
from pilotsim.stages.linear import equivalent_impedance, frequency_response, linearize, state_space

DEFAULT = "cases/collective_left_p50.yaml"
LEVER = "cases/lever_antagonist.yaml"
LEVER_REFLEX = ["reflex.enabled=true", "reflex.kp=0.8", "reflex.kd=0.08"]
#: the default arm's muscle groups (models/upper_limb_pennestri2007.yaml)
GROUPS = ("shoulder", "elbow", "forearm")


def _lin(case, overrides=()):
    op = operating_point(load_case(case, overrides=list(overrides)))
    s = op.build()
    q = s.get_q()
    lm = linearize(s, q, equilibrium_multipliers(s, q))
    return op, s, lm


def _db_deg(a, b):
    return 20 * math.log10(abs(a / b)), math.degrees(np.angle(a / b))


# ----------------------------------------------------------------------------- input
@pytest.mark.parametrize("value", ["-0.01", "0.6", ".nan", ".inf", "x", "[0.01]"])
def test_bad_delay_values_are_refused_naming_the_key(value):
    with pytest.raises(CaseError, match=r"reflex\.delays_s") as e:
        load_case(LEVER, overrides=[f"reflex.delays_s={{upper: {value}}}"])
    assert "lever_antagonist.yaml" in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("enabled", ["true", "false"])
def test_unknown_muscle_or_group_is_refused(enabled):
    """Names are checked also with the reflex off (a typo is a typo)."""
    case = load_case(LEVER, overrides=[f"reflex.enabled={enabled}", "reflex.delays_s={uper: 0.01}"])
    with pytest.raises(CaseError, match=r"lever_antagonist\.yaml: reflex\.delays_s: unknown muscle or group 'uper'"):
        build_from_case(case)


def test_cli_bad_delay_exit_2_nothing_written(tmp_path):
    out = tmp_path / "r.h5"
    for setting, text in (("reflex.delays_s={nosuch: 0.004}", "unknown muscle or group 'nosuch'"),
                          ("reflex.delays_s={elbow: -1}", "reflex.delays_s")):
        r = CliRunner().invoke(main, ["impedance", DEFAULT, "--set", setting, "--out", str(out)])
        lines = [ln for ln in r.output.splitlines() if ln.strip() and not ln.startswith("using ")]
        assert r.exit_code == 2, r.output
        assert len(lines) == 1 and text in lines[0] and "collective_left_p50.yaml" in lines[0], lines
        assert not out.exists()


def test_muscle_entry_over_group_entry_and_system_default():
    case = load_case(DEFAULT, overrides=["reflex.delays_s={elbow: 0.004, forearm: 0.0}"])
    model = build_from_case(case)
    elbow = [m for m in model.muscles if m.group == "elbow"]
    assert len(elbow) > 1
    # an explicit 0 is a delay (0 s), not "no entry"
    assert all(m.reflex_delay_s == 0.0 for m in model.muscles if m.group == "forearm")
    one = elbow[0].name
    model = build_from_case(load_case(DEFAULT, overrides=[f"reflex.delays_s={{elbow: 0.004, {one}: 0.01}}"]))
    got = {m.name: m.reflex_delay_s for m in model.muscles}
    assert got[one] == 0.01
    assert all(got[m.name] == 0.004 for m in elbow[1:])
    assert all(got[m.name] is None for m in model.muscles if m.group != "elbow")
    # the operating point's per-muscle delays: unnamed muscles take the case's reflex.delay_s
    case = load_case(DEFAULT, overrides=["reflex.delay_s=0.002", f"reflex.delays_s={{elbow: 0.004, {one}: 0.01}}"])
    model = build_from_case(case)
    delays = reflex_delays(case, model)
    s = ExudynSystem(model, reflex_delay_s=reflex_delay(case), reflex_delays_s=delays)
    d = dict(zip(model.muscle_names, s.reflex_delays_s))
    assert d[one] == 0.01 and d[elbow[1].name] == 0.004
    assert all(d[m.name] == 0.002 for m in model.muscles if m.group != "elbow")
    # without per-muscle delays every muscle has the system's scalar (the fully undelayed statics of
    # the composed pilot's operating point rely on this)
    assert np.all(ExudynSystem(model, reflex_delay_s=0.0).reflex_delays_s == 0.0)
    with pytest.raises(ModelError, match="one per muscle"):
        ExudynSystem(model, reflex_delays_s=delays[:-1])
    # reflex off: the delays are not applied (as reflex.delay_s, which is 0 then)
    off_case = load_case(DEFAULT, overrides=["reflex.enabled=false", "reflex.delays_s={elbow: 0.004}"])
    off = build_from_case(off_case)
    assert all(m.reflex_delay_s is None for m in off.muscles) and reflex_delays(off_case, off) is None


# ----------------------------------------------------------------------------- one delay: as before
@pytest.mark.parametrize("case, base, tau", [(LEVER, LEVER_REFLEX, 0.025), (DEFAULT, [], 0.004)])
def test_same_delay_for_all_muscles_equals_delay_s(case, base, tau):
    """Every muscle (or group) given the same delay through reflex.delays_s == reflex.delay_s."""
    names = ("upper", "lower") if case == LEVER else GROUPS
    table = "{" + ", ".join(f"{n}: {tau}" for n in names) + "}"
    _, s_old, old = _lin(case, base + [f"reflex.delay_s={tau}"])
    _, s_new, new = _lin(case, base + [f"reflex.delays_s={table}"])
    np.testing.assert_array_equal(s_new.reflex_delays_s, s_old.reflex_delays_s)
    assert new.reflex_groups is None and old.reflex_groups is None and new.delay_s == old.delay_s == tau
    f = np.array([0.5, 2.0, 3.0, 6.0])
    np.testing.assert_allclose(frequency_response(new, f), frequency_response(old, f), rtol=1e-12)
    i_new, i_old = equivalent_impedance(new), equivalent_impedance(old)
    for a in ("J", "K", "R", "K_reflex", "R_reflex"):
        np.testing.assert_allclose(getattr(i_new, a), getattr(i_old, a), rtol=1e-12, atol=1e-12)
    ss_new, ss_old = state_space(new, inputs=["z"]), state_space(old, inputs=["z"])
    for a in ("A", "B", "C", "D"):
        np.testing.assert_allclose(getattr(ss_new, a), getattr(ss_old, a), rtol=1e-12, atol=1e-12)


# ----------------------------------------------------------------------------- linear: per delay
@pytest.fixture(scope="module")
def arm():
    """Default arm: no delay, 4 ms on all muscles, 4 ms on one group at a time (below the ~8 ms
    single-delay stability limit of docs/status.md)."""
    out = {"none": _lin(DEFAULT), "all": _lin(DEFAULT, ["reflex.delay_s=0.004"])}
    for g in GROUPS:
        out[g] = _lin(DEFAULT, [f"reflex.delays_s={{{g}: 0.004}}"])
    return out


def test_group_share_equals_the_reflex_of_that_group_alone(arm):
    """The 4 ms share of the elbow-delayed arm is the reflex of the elbow muscles alone, taken from
    another system whose other groups have no reflex (reflex.scale [0, 0]); the shares sum to K_r."""
    _, s, lm = arm["elbow"]
    groups = lm.delay_groups()
    assert [t for t, _, _ in groups] == [0.0, 0.004]
    _, _, only = _lin(DEFAULT, ["reflex.scale={shoulder: [0, 0], forearm: [0, 0]}"])
    for A, B in ((groups[1][1], only.K_reflex), (groups[1][2], only.D_reflex)):
        np.testing.assert_allclose(A, B, rtol=1e-10, atol=1e-10 * np.abs(B).max())
    np.testing.assert_allclose(groups[0][1] + groups[1][1], lm.K_reflex, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(groups[0][2] + groups[1][2], lm.D_reflex, rtol=1e-12, atol=1e-9)
    # the dynamic stiffness differs from the undelayed one by (e^{-j w tau} - 1)(K_g + j w D_g) only
    w = 2 * math.pi * 3.0
    Kg, Dg = lm.N.T @ groups[1][1] @ lm.N, lm.N.T @ groups[1][2] @ lm.N
    dZ = lm.dynamic_stiffness(w) - lm.undelayed().dynamic_stiffness(w)
    np.testing.assert_allclose(dZ, (np.exp(-1j * w * 0.004) - 1) * (Kg + 1j * w * Dg), rtol=1e-9,
                               atol=1e-9 * np.abs(Kg).max())


def test_mixed_delays_lie_between_none_and_all(arm):
    """J and K do not depend on the delays; the low-frequency R = R_i + R_r - sum_g tau_g K_r,g, and
    each condensed K_r,g >= 0 (a positive semi-definite reflex stiffness B^T diag(>= 0) B condensed),
    so R(all delayed) <= R(one group delayed) <= R(none), and the groups' reductions add up to the
    all-delayed one (measured: 0.9386 / 0.9377 forearm / 0.9321 shoulder / 0.7861 elbow / 0.7786 all)."""
    imp = {k: equivalent_impedance(v[2]) for k, v in arm.items()}
    R0, Rall = imp["none"].R[0, 0], imp["all"].R[0, 0]
    assert Rall < R0
    for g in GROUPS:
        # K: another system (delayed muscles read their reflex term from a parameter, a + (r + 2) - 2),
        # so equal to the rounding the finite-difference constraint-force stiffness amplifies (K ~3e-10, J 6e-12)
        np.testing.assert_allclose(imp[g].K, imp["none"].K, rtol=1e-8)
        np.testing.assert_allclose(imp[g].J, imp["none"].J, rtol=1e-9)  # through the condensation
        assert Rall <= imp[g].R[0, 0] <= R0
    drop = sum(R0 - imp[g].R[0, 0] for g in GROUPS)
    assert drop == pytest.approx(R0 - Rall, rel=1e-9)
    # at low frequency the frequency-dependent impedance tends to (K, R)
    Ke, Re = imp["elbow"].effective([1e-4])
    np.testing.assert_allclose(Ke[0], imp["elbow"].K, rtol=1e-6)
    np.testing.assert_allclose(Re[0], imp["elbow"].R, rtol=1e-4)


@pytest.fixture(scope="module")
def lever_two_delays():
    return _lin(LEVER, LEVER_REFLEX + ["reflex.delays_s={upper: 0.025, lower: 0.010}"])


@pytest.mark.parametrize("order, tol", [(3, 0.02), (6, 1e-4)])
def test_state_space_pade_per_delay(lever_two_delays, order, tol):
    op, s, lm = lever_two_delays
    assert [t for t, _, _ in lm.delay_groups()] == [0.010, 0.025] and lm.delay_s == 0.025
    f = np.array([1.0, 3.0, 6.0, 8.0])
    H = frequency_response(lm, f)
    sys_ = state_space(lm, inputs=["z"], pade_order=order)
    Hs = np.array([sys_(2j * math.pi * fi)[0, 0] for fi in f])
    assert np.abs(Hs / H - 1).max() < tol
    assert sys_.nstates == 2 * lm.dof + 2 * order * (lm.dof + 1)   # one Pade block per delay
    # a zero-delay group adds no Pade states
    _, _, mixed = _lin(LEVER, LEVER_REFLEX + ["reflex.delays_s={upper: 0.025}"])
    assert state_space(mixed, inputs=["z"], pade_order=order).nstates == 2 * mixed.dof + order * (mixed.dof + 1)


# ----------------------------------------------------------------------------- direct runs
def test_delay_shorter_than_the_step_names_the_muscle():
    op = operating_point(load_case(LEVER, overrides=LEVER_REFLEX + ["reflex.delays_s={lower: 0.0005}"]))
    with pytest.raises(ModelError, match="muscle lower.*delays_s"):
        sine_run(op, "z", 2.0, 0.4, duration_s=2.0, settle_s=1.0, dt_s=1e-3)


def test_direct_same_delay_via_new_key_is_the_old_run():
    runs = []
    for ov in ("reflex.delay_s=0.025", "reflex.delays_s={upper: 0.025, lower: 0.025}"):
        op = operating_point(load_case(LEVER, overrides=LEVER_REFLEX + [ov]))
        runs.append(sine_run(op, "z", 3.0, 0.4, duration_s=2.0, settle_s=1.0, dt_s=1e-3))
    np.testing.assert_array_equal(runs[0].history.lever_angle, runs[1].history.lever_angle)
    np.testing.assert_array_equal(runs[0].history.activation, runs[1].history.activation)


@pytest.mark.parametrize("delays, f", [("{upper: 0.025}", 8.0), ("{upper: 0.025, lower: 0.010}", 2.0)])
def test_direct_matches_linear_per_muscle_delays_lever(delays, f):
    """Lever with reflex (kp 0.8, kd 0.08): one muscle delayed 25 ms and the other undelayed (the
    backend mixes the delayed and the symbolic undelayed path), or two different delays (one ring
    buffer, an index per muscle): the time-domain run agrees with the exact-delay linear model
    within the single-delay test's tolerance (0.1 dB, 0.5 deg; tests/test_linear_reflex.py).
    Measured: -0.002 dB / -0.005 deg at 8 Hz, 0.000 dB / -0.0004 deg at 2 Hz; the delays move the
    response by 1.46 dB / 0.68 dB."""
    op, s, lm = _lin(LEVER, LEVER_REFLEX + [f"reflex.delays_s={delays}"])
    r = sine_run(op, "z", f, 0.4, duration_s=6.0, settle_s=3.0, dt_s=1e-3)
    H = frequency_response(lm, [f])[0]
    H0 = frequency_response(lm.undelayed(), [f])[0]
    assert r.settled.all()
    db, deg = _db_deg(r.H[0], H)
    assert abs(db) < 0.1 and abs(deg) < 0.5
    assert abs(_db_deg(H, H0)[0]) > 0.5  # the check is not blind to the delays


def test_reconstructed_activation_uses_each_muscles_delay():
    """Per-muscle delays and gains in the activation reconstruction: each column equals the
    single-delay reconstruction of that muscle with its own delay and gains."""
    from pilotsim.stages.direct import reconstruct_activation

    t = np.arange(0, 1.0, 1e-3)
    L = 0.3 + 0.01 * np.column_stack([np.sin(2 * math.pi * 3 * t), np.cos(2 * math.pi * 5 * t), np.sin(7 * t)])
    a0, l_ref, L0, V0 = np.array([0.2, 0.1, 0.3]), np.full(3, 0.3), np.full(3, 0.3), np.full(3, 2.5)
    taus, kp, kd = np.array([0.0, 0.004, 0.025]), np.array([0.8, 1.6, 0.4]), np.array([0.08, 0.0, 0.16])
    got = reconstruct_activation(t, L, a0, l_ref, L0, V0, kp=kp, kd=kd, kd_transient=0.5, t_transient=0.1,
                                 delay_s=taus)
    for i in range(3):
        one = reconstruct_activation(t, L, a0, l_ref, L0, V0, kp=kp[i], kd=kd[i], kd_transient=0.5,
                                     t_transient=0.1, delay_s=taus[i])
        np.testing.assert_array_equal(got[:, i], one[:, i])
    assert not np.allclose(got[:, 2], reconstruct_activation(t, L, a0, l_ref, L0, V0, kp=kp, kd=kd,
                                                             kd_transient=0.5, t_transient=0.1)[:, 2])


@pytest.mark.slow
def test_direct_matches_linear_one_group_delayed_default_arm(arm):
    """Default arm, reflex on (kp 0.8, kd 0.08), 4 ms on the elbow group and 0 on the shoulder and
    forearm groups, 6 Hz, A = 0.399 m/s^2 (docs/methods.md 5), 6 s: direct vs linear within the
    default-arm tolerance of tests/test_direct_arm.py (1 dB / 5 deg); and the delay's effect (the
    run over the undelayed run) equals the linear one within 0.05 dB / 0.5 deg, which removes the
    part both runs share. Measured (2026-12-17): direct - linear -0.076 dB / -0.17 deg (undelayed
    -0.070 / -0.25); at 2 Hz 0.294 / -1.50 (0.293 / -1.58). At the lever resonance, 3 Hz, the
    undelayed run's phase offset (-4.3 deg) grows as 1/zeta when the delay takes damping away
    (-5.15 deg; docs/methods.md 3), so 3 Hz is not the check here."""
    A = 0.0101 * (2 * math.pi) ** 2
    f = 6.0
    res = {}
    for k in ("none", "elbow"):
        op, s, lm = arm[k]
        r = sine_run(op, "z", f, A, duration_s=6.0, settle_s=3.0, dt_s=1e-3)
        assert r.settled.all()
        res[k] = (r.H[0], frequency_response(lm, [f])[0])
    db, deg = _db_deg(*res["elbow"])
    assert abs(db) < 1.0 and abs(deg) < 5.0
    lin = _db_deg(res["elbow"][1], res["none"][1])
    run = _db_deg(res["elbow"][0], res["none"][0])
    assert abs(lin[1]) > 1.0   # the delay moves the 6 Hz phase by ~2 deg
    assert abs(run[0] - lin[0]) < 0.05 and abs(run[1] - lin[1]) < 0.5


@pytest.mark.slow
def test_shoulder_delay_destabilises_direct_matches_linear_pole():
    """The default arm's 4.1 Hz mode is destabilised by the shoulder muscles' delay (linear, Pade 6:
    shoulder 10 ms alone +0.26 1/s, elbow 10 ms alone leaves it damped, the lever mode least damped
    at -1.87 1/s). With shoulder 15 ms, elbow 4 ms, forearm 0 (three kinds in one system) the direct
    run's mode after a 1e-6 activation step (matrix pencil over 1-6 s, as tests/test_linear_reflex.py's
    single-delay check) has the linear pole's sign, rate within 0.2 1/s and frequency within 1 %.
    Measured with the latissimus L0 of 2026-12-17: linear +1.819 1/s at 3.936 Hz, direct +1.826 1/s
    at 3.931 Hz. The step was 1e-4 before: the mode now grows faster (+1.82 vs +1.51 1/s), and a
    1e-4 step takes the lever 0.012 rad off by 6 s, out of the linear range (direct +2.39 1/s,
    3.82 Hz)."""
    from pilotsim.stages.coupled import dominant_mode
    from pilotsim.stages.direct import ActivationRamp, ramp_run

    op, s, lm = _lin(DEFAULT, ["reflex.delays_s={shoulder: 0.015, elbow: 0.004}"])
    assert [t for t, _, _ in lm.delay_groups()] == [0.0, 0.004, 0.015]
    ev = np.linalg.eigvals(state_space(lm, inputs=["z"], pade_order=6).A)
    ev = ev[(ev.imag > 1e-6) & (np.abs(ev) < 2 * math.pi * 20.0)]
    pole = ev[np.argmax(ev.real)]
    assert pole.real > 0
    names = list(s.model.muscle_names)
    _, a0 = s.muscle_parameters()
    i = int(np.argmax(a0))
    h = ramp_run(op, [ActivationRamp(names[i], float(a0[i]), float(a0[i]) + 1e-6, 0.2, 0.21)], duration_s=6.0)
    md, _ = dominant_mode(h.t, h.lever_angle[:, 0], 1.0, 6.0)
    assert np.abs(h.lever_angle[:, 0] - h.lever_angle[0, 0]).max() < 1e-3  # still a small perturbation
    assert md.sigma_per_s > 0
    assert abs(md.sigma_per_s - pole.real) < 0.2
    assert md.freq_hz == pytest.approx(abs(pole.imag) / (2 * math.pi), rel=0.01)


def test_composed_pilot_carries_per_muscle_delays():
    """The seated pilot (torso + left arm, composed at load time) gets the per-group delays in its
    systems: the delayed group's muscles have the delay, the others the case's delay_s; its
    linear model splits the reflex share accordingly."""
    from pilotsim.stages import fullpilot as fpm

    p = fpm.operating_point(load_case("collective_left_p50_torso", ["reflex.delay_s=0.002",
                                                                    "reflex.delays_s={shoulder: 0.02}"]),
                            "collective_left_p50")
    s = p.build()
    groups = [m.group for m in s.model.muscles]
    assert "shoulder" in groups
    for g, tau in zip(groups, s.reflex_delays_s):
        assert tau == (0.02 if g == "shoulder" else 0.002)
    q = s.get_q()
    lm = linearize(s, q, equilibrium_multipliers(s, q))
    assert [t for t, _, _ in lm.delay_groups()] == [0.002, 0.02] and lm.has_delay
    s.close_solver()


@pytest.mark.slow
def test_direct_matches_linear_mixed_delays_on_via_paths():
    """The multi-point (via-point) muscles share one path object whose force and Jacobian user
    functions mix delayed (reflex term from the parameter written by the pre-step, no reflex share in
    the Jacobian) and undelayed muscles (reflex of the current state): the lever of
    tests/cases/lever_via.yaml with reflex, upper muscle 25 ms, lower 0; direct vs linear within the
    lever tolerance (0.1 dB, 0.5 deg). Measured: -0.001 dB / -0.012 deg (delay effect 1.03 dB); slow
    because the via-point run is (Python path user functions, ~40-70 s here)."""
    from pathlib import Path

    via = Path(__file__).resolve().parent / "cases" / "lever_via.yaml"
    op, s, lm = _lin(via, LEVER_REFLEX + ["reflex.delays_s={upper: 0.025}"])
    assert s.path_object is not None and list(s.reflex_delays_s) == [0.025, 0.0]
    f = 8.0
    r = sine_run(op, "z", f, 0.4, duration_s=6.0, settle_s=3.0, dt_s=1e-3)
    H = frequency_response(lm, [f])[0]
    assert r.settled.all()
    db, deg = _db_deg(r.H[0], H)
    assert abs(db) < 0.1 and abs(deg) < 0.5
    assert abs(_db_deg(H, frequency_response(lm.undelayed(), [f])[0])[0]) > 0.5


def test_cross_coupling_receptances_include_the_delays(lever_two_delays):
    """The full pilot's inceptor receptances and seat BDFT (fullpilot.cross_coupling) use the delayed
    dynamic stiffness: its seat-z column is the linear stage's frequency response (it ignored every
    reflex delay before 2026-12-17)."""
    from pilotsim.stages import fullpilot as fpm

    op, s, lm = lever_two_delays
    f = np.array([1.0, 3.0, 6.0])
    cc = fpm.cross_coupling(lm, f)
    np.testing.assert_allclose(cc["bdft_z"][0], frequency_response(lm, f), rtol=1e-10)
    assert np.abs(fpm.cross_coupling(lm.undelayed(), f)["bdft_z"][0] / cc["bdft_z"][0] - 1).max() > 1e-2
