# Seated pilot: torso/spine + the Pennestri 4-body arm as the LEFT arm (left hand on the collective).
# Composed at load time by pilotsim.model.compose from the two model files named below (edit those;
# this file only says how they are put together). docs/fullpilot_assembly.md, docs/model_format.md.
name: pilot_torso_left_arm
description: >-
  Seated torso/spine (torso_spine_kitazaki1997) with the Pennestri 4-body LEFT arm attached to T3
  (glenohumeral joint), for the left hand on the collective.
citation: "ARM: see upper_limb_pennestri2007 (Pennestri 2007; Holzbaur 2005 F0; de Leva 1996 inertia)."
notes: >-
  FLAGGED modelling choice: the arm's base (glenohumeral joint, thorax-side muscle origins,
  acromion marker, shoulder angles' parent) is T3, the upper thoracic level of the manubrium; the
  4-body arm has no clavicle/scapula, so the shoulder girdle is rigid on T3. Attachment point
  gh_left: placed so that the glenohumeral centre is at the clamped case's shoulder_position_m
  [-0.05, 0.22, 0.60] (cases/collective_left_p50.yaml, an EXAMPLE cockpit layout) in the torso's
  seated static equilibrium in gravity without the arm
  (pilotsim.stages.wholebody.attachment_point_for_seated_position; checked in tests/test_compose.py).
compose:
  torso: torso_spine_kitazaki1997
  limbs:
    - model: upper_limb_pennestri2007
      side: left
      prefix: l_
      attach: {body: T3, point: gh_left, point_m: [-0.032753785, 0.22, 0.609005156]}
