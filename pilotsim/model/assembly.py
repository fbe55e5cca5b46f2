"""From model file + case to a plain-data :class:`PilotModel` (seat frame, scaled, mirrored).

The model is backend-agnostic data; :mod:`pilotsim.backend.exudyn_backend` builds the Exudyn
system from it. Coordinates are in the seat frame (x forward, y left, z up) in the reference
posture, where every body has the identity orientation.

Anthropometric scaling (documented rule): with the pilot's stature ``s`` and body mass ``m``
and the model's reference subject (``s_ref``, ``m_ref``), all points, centres of mass and
muscle optimal lengths scale with ``k_L = s / s_ref`` (de Leva 1996 gives segment lengths as
fixed fractions of stature for its reference subjects, i.e. geometric similarity); segment
masses with ``m / m_ref`` (or from the de Leva mass fractions for bodies declared
``scaled_from``); inertias with mass x k_L^2; maximal isometric forces with the pilot's
strength scale (:mod:`pilotsim.anthropometry.strength`: sex x ``(m / m_ref)^(2/3)`` x strength
percentile, or the case's ``pilot.strength_scale``; the mass part is physiological
cross-section ~ length^2 under geometric similarity, Jaric 2002).

Mirroring: the right side is the left model mirrored in the x-z plane (y -> -y). Joint angles of
a mirrored limb are evaluated on the mirrored-back relative rotation ``S R S`` so that angle
definitions, ranges and ergonomy weights of the model file hold unchanged for both sides.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from pilotsim import paths
from pilotsim.case.schema import CollectiveSpec, CyclicSpec
from pilotsim.errors import CaseError, ModelError
from pilotsim.model.compose import compose_raw, is_composition
from pilotsim.model.muscle_law import law_from_spec as muscle_law_of
from pilotsim.model.osim_coords import CoordinateJoint, joint_spec_rotations
from pilotsim.model.osim_import import func_from_spec
from pilotsim.model.spec import ModelFile
from pilotsim.schema import read_raw, validate

MIRROR = np.diag([1.0, -1.0, 1.0])


@dataclass
class Body:
    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray  # 3x3 about the CoM, seat axes (reference posture)
    points: dict[str, np.ndarray]
    shape: dict


@dataclass
class Joint:
    name: str
    type: str
    parent: str
    child: str
    position: np.ndarray
    axis: np.ndarray | None = None       # revolute axis / point-on-line direction
    axis1: np.ndarray | None = None      # universal: in parent
    axis2: np.ndarray | None = None      # universal: in child
    parent_axis1: np.ndarray | None = None  # universal: axis1 as fixed in a turned parent (None: axis1)
    stiffness: np.ndarray | None = None  # bushing
    damping: np.ndarray | None = None
    locked: list | None = None           # generic: constrained axes
    axes: np.ndarray | None = None       # generic: joint frame (columns); bushing: parent frame (columns)
    parent_position: np.ndarray | None = None  # bushing: origin of the parent frame (None: position)
    contact: str | None = None           # bushing: seat contact tag ('backrest' | 'belt'), built only if enabled


@dataclass
class Angle:
    name: str
    parent: str
    child: str
    sequence: str
    index: int
    frame: np.ndarray  # rows = axes of the evaluation frame
    lo: float          # rad
    hi: float          # rad
    weight: float
    comfort: float     # rad
    offset: float = 0.0  # rad, anatomical value in the reference posture

    @property
    def half_range(self) -> float:
        return 0.5 * (self.hi - self.lo)


@dataclass
class Wrap:
    """A surface a muscle path wraps over (seat frame, reference posture; pilotsim.model.wrapping):
    ``kind`` cylinder / sphere (``radius``) or ellipsoid (``radii`` along the wrap frame's x, y, z)."""

    name: str
    body: str
    center: np.ndarray
    axis: np.ndarray       # unit, z of the wrap frame
    x_axis: np.ndarray     # unit, orthogonal to axis
    radius: float
    quadrant: str = "all"
    range: tuple | None = None   # 1-based path-point range (OpenSim), None: all
    kind: str = "cylinder"
    radii: np.ndarray | None = None
    length: float | None = None   # cylinder length (None: infinite)

    def shape(self) -> tuple:
        """(kind, dimensions) for pilotsim.model.wrapping.surface_wrap."""
        if self.kind == "ellipsoid":
            return (self.kind, np.asarray(self.radii, float))
        if self.kind == "cylinder" and self.length is not None:
            return (self.kind, (float(self.radius), float(self.length)))
        return (self.kind, float(self.radius))

    def frame(self) -> np.ndarray:
        """Columns x, y, z of the wrap frame (right-handed)."""
        return np.column_stack([self.x_axis, np.cross(self.axis, self.x_axis), self.axis])


@dataclass
class Muscle:
    name: str
    path: list[tuple[str, np.ndarray]]  # (body, point in the seat frame, reference posture)
    F0: float
    L0: float
    V0: float
    group: str = ""
    reflex_scale: tuple = (1.0, 1.0)   # factors on the system's (kp, kd) for this muscle (case reflex.scale)
    reflex_delay_s: float | None = None  # this muscle's reflex delay [s] (case reflex.delays_s); None: the system's
    wraps: list = field(default_factory=list)   # Wrap surfaces, applied in order
    law: object = None   # pilotsim.model.muscle_law.Pennestri2007 | Thelen2003 (None: Pennestri on L0, V0)
    #: OpenSim MovingPathPoints: path index -> (origin, L (3, 3), [(coordinate | None, Func)] * 3), the point
    #: origin + L (f_x(q_x), f_y(q_y), f_z(q_z)) in the seat frame at the reference posture (issue 15)
    moving: dict = field(default_factory=dict)
    #: OpenSim ConditionalPathPoints: path index -> (coordinate, lo, hi): on the path while lo <= q <= hi
    conditions: dict = field(default_factory=dict)


@dataclass
class Inceptor:
    """A rigid inceptor body on a hinge (collective) or a two-axis gimbal (cyclic)."""

    kind: str                    # 'collective' | 'cyclic'
    pivot: np.ndarray
    axes: list[np.ndarray]       # rotation axes (collective: 1, cyclic: roll x then pitch y)
    axis_names: list[str]
    length: float
    mass: float
    com: np.ndarray              # at the operating position
    inertia_com: np.ndarray      # 3x3 about the CoM at the operating position
    stiffness: list[float]
    damping: list[float]
    angles0: list[float]         # operating angle per axis [rad] (built-in reference rotation)
    spring_neutral: list[float]  # spring-unloaded angle per axis [rad]
    travel: list[tuple[float, float]]
    grip_point: np.ndarray       # at the operating position
    grip: str                    # 'weld' | 'spherical' | 'planar' (collective only)
    hand_rotation: np.ndarray    # target hand orientation (seat frame) at the operating position (angles0)
    spec: object = None
    name: str = "inceptor"       # body name in the multibody system (the first inceptor: 'inceptor')
    grip_body: str | None = None  # the hand body holding it (None: no hand, e.g. lever_antagonist)
    hand_point: np.ndarray | None = None  # the hand's grip point (model frame, reference posture)

    @property
    def gimbal_name(self) -> str:
        return "gimbal" if self.name == "inceptor" else f"{self.name}_gimbal"

    @property
    def signal_names(self) -> list[str]:
        """Axis names used for signals; those of extra inceptors are prefixed with their kind."""
        return list(self.axis_names) if self.name == "inceptor" else [f"{self.kind}_{a}" for a in self.axis_names]

    def rotation(self, angles) -> np.ndarray:
        R = np.eye(3)
        for ax, a in zip(self.axes, angles):
            R = R @ Rotation.from_rotvec(np.asarray(ax) * a).as_matrix()
        return R

    @property
    def hand_on_grip(self) -> np.ndarray:
        """Target hand orientation relative to the inceptor body frame (the frame that is the seat
        frame at rotation 0); the same at every inceptor position of a case."""
        return self.rotation(self.angles0).T @ self.hand_rotation

    def grip_pose(self, angles) -> tuple[np.ndarray, np.ndarray]:
        """Grip point and target hand orientation for inceptor angles (absolute, rad)."""
        dR = self.rotation(angles) @ self.rotation(self.angles0).T
        return self.pivot + dR @ (self.grip_point - self.pivot), dR @ self.hand_rotation


@dataclass
class PilotModel:
    name: str
    side: str
    bodies: list[Body]
    joints: list[Joint]
    angles: list[Angle]
    muscles: list[Muscle]
    markers: dict[str, tuple[str, np.ndarray]]
    grip_body: str | None
    grip_point: np.ndarray | None
    gravity: np.ndarray
    base_origin: np.ndarray
    inceptor: Inceptor | None = None
    extra_inceptors: list = field(default_factory=list)  #: further inceptors held at the same time
    grips: dict = field(default_factory=dict)             #: named grips: name -> (body, point)
    passive_joint_stiffness: float = 0.0
    source: str = ""
    citation: str = ""
    notes: list[str] = field(default_factory=list)
    #: OpenSim joints whose coordinates moving/conditional path points follow
    #: (pilotsim.model.osim_coords.CoordinateJoint), issue 15
    coordinate_joints: list = field(default_factory=list)

    mirror: bool = False  #: True when the limb is the model file's limb mirrored in the x-z plane
    strength: object = None  #: StrengthScale applied to every muscle's F0 (pilotsim.anthropometry.strength)
    #: the base's (thorax's) orientation that the motor angles of joints on ``base`` are measured
    #: from (None: the seat axes); the model file's ``base_axes`` (mirrored with the limb)
    base_rotation: np.ndarray | None = None

    @property
    def mirrored(self) -> bool:
        return self.mirror

    @property
    def inceptors(self) -> list:
        """All inceptors: the case's ``inceptor`` first, then ``extra_inceptors``."""
        return ([self.inceptor] if self.inceptor is not None else []) + list(self.extra_inceptors)

    def body(self, name: str) -> Body:
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(name)

    @property
    def body_names(self) -> list[str]:
        return [b.name for b in self.bodies]

    @property
    def muscle_names(self) -> list[str]:
        return [m.name for m in self.muscles]

    @property
    def angle_names(self) -> list[str]:
        return [a.name for a in self.angles]


#: validated model files by (path, mtime_ns, size) of the file and of a composition's parts: the
#: operating point of a composed pilot builds its model ~10 times, and reading + composing +
#: validating the 35-body torso and two arms takes ~0.15 s each time (ModelFile is frozen, so the
#: cached object is shared safely)
_MODEL_CACHE: dict = {}


def _stamp(p: Path) -> tuple:
    st = Path(p).stat()
    return (str(p), st.st_mtime_ns, st.st_size)


def load_model_file(name_or_path, relative_to: Path | None = None) -> tuple[ModelFile, Path]:
    path = paths.resolve(name_or_path, "models", relative_to=relative_to)
    if path is None:
        raise ModelError(f"{name_or_path}: model file not found (shipped: "
                         f"{', '.join(paths.list_shipped('models')) or 'none'})")
    hit = _MODEL_CACHE.get(str(path))
    if hit is not None and all(_stamp(Path(p[0])) == p for p in hit[1]):
        paths.report_resolved(name_or_path, "models", path)
        return hit[0], path
    raw = read_raw(path, error=ModelError)
    parts = [path]
    if is_composition(raw):   # a pilot composed from a torso and limb files (pilotsim.model.compose)
        raw, parts = compose_raw(raw, path, with_sources=True)
    mf = validate(ModelFile, raw, str(path), error=ModelError)
    paths.report_resolved(name_or_path, "models", path)
    if len(_MODEL_CACHE) > 64:
        _MODEL_CACHE.clear()
    _MODEL_CACHE[str(path)] = (mf, [_stamp(p) for p in parts])
    return mf, path


def model_sources(name_or_path, relative_to: Path | None = None) -> list[Path]:
    """Every file a model reference loads: the model file itself and, for a composition
    (``compose:``), the torso and limb files it names (the composition file first). Read from
    the loader cache when it is current, else resolved and read like :func:`load_model_file`.
    Used for the provenance of result files (their sha256)."""
    path = paths.resolve(name_or_path, "models", relative_to=relative_to)
    if path is None:
        raise ModelError(f"{name_or_path}: model file not found (shipped: "
                         f"{', '.join(paths.list_shipped('models')) or 'none'})")
    hit = _MODEL_CACHE.get(str(path))
    if hit is not None and all(_stamp(Path(p[0])) == p for p in hit[1]):
        return [Path(p[0]) for p in hit[1]]
    load_model_file(name_or_path, relative_to)
    return [Path(p[0]) for p in _MODEL_CACHE[str(path)][1]]


def _inertia_matrix(v) -> np.ndarray:
    v = list(v)
    if len(v) == 3:
        return np.diag(v)
    Ixx, Iyy, Izz, Iyz, Ixz, Ixy = v
    return np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])


