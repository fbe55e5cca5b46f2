# Parham et al. 1991, V-22 pilot-in-the-loop lateral stick model. NO COEFFICIENTS SHIPPED.
name: parham-lateral
citation: >-
  Parham, T., Popelka, D., Miller, D. G., Froebel, A. T. (1991). V-22 pilot-in-the-loop
  aeroelastic stability analysis. American Helicopter Society 47th Annual Forum, Phoenix, AZ.
status: supply coefficients
kind: null   # to be set with the coefficients: lever_rotation or hand_acceleration_ratio
input: {quantity: cockpit lateral acceleration, units: m/s^2}
output: {quantity: lateral stick (cyclic) motion, units: see the paper}
verified: >-
  Registry entry only. The coefficients of this model are not available to pilotsim (docs/methods.md
  section 7) and must not be invented. To use it, copy this file, add num/den (descending powers
  of s) or zeros/poles/gain from the paper with a verified: note saying where they were read, set
  kind, remove 'status: supply coefficients', and load the copy by path (or give it inline as a
  user reference in a case file).
# Parham's lateral axis points the opposite way to pilotsim's y (left): 180 deg shift, i.e.
# pass sign=axis_sign to to_lever_rotation.
params:
  axis_sign: -1
