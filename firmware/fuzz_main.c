/* Seeded host fuzz driver for an ftcgen controller (docs/c-api.md), meant to be built with
 * -fsanitize=address,undefined -fno-sanitize-recover=all:
 *
 *   cc -std=c99 -O1 -g <sanitizer flags> -DFUZZ_HEADER='"sea.h"' -DFUZZ_PREFIX=sea \
 *      -DFUZZ_NAME=SEA [-DFUZZ_FLOAT] fuzz_main.c sea.c -lm
 *   ./a.out SEED CALLS
 *
 * It drives _set_params, _set_tick, _step and _step_ref (and _reference, _tick, _init)
 * with random, huge, tiny, subnormal, NaN and Inf values and checks the contract:
 *   - _init accepts the defaults; every return code is OK, EPARAM (set_params only)
 *     or EINPUT (steps only);
 *   - EPARAM leaves the instance byte-for-byte unchanged;
 *   - an accepted parameter set satisfies the documented ranges;
 *   - every u is finite; on OK it lies in [u_min, u_max], on EINPUT it is the safe
 *     value (u_safe clamped into [u_min, u_max]) of the set in use;
 *   - _status agrees with the return code: EINPUT has an x, r or overflow bit, OK none
 *     of the x and r bits;
 *   - both steps advance the tick by exactly one (mod 2^64), set_tick/tick round-trip.
 * Built with -DFUZZ_RATE / -DFUZZ_TRIP (controller.u_rate_limit / following_error: the header has
 * <NAME>_S_RATE / <NAME>_EFAULT), their params members are random and corrupted too and
 * _clear_fault is called, and: an OK u outside [u_min, u_max] only while the slew limit acts;
 * with the slew bit u moved by exactly du from the last u, without it by at most du; EFAULT
 * (a step's only other code) outputs u_safe with the fault bit, and every step returns it
 * until _clear_fault or _init.
 * Built with -DFUZZ_MEAS (a controller with sensors:), it drives _step_meas, _step_meas_ref
 * and _reset_estimator too, with the same checks, and: a non-finite y leaves the estimator
 * byte-for-byte unchanged; _estimate is always finite.
 * Every array the controller sees is a heap block of exactly the documented size, so
 * AddressSanitizer catches any access past it.
 *
 * CALLS is the number of loop iterations; "calls=" in the output counts the calls of
 * _set_params, _set_tick, _step and _step_ref among them. Output: up to three
 * "VIOLATION <check> call=<i> ..." lines per failed check, then
 * "FUZZ calls=.. ok=.. eparam=.. einput=.. accepted=..", then "FAILED <check> <count>"
 * per failed check; exit status 0 when no check failed, 1 otherwise.
 */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include FUZZ_HEADER

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define FN(suffix) CAT(FUZZ_PREFIX, suffix)
#define MACRO(suffix) CAT(FUZZ_NAME, suffix)
#define NX MACRO(_N)
#define RC_OK MACRO(_OK)
#define RC_EPARAM MACRO(_EPARAM)
#define RC_EINPUT MACRO(_EINPUT)
#ifdef FUZZ_TRIP
#define RC_EFAULT MACRO(_EFAULT)
#endif

typedef FN(_real) real;
typedef FN(_ctrl) ctrl_t;
typedef FN(_params) params_t;

#ifdef FUZZ_FLOAT
#define R_MAX FLT_MAX
#define R_MIN FLT_MIN
#define R_EPS FLT_EPSILON
#define R_MAX_EXP FLT_MAX_EXP
#define R_MIN_EXP (FLT_MIN_EXP - FLT_MANT_DIG)
typedef uint32_t rbits;
#else
#define R_MAX DBL_MAX
#define R_MIN DBL_MIN
#define R_EPS DBL_EPSILON
#define R_MAX_EXP DBL_MAX_EXP
#define R_MIN_EXP (DBL_MIN_EXP - DBL_MANT_DIG)
typedef uint64_t rbits;
#endif

typedef char check_bits[(sizeof(rbits) == sizeof(real)) ? 1 : -1];

static uint64_t rng_state;

