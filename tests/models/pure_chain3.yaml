# phi = 0 with gains g_i != 1: chain coordinates put the poles at ell * roots(K).
name: pure_chain3
parameters: {g1: 2.0, g2: 0.5, g3: 3.0}
states: [x1, x2, x3]
input: u
dynamics:
  x1: g1*x2
  x2: g2*x3
  x3: g3*u
reference: 0
controller:
  coordinates: chain
  poles: [-1, -2, -3]
  tau: 0
  ell: 7
