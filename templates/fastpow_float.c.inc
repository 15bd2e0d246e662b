/* ftc_fast_spow, float variant: signed power sig(a)^p = sign(a) * |a|^p.
 *
 * Measured (tests/codegen/test_fastpow.py, x86-64 gcc 12 -std=c99 -O2, bit-identical at -O0):
 *   every float |a| in [2^-40, 2^40], exhaustively, p in {1, .9, .8, .75, .6, .5, .4,
 *   .3, .25, .1, .999, 1-2^-24, .6666667, .001}: max error 1.89 ulp against the exact
 *   value (p = 1-2^-24; 1.75 at p = .9, 1.37 at p = .5, 1.21 at p = .1), i.e. at most
 *   2 ulp from the correctly rounded result (1 ulp for p <= 0.5); random p in (0, 1]:
 *   <= 2 ulp; all finite |a| incl. subnormal (sampled): <= 2 ulp.  With FMA
 *   contraction (-ffp-contract=fast) <= 1.4 ulp.  p == 1 is exact.
 * Cost: Cortex-M4F, arm-none-eabi-gcc 12 -O2 -std=c99: 88 instructions per call on
 *   the fast path (QEMU instruction trace; newlib powf + copysignf: 261); x86-64:
 *   ~82 instructions per call (callgrind; glibc powf + copysignf: ~80).
 *
 * Method: |a|^p = 2^(p * log2|a|).
 *   log2|a| = e + log2(m), m in [sqrt(1/2), sqrt(2)), from the exponent bits
 *             (memcpy, no type punning); t = m - 1 is exact and
 *             log2(1 + t) ~= t + t*R(t), R of degree 7 (minimax, absolute error).
 *   y = p*e + p*log2(m) is kept as y1 + q: p is split into 12-bit halves so that
 *             p*e = ph*e + pl*e exactly; the integer part n = round(y) comes from
 *             the 1.5*2^23 trick and f = (y1 - n) + q in [-1/2, 1/2] (y1 - n exact).
 *   2^f ~= 1 + f*G(f), G of degree 5 (minimax, relative error), and n is added
 *             straight into the exponent bits.
 * Coefficients: tools/derive_fastpow.py float.  Single precision only: every
 * literal is f-suffixed, no double arithmetic, no libm, no division, no tables,
 * no global state (Cortex-M4F FPU).  Products that must be exact are exact in any
 * case, so the accuracy does not depend on FMA contraction (-ffp-contract; the
 * last bit may differ).  On Cortex-M4F plain -std=c99 (no contraction) is the
 * faster build: VMUL + VADD take 2 cycles, a fused VFMA 3.  Needs
 * IEEE-754 binary32 with round-to-nearest and FLT_EVAL_METHOD 0 (as on Cortex-M4F
 * and x86-64); not valid under -ffast-math (it would fold the rounding trick).
 *
 * Domain and special values (p is meant to be in (0, 1]):
 *   p == 1             -> a, exactly (also -0, inf, NaN)
 *   a or p NaN         -> NaN
 *   a == +-0           -> a (sig(0)^p = 0, the sign of zero is kept)
 *   a == +-inf         -> +-inf for p > 0, +-1 for p == 0, +-0 for p < 0
 *   p == 0, a finite   -> +-1
 *   subnormal a        -> handled (scaled by 2^24); subnormal results are rounded once
 *   p < 0 or p > 1     -> sign(a)*|a|^p with overflow to +-inf and underflow to +-0
 * The result is odd in a bit for bit: spow(-a, p) == -spow(a, p).
 */
#include <float.h>
#include <stdint.h>
#include <string.h>

#if FLT_RADIX != 2 || FLT_MANT_DIG != 24 || FLT_MAX_EXP != 128
#error "ftc_fast_spow (float) needs IEEE-754 binary32 float"
#endif

