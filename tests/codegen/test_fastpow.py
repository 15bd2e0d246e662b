"""Accuracy and special-value tests of the fast signed power fragments.

templates/fastpow_{float,double}.c.inc each define ``ftc_fast_spow_prepare(p, &hi, &lo,
&lim)`` and ``ftc_fast_spow_prepared(a, p, hi, lo, lim)`` = sign(a) * |a|^p, the two calls a
generated controller makes (``fragment`` joins them into ``ftc_fast_spow(a, p)``, the one
function every test below calls, as ``_derive`` and ``_law`` do).  They are built here with
cffi together with a thin exported wrapper and, for float, a C sweep over every
float bit pattern in [2^-40, 2^40) that returns the worst error, so the exhaustive
check runs at C speed (the sweep is split across threads; cffi releases the GIL).

Float reference: x = M * 2^E with M in [1, 2) gives x^p = M^p * 2^(E p); the C sweep
computes pow(M, p) once per mantissa and exp2(E p) once per binade, in double
(relative error ~1e-16, i.e. ~1e-8 float ulp), and rounds to float for the
correctly rounded reference.  ``test_sweep_reference_matches_numpy`` checks that
reference against numpy float64 power of the float input, rounded to float32.

Errors are in float ulps of the correctly rounded reference: the integer distance
between the bit patterns (asserted <= 4) and the real distance |got - exact| / ulp
(reported with -s).  By default p in P_EXHAUSTIVE is swept over every float (about
10 s each on 2 cores: 671M calls), the rest of the p set on every 61st mantissa of
every binade.  FTCGEN_FASTPOW_FULL=1 sweeps the whole p set exhaustively (~2-3 min)
and also re-derives the double coefficients; FTCGEN_FASTPOW_QUICK=1 samples every p
(a few seconds in all).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Sequence

import numpy as np
import pytest

from ftcgen.util.cflags import STRICT_FLAGS
from ftcgen.sim.cbuild import build_module, load_module, write_sources
from goldens import fastpow_literals

ROOT = Path(__file__).resolve().parents[2]
TEMPLATES = ROOT / "templates"
FLOAT_INC = TEMPLATES / "fastpow_float.c.inc"
DOUBLE_INC = TEMPLATES / "fastpow_double.c.inc"

P_SET = [1.0, 0.9, 0.8, 0.75, 0.6, 0.5, 0.4, 0.3, 0.25, 0.1]
P_EXHAUSTIVE = [0.9, 0.5, 0.1]  # every float in [2^-40, 2^40) by default; all with FULL
FULL = os.environ.get("FTCGEN_FASTPOW_FULL", "") not in ("", "0")
QUICK = os.environ.get("FTCGEN_FASTPOW_QUICK", "") not in ("", "0")  # no exhaustive sweep
MAX_ULP = 4

# What a generated controller does with the fragment: prepare p once, then the power.
ENTRY = r"""
static {T} ftc_fast_spow({T} a, {T} p)
{{
    {T} hi, lo;
    {U} lim;
    ftc_fast_spow_prepare(p, &hi, &lo, &lim);
    return ftc_fast_spow_prepared(a, p, hi, lo, lim);
}}
"""


def fragment(inc: Path) -> str:
    """The fragment's text and ``ftc_fast_spow(a, p)`` made from its two calls."""
    ctype, utype = ("float", "uint32_t") if inc == FLOAT_INC else ("double", "uint64_t")
    return inc.read_text() + ENTRY.format(T=ctype, U=utype)


CDEF_F = """
float spow_f(float a, float p);
void spow_f_vec(const float *a, const float *p, float *out, size_t n);
void sweep_f(float p, uint32_t j0, uint32_t j1, uint32_t jstep, int e0, int e1,
             double *frac_err, uint32_t *frac_bits, uint32_t *int_err, uint32_t *int_bits);
"""
CDEF_D = """
double spow_d(double a, double p);
void spow_d_vec(const double *a, const double *p, double *out, size_t n);
"""

