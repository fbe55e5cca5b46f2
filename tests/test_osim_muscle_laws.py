"""arm26 with its Thelen2003 muscles imported as thelen2003 (issue 15.2-4) against OpenSim 4.6:
muscle tensions and joint torques at full activation and at OpenSim's minimum activation (passive
tension of the stretched biceps) over a grid of poses, and a 1 s gravity drop at activation 0.05
(slow). Needs ../shared/reference/opensim/arm26.osim and the ``opensim`` wheel (skips without).

Tolerances (measured numbers in docs/osim_import.md): every muscle's tension within 1 N of
OpenSim's equilibrated tendon force (measured 0.3 N; the four muscles without humeral-head
ellipsoids 0.03 N), joint torques within 0.5 N m (measured 0.30 shoulder, 0.14 elbow), the law
alone at OpenSim's own lengths within 1e-4 relative + 0.05 N. The drop: see its test."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from pilotsim.stages import osim_fidelity as of

from helpers_osim import ARM26, imported_model, opensim_or_skip

if not ARM26.exists():
    pytest.skip("../shared/reference/opensim is absent", allow_module_level=True)
opensim_or_skip(reason="the opensim wheel (optional extra) is not installed")

C = ["r_shoulder_elev", "r_elbow_flex"]
DEFAULT = {"r_shoulder_elev": 0.0, "r_elbow_flex": 0.0}
GRID = [dict(zip(C, v)) for v in itertools.product([0.0, 0.5, 1.0], np.radians([10.0, 45.0, 90.0, 130.0]))]
MODELLED = ["TRIlat", "TRImed", "BICshort", "BRA"]


@pytest.fixture(scope="module")
def arm26(tmp_path_factory):
    model, _, rep = imported_model(ARM26, tmp_path_factory.mktemp("arm26"))
    return model, rep


def test_import_keeps_thelen_laws_and_reports_approximations(arm26):
    model, rep = arm26
    assert {m.law.kind for m in model.muscles} == {"thelen2003"}
    bic = next(m for m in model.muscles if m.name == "BIClong").law
    # arm26's own curve constants and parameters, not the defaults
    assert (bic.Lopt, bic.Lts, bic.vmax, bic.tendon) == (0.1157, 0.2723, 10.0, "compliant")
    assert (bic.gamma, bic.kPE, bic.eps0M, bic.eps0T, bic.Af, bic.Flen) == (0.5, 4.0, 0.6, 0.033, 0.3, 1.8)
    txt = "\n".join(rep.lines())
    assert "no activation dynamics" in txt and "without a fibre-length state" in txt


@pytest.mark.parametrize("activation", [1.0, 0.01], ids=["full", "passive"])
def test_tensions_and_joint_torques_match_opensim(arm26, activation):
    model, _ = arm26
    names = [m.name for m in model.muscles]
    Tp, Fp, _ = of.pilotsim_torques(model, C, GRID, DEFAULT, activation)
    To, Fo, _ = of.opensim_torques(ARM26, names, C, GRID, activation)
    idx = [names.index(n) for n in MODELLED]
    assert np.abs(Fo[:, idx]).max() > (300.0 if activation == 1.0 else 5.0)
    np.testing.assert_allclose(Fp[:, idx], Fo[:, idx], rtol=0, atol=0.1)
    np.testing.assert_allclose(Fp, Fo, rtol=0, atol=1.0)
    np.testing.assert_allclose(Tp, To, rtol=0, atol=0.5)
    if activation == 1.0:
        # the check values: OpenSim 27.5 / 3.3 N m at elbow 90 / 130 deg (shoulder 0)
        k90, k130 = GRID.index(dict(zip(C, (0.0, np.radians(90.0))))), GRID.index(dict(zip(C, (0.0, np.radians(130.0)))))
        assert To[k90, 1] == pytest.approx(27.5, abs=0.1) and To[k130, 1] == pytest.approx(3.3, abs=0.1)


def test_passive_tension_of_the_stretched_biceps(arm26):
    """Shoulder extended, elbow straight: BIClong is stretched onto its passive curve (OpenSim
    63-76 N in the issue; 71.1 / 128 / 223 N here): pilotsim within 1 N (measured 0.06 N)."""
    model, _ = arm26
    names = [m.name for m in model.muscles]
    grid = [dict(zip(C, v)) for v in ((0.0, 0.0), (-0.5, 0.0), (-1.0, 0.0))]
    _, Fp, _ = of.pilotsim_torques(model, C, grid, DEFAULT, 0.01)
    _, Fo, _ = of.opensim_torques(ARM26, names, C, grid, 0.01)
    b, s = names.index("BIClong"), names.index("BICshort")
    assert Fo[0, b] == pytest.approx(70.0, abs=7.0) and Fo[2, b] > 200.0
    np.testing.assert_allclose(Fp[:, [b, s]], Fo[:, [b, s]], rtol=0, atol=1.0)


@pytest.mark.parametrize("activation", [1.0, 0.05, 0.01])
def test_law_at_opensims_own_lengths_gives_opensims_tendon_force(arm26, activation):
    """The law alone, free of path geometry: every muscle's pilotsim tension evaluated at
    OpenSim's musculotendon length equals OpenSim's equilibrated tendon force (all six muscles,
    incl. the ellipsoid-wrapped ones, over the pose grid and three shoulder-extended poses)."""
    from pilotsim.model.muscle_law import evaluate

    model, _ = arm26
    names = [m.name for m in model.muscles]
    grid = GRID + [dict(zip(C, v)) for v in ((0.0, 0.0), (-0.5, 0.0), (-1.0, 0.0))]
    Lo = of.opensim_table(ARM26, names, C, grid)[0]
    _, Fo, _ = of.opensim_torques(ARM26, names, C, grid, activation)
    Fl = np.array([[m.F0 * float(evaluate(m.law, L[i], 0.0, activation, derivatives=False))
                    for i, m in enumerate(model.muscles)] for L in Lo])
    assert Fo.max() > (500.0 if activation == 1.0 else 100.0)
    np.testing.assert_allclose(Fl, Fo, rtol=1e-4, atol=0.05)


@pytest.mark.slow
def test_gravity_drop_at_low_activation_ends_at_opensims_equilibrium(arm26):
    """1 s drop from the import pose (shoulder 0, elbow 0) at activation 0.05 (~430 s at load 7:
    wrapped paths in Python). pilotsim's compliant tendon has no fibre state, so the forearm falls
    towards the fibre-tendon equilibrium within ~1 s (14.0 deg), while OpenSim's fibre state makes
    it creep over seconds (9.1 deg at 1 s, 13.3 at 4 s): the end of the pilotsim drop is compared
    with OpenSim's state after 4 s (within 1.5 deg; measured 0.7), and neither hyperextends (the
    Pennestri mapping does: -36 deg)."""
    model, _ = arm26
    grav = type(model)(**{**model.__dict__, "gravity": np.array([0.0, 0.0, -9.80665])})
    tp, ap, _ = of.pilotsim_drop(grav, C, DEFAULT, DEFAULT, activation=0.05, duration_s=1.0)
    to, ao, _ = of.opensim_drop(ARM26, C, DEFAULT, activation=0.05, duration_s=4.0)
    assert np.degrees(ap[:, 1]).min() > -1.0 and np.degrees(ao[:, 1]).min() > -1.0
    assert np.degrees(ap[-1, 1]) == pytest.approx(np.degrees(ao[-1, 1]), abs=1.5)
    assert abs(np.degrees(ap[-1, 0]) - np.degrees(ao[-1, 0])) < 3.0
