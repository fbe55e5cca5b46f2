# The cyclic case (cases/cyclic_right_neutral.yaml: cyclic at neutral, same stick, objective and
# reflex) held by the 6-body upper limb (clavicle, scapula, humerus, ulna, radius, hand;
# models/upper_limb_6body_seth2019.yaml, the model file's right limb, not mirrored).
# The model's origin is the sternoclavicular (SC) joint, so shoulder_position_m is the SC position.
# It is DERIVED, not measured: SC = GH_case - GH_ref, with GH_case = [-0.05, -0.22, 0.60] m the
# glenohumeral centre of the 4-body case and GH_ref = [-0.047534, -0.12565, -0.023192] m the
# glenohumeral centre of the model's reference posture (right limb, S = identity here),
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
name: cyclic_right_neutral_6body_full
description: Right 6-body limb (clavicle, scapula) on the cyclic stick at neutral, thorax fixed to the seat.
model: upper_limb_6body_seth2019_full
side: right
shoulder_position_m: [-0.002466, -0.09435, 0.623192]
inceptor:
  kind: cyclic
  pivot_m: [0.30, 0.0, -0.20]
  length_m: 0.50
  position_deg: [0.0, 0.0]
  grip: weld
  hand_rotation_deg: [79.739013, -63.064892, 53.812232]
activation: {objective: min_norm, shoulder_reserve: true}
reflex: {enabled: true, kp: 0.8, kd: 0.08}
# the cyclic has no % travel position: one impedance setting (roll/pitch 2x2) at the case position
impedance: {positions_pct: [50.0]}
