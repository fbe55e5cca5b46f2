"""The seated pilot with the full-muscle 6-body limb(s) (issue 15; docs/fullpilot.md, section
"The full 6-body limb in the seated pilot"): models/pilot_torso_left_arm_6body_full.yaml and
models/pilot_torso_two_arms_6body_full.yaml, cases full_pilot_left_arm_6body_full /
full_pilot_two_arms_6body_full.

Fast: the compositions build with the limb file's muscle count per limb; the composed limb's
muscle paths AND wrap surfaces equal those of the arm-only limb mirrored by a case (side: left)
and placed at the same SC point (the composition and the case-level mirroring agree; before
issue 15 the composition dropped the wraps' body mapping and could not build the full limb).
Slow: the one-arm pilot's operating point has a static residual below 1e-6 of its force scale,
converged attachment points and a positive collective stiffness K (it is stable with reflex).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from pathlib import Path

from pilotsim.model.assembly import build_model, load_model_file

ROOT = Path(__file__).resolve().parents[1]
FULL = "upper_limb_6body_seth2019_full"
ONE = "pilot_torso_left_arm_6body_full"
TWO = "pilot_torso_two_arms_6body_full"


def _n_limb_muscles():
    mf, _ = load_model_file(FULL)
    return len(mf.muscles)


def _n_torso_muscles():
    mf, _ = load_model_file("torso_spine_kitazaki1997")
    return len(mf.muscles)


@pytest.mark.parametrize("pilot, n_limbs", [(ONE, 1), (TWO, 2)])
def test_composition_builds_with_the_full_muscle_set(pilot, n_limbs):
    n = _n_limb_muscles()
    assert n == 65   # the full limb of issue 15 (docs/validation.md)
    m = build_model(pilot)
    assert len(m.muscles) == _n_torso_muscles() + n_limbs * n
    names = {mu.name for mu in m.muscles}
    for pf in ("l_", "r_")[:n_limbs]:
        assert sum(nm.startswith(pf) for nm in names) == n
    assert sum(len(mu.wraps) for mu in m.muscles) > 0


def test_composed_full_limb_equals_mirrored_arm_only_limb():
    """Path points and wrap surfaces of every composed muscle = the arm-only limb's mirrored by
    side: left with its origin at the SC attachment point (bodies renamed, 'base' -> T3)."""
    pilot = build_model(ONE)
    raw = yaml.safe_load((ROOT / "models" / f"{ONE}.yaml").read_text())
    point = np.asarray(raw["compose"]["limbs"][0]["attach"]["point_m"], float)
    arm = build_model(FULL, side="left", origin=point)
    rename = lambda b: "T3" if b == "base" else "l_" + b  # noqa: E731
    pm = {m.name: m for m in pilot.muscles}
    n_wraps = 0
    for m in arm.muscles:
        c = pm["l_" + m.name]
        assert len(c.path) == len(m.path)
        for (b_arm, p_arm), (b_pil, p_pil) in zip(m.path, c.path):
            assert b_pil == rename(b_arm)
            assert np.allclose(p_arm, p_pil, atol=1e-12, rtol=0), m.name
        assert len(c.wraps) == len(m.wraps), m.name
        for wa, wc in zip(m.wraps, c.wraps):
            assert wc.body == rename(wa.body), (m.name, wa.name)
            assert (wc.kind, wc.quadrant, wc.range, wc.name) == (wa.kind, wa.quadrant, wa.range, wa.name)
            for k in ("center", "axis", "x_axis"):
                assert np.allclose(getattr(wa, k), getattr(wc, k), atol=1e-12, rtol=0), (m.name, wa.name, k)
            assert math.isclose(wa.radius, wc.radius, abs_tol=1e-15)
            assert (wa.radii is None) == (wc.radii is None)
            if wa.radii is not None:
                assert np.allclose(wa.radii, wc.radii, atol=1e-15)
            n_wraps += 1
        assert (c.F0, c.L0) == (m.F0, m.L0)
    assert n_wraps > 10
    # a quadrant on y must flip in the mirror: the test above only shows agreement with the
    # assembly's case-level mirroring if some composed wrap actually has one
    assert any(w.quadrant[1:] == "y" for m in arm.muscles for w in m.wraps)


@pytest.mark.slow
def test_one_arm_full_pilot_operating_point():
    """The one-arm full-limb pilot converges: static residual < 1e-6 relative, K > 0 (stable)."""
    from pilotsim.case.load import load_case
    from pilotsim.stages import fullpilot as fp
    from pilotsim.stages.linear import equivalent_impedance

    p = fp.point_for_case(load_case("full_pilot_left_arm_6body_full"))
    assert p.info["converged"]
    assert p.history[-1]["residual_after_rel"] < 1e-6
    assert len(p.model.muscles) == _n_torso_muscles() + 65
    _, lm = fp.two_arm_linear(p)
    imp = equivalent_impedance(lm)
    K = float(np.atleast_2d(imp.K)[0, 0])
    assert K > 0.0
    assert 0.0 < float(imp.zeta[0]) < 1.0


def test_wrapped_muscle_derivatives_only_over_their_bodies_coordinates():
    """The wrapped muscles' finite-difference B and db/dq, taken only over the coordinates of
    their path and wrap bodies (the issue-15 speed-up), equal those over every coordinate."""
    from pilotsim.backend.exudyn_backend import ExudynSystem

    model = build_model(FULL, side="right", gravity=(0.0, 0.0, 0.0))
    s = ExudynSystem(model, inceptor=False, gravity=False)
    q = s.get_q() + 1e-3 * np.sin(np.arange(s.n))    # off the reference posture, EP unnormalised a bit
    pk, _ = s._geo_arrays()
    assert pk.wrapped
    some = pk.wrapped[:4]
    fast = {i: pk._wrap_full(i, q, None, True) for i in some}
    pk._deps = {i: np.arange(s.n) for i in some}
    for i in some:
        ref = pk._wrap_full(i, q, None, True)
        assert len(fast[i][4]) == s.n
        for a, b in zip(fast[i], ref):
            np.testing.assert_array_equal(a, b)
    s.close_solver()


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=__import__("pilotsim.errors", fromlist=["SolveError"]).SolveError,
                   reason="issue 15: the two-arm full-limb pilot's static solve stalls at ~5e-3 N in its 2nd "
                          "iteration (reduced stiffness indefinite in the right clavicle's rotation; "
                          "docs/fullpilot.md)")
def test_two_arm_full_pilot_operating_point():
    from pilotsim.case.load import load_case
    from pilotsim.stages import fullpilot as fp

    p = fp.point_for_case(load_case("full_pilot_two_arms_6body_full"))
    assert p.history[-1]["residual_after_rel"] < 1e-6
