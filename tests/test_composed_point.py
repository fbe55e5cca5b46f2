"""The operating point of any composed pilot (issue 18): each limb's arm-only inverse chain is
derived from the composition and the case (pilotsim.stages.fullpilot.limb_chains), not taken from
hard-coded arm cases, so a user's own composition (other limbs, another inceptor) gets a
consistent operating point."""
from pathlib import Path

import numpy as np
import pytest

from pilotsim.case.load import load_case
from pilotsim.errors import CaseError
from pilotsim.model.assembly import load_model_file
from pilotsim.stages import fullpilot as fp

HERE = Path(__file__).parent

# composed case -> the clamped arm-only cases its limbs were run on before the derivation
SHIPPED = {"collective_left_p50_torso": ["collective_left_p50"],
           "full_pilot_two_arms": ["collective_left_p50", "cyclic_right_neutral"],
           "full_pilot_two_arms_6body": ["collective_left_p50_6body", "cyclic_right_neutral_6body"]}


@pytest.mark.parametrize("composed", list(SHIPPED))
def test_derived_limb_cases_equal_the_shipped_arm_cases(composed):
    """The derived arm-only case of every shipped limb is the shipped clamped case: same limb
    file, side, inceptor (every field, incl. the hand orientation mirrored into the limb file's
    frame), activation and reflex."""
    limbs = fp.limb_chains(load_case(composed))
    assert [lb.prefix for lb in limbs] == ["l_", "r_"][:len(SHIPPED[composed])]
    for lb, arm in zip(limbs, SHIPPED[composed]):
        a, d = load_case(arm).spec, lb.case.spec
        assert load_model_file(d.model)[1] == load_model_file(a.model)[1]
        assert d.side == a.side
        assert d.inceptor.model_dump() == a.inceptor.model_dump()
        assert d.activation == a.activation and d.reflex == a.reflex
        assert lb.has_bushing == ("6body" in composed)


def test_a_changed_inceptor_reaches_the_arm_chain():
    """Before 2026-12-17 the arm's inverse chain ran on the default arm case's collective whatever
    the composed case gave; now a stiffer collective and another position reach it."""
    c = load_case("collective_left_p50_torso", ["inceptor.stiffness_n_m_rad=5.0", "inceptor.position_pct=20"])
    (lb,) = fp.limb_chains(c)
    assert lb.case.spec.inceptor.stiffness_n_m_rad == 5.0
    assert lb.case.spec.inceptor.position_pct == 20.0


def test_per_muscle_keys_follow_the_limb():
    d = {"l_biceps": 1, "r_biceps": 2, "forearm": 3}
    assert fp._limb_keys(d, "l_", ["l_", "r_"]) == {"biceps": 1, "forearm": 3}
    assert fp._limb_keys(d, "r_", ["l_", "r_"]) == {"biceps": 2, "forearm": 3}
    c = load_case("full_pilot_two_arms", ["reflex.scale={l_biceps: [2.0, 1.0], forearm: [1.5, 1.5]}"])
    left, right = fp.limb_chains(c)
    assert left.case.spec.reflex.scale == {"biceps": [2.0, 1.0], "forearm": [1.5, 1.5]}
    assert right.case.spec.reflex.scale == {"forearm": [1.5, 1.5]}


def test_mirror_rotation_is_the_mirrored_orientation():
    """S R(a, b, c) S = R(-a, b, -c) for intrinsic XYZ angles (S = diag(1, -1, 1))."""
    from scipy.spatial.transform import Rotation

    v = [23.0, -41.0, 67.0]
    S = np.diag([1.0, -1.0, 1.0])
    R = Rotation.from_euler("XYZ", v, degrees=True).as_matrix()
    Rm = Rotation.from_euler("XYZ", fp._mirror_rotation_deg(v), degrees=True).as_matrix()
    assert np.allclose(S @ R @ S, Rm, atol=1e-12)


def test_a_limb_without_its_inceptor_is_one_line(tmp_path):
    c = load_case("full_pilot_two_arms", ["extra_inceptors=[]"])
    with pytest.raises(CaseError) as e:
        fp.limb_chains(c)
    msg = str(e.value)
    assert "\n" not in msg and "r_" in msg and "hand: right" in msg and str(c.path) in msg


def test_not_a_composition_is_one_line():
    with pytest.raises(CaseError, match="not a composed pilot"):
        fp.limb_chains(load_case("collective_left_p50"))


@pytest.mark.slow
def test_mixed_limbs_operating_point():
    """A 4-body left arm on the collective and a 6-body right limb on the cyclic (a composition
    no tool script produced before): the operating point converges (attachment points still by
    < 20 um), the whole pilot is in equilibrium, and each hand is on its grip."""
    c = load_case(str(HERE / "cases" / "mixed_limbs.yaml"))
    p = fp.point_for_case(c)
    assert p.info["converged"]
    assert p.static_residual_n < 1e-6 * p.force_scale_n
    assert set(p.info["limb_ops"]) == {"l_", "r_"}
    assert len(p.activations) == len(p.model.muscles) - sum(1 for m in p.model.muscles
                                                            if not m.name.startswith(("l_", "r_")))
    s = p.build()
    try:
        assert float(np.abs(s.phi(s.get_q())).max()) < 1e-8
    finally:
        s.close_solver()
