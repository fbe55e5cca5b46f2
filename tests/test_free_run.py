"""Free forward run (pilotsim.stages.free_run, `pilotsim simulate`).

Known answer: released from rest, the first instants follow the constrained accelerations of the
equations of motion, M qdd = f + C^T lambda, C qdd = 0 (at rest), solved here independently of
Exudyn's integrator from Exudyn's mass matrix, forces and constraint Jacobian: the simulated body
displacements at t = 2 ms equal 1/2 qdd t^2 within 2 %."""
from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.backend.exudyn_backend import ExudynSystem
from pilotsim.case.load import load_case
from pilotsim.model.assembly import build_from_case
from pilotsim.stages.free_run import free_run


def test_first_instants_follow_the_constrained_accelerations():
    case = load_case("collective_left_p50")
    run = free_run(case, duration_s=0.004, dt_s=1e-4, activation=0.05, output_rate_hz=1e4)
    s = ExudynSystem(build_from_case(case), inceptor=False, muscles=True, gravity=True)
    s.set_activations(np.full(len(s.muscle_items), 0.05))
    s.set_reflex(0.0, 0.0)
    q0 = s.get_q()
    M, f, C = s.mass_matrix(q0), s.forces(q0), s.C(q0)
    n, m = M.shape[0], C.shape[0]
    A = np.block([[M, -C.T], [C, np.zeros((m, m))]])
    qdd = np.linalg.lstsq(A, np.concatenate([f, np.zeros(m)]), rcond=None)[0][:n]
    k = int(np.argmin(np.abs(run.t - 0.002)))
    t = run.t[k]
    checked = 0
    for i, b in enumerate(run.body_names):
        pred = 0.5 * qdd[s.ltg[b][:3]] * t ** 2
        sim = run.body_pos[k, i] - run.body_pos[0, i]
        if np.linalg.norm(pred) > 1e-7:
            assert np.linalg.norm(sim - pred) <= 0.02 * np.linalg.norm(pred), (b, sim, pred)
            checked += 1
    assert checked >= 3
    # the joints hold during the run: the humero-ulnar centre seen from the humerus and from the
    # ulna stays one point
    hu = s.model.body("humerus").points["hu"]
    ih, iu = run.body_names.index("humerus"), run.body_names.index("ulna")
    for j in range(len(run.t)):
        ph = run.body_pos[j, ih] + run.body_rot[j, ih] @ s.local("humerus", hu)
        pu = run.body_pos[j, iu] + run.body_rot[j, iu] @ s.local("ulna", hu)
        assert np.linalg.norm(ph - pu) < 1e-8
    s.close_solver()


def test_simulate_command_and_bad_input(tmp_path):
    from pilotsim.cli import main

    out, html = tmp_path / "fr.h5", tmp_path / "fr.html"
    r = CliRunner().invoke(main, ["simulate", "collective_left_p50", "--duration", "0.05", "--activation", "0.05",
                                  "--out", str(out), "--animate", str(html)])
    assert r.exit_code == 0, r.output
    assert "elbow_flexion" in r.output and out.exists() and html.exists()
    from pilotsim.io.hdf5 import read_stage

    d = read_stage(out, "free_run")
    assert np.asarray(d["theta"]).shape[1] == 7
    # the reference posture is the run's start: elbow at 90 deg in the arm file
    assert np.degrees(np.asarray(d["theta"])[0, 3]) == pytest.approx(90.0, abs=1e-6)
    bad = tmp_path / "bad.h5"
    for args, key in ((["--duration", "0"], "--duration"), (["--activation", "1.5"], "--activation")):
        r = CliRunner().invoke(main, ["simulate", "collective_left_p50", *args, "--out", str(bad)])
        assert r.exit_code == 2 and key in r.output and "Traceback" not in r.output and not bad.exists()


def test_non_finite_impedance_is_a_solver_error_not_an_unstable_setting(tmp_path, monkeypatch):
    """A stiffness beyond double precision (issue 19: 1e308 stored K = inf, then reported as
    'unstable'): the input is refused by the schema's general bound (exit 2, one line naming the
    key), and a linear model that still gives a non-finite K stops the impedance stage with one
    line naming the position (SolveError, exit 3), not an 'unstable' row."""
    from dataclasses import replace

    from pilotsim.case.load import load_case
    from pilotsim.cli import main
    from pilotsim.errors import SolveError
    from pilotsim.stages import impedance as imp_mod
    from pilotsim.stages.inverse import operating_point

    out = tmp_path / "x.h5"
    r = CliRunner().invoke(main, ["impedance", "collective_left_p50", "--set", "inceptor.stiffness_n_m_rad=1e308",
                                  "--position", "50", "--out", str(out)])
    err = [ln for ln in r.output.splitlines() if ln.strip() and not ln.startswith("using ")]
    assert r.exit_code == 2 and len(err) == 1 and "inceptor.stiffness_n_m_rad" in err[0], r.output
    assert not out.exists()
    real = imp_mod.equivalent_impedance
    monkeypatch.setattr(imp_mod, "equivalent_impedance", lambda lm: replace(real(lm), K=real(lm).K * np.inf))
    op = operating_point(load_case("collective_left_p50"), 50.0)
    with pytest.raises(SolveError) as e:
        imp_mod.impedance_at(op, freqs_hz=[1.0, 2.0])
    assert "non-finite K" in str(e.value) and "50 %" in str(e.value) and "\n" not in str(e.value)
