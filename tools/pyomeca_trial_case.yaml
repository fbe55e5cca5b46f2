# The shared real trial (../shared/reference/emg/pyomeca_markers_analogs.c3d, pyomeca test data,
# Apache-2.0): a right-arm box-handling task, NOT a collective task. Used by
# tests/test_track_chain.py::test_the_real_trial and tools/measure_real_trial.py (docs/recordings.md).
# The shoulder position is an EXAMPLE (mirror of the default case's); the registration puts the
# recorded acromion on the model's acromion, so the shoulder position only moves the seat origin.
name: pyomeca_trial
description: Right arm (4-body model, free) on the shared pyomeca box-handling trial
model: upper_limb_pennestri2007
side: right
pilot: {sex: male}
shoulder_position_m: [-0.05, -0.22, 0.60]
activation: {objective: min_norm, shoulder_reserve: false}
recording:
  file: ../../shared/reference/emg/pyomeca_markers_analogs.c3d
  markers: {ACRO_tip: acromion, EPICl: lateral_elbow, STYLu: medial_wrist, STYLr: lateral_wrist}
  registration:
    method: thorax
    thorax: {IJ: STER, C7: T1, PX: XIPH, T8: T10}
    points: {ACRO_tip: acromion}
    per_frame: true
  scaling:
    segments:
      - {recorded: [EPICl, STYLr], model: [lateral_elbow, lateral_wrist]}
      - {recorded: [EPICl, STYLu], model: [lateral_elbow, medial_wrist]}
  emg:
    Delt_ant: [DeltoidAnterior]
    Delt_med: [DeltoidMiddle]
    Delt_post: [Deltoid]
    Biceps: [BicepsBrachii1, BicepsBrachii2]
    Triceps: [TricepsBrachii1, TricepsBrachii2]
    Supra: [Supraspinatus]
    Infra: [Infraspinatus]
    Pec: [PectoralisMajor]
    Gd_dors: [LatissimusDorsi]
    Trap_sup: [Trapezius]
  tlam_variants:
    forearm: {tlam_level: 0.5, tlam_weights: {forearm: 3.0}}
