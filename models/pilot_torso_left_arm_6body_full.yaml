# Seated pilot: torso/spine + the LEFT 6-body upper limb with its full muscle set (65 muscles:
# Seth 2019 shoulder + forearm and wrist muscles, models/upper_limb_6body_seth2019_full.yaml,
# issue 15), left hand on the collective. Composed at load time by pilotsim.model.compose
# (docs/model_format.md, docs/fullpilot.md "Full 6-body limb in the seated pilot").
name: pilot_torso_left_arm_6body_full
description: >-
  Seated torso/spine with the full-muscle 6-body (Seth 2019 + forearm/wrist) LEFT limb on the
  collective, sternoclavicular joint and scapulothoracic bushing on T3.
citation: "LIMB: see upper_limb_6body_seth2019_full (Seth A et al. 2019, PLoS ONE 14(11):e0224984; Holzbaur 2005)."
notes: >-
  Same carrier and attachment as pilot_torso_two_arms_6body (its left limb): every 'base'
  (thorax) reference of the limb file goes onto T3, SC point sc_left at the arm-only 6-body
  cases' shoulder_position_m in the torso's seated equilibrium without the limbs. FLAGGED
  modelling choices are those of pilot_torso_two_arms_6body (T3 as the manubrium; SC joints
  9.4 cm from the mid-sagittal plane).
compose:
  torso: torso_spine_kitazaki1997
  limbs:
    - model: upper_limb_6body_seth2019_full
      side: left
      prefix: l_
      attach: {body: T3, point: sc_left, point_m: [0.015163055, 0.09435, 0.631395477]}
      grip: left
