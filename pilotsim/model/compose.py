"""Compose a seated pilot from parts at load time: a torso model plus 1-2 limb model files.

A *composition file* is a model file with a ``compose:`` section instead of bodies/joints/muscles
(``models/pilot_torso_left_arm.yaml`` is one)::

    name: pilot_torso_left_arm
    compose:
      torso: torso_spine_kitazaki1997          # a model file (name or path)
      limbs:
        - model: upper_limb_pennestri2007      # a limb model file hanging from 'base'
          side: left                           # mirrored when the file's side differs
          prefix: l_                           # prepended to its body/joint/angle/muscle/marker names
          attach: {body: T3, point: gh_left, point_m: [-0.0328, 0.22, 0.609]}
          grip: left                           # name under 'grips:' (omit for a single 'grip:')

:func:`compose_raw` turns it into the raw dict of an ordinary model file, which
:func:`pilotsim.model.assembly.load_model_file` then validates as :class:`ModelFile`; everything
downstream (scaling, mirroring of the whole model by a case's ``side``, inceptors, the Exudyn
system) sees one model. The rules (they are those of the offline generator
``tools/compose_full_pilot.py`` that wrote the composed files until 2026-12-17, and the tests
compare the two):

* the torso's bodies, joints, angles, muscles, markers and grips are taken unchanged;
* each limb is mirrored in the x-z plane (y -> -y on every point, centre of mass, axis, shape
  point; the off-diagonal inertia terms Iyz and Ixy change sign) when its ``side`` differs from
  the limb file's, then translated so that the limb file's origin (the joint centre on ``base``)
  is at ``attach.point_m``, a point of the torso body ``attach.body`` in the torso's reference
  posture; the point is added to that body under the name ``attach.point``;
* every reference of the limb file to ``base`` (the parent of its root joint and of bushings, the
  thorax-side muscle origins, thorax markers, the parent of its shoulder angles) is re-attached
  to ``attach.body``; a root joint at the limb origin is placed at the named point;
* angle frames of a mirrored limb become F' = F S (S = diag(1, -1, 1)), so that the anatomical
  angles equal those of the limb file evaluated on a mirrored case (theta from F (S R S) F^T);
* the limb's muscle ``function`` tables follow the renamed angles;
* muscle wrap surfaces (issue 15: the full 6-body limb's cylinders, spheres and ellipsoids) go
  onto the renamed body with their centre and frame axes mapped like the other points/vectors,
  and a quadrant on y flips its sign in a mirror (:meth:`_Limb.wrap`).

Where the attachment point comes from is a modelling choice of the composition file (its
``notes``): the shipped pilots place it so that the glenohumeral (or sternoclavicular) centre is at
the clamped arm-only case's ``shoulder_position_m`` in the torso's seated static equilibrium
without the arms; :func:`pilotsim.stages.wholebody.attachment_point_for_seated_position` computes such a point and
``tests/test_compose.py`` checks the shipped values against it.
"""
from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from pilotsim import paths
from pilotsim.errors import ModelError
from pilotsim.model.spec import Vec3
from pilotsim.schema import Strict, read_raw, validate

S = np.diag([1.0, -1.0, 1.0])
_TOP_KEYS = ("name", "description", "citation", "notes", "frame", "compose")


class Attach(Strict):
    body: str = Field(description="torso body that carries the limb's base (e.g. T3)")
    point: str = Field(description="name given to the attachment point on that body (e.g. gh_left)")
    point_m: Vec3 = Field(description="the attachment point in the torso's reference posture [m], seat frame")


class LimbPart(Strict):
    model: str = Field(description="limb model file (name or path) whose root hangs from 'base'")
    side: Literal["left", "right"]
    prefix: str = Field(min_length=1, description="prefix of the limb's names, e.g. 'l_'")
    attach: Attach
    grip: str | None = Field(None, description="name of the limb's grip under 'grips:' (several hands); "
                             "omitted: the model's single 'grip:'")


class Composition(Strict):
    torso: str = Field(description="torso/spine model file (name or path)")
    limbs: list[LimbPart] = Field(min_length=1, max_length=2)


class CompositionFile(Strict):
    name: str
    description: str = ""
    citation: str = ""
    notes: str = ""
    frame: str | None = None
    compose: Composition


def is_composition(raw: dict) -> bool:
    return isinstance(raw, dict) and "compose" in raw


