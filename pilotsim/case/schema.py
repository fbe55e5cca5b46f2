"""Schema of case files (``cases/*.yaml`` or ``.toml``).

A case names a model, places it in the cockpit (seat frame: x forward, y left, z up), adds an
inceptor, and configures the analyses. Units are explicit in key names. Each analysis section
is read only by its stage.
"""
from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import AfterValidator, Field, field_validator, model_validator

from pilotsim.schema import Strict

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
#: a lever position [% of travel]
Pct = Annotated[float, Field(ge=0, le=100)]
#: a frequency [Hz]
Hz = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]
#: names used in file names (results/<name>/...): letters, digits, '_', '.', '+', '-', not starting
#: with '.' or '-' (so no path separators, no '..')
NAME_PATTERN = r"^[A-Za-z0-9_][A-Za-z0-9_.+-]{0,127}$"


def _band(v):
    """[lo, hi] with 0 < lo < hi (a frequency band)."""
    if not 0 < v[0] < v[1]:
        raise ValueError("expected a band [lo, hi] in Hz with 0 < lo < hi")
    return v


Band = Annotated[list[float], Field(min_length=2, max_length=2)]

#: RPC test-bed collective variants (docs/methods.md section 6)
COLLECTIVE_PRESETS = {
    "light": {"mass_kg": 1.21, "length_m": 0.350},
    "heavy": {"mass_kg": 3.03, "length_m": 0.800},
}
#: identified cyclic poles (docs/methods.md section 6)
CYCLIC_POLE = complex(-14.2404, 18.7329)



def _increasing(v: list[float]) -> list[float]:
    if not v[0] < v[1]:
        raise ValueError("expected [min, max] with min < max")
    return v


#: an inceptor travel [min, max] in degrees, min < max (collective lever and each cyclic axis)
TravelDeg = Annotated[list[float], Field(min_length=2, max_length=2), AfterValidator(_increasing)]

class PilotSpec(Strict):
    """The pilot: scales the model's segment geometry and inertia (stature, body mass) and its muscle
    strength (every F0 times the strength scale, :mod:`pilotsim.anthropometry.strength`), relative
    to the model file's ``reference_subject``."""

    sex: Literal["male", "female"] = "male"
    stature_m: float | None = Field(None, ge=1.3, le=2.2, description="None: the model's reference subject")
    body_mass_kg: float | None = Field(None, ge=35, le=160, description="[kg]; None: the model's reference subject")
    age_yr: float | None = Field(None, ge=16, le=80)
    strength_percentile: float | None = Field(
        None, gt=0, lt=100, description="muscle strength percentile within the pilot's sex [%], 0 < p < 100; "
        "factor 1 + z(p) CV, normal model with the CV of that sex's isometric elbow-flexion norm (men "
        "11.0/68.5 N m, women 8.3/40.5 N m); None: 50 (factor 1)")
    strength_scale: float | None = Field(
        None, gt=0, description="explicit factor on every muscle's F0 [1]; overrides the rule "
        "sex x body mass x percentile: sex = female/male isometric elbow-flexion MVC 40.5/68.5 = 0.59 "
        "(other rows of upper_limb_isometric_strength_norms.csv: 0.3-0.6), body mass = (m/m_ref)^(2/3) "
        "(Jaric 2002, Sports Med 32:615, doi:10.2165/00007256-200232100-00002), relative to the model's "
        "reference_subject; None: that rule")

    @model_validator(mode="after")
    def _percentile(self):
        if self.strength_percentile is not None:
            from pilotsim.anthropometry.strength import percentile_factor
            percentile_factor(self.strength_percentile, self.sex)  # raises if the normal model gives k <= 0
        return self


