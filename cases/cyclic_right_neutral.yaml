# Right arm (the left-arm model mirrored in the x-z plane via side: right) on the cyclic at
# neutral. Stick dynamics per axis from the identified poles -14.2404 +- 18.7329i with
# m = 4.2 kg, b = 0.25 m and J = m b^2 (point-mass assumption; docs/methods.md 6 takes K from the
# ARISTOTEL characterisation, not available here). COCKPIT GEOMETRY IS AN EXAMPLE LAYOUT.
name: cyclic_right_neutral
description: Right arm on the cyclic stick at neutral, seat-fixed shoulder.
model: upper_limb_pennestri2007
side: right
shoulder_position_m: [-0.05, -0.22, 0.60]
inceptor:
  kind: cyclic
  pivot_m: [0.30, 0.0, -0.20]
  length_m: 0.50
  position_deg: [0.0, 0.0]
  grip: weld
  hand_rotation_deg: [-80.0, 0.0, 0.0]
activation: {objective: min_norm, shoulder_reserve: false}
reflex: {enabled: true, kp: 0.8, kd: 0.08}
# the cyclic has no % travel position: one impedance setting (roll/pitch 2x2) at the case position
impedance: {positions_pct: [50.0]}