def _part(name: str, relative_to: Path, where: str) -> tuple[dict, Path]:
    """Raw dict of a part's model file: a name or path, looked up next to the composition file
    first, then by the usual rule (:func:`pilotsim.paths.resolve`)."""
    p = None
    for suf in ("", ".yaml", ".yml", ".toml"):
        cand = relative_to / (name + suf)
        if cand.is_file():
            p = cand.resolve()
            break
    if p is None:
        p = paths.resolve(name, "models", relative_to=relative_to)
    if p is None:
        raise ModelError(f"{where}: model file '{name}' not found (shipped: "
                         f"{', '.join(paths.list_shipped('models')) or 'none'})")
    raw = read_raw(p, error=ModelError)
    if is_composition(raw):
        raise ModelError(f"{where}: '{name}' is itself a composition; compose from plain model files")
    return raw, p


def compose_raw(raw: dict, path: Path, *, with_sources: bool = False):
    """The raw model-file dict of a composition file ``raw`` (read from ``path``); with
    ``with_sources`` also the list of files it was made from (the composition file first)."""
    path = Path(path)
    cf = validate(CompositionFile, raw, str(path), error=ModelError)
    torso, torso_path = _part(cf.compose.torso, path.parent, f"{path}: compose.torso")
    if torso.get("base_axes") is not None:
        raise ModelError(f"{path}: compose.torso: the torso '{cf.compose.torso}' has base_axes (not supported "
                         f"in a composition)")
    sources = [path, torso_path]
    out_bodies = [dict(b) for b in torso.get("bodies", [])]
    torso_names = {b["name"] for b in out_bodies}
    joints = [dict(j) for j in torso.get("joints", [])]
    angles = [dict(a) for a in torso.get("angles", [])]
    muscles = [dict(m) for m in torso.get("muscles", [])]
    markers = [dict(m) for m in torso.get("markers", [])]
    grips = {k: dict(v) for k, v in (torso.get("grips") or {}).items()}
    grip = dict(torso["grip"]) if torso.get("grip") else None
    limb_notes, passive = [], set()
    ref_t = torso.get("reference_subject") or {}
    for i, part in enumerate(cf.compose.limbs):
        where = f"{path}: compose.limbs[{i}]"
        limb, limb_path = _part(part.model, path.parent, where + ".model")
        sources.append(limb_path)
        if limb.get("base_axes") is not None:   # its base becomes the torso body it is attached to
            raise ModelError(f"{where}: the limb '{part.model}' has base_axes; a composed limb's angles on "
                             f"'base' are measured from the body it is attached to")
        ref_l = limb.get("reference_subject") or {}
        key = ("sex", "stature_m", "body_mass_kg")
        if tuple(ref_l.get(k) for k in key) != tuple(ref_t.get(k) for k in key):
            raise ModelError(f"{where}: the limb '{part.model}' and the torso '{cf.compose.torso}' have different "
                             f"reference subjects ({[ref_l.get(k) for k in key]} vs {[ref_t.get(k) for k in key]}); "
                             f"scale one of them first")
        if part.attach.body not in torso_names:
            raise ModelError(f"{where}.attach.body: '{part.attach.body}' is not a body of the torso "
                             f"'{cf.compose.torso}'")
        limb_bodies = {b["name"] for b in limb.get("bodies", [])}
        clash = {part.prefix + b for b in limb_bodies} & {b["name"] for b in out_bodies}
        if clash:
            raise ModelError(f"{where}.prefix: '{part.prefix}' gives body names already in the pilot: "
                             f"{sorted(clash)[:3]}")
        L = _Limb(limb, part, limb_path)
        for b in out_bodies:
            if b["name"] == part.attach.body:
                b["points"] = dict(b.get("points") or {})
                if part.attach.point in b["points"]:
                    raise ModelError(f"{where}.attach.point: '{part.attach.point}' already exists on "
                                     f"{part.attach.body}")
                b["points"][part.attach.point] = [float(x) for x in part.attach.point_m]
        out_bodies += [L.body(b) for b in limb.get("bodies", [])]
        joints += [L.joint(j) for j in limb.get("joints", [])]
        angles += [L.angle(a) for a in limb.get("angles", [])]
        muscles += [L.muscle(m) for m in limb.get("muscles", [])]
        markers += [{"name": part.prefix + mk["name"], "body": L.name(mk["body"]),
                     "point_m": L.att_point(mk["point_m"])} for mk in limb.get("markers", [])]
        if limb.get("grip"):
            g = {"body": L.name(limb["grip"]["body"]), "point_m": L.att_point(limb["grip"]["point_m"])}
            if part.grip:
                if part.grip in grips:
                    raise ModelError(f"{where}.grip: a grip named '{part.grip}' already exists")
                grips[part.grip] = g
            elif grip is not None:
                raise ModelError(f"{where}.grip: the pilot already has an unnamed grip; name this one "
                                 f"(e.g. grip: {part.side})")
            else:
                grip = g
        passive.add(float(limb.get("passive_joint_stiffness_n_m_rad", 0.0)))
        limb_notes.append(
            f"limb {i + 1}: {limb.get('name', part.model)} ({limb_path.name}, a {limb.get('side', 'left')} limb) as a "
            f"{part.side} limb{' (mirrored, y -> -y)' if L.mirror else ''}, names prefixed '{part.prefix}', its "
            f"'base' on {part.attach.body}, origin at the point '{part.attach.point}' {list(part.attach.point_m)} "
            f"(torso reference posture)" + (f", grip '{part.grip}'" if part.grip else ""))
    if len(passive) > 1:
        raise ModelError(f"{path}: compose.limbs: the limbs have different passive_joint_stiffness_n_m_rad "
                         f"{sorted(passive)}; one value per model is supported")
    notes = ("COMPOSED AT LOAD TIME (pilotsim.model.compose) from " + torso_path.name + " and "
             + ", ".join(Path(p.model).name for p in cf.compose.limbs) + ".\n" + "\n".join(limb_notes) + "\n"
             + (cf.notes.strip() + "\n" if cf.notes else "")
             + "--- torso notes ---\n" + str(torso.get("notes", "")).strip())
    citation = " ".join((cf.citation + " TORSO: " + " ".join(str(torso.get("citation", "")).split())).split())
    out = {
        "name": cf.name,
        "description": cf.description,
        "citation": citation,
        "notes": notes,
        "frame": cf.frame or torso.get("frame", "x forward, y left, z up"),
        "side": cf.compose.limbs[0].side,
        "reference_subject": torso.get("reference_subject"),
        "passive_joint_stiffness_n_m_rad": passive.pop() if passive else 0.0,
        "bodies": out_bodies,
        "joints": joints,
        "angles": angles,
        "muscles": muscles,
        "markers": markers,
    }
    if grip:
        out["grip"] = grip
    if grips:
        out["grips"] = grips
    return (out, sources) if with_sources else out