class CollectiveSpec(Strict):
    kind: Literal["collective"]
    preset: Literal["light", "heavy"] | None = None
    pivot_m: Vec3 = Field(description="hinge centre in the seat frame [m]")
    length_m: float | None = Field(None, gt=0.05, le=1.5, description="pivot to grip centre [m]")
    mass_kg: float | None = Field(None, gt=0, le=20)
    inertia_kg_m2: float | None = Field(None, gt=0, description="about the hinge; default slender rod m L^2/3")
    com_fraction: float = Field(0.5, gt=0, le=1, description="CoM distance from the pivot / length")
    elevation_at_zero_deg: float = Field(0.0, ge=-89, le=89,
                                         description="lever direction at rotation 0, above the forward x axis")
    stiffness_n_m_rad: float = Field(0.0, ge=0)
    damping_n_m_s_rad: float = Field(0.0, ge=0)
    spring_neutral_pct: float = Field(50.0, ge=0, le=100, description="lever position where the spring is unloaded")
    travel_deg: TravelDeg = [-10.0, 15.0]
    position_pct: float = Field(50.0, ge=0, le=100)
    grip: Literal["weld", "spherical", "planar"] = Field(
        "weld", description="hand-lever constraint: weld (6), spherical (the grip points coincide, 3) or "
        "planar (the hand's grip point slides on the line through the lever's grip point along the hinge "
        "axis, hand rotation free: 2; for a limb that moves in the lever's plane, e.g. a 2-DOF planar arm)")
    hand: str | None = Field(None, description="name of the model's grip (model 'grips:') holding this "
                             "inceptor; default: the model's single 'grip'")
    hand_rotation_deg: Vec3 = Field([0.0, 0.0, 0.0], description="hand orientation on the grip: intrinsic XYZ "
                                    "rotation from the model's reference hand orientation (left-arm frame) [deg], "
                                    "the hand's seat-frame orientation with the lever at hand_rotation_reference_pct; "
                                    "the hand keeps this orientation relative to the lever at every other position")
    hand_rotation_reference_pct: float | None = Field(
        None, ge=0, le=100, description="lever position [% of travel] at which hand_rotation_deg is given "
        "(the hand's seat-frame orientation there); None: position_pct. Moving the lever for an analysis "
        "(impedance.positions_pct) keeps it (CollectiveSpec.at_position)")

    @model_validator(mode="after")
    def _preset(self):
        if self.preset is None and (self.length_m is None or self.mass_kg is None):
            raise ValueError("give length_m and mass_kg, or a preset (light|heavy)")
        return self

    @property
    def length(self) -> float:
        return self.length_m if self.length_m is not None else COLLECTIVE_PRESETS[self.preset]["length_m"]

    @property
    def mass(self) -> float:
        return self.mass_kg if self.mass_kg is not None else COLLECTIVE_PRESETS[self.preset]["mass_kg"]

    @property
    def inertia(self) -> float:
        if self.inertia_kg_m2 is not None:
            return self.inertia_kg_m2
        return self.mass * self.length ** 2 / 3.0

    def angle_at(self, pct: float) -> float:
        a, b = self.travel_deg
        return math.radians(a + (b - a) * pct / 100.0)

    @property
    def hand_reference_angles(self) -> list[float]:
        """Lever angle [rad] (one axis) at which ``hand_rotation_deg`` is the hand's seat-frame orientation."""
        ref = self.position_pct if self.hand_rotation_reference_pct is None else self.hand_rotation_reference_pct
        return [self.angle_at(ref)]

    def at_position(self, position_pct: float) -> "CollectiveSpec":
        """This lever moved to ``position_pct`` with the hand held on the grip as the case gives it
        (the reference position of ``hand_rotation_deg`` stays where it was)."""
        ref = self.position_pct if self.hand_rotation_reference_pct is None else self.hand_rotation_reference_pct
        return self.model_copy(update={"position_pct": float(position_pct),
                                       "hand_rotation_reference_pct": float(ref)})


class CyclicAxisSpec(Strict):
    """Per-axis stick dynamics (J s^2 + R s + K) Theta = -m b s^2 X. Defaults (None) derive J, R,
    K from the identified poles with J = m b^2 (point-mass assumption; docs/methods.md section 6 takes
    K from the ARISTOTEL characterisation, which is not available here)."""

    inertia_kg_m2: float | None = Field(None, gt=0)
    damping_n_m_s_rad: float | None = Field(None, ge=0)
    stiffness_n_m_rad: float | None = Field(None, ge=0)


