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


def pilotsim_table(model, coords: list[str], grid: list[dict], default: dict):
    """(lengths (P, nm), moment arms (P, nm, nc), seconds) of the imported model at the poses."""
    from pilotsim.backend.exudyn_backend import ExudynSystem
    s = ExudynSystem(model, inceptor=False, gravity=False)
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
    import opensim as osim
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