WRAP_F = r"""
float spow_f(float a, float p);
void spow_f_vec(const float *a, const float *p, float *out, size_t n);
void sweep_f(float p, uint32_t j0, uint32_t j1, uint32_t jstep, int e0, int e1,
             double *frac_err, uint32_t *frac_bits, uint32_t *int_err, uint32_t *int_bits);

float spow_f(float a, float p) { return ftc_fast_spow(a, p); }

void spow_f_vec(const float *a, const float *p, float *out, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        out[i] = ftc_fast_spow(a[i], p[i]);
}

/* Every float M * 2^E with mantissa index j in [j0, j1) (step jstep) and binade
 * E in [e0, e1).  Reference: pow(M, p) * exp2(E p) in double. */
void sweep_f(float p, uint32_t j0, uint32_t j1, uint32_t jstep, int e0, int e1,
             double *frac_err, uint32_t *frac_bits, uint32_t *int_err, uint32_t *int_bits)
{
    double sc[400], pd = (double)p, worst_frac = 0.0;
    uint32_t j, worst_int = 0, wf = 0, wi = 0;
    int E;
    for (E = e0; E < e1; E++)
        sc[E - e0] = exp2((double)E * pd);
    for (j = j0; j < j1; j += jstep) {
        double mp = pow(1.0 + (double)j * 0x1p-23, pd);
        for (E = e0; E < e1; E++) {
            uint32_t xb = ((uint32_t)(E + 127) << 23) | j, gb, rb, d;
            uint64_t ib;
            float x, got, rf;
            double ref = mp * sc[E - e0], inv_ulp, fr;
            memcpy(&x, &xb, sizeof x);
            got = ftc_fast_spow(x, p);
            rf = (float)ref;
            memcpy(&gb, &got, sizeof gb);
            memcpy(&rb, &rf, sizeof rb);
            d = gb > rb ? gb - rb : rb - gb;
            if (d > worst_int) { worst_int = d; wi = xb; }
            /* 1 / ulp(rf) = 2^(150 - biased exponent of rf) */
            ib = (uint64_t)(150u - (rb >> 23) + 1023u) << 52;
            memcpy(&inv_ulp, &ib, sizeof inv_ulp);
            fr = fabs((double)got - ref) * inv_ulp;
            if (!(fr <= worst_frac)) { worst_frac = fr; wf = xb; }
        }
    }
    *frac_err = worst_frac; *frac_bits = wf; *int_err = worst_int; *int_bits = wi;
}
"""

WRAP_D = r"""
double spow_d(double a, double p);
void spow_d_vec(const double *a, const double *p, double *out, size_t n);

double spow_d(double a, double p) { return ftc_fast_spow(a, p); }

void spow_d_vec(const double *a, const double *p, double *out, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        out[i] = ftc_fast_spow(a[i], p[i]);
}
"""


# ---------------------------------------------------------------- building
def _gcc() -> str:
    cc = shutil.which(os.environ.get("CC", "gcc")) or shutil.which("gcc")
    if cc is None:
        pytest.skip("gcc not found")
    return cc


def _build(tmp: Path, name: str, variant: str, opt: str, extra: Sequence[str] = ()):
    """The fragment and its exported wrapper as one C file, through the bench's own cffi build."""
    cdef, wrap, inc = (CDEF_F, WRAP_F, FLOAT_INC) if variant == "float" else (CDEF_D, WRAP_D, DOUBLE_INC)
    files = {f"{name}.c": "#include <math.h>\n#include <stddef.h>\n#include <stdint.h>\n" + fragment(inc) + wrap}
    write_sources(files, tmp)
    modname, so_path = build_module(name, cdef, "#include <stddef.h>\n#include <stdint.h>\n" + cdef, files,
                                    [f"{name}.c"], tmp, [opt, "-std=c99", *extra])
    return load_module(modname, so_path)


@pytest.fixture(scope="module")
def fmod(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("fastpow_f"), "_fastpow_f_O2", "float", "-O2")


