"""Pilots composed at load time (pilotsim.model.compose).

Layers: (1) identities of the composition rule, element by element, against the limb and torso
files (mirror, translation, renaming, re-attachment of 'base'); (2) the shipped attachment points
against their stated placement rule (the torso's seated equilibrium); (3) regression against the
files that tools/compose_full_pilot.py generated offline until 2026-12-17 (read from the git
history; skipped without it), to the 9 decimals those files were rounded to; (4) bad composition
files give one-line ModelErrors naming the key.
"""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from pilotsim.errors import ModelError
from pilotsim.model.assembly import build_model, load_model_file
from pilotsim.model.compose import S, compose_raw
from pilotsim.stages.wholebody import attachment_point_for_seated_position

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
PILOTS = {"pilot_torso_left_arm": ("upper_limb_pennestri2007", [("l_", "left")]),
          "pilot_torso_two_arms": ("upper_limb_pennestri2007", [("l_", "left"), ("r_", "right")]),
          "pilot_torso_two_arms_6body": ("upper_limb_6body_seth2019", [("l_", "left"), ("r_", "right")])}
#: the last commit with the generated (offline-composed) files
GENERATED_COMMIT = "7cd625f"
#: limb-file fields changed on purpose since GENERATED_COMMIT (compared by the identity tests of
#: layer 1 instead): the latissimus dorsi's L0 and its source note (docs/validation.md, "Passive
#: shoulder moments")
CHANGED_SINCE = {("upper_limb_pennestri2007", "LatissimusDorsi"): ("L0_m", "source")}


def _raw(name):
    return yaml.safe_load((MODELS / f"{name}.yaml").read_text())


@pytest.mark.parametrize("pilot", sorted(PILOTS))
def test_composition_identities(pilot):
    limb_name, limbs = PILOTS[pilot]
    mf, _ = load_model_file(pilot)
    torso, _ = load_model_file("torso_spine_kitazaki1997")
    limb, _ = load_model_file(limb_name)
    spec = _raw(pilot)["compose"]["limbs"]
    bodies = {b.name: b for b in mf.bodies}
    # the torso unchanged (apart from the added attachment points)
    for b in torso.bodies:
        assert bodies[b.name].com_m == b.com_m and bodies[b.name].mass_kg == b.mass_kg
        added = set(bodies[b.name].points) - set(b.points)
        assert added == {p["attach"]["point"] for p in spec if p["attach"]["body"] == b.name}
    assert len(mf.muscles) == len(torso.muscles) + len(limbs) * len(limb.muscles)
    assert len(mf.joints) == len(torso.joints) + len(limbs) * len(limb.joints)
    for (prefix, side), part in zip(limbs, spec):
        M = S if side != limb.side else np.eye(3)
        o = np.asarray(part["attach"]["point_m"])
        att = part["attach"]["body"]
        for b in limb.bodies:
            nb = bodies[prefix + b.name]
            for k, p in b.points.items():
                assert np.allclose(nb.points[k], o + M @ np.asarray(p), atol=1e-12, rtol=0)
            if b.inertia_kg_m2 is not None and len(b.inertia_kg_m2) == 6:
                sgn = np.array([1, 1, 1, -1, 1, -1]) if M[1, 1] < 0 else np.ones(6)
                assert np.allclose(nb.inertia_kg_m2, sgn * np.asarray(b.inertia_kg_m2), atol=0)
        muscles = {m.name: m for m in mf.muscles}
        for m in limb.muscles:
            nm = muscles[prefix + m.name]
            for a, na in ((m.origin, nm.origin), (m.insertion, nm.insertion)):
                assert na.body == (att if a.body == "base" else prefix + a.body)
                assert np.allclose(na.point_m, o + M @ np.asarray(a.point_m), atol=1e-12, rtol=0)
            assert (nm.F0_N, nm.L0_m) == (m.F0_N, m.L0_m)
            assert nm.function == {prefix + k: v for k, v in m.function.items()}
        joints = {j.name: j for j in mf.joints}
        for j in limb.joints:
            nj = joints[prefix + j.name]
            assert nj.parent == (att if j.parent == "base" else prefix + j.parent)
            if getattr(j, "axis", None) is not None:
                assert np.allclose(nj.axis, M @ np.asarray(j.axis), atol=1e-15)
        angles = {a.name: a for a in mf.angles}
        for a in limb.angles:
            F = np.eye(3) if a.frame is None else np.asarray(a.frame)
            assert np.allclose(angles[prefix + a.name].frame, F @ M, atol=1e-15)


