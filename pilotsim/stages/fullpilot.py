"""Operating point and BDFT of a composed seated pilot: a torso with 1-2 limbs, each hand on an inceptor.

Models: composition files (``compose:``, :mod:`pilotsim.model.compose`), e.g.
``models/pilot_torso_left_arm.yaml`` with ``cases/collective_left_p50_torso.yaml``; see
docs/fullpilot_assembly.md. One solver for every composition, :func:`composed_point`; the older
entry points (:func:`operating_point`, :func:`two_arm_point`, :func:`two_arm_point_6body`,
:func:`point_for_case`) call it.

The inverse chain (:mod:`pilotsim.stages.inverse`) works on a limb hanging from ``base``; it is
not run on the composed system (no torso IK). Each limb's arm-only case is derived from the
composition and the case (:func:`limb_chains`: the limb file, side, the inceptor its hand holds,
activation, reflex; since 2026-12-17, before which the shipped clamped cases were hard-coded), and:

(a) seated torso: the torso's own static equilibrium in gravity (no arm) gives the first
    pose of each attachment body (T3), hence the shoulder position p_sh (the attachment point);
(b) arm relative to the torso: each limb's arm-only case with
    ``shoulder_position_m`` = p_sh and its thorax-side muscle points turned with T3
    (:func:`arm_case_on_thorax`), through :func:`pilotsim.stages.inverse.operating_point` (IK
    with the ergonomy potential, ID, min-norm activations, reserves); its absolute body poses are
    the composed system's arm poses (``l_`` prefix), the torso bodies at their current poses;
(c) the composed system (activations, reserve torques and reflex of (b), reserves' reactions
    now on T3) is not exactly in equilibrium: the arm's weight and the hand's load now act on the
    torso. Newton steps with the full stiffness (:func:`static_solve`) give the equilibrium
    with the activations fixed and the reflex on (without reflex the arm on the collective is
    statically unstable at 50 %, docs/status.md). The torso poses of that equilibrium restart
    (b) (new p_sh and T3 rotation, the lever back at the case position) until the shoulder
    moves by less than ``tol_m``; the residuals before and after each static solve are recorded
    (the residual before the last solve measures how far the arm-only operating point is from
    an equilibrium of the whole pilot);
(d) linearisation with the reflex (:func:`pilotsim.stages.linear.linearize` on the equilibrium,
    multipliers by :func:`pilotsim.stages.impedance.equilibrium_multipliers`), equivalent
    impedance J, K, R at the lever and the lever-rotation BDFT per seat z acceleration.

Since 2026-12-17 the arm-only chain of (b) measures the shoulder angles (and the ergonomy the
IK minimises) from the turned thorax (the written limb file's ``base_axes``), as the composed
model measures them from T3, which is tilted at the seated equilibrium (4.4 deg, mostly a
lateral lean to the loaded side; ``info['t3_tilt_deg']``); before, they were measured from the seat axes
(``turn_thorax=False`` still gives that, with unturned muscle points too).
"""
from __future__ import annotations

import dataclasses

import math
import time
import tempfile
from pathlib import Path
from dataclasses import dataclass, field

import numpy as np
from pilotsim.backend.exudyn_backend import Excitation, ExudynSystem
from pilotsim.errors import CaseError, SolveError
from pilotsim.numerics import (  # noqa: F401 - projected_residual, single_thread_blas: re-exported for callers
    lsq_multipliers, projected_residual, single_thread_blas, static_solve)

ATTACH = "T3"
PREFIX = "l_"
SHOULDER_POINT = "gh_left"
TORSO_MODEL = "torso_spine_kitazaki1997"
ARM_CASE = "collective_left_p50"
TORSO_CASE = "collective_left_p50_torso"
BDFT_FREQS_HZ = np.geomspace(0.5, 10.0, 200)


# ---------------------------------------------------------------------------- helpers
def _case(path_or_case):
    from pilotsim.case.load import load_case
    return load_case(str(path_or_case)) if not hasattr(path_or_case, "spec") else path_or_case


def case_with(case, **update):
    """A copy of a loaded case with spec fields replaced (e.g. shoulder_position_m)."""
    spec = case.spec.model_copy(update=update)
    return dataclasses.replace(case, spec=spec)


def shoulder_point(model) -> np.ndarray:
    return np.asarray(model.body(ATTACH).points[SHOULDER_POINT], float)


def torso_seated_poses(gravity=(0.0, 0.0, -9.81), pilot=None, posture=None, contacts=(), torso_model=TORSO_MODEL):
    """(a) torso-only seated static equilibrium: (body -> (CoM, R), residual [N], postural
    torques). ``contacts``: the seat contacts of the case (``case.spec.seat.contacts``). With a
    ``posture`` spec (case ``posture:``) the equilibrium meets the head-orientation / C1 targets
    with postural torques (:mod:`pilotsim.stages.posture`, 'parent>child' -> N m); else {}."""
    from pilotsim.model.assembly import build_model
    from pilotsim.stages import posture as pst
    from pilotsim.stages.wholebody import static_equilibrium

    model = build_model(torso_model, gravity=gravity, pilot=pilot, contacts=contacts)
    keys = pst.postural_levels(model, posture.levels) if posture is not None else []
    s = ExudynSystem(model, inceptor=False, muscles=False, reserve_bodies=tuple(keys))
    q, _, res = static_equilibrium(s)
    tau = {}
    if posture is not None:
        sol = pst.solve(s, pst.PostureTargets.from_spec(posture, model), keys, q0=q,
                        stage="postural control of the seated torso (no arms)")
        q, res, tau = sol.q, sol.static_residual_n, sol.torques
    poses = {b: s.pose(q, b) for b in s.body_names}
    s.close_solver()
    return poses, res, tau


