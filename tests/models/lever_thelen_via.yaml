# tests/models/lever_thelen.yaml's Thelen muscles on the via-point paths of tests/models/lever_via.yaml
# (issue 15, check case): Lts lengthened by the extra path length (0.103189 m).
name: lever_thelen_via
description: Two antagonist Hill muscles (Pennestri 2007 law) with via points on a
  bare lever; check case.
citation: 'Muscle law: Pennestri E, Stefanelli R, Valentini PP, Vita L (2007) J Biomech
  40(6):1350-1361.'
muscles:
- name: upper
  origin:
    body: base
    point_m:
    - 0.35
    - 0.0
    - 0.3
  via:
  - body: base
    point_m:
    - 0.42
    - 0.0
    - 0.12
  - body: inceptor
    point_m:
    - 0.3
    - 0.0
    - 0.02
  insertion:
    body: inceptor
    point_m:
    - 0.35
    - 0.0
    - 0.0
  F0_N: 500.0
  law: thelen2003
  hill:
    Lopt_m: 0.11
    Lts_m: 0.293189
    pennation_deg: 10.0
    vmax_Lopt_s: 10.0
    tendon: rigid
- name: lower
  origin:
    body: base
    point_m:
    - 0.35
    - 0.0
    - -0.3
  via:
  - body: base
    point_m:
    - 0.42
    - 0.0
    - -0.12
  - body: inceptor
    point_m:
    - 0.3
    - 0.0
    - -0.02
  insertion:
    body: inceptor
    point_m:
    - 0.35
    - 0.0
    - 0.0
  F0_N: 500.0
  law: thelen2003
  hill:
    Lopt_m: 0.1
    Lts_m: 0.298189
    pennation_deg: 0.0
    vmax_Lopt_s: 10.0
    tendon: compliant
    curves:
      eps0T: 0.04