/* splitmix64 */
static uint64_t rnd(void)
{
    uint64_t z = (rng_state += UINT64_C(0x9e3779b97f4a7c15));
    z = (z ^ (z >> 30)) * UINT64_C(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94d049bb133111eb);
    return z ^ (z >> 31);
}

static unsigned below(unsigned n)
{
    return (unsigned)(rnd() % n);
}

/* Uniform in [0, 1). */
static double unit(void)
{
    return (double)(rnd() >> 11) * 0x1p-53;
}

static real from_bits(uint64_t b)
{
    rbits w = (rbits)b;
    real v;
    memcpy(&v, &w, sizeof v);
    return v;
}

static real sign(real v)
{
    return (rnd() & 1u) ? -v : v;
}

/* A value of every kind the issue names, each kind equally likely. */
static real any_real(void)
{
    switch (below(12)) {
    case 0: return (real)(2.0 * unit() - 1.0);
    case 1: return sign((real)unit() * R_MAX);                               /* huge */
    case 2: return sign(R_MAX);
    case 3: return sign((real)ldexp(1.0 + unit(), (int)below(40) - 40) * R_MIN); /* subnormal */
    case 4: return sign(R_MIN);                                              /* tiny normal */
    case 5: return sign((real)(1.0 + unit()) * R_MIN * (real)(1u << below(20)));
    case 6: return sign((real)NAN);
    case 7: return sign((real)INFINITY);
    case 8: return from_bits(rnd());                                          /* any bits */
    case 9:                                          /* any binade, normal or subnormal */
        return sign((real)ldexp(1.0 + unit(),
                                R_MIN_EXP + (int)below((unsigned)(R_MAX_EXP - 2 - R_MIN_EXP))));
    case 10: return sign((real)1.0 + (real)below(4) * R_EPS);
    default: return sign((real)0.0);
    }
}

/* Mostly plausible values, sometimes any_real(). */
static real state_value(void)
{
    if (below(6) == 0) {
        return any_real();
    }
    return (real)(4.0 * unit() - 2.0) * (real)ldexp(1.0, (int)below(12) - 6);
}

/* K of prod(s - p_i) with real negative poles: k[0] is the constant term. */
static void hurwitz_k(real k[NX])
{
    double c[NX + 1];
    int i, j;
    c[0] = 1.0;
    for (i = 1; i <= NX; ++i) {
        c[i] = 0.0;
    }
    for (i = 0; i < NX; ++i) {
        double p = -ldexp(0.1 + unit(), (int)below(8) - 3);
        for (j = i + 1; j > 0; --j) {
            c[j] = c[j] - p * c[j - 1];
        }
    }
    /* c[0] s^n + c[1] s^(n-1) + ... + c[n] */
    for (i = 0; i < NX; ++i) {
        k[i] = (real)c[NX - i];
    }
}