static float ftc_fast_spow(float a, float p)
{
    uint32_t ua, ax, sgn, k, mb, pb, wb, rb;
    int32_t e;
    int slow = 0;
    float m, t, r, l, fe, ph, pl, y1, q, s, nf, f;

    memcpy(&ua, &a, sizeof ua);
    memcpy(&pb, &p, sizeof pb);
    ax = ua & 0x7fffffffu;
    sgn = ua ^ ax;

    /* Rare cases: a zero, subnormal, inf or NaN; or p outside (0, 1) (incl. NaN):
     * 0 < p < 1 exactly when the bits of p are in [1, 0x3f7fffff]. */
    if ((ax - 0x00800000u >= 0x7f000000u) || (pb - 1u >= 0x3f7fffffu)) {
        if (a != a || p != p)
            return a + p;                     /* NaN in, NaN out */
        if (p == 1.0f || ax == 0u)
            return a;                         /* identity; sig(0)^p = 0 */
        if (p == 0.0f || ax == 0x3f800000u || ax == 0x7f800000u) {
            /* p = 0 or |a| = 1: +-1 (also for p = +-inf);  |a| = inf: +-inf or +-0 */
            rb = (p == 0.0f || ax == 0x3f800000u) ? 0x3f800000u : p > 0.0f ? 0x7f800000u : 0u;
            rb |= sgn;
            memcpy(&r, &rb, sizeof r);
            return r;
        }
        if (ax < 0x00800000u) {
            /* subnormal: the bits of |a| * 2^24 less 24 in the exponent field
             * (mod 2^32), which the offset below turns back into the right e */
            m = a * 0x1p24f;
            memcpy(&ax, &m, sizeof ax);
            ax = (ax & 0x7fffffffu) - 0x0c000000u;
        }
        slow = 1;
    }

    /* |a| = 2^e * m, m in [sqrt(1/2), sqrt(2)): offset the bits by those of sqrt(1/2)
     * (0x3f3504f3) plus 2^31, the field from bit 23 up then holds e + 256. */
    k = ax + 0x40cafb0du;                     /* = ax - 0x3f3504f3 + 2^31, no wrap */
    e = (int32_t)(k >> 23) - 256;
    mb = (k & 0x007fffffu) + 0x3f3504f3u;
    memcpy(&m, &mb, sizeof m);
    t = m - 1.0f;                             /* exact (Sterbenz) */

    /* log2(1 + t) = t + t*R(t), |error| <= 5.3e-8 on [sqrt(1/2)-1, sqrt(2)-1] */
    r = -0x1.2a7c18p-3f;
    r = r * t + 0x1.e526cap-3f;
    r = r * t - 0x1.001218p-2f;
    r = r * t + 0x1.2596a4p-2f;
    r = r * t - 0x1.70bab4p-2f;
    r = r * t + 0x1.ec7b64p-2f;
    r = r * t - 0x1.7155bap-1f;
    r = r * t + 0x1.c551c8p-2f;
    l = t + t * r;

    /* y = p*(e + l) = y1 + q with y1 = ph*e exact and q = p*l + pl*e (pl*e exact). */
    pb &= 0xfffff000u;                        /* ph: the top 12 significant bits */
    memcpy(&ph, &pb, sizeof ph);
    pl = p - ph;                              /* exact, <= 12 significant bits */
    fe = (float)e;
    y1 = ph * fe;                             /* exact: 12 bits * 8 bits */
    q = p * l + pl * fe;

    /* n = round(y) by the 1.5*2^23 trick: the low bits of s then hold n. */
    s = (y1 + q) + 0x1.8p23f;
    memcpy(&wb, &s, sizeof wb);
    nf = s - 0x1.8p23f;
    f = (y1 - nf) + q;                        /* y1 - nf exact; |f| <= 1/2 + tiny */

    /* 2^f = 1 + f*G(f), relative error <= 3.4e-9 on [-1/2, 1/2] */
    r = 0x1.41bd96p-13f;
    r = r * f + 0x1.5f071ap-10f;
    r = r * f + 0x1.3b2d94p-7f;
    r = r * f + 0x1.c6af7ep-5f;
    r = r * f + 0x1.ebfbdcp-3f;
    r = r * f + 0x1.62e43p-1f;
    r = 1.0f + f * r;

    if (!slow) {
        /* 2^f * 2^n: add n to the exponent field.  For a normal and 0 < p < 1,
         * y is in (-126, 128) and the field stays in [1, 254]; wb << 23 is
         * n << 23 (mod 2^32) because 0x4b400000 << 23 == 0 (mod 2^32). */
        memcpy(&rb, &r, sizeof rb);
        rb = (rb + (wb << 23)) | sgn;
    } else {
        /* p outside (0, 1) or subnormal a: saturate on a rough y (only here is n
         * converted to int, so a huge y above was harmless), then scale in two
         * exact-range steps so that a subnormal result is rounded once. */
        int32_t n, n1;
        float s1, s2;
        s = p * (fe + l);
        if (s > 200.0f) {
            rb = sgn | 0x7f800000u;
        } else if (s < -200.0f) {
            rb = sgn;
        } else {
            n = (int32_t)nf;                  /* |nf| <= 201: exact, defined */
            if (n > 130)
                n = 130;
            if (n < -152)
                n = -152;
            n1 = n / 2;
            rb = (uint32_t)(n1 + 127) << 23;
            memcpy(&s1, &rb, sizeof s1);
            rb = (uint32_t)(n - n1 + 127) << 23;
            memcpy(&s2, &rb, sizeof s2);
            r = (r * s1) * s2;
            memcpy(&rb, &r, sizeof rb);
            rb |= sgn;
        }
    }
    memcpy(&r, &rb, sizeof r);
    return r;
}