class CyclicSpec(Strict):
    kind: Literal["cyclic"]
    pivot_m: Vec3
    length_m: float = Field(0.55, gt=0.1, le=1.2, description="pivot to grip centre [m]")
    mass_kg: float = Field(4.2, gt=0, description="docs/methods.md 6: m = 4.2 kg with b = 0.25 m")
    com_distance_m: float = Field(0.25, gt=0, description="b: pivot to CoM [m]")
    roll: CyclicAxisSpec = CyclicAxisSpec()
    pitch: CyclicAxisSpec = CyclicAxisSpec()
    position_deg: Annotated[list[float], Field(min_length=2, max_length=2)] = [0.0, 0.0]
    travel_deg: TravelDeg = [-15.0, 15.0]
    grip: Literal["weld", "spherical"] = "weld"
    hand: str | None = Field(None, description="name of the model's grip (model 'grips:') holding this "
                             "inceptor; default: the model's single 'grip'")
    hand_rotation_deg: Vec3 = Field([0.0, 0.0, 0.0], description="hand orientation on the grip: intrinsic XYZ "
                                    "rotation from the model's reference hand orientation (left-arm frame) [deg], "
                                    "the hand's seat-frame orientation with the stick at hand_rotation_reference_deg; "
                                    "the hand keeps this orientation relative to the stick at every other deflection")
    hand_rotation_reference_deg: Annotated[list[float], Field(min_length=2, max_length=2)] | None = Field(
        None, description="stick [roll, pitch] [deg] at which hand_rotation_deg is given (the hand's seat-frame "
        "orientation there); None: position_deg")

    @property
    def hand_reference_angles(self) -> list[float]:
        """Stick [roll, pitch] [rad] at which ``hand_rotation_deg`` is the hand's seat-frame orientation."""
        ref = self.position_deg if self.hand_rotation_reference_deg is None else self.hand_rotation_reference_deg
        return [math.radians(a) for a in ref]

    def at_position(self, position_deg) -> "CyclicSpec":
        """This stick deflected to ``position_deg`` [roll, pitch] with the hand held on the grip as
        the case gives it (the reference deflection of ``hand_rotation_deg`` stays where it was)."""
        ref = self.position_deg if self.hand_rotation_reference_deg is None else self.hand_rotation_reference_deg
        return self.model_copy(update={"position_deg": [float(a) for a in position_deg],
                                       "hand_rotation_reference_deg": [float(a) for a in ref]})

    @property
    def length(self) -> float:
        return self.length_m

    @property
    def mass(self) -> float:
        return self.mass_kg

    def axis_params(self, which: str) -> tuple[float, float, float]:
        """(J, R, K) of axis ``which`` ('roll'|'pitch')."""
        spec: CyclicAxisSpec = getattr(self, which)
        w0 = abs(CYCLIC_POLE)
        xi = -CYCLIC_POLE.real / w0
        J = spec.inertia_kg_m2 if spec.inertia_kg_m2 is not None else self.mass_kg * self.com_distance_m ** 2
        K = spec.stiffness_n_m_rad if spec.stiffness_n_m_rad is not None else J * w0 ** 2
        R = spec.damping_n_m_s_rad if spec.damping_n_m_s_rad is not None else 2 * xi * w0 * J
        return J, R, K


InceptorSpec = Annotated[Union[CollectiveSpec, CyclicSpec], Field(discriminator="kind")]


class ActivationSpec(Strict):
    objective: Literal["min_total_activation", "metabolic", "min_force", "min_norm"] = "min_norm"
    weights: dict[str, NonNeg] = Field(default_factory=dict, description="per-muscle weight (default 1), >= 0")
    tlam_level: float = Field(0.0, ge=0, description="K_TLAM: 0 = no torque-less co-contraction")
    tlam_weights: dict[str, NonNeg] = Field(default_factory=dict,
                                           description="per muscle or group weight in W''' (smaller = favoured)")
    min_activation: float = Field(0.0, ge=0, lt=1)
    shoulder_reserve: bool = Field(False, description="allow constant reserve torques at the motor joints "
                                   "where the muscle set cannot hold the posture (cost reserve_weight)")
    reserve_weight: float = Field(100.0, gt=0, description="cost of 1 N m of reserve torque, squared")


class ReflexSpec(Strict):
    enabled: bool = True
    kp: float = Field(0.8, ge=0, description="position gain on (l - l_ref)/L0")
    kd: float = Field(0.08, ge=0, description="velocity gain on ldot/V0")
    transient_kd: float = Field(0.5, ge=0, description="larger Kd during the start transient of direct runs")
    transient_s: float = Field(1.0, ge=0)
    delay_s: float = Field(0.0, ge=0, le=0.5, description=(
        "reflex loop delay tau [s]: the reflex activation uses the muscle length and rate of t - tau "
        "(linear stage: exact e^{-s tau} in frequency responses, Pade in state spaces; direct runs: "
        "delayed state, needs delay_s = 0 or >= sweep.dt_s). Default 0 (instantaneous, as before). "
        "Candidate value UNVERIFIED: a short-latency (monosynaptic) stretch-reflex delay of the order "
        "of 20-30 ms for arm muscles, as used in arm-impedance models (e.g. Stroeve 1999, Biol Cybern "
        "80:475-488, doi:10.1007/s004220050577); the number could not be checked against the sources "
        "here, so it is not the default"))
    delays_s: dict[str, Annotated[float, Field(ge=0, le=0.5)]] = Field(
        default_factory=dict, description=(
            "per muscle or muscle group (the model file's muscle 'group', or a muscle name): that "
            "muscle's reflex delay [s], 0-0.5, e.g. {forearm: 0.004}; the others keep delay_s. A muscle "
            "named here takes its own entry over its group's (as in scale). Direct runs: each delayed "
            "muscle reads the state of t - its delay (needs 0 or >= sweep.dt_s); linear stage: one "
            "e^{-s tau} (Pade block) per distinct delay"))
    scale: dict[str, Annotated[list[float], Field(min_length=2, max_length=2)]] = Field(
        default_factory=dict, description=(
            "per muscle or muscle group (the model file's muscle 'group', or a muscle name): factors "
            "[on kp, on kd] of this muscle's reflex gains, e.g. {forearm: [1.5, 1.0]}; default 1. A muscle "
            "named here takes its own entry over its group's"))

    @field_validator("scale")
    @classmethod
    def _scale_nonneg(cls, v):
        for k, f in v.items():
            if min(f) < 0 or not all(math.isfinite(x) for x in f):
                raise ValueError(f"{k}: expected two finite factors >= 0, got {f}")
        return v


