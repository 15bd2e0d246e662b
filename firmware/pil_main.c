/* Processor-in-the-loop harness for an ftcgen controller (docs/c-api.md).
 *
 * Build with, e.g.
 *   -DPIL_HEADER='"sea.h"' -DPIL_PREFIX=sea -DPIL_N=SEA_N
 * and a host-written "pil_data.h" on the include path, which defines
 *   PIL_TICKS, PIL_DATA_N, PIL_REAL_SIZE and
 *   static const pil_real pil_x[PIL_TICKS][PIL_DATA_N];
 * and optionally
 *   PIL_HAVE_REF    with  static const pil_real pil_r[PIL_TICKS][PIL_DATA_N + 1];  (use _step_ref)
 *   PIL_START_TICK  (calls _set_tick before the first step)
 *   PIL_HAVE_REL    with  static const unsigned char pil_rel[PIL_TICKS];  a tick whose
 *                   flag is 1 steps with x = x* + pil_x[k], x* from _reference on the
 *                   target just before the step (outside the marks): zero or tiny
 *                   errors exactly, for the adversarial instruction counts
 *   PIL_MEAS        with PIL_M=<NAME>_M: the rows are the measured states y of a controller
 *                   with sensors:, stepped with _step_meas (_step_meas_ref with PIL_HAVE_REF)
 *   PIL_COUNTS      with PIL_MEAS, integer encoders (sensors.counts_per_unit): the rows are whole
 *                   counts, converted to int32_t before the marks and stepped with _step_counts
 *                   (_step_counts_ref with PIL_HAVE_REF)
 *   PIL_STACK_PROBE (target only: paint the stack below main's frame before each
 *                    step and print "STACK <peak bytes>" after PIL END)
 *
 * Output, one line each (or "PIL INIT FAILED" and exit status 1 when _init refuses
 * the defaults):
 *   PIL BEGIN
 *   T <tick index> <return code> <hex bits of u>      (once per tick)
 *   PIL END
 * pil_mark_begin()/pil_mark_end() bracket every step call so an instruction
 * trace (qemu -d exec) can isolate exactly one step and its callees.
 */
#include <stdint.h>
#include <string.h>

#include "semihost.h"
#include PIL_HEADER

#define PIL_CAT_(a, b) a##b
#define PIL_CAT(a, b) PIL_CAT_(a, b)
#define PIL_FN(suffix) PIL_CAT(PIL_PREFIX, suffix)

typedef PIL_FN(_real) pil_real;
typedef PIL_FN(_ctrl) pil_ctrl;

#include "pil_data.h"

/* Compile-time checks (C99 has no _Static_assert). */
#if defined(PIL_COUNTS) && !defined(PIL_MEAS)
#error "PIL_COUNTS needs PIL_MEAS and PIL_M"
#endif
#ifdef PIL_MEAS
#ifdef PIL_HAVE_REL
#error "PIL_HAVE_REL steps x* + x: not for measured-state rows"
#endif
typedef char pil_check_n[(PIL_DATA_N == PIL_M) ? 1 : -1];
#else
typedef char pil_check_n[(PIL_DATA_N == PIL_N) ? 1 : -1];
#endif
typedef char pil_check_real[(PIL_REAL_SIZE == sizeof(pil_real)) ? 1 : -1];
#ifdef PIL_HAVE_REF
typedef char pil_check_r[(sizeof pil_r[0] == (PIL_N + 1) * sizeof(pil_real)) ? 1 : -1];
#endif

void pil_mark_begin(void);
void pil_mark_end(void);
int main(void);

/* noinline + an asm barrier keep these as real, distinct call targets in the trace. */
__attribute__((noinline)) void pil_mark_begin(void)
{
    __asm__ volatile("" ::: "memory");
}

__attribute__((noinline)) void pil_mark_end(void)
{
    __asm__ volatile("" ::: "memory");
}

#if defined(PIL_STACK_PROBE) && !defined(PIL_HOST)
#define PIL_PROBE_WORDS 2048u /* 8 KiB: far above any step's need, far below the RAM size */
#define PIL_PAINT 0xC5A5C5A5u

/* Stack pointer of the caller: its frame ends here, the step's frames start below. */
static inline __attribute__((always_inline)) volatile uint32_t *probe_base(void)
{
    uintptr_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    return (volatile uint32_t *)(sp & ~(uintptr_t)3u) - PIL_PROBE_WORDS;
}
#endif

static char *put_dec(char *p, unsigned long v)
{
    char tmp[24];
    int n = 0;

    do {
        tmp[n++] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v != 0u);
    while (n > 0) {
        *p++ = tmp[--n];
    }
    return p;
}