@pytest.fixture(scope="module")
def fmod0(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("fastpow_f0"), "_fastpow_f_O0", "float", "-O0")


def _fma_flags() -> list[str]:
    """Flags that make gcc fuse a*b + c into FMA on this host, or skip."""
    try:
        cpu = Path("/proc/cpuinfo").read_text()
    except OSError:
        cpu = ""
    if " fma" not in cpu:
        pytest.skip("host CPU without FMA")
    return ["-mfma", "-ffp-contract=fast"]


@pytest.fixture(scope="module")
def fmod_fma(tmp_path_factory):
    """Built with FMA contraction, as e.g. -std=gnu99 on Cortex-M4F (VFMA) would be."""
    return _build(tmp_path_factory.mktemp("fastpow_ffma"), "_fastpow_f_fma", "float", "-O2", _fma_flags())


@pytest.fixture(scope="module")
def dmod_fma(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("fastpow_dfma"), "_fastpow_d_fma", "double", "-O2", _fma_flags())


@pytest.fixture(scope="module")
def dmod(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("fastpow_d"), "_fastpow_d_O2", "double", "-O2")


@pytest.fixture(scope="module")
def dmod0(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("fastpow_d0"), "_fastpow_d_O0", "double", "-O0")


def fvec(mod, a, p):
    a = np.ascontiguousarray(a, dtype=np.float32)
    p = np.ascontiguousarray(np.broadcast_to(np.float32(p) if np.ndim(p) == 0 else p, a.shape), dtype=np.float32)
    out = np.empty_like(a)
    ffi = mod.ffi
    mod.lib.spow_f_vec(ffi.cast("float *", a.ctypes.data), ffi.cast("float *", p.ctypes.data),
                       ffi.cast("float *", out.ctypes.data), a.size)
    return out


def dvec(mod, a, p):
    a = np.ascontiguousarray(a, dtype=np.float64)
    p = np.ascontiguousarray(np.broadcast_to(np.float64(p) if np.ndim(p) == 0 else p, a.shape), dtype=np.float64)
    out = np.empty_like(a)
    ffi = mod.ffi
    mod.lib.spow_d_vec(ffi.cast("double *", a.ctypes.data), ffi.cast("double *", p.ctypes.data),
                       ffi.cast("double *", out.ctypes.data), a.size)
    return out


def bits32(x):
    return np.asarray(x, dtype=np.float32).view(np.uint32)


def bits64(x):
    return np.asarray(x, dtype=np.float64).view(np.uint64)


