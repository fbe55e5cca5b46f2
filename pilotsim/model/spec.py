"""Schema of declarative model files (``models/*.yaml``).

A model file describes any set of rigid bodies, joints, joint-angle ("motor joint") definitions,
muscles and markers. All points, axes and centres of mass are given in the model's **reference
posture** in one model frame (x forward, y left, z up; origin at the attachment to the base, e.g.
the shoulder centre); every body has the identity orientation in that posture, so a body's local
coordinates are its model-frame coordinates minus its centre of mass. Reserved body names:
``base`` is the cockpit/seat (or torso) the model hangs from; ``inceptor`` is the case's inceptor
(points on it are given at its operating position), so a model can be just muscles on a lever.

See ``docs/model_format.md`` for a commented example.
"""
from __future__ import annotations

from typing import Annotated, Literal, Union

import numpy as np
from pydantic import Field, field_validator, model_validator

from pilotsim.schema import Strict

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec6 = Annotated[list[float], Field(min_length=6, max_length=6)]


class ShapeSpec(Strict):
    kind: Literal["cylinder", "box", "sphere"] = "cylinder"
    p0_m: Vec3 | None = Field(None, description="cylinder start point [m] (model frame)")
    p1_m: Vec3 | None = Field(None, description="cylinder end point [m] (model frame)")
    radius_m: float = Field(0.02, gt=0)
    size_m: Vec3 | None = None


class ScaledFrom(Strict):
    """Inertial parameters from an anthropometric table instead of explicit values."""

    segment: Literal["humerus", "ulna", "radius", "hand"] | str
    proximal: str = Field(description="name of the body point at the proximal end")
    distal: str = Field(description="name of the body point at the distal end")


class BodySpec(Strict):
    name: str
    mass_kg: float | None = Field(None, gt=0)
    com_m: Vec3 | None = None
    inertia_kg_m2: list[float] | None = Field(
        None, description="about the CoM, model axes: [Ixx, Iyy, Izz] or [Ixx, Iyy, Izz, Iyz, Ixz, Ixy]")
    scaled_from: ScaledFrom | None = None
    points: dict[str, Vec3] = Field(default_factory=dict, description="named points [m], model frame")
    shape: ShapeSpec | None = None

    @field_validator("inertia_kg_m2")
    @classmethod
    def _inertia_len(cls, v):
        if v is not None and len(v) not in (3, 6):
            raise ValueError("expected 3 principal or 6 components")
        if v is not None and min(v[:3]) <= 0:
            raise ValueError("principal moments must be > 0")
        return v

    @model_validator(mode="after")
    def _mass_given(self):
        if self.scaled_from is None and (self.mass_kg is None or self.com_m is None or self.inertia_kg_m2 is None):
            raise ValueError(f"body '{self.name}': give mass_kg, com_m and inertia_kg_m2, or scaled_from")
        return self


class _JointBase(Strict):
    name: str
    parent: str
    child: str
    position_m: Vec3 | str = Field(description="joint centre [m] or the name of a point of the parent")


class SphericalJoint(_JointBase):
    type: Literal["spherical"]


class RevoluteJoint(_JointBase):
    type: Literal["revolute"]
    axis: Vec3


class UniversalJoint(_JointBase):
    """Cardan joint: ``axis1`` fixed in the parent, ``axis2`` fixed in the child (reference
    posture, perpendicular); the rotation about their common normal is locked."""

    type: Literal["universal"]
    axis1: Vec3
    axis2: Vec3
    parent_axis1: Vec3 | None = Field(
        default=None, description="axis1 as fixed in the parent when the parent is turned against the child's "
        "reference posture (pilotsim.stages.fullpilot.arm_case_on_thorax: a limb on a turned thorax); need not be "
        "perpendicular to axis2, the joint then holds in the posture where the parent's axis1 is perpendicular to "
        "the child's axis2 (default: axis1)")


class PointOnLineJoint(_JointBase):
    """A point of the child (at ``position_m``) moves on the line through it along ``direction``
    fixed in the parent."""

    type: Literal["point_on_line"]
    direction: Vec3


class WeldJoint(_JointBase):
    type: Literal["weld"]


class GenericJoint(_JointBase):
    """Any subset of the 6 relative motions locked, in the joint frame whose columns are
    ``axes`` (default model axes) at ``position_m``: ``locked`` = [x, y, z, rx, ry, rz] (1 =
    constrained). E.g. intervertebral joints lock the lateral and antero-posterior translations."""

    type: Literal["generic"]
    locked: Annotated[list[int], Field(min_length=6, max_length=6)]
    axes: list[Vec3] | None = None


