# The SEA with the motor force entering with a negative sign (dq_m' = (-F_m - ...)/m_m),
# e.g. an inverted amplifier: g_4 < 0, so G < 0 and the law's gain ell^n / G carries the sign.
name: neg_input
description: SEA with a negative input gain (chain coordinates)
parameters: {m_m: 2.2e-6, m_l: 4.0e-6, k: 0.14, b_m: 1.0e-3, b_l: 1.0e-3}
states: [q_l, dq_l, q_m, dq_m]
input: F_m
dynamics:
  q_l: dq_l
  dq_l: k/m_l*(q_m - q_l) - b_l/m_l*dq_l
  q_m: dq_m
  dq_m: (-F_m - k*(q_m - q_l) - b_m*dq_m)/m_m
reference: 0.5*sin(5*t)
controller:
  coordinates: chain
  poles: [-1, -1, -1, -1]
  tau: -0.1
  ell: 200
  u_limits: [-1.0, 1.0]
simulation:
  duration: 2.0