class _Posture:
    """The case's postural control on a composed model (None spec: passive torso)."""

    def __init__(self, case, model):
        from pilotsim.stages import posture as pst

        self.spec = case.spec.posture
        self.keys, self.targets = [], None
        if self.spec is not None:
            self.keys = pst.postural_levels(model, self.spec.levels)
            self.targets = pst.PostureTargets.from_spec(self.spec, model)

    def seated_torso(self, model, case):
        """Step (a) for the case: :func:`torso_seated_poses` -> (poses, residual, torques)."""
        return torso_seated_poses(model.gravity, case.spec.pilot, self.spec, case.spec.seat.contacts,
                                  torso_model=composition_torso(case))

    def equilibrium(self, system, tau, stage, backtrack=False):
        """(q, lambda, residual, info, tau) of the composed system: :func:`static_solve`, or the
        postural-control solve (which has its own backtracking) when the case has ``posture:``."""
        if self.spec is None:
            q, lam, res, info = static_solve(system, stage=stage, backtrack=backtrack)
            return q, lam, res, info, {}
        from pilotsim.stages import posture as pst

        sol = pst.solve(system, self.targets, self.keys, tau0=tau, stage=stage)
        info = {"newton_steps": sol.iterations, "residual_n": sol.static_residual_n,
                "force_scale_n": sol.force_scale_n, "seconds": sol.seconds,
                "posture_target_residual": sol.target_residual, "posture_stalled": sol.stalled,
                "posture_torque_max_n_m": max(sol.torque_norms.values())}
        return sol.q, sol.lam, sol.static_residual_n, info, sol.torques


def arm_poses_in_composed(arm_op, prefix=PREFIX) -> dict:
    """The arm-only operating point's absolute body poses under the composed model's names."""
    out = {}
    for b, pose in arm_op.poses.items():
        out[b if b in ("inceptor", "gimbal") else prefix + b] = (np.asarray(pose[0]), np.asarray(pose[1]))
    return out


def map_reserves(reserves: dict, prefix=PREFIX, attach=ATTACH) -> dict:
    out = {}
    for key, tau in reserves.items():
        p, c = key.split(">")
        p = attach if p == "base" else prefix + p
        out[f"{p}>{prefix + c}"] = np.asarray(tau, float)
    return out


def arm_case_on_thorax(arm_case, p_sh, R3, workdir):
    """The arm-only case clamped at ``p_sh`` with its thorax (``base``) turned by ``R3``: every
    point the arm file puts on ``base`` (thorax-side muscle origins, markers) is rotated about the
    shoulder centre, so that the arm-only muscle paths equal the composed model's with T3 at the
    rotation R3. Written as a temporary model file (``workdir``) because the inverse chain builds
    its systems from the case. The motor-joint angles with parent ``base`` (and so the ergonomy
    the IK minimises) are measured from the turned thorax (the written file's ``base_axes`` = R3
    in the file's frame), as the composed model measures them from T3."""
    import yaml

    from pilotsim.model.assembly import MIRROR, load_model_file
    from pilotsim.schema import yaml_load

    mf, path = load_model_file(arm_case.spec.model, arm_case.path.parent)
    raw = yaml_load(path.read_text())
    M = MIRROR if arm_case.spec.side != mf.side else np.eye(3)
    A = M @ np.asarray(R3, float) @ M  # p_file -> M R3 M p_file, placed as p_sh + M (.) = p_sh + R3 M p_file

    def rot(p):
        return p if isinstance(p, str) else [float(x) for x in A @ np.asarray(p, float)]
    for m in raw.get("muscles", []):
        for att in [m["origin"], *m.get("via", []), m["insertion"]]:
            if att["body"] == "base":
                if att.get("moving") is not None:   # its frame (origin_m, axes) would have to turn too
                    raise SolveError(f"{path}: muscle {m['name']}: a moving path point on base cannot be turned "
                                     f"with the thorax")
                att["point_m"] = rot(att["point_m"])
        for w in m.get("wrap", []) or []:
            # a wrap surface on the thorax (full 6-body limb: Seth's thorax ellipsoid) turns with it
            if w["body"] == "base":
                for k in ("center_m", "axis", "x_axis"):
                    if w.get(k) is not None:
                        w[k] = rot(w[k])
    for cj in raw.get("coordinates", []):
        if "base" in (cj["parent"], cj["child"]):   # its frames on the thorax would have to turn too
            raise SolveError(f"{path}: coordinates {cj['name']}: a joint on base followed by moving/conditional "
                             f"path points cannot be turned with the thorax")
    for mk in raw.get("markers", []):
        if mk["body"] == "base":
            mk["point_m"] = rot(mk["point_m"])
    for j in raw.get("joints", []):
        if j["parent"] == "base" and j["type"] not in ("spherical", "bushing", "universal"):
            raise SolveError(f"{path}: joint {j['name']}: only a spherical or universal joint or a bushing on base "
                             f"can be turned with the thorax")
        if j["parent"] == "base" and j["type"] == "universal":
            # (the full 6-body limb's sternoclavicular joint, Seth 2019's 2 rotations) the thorax-fixed
            # axis turns with the thorax, the clavicle's stays: the joint holds where the turned axis1 is
            # perpendicular to the clavicle's axis2, as in the composed model with T3 turned by R3
            if j.get("parent_axis1") is not None:
                raise SolveError(f"{path}: joint {j['name']}: a universal joint with a parent_axis1 cannot be turned")
            j["parent_axis1"] = rot(j["axis1"])
        if j["parent"] == "base" and j["type"] == "bushing":
            # a bushing on the thorax (6-body limb: scapulothoracic): its thorax-side frame turns with the
            # thorax (point and axes); the limb-side point stays the limb's reference point, so the bushing is
            # unloaded when the limb is turned with the thorax, as in the composed model
            if j.get("parent_frame") is not None:
                raise SolveError(f"{path}: joint {j['name']}: a bushing with a parent_frame cannot be turned")
            if isinstance(j["position_m"], str):
                raise SolveError(f"{path}: joint {j['name']}: give the bushing position as coordinates")
            j["parent_frame"] = {"position_m": rot(j["position_m"]), "axes": [[float(x) for x in A[:, k]]
                                                                             for k in range(3)]}
        elif j["parent"] == "base" and not np.allclose(j["position_m"], 0.0):
            j["position_m"] = rot(j["position_m"])
    # the motor angles of the joints on base (and the ergonomy) measured from the turned thorax,
    # as the composed model measures them from T3 (before 2026-12-17: from the seat axes); in the
    # file's frame (mirrored back like the points: build_model mirrors it again, exactly)
    raw["base_axes"] = [[float(x) for x in A[:, k]] for k in range(3)]
    raw["name"] = raw["name"] + "_on_turned_thorax"
    out = Path(workdir) / (path.stem + "_on_turned_thorax.yaml")
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml's emitter when there (faster)
    out.write_text(yaml.dump(raw, Dumper=dumper, sort_keys=False))
    return case_with(arm_case, model=str(out), shoulder_position_m=[float(x) for x in p_sh])


