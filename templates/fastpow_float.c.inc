/* ftc_fast_spow, float variant: signed power sig(a)^p = sign(a) * |a|^p.
 *
 * Interface: an exponent is prepared once (ftc_fast_spow_prepare: p's exact split on the
 * 2^-12 grid and the bound of the fast path), then ftc_fast_spow_prepared(a, p, hi, lo, lim)
 * is sig(a)^p.  A controller prepares its exponents when a parameter set is accepted,
 * so a step neither splits p nor tests its range.
 *
 * Measured (tests/codegen/test_fastpow.py, x86-64 gcc 12 -std=c99 -O2, bit-identical at -O0):
 *   every float |a| in [2^-40, 2^40], exhaustively, for p = .9, .5, .1: max error 1.48,
 *   1.24, 1.30 ulp against the exact value, i.e. at most 1 ulp from the correctly rounded
 *   result; every 61st mantissa for p = .8, .75, .6, .4, .3, .25: <= 1.30 ulp (1 ulp from
 *   the correctly rounded result); random p in (0, 1] and p near 0 and 1 (sampled): 1 ulp
 *   from the correctly rounded result; all finite |a| incl. subnormal (sampled): <= 4 ulp
 *   (the test's bound); with FMA contraction (-ffp-contract=fast) <= 1.21 ulp.  p == 1 is
 *   exact.
 * Cost: Cortex-M4F, arm-none-eabi-gcc 12 -O2 -std=c99, QEMU instruction trace
 *   (bench/worst_case.py): the float sea.yaml step with spow: fast, four prepared powers
 *   inlined in the law's loop, takes 590 instructions (median over a reference period;
 *   548 with the former rounding trick (y + 1.5*2^23) - 1.5*2^23, which -ffast-math
 *   folds), 521 with trig: recurrence too.
 *
 * Method: |a|^p = 2^(p * log2|a|).
 *   log2|a| = e + log2(z), z in [0.699, 1.398), from the exponent bits (memcpy, no type
 *             punning); the top 5 bits of z's fraction pick a row {c, 1/c, log2 c} of a
 *             32-entry table, c a float near the middle of the row's interval whose
 *             log2 is within 4e-11 of a float (an "accurate table"), so z - c is exact
 *             (Sterbenz), r = (z - c)/c is within 0.0151 of 0 and
 *             log2(z) = log2 c + r*A(r), A of degree 2 (minimax, absolute error 3.3e-9).
 *   y = p*e + p*log2(z) is kept as Y1/2^12 + q: p = hi + lo with hi on the 2^-12
 *             grid, so Y1 = (hi*2^12)*e is an integer product; n = round(y) comes from
 *             integer additions and a shift, and f = (Y1 - n*2^12)/2^12 + q, |f| <= 1/2 + 2^-12.
 *   2^f ~= 1 + f*G(f), G of degree 5 (minimax, relative error 3.3e-9), and n is added
 *             straight into the exponent bits.
 * Coefficients and table: tools/derive_fastpow.py float.  Single precision only: every
 * literal is f-suffixed, no double arithmetic, no libm, no division, no global mutable
 * state (Cortex-M4F FPU); the table is 384 bytes of const data.  Products that must
 * be exact are exact in any case, so the accuracy does not depend on FMA contraction
 * (-ffp-contract; the last bit may differ).  On Cortex-M4F plain -std=c99 (no
 * contraction) is the faster build: VMUL + VADD take 2 cycles, a fused VFMA 3.  Needs
 * IEEE-754 binary32 with round-to-nearest and FLT_EVAL_METHOD 0 (as on Cortex-M4F and
 * x86-64).  Every step that must be exact is an integer or bit operation (the split of p,
 * n, the exponent fields, a subnormal a's normalisation), so no value-changing flag can
 * fold it: a controller's u stays the law's under -ffast-math, -Ofast,
 * -fassociative-math, -freciprocal-math, -ffinite-math-only and -fno-signed-zeros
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

#if FLT_RADIX != 2 || FLT_MANT_DIG != 24 || FLT_MAX_EXP != 128
#error "ftc_fast_spow (float) needs IEEE-754 binary32 float"
#endif

/* {c, 1/c, log2 c} per interval of z = |a| / 2^e (tools/derive_fastpow.py). */
static const float ftc_fast_spow_log2_table[32][3] = {
    {0x1.69fd6ap-1f, 0x1.6a1664p+0f, -0x1.00197ap-1f},
    {0x1.72012ap-1f, 0x1.623e8ap+0f, -0x1.dfd8e4p-2f},
    {0x1.79fd6p-1f, 0x1.5ac2cp+0f, -0x1.c04dc8p-2f},
    {0x1.81f824p-1f, 0x1.53977ep+0f, -0x1.a17106p-2f},
    {0x1.89f9bep-1f, 0x1.4cb0d2p+0f, -0x1.831c5p-2f},
    {0x1.91fff8p-1f, 0x1.460cc2p+0f, -0x1.6552d2p-2f},
    {0x1.99fbbep-1f, 0x1.3fb366p+0f, -0x1.4845b6p-2f},
    {0x1.a1fb96p-1f, 0x1.399512p+0f, -0x1.2bb9a6p-2f},
    {0x1.a9fb9cp-1f, 0x1.33b172p+0f, -0x1.0fb782p-2f},
    {0x1.b2011ap-1f, 0x1.2e0198p+0f, -0x1.e85054p-3f},
    {0x1.ba0298p-1f, 0x1.288944p+0f, -0x1.b24ecep-3f},
    {0x1.c1fcf2p-1f, 0x1.234762p+0f, -0x1.7d7458p-3f},
    {0x1.ca065cp-1f, 0x1.1e2afap+0f, -0x1.49268p-3f},
    {0x1.d1fec6p-1f, 0x1.1945f6p+0f, -0x1.162d5ap-3f},
    {0x1.d9fa92p-1f, 0x1.14891cp+0f, -0x1.c7f8dap-4f},
    {0x1.e1f9fap-1f, 0x1.0ff268p+0f, -0x1.6518p-4f},
    {0x1.e9fa84p-1f, 0x1.0b816ep+0f, -0x1.03ca14p-4f},
    {0x1.f2054p-1f, 0x1.072f9ap+0f, -0x1.472d7p-5f},
    {0x1.fa068cp-1f, 0x1.0305c2p+0f, -0x1.15704cp-6f},
    {0x1.02824ap+0f, 0x1.fb07e4p-1f, 0x1.cd0ed8p-7f},
    {0x1.09fe8p+0f, 0x1.ecc342p-1f, 0x1.c49d06p-5f},
    {0x1.12064ep+0f, 0x1.de526cp-1f, 0x1.92120ep-4f},
    {0x1.19f8dp+0f, 0x1.d0d732p-1f, 0x1.1d81cap-3f},
    {0x1.21fbcp+0f, 0x1.c3ff9p-1f, 0x1.7048ep-3f},
    {0x1.29f878p+0f, 0x1.b7e1e2p-1f, 0x1.c090cp-3f},
    {0x1.3204e4p+0f, 0x1.ac502ap-1f, 0x1.07a84ap-2f},
    {0x1.3a0456p+0f, 0x1.a1677cp-1f, 0x1.2dc576p-2f},
    {0x1.42000ep+0f, 0x1.970e3ep-1f, 0x1.52dc2p-2f},
    {0x1.4a0548p+0f, 0x1.8d29bep-1f, 0x1.7734dp-2f},
    {0x1.51fa16p+0f, 0x1.83d04p-1f, 0x1.9a664ap-2f},
    {0x1.59f964p+0f, 0x1.7ad95ep-1f, 0x1.bcf2f6p-2f},
    {0x1.6201a4p+0f, 0x1.7240dp-1f, 0x1.dedad6p-2f}
};

