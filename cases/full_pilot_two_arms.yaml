# The seated pilot with BOTH hands on the controls (issue 10): torso/spine + left arm on the light
# collective at 50 % + right arm on the cyclic at neutral, both shoulders carried by T3 (model
# pilot_torso_two_arms, composed at load time from the torso and arm files). Inceptors, objective and
# reflex are those of cases/collective_left_p50.yaml and cases/cyclic_right_neutral.yaml; the model's
# origin is on the seat-pan surface (shoulder_position_m [0, 0, 0]). COCKPIT GEOMETRY IS AN EXAMPLE
# LAYOUT. Operating point and BDFT: pilotsim.stages.fullpilot.two_arm_point, `pilotsim fullpilot --two-arms`.
name: full_pilot_two_arms
description: Seated pilot, left hand on the collective (50 %), right hand on the cyclic (neutral), shoulders on T3.
model: pilot_torso_two_arms
side: left
pilot: {sex: male}
shoulder_position_m: [0.0, 0.0, 0.0]
# Seat contacts (tagged bushings of the torso model, FLAGGED values, docs/fullpilot.md): off here;
# switch on with --set seat.backrest=true / seat.belt=true.
seat: {backrest: false, belt: false}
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
  # = the clamped case's [-80, 0, 0] on the mirrored (left) arm
  hand_rotation_deg: [80.0, 0.0, 0.0]
extra_inceptors:
  - kind: cyclic
    pivot_m: [0.30, 0.0, -0.20]
    length_m: 0.50
    position_deg: [0.0, 0.0]
    grip: weld
    hand: right
    hand_rotation_deg: [-80.0, 0.0, 0.0]
activation: {objective: min_norm, shoulder_reserve: false}
reflex: {enabled: true, kp: 0.8, kd: 0.08}
# postural control (docs/methods.md 2): the head is held level, looking ahead (its reference-posture
# orientation), and C1 over the pelvis as in the reference posture, by minimum-norm constant
# torques at the 25 intervertebral levels (pilotsim.stages.posture). Remove the section for the
# passive torso (posture = static equilibrium of the spine springs under gravity).
posture: {head_rotation_deg: [0.0, 0.0, 0.0], c1_alignment: true, levels: all}
