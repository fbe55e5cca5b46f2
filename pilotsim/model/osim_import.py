"""Import an OpenSim 4 model file (``.osim``, XML) into a pilotsim model-file dict.

What is read: bodies (mass, mass_center, inertia), the joint tree with the parent/child
``PhysicalOffsetFrame``s, the coordinates (default values, ranges), ``CustomJoint`` spatial
transforms (``LinearFunction``, ``Constant``, ``MultiplierFunction``, ``SimmSpline``,
``PiecewiseLinearFunction``, ``NaturalCubicSpline``), ``PointConstraint``s, markers and muscles
(``max_isometric_force``, ``optimal_fiber_length``, ``tendon_slack_length``,
``pennation_angle_at_optimal``, ``max_contraction_velocity`` and the ``GeometryPath`` points).

The importer evaluates the model at ONE pose (default coordinate values, optionally overridden)
with its own forward kinematics and writes everything in pilotsim's single model frame at that
pose, where every body has the identity orientation (docs/model_format.md).

Axis map (OpenSim ground: x forward, y up, z right; pilotsim: x forward, y left, z up)::

    p_pilotsim = A @ (p_opensim - origin),   A = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]

A is a proper rotation (det +1): a right arm stays a right arm (``side: right``).

Joint mapping: ``PinJoint`` -> revolute (z of the joint frame), ``BallJoint`` -> spherical,
``WeldJoint`` -> weld, ``UniversalJoint`` -> universal, ``CustomJoint`` with constant
translations and 1/2/3 coordinate-driven rotations -> revolute/universal/spherical (0 -> weld),
``ScapulothoracicJoint`` -> a 6-D ``bushing`` at the scapula's contact point with the thoracic
ellipsoid (stiffness/damping are parameters of the import, NOT data of the .osim: the ellipsoid
constraint itself is not represented), ``PointConstraint`` -> spherical (closes a loop).
Everything else (coupled translations, other joint types, other constraints, coordinate
couplers) is welded at the pose or skipped, and listed in the report.

Muscles: ``PathPoint`` as is (via points, built by the Exudyn backend); ``ConditionalPathPoint``
and ``MovingPathPoint`` with their range / functions and coordinates (the model file's
``condition`` / ``moving`` and ``coordinates``; pilotsim.model.osim_coords recovers the
coordinates from the bodies' rotations), frozen at the pose only where the coordinate's joint
is not followed (reported) or with ``straight_lines``; ``WrapCylinder``,
``WrapSphere`` and ``WrapEllipsoid`` uses written as ``wrap`` entries (infinite cylinder, sphere,
ellipsoid; quadrant, range; pilotsim.model.wrapping); other wrap surfaces (tori, double
cylinders) ignored. All approximations are listed in the
report. Locked coordinates are held at their default value (their axis fixed; a joint whose
coordinates are all locked becomes a weld) and reported. ``straight_lines=True`` keeps only the
first and the last point and scales L0 by the line/path length ratio at the pose (x = l / L0 as
on the path). Muscle laws (issue 15): Thelen2003Muscle -> ``law: thelen2003`` with its own
F0, Lopt, Lts, pennation, vmax and curve constants (KshapeActive, KshapePassive, FmaxMuscleStrain,
FmaxTendonStrain, Af, Flen), tendon compliant unless ignore_tendon_compliance; Millard 2012 and
the other Hill classes -> thelen2003 with Thelen's default curves (reported: their own curve
shapes are not implemented); activation dynamics are not modelled (activations are inputs).
``law='pennestri2007'`` gives the old mapping: ``L0_m`` = optimal_fiber_length *
cos(pennation_at_optimal) + tendon_slack_length, ``V0_m_s`` = max_contraction_velocity *
optimal_fiber_length.
"""
from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from pilotsim.errors import ModelError

A = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""OpenSim ground axes (x fwd, y up, z right) -> pilotsim model axes (x fwd, y left, z up)."""

DEFAULT_ST_STIFFNESS = [2.0e4, 2.0e4, 2.0e4, 20.0, 20.0, 20.0]
DEFAULT_ST_DAMPING = [100.0, 100.0, 100.0, 1.0, 1.0, 1.0]
"""Placeholder scapulothoracic bushing [N/m]*3 + [N m/rad]*3 and [N s/m]*3 + [N m s/rad]*3.
UNVERIFIED: no source; order-of-magnitude values chosen so the scapula stays within millimetres of
the thorax under its own weight and muscle tone. Replace with a sourced value (e.g. Valentini et
al. 2016, not available here) before drawing conclusions that depend on them."""


#: OpenSim muscle properties read for pilotsim's thelen2003 law (Thelen2003Muscle names -> curves keys)
THELEN_CURVE_PROPS = {"KshapeActive": "gamma", "KshapePassive": "kPE", "FmaxMuscleStrain": "eps0M",
                      "FmaxTendonStrain": "eps0T", "Af": "Af", "Flen": "Flen"}
MUSCLE_PROPS = (*THELEN_CURVE_PROPS, "ignore_tendon_compliance", "fiber_damping", "ignore_activation_dynamics")
#: OpenSim muscle classes whose laws map to thelen2003 (Thelen2003Muscle exactly in form; the others
#: are Hill models with fibre, pennation and tendon whose curve shapes differ: Thelen 2003 default
#: curves are used for them and the report says so)
HILL_MUSCLES = {"Thelen2003Muscle", "Millard2012EquilibriumMuscle", "Millard2012AccelerationMuscle",
                "DeGrooteFregly2016Muscle", "Schutte1993Muscle_Deprecated", "Delp1990Muscle_Deprecated",
                "RigidTendonMuscle"}


def muscle_law_entry(mu, rep, *, law: str = "thelen2003", tendon: str = "auto") -> dict:
    """Model-file law keys of an imported muscle (``law``: 'thelen2003' keeps the Hill model with
    fibre, pennation and tendon; 'pennestri2007' the old whole-musculotendon mapping) and the report
    lines of what it approximates. ``tendon``: 'auto' follows the source (compliant unless
    ignore_tendon_compliance is true or the class has a rigid tendon), or 'rigid'/'compliant'."""
    if law == "pennestri2007" or mu.type not in HILL_MUSCLES:
        if law != "pennestri2007":
            rep.approximated.append(f"muscle {mu.name}: {mu.type} is not a Hill model pilotsim maps: "
                                    f"Pennestri 2007 law on the musculotendon length")
        else:
            rep.approximated.append(f"muscle {mu.name}: {mu.type} -> Pennestri 2007 law on the whole musculotendon "
                                    f"length (no fibre, pennation or tendon)")
        L0 = mu.Lopt * math.cos(mu.pennation) + mu.Lts
        return {"L0_m": round(L0, 6), "V0_m_s": round(mu.vmax * mu.Lopt, 6)}
    if not mu.pennation < math.radians(89.9):
        raise ModelError(f"muscle {mu.name}: pennation_angle_at_optimal {mu.pennation!r} rad: expected < pi/2")
    ign = mu.props.get("ignore_tendon_compliance", "false").lower() == "true"
    src_tendon = "rigid" if ign or mu.type == "RigidTendonMuscle" else "compliant"
    t = src_tendon if tendon == "auto" else tendon
    hill = {"Lopt_m": round(mu.Lopt, 6), "Lts_m": round(mu.Lts, 6),
            "pennation_deg": round(math.degrees(mu.pennation), 6), "vmax_Lopt_s": round(mu.vmax, 6), "tendon": t}
    curves = {}
    if mu.type == "Thelen2003Muscle":
        for k, key in THELEN_CURVE_PROPS.items():
            if k in mu.props:
                curves[key] = float(mu.props[k])
        rep.mapped.append(f"muscle {mu.name}: Thelen2003Muscle -> thelen2003 ({t} tendon"
                          f"{'' if t == src_tendon else f'; the source tendon is {src_tendon}'}), curves "
                          + (", ".join(f"{k} {v:g}" for k, v in curves.items()) or "defaults"))
    else:
        rep.approximated.append(f"muscle {mu.name}: {mu.type} -> thelen2003 with Thelen 2003 default curves "
                                f"({t} tendon): {mu.type}'s own curve shapes are not implemented")
    if "fiber_damping" in mu.props and float(mu.props["fiber_damping"]) != 0.0:
        rep.approximated.append(f"muscle {mu.name}: fiber_damping {float(mu.props['fiber_damping']):g} not modelled")
    if curves:
        hill["curves"] = curves
    return {"law": "thelen2003", "hill": hill}


# ------------------------------------------------------------------------------------------ util
def _vec(text, n=None) -> np.ndarray:
    vals = [float(x) for x in (text or "").split()]
    if n is not None and len(vals) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return np.array(vals)


def _rot_xyz(o) -> np.ndarray:
    """OpenSim orientation: body-fixed X-Y-Z angles."""
    return Rotation.from_euler("XYZ", np.asarray(o, float)).as_matrix()


def _axis_angle(axis, angle) -> np.ndarray:
    a = np.asarray(axis, float)
    n = np.linalg.norm(a)
    if n == 0 or angle == 0.0:
        return np.eye(3)
    return Rotation.from_rotvec(a / n * angle).as_matrix()


@dataclass
class Xf:
    """Rigid transform: p_parent = R @ p_child + p."""

    R: np.ndarray = field(default_factory=lambda: np.eye(3))
    p: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __mul__(self, o: "Xf") -> "Xf":
        return Xf(self.R @ o.R, self.R @ o.p + self.p)

    def inv(self) -> "Xf":
        return Xf(self.R.T, -self.R.T @ self.p)

    def apply(self, x) -> np.ndarray:
        return self.R @ np.asarray(x, float) + self.p


# ------------------------------------------------------------------------------------ functions
class Func:
    """An OpenSim Function element evaluated at a coordinate value."""

    def __init__(self, el: ET.Element | None):
        self.kind, self.el = "constant0", el
        self.approx = ""
        if el is None:
            return
        self.kind = el.tag
        if el.tag == "Constant":
            self.c = float(el.findtext("value"))
        elif el.tag == "LinearFunction":
            self.a, self.b = _vec(el.findtext("coefficients"), 2)
        elif el.tag == "MultiplierFunction":
            inner = el.find("function")
            inner = next(iter(inner)) if inner is not None and len(inner) else None
            self.inner = Func(inner)
            self.scale = float(el.findtext("scale") or 1.0)
            self.approx = self.inner.approx
        elif el.tag in ("SimmSpline", "NaturalCubicSpline", "PiecewiseLinearFunction", "GCVSpline"):
            self.x, self.y = _vec(el.findtext("x")), _vec(el.findtext("y"))
            self.spline = _spline_function(el.tag, self.x, self.y)
            if el.tag in ("NaturalCubicSpline", "GCVSpline") and len(self.x) > 2:
                self.approx = f"{el.tag} with {len(self.x)} knots evaluated as a natural cubic spline"
        elif el.tag == "PolynomialFunction":
            self.coef = _vec(el.findtext("coefficients"))
        else:
            raise ModelError(f"unsupported OpenSim function <{el.tag}>")

    @property
    def is_constant(self) -> bool:
        return self.kind in ("constant0", "Constant") or (self.kind == "MultiplierFunction" and self.inner.is_constant)

    def __call__(self, q: float) -> float:
        k = self.kind
        if k == "constant0":
            return 0.0
        if k == "Constant":
            return self.c
        if k == "LinearFunction":
            return self.a * q + self.b
        if k == "MultiplierFunction":
            return self.scale * self.inner(q)
        if k == "PolynomialFunction":
            return float(np.polyval(self.coef, q))
        return float(self.spline(q))

    def derivative(self, q: float) -> float:
        """d f / d q (analytic)."""
        k = self.kind
        if k in ("constant0", "Constant"):
            return 0.0
        if k == "LinearFunction":
            return float(self.a)
        if k == "MultiplierFunction":
            return self.scale * self.inner.derivative(q)
        if k == "PolynomialFunction":
            return float(np.polyval(np.polyder(self.coef), q)) if len(self.coef) > 1 else 0.0
        return float(self.spline.deriv(q))


def func_spec(f: Func) -> dict:
    """The model-file form of an OpenSim function (``kind`` = the OpenSim element; full precision)."""
    k = f.kind
    if k == "constant0":
        return {"kind": "Constant", "value": 0.0}
    if k == "Constant":
        return {"kind": k, "value": float(f.c)}
    if k == "LinearFunction":
        return {"kind": k, "coefficients": [float(f.a), float(f.b)]}
    if k == "MultiplierFunction":
        return {"kind": k, "scale": float(f.scale), "function": func_spec(f.inner)}
    if k == "PolynomialFunction":
        return {"kind": k, "coefficients": [float(c) for c in f.coef]}
    return {"kind": k, "x": [float(v) for v in f.x], "y": [float(v) for v in f.y]}


def func_from_spec(d: dict) -> Func:
    """:class:`Func` from :func:`func_spec`'s dict (ValueError/ModelError on bad knots or kinds)."""
    el = ET.Element(d["kind"])
    k = d["kind"]
    if k == "Constant":
        ET.SubElement(el, "value").text = repr(float(d["value"]))
    elif k in ("LinearFunction", "PolynomialFunction"):
        ET.SubElement(el, "coefficients").text = " ".join(repr(float(c)) for c in d["coefficients"])
    elif k == "MultiplierFunction":
        ET.SubElement(el, "scale").text = repr(float(d.get("scale", 1.0)))
        inner = ET.SubElement(el, "function")
        inner.append(func_from_spec(d["function"]).el)
    else:
        x, y = list(d.get("x") or []), list(d.get("y") or [])
        if len(x) != len(y) or len(x) < 2:
            raise ValueError(f"{k}: x and y must have the same length >= 2 (got {len(x)} and {len(y)})")
        ET.SubElement(el, "x").text = " ".join(repr(float(v)) for v in x)
        ET.SubElement(el, "y").text = " ".join(repr(float(v)) for v in y)
    return Func(el)