def _tilt_deg(R) -> float:
    return math.degrees(math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(R) - 1.0)))))


# ---------------------------------------------------------------------------- operating point
@dataclass
class FullPilotPoint:
    """Static equilibrium of the seated pilot with the left hand on the collective."""

    model: object                     # composed PilotModel with the inceptor
    poses: dict                       # body -> (CoM, R) at the equilibrium
    activations: np.ndarray
    l_ref: np.ndarray                 # reflex reference lengths (arm-only IK posture)
    reserves: dict                    # 'parent>child' -> constant global torque [N m]
    kp: float
    kd: float
    arm_op: object                    # arm-only OperatingPoint of the last iteration
    shoulder_position: np.ndarray     # glenohumeral centre at the equilibrium [m]
    lever_angle_change_rad: float     # equilibrium lever angle minus the case's operating angle
    static_residual_n: float          # least-squares static residual of the final equilibrium [N]
    force_scale_n: float
    history: list = field(default_factory=list)
    info: dict = field(default_factory=dict)
    reflex_delay_s: float = 0.0       # the case's reflex.delay_s (built into every system of this point)
    reflex_delays_s: tuple | None = None  # per muscle (case reflex.delays_s), as reflex_delay_s; None: all that

    def build(self, *, excitation: Excitation | None = None, gravity_ramp_s: float = 0.0,
              kd_transient: float | None = None, t_transient: float = -1.0, symbolic: bool = True,
              kp: float | None = None, kd: float | None = None) -> ExudynSystem:
        """Composed Exudyn system built in the equilibrium posture (initial state = equilibrium);
        same signature as :meth:`pilotsim.stages.equilibrium.OperatingPoint.build`, so the direct
        stage (``pilotsim.stages.direct.sine_run``) accepts a FullPilotPoint."""
        from pilotsim.stages.equilibrium import build_at

        return build_at(self, excitation=excitation, gravity_ramp_s=gravity_ramp_s, kd_transient=kd_transient,
                        t_transient=t_transient, symbolic=symbolic, kp=kp, kd=kd)



# ---------------------------------------------------------------------------- limbs of a composition
@dataclass
class LimbChain:
    """One limb of a composed pilot and the arm-only case its inverse chain runs on."""

    prefix: str                # name prefix of the limb in the composed model (e.g. 'l_')
    attach_body: str           # torso body carrying the limb's base (e.g. 'T3')
    attach_point: str          # name of the attachment point on that body (e.g. 'gh_left')
    case: object               # arm-only Case (limb file, side, the inceptor its hand holds, ...)
    inceptor_name: str = ""    # the composed model's name of that inceptor (set when the model is built)
    has_bushing: bool = False  # the limb hangs from the torso by a bushing (6-body: scapulothoracic)


def _mirror_rotation_deg(v) -> list[float]:
    """Intrinsic XYZ angles of S R S for R = R_X(a) R_Y(b) R_Z(c), S = diag(1, -1, 1): the same
    hand orientation written for the mirrored limb ([-a, b, -c])."""
    a, b, c = (float(x) for x in v)
    return [-a, b, -c]


def _limb_keys(d: dict, prefix: str, prefixes) -> dict:
    """A per-muscle dict of the composed case for one limb's arm-only case: keys with this limb's
    prefix lose it, keys of the other limbs are dropped, the rest (group names) are kept."""
    out = {}
    for k, v in d.items():
        if k.startswith(prefix):
            out[k[len(prefix):]] = v
        elif not any(k.startswith(p) for p in prefixes):
            out[k] = v
    return out


