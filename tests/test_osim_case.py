"""An imported limb in a runnable case (issue 15: ``pilotsim import-osim ... --case-out``).

arm26 (2 DOF in a plane) gets a planar grip: the system has the lever's 1 DOF and no redundant
constraints; its operating points are checked by physical identities (constraint residuals, the
static equilibrium of the built system, virtual work along the lever's one DOF with moment arms
-dl/dq, K > 0 or a stated instability), not by fitted numbers. Seth 2019 (slow) with a spherical
grip. Needs ../shared/reference/opensim (skips without)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

REF = Path(__file__).resolve().parents[2] / "shared" / "reference" / "opensim"
ARM26 = REF / "arm26.osim"
SETH = REF / "ThoracoscapularShoulderModel.osim"
if not ARM26.exists():
    pytest.skip("../shared/reference/opensim is absent", allow_module_level=True)

GRIP26 = "r_ulna_radius_hand:0,-0.24,0"


def _import(tmp_path, osim, *extra, name="m"):
    from pilotsim.cli import main
    out, case = tmp_path / f"{name}.yaml", tmp_path / f"{name}_case.yaml"
    r = CliRunner().invoke(main, ["import-osim", str(osim), "--out", str(out), "--case-out", str(case), *extra])
    return r, out, case


@pytest.fixture(scope="module")
def arm26_case(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("arm26")
    r, _, case = _import(tmp, ARM26, "--grip", GRIP26, "--coord", "r_elbow_flex=1.5708")
    assert r.exit_code == 0, r.output
    return case


def test_arm26_case_is_planar_with_the_levers_one_dof(arm26_case):
    from pilotsim.backend.exudyn_backend import ExudynSystem
    from pilotsim.case.load import load_case
    from pilotsim.model.assembly import build_from_case

    d = yaml.safe_load(arm26_case.read_text())
    assert d["inceptor"]["grip"] == "planar" and d["side"] == "right"
    model = build_from_case(load_case(str(arm26_case)))
    dof = ExudynSystem(model).dof()
    # 2 arm DOF + 1 lever - 2 grip constraints; every algebraic equation independent
    assert dof["degreeOfFreedom"] == 1
    # the lever's grip at 50 % is the hand's grip point of the import posture
    np.testing.assert_allclose(model.inceptor.grip_point, model.grip_point, atol=1e-6)


def test_arm26_inverse_holds_the_lever_by_virtual_work(arm26_case):
    """At each position: constraint and torque residuals at rounding level, and virtual work
    along the system's one DOF: sum F_i dl_i/dphi + dV/dphi = 0 (V: gravity potential of arm and
    lever; the arm posture at lever angle phi is the IK solution, unique with the planar grip)."""
    from pilotsim.case.load import load_case
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.inverse import _free_arm, grip_target, run_inverse, solve_posture

    case = load_case(str(arm26_case))
    for pct in (10.0, 50.0, 90.0):
        model = model_at(case, pct)
        inc = model.inceptor
        res = run_inverse(case, model, [inc.angles0])
        assert res.constraint_residual.max() < 1e-12 and res.torque_residual.max() < 1e-8
        s = _free_arm(model)
        g = np.asarray(model.gravity)

        def state(phi):
            q, _ = solve_posture(s, grip_target(model, [phi]), q0=res.q[0])
            V = -sum(b.mass * g @ s.point(q, b.name, b.com) for b in model.bodies)
            dR = inc.rotation([phi]) @ inc.rotation(inc.angles0).T
            V -= inc.mass * g @ (inc.pivot + dR @ (inc.com - inc.pivot))
            return s.muscle_lengths(q), V
        h = 1e-5
        (lp, Vp), (lm, Vm) = state(inc.angles0[0] + h), state(inc.angles0[0] - h)
        F = res.muscle_force[0]
        work = F * (lp - lm) / (2 * h)
        # the arm holds the lever statically: the muscles' virtual work balances gravity's
        assert abs(work.sum() + (Vp - Vm) / (2 * h)) < 1e-4 * np.abs(work).sum()
        assert np.abs(work).sum() > 1.0  # the muscles do work along the lever's DOF (not a vacuous sum)


@pytest.mark.slow
def test_arm26_operating_points_are_equilibria_and_the_impedance_is_stated(arm26_case):
    from pilotsim.case.load import load_case
    from pilotsim.stages.impedance import equilibrium_multipliers, impedance_at
    from pilotsim.stages.inverse import operating_point

    case = load_case(str(arm26_case))
    op = operating_point(case, 90.0)
    s = op.build(kp=0.8, kd=0.08)
    q = s.get_q()
    lam = equilibrium_multipliers(s, q)
    f0 = np.abs(s.residual(q)[0]).max()
    assert np.abs(s.residual(q, lam=lam)[0]).max() < 1e-9 * f0
    _, imp, _ = impedance_at(op, freqs_hz=np.array([1.0]), kp=0.8, kd=0.08)
    J, K, R = float(imp.J[0, 0]), float(imp.K[0, 0]), float(imp.R[0, 0])
    # the lever's own inertia about the hinge (light preset, m L^2 / 3) is a lower bound of J
    assert J > op.model.inceptor.spec.inertia and R > 0
    assert K > 0 and np.isfinite(imp.f_hz[0])


def test_planar_grip_jacobian_is_the_derivative_of_its_residual(arm26_case):
    from pilotsim.case.load import load_case
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.inverse import _free_arm, grip_jacobian, grip_residual, grip_target, solve_posture

    model = model_at(load_case(str(arm26_case)), 10.0)
    s = _free_arm(model)
    t = grip_target(model, model.inceptor.angles0)
    assert t.plane.shape == (2, 3) and np.allclose(t.plane @ model.inceptor.axes[0], 0)
    q, _ = solve_posture(s, t)
    assert np.abs(grip_residual(s, q, t)).max() < 1e-12
    # the hand point is held in the lever's plane only: off the lever's point along the hinge axis
    p = s.point(q, model.grip_body, model.grip_point)
    off = (p - t.point) @ model.inceptor.axes[0]
    assert 1e-5 < abs(off) < 0.02  # arm26's axes are 3.4-3.7 deg off the hinge axis
    h = 1e-7
    Jfd = np.column_stack([(grip_residual(s, q + h * e, t) - grip_residual(s, q - h * e, t)) / (2 * h)
                           for e in np.eye(s.n)])
    np.testing.assert_allclose(grip_jacobian(s, q, t), Jfd, atol=1e-7)


def test_case_out_bad_input_is_one_line(tmp_path):
    # no --grip
    r, out, case = _import(tmp_path, ARM26, name="a")
    assert r.exit_code == 2 and not case.exists() and "--grip" in r.output
    assert len([x for x in r.output.splitlines() if x.strip()]) == 1
    # a weld on a 2-DOF arm
    r, out, case = _import(tmp_path, ARM26, "--grip", GRIP26, "--case-grip", "weld", name="b")
    assert r.exit_code == 2 and not case.exists() and "--case-grip weld" in r.output
    assert len([x for x in r.output.splitlines() if x.strip().startswith("Error")]) == 1
    # the import posture's straight elbow: the lever lowered to 10 % pulls the grip out of reach
    r, out, case = _import(tmp_path, ARM26, "--grip", GRIP26, name="c")
    assert r.exit_code == 2 and not case.exists() and "not reachable at 10%" in r.output
    assert len([x for x in r.output.splitlines() if x.strip().startswith("Error")]) == 1
    # unknown grip body
    r, out, case = _import(tmp_path, ARM26, "--grip", "hand:0,0,0", name="d")
    assert r.exit_code == 2 and not out.exists() and not case.exists()


@pytest.mark.slow
@pytest.mark.skipif(not SETH.exists(), reason="Seth 2019 model absent")
@pytest.mark.parametrize("paths", [["--straight-lines"], []], ids=["straight", "wrapped"])
def test_seth2019_case_runs_inverse_with_a_spherical_grip(tmp_path, paths):
    """Straight lines, and (2026-12-25) the wrapped paths with the moving points: the same
    identities; the wrapped case costs minutes (docs/osim_import.md)."""
    from pilotsim.backend.exudyn_backend import ExudynSystem
    from pilotsim.case.load import load_case
    from pilotsim.model.assembly import build_from_case
    from pilotsim.stages.impedance import equilibrium_multipliers, impedance_at
    from pilotsim.stages.inverse import operating_point

    r, _, case_file = _import(tmp_path, SETH, "--base", "thorax", *paths, "--grip", "hand:0,-0.07,0")
    assert r.exit_code == 0, r.output
    d = yaml.safe_load(case_file.read_text())
    assert d["inceptor"]["grip"] == "spherical" and d["activation"]["shoulder_reserve"] is True
    case = load_case(str(case_file))
    model = build_from_case(case)
    # 8 limb DOF (SC 2, scapula 6 - AC 3, GH 3; elbow and wrist locked) + 1 lever - 3
    assert ExudynSystem(model).dof()["degreeOfFreedom"] == 6
    op = operating_point(case, 50.0)
    inv = op.info["inverse"]
    assert inv.constraint_residual.max() < 1e-12 and inv.torque_residual.max() < 1e-8
    s = op.build(kp=0.8, kd=0.08)
    q = s.get_q()
    lam = equilibrium_multipliers(s, q)
    assert np.abs(s.residual(q, lam=lam)[0]).max() < 1e-6 * max(1.0, np.abs(s.residual(q)[0]).max())
    _, imp, _ = impedance_at(op, freqs_hz=np.array([1.0]), kp=0.8, kd=0.08)
    assert float(imp.J[0, 0]) > model.inceptor.spec.inertia and float(imp.R[0, 0]) > 0
    assert float(imp.K[0, 0]) > 0 and np.isfinite(imp.f_hz[0])
