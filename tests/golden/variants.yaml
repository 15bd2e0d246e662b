# The golden records: one folder per variant below, holding every file the
# pipeline emits for it (the controller, and the true plant where the model has a
# closed-loop run). `make regen` rewrites the folders; tests/codegen/test_golden.py
# fails while any of them is stale. Paths are relative to the repository root.
sea:                {model: sea.yaml, set: []}
sea_float:          {model: sea.yaml, set: [controller.scalar=float]}
sea_fast:           {model: sea.yaml, set: [controller.spow=fast]}
sea_float_fast:     {model: sea.yaml, set: [controller.scalar=float, controller.spow=fast]}
sea_recurrence:     {model: sea.yaml, set: [controller.trig=recurrence]}
sea_float_fast_recurrence: {model: sea.yaml, set: [controller.scalar=float, controller.spow=fast, controller.trig=recurrence]}
sea_external:       {model: sea.yaml, set: [reference=external]}
sea_float_external: {model: sea.yaml, set: [reference=external, controller.scalar=float]}
sea_setpoint:       {model: sea.yaml, set: [reference=0.5, controller.tau=0]}
sea_paper_physical: {model: examples/sea_paper.yaml, set: []}
sea_paper_physical_float: {model: examples/sea_paper.yaml, set: [controller.scalar=float]}
flexible_joint:     {model: examples/flexible_joint.yaml, set: []}
double_integrator:  {model: examples/double_integrator.yaml, set: []}
chain6:             {model: tests/models/chain6.yaml, set: []}
chain6_float_fast_recurrence: {model: tests/models/chain6.yaml, set: [controller.scalar=float, controller.spow=fast, controller.trig=recurrence]}
pure_chain3:        {model: tests/models/pure_chain3.yaml, set: []}
# Encoder-only (sensors:): sea.yaml itself is difference; the rest cover the other estimator, float, the
# fast power and recurrence trig, and the n = 3 example whose current estimate goes through sin(th).
sea_full_state:     {model: sea.yaml, set: [sensors=null]}
sea_levant_float_fast: {model: sea.yaml, set: [sensors.estimator=levant, sensors.cutoff_hz=null, "sensors.lipschitz={q_l: 1000, q_m: 10000}", controller.scalar=float, controller.spow=fast]}
pendulum_drive:     {model: examples/pendulum_drive.yaml, set: []}
pendulum_drive_float_fast_recurrence: {model: examples/pendulum_drive.yaml, set: [controller.scalar=float, controller.spow=fast, controller.trig=recurrence]}
# spow: fast16 (the float power at 2^-16), with the recurrence too
sea_float_fast16:   {model: sea.yaml, set: [controller.scalar=float, controller.spow=fast16]}
sea_float_fast16_recurrence: {model: sea.yaml, set: [controller.scalar=float, controller.spow=fast16, controller.trig=recurrence]}
# controller.disturbance (docs/disturbance.md): integral action, and the observer in float
sea_integral:       {model: sea.yaml, set: [controller.disturbance=integral]}
sea_float_observer: {model: sea.yaml, set: [controller.scalar=float, controller.disturbance=observer]}
# The drive features (docs/c-api.md, drive features): the slew limit and the following-error trip, float
sea_float_drive:    {model: sea.yaml, set: [controller.scalar=float, controller.u_rate_limit=20, "controller.following_error={limit: 0.05, time: 0.02}"]}