def limb_chains(case) -> list[LimbChain]:
    """The arm-only cases of a composed pilot's limbs, derived from the composition and the case
    (issue 18: the operating point of any composed pilot, not only the shipped ones). Limb i's
    case: the limb's model file and side, the case's pilot, gravity, activation (weights per muscle
    with the limb's prefix removed) and reflex, and the inceptor its hand holds (the case inceptor
    whose ``hand`` is the limb's ``grip``; a single limb without a named grip holds the single
    inceptor), with the hand orientation written for the limb file's side (mirrored when the
    composition mirrors the limb, :func:`_mirror_rotation_deg`). The shoulder position is set per
    iteration of the operating point (:func:`arm_case_on_thorax`)."""
    from pilotsim.case.load import Case
    from pilotsim.case.schema import CaseFile
    from pilotsim.model.assembly import load_model_file
    from pilotsim.model.compose import load_composition

    spec = case.spec
    _, mpath = load_model_file(spec.model, case.path.parent if case.path else None)
    comp = load_composition(mpath)
    if comp is None:
        raise CaseError(f"{case.path}: model: '{spec.model}' is not a composed pilot (no compose: section)")
    incs = [i for i in [spec.inceptor, *spec.extra_inceptors] if i is not None]
    prefixes = [lb.part.prefix for lb in comp.limbs]
    if spec.muscle_activation:
        raise CaseError(f"{case.path}: muscle_activation: fixed activations are not supported on a composed "
                        f"pilot yet (its arms' activations come from their inverse chains)")
    out = []
    for i, lb in enumerate(comp.limbs):
        part = lb.part
        if len(comp.limbs) == 1 and len(incs) == 1 and incs[0].hand in (None, part.grip):
            held = incs
        else:
            held = [inc for inc in incs if inc.hand is not None and inc.hand == part.grip]
        if len(held) != 1:
            hand = part.grip or "(unnamed grip)"
            raise CaseError(f"{case.path}: inceptor / extra_inceptors: the {part.side} limb '{part.prefix}' "
                            f"(grip '{hand}' of {comp.path.name}) must hold exactly one inceptor (an inceptor "
                            f"with hand: {hand}); it holds {len(held)}")
        inc = held[0]
        rot = _mirror_rotation_deg(inc.hand_rotation_deg) if lb.mirrored else list(inc.hand_rotation_deg)
        inc = inc.model_copy(update={"hand": None, "hand_rotation_deg": rot})
        act = spec.activation.model_copy(update={
            "weights": _limb_keys(spec.activation.weights, part.prefix, prefixes),
            "tlam_weights": _limb_keys(spec.activation.tlam_weights, part.prefix, prefixes)})
        reflex = spec.reflex.model_copy(update={"scale": _limb_keys(spec.reflex.scale, part.prefix, prefixes)})
        limb_spec = CaseFile(name=f"{spec.name}.{part.prefix.strip('_') or i}",
                             description=f"limb {i + 1} of {spec.name}: arm-only inverse chain",
                             model=str(lb.path), side=part.side, pilot=spec.pilot,
                             shoulder_position_m=[0.0, 0.0, 0.0], gravity_m_s2=spec.gravity_m_s2,
                             inceptor=inc, activation=act, reflex=reflex)
        mf, _ = load_model_file(str(lb.path))
        bushing = any(j.type == "bushing" for j in mf.joints)
        out.append(LimbChain(part.prefix, part.attach.body, part.attach.point,
                             Case(spec=limb_spec, path=case.path, resolved_text=""), has_bushing=bushing))
    return out


def composition_torso(case) -> str:
    """Path of the torso model file of a composed case."""
    from pilotsim.model.assembly import load_model_file
    from pilotsim.model.compose import load_composition

    _, mpath = load_model_file(case.spec.model, case.path.parent if case.path else None)
    return str(load_composition(mpath).torso_path)


# ---------------------------------------------------------------------------- the operating point
def composed_point(case, *, limbs: list[LimbChain] | None = None, max_iter: int = 8, tol_m: float = 2e-5,
                   progress=None, backtrack: bool | None = None, warm_start: bool = True,
                   turn_thorax: bool = True) -> FullPilotPoint:
    """The operating point of any composed pilot (a torso and 1-2 limbs, each hand on an
    inceptor), steps (a)-(c) of the module docstring: (a) the torso's seated equilibrium without
    the limbs (with the case's postural control, if any), (b) each limb's arm-only inverse chain
    (:func:`limb_chains`) with its base at the attachment point of the current torso pose and its
    thorax-side points turned with the attachment body (:func:`arm_case_on_thorax`), (c) the static
    equilibrium of the composed system with every activation, reserve and reflex reference fixed;
    (b)-(c) repeat until every attachment point moves by less than ``tol_m``.

    ``limbs``: override the derived limb chains (e.g. another arm-only case per limb);
    ``backtrack``: step halving of the static solve (:func:`static_solve`; None: on when a limb
    hangs by a bushing, as the 6-body limbs, whose full Newton steps diverge); ``warm_start``:
    each arm-only IK starts from the previous iteration's posture; ``turn_thorax`` False: the
    arm-only chains see the thorax unturned (the approximation before 2026-12-15; for tests)."""
    if getattr(case.spec, "gain_schedule", None) is not None:
        raise CaseError(f"{case.path}: gain_schedule: not supported for a composed pilot (applied to arm-only "
                        f"operating points and the inverse chain along a recorded motion)")
    with single_thread_blas():
        return _composed_point(case, limbs=limbs, max_iter=max_iter, tol_m=tol_m, progress=progress,
                               backtrack=backtrack, warm_start=warm_start, turn_thorax=turn_thorax)