class _Limb:
    """The mapping of one limb file into the pilot (names, points, vectors)."""

    def __init__(self, limb: dict, part: LimbPart, src: Path):
        self.part, self.src = part, src
        self.mirror = limb.get("side", "left") != part.side
        self.M = S if self.mirror else np.eye(3)
        self.origin = np.asarray(part.attach.point_m, float)
        self.bodies = {b["name"] for b in limb.get("bodies", [])}

    def name(self, b: str) -> str:
        if b == "base":
            return self.part.attach.body
        if b in self.bodies:
            return self.part.prefix + b
        return b  # 'inceptor'

    def pt(self, p) -> list[float]:
        return [float(x) for x in self.origin + self.M @ np.asarray(p, float)]

    def vec(self, v) -> list[float]:
        return [float(x) for x in self.M @ np.asarray(v, float)]

    def att_point(self, p):
        return p if isinstance(p, str) else self.pt(p)

    def body(self, b: dict) -> dict:
        nb = dict(b)
        nb["name"] = self.part.prefix + b["name"]
        if b.get("com_m") is not None:
            nb["com_m"] = self.pt(b["com_m"])
        if b.get("inertia_kg_m2") is not None:
            inr = [float(x) for x in b["inertia_kg_m2"]]
            if len(inr) == 6 and self.mirror:   # [Ixx, Iyy, Izz, Iyz, Ixz, Ixy]: y -> -y flips Iyz, Ixy
                inr[3], inr[5] = -inr[3], -inr[5]
            nb["inertia_kg_m2"] = inr
        nb["points"] = {k: self.pt(v) for k, v in (b.get("points") or {}).items()}
        if b.get("shape"):
            shp = dict(b["shape"])
            for k in ("p0_m", "p1_m"):
                if shp.get(k) is not None:
                    shp[k] = self.pt(shp[k])
            nb["shape"] = shp
        return nb

    def joint(self, j: dict) -> dict:
        nj = dict(j)
        nj["name"] = self.part.prefix + j["name"]
        nj["parent"], nj["child"] = self.name(j["parent"]), self.name(j["child"])
        pos = j["position_m"]
        if j["parent"] == "base" and not isinstance(pos, str) and np.allclose(pos, 0.0):
            nj["position_m"] = self.part.attach.point
        else:
            nj["position_m"] = self.att_point(pos)
        for k in ("axis", "axis1", "axis2", "direction"):
            if k in j:
                nj[k] = self.vec(j[k])
        if j.get("axes") is not None:
            nj["axes"] = [self.vec(a) for a in j["axes"]]
        if j.get("parent_frame") is not None:
            raise ModelError(f"{self.src}: joint {j['name']}: a bushing with a parent_frame cannot be composed "
                             f"yet (its frame would have to be mirrored and placed)")
        return nj

    def angle(self, a: dict) -> dict:
        na = dict(a)
        na["name"] = self.part.prefix + a["name"]
        na["parent"], na["child"] = self.name(a["parent"]), self.name(a["child"])
        F = np.eye(3) if a.get("frame") is None else np.asarray(a["frame"], float)
        na["frame"] = [[float(x) for x in row] for row in F @ self.M]   # F' = F S (module docstring)
        return na

    def muscle(self, m: dict) -> dict:
        tracked = [k for k, v in [("origin", m["origin"]), *((f"via[{i}]", v) for i, v in enumerate(m.get("via") or [])),
                                  ("insertion", m["insertion"])] if v.get("moving") or v.get("condition")]
        if tracked:   # their frames and coordinate joints would have to be mirrored, placed and renamed
            raise ModelError(f"{self.src}: muscle {m['name']}.{tracked[0]}: moving/conditional path points "
                             f"(OpenSim MovingPathPoint/ConditionalPathPoint) cannot be composed yet")
        nm = dict(m)
        nm["name"] = self.part.prefix + m["name"]
        for k in ("origin", "insertion"):
            nm[k] = {"body": self.name(m[k]["body"]), "point_m": self.att_point(m[k]["point_m"])}
        if m.get("via"):
            nm["via"] = [{"body": self.name(v["body"]), "point_m": self.att_point(v["point_m"])} for v in m["via"]]
        if m.get("function"):
            nm["function"] = {self.part.prefix + k: v for k, v in m["function"].items()}
        if m.get("wrap"):
            nm["wrap"] = [self.wrap(w) for w in m["wrap"]]
        return nm

    def wrap(self, w: dict) -> dict:
        """A muscle's wrap surface in the pilot: its body renamed, its centre placed and its frame
        axes mirrored like every other limb point/vector; a mirror turns the wrap frame's y = z x x
        into -S y, so a quadrant on y flips sign (as pilotsim.model.assembly does for a mirrored side).
        Radii, length and the path-point range are unchanged."""
        nw = dict(w)
        nw["body"] = self.name(w["body"])
        nw["center_m"] = self.pt(w["center_m"])
        for k in ("axis", "x_axis"):
            if w.get(k) is not None:
                nw[k] = self.vec(w[k])
        q = w.get("quadrant")
        if self.mirror and q and q[1:] == "y":
            nw["quadrant"] = ("-" if q[0] == "+" else "+") + "y"
        return nw