class ImpedanceSpec(Strict):
    positions_pct: list[Pct] = Field([10.0, 50.0, 90.0], min_length=1, max_length=1000)
    kp_values: list[NonNeg] | None = Field(None, min_length=1, max_length=1000)
    kd_values: list[NonNeg] | None = Field(None, min_length=1, max_length=1000)
    band_hz: Band = [0.5, 10.0]

    _band = field_validator("band_hz")(_band)
    n_freq: int = Field(200, ge=10, le=5000)
    input: Literal["acceleration", "displacement"] = "acceleration"


class SweepSpec(Strict):
    axis: Literal["x", "y", "z", "roll", "pitch", "yaw"] = "z"
    freqs_hz: list[Hz] = Field(default_factory=lambda: [1.0 + 0.5 * i for i in range(15)], min_length=1,
                               max_length=10000)
    displacement_amplitude_at_1hz_m: float = Field(0.0101, gt=0, description="sets A = d (2 pi 1 Hz)^2")
    amplitude_m_s2: float | None = Field(None, gt=0, description="overrides the above")
    rotation_amplitude_rad_s2: float | None = Field(
        None, gt=0, description="angular acceleration amplitude [rad/s^2] of the rotational axes (roll, pitch, "
        "yaw); required for them, no default")
    duration_s: float = Field(10.0, gt=1)
    settle_s: float = Field(4.0, ge=0)
    gravity_ramp_s: float = Field(0.0, ge=0, description="cosine ramp of gravity at the start [s]; 0: the "
                                  "inverse chain already balances gravity, so runs start in equilibrium")
    dt_s: float = Field(1e-3, gt=0, le=0.01)
    workers: int = Field(0, ge=0, description="0 = all cores")

    @model_validator(mode="after")
    def _times(self):
        if not self.settle_s < self.duration_s:
            raise ValueError(f"settle_s {self.settle_s} must be < duration_s {self.duration_s}")
        if not self.gravity_ramp_s < self.duration_s:
            raise ValueError(f"gravity_ramp_s {self.gravity_ramp_s} must be < duration_s {self.duration_s}")
        return self


class MultisineSpec(Strict):
    band_hz: Band = [1.0, 7.5]
    rms_m_s2: dict[Literal["x", "y", "z"], NonNeg] = Field(default_factory=lambda: {"z": 1.0, "y": 0.5, "x": 1.5})
    rms_rad_s2: dict[Literal["roll", "pitch", "yaw"], Annotated[float, Field(gt=0)]] = Field(
        default_factory=dict, description="RMS angular acceleration [rad/s^2] per rotational axis; required for "
        "the axis of a rotational multisine, no default")
    axis: Literal["x", "y", "z", "roll", "pitch", "yaw"] = "z"
    duration_s: float = Field(40.0, gt=2)
    settle_s: float = Field(4.0, ge=0)
    dt_s: float = Field(1e-3, gt=0, le=0.01)
    seed: int = 1

    _band = field_validator("band_hz")(_band)

    @model_validator(mode="after")
    def _times(self):
        if not self.settle_s < self.duration_s:
            raise ValueError(f"settle_s {self.settle_s} must be < duration_s {self.duration_s}")
        return self