class BushingParentFrame(Strict):
    position_m: Vec3 = Field(description="origin of the parent's bushing frame (model frame) [m]")
    axes: list[Vec3] = Field(description="its axes (columns, model frame)", min_length=3, max_length=3)


class BushingJoint(_JointBase):
    """6-D linear viscoelastic element (no kinematic constraint): translations along and small
    rotations about the model axes at the joint centre."""

    type: Literal["bushing"]
    stiffness: Vec6 = Field(description="[N/m]*3 + [N m/rad]*3, each >= 0")
    damping: Vec6 = Field(description="[N s/m]*3 + [N m s/rad]*3, each >= 0")

    @field_validator("stiffness", "damping")
    @classmethod
    def _nonneg(cls, v):
        if min(v) < 0:
            raise ValueError("expected 6 values >= 0")
        return v
    contact: Literal["backrest", "belt"] | None = Field(
        None, description="optional seat contact: the element is built only when the case enables this "
        "contact (case key 'seat: {backrest: true, belt: true}'); untagged elements are always built")
    parent_frame: BushingParentFrame | None = Field(
        None, description="the bushing frame on the parent when it is not the child's frame of the reference "
        "posture (default: at position_m with the model axes): the element is unloaded when the child's "
        "point position_m is at parent_frame.position_m and the child is turned by parent_frame.axes")


JointSpec = Annotated[Union[SphericalJoint, RevoluteJoint, UniversalJoint, PointOnLineJoint,
                            WeldJoint, GenericJoint, BushingJoint], Field(discriminator="type")]


class AngleSpec(Strict):
    """A motor-joint angle: component ``index`` of the intrinsic Cardan sequence ``sequence``
    (scipy convention, e.g. 'YXZ') of the child's rotation relative to the parent, both
    expressed in the frame whose rows are ``frame`` (default: model axes)."""

    name: str
    parent: str
    child: str
    sequence: str = Field("XYZ", pattern="^[XYZ]{3}$")
    index: int = Field(0, ge=0, le=2)
    frame: list[Vec3] | None = None
    range_deg: Annotated[list[float], Field(min_length=2, max_length=2)]
    weight: float = Field(1.0, ge=0)
    comfort_deg: float | None = Field(None, description="most comfortable angle; default mid-range")
    offset_deg: float = Field(0.0, description="anatomical value of the angle in the reference posture")

    @field_validator("range_deg")
    @classmethod
    def _range(cls, v):
        if not v[0] < v[1]:
            raise ValueError("expected [min, max] with min < max")
        return v


Mat3 = Annotated[list[Vec3], Field(min_length=3, max_length=3)]

#: OpenSim function elements a moving path point's location may use (pilotsim.model.osim_import.Func)
FunctionKind = Literal["Constant", "LinearFunction", "MultiplierFunction", "PolynomialFunction", "SimmSpline",
                       "NaturalCubicSpline", "PiecewiseLinearFunction", "GCVSpline"]


class FunctionSpec(Strict):
    """An OpenSim function of one coordinate (OpenSim's element name and its data): ``value``
    (Constant), ``coefficients`` (LinearFunction [a, b]; PolynomialFunction, highest power first),
    ``scale`` and ``function`` (MultiplierFunction), knots ``x`` / ``y`` (the splines)."""

    kind: FunctionKind
    value: float | None = None
    coefficients: list[float] | None = None
    scale: float | None = None
    function: "FunctionSpec | None" = None
    x: list[float] | None = None
    y: list[float] | None = None

    @model_validator(mode="after")
    def _data(self):
        need = {"Constant": "value", "LinearFunction": "coefficients", "PolynomialFunction": "coefficients",
                "MultiplierFunction": "function"}.get(self.kind)
        if need is not None and getattr(self, need) is None:
            raise ValueError(f"a {self.kind} needs '{need}'")
        if self.kind == "LinearFunction" and len(self.coefficients) != 2:
            raise ValueError("a LinearFunction has 2 coefficients [a, b]")
        if need is None:
            if self.x is None or self.y is None or len(self.x) != len(self.y) or len(self.x) < 2:
                raise ValueError(f"a {self.kind} needs knots x and y of the same length >= 2")
            if any(b <= a for a, b in zip(self.x[:-1], self.x[1:])):
                raise ValueError(f"a {self.kind}'s knots x must be strictly increasing")
        return self


class CoordinateFunction(Strict):
    coordinate: str = Field("", description="the OpenSim coordinate (\"\": the function of 0)")
    function: FunctionSpec


