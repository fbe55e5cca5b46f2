# The seated pilot with the LEFT full-muscle 6-body upper limb (65 muscles,
# models/upper_limb_6body_seth2019_full.yaml, issue 15) on the light collective at 50 %, SC joint
# and scapulothoracic bushing on T3 (model pilot_torso_left_arm_6body_full). The collective, hand
# orientation (the composed file is side: left with the limb mirrored: S R S of the arm-only
# case's [79.739013, -63.064892, 53.812232] deg), objective and reflex are those of
# cases/collective_left_p50_6body_full.yaml (the arm-only full limb) and of the left hand of
# cases/full_pilot_two_arms_6body.yaml; the model's origin is on the seat-pan surface.
# COCKPIT GEOMETRY IS AN EXAMPLE LAYOUT. Operating point and impedance: docs/fullpilot.md
# ("Full 6-body limb in the seated pilot"), benchmarks/bench_full_6body_pilot.py.
name: full_pilot_left_arm_6body_full
description: Seated pilot with the full-muscle 6-body left limb, left hand on the collective (50 %), SC joint on T3.
model: pilot_torso_left_arm_6body_full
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
activation: {objective: min_norm, shoulder_reserve: true}
reflex: {enabled: true, kp: 0.8, kd: 0.08}