def _divided_difference(x, y) -> float:
    c = list(y)
    for k in range(1, len(x)):
        c = [(c[i + 1] - c[i]) / (x[i + k] - x[i]) for i in range(len(c) - 1)]
    return c[0]


class SimmSpline:
    """OpenSim's SimmSpline: the cubic interpolating spline of Forsythe, Malcolm & Moler (1977,
    Computer Methods for Mathematical Computations, routine SPLINE): the spline's third derivative
    on the first (last) interval equals that of the cubic through the first (last) four knots
    (zero with three knots, which gives the parabola through them); two knots: the line. Outside
    the knots it continues linearly with the end slope. Checked against OpenSim 4.6's
    ``SimmSpline.calcValue`` on 2-7 random knots, inside and 0.5 beyond the ends: equal to 4e-15
    (tests/test_osim_splines.py)."""

    def __init__(self, x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        if len(x) < 2 or np.any(np.diff(x) <= 0):
            raise ValueError(f"spline knots must be at least 2 and strictly increasing, got x = {list(x)}")
        self.x, self.y = x, y
        n = len(x)
        d = np.diff(x)
        self.d, self.D = d, np.diff(y) / d
        if n == 2:
            self.M = np.zeros(2)
            return
        A, b = np.zeros((n, n)), np.zeros(n)
        for i in range(1, n - 1):
            A[i, i - 1:i + 2] = d[i - 1], 2 * (d[i - 1] + d[i]), d[i]
            b[i] = 6 * (self.D[i] - self.D[i - 1])
        c0 = _divided_difference(x[:4], y[:4]) if n >= 4 else 0.0
        c1 = _divided_difference(x[-4:], y[-4:]) if n >= 4 else 0.0
        A[0, :2] = -1 / d[0], 1 / d[0]
        b[0] = 6 * c0
        A[-1, -2:] = -1 / d[-1], 1 / d[-1]
        b[-1] = 6 * c1
        self.M = np.linalg.solve(A, b)   # second derivatives at the knots

    def __call__(self, t: float) -> float:
        x, y, d, D, M = self.x, self.y, self.d, self.D, self.M
        if t < x[0]:
            return float(y[0] + (D[0] - d[0] * (2 * M[0] + M[1]) / 6) * (t - x[0]))
        if t > x[-1]:
            return float(y[-1] + (D[-1] + d[-1] * (M[-2] + 2 * M[-1]) / 6) * (t - x[-1]))
        i = min(int(np.searchsorted(x, t, side="right")) - 1, len(x) - 2)
        h = d[i]
        a, b = (x[i + 1] - t) / h, (t - x[i]) / h
        return float(a * y[i] + b * y[i + 1] + ((a ** 3 - a) * M[i] + (b ** 3 - b) * M[i + 1]) * h * h / 6)

    def deriv(self, t: float) -> float:
        """d/dt of :meth:`__call__` (the end slopes beyond the knots)."""
        x, d, D, M = self.x, self.d, self.D, self.M
        if t < x[0]:
            return float(D[0] - d[0] * (2 * M[0] + M[1]) / 6)
        if t > x[-1]:
            return float(D[-1] + d[-1] * (M[-2] + 2 * M[-1]) / 6)
        i = min(int(np.searchsorted(x, t, side="right")) - 1, len(x) - 2)
        h = d[i]
        a, b = (x[i + 1] - t) / h, (t - x[i]) / h
        return float(D[i] + ((1 - 3 * a * a) * M[i] + (3 * b * b - 1) * M[i + 1]) * h / 6)


class _PiecewiseLinear:
    """OpenSim's PiecewiseLinearFunction: linear between the knots, continued with the end
    segments' slopes outside them (OpenSim 4.6, tests/test_osim_splines.py). A class, not a
    closure, so that models holding it (moving path points) can be pickled."""

    def __init__(self, x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        if len(x) < 2 or np.any(np.diff(x) <= 0):
            raise ValueError(f"function knots must be at least 2 and strictly increasing, got x = {list(x)}")
        self.x, self.y = x, y

    def __call__(self, t):
        x, y = self.x, self.y
        if t < x[0]:
            return float(y[0] + (y[1] - y[0]) / (x[1] - x[0]) * (t - x[0]))
        if t > x[-1]:
            return float(y[-1] + (y[-1] - y[-2]) / (x[-1] - x[-2]) * (t - x[-1]))
        return float(np.interp(t, x, y))

    def deriv(self, t):
        """The slope of the segment t lies in (at a knot: the one to its right)."""
        x, y = self.x, self.y
        i = min(max(int(np.searchsorted(x, t, side="right")) - 1, 0), len(x) - 2)
        return float((y[i + 1] - y[i]) / (x[i + 1] - x[i]))


def _piecewise_linear(x, y):
    return _PiecewiseLinear(x, y)


class _NaturalCubic:
    """A natural cubic spline (NaturalCubicSpline / GCVSpline with > 2 knots, reported)."""

    def __init__(self, x, y):
        from scipy.interpolate import CubicSpline
        self.cs = CubicSpline(np.asarray(x, float), np.asarray(y, float), bc_type="natural")
        self.dcs = self.cs.derivative()

    def __call__(self, t):
        return float(self.cs(t))

    def deriv(self, t):
        return float(self.dcs(t))


def _spline_function(tag, x, y):
    """The evaluator of an OpenSim spline element (SimmSpline, PiecewiseLinearFunction exactly;
    NaturalCubicSpline / GCVSpline with > 2 knots as a natural cubic spline, reported)."""
    if tag == "SimmSpline":
        return SimmSpline(x, y)
    if tag == "PiecewiseLinearFunction" or len(x) <= 2:
        return _piecewise_linear(x, y)
    return _NaturalCubic(x, y)


# --------------------------------------------------------------------------------------- model
@dataclass
class Frame:
    name: str
    body: str            # the body (or 'ground') the frame is fixed to
    X: Xf                # frame in that body


@dataclass
class OsimJoint:
    name: str
    type: str
    parent: Frame
    child: Frame
    coords: list[str]
    axes: list[np.ndarray] = field(default_factory=list)          # CustomJoint: 6 axes
    funcs: list[Func] = field(default_factory=list)               # CustomJoint: 6 functions
    axis_coords: list[list[str]] = field(default_factory=list)    # coordinates driving each axis
    extra: dict = field(default_factory=dict)


@dataclass
class PathPt:
    name: str
    kind: str            # PathPoint | ConditionalPathPoint | MovingPathPoint
    frame: Frame
    location: np.ndarray | None = None
    funcs: list | None = None       # MovingPathPoint: (coord, Func) for x, y, z
    condition: tuple | None = None  # ConditionalPathPoint: (coord, lo, hi)


@dataclass
class OsimMuscle:
    name: str
    type: str
    F0: float
    Lopt: float
    Lts: float
    pennation: float
    vmax: float
    points: list[PathPt]
    wraps: list[str]
    wrap_ranges: list[tuple[int, int]] = field(default_factory=list)
    #: the muscle's own XML properties that pilotsim's laws use (curve constants, tendon flag)
    props: dict = field(default_factory=dict)


class OsimModel:
    """Parsed .osim file. ``coords`` holds the default coordinate values."""

    def __init__(self, path):
        self.path = Path(path)
        src = str(self.path)
        try:
            root = ET.parse(self.path).getroot()
        except FileNotFoundError:
            raise ModelError(f"{src}: file not found") from None
        except ET.ParseError as e:
            raise ModelError(f"{src}: not a valid XML file ({e})") from None
        m = root.find("Model")
        if root.tag != "OpenSimDocument" or m is None:
            raise ModelError(f"{src}: not an OpenSim model (expected <OpenSimDocument><Model>, got <{root.tag}>)")
        self.version = root.get("Version", "")
        if self.version and int(self.version) < 40000:
            raise ModelError(f"{src}: OpenSim file version {self.version}: only OpenSim 4 files (>= 40000) are "
                             f"read; open and save it in OpenSim 4 first")
        self.name = m.get("name", self.path.stem)
        self.credits = (m.findtext("credits") or "").strip()
        self.publications = (m.findtext("publications") or "").strip()
        self.notes: list[str] = []
        try:
            self._parse(m)
        except (ValueError, TypeError, AttributeError, KeyError) as e:
            raise ModelError(f"{src}: cannot read the model ({type(e).__name__}: {e})") from None

    # ---- parsing
    def _parse(self, m):
        self.bodies: dict[str, dict] = {}
        self.frames: dict[str, Frame] = {"ground": Frame("ground", "ground", Xf()),
                                         "/ground": Frame("ground", "ground", Xf())}
        for b in m.findall("BodySet/objects/Body"):
            name = b.get("name")
            inertia = _vec(b.findtext("inertia"))
            if len(inertia) == 3:
                inertia = np.concatenate([inertia, np.zeros(3)])
            self.bodies[name] = {"mass": float(b.findtext("mass")), "com": _vec(b.findtext("mass_center"), 3),
                                 "inertia": inertia}  # OpenSim order Ixx Iyy Izz Ixy Ixz Iyz, about the CoM
            self.frames[name] = self.frames[f"/bodyset/{name}"] = Frame(name, name, Xf())
        # offset frames attached to bodies (components) - resolved lazily
        self._pending = []
        for b in m.findall("BodySet/objects/Body"):
            for f in b.findall("components/PhysicalOffsetFrame"):
                self._pending.append((f"/bodyset/{b.get('name')}", f))
        for f in m.findall("Ground/components/PhysicalOffsetFrame"):
            self._pending.append(("/ground", f))
        for owner, f in self._pending:
            fr = self._offset_frame(f, owner)
            self.frames[f"{owner}/{f.get('name')}"] = fr

        #: wrap objects by name: kind (WrapCylinder, WrapEllipsoid, ...), body, X (wrap frame in the
        #: body: body-fixed X-Y-Z rotation, translation), radius, quadrant, dimensions, active
        self.wrap_objects: dict[str, dict] = {}
        owners = [(b.get("name"), b) for b in m.findall("BodySet/objects/Body")]
        if m.find("Ground") is not None:
            owners.append(("ground", m.find("Ground")))
        for bname_, b in owners:
            for w in b.findall("WrapObjectSet/objects/*"):
                self.wrap_objects[w.get("name")] = {
                    "kind": w.tag, "body": bname_,
                    "X": Xf(_rot_xyz(_vec(w.findtext("xyz_body_rotation") or "0 0 0", 3)),
                            _vec(w.findtext("translation") or "0 0 0", 3)),
                    "radius": float(w.findtext("radius") or 0.0), "quadrant": (w.findtext("quadrant") or "all").strip(),
                    "dimensions": _vec(w.findtext("dimensions") or ""),
                    "length": float(w.findtext("length") or 0.0),
                    "active": (w.findtext("active") or "true").strip() != "false"}

        self.coord_default: dict[str, float] = {}
        self.coord_range: dict[str, tuple[float, float]] = {}
        self.coord_locked: dict[str, bool] = {}
        self.joints: list[OsimJoint] = []
        for j in m.find("JointSet/objects") if m.find("JointSet/objects") is not None else []:
            local = {}
            for f in j.findall("frames/PhysicalOffsetFrame"):
                local[f.get("name")] = self._offset_frame(f, None)
            coords = []
            for c in j.findall("coordinates/Coordinate"):
                cn = c.get("name")
                coords.append(cn)
                self.coord_default[cn] = float(c.findtext("default_value") or 0.0)
                rng = _vec(c.findtext("range") or "-3.14159265 3.14159265")
                self.coord_range[cn] = (float(rng[0]), float(rng[1]))
                self.coord_locked[cn] = (c.findtext("locked") or "false").strip() == "true"

            def frame_of(sock):
                s = (j.findtext(sock) or "").strip()
                if s in local:
                    return local[s]
                return self._resolve(s)
            oj = OsimJoint(j.get("name"), j.tag, frame_of("socket_parent_frame"), frame_of("socket_child_frame"),
                           coords)
            if j.tag == "CustomJoint":
                for ta in j.findall("SpatialTransform/TransformAxis"):
                    oj.axes.append(_vec(ta.findtext("axis"), 3))
                    fel = ta.find("function")
                    if fel is None:
                        fel = next((c for c in ta if c.tag.endswith("Function") or c.tag in ("Constant", "SimmSpline")),
                                   None)
                    elif fel.tag == "function":  # OpenSim 3 style wrapper
                        fel = next(iter(fel), None)
                    oj.funcs.append(Func(fel))
                    oj.axis_coords.append((ta.findtext("coordinates") or "").split())
                if len(oj.axes) != 6:
                    raise ValueError(f"joint {oj.name}: SpatialTransform needs 6 TransformAxis, got {len(oj.axes)}")
            elif j.tag == "ScapulothoracicJoint":
                oj.extra = {"radii": _vec(j.findtext("thoracic_ellipsoid_radii_x_y_z"), 3),
                            "wing_origin": _vec(j.findtext("scapula_winging_axis_origin") or "0 0"),
                            "wing_direction": float(_vec(j.findtext("scapula_winging_axis_direction") or "0")[0])}
            self.joints.append(oj)

        self.constraints = []
        for c in (m.find("ConstraintSet/objects") or []):
            if c.tag == "PointConstraint":
                b1 = c.findtext("socket_body_1").strip().split("/")[-1]
                b2 = c.findtext("socket_body_2").strip().split("/")[-1]
                self.constraints.append({"name": c.get("name"), "type": "PointConstraint", "body1": b1, "body2": b2,
                                         "p1": _vec(c.findtext("location_body_1"), 3),
                                         "p2": _vec(c.findtext("location_body_2"), 3),
                                         "enforced": (c.findtext("isEnforced") or "true").strip() == "true"})
            else:
                self.constraints.append({"name": c.get("name"), "type": c.tag})

        self.markers = []
        for mk in m.findall("MarkerSet/objects/Marker"):
            self.markers.append((mk.get("name"), self._resolve(mk.findtext("socket_parent_frame").strip()),
                                 _vec(mk.findtext("location"), 3)))

        self.muscles: list[OsimMuscle] = []
        self.other_forces: list[str] = []
        for f in (m.find("ForceSet/objects") or []):
            gp = f.find("GeometryPath")
            if gp is None or f.find("max_isometric_force") is None:
                self.other_forces.append(f"{f.tag} {f.get('name')}")
                continue
            pts = []
            for p in gp.find("PathPointSet/objects"):
                sock = (p.findtext("socket_parent_frame") or "").strip()
                try:
                    fr = self._resolve(sock)
                except ValueError:
                    raise ValueError(f"muscle {f.get('name')}: path point {p.get('name')}: socket_parent_frame "
                                     f"'{sock}' is not a body or frame of the model (bodies: "
                                     f"{', '.join(self.bodies)})") from None
                pp = PathPt(p.get("name"), p.tag, fr)
                if p.tag == "MovingPathPoint":
                    pp.funcs = []
                    for ax in "xyz":
                        cs = (p.findtext(f"socket_{ax}_coordinate") or "").strip().split("/")[-1]
                        if cs and cs not in self.coord_locked:
                            raise ValueError(f"muscle {f.get('name')}: path point {p.get('name')}: "
                                             f"socket_{ax}_coordinate '{cs}' is not a coordinate of the model "
                                             f"(coordinates: {', '.join(self.coord_locked)})")
                        fel = p.find(f"{ax}_location")
                        fel = next(iter(fel), None) if fel is not None else None
                        pp.funcs.append((cs, Func(fel)))
                    if p.find("location") is not None:
                        pp.location = _vec(p.findtext("location"), 3)
                else:
                    pp.location = _vec(p.findtext("location"), 3)
                if p.tag == "ConditionalPathPoint":
                    cs = (p.findtext("socket_coordinate") or "").strip().split("/")[-1]
                    if cs not in self.coord_locked:
                        raise ValueError(f"muscle {f.get('name')}: path point {p.get('name')}: socket_coordinate "
                                         f"'{cs}' is not a coordinate of the model (coordinates: "
                                         f"{', '.join(self.coord_locked)})")
                    try:
                        rng = _vec(p.findtext("range"), 2)
                    except ValueError:
                        rng = np.array([np.nan, np.nan])
                    if not rng[0] <= rng[1]:
                        raise ValueError(f"muscle {f.get('name')}: path point {p.get('name')}: range "
                                         f"{(p.findtext('range') or '').strip()!r}: expected 'min max' with min <= max")
                    pp.condition = (cs, float(rng[0]), float(rng[1]))
                elif p.tag not in ("PathPoint", "MovingPathPoint"):
                    raise ValueError(f"muscle {f.get('name')}: unsupported path point <{p.tag}>")
                pts.append(pp)
            pws = gp.findall("PathWrapSet/objects/PathWrap")
            wraps = [w.findtext("wrap_object").strip() for w in pws]
            wrap_ranges = [tuple(int(x) for x in _vec(w.findtext("range") or "-1 -1", 2)) for w in pws]
            self.muscles.append(OsimMuscle(
                f.get("name"), f.tag, float(f.findtext("max_isometric_force")),
                float(f.findtext("optimal_fiber_length")), float(f.findtext("tendon_slack_length") or 0.0),
                float(f.findtext("pennation_angle_at_optimal") or 0.0),
                float(f.findtext("max_contraction_velocity") or 10.0), pts, wraps, wrap_ranges,
                {k: f.findtext(k).strip() for k in MUSCLE_PROPS if f.findtext(k) is not None}))

    def _offset_frame(self, f, owner) -> Frame:
        parent = (f.findtext("socket_parent") or "").strip()
        if parent in ("..", "") and owner is not None:
            parent = owner
        base = self._resolve(parent)
        X = Xf(_rot_xyz(_vec(f.findtext("orientation") or "0 0 0", 3)), _vec(f.findtext("translation") or "0 0 0", 3))
        return Frame(f.get("name"), base.body, base.X * X)

    def _resolve(self, path: str) -> Frame:
        path = path.strip()
        if path in self.frames:
            return self.frames[path]
        last = path.split("/")[-1]
        if last in self.frames:
            return self.frames[last]
        for k, fr in self.frames.items():
            if k.endswith("/" + last):
                return fr
        raise ValueError(f"unknown frame {path!r}")

    # ---- kinematics
    def coordinates(self, overrides: dict | None = None) -> dict[str, float]:
        q = dict(self.coord_default)
        for k, v in (overrides or {}).items():
            if k not in q:
                raise ModelError(f"{self.path}: unknown coordinate '{k}' (coordinates: {', '.join(q)})")
            q[k] = float(v)
        return q

    def joint_transform(self, j: OsimJoint, q: dict) -> tuple[Xf, list[np.ndarray]]:
        """X_FM of a joint at coordinates q, and the rotation axes in F (for the mapping)."""
        if j.type == "WeldJoint":
            return Xf(), []
        if j.type == "PinJoint":
            c = q[j.coords[0]]
            return Xf(_axis_angle([0, 0, 1], c)), [np.array([0.0, 0.0, 1.0])]
        if j.type == "BallJoint":
            R = _rot_xyz([q[c] for c in j.coords])
            return Xf(R), []
        if j.type == "UniversalJoint":
            R = _axis_angle([1, 0, 0], q[j.coords[0]]) @ _axis_angle([0, 1, 0], q[j.coords[1]])
            return Xf(R), [np.array([1.0, 0.0, 0.0]), _axis_angle([1, 0, 0], q[j.coords[0]]) @ [0.0, 1.0, 0.0]]
        if j.type == "CustomJoint":
            R = np.eye(3)
            axes_F = []
            for k in range(3):
                val = j.funcs[k](q[j.axis_coords[k][0]] if j.axis_coords[k] else 0.0)
                axes_F.append(R @ j.axes[k])
                R = R @ _axis_angle(j.axes[k], val)
            p = np.zeros(3)
            for k in range(3, 6):
                val = j.funcs[k](q[j.axis_coords[k][0]] if j.axis_coords[k] else 0.0)
                p = p + val * j.axes[k] / np.linalg.norm(j.axes[k])
            return Xf(R, p), axes_F
        if j.type == "ScapulothoracicJoint":
            return self._scapulothoracic(j, q), []
        if j.type == "FreeJoint":
            c = [q[n] for n in j.coords]
            return Xf(_rot_xyz(c[:3]), np.array(c[3:6])), []
        raise ModelError(f"{self.path}: joint {j.name}: type {j.type} is not supported by the importer")

    def _scapulothoracic(self, j: OsimJoint, q: dict) -> Xf:
        """OpenSim ScapulothoracicJoint (Seth et al. 2015): Simbody Ellipsoid mobilizer + winging pin.

        The ellipsoid frame is the joint's parent frame rotated by +pi/2 about its z axis, with the
        radii swapped to (ry, rx, rz); the mobilizer's body-fixed X-Y-Z angles are (abduction,
        elevation, upward rotation); its M frame origin is at radii * z_M (Simbody's formula: on the
        surface, with the normal along z_M only on a sphere); the intermediate body is M rotated by -pi/2 about z; winging rotates about the
        axis (-sin d, cos d, 0) through (x0, y0, 0) of that intermediate frame. This is the
        returned transform of the child (scapula) joint frame in the (unrotated) parent joint frame.
        """
        abd, elev, up, wing = (q[c] for c in j.coords[:4])
        rx, ry, rz = j.extra["radii"]
        radii = np.array([ry, rx, rz])
        X_PF = Xf(_axis_angle([0, 0, 1], math.pi / 2))
        R_FM = _rot_xyz([abd, elev, up])
        n = R_FM[:, 2]
        p = radii * n  # Simbody's Ellipsoid mobilizer (RBNodeEllipsoid::calcX_FM)
        X_FM = Xf(R_FM, p)
        X_B1M = Xf(_axis_angle([0, 0, 1], math.pi / 2))
        d = j.extra["wing_direction"]
        wo = j.extra["wing_origin"]
        axis = np.array([-math.sin(d), math.cos(d), 0.0])
        o = np.array([wo[0], wo[1] if len(wo) > 1 else 0.0, 0.0])
        X_wing = Xf(np.eye(3), o) * Xf(_axis_angle(axis, wing)) * Xf(np.eye(3), -o)
        return X_PF * X_FM * X_B1M.inv() * X_wing

    def forward_kinematics(self, q: dict) -> dict[str, Xf]:
        """Pose of every body in OpenSim ground at coordinates q (a tree walk from ground)."""
        poses = {"ground": Xf()}
        todo = list(self.joints)
        while todo:
            progress = False
            for j in list(todo):
                if j.parent.body in poses:
                    X_FM, _ = self.joint_transform(j, q)
                    poses[j.child.body] = poses[j.parent.body] * j.parent.X * X_FM * j.child.X.inv()
                    todo.remove(j)
                    progress = True
            if not progress:
                raise ModelError(f"{self.path}: joints {[j.name for j in todo]} are not connected to ground")
        return poses

    def frame_pose(self, poses, fr: Frame) -> Xf:
        return poses[fr.body] * fr.X

    def path_points(self, mus: OsimMuscle, q: dict, poses=None) -> list[tuple[PathPt, np.ndarray]]:
        """Active path points of a muscle in ground at coordinates q (wrapping ignored)."""
        poses = poses or self.forward_kinematics(q)
        out = []
        for p in mus.points:
            if p.condition is not None:
                c, lo, hi = p.condition
                if not lo <= q[c] <= hi:
                    continue
            out.append((p, self.frame_pose(poses, p.frame).apply(self.point_location(p, q))))
        return out

    @staticmethod
    def point_location(p: PathPt, q: dict) -> np.ndarray:
        """A path point's location in its frame at coordinates q (a MovingPathPoint's functions)."""
        return np.array([f(q[c]) if c else 0.0 for c, f in p.funcs]) if p.funcs is not None else p.location

    def path_length(self, mus: OsimMuscle, q: dict, poses=None, straight=False) -> float:
        pts = [x for _, x in self.path_points(mus, q, poses)]
        if straight:
            pts = [pts[0], pts[-1]]
        return float(sum(np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:])))

    def muscle(self, name: str) -> OsimMuscle:
        for m in self.muscles:
            if m.name == name:
                return m
        raise KeyError(name)


