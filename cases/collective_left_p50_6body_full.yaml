# The default collective case (cases/collective_left_p50.yaml: light collective at 50 %, same
# inceptor, objective and reflex) held by the 6-body upper limb (clavicle, scapula, humerus, ulna,
# radius, hand; models/upper_limb_6body_seth2019.yaml, right limb mirrored with side: left).
# The model's origin is the sternoclavicular (SC) joint, so shoulder_position_m is the SC position.
# It is DERIVED, not measured: SC = GH_case - S GH_ref, with GH_case = [-0.05, 0.22, 0.60] m the
# glenohumeral centre of the 4-body case and GH_ref = [-0.047534, -0.12565, -0.023192] m the
# glenohumeral centre of the model's reference posture (right limb; S = diag(1, -1, 1) mirrors it),
# so the glenohumeral centre is where the 4-body case puts it when the shoulder girdle is in its
# reference posture (the IK moves it by the girdle's small deflection; docs/fullpilot_limb.md).
# FLAGGED: the 4-body case's shoulder width (GH centres 0.44 m apart) with Seth's clavicle puts the
# SC joint 9.4 cm from the midline, where the anatomical SC joints are about 2.5 cm from it (Seth
# 2019 thorax, incisura jugularis marker): the thorax is in effect widened for the arm-only case.
# Hand orientation: the hand's anatomical frame (long axis = source hand frame -y, palm normal = +x,
# radial direction = +z) turned so that it has the seat-frame orientation of the 4-body hand on the
# grip ([-80, 0, 0] deg on the 4-body model, whose reference hand is supinated, long axis +x, palm
# +z): R6 = R_X(-80 deg) F4 F6^T, F = [long, palm, radial] (tools/build_6body_limb.py, hand_rotation).
# COCKPIT GEOMETRY IS AN EXAMPLE LAYOUT.
name: collective_left_p50_6body_full
description: Left 6-body limb (clavicle, scapula) on a light collective at 50% travel, thorax fixed to the seat.
model: upper_limb_6body_seth2019_full
side: left
pilot: {sex: male}
shoulder_position_m: [-0.002466, 0.09435, 0.623192]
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
  hand_rotation_deg: [79.739013, -63.064892, 53.812232]
activation: {objective: min_norm, shoulder_reserve: true}
reflex: {enabled: true, kp: 0.8, kd: 0.08}
impedance: {positions_pct: [10.0, 50.0, 90.0]}