class DirectSpec(Strict):
    """Settings of the direct (time-domain) runs common to sweeps and multisines: the integrator
    (docs/methods.md 5, with the accuracy each gives on the default arm) and the seat point of
    rotational runs. The step size is ``sweep.dt_s`` / ``multisine.dt_s``."""

    integrator: Literal["generalized_alpha", "newmark", "trapezoidal_index2"] = Field(
        "generalized_alpha", description="Exudyn's implicit solver: generalized-alpha (index 3, numerical damping "
        "by spectral_radius), newmark (the same solver with beta 1/4, gamma 1/2: trapezoidal rule, index 3) or "
        "trapezoidal_index2 (Exudyn's TrapezoidalIndex2: velocity-level constraints)")
    spectral_radius: float = Field(0.8, ge=0, le=1, description="generalized-alpha rho_inf (1: no numerical "
                                   "damping; 0: the most)")
    newton_rel_tol: float = Field(1e-6, gt=0, le=1e-1, description="Exudyn's relative Newton tolerance")
    newton_abs_tol: float | None = Field(None, gt=0, le=1.0, description="Exudyn's absolute Newton tolerance "
                                         "(None: Exudyn's default)")
    modified_newton: bool = Field(True, description="keep the Jacobian over steps (updated when Newton stalls)")
    jacobian_refresh: bool = Field(False, description="with modified_newton: a new Newton Jacobian at the first "
                                   "step after the reflex start-up transient (reflex.transient_s) ends; fewer "
                                   "Newton iterations, but a loose newton_rel_tol then gives other errors "
                                   "(docs/methods.md 5.2)")
    path_forces: Literal["symbolic", "python"] = Field(
        "symbolic", description="forces of multi-point (via-point) muscle paths in direct runs: Exudyn's C++ symbolic "
        "vector function (paths without wrap surfaces or reflex delay, Pennestri law; others fall back to "
        "python) or the numpy user function")
    rotation_point_m: Vec3 = Field([0.0, 0.0, 0.0], description="seat point [m, seat frame] the rotational axes "
                                   "(roll, pitch, yaw) turn about; default the seat-frame origin, the point the "
                                   "linear stage's rotational inputs use")


class ReferenceSpec(Strict):
    name: str
    citation: str
    num: list[float] = Field(min_length=1, max_length=50)
    den: list[float] = Field(min_length=1, max_length=50)
    kind: Literal["lever_rotation", "hand_acceleration_ratio"] = "lever_rotation"
    require_stable: bool = True


class CompareSpec(Strict):
    references: list[str] = ["mayo-meso", "mayo-ecto"]
    user_references: list[ReferenceSpec] = Field(default_factory=list)
    band_hz: Band = [1.0, 8.0]
    integrator_poles_rad_s: Annotated[list[float], Field(min_length=2, max_length=2)] = [-0.05, -0.1]

    _band = field_validator("band_hz")(_band)


class PostureSpec(Strict):
    """Postural control of the seated torso in the full-pilot operating point (docs/methods.md 2: the
    inverse chain's head-orientation and C1-alignment constraints). The targets are met by
    constant postural torques at the intervertebral levels (the trunk and neck muscles' tone),
    the minimum-norm set that holds the posture; see :mod:`pilotsim.stages.posture`."""

    head_rotation_deg: Vec3 | None = Field(
        [0.0, 0.0, 0.0], description="target head orientation relative to its reference posture (rotation "
        "vector about the seat axes x, y, z) [deg]; [0, 0, 0]: eyes level, looking straight ahead as in the "
        "model's reference posture; null: head orientation free")
    c1_alignment: bool = Field(True, description="hold the atlas (C1) fore-aft and lateral position over the "
                                                 "pelvis at its reference-posture value (the upright trunk)")
    levels: Literal["all", "cervical", "thoracolumbar"] = Field(
        "all", description="intervertebral levels whose postural torques may act (HEAD-C1 ... L5-S1)")


class SeatSpec(Strict):
    """Optional seat contacts of a torso model (model-file bushings tagged ``contact: backrest`` or
    ``contact: belt``). Off by default: a model without such elements, or a case without this
    section, gives the seat-pan-only results."""

    backrest: bool = Field(False, description="build the backrest contact elements (lumbar and thoracic "
                           "back to the seat back, linear viscoelastic)")
    belt: bool = Field(False, description="build the shoulder-belt (harness) elements at the upper thorax")

    @property
    def contacts(self) -> tuple[str, ...]:
        return tuple(k for k in ("backrest", "belt") if getattr(self, k))


class EmgProcessingSpec(Strict):
    """EMG processing of pilotsim.stages.emg.EmgProcessing (defaults and their sources there)."""

    band_hz: Annotated[list[float], Field(min_length=2, max_length=2)] = [20.0, 450.0]
    order: int = Field(4, ge=1, le=8)
    envelope_hz: float = Field(6.0, gt=0)


class LeverSignalSpec(Strict):
    channel: str = Field(description="analog channel holding the collective's position over time")
    unit: Literal["pct", "deg", "rad"] = Field("pct", description="pct: % of the case's collective travel; "
                                                "deg/rad: the lever angle as the model defines it")
    scale: float = Field(1.0, description="value = scale * raw + offset (in 'unit')")
    offset: float = 0.0


