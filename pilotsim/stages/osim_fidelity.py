"""Import fidelity against OpenSim (issue 15.4): musculotendon length and moment arm per muscle of
an imported model over a grid of poses, pilotsim (Exudyn backend, numpy path kinematics) vs
OpenSim (``opensim`` wheel, an optional extra).

Poses are set by joint coordinates: :func:`revolute_chain_q` turns OpenSim coordinate offsets
from the import pose into the Exudyn system's coordinates for models whose imported joints are
revolute (arm26: shoulder elevation, elbow flexion). pilotsim's moment arm is -dl/dtheta by
central differences of the path length (step 1e-6 rad); OpenSim's is its ``computeMomentArm``
and, as a check of that number, -dl/dtheta of its own ``getLength``.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

FD_STEP = 1e-6


def revolute_chain_q(system, model, dtheta: dict) -> np.ndarray:
    """ODE2 coordinates of ``system`` (built in the model's reference posture) with each revolute
    joint turned by ``dtheta[joint angle name]`` [rad] from the reference posture (joints not
    named stay at 0). Angles are matched to joints through the model's angle definitions
    (parent, child)."""
    by_pair = {(a.parent, a.child): a.name for a in model.angles}
    motion = {"base": (np.eye(3), np.zeros(3))}      # x -> R x + t, model frame
    todo = [j for j in model.joints]
    while todo:
        done = False
        for j in list(todo):
            if j.parent not in motion:
                continue
            Rp, tp = motion[j.parent]
            th = dtheta.get(by_pair.get((j.parent, j.child), ""), 0.0) if j.type == "revolute" else 0.0
            Rj = Rotation.from_rotvec(np.asarray(j.axis, float) * th).as_matrix() if th else np.eye(3)
            pj = np.asarray(j.position, float)
            # rotation about the joint (reference-posture position and axis), then the parent's motion
            R = Rp @ Rj
            t = Rp @ (pj - Rj @ pj) + tp
            motion[j.child] = (R, t)
            todo.remove(j)
            done = True
        if not done:
            raise ValueError(f"joints not connected to the base: {[j.name for j in todo]}")
    q = np.zeros(system.n)
    for b in system.body_names:
        if b not in motion:
            continue
        R, t = motion[b]
        c_ref, R_ref = system.com[b], system.R_ref[b]
        x, y, z, w = Rotation.from_matrix(R @ R_ref).as_quat()
        ep = np.array([w, x, y, z])
        ref = system.ref[b]
        if ep @ ref[3:7] < 0:
            ep = -ep
        q[system.ltg[b]] = np.concatenate([R @ c_ref + t, ep]) - ref
    return q


def pilotsim_table(model, coords: list[str], grid: list[dict], default: dict, system=None):
    """(lengths (P, nm), moment arms (P, nm, nc), seconds) of the imported model at the poses."""
    from pilotsim.backend.exudyn_backend import ExudynSystem
    s = system if system is not None else ExudynSystem(model, inceptor=False, gravity=False)
    t0 = time.perf_counter()
    L = np.zeros((len(grid), len(model.muscles)))
    R = np.zeros((len(grid), len(model.muscles), len(coords)))
    for i, pose in enumerate(grid):
        d = {c: pose[c] - default[c] for c in coords}
        L[i] = s.muscle_lengths(revolute_chain_q(s, model, d))
        for k, c in enumerate(coords):
            dp, dm = dict(d), dict(d)
            dp[c] += FD_STEP
            dm[c] -= FD_STEP
            R[i, :, k] = -(s.muscle_lengths(revolute_chain_q(s, model, dp))
                           - s.muscle_lengths(revolute_chain_q(s, model, dm))) / (2 * FD_STEP)
    return L, R, time.perf_counter() - t0


def opensim_table(path: Path, muscles: list[str], coords: list[str], grid: list[dict]):
    """(lengths, computeMomentArm, -dl/dq of getLength, seconds) from OpenSim at the poses."""
    from pilotsim.opensim_lib import import_opensim
    osim = import_opensim()
    m = osim.Model(str(path))
    st = m.initSystem()
    cs = m.getCoordinateSet()
    mus = [m.getMuscles().get(n) for n in muscles]
    t0 = time.perf_counter()
    L = np.zeros((len(grid), len(muscles)))
    R = np.zeros((len(grid), len(muscles), len(coords)))
    Rfd = np.zeros_like(R)

    def lengths(pose):
        for c, v in pose.items():
            cs.get(c).setValue(st, float(v), False)
        m.assemble(st)
        m.realizePosition(st)
        return np.array([mu.getLength(st) for mu in mus])

    for i, pose in enumerate(grid):
        L[i] = lengths(pose)
        for k, c in enumerate(coords):
            R[i, :, k] = [mu.computeMomentArm(st, cs.get(c)) for mu in mus]
        for k, c in enumerate(coords):
            pp, pm = dict(pose), dict(pose)
            pp[c] += FD_STEP
            pm[c] -= FD_STEP
            Rfd[i, :, k] = -(lengths(pp) - lengths(pm)) / (2 * FD_STEP)
        lengths(pose)
    return L, R, Rfd, time.perf_counter() - t0


# ---------------------------------------------------------------------------------------- forces
def pilotsim_torques(model, coords: list[str], grid: list[dict], default: dict, activation: float):
    """(joint torques (P, nc) [N m], tensions (P, nm) [N], seconds) of the imported model's muscles
    at constant ``activation``, isometric (ldot = 0), at the poses: torque_c = sum_i F_i r_ic with
    pilotsim's moment arms r = -dl/dtheta (central differences, as :func:`pilotsim_table`) and the
    tensions of each muscle's own law (pilotsim.model.muscle_law)."""
    from pilotsim.backend.exudyn_backend import ExudynSystem
    s = ExudynSystem(model, inceptor=False, gravity=False)
    s.set_activations(np.full(len(model.muscles), float(activation)))
    t0 = time.perf_counter()
    L, R, _ = pilotsim_table(model, coords, grid, default, system=s)
    F = np.zeros_like(L)
    for i in range(len(grid)):
        F[i] = s.lawset.evaluate(L[i], np.zeros(len(model.muscles)), np.full(len(model.muscles), float(activation)),
                                 derivatives=False) * np.array([m.F0 for m in model.muscles])
    T = np.einsum("pm,pmc->pc", F, R)
    return T, F, time.perf_counter() - t0


def opensim_torques(path: Path, muscles: list[str], coords: list[str], grid: list[dict], activation: float):
    """(joint torques (P, nc), tendon forces (P, nm), seconds) from OpenSim: every muscle's
    activation set to ``activation``, ``equilibrateMuscles`` (the fibre-tendon equilibrium at zero
    fibre velocity), torque_c = sum_i getTendonForce_i computeMomentArm_ic."""
    from pilotsim.opensim_lib import import_opensim
    osim = import_opensim()
    m = osim.Model(str(path))
    st = m.initSystem()
    cs = m.getCoordinateSet()
    mus = [m.getMuscles().get(n) for n in muscles]
    t0 = time.perf_counter()
    T = np.zeros((len(grid), len(coords)))
    F = np.zeros((len(grid), len(muscles)))
    for i, pose in enumerate(grid):
        for c, v in pose.items():
            cs.get(c).setValue(st, float(v), False)
            cs.get(c).setSpeedValue(st, 0.0)
        m.assemble(st)
        for mu in mus:
            mu.setActivation(st, float(activation))
        m.equilibrateMuscles(st)
        m.realizeDynamics(st)
        F[i] = [mu.getTendonForce(st) for mu in mus]
        for k, c in enumerate(coords):
            T[i, k] = sum(F[i, j] * mu.computeMomentArm(st, cs.get(c)) for j, mu in enumerate(mus))
    return T, F, time.perf_counter() - t0


# ------------------------------------------------------------------------------------------ drop
def pilotsim_drop(model, coords: list[str], start: dict, default: dict, *, activation: float, duration_s: float,
                  dt_s: float = 1e-3, simulate_kw: dict | None = None):
    """Free forward run of the imported model under gravity from rest at the joint coordinates
    ``start`` (offsets from the import pose ``default``), every muscle at ``activation``; returns
    (t, coordinate angles (T, nc) [rad, OpenSim's definition: default + rotation about each
    revolute axis], seconds). ``simulate_kw``: further integrator settings for
    :meth:`ExudynSystem.simulate` (rel_tol, spectral_radius, ...; the speed benchmark's
    settings study)."""
    from pilotsim.backend.exudyn_backend import ExudynSystem
    s = ExudynSystem(model, inceptor=False, gravity=True)
    s.set_activations(np.full(len(model.muscles), float(activation)))
    s.set_reflex(0.0, 0.0)
    q0 = revolute_chain_q(s, model, {c: start[c] - default[c] for c in coords})
    s.set_initial(q0)
    t0 = time.perf_counter()
    out = s.simulate(duration_s, dt_s, muscle_lengths=False, **(simulate_kw or {}))
    sec = time.perf_counter() - t0
    s.close_solver()
    # relative rotation of each revolute joint's child to its parent about the joint axis
    names = list(s.bodies)
    by_pair = {(a.parent, a.child): a.name for a in model.angles}
    ang = np.zeros((len(out["t"]), len(coords)))
    for j in model.joints:
        name = by_pair.get((j.parent, j.child))
        if j.type != "revolute" or name not in coords:
            continue
        k = coords.index(name)
        Rc = out["body_rot"][:, names.index(j.child)]
        Rp = np.broadcast_to(np.eye(3), Rc.shape) if j.parent == "base" else out["body_rot"][:, names.index(j.parent)]
        rel = np.einsum("tji,tjk->tik", Rp, Rc)   # child in parent axes (both identity at the import pose)
        ang[:, k] = Rotation.from_matrix(rel).as_rotvec() @ np.asarray(j.axis, float) + default[name]
    return np.asarray(out["t"]), ang, sec


def opensim_drop(path: Path, coords: list[str], start: dict, *, activation: float, duration_s: float,
                 accuracy: float = 1e-6):
    """OpenSim's forward integration of the same drop: coordinates at ``start``, speeds 0, every
    muscle's excitation AND activation state at ``activation`` (so its activation dynamics hold it
    there), fibres equilibrated, gravity on; (t, angles (T, nc), seconds)."""
    from pilotsim.opensim_lib import import_opensim
    osim = import_opensim()
    m = osim.Model(str(path))
    ctrl = osim.PrescribedController()
    mus = m.getMuscles()
    for i in range(mus.getSize()):
        ctrl.addActuator(mus.get(i))
        ctrl.prescribeControlForActuator(mus.get(i).getName(), osim.Constant(float(activation)))
    m.addController(ctrl)
    rep = osim.StatesTrajectoryReporter()
    rep.setName("rep")
    rep.set_report_time_interval(0.01)
    m.addComponent(rep)
    st = m.initSystem()
    cs = m.getCoordinateSet()
    for c, v in start.items():
        cs.get(c).setValue(st, float(v), False)
        cs.get(c).setSpeedValue(st, 0.0)
    m.assemble(st)
    for i in range(mus.getSize()):
        mus.get(i).setActivation(st, float(activation))
    m.equilibrateMuscles(st)
    mgr = osim.Manager(m)
    mgr.setIntegratorAccuracy(accuracy)
    st.setTime(0.0)
    mgr.initialize(st)
    t0 = time.perf_counter()
    mgr.integrate(duration_s)
    sec = time.perf_counter() - t0
    traj = rep.getStates()
    t = np.array([traj.get(i).getTime() for i in range(traj.getSize())])
    ang = np.array([[cs.get(c).getValue(traj.get(i)) for c in coords] for i in range(traj.getSize())])
    return t, ang, sec


def osim_motion_q(system, osim, q_import: dict, q: dict, origin) -> np.ndarray:
    """ODE2 coordinates of ``system`` (an imported model built in its reference posture = the
    OpenSim pose ``q_import``) with every body moved as OpenSim's forward kinematics
    (:meth:`pilotsim.model.osim_import.OsimModel.forward_kinematics`, the same as OpenSim's to
    rounding) moves it from ``q_import`` to ``q``: any joint type, also the ones the import
    approximates (the path lengths then follow OpenSim's body motion exactly; the pilotsim joints
    may be violated, which the lengths do not use). ``origin``: the import's model origin in
    OpenSim ground (``A (x - origin)``)."""
    from pilotsim.model.osim_import import A

    X0, X1 = osim.forward_kinematics(q_import), osim.forward_kinematics(q)
    O = np.asarray(origin, float)
    out = np.zeros(system.n)
    for b in system.body_names:
        if b not in X0:
            continue
        M = X1[b] * X0[b].inv()                    # ground motion of the body
        R = A @ M.R @ A.T
        t = A @ (M.R @ O + M.p - O)
        c_ref, R_ref = system.com[b], system.R_ref[b]
        x, y, z, w = Rotation.from_matrix(R @ R_ref).as_quat()
        ep = np.array([w, x, y, z])
        ref = system.ref[b]
        if ep @ ref[3:7] < 0:
            ep = -ep
        out[system.ltg[b]] = np.concatenate([R @ c_ref + t, ep]) - ref
    return out


def pilotsim_table_osim(model, osim, origin, coords: list[str], grid: list[dict]):
    """As :func:`pilotsim_table` for any imported model: poses by :func:`osim_motion_q`, moment
    arms -dl/dq by central differences over the OpenSim coordinates."""
    from pilotsim.backend.exudyn_backend import ExudynSystem
    s = ExudynSystem(model, inceptor=False, gravity=False)
    q0 = osim.coordinates()
    t0 = time.perf_counter()
    L = np.zeros((len(grid), len(model.muscles)))
    R = np.zeros((len(grid), len(model.muscles), len(coords)))

    def lengths(pose):
        return s.muscle_lengths(osim_motion_q(s, osim, q0, {**q0, **pose}, origin))
    for i, pose in enumerate(grid):
        L[i] = lengths(pose)
        for k, c in enumerate(coords):
            dp, dm = dict(pose), dict(pose)
            dp[c] += FD_STEP
            dm[c] -= FD_STEP
            R[i, :, k] = -(lengths(dp) - lengths(dm)) / (2 * FD_STEP)
    return L, R, time.perf_counter() - t0