# ----------------------------------------------------------------------------------- conversion
@dataclass
class ImportReport:
    mapped: list[str] = field(default_factory=list)
    approximated: list[str] = field(default_factory=list)
    not_mapped: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        return ([f"mapped: {x}" for x in self.mapped] + [f"APPROXIMATED: {x}" for x in self.approximated]
                + [f"NOT MAPPED: {x}" for x in self.not_mapped])


def _r(v, nd=6):
    return [round(float(x), nd) + 0.0 for x in np.ravel(v)]


def _orthonormal_frame(a1, a2=None) -> np.ndarray:
    """Rows (e1, e2, e3) with e3 || a1 (and e1 in the plane of a2 if given)."""
    e3 = a1 / np.linalg.norm(a1)
    ref = a2 if a2 is not None else (np.array([1.0, 0, 0]) if abs(e3[0]) < 0.9 else np.array([0, 1.0, 0]))
    e1 = ref - (ref @ e3) * e3
    e1 /= np.linalg.norm(e1)
    return np.vstack([e1, np.cross(e3, e1), e3])


def to_model_dict(osim: OsimModel, *, coords: dict | None = None, straight_lines: bool = False,
                  base: str | None = None, origin: str | None = None, name: str | None = None,
                  st_stiffness=None, st_damping=None, free_locked: bool = False,
                  rescale_l0: bool = True, side: str | None = None,
                  grip: str | None = None, law: str = "thelen2003", tendon: str = "auto") -> tuple[dict, ImportReport]:
    """pilotsim model-file dict of ``osim`` at the pose ``coords`` (defaults + overrides).

    ``base``: body that becomes pilotsim's ``base`` (default: ground and every body welded to it);
    ``origin``: name of a joint whose centre is the model origin (default: the first joint whose
    parent is the base, i.e. the base attachment); ``free_locked``: treat locked coordinates as
    free (reported as FREED), e.g. to build a limb whose elbow the source model locks;
    ``rescale_l0``: with ``straight_lines``, scale L0 by the line/path length ratio at the pose
    (default; False keeps the source value and reports it, as tools/build_6body_limb.py did);
    ``side``: 'left'/'right' (default: detected, :func:`_side_of`); ``grip``: 'BODY:x,y,z' (a point
    in the body's OpenSim frame [m]) or 'BODY:MARKER' (a marker on that body), written as the
    model's ``grip``. A ``reference_subject`` is derived from the model's mass (:func:`_reference_subject`).
    ``law``/``tendon``: the muscle law mapping (:func:`muscle_law_entry`).
    """
    if law not in ("thelen2003", "pennestri2007") or tendon not in ("auto", "rigid", "compliant"):
        raise ModelError(f"import: law {law!r} / tendon {tendon!r}: expected thelen2003|pennestri2007 and "
                         f"auto|rigid|compliant")
    rep = ImportReport()
    if free_locked:
        locked_src = sorted(c for c, v in osim.coord_locked.items() if v)
        osim = _copy_unlocked(osim)
        for c in locked_src:
            rep.approximated.append(f"coordinate {c} is locked in the source: FREED (free_locked)")
    q = osim.coordinates(coords)
    poses = osim.forward_kinematics(q)

    # ---- base bodies
    base_bodies = {"ground"}
    if base is not None:
        if base not in osim.bodies:
            raise ModelError(f"{osim.path}: base body '{base}' not found (bodies: {', '.join(osim.bodies)})")
        base_bodies.add(base)
    changed = True
    while changed:
        changed = False
        for j in osim.joints:
            if j.type == "WeldJoint" and j.parent.body in base_bodies and j.child.body not in base_bodies:
                base_bodies.add(j.child.body)
                changed = True
    if base is not None:  # the base's own joint to ground is ignored: the base is fixed at the pose
        for j in osim.joints:
            if j.child.body == base and j.parent.body == "ground" and j.type != "WeldJoint":
                rep.approximated.append(f"joint {j.name} ({j.type}, ground -> {base}): the base is fixed at the pose")
    moving = [b for b in osim.bodies if b not in base_bodies]

    def bname(b):
        return "base" if b in base_bodies else b

    # ---- origin
    attach = [j for j in osim.joints if j.parent.body in base_bodies and j.child.body not in base_bodies]
    if origin is not None:
        oj = next((j for j in osim.joints if j.name == origin), None)
        if oj is None:
            raise ModelError(f"{osim.path}: origin joint '{origin}' not found "
                             f"(joints: {', '.join(j.name for j in osim.joints)})")
    else:
        oj = attach[0] if attach else None
    O = osim.frame_pose(poses, oj.child).p if oj is not None else np.zeros(3)

    def P(x):  # ground point -> pilotsim model frame
        return A @ (np.asarray(x, float) - O)

    def V(v):  # ground direction -> model frame
        return A @ np.asarray(v, float)

    # ---- bodies
    joint_centre = {}
    for j in osim.joints:
        joint_centre[j.name] = osim.frame_pose(poses, j.child).p
    bodies = []
    for b in moving:
        d = osim.bodies[b]
        X = poses[b]
        Ixx, Iyy, Izz, Ixy, Ixz, Iyz = d["inertia"]
        Ib = np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
        Im = A @ X.R @ Ib @ X.R.T @ A.T
        ev = np.linalg.eigvalsh(Im)
        if d["mass"] <= 0:
            rep.not_mapped.append(f"body {b}: mass {d['mass']} kg is not positive")
        if ev.min() <= 0.01 * ev.max():
            # not a physical inertia in the source: clip the eigenvalues (nearest positive-definite matrix)
            w, U = np.linalg.eigh(Im)
            w2 = np.maximum(w, 0.01 * w.max())
            Im = U @ np.diag(w2) @ U.T
            rep.approximated.append(f"body {b}: inertia of the source is not positive definite (eigenvalues "
                                    f"{', '.join(f'{x:.3g}' for x in w)} kg m2): eigenvalues clipped to >= 1 % of the "
                                    f"largest ({', '.join(f'{x:.3g}' for x in w2)})")
        prox = [P(joint_centre[j.name]) for j in osim.joints if j.child.body == b]
        dist = [P(joint_centre[j.name]) for j in osim.joints if j.parent.body == b]
        pts = {}
        if prox:
            pts["proximal"] = _r(prox[0])
        if dist:
            pts["distal"] = _r(dist[0])
        body = {"name": b, "mass_kg": round(d["mass"], 8), "com_m": _r(P(X.apply(d["com"]))),
                "inertia_kg_m2": _r([Im[0, 0], Im[1, 1], Im[2, 2], Im[1, 2], Im[0, 2], Im[0, 1]], 10),
                "points": pts}
        if prox and dist:
            body["shape"] = {"kind": "cylinder", "p0_m": _r(prox[0]), "p1_m": _r(dist[0]), "radius_m": 0.02}
        else:
            body["shape"] = {"kind": "sphere", "radius_m": 0.03}
        bodies.append(body)
    rep.mapped.append(f"{len(bodies)} bodies ({', '.join(moving)}); base = {', '.join(sorted(base_bodies))}")

    # ---- joints and angles
    joints, angles = [], []
    stK = list(st_stiffness or DEFAULT_ST_STIFFNESS)
    stD = list(st_damping or DEFAULT_ST_DAMPING)
    for j in osim.joints:
        if j.child.body in base_bodies:
            continue
        XF = osim.frame_pose(poses, j.parent)
        centre = _r(P(joint_centre[j.name]))
        jd = {"name": j.name, "parent": bname(j.parent.body), "child": j.child.body, "position_m": centre}
        free_rot, axes_F = [], []
        locked = [c for c in j.coords if osim.coord_locked.get(c, False)]
        for c in locked:
            rep.mapped.append(f"joint {j.name}: coordinate {c} is locked in the source: held at {q[c]:.6g} "
                              f"(its axis is fixed in the pilotsim joint)")
        if locked and j.type in ("PinJoint", "BallJoint", "UniversalJoint") and set(locked) == set(j.coords):
            jd.update(type="weld")
            rep.mapped.append(f"joint {j.name} ({j.type}, all coordinates locked) -> weld at the pose")
            joints.append(jd)
            continue
        if locked and j.type in ("BallJoint", "UniversalJoint"):
            rep.not_mapped.append(f"joint {j.name} ({j.type}): only some coordinates locked "
                                  f"({', '.join(locked)}): the pilotsim joint leaves them FREE")
        if j.type == "CustomJoint":
            _, axes_F = osim.joint_transform(j, q)
            free_rot = [k for k in range(3) if not j.funcs[k].is_constant and j.axis_coords[k]
                        and not osim.coord_locked.get(j.axis_coords[k][0], False)]
            free_tr = [k for k in range(3, 6) if not j.funcs[k].is_constant and j.axis_coords[k]
                       and not osim.coord_locked.get(j.axis_coords[k][0], False)]
            for k in range(6):
                if j.funcs[k].approx:
                    rep.approximated.append(f"joint {j.name}: {j.funcs[k].approx}")
            if free_tr:
                jd.update(type="weld")
                rep.not_mapped.append(f"joint {j.name}: coordinate-driven translations (axes {free_tr}): "
                                      f"WELDED at the pose")
            elif len(free_rot) == 0:
                jd.update(type="weld")
            elif len(free_rot) == 1:
                k = free_rot[0]
                ax = V(XF.R @ axes_F[k])
                jd.update(type="revolute", axis=_r(ax / np.linalg.norm(ax)))
                c = j.axis_coords[k][0]
                f = j.funcs[k]
                lo, hi = sorted(np.degrees([f(x) for x in osim.coord_range[c]]))
                angles.append({"name": c, "parent": bname(j.parent.body), "child": j.child.body, "sequence": "ZXY",
                               "index": 0, "frame": [_r(r) for r in _orthonormal_frame(ax)],
                               "range_deg": [round(lo, 3), round(hi, 3)], "offset_deg": round(math.degrees(f(q[c])), 4)})
                if not (f.kind == "LinearFunction" and f.a == 1.0 and f.b == 0.0):
                    rep.approximated.append(f"joint {j.name}: angle {c} is the rotation about the axis, not the "
                                            f"coordinate (its function is not the identity)")
            elif len(free_rot) == 2:
                k1, k2 = free_rot
                a1 = V(XF.R @ axes_F[k1])  # fixed in the parent
                a2 = V(XF.R @ axes_F[k2])  # fixed in the child (body-fixed sequence)
                a1n, a2n = a1 / np.linalg.norm(a1), a2 / np.linalg.norm(a2)
                dot = float(a1n @ a2n)
                if abs(dot) > 1e-6:
                    a2n = a2n - dot * a1n
                    a2n /= np.linalg.norm(a2n)
                    rep.approximated.append(f"joint {j.name}: universal axes not perpendicular (cos {dot:.2e}), "
                                            f"axis2 orthogonalised")
                jd.update(type="universal", axis1=_r(a1n), axis2=_r(a2n))
                fr = np.vstack([a1n, a2n, np.cross(a1n, a2n)])
                for idx, k in enumerate((k1, k2)):
                    c = j.axis_coords[k][0]
                    lo, hi = np.degrees(osim.coord_range[c])
                    angles.append({"name": c, "parent": bname(j.parent.body), "child": j.child.body,
                                   "sequence": "XYZ", "index": idx, "frame": [_r(r) for r in fr],
                                   "range_deg": [round(lo, 3), round(hi, 3)], "offset_deg": round(math.degrees(q[c]), 4)})
                rep.approximated.append(f"joint {j.name}: angles {', '.join(j.axis_coords[k][0] for k in free_rot)} "
                                        f"are Cardan angles from the reference posture plus the default values "
                                        f"(exact only near the pose)")
            else:
                jd.update(type="spherical")
                fr = _orthonormal_frame(V(XF.R @ axes_F[free_rot[0]]), V(XF.R @ axes_F[free_rot[1]]))
                for idx, k in enumerate(free_rot):
                    c = j.axis_coords[k][0]
                    lo, hi = np.degrees(osim.coord_range[c])
                    angles.append({"name": c, "parent": bname(j.parent.body), "child": j.child.body,
                                   "sequence": "ZXY", "index": idx, "frame": [_r(r) for r in fr],
                                   "range_deg": [round(lo, 3), round(hi, 3)], "offset_deg": round(math.degrees(q[c]), 4)})
                rep.approximated.append(f"joint {j.name}: 3 rotations -> spherical; its angles are Cardan ZXY about "
                                        f"(axis1, axis2 x axis1, axis2) from the reference posture plus the default "
                                        f"values, NOT the OpenSim coordinates away from the pose")
            rep.mapped.append(f"joint {j.name} (CustomJoint, {len(free_rot)} rotations) -> {jd['type']}")
        elif j.type == "PinJoint":
            ax = V(XF.R @ np.array([0.0, 0.0, 1.0]))
            jd.update(type="revolute", axis=_r(ax))
            c = j.coords[0]
            lo, hi = np.degrees(osim.coord_range[c])
            angles.append({"name": c, "parent": bname(j.parent.body), "child": j.child.body, "sequence": "ZXY",
                           "index": 0, "frame": [_r(r) for r in _orthonormal_frame(ax)],
                           "range_deg": [round(lo, 3), round(hi, 3)], "offset_deg": round(math.degrees(q[c]), 4)})
            rep.mapped.append(f"joint {j.name} (PinJoint) -> revolute")
        elif j.type == "BallJoint":
            jd.update(type="spherical")
            rep.mapped.append(f"joint {j.name} (BallJoint) -> spherical (no angles written)")
        elif j.type == "WeldJoint":
            jd.update(type="weld")
            rep.mapped.append(f"joint {j.name} (WeldJoint) -> weld")
        elif j.type == "UniversalJoint":
            _, ax = osim.joint_transform(j, q)
            jd.update(type="universal", axis1=_r(V(XF.R @ ax[0])), axis2=_r(V(XF.R @ ax[1])))
            rep.mapped.append(f"joint {j.name} (UniversalJoint) -> universal (no angles written)")
        elif j.type == "ScapulothoracicJoint":
            jd.update(type="bushing", stiffness=stK, damping=stD)
            rep.approximated.append(
                f"joint {j.name} (ScapulothoracicJoint, ellipsoid radii {_r(j.extra['radii'], 4)} m) -> 6-D bushing "
                f"at the scapula's contact point on the ellipsoid, stiffness {stK}, damping {stD}: PLACEHOLDER "
                f"parameters (UNVERIFIED), the ellipsoid constraint is not represented")
        elif j.type == "FreeJoint":
            rep.mapped.append(f"joint {j.name} (FreeJoint) -> no joint (free body)")
            continue
        else:
            jd.update(type="weld")
            rep.not_mapped.append(f"joint {j.name} ({j.type}): WELDED at the pose")
        joints.append(jd)

    for c in osim.constraints:
        if c["type"] == "PointConstraint" and c["enforced"]:
            p1 = poses[c["body1"]].apply(c["p1"])
            p2 = poses[c["body2"]].apply(c["p2"])
            gap = float(np.linalg.norm(p1 - p2))
            joints.append({"name": c["name"], "type": "spherical", "parent": bname(c["body1"]),
                           "child": bname(c["body2"]), "position_m": _r(P(0.5 * (p1 + p2)))})
            rep.mapped.append(f"constraint {c['name']} (PointConstraint {c['body1']}-{c['body2']}) -> spherical "
                              f"(gap at the pose {gap * 1000:.2f} mm, joint at the midpoint)")
            # the joint's 3 rotations have no coordinate in the source; the inverse dynamics needs an
            # angle for each (as the shipped 6-body limb's ac_rot_x/y/z): Cardan XYZ about the model
            # axes from the pose, weight 0 (no ergonomy term, only the flat regularisation)
            for k, ax in enumerate("xyz"):
                angles.append({"name": f"{c['name']}_rot_{ax}", "parent": bname(c["body1"]),
                               "child": bname(c["body2"]), "sequence": "XYZ", "index": k,
                               "range_deg": [-90.0, 90.0], "weight": 0.0, "comfort_deg": 0.0})
            rep.approximated.append(f"constraint {c['name']}: angles {c['name']}_rot_x/y/z added (Cardan XYZ "
                                    f"about the model axes from the pose, weight 0; not OpenSim coordinates)")
        else:
            rep.not_mapped.append(f"constraint {c['name']} ({c['type']}): ignored")

    # ---- muscles
    muscles = []
    coord_joints: dict[str, dict] = {}   # joint name -> model-file ``coordinates`` entry
    for mu in osim.muscles:
        tracked: dict[int, dict] = {}    # id(path point) -> its 'moving' / 'condition' entries
        if not straight_lines:           # moving and conditional points follow their coordinates (issue 15)
            pts = []
            for k, p in enumerate(mu.points):
                Xp = osim.frame_pose(poses, p.frame)
                x = Xp.apply(osim.point_location(p, q))
                extra = {}
                if p.condition is not None:
                    c, lo, hi = p.condition
                    why = _coordinate_joint(osim, c, q, poses, bname, coord_joints)
                    if why is None and 0 < k < len(mu.points) - 1:
                        extra["condition"] = {"coordinate": c, "range": [lo, hi]}
                        rep.mapped.append(f"muscle {mu.name}: conditional point {p.name} on the path while {c} "
                                          f"is in [{lo:.6g}, {hi:.6g}]")
                    else:
                        active = lo <= q[c] <= hi
                        rep.approximated.append(
                            f"muscle {mu.name}: conditional point {p.name} {'kept (active)' if active else 'dropped (inactive)'} "
                            f"at the pose ({why or 'an origin or insertion cannot be conditional in pilotsim'})")
                        if not active:
                            continue
                if p.funcs is not None:
                    cs = sorted({c for c, _ in p.funcs if c})
                    whys = [w for w in (_coordinate_joint(osim, c, q, poses, bname, coord_joints)
                                        for c in cs) if w]
                    if not whys:
                        A_p = A @ Xp.R
                        extra["moving"] = {"origin_m": [float(v) for v in P(Xp.p)],
                                           "axes": [[float(v) for v in row] for row in A_p.T]}
                        for ax, (c, f) in zip("xyz", p.funcs):
                            extra["moving"][ax] = {"coordinate": c, "function": func_spec(f)}
                        rep.mapped.append(f"muscle {mu.name}: moving point {p.name} follows {', '.join(cs)}")
                    else:
                        rep.approximated.append(f"muscle {mu.name}: moving path point {p.name} frozen at the pose "
                                                f"({'; '.join(whys)})")
                if extra:
                    tracked[id(p)] = extra
                pts.append((p, x))
        else:
            pts = osim.path_points(mu, q, poses)
            for p in mu.points:
                if p.kind == "ConditionalPathPoint":
                    active = any(pp is p for pp, _ in pts)
                    rep.approximated.append(f"muscle {mu.name}: conditional point {p.name} "
                                            f"{'kept (active)' if active else 'dropped (inactive)'} at the pose")
            if "MovingPathPoint" in {p.kind for p, _ in pts}:
                rep.approximated.append(f"muscle {mu.name}: moving path point(s) frozen at the pose")
        wrap_specs, ignored = _wrap_specs(osim, mu, poses, rep, P, V, bname)
        if ignored:
            rep.approximated.append(f"muscle {mu.name}: wrap objects {', '.join(ignored)} ignored (the path is "
                                    f"shorter than OpenSim's where they would wrap; L0 kept)")
        if wrap_specs and not straight_lines:
            surfs = ", ".join(f"{w['name']} ({w['kind']})" for w in wrap_specs)
            rep.mapped.append(f"muscle {mu.name}: wrap surfaces {surfs} "
                              f"(cylinders of the source's length; spheres and ellipsoids by "
                              f"the shortest (geodesic) path, not OpenSim's planar ellipsoid method)")
        if len(pts) < 2:
            rep.not_mapped.append(f"muscle {mu.name}: fewer than 2 active path points")
            continue

        def att(p, x):
            return {"body": bname(p.frame.body), "point_m": _r(P(x)), **tracked.get(id(p), {})}
        md = {"name": mu.name, "origin": att(*pts[0]), "insertion": att(*pts[-1])}
        if len(pts) > 2:
            if straight_lines:
                Lp = osim.path_length(mu, q, poses)
                Ls = float(np.linalg.norm(pts[-1][1] - pts[0][1]))
                rep.approximated.append(f"muscle {mu.name}: {len(pts) - 2} via point(s) dropped (straight line "
                                        f"{Ls:.4f} m vs path {Lp:.4f} m at the pose)")
            else:
                md["via"] = [att(p, x) for p, x in pts[1:-1]]
        L0 = mu.Lopt * math.cos(mu.pennation) + mu.Lts
        if len(pts) > 2 and straight_lines and not rescale_l0:
            rep.approximated.append(f"muscle {mu.name}: L0 of the path kept on the shorter line (x = l / L0 "
                                    f"{Ls / Lp:.4f} of the path's at the pose)")
        elif len(pts) > 2 and straight_lines:
            # the line is shorter than the path: keep x = l / L0 of the pose (same operating range)
            L0 *= Ls / Lp
            rep.approximated.append(f"muscle {mu.name}: L0 rescaled by the line/path length ratio {Ls / Lp:.4f} "
                                    f"(x = l / L0 as on the path at the pose)")
        if wrap_specs and not straight_lines:
            md["wrap"] = wrap_specs
        elif wrap_specs:
            rep.approximated.append(f"muscle {mu.name}: wrap surfaces dropped with --straight-lines")
        try:
            entry = muscle_law_entry(mu, rep, law=law, tendon=tendon)
        except ModelError as e:
            raise ModelError(f"{osim.path}: {e}") from None
        if "hill" in entry and len(pts) > 2 and straight_lines and rescale_l0:
            # the same operating range on the shorter line: scale both lengths as L0
            entry["hill"]["Lopt_m"] = round(mu.Lopt * Ls / Lp, 6)
            entry["hill"]["Lts_m"] = round(mu.Lts * Ls / Lp, 6)
        elif "L0_m" in entry:
            entry["L0_m"] = round(L0, 6)
        md.update(F0_N=round(mu.F0, 4), **entry, group=_group(mu, pts))
        _check_muscle(osim, md)
        muscles.append(md)
    if law == "thelen2003" and any("hill" in m for m in muscles):
        rep.approximated.append(
            "Hill muscles: no activation dynamics (pilotsim's activations are inputs; OpenSim integrates them "
            "with its activation/deactivation time constants); a compliant tendon is an equilibrium solved at "
            "each evaluation without a fibre-length state (OpenSim integrates the fibre length), its fibre "
            "velocity the static series-stiffness share of the path velocity; Thelen's force-velocity curve "
            "without OpenSim's linear extrapolation (fv_linear_extrap_threshold) and without the activation "
            "scaling of vmax; passive fibre force 0 below Lopt")
    rep.mapped.append(f"{len(muscles)} muscles ({'straight lines' if straight_lines else 'with via points'}); "
                      + ("Hill muscles as thelen2003 (fibre, pennation, tendon; no activation dynamics: "
                         "activations are inputs)" if law == "thelen2003" else
                         "L0 = Lopt cos(pennation) + tendon slack, V0 = vmax * Lopt"))
    for f in osim.other_forces:
        rep.not_mapped.append(f"force {f}")

    markers = [{"name": n, "body": bname(fr.body), "point_m": _r(P(osim.frame_pose(poses, fr).apply(loc)))}
               for n, fr, loc in osim.markers]

    cite = osim.credits + (f" Publications: {osim.publications}" if osim.publications else "")
    pose_txt = ", ".join(f"{k} {v:.4g}" for k, v in q.items())
    model = {
        "name": name or osim.name,
        "description": f"Imported from {osim.path.name} (OpenSim model '{osim.name}') by pilotsim.model.osim_import.",
        "citation": cite,
        "notes": (f"Reference posture = the OpenSim coordinates [rad or m]: {pose_txt}. Axis map: pilotsim = A "
                  f"(OpenSim - origin), A = [[1,0,0],[0,0,-1],[0,1,0]]; origin = centre of joint "
                  f"{oj.name if oj else 'ground'}. Import report: " + " | ".join(rep.lines())),
        "side": _side_of(osim, moving, poses, O, side, rep),
        "bodies": bodies, "joints": joints, "angles": angles, "muscles": muscles, "markers": markers,
    }
    # the joints of the coordinates the written points follow ("": a moving axis's function of 0)
    atts = [e for m in muscles for e in [m["origin"], *m.get("via", []), m["insertion"]]]
    used = ({e["condition"]["coordinate"] for e in atts if "condition" in e}
            | {e["moving"][ax]["coordinate"] for e in atts if "moving" in e for ax in "xyz"}) - {""}
    cj = [d for d in coord_joints.values() if any(r["coordinate"] in used for r in d["rotations"])]
    if cj:
        model["coordinates"] = cj
    ref = _reference_subject(osim, moving, joint_centre, rep)
    if ref is not None:
        model["reference_subject"] = ref
    if grip is not None:
        model["grip"] = _grip_spec(osim, grip, poses, P, bname, rep)
    return _plain(model), rep


