# The seated pilot with BOTH hands on the controls and BOTH full-muscle 6-body upper limbs (65
# muscles each, models/upper_limb_6body_seth2019_full.yaml, issue 15; model
# pilot_torso_two_arms_6body_full). Everything else (inceptors, hand orientations, objective,
# reflex, SC attachment points) is cases/full_pilot_two_arms_6body.yaml's, so the two cases differ
# only by the limbs' muscle sets (and the full limb's wrist/forearm joints). The hand orientation
# is the same because the full limb file has the same hand frame as the 33-muscle one
# (tools/build_6body_limb.py). COCKPIT GEOMETRY IS AN EXAMPLE LAYOUT. Operating point and
# impedance: `pilotsim fullpilot --two-arms --case full_pilot_two_arms_6body_full` (docs/fullpilot.md).
name: full_pilot_two_arms_6body_full
description: Seated pilot with full-muscle 6-body limbs, left hand on the collective (50 %), right hand on the cyclic (neutral), SC joints on T3.
model: pilot_torso_two_arms_6body_full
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
