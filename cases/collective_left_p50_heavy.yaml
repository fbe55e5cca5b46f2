# Heavy long collective (RPC test-bed variant 3.03 kg, 800 mm; docs/methods.md 6) for the left arm.
# COCKPIT GEOMETRY IS AN EXAMPLE LAYOUT, derived from collective_left_p50 (itself an example): the hand
# travel and the grip position are the light lever's. Pivot 0.8 m behind the light lever's 50 % grip
# along the lever (10 deg above horizontal); angular travel scaled by 0.35/0.80 (-4.375..+6.5625 deg,
# the same 0.153 m of grip arc); elevation at zero 8.906 deg keeps 10 deg at 50 %. Replace with your
# cockpit's data.
name: collective_left_p50_heavy
description: Left arm on a heavy long collective (3.03 kg, 0.800 m) at 50% travel, grip where the light lever puts it.
model: upper_limb_pennestri2007
side: left
pilot: {sex: male}
shoulder_position_m: [-0.05, 0.22, 0.60]
inceptor:
  kind: collective
  preset: heavy
  pivot_m: [-0.538, 0.22, 0.141]
  elevation_at_zero_deg: 8.906
  travel_deg: [-4.375, 6.5625]
  position_pct: 50.0
  stiffness_n_m_rad: 0.0
  damping_n_m_s_rad: 0.5
  grip: weld
  hand_rotation_deg: [-80.0, 0.0, 0.0]
activation: {objective: min_norm, shoulder_reserve: false}
reflex: {enabled: true, kp: 0.8, kd: 0.08}
impedance: {positions_pct: [10.0, 50.0, 90.0]}
