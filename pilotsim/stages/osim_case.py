"""A runnable case for an imported limb (issue 15: ``pilotsim import-osim ... --case-out FILE``).

The rule (docs/osim_import.md "A case for the imported limb"):

* the limb's origin (its base attachment: arm26's shoulder joint centre, Seth 2019's
  sternoclavicular joint with ``--base thorax``) goes to ``shoulder_position_m`` of the shipped
  4-body case ``cases/collective_left_p50.yaml`` (y mirrored for a right limb);
* the inceptor is the shipped case's light collective (preset, elevation 7.5 deg, travel
  [-10, 15] deg, hinge damping 0.5 N m s/rad, 50 % of travel), its pivot placed so that its grip
  at 50 % is where the model's grip point is in the model's reference posture (the posture of the
  import: the file's default coordinates or ``--coord``), with ``hand_rotation_deg`` 0 (the hand's
  reference orientation): the import posture holds the lever there by construction;
* the grip's constraints match the limb's freedom (``grip_kind``): ``planar`` for a limb whose
  joints are all revolute about axes within ``PLANAR_AXIS_DEG`` of the hinge axis (a planar
  arm such as arm26: 2 DOF and 2 constraints leave the lever's 1 DOF); ``spherical`` (the hand
  point) for any other limb with >= 3 DOF; fewer is an error. ``weld`` only when asked
  (``--case-grip weld``): an imported limb often has its wrist or elbow locked (Seth 2019), so
  its hand cannot follow the lever's orientation over the travel;
* ``activation.shoulder_reserve`` is true when the model has weight-0 angles (rotations without a
  source coordinate, e.g. the AC joint the importer makes of Seth 2019's PointConstraint), as in
  the shipped 6-body case; else false (the shipped 4-body case);
* the grip must be reachable at every analysed position (``positions_pct``; the inverse
  kinematics of ``pilotsim check``), else one-line error (exit 2) and no case file.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from pilotsim.errors import ModelError

#: the shipped 4-body case's shoulder position and light collective (cases/collective_left_p50.yaml)
SHOULDER_LEFT_M = (-0.05, 0.22, 0.60)
COLLECTIVE = {"kind": "collective", "preset": "light", "elevation_at_zero_deg": 7.5, "travel_deg": [-10.0, 15.0],
              "position_pct": 50.0, "stiffness_n_m_rad": 0.0, "damping_n_m_s_rad": 0.5}
#: largest angle [deg] between a revolute joint's axis and the lever's hinge axis (seat y) for
#: the limb to count as planar (arm26: shoulder 3.4 deg, elbow 3.7 deg)
PLANAR_AXIS_DEG = 10.0


def limb_dof(model) -> int:
    """Degrees of freedom of the free limb (no inceptor): coordinates minus independent constraints."""
    from pilotsim.stages.inverse import _free_arm

    s = _free_arm(model)
    try:
        return int(s.n - np.linalg.matrix_rank(s.C(np.zeros(s.n))))
    finally:
        s.close_solver()


def grip_kind(model, asked: str = "auto") -> tuple[str, str]:
    """(grip, why) for a limb without inceptor, by the rule of the module docstring (``asked``:
    'auto' or a grip type to use when the limb's DOF allow it)."""
    dof = limb_dof(model)
    need = {"planar": 2, "spherical": 3, "weld": 6}
    if asked != "auto":
        if asked not in need:
            raise ModelError(f"--case-grip {asked!r}: expected auto, planar, spherical or weld")
        if dof < need[asked] or (asked == "planar" and dof != 2):
            raise ModelError(f"--case-grip {asked}: the limb has {dof} DOF; a {asked} grip on a 1-DOF lever "
                             f"needs {'exactly 2' if asked == 'planar' else f'>= {need[asked]}'}")
        return asked, f"{asked} as asked ({dof} DOF)"
    hinge = np.array([0.0, 1.0, 0.0])
    moving = [j for j in model.joints if j.type not in ("weld",)]
    if moving and all(j.type == "revolute" for j in moving):
        tilt = [math.degrees(math.acos(min(1.0, abs(float(j.axis @ hinge)) / np.linalg.norm(j.axis))))
                for j in moving]
        if max(tilt) <= PLANAR_AXIS_DEG and dof == len(moving):
            return "planar", (f"{dof} revolute joints within {max(tilt):.1f} deg of the hinge axis: the hand "
                              f"point moves in the lever's plane; 2 constraints leave the lever's 1 DOF")
    if dof >= 3:
        return "spherical", f"{dof} DOF (>= 3): the hand point on the lever's grip point, the hand's rotation free"
    raise ModelError(f"{model.source}: the limb has {dof} DOF and is not planar about the lever's hinge "
                     f"axis: it cannot hold a lever (expected >= 3 DOF, or revolute joints within "
                     f"{PLANAR_AXIS_DEG:g} deg of the seat's lateral axis)")


def case_dict(model_file, case_path, *, positions_pct=(10.0, 50.0, 90.0), grip="auto") -> tuple[dict, str]:
    """The case (a plain dict) for the model file, by the rule of the module docstring, and a
    one-line description of the grip choice."""
    from pilotsim.model.assembly import build_model, load_model_file

    mf, path = load_model_file(str(model_file), None)
    if mf.grip is None:
        raise ModelError(f"{model_file}: the model has no grip (give --grip BODY:x,y,z or BODY:MARKER)")
    side = mf.side
    sy = 1.0 if side == "left" else -1.0
    origin = [SHOULDER_LEFT_M[0], sy * SHOULDER_LEFT_M[1], SHOULDER_LEFT_M[2]]
    model = build_model(str(path), side=side, origin=origin)
    kind, why = grip_kind(model, grip)
    grip = np.asarray(model.grip_point, float)   # seat frame, reference posture
    from pilotsim.case.schema import COLLECTIVE_PRESETS

    L = COLLECTIVE_PRESETS[COLLECTIVE["preset"]]["length_m"]
    a, b = COLLECTIVE["travel_deg"]
    th = math.radians(a + (b - a) * COLLECTIVE["position_pct"] / 100.0)
    e = math.radians(COLLECTIVE["elevation_at_zero_deg"])
    # CollectiveSpec: the lever turns about -y by th from the direction (cos e, 0, sin e)
    d = np.array([math.cos(e + th), 0.0, math.sin(e + th)])
    pivot = grip - L * d
    # joints whose rotations the source gives no coordinate (the import's weight-0 angles, e.g. Seth
    # 2019's AC joint) have no muscle set known to balance them: reserve torques there, as the
    # shipped 6-body case (cases/collective_left_p50_6body.yaml) does
    reserve = any(a.weight == 0 for a in mf.angles)
    rel = os.path.relpath(Path(path).resolve(), Path(case_path).resolve().parent)
    name = Path(case_path).stem
    case = {
        "name": name,
        "description": f"Imported limb {mf.name} on a light collective at 50% travel (generated by "
                       f"pilotsim import-osim --case-out; lever placed at the hand of the import posture).",
        "model": rel,
        "side": side,
        "pilot": {"sex": "male"},
        "shoulder_position_m": [round(x, 6) for x in origin],
        "inceptor": dict(COLLECTIVE, pivot_m=[round(float(x), 6) for x in pivot], grip=kind,
                         hand_rotation_deg=[0.0, 0.0, 0.0]),
        "activation": {"objective": "min_norm", "shoulder_reserve": reserve},
        "reflex": {"enabled": True, "kp": 0.8, "kd": 0.08},
        "impedance": {"positions_pct": [float(p) for p in positions_pct]},
    }
    return case, f"grip {kind}: {why}"


def write_case(model_file, case_path, *, positions_pct=(10.0, 50.0, 90.0), grip="auto") -> list[str]:
    """Write the case for ``model_file`` to ``case_path`` and test the grip's reach at every
    position (as ``pilotsim check``); an unreachable position removes the file and raises a
    one-line :class:`ModelError`. Returns report lines."""
    import yaml

    from pilotsim.case.load import load_case
    from pilotsim.stages.inverse import grip_reachability

    case, why = case_dict(model_file, case_path, positions_pct=positions_pct, grip=grip)
    header = ("# GENERATED by pilotsim import-osim --case-out (pilotsim.stages.osim_case): the limb's origin at the\n"
              "# shipped 4-body case's shoulder position, the shipped light collective placed so that its grip at\n"
              f"# 50% is the model's grip point in the import posture; {why}.\n"
              "# COCKPIT GEOMETRY IS AN EXAMPLE LAYOUT, not a measured cockpit.\n")
    p = Path(case_path)
    try:
        p.write_text(header + yaml.safe_dump(case, sort_keys=False, width=110))
    except OSError as e:
        raise ModelError(f"--case-out {case_path}: cannot write ({e.strerror})") from None
    try:
        reach = grip_reachability(load_case(str(p)), case["impedance"]["positions_pct"])
    except Exception:
        p.unlink(missing_ok=True)
        raise
    bad = [(pct, msg) for pct, r, msg in reach if r is None]
    if bad:
        p.unlink(missing_ok=True)
        raise ModelError(f"--case-out {case_path}: the lever placed at the hand is not reachable at "
                         f"{', '.join(f'{pct:g}%' for pct, _ in bad)} of travel (expected every "
                         f"--case-positions value reachable; {bad[0][1]}); no case written")
    return [why, "grip reachable at " + ", ".join(f"{pct:g}% (IK residual {r:.1e} m)" for pct, r, _ in reach)]
