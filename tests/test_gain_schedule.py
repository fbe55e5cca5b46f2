"""Time-to-target gain scheduling K(tau) of the TLAM and reflex contributions (issue 17;
pilotsim.stages.gain_schedule). pilotsim ships no schedule (none is published): the schedules here
are ILLUSTRATIONS of the mechanism with known answers, not physiological values.

Known answers: K interpolated at a given tau, saturated outside the knots, the rest gain where tau
is undefined; along the recorded collective path of a recording made from the model (emg-compare)
a constant K = c gives a0 + c (a - a0) exactly, a two-knot schedule the interpolated gain at the
measured tau, no schedule the unscheduled chain; an operating point (linear and direct runs: a hold,
no gap) gets K = the rest gain (the saturation value towards tau -> -inf by default)."""
from __future__ import annotations

import numpy as np
import pytest
from helpers_cli import cli as _cli, one_line_error as _one_line_error

from pilotsim.case.schema import GainScheduleSpec
from pilotsim.stages import gain_schedule as gs

ILLUSTRATION = "illustration of the mechanism (tests), not a physiological value"


def _spec(table, variable="tau", rest_gain=None):
    return GainScheduleSpec(variable=variable, table=table, source=ILLUSTRATION, rest_gain=rest_gain)


def test_gain_of_a_two_knot_schedule():
    sp = _spec([[-1.0, 0.5], [-0.2, 1.5]])
    x = np.array([-3.0, -1.0, -0.6, -0.2, -0.05, np.nan])
    np.testing.assert_allclose(gs.gain_of(sp, x), [0.5, 0.5, 1.0, 1.5, 1.5, 0.5], rtol=0, atol=1e-15)
    assert gs.rest_gain(sp) == 0.5                      # saturation towards tau -> -inf
    assert gs.rest_gain(_spec([[-1.0, 0.5]], rest_gain=0.7)) == 0.7
    np.testing.assert_allclose(gs.gain_of(_spec([[-1.0, 2.0]]), x), 2.0)    # one knot: constant
    # tau_dot schedules need their rest gain
    sd = _spec([[0.2, 1.0], [0.8, 0.4]], variable="tau_dot", rest_gain=0.9)
    np.testing.assert_allclose(gs.gain_of(sd, [0.5, np.nan]), [0.7, 0.9])
    # apply: a0 + K (a - a0 [+ a_r]), clipped, NaN rows stay NaN
    a0 = np.array([[0.1, 0.2], [np.nan, np.nan]])
    a = np.array([[0.3, 0.1], [np.nan, np.nan]])
    out, n = gs.apply_gain(a0, a, np.array([2.0, 1.0]), a_r=np.array([[0.0, 0.05], [0.0, 0.0]]))
    np.testing.assert_allclose(out[0], [0.5, 0.1])
    assert n == 0 and np.isnan(out[1]).all()
    out, n = gs.apply_gain(a0, a, np.array([5.0, 1.0]))
    assert n == 2 and out[0].tolist() == [1.0, 0.0]    # 0.1 + 5 * 0.2 = 1.1, 0.2 - 5 * 0.1 = -0.3: clipped, counted


@pytest.mark.parametrize("value, words", [
    ("{variable: tau, table: [[-1, 0.5], [-2, 1]], source: x}", ["gain_schedule", "strictly increasing"]),
    ("{variable: tau, table: [[-1, 0.5]]}", ["gain_schedule.source"]),
    ("{variable: tau, table: [[-1, 0.5]], source: ' '}", ["gain_schedule.source"]),
    ("{variable: tau, table: [[-1, .nan]], source: x}", ["gain_schedule.table", "finite"]),
    ("{variable: tau, table: [[-1, -0.5]], source: x}", ["gain_schedule", "K >= 0"]),
    ("{variable: tau, table: [[0.5, 1.0]], source: x}", ["gain_schedule", "<= 0 s"]),
    ("{variable: tau_dot, table: [[0.5, 1.0]], source: x}", ["gain_schedule", "rest_gain"]),
    ("{variable: tau, table: [[-1, 1.0]], source: x, interpolation: cubic}", ["gain_schedule.interpolation"]),
])
def test_bad_schedules_are_one_line_errors(tmp_path, value, words):
    out = tmp_path / "o.h5"
    r = _cli("emg-compare", "collective_left_p50", "--out", str(out), "--set", f"gain_schedule={value}")
    _one_line_error(r, out, "collective_left_p50.yaml", *words)


