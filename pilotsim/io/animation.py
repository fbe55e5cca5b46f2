"""The data of a pilot animation (:class:`AnimationData`, :class:`BodyShape`) and its HDF5 stage
form: plain data, below the stages (which produce it) and the viewer
(:mod:`pilotsim.viz.animation`, which renders it; conventions in its docstring).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pilotsim.errors import DataError

_KINDS = {"cylinder": 2, "box": 3, "sphere": 1}
_AXES = ("x", "y", "z")


@dataclass
class BodyShape:
    """Solid drawn for one body (see the module docstring for the size conventions)."""

    name: str
    kind: str
    size: tuple[float, ...]
    color: tuple[float, float, float] = (0.85, 0.82, 0.75)
    axis: str = "z"
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if self.kind not in _KINDS:
            raise ValueError(f"body {self.name!r}: kind must be one of {sorted(_KINDS)}, "
                             f"got {self.kind!r}")
        self.size = tuple(float(s) for s in self.size)
        if len(self.size) != _KINDS[self.kind] or min(self.size) <= 0:
            raise ValueError(f"body {self.name!r}: a {self.kind} needs {_KINDS[self.kind]} "
                             f"positive sizes in m, got {self.size}")
        if self.axis not in _AXES:
            raise ValueError(f"body {self.name!r}: axis must be 'x', 'y' or 'z', got {self.axis!r}")
        self.color = tuple(float(c) for c in self.color)
        self.offset_m = tuple(float(c) for c in self.offset_m)
        if len(self.color) != 3 or len(self.offset_m) != 3:
            raise ValueError(f"body {self.name!r}: color (r, g, b in 0..1) and offset_m (3 "
                             f"values in m) expected, got {self.color}, {self.offset_m}")


@dataclass
class AnimationData:
    """Everything an animation shows.

    Attributes
    ----------
    time_s : (T,) array, s
    bodies : list of BodyShape (nb)
    body_pos : (T, nb, 3) array, m -- body frame origins in the seat frame
    body_rot : (T, nb, 3, 3) array -- rotation matrices body -> seat frame
    muscle_names : list of str (nm)
    muscle_p0, muscle_p1 : (T, nm, 3) arrays, m -- origin and insertion points
    activation : (T, nm) array, 1 -- muscle activation 0..1
    title : str
    """

    time_s: np.ndarray
    bodies: list[BodyShape]
    body_pos: np.ndarray
    body_rot: np.ndarray
    muscle_names: list[str] = field(default_factory=list)
    muscle_p0: np.ndarray | None = None
    muscle_p1: np.ndarray | None = None
    activation: np.ndarray | None = None
    title: str = "pilotsim"

    def __post_init__(self):
        self.time_s = np.asarray(self.time_s, float).reshape(-1)
        T, nb, nm = len(self.time_s), len(self.bodies), len(self.muscle_names)
        if T < 1 or np.any(np.diff(self.time_s) <= 0):
            raise ValueError(f"AnimationData.time_s: expected >= 1 strictly increasing times, "
                             f"got {T} values")
        self.body_pos = np.asarray(self.body_pos, float)
        self.body_rot = np.asarray(self.body_rot, float)
        if self.muscle_p0 is None:
            self.muscle_p0 = np.zeros((T, nm, 3))
        if self.muscle_p1 is None:
            self.muscle_p1 = np.zeros((T, nm, 3))
        if self.activation is None:
            self.activation = np.zeros((T, nm))
        self.muscle_p0 = np.asarray(self.muscle_p0, float)
        self.muscle_p1 = np.asarray(self.muscle_p1, float)
        self.activation = np.asarray(self.activation, float)
        self.muscle_names = [str(m) for m in self.muscle_names]
        for name, arr, shape in (("body_pos", self.body_pos, (T, nb, 3)),
                                 ("body_rot", self.body_rot, (T, nb, 3, 3)),
                                 ("muscle_p0", self.muscle_p0, (T, nm, 3)),
                                 ("muscle_p1", self.muscle_p1, (T, nm, 3)),
                                 ("activation", self.activation, (T, nm))):
            if arr.shape != shape:
                raise ValueError(f"AnimationData.{name}: expected shape {shape} (T={T} times, "
                                 f"{nb} bodies, {nm} muscles), got {arr.shape}")
        names = [b.name for b in self.bodies]
        for kind, lst in (("body", names), ("muscle", self.muscle_names)):
            bad = [n for n in lst if not n or "/" in n] + sorted({n for n in lst if lst.count(n) > 1})
            if bad:
                raise ValueError(f"AnimationData: {kind} names must be unique, non-empty and "
                                 f"without '/', got {bad}")


# ----------------------------------------------------------------------------------------------
# HDF5 stage 'animation'
# ----------------------------------------------------------------------------------------------
def animation_to_stage(anim: AnimationData) -> dict:
    """:class:`AnimationData` -> data dict for ``write_stage(path, 'animation', ...)``."""
    from pilotsim.io.hdf5 import Dataset

    nb = len(anim.bodies)
    size = np.full((nb, 3), np.nan)
    for i, b in enumerate(anim.bodies):
        size[i, :len(b.size)] = b.size
    return {
        "_attrs": {"title": anim.title},
        "time_s": Dataset(anim.time_s, "s"),
        "body": [b.name for b in anim.bodies],
        "body_kind": [b.kind for b in anim.bodies],
        "body_axis": [b.axis for b in anim.bodies],
        "body_size_m": Dataset(size, "m", ("body", ""),
                               "cylinder (length, radius, NaN); box (lx, ly, lz); "
                               "sphere (radius, NaN, NaN)"),
        "body_offset_m": Dataset(np.array([b.offset_m for b in anim.bodies]).reshape(nb, 3), "m",
                                 ("body", ""), "shape centre in the body frame"),
        "body_color": Dataset(np.array([b.color for b in anim.bodies]).reshape(nb, 3), "1",
                              ("body", ""), "RGB in 0..1"),
        "body_pos": Dataset(anim.body_pos, "m", ("time_s", "body", ""),
                            "body frame origin in the seat frame"),
        "body_rot": Dataset(anim.body_rot, "1", ("time_s", "body", "", ""),
                            "rotation matrix body -> seat frame"),
        "muscle": list(anim.muscle_names),
        "muscle_p0": Dataset(anim.muscle_p0, "m", ("time_s", "muscle", ""), "origin point"),
        "muscle_p1": Dataset(anim.muscle_p1, "m", ("time_s", "muscle", ""), "insertion point"),
        "activation": Dataset(anim.activation, "1", ("time_s", "muscle"), "0..1"),
    }


def animation_from_stage(data: dict) -> AnimationData:
    """Inverse of :func:`animation_to_stage` (input: ``read_stage(path, 'animation')``)."""
    missing = [k for k in ("time_s", "body", "body_kind", "body_size_m", "body_pos", "body_rot")
               if k not in data]
    if missing:
        raise DataError(f"group 'animation': missing datasets {missing}")
    bodies = []
    n = len(data["body"])
    axes = data.get("body_axis", ["z"] * n)
    colors = np.asarray(data.get("body_color", np.full((n, 3), 0.8)))
    offsets = np.asarray(data.get("body_offset_m", np.zeros((n, 3))))
    size = np.asarray(data["body_size_m"])
    for i, name in enumerate(data["body"]):
        kind = data["body_kind"][i]
        bodies.append(BodyShape(name, kind, tuple(size[i, :_KINDS.get(kind, 3)]),
                                tuple(colors[i]), axes[i], tuple(offsets[i])))
    return AnimationData(
        time_s=data["time_s"], bodies=bodies, body_pos=data["body_pos"],
        body_rot=data["body_rot"], muscle_names=list(data.get("muscle", [])),
        muscle_p0=data.get("muscle_p0"), muscle_p1=data.get("muscle_p1"),
        activation=data.get("activation"),
        title=str(data.get("_attrs", {}).get("title", "pilotsim")))
