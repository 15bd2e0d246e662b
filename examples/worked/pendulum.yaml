# A pendulum driven by a DC motor through a voltage-mode H-bridge: angle, rate and winding
# current, input the bridge voltage (n = 3). Only the angle (encoder) and the rate
# (tachometer) are measured: the C estimates the current from the derivative of the rate,
# and gravity enters that estimate through sin(th), a nonlinear phi_2.
name: pendulum
description: Motor-driven pendulum tracking a sine, current estimated from the measured motion
parameters: {J: 0.01, mgl: 0.981, b: 0.01, kt: 0.05, ke: 0.05, R: 1.0, Lm: 0.01}
states: [th, w, i]
input: V
dynamics:
  th: w
  w: (kt*i - mgl*sin(th) - b*w)/J
  i: (V - R*i - ke*w)/Lm
reference: 0.3 + 0.2*sin(3*t)  # rad: one period is 2.09 s
units: {th: rad, w: rad/s, i: A, V: V, J: kg m^2, mgl: N m, b: N m s/rad, kt: N m/A, ke: V s/rad, R: ohm, Lm: H}
controller:
  coordinates: chain
  poles: [-1, -1, -1]          # K from a triple root at -1; ell sets the speed
  tau: -0.1                    # in (-1/3, 0]
  ell: 40
  rate_hz: 1000
  scalar: double
  u_limits: [-24.0, 24.0]      # V: the bridge's supply
sensors:
  measured: [th, w]
  estimator: levant            # robust exact differentiator of w, for the current
  lipschitz: 20000             # rad/s^3, a bound on |w''|: 24 V / Lm is 2400 A/s, 12000 rad/s^3 of w''
simulation:
  duration: 2.1                # one period of the reference
  x0: [0.3, 0.0, 0.0]          # on the reference's angle, at rest
