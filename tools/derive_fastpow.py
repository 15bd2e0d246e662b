#!/usr/bin/env python3
"""Derive the tables and coefficients of templates/fastpow_float.c.inc, fastpow16_float.c.inc
and fastpow_double.c.inc.

ftc_fast_spow(a, p) = sign(a) * 2^(p * log2|a|) needs log2 of the mantissa and 2^f:

* float (spow: fast) and float16 (spow: fast16): the integer form (docs/fast-power.md).
  Per-row integer polynomials in u, the mantissa (resp. fraction) bits below the row's,
  read as a fraction in [0, 1) in Q32, evaluated by Horner with the high words of
  32x32->64 unsigned products: (1 + log2(1 + x)) 2^30 (+ 2^5, to round G >> 6 to Q24)
  and 2^(f + 2^-25) 2^30 (+ 2^6, to round E >> 7 to the significand).  Each row is
  interpolated at Chebyshev nodes in mpmath (exact to 120 bits, no LAPACK), its
  coefficients rounded to integers, then its constant shifted so that the row's error,
  measured on every input of the row through the same integer arithmetic as the C,
  is centred.  Reported: both tables' exhaustive errors (every 2^23 mantissas, every
  2^24 fractions), their monotonicity, and the bound for every p they give.
  float: log 128 rows of degree 2, exp 64 rows of degree 2 (<= 2.03 ulp);
  float16: 128 rows of degree 1 each (relative <= 8.5e-6).

* double: |a| = 2^e * m with m in [sqrt(1/2), sqrt(2)), t = m - 1 (exact), and

      log2(1 + t) ~= t + t * (r0 + r1 t + ... + r_{d-1} t^(d-1))

  i.e. a degree-d polynomial whose t^1 coefficient is split as 1 + r0 so that the
  leading term is exact and only the (smaller) correction carries rounding error.
  Fitted for minimax ABSOLUTE error on t in [sqrt(1/2) - 1, sqrt(2) - 1], because
  the error enters y = p * (e + log2 m) additively.

* 2^f for the fraction f = y - round(y) in [-1/2, 1/2]:

      2^f ~= 1 + f * (g0 + g1 f + ... + g_{d-1} f^(d-1))

  (the constant is exactly 1, so 2^0 == 1 and f >= 0 gives a result >= 1).
  Fitted for minimax RELATIVE error.

Method: Remez exchange on a dense grid, with every function value and every
linear solve done in numpy.longdouble (x87 80-bit on x86-64: 64-bit mantissa),
in the monomial basis the C code evaluates by Horner.  The coefficients are then
rounded to the target format one at a time, lowest order first, and the
remaining (higher-order) coefficients are re-fitted after each rounding so they
absorb the rounding error of the ones already fixed.  The fits are done for the
bracketed factors R(t), G(f) with the weight |t| resp. |f| / 2^f (a Haar system;
fitting t R(t) in {t, t^2, ...} directly is not, and Remez then stalls).

The output is bit-reproducible on x86-64 (tests/codegen/test_fastpow.py checks that the
fragments hold exactly these literals); with another longdouble the last bits of
the double coefficients may differ.  (The double's method, above "Method".)

Usage:  python3 tools/derive_fastpow.py            # every variant
        python3 tools/derive_fastpow.py float16    # only one (float, float16, double)
Prints the C table rows (float variants) or hex-float literals (double) ready to paste,
with their errors.
"""

from __future__ import annotations

import sys

import mpmath
import numpy as np

LD = np.longdouble
LN2 = np.log(LD(2))

# The exp2 interval is widened a hair so that the rounding slop of the reduced
# argument (|f| can exceed 1/2 by a few ulps of y) stays inside the fitted range.
LOG_LO = np.sqrt(LD(0.5)) - 1
LOG_HI = np.sqrt(LD(2)) - 1
EXP_LO = LD(-0.5) - LD(2) ** -14
EXP_HI = LD(0.5) + LD(2) ** -14

# Degrees (total degree of the polynomial) of the double: log 16, exp 9.
DEGREES = {"double": {"log": 16, "exp": 9}}
DTYPES = {"double": np.float64}