class MovingSpec(Strict):
    """OpenSim ``MovingPathPoint``: the point is ``origin_m + axes^T (x(q_x), y(q_y), z(q_z))``
    in the model frame at the reference posture, moving with its body (issue 15)."""

    origin_m: Vec3 = Field(description="the point frame's origin [m] (model frame, reference posture)")
    axes: Mat3 = Field(description="rows: the point frame's x, y, z axes in the model frame")
    x: CoordinateFunction
    y: CoordinateFunction
    z: CoordinateFunction


class ConditionSpec(Strict):
    """OpenSim ``ConditionalPathPoint``: the point is on the path only while ``coordinate`` lies in
    ``range`` (the coordinate's unit: rad or m)."""

    coordinate: str
    range: Annotated[list[float], Field(min_length=2, max_length=2)]

    @field_validator("range")
    @classmethod
    def _range(cls, v):
        if not v[0] <= v[1]:
            raise ValueError("expected [min, max] with min <= max")
        return v


class RotationSpec(Strict):
    axis: Vec3 = Field(description="OpenSim rotation axis (in the joint frame after the previous rotations)")
    coordinate: str = Field("", description="the coordinate driving it (\"\": a constant angle b)")
    a: float = Field(1.0, description="angle = a q + b [rad]")
    b: float = 0.0


class CoordinateJointSpec(Strict):
    """An OpenSim joint whose coordinates moving / conditional path points follow (issue 15): the
    coordinates are recovered from the relative rotation of ``child`` to ``parent``
    (pilotsim.model.osim_coords)."""

    name: str
    parent: str
    child: str
    parent_frame: Mat3 = Field(description="rows: the joint's parent frame axes in the model frame at the reference posture")
    child_frame: Mat3 = Field(description="rows: the joint's child frame axes in the model frame at the reference posture")
    rotations: Annotated[list[RotationSpec], Field(min_length=1, max_length=3)]
    default: dict[str, float] = Field(default_factory=dict, description="coordinate values at the reference posture")


class Attachment(Strict):
    body: str
    point_m: Vec3 | str
    moving: MovingSpec | None = Field(None, description="OpenSim MovingPathPoint (point_m: its place at the reference posture)")
    condition: ConditionSpec | None = Field(None, description="OpenSim ConditionalPathPoint (via points only)")


class WrapSpec(Strict):
    """A wrap surface of a muscle path (issue 15.3; OpenSim's WrapCylinder, WrapSphere,
    WrapEllipsoid), fixed in ``body``, given in the model frame at the reference posture: an
    infinite cylinder along z of the wrap frame (``radius_m``), a sphere (``radius_m``) or an
    ellipsoid (``radii_m`` along the wrap frame's x, y, z) centred at ``center_m``."""

    name: str = ""
    body: str
    kind: Literal["cylinder", "sphere", "ellipsoid"]
    center_m: Vec3
    axis: Vec3 = Field(description="z of the wrap frame (the cylinder axis)")
    x_axis: Vec3 = Field(description="x of the wrap frame (orthogonalised to axis); the quadrant refers to it")
    radius_m: float | None = Field(None, gt=0, description="cylinder or sphere radius")
    length_m: float | None = Field(None, gt=0, description="cylinder length, centred on center_m (none: infinite); "
                                   "a path whose tangent points fall beyond an end is not wrapped")
    radii_m: Annotated[list[Annotated[float, Field(gt=0)]], Field(min_length=3, max_length=3)] | None = Field(
        None, description="ellipsoid radii along the wrap frame's x, y, z")
    quadrant: Literal["all", "+x", "-x", "+y", "-y", "+z", "-z"] = "all"
    range: Annotated[list[int], Field(min_length=2, max_length=2)] | None = Field(
        None, description="path points (1-based, OpenSim's PathWrap range; -1 -1 or none: all) whose segments may wrap")

    @model_validator(mode="after")
    def _dims(self):
        if self.kind == "ellipsoid":
            if self.radii_m is None or self.radius_m is not None:
                raise ValueError("an ellipsoid takes radii_m (3 radii), not radius_m")
        else:
            if self.radius_m is None or self.radii_m is not None:
                raise ValueError(f"a {self.kind} takes radius_m, not radii_m")
            if self.kind != "cylinder" and self.length_m is not None:
                raise ValueError(f"a {self.kind} takes no length_m")
            if self.kind == "cylinder" and self.quadrant[1:] == "z":
                raise ValueError("a cylinder's quadrant is one of all, +x, -x, +y, -y")
        return self


