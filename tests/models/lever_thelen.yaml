# The antagonist lever of models/lever_antagonist.yaml with Thelen 2003 Hill muscles (issue 15,
# check case, no physiological data): the upper muscle has a rigid tendon and 10 deg pennation,
# the lower a compliant tendon; the curve constants are the Thelen 2003 defaults (lower: an
# explicit eps0T to exercise the key). Lopt/Lts are chosen so that both fibres are near their
# optimal length at the lever's reference position (musculotendon length 0.30 m).
name: lever_thelen
description: Two antagonist Thelen 2003 Hill muscles (rigid and compliant tendon) on a bare lever; check case.
citation: "Muscle law: Thelen DG (2003) J Biomech Eng 125(1):70-77."
muscles:
  - name: upper
    origin: {body: base, point_m: [0.35, 0.0, 0.30]}
    insertion: {body: inceptor, point_m: [0.35, 0.0, 0.0]}
    F0_N: 500.0
    law: thelen2003
    hill: {Lopt_m: 0.11, Lts_m: 0.19, pennation_deg: 10.0, vmax_Lopt_s: 10.0, tendon: rigid}
  - name: lower
    origin: {body: base, point_m: [0.35, 0.0, -0.30]}
    insertion: {body: inceptor, point_m: [0.35, 0.0, 0.0]}
    F0_N: 500.0
    law: thelen2003
    hill: {Lopt_m: 0.10, Lts_m: 0.195, pennation_deg: 0.0, vmax_Lopt_s: 10.0, tendon: compliant,
           curves: {eps0T: 0.04}}