#: model-file muscle keys -> the OpenSim element they come from (for error messages)
_OSIM_KEY = {"F0_N": "max_isometric_force", "L0_m": "optimal_fiber_length/tendon_slack_length",
             "V0_m_s": "max_contraction_velocity", "Lopt_m": "optimal_fiber_length", "Lts_m": "tendon_slack_length",
             "pennation_deg": "pennation_angle_at_optimal", "vmax_Lopt_s": "max_contraction_velocity",
             **{v: k for k, v in THELEN_CURVE_PROPS.items()}}


def _check_muscle(osim: OsimModel, md: dict) -> None:
    """The imported muscle against the model-file schema's limits (pilotsim.model.spec.MuscleSpec),
    so that a law parameter out of range stops the import with one line naming the file, the
    muscle and the OpenSim element, and no model file is written that cannot be loaded."""
    from pydantic import ValidationError

    from pilotsim.model.spec import MuscleSpec
    try:
        MuscleSpec.model_validate(md)
    except ValidationError as e:
        err = e.errors()[0]
        loc = [str(x) for x in err["loc"]]
        key = next((_OSIM_KEY[x] for x in reversed(loc) if x in _OSIM_KEY), None)
        where = ".".join(loc)
        what = f"{key} ({where} = {err.get('input')!r})" if key else where
        raise ModelError(f"{osim.path}: muscle {md['name']}: {what}: {err['msg']}") from None


