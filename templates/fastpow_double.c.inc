/* ftc_fast_spow, double variant: signed power sig(a)^p = sign(a) * |a|^p.
 *
 * Interface: an exponent is prepared once (ftc_fast_spow_prepare: p's exact split on the
 * 2^-26 grid and the bound of the fast path), then ftc_fast_spow_prepared(a, p, hi, lo, lim)
 * is sig(a)^p.  A controller prepares its exponents when a parameter set is accepted,
 * so a step neither splits p nor tests its range.
 *
 * Measured (tests/codegen/test_fastpow.py, x86-64 gcc 12 -std=c99 -O2, bit-identical at -O0):
 *   max relative error 2.73e-14 (vs numpy longdouble; 2.53e-14 vs 120-bit mpmath on a
 *   sample) on 2.2e6 random doubles over the whole range incl. subnormal a (|a| =
 *   m 2^e, e uniform in [-1074, 1024)), p in {1, .9, .8, .75, .6, .5, .4, .3, .25, .1}
 *   and random in (0, 1]; the same with FMA contraction.  p == 1 is exact.
 * Cost: x86-64 gcc 12 -O2, 116 instructions per iteration of a loop of prepared calls
 *   (callgrind, the loop included; 108 with the former rounding trick, which -ffast-math
 *   folds).
 *
 * Method: |a|^p = 2^(p * log2|a|), as in the float variant with more terms.
 *   log2|a| = e + log2(m), m in [sqrt(1/2), sqrt(2)), from the exponent bits
 *             (memcpy, no type punning); t = m - 1 is exact and
 *             log2(1 + t) ~= t + t*R(t), R of degree 15 (minimax, absolute error).
 *   y = p*e + p*log2(m) is kept as Y1/2^26 + q: p = ph + pl with ph on the 2^-26
 *             grid, so Y1 = (ph*2^26)*e is an integer (64-bit) product; n = round(y)
 *             comes from integer additions and a shift, and f = (Y1 - n*2^26)/2^26 + q,
 *             |f| <= 1/2 + 2^-26.
 *   2^f ~= 1 + f*G(f), G of degree 8 (minimax, relative error), and n is added
 *             straight into the exponent bits.
 * Coefficients: tools/derive_fastpow.py double.  No libm, no division, no tables,
 * no global state.  Products that must be exact are exact in any case, so the
 * accuracy does not depend on FMA contraction (-ffp-contract; the last bit may
 * differ).  Needs IEEE-754 binary64 with round-to-nearest and FLT_EVAL_METHOD 0
 * (x86-64, AArch64, ...).  Every step that must be exact is an integer or bit operation
 * (the split of p, n, the exponent fields, a subnormal a's normalisation), so no
 * value-changing flag can fold it: a controller's u stays the law's under -ffast-math,
 * -Ofast, -fassociative-math, -freciprocal-math, -ffinite-math-only and -fno-signed-zeros
 * (tests/codegen/test_fast_math_steps.py, tests/firmware/test_fast_math_m4f.py).  NaN,
 * zero, infinity and the ranges are told apart by the bit patterns.
 *
 * Domain and special values (p is meant to be in (0, 1]):
 *   p == 1             -> a, exactly (also -0, inf, NaN)
 *   a or p NaN         -> NaN
 *   a == +-0           -> a (sig(0)^p = 0, the sign of zero is kept)
 *   a == +-inf         -> +-inf for p > 0, +-1 for p == 0, +-0 for p < 0
 *   p == 0, a finite   -> +-1
 *   subnormal a        -> handled (normalised by converting its bits, an integer); subnormal
 *                         results are rounded once
 *   p < 0 or p > 1     -> sign(a)*|a|^p with overflow to +-inf and underflow to +-0
 * The result is odd in a bit for bit: spow(-a, p) == -spow(a, p).
 */
#include <float.h>
#include <stdint.h>
#include <string.h>

#if FLT_RADIX != 2 || DBL_MANT_DIG != 53 || DBL_MAX_EXP != 1024
#error "ftc_fast_spow (double) needs IEEE-754 binary64 double"
#endif

/* The parts of an exponent p that ftc_fast_spow_prepared takes: hi = p cut to a multiple of
 * 2^-26 when |p| < 1 (at most 26 significant bits; 0 for |p| < 2^-26), else p's top 26
 * significant bits, so that hi * 2^26 is an integer; lo = p - hi (exact); and lim, the bound
 * of the fast path: 0x7fe0000000000000 when 0 < p < 1 (the bits of p in
 * [1, 0x3fefffffffffffff]), else 0, so that every a takes the rare path.  The cut is an
 * integer conversion, which no floating-point optimisation may fold. */