/* The parts of an exponent p that ftc_fast_spow_prepared takes: hi = p cut to a multiple of
 * 2^-12 when |p| < 1 (at most 12 significant bits; 0 for |p| < 2^-12), else p's top 12
 * significant bits, so that hi * 2^12 is an integer; lo = p - hi (exact); and lim, the bound
 * of the fast path: 0x7f000000 when 0 < p < 1 (the bits of p in [1, 0x3f7fffff]), else 0, so
 * that every a takes the rare path.  The cut is an integer conversion, which no
 * floating-point optimisation may fold. */
static void ftc_fast_spow_prepare(float p, float *hi, float *lo, uint32_t *lim)
{
    uint32_t pb;
    (void)memcpy(&pb, &p, sizeof pb);
    *lim = ((pb - 1u) < 0x3f7fffffu) ? 0x7f000000u : 0u;
    if ((pb & 0x7fffffffu) < 0x3f800000u) {
        *hi = (float)(int32_t)(p * 0x1p12f) * 0x1p-12f; /* |p * 2^12| < 2^12: exact, defined */
    } else {
        pb &= 0xfffff000u;
        (void)memcpy(hi, &pb, sizeof pb);
    }
    *lo = p - *hi;
}

/* log2 of the positive normal float with the bits ax, less eadd: returns l in [-0.52, 0.5]
 * and sets *e so that log2(ax as a float) + eadd = *e + l. */
