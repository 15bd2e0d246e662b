/* Hand-written SEA finite-time tracking law: see hand_sea.h.
 *
 * What a firmware engineer writes from the paper: the reference and its four
 * derivatives from one sin/cos pair of t = tick / rate (the obvious way: it loses
 * precision after hours in float, unlike the generated exact phase), the SEA
 * closed forms of the generators (docs/mathematics.md) for x* and F*, the chain-coordinate errors, four
 * signed powers through libm pow, and the output clamp. No parameter struct and
 * no non-finite input check: every constant is a compile-time literal.
 */
#include <math.h>

#include "hand_sea.h"

typedef hand_sea_real real;

#ifdef HAND_SEA_FLOAT
#define R(x) x##f
#define SIN sinf
#define COS cosf
#define POW powf
#else
#define R(x) x
#define SIN sin
#define COS cos
#define POW pow
#endif

/* Plant (the paper's SEA, nominal; docs/mathematics.md, stability). */
#define M_M R(2.2e-6)
#define M_L R(4.0e-6)
#define K_S R(0.14)
#define B_M R(1.0e-3)
#define B_L R(1.0e-3)

/* Controller: K from (s + 1)^4 = s^4 + 4 s^3 + 6 s^2 + 4 s + 1, k1 = constant term. */
#define K1  R(1.0)
#define K2  R(4.0)
#define K3  R(6.0)
#define K4  R(4.0)
#define TAU R(-0.1)
#define ELL R(200.0)
#define U_MIN R(-1.0)
#define U_MAX R(1.0)
#define DT  R(0.001) /* 1 / rate */

/* p_i = (1 + n tau) / (1 + (i - 1) tau), n = 4 */
#define P1 ((R(1.0) + R(4.0) * TAU) / R(1.0))
#define P2 ((R(1.0) + R(4.0) * TAU) / (R(1.0) + TAU))
#define P3 ((R(1.0) + R(4.0) * TAU) / (R(1.0) + R(2.0) * TAU))
#define P4 ((R(1.0) + R(4.0) * TAU) / (R(1.0) + R(3.0) * TAU))

/* Chain coordinates: g = (1, k/m_l, 1, 1/m_m), c = (1, 1, k/m_l, k/m_l), G = k/(m_l m_m).
 * z_i = c_i (x_i - x*_i) / ell^(i-1), u = ell^4 v / G + F*. */
#define W2 (R(1.0) / ELL)
#define W3 ((K_S / M_L) / (ELL * ELL))
#define W4 ((K_S / M_L) / (ELL * ELL * ELL))
#define GAIN ((ELL * ELL * ELL * ELL) * (M_L * M_M / K_S))

/* sig(a)^p = sign(a) |a|^p, sig(0)^p = 0 */
static real spow(real a, real p)
{
    if (a > R(0.0)) {
        return POW(a, p);
    }
    if (a < R(0.0)) {
        return -POW(-a, p);
    }
    return R(0.0);
}

#ifdef HAND_SEA_RUNTIME_PARAMS
#define PK(i) c->k[i]
#define PP(i) c->p[i]
#define PW(i) c->w[i]
#define PGAIN c->gain
#define PU_MIN c->u_min
#define PU_MAX c->u_max
#else
static const real k_[HAND_SEA_N] = {K1, K2, K3, K4};
static const real p_[HAND_SEA_N] = {P1, P2, P3, P4};
static const real w_[HAND_SEA_N] = {R(1.0), W2, W3, W4};
#define PK(i) k_[i]
#define PP(i) p_[i]
#define PW(i) w_[i]
#define PGAIN GAIN
#define PU_MIN U_MIN
#define PU_MAX U_MAX
#endif

int hand_sea_init(hand_sea_ctrl *c)
{
#ifdef HAND_SEA_RUNTIME_PARAMS
    c->k[0] = K1;
    c->k[1] = K2;
    c->k[2] = K3;
    c->k[3] = K4;
    c->p[0] = P1;
    c->p[1] = P2;
    c->p[2] = P3;
    c->p[3] = P4;
    c->w[0] = R(1.0);
    c->w[1] = W2;
    c->w[2] = W3;
    c->w[3] = W4;
    c->gain = GAIN;
    c->u_min = U_MIN;
    c->u_max = U_MAX;
#endif
    c->tick = 0u;
    return 0;
}

static real clamp(const hand_sea_ctrl *c, real v)
{
    (void)c;
    if (v < PU_MIN) {
        return PU_MIN;
    }
    if (v > PU_MAX) {
        return PU_MAX;
    }
    return v;
}

void hand_sea_set_tick(hand_sea_ctrl *c, uint64_t tick)
{
    c->tick = tick;
}

int hand_sea_step(hand_sea_ctrl *c, const real x[HAND_SEA_N], real *u)
{
    const real t = (real)c->tick * DT;
    const real s = SIN(R(5.0) * t);
    const real co = COS(R(5.0) * t);
    real out;
#ifdef HAND_SEA_CHECK_FINITE
    if (!(isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]) && isfinite(x[3]))) {
        *u = clamp(c, R(0.0));
        c->tick += 1u;
        return 2;
    }
#endif
    /* q_ref = 0.5 sin(5 t) and its derivatives */
    const real r0 = R(0.5) * s;
    const real r1 = R(2.5) * co;
    const real r2 = R(-12.5) * s;
    const real r3 = R(-62.5) * co;
    const real r4 = R(312.5) * s;
    /* docs/mathematics.md, the generators, SEA closed forms */
    const real xs1 = r0;
    const real xs2 = r1;
    const real xs3 = (M_L / K_S) * (r2 + (K_S / M_L) * r0 + (B_L / M_L) * r1);
    const real xs4 = (M_L / K_S) * (r3 + (K_S / M_L) * r1 + (B_L / M_L) * r2);
    const real dxs4 = (M_L / K_S) * (r4 + (K_S / M_L) * r2 + (B_L / M_L) * r3);
    const real fs = M_M * (dxs4 + (K_S / M_M) * (xs3 - xs1) + (B_M / M_M) * xs4);
    /* docs/mathematics.md, the law */
    const real v = -(PK(0) * spow(PW(0) * (x[0] - xs1), PP(0)) + PK(1) * spow(PW(1) * (x[1] - xs2), PP(1))
                     + PK(2) * spow(PW(2) * (x[2] - xs3), PP(2)) + PK(3) * spow(PW(3) * (x[3] - xs4), PP(3)));
    out = PGAIN * v + fs;
#ifdef HAND_SEA_CHECK_FINITE
    if (!isfinite(out)) {
        *u = clamp(c, R(0.0));
        c->tick += 1u;
        return 2;
    }
#endif
    out = clamp(c, out);
    *u = out;
    c->tick += 1u;
    return 0;
}
