# The antagonist lever of models/lever_antagonist.yaml with bent paths (issue 15, analytic check
# case, no physiological data): each muscle runs from its cockpit origin over a via point fixed in
# the cockpit and a via point on the lever to the lever tip, so every kind of segment occurs
# (base-base, base-lever, lever-lever). F0 and V0 as in lever_antagonist; L0 is the path length in
# the reference posture (0.403189 m, x = l/L0 = 1, as the two-point case).
name: lever_via
description: Two antagonist Hill muscles (Pennestri 2007 law) with via points on a bare lever; check case.
citation: "Muscle law: Pennestri E, Stefanelli R, Valentini PP, Vita L (2007) J Biomech 40(6):1350-1361."
muscles:
  - name: upper
    origin: {body: base, point_m: [0.35, 0.0, 0.30]}
    via:
      - {body: base, point_m: [0.42, 0.0, 0.12]}
      - {body: inceptor, point_m: [0.30, 0.0, 0.02]}
    insertion: {body: inceptor, point_m: [0.35, 0.0, 0.0]}
    F0_N: 500.0
    L0_m: 0.403189
    V0_m_s: 2.5
  - name: lower
    origin: {body: base, point_m: [0.35, 0.0, -0.30]}
    via:
      - {body: base, point_m: [0.42, 0.0, -0.12]}
      - {body: inceptor, point_m: [0.30, 0.0, -0.02]}
    insertion: {body: inceptor, point_m: [0.35, 0.0, 0.0]}
    F0_N: 500.0
    L0_m: 0.403189
    V0_m_s: 2.5