def _coordinate_joint(osim: OsimModel, c: str, q: dict, poses, bname, out: dict) -> str | None:
    """Add the ``coordinates`` entry of the joint of coordinate ``c`` to ``out`` (by joint name);
    return None if pilotsim can follow ``c``, else why not (the point is then frozen at the pose).
    Followed: PinJoint and CustomJoint rotations linear in their coordinates (constant
    translations), between two bodies that are not both the base."""
    j = next((jj for jj in osim.joints if c in jj.coords), None)
    if j is None:
        return f"coordinate {c} not found in the joints"
    if bname(j.parent.body) == "base" and bname(j.child.body) == "base":
        return f"coordinate {c} moves no pilotsim body (joint {j.name} within the base)"
    if j.name in out:
        return None
    rots = []
    if j.type == "PinJoint":
        rots.append({"axis": [0.0, 0.0, 1.0], "coordinate": j.coords[0], "a": 1.0, "b": 0.0})
    elif j.type == "CustomJoint":
        for k in range(6):
            f = j.funcs[k]
            sc, g = (f.scale, f.inner) if f.kind == "MultiplierFunction" else (1.0, f)
            cc = j.axis_coords[k][0] if j.axis_coords[k] else None
            if k >= 3:
                if not f.is_constant and cc is not None:
                    return f"joint {j.name} has coordinate-driven translations"
                continue
            axis = [float(v) for v in j.axes[k] / np.linalg.norm(j.axes[k])]
            if g.kind == "LinearFunction" and cc is not None:
                rots.append({"axis": axis, "coordinate": cc, "a": float(sc * g.a), "b": float(sc * g.b)})
            elif g.kind in ("Constant", "constant0"):
                rots.append({"axis": axis, "coordinate": "", "a": 0.0,
                             "b": float(sc * (g.c if g.kind == "Constant" else 0.0))})
            else:
                return f"joint {j.name}: rotation {k + 1} is a {g.kind} of its coordinate (only linear ones are followed)"
    else:
        return f"coordinate {c} belongs to a {j.type} (only PinJoint and CustomJoint rotations are followed)"
    F = A @ osim.frame_pose(poses, j.parent).R
    M = A @ osim.frame_pose(poses, j.child).R
    out[j.name] = {"name": j.name, "parent": bname(j.parent.body), "child": bname(j.child.body),
                   "parent_frame": [[float(v) for v in row] for row in F.T],
                   "child_frame": [[float(v) for v in row] for row in M.T], "rotations": rots,
                   "default": {r["coordinate"]: float(q[r["coordinate"]]) for r in rots if r["coordinate"]}}
    return None