def test_operating_point_of_a_hold_gets_the_rest_gain():
    """A direct run (and the linear model) starts from a hold: no gap, tau undefined -> K = the
    rest gain; by default the saturation value towards tau -> -inf (the first knot's K)."""
    import dataclasses

    from pilotsim.case.load import load_case
    from pilotsim.stages.inverse import operating_point

    case = load_case("collective_left_p50", ["activation.tlam_level=0.1"])
    op = operating_point(case)
    a0 = op.info["inverse"].activation_a0[0]
    assert np.abs(op.activations - a0).max() > 1e-3          # the TLAM part is there to scale
    for sched, K in (({"table": [[-2.0, 0.4], [-0.2, 1.5]]}, 0.4), ({"table": [[-2.0, 0.4]], "rest_gain": 1.3}, 1.3)):
        spec = case.spec.model_copy(update={"gain_schedule": GainScheduleSpec(variable="tau", source=ILLUSTRATION,
                                                                              **sched)})
        c2 = dataclasses.replace(case, spec=spec)
        op2 = gs.scheduled_point(c2, op)
        np.testing.assert_allclose(op2.activations, np.clip(a0 + K * (op.activations - a0), 0, 1), atol=1e-15)
        assert op2.kp == pytest.approx(K * op.kp, abs=1e-15) and op2.kd == pytest.approx(K * op.kd, abs=1e-15)
        assert op2.info["gain_schedule"]["source"] == ILLUSTRATION
    # the case path: operating_point applies it, and the direct run's system carries K kp
    c3 = load_case("collective_left_p50", ["activation.tlam_level=0.1",
                                           f"gain_schedule={{variable: tau, table: [[-2, 0.4], [-0.2, 1.5]], "
                                           f"source: '{ILLUSTRATION}'}}"])
    op3 = operating_point(c3)
    np.testing.assert_allclose(op3.activations, a0 + 0.4 * (op.activations - a0), atol=1e-9)
    system = op3.build()
    np.testing.assert_allclose(system.reflex.kp, 0.4 * 0.8, rtol=1e-12)
    np.testing.assert_allclose(system.reflex.kd, 0.4 * 0.08, rtol=1e-12)
    system.close_solver()


@pytest.mark.slow
def test_schedule_along_the_recorded_collective_path(tmp_path):
    """emg-compare's chain along the recorded lever (a recording made from the model, 10 -> 90 ->
    10 % in 2 s): no schedule = the unscheduled chain (run_inverse on the same lever samples) to
    1e-12; a constant K = c gives a0 + c (a - a0) (and with the reflex a0 + c (a - a0 + a_r)); a
    two-knot schedule gives the interpolated gain at the measured tau of the lever."""
    import yaml
    from test_emg import _synthetic_collective_recording

    from pilotsim.case.load import load_case
    from pilotsim.io.hdf5 import read_stage
    from pilotsim.stages import emg

    case_file, _, top = _synthetic_collective_recording(tmp_path)
    raw = yaml.safe_load(case_file.read_text())
    raw["activation"]["tlam_level"] = 0.1
    raw["recording"]["reflex"] = True
    plain = tmp_path / "plain.yaml"
    plain.write_text(yaml.safe_dump(raw, sort_keys=False))
    tr0 = emg.track_collective(load_case(str(plain)))
    A0 = tr0.info["chain"][1]
    # schedule absent: the chain's activations are run_inverse's (today's results)
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.inverse import run_inverse

    c0 = load_case(str(plain))
    res = run_inverse(c0, model_at(c0, None), tr0.lever_angle[:, None], tr0.t)
    np.testing.assert_allclose(A0, res.activation, rtol=0, atol=1e-12)
    assert tr0.info["gain_schedule"] is None
    base = res.activation_a0
    assert np.abs(A0 - base).max() > 1e-3

    def scheduled(name, sched):
        r = dict(raw, gain_schedule={"variable": "tau", "source": ILLUSTRATION, **sched})
        p = tmp_path / name
        p.write_text(yaml.safe_dump(r, sort_keys=False))
        c = load_case(str(p))
        return c, emg.track_collective(c)

    c1, tr1 = scheduled("const.yaml", {"table": [[-1.0, 0.6]]})
    np.testing.assert_allclose(tr1.info["unscheduled"], A0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr1.info["chain"][1], base + 0.6 * (A0 - base), rtol=0, atol=1e-12)
    rt0, rt1 = emg.reflex_tracking(c0, tr0), emg.reflex_tracking(c1, tr1)
    a_r = rt0.info["reflex"].term
    np.testing.assert_allclose(rt1.info["chain"][1], np.clip(base + 0.6 * (A0 - base + a_r), 0, 1), atol=1e-12)
    assert np.abs(rt1.info["chain"][1] - rt0.info["chain"][1]).max() > 1e-3
    # two knots: K at the measured tau of the lever, the rest gain where tau is undefined
    c2, tr2 = scheduled("two.yaml", {"table": [[-0.5, 0.5], [-0.1, 1.5]]})
    g = tr2.info["gain_schedule"]
    tau = tr2.tau.tau_s
    fin = np.isfinite(tau)
    # the cosine path never rests, so tau is defined at every frame (the rest gain: the unit test and
    # the hold test above); 3+ frames inside the knots, the others saturated at either end
    assert fin.all() and ((tau > -0.5) & (tau < -0.1)).sum() >= 3 and (tau < -0.5).any() and (tau > -0.1).any()
    np.testing.assert_allclose(g.gain, np.interp(tau, [-0.5, -0.1], [0.5, 1.5]), atol=1e-15)
    assert g.gain.min() == 0.5 and g.gain.max() == 1.5
    np.testing.assert_allclose(tr2.info["chain"][1], base + g.gain[:, None] * (A0 - base), atol=1e-12)
    # the command writes K(t), the table and the source
    out = tmp_path / "cmp.h5"
    r = _cli("emg-compare", str(tmp_path / "two.yaml"), "--out", str(out))
    assert r.exit_code == 0, r.output
    assert "gain schedule K(tau) of the lever" in r.output and ILLUSTRATION in r.output
    d = read_stage(out, "emg_compare")
    np.testing.assert_allclose(np.asarray(d["gain_schedule"]["gain"]), g.gain, atol=1e-15)
    assert d["gain_schedule"]["_attrs"]["source"] == ILLUSTRATION
    assert d["_attrs"]["gain_schedule_source"] == ILLUSTRATION
    # the report's EMG section names the schedule and its source
    from pilotsim.orchestration.report import emg_markdown

    md = "\n".join(emg_markdown(d))
    assert f"gain schedule K(tau) of the lever motion (source: {ILLUSTRATION}): K 0.5-1.5" in md