static inline float ftc_fast_spow_log2(uint32_t ax, int32_t eadd, int32_t *e)
{
    const uint32_t k = ax + 0x40cd0000u;      /* = ax - 0x3f330000 + 2^31: no wrap, e + 256 on top */
    const uint32_t row = (k >> 18) & 31u;
    const uint32_t zb = (k & 0x007fffffu) + 0x3f330000u;
    const float *const t = ftc_fast_spow_log2_table[row];
    float z, r, a, l;

    (void)memcpy(&z, &zb, sizeof z);
    r = (z - t[0]) * t[1];                    /* z - c exact (Sterbenz); |r| <= 0.0151 */

    /* log2(1 + r) = r*A(r), |error| <= 3.3e-9 on [-0.0151, 0.0151] */
    a = 0x1.ec9c04p-2f;
    a = a * r - 0x1.715d5cp-1f;
    a = a * r + 0x1.715476p+0f;
    l = t[2] + r * a;
    *e = ((int32_t)(k >> 23) - 256) + eadd;
    return l;
}

/* 2^y = r * 2^n for y = p * (e + l), |y| <= 200 (or e == 0), and ph12 = hi * 2^12 (an
 * integer, |ph12| <= 2^22), lo = p - hi.  Returns r in [sqrt(1/2), sqrt(2)] (to rounding),
 * sets *n.
 * The integer part of y is split off in integer arithmetic, so that no reassociation or
 * contraction a compiler may do under -ffast-math or -fassociative-math can change it:
 * y = Y1 / 2^12 + q with Y1 = ph12 * e (an integer: hi * e exactly) and q = p*l + lo*e
 * (small where the fast path runs); n = round((Y1 + trunc(q * 2^12)) / 2^12) and f = y - n
 * = (Y1 - n 2^12) / 2^12 + q, one float addition of two values of the same size (exact when
 * they nearly cancel), |f| <= 1/2 + 2^-12. */
static inline float ftc_fast_spow_exp2(int32_t e, float l, float p, int32_t ph12, float lo, int32_t *n)
{
    const float q = p * l + lo * (float)e;
    const int32_t y1 = ph12 * e;
    const int32_t yt = y1 + (int32_t)(q * 0x1p12f);
    /* floor((yt + 2^11) / 2^12) without shifting a negative value: |yt| < 2^30 */
    const int32_t nn = (int32_t)(((uint32_t)yt + 0x40000800u) >> 12) - 0x40000;
    const int32_t fr = y1 - nn * 4096;       /* (y - n) * 2^12 less q's part, exact */
    const float f = (float)fr * 0x1p-12f + q;
    float g;

    *n = nn;
    /* 2^f = 1 + f*G(f), relative error <= 3.4e-9 on [-1/2, 1/2] */
    g = 0x1.41bd96p-13f;
    g = g * f + 0x1.5f071ap-10f;
    g = g * f + 0x1.3b2d94p-7f;
    g = g * f + 0x1.c6af7ep-5f;
    g = g * f + 0x1.ebfbdcp-3f;
    g = g * f + 0x1.62e43p-1f;
    return 1.0f + f * g;
}

/* r * 2^n with the sign bits sgn, r in [sqrt(1/2), sqrt(2)], |n| <= 201: a normal result by
 * its exponent field; else in two exact-range steps, so that a subnormal result is rounded
 * once; overflow to inf and underflow to 0 by saturation. */