def _segment_frame(long_axis: np.ndarray) -> np.ndarray:
    """Rows: sagittal-normal (x-like), transverse (y-like), longitudinal unit vectors."""
    e3 = long_axis / np.linalg.norm(long_axis)
    ref = np.array([0.0, 1.0, 0.0]) if abs(e3[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(ref, e3)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(e3, e1)
    return np.vstack([e1, e2, e3])


def build_model(model_name, *, side: str = "left", origin=(0.0, 0.0, 0.0), gravity=(0.0, 0.0, -9.81),
                pilot=None, inceptor_spec=None, relative_to: Path | None = None,
                extra_inceptors=(), contacts=()) -> PilotModel:
    """Resolve, scale, mirror and place a model; add the inceptor of the case.

    ``contacts``: the seat contacts to build (``'backrest'``, ``'belt'``; a case's
    ``seat.contacts``). Model-file bushings tagged with another ``contact`` are left out, so the
    default (none) gives the seat-pan-only model. Asking for a contact the model file does not
    have is an error."""
    mf, path = load_model_file(model_name, relative_to)
    src = str(path)
    contacts = tuple(contacts or ())
    have = {getattr(j, "contact", None) for j in mf.joints} - {None}
    for c in contacts:
        if c not in ("backrest", "belt"):
            raise ModelError(f"{src}: seat contact '{c}': expected 'backrest' or 'belt'")
        if c not in have:
            raise ModelError(f"{src}: the case enables seat.{c}, but model '{mf.name}' has no joint tagged "
                             f"'contact: {c}' (tagged: {', '.join(sorted(have)) or 'none'})")
    origin = np.asarray(origin, float)

    # ---- anthropometric scale factors
    kL, kM, sex = 1.0, 1.0, "male"
    stature = mass_total = None
    if pilot is not None and (pilot.stature_m or pilot.body_mass_kg):
        if mf.reference_subject is None:
            raise ModelError(f"{src}: reference_subject is required to scale the model to a pilot")
        ref = mf.reference_subject
        stature = pilot.stature_m or ref.stature_m
        mass_total = pilot.body_mass_kg or ref.body_mass_kg
        kL = stature / ref.stature_m
        kM = mass_total / ref.body_mass_kg
        sex = pilot.sex
    elif mf.reference_subject is not None:
        stature, mass_total, sex = (mf.reference_subject.stature_m, mf.reference_subject.body_mass_kg,
                                    mf.reference_subject.sex)
    strength = _strength(pilot, mf, src)
    kF = strength.total

    def place(p):
        return origin + (MIRROR if side != mf.side else np.eye(3)) @ (kL * np.asarray(p, float))

    S = MIRROR if side != mf.side else np.eye(3)

    bodies: list[Body] = []
    body_points: dict[str, dict[str, np.ndarray]] = {}
    for b in mf.bodies:
        pts = {k: place(v) for k, v in b.points.items()}
        body_points[b.name] = pts
        if b.scaled_from is not None:
            from pilotsim.anthropometry import arm_segments  # lazy: table data
            if b.scaled_from.proximal not in pts or b.scaled_from.distal not in pts:
                raise ModelError(f"{src}: bodies.{b.name}.scaled_from: points "
                                 f"'{b.scaled_from.proximal}'/'{b.scaled_from.distal}' not among {list(pts)}")
            segs = arm_segments(sex=sex, body_mass_kg=mass_total, stature_m=stature)
            if b.scaled_from.segment not in segs:
                raise ModelError(f"{src}: bodies.{b.name}.scaled_from.segment: '{b.scaled_from.segment}' "
                                 f"is not one of {sorted(segs)}")
            sp = segs[b.scaled_from.segment]
            p0, p1 = pts[b.scaled_from.proximal], pts[b.scaled_from.distal]
            L = np.linalg.norm(p1 - p0)
            com = p0 + (sp.com_from_proximal_m / sp.length_m) * (p1 - p0)
            E = _segment_frame(p1 - p0)
            k = np.asarray(sp.radii_of_gyration_m) / sp.length_m * L
            inertia = E.T @ np.diag(sp.mass_kg * k ** 2) @ E
            mass = sp.mass_kg
        else:
            mass = b.mass_kg * kM
            com = place(b.com_m)
            inertia = S @ _inertia_matrix(b.inertia_kg_m2) @ S * kM * kL ** 2
        shape = b.shape.model_dump() if b.shape else {"kind": "sphere", "radius_m": 0.02}
        for key in ("p0_m", "p1_m"):
            if shape.get(key) is not None:
                shape[key] = place(shape[key])
        if shape.get("radius_m"):
            shape["radius_m"] *= kL
        bodies.append(Body(b.name, float(mass), com, inertia, pts, shape))

    base_points: dict[str, np.ndarray] = {}

    def point(body: str, p, where: str) -> np.ndarray:
        if isinstance(p, str):
            table = body_points.get(body, base_points)
            if p not in table:
                raise ModelError(f"{src}: {where}: point '{p}' is not defined on body '{body}'")
            return table[p]
        return place(p)

    joints = []
    for j in mf.joints:
        if getattr(j, "contact", None) is not None and j.contact not in contacts:
            continue
        pos = point(j.parent, j.position_m, f"joints.{j.name}.position_m")
        kw = {}
        if j.type == "revolute":
            kw["axis"] = S @ np.asarray(j.axis, float)
        elif j.type == "point_on_line":
            kw["axis"] = S @ np.asarray(j.direction, float)
        elif j.type == "universal":
            a1, a2 = S @ np.asarray(j.axis1, float), S @ np.asarray(j.axis2, float)
            if abs(a1 @ a2) > 1e-6 * np.linalg.norm(a1) * np.linalg.norm(a2):
                raise ModelError(f"{src}: joints.{j.name}: axis1 and axis2 must be perpendicular")
            kw["axis1"], kw["axis2"] = a1, a2
            if j.parent_axis1 is not None:
                kw["parent_axis1"] = S @ np.asarray(j.parent_axis1, float)
        elif j.type == "generic":
            kw["locked"] = [int(bool(x)) for x in j.locked]
            F = np.eye(3) if j.axes is None else np.asarray(j.axes, float).T
            U, _, Vt = np.linalg.svd(F)
            kw["axes"] = S @ (U @ Vt) @ S if side != mf.side else U @ Vt
        elif j.type == "bushing":
            kw["stiffness"] = np.asarray(j.stiffness, float)
            kw["damping"] = np.asarray(j.damping, float)
            kw["contact"] = j.contact
            if j.parent_frame is not None:
                F = np.asarray(j.parent_frame.axes, float).T
                U, _, Vt = np.linalg.svd(F)
                kw["axes"] = S @ (U @ Vt) @ S if side != mf.side else U @ Vt
                kw["parent_position"] = place(j.parent_frame.position_m)
        for key in ("axis", "axis1", "axis2", "parent_axis1"):
            if key in kw:
                n = np.linalg.norm(kw[key])
                if n == 0:
                    raise ModelError(f"{src}: joints.{j.name}.{key}: zero vector")
                kw[key] = kw[key] / n
        joints.append(Joint(j.name, j.type, j.parent, j.child, pos, **kw))

    angles = []
    for a in mf.angles:
        F = np.eye(3) if a.frame is None else np.asarray(a.frame, float)
        U, _, Vt = np.linalg.svd(F)
        F = U @ Vt  # orthonormalise
        lo, hi = math.radians(a.range_deg[0]), math.radians(a.range_deg[1])
        comfort = math.radians(a.comfort_deg) if a.comfort_deg is not None else 0.5 * (lo + hi)
        angles.append(Angle(a.name, a.parent, a.child, a.sequence, a.index, F, lo, hi, a.weight, comfort,
                            math.radians(a.offset_deg)))

    muscles = []
    for m in mf.muscles:
        pathpts = [(att.body, point(att.body, att.point_m, f"muscles.{m.name}"))
                   for att in [m.origin, *m.via, m.insertion]]
        wraps = []
        for w in m.wrap:
            where = f"{src}: muscles.{m.name}.wrap.{w.name or w.kind}"
            ax, xa = S @ np.asarray(w.axis, float), S @ np.asarray(w.x_axis, float)
            if np.linalg.norm(ax) == 0 or np.linalg.norm(xa - (xa @ ax) / (ax @ ax) * ax) < 1e-9:
                raise ModelError(f"{where}: axis and x_axis must be non-zero and not parallel")
            ax = ax / np.linalg.norm(ax)
            xa = xa - (xa @ ax) * ax
            xa /= np.linalg.norm(xa)
            quad = w.quadrant
            if side != mf.side and quad[1:] == "y":  # y = z x x flips in a mirror
                quad = ("-" if quad[0] == "+" else "+") + "y"
            rng = None if w.range is None or w.range[0] < 1 else (int(w.range[0]), int(w.range[1]))
            radii = None if w.radii_m is None else np.asarray(w.radii_m, float) * kL
            radius = float(np.mean(radii)) if w.radius_m is None else w.radius_m * kL
            wraps.append(Wrap(w.name, w.body, place(w.center_m), ax, xa, radius, quad, rng, w.kind, radii,
                              None if w.length_m is None else w.length_m * kL))
        law = muscle_law_of(m).scaled(kL)
        mov, cond = {}, {}
        for k, att in enumerate([m.origin, *m.via, m.insertion]):
            if att.condition is not None:
                cond[k] = (att.condition.coordinate, float(att.condition.range[0]), float(att.condition.range[1]))
            if att.moving is not None:
                mv = att.moving
                try:
                    funcs = [(getattr(mv, ax).coordinate or None,
                              func_from_spec(getattr(mv, ax).function.model_dump(exclude_none=True))) for ax in "xyz"]
                except (ValueError, ModelError) as exc:
                    raise ModelError(f"{src}: muscles.{m.name}: moving point {k}: {exc}") from None
                ax = np.asarray(mv.axes, float)
                mov[k] = (place(mv.origin_m), kL * S @ ax.T, funcs)
        muscles.append(Muscle(m.name, pathpts, m.F0_N * kF, law.L0, law.V0, m.group, wraps=wraps, law=law,
                              moving=mov, conditions=cond))
    coord_joints = []
    for cj in mf.coordinates:
        coord_joints.append(CoordinateJoint(
            cj.name, cj.parent, cj.child, S @ np.asarray(cj.parent_frame, float).T,
            S @ np.asarray(cj.child_frame, float).T, joint_spec_rotations(cj.rotations), dict(cj.default)))

    markers = {mk.name: (mk.body, point(mk.body, mk.point_m, f"markers.{mk.name}")) for mk in mf.markers}
    grip_body = grip_point = None
    if mf.grip:
        grip_body = mf.grip.body
        grip_point = point(mf.grip.body, mf.grip.point_m, "grip.point_m")

    model = PilotModel(
        name=mf.name, side=side, bodies=bodies, joints=joints, angles=angles, muscles=muscles,
        markers=markers, grip_body=grip_body, grip_point=grip_point,
        gravity=np.asarray(gravity, float), base_origin=origin,
        passive_joint_stiffness=mf.passive_joint_stiffness_n_m_rad, source=src, citation=mf.citation,
        mirror=(side != mf.side), strength=strength,
        grips={k: (g.body, point(g.body, g.point_m, f"grips.{k}.point_m")) for k, g in mf.grips.items()},
        coordinate_joints=coord_joints,
    )
    if mf.base_axes is not None:   # as given (orthonormal by the schema): a mirror flips it exactly
        F = np.asarray(mf.base_axes, float).T
        model.base_rotation = S @ F @ S if side != mf.side else F
    if inceptor_spec is not None:
        model.inceptor = build_inceptor(inceptor_spec, model)
    for i, spec in enumerate(extra_inceptors or ()):
        model.extra_inceptors.append(build_inceptor(spec, model, name=f"inceptor_{i + 2}"))
    return model


def _strength(pilot, mf: ModelFile, src: str):
    """The pilot's :class:`~pilotsim.anthropometry.strength.StrengthScale` relative to the model
    file's reference subject (all parts 1 without a pilot section that changes strength)."""
    from pilotsim.anthropometry.strength import StrengthScale, strength_scale

    if pilot is None:
        return StrengthScale(1.0)
    if pilot.strength_scale is not None:
        return StrengthScale(float(pilot.strength_scale), override=True)
    ref = mf.reference_subject
    if ref is None:
        if pilot.sex != "male" or pilot.body_mass_kg or pilot.strength_percentile is not None:
            raise ModelError(f"{src}: reference_subject is required to scale muscle strength to a pilot "
                             f"(pilot.sex/body_mass_kg/strength_percentile; or give pilot.strength_scale)")
        return StrengthScale(1.0)
    return strength_scale(pilot, reference_sex=ref.sex, reference_mass_kg=ref.body_mass_kg)


def _hand_of(spec, model: PilotModel, name: str):
    """(hand body, hand grip point) for an inceptor spec: its ``hand`` among the model's grips,
    else the model's single grip (None, None without a hand)."""
    hand = getattr(spec, "hand", None)
    if hand is not None:
        if hand not in model.grips:
            raise ModelError(f"{model.source}: inceptor '{name}' names hand '{hand}', but the model's grips are "
                             f"{sorted(model.grips) or 'none'}")
        return model.grips[hand]
    if name != "inceptor" and model.grip_body is not None:
        raise ModelError(f"{model.source}: extra inceptor '{name}' needs 'hand:' naming one of the model's grips "
                         f"{sorted(model.grips) or '(none)'}")
    return model.grip_body, model.grip_point


def build_inceptor(spec, model: PilotModel, name: str = "inceptor") -> Inceptor:
    """Inceptor body at its operating position; the grip is where the lever puts it.

    The hand's orientation is held on the grip: ``hand_rotation_deg`` is its seat-frame orientation
    with the inceptor at ``spec.hand_reference_angles`` (default: the case's operating position), and
    at the operating position ``angles0`` the target is that orientation turned with the inceptor,
    ``R(angles0) R(ref)^T R_hand``. So :attr:`Inceptor.hand_on_grip` does not depend on where the
    lever is put (issue 14: a fixed seat-frame orientation turned the hand on the grip by the
    lever's travel)."""
    inc = _build_inceptor(spec, model)
    inc.hand_rotation = inc.rotation(inc.angles0) @ inc.rotation(spec.hand_reference_angles).T @ inc.hand_rotation
    inc.name = name
    inc.grip_body, inc.hand_point = _hand_of(spec, model, name)
    return inc


def _build_inceptor(spec, model: PilotModel) -> Inceptor:
    pivot = np.asarray(spec.pivot_m, float)
    if model.grip_point is None:
        model.grip_point = pivot  # no hand: only used to place the (absent) grip joint
    S = MIRROR if model.mirrored else np.eye(3)
    # seat-frame hand orientation at the reference position (build_inceptor turns it to angles0)
    Rh = S @ Rotation.from_euler("XYZ", np.radians(spec.hand_rotation_deg)).as_matrix() @ S
    if isinstance(spec, CollectiveSpec):
        axis = np.array([0.0, -1.0, 0.0])  # positive rotation raises the grip (x -> +z)
        th0 = spec.angle_at(spec.position_pct)
        thn = spec.angle_at(spec.spring_neutral_pct)
        e = math.radians(spec.elevation_at_zero_deg)
        d = Rotation.from_rotvec(axis * th0).as_matrix() @ np.array([math.cos(e), 0.0, math.sin(e)])
        grip = pivot + spec.length * d
        com = pivot + spec.com_fraction * spec.length * d
        J_hinge = spec.inertia
        m = spec.mass
        Jc = J_hinge - m * (spec.com_fraction * spec.length) ** 2
        if Jc <= 0:
            raise ModelError(f"inceptor.inertia_kg_m2: {J_hinge} is below m*d^2 of the CoM "
                             f"({m * (spec.com_fraction * spec.length) ** 2:.4f} kg m^2)")
        # slender-rod-like: inertia about the lever's lateral axis and about the long axis small
        inertia = Jc * (np.eye(3) - np.outer(d, d)) + 1e-4 * Jc * np.outer(d, d)
        inertia = 0.5 * (inertia + inertia.T)
        return Inceptor("collective", pivot, [axis], ["lever"], spec.length, m, com, inertia,
                        [spec.stiffness_n_m_rad], [spec.damping_n_m_s_rad], [th0], [thn],
                        [tuple(math.radians(t) for t in spec.travel_deg)], grip, spec.grip,
                        Rh, spec)
    if isinstance(spec, CyclicSpec):
        (Jr, Rr, Kr), (Jp, Rp, Kp) = spec.axis_params("roll"), spec.axis_params("pitch")
        m, b = spec.mass_kg, spec.com_distance_m
        ax_roll, ax_pitch = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
        angles0 = [math.radians(a) for a in spec.position_deg]
        R0 = Rotation.from_rotvec(ax_roll * angles0[0]).as_matrix() @ \
            Rotation.from_rotvec(ax_pitch * angles0[1]).as_matrix()
        up = R0 @ np.array([0.0, 0.0, 1.0])
        grip = pivot + spec.length_m * up
        com = pivot + b * up
        Jc_r, Jc_p = Jr - m * b * b, Jp - m * b * b
        if Jc_r < 0 or Jc_p < 0:
            raise ModelError(f"inceptor.roll/pitch.inertia_kg_m2: below m b^2 = {m * b * b:.4f} kg m^2")
        # small positive floor keeps the mass matrix regular for the point-mass default (J = m b^2)
        floor = 1e-3 * m * b * b
        inertia = R0 @ np.diag([Jc_r + floor, Jc_p + floor, floor]) @ R0.T
        return Inceptor("cyclic", pivot, [ax_roll, ax_pitch], ["roll", "pitch"], spec.length_m, m, com,
                        inertia, [Kr, Kp], [Rr, Rp], angles0, [0.0, 0.0],
                        [tuple(math.radians(t) for t in spec.travel_deg)] * 2, grip, spec.grip, Rh, spec)
    raise ModelError(f"unknown inceptor kind {spec!r}")


def build_from_case(case) -> PilotModel:
    c = case.spec
    model = build_model(c.model, side=c.side, origin=c.shoulder_position_m, gravity=c.gravity_m_s2,
                        pilot=c.pilot, inceptor_spec=c.inceptor, relative_to=case.path.parent,
                        extra_inceptors=c.extra_inceptors, contacts=c.seat.contacts)
    apply_reflex_scale(model, c.reflex.scale, where=f"{case.path}: reflex.scale")
    # names are checked also with the reflex off; the delays only apply with it on (as reflex.delay_s,
    # :func:`pilotsim.stages.equilibrium.reflex_delay`)
    apply_reflex_delays(model, c.reflex.delays_s, where=f"{case.path}: reflex.delays_s", apply=c.reflex.enabled)
    check_case_against_model(case, model)
    return model


def check_case_against_model(case, model: PilotModel) -> None:
    """Cross-field checks of a case on its model (one-line :class:`CaseError` naming the case file
    and key): every muscle (or group) the case names exists, ``posture:`` only on a model with a
    torso (intervertebral ``iv_*`` joints)."""
    c = case.spec
    names = [m.name for m in model.muscles]
    groups = {m.group for m in model.muscles if m.group}

    def hint():
        return f"the model '{model.name}' has {len(names)} muscles" + (
            f", e.g. {', '.join(names[:4])}" if names else "")
    if c.muscle_activation:
        unknown = sorted(set(c.muscle_activation) - set(names))
        if unknown:
            raise CaseError(f"{case.path}: muscle_activation: unknown muscle {unknown[0]!r} ({hint()})")
    for key, table in (("activation.weights", c.activation.weights),
                       ("activation.tlam_weights", c.activation.tlam_weights)):
        unknown = sorted(set(table) - set(names) - groups)
        if unknown:
            raise CaseError(f"{case.path}: {key}: unknown muscle or group {unknown[0]!r} ({hint()}; groups: "
                            f"{', '.join(sorted(groups)) or 'none'})")
    if len(model.grips) > 1 and c.inceptor is not None:
        held = {getattr(sp, "hand", None) for sp in [c.inceptor, *c.extra_inceptors]}
        free = sorted(set(model.grips) - held)
        if free:
            raise CaseError(f"{case.path}: extra_inceptors: the model '{c.model}' has the hands "
                            f"{', '.join(sorted(model.grips))}; hand '{free[0]}' holds no inceptor (give it "
                            f"one under extra_inceptors with hand: {free[0]})")
    if c.posture is not None and not any(j.name.startswith("iv_") for j in getattr(model, "joints", [])):
        raise CaseError(f"{case.path}: posture: the model '{c.model}' has no torso (no intervertebral iv_* "
                        f"joints); postural control needs a torso/spine model, or remove 'posture:'")


def _check_muscle_keys(model: PilotModel, table: dict, where: str) -> None:
    """One-line :class:`CaseError` (``where`` names the file and key) for a key of ``table`` that
    is neither a muscle nor a muscle group of ``model``."""
    names = {m.name for m in model.muscles}
    groups = {m.group for m in model.muscles if m.group}
    unknown = sorted(set(table) - names - groups)
    if unknown:
        raise CaseError(f"{where}: unknown muscle or group {unknown[0]!r} (groups: "
                        f"{', '.join(sorted(groups)) or 'none'}; muscles: {', '.join(sorted(names)[:8])}, ...)")


def apply_reflex_delays(model: PilotModel, delays: dict, where: str = "reflex.delays_s", *,
                        apply: bool = True) -> None:
    """Per-muscle reflex delays [s] from a case's ``reflex.delays_s`` (keys: a muscle name or a
    muscle group; a muscle's own entry wins over its group's) into ``Muscle.reflex_delay_s``; the
    muscles not named keep None (the system's default delay, the case's ``reflex.delay_s``).
    ``apply=False`` only checks the names (the reflex is off)."""
    if not delays:
        return
    _check_muscle_keys(model, delays, where)
    if not apply:
        return
    for m in model.muscles:
        d = delays.get(m.name, delays.get(m.group) if m.group else None)
        if d is not None:
            m.reflex_delay_s = float(d)


def apply_reflex_scale(model: PilotModel, scale: dict, where: str = "reflex.scale") -> None:
    """Per-muscle reflex factors [on kp, on kd] from a case's ``reflex.scale`` (keys: a muscle
    name or a muscle group; a muscle's own entry wins over its group's)."""
    if not scale:
        return
    _check_muscle_keys(model, scale, where)
    for m in model.muscles:
        f = scale.get(m.name) or (scale.get(m.group) if m.group else None)
        if f is not None:
            m.reflex_scale = (float(f[0]), float(f[1]))
