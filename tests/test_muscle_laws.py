"""Muscle laws as a per-muscle choice (issue 15.2): the Thelen 2003 Hill model with rigid and
compliant tendon. Published curve values, closed-form derivatives against finite differences,
the compliant-tendon equilibrium, symbolic (C++) vs Python vs numpy in the Exudyn backend, the
analytic muscle stiffness/damping against central differences of Exudyn's forces (two-point and
via-point paths, reflex on), and the one-line errors of bad law parameters."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.backend.exudyn_backend import ExudynSystem
from pilotsim.case.load import load_case
from pilotsim.model.assembly import build_from_case
from pilotsim.model import muscle_law as ml

HERE = Path(__file__).resolve().parent
CASE = HERE / "cases" / "lever_thelen.yaml"
VIA_CASE = HERE / "cases" / "lever_thelen_via.yaml"


def _law(**kw):
    base = dict(Lopt=0.12, Lts=0.20, alpha0=math.radians(20.0), vmax=10.0)
    base.update(kw)
    return ml.Thelen2003(**base)


def test_thelen_curves_have_the_published_shape():
    """Thelen 2003: fl(1) = 1 and fl(1 +- sqrt(gamma)) = 1/e; fpe(1 + eps0M) = 1 and 0 below Lopt;
    fv(0) = 1, fv(-1) = 0 (vmax), fv -> Flen in fast lengthening; the tendon reaches F_toe = 0.33 at
    eps_toe = 0.609 eps0T and about F0 (0.9994) at eps0T, continuously."""
    law = _law()
    fl, fpe, fv, ft = ml.thelen_curves(np, law, np_mode=True)
    g = law.gamma
    assert fl(1.0) == 1.0
    assert fl(1.0 + math.sqrt(g)) == pytest.approx(math.exp(-1.0), rel=1e-12)
    assert fl(1.0 - math.sqrt(g)) == pytest.approx(math.exp(-1.0), rel=1e-12)
    assert fpe(1.0 + law.eps0M) == pytest.approx(1.0, rel=1e-12)
    assert fpe(0.8) == 0.0 and fpe(1.0) == 0.0
    assert fv(0.0) == pytest.approx(1.0) and fv(-1.0) == pytest.approx(0.0, abs=1e-15) and fv(-3.0) == 0.0
    assert fv(1e6) == pytest.approx(law.Flen, rel=1e-4)
    et = 0.609 * law.eps0T
    assert ft(et) == pytest.approx(0.33, rel=1e-12)
    assert ft(et * (1 + 1e-9)) == pytest.approx(0.33, rel=1e-6)
    assert ft(law.eps0T) == pytest.approx(0.9994, abs=1e-4)
    assert ft(-0.01) == 0.0 and ft(0.0) == 0.0
    # the defaults are the cited ones
    assert (law.gamma, law.kPE, law.eps0M, law.eps0T, law.Af, law.Flen) == (0.45, 5.0, 0.6, 0.04, 0.25, 1.4)


@pytest.mark.parametrize("alpha_deg", [0.0, 20.0])
@pytest.mark.parametrize("l, ld, a", [(0.33, 0.0, 0.4), (0.35, 0.2, 0.7), (0.30, -0.3, 0.1), (0.37, 0.05, 0.0)])
def test_rigid_tendon_derivatives_match_finite_differences(alpha_deg, l, ld, a):
    law = _law(alpha0=math.radians(alpha_deg))
    f, dl, dv, da = ml.evaluate(law, l, ld, a)
    F = lambda *x: float(ml.evaluate(law, *x, derivatives=False))  # noqa: E731
    h = 1e-7
    assert f > 0 or a == 0
    assert dl == pytest.approx((F(l + h, ld, a) - F(l - h, ld, a)) / (2 * h), rel=1e-5, abs=1e-6)
    if ld != 0.0:
        assert dv == pytest.approx((F(l, ld + h, a) - F(l, ld - h, a)) / (2 * h), rel=1e-5, abs=1e-6)
    assert da == pytest.approx((F(l, ld, a + h) - F(l, ld, a - h)) / (2 * h), rel=1e-6, abs=1e-9)
    # pennation: the force along the tendon is the fibre force times cos(alpha), h constant
    w = l - law.Lts
    lm = math.hypot(w, law.h)
    fl, fpe, fv, _ = ml.thelen_curves(np, law, np_mode=True)
    x = lm / law.Lopt
    assert f == pytest.approx((a * fl(x) * fv(ld * w / lm / law.V0) + fpe(x)) * w / lm, rel=1e-12)


def test_force_velocity_kink_uses_the_mean_slope_at_rest():
    """At ldot = 0 Thelen's fv has one-sided slopes 1 + 1/Af and 2 + 2/Af; the linearisation takes
    their mean (the describing function of a small sine), and small symmetric differences agree."""
    law = _law(alpha0=0.0)
    l, a = 0.33, 0.5
    _, _, dv, _ = ml.evaluate(law, l, 0.0, a)
    F = lambda v: float(ml.evaluate(law, l, v, a, derivatives=False))  # noqa: E731
    h = 1e-6
    up, down = (F(h) - F(0.0)) / h, (F(0.0) - F(-h)) / h
    assert up == pytest.approx(2 * down, rel=1e-4)          # the kink: 10 vs 5 (Af = 0.25)
    assert dv == pytest.approx((F(h) - F(-h)) / (2 * h), rel=1e-4)
    assert dv == pytest.approx(0.5 * (up + down), rel=1e-4)


def test_compliant_tendon_equilibrium_and_stiff_tendon_limit():
    """The compliant law's fibre and tendon forces balance; with a very stiff tendon it tends to
    the rigid law; a slack path gives no force."""
    law = _law(tendon="compliant")
    fl, fpe, fv, ft = ml.thelen_curves(np, law, np_mode=True)
    for l, a in ((0.33, 0.5), (0.31, 1.0), (0.36, 0.05)):
        w, slack, _ = ml._compliant_solve_scalar(law, l, a, 0.0, 0.0)
        lm = math.hypot(w, law.h)
        x = lm / law.Lopt
        t_force = float(ft((l - w - law.Lts) / law.Lts))
        assert not slack
        assert t_force == pytest.approx((a * fl(x) + fpe(x)) * w / lm, abs=1e-11)
        assert t_force == pytest.approx(float(ml.evaluate(law, l, 0.0, a, derivatives=False)), abs=1e-12)
    stiff, rigid = _law(tendon="compliant", eps0T=1e-5), _law()
    for l, ld, a in ((0.33, 0.0, 0.5), (0.34, 0.1, 0.8)):
        fs = float(ml.evaluate(stiff, l, ld, a, derivatives=False))
        fr = float(ml.evaluate(rigid, l, ld, a, derivatives=False))
        assert fs == pytest.approx(fr, rel=2e-3)
    assert float(ml.evaluate(law, law.Lts + 0.5 * ml.W_FLOOR * law.Lopt, 0.0, 1.0, derivatives=False)) == 0.0
    # springs in series: on the ascending limb (fibre stiffness > 0) the musculotendon stiffness is
    # below the tendon's own at its strain
    w, _, _ = ml._compliant_solve_scalar(law, 0.30, 1.0, 0.0, 0.0)
    e = (0.30 - w - law.Lts) / law.Lts
    kT = float(ml.thelen_curve_derivatives(law, 1.0, 0.0, e)[3]) / law.Lts
    assert 0 < ml.evaluate(law, 0.30, 0.0, 1.0)[1] < kT


def test_scalar_curves_equal_the_shared_definition():
    """The compliant solver's plain-float curves are the numpy/symbolic definition, values and
    derivatives, on a grid through every branch."""
    law = _law(gamma=0.5, kPE=4.0, eps0T=0.033, Af=0.3, Flen=1.8)
    fl, fpe, fv, ft = ml.thelen_curves(np, law, np_mode=True)
    sc = ml._scalar_curves(law)
    x = np.linspace(0.3, 1.9, 41)
    v = np.concatenate([np.linspace(-1.5, 1.5, 41), [0.0]])
    e = np.linspace(-0.01, 0.06, 43)
    dfl, dfpe, dfv, dft = ml.thelen_curve_derivatives(law, x, v, e)
    for f, xs, ref in ((sc[0], x, fl(x)), (sc[1], x, dfl), (sc[2], x, fpe(x)), (sc[3], x, dfpe),
                       (sc[4], v, fv(v)), (sc[5], v, dfv), (sc[6], e, ft(e)), (sc[7], e, dft)):
        np.testing.assert_allclose([f(float(y)) for y in xs], ref, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("alpha_deg", [0.0, 20.0])
@pytest.mark.parametrize("l, ld, a", [(0.33, 0.0, 0.5), (0.34, 0.15, 0.8), (0.32, -0.2, 0.3), (0.35, 0.0, 0.0)])
def test_compliant_tendon_derivatives_match_finite_differences(alpha_deg, l, ld, a):
    """The compliant law's implicit-function-theorem derivatives against central differences of
    its force (at ldot != 0 incl. the velocity share's change with l and a, itself a central
    difference)."""
    law = _law(alpha0=math.radians(alpha_deg), tendon="compliant")
    f, dl, dv, da = (float(x) for x in ml.evaluate(law, l, ld, a))
    F = lambda *x: float(ml.evaluate(law, *x, derivatives=False))  # noqa: E731
    h = 1e-6
    fd_l = (F(l + h, ld, a) - F(l - h, ld, a)) / (2 * h)
    fd_v = (F(l, ld + h, a) - F(l, ld - h, a)) / (2 * h)
    fd_a = (F(l, ld, a + h) - F(l, ld, a - h)) / (2 * h)
    assert f > 0 or a == 0.0
    assert dv == pytest.approx(fd_v, rel=2e-4, abs=1e-6)   # at rest: the fv kink, mean slope (O(h))
    tol = 1e-5 if ld == 0.0 else 1e-4
    assert da == pytest.approx(fd_a, rel=tol, abs=1e-7)
    assert dl == pytest.approx(fd_l, rel=tol, abs=1e-6)


def _lever_state(s, angle, rate):
    from tests.test_muscle_law import _lever_state as ls
    return ls(s, angle, rate)


@pytest.fixture(scope="module")
def lever():
    model = build_from_case(load_case(CASE))
    return model


def test_symbolic_python_and_numpy_forces_agree(lever):
    """The rigid-tendon muscle's symbolic (C++) user function equals its Python one; both muscles'
    tensions in the backend equal the numpy law at the current lengths and rates."""
    model = lever
    assert [m.law.kind for m in model.muscles] == ["thelen2003"] * 2
    assert [m.law.tendon for m in model.muscles] == ["rigid", "compliant"]
    l_ref = [0.29, 0.31]
    ss = ExudynSystem(model, symbolic=True, reflex_lengths=l_ref)
    sp = ExudynSystem(model, symbolic=False, reflex_lengths=l_ref)
    for s in (ss, sp):
        s.set_activations([0.3, 0.15])
        s.set_reflex(0.8, 0.08)
    q, qd = _lever_state(ss, 0.07, 1.5)
    fs, fp = ss.forces(q, qd), sp.forces(q, qd)
    assert np.abs(fp).max() > 10.0
    np.testing.assert_allclose(fs, fp, rtol=0, atol=1e-12 * np.abs(fp).max())
    L, Ld = ss.muscle_kinematics(q, qd)
    F = ss.muscle_linear_parts(q, qd)["F"]
    for i, m in enumerate(model.muscles):
        act = float(ml.reflex_activation(0.3 if i == 0 else 0.15, L[i], Ld[i], l_ref[i], m.L0, m.V0, 0.8, 0.08))
        assert 0 < act < 1
        assert F[i] == pytest.approx(float(ml.force_of(m, L[i], Ld[i], act)), rel=1e-12)
    # the force Exudyn applies is -F b: the lever torque from both muscles
    _, _, B, b = ss.muscle_kinematics(q, qd, jacobian=True)
    with ss.muscles_off():
        f_off = ss.forces(q, qd)
    np.testing.assert_allclose(fs - f_off, -(F @ b), rtol=0, atol=1e-9 * np.abs(fs - f_off).max())


@pytest.mark.parametrize("case", [CASE, VIA_CASE], ids=["two-point", "via"])
def test_analytic_stiffness_and_damping_match_finite_differences(case):
    """K_i + K_r and D_i + D_r of muscle_linear_parts against central differences of Exudyn's
    generalised muscle forces, reflex on, activations inside (0, 1), both tendon kinds."""
    model = build_from_case(load_case(case))
    s = ExudynSystem(model, reflex_lengths=[0.305 if case == CASE else 0.408, 0.30 if case == CASE else 0.40])
    s.set_activations([0.4, 0.25])
    s.set_reflex(0.3, 0.05)
    q, qd = _lever_state(s, 0.03, 0.4)

    def fm(qq, vv):
        f = s.forces(qq, vv)
        with s.muscles_off():
            return f - s.forces(qq, vv)
    z = np.zeros(s.n)
    p, pd = s.muscle_linear_parts(q, z), s.muscle_linear_parts(q, qd)
    assert np.all(p["g"] == 1.0) and np.all(pd["g"] == 1.0)
    K, D = p["K_i"] + p["K_r"], pd["D_i"] + pd["D_r"]
    h = 1e-6
    Kfd, Dfd = np.zeros_like(K), np.zeros_like(D)
    for j in range(s.n):
        e = np.zeros(s.n)
        e[j] = h
        Kfd[:, j] = -(fm(q + e, z) - fm(q - e, z)) / (2 * h)
        # rate step 1e-4: the compliant law's nested equilibrium solves leave ~1e-9 N of noise,
        # too much for a 1e-6 step (the force is smooth in ldot away from 0: O(h^2) error ~1e-9)
        Dfd[:, j] = -(fm(q, qd + 100 * e) - fm(q, qd - 100 * e)) / (200 * h)
    assert np.abs(K).max() > 100.0 and np.abs(D).max() > 1.0
    np.testing.assert_allclose(K, Kfd, rtol=0, atol=2e-5 * np.abs(K).max())
    # D on the motions the joints allow (null space of the constraint Jacobian): along the
    # Euler-parameter normalisation rates Exudyn's connector velocity and the virtual-work vector b
    # differ (docs: muscle_kinematics), a direction the constraints remove
    from scipy.linalg import null_space
    N = null_space(s.C(q))
    Dn, Dfdn = N.T @ D @ N, N.T @ Dfd @ N
    assert np.abs(Dn).max() > 1.0
    np.testing.assert_allclose(Dn, Dfdn, rtol=0, atol=1e-4 * np.abs(Dn).max())   # measured 2.3e-5


def _bad_model(tmp_path, hill_extra: str, law: str = "thelen2003"):
    text = (HERE / "models" / "lever_thelen.yaml").read_text()
    text = text.replace("law: thelen2003\n    hill: {Lopt_m: 0.11, Lts_m: 0.19, pennation_deg: 10.0, vmax_Lopt_s: 10.0, tendon: rigid}",
                        f"law: {law}\n    hill: {{{hill_extra}}}")
    (tmp_path / "m.yaml").write_text(text)
    case = CASE.read_text().replace("model: ../models/lever_thelen.yaml", "model: m.yaml")
    (tmp_path / "c.yaml").write_text(case)
    return tmp_path / "c.yaml"


@pytest.mark.parametrize("hill, law, key", [
    ("Lopt_m: -0.11, Lts_m: 0.19", "thelen2003", "hill.Lopt_m"),
    ("Lopt_m: 0.11, Lts_m: 0.19, pennation_deg: 90", "thelen2003", "hill.pennation_deg"),
    ("Lopt_m: 0.11, Lts_m: 0.19, curves: {eps0T: 0}", "thelen2003", "eps0T"),
    ("Lopt_m: 0.11, Lts_m: 0.19", "hill1938", "law"),
])
def test_bad_law_parameter_is_one_line_naming_file_muscle_and_key(tmp_path, hill, law, key):
    from pilotsim.cli import main

    case = _bad_model(tmp_path, hill, law)
    r = CliRunner().invoke(main, ["check", str(case)])
    assert r.exit_code == 2, r.output
    err = [ln for ln in r.output.strip().splitlines() if ln.strip() and not ln.startswith("using ")]
    assert len(err) == 1, r.output
    assert "m.yaml" in err[0] and key in err[0] and "upper" in err[0], err[0]


def _thelen_arm(tmp_path, tendon):
    """The default arm with every muscle turned into a Thelen2003 muscle of the same musculotendon
    reference length (Lopt = 0.6 L0, Lts = 0.4 L0, no pennation; a check model, not physiology)."""
    import yaml

    d = yaml.safe_load((HERE.parent / "models" / "upper_limb_pennestri2007.yaml").read_text())
    for m in d["muscles"]:
        L0 = m.pop("L0_m")
        m.pop("V0_m_s", None)
        m["law"] = "thelen2003"
        m["hill"] = {"Lopt_m": round(0.6 * L0, 6), "Lts_m": round(0.4 * L0, 6), "tendon": tendon}
    p = tmp_path / f"arm_{tendon}.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return load_case(HERE.parent / "cases" / "collective_left_p50.yaml", [f"model={p}"])


@pytest.mark.parametrize("tendon", ["rigid", "compliant"])
def test_inverse_chain_and_equilibrium_with_thelen_muscles(tmp_path, tendon):
    """The arm-only inverse chain with Thelen muscles: torques met (rigid tendon: the activation
    matrix is exact; compliant: refined with the tangent at the solution), and the Exudyn system
    built at that operating point is a static equilibrium (as tests/test_inverse.py for Pennestri)."""
    from pilotsim.stages.inverse import operating_point

    op = operating_point(_thelen_arm(tmp_path, tendon))
    res = op.info["inverse"]
    assert res.torque_residual.max() < 1e-8
    assert np.all((res.activation >= 0) & (res.activation <= 1)) and res.activation.max() > 0.05
    s = op.build()
    assert {law.tendon for law in s._laws} == {tendon}
    q = s.get_q()
    f, _ = s.residual(q)
    B = np.array([s.residual(q, lam=e)[0] - f for e in np.eye(s.nAE)]).T
    lam = np.linalg.lstsq(B, -f, rcond=None)[0]
    assert np.abs(B @ lam + f).max() < 1e-7 * max(1.0, np.abs(f).max())


def _lever_variant(tmp_path, tendon):
    import yaml

    m = yaml.safe_load((HERE / "models" / "lever_thelen.yaml").read_text())
    for mu in m["muscles"]:
        mu["hill"]["tendon"] = tendon
    (tmp_path / "lever.yaml").write_text(yaml.safe_dump(m, sort_keys=False))
    (tmp_path / "case.yaml").write_text(CASE.read_text().replace("model: ../models/lever_thelen.yaml",
                                                                 "model: lever.yaml"))
    return tmp_path / "case.yaml"


@pytest.mark.parametrize("tendon", ["rigid", pytest.param("compliant", marks=pytest.mark.slow)])
def test_linear_model_matches_direct_run_with_thelen_muscles(tmp_path, tendon):
    """3 Hz vertical seat sine on the Thelen lever, 10 s at dt 1 ms (rigid: symbolic C++ user
    functions, ~1 s; compliant: Python, ~15-35 s): the direct run's lever response equals the
    linear model's within 0.2 % and 0.2 deg at A = 0.1 m/s^2 (measured 0.065 % / 0.05 deg rigid;
    the gap grows with amplitude, 0.25 % at 0.4 m/s^2: the force-velocity curvature, not an
    error of the linearisation, which is the small-signal limit: 0.019 % at 0.025 m/s^2)."""
    from pilotsim.stages import direct
    from pilotsim.stages.equilibrium import fixed_activation_point
    from pilotsim.stages.linear import frequency_response, linearize

    op = fixed_activation_point(load_case(_lever_variant(tmp_path, tendon)))
    s = op.build()
    q, lam = s.solve_static()
    H_lin = frequency_response(linearize(s, q, lam), [3.0], input_axis="z")[0]
    r = direct.sine_run(op, "z", 3.0, 0.1, duration_s=10.0, settle_s=4.0, dt_s=1e-3)
    assert r.settled.all()
    assert abs(abs(r.H[0]) / abs(H_lin) - 1) < 2e-3
    assert abs(np.degrees(np.angle(r.H[0] / H_lin))) < 0.2


def test_importer_maps_millard_and_rigid_tendon_flags_and_reports_them(tmp_path):
    """A Millard2012EquilibriumMuscle becomes thelen2003 with Thelen's default curves (reported as
    an approximation); ignore_tendon_compliance gives a rigid tendon; --tendon overrides."""
    import re

    from pilotsim.model.osim_import import import_osim

    src = HERE.parents[1] / "shared" / "reference" / "opensim" / "arm26.osim"
    if not src.exists():
        pytest.skip("../shared/reference/opensim is absent")
    text = src.read_text()
    text = re.sub(r'<Thelen2003Muscle name="BRA">(.*?)</Thelen2003Muscle>',
                  lambda m: '<Millard2012EquilibriumMuscle name="BRA">' + m.group(1) + '</Millard2012EquilibriumMuscle>',
                  text, flags=re.S)
    text = text.replace('<Thelen2003Muscle name="TRIlat">',
                        '<Thelen2003Muscle name="TRIlat"><ignore_tendon_compliance>true</ignore_tendon_compliance>')
    f = tmp_path / "arm26_mixed.osim"
    f.write_text(text)
    d, rep = import_osim(f)
    mus = {m["name"]: m for m in d["muscles"]}
    assert mus["BRA"]["law"] == "thelen2003" and "curves" not in mus["BRA"]["hill"]
    assert mus["TRIlat"]["hill"]["tendon"] == "rigid" and mus["TRImed"]["hill"]["tendon"] == "compliant"
    txt = "\n".join(rep.lines())
    assert "muscle BRA: Millard2012EquilibriumMuscle -> thelen2003 with Thelen 2003 default curves" in txt
    d2, rep2 = import_osim(f, tendon="rigid")
    assert {m["hill"]["tendon"] for m in d2["muscles"]} == {"rigid"}
    assert "the source tendon is compliant" in "\n".join(rep2.lines())
