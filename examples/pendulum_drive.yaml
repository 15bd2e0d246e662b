# A pendulum driven by a DC motor through a voltage-mode H-bridge (no current
# sensor): angle, rate, current, input voltage (n = 3). The encoder gives the angle
# and a tachometer the rate; the C estimates the current from the derivative of the
# rate, (D_rate - phi_2(angle, rate)) / g_2, and phi_2 holds the gravity term sin(th):
# the estimate goes through a nonlinear phi (docs/mathematics.md, the estimator).
name: pendulum_drive
description: Motor-driven pendulum, voltage drive, current estimated from the measured motion
parameters: {J: 0.01, mgl: 0.981, b: 0.01, kt: 0.05, ke: 0.05, R: 1.0, Lm: 0.01}
states: [th, w, i]
input: V
dynamics:
  th: w
  w: (kt*i - mgl*sin(th) - b*w)/J
  i: (V - R*i - ke*w)/Lm
reference: 0.3 + 0.2*sin(3*t)
controller:
  coordinates: chain
  closed_loop_poles: [-50, -70, -200]  # rad/s, of the tau = 0 loop linearised at the origin
  tau: -0.1
  ell: 1
  rate_hz: 1000
  scalar: double
  u_limits: [-24.0, 24.0]
sensors:
  measured: [th, w]
  estimator: levant
  lipschitz: 20000      # rad/s^3, a bound on |w''|: V/Lm = 2400 A/s of current slope is 12000 rad/s^3 of w''
simulation:
  duration: 3.0
  x0: [0.3, 0.0, 0.0]
