# Seated pilot: torso/spine + BOTH Pennestri 4-body arms (left hand on the collective, right hand on
# the cyclic). Composed at load time by pilotsim.model.compose (docs/fullpilot_assembly.md).
name: pilot_torso_two_arms
description: >-
  Seated torso/spine with the Pennestri 4-body LEFT arm (collective) and RIGHT arm (cyclic)
  attached to T3.
citation: "ARMS: see upper_limb_pennestri2007 (Pennestri 2007; Holzbaur 2005 F0; de Leva 1996 inertia)."
notes: >-
  The right arm is the arm file as written (a right arm, not mirrored); the left arm is it
  mirrored. FLAGGED modelling choice: both arms' bases are T3 (rigid shoulder girdle, see
  pilot_torso_left_arm). Attachment points gh_left / gh_right: the glenohumeral centres are at the
  clamped cases' shoulder_position_m ([-0.05, 0.22, 0.60] of collective_left_p50 and
  [-0.05, -0.22, 0.60] of cyclic_right_neutral, EXAMPLE layouts) in the torso's seated static
  equilibrium without the arms (checked in tests/test_compose.py).
compose:
  torso: torso_spine_kitazaki1997
  limbs:
    - model: upper_limb_pennestri2007
      side: left
      prefix: l_
      attach: {body: T3, point: gh_left, point_m: [-0.032753785, 0.22, 0.609005156]}
      grip: left
    - model: upper_limb_pennestri2007
      side: right
      prefix: r_
      attach: {body: T3, point: gh_right, point_m: [-0.032753785, -0.22, 0.609005156]}
      grip: right