class RegistrationSpec(Strict):
    """Lab frame -> seat frame of a recording (pilotsim.stages.registration; docs/recordings.md).

    ``points``: recorded marker -> its seat-frame position, given as [x, y, z] [m] or as the name
    of a model marker on the base (fixed in the seat frame, e.g. ``acromion``); a least-squares
    rigid fit (Kabsch/Umeyama) over them (>= 3 points, not collinear), optionally with a uniform
    scale. ``thorax``: the ISB thorax frame (Wu et al. 2005, J Biomech 38:981-992,
    doi:10.1016/j.jbiomech.2004.05.042) of four recorded markers {IJ, C7, PX, T8} gives the
    rotation (seat x = thorax X forward, seat y = -Z (left), seat z = Y (up)); ``points`` then give
    the translation only (>= 1 point)."""

    method: Literal["points", "thorax"] = "points"
    points: dict[str, Union[Vec3, str]] = Field(description="recorded marker -> seat-frame point [m] "
                                                "or a base model marker")
    thorax: dict[Literal["IJ", "C7", "PX", "T8"], str] | None = Field(
        None, description="method thorax: recorded markers of the ISB thorax landmarks (all four)")
    window_s: Annotated[list[float], Field(min_length=2, max_length=2)] | None = Field(
        None, description="static window whose mean marker positions give one transform; None: the whole "
        "recording (mean positions)")
    per_frame: bool = Field(False, description="one transform per marker frame (follows the trunk) "
                            "instead of one for the window")
    scale: bool = Field(False, description="method points: fit a uniform scale too (Umeyama 1991)")

    @model_validator(mode="after")
    def _complete(self):
        if self.method == "thorax" and (self.thorax is None or len(self.thorax) != 4):
            raise ValueError("method thorax needs thorax: {IJ, C7, PX, T8} (four recorded markers)")
        if self.method == "thorax" and self.scale:
            raise ValueError("scale: only with method points")
        return self


class SegmentPairSpec(Strict):
    recorded: Annotated[list[str], Field(min_length=2, max_length=2)] = Field(
        description="two recorded markers spanning a segment (their mean distance)")
    model: Annotated[list[str], Field(min_length=2, max_length=2)] = Field(
        description="the two model markers at the same landmarks (distance in the reference posture)")


class ScalingSpec(Strict):
    """Subject scaling from marker distances: the uniform length factor k minimising
    sum (d_recorded - k d_model)^2 over ``segments``, applied as pilot.stature_m = k x the model's
    reference stature (the case's anthropometric scaling, docs/methods.md 1.5); or
    (``mode: per_segment``) one factor per arm segment (docs/recordings.md)."""

    segments: list[SegmentPairSpec] = Field(min_length=1)
    mode: Literal["uniform", "per_segment"] = Field(
        "uniform", description="uniform: one length factor applied as the stature (every segment and the "
        "trunk); per_segment: one factor per arm segment (upper arm, forearm, hand) along its long axis "
        "about its proximal joint, fitted to the pairs (pilotsim.model.segment_scaling; a segment no pair "
        "bounds keeps the uniform factor)")
    window_s: Annotated[list[float], Field(min_length=2, max_length=2)] | None = Field(
        None, description="[t0, t1] s: the static window whose mean marker distances are used (default: "
        "the whole trial)")


class MvcSpec(Strict):
    """An MVC (or other normalisation) trial: each mapped channel's envelope is divided by the peak
    of its envelope in this trial (same processing)."""

    file: str = Field(description="C3D or CSV recording of the MVC trial, relative to the case file")
    channels: dict[str, str] = Field(default_factory=dict, description="channel of the task recording -> "
                                     "its label in the MVC file (default: the same label)")
    window_s: Annotated[list[float], Field(min_length=2, max_length=2)] | None = None


class TlamVariantSpec(Strict):
    tlam_level: float = Field(ge=0, description="K_TLAM of this variant")
    tlam_weights: dict[str, NonNeg] = Field(default_factory=dict, description="as activation.tlam_weights")


class ExtraMarkerSpec(Strict):
    body: str = Field(description="model body the marker is fixed to")
    point: str = Field(description="a named point of that body in the model file (e.g. grip, mc3, wrist)")
    offset_m: Vec3 = Field([0.0, 0.0, 0.0], description="offset from that point in the seat frame of the "
                           "model's reference posture [m]")