static void random_params(params_t *p)
{
    unsigned corrupt = below(3) == 0 ? 1u + below(3) : 0u;
#ifdef FUZZ_TUNING
    unsigned j;
#endif
    FN(_default_params)(p); /* then every field this driver knows */
    hurwitz_k(p->k);
    p->tau = below(4) == 0 ? (real)0.0 : (real)(-unit() / (double)NX);
    p->ell = (real)ldexp(1.0 + unit(), (int)below(40));
    switch (below(5)) {
    case 0:
        p->u_min = -(real)INFINITY;
        p->u_max = (real)INFINITY;
        break;
    case 1:
        p->u_min = p->u_max = (real)(unit() - 0.5);
        break;
    default:
        p->u_min = -(real)ldexp(unit(), (int)below(20) - 5);
        p->u_max = (real)ldexp(unit(), (int)below(20) - 5);
        break;
    }
    p->u_safe = below(3) == 0 ? (real)(4.0 * unit() - 2.0) : (real)0.0;
#ifdef FUZZ_TUNING
    for (j = 0; j < FUZZ_TUNING_N; ++j) { /* the estimator's settings, some outside their range */
#ifdef FUZZ_LEVANT
        p->FUZZ_TUNING[j] = (real)ldexp(1.0 + unit(), (int)below(60) - 20);
#else
        p->FUZZ_TUNING[j] = below(4) == 0 ? (real)0.0 : (real)(0.6 * unit() * (double)MACRO(_RATE_HZ));
#endif
    }
#endif
#ifdef FUZZ_RATE
    p->u_rate_limit = below(4) == 0 ? (real)INFINITY : (real)ldexp(1.0 + unit(), (int)below(40) - 10);
#endif
#ifdef FUZZ_TRIP
    p->fe_limit = below(4) == 0 ? (real)INFINITY : (real)ldexp(1.0 + unit(), (int)below(30) - 20);
    p->fe_time = below(4) == 0 ? (real)0.0 : (real)(0.01 * unit());
#endif
    while (corrupt-- > 0u) {
        unsigned field = below(NX + 5);
        real v = any_real();
#if defined(FUZZ_RATE) || defined(FUZZ_TRIP)
        if (below(4) == 0) {
            switch (below(3)) {
#ifdef FUZZ_RATE
            case 0: p->u_rate_limit = v; break;
#endif
#ifdef FUZZ_TRIP
            case 1: p->fe_limit = v; break;
            case 2: p->fe_time = v; break;
#endif
            default: break;
            }
            continue;
        }
#endif
#ifdef FUZZ_TUNING
        if (below(4) == 0) {
            p->FUZZ_TUNING[below(FUZZ_TUNING_N)] = v;
            continue;
        }
#endif
        if (field < NX) {
            p->k[field] = v;
        } else if (field == NX) {
            p->tau = v;
        } else if (field == NX + 1) {
            p->ell = v;
        } else if (field == NX + 2) {
            p->u_min = v;
        } else if (field == NX + 3) {
            p->u_max = v;
        } else {
            p->u_safe = v;
        }
    }
}

static uint64_t random_tick(void)
{
    switch (below(6)) {
    case 0: return rnd();
    case 1: return UINT64_MAX - below(4);              /* wraps on the next step */
    case 2: return (UINT64_C(1) << 32) - below(8);     /* the 32-bit boundary */
    case 3: return (uint64_t)below(1000000);
    case 4: return UINT64_C(2592000000) + below(1000); /* 30 days at 1 kHz */
    default: return UINT64_C(1) << below(64);
    }
}

#define CHECKS 11
static const char *const check_names[CHECKS] = {
    "bad_rc", "eparam_changed_state", "accepted_invalid", "u_not_finite", "u_outside_limits",
    "einput_not_safe_value", "tick_not_advanced", "set_tick_roundtrip", "status_inconsistent",
    "bad_y_changed_estimator", "estimate_not_finite",
};
static unsigned long violations[CHECKS];

static void violation(int check, unsigned long call, const char *what, double a, double b)
{
    if (violations[check]++ < 3u) {
        printf("VIOLATION %s call=%lu %s %.17g %.17g\n", check_names[check], call, what, a, b);
    }
}