static char *put_int(char *p, int v)
{
    if (v < 0) {
        *p++ = '-';
        return put_dec(p, 0ul - (unsigned long)v);
    }
    return put_dec(p, (unsigned long)v);
}

/* Bits of v, most significant nibble first (the target is little-endian). */
static char *put_bits(char *p, pil_real v)
{
    static const char hex[] = "0123456789abcdef";
    unsigned char b[sizeof(pil_real)];
    size_t i = sizeof(pil_real);

    memcpy(b, &v, sizeof b);
    while (i-- > 0u) {
        *p++ = hex[b[i] >> 4];
        *p++ = hex[b[i] & 0x0Fu];
    }
    return p;
}

static void print_tick(unsigned long k, int rc, pil_real u)
{
    char line[64];
    char *p = line;

    *p++ = 'T';
    *p++ = ' ';
    p = put_dec(p, k);
    *p++ = ' ';
    p = put_int(p, rc);
    *p++ = ' ';
    p = put_bits(p, u);
    *p++ = '\n';
    *p = '\0';
    sh_write0(line);
}

int main(void)
{
    static pil_ctrl ctrl;
    unsigned long k;
#if defined(PIL_STACK_PROBE) && !defined(PIL_HOST)
    /* Painted and scanned inline in main: a helper call would use the region itself. */
    volatile uint32_t *const base = probe_base();
    long peak = 0;
    char line[32];
#endif

    if (PIL_FN(_init)(&ctrl) != 0) {
        sh_write0("PIL INIT FAILED\n"); /* the defaults were refused: no step would run */
        return 1;
    }
#ifdef PIL_START_TICK
    PIL_FN(_set_tick)(&ctrl, (uint64_t)PIL_START_TICK);
#endif
    sh_write0("PIL BEGIN\n");
    for (k = 0; k < (unsigned long)PIL_TICKS; ++k) {
        pil_real u = 0;
        int rc;

#if defined(PIL_STACK_PROBE) && !defined(PIL_HOST)
        {
            unsigned int w;
            for (w = 0; w < PIL_PROBE_WORDS; ++w) {
                base[w] = PIL_PAINT;
            }
        }
#endif
#ifdef PIL_HAVE_REL
        pil_real xs[PIL_N + 1];
        const pil_real *x = pil_x[k];
        if (pil_rel[k] != 0u) {
            unsigned int i;
            PIL_FN(_reference)(&ctrl, xs);
            for (i = 0; i < (unsigned int)PIL_N; ++i) {
                xs[i] += pil_x[k][i];
            }
            x = xs;
        }
#else
        const pil_real *x = pil_x[k];
#endif
#ifdef PIL_COUNTS
        int32_t counts[PIL_M];
        {
            unsigned int i;
            for (i = 0; i < (unsigned int)PIL_M; ++i) {
                counts[i] = (int32_t)x[i];
            }
        }
#endif
        pil_mark_begin();
#if defined(PIL_COUNTS) && defined(PIL_HAVE_REF)
        rc = PIL_FN(_step_counts_ref)(&ctrl, counts, pil_r[k], &u);
#elif defined(PIL_COUNTS)
        rc = PIL_FN(_step_counts)(&ctrl, counts, &u);
#elif defined(PIL_MEAS) && defined(PIL_HAVE_REF)
        rc = PIL_FN(_step_meas_ref)(&ctrl, x, pil_r[k], &u);
#elif defined(PIL_MEAS)
        rc = PIL_FN(_step_meas)(&ctrl, x, &u);
#elif defined(PIL_HAVE_REF)
        rc = PIL_FN(_step_ref)(&ctrl, x, pil_r[k], &u);
#else
        rc = PIL_FN(_step)(&ctrl, x, &u);
#endif
        pil_mark_end();
#if defined(PIL_STACK_PROBE) && !defined(PIL_HOST)
        {
            unsigned int w = 0;
            while (w < PIL_PROBE_WORDS && base[w] == PIL_PAINT) {
                ++w;
            }
            /* All words overwritten: the step may have gone deeper still (reported as -1). */
            if (w == 0u) {
                peak = -1;
            } else if (peak >= 0 && (long)(4u * (PIL_PROBE_WORDS - w)) > peak) {
                peak = (long)(4u * (PIL_PROBE_WORDS - w));
            }
        }
#endif
        print_tick(k, rc, u);
    }
    sh_write0("PIL END\n");
#if defined(PIL_STACK_PROBE) && !defined(PIL_HOST)
    {
        char *p = line + 6;
        memcpy(line, "STACK ", 6u);
        p = put_int(p, (int)peak);
        *p++ = '\n';
        *p = '\0';
        sh_write0(line);
    }
#endif
    return 0;
}