class HandLoadSpec(Strict):
    """A known external load on the hand in the marker-driven chain (``track --chain``): the force and
    moment the environment applies to the hand (e.g. a held object's weight), constant, in the seat
    frame, at a named point of a body (default: the model's grip point)."""

    force_n: Vec3 = Field([0.0, 0.0, 0.0], description="force on the hand [N], seat frame")
    moment_n_m: Vec3 = Field([0.0, 0.0, 0.0], description="moment on the hand [N m], seat frame")
    body: str | None = Field(None, description="body the load acts on (default: the model's grip body)")
    point: str | None = Field(None, description="named point of that body where the force acts (default: the "
                              "model's grip point)")
    force_channels: Annotated[list[str], Field(min_length=3, max_length=3)] | None = Field(
        None, description="three analog channels of the recording (e.g. a load cell) with the force's x, y, z "
        "components, added to force_n; value = channel_scale x raw [N]; resampled (linear interpolation) to "
        "the tracked frames")
    moment_channels: Annotated[list[str], Field(min_length=3, max_length=3)] | None = Field(
        None, description="three analog channels with the moment's components [N m per channel_scale], added "
        "to moment_n_m")
    channel_scale: float = Field(1.0, description="N (N m) per channel unit of force_channels/moment_channels")
    frame: Literal["seat", "lab"] = Field(
        "seat", description="frame of the channels' components: seat, or lab (rotated by the registration's R, "
        "per frame with per_frame; needs recording.registration); force_n and moment_n_m are seat-frame")

    @model_validator(mode="after")
    def _finite(self):
        if not all(math.isfinite(v) for v in list(self.force_n) + list(self.moment_n_m)):
            raise ValueError(f"expected finite force_n and moment_n_m, got {self.force_n}, {self.moment_n_m}")
        if (self.body is None) != (self.point is None):
            raise ValueError("body and point: give both or neither (neither: the model's grip point)")
        if not math.isfinite(self.channel_scale):
            raise ValueError(f"channel_scale: expected a finite number, got {self.channel_scale}")
        return self


class RecordingSpec(Strict):
    """A recording: a collective task whose lever position drives the model's inverse chain and
    whose EMG channels are compared with the model's activations (pilotsim emg-compare), and/or
    markers that drive the marker IK of the free arm (pilotsim track); docs/recordings.md."""

    file: str = Field(description="C3D or CSV recording, relative to the case file")
    lever: LeverSignalSpec | None = Field(None, description="the collective's position channel (needed by "
                                          "emg-compare)")
    markers: dict[str, str] = Field(default_factory=dict, description="recorded marker -> model marker it "
                                    "records (pilotsim track; positions in the seat frame)")
    extra_markers: dict[str, ExtraMarkerSpec] = Field(
        default_factory=dict, description="model markers added for the map (e.g. on the hand, which the "
        "model's own markers do not see): name -> body, named point, offset")
    emg: dict[str, list[str]] = Field(default_factory=dict, description="EMG channel -> model muscle(s) it "
                                      "records (their activations are combined weighted by F0)")
    window_s: Annotated[list[float], Field(min_length=2, max_length=2)] | None = None
    rate_hz: float = Field(50.0, gt=0, le=1000, description="model time base of the inverse chain [Hz]")
    processing: EmgProcessingSpec = EmgProcessingSpec()
    mvc: MvcSpec | None = Field(None, description="normalisation trial; None: each envelope by its own peak")
    registration: RegistrationSpec | None = Field(None, description="lab -> seat frame; None: the recorded "
                                                  "positions are seat-frame positions")
    scaling: ScalingSpec | None = Field(None, description="subject scaling from marker distances (track)")
    marker_filter_hz: float | None = Field(
        6.0, gt=0, description="zero-phase low-pass of the marker trajectories before the IK of 'track "
        "--chain' [Hz] (4th-order Butterworth); 6 Hz is the value Winter uses for gait marker data (Winter "
        "DA, Biomechanics and Motor Control of Human Movement; UNVERIFIED for arm tasks: a parameter); "
        "None: unfiltered")
    tlam_variants: dict[str, TlamVariantSpec] = Field(
        default_factory=dict, description="TLAM weighting variants compared with the EMG (emg-compare, "
        "track --chain), each run for every objective")
    reflex: bool = Field(False, description="also the activations with the reflex term along the motion "
                         "(track --chain, emg-compare): a = clip(a0 + TLAM + a_r, 0, 1), a_r the case's reflex "
                         "law (reflex.kp, kd, scale, delay_s, delays_s) on the muscle lengths relative to the "
                         "posture at reflex_reference_s; variants '<label>+reflex'")
    hand_load: HandLoadSpec | None = Field(
        None, description="known external load on the hand in the marker-driven chain (track --chain): it "
        "enters the inverse dynamics (the required torques change by -J^T [F; M]); None: the free arm")
    reflex_reference_s: float | None = Field(
        None, description="time [s] of the reflex reference posture (its muscle lengths are l_ref); default "
        "the first frame of the motion")


