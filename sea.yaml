# Series elastic actuator of Zhang et al. (IEEE TIE 2018, Sec. IV), link position
# tracking, in chain coordinates with a design that is stable at 1 kHz.
name: sea
description: Series elastic actuator, link position tracking (chain coordinates)
parameters: {m_m: 2.2e-6, m_l: 4.0e-6, k: 0.14, b_m: 1.0e-3, b_l: 1.0e-3}
states: [q_l, dq_l, q_m, dq_m]
input: F_m
dynamics:
  q_l: dq_l
  dq_l: k/m_l*(q_m - q_l) - b_l/m_l*dq_l
  q_m: dq_m
  dq_m: (F_m - k*(q_m - q_l) - b_m*dq_m)/m_m
reference: 0.5*sin(5*t)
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
sensors:                    # the paper's rig: two encoders, nothing else (docs/mathematics.md, the estimator)
  measured: [q_l, q_m]      # y[0] = q_l, y[1] = q_m of sea_step_meas
  estimator: difference     # the table of BENCHMARKS.md "Encoder-only velocity estimators"
  cutoff_hz: 50             # low-pass: a third less chattering at tau = -0.15, 5x less at tau = 0
simulation:
  duration: 4.0             # substeps: auto (the default) gives 16 for this plant
  disturbance:              # 5 mN m Coulomb friction, smoothed over +-0.1 rad/s of the motor: with
    dq_m: -0.005*tanh(dq_m/0.1)/m_m   # m_m = 2.2e-6 a 1 mrad/s band needs > 1000 RK4 substeps per tick