def test_composed_left_arm_equals_mirrored_clamped_arm():
    """The composed arm's muscle lengths in the reference posture equal those of the arm-only
    model mirrored by a case (side: left) and placed at the same shoulder point: the composition
    and the case-level mirroring agree."""
    mf_pilot = build_model("pilot_torso_left_arm")
    point = np.asarray(_raw("pilot_torso_left_arm")["compose"]["limbs"][0]["attach"]["point_m"])
    arm = build_model("upper_limb_pennestri2007", side="left", origin=point)
    pm = {m.name: m for m in mf_pilot.muscles}
    for m in arm.muscles:
        c = pm["l_" + m.name]
        assert len(c.path) == len(m.path)
        for (b_arm, p_arm), (b_pil, p_pil) in zip(m.path, c.path):
            assert b_pil == ("T3" if b_arm == "base" else "l_" + b_arm)
            assert np.allclose(p_arm, p_pil, atol=1e-12, rtol=0), m.name
        assert (c.F0, c.L0) == (m.F0, m.L0)


def _generated(name):
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "show", f"{GENERATED_COMMIT}:models/{name}.yaml"],
                             capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        pytest.skip("git is not available")
    if out.returncode != 0:
        pytest.skip(f"the generated file of {GENERATED_COMMIT} is not in this checkout's history")
    return yaml.safe_load(out.stdout)


def _close(a, b, path, tol):
    if isinstance(a, dict):
        assert set(a) == set(b), f"{path}: keys {sorted(set(a) ^ set(b))}"
        for k in a:
            _close(a[k], b[k], f"{path}.{k}", tol)
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{path}[{i}]", tol)
    elif isinstance(a, float) or isinstance(b, float):
        assert abs(float(a) - float(b)) <= tol, f"{path}: {a} vs {b}"
    else:
        assert a == b, f"{path}: {a!r} vs {b!r}"


@pytest.mark.parametrize("pilot", sorted(PILOTS))
def test_matches_the_formerly_generated_file(pilot):
    """Same bodies, joints, angles, muscles, markers, grips as the offline-generated file, to its
    9-decimal rounding (5e-10 m); the generated files did not rename the muscles' function keys
    (a bug: they named the arm file's angles), so those are compared after the prefix."""
    old = _generated(pilot)
    new = compose_raw(_raw(pilot), MODELS / f"{pilot}.yaml")
    prefixes = [p["prefix"] for p in _raw(pilot)["compose"]["limbs"]]
    new_by_name = {m["name"]: m for m in new["muscles"]}
    for m in old["muscles"]:
        pre = next((p for p in prefixes if m["name"].startswith(p)), "")
        for f in CHANGED_SINCE.get((PILOTS[pilot][0], m["name"][len(pre):]), ()):
            m[f] = new_by_name[m["name"]][f]
        if m.get("function"):
            pre = next(p for p in prefixes if m["name"].startswith(p))
            m["function"] = {pre + k: v for k, v in m["function"].items()}
    for key in ("bodies", "joints", "angles", "muscles", "markers", "grip", "grips", "side",
                "reference_subject", "passive_joint_stiffness_n_m_rad"):
        assert (key in old) == (key in new), key
        if key in old:
            _close(new[key], old[key], key, 5.01e-10)


@pytest.mark.parametrize("pilot", sorted(PILOTS))
def test_attachment_points_follow_their_placement_rule(pilot):
    """Each shipped attachment point is where its notes say: the limb origin lands on the clamped
    case's shoulder_position_m in the torso's seated equilibrium without the limbs (to the 9
    decimals written in the file)."""
    seated = {"gh_left": [-0.05, 0.22, 0.60], "gh_right": [-0.05, -0.22, 0.60],
              "sc_left": [-0.002466, 0.09435, 0.623192], "sc_right": [-0.002466, -0.09435, 0.623192]}
    for part in _raw(pilot)["compose"]["limbs"]:
        a = part["attach"]
        p = attachment_point_for_seated_position("torso_spine_kitazaki1997", a["body"], seated[a["point"]])
        assert np.allclose(p, a["point_m"], atol=1e-8, rtol=0), (a["point"], p)


def _write(tmp_path, text):
    p = tmp_path / "pilot.yaml"
    p.write_text(text)
    return p