class ResolvedLimb:
    """One limb of a loaded composition: its part entry, the limb file's path and the side the
    limb file is written for (``mirrored``: the composition mirrors it)."""

    def __init__(self, part: LimbPart, path: Path, file_side: str):
        self.part, self.path, self.file_side = part, path, file_side

    @property
    def mirrored(self) -> bool:
        return self.file_side != self.part.side


class LoadedComposition:
    """A composition file with its parts located: ``spec`` (:class:`CompositionFile`), ``path``,
    ``torso_path`` and ``limbs`` (:class:`ResolvedLimb`, in file order)."""

    def __init__(self, spec: CompositionFile, path: Path, torso_path: Path, limbs: list[ResolvedLimb]):
        self.spec, self.path, self.torso_path, self.limbs = spec, path, torso_path, limbs


def load_composition(path: Path) -> LoadedComposition | None:
    """The composition of the model file at ``path`` with its parts located, or None when the
    file is an ordinary model file (not a composition). Used by the operating point of a composed
    pilot to derive each limb's arm-only inverse chain from the composition itself."""
    path = Path(path)
    raw = read_raw(path, error=ModelError)
    if not is_composition(raw):
        return None
    cf = validate(CompositionFile, raw, str(path), error=ModelError)
    _, torso_path = _part(cf.compose.torso, path.parent, f"{path}: compose.torso")
    limbs = []
    for i, part in enumerate(cf.compose.limbs):
        limb, limb_path = _part(part.model, path.parent, f"{path}: compose.limbs[{i}].model")
        limbs.append(ResolvedLimb(part, limb_path, str(limb.get("side", "left"))))
    return LoadedComposition(cf, path, torso_path, limbs)


def composition_tree(raw: dict, path: Path) -> tuple[list[str], "CompositionFile"]:
    """Lines of the composed tree for `pilotsim check` (torso, then each limb with its side,
    prefix, attachment and grip) and the validated composition."""
    cf = validate(CompositionFile, raw, str(path), error=ModelError)
    lines = [f"pilot {cf.name} (composed at load time)", f"  torso: {cf.compose.torso}"]
    for p in cf.compose.limbs:
        lines.append(f"    +- {p.side} limb {p.model} as '{p.prefix}*' on {p.attach.body}:{p.attach.point} "
                     f"{[round(x, 4) for x in p.attach.point_m]}" + (f", grip '{p.grip}'" if p.grip else ""))
    return lines, cf