class ThelenCurves(Strict):
    """Curve constants of the Thelen 2003 law; defaults: Thelen 2003's young-adult values as
    OpenSim 4.6 uses them (pilotsim.model.muscle_law.THELEN2003_DEFAULTS, cited there)."""

    gamma: float = Field(0.45, gt=0, le=5, description="active force-length shape factor (KshapeActive)")
    kPE: float = Field(5.0, gt=0, le=50, description="passive force-length exponential shape factor (KshapePassive)")
    eps0M: float = Field(0.6, gt=0, le=5, description="passive fibre strain at F0 (FmaxMuscleStrain)")
    eps0T: float = Field(0.04, gt=0, le=0.5, description="tendon strain at F0 (FmaxTendonStrain)")
    Af: float = Field(0.25, gt=0, le=5, description="force-velocity shape factor")
    Flen: float = Field(1.4, gt=1, le=5, description="maximum normalised force in lengthening")


class HillSpec(Strict):
    """Parameters of a ``thelen2003`` muscle (Thelen 2003 Hill model with fibre, pennation at
    constant thickness and a tendon; pilotsim.model.muscle_law.Thelen2003)."""

    Lopt_m: float = Field(gt=0, le=2, description="optimal fibre length [m]")
    Lts_m: float = Field(ge=0, le=2, description="tendon slack length [m]")
    pennation_deg: float = Field(0.0, ge=0, lt=90, description="pennation angle at the optimal fibre length [deg]")
    vmax_Lopt_s: float = Field(10.0, gt=0, le=100, description="maximum contraction velocity [Lopt/s]")
    tendon: Literal["rigid", "compliant"] = Field(
        "rigid", description="rigid: fibre length from the musculotendon length geometrically; compliant: "
        "Thelen's tendon force-strain curve, fibre length from the fibre-tendon force equilibrium at each "
        "evaluation (no fibre state)")
    curves: ThelenCurves = Field(default_factory=ThelenCurves)


class MuscleSpec(Strict):
    name: str
    origin: Attachment
    via: list[Attachment] = Field(default_factory=list)
    insertion: Attachment
    wrap: list[WrapSpec] = Field(default_factory=list, description="wrap surfaces, applied in this order")
    F0_N: float = Field(gt=0)
    L0_m: float | None = Field(None, gt=0, description="pennestri2007: the law's reference length [m] (required); "
                               "thelen2003: derived, Lopt cos(pennation) + Lts (must not be given)")
    V0_m_s: float = Field(2.5, gt=0, description="pennestri2007: the law's reference velocity [m/s]; "
                          "thelen2003: derived, vmax Lopt")
    law: Literal["pennestri2007", "thelen2003"] = "pennestri2007"
    hill: HillSpec | None = Field(None, description="thelen2003 parameters (required with law: thelen2003)")
    group: str = Field("", description="free label, e.g. 'forearm' for TLAM weighting")
    pcsa_cm2: float | None = Field(None, gt=0, description="physiological cross-sectional area of the source "
                                   "[cm^2]; with F0 it gives the specific tension checked by `pilotsim check`")
    source: str = Field("", description="where F0, L0 and the points come from, and every correction")
    confidence: Literal["high", "medium", "low", "none", ""] = ""
    function: dict[str, Literal[-1, 1]] = Field(
        default_factory=dict, description="anatomical function: motor angle -> expected sign of the moment arm "
        "(+1: tension increases the angle) in the model's reference posture; checked by `pilotsim check`")

    @model_validator(mode="after")
    def _law_parameters(self):
        if self.law == "pennestri2007":
            if self.L0_m is None:
                raise ValueError(f"muscle {self.name}: L0_m is required with law pennestri2007")
            if self.hill is not None:
                raise ValueError(f"muscle {self.name}: 'hill' parameters need law: thelen2003")
        else:
            if self.hill is None:
                raise ValueError(f"muscle {self.name}: law thelen2003 needs 'hill: {{Lopt_m, Lts_m, ...}}'")
            if self.L0_m is not None:
                raise ValueError(f"muscle {self.name}: L0_m is derived for law thelen2003 "
                                 f"(Lopt cos(pennation) + Lts); remove it")
        return self


class MarkerSpec(Strict):
    name: str
    body: str
    point_m: Vec3 | str


class GripSpec(Strict):
    body: str
    point_m: Vec3 | str


