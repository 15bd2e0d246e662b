/* The parts of an exponent p that ftc_fast_spow_prepared takes: q = p 2^32 and
 * c = 126 2^24 - p 2^31 (mod 2^32), exact for 2^-5 <= p < 1 (p 2^32 is then an integer below
 * 2^32), and lim = 0xfe000000, the bound of the fast path (normal a).  For p == 1: q = 0,
 * c = 1, lim = 0 (every a takes the rare path, which returns a); for any other p (NaN,
 * p < 2^-5, p > 1): q = c = lim = 0 (the power is NaN). */
static void ftc_fast_spow_prepare(float p, uint32_t *q, uint32_t *c, uint32_t *lim)
{
    uint32_t pb;
    (void)memcpy(&pb, &p, sizeof pb);
    if ((pb >= 0x3d000000u) && (pb < 0x3f800000u)) {
        *q = (uint32_t)(p * 0x1p32f);          /* exact: p * 2^32 is an integer < 2^32 */
        *c = 0x7e000000u - (*q >> 1);
        *lim = 0xfe000000u;
    } else {
        *q = 0u;
        *c = 0u;
        *lim = 0u;
        if (pb == 0x3f800000u) {
            *c = 1u;                          /* p == 1: the identity */
        }
    }
}

/* Everything but a normal a with 2^-5 <= p < 1 (see the table of special values above). */
static float ftc_fast_spow_rare(float a, uint32_t q, uint32_t c)
{
    uint32_t ua, ax, rb, y;
    float r = a;                              /* p == 1; +-0; +-inf; NaN */

    (void)memcpy(&ua, &a, sizeof ua);
    ax = ua & 0x7fffffffu;
    if (q == 0u) {
        if (c == 0u) {
            rb = 0x7fc00000u;                 /* an exponent the power does not take: NaN */
            (void)memcpy(&r, &rb, sizeof r);
        }
    } else if ((ax != 0u) && (ax < 0x00800000u)) {
        /* subnormal: |a| = ax 2^-149, and ax as a float is exact and normal (an integer
         * conversion: no flush-to-zero mode touches it); less 85 in its exponent field it is
         * |a| 2^64.  Y = p log2(|a| 2^64) - 64 p: c less q / 4 (exact), then + 64 more so that
         * 2^Y 2^64 is normal; the scaling by 2^-64 rounds once. */
        r = (float)(int32_t)ax;
        (void)memcpy(&rb, &r, sizeof rb);
        y = (c - (q >> 2)) + ftc_fast_spow_hi(q, ftc_fast_spow_log2((rb - 0x2a800000u) << 1));
        rb = ftc_fast_spow_exp2(y + 0x40000000u, ua ^ ax);
        (void)memcpy(&r, &rb, sizeof r);
        r = r * 0x1p-64f;
    } else {
        /* +-0, +-inf, NaN: r = a */
    }
    return r;
}

/* sig(a)^p for p prepared by ftc_fast_spow_prepare(p, &q, &c, &lim). */
static inline float ftc_fast_spow_prepared(float a, uint32_t q, uint32_t c, uint32_t lim)
{
    uint32_t ua, ax2, rb;
    float r;

    (void)memcpy(&ua, &a, sizeof ua);
    ax2 = ua << 1;
    /* Normal a and 2^-5 <= p < 1 (lim != 0); anything else is rare and out of line, so that
     * the fast path stays in registers. */
    if ((ax2 - 0x01000000u) >= lim) {
        return ftc_fast_spow_rare(a, q, c);
    }
    rb = ftc_fast_spow_exp2(c + ftc_fast_spow_hi(q, ftc_fast_spow_log2(ax2)), ua & 0x80000000u);
    (void)memcpy(&r, &rb, sizeof r);
    return r;
}
