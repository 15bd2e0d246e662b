# A mass on a spring with a viscous damper, pushed by a force F: the simplest plant of the
# class (n = 2) with a nonzero phi_2 = -(k x + c v) / m, which the law cancels through u*.
name: msd
description: Mass-spring-damper, position set-point from rest
parameters: {m: 0.5, k: 20.0, c: 0.5}
states: [x, v]
input: F
dynamics:
  x: v
  v: (F - k*x - c*v)/m
reference: 0.1                 # a set-point: 10 cm, reached from x = 0
units: {x: m, v: m/s, F: N, m: kg, k: N/m, c: N s/m}
controller:
  coordinates: chain
  poles: [-1, -1]              # K from the roots of s^2 + k2 s + k1; the speed comes from ell
  tau: -0.2                    # in (-1/2, 0]: the finite-time exponent
  ell: 20                      # the loop is about 20 times faster than the roots of K
  rate_hz: 1000
  scalar: double
  u_limits: [-40.0, 40.0]      # N
simulation:
  duration: 1.0
