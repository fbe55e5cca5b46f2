# Default case: the pilot's left arm (Pennestri 2007 4-body model, mirrored from the model file's
# right arm) on a light collective (RPC test-bed variant: 1.21 kg, 0.350 m; docs/methods.md 6) at 50%
# of travel. COCKPIT GEOMETRY IS AN EXAMPLE LAYOUT (shoulder and pivot positions, travel,
# elevation, hinge spring/damper are not measured values of a specific cockpit): replace them
# with your cockpit's data.
name: collective_left_p50
description: Left arm on a light collective at 50% travel, seat-fixed shoulder.
model: upper_limb_pennestri2007
side: left
pilot: {sex: male}
shoulder_position_m: [-0.05, 0.22, 0.60]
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
  hand_rotation_deg: [-80.0, 0.0, 0.0]
activation: {objective: min_norm, shoulder_reserve: false}
reflex: {enabled: true, kp: 0.8, kd: 0.08}
impedance: {positions_pct: [10.0, 50.0, 90.0]}
