# A torque-driven pendulum whose actuator saturates at +-2 N m (u_limits): the loop the
# design check must judge by its closed-loop run, not by its linearisation alone. The
# fastest Bessel pattern the 1 kHz rate allows (poles near -966 +- 558j rad/s) is
# linearly stable but pins u at the limits (a bang-bang limit cycle); tests/design/test_loopcheck.py.
name: pendulum_limits
parameters: {g: 9.81, L: 0.5, b: 0.1, m: 1.0}
states: [th, w]
input: u
dynamics:
  th: w
  w: -(g/L)*sin(th) - b*w + u/(m*L**2)
reference: 0.2 + 0.1*sin(3*t)
controller:
  closed_loop_poles: [-20, -30]
  tau: -0.1
  ell: 1
  rate_hz: 1000
  u_limits: [-2, 2]
simulation:
  duration: 1.0
