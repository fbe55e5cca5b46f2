# The default collective case (cases/collective_left_p50.yaml) with the left shoulder CARRIED BY THE
# TORSO instead of clamped to the seat: model pilot_torso_left_arm (seated torso/spine + Pennestri
# left arm on T3, composed at load time: models/pilot_torso_left_arm.yaml). The model's origin is on the seat-pan
# surface, so shoulder_position_m is [0, 0, 0] here: the shoulder is where the torso puts it (the
# composed model places it at the clamped case's [-0.05, 0.22, 0.60] in the torso's seated
# equilibrium). Inceptor, activation objective and reflex are those of the clamped case.
# COCKPIT GEOMETRY IS AN EXAMPLE LAYOUT (see cases/collective_left_p50.yaml).
# Operating point, BDFT and the comparison with the clamped case: pilotsim.stages.fullpilot,
# docs/fullpilot_assembly.md. (The generic `pilotsim inverse/impedance` commands IK the arm from
# the base; they do not know the torso: use pilotsim.stages.fullpilot.)
name: collective_left_p50_torso
description: Left arm on a light collective at 50% travel, shoulder carried by the seated torso (T3).
model: pilot_torso_left_arm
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
  # = the clamped case's [-80, 0, 0] applied to the mirrored arm (S R_X(-80) S = R_X(+80)): the
  # composed model is already a left arm (side: left, not mirrored again by the case)
  hand_rotation_deg: [80.0, 0.0, 0.0]
activation: {objective: min_norm, shoulder_reserve: false}
reflex: {enabled: true, kp: 0.8, kd: 0.08}
impedance: {positions_pct: [50.0]}