def test_composed_pilot_and_emg_compare_hand_load_are_refused(tmp_path):
    """A gain schedule on a composed pilot, and a hand load on the lever-driven chain: one-line errors."""
    from pilotsim.case.load import load_case
    from pilotsim.errors import CaseError
    from pilotsim.stages.operating import operating_point

    c = load_case("collective_left_p50_torso", [f"gain_schedule={{variable: tau, table: [[-1, 1]], "
                                                f"source: '{ILLUSTRATION}'}}"])
    with pytest.raises(CaseError, match="gain_schedule: not supported for a composed pilot"):
        operating_point(c)
    out = tmp_path / "o.h5"
    r = _cli("emg-compare", "collective_left_p50", "--out", str(out), "--set",
             "recording={file: x.c3d, lever: {channel: L}, hand_load: {force_n: [0, 0, -10]}}")
    _one_line_error(r, out, "collective_left_p50.yaml", "recording.hand_load", "track --chain")


def test_explicit_reflex_gains_at_a_scheduled_point_are_scheduled():
    """The impedance study (and the other callers of ``op.build(kp=..., kd=...)``) pass nominal
    gains: at a scheduled point they are multiplied by its K, so the linear model at nominal gains
    equals the unscheduled point's at K x those gains (TLAM level 0: the activations agree)."""
    import dataclasses

    from pilotsim.case.load import load_case
    from pilotsim.stages.impedance import impedance_at
    from pilotsim.stages.inverse import operating_point

    case = load_case("collective_left_p50")
    op = operating_point(case)
    spec = case.spec.model_copy(update={"gain_schedule": GainScheduleSpec(variable="tau", table=[[-1.0, 0.5]],
                                                                          source=ILLUSTRATION)})
    op_s = gs.scheduled_point(dataclasses.replace(case, spec=spec), op)
    np.testing.assert_array_equal(op_s.activations, op.activations)
    f = np.array([1.0, 3.0])
    _, imp_s, H_s = impedance_at(op_s, freqs_hz=f, kp=0.8, kd=0.08)
    _, imp, H = impedance_at(op, freqs_hz=f, kp=0.4, kd=0.04)
    _, imp_n, _ = impedance_at(op, freqs_hz=f, kp=0.8, kd=0.08)
    np.testing.assert_allclose(imp_s.K, imp.K, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(H_s, H, rtol=1e-10, atol=1e-14)
    assert np.abs(imp_n.K - imp.K).max() > 1e-3 * np.abs(imp.K).max()      # K = 0.5 does change the reflex share


def test_direct_run_about_a_hold_uses_the_rest_gain():
    """A direct sine run about the hold of a scheduled point (K = rest gain 0.4, TLAM level 0.1)
    equals the run of the unscheduled case with K x its TLAM level (0.04: the min-norm TLAM
    combination is linear in the level while no bound is active) and K x its reflex gains (kp 0.32,
    kd 0.032): same activations, same response; the unscheduled case differs (by ~50 %)."""
    from pilotsim.case.load import load_case
    from pilotsim.stages.direct import sine_run
    from pilotsim.stages.inverse import operating_point

    sched = f"gain_schedule={{variable: tau, table: [[-2, 0.4], [-0.2, 1.5]], source: '{ILLUSTRATION}'}}"
    ops = operating_point(load_case("collective_left_p50", ["activation.tlam_level=0.1", sched]))
    opu = operating_point(load_case("collective_left_p50", ["activation.tlam_level=0.04", "reflex.kp=0.32",
                                                            "reflex.kd=0.032"]))
    opn = operating_point(load_case("collective_left_p50", ["activation.tlam_level=0.1"]))
    np.testing.assert_allclose(ops.activations, opu.activations, rtol=0, atol=1e-9)
    H = [sine_run(o, "z", 4.0, 1.0, duration_s=1.2, settle_s=0.5, dt_s=2e-3).H[0] for o in (ops, opu, opn)]
    assert abs(H[0] - H[1]) < 1e-8 * abs(H[1])
    assert abs(H[0] - H[2]) > 0.2 * abs(H[2])
