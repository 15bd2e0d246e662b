#!/usr/bin/env python3
"""Derive the polynomial coefficients of templates/fastpow_{float,double}.c.inc.

ftc_fast_spow(a, p) = sign(a) * 2^(p * log2|a|) needs log2 of the mantissa and 2^f:

* float: log2 of z = |a| / 2^e in [0.699, 1.398) by an "accurate table" (Gal): 32 rows
  {c, 1/c, log2 c}, one per 1/32 of z's binade fraction (z's bits less 0x3f330000, top
  5 fraction bits), c the float nearest the row's middle (within 1024 ulps) whose log2
  is closest to a float, so that the table's log2 c is good to ~4e-11; then
  r = (z - c) * (1/c) (z - c exact) and log2(z) = log2 c + r A(r), A of degree 2 fitted
  for minimax ABSOLUTE error of r A(r) on |r| <= the largest |r| of any row.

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
the double coefficients may differ.

Usage:  python3 tools/derive_fastpow.py            # both variants
        python3 tools/derive_fastpow.py float      # only one
Prints C hex-float literals ready to paste, plus the approximation errors of the
rounded polynomials (evaluated exactly, i.e. in longdouble) and of a float32 /
float64 Horner evaluation of them.
"""

from __future__ import annotations

import sys

import numpy as np

LD = np.longdouble
LN2 = np.log(LD(2))

# The exp2 interval is widened a hair so that the rounding slop of the reduced
# argument (|f| can exceed 1/2 by a few ulps of y) stays inside the fitted range.
LOG_LO = np.sqrt(LD(0.5)) - 1
LOG_HI = np.sqrt(LD(2)) - 1
EXP_LO = LD(-0.5) - LD(2) ** -14
EXP_HI = LD(0.5) + LD(2) ** -14

# Degrees (total degree of the polynomial).  float: log 3 (after the table), exp 6;
# double: log 16, exp 9.
DEGREES = {
    "float": {"log": 3, "exp": 6},
    "double": {"log": 16, "exp": 9},
}
TABLE_OFFSET, TABLE_BITS = 0x3F330000, 5  # float: z's bits less the offset pick the row
DTYPES = {"float": np.float32, "double": np.float64}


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


def _f32(bits: np.ndarray) -> np.ndarray:
    return np.asarray(bits, dtype=np.uint32).view(np.float32)


def log_table() -> tuple[list[tuple[float, float, float]], LD]:
    """Rows {c, 1/c, log2 c} (float32 values) of the float log2 table, and the largest |r|."""
    rows, r_max = [], LD(0)
    width = 1 << (23 - TABLE_BITS)
    for i in range(1 << TABLE_BITS):
        lo = TABLE_OFFSET + i * width
        hi = lo + width
        zlo, zhi = LD(_f32(np.array([lo]))[0]), LD(_f32(np.array([hi - 1]))[0])
        # candidates: the 2048 floats around the middle of the row's values
        mid = int(np.array([np.float32((zlo + zhi) / 2)], dtype=np.float32).view(np.uint32)[0])
        cand = np.arange(mid - 1024, mid + 1024, dtype=np.int64)
        c = _f32(cand).astype(LD)
        lg = np.log2(c)
        ulp = np.abs(np.spacing(lg.astype(np.float32))).astype(LD)
        best = int(cand[int(np.argmin(np.abs(lg - lg.astype(np.float32).astype(LD)) / ulp))])
        c = LD(_f32(np.array([best]))[0])
        r_max = max(r_max, abs(zlo - c) / c, abs(zhi - c) / c)
        rows.append((float(np.float32(c)), float(np.float32(1 / c)), float(np.float32(np.log2(c)))))
    return rows, r_max


def log_a_target(x):  # A*(r) = log2(1 + r) / r
    return _safe_div(lambda z: np.log1p(z) / LN2, x)


def derive(variant: str, verbose: bool = True) -> dict[str, list[str]]:
    """Fit, round and report both polynomials (and the float table) of one variant; returns
    the C literals: "log" and "exp" coefficients lowest order first, "table" rows of
    "c, 1/c, log2 c" (float only)."""
    dtype = DTYPES[variant]
    deg = DEGREES[variant]
    suffix = "f" if dtype is np.float32 else ""
    out: dict[str, list[str]] = {}
    if variant == "float":
        return _derive_float(deg, verbose)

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


def _derive_float(deg: dict[str, int], verbose: bool) -> dict[str, list[str]]:
    dtype = np.float32
    rows, r_max = log_table()
    r_fit = r_max * (1 + LD(2) ** -10)
    a = fit_rounded(log_a_target, log_weight, deg["log"], -r_fit, r_fit, dtype)
    xs = np.linspace(-r_fit, r_fit, 100001, dtype=LD)
    approx = np.max(np.abs(np.log1p(xs) / LN2 - xs * poly_ld(a, xs)))
    table_err = max(abs(float(np.log2(LD(c))) - lc) for c, _, lc in rows)
    g = fit_rounded(exp_g_target, exp_weight, deg["exp"], EXP_LO, EXP_HI, dtype)
    xs = np.linspace(EXP_LO, EXP_HI, 100001, dtype=LD)
    approx_e = np.max(np.abs((1 + xs * poly_ld(g, xs)) / np.exp2(xs) - 1))
    out = {"log": [c_literal(ck, dtype) for ck in a], "exp": [c_literal(ck, dtype) for ck in g],
           "table": [", ".join(c_literal(v, dtype) for v in row) for row in rows]}
    if verbose:
        print("/* ---- float ---- */")
        print(f"/* log2 table, {len(rows)} rows {{c, 1/c, log2 c}}: |log2 c - table| <= {table_err:.2e};"
              f" |r| <= {float(r_max):.4f} */")
        for row in out["table"]:
            print(f"    {{{row}}},")
        print(f"/* log2(1 + r) ~= r*A(r), deg {deg['log']}: approximation |abs err| <= {float(approx):.3e} */")
        lits = out["log"]
        print(f"    a = {lits[-1]};")
        for lit in reversed(lits[:-1]):
            print(f"    a = a * r + {lit};".replace("+ -", "- "))
        print(f"/* 2^f ~= 1 + f*G(f), deg {deg['exp']}, f in [-1/2, 1/2] (+2^-14 slack):"
              f" approximation |rel err| <= {float(approx_e):.3e} */")
        lits = out["exp"]
        print(f"    g = {lits[-1]};")
        for lit in reversed(lits[:-1]):
            print(f"    g = g * f + {lit};".replace("+ -", "- "))
        print()
    return out


def main(argv: list[str]) -> int:
    variants = argv[1:] or ["float", "double"]
    for v in variants:
        if v not in DTYPES:
            print(f"unknown variant {v!r} (float or double)", file=sys.stderr)
            return 2
        derive(v)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
