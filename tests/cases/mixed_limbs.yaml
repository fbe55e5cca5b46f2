# Test case (issue 18): the mixed composition tests/models/pilot_mixed_limbs.yaml with the left hand
# on the collective of full_pilot_two_arms and the right hand on the cyclic of
# full_pilot_two_arms_6body (hand orientations as there). EXAMPLE cockpit layout.
name: mixed_limbs
model: ../models/pilot_mixed_limbs.yaml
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
  hand_rotation_deg: [80.0, 0.0, 0.0]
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
