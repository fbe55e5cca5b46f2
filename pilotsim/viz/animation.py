"""Pilot animations as ONE self-contained HTML file (meshcat's three.js viewer, no server).

The animation is a pure function of :class:`AnimationData`: meshcat commands are built in
Python, ``lower()``-ed, packed with msgpack, base64-encoded and embedded, together with
meshcat's ``viewer/dist/main.min.js`` (which bundles three.js), in one HTML page. Opening the
file needs no server, no network and no Python.

Conventions
-----------
* Coordinates: the seat/cockpit frame of pilotsim (x forward, y left, z up), metres. The
  viewer's scene is z-up as well. For a well-framed view the whole ``pilot`` node (and the
  viewer's grid and axes) are shifted by minus the centre of the scene's bounding box; poses
  inside ``pilot`` stay in the seat frame.
* Scene paths (meshcat prefixes ``/meshcat``): ``/meshcat/pilot/bodies/<name>`` carries the
  animated body pose; its child ``shape`` the solid (static offset/orientation in the body
  frame); ``/meshcat/pilot/muscles/<name>`` a unit cylinder from origin to insertion (animated
  position, orientation and length) whose colour follows the activation 0..1 (blue -> red).
* :class:`BodyShape` sizes, in the body frame:

  - ``'cylinder'``: ``size = (length_m, radius_m)``, long axis along body axis ``axis``
    (``'x'``, ``'y'`` or ``'z'``, default ``'z'``), centred at ``offset_m``;
  - ``'box'``: ``size = (lx_m, ly_m, lz_m)`` along the body x, y, z axes, centred at ``offset_m``;
  - ``'sphere'``: ``size = (radius_m,)`` centred at ``offset_m``.

  Seat and inceptor are ordinary bodies of the list.
* Time: animation frame ``k`` shows the state at ``t0 + k * speed / fps`` (linear interpolation
  of positions and activations, nearest sample for rotations); ``speed < 1`` is slow motion,
  useful to see vibrations above a few Hz at 30 frames per second.
"""
from __future__ import annotations

import base64
import html
import json
import math
from pathlib import Path

import numpy as np

from pilotsim.io.animation import (  # noqa: F401 - the data types live below the stages
    AnimationData, BodyShape, animation_from_stage, animation_to_stage)

_LOW = np.array([0.15, 0.25, 0.95])   # activation 0: blue
_HIGH = np.array([0.95, 0.12, 0.10])  # activation 1: red


# ----------------------------------------------------------------------------------------------
# geometry helpers
# ----------------------------------------------------------------------------------------------
def frame_times(anim: AnimationData, fps: float = 30, speed: float = 1.0) -> np.ndarray:
    """Simulation times (s) shown by the animation frames 0..N-1."""
    if fps <= 0 or speed <= 0:
        raise ValueError(f"fps and speed must be > 0, got fps={fps}, speed={speed}")
    t0, t1 = float(anim.time_s[0]), float(anim.time_s[-1])
    n = int(math.floor((t1 - t0) * fps / speed + 1e-9)) + 1
    return t0 + np.arange(n) * speed / fps


def _interp(t_src, values, t_new):
    """Linear interpolation along axis 0."""
    if len(t_src) == 1:
        return np.repeat(values[:1], len(t_new), axis=0)
    i1 = np.clip(np.searchsorted(t_src, t_new, side="right"), 1, len(t_src) - 1)
    i0 = i1 - 1
    w = ((t_new - t_src[i0]) / (t_src[i1] - t_src[i0])).clip(0, 1)
    w = w.reshape((-1,) + (1,) * (values.ndim - 1))
    return values[i0] * (1 - w) + values[i1] * w


def _nearest(t_src, t_new):
    i = np.clip(np.searchsorted(t_src, t_new), 0, len(t_src) - 1)
    j = np.clip(i - 1, 0, len(t_src) - 1)
    return np.where(np.abs(t_src[j] - t_new) <= np.abs(t_src[i] - t_new), j, i)


