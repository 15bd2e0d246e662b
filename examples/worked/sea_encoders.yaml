# The series elastic actuator of sea.yaml as its firmware sees it: two quadrature encoders
# and nothing else. The link encoder has 1024 lines (4096 counts per turn, 1.534 mrad a
# count), the motor encoder 2048 (7.67e-4 rad a count); the C differences them for the
# velocities, low-passed at 50 Hz. The true motor has 5 mN m of Coulomb friction.
name: sea
description: Series elastic actuator, link position tracking from two quantised encoders
parameters: {m_m: 2.2e-6, m_l: 4.0e-6, k: 0.14, b_m: 1.0e-3, b_l: 1.0e-3}
states: [q_l, dq_l, q_m, dq_m]
input: F_m
dynamics:
  q_l: dq_l
  dq_l: k/m_l*(q_m - q_l) - b_l/m_l*dq_l
  q_m: dq_m
  dq_m: (F_m - k*(q_m - q_l) - b_m*dq_m)/m_m
reference: 0.5*sin(5*t)        # rad: one period is 1.26 s
units: {q_l: rad, dq_l: rad/s, q_m: rad, dq_m: rad/s, F_m: N m, k: N m/rad, b_m: N m s/rad, b_l: N m s/rad,
        m_m: kg m^2, m_l: kg m^2}
controller:
  coordinates: chain
  poles: [-1, -1, -1, -1]
  tau: -0.1
  ell: 200
  rate_hz: 1000
  scalar: double
  u_limits: [-1.0, 1.0]
sensors:
  measured: [q_l, q_m]         # y[0] = q_l, y[1] = q_m of sea_step_meas
  estimator: difference
  cutoff_hz: 50
simulation:
  duration: 1.26               # one period of the reference
  quantize: {q_l: 1.534e-3, q_m: 7.67e-4}   # rad per count of each encoder
  disturbance:
    dq_m: -0.005*tanh(dq_m/0.1)/m_m         # Coulomb friction, smoothed over +-0.1 rad/s