class AnthroRef(Strict):
    sex: Literal["male", "female"] = "male"
    stature_m: float = Field(gt=0.5, lt=2.5)
    body_mass_kg: float = Field(gt=20, lt=250)
    source: str = ""


class ModelFile(Strict):
    name: str
    description: str = ""
    citation: str = ""
    notes: str = ""
    frame: str = "x forward, y left, z up; origin at the base attachment"
    side: Literal["left", "right"] = "left"
    reference_subject: AnthroRef | None = None
    bodies: list[BodySpec] = Field(default_factory=list)
    joints: list[JointSpec] = Field(default_factory=list)
    angles: list[AngleSpec] = Field(default_factory=list)
    muscles: list[MuscleSpec] = Field(default_factory=list)
    markers: list[MarkerSpec] = Field(default_factory=list)
    coordinates: list[CoordinateJointSpec] = Field(
        default_factory=list, description="OpenSim joints whose coordinates moving/conditional path points follow")
    grip: GripSpec | None = None
    grips: dict[str, GripSpec] = Field(default_factory=dict, description="named grips (e.g. left/right hands) "
                                       "for models with several inceptors; an inceptor picks one with 'hand:'")
    passive_joint_stiffness_n_m_rad: float = Field(
        0.0, ge=0, description="optional linear spring on every angle towards its comfort value")
    base_axes: list[Vec3] | None = Field(
        None, min_length=3, max_length=3, description="orientation of the base (columns: its axes in the model "
        "frame) that the angles of joints on 'base' are measured from; default: the model axes. Written by "
        "pilotsim for a limb on a turned thorax (stages.fullpilot.arm_case_on_thorax)")

    @field_validator("base_axes")
    @classmethod
    def _rotation(cls, v):
        if v is not None:
            F = np.asarray(v, float).T
            if np.abs(F.T @ F - np.eye(3)).max() > 1e-9 or np.linalg.det(F) < 0:
                raise ValueError("expected three orthonormal axes of a right-handed frame")
        return v

    @model_validator(mode="after")
    def _names(self):
        names = [b.name for b in self.bodies]
        if "base" in names or "inceptor" in names:
            raise ValueError("'base' (cockpit/seat) and 'inceptor' (the case's inceptor) are reserved body names")
        for label, items in (("bodies", names), ("joints", [j.name for j in self.joints]),
                             ("muscles", [m.name for m in self.muscles]), ("angles", [a.name for a in self.angles])):
            dup = {n for n in items if items.count(n) > 1}
            if dup:
                raise ValueError(f"duplicate {label} names: {sorted(dup)}")
        known = set(names) | {"base", "inceptor"}

        def chk(where, b):
            if b not in known:
                raise ValueError(f"{where}: unknown body '{b}' (bodies: {', '.join(sorted(known))})")
        for j in self.joints:
            chk(f"joint {j.name}.parent", j.parent)
            chk(f"joint {j.name}.child", j.child)
        for a in self.angles:
            chk(f"angle {a.name}.parent", a.parent)
            chk(f"angle {a.name}.child", a.child)
        cnames = []
        for cj in self.coordinates:
            chk(f"coordinates {cj.name}.parent", cj.parent)
            chk(f"coordinates {cj.name}.child", cj.child)
            cnames += [r.coordinate for r in cj.rotations if r.coordinate]
        for m in self.muscles:
            for att in [m.origin, *m.via, m.insertion]:
                chk(f"muscle {m.name}", att.body)
            for key, att in [("origin", m.origin), *((f"via[{k}]", v) for k, v in enumerate(m.via)),
                             ("insertion", m.insertion)]:
                if att.condition is not None and key in ("origin", "insertion"):
                    raise ValueError(f"muscle {m.name}.{key}.condition: only via points can be conditional")
                refs = ([(f"{key}.condition.coordinate", att.condition.coordinate)] if att.condition else []) + (
                    [(f"{key}.moving.{ax}.coordinate", getattr(att.moving, ax).coordinate) for ax in "xyz"
                     if getattr(att.moving, ax).coordinate] if att.moving else [])
                for where, c in refs:
                    if c not in cnames:
                        raise ValueError(f"muscle {m.name}.{where}: unknown coordinate '{c}' (coordinates: "
                                         f"{', '.join(cnames) or 'none defined'})")
            for w in m.wrap:
                chk(f"muscle {m.name}.wrap {w.name}", w.body)
        for mk in self.markers:
            chk(f"marker {mk.name}", mk.body)
        if self.grip:
            chk("grip", self.grip.body)
        for gname, g in self.grips.items():
            chk(f"grips.{gname}", g.body)
        return self