def _composed_point(case, *, limbs, max_iter, tol_m, progress, backtrack, warm_start, turn_thorax):
    from pilotsim.model.assembly import build_from_case
    from pilotsim.stages.equilibrium import reflex_delay, reflex_delays
    from pilotsim.stages.inverse import operating_point as arm_operating_point
    from pilotsim.stages.linear import inceptor_angles

    t_start = time.perf_counter()
    tc = _case(case)
    limbs = limb_chains(tc) if limbs is None else limbs
    model = build_from_case(tc)
    if len(model.inceptors) != len(limbs):
        raise CaseError(f"{tc.path}: extra_inceptors: the composed pilot has {len(limbs)} limb(s) on inceptors "
                        f"but the case gives {len(model.inceptors)} inceptor(s); give each hand its inceptor")
    by_hand = {}
    for inc_spec, inc in zip([tc.spec.inceptor, *tc.spec.extra_inceptors], model.inceptors):
        by_hand[inc_spec.hand] = inc.name
    for k, lb in enumerate(limbs):
        if not lb.inceptor_name:
            lb.inceptor_name = model.inceptors[0].name if len(limbs) == 1 else model.inceptors[k].name
    backtrack = any(lb.has_bushing for lb in limbs) if backtrack is None else backtrack
    r = tc.spec.reflex
    kp, kd = (r.kp, r.kd) if r.enabled else (0.0, 0.0)
    first = limbs[0].attach_body
    ref = {lb.prefix: (model.body(lb.attach_body).com, np.asarray(model.body(lb.attach_body).points[lb.attach_point],
                                                                  float)) for lb in limbs}
    posture = _Posture(tc, model)
    torso_poses, res_a, tau_post = posture.seated_torso(model, tc)
    torso_names = set(torso_poses)
    history = []
    prev_q = None
    for it in range(max_iter):
        poses = dict(torso_poses)
        acts, lrefs, reserves, ops, p_sh = [], [], {}, [], {}
        t0 = time.perf_counter()
        for k, lb in enumerate(limbs):
            cb, Rb = torso_poses[lb.attach_body]
            c_ref, p_ref = ref[lb.prefix]
            p = cb + Rb @ (p_ref - c_ref)
            p_sh[lb.prefix] = p
            q0 = prev_q[k] if (warm_start and prev_q is not None) else None
            if turn_thorax:
                with tempfile.TemporaryDirectory() as tmp:
                    op = arm_operating_point(arm_case_on_thorax(lb.case, p, Rb, tmp), kp=kp, kd=kd, q0=q0)
            else:
                op = arm_operating_point(case_with(lb.case, shoulder_position_m=[float(x) for x in p]),
                                         kp=kp, kd=kd, q0=q0)
            ops.append(op)
            poses.update(_map_arm_poses(op, lb.prefix, lb.inceptor_name))
            acts.append(np.asarray(op.activations))
            lrefs.append(np.asarray(op.l_ref))
            reserves.update(map_reserves(op.reserves, prefix=lb.prefix, attach=lb.attach_body))
        t_arm = time.perf_counter() - t0
        reserves.update(tau_post)
        prev_q = [o.info["inverse"].q[0] if "inverse" in o.info else None for o in ops]
        fp = FullPilotPoint(model, poses, np.concatenate(acts), np.concatenate(lrefs), reserves, kp, kd, ops[0],
                            p_sh[limbs[0].prefix], 0.0, float("nan"), float("nan"))
        s = fp.build()
        q0 = s.get_q()
        angle_gap = _limb_angle_gap(s, q0, limbs, ops)
        phi0 = float(np.abs(s.phi(q0)).max())
        r0, scale0 = projected_residual(s, q0)
        what = "full pilot" if len(limbs) == 1 else f"{len(limbs)}-limb pilot"
        q, lam, res, sinfo, tau_post = posture.equilibrium(
            s, tau_post, stage=f"{what} static equilibrium (iteration {it + 1})", backtrack=backtrack)
        fp.reserves.update(tau_post)
        dth = inceptor_angles(s, q, all_inceptors=True)
        new_torso = {b: s.pose(q, b) for b in torso_names}
        p_new = {}
        for lb in limbs:
            cb, Rb = new_torso[lb.attach_body]
            c_ref, p_ref = ref[lb.prefix]
            p_new[lb.prefix] = cb + Rb @ (p_ref - c_ref)
        moves = {pf: float(np.linalg.norm(p_new[pf] - p_sh[pf])) for pf in p_sh}
        step = {"iteration": it + 1, "shoulder_move_m": max(moves.values()), "moves_m": moves,
                "shoulder_ik_m": p_sh[limbs[0].prefix].copy(), "shoulder_eq_m": p_new[limbs[0].prefix].copy(),
                "constraint_residual_before": phi0, "limb_angle_gap_rad": angle_gap,
                "residual_before_n": r0, "residual_before_rel": r0 / scale0,
                "residual_after_n": res, "residual_after_rel": res / sinfo["force_scale_n"], "static": sinfo,
                "arm_op_s": t_arm, "inceptor_angle_change_deg": np.degrees(dth).tolist(),
                "lever_angle_change_deg": float(np.degrees(dth[0])), "t3_tilt_deg": _tilt_deg(new_torso[first][1])}
        history.append(step)
        if progress:
            progress(step)
        poses_eq = {b: s.pose(q, b) for b in s.body_names}
        s.close_solver()
        torso_poses = new_torso
        if step["shoulder_move_m"] < tol_m:
            break
    fp.poses = poses_eq
    # the static solves above run with the undelayed reflex (a delay does not change a steady
    # state, and the delayed backend reads the reflex from a pre-step that statics never call);
    # the point's linearisations and direct runs get the case's delay
    fp.reflex_delay_s = reflex_delay(tc)
    fp.reflex_delays_s = reflex_delays(tc, model)
    fp.shoulder_position = history[-1]["shoulder_eq_m"]
    fp.lever_angle_change_rad = math.radians(history[-1]["lever_angle_change_deg"])
    fp.static_residual_n = history[-1]["residual_after_n"]
    fp.force_scale_n = history[-1]["static"]["force_scale_n"]
    fp.history = history
    fp.info = {"torso_only_residual_n": res_a, "seconds": time.perf_counter() - t_start,
               "t3_tilt_deg": history[-1]["t3_tilt_deg"], "limb_ops": dict(zip([lb.prefix for lb in limbs], ops)),
               "converged": history[-1]["shoulder_move_m"] < tol_m}
    if len(ops) > 1:
        fp.info["right_arm_op"] = ops[1]
    return fp


