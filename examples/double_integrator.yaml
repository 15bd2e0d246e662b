# The simplest member of the model class: x1' = x2, x2' = u / m.
name: double_integrator
description: Unit mass on a frictionless rail (n = 2)
parameters: {m: 1.0}
states: [x1, x2]
input: u
dynamics:
  x1: x2
  x2: u/m
reference: 1.0
units: {x1: m, x2: m/s, u: N, m: kg}
controller:
  coordinates: chain
  poles: [-1, -1]
  tau: -0.2
  ell: 5
  rate_hz: 1000
  scalar: double
simulation:
  duration: 5.0