def quat_xyzw(R: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4) as (x, y, z, w) (three.js)."""
    R = np.asarray(R, float)
    m = R.reshape(-1, 3, 3)
    q = np.empty((len(m), 4))
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    for k, r in enumerate(m):
        if tr[k] > 0:
            s = 2.0 * math.sqrt(tr[k] + 1.0)
            q[k] = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4]
        elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
            s = 2.0 * math.sqrt(max(1.0 + r[0, 0] - r[1, 1] - r[2, 2], 1e-300))
            q[k] = [s / 4, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s]
        elif r[1, 1] > r[2, 2]:
            s = 2.0 * math.sqrt(max(1.0 + r[1, 1] - r[0, 0] - r[2, 2], 1e-300))
            q[k] = [(r[0, 1] + r[1, 0]) / s, s / 4, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s]
        else:
            s = 2.0 * math.sqrt(max(1.0 + r[2, 2] - r[0, 0] - r[1, 1], 1e-300))
            q[k] = [(r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4, (r[1, 0] - r[0, 1]) / s]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    # keep consecutive quaternions in the same hemisphere (smooth interpolation in three.js)
    for k in range(1, len(q)):
        if np.dot(q[k], q[k - 1]) < 0:
            q[k] = -q[k]
    return q.reshape(R.shape[:-2] + (4,))


def _y_to(d: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) turning +y onto the unit vectors d (N, 3)."""
    out = np.empty((len(d), 3, 3))
    for k, ey in enumerate(d):
        helper = np.array([0.0, 0.0, 1.0]) if abs(ey[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        ex = np.cross(ey, helper)
        ex /= np.linalg.norm(ex)
        out[k] = np.column_stack([ex, ey, np.cross(ex, ey)])
    return out


def activation_rgb(a) -> np.ndarray:
    """Activation 0..1 -> RGB 0..1 (blue -> red, linear blend; values are clipped)."""
    a = np.clip(np.asarray(a, float), 0.0, 1.0)[..., None]
    return _LOW * (1 - a) + _HIGH * a


def _rgb_int(c) -> int:
    c = np.clip(np.round(np.asarray(c, float) * 255), 0, 255).astype(int)
    return int(c[0]) << 16 | int(c[1]) << 8 | int(c[2])


def _shape_transform(b: BodyShape) -> np.ndarray:
    T = np.eye(4)
    if b.kind == "cylinder":  # three.js cylinders are along +y
        if b.axis == "z":
            T[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
        elif b.axis == "x":
            T[:3, :3] = [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]
    T[:3, 3] = b.offset_m
    return T


def _scene_box(anim: AnimationData):
    pts = [anim.body_pos.reshape(-1, 3), anim.muscle_p0.reshape(-1, 3),
           anim.muscle_p1.reshape(-1, 3)]
    pts = np.concatenate([p for p in pts if len(p)])
    pad = max((max(b.size) for b in anim.bodies), default=0.0) / 2
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    return lo, hi


# ----------------------------------------------------------------------------------------------
# HTML
# ----------------------------------------------------------------------------------------------
class _Recorder:
    """Stands in for meshcat's ViewerWindow: records the lowered, msgpack-packed commands."""

    def __init__(self):
        import umsgpack

        self._pack = umsgpack.packb
        self.commands: list[bytes] = []

    def send(self, command):
        self.commands.append(self._pack(command.lower()))


def _viewer_js() -> str:
    import meshcat

    p = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return p.read_text(encoding="utf-8")


def write_animation_html(path, anim: AnimationData, fps: float = 30, *, speed: float = 1.0,
                         play: bool = True, repetitions: int = 1000,
                         camera_dir=(1.3, -1.6, 0.7), muscle_radius_m: float = 0.006) -> Path:
    """Write ``anim`` as one self-contained HTML file (meshcat viewer, no server).

    Parameters
    ----------
    path : path-like
        Output ``.html`` file.
    anim : AnimationData
    fps : float
        Animation frames per second of playback.
    speed : float
        Simulated seconds per second of playback (``< 1``: slow motion).
    play, repetitions :
        Start playing on load, number of loops.
    camera_dir : 3 floats
        Direction from the scene centre to the camera, seat frame (default front right, above).
    muscle_radius_m : float
        Radius of the muscle cylinders, m.

    Returns
    -------
    Path
        The file written. The page defines ``window.pilotsim = {ready, n_frames, fps, speed,
        bodies, muscles}`` once all commands have been applied (used by tests).
    """
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation, AnimationClip, AnimationTrack

    tf = frame_times(anim, fps, speed)
    n_frames = len(tf)
    frames = list(range(n_frames))
    rec = _Recorder()
    vis = meshcat.Visualizer(window=rec)
    lo, hi = _scene_box(anim)
    centre = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.05)
    shift = np.eye(4)
    shift[:3, 3] = -centre
    root = vis["pilot"]
    for node in (root, vis["/Grid"], vis["/Axes"]):
        node.set_transform(shift)
    d = np.asarray(camera_dir, float)
    d = d / np.linalg.norm(d) * radius * 1.5  # bounding sphere fills ~90 % of the 75 deg view
    vis["/Cameras/default/rotated/<object>"].set_property("position", [d[0], d[2], -d[1]])

    anim_obj = Animation(default_framerate=fps)

    def clip(path, tracks):
        anim_obj.clips[path] = AnimationClip(tracks={
            name: AnimationTrack(name, jstype, frames=list(frames), values=values)
            for name, jstype, values in tracks}, fps=fps)

    # bodies
    pos = _interp(anim.time_s, anim.body_pos, tf)
    rot = anim.body_rot[_nearest(anim.time_s, tf)]
    for j, b in enumerate(anim.bodies):
        node = root["bodies"][b.name]
        if b.kind == "cylinder":
            geom = mg.Cylinder(height=b.size[0], radius=b.size[1])
        elif b.kind == "box":
            geom = mg.Box(list(b.size))
        else:
            geom = mg.Sphere(b.size[0])
        node["shape"].set_object(geom, mg.MeshLambertMaterial(color=_rgb_int(b.color)))
        node["shape"].set_transform(_shape_transform(b))
        T = np.eye(4)
        T[:3, :3] = rot[0, j]
        T[:3, 3] = pos[0, j]
        node.set_transform(T)
        clip(node.path, [("position", "vector3", pos[:, j].tolist()),
                         ("quaternion", "quaternion", quat_xyzw(rot[:, j]).tolist())])
    # muscles
    p0 = _interp(anim.time_s, anim.muscle_p0, tf)
    p1 = _interp(anim.time_s, anim.muscle_p1, tf)
    act = _interp(anim.time_s, anim.activation, tf)
    for j, name in enumerate(anim.muscle_names):
        node = root["muscles"][name]
        vec = p1[:, j] - p0[:, j]
        length = np.maximum(np.linalg.norm(vec, axis=1), 1e-6)
        R = _y_to(vec / length[:, None])
        mid = 0.5 * (p0[:, j] + p1[:, j])
        rgb = activation_rgb(act[:, j])
        node.set_object(mg.Cylinder(height=1.0, radius=muscle_radius_m),
                        mg.MeshLambertMaterial(color=_rgb_int(rgb[0])))
        T = np.eye(4)
        T[:3, :3] = R[0]
        T[:3, 3] = mid[0]
        node.set_transform(T)
        node.set_property("scale", [1.0, float(length[0]), 1.0])
        scale = np.column_stack([np.ones(n_frames), length, np.ones(n_frames)])
        clip(node.path, [("position", "vector3", mid.tolist()),
                         ("quaternion", "quaternion", quat_xyzw(R).tolist()),
                         ("scale", "vector3", scale.tolist())])
        clip(node["<object>"].path, [("material.color", "color", rgb.tolist())])
    if n_frames > 1:
        vis.set_animation(anim_obj, play=play, repetitions=repetitions)

    info = {"ready": True, "n_frames": n_frames, "fps": fps, "speed": speed,
            "t_start_s": float(tf[0]), "t_end_s": float(tf[-1]),
            "bodies": [b.name for b in anim.bodies], "muscles": list(anim.muscle_names)}
    cmds = ",\n".join(json.dumps(base64.b64encode(c).decode("ascii")) for c in rec.commands)
    title = html.escape(anim.title)
    page = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{title}</title>
<style>body{{margin:0;}} #meshcat-pane{{width:100vw;height:100vh;overflow:hidden;}}
#pilotsim-legend{{position:absolute;left:10px;top:10px;font:13px sans-serif;color:#fff;
text-shadow:0 0 3px #000;pointer-events:none;}}
#pilotsim-legend .bar{{display:inline-block;width:120px;height:10px;vertical-align:middle;
background:linear-gradient(to right,rgb({','.join(str(int(255 * c)) for c in _LOW)}),
rgb({','.join(str(int(255 * c)) for c in _HIGH)}));}}</style></head>
<body><div id="meshcat-pane"></div>
<div id="pilotsim-legend"><b>{title}</b><br>muscle activation 0 <span class="bar"></span> 1<br>
t = {tf[0]:.3g}..{tf[-1]:.3g} s, playback speed {speed:g}x (controls: top right)</div>
<script>{_viewer_js()}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = [{cmds}];
  for (var i = 0; i < commands.length; i++) {{
    var s = atob(commands[i]), b = new Uint8Array(s.length);
    for (var k = 0; k < s.length; k++) b[k] = s.charCodeAt(k);
    viewer.handle_command_bytearray(b);
  }}
  if (viewer.gui) viewer.gui.open();
  window.pilotsim = {json.dumps(info)};
}})();
</script></body></html>
"""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(page, encoding="utf-8")
    return path


def demo_arm(n_steps: int = 201, duration_s: float = 2.0, freq_hz: float = 1.0) -> AnimationData:
    """Synthetic 4-body arm (seat, upper arm, forearm, stick) with 3 muscles, for tests/docs.

    Pure geometry for display: the dimensions are round illustrative numbers, not anthropometry.
    """
    t = np.linspace(0.0, duration_s, n_steps)
    shoulder = np.array([0.0, -0.2, 0.6])
    L1, L2 = 0.30, 0.28
    a1 = np.deg2rad(30 + 8 * np.sin(2 * np.pi * freq_hz * t))   # upper arm, forward from hanging
    a2 = np.deg2rad(80 + 12 * np.sin(2 * np.pi * freq_hz * t))  # forearm, forward from hanging

    def roty(b):
        c, s = np.cos(b), np.sin(b)
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])

    # segment frames: origin at the proximal joint, long axis +z towards the distal joint
    R1 = np.array([roty(np.pi - a) for a in a1])
    R2 = np.array([roty(np.pi - a) for a in a2])
    elbow = shoulder + np.einsum("tij,j->ti", R1, [0, 0, L1])
    wrist = elbow + np.einsum("tij,j->ti", R2, [0, 0, L2])
    T = len(t)
    seat_pos = np.tile([0.0, -0.2, 0.1], (T, 1))
    stick_pos = wrist - [0.0, 0.0, 0.3]
    body_pos = np.stack([seat_pos, np.tile(shoulder, (T, 1)), elbow, stick_pos], axis=1)
    eye = np.tile(np.eye(3), (T, 1, 1))
    body_rot = np.stack([eye, R1, R2, eye], axis=1)
    bodies = [
        BodyShape("seat", "box", (0.45, 0.45, 0.08), (0.3, 0.3, 0.3)),
        BodyShape("upper_arm", "cylinder", (L1, 0.04), (0.9, 0.85, 0.7), "z", (0, 0, L1 / 2)),
        BodyShape("forearm", "cylinder", (L2, 0.032), (0.9, 0.85, 0.7), "z", (0, 0, L2 / 2)),
        BodyShape("stick", "cylinder", (0.3, 0.012), (0.1, 0.1, 0.1), "z", (0, 0, 0.15)),
    ]
    up = shoulder + np.array([0.03, 0, 0.08])
    p0 = np.stack([np.tile(up, (T, 1)), np.tile(shoulder - [0.03, 0, -0.05], (T, 1)),
                   elbow + np.einsum("tij,j->ti", R1, [0.0, 0, -0.08])], axis=1)
    p1 = np.stack([elbow + np.einsum("tij,j->ti", R2, [0.02, 0, 0.05]),
                   elbow + np.einsum("tij,j->ti", R2, [-0.03, 0, -0.03]),
                   wrist], axis=1)
    a = np.stack([0.5 + 0.5 * np.sin(2 * np.pi * freq_hz * t),
                  0.5 - 0.5 * np.sin(2 * np.pi * freq_hz * t),
                  np.full(T, 0.2)], axis=1)
    return AnimationData(t, bodies, body_pos, body_rot, ["biceps", "triceps", "brachioradialis"],
                         p0, p1, a, title="pilotsim demo arm (synthetic)")


__all__ = ["BodyShape", "AnimationData", "write_animation_html", "animation_to_stage",
           "animation_from_stage", "frame_times", "activation_rgb", "quat_xyzw", "demo_arm"]
