# Lever position x reflex position gain x collective layout on the default arm.
# Each combination is one case (overrides of a base case); results in results/batch/positions_kp.
# The two collectives are two cockpit layouts, not a preset swap: the heavy long lever (0.800 m)
# pivots 0.8 m behind the grip (collective_left_p50_heavy.yaml), so that the grip is where the
# light lever (0.350 m, collective_left_p50.yaml) puts it. Setting inceptor.preset=heavy on the
# light case keeps the light lever's pivot and moves the grip 0.45 m out of the arm's reach.
# impedance.positions_pct is set to a single position per case so that position is a grid axis.
base: [../collective_left_p50.yaml, ../collective_left_p50_heavy.yaml]
name: poskp
grid:
  impedance.positions_pct: [[10.0], [50.0], [90.0]]
  reflex.kp: [0.8, 2.0]
analysis: impedance
output: results/batch/positions_kp