def _limb_angle_gap(s, q, limbs, ops) -> float:
    """Largest difference [rad] between each limb's motor angles in its arm-only inverse chain and
    the same angles of the composed system built in that chain's posture (an identity: both measure
    the limb's joints on the attachment body from its current orientation); NaN when a chain has
    no inverse result (fixed activations)."""
    from pilotsim.stages.inverse import joint_angles

    th = dict(zip([a.name for a in s.model.angles], joint_angles(s, q)))
    gap = 0.0
    for lb, op in zip(limbs, ops):
        inv = op.info.get("inverse") if hasattr(op, "info") else None
        if inv is None:
            return float("nan")
        for a, v in zip([a.name for a in op.model.angles], inv.theta[0]):
            name = lb.prefix + a
            if name in th:
                gap = max(gap, abs((th[name] - v + math.pi) % (2 * math.pi) - math.pi))
    return gap


def _with_arm_cases(case, arm_cases, attach_points=None):
    """Limb chains of ``case`` with the arm-only cases replaced by ``arm_cases`` (names/paths or
    loaded cases; None entries keep the derived case) and optionally other attachment points."""
    limbs = limb_chains(_case(case))
    for k, ac in enumerate(arm_cases):
        if ac is not None:
            c = case_with(_case(ac), pilot=_case(case).spec.pilot)
            limbs[k].case = c
        if attach_points is not None:
            limbs[k].attach_point = attach_points[k]
    return limbs


def operating_point(torso_case=TORSO_CASE, arm_case=None, *, position_pct=None, kp=None, kd=None,
                    max_iter=8, tol_m=2e-5, turn_thorax=True, progress=None) -> FullPilotPoint:
    """Seated pilot with one arm on its inceptor: :func:`composed_point` of ``torso_case`` (moved to
    ``position_pct`` of the collective travel); ``arm_case``: an arm-only case to run the arm's
    inverse chain on instead of the one derived from the composition; ``kp``/``kd`` override the
    case's reflex gains."""
    tc = _case(torso_case)
    if position_pct is not None and position_pct != tc.spec.inceptor.position_pct:
        tc = case_with(tc, inceptor=tc.spec.inceptor.at_position(position_pct))
    if kp is not None or kd is not None:
        r = tc.spec.reflex
        tc = case_with(tc, reflex=r.model_copy(update={"enabled": True, "kp": r.kp if kp is None else kp,
                                                       "kd": r.kd if kd is None else kd}))
    limbs = None
    if arm_case is not None:
        ac = _case(arm_case)
        if position_pct is not None and ac.spec.inceptor.kind == "collective":
            ac = case_with(ac, inceptor=ac.spec.inceptor.at_position(position_pct))
        limbs = _with_arm_cases(tc, [ac])
    return composed_point(tc, limbs=limbs, max_iter=max_iter, tol_m=tol_m, progress=progress,
                          turn_thorax=turn_thorax)

# ---------------------------------------------------------------------------- linear BDFT
@dataclass
class BdftResult:
    label: str
    J: float
    K: float
    R: float
    f_hz: float
    zeta: float
    freqs_hz: np.ndarray
    H: np.ndarray           # lever rotation per seat z acceleration [rad/(m/s^2)]
    dof: int
    static_residual: float  # linearize()'s relative residual at the linearisation point
    seconds: float = 0.0
    modes_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))    # damped modes, ascending
    modes_zeta: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def db(self):
        return 20 * np.log10(np.abs(self.H))

    @property
    def phase_deg(self):
        return np.degrees(np.unwrap(np.angle(self.H)))


def linear_bdft(system, *, label, freqs_hz=BDFT_FREQS_HZ, q=None) -> BdftResult:
    """(d) linearisation at the system's equilibrium (initial state unless ``q``)."""
    from pilotsim.stages.impedance import equilibrium_multipliers
    from pilotsim.stages.linear import equivalent_impedance, frequency_response, linearize

    t0 = time.perf_counter()
    q = system.get_q() if q is None else q
    with single_thread_blas():
        lam = equilibrium_multipliers(system, q)
        lm = linearize(system, q, lam)
        imp = equivalent_impedance(lm)
        H = frequency_response(lm, freqs_hz, input_axis="z")
        f_m, z_m = modes(lm)
    return BdftResult(label, float(imp.J[0, 0]), float(imp.K[0, 0]), float(imp.R[0, 0]), float(imp.f_hz[0]),
                      float(imp.zeta[0]), np.asarray(freqs_hz), H, lm.dof, lm.static_residual,
                      time.perf_counter() - t0, f_m, z_m)


