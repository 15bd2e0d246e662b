# A chain gain of negative sign (q_l' = -dq_l: the link angle counted the other way):
# g_1 < 0, so the chain weights c_2.. and G are negative; the law is the same formula.
name: neg_chain
description: SEA with a negative chain gain (chain coordinates)
parameters: {m_m: 2.2e-6, m_l: 4.0e-6, k: 0.14, b_m: 1.0e-3, b_l: 1.0e-3}
states: [q_l, dq_l, q_m, dq_m]
input: F_m
dynamics:
  q_l: -dq_l
  dq_l: k/m_l*(q_m + q_l) - b_l/m_l*dq_l
  q_m: dq_m
  dq_m: (F_m - k*(q_m + q_l) - b_m*dq_m)/m_m
reference: 0.5*sin(5*t)
controller:
  coordinates: chain
  poles: [-1, -1, -1, -1]
  tau: -0.1
  ell: 200
  u_limits: [-1.0, 1.0]
simulation:
  duration: 2.0
