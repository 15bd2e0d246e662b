# Single-link arm with a flexible joint and gravity (Spong's model), link first:
# q1' = dq1, dq1' = -(M g L / I) sin(q1) - (k / I)(q1 - q2), q2' = dq2,
# dq2' = (k / J)(q1 - q2) + u / J.  The sin(q1) term is a nonlinear phi_2.
name: flexible_joint
description: Flexible-joint single-link arm with gravity
parameters: {M: 0.5, g: 9.81, L: 0.3, I: 0.02, J: 0.005, k: 20.0}
states: [q1, dq1, q2, dq2]
input: u
dynamics:
  q1: dq1
  dq1: -(M*g*L/I)*sin(q1) - (k/I)*(q1 - q2)
  q2: dq2
  dq2: (k/J)*(q1 - q2) + u/J
reference: 0.5 + 0.3*sin(2*t)
units: {q1: rad, dq1: rad/s, q2: rad, dq2: rad/s, u: N m, M: kg, g: m/s^2, L: m, I: kg m^2, J: kg m^2, k: N m/rad}
controller:
  coordinates: chain
  closed_loop_poles: [-60, -80, -100, -120]  # rad/s, of the tau = 0 loop linearised at the origin
  tau: -0.1
  ell: 10
  rate_hz: 1000
  scalar: double
  u_limits: [-20.0, 20.0]
simulation:
  duration: 3.0
  x0: [0.5, 0.0, 0.5, 0.0]
