"""OpenSim coordinates recovered from body motion, for moving and conditional path points (issue 15).

OpenSim's ``MovingPathPoint`` places a path point at x(q_x), y(q_y), z(q_z) in its frame (each a
function of one coordinate) and a ``ConditionalPathPoint`` is part of the path only while its
coordinate lies in a range. pilotsim's joints do not carry OpenSim's coordinates (a CustomJoint
with three rotations becomes a spherical joint, docs/osim_import.md), so the import writes, for
every joint whose coordinates such points use, the joint's rotation sequence
(``coordinates:`` of the model file) and the backend recovers the coordinates from the two
bodies' rotations:

    R_FM = F^T dR_p^T dR_c M,     R_FM = Rot(n_1, a_1 q_1 + b_1) Rot(n_2, ...) Rot(n_3, ...)

(F, M: the joint's parent and child frames in the seat frame at the reference posture; dR_b the
rotation of body b since the reference posture; n_k the OpenSim rotation axes, each after the
previous rotations, as OpenSim's CustomJoint and :meth:`OsimModel.joint_transform`). The angles
are solved by Newton's method on the rotation error (least squares when the sequence is
singular), warm-started at the last solution, and their derivatives follow exactly from the
joint's spatial angular velocity: dq = pinv(J) w_F, J = [a_k R_<k n_k].

Only rotations that are linear in their coordinate (LinearFunction, Constant) are represented;
the importer keeps points on other coordinates frozen at the pose and says so.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

#: Newton tolerance on the rotation error [rad] and iteration limit of the coordinate solve
SOLVE_TOL, SOLVE_ITERS = 1e-14, 50


def _rot(axis, angle) -> np.ndarray:
    return Rotation.from_rotvec(np.asarray(axis, float) * angle).as_matrix()


def _vee(S) -> np.ndarray:
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


@dataclass
class CoordinateJoint:
    """One OpenSim joint whose coordinates the path points follow (seat frame, reference posture).

    ``rotations``: (unit axis, coordinate name or None, a, b) per rotation, angle = a q + b;
    ``F``/``M``: columns = the joint's parent/child frame axes in the seat frame at the reference
    posture (improper when the limb is mirrored; R_FM stays a proper rotation); ``default``: the
    coordinates at the reference posture (the start of the first solve)."""

    name: str
    parent: str
    child: str
    F: np.ndarray
    M: np.ndarray
    rotations: list
    default: dict
    coords: list = field(default_factory=list)

    def __post_init__(self):
        self.coords = []
        for _, c, a, _ in self.rotations:
            if c is not None and a != 0.0 and c not in self.coords:
                self.coords.append(c)
        #: the coordinates at the reference posture and the period 2 pi / |a| of each (a joint's
        #: coordinate is fixed by its rotation modulo that period only)
        self._d0 = np.array([float(self.default.get(c, 0.0)) for c in self.coords])
        self._per = np.array([2 * np.pi / max(abs(a) for _, cc, a, _ in self.rotations if cc == c)
                              for c in self.coords])
        self._last = self._d0.copy()

    def rotation(self, theta) -> tuple[np.ndarray, np.ndarray]:
        """R_FM at coordinate values ``theta`` (order :attr:`coords`) and the spatial Jacobian
        J (3, ncoords): w_F = J dtheta."""
        val = dict(zip(self.coords, theta))
        R = np.eye(3)
        J = np.zeros((3, len(self.coords)))
        for n, c, a, b in self.rotations:
            q = val.get(c, 0.0) if c is not None else 0.0
            if c in val:
                J[:, self.coords.index(c)] += a * (R @ n)
            R = R @ _rot(n, a * q + b)
        return R, J

    def _newton(self, R_FM, th) -> np.ndarray:
        for _ in range(SOLVE_ITERS):
            R, J = self.rotation(th)
            err = Rotation.from_matrix(R_FM @ R.T).as_rotvec()
            step = np.linalg.pinv(J) @ err
            th = th + step
            if np.abs(err).max() < SOLVE_TOL or np.abs(step).max() < SOLVE_TOL:
                break
        # a rotation fixes each angle modulo 2 pi only: the coordinate within pi / |a| of its
        # reference value (a joint's range is narrower than a full turn)
        d0, per = self._d0, self._per
        return d0 + (th - d0 + per / 2) % per - per / 2

    def solve(self, R_FM) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates (order :attr:`coords`) with rotation ``R_FM`` and pinv(J) there (w_F -> dq).

        Newton from the last solution; a sequence of three rotations has a second solution (e.g.
        Y-X-Y: (p + pi, -e, r - pi)): if the result lies more than pi/2 from the reference values,
        the solve is repeated from them and the solution nearer the reference is kept."""
        th = self._newton(R_FM, self._last.copy())
        d0 = self._d0
        if len(th) and np.abs(th - d0).max() > np.pi / 2:
            th2 = self._newton(R_FM, d0.copy())
            R2, _ = self.rotation(th2)
            if (np.abs(th2 - d0).max() < np.abs(th - d0).max()
                    and np.abs(Rotation.from_matrix(R_FM @ R2.T).as_rotvec()).max() < 1e-9):
                th = th2
        R, J = self.rotation(th)
        self._last = th
        return th, np.linalg.pinv(J)

    def relative(self, dRp, dRc) -> np.ndarray:
        """R_FM from the rotations of parent and child since the reference posture (seat frame)."""
        return self.F.T @ dRp.T @ dRc @ self.M

    def omega(self, dRp, dRc, ddRp, ddRc) -> np.ndarray:
        """Spatial angular velocity w_F of the joint for rates ddRp / ddRc of dR_p / dR_c."""
        R = self.relative(dRp, dRc)
        dR = self.F.T @ (ddRp.T @ dRc + dRp.T @ ddRc) @ self.M
        return _vee(dR @ R.T)


def joint_spec_rotations(spec_rotations) -> list:
    """(unit axis, coordinate | None, a, b) tuples from the model file's ``rotations`` entries."""
    out = []
    for r in spec_rotations:
        n = np.asarray(r.axis, float)
        out.append((n / np.linalg.norm(n), r.coordinate or None, float(r.a), float(r.b)))
    return out

