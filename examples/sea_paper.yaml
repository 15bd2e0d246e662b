# The paper's literal eq. (15) design: K = [0.5, 0.01, 0.1, 0.01], ell = 1, in
# physical coordinates. At 1 kHz with the nominal SEA this loop is NOT stable
# (docs/mathematics.md, stability: ZOH spectral radius about 3); `ftcgen check` says so. The output
# limit keeps the simulated loop bounded.
name: sea_paper
description: SEA with the paper's printed gains (physical coordinates, eq. 15)
parameters: {m_m: 2.2e-6, m_l: 4.0e-6, k: 0.14, b_m: 1.0e-3, b_l: 1.0e-3}
states: [q_l, dq_l, q_m, dq_m]
input: F_m
dynamics:
  q_l: dq_l
  dq_l: k/m_l*(q_m - q_l) - b_l/m_l*dq_l
  q_m: dq_m
  dq_m: (F_m - k*(q_m - q_l) - b_m*dq_m)/m_m
reference: 0.5
units: {q_l: rad, dq_l: rad/s, q_m: rad, dq_m: rad/s, F_m: N m, k: N m/rad, b_m: N m s/rad, b_l: N m s/rad,
        m_m: kg m^2, m_l: kg m^2}
controller:
  coordinates: physical
  K: [0.5, 0.01, 0.1, 0.01]
  tau: -0.1
  ell: 1
  rate_hz: 1000
  scalar: double
  u_limits: [-0.5, 0.5]
simulation:
  duration: 1.0