class GainScheduleSpec(Strict):
    """Time-to-target gain scheduling of the TLAM and reflex contributions (docs/methods.md 3):
    a = a0 + K(x) (V_TLAM b + a_r), x = tau or tau_dot of the motion
    (:mod:`pilotsim.stages.tau`; tau [s] < 0 while a gap closes, -> 0 at the goal). No published
    schedule exists for these gains (docs/recordings.md), so pilotsim ships none: a schedule is the
    user's, and its ``source`` is required and written to the results."""

    variable: Literal["tau", "tau_dot"] = Field(description="abscissa of the table: tau [s] (< 0 while the gap "
                                                "closes) or tau_dot [1] of the motion")
    table: list[Annotated[list[float], Field(min_length=2, max_length=2)]] = Field(
        min_length=1, description="[[x, K], ...]: knots with strictly increasing, finite x; K finite, >= 0 (a "
        "factor on the TLAM and reflex activations). One knot: a constant K. Outside the knots K is held at "
        "the end values (saturation)")
    interpolation: Literal["linear"] = Field("linear", description="between knots: linear")
    source: str = Field(min_length=1, description="citation of the schedule (required; written to the results)")
    rest_gain: float | None = Field(
        None, ge=0, description="K where the variable is undefined (at rest: no gap closing, e.g. a direct run "
        "about a hold, or frames between movements). Default for variable tau: the schedule's saturation value "
        "towards tau -> -inf (the first knot's K), the limit of a gap that closes infinitely slowly; "
        "variable tau_dot has no such limit and needs rest_gain")

    @field_validator("source")
    @classmethod
    def _source(cls, v):
        if not v.strip():
            raise ValueError("expected a citation of the schedule, got an empty string")
        return v

    @model_validator(mode="after")
    def _table(self):
        x = [k[0] for k in self.table]
        g = [k[1] for k in self.table]
        if not all(math.isfinite(v) for v in x + g):
            raise ValueError(f"table: expected finite [x, K] knots, got {self.table}")
        if any(b <= a for a, b in zip(x, x[1:])):
            raise ValueError(f"table: expected strictly increasing abscissae x, got {x}")
        if min(g) < 0:
            raise ValueError(f"table: expected gains K >= 0, got {g}")
        if self.variable == "tau" and max(x) > 0:
            raise ValueError(f"table: tau < 0 while a gap closes (pilotsim.stages.tau): expected tau knots "
                             f"<= 0 s, got {x}")
        if self.variable == "tau_dot" and self.rest_gain is None:
            raise ValueError("rest_gain: needed with variable tau_dot (tau_dot has no limit where nothing moves)")
        return self


class OutputSpec(Strict):
    dir: str = "results"
    animation: bool = True


class CaseFile(Strict):
    name: str = Field(pattern=NAME_PATTERN, description="case name (results/<name>/...): letters, digits, "
                      "'_', '.', '+', '-'; no path separators")
    description: str = ""
    model: str = Field(description="shipped model name or a path relative to the case file")
    side: Literal["left", "right"] = "left"
    pilot: PilotSpec = PilotSpec()
    shoulder_position_m: Vec3 = Field(description="base attachment (shoulder centre) in the seat frame [m]")
    gravity_m_s2: Vec3 = [0.0, 0.0, -9.81]
    seat: SeatSpec = SeatSpec()
    inceptor: InceptorSpec | None = None
    extra_inceptors: list[InceptorSpec] = Field(
        default_factory=list, description="further inceptors held at the same time (e.g. the cyclic in the "
        "right hand while the left holds the collective); each names its 'hand'")
    activation: ActivationSpec = ActivationSpec()
    reflex: ReflexSpec = ReflexSpec()
    impedance: ImpedanceSpec = ImpedanceSpec()
    sweep: SweepSpec = SweepSpec()
    multisine: MultisineSpec = MultisineSpec()
    direct: DirectSpec = DirectSpec()
    compare: CompareSpec = CompareSpec()
    output: OutputSpec = OutputSpec()
    recording: RecordingSpec | None = Field(None, description="a recording (lever position, EMG, markers) "
                                            "to run the model on and compare with")
    gain_schedule: GainScheduleSpec | None = Field(
        None, description="time-to-target gain schedule K(tau) of the TLAM and reflex contributions (inverse "
        "chain along a motion: track --chain, emg-compare; operating point of linear and direct runs: "
        "K at rest); none by default: no published schedule")
    posture: PostureSpec | None = Field(None, description="postural control of the torso (full-pilot models "
                                                          "only); null: the torso posture is its passive "
                                                          "static equilibrium")
    muscle_activation: dict[str, float] | None = Field(
        None, description="fixed activations per muscle (skips the activation optimisation)")
    default_activation: float = Field(0.0, ge=0, le=1, description="activation of muscles not listed")

    @field_validator("muscle_activation")
    @classmethod
    def _act(cls, v):
        if v:
            for k, a in v.items():
                if not 0.0 <= a <= 1.0:
                    raise ValueError(f"activation of '{k}' must be in [0, 1]")
        return v