static void ftc_fast_spow_prepare(double p, double *hi, double *lo, uint64_t *lim)
{
    uint64_t pb;
    (void)memcpy(&pb, &p, sizeof pb);
    *lim = ((pb - 1u) < 0x3fefffffffffffffu) ? 0x7fe0000000000000u : 0u;
    if ((pb & 0x7fffffffffffffffu) < 0x3ff0000000000000u) {
        *hi = (double)(int64_t)(p * 0x1p26) * 0x1p-26; /* |p * 2^26| < 2^26: exact, defined */
    } else {
        pb &= 0xfffffffff8000000u;
        (void)memcpy(hi, &pb, sizeof pb);
    }
    *lo = p - *hi;
}

/* sig(a)^p for p prepared by ftc_fast_spow_prepare(p, &ph, &pl, &lim). */
static inline double ftc_fast_spow_prepared(double a, double p, double ph, double pl, uint64_t lim)
{
    uint64_t ua, ax, sgn, k, mb, rb, pb;
    int64_t ph26, y1, yt, n;
    int32_t e;
    int slow = 0;
    double m, t, r, l, fe, q, f;

    (void)memcpy(&ua, &a, sizeof ua);
    ax = ua & 0x7fffffffffffffffu;
    sgn = ua ^ ax;

    /* Rare cases: a zero, subnormal, inf or NaN; or p outside (0, 1) (lim == 0). */
    if ((ax - 0x0010000000000000u) >= lim) {
        uint64_t pa;
        (void)memcpy(&pb, &p, sizeof pb);
        pa = pb & 0x7fffffffffffffffu;
        if ((ax > 0x7ff0000000000000u) || (pa > 0x7ff0000000000000u)) {
            return a + p;                     /* NaN in, NaN out */
        }
        if ((pb == 0x3ff0000000000000u) || (ax == 0u)) {
            return a;                         /* identity; sig(0)^p = 0 */
        }
        if ((pa == 0u) || (ax == 0x3ff0000000000000u)) {
            rb = sgn | 0x3ff0000000000000u;   /* p = 0 or |a| = 1: +-1 (also for p = +-inf) */
            (void)memcpy(&r, &rb, sizeof r);
            return r;
        }
        if (ax == 0x7ff0000000000000u) {
            rb = (pb < 0x8000000000000000u) ? (sgn | 0x7ff0000000000000u) : sgn; /* +-inf or +-0 */
            (void)memcpy(&r, &rb, sizeof r);
            return r;
        }
        if (ax < 0x0010000000000000u) {
            /* subnormal: |a| = ax * 2^-1074, and ax as a double is exact and normal (an
             * integer conversion: no flush-to-zero or denormals-are-zero mode touches it);
             * its bits less 1074 in the exponent field (mod 2^64), which the offset below
             * turns back into the right e */
            m = (double)(int64_t)ax;
            (void)memcpy(&ax, &m, sizeof ax);
            ax -= 0x4320000000000000u;
        }
        slow = 1;
    }

    /* |a| = 2^e * m, m in [sqrt(1/2), sqrt(2)): offset the bits by those of sqrt(1/2)
     * (0x3fe6a09e667f3bcd) plus 2^63, the field from bit 52 up then holds e + 2048. */
    k = ax + 0x40195f619980c433u;             /* = ax - 0x3fe6a09e667f3bcd + 2^63, no wrap */
    e = (int32_t)(k >> 52) - 2048;
    mb = (k & 0x000fffffffffffffu) + 0x3fe6a09e667f3bcdu;
    (void)memcpy(&m, &mb, sizeof m);
    t = m - 1.0;                              /* exact (Sterbenz) */

    /* log2(1 + t) = t + t*R(t), |error| <= 1.8e-14 on [sqrt(1/2)-1, sqrt(2)-1] */
    r = -0x1.d5f0a539f6115p-5;
    r = r * t + 0x1.df26c2a731eeep-4;
    r = r * t - 0x1.ec8ba1fc0200ap-4;
    r = r * t + 0x1.c5185321b5ee4p-4;
    r = r * t - 0x1.e1a28e99d78d6p-4;
    r = r * t + 0x1.0c0ec308b85a9p-3;
    r = r * t - 0x1.27de8cb9c1848p-3;
    r = r * t + 0x1.485a7e98028f4p-3;
    r = r * t - 0x1.715039c7400b1p-3;
    r = r * t + 0x1.a616b03f6d65p-3;
    r = r * t - 0x1.ec70b5cac77f4p-3;
    r = r * t + 0x1.2776c6f11954bp-2;
    r = r * t - 0x1.7154763124164p-2;
    r = r * t + 0x1.ec709dbf688d2p-2;
    r = r * t - 0x1.71547652c9264p-1;
    r = r * t + 0x1.c551d94ae3394p-2;
    l = t + t * r;

    /* y = p*(e + l) = Y1 / 2^26 + q with Y1 = ph26 * e (an integer: hi * e exactly) and
     * q = p*l + pl*e.  The integer part of y is split off in integer arithmetic, so that no
     * reassociation or contraction a compiler may do under -ffast-math or
     * -fassociative-math can change it: n = round((Y1 + trunc(q * 2^26)) / 2^26) and
     * f = y - n = (Y1 - n 2^26) / 2^26 + q, one addition of two values of the same size
     * (exact when they nearly cancel), |f| <= 1/2 + 2^-26. */
    fe = (double)e;
    if (slow != 0) {
        const double s = p * (fe + l);        /* rough y, for the saturation only */
        if ((s > 1100.0) || (s < -1100.0)) {
            rb = (s > 0.0) ? (sgn | 0x7ff0000000000000u) : sgn;
            (void)memcpy(&r, &rb, sizeof r);
            return r;
        }
        /* |p| > 4096 with |y| <= 1100 means e == 0 (|e + l| >= 1/2 otherwise), where
         * hi * e = 0: so |ph26| <= 2^38 and every integer below stays far from overflow */
        ph26 = ((pb & 0x7fffffffffffffffu) > 0x40b0000000000000u) ? 0 : (int64_t)(ph * 0x1p26);
    } else {
        ph26 = (int64_t)(ph * 0x1p26);
    }
    q = p * l + pl * fe;
    y1 = ph26 * (int64_t)e;
    yt = y1 + (int64_t)(q * 0x1p26);
    /* floor((yt + 2^25) / 2^26) without shifting a negative value: |yt| < 2^62 */
    n = (int64_t)(((uint64_t)yt + 0x4000000002000000u) >> 26) - 0x1000000000;
    y1 -= n * 0x4000000;                      /* (y - n) * 2^26 less q's part, exact */
    f = (double)y1 * 0x1p-26 + q;

    /* 2^f = 1 + f*G(f), relative error <= 1.52e-14 on [-1/2, 1/2] */
    r = 0x1.b3de1a34b7f68p-24;
    r = r * f + 0x1.63e6a8ac22d94p-20;
    r = r * f + 0x1.ffce30084e24dp-17;
    r = r * f + 0x1.430897e3f063fp-13;
    r = r * f + 0x1.5d87fd935d34fp-10;
    r = r * f + 0x1.3b2ab72419a64p-7;
    r = r * f + 0x1.c6b08d70c8a0bp-5;
    r = r * f + 0x1.ebfbdff81bdc4p-3;
    r = r * f + 0x1.62e42fefa37d1p-1;
    r = 1.0 + f * r;

    if (slow == 0) {
        /* 2^f * 2^n: add n to the exponent field.  For a normal and 0 < p < 1,
         * y is in (-1022, 1024) and the field stays in [1, 2046]. */
        (void)memcpy(&rb, &r, sizeof rb);
        rb = (rb + ((uint64_t)n << 52)) | sgn;
    } else {
        /* p outside (0, 1) or subnormal a, |n| <= 1101: scale in two exact-range steps,
         * so that a subnormal result is rounded once. */
        int32_t n1, b1, b2, m2;
        double s1, s2;
        m2 = (int32_t)n;                      /* |n| <= 1101 here: exact */
        if (m2 > 1030) {
            m2 = 1030;
        }
        if (m2 < -1080) {
            m2 = -1080;
        }
        n1 = m2 / 2;
        b1 = n1 + 1023;
        b2 = (m2 - n1) + 1023;
        rb = (uint64_t)b1 << 52;
        (void)memcpy(&s1, &rb, sizeof s1);
        rb = (uint64_t)b2 << 52;
        (void)memcpy(&s2, &rb, sizeof s2);
        r = (r * s1) * s2;
        (void)memcpy(&rb, &r, sizeof rb);
        rb |= sgn;
    }
    (void)memcpy(&r, &rb, sizeof r);
    return r;
}
