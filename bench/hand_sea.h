/* Hand-written SEA finite-time tracking law (bench baseline, issue 5).
 *
 * Exactly the law the generator emits for sea.yaml (chain coordinates, poles -1,
 * tau -0.1, ell 200, 1 kHz, u in [-1, 1], reference 0.5 sin(5 t)), written from
 * docs/mathematics.md (the generators and the law) by hand, with the constants of the YAML fixed at compile time.
 * Same API shape as the generated sea.h so the same harnesses drive it:
 * hand_sea_init, hand_sea_set_tick, hand_sea_step.
 *
 * Scalar type: double by default, float with -DHAND_SEA_FLOAT.
 * Ablations (bench/step_cost.py measures them to explain the generated code's cost):
 *   -DHAND_SEA_CHECK_FINITE    non-finite x or u -> u = 0 clamped, return 2, as sea_step does;
 *   -DHAND_SEA_RUNTIME_PARAMS  gains, exponents, weights and limits read from the instance
 *                              (set by hand_sea_init) instead of compile-time literals.
 */
#ifndef HAND_SEA_H
#define HAND_SEA_H

#include <stdint.h>

#define HAND_SEA_N       4
#define HAND_SEA_RATE_HZ 1000

#ifdef HAND_SEA_FLOAT
typedef float hand_sea_real;
#else
typedef double hand_sea_real;
#endif

typedef struct {
#ifdef HAND_SEA_RUNTIME_PARAMS
    hand_sea_real k[HAND_SEA_N], p[HAND_SEA_N], w[HAND_SEA_N];
    hand_sea_real gain, u_min, u_max;
#endif
    uint64_t tick;
} hand_sea_ctrl;

int hand_sea_init(hand_sea_ctrl *c); /* 0, like <name>_init accepting its defaults */
void hand_sea_set_tick(hand_sea_ctrl *c, uint64_t tick);
/* u for the current tick from the measured state x, then tick += 1; returns 0
 * (2 for a non-finite x or u with HAND_SEA_CHECK_FINITE). */
int hand_sea_step(hand_sea_ctrl *c, const hand_sea_real x[HAND_SEA_N], hand_sea_real *u);

#endif /* HAND_SEA_H */