int main(int argc, char **argv)
{
    unsigned long calls, i, n_api = 0, n_ok = 0, n_eparam = 0, n_einput = 0, n_accepted = 0;
    ctrl_t *c = malloc(sizeof *c);
    ctrl_t *before = malloc(sizeof *before);
    params_t *p = malloc(sizeof *p);
    real *x = malloc(NX * sizeof *x);
    real *r = malloc((NX + 1) * sizeof *r);
    real *xs = malloc((NX + 1) * sizeof *xs);
    real *u = malloc(sizeof *u);
#ifdef FUZZ_MEAS
    real *y = malloc(MACRO(_M) * sizeof *y);
    real *xhat = malloc(NX * sizeof *xhat);
    FN(_estimator) *est = malloc(sizeof *est);
#endif
    int j, failed = 0;
    uint32_t status, input_bits = MACRO(_S_R);
#ifdef FUZZ_RATE
    real u_last = (real)0.0; /* the last step's u: u_(-1) = 0 after _init */
#define KEEP_U_LAST(v) (u_last = (v))
#else
#define KEEP_U_LAST(v) ((void)(v))
#endif
#ifdef FUZZ_TRIP
    int latched = 0; /* a step returned EFAULT and no _clear_fault or _init followed: the next must too */
#endif

    if (argc != 3 || !c || !before || !p || !x || !r || !xs || !u) {
        fprintf(stderr, "usage: %s SEED CALLS\n", argv[0]);
        return 2;
    }
    for (j = 0; j < NX; ++j) {
        input_bits |= (uint32_t)1u << j; /* <NAME>_S_X0 .. _S_X(n-1) */
    }
    rng_state = strtoull(argv[1], NULL, 0);
    calls = strtoul(argv[2], NULL, 0);
    if (FN(_init)(c) != RC_OK) {
        printf("VIOLATION bad_rc call=0 init refused the defaults\n");
        return 1;
    }
    for (i = 0; i < calls; ++i) {
        unsigned op = below(20);
        uint64_t t0 = FN(_tick)(c);
        int rc;

        if (op < 2) {
            random_params(p);
            memcpy(before, c, sizeof *c);
            rc = FN(_set_params)(c, p);
            ++n_api;
            if (rc == RC_EPARAM) {
                ++n_eparam;
                if (memcmp(before, c, sizeof *c) != 0) {
                    violation(1, i, "instance modified", 0.0, 0.0);
                }
            } else if (rc == RC_OK) {
                int valid = p->tau <= (real)0.0 && (real)1.0 + (real)NX * p->tau > (real)0.0
                            && isfinite(p->tau) && isfinite(p->ell) && p->ell >= (real)1.0
                            && !isnan(p->u_min) && !isnan(p->u_max) && p->u_min <= p->u_max
                            && isfinite(p->u_safe);
                for (j = 0; j < NX; ++j) {
                    valid = valid && isfinite(p->k[j]);
                }
#ifdef FUZZ_TUNING
                for (j = 0; j < FUZZ_TUNING_N; ++j) { /* accepted settings are in the rule's range */
#ifdef FUZZ_LEVANT
                    valid = valid && isfinite(p->FUZZ_TUNING[j]) && p->FUZZ_TUNING[j] > (real)0.0;
#else
                    valid = valid && isfinite(p->FUZZ_TUNING[j]) && p->FUZZ_TUNING[j] >= (real)0.0
                            && p->FUZZ_TUNING[j] < (real)(0.5 * (double)MACRO(_RATE_HZ));
#endif
                }
#endif
#ifdef FUZZ_RATE
                valid = valid && p->u_rate_limit > (real)0.0;
#endif
#ifdef FUZZ_TRIP
                valid = valid && p->fe_limit > (real)0.0 && isfinite(p->fe_time) && p->fe_time >= (real)0.0;
#endif
                ++n_accepted;
                if (!valid) {
                    violation(2, i, "tau ell", (double)p->tau, (double)p->ell);
                }
            } else {
                violation(0, i, "set_params rc", (double)rc, 0.0);
            }
            continue;
        }
        if (op == 2) {
            uint64_t t = random_tick();
            FN(_set_tick)(c, t);
            ++n_api;
            if (FN(_tick)(c) != t) {
                violation(7, i, "tick", (double)t, (double)FN(_tick)(c));
            }
            continue;
        }
        if (op == 3) {
            FN(_reference)(c, xs); /* for the sanitisers only: with an external reference a
                                      huge finite r may legitimately give inf - inf = NaN */
            continue;
        }
        if (op == 4 && below(50) == 0) {
            (void)FN(_init)(c);
            KEEP_U_LAST((real)0.0);
#ifdef FUZZ_TRIP
            latched = 0;
#endif
            continue;
        }
#ifdef FUZZ_TRIP
        if (op == 4 && below(8) == 0) {
            if (FN(_clear_fault)(c) != RC_OK) {
                violation(0, i, "clear_fault rc", 0.0, 0.0);
            }
            latched = 0;
            continue;
        }
#endif
        for (j = 0; j < NX; ++j) {
            x[j] = state_value();
        }
        *u = (real)NAN;
#ifdef FUZZ_MEAS
        if (op >= 12) {
            int bad_y = 0;
            if (below(64) == 0) {
                FN(_reset_estimator)(c);
            }
            for (j = 0; j < MACRO(_M); ++j) {
                y[j] = below(2) ? x[j] : (real)((double)x[j] * 1e-3); /* smaller steps than x: both branches */
                bad_y = bad_y || !isfinite(y[j]);
            }
            memcpy(est, &c->est, sizeof *est);
            if (op < 16) {
                rc = FN(_step_meas)(c, y, u);
            } else {
                for (j = 0; j <= NX; ++j) {
                    r[j] = state_value();
                }
                rc = FN(_step_meas_ref)(c, y, r, u);
            }
            if (bad_y && memcmp(est, &c->est, sizeof *est) != 0) {
                violation(9, i, "estimator modified by a non-finite y", 0.0, 0.0);
            }
            FN(_estimate)(c, xhat);
            for (j = 0; j < NX; ++j) {
                if (!isfinite(xhat[j])) {
                    violation(10, i, "xhat", (double)j, (double)xhat[j]);
                }
            }
        } else
#endif
        if (op < 12) {
            rc = FN(_step)(c, x, u);
        } else {
            for (j = 0; j <= NX; ++j) {
                r[j] = state_value();
            }
            rc = FN(_step_ref)(c, x, r, u);
        }
        ++n_api;
        if (FN(_tick)(c) != t0 + 1u) {
            violation(6, i, "tick before/after", (double)t0, (double)FN(_tick)(c));
        }
        if (!isfinite(*u)) {
            char what[96];
            snprintf(what, sizeof what, "rc=%d u=%g; u_min u_max:", rc, (double)*u);
            violation(3, i, what, (double)c->act.u_min, (double)c->act.u_max);
        }
        status = FN(_status)(c);
#ifdef FUZZ_TRIP
        if (latched && rc != RC_EFAULT) {
            violation(0, i, "the latched trip let go: rc", (double)rc, 0.0);
        }
        latched = rc == RC_EFAULT;
#endif
        if (rc == RC_OK) {
            ++n_ok;
#ifdef FUZZ_RATE
            if ((status & MACRO(_S_RATE)) != 0u) { /* held at the last u +- du, which may be outside */
                if (*u != u_last - c->act.du && *u != u_last + c->act.du) {
                    violation(4, i, "slewed u", (double)*u, (double)u_last);
                }
            } else if (!(*u >= c->act.u_min && *u <= c->act.u_max && *u >= u_last - c->act.du
                         && *u <= u_last + c->act.du)) {
                violation(4, i, "u", (double)*u, (double)u_last);
            }
#else
            if (!(*u >= c->act.u_min && *u <= c->act.u_max)) {
                violation(4, i, "u", (double)*u, 0.0);
            }
#endif
            if ((status & input_bits) != 0u) {
                violation(8, i, "OK with input bits", (double)status, 0.0);
            }
        } else if (rc == RC_EINPUT) {
            ++n_einput;
            if (*u != c->act.u_safe || !(c->act.u_safe >= c->act.u_min && c->act.u_safe <= c->act.u_max)) {
                violation(5, i, "u safe", (double)*u, (double)c->act.u_safe);
            }
            if ((status & (input_bits | MACRO(_S_OVERFLOW))) == 0u) {
                violation(8, i, "EINPUT without a reason bit", (double)status, 0.0);
            }
#ifdef FUZZ_TRIP
        } else if (rc == RC_EFAULT) {
            ++n_einput;
            if (*u != c->act.u_safe) {
                violation(5, i, "u safe (EFAULT)", (double)*u, (double)c->act.u_safe);
            }
            if ((status & MACRO(_S_FAULT)) == 0u) {
                violation(8, i, "EFAULT without the fault bit", (double)status, 0.0);
            }
#endif
        } else {
            violation(0, i, "step rc", (double)rc, 0.0);
        }
        KEEP_U_LAST(*u);
    }
    printf("FUZZ calls=%lu ok=%lu eparam=%lu einput=%lu accepted=%lu\n", n_api, n_ok, n_eparam,
           n_einput, n_accepted);
    for (j = 0; j < CHECKS; ++j) {
        if (violations[j] != 0u) {
            printf("FAILED %s %lu\n", check_names[j], violations[j]);
            failed = 1;
        }
    }
    free(c);
    free(before);
    free(p);
    free(x);
    free(r);
    free(xs);
    free(u);
#ifdef FUZZ_MEAS
    free(y);
    free(xhat);
    free(est);
#endif
    return failed;
}
