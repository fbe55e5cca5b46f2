# Mayo 1989, mesomorphic pilot: seat vertical acceleration -> hand vertical acceleration.
name: mayo-meso
citation: >-
  Mayo, J. R. (1989). The involuntary participation of a human pilot in a helicopter
  collective control loop. 15th European Rotorcraft Forum, Amsterdam, paper 81.
status: verified
kind: hand_acceleration_ratio
input: {quantity: seat vertical acceleration, units: m/s^2}
output: {quantity: hand vertical acceleration (absolute), units: m/s^2}
# H(s) = (b1 s + b0) / (s^2 + a1 s + a0), descending powers of s; H(0) = 1 (b0 = a0).
num: [4.02, 555.4]
den: [1.0, 13.31, 555.4]
verified: >-
  Coefficients and the 'mesomorphic' body-type label as transcribed in pilotsim's
  docs (docs/methods.md section 7, citing Mayo 1989). Check: f_n = sqrt(555.4)/(2 pi)
  = 3.75 Hz, zeta = 13.31/(2 sqrt(555.4)) = 0.28, as stated there. The paper title is the one used
  in secondary citations of the paper (e.g. the rotorcraft-pilot-coupling literature); the
  original paper was not re-read for this file.
# Conversion to lever rotation (pilotsim.references.to_lever_rotation, docs/methods.md section 7):
# the two integrators of the hand acceleration are replaced by stable real poles [rad/s]
# (the science brief gives no values, docs/methods.md 7; these are pilotsim's defaults, a modelling choice).
params:
  alpha_rad_s: [-0.05, -0.1]
  axis_sign: 1