_R_NAME = re.compile(r"(^r_|_r$|_r_|^right|right$)", re.I)
_L_NAME = re.compile(r"(^l_|_l$|_l_|^left|left$)", re.I)


def _side_of(osim: OsimModel, moving, poses, origin, side, rep: ImportReport) -> str:
    """The limb's side: ``side`` if given; else from the moving bodies' names (``r_``/``_r`` vs
    ``l_``/``_l``), else from the lateral (OpenSim +z = right) position of the moving bodies'
    mass centres relative to the model origin (the base attachment); reported."""
    if side is not None:
        if side not in ("left", "right"):
            raise ModelError(f"{osim.path}: side {side!r}: expected 'left' or 'right'")
        rep.mapped.append(f"side: {side} (given)")
        return side
    nr = sum(bool(_R_NAME.search(b)) for b in moving)
    nl = sum(bool(_L_NAME.search(b)) for b in moving)
    if nr != nl:
        out = "right" if nr > nl else "left"
        rep.mapped.append(f"side: {out} (detected from the body names: {nr} right, {nl} left)")
        return out
    ground = [poses[b].apply(osim.bodies[b]["com"]) for b in moving]
    ref = poses["ground"].p if origin is None else origin
    lateral = float(np.mean([g[2] - ref[2] for g in ground])) if ground else 0.0
    out = "right" if lateral >= 0.0 else "left"
    rep.mapped.append(f"side: {out} (detected from the lateral position of the bodies' mass centres, "
                      f"{lateral * 1000:+.1f} mm along OpenSim +z = right; give --side if wrong)")
    return out