BASE = """name: p
compose:
  torso: torso_spine_kitazaki1997
  limbs:
    - model: upper_limb_pennestri2007
      side: left
      prefix: l_
      attach: {body: T3, point: gh_left, point_m: [0.0, 0.2, 0.6]}
"""


@pytest.mark.parametrize("change, expect", [
    (("body: T3", "body: T99"), "compose.limbs[0].attach.body"),
    (("model: upper_limb_pennestri2007", "model: nosuchlimb"), "compose.limbs[0].model"),
    (("side: left", "side: up"), "compose.limbs[0].side"),
    (("prefix: l_", "prefix: l_\n      colour: red"), "colour"),
])
def test_bad_composition_is_one_line(tmp_path, change, expect):
    p = _write(tmp_path, BASE.replace(*change))
    with pytest.raises(ModelError) as e:
        load_model_file(str(p))
    msg = str(e.value)
    assert "\n" not in msg and str(p) in msg and expect in msg, msg


def test_two_unnamed_grips_are_refused(tmp_path):
    text = BASE + """    - model: upper_limb_pennestri2007
      side: right
      prefix: r_
      attach: {body: T3, point: gh_right, point_m: [0.0, -0.2, 0.6]}
"""
    with pytest.raises(ModelError, match=r"compose.limbs\[1\].grip"):
        load_model_file(str(_write(tmp_path, text)))


def test_composition_next_to_user_files(tmp_path):
    """Part names resolve next to the composition file first: a user's own limb copy is used."""
    arm = yaml.safe_load((MODELS / "upper_limb_pennestri2007.yaml").read_text())
    arm["name"] = "my_arm"
    arm["muscles"] = arm["muscles"][:3]
    (tmp_path / "my_arm.yaml").write_text(yaml.safe_dump(arm))
    mf, _ = load_model_file(str(_write(tmp_path, BASE.replace("upper_limb_pennestri2007", "my_arm"))))
    torso, _ = load_model_file("torso_spine_kitazaki1997")
    assert len(mf.muscles) == len(torso.muscles) + 3


def test_mixed_limbs_compose_and_build(tmp_path):
    """A 4-body left arm and a 6-body right limb on one torso (what the generated files could not
    give without a new tool run): composed, built in Exudyn, each limb's DOF added once."""
    from pilotsim.backend.exudyn_backend import ExudynSystem

    text = """name: mixed
compose:
  torso: torso_spine_kitazaki1997
  limbs:
    - model: upper_limb_pennestri2007
      side: left
      prefix: l_
      attach: {body: T3, point: gh_left, point_m: [-0.032753785, 0.22, 0.609005156]}
      grip: left
    - model: upper_limb_6body_seth2019
      side: right
      prefix: r_
      attach: {body: T3, point: sc_right, point_m: [0.015163055, -0.09435, 0.631395477]}
      grip: right
"""
    p = tmp_path / "mixed.yaml"
    p.write_text(text)
    dof = {}
    for name in ("torso_spine_kitazaki1997", "upper_limb_pennestri2007", "upper_limb_6body_seth2019", str(p)):
        s = ExudynSystem(build_model(name), inceptor=False)
        dof[name] = s.dof()["degreeOfFreedom"]
        s.close_solver()
    assert dof[str(p)] == sum(dof[k] for k in list(dof)[:3])
    mf, _ = load_model_file(str(p))
    assert set(mf.grips) == {"left", "right"}
    assert {m.name[:2] for m in mf.muscles if m.name[:2] in ("l_", "r_")} == {"l_", "r_"}


def test_limb_with_moving_path_points_is_refused(tmp_path):
    """Moving / conditional path points (issue 15) are not composed yet: one line naming the muscle
    and the point, not a silently frozen point."""
    arm = yaml.safe_load((MODELS / "upper_limb_pennestri2007.yaml").read_text())
    arm["name"] = "my_arm"
    m = arm["muscles"][0]
    att = dict(m["insertion"])
    att["moving"] = {"origin_m": [0.0, 0.0, 0.0], "axes": [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]],
                     **{ax: {"coordinate": "", "function": {"kind": "Constant", "value": 0.0}} for ax in "xyz"}}
    m["insertion"] = att
    (tmp_path / "my_arm.yaml").write_text(yaml.safe_dump(arm))
    with pytest.raises(ModelError) as e:
        load_model_file(str(_write(tmp_path, BASE.replace("upper_limb_pennestri2007", "my_arm"))))
    msg = str(e.value)
    assert "\n" not in msg and f"muscle {m['name']}.insertion" in msg and "cannot be composed" in msg, msg
