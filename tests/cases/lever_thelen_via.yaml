# cases/lever_antagonist.yaml with the Thelen 2003 muscles of tests/models/lever_thelen_via.yaml (issue 15).
name: lever_thelen_via
model: ../models/lever_thelen_via.yaml
shoulder_position_m: [0.0, 0.0, 0.0]
gravity_m_s2: [0.0, 0.0, 0.0]
inceptor:
  kind: collective
  pivot_m: [0.0, 0.0, 0.0]
  length_m: 0.35
  mass_kg: 1.2
  elevation_at_zero_deg: 0.0
  stiffness_n_m_rad: 48.3611
  damping_n_m_s_rad: 0.0
  travel_deg: [-10.0, 10.0]
  position_pct: 50.0
  spring_neutral_pct: 50.0
muscle_activation: {upper: 0.2, lower: 0.2}
reflex: {enabled: false}
impedance: {positions_pct: [50.0]}