#: de Leva 1996 segments (pilotsim/data/anthropometry/deleva1996_table4.csv) matched by body name
_DELEVA_OF = (("humer", ("upper_arm",)), ("upper", ("upper_arm",)), ("ulna_radius_hand", ("forearm", "hand")),
              ("forearm", ("forearm",)), ("ulna", ("forearm",)), ("radius", ("forearm",)), ("hand", ("hand",)))


def _reference_subject(osim: OsimModel, moving, joint_centre, rep: ImportReport) -> dict | None:
    """A reference subject for the anthropometric scaling of the imported limb (male table):
    body mass = the mass of the moving bodies / the sum of de Leva's (1996, Table 4) mass fractions
    of the segments they represent (matched by body name, :data:`_DELEVA_OF`); stature = de Leva's
    reference stature * upper-arm length (shoulder to elbow joint centre) / de Leva's mean
    upper-arm length, or de Leva's reference stature without an identifiable humerus. None (and a
    report line) when no body matches a segment."""
    from pilotsim.anthropometry.segments import reference_stature_m
    from pilotsim.anthropometry.tables import load_table

    rows = {r["segment"]: r for r in load_table("deleva1996") if r["sex"] == "male"}
    segs, mass = set(), 0.0
    for b in moving:
        match = next((sg for key, sg in _DELEVA_OF if key in b.lower()), None)
        if match is None:
            continue
        segs.update(match)
        mass += osim.bodies[b]["mass"]
    if not segs or mass <= 0:
        rep.not_mapped.append("reference_subject: no body matches a de Leva 1996 limb segment (humerus, ulna, "
                              "radius, hand): none written, the case cannot scale the model to a pilot")
        return None
    frac = sum(rows[sg]["mass_frac"] for sg in segs)
    body_mass = mass / frac
    stature = reference_stature_m(sex="male")
    how = "de Leva's reference stature (no humerus with two joints found)"
    hum = next((b for b in moving if "humer" in b.lower() or "upper" in b.lower()), None)
    if hum is not None:
        prox = [joint_centre[j.name] for j in osim.joints if j.child.body == hum]
        dist = [joint_centre[j.name] for j in osim.joints if j.parent.body == hum]
        if prox and dist:
            lh = float(np.linalg.norm(dist[0] - prox[0]))
            stature = stature * lh / rows["upper_arm"]["mean_length_m"]
            how = (f"upper-arm length {lh * 1000:.1f} mm / de Leva mean {rows['upper_arm']['mean_length_m'] * 1000:.1f} mm "
                   f"x reference stature")
    if not (20.0 < body_mass < 250.0 and 0.5 < stature < 2.5):
        rep.not_mapped.append(f"reference_subject: derived body mass {body_mass:.1f} kg / stature {stature:.3f} m "
                              f"out of range: none written")
        return None
    src = (f"derived by pilotsim import-osim: body mass = {mass:.3f} kg of {', '.join(sorted(segs))} / de Leva 1996 "
           f"Table 4 male mass fractions ({frac:.4f}); stature = {how}")
    rep.mapped.append(f"reference_subject: male, {stature:.3f} m, {body_mass:.1f} kg ({src})")
    return {"sex": "male", "stature_m": round(stature, 4), "body_mass_kg": round(body_mass, 2), "source": src}


