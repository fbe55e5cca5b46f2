# Seated pilot: torso/spine + BOTH 6-body upper limbs with their full muscle set (65 muscles each:
# Seth 2019 shoulder + forearm and wrist muscles, models/upper_limb_6body_seth2019_full.yaml,
# issue 15), left hand on the collective, right hand on the cyclic. Otherwise identical to
# pilot_torso_two_arms_6body (same attachment points and FLAGGED choices). Composed at load time by
# pilotsim.model.compose (docs/fullpilot_assembly.md).
name: pilot_torso_two_arms_6body_full
description: >-
  Seated torso/spine with the full-muscle 6-body (Seth 2019 + forearm/wrist) LEFT limb (collective) and RIGHT limb (cyclic),
  sternoclavicular joints and scapulothoracic bushings on T3.
citation: "LIMBS: see upper_limb_6body_seth2019_full (Seth A et al. 2019, PLoS ONE 14(11):e0224984)."
notes: >-
  Every 'base' (thorax) reference of the limb file goes onto T3: the sternoclavicular joint, the
  scapulothoracic bushing (parent and position), the thorax-side muscle origins and the thorax
  markers. FLAGGED modelling choice: T3 as the body carrying the manubrium; the torso model has no
  sternum/rib cage, and the 4-body pilot uses the same body, so that the two limb models are
  compared on the same carrier. Attachment points sc_left / sc_right: the SC joints are at the
  arm-only 6-body cases' shoulder_position_m ([-0.002466, +-0.09435, 0.623192],
  cases/*_6body.yaml) in the torso's seated equilibrium without the limbs (checked in
  tests/test_compose.py). FLAGGED: these SC points are 9.4 cm from the mid-sagittal plane (the
  4-body cases' glenohumeral centres 0.44 m apart with Seth's clavicle and scapula), where the
  Seth thorax has them about 2.5 cm from the incisura jugularis.
compose:
  torso: torso_spine_kitazaki1997
  limbs:
    - model: upper_limb_6body_seth2019_full
      side: left
      prefix: l_
      attach: {body: T3, point: sc_left, point_m: [0.015163055, 0.09435, 0.631395477]}
      grip: left
    - model: upper_limb_6body_seth2019_full
      side: right
      prefix: r_
      attach: {body: T3, point: sc_right, point_m: [0.015163055, -0.09435, 0.631395477]}
      grip: right