# ---------------------------------------------------------------- compile hygiene
@pytest.mark.parametrize("inc,ctype", [(FLOAT_INC, "float"), (DOUBLE_INC, "double")])
@pytest.mark.parametrize("opt", ["-O0", "-O2"])
def test_compiles_warning_free(tmp_path, inc, ctype, opt):
    c = tmp_path / "unit.c"
    c.write_text(fragment(inc) + f"\n{ctype} use_spow({ctype} a, {ctype} p);\n"
                 f"{ctype} use_spow({ctype} a, {ctype} p) {{ return ftc_fast_spow(a, p); }}\n")
    r = subprocess.run([_gcc(), *STRICT_FLAGS, opt, "-c", str(c), "-o", str(tmp_path / "unit.o")],
                       capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_float_fragment_has_no_double_arithmetic(tmp_path):
    src = fragment(FLOAT_INC)
    code = re.sub(r"/\*.*?\*/", " ", src, flags=re.S)
    code = re.sub(r"^\s*#.*$", " ", code, flags=re.M)
    # every floating literal (decimal with . or exponent, or hex with p) has an f suffix
    number = (r"(?<![\w.])(0[xX][0-9a-fA-F.]+[pP][+-]?\d+"  # hex float
              r"|\d+\.\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)"  # decimal
              r"([fFlL]?)")
    lits = re.findall(number, code)
    assert lits, "no literals found?"
    bad = [a + b for a, b in lits if b not in ("f", "F")]
    assert not bad, f"literals without f suffix: {bad}"
    assert not re.search(r"\bdouble\b", code)
    # and the x86-64 code generated for it has no double-precision instruction
    c = tmp_path / "unit.c"
    c.write_text(src + "\nfloat use_spow(float a, float p);\n"
                 "float use_spow(float a, float p) { return ftc_fast_spow(a, p); }\n")
    for opt in ("-O0", "-O2"):
        r = subprocess.run([_gcc(), *STRICT_FLAGS, opt, "-S", "-o", "-", str(c)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        dp = re.findall(r"^\s+(\w*sd|cvt\w*sd\w*|cvtsd\w*)\s", r.stdout, flags=re.M)
        assert not dp, f"double-precision instructions at {opt}: {sorted(set(dp))}"
        calls = {c for c in re.findall(r"^\s+call\s+(\S+)", r.stdout, flags=re.M)
                 if not c.startswith("ftc_fast_spow")}  # its own helpers (called at -O0)
        assert not calls, f"the fragment calls {calls} (no libm/libc calls expected)"


def test_float_fragment_cortex_m4f(tmp_path):
    """Built for Cortex-M4F: no call (no libm, no soft double) and a short fast path."""
    cc = shutil.which("arm-none-eabi-gcc")
    if cc is None:
        pytest.skip("arm-none-eabi-gcc not installed")
    c = tmp_path / "unit.c"
    c.write_text(fragment(FLOAT_INC) + "\nfloat use_spow(float a, float p);\n"
                 "float use_spow(float a, float p) { return ftc_fast_spow(a, p); }\n")
    r = subprocess.run([cc, "-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard",
                        *STRICT_FLAGS, "-O2", "-S", "-o", "-", str(c)], capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    calls = set(re.findall(r"^\s+(?:bl|blx|b)\s+(\w+)", r.stdout, flags=re.M))
    calls = {c for c in calls if not c.startswith((".", "ftc_fast_spow"))}
    assert not calls, f"calls {calls}"
    assert "__aeabi_d" not in r.stdout and ".f64" not in r.stdout


def _horner_literals(src: str, var: str, start: str, end: str, acc: str = "r") -> list[str]:
    """Coefficient literals of the Horner block in `var` between two markers, highest order first."""
    block = src[src.index(start):]
    block = block[:block.index(end)]
    lits = re.findall(rf"^\s+{acc} = (?:{acc} \* {var} ([+-]) )?(-?0x[0-9a-fA-F.]+p[+-]?\d+f?);", block, flags=re.M)
    return [("-" if sign == "-" else "") + lit if sign else lit for sign, lit in lits]


def _table_rows(src: str) -> list[str]:
    block = src[src.index("log2_table[32][3] = {"):]
    block = block[:block.index("};")]
    return re.findall(r"^\s+\{([^}]*)\},?$", block, flags=re.M)


@pytest.mark.parametrize("variant", ["float", "double"])
def test_coefficients_reproducible(variant):
    """tools/derive_fastpow.py prints exactly the coefficients (and float table) in the fragment."""
    if np.finfo(np.longdouble).nmant != 63:
        pytest.skip("derivation is pinned to x87 80-bit longdouble (x86-64)")
    lits = fastpow_literals(variant)
    if variant == "float":
        src = FLOAT_INC.read_text()
        assert _table_rows(src) == lits["table"]
        assert _horner_literals(src, "r", "log2(1 + r) = r*A(r)", "l = t[2]", "a") == lits["log"][::-1]
        assert _horner_literals(src, "f", "2^f = 1 + f*G(f), relative", "return 1.0f", "g") == lits["exp"][::-1]
    else:
        src = DOUBLE_INC.read_text()
        assert _horner_literals(src, "t", "log2(1 + t) = t + t*R(t)", "l = t + t * r;") == lits["log"][::-1]
        assert _horner_literals(src, "f", "2^f = 1 + f*G(f), relative", " + f * r;") == lits["exp"][::-1]


# ---------------------------------------------------------------- float accuracy
def _sweep(mod, p, jstep=1, e0=-40, e1=40):
    """Max errors over mantissa index j = 0, jstep, ... and binades [e0, e1), threaded."""
    ffi, lib = mod.ffi, mod.lib
    nthreads = max(1, min(8, os.cpu_count() or 1))
    nchunks = 4 * nthreads
    edges = np.linspace(0, 1 << 23, nchunks + 1).astype(np.int64)

    def run(k):
        j0 = int(edges[k]) + (-int(edges[k])) % jstep  # keep one global stride
        fe = ffi.new("double *")
        fb, ie, ib = ffi.new("uint32_t *"), ffi.new("uint32_t *"), ffi.new("uint32_t *")
        lib.sweep_f(float(p), j0, int(edges[k + 1]), jstep, e0, e1, fe, fb, ie, ib)
        return fe[0], fb[0], ie[0], ib[0]

    with ThreadPoolExecutor(nthreads) as ex:
        res = list(ex.map(run, range(nchunks)))
    fe, fb = max(((r[0], r[1]) for r in res))
    ie, ib = max(((r[2], r[3]) for r in res))
    as_f = lambda b: float(np.array([b], dtype=np.uint32).view(np.float32)[0])  # noqa: E731
    return fe, as_f(fb), ie, as_f(ib)


def _report(tag, p, res):
    fe, fx, ie, ix = res
    print(f"\n[fastpow float {tag}] p={p:<.9g} max {fe:.3f} ulp (vs exact) at a={fx!r};"
          f" max {ie} ulp vs correctly rounded at a={ix!r}", file=sys.stderr)


@pytest.mark.parametrize("p", P_SET)
def test_float_every_float_in_range(fmod, p):
    """Every float |a| in [2^-40, 2^40) (80 binades x 2^23), for the p set."""
    exhaustive = FULL or (p in P_EXHAUSTIVE and not QUICK)
    res = _sweep(fmod, p, jstep=1 if exhaustive else 61)
    _report("exhaustive" if exhaustive else "every 61st mantissa", p, res)
    assert res[2] <= MAX_ULP, res
    if p == 1.0:
        assert res[2] == 0  # p == 1 is the identity


def test_float_random_p_sampled(fmod):
    """Random p in (0, 1]: every 997th mantissa of every binade in [2^-40, 2^40)."""
    rng = np.random.default_rng(20240601)
    ps = np.concatenate([rng.uniform(0.0, 1.0, 12), [1e-6, 2.0 ** -12, 0.999999, 1 - 2.0 ** -24]])
    worst = 0
    for p in ps.astype(np.float32):
        if p == 0.0:
            continue
        res = _sweep(fmod, float(p), jstep=997)
        worst = max(worst, res[2])
        assert res[2] <= MAX_ULP, (float(p), res)
    print(f"\n[fastpow float random p] max {worst} ulp vs correctly rounded", file=sys.stderr)


def test_float_whole_range_and_subnormals(fmod):
    """Outside the design range too: every 101st mantissa of all finite nonzero floats."""
    for p in (0.9, 0.5, 0.1, 1 - 2.0 ** -24):
        res = _sweep(fmod, p, jstep=101, e0=-126, e1=128)
        assert res[2] <= MAX_ULP, (p, res)
    # subnormal a (not covered by the binade sweep): compare with float64 power
    rng = np.random.default_rng(7)
    sub = (rng.integers(1, 1 << 23, 200000, dtype=np.uint32)).view(np.float32)
    for p in (0.999, 0.9, 0.5, 0.1, 1 - 2.0 ** -24):
        got = fvec(fmod, sub, p)
        ref = np.power(sub.astype(np.float64), np.float64(np.float32(p)))
        rf = ref.astype(np.float32)
        d = np.abs(bits32(got).astype(np.int64) - bits32(rf).astype(np.int64))
        assert d.max() <= MAX_ULP, (p, d.max())


def test_sweep_reference_matches_numpy(fmod):
    """The sweep's reference is numpy float64 power of the float input (to ~1e-8 ulp)."""
    rng = np.random.default_rng(3)
    x = (2.0 ** rng.uniform(-40, 40, 300000)).astype(np.float32)
    for p in (0.9, 0.5, 0.1):
        got = fvec(fmod, x, p)
        ref = np.power(x.astype(np.float64), np.float64(np.float32(p)))
        d = np.abs(bits32(got).astype(np.int64) - bits32(ref.astype(np.float32)).astype(np.int64))
        assert d.max() <= MAX_ULP
        frac = np.abs(got.astype(np.float64) - ref) / np.spacing(ref.astype(np.float32)).astype(np.float64)
        for k in range(60):  # the same points through sweep_f: same error to 1e-6 ulp
            b = int(bits32(x[k]))
            fe = _sweep_one(fmod, p, b & 0x7FFFFF, (b >> 23) - 127)
            assert abs(fe - frac[k]) < 1e-6, (x[k], fe, frac[k])


def _sweep_one(mod, p, j, e):
    ffi = mod.ffi
    fe, fb = ffi.new("double *"), ffi.new("uint32_t *")
    ie, ib = ffi.new("uint32_t *"), ffi.new("uint32_t *")
    mod.lib.sweep_f(float(p), j, j + 1, 1, e, e + 1, fe, fb, ie, ib)
    return fe[0]


def test_float_O0_matches_O2(fmod, fmod0):
    """The -O0 build gives bit-identical results (no contraction, no excess precision)."""
    rng = np.random.default_rng(11)
    x = rng.integers(0, 1 << 32, 400000, dtype=np.uint64).astype(np.uint32).view(np.float32)
    p = rng.uniform(0, 1, x.size).astype(np.float32)
    assert np.array_equal(bits32(fvec(fmod, x, p)), bits32(fvec(fmod0, x, p)))


def test_float_with_fma_contraction(fmod_fma):
    """Accuracy holds when the compiler fuses the Horner steps (-ffp-contract=fast)."""
    for p in (0.9, 0.5, 0.1, 1 - 2.0 ** -24):
        res = _sweep(fmod_fma, p, jstep=61)
        _report("FMA, every 61st mantissa", p, res)
        assert res[2] <= MAX_ULP, (p, res)


# ---------------------------------------------------------------- float special values
def test_float_special_values(fmod):
    f = fmod.lib.spow_f
    inf, nan = float("inf"), float("nan")
    for p in P_SET + [1e-30, 0.3333333]:
        assert f(0.0, p) == 0.0 and np.signbit(np.float32(f(-0.0, p)))
        assert not np.signbit(np.float32(f(0.0, p)))
        assert f(inf, p) == inf and f(-inf, p) == -inf
        assert np.isnan(f(nan, p)) and np.isnan(f(-nan, p))
        assert f(1.0, p) == 1.0 and f(-1.0, p) == -1.0
    for a in (0.0, 1.0, -3.5, inf, -inf, 1e-45, nan):
        assert np.isnan(f(a, nan))
    assert f(5.0, 0.0) == 1.0 and f(-5.0, 0.0) == -1.0 and f(0.0, 0.0) == 0.0
    assert f(inf, -0.5) == 0.0 and f(2.0 ** -149, -1.0) == inf  # outside (0, 1]: saturates
    assert f(4.0, 2.0) == 16.0 and f(-8.0, 1.0 / 3.0) == pytest.approx(-2.0, rel=1e-6)
    assert f(3e38, 10.0) == inf and f(-3e38, 10.0) == -inf and f(3e-38, 10.0) == 0.0
    assert f(2.0, -1.0) == 0.5 and f(0.25, 0.5) == 0.5 and f(2.0 ** -40, 0.5) == 2.0 ** -20
    assert f(2.0 ** 40, 0.75) == 2.0 ** 30


def test_float_identity_and_symmetry(fmod):
    rng = np.random.default_rng(5)
    x = rng.integers(0, 1 << 32, 1_000_000, dtype=np.uint64).astype(np.uint32).view(np.float32)
    finite = np.isfinite(x)
    # p == 1: exactly a, bit for bit (NaN payload aside)
    got = fvec(fmod, x, 1.0)
    assert np.array_equal(bits32(got)[finite], bits32(x)[finite])
    assert np.isnan(got[~np.isfinite(x) & np.isnan(x)]).all()
    for p in (0.9, 0.5, 0.123, 0.1, 1e-3):
        pos = fvec(fmod, np.abs(x), p)
        neg = fvec(fmod, -np.abs(x), p)
        ok = ~np.isnan(x)
        assert np.array_equal(bits32(neg)[ok], bits32(-pos)[ok])
        assert np.isnan(pos[~ok]).all() and np.isnan(neg[~ok]).all()
        assert (pos[ok] >= 0).all()


def test_float_monotone_in_a(fmod):
    """Non-decreasing in |a| over a dense stretch (a property a controller relies on)."""
    b = np.arange(0x3F000000, 0x3F000000 + 3_000_000, dtype=np.uint32)
    x = b.view(np.float32)
    for p in (0.9, 0.5, 0.1):
        y = fvec(fmod, x, p)
        assert (np.diff(y.astype(np.float64)) >= 0).all()


try:
    from hypothesis import given, settings, strategies as st
except ImportError:  # pragma: no cover
    given = None

if given is not None:

    @settings(max_examples=400, deadline=None)
    @given(a=st.floats(width=32, allow_nan=True, allow_infinity=True),
           p=st.floats(min_value=0.0, max_value=1.0, exclude_min=True, width=32))
    def test_float_properties_hypothesis(fmod, a, p):
        f = fmod.lib.spow_f
        y, ym = f(a, p), f(-a, p)
        if np.isnan(a):
            assert np.isnan(y)
            return
        assert bits32(ym) == bits32(-np.float32(y))
        if a == 0:
            assert y == 0
        elif np.isfinite(a) and abs(a) >= 2.0 ** -126:
            ref = np.float32(np.sign(a) * np.power(np.float64(abs(a)), np.float64(p)))
            assert abs(int(bits32(y)) - int(bits32(ref))) <= MAX_ULP


# ---------------------------------------------------------------- double
def _random_doubles(rng, n, lo=-1074, hi=1024):
    """|a| = m * 2^e with e uniform in [lo, hi), m uniform in [1, 2); random signs."""
    e = rng.integers(lo, hi, n)
    m = 1.0 + rng.random(n)
    a = np.ldexp(m, e)
    return np.where(rng.random(n) < 0.5, -a, a)


def _rel_err_d(got, a, p):
    ld = np.longdouble
    ref = np.sign(a).astype(ld) * np.power(np.abs(a).astype(ld), p.astype(ld))
    den = np.maximum(np.abs(ref), np.longdouble(2.0 ** -1022))  # subnormal results: absolute
    return np.abs(got.astype(np.longdouble) - ref) / den


def test_double_random(dmod):
    rng = np.random.default_rng(1234)
    n = 200_000
    worst = {}
    for p in P_SET + ["random"]:
        a = _random_doubles(rng, n)
        pp = rng.uniform(0, 1, n) if p == "random" else np.full(n, p)
        pp[pp == 0] = 0.5
        err = _rel_err_d(dvec(dmod, a, pp), a, pp)
        worst[p] = float(err.max())
        assert worst[p] <= 1e-12, (p, worst[p], a[np.argmax(err)], pp[np.argmax(err)])
    # the controller's working range
    a = _random_doubles(rng, n, -60, 60)
    pp = rng.uniform(0, 1, n)
    pp[pp == 0] = 0.5
    wr = float(_rel_err_d(dvec(dmod, a, pp), a, pp).max())
    assert wr <= 1e-12
    print(f"\n[fastpow double] max rel err, all doubles: {max(worst.values()):.3e}"
          f"; |a| in [2^-60, 2^60]: {wr:.3e}", file=sys.stderr)


def test_double_with_fma_contraction(dmod_fma):
    rng = np.random.default_rng(4321)
    a = _random_doubles(rng, 300_000)
    p = rng.uniform(0, 1, a.size)
    p[p == 0] = 0.5
    err = float(_rel_err_d(dvec(dmod_fma, a, p), a, p).max())
    assert err <= 1e-12, err
    print(f"\n[fastpow double FMA] max rel err {err:.3e}", file=sys.stderr)


def test_double_mpmath_sample(dmod):
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.prec = 120
    rng = np.random.default_rng(99)
    a = _random_doubles(rng, 400, -1022, 1024)
    p = rng.uniform(0, 1, 400)
    got = dvec(dmod, a, p)
    worst = 0.0
    for ai, pi, gi in zip(a, p, got):
        ref = mpmath.sign(ai) * mpmath.power(abs(mpmath.mpf(ai)), mpmath.mpf(pi))
        worst = max(worst, float(abs((mpmath.mpf(gi) - ref) / ref)))
    assert worst <= 1e-12
    print(f"\n[fastpow double] mpmath sample max rel err {worst:.3e}", file=sys.stderr)


def test_double_O0_matches_O2(dmod, dmod0):
    """The -O0 build gives bit-identical results (no contraction, no excess precision)."""
    rng = np.random.default_rng(12)
    x = rng.integers(0, 2**64, 400000, dtype=np.uint64).view(np.float64)
    p = rng.uniform(0, 1, x.size)
    assert np.array_equal(bits64(dvec(dmod, x, p)), bits64(dvec(dmod0, x, p)))


def test_double_special_values(dmod):
    f = dmod.lib.spow_d
    inf, nan = float("inf"), float("nan")
    for p in P_SET + [1e-300, 0.3333333333]:
        assert f(0.0, p) == 0.0 and np.signbit(f(-0.0, p)) and not np.signbit(f(0.0, p))
        assert f(inf, p) == inf and f(-inf, p) == -inf
        assert np.isnan(f(nan, p)) and np.isnan(f(-nan, p))
        assert f(1.0, p) == 1.0 and f(-1.0, p) == -1.0
        assert f(5e-324, p) > 0 and f(-5e-324, p) < 0
    for a in (0.0, 1.0, -3.5, inf, -inf, 5e-324, nan):
        assert np.isnan(f(a, nan))
    assert f(5.0, 0.0) == 1.0 and f(-5.0, 0.0) == -1.0 and f(0.0, 0.0) == 0.0
    assert f(inf, -0.5) == 0.0 and f(5e-324, -1.0) == inf
    assert f(1e308, 10.0) == inf and f(-1e308, 10.0) == -inf and f(1e-308, 10.0) == 0.0
    assert f(4.0, 2.0) == 16.0 and f(2.0, -1.0) == 0.5 and f(0.25, 0.5) == 0.5
    assert f(2.0 ** -1000, 0.5) == 2.0 ** -500 and f(-(2.0 ** 1000), 0.75) == -(2.0 ** 750)
    # subnormal results come out right (rounded once)
    a = 2.0 ** -1074 * 12345.0
    ref = float(np.power(np.longdouble(a), np.longdouble(0.9999999)))
    assert f(a, 0.9999999) == pytest.approx(ref, rel=1e-12, abs=5e-324)


def test_double_identity_and_symmetry(dmod):
    rng = np.random.default_rng(6)
    x = rng.integers(0, 2**64, 1_000_000, dtype=np.uint64).view(np.float64)
    finite = np.isfinite(x)
    got = dvec(dmod, x, 1.0)
    assert np.array_equal(bits64(got)[finite], bits64(x)[finite])
    for p in (0.9, 0.5, 0.123, 1e-3):
        pos = dvec(dmod, np.abs(x), p)
        neg = dvec(dmod, -np.abs(x), p)
        ok = ~np.isnan(x)
        assert np.array_equal(bits64(neg)[ok], bits64(-pos)[ok])
        assert np.isnan(pos[~ok]).all()