def modes(lm) -> tuple[np.ndarray, np.ndarray]:
    """Damped (complex) modes of the reduced linear model: natural frequencies [Hz] ascending and
    damping ratios; overdamped (real) modes are left out."""
    d = lm.dof
    Minv = np.linalg.inv(lm.Mr)
    A = np.block([[np.zeros((d, d)), np.eye(d)], [-Minv @ lm.Kr, -Minv @ lm.Dr]])
    ev = np.linalg.eigvals(A)
    ev = ev[ev.imag > 1e-9]
    wn = np.abs(ev)
    order = np.argsort(wn)
    return wn[order] / (2 * math.pi), (-ev.real / wn)[order]


def carried_bdft(fp: FullPilotPoint, freqs_hz=BDFT_FREQS_HZ) -> BdftResult:
    s = fp.build()
    out = linear_bdft(s, label="carried by the torso", freqs_hz=freqs_hz)
    s.close_solver()
    return out


def clamped_bdft(arm_op, label, freqs_hz=BDFT_FREQS_HZ) -> BdftResult:
    s = arm_op.build()
    out = linear_bdft(s, label=label, freqs_hz=freqs_hz)
    s.close_solver()
    return out


def compare(torso_case=TORSO_CASE, arm_case=ARM_CASE, *, freqs_hz=BDFT_FREQS_HZ, progress=None) -> dict:
    """Carried vs clamped shoulder: the operating point and three BDFT results.

    * ``clamped_case``: the shipped clamped case (shoulder at its shoulder_position_m);
    * ``clamped_same``: the arm clamped at the carried equilibrium's shoulder position (the arm
      posture of the carried case's last arm-only IK: isolates the torso's compliance);
    * ``carried``: the composed model.
    """
    from pilotsim.stages.inverse import operating_point as arm_operating_point

    fp = operating_point(torso_case, arm_case, progress=progress)
    carried = carried_bdft(fp, freqs_hz)
    t0 = time.perf_counter()
    op_case = arm_operating_point(_case(arm_case))
    t_arm = time.perf_counter() - t0
    clamped_case = clamped_bdft(op_case, "clamped (case shoulder)", freqs_hz)
    clamped_same = clamped_bdft(fp.arm_op, "clamped (same shoulder pose)", freqs_hz)
    return {"point": fp, "carried": carried, "clamped_case": clamped_case, "clamped_same": clamped_same,
            "arm_op_case": op_case, "arm_op_seconds": t_arm}


def band_difference(a: BdftResult, b: BdftResult, lo=0.5, hi=10.0) -> dict:
    """a - b over [lo, hi] Hz: max/min/RMS of the dB and phase differences."""
    m = (a.freqs_hz >= lo) & (a.freqs_hz <= hi)
    ddb = (a.db - b.db)[m]
    dph = (a.phase_deg - b.phase_deg)[m]
    dph = (dph + 180.0) % 360.0 - 180.0
    return {"db_max": float(ddb.max()), "db_min": float(ddb.min()), "db_rms": float(np.sqrt(np.mean(ddb ** 2))),
            "deg_max": float(dph.max()), "deg_min": float(dph.min()),
            "deg_rms": float(np.sqrt(np.mean(dph ** 2))),
            "f_at_db_max": float(a.freqs_hz[m][np.argmax(ddb)]), "f_at_db_min": float(a.freqs_hz[m][np.argmin(ddb)])}


# ---------------------------------------------------------------------------- both arms at once
TWO_ARM_CASE = "full_pilot_two_arms"
RIGHT_ARM_CASE = "cyclic_right_neutral"
TWO_ARM_6BODY_CASE = "full_pilot_two_arms_6body"
LEFT_6BODY_CASE = "collective_left_p50_6body"
RIGHT_6BODY_CASE = "cyclic_right_neutral_6body"
SC_POINTS = ("sc_left", "sc_right")


def _map_arm_poses(arm_op, prefix, inceptor_name):
    """Arm-only poses under the composed names: arm bodies prefixed, the arm case's inceptor (and
    gimbal) renamed to the composed model's inceptor ``inceptor_name``."""
    out = {}
    gimbal = "gimbal" if inceptor_name == "inceptor" else f"{inceptor_name}_gimbal"
    for b, pose in arm_op.poses.items():
        name = {"inceptor": inceptor_name, "gimbal": gimbal}.get(b, prefix + b)
        out[name] = (np.asarray(pose[0]), np.asarray(pose[1]))
    return out


def two_arm_point_6body(case=TWO_ARM_6BODY_CASE, *, max_iter=8, tol_m=2e-5, progress=None) -> FullPilotPoint:
    """:func:`composed_point` of the pilot with both 6-body limbs (cases/full_pilot_two_arms_6body.yaml)."""
    return composed_point(_case(case), max_iter=max_iter, tol_m=tol_m, progress=progress)


def two_arm_point(case=TWO_ARM_CASE, left_case=None, right_case=None, *, max_iter=8, tol_m=2e-5,
                  progress=None, attach_points=None, backtrack=None, warm_start=True) -> FullPilotPoint:
    """Seated pilot with the left hand on the collective and the right hand on the cyclic:
    :func:`composed_point` of ``case``. ``left_case``/``right_case``: arm-only cases to run the
    limbs' inverse chains on instead of the derived ones (:func:`limb_chains`); ``attach_points``:
    other attachment point names; ``FullPilotPoint.arm_op`` holds the left arm's point,
    ``info['right_arm_op']`` the right one's."""
    c = _case(case)
    limbs = None
    if left_case is not None or right_case is not None or attach_points is not None:
        limbs = _with_arm_cases(c, [left_case, right_case], attach_points)
    return composed_point(c, limbs=limbs, max_iter=max_iter, tol_m=tol_m, progress=progress,
                          backtrack=backtrack, warm_start=warm_start)


