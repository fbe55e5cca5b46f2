"""Passive joint moments of a limb: every muscle at zero activation, no gravity (docs/validation.md,
"Passive shoulder moments").

pilotsim side: the case's limb posed at the given motor angles (:func:`pilotsim.stages.pose.pose`:
the other angles at their reference values), each muscle's isometric force at a = 0 from its own
law (Pennestri: F0 f3(l/L0)) times its moment arm -dl/dtheta.

OpenSim side (optional: the ``opensim`` wheel): the Seth et al. 2019 thoracoscapular shoulder model
(Front Neurorobot 13:90; Holzbaur/MoBL humerus frame), its shoulder girdle (clavicle, scapula) held
at the model's default coordinates, the humerus placed relative to the THORAX by the same
flexion-abduction-rotation sequence the pilotsim arm uses: R = Rz(flexion) Rx(-abduction)
Ry(rotation) in the OpenSim thorax frame (x anterior, y superior, z right), from the neutral
posture in which the humerus frame is aligned with the thorax frame (arm hanging, right arm). The
model's three glenohumeral coordinates (plane_elv, shoulder_elv, axial_rot) are solved for R by
least squares within their ranges (a posture outside them is a SolveError). Muscles at minimum activation, fibres equilibrated
(``Model.equilibrateMuscles``); the passive force is ``getPassiveFiberForceAlongTendon``; the
moment about an angle is -dl/dtheta (central difference of the path lengths between two re-solved
postures) times that force, so both models' moments are about the same thorax-fixed angles.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: OpenSim coordinate names of the Seth 2019 glenohumeral joint
SETH_GH = ("plane_elv", "shoulder_elv", "axial_rot")
#: the pilotsim angles the thorax-fixed sequence and the OpenSim elbow coordinate stand for
ANGLES = ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion")


@dataclass
class PassiveMoments:
    """Passive moments at one posture."""
    angle_names: list[str]
    muscle_names: list[str]
    force: np.ndarray       # (nm,) N, passive musculotendon force
    x: np.ndarray           # (nm,) l/L0 (pilotsim) or normalised fibre length (OpenSim)
    arms: np.ndarray        # (nm, na) m, -dl/dtheta
    per_muscle: np.ndarray  # (nm, na) N m, arms * force

    @property
    def total(self) -> np.ndarray:
        return self.per_muscle.sum(0)

    def about(self, angle: str) -> float:
        return float(self.total[self.angle_names.index(angle)])

    def top(self, angle: str, n: int = 4) -> list[tuple[str, float, float]]:
        """The n muscles with the largest |moment| about ``angle``: (name, moment N m, x)."""
        k = self.angle_names.index(angle)
        idx = np.argsort(-np.abs(self.per_muscle[:, k]))[:n]
        return [(self.muscle_names[i], float(self.per_muscle[i, k]), float(self.x[i])) for i in idx]


def pilotsim_passive(case, coords_deg: dict[str, float]) -> PassiveMoments:
    """Passive moments of the case's limb at ``coords_deg`` {angle: deg} (others at reference)."""
    from pilotsim.model.muscle_law import evaluate, law_of
    from pilotsim.stages.pose import pose

    r = pose(case, coords_deg)
    mus = r.model.muscles
    F = np.array([float(evaluate(law_of(m), li, 0.0, 0.0, derivatives=False)) * m.F0
                  for m, li in zip(mus, r.lengths)])
    x = r.lengths / np.array([m.L0 for m in mus])
    return PassiveMoments(list(r.angle_names), list(r.muscle_names), F, x, r.moment_arms,
                          r.moment_arms * F[:, None])