def _grip_spec(osim: OsimModel, grip: str, poses, P, bname, rep: ImportReport) -> dict:
    """'BODY:x,y,z' (point in the body's OpenSim frame [m]) or 'BODY:MARKER' -> the model's grip."""
    body, sep, what = grip.partition(":")
    body = body.strip()
    if not sep or body not in osim.bodies:
        raise ModelError(f"--grip {grip!r}: expected BODY:x,y,z or BODY:MARKER with BODY one of "
                         f"{', '.join(osim.bodies)}")
    try:
        loc = np.array([float(v) for v in what.split(",")])
        if len(loc) != 3:
            raise ValueError
        where = f"point {list(loc)} m of {body}"
    except ValueError:
        mk = next(((n, fr, lc) for n, fr, lc in osim.markers if n == what.strip()), None)
        if mk is None or mk[1].body != body:
            raise ModelError(f"--grip {grip!r}: {what!r} is neither x,y,z nor a marker on {body} (markers: "
                             f"{', '.join(n for n, fr, _ in osim.markers if fr.body == body) or 'none'})") from None
        loc = mk[1].X.apply(mk[2])
        where = f"marker {mk[0]} of {body}"
    x = poses[body].apply(loc)
    rep.mapped.append(f"grip: {where}")
    return {"body": bname(body), "point_m": _r(P(x))}


WRAP_KINDS = {"WrapCylinder": "cylinder", "WrapSphere": "sphere", "WrapEllipsoid": "ellipsoid"}
"""OpenSim wrap objects the backend evaluates (pilotsim.model.wrapping); others (WrapTorus,
WrapDoubleCylinderObst, ...) are reported and ignored, or refused with ``strict_wrap``."""


def _wrap_specs(osim: OsimModel, mu: OsimMuscle, poses, rep: ImportReport, P, V, bname):
    """(model-file wrap entries, ignored wrap descriptions) of one muscle at the pose."""
    wrap_specs, ignored = [], []
    for wname, wr in zip(mu.wraps, mu.wrap_ranges or [(-1, -1)] * len(mu.wraps)):
        wo = osim.wrap_objects.get(wname)
        if wo is None or not wo["active"]:
            ignored.append(f"{wname} ({'not found' if wo is None else 'inactive'})")
            continue
        kind = WRAP_KINDS.get(wo["kind"])
        if kind is None:
            ignored.append(f"{wname} ({wo['kind']}: not supported by the backend)")
            continue
        quad = wo["quadrant"].strip().lower()
        quad = "all" if quad in ("all", "") else (quad if quad[0] in "+-" else "+" + quad)
        allowed = ("all", "+x", "-x", "+y", "-y") + (("+z", "-z") if kind != "cylinder" else ())
        if quad not in allowed:
            rep.approximated.append(f"muscle {mu.name}: wrap {wname}: quadrant {wo['quadrant']!r} taken as 'all'")
            quad = "all"
        Xw = osim.frame_pose(poses, Frame(wname, wo["body"], Xf())) * wo["X"]
        spec = {"name": wname, "body": bname(wo["body"]), "kind": kind, "center_m": _r(P(Xw.p)),
                "axis": _r(V(Xw.R[:, 2])), "x_axis": _r(V(Xw.R[:, 0]))}
        if kind == "ellipsoid":
            dims = wo["dimensions"]
            if len(dims) != 3 or np.any(dims <= 0):
                raise ModelError(f"{osim.path}: muscle {mu.name}: wrap {wname}: <dimensions> must be 3 positive "
                                 f"radii, got {list(dims)}")
            spec["radii_m"] = _r(dims, 8)
        else:
            if wo["radius"] <= 0:
                raise ModelError(f"{osim.path}: muscle {mu.name}: wrap {wname}: <radius> must be positive, "
                                 f"got {wo['radius']}")
            spec["radius_m"] = round(wo["radius"], 8)
            if kind == "cylinder" and wo["length"] > 0:
                spec["length_m"] = round(wo["length"], 8)
        spec["quadrant"] = quad
        if wr[0] >= 1:
            spec["range"] = [int(wr[0]), int(wr[1])]
        wrap_specs.append(spec)
    return wrap_specs, ignored


def _copy_unlocked(osim: OsimModel) -> OsimModel:
    import copy
    o = copy.copy(osim)
    o.coord_locked = {c: False for c in osim.coord_locked}
    return o


def _plain(x):
    """numpy scalars -> Python floats (for YAML)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


def _group(mu: OsimMuscle, pts) -> str:
    bodies = {p.frame.body for p, _ in pts}
    return "+".join(sorted(bodies))


def import_osim(path, **kw) -> tuple[dict, ImportReport]:
    """Read ``path`` and convert it (keywords of :func:`to_model_dict`)."""
    return to_model_dict(OsimModel(path), **kw)