# ---------------------------------------------------------------- linear algebra
def solve_ld(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Gaussian elimination with partial pivoting in longdouble (numpy's solve is double-only)."""
    a = np.array(a, dtype=LD)
    b = np.array(b, dtype=LD)
    n = len(b)
    for k in range(n):
        piv = k + int(np.argmax(np.abs(a[k:, k])))
        if piv != k:
            a[[k, piv]] = a[[piv, k]]
            b[[k, piv]] = b[[piv, k]]
        m = a[k + 1:, k] / a[k, k]
        a[k + 1:, k:] -= np.outer(m, a[k, k:])
        b[k + 1:] -= m * b[k]
    x = np.zeros(n, dtype=LD)
    for k in range(n - 1, -1, -1):
        x[k] = (b[k] - np.dot(a[k, k + 1:], x[k + 1:])) / a[k, k]
    return x


# ---------------------------------------------------------------- Remez
def _alternating_extrema(err: np.ndarray, need: int) -> np.ndarray:
    """Indices of `need` points where err alternates in sign with large magnitude."""
    nz = np.nonzero(err)[0]
    if len(nz) == 0:
        return nz
    e = err[nz]
    # Maximal runs of constant sign; keep the largest |err| of each run.
    starts = np.concatenate(([0], np.nonzero(np.diff(np.sign(e)) != 0)[0] + 1))
    mag = np.abs(e)
    peak = np.maximum.reduceat(mag, starts)
    idx = []
    ends = np.append(starts[1:], len(e))
    for s0, s1, pk in zip(starts, ends, peak):
        idx.append(int(nz[s0 + int(np.argmax(mag[s0:s1] == pk))]))
    # Drop the smaller end until exactly `need` remain (keeps the alternation).
    while len(idx) > need:
        if abs(err[idx[0]]) < abs(err[idx[-1]]):
            idx.pop(0)
        else:
            idx.pop()
    return np.array(idx)


def remez(f, w, powers, lo, hi, grid=40001, iters=60):
    """Minimax fit of sum_k c_k x^powers[k] to f on [lo, hi] with weight w (err = w (f - P)).

    f and w map a longdouble array to a longdouble array.  Returns (coeffs, max weighted error).
    """
    powers = list(powers)
    n = len(powers)
    # Dense grid clustered at the ends (Chebyshev-like) plus the end points.
    u = np.cos(np.pi * np.arange(grid, dtype=LD) / LD(grid - 1))[::-1]
    x = (lo + hi) / 2 + (hi - lo) / 2 * u
    fx, wx = f(x), w(x)
    xp = [np.ones_like(x)]
    for _ in range(max(powers)):
        xp.append(xp[-1] * x)
    vander = np.stack([xp[k] for k in powers], axis=1)
    # Initial reference: alternation points of a weighted least-squares fit.  Unlike plain
    # Chebyshev extrema these stay away from zeros of the weight, where a reference point
    # would force the level to 0.  The fit solves the normal equations in longdouble with
    # our own elimination: LAPACK's lstsq gives last-bit differences between OpenBLAS kernels
    # (OPENBLAS_CORETYPE), which Remez carries into the printed coefficients.
    wv = wx[:, None] * vander
    c0 = solve_ld(wv.T @ wv, wv.T @ (wx * fx))
    ref = _alternating_extrema(wx * (fx - vander @ c0), n + 1)
    if len(ref) < n + 1:  # fall back to Chebyshev extrema
        ref = np.clip(np.searchsorted(u, -np.cos(np.pi * np.arange(n + 1) / n)), 0, grid - 1)
    best = None
    for _ in range(iters):
        # w_i P(x_i) + (-1)^i E = w_i f(x_i)   (rows scaled by the weight)
        a = np.zeros((n + 1, n + 1), dtype=LD)
        a[:, :n] = wx[ref, None] * vander[ref]
        a[:, n] = (-1.0) ** np.arange(n + 1)
        sol = solve_ld(a, wx[ref] * fx[ref])
        c = sol[:n]
        err = wx * (fx - vander @ c)
        emax = np.max(np.abs(err))
        if best is None or emax < best[1]:
            best = (c, emax)
        new = _alternating_extrema(err, n + 1)
        if len(new) < n + 1:
            break
        lev = np.abs(err[new])
        if (lev.max() - lev.min()) <= LD(1e-6) * lev.max() or np.array_equal(new, ref):
            break
        ref = new
    return best


def poly_ld(c, x):
    """sum_k c[k] x^k by Horner, in longdouble."""
    acc = np.zeros_like(x)
    for ck in reversed(list(c)):
        acc = acc * x + ck
    return acc


def fit_rounded(g, w, npow, lo, hi, dtype):
    """Coefficients c_0..c_{npow-1} of P(x) = sum c_k x^k ~ g, minimax in w (g - P), rounded
    to dtype lowest order first; after each rounding the rest are re-fitted to absorb it.

    With c_0..c_{j-1} fixed, the rest is fitted as (g - fixed part) / x^j in {1, x, ...}
    with the weight w |x|^j: the same error, but in a Haar system (see log_r_target).
    That re-fit gets ill-conditioned for large j at double precision levels, so it is
    kept only when it beats plain rounding of the current coefficient."""
    xs = np.linspace(lo, hi, 100001, dtype=LD)
    gx, wx = g(xs), w(xs)

    def max_err(c):
        return np.max(np.abs(wx * (gx - poly_ld(c, xs))))

    cur = list(remez(g, w, range(npow), lo, hi)[0])
    for j in range(npow):
        plain = cur[:j] + [LD(dtype(cur[j]))] + cur[j + 1:]
        if j + 1 < npow:
            done = plain[: j + 1]

            def residual(xx, done=done, j=j):
                r = g(xx) - poly_ld(done, xx)
                xx = np.where(xx == 0, LD(2) ** -40, xx)
                return r / xx ** (j + 1)

            def weight(xx, j=j):
                return w(xx) * np.abs(xx) ** (j + 1)

            c, _ = remez(residual, weight, range(npow - j - 1), lo, hi)
            refit = done + list(c)
            if max_err(refit) < max_err(plain):
                plain = refit
        cur = plain
    return cur


def _safe_div(num, x):
    """num / x with the removable singularity at x == 0 filled by the neighbour's limit."""
    x = np.where(x == 0, LD(2) ** -40, x)
    return num(x) / x


# The fitted forms have no constant term (log2(1+0) = 0 is built in as "t + t R(t)",
# 2^0 = 1 as "1 + f G(f)").  {t, t^2, ...} is not a Haar system on an interval
# containing 0, so instead of fitting t R(t) directly (Remez then converges to a
# non-optimal alternant) we fit R(t) in {1, t, ...} with the weight |t|: the weighted
# error |t| (R* - R) is exactly the error of the full polynomial.
def log_r_target(x):  # R*(t) = (log2(1 + t) - t) / t
    return _safe_div(lambda z: np.log1p(z) / LN2 - z, x)


def log_weight(x):  # absolute error of t + t R(t)
    return np.abs(x)


def exp_g_target(x):  # G*(f) = (2^f - 1) / f
    return _safe_div(lambda z: np.expm1(z * LN2), x)


def exp_weight(x):  # relative error of 1 + f G(f) against 2^f
    return np.abs(x) / np.exp2(x)


def horner_tail(coeffs, x, dtype):
    """x * (c0 + x (c1 + ...)) evaluated in dtype arithmetic, as the C code does."""
    acc = np.full_like(x, dtype(coeffs[-1]))
    for ck in reversed(coeffs[:-1]):
        acc = (acc * x + dtype(ck)).astype(dtype)
    return (x * acc).astype(dtype)


def c_literal(v, dtype) -> str:
    mant, _, exp = float(dtype(v)).hex().partition("p")
    mant = mant.rstrip("0").rstrip(".")
    return f"{mant}p{exp}" + ("f" if dtype is np.float32 else "")


# ---------------------------------------------------------------- float: integer form
# The float fragments (templates/fastpow_float.c.inc, fastpow16_float.c.inc) compute
# |a|^p = 2^(p log2|a|) in fixed point; every polynomial is a per-row integer polynomial
# in u, the bits below the row index read as a fraction in [0, 1) (Q32), evaluated by
# Horner with the high words of 32x32->64 unsigned products (floor(u c / 2^32)), so that
# every intermediate is a non-negative uint32:
#   log:  G = c0 + hi(u (c1 - hi(u (c2 - ...))))   ~ (1 + log2(1 + x)) 2^30 + 2^5, x = m / 2^23
#         (the signs of log2(1 + x)'s Taylor terms alternate: c1, c2, ... are magnitudes)
#   exp:  E = c0 + hi(u (c1 + hi(u (c2 + ...))))   ~ 2^(f + 2^-25) 2^30 + 2^6
# G >> 6 is 1 + log2(1 + x) in Q24, rounded; E >> 7 the 24 significand bits of 2^f (hidden bit
# included), rounded (f is Y's fraction, Y truncated by the product's high word: the 2^-25
# re-centres it).  Both tables approximate values in [2^30, 2^31], so no term can wrap.
INT_VARIANTS = {  # variant -> (log row bits, log degree, exp row bits, exp degree)
    "float": (7, 2, 6, 2),
    "float16": (7, 1, 7, 1),
}
LOG_BIAS, EXP_BIAS = 1 << 5, 1 << 6  # rounding of G >> 6 and E >> 7


def _hi(u: np.ndarray, c: np.ndarray) -> np.ndarray:
    """floor(u c / 2^32) of uint32 values u, c (the high word of the 64-bit product)."""
    return (u.astype(np.uint64) * c.astype(np.uint64)) >> np.uint64(32)


def int_horner(coef: np.ndarray, u: np.ndarray, sub: bool) -> np.ndarray:
    """The C's Horner scheme: coef[:, k] per input (rows looked up), u uint32; uint64 out (< 2^32 asserted)."""
    d = coef.shape[1] - 1
    acc = coef[:, d].astype(np.uint64)
    for k in range(d - 1, 0, -1):
        h = _hi(u, acc)
        ck = coef[:, k].astype(np.uint64)
        assert (not sub) or bool((ck >= h).all()), "an inner Horner value would wrap"
        acc = ck - h if sub else ck + h
        assert bool((acc < (1 << 32)).all())
    out = coef[:, 0].astype(np.uint64) + _hi(u, acc)
    assert bool((out < (1 << 32)).all()), "a Horner value would wrap"
    return out


def _row_fit(func, row: int, rows: int, deg: int, scale: int, bias: int, sub: bool) -> list[int]:
    """Integer coefficients (magnitudes) of func((row + u) / rows) * scale + bias, u in [0, 1):
    interpolation at Chebyshev nodes in mpmath (no LAPACK, reproducible), rounded."""
    mpmath.mp.prec = 120
    nodes = [(1 - mpmath.cos(mpmath.pi * (2 * k + 1) / (2 * deg + 2))) / 2 for k in range(deg + 1)]
    vals = [func((row + u) / rows) * scale + bias for u in nodes]
    a = mpmath.lu_solve(mpmath.matrix([[u ** j for j in range(deg + 1)] for u in nodes]), mpmath.matrix(vals))
    coef = [int(mpmath.nint(a[0]))]
    for j in range(1, deg + 1):
        v = a[j]
        sign = -1 if (sub and j % 2 == 0) else 1
        assert v * sign > 0, (row, j, v)
        coef.append(int(mpmath.nint(abs(v))))
    return coef


def _inputs(bits: int, rowbits: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every input of a table (`bits` fraction bits): (value as integer, row, u in Q32)."""
    k = np.arange(1 << bits, dtype=np.uint64)
    row = (k >> np.uint64(bits - rowbits)).astype(np.int64)
    u = ((k << np.uint64(32 - bits + rowbits)) & np.uint64(0xFFFFFFFF))
    return k, row, u


def _centre(table: np.ndarray, err: np.ndarray, row: np.ndarray) -> None:
    """Shift each row's c0 so that its error (in Q31 units) is centred."""
    for r in range(table.shape[0]):
        e = err[row == r]
        table[r, 0] -= int(np.round((e.max() + e.min()) / 2))


def log_int_table(variant: str) -> tuple[np.ndarray, dict[str, float]]:
    """The log table of an integer-form float fragment and its exhaustive error over all 2^23 mantissas."""
    rowbits, deg, _, _ = INT_VARIANTS[variant]
    rows = 1 << rowbits
    table = np.array([_row_fit(lambda x: 1 + mpmath.log(1 + x, 2), r, rows, deg, 2 ** 30, LOG_BIAS, True)
                      for r in range(rows)], dtype=np.int64)
    m, row, u = _inputs(23, rowbits)
    exact = np.log2(1 + m.astype(np.float64) * 2.0 ** -23)  # to 1e-16: 1e-7 units of the Q30 values
    for _ in range(2):
        g = int_horner(table[row], u, True)
        _centre(table, g.astype(np.float64) - ((1 + exact) * 2 ** 30 + LOG_BIAS), row)
    g = int_horner(table[row], u, True)
    # G >> 6 below 2^25 (log2(1 + x) below 1 in Q24), so that the exponent field 254 plus it
    # cannot wrap: a uniform shift of every row keeps the table monotone
    excess = int(g.max()) - (2 ** 31 - 1)
    if excess > 0:
        table[:, 0] -= excess
        g = int_horner(table[row], u, True)
    q24 = (g >> np.uint64(6)).astype(np.int64) - (1 << 24)
    err = q24 - exact * 2 ** 24
    # monotone within the binade and into the next one (L' = field + 1 + log2(1 + x))
    stats = {"err_q24": float(np.max(np.abs(err))),
             "monotone": bool((np.diff(q24) >= 0).all()) and int(q24[-1]) <= int(q24[0]) + (1 << 24)}
    return table, stats


def exp_int_table(variant: str) -> tuple[np.ndarray, dict[str, float]]:
    """The 2^f table and its exhaustive error over all 2^24 fractions f (Q24) of Y."""
    _, _, rowbits, deg = INT_VARIANTS[variant]
    rows = 1 << rowbits
    half = mpmath.mpf(2) ** -25
    table = np.array([_row_fit(lambda f: mpmath.power(2, f + half), r, rows, deg, 2 ** 30, EXP_BIAS, False)
                      for r in range(rows)], dtype=np.int64)
    f, row, u = _inputs(24, rowbits)
    exact = np.exp2(f.astype(np.float64) * 2.0 ** -24 + 2.0 ** -25) - 1
    for _ in range(2):
        e = int_horner(table[row], u, False)
        _centre(table, e.astype(np.float64) - ((1 + exact) * 2 ** 30 + EXP_BIAS), row)
    e = int_horner(table[row], u, False)
    mant = (e >> np.uint64(7)).astype(np.int64) - (1 << 23)
    err = mant - exact * 2 ** 23
    rel = err / ((1 + exact) * 2 ** 23)
    stats = {"err_q23": float(np.max(np.abs(err))), "rel": float(np.max(np.abs(rel))),
             "monotone": bool((np.diff(mant) >= 0).all()) and int(mant[-1]) <= int(mant[0]) + (1 << 23),
             "at0": int(mant[0])}
    return table, stats


def int_bound(log_err_q24: float, exp_err_q23: float) -> tuple[float, float]:
    """The error bound for every p in (0, 1) from the two exhaustive sweeps: (ulps, relative).

    Y = p log2|a| is formed as Y^ with |Y^ + 2^-25 - Y| <= p eL 2^-24 + 2^-25 =: D (eL the log
    table's error in Q24 units; the product's floor loses [0, 1) units, which the 2^-25 of the exp
    table re-centres), and the result is 2^n (1 + M 2^-23) with |M - (2^(f + 2^-25) - 1) 2^23| <= eE:
    |y^ - y| <= eE 2^(n-23) + y (2^D - 1), n <= floor(log2 y) + 1, so in ulps of y at most
    2 eE + 2^24 (2^D - 1), and relative at most eE 2^-23 2^D + 2^D - 1."""
    d = (LD(log_err_q24) + LD(0.5)) * LD(2) ** -24
    grow = np.exp2(d) - 1
    return float(2 * LD(exp_err_q23) + LD(2) ** 24 * grow), float(LD(exp_err_q23) * LD(2) ** -23 * np.exp2(d) + grow)


def derive_int(variant: str, verbose: bool = True) -> dict[str, list[str]]:
    """Both tables of an integer-form float fragment as C initialiser rows, with their exhaustive errors."""
    lt, ls = log_int_table(variant)
    et, es = exp_int_table(variant)
    assert ls["monotone"] and es["monotone"], (ls, es)
    ulps, rel = int_bound(ls["err_q24"], es["err_q23"])
    out = {"log": [", ".join(f"{int(c):#010x}u" for c in row) for row in lt],
           "exp": [", ".join(f"{int(c):#010x}u" for c in row) for row in et],
           "bound": [f"{ls['err_q24']:.4f}", f"{es['err_q23']:.4f}", f"{ulps:.3f}", f"{rel:.4g}"]}
    if verbose:
        print(f"/* ---- {variant} (integer form) ---- */")
        print(f"/* log2(1 + x), {lt.shape[0]} rows of degree {lt.shape[1] - 1}: |G >> 6 - (1 + log2(1 + x)) 2^24| <= "
              f"{ls['err_q24']:.4f} (Q24 units, all 2^23 mantissas), monotone */")
        for row in out["log"]:
            print(f"    {{{row}}},")
        print(f"/* 2^f, {et.shape[0]} rows of degree {et.shape[1] - 1}: |E >> 7 - 2^(f + 2^-25) 2^23| <= "
              f"{es['err_q23']:.4f} (mantissa units, all 2^24 f), relative {es['rel']:.3e}, monotone */")
        for row in out["exp"]:
            print(f"    {{{row}}},")
        print(f"/* every p in (0, 1), every normal a: <= {ulps:.3f} ulp, relative <= {rel:.4g}"
              f" (2^{np.log2(rel):.2f}) */")
        print()
    return out


def derive(variant: str, verbose: bool = True) -> dict[str, list[str]]:
    """Fit, round and report both polynomials or tables of one variant; returns the C literals:
    double: "log" and "exp" coefficients lowest order first; float, float16: "log" and "exp"
    table rows, "bound" (the two tables' errors, the bound in ulps and relative)."""
    if variant in INT_VARIANTS:
        return derive_int(variant, verbose)
    dtype = DTYPES[variant]
    deg = DEGREES[variant]
    suffix = "f" if dtype is np.float32 else ""
    out: dict[str, list[str]] = {}

    # log2(1 + t) = t + t R(t)
    r = fit_rounded(log_r_target, log_weight, deg["log"], LOG_LO, LOG_HI, dtype)
    xs = np.linspace(LOG_LO, LOG_HI, 100001, dtype=LD)
    exact = np.log1p(xs) / LN2
    approx = np.max(np.abs(exact - xs - xs * poly_ld(r, xs)))
    t = xs.astype(dtype)  # arguments the C code can see
    tl = t.astype(LD)
    evald = (t + horner_tail(r, t, dtype)).astype(dtype).astype(LD)
    ev_err = np.max(np.abs(evald - np.log1p(tl) / LN2))
    out["log"] = [c_literal(ck, dtype) for ck in r]

    # 2^f = 1 + f G(f)
    g = fit_rounded(exp_g_target, exp_weight, deg["exp"], EXP_LO, EXP_HI, dtype)
    xs = np.linspace(EXP_LO, EXP_HI, 100001, dtype=LD)
    exact = np.exp2(xs)
    approx_e = np.max(np.abs((1 + xs * poly_ld(g, xs)) / exact - 1))
    f = xs.astype(dtype)
    fl = f.astype(LD)
    evald = (dtype(1) + horner_tail(g, f, dtype)).astype(dtype).astype(LD)
    ev_err_e = np.max(np.abs(evald / np.exp2(fl) - 1))
    out["exp"] = [c_literal(ck, dtype) for ck in g]

    if verbose:
        print(f"/* ---- {variant} ---- */")
        print(f"/* log2(1+t) ~= t + t*R(t), deg {deg['log']}, t in [sqrt(1/2)-1, sqrt(2)-1]:")
        print(f"   approximation |abs err| <= {float(approx):.3e};"
              f" {dtype.__name__} Horner incl. rounding <= {float(ev_err):.3e}")
        print("   R(t) = r0 + r1 t + ..., Horner from the top: */")
        lits = out["log"]
        print(f"    r = {lits[-1]};")
        for lit in reversed(lits[:-1]):
            print(f"    r = r * t + {lit};".replace("+ -", "- "))
        print("    l = t + t * r;")
        print(f"/* 2^f ~= 1 + f*G(f), deg {deg['exp']}, f in [-1/2, 1/2] (+2^-14 slack):")
        print(f"   approximation |rel err| <= {float(approx_e):.3e};"
              f" {dtype.__name__} Horner incl. rounding <= {float(ev_err_e):.3e} */")
        lits = out["exp"]
        print(f"    q = {lits[-1]};")
        for lit in reversed(lits[:-1]):
            print(f"    q = q * f + {lit};".replace("+ -", "- "))
        print(f"    q = 1.0{suffix} + f * q;")
        print()
    return out


def main(argv: list[str]) -> int:
    variants = argv[1:] or ["float", "float16", "double"]
    for v in variants:
        if v not in INT_VARIANTS and v != "double":
            print(f"unknown variant {v!r} (float, float16 or double)", file=sys.stderr)
            return 2
        derive(v)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