def _rot(axis: str, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def thorax_humerus_target(flexion: float, abduction: float, rotation: float) -> np.ndarray:
    """Humerus rotation in the OpenSim thorax frame [rad in]: flexion about z, then abduction
    about the rotated x (negative: the right arm's distal end goes to +z), then internal rotation
    about the humerus long axis y."""
    return _rot("z", flexion) @ _rot("x", -abduction) @ _rot("y", rotation)


class SethShoulder:
    """The Seth 2019 thoracoscapular model posed by thorax-humerus angles (see module docstring)."""

    def __init__(self, path):
        from pilotsim.opensim_lib import import_opensim
        osim = import_opensim()

        self.osim = osim
        self.model = osim.Model(str(path))
        self.state = self.model.initSystem()
        cs = self.model.getCoordinateSet()
        for n in ("ground_thorax_rot_x", "ground_thorax_rot_y", "ground_thorax_rot_z"):
            cs.get(n).setValue(self.state, 0.0, False)
        for n in ("elbow_flexion", "pro_sup"):
            cs.get(n).setLocked(self.state, False)
        self.coords = [cs.get(n) for n in SETH_GH]
        self.thorax = self.model.getBodySet().get("thorax")
        self.humerus = self.model.getBodySet().get("humerus")
        ms = self.model.getMuscles()
        self.muscles = [ms.get(i) for i in range(ms.getSize())]
        self.muscle_names = [m.getName() for m in self.muscles]
        self._last = np.array([0.0, 0.1, 0.0])

    def _R(self, body) -> np.ndarray:
        r = body.getTransformInGround(self.state).R()
        return np.array([[r.get(i, j) for j in range(3)] for i in range(3)])

    def _set(self, v):
        for c, x in zip(self.coords, v):
            c.setValue(self.state, float(x), False)
        self.model.realizePosition(self.state)

    def set_elbow(self, elbow_flexion_rad: float):
        self.model.getCoordinateSet().get("elbow_flexion").setValue(self.state, float(elbow_flexion_rad), False)

    def place(self, flexion: float, abduction: float, rotation: float) -> float:
        """Solve the glenohumeral coordinates for the target; returns the residual (Frobenius)."""
        from scipy.optimize import least_squares

        target = thorax_humerus_target(flexion, abduction, rotation)

        def res(v):
            self._set(v)
            return (self._R(self.thorax).T @ self._R(self.humerus) - target).ravel()

        lo = np.array([c.getRangeMin() for c in self.coords])
        hi = np.array([c.getRangeMax() for c in self.coords])
        best = None
        # within the model's coordinate ranges: the YZY sequence has a second branch (negative
        # shoulder_elv) with the same rotation, but Seth's latissimus path points move with
        # shoulder_elv, so only the in-range branch is the model's posture
        for start in (self._last, np.array([0.0, 0.5, 0.0]), np.array([1.5, 1.0, 0.0]), np.array([-1.0, 1.0, 0.5]),
                      np.array([1.0, 1.5, -1.0]), np.array([0.5, 0.2, 1.0])):
            sol = least_squares(res, np.clip(start, lo + 1e-9, hi - 1e-9), bounds=(lo, hi),
                                xtol=1e-14, ftol=1e-14, gtol=1e-14)
            if best is None or sol.cost < best.cost:
                best = sol
            if best.cost < 1e-16:
                break
        self._set(best.x)
        self._last = best.x
        return float(np.sqrt(2 * best.cost))

    def lengths(self) -> np.ndarray:
        return np.array([m.getLength(self.state) for m in self.muscles])

    def passive(self, flexion_deg: float, abduction_deg: float = 0.0, rotation_deg: float = 0.0,
                elbow_deg: float = 90.0, h_deg: float = 0.5) -> PassiveMoments:
        """Passive moments about the thorax-fixed shoulder angles and the elbow (names: :data:`ANGLES`)."""
        a = np.radians([flexion_deg, abduction_deg, rotation_deg])
        h = np.radians(h_deg)
        el = np.radians(elbow_deg)
        self.set_elbow(el)
        arms = np.zeros((len(self.muscles), 4))
        for k in range(3):
            d = np.zeros(3)
            d[k] = h
            self.place(*(a + d))
            lp = self.lengths()
            self.place(*(a - d))
            lm = self.lengths()
            arms[:, k] = -(lp - lm) / (2 * h)
        resid = self.place(*a)
        self.set_elbow(el + h)
        self.model.realizePosition(self.state)
        lp = self.lengths()
        self.set_elbow(el - h)
        self.model.realizePosition(self.state)
        arms[:, 3] = -(lp - self.lengths()) / (2 * h)
        self.set_elbow(el)
        self.model.realizePosition(self.state)
        if resid > 1e-6:
            from pilotsim.errors import SolveError

            raise SolveError(f"Seth 2019 shoulder: thorax-humerus angles {flexion_deg, abduction_deg, rotation_deg} deg "
                             f"not reached by plane_elv/shoulder_elv/axial_rot within their ranges (residual {resid:.1e})")
        for m in self.muscles:
            m.setActivation(self.state, m.getMinControl())
        self.model.equilibrateMuscles(self.state)
        self.model.realizeDynamics(self.state)
        F = np.array([m.getPassiveFiberForceAlongTendon(self.state) for m in self.muscles])
        # fibre-length references: l / (Lopt cos(alpha) + Lts), the quantity the Pennestri L0 maps to
        self.lmt_ratio = self.lengths() / np.array([m.getOptimalFiberLength() * np.cos(
            m.getPennationAngleAtOptimalFiberLength()) + m.getTendonSlackLength() for m in self.muscles])
        x = np.array([m.getNormalizedFiberLength(self.state) for m in self.muscles])
        return PassiveMoments(list(ANGLES), self.muscle_names, F, x, arms, arms * F[:, None])


#: pilotsim 4-body muscle -> the Seth 2019 muscles it stands for (the Holzbaur 2005 compartments of
#: the model file's F0 mapping, tools/transcribe_pennestri.py, named as in Seth 2019). Seth muscles
#: crossing the glenohumeral joint with no pilotsim counterpart: TeresMajor, TeresMinor,
#: Subscapularis_S/M/I. pilotsim muscles with no Seth counterpart: Trapezius (a thorax-humerus line;
#: Seth's trapezius ends on the scapula and clavicle), BicepsBrachii2 (identity unverified).
SETH_COUNTERPART = {
    "Coracobrachialis": ("Coracobrachialis",),
    "Deltoid": ("DeltoideusScapula_P",),
    "DeltoidAnterior": ("DeltoideusClavicle_A",),
    "DeltoidMiddle": ("DeltoideusScapula_M",),
    "LatissimusDorsi": ("LatissimusDorsi_S", "LatissimusDorsi_M", "LatissimusDorsi_I"),
    "PectoralisMajor": ("PectoralisMajorClavicle_S", "PectoralisMajorThorax_I", "PectoralisMajorThorax_M"),
    "Supraspinatus": ("Supraspinatus_P", "Supraspinatus_A"),
    "Infraspinatus": ("Infraspinatus_I", "Infraspinatus_S"),
    "TricepsBrachii2": ("TRIlong",),
    "BicepsBrachii1": ("BIC_long", "BIC_brevis"),
}


def grouped(p: PassiveMoments, names: tuple[str, ...], angle: str) -> float:
    """Summed moment [N m] of the named muscles of ``p`` about ``angle``."""
    k = p.angle_names.index(angle)
    return float(sum(p.per_muscle[p.muscle_names.index(n), k] for n in names))


#: pilotsim 4-body elbow muscle -> the arm26 muscles (Holzbaur 2005 elbow geometry) it stands for
ARM26_COUNTERPART = {
    "Brachialis": ("BRA",),
    "BicepsBrachii1": ("BIClong", "BICshort"),
    "TricepsBrachii1": ("TRIlat", "TRImed"),
    "TricepsBrachii2": ("TRIlong",),
}


class Arm26Elbow:
    """OpenSim's arm26 (Holzbaur 2005 elbow muscles, Thelen 2003 curves): passive moments about
    r_elbow_flex (0 = extended, the pilotsim elbow_flexion's meaning) with r_shoulder_elev at 0,
    muscles at minimum activation, fibres equilibrated, moment arms from OpenSim."""

    def __init__(self, path):
        from pilotsim.opensim_lib import import_opensim
        osim = import_opensim()

        self.model = osim.Model(str(path))
        self.state = self.model.initSystem()
        self.elbow = self.model.getCoordinateSet().get("r_elbow_flex")
        ms = self.model.getMuscles()
        self.muscles = [ms.get(i) for i in range(ms.getSize())]
        self.muscle_names = [m.getName() for m in self.muscles]

    def passive(self, elbow_deg: float) -> PassiveMoments:
        self.elbow.setValue(self.state, float(np.radians(elbow_deg)))
        for m in self.muscles:
            m.setActivation(self.state, m.getMinControl())
        self.model.equilibrateMuscles(self.state)
        self.model.realizeDynamics(self.state)
        F = np.array([m.getPassiveFiberForceAlongTendon(self.state) for m in self.muscles])
        x = np.array([m.getNormalizedFiberLength(self.state) for m in self.muscles])
        r = np.array([[m.computeMomentArm(self.state, self.elbow)] for m in self.muscles])
        return PassiveMoments(["elbow_flexion"], self.muscle_names, F, x, r, r * F[:, None])
