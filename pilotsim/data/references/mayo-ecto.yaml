# Mayo 1989, second body type (label 'ectomorphic' INFERRED, see verified:):
# seat vertical acceleration -> hand vertical acceleration.
name: mayo-ecto
citation: >-
  Mayo, J. R. (1989). The involuntary participation of a human pilot in a helicopter
  collective control loop. 15th European Rotorcraft Forum, Amsterdam, paper 81.
status: verified coefficients, inferred label
kind: hand_acceleration_ratio
input: {quantity: seat vertical acceleration, units: m/s^2}
output: {quantity: hand vertical acceleration (absolute), units: m/s^2}
# H(s) = (b1 s + b0) / (s^2 + a1 s + a0), descending powers of s; H(0) = 1 (b0 = a0).
num: [5.19, 452.3]
den: [1.0, 13.7, 452.3]
verified: >-
  Coefficients as transcribed in pilotsim's docs (docs/methods.md section 7, citing
  Mayo 1989). The body-type label 'ectomorphic' is INFERRED (Mayo gives two body types and the
  other one is the mesomorphic); it has not been checked against the paper. Check: f_n =
  sqrt(452.3)/(2 pi) = 3.385 Hz, zeta = 13.7/(2 sqrt(452.3)) = 0.322.
params:
  alpha_rad_s: [-0.05, -0.1]
  axis_sign: 1
