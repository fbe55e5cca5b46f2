# Test composition (issue 18): a 4-body Pennestri LEFT arm and a 6-body RIGHT limb on one torso.
# Attachment points as in the shipped pilots (pilot_torso_two_arms / pilot_torso_two_arms_6body).
name: pilot_mixed_limbs
description: Seated torso with a 4-body left arm (collective) and a 6-body right limb (cyclic).
compose:
  torso: torso_spine_kitazaki1997
  limbs:
    - model: upper_limb_pennestri2007
      side: left
      prefix: l_
      attach: {body: T3, point: gh_left, point_m: [-0.032753785, 0.22, 0.609005156]}
      grip: left
    - model: upper_limb_6body_seth2019
      side: right
      prefix: r_
      attach: {body: T3, point: sc_right, point_m: [0.015163055, -0.09435, 0.631395477]}
      grip: right
