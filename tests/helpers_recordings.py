"""Set-up shared by the recording tests (not a test module): synthetic C3D files written with
ezc3d, rigid rotations of an arm posture about the shoulder (exact postures of the free arm: every
joint constraint stays satisfied), the default case with a ``recording:`` block, and the marker
set of the default arm with two markers on the hand. The callers skip without ezc3d
(``pytest.importorskip("ezc3d")``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

ROOT = Path(__file__).resolve().parents[1]
#: the real shared trial (tests using it skip without it)
SHARED_TRIAL = ROOT.parent / "shared" / "reference" / "emg" / "pyomeca_markers_analogs.c3d"
#: two hand markers added to the default arm's model markers (case key ``recording.extra_markers``)
HAND = {"hand_grip": {"body": "hand", "point": "grip"},
        "hand_top": {"body": "hand", "point": "grip", "offset_m": [0.0, 0.0, 0.03]}}
#: recorded label -> model marker
MARKERS = {"ACRO": "acromion", "EPIC": "lateral_elbow", "STYLu": "medial_wrist", "STYLr": "lateral_wrist",
           "HAND1": "hand_grip", "HAND2": "hand_top"}


def write_c3d(path, X, names, rate, channels=None, analog_rate=2000.0):
    """A C3D with the markers ``X`` (T, n, 3) [m] (stored in mm) labelled ``names`` at ``rate``
    Hz and, if given, analog channels {label: signal} [V] at ``analog_rate``."""
    import ezc3d

    c = ezc3d.c3d()
    pts = np.ones((4, len(names), X.shape[0]))
    pts[:3] = np.transpose(X * 1000.0, (2, 1, 0))
    c["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(names)
    c.add_parameter("POINT", "UNITS", ["mm"])
    c["data"]["points"] = pts
    if channels:
        c["parameters"]["ANALOG"]["RATE"]["value"] = [analog_rate]
        c["parameters"]["ANALOG"]["LABELS"]["value"] = tuple(channels)
        c["parameters"]["ANALOG"]["UNITS"]["value"] = tuple("V" for _ in channels)
        c["data"]["analogs"] = np.array(list(channels.values()))[None, :, :]
    c.write(str(path))


def shoulder_centre(model) -> np.ndarray:
    """The position of the joint between the base and the arm (the glenohumeral centre)."""
    return next(j.position for j in model.joints if j.parent == "base")


def rotated_posture(s, o, q, R) -> np.ndarray:
    """Coordinates of posture ``q`` of the free-arm system ``s`` with the whole arm rotated by
    ``R`` about the point ``o``; each body's Euler parameters are kept in the hemisphere of its
    current ones (the same rotation, the nearer coordinates)."""
    from pilotsim.backend.exudyn_backend import quat_to_matrix

    q = q.copy()
    for b, idx in s.ltg.items():
        if b == "base":
            continue
        c, Rb = s.pose(q, b)
        e = Rotation.from_matrix(R @ Rb).as_quat()            # x, y, z, w
        e = np.array([e[3], e[0], e[1], e[2]])
        if e @ (s.ref[b][3:7] + q[idx[3:7]]) < 0:
            e = -e
        q[idx[:3]] = o + R @ (c - o) - s.ref[b][:3]
        q[idx[3:7]] = e - s.ref[b][3:7]
        assert np.allclose(quat_to_matrix(e), R @ Rb, atol=1e-12)
    return q


def case_raw(**recording) -> dict:
    """The default case (``cases/collective_left_p50.yaml``) as a dict with ``recording``."""
    raw = yaml.safe_load((ROOT / "cases" / "collective_left_p50.yaml").read_text())
    raw["recording"] = recording
    return raw