def point_for_case(case, position_pct: float | None = None, *, progress=None) -> FullPilotPoint:
    """The operating point of a composed-pilot case (:func:`composed_point`); ``position_pct``
    moves the collective."""
    c = _case(case)
    spec = c.spec
    if position_pct is not None and position_pct != spec.inceptor.position_pct:
        c = case_with(c, inceptor=spec.inceptor.at_position(position_pct))
    return composed_point(c, progress=progress)


def posture_summary(point: FullPilotPoint) -> dict:
    """Head orientation (rotation vector from the reference posture, seat axes) [deg], the C1-over-
    pelvis offset [m], the T3 tilt [deg] and the postural torques (levels, (n, 3) [N m]) of a
    full-pilot point; the torques are empty for a passive torso (case without ``posture:``)."""
    from pilotsim.backend.exudyn_backend import matrix_to_rotvec
    from pilotsim.stages.posture import ATLAS, HEAD, PELVIS, postural_levels

    levels = [k for k in postural_levels(point.model) if k in point.reserves]
    return {"head_rotvec_deg": np.degrees(matrix_to_rotvec(point.poses[HEAD][1])),
            "c1_minus_pelvis_m": np.asarray(point.poses[ATLAS][0]) - np.asarray(point.poses[PELVIS][0]),
            "t3_tilt_deg": _tilt_deg(point.poses[ATTACH][1]),
            "levels": levels,
            "torques_n_m": np.array([point.reserves[k] for k in levels]).reshape(-1, 3)}


WHOLE_BODY_FREQS_HZ = np.geomspace(0.5, 20.0, 300)


def whole_body(point: FullPilotPoint, freqs_hz=WHOLE_BODY_FREQS_HZ) -> dict:
    """Whole-body outputs of a full-pilot point next to its inceptor BDFT (issue 10 part 4):
    seat-to-head transmissibilities (head CoM acceleration per seat acceleration; vertical input
    -> vertical ``T_zz`` and fore-aft ``T_zx``; fore-aft input -> fore-aft ``T_xx``) and the
    vertical apparent mass at the seat interface ``AM_z`` (dynamic force of the seat-pan, backrest
    and belt elements on the body per unit seat acceleration; the hands' share goes to the
    inceptors, which move with the cockpit, and is not in it), with their peak frequencies.
    Uses :func:`pilotsim.stages.wholebody.linearize_seated` on the composed system (reflex on)."""
    from pilotsim.stages import wholebody as wb

    s = point.build()
    q = s.get_q()
    lam, _ = lsq_multipliers(s, q)
    lin = wb.linearize_seated(s, q, lam)
    f = np.asarray(freqs_hz, float)
    out = {"freqs_hz": f, "T_zz": wb.transmissibility(lin, f, "z", "z"), "T_zx": wb.transmissibility(lin, f, "z", "x"),
           "T_xx": wb.transmissibility(lin, f, "x", "x"),
           "AM_z": sum(wb.element_dynamic_force(s, lin, j.name, f, "z")[:, 2] for j in wb.base_elements(s)),
           "seat_elements": [j.name for j in wb.base_elements(s)]}
    s.close_solver()
    for k in ("T_zz", "T_zx", "T_xx", "AM_z"):
        out[f"{k}_peak_hz"] = wb.peak_frequency(f, out[k])
    return out


def two_arm_linear(point: FullPilotPoint | None = None):
    """(point, LinearModel) of the seated pilot with both hands on the controls, linearised at its
    equilibrium (multipliers by least squares)."""
    from pilotsim.stages.linear import linearize

    p = two_arm_point() if point is None else point
    s = p.build()
    q = s.get_q()
    lam, _ = lsq_multipliers(s, q)
    lm = linearize(s, q, lam)
    s.close_solver()
    return p, lm


def cross_coupling(lm, freqs_hz=BDFT_FREQS_HZ) -> dict:
    """Receptances between inceptor axes of a multi-inceptor linear model: angle of axis i per unit
    torque applied at axis j [rad/(N m)] (a torque at axis j is the generalised force
    d theta_j/dq), plus the seat z BDFT of every axis. Keys: ``names``, ``freqs_hz``, ``G`` (n, n,
    n_freq), ``bdft_z`` (n, n_freq)."""
    w = 2 * math.pi * np.asarray(freqs_hz, float)
    cr = lm.theta_rows @ lm.N            # (k, d)
    Fr = lm.N.T @ lm.theta_rows.T        # (d, k): torque inputs
    fz = lm.N.T @ lm.inputs["z"]
    G = np.empty((cr.shape[0], cr.shape[0], len(w)), complex)
    Hz = np.empty((cr.shape[0], len(w)), complex)
    for i, wi in enumerate(w):
        # with reflex delays the exact delayed dynamic stiffness (per delay group, linear stage)
        Z = lm.dynamic_stiffness(wi) if lm.has_delay else lm.Kr - wi ** 2 * lm.Mr + 1j * wi * lm.Dr
        X = np.linalg.solve(Z, np.column_stack([Fr, fz]))
        G[:, :, i] = cr @ X[:, :-1]
        Hz[:, i] = cr @ X[:, -1]
    return {"names": list(lm.inceptor_names), "freqs_hz": np.asarray(freqs_hz), "G": G, "bdft_z": Hz}