static float ftc_fast_spow_scale(float r, int32_t n, uint32_t sgn)
{
    uint32_t rb;
    int32_t m = n;
    float v = r;

    if ((m >= -125) && (m <= 127)) {
        (void)memcpy(&rb, &v, sizeof rb);
        rb = (rb + ((uint32_t)m << 23)) | sgn;
    } else {
        uint32_t wb;
        int32_t n1, b1, b2;
        float s1, s2;
        if (m > 130) {
            m = 130;
        }
        if (m < -152) {
            m = -152;
        }
        n1 = m / 2;
        b1 = n1 + 127;
        b2 = (m - n1) + 127;
        wb = (uint32_t)b1 << 23;
        (void)memcpy(&s1, &wb, sizeof s1);
        wb = (uint32_t)b2 << 23;
        (void)memcpy(&s2, &wb, sizeof s2);
        v = (v * s1) * s2;
        (void)memcpy(&rb, &v, sizeof rb);
        rb |= sgn;
    }
    (void)memcpy(&v, &rb, sizeof v);
    return v;
}

/* Everything but a normal a with 0 < p < 1 (see the table of special values above);
 * hi, lo: p's split. */
static float ftc_fast_spow_rare(float a, float p, float hi, float lo)
{
    uint32_t ua, pb, ax, pa, sgn, rb;
    int32_t eadd = 0, e, n, ph12;
    float r, l, y;

    (void)memcpy(&ua, &a, sizeof ua);
    (void)memcpy(&pb, &p, sizeof pb);
    ax = ua & 0x7fffffffu;
    pa = pb & 0x7fffffffu;
    sgn = ua ^ ax;
    if ((ax > 0x7f800000u) || (pa > 0x7f800000u)) {
        r = a + p;                            /* NaN in, NaN out */
    } else if ((pb == 0x3f800000u) || (ax == 0u)) {
        r = a;                                /* identity; sig(0)^p = 0 */
    } else if ((pa == 0u) || (ax == 0x3f800000u)) {
        rb = sgn | 0x3f800000u;               /* p = 0 or |a| = 1: +-1 (also for p = +-inf) */
        (void)memcpy(&r, &rb, sizeof r);
    } else if (ax == 0x7f800000u) {
        rb = (pb < 0x80000000u) ? (sgn | 0x7f800000u) : sgn;  /* |a| = inf: +-inf or +-0 */
        (void)memcpy(&r, &rb, sizeof r);
    } else {
        if (ax < 0x00800000u) {
            /* subnormal: |a| = ax * 2^-149, and ax as a float is exact and normal (an integer
             * conversion: no flush-to-zero or denormals-are-zero mode touches it) */
            r = (float)(int32_t)ax;
            (void)memcpy(&ax, &r, sizeof ax);
            eadd = -149;
        }
        l = ftc_fast_spow_log2(ax, eadd, &e);
        y = p * ((float)e + l);               /* rough y, for the saturation only */
        if (y > 200.0f) {
            rb = sgn | 0x7f800000u;
            (void)memcpy(&r, &rb, sizeof r);
        } else if (y < -200.0f) {
            (void)memcpy(&r, &sgn, sizeof r);  /* +-0 */
        } else {
            /* |p| > 1024 with |y| <= 200 means e == 0 (|e + l| >= 0.48 otherwise), where
             * hi * e = 0: so |ph12| <= 2^22 and every integer below stays far from overflow */
            ph12 = (pa > 0x44800000u) ? 0 : (int32_t)(hi * 0x1p12f);
            r = ftc_fast_spow_exp2(e, l, p, ph12, lo, &n);
            r = ftc_fast_spow_scale(r, n, sgn);
        }
    }
    return r;
}

/* sig(a)^p for p prepared by ftc_fast_spow_prepare(p, &hi, &lo, &lim). */
static inline float ftc_fast_spow_prepared(float a, float p, float hi, float lo, uint32_t lim)
{
    uint32_t ua, ax, rb;
    int32_t e, n;
    float r, l;

    (void)memcpy(&ua, &a, sizeof ua);
    ax = ua & 0x7fffffffu;
    /* Normal a and 0 < p < 1 (lim != 0); anything else is rare and out of line, so that
     * the fast path stays in registers. */
    if ((ax - 0x00800000u) >= lim) {
        return ftc_fast_spow_rare(a, p, hi, lo);
    }
    l = ftc_fast_spow_log2(ax, 0, &e);
    r = ftc_fast_spow_exp2(e, l, p, (int32_t)(hi * 0x1p12f), lo, &n);
    /* 2^f * 2^n: add n to the exponent field.  For a normal and 0 < p < 1, y is in
     * (-126, 128) and the field stays in [1, 254]. */
    (void)memcpy(&rb, &r, sizeof rb);
    rb = (rb + ((uint32_t)n << 23)) | (ua ^ ax);
    (void)memcpy(&r, &rb, sizeof r);
    return r;
}
