# Integer powers above 8 and a reference through zero at t = 0: the jets of x^9 and x^12
# are products (no 1/x*_1 factor, which is 1/0 at tick 0), so x*, u* are finite there.
name: high_power
description: Chain with x1^9 and x1^12 terms, reference 0 at t = 0
parameters: {a: 0.4, b: 0.2}
states: [x1, x2, x3]
input: u
dynamics:
  x1: x2
  x2: x3 + a*x1**9 - b*x1**12
  x3: 2*u + b*sqrt(1 + x2**2)
reference: 0.3*sin(2*t)
controller:
  poles: [-2, -2, -2]
  tau: -0.1
  ell: 3
simulation:
  duration: 1.0
