# The seated pilot with BOTH hands on the controls and BOTH 6-body upper limbs (clavicle, scapula,
# humerus, ulna, radius, hand): torso/spine + left limb on the light collective at 50 % + right limb on
# the cyclic at neutral, both sternoclavicular joints and scapulothoracic bushings on T3 (model
# pilot_torso_two_arms_6body, composed at load time from the torso and limb files). Inceptors,
# objective and reflex are those of cases/collective_left_p50_6body.yaml and
# cases/cyclic_right_neutral_6body.yaml (= the 4-body cases'); the model's origin is on the seat-pan
# surface (shoulder_position_m [0, 0, 0]). The composed file is side: left with the left limb already
# mirrored, so the left hand's orientation is the arm-only left case's mirrored one, S R S:
# [79.739013, -63.064892, 53.812232] -> [-79.739013, -63.064892, -53.812232] deg (intrinsic XYZ).
# COCKPIT GEOMETRY IS AN EXAMPLE LAYOUT. Operating point and BDFT: pilotsim.stages.fullpilot.two_arm_point
# with the 6-body cases (fullpilot.two_arm_point_6body), `pilotsim fullpilot --two-arms --six-body`.
name: full_pilot_two_arms_6body
description: Seated pilot with 6-body limbs, left hand on the collective (50 %), right hand on the cyclic (neutral), SC joints on T3.
model: pilot_torso_two_arms_6body
side: left
pilot: {sex: male}
shoulder_position_m: [0.0, 0.0, 0.0]
inceptor:
  kind: collective
  preset: light
  pivot_m: [-0.095, 0.22, 0.219]
  elevation_at_zero_deg: 7.5
  travel_deg: [-10.0, 15.0]
  position_pct: 50.0
  stiffness_n_m_rad: 0.0
  damping_n_m_s_rad: 0.5
  grip: weld
  hand: left
  hand_rotation_deg: [-79.739013, -63.064892, -53.812232]
extra_inceptors:
  - kind: cyclic
    pivot_m: [0.30, 0.0, -0.20]
    length_m: 0.50
    position_deg: [0.0, 0.0]
    grip: weld
    hand: right
    hand_rotation_deg: [79.739013, -63.064892, 53.812232]
activation: {objective: min_norm, shoulder_reserve: true}
reflex: {enabled: true, kp: 0.8, kd: 0.08}
