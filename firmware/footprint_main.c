/* Smallest program that keeps every Sec. 7 entry point of one ftcgen controller, so that
 * the linked ELF (with --gc-sections) shows what the controller costs in a firmware:
 * its own code plus the libm and libgcc code it pulls in.
 *
 * Build with -DPIL_HEADER='"sea.h"' -DPIL_PREFIX=sea -DPIL_N=SEA_N (and -DPIL_MEAS
 * -DPIL_M=SEA_M for a controller with sensors:, whose Sec. 9 entry points are kept too), link with startup.c,
 * semihost.c and the controller object.
 */
#include <stdint.h>

#include "semihost.h"
#include PIL_HEADER

#define FP_CAT_(a, b) a##b
#define FP_CAT(a, b) FP_CAT_(a, b)
#define FP_FN(suffix) FP_CAT(PIL_PREFIX, suffix)

typedef FP_FN(_real) fp_real;

int main(void);

int main(void)
{
    static FP_FN(_ctrl) ctrl;
    static FP_FN(_params) params;
    /* volatile: the compiler must not fold the calls away on all-zero data. */
    static volatile fp_real x[PIL_N];
    static volatile fp_real r[PIL_N + 1];
    fp_real xv[PIL_N], rv[PIL_N + 1], xs[PIL_N + 1], u = 0;
    int i, rc;

    for (i = 0; i < PIL_N; ++i) {
        xv[i] = x[i];
        rv[i] = r[i];
    }
    rv[PIL_N] = r[PIL_N];
    rc = FP_FN(_init)(&ctrl);
    FP_FN(_default_params)(&params);
    rc += FP_FN(_set_params)(&ctrl, &params);
    FP_FN(_set_tick)(&ctrl, FP_FN(_tick)(&ctrl) + 1u);
    FP_FN(_reference)(&ctrl, xs);
    rc += FP_FN(_step)(&ctrl, xv, &u);
    rc += FP_FN(_step_ref)(&ctrl, xv, rv, &u);
#ifdef PIL_MEAS
    FP_FN(_reset_estimator)(&ctrl);
    rc += FP_FN(_step_meas)(&ctrl, xv, &u);
    rc += FP_FN(_step_meas_ref)(&ctrl, xv, rv, &u);
    FP_FN(_estimate)(&ctrl, xv);
    u += xv[0];
#endif
    rc += (int)(FP_FN(_status)(&ctrl) & 1u);
    x[0] = u + xs[0];
    return rc == 0 ? 0 : 1;
}
