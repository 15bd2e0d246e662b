# n = 6 chain with nonlinear phi_i (sin, tanh, exp, squares of lower states), for the tests.
name: chain6
description: Six-state lower-triangular chain with nonlinear phi
parameters: {a: 0.5, b: 0.2, c: 0.3, g2: 2.0, g5: 0.5}
states: [x1, x2, x3, x4, x5, x6]
input: u
dynamics:
  x1: x2 + a*sin(x1)
  x2: g2*x3 + b*x1**2 - c*tanh(x2)
  x3: x4 + a*exp(-x1**2)*x2
  x4: x5 + c*sin(x3)*cos(x1) + b*x3**2
  x5: g5*x6 + b*tanh(x4 - x2)
  x6: 3*u + a*sin(x6) + c*x5*x1
reference: 0.3*sin(2*t) + 0.1*cos(3*t + 0.5)
controller:
  coordinates: chain
  poles: [-1, -1.2, -1.4, -1.6, -1.8, -2]
  tau: -0.05
  ell: 4
  rate_hz: 1000
  scalar: double
simulation:
  duration: 1.0
