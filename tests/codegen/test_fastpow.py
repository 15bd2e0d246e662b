"""Accuracy and special-value tests of the fast signed power fragments.

templates/fastpow_float.c.inc (``spow: fast``), fastpow16_float.c.inc (``spow: fast16``) and
fastpow_double.c.inc each define ``ftc_fast_spow_prepare`` and ``ftc_fast_spow_prepared``, the
two calls a generated controller makes (``fragment`` joins them into ``ftc_fast_spow(a, p)``,
as ``_derive`` and ``_law`` do).  They are built here with cffi together with thin exported
wrappers: the float fragments' two integer cores (log2 and exp2), so that each is swept
exhaustively over every input it can receive, and a C sweep over every float bit pattern in
[2^-40, 2^40) that returns the worst error, so the end-to-end check runs at C speed (split
across threads; cffi releases the GIL).

The float bound is compositional, for every exponent at once: the log core's error eL over
all 2^23 mantissas and the exp core's error eE over all 2^24 fractions (both independent of
p), the exact preparation of every admissible float p in [2^-5, 1), and the product's
truncation (analytic, [0, 1) units) give the fragment header's bound
2 eE + 2^24 (2^((eL + 1/2) 2^-24) - 1) ulp and eE 2^-23 2^D + 2^D - 1 relative
(``test_float_bound_for_every_p``).  The end-to-end sweeps then confirm it for the law's
exponents and more.

Float reference: x = M * 2^E with M in [1, 2) gives x^p = M^p * 2^(E p); the C sweep
computes pow(M, p) once per mantissa and exp2(E p) once per binade, in double
(relative error ~1e-16, i.e. ~1e-8 float ulp), and rounds to float for the
correctly rounded reference.  ``test_sweep_reference_matches_numpy`` checks that
reference against numpy float64 power of the float input, rounded to float32.

By default p in P_EXHAUSTIVE is swept over every float (a few seconds each on 2 cores:
671M calls), the rest of the p set on every 61st mantissa of every binade.
FTCGEN_FASTPOW_FULL=1 sweeps the whole p set exhaustively (both float fragments, a few
minutes); FTCGEN_FASTPOW_QUICK=1 samples every p (a few seconds in all).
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
from ftcgen.codegen.lower_power import fast_power_source
from ftcgen.model import Scalar, Spow
from ftcgen.sim.cbuild import build_module, load_module, write_sources
from goldens import fastpow_literals

ROOT = Path(__file__).resolve().parents[2]
TEMPLATES = ROOT / "templates"
FLOAT_INC = TEMPLATES / "fastpow_float.c.inc"
FLOAT16_INC = TEMPLATES / "fastpow16_float.c.inc"
DOUBLE_INC = TEMPLATES / "fastpow_double.c.inc"
FLOATS = {"fast": FLOAT_INC, "fast16": FLOAT16_INC}

P_MIN = 2.0 ** -5  # the least exponent the float fragments take (ftcgen.model.FAST_POWER_MIN_EXPONENT)
P_LAW = [0.6, 2.0 / 3.0, 0.75, 6.0 / 7.0]  # the SEA law's exponents (tau = -0.1, n = 4)
P_SET = [1.0, 0.9, 0.8, 0.75, 0.6, 0.5, 0.4, 0.3, 0.25, 0.1, P_MIN, 6.0 / 7.0, 2.0 / 3.0]
P_EXHAUSTIVE = {"fast": P_LAW + [0.1, 0.5, 0.9], "fast16": P_LAW}  # every float in [2^-40, 2^40)
FULL = os.environ.get("FTCGEN_FASTPOW_FULL", "") not in ("", "0")
QUICK = os.environ.get("FTCGEN_FASTPOW_QUICK", "") not in ("", "0")  # no exhaustive sweep
MAX_ULP = 4
# What each header states, and what the tests hold it to: the cores' exhaustive errors (eL in
# 2^-24, eE in 2^-23 units), the combined bound in ulps and relative.
CLAIM = {"fast": {"eL": 0.639, "eE": 0.616, "ulp": 2.03, "rel": 1.21e-7},
         "fast16": {"eL": 114.5, "eE": 31.2, "ulp": 143.0, "rel": 8.5e-6}}

# What a generated controller does with a fragment: prepare p once, then the power.
ENTRY_F = r"""
static float ftc_fast_spow(float a, float p)
{
    uint32_t q, c, lim;
    ftc_fast_spow_prepare(p, &q, &c, &lim);
    return ftc_fast_spow_prepared(a, q, c, lim);
}
"""
ENTRY_D = r"""
static double ftc_fast_spow(double a, double p)
{
    double hi, lo;
    uint64_t lim;
    ftc_fast_spow_prepare(p, &hi, &lo, &lim);
    return ftc_fast_spow_prepared(a, p, hi, lo, lim);
}
"""


SPOWS = {FLOAT_INC: (Scalar.FLOAT, Spow.FAST), FLOAT16_INC: (Scalar.FLOAT, Spow.FAST16),
         DOUBLE_INC: (Scalar.DOUBLE, Spow.FAST)}


def source(inc: Path) -> str:
    """The whole fast power of the variant whose tables are in ``inc``, as a controller includes it."""
    return fast_power_source(*SPOWS[inc])


def fragment(inc: Path) -> str:
    """The fragment's text and ``ftc_fast_spow(a, p)`` made from its two calls."""
    return source(inc) + (ENTRY_D if inc == DOUBLE_INC else ENTRY_F)


CDEF_F = """
float spow_f(float a, float p);
void spow_f_vec(const float *a, const float *p, float *out, size_t n);
void log2_vec(const uint32_t *ax2, uint32_t *out, size_t n);
void exp2_vec(const uint32_t *y, uint32_t *out, size_t n);
uint32_t prepare_check(uint32_t b0, uint32_t b1);
void sweep_f(float p, uint32_t j0, uint32_t j1, uint32_t jstep, int e0, int e1,
             double *frac_err, uint32_t *frac_bits, uint32_t *int_err, uint32_t *int_bits, double *rel_err);
"""
CDEF_D = """
double spow_d(double a, double p);
void spow_d_vec(const double *a, const double *p, double *out, size_t n);
"""

WRAP_F = r"""
float spow_f(float a, float p);
void spow_f_vec(const float *a, const float *p, float *out, size_t n);
void log2_vec(const uint32_t *ax2, uint32_t *out, size_t n);
void exp2_vec(const uint32_t *y, uint32_t *out, size_t n);
uint32_t prepare_check(uint32_t b0, uint32_t b1);
void sweep_f(float p, uint32_t j0, uint32_t j1, uint32_t jstep, int e0, int e1,
             double *frac_err, uint32_t *frac_bits, uint32_t *int_err, uint32_t *int_bits, double *rel_err);

float spow_f(float a, float p) { return ftc_fast_spow(a, p); }

void spow_f_vec(const float *a, const float *p, float *out, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        out[i] = ftc_fast_spow(a[i], p[i]);
}

/* the fragment's two integer cores, as the fast path calls them */
void log2_vec(const uint32_t *ax2, uint32_t *out, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        out[i] = ftc_fast_spow_log2(ax2[i]);
}

void exp2_vec(const uint32_t *y, uint32_t *out, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        out[i] = ftc_fast_spow_exp2(y[i], 0u);
}

/* Every float p with bits in [b0, b1): the number of them whose prepared q, c differ from
 * p 2^32 and 126 2^24 - p 2^31 (mod 2^32) computed from p's bits in 64-bit integers, or whose
 * bound is not the fast path's. */
uint32_t prepare_check(uint32_t b0, uint32_t b1)
{
    uint32_t b, bad = 0, q, c, lim;
    for (b = b0; b < b1; b++) {
        float p;
        uint64_t sig = (uint64_t)((b & 0x7fffffu) | 0x800000u);
        int e = (int)(b >> 23) - 127;            /* -5 .. -1 */
        uint64_t qx = sig << (e + 9);            /* p 2^32 = sig 2^(e - 23 + 32) */
        memcpy(&p, &b, sizeof p);
        ftc_fast_spow_prepare(p, &q, &c, &lim);
        if ((uint64_t)q != qx || c != (uint32_t)((126ull << 24) - (qx >> 1)) || lim != 0xfe000000u)
            bad++;
    }
    return bad;
}

/* Every float M * 2^E with mantissa index j in [j0, j1) (step jstep) and binade
 * E in [e0, e1), p prepared once.  Reference: pow(M, p) * exp2(E p) in double. */
void sweep_f(float p, uint32_t j0, uint32_t j1, uint32_t jstep, int e0, int e1,
             double *frac_err, uint32_t *frac_bits, uint32_t *int_err, uint32_t *int_bits, double *rel_err)
{
    double sc[400], pd = (double)p, worst_frac = 0.0, worst_rel = 0.0;
    uint32_t j, worst_int = 0, wf = 0, wi = 0, q, c, lim;
    int E;
    ftc_fast_spow_prepare(p, &q, &c, &lim);
    for (E = e0; E < e1; E++)
        sc[E - e0] = exp2((double)E * pd);
    for (j = j0; j < j1; j += jstep) {
        double mp = pow(1.0 + (double)j * 0x1p-23, pd);
        for (E = e0; E < e1; E++) {
            uint32_t xb = ((uint32_t)(E + 127) << 23) | j, gb, rb, d;
            uint64_t ib;
            float x, got, rf;
            double ref = mp * sc[E - e0], inv_ulp, fr, rl;
            memcpy(&x, &xb, sizeof x);
            got = ftc_fast_spow_prepared(x, q, c, lim);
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
            rl = fabs((double)got - ref) / ref;
            if (!(rl <= worst_rel)) worst_rel = rl;
        }
    }
    *frac_err = worst_frac; *frac_bits = wf; *int_err = worst_int; *int_bits = wi; *rel_err = worst_rel;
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


def _build(tmp: Path, name: str, inc: Path, opt: str, extra: Sequence[str] = ()):
    """The fragment and its exported wrapper as one C file, through the bench's own cffi build."""
    cdef, wrap = (CDEF_D, WRAP_D) if inc == DOUBLE_INC else (CDEF_F, WRAP_F)
    files = {f"{name}.c": "#include <math.h>\n#include <stddef.h>\n#include <stdint.h>\n" + fragment(inc) + wrap}
    write_sources(files, tmp)
    modname, so_path = build_module(name, cdef, "#include <stddef.h>\n#include <stdint.h>\n" + cdef, files,
                                    [f"{name}.c"], tmp, [opt, "-std=c99", *extra])
    return load_module(modname, so_path)


@pytest.fixture(scope="module", params=sorted(FLOATS))
def fvariant(request, tmp_path_factory):
    """(variant, its -O2 build) for each float fragment."""
    v = request.param
    return v, _build(tmp_path_factory.mktemp(f"fastpow_{v}"), f"_fastpow_{v}_O2", FLOATS[v], "-O2")


@pytest.fixture(scope="module")
def fmod(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("fastpow_f"), "_fastpow_f_O2", FLOAT_INC, "-O2")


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
def dmod_fma(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("fastpow_dfma"), "_fastpow_d_fma", DOUBLE_INC, "-O2", _fma_flags())


@pytest.fixture(scope="module")
def dmod(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("fastpow_d"), "_fastpow_d_O2", DOUBLE_INC, "-O2")


@pytest.fixture(scope="module")
def dmod0(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("fastpow_d0"), "_fastpow_d_O0", DOUBLE_INC, "-O0")


def fvec(mod, a, p):
    a = np.ascontiguousarray(a, dtype=np.float32)
    p = np.ascontiguousarray(np.broadcast_to(np.float32(p) if np.ndim(p) == 0 else p, a.shape), dtype=np.float32)
    out = np.empty_like(a)
    ffi = mod.ffi
    mod.lib.spow_f_vec(ffi.cast("float *", a.ctypes.data), ffi.cast("float *", p.ctypes.data),
                       ffi.cast("float *", out.ctypes.data), a.size)
    return out


def uvec(mod, fn: str, x: np.ndarray) -> np.ndarray:
    """One of the integer cores (log2_vec, exp2_vec) over a uint32 array."""
    x = np.ascontiguousarray(x, dtype=np.uint32)
    out = np.empty_like(x)
    ffi = mod.ffi
    getattr(mod.lib, fn)(ffi.cast("uint32_t *", x.ctypes.data), ffi.cast("uint32_t *", out.ctypes.data), x.size)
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
@pytest.mark.parametrize("inc", [FLOAT_INC, FLOAT16_INC, DOUBLE_INC], ids=lambda p: p.name)
@pytest.mark.parametrize("opt", ["-O0", "-O2"])
def test_compiles_warning_free(tmp_path, inc, opt):
    ctype = "double" if inc == DOUBLE_INC else "float"
    c = tmp_path / "unit.c"
    c.write_text(fragment(inc) + f"\n{ctype} use_spow({ctype} a, {ctype} p);\n"
                 f"{ctype} use_spow({ctype} a, {ctype} p) {{ return ftc_fast_spow(a, p); }}\n")
    r = subprocess.run([_gcc(), *STRICT_FLAGS, opt, "-c", str(c), "-o", str(tmp_path / "unit.o")],
                       capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr


@pytest.mark.parametrize("inc", [FLOAT_INC, FLOAT16_INC], ids=lambda p: p.name)
def test_float_fragment_has_no_double_arithmetic(tmp_path, inc):
    src = fragment(inc)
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


@pytest.mark.parametrize("inc", [FLOAT_INC, FLOAT16_INC], ids=lambda p: p.name)
def test_float_fragment_cortex_m4f(tmp_path, inc):
    """Built for Cortex-M4F: no call (no libm, no soft double), integer arithmetic (UMULL for
    the products) but for the scaling of a subnormal a's result."""
    cc = shutil.which("arm-none-eabi-gcc")
    if cc is None:
        pytest.skip("arm-none-eabi-gcc not installed")
    c = tmp_path / "unit.c"
    c.write_text(source(inc) + "\nfloat use_spow(float a, uint32_t q, uint32_t c, uint32_t lim);\n"
                 "void use_prepare(float p, uint32_t *q, uint32_t *c, uint32_t *lim);\n"
                 "float use_spow(float a, uint32_t q, uint32_t c, uint32_t lim)"
                 " { return ftc_fast_spow_prepared(a, q, c, lim); }\n"
                 "void use_prepare(float p, uint32_t *q, uint32_t *c, uint32_t *lim)"
                 " { ftc_fast_spow_prepare(p, q, c, lim); }\n")
    r = subprocess.run([cc, "-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard",
                        *STRICT_FLAGS, "-O2", "-S", "-o", "-", str(c)], capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    calls = set(re.findall(r"^\s+(?:bl|blx|b)\s+(\w+)", r.stdout, flags=re.M))
    calls = {c for c in calls if not c.startswith((".", "ftc_fast_spow"))}
    assert not calls, f"calls {calls}"
    assert "__aeabi_d" not in r.stdout and ".f64" not in r.stdout
    body = r.stdout[r.stdout.index("use_spow:"):]
    body = body[:body.index(".size\tuse_spow")]
    assert "umull" in body
    # one floating-point operation in all: the scaling of a subnormal a's result by 2^-64
    assert len(re.findall(r"^\s+v(add|sub|mul|fma|div|mla|mls)\.f32", body, flags=re.M)) == 1, body


def _table_rows(src: str, name: str) -> list[str]:
    block = src[src.index(f"ftc_fast_spow_{name}_table["):]
    block = block[block.index("= {"):block.index("};")]
    return re.findall(r"^\s+\{([^}]*)\},?$", block, flags=re.M)


@pytest.mark.parametrize("variant", ["float", "float16", "double"])
def test_coefficients_reproducible(variant):
    """tools/derive_fastpow.py prints exactly the coefficients (and float tables) in the fragment."""
    if np.finfo(np.longdouble).nmant != 63:
        pytest.skip("derivation is pinned to x87 80-bit longdouble (x86-64)")
    lits = fastpow_literals(variant)
    if variant != "double":
        src = (FLOAT_INC if variant == "float" else FLOAT16_INC).read_text()
        for name, key in (("log2", "log"), ("exp2", "exp")):
            rows = [", ".join(c for c in r.split(", ") if c != "0u") for r in _table_rows(src, name)]
            assert rows == lits[key], name
        # the header states the tool's bound
        e_l, e_e, ulps, rel = lits["bound"]
        claim = CLAIM["fast" if variant == "float" else "fast16"]
        assert float(e_l) <= claim["eL"] and float(e_e) <= claim["eE"] and float(rel) <= claim["rel"]
        assert (f"{claim['ulp']} ulp" if variant == "float" else f"{claim['rel']:.1e}".replace("e-06", "e-6")) in src
    else:
        src = DOUBLE_INC.read_text()
        assert _horner_literals(src, "t", "log2(1 + t) = t + t*R(t)", "l = t + t * r;") == lits["log"][::-1]
        assert _horner_literals(src, "f", "2^f = 1 + f*G(f), relative", " + f * r;") == lits["exp"][::-1]


def _horner_literals(src: str, var: str, start: str, end: str, acc: str = "r") -> list[str]:
    """Coefficient literals of the Horner block in `var` between two markers, highest order first."""
    block = src[src.index(start):]
    block = block[:block.index(end)]
    lits = re.findall(rf"^\s+{acc} = (?:{acc} \* {var} ([+-]) )?(-?0x[0-9a-fA-F.]+p[+-]?\d+f?);", block, flags=re.M)
    return [("-" if sign == "-" else "") + lit if sign else lit for sign, lit in lits]


# ---------------------------------------------------------------- float: the compositional bound
def _log_error(mod, field: int) -> tuple[float, np.ndarray]:
    """Max |L - (log2|a| + 128) 2^24| in Q24 units over every mantissa of one binade, and the L's."""
    m = np.arange(1 << 23, dtype=np.uint32)
    ax2 = (np.uint32(field) << np.uint32(24)) | (m << np.uint32(1))
    got = uvec(mod, "log2_vec", ax2).astype(np.float64)
    exact = (field + 1 + np.log2(1.0 + m * 2.0 ** -23)) * 2.0 ** 24
    return float(np.max(np.abs(got - exact))), got


def _exp_error(mod, field: int) -> tuple[float, np.ndarray]:
    """Max |bits - 2^(Y + 2^-25)| in units of 2^(n - 23) over every fraction f of y (n = field - 126)."""
    f = np.arange(1 << 24, dtype=np.uint32)
    y = (np.uint32(field) << np.uint32(24)) | f
    bits = uvec(mod, "exp2_vec", y)
    n = field - 126
    got = bits.view(np.float32).astype(np.float64) * 2.0 ** (23 - n)
    exact = np.exp2(f * 2.0 ** -24 + 2.0 ** -25) * 2.0 ** 23
    return float(np.max(np.abs(got - exact))), bits


def test_float_bound_for_every_p(fvariant):
    """The header's error bound, for every exponent in [2^-5, 1) at once: each core swept over
    every input it can receive, every admissible p's preparation checked, and the bound
    combined as the header derives it."""
    variant, mod = fvariant
    claim = CLAIM[variant]
    e_l, logs = _log_error(mod, 127)
    for field in (1, 252, 253):  # the exponent field is added exactly
        e, other = _log_error(mod, field)
        assert abs(e - e_l) < 1e-5 and np.array_equal(other - logs, np.full(logs.shape, (field - 127) * 2.0 ** 24))
    assert np.all(np.diff(logs) >= 0) and logs[-1] <= logs[0] + 2 ** 24  # monotone, into the next binade
    e_e, bits = _exp_error(mod, 127)
    for field in (1, 2, 200, 252):  # (253 only with f < 1 - 2^-17: Y < 128 p)
        e, other = _exp_error(mod, field)
        assert abs(e - e_e) < 1e-5
        assert np.array_equal(other.astype(np.int64) - bits, np.full(bits.shape, (field - 127) << 23))
    assert np.all(np.diff(bits.astype(np.int64)) >= 0) and int(bits[-1]) <= int(bits[0]) + (1 << 23)
    # every float p in [2^-5, 1): q = p 2^32 and c exact
    assert mod.lib.prepare_check(0x3D000000, 0x3F800000) == 0
    d = (e_l + 0.5) * 2.0 ** -24
    ulps = 2 * e_e + 2.0 ** 24 * np.expm1(d * np.log(2))
    rel = e_e * 2.0 ** -23 * 2 ** d + np.expm1(d * np.log(2))
    print(f"\n[fastpow {variant}] log core {e_l:.4f} (2^-24), exp core {e_e:.4f} (2^-23):"
          f" every p in [2^-5, 1): <= {ulps:.3f} ulp, relative <= {rel:.3e} (2^{np.log2(rel):.2f})", file=sys.stderr)
    assert e_l <= claim["eL"] and e_e <= claim["eE"] and ulps <= claim["ulp"] and rel <= claim["rel"]
    assert ulps <= MAX_ULP if variant == "fast" else rel <= 2.0 ** -16


# ---------------------------------------------------------------- float accuracy, end to end
def _sweep(mod, p, jstep=1, e0=-40, e1=40):
    """Max errors over mantissa index j = 0, jstep, ... and binades [e0, e1), threaded."""
    ffi, lib = mod.ffi, mod.lib
    nthreads = max(1, min(8, os.cpu_count() or 1))
    nchunks = 4 * nthreads
    edges = np.linspace(0, 1 << 23, nchunks + 1).astype(np.int64)

    def run(k):
        j0 = int(edges[k]) + (-int(edges[k])) % jstep  # keep one global stride
        fe, re_ = ffi.new("double *"), ffi.new("double *")
        fb, ie, ib = ffi.new("uint32_t *"), ffi.new("uint32_t *"), ffi.new("uint32_t *")
        lib.sweep_f(float(p), j0, int(edges[k + 1]), jstep, e0, e1, fe, fb, ie, ib, re_)
        return fe[0], fb[0], ie[0], ib[0], re_[0]

    with ThreadPoolExecutor(nthreads) as ex:
        res = list(ex.map(run, range(nchunks)))
    fe, fb = max(((r[0], r[1]) for r in res))
    ie, ib = max(((r[2], r[3]) for r in res))
    as_f = lambda b: float(np.array([b], dtype=np.uint32).view(np.float32)[0])  # noqa: E731
    return fe, as_f(fb), ie, as_f(ib), max(r[4] for r in res)


def _report(tag, p, res):
    fe, fx, ie, ix, rel = res
    print(f"\n[fastpow float {tag}] p={p:<.9g} max {fe:.3f} ulp (vs exact) at a={fx!r};"
          f" max {ie} ulp vs correctly rounded at a={ix!r}; relative {rel:.3e}", file=sys.stderr)


def _holds(variant, res):
    """The variant's bound: <= 2.03 ulp (fast), relative <= 8.5e-6 < 2^-16 (fast16)."""
    claim = CLAIM[variant]
    return res[0] <= claim["ulp"] and res[4] <= claim["rel"]


@pytest.mark.parametrize("p", P_SET)
def test_float_every_float_in_range(fvariant, p):
    """Every float |a| in [2^-40, 2^40) (80 binades x 2^23), for the p set."""
    variant, mod = fvariant
    exhaustive = FULL or (p in P_EXHAUSTIVE[variant] and not QUICK)
    res = _sweep(mod, p, jstep=1 if exhaustive else 61)
    _report(f"{variant} " + ("exhaustive" if exhaustive else "every 61st mantissa"), p, res)
    assert _holds(variant, res), res
    if p == 1.0:
        assert res[2] == 0  # p == 1 is the identity


def test_float_random_p_sampled(fvariant):
    """Random p in [2^-5, 1]: every 997th mantissa of every binade in [2^-40, 2^40)."""
    variant, mod = fvariant
    rng = np.random.default_rng(20240601)
    ps = np.concatenate([rng.uniform(P_MIN, 1.0, 12), [P_MIN, np.nextafter(np.float32(P_MIN), np.float32(1)),
                                                      2.0 ** -4, 0.999999, 1 - 2.0 ** -24]])
    for p in ps.astype(np.float32):
        res = _sweep(mod, float(p), jstep=997)
        assert _holds(variant, res), (float(p), res)


def test_float_whole_range_and_subnormals(fvariant):
    """Outside the design range too: every 101st mantissa of all normal floats, and subnormal a."""
    variant, mod = fvariant
    for p in (0.9, 0.5, 0.1, P_MIN, 1 - 2.0 ** -24):
        res = _sweep(mod, p, jstep=101, e0=-126, e1=128)
        assert _holds(variant, res), (p, res)
    # subnormal a (not covered by the binade sweep): compare with float64 power
    rng = np.random.default_rng(7)
    sub = (rng.integers(1, 1 << 23, 200000, dtype=np.uint32)).view(np.float32)
    for p in (0.999, 0.9, 0.5, 0.1, P_MIN, 1 - 2.0 ** -24):
        got = fvec(mod, sub, p)
        ref = np.power(sub.astype(np.float64), np.float64(np.float32(p)))
        normal = ref >= 2.0 ** -126
        rel = np.abs(got.astype(np.float64) - ref) / ref
        assert (rel[normal] <= CLAIM[variant]["rel"]).all(), p
        # a subnormal result: the bound, then one rounding to the subnormal grid (2^-149)
        err = np.abs(got.astype(np.float64) - ref)[~normal]
        assert (err <= ref[~normal] * CLAIM[variant]["rel"] + 2.0 ** -150).all(), p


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
    fe, fb, re_ = ffi.new("double *"), ffi.new("uint32_t *"), ffi.new("double *")
    ie, ib = ffi.new("uint32_t *"), ffi.new("uint32_t *")
    mod.lib.sweep_f(float(p), j, j + 1, 1, e, e + 1, fe, fb, ie, ib, re_)
    return fe[0]


@pytest.mark.parametrize("flags", [["-O0"], ["-Ofast"], ["-O2", "-ffast-math"], ["-O2", "-fassociative-math",
                                   "-fno-signed-zeros", "-fno-trapping-math"], "fma"], ids=str)
def test_float_bit_identical_under_flags(fvariant, tmp_path, flags):
    """Integer arithmetic: -O0, -Ofast, -ffast-math, -fassociative-math and FMA contraction give
    the -O2 build's bits (every input class, random p in [2^-5, 1], p == 1 and unadmitted p)."""
    variant, mod = fvariant
    extra = ["-O2", *_fma_flags()] if flags == "fma" else list(flags)
    other = _build(tmp_path, f"_fastpow_{variant}_{abs(hash(str(flags)))}", FLOATS[variant], extra[0], extra[1:])
    rng = np.random.default_rng(11)
    x = rng.integers(0, 1 << 32, 400000, dtype=np.uint64).astype(np.uint32).view(np.float32)
    p = rng.uniform(P_MIN, 1, x.size).astype(np.float32)
    p[::97], p[1::97], p[2::97] = 1.0, 0.01, 2.0
    got, ref = bits32(fvec(other, x, p)), bits32(fvec(mod, x, p))
    nan = np.isnan(fvec(mod, x, p))
    assert np.array_equal(got[~nan], ref[~nan]) and np.isnan(fvec(other, x, p)[nan]).all()


# ---------------------------------------------------------------- float special values
def test_float_special_values(fvariant):
    variant, mod = fvariant
    f = mod.lib.spow_f
    inf, nan = float("inf"), float("nan")
    for p in P_SET + [0.3333333, 1.0]:
        assert f(0.0, p) == 0.0 and np.signbit(np.float32(f(-0.0, p)))
        assert not np.signbit(np.float32(f(0.0, p)))
        assert f(inf, p) == inf and f(-inf, p) == -inf
        assert np.isnan(f(nan, p)) and np.isnan(f(-nan, p))
        assert abs(f(1.0, p) - 1.0) <= CLAIM[variant]["rel"] and f(-1.0, p) == -f(1.0, p)
        assert f(1e-45, p) > 0 and f(-1e-45, p) < 0 and f(3.4e38, p) < inf
    # exponents outside [2^-5, 1] (never admitted: _set_params refuses the tau): NaN for every a
    for p in (0.0, -0.0, 0.03, 1.0000001, 2.0, -0.5, inf, nan, 1e-30):
        for a in (0.0, 1.0, -3.5, inf, 1e-45, nan):
            assert np.isnan(f(a, p)), (a, p)
    if variant == "fast":  # exact powers of two come out exact
        assert f(0.25, 0.5) == 0.5 and f(2.0 ** -40, 0.5) == 2.0 ** -20 and f(2.0 ** 40, 0.75) == 2.0 ** 30
        assert f(4.0, 0.5) == 2.0 and f(-(2.0 ** -120), 0.25) == -(2.0 ** -30)
        assert all(f(1.0, p) == 1.0 for p in P_SET)


def test_float_identity_and_symmetry(fvariant):
    _, mod = fvariant
    rng = np.random.default_rng(5)
    x = rng.integers(0, 1 << 32, 1_000_000, dtype=np.uint64).astype(np.uint32).view(np.float32)
    finite = np.isfinite(x)
    # p == 1: exactly a, bit for bit (NaN payload aside)
    got = fvec(mod, x, 1.0)
    assert np.array_equal(bits32(got)[finite], bits32(x)[finite])
    assert np.isnan(got[~np.isfinite(x) & np.isnan(x)]).all()
    for p in (0.9, 0.5, 0.123, 0.1, P_MIN):
        pos = fvec(mod, np.abs(x), p)
        neg = fvec(mod, -np.abs(x), p)
        ok = ~np.isnan(x)
        assert np.array_equal(bits32(neg)[ok], bits32(-pos)[ok])
        assert np.isnan(pos[~ok]).all() and np.isnan(neg[~ok]).all()
        assert (pos[ok] >= 0).all()


def test_float_monotone_in_a(fvariant):
    """Non-decreasing in |a| over dense stretches and across every place the path changes:
    subnormal to normal, 2^127, and the largest float to inf."""
    _, mod = fvariant
    spans = [(0x3F000000, 3_000_000), (0x0, 0x00900000), (0x7EF00000, 0x7F800001 - 0x7EF00000)]
    for start, count in spans:
        x = np.arange(start, start + count, dtype=np.uint32).view(np.float32)
        for p in (0.9, 0.5, 0.1, P_MIN):
            y = fvec(mod, x, p)
            assert (np.diff(y.astype(np.float64)) >= 0).all(), (hex(start), p)


try:
    from hypothesis import given, settings, strategies as st
except ImportError:  # pragma: no cover
    given = None

if given is not None:

    @settings(max_examples=400, deadline=None)
    @given(a=st.floats(width=32, allow_nan=True, allow_infinity=True),
           p=st.floats(min_value=P_MIN, max_value=1.0, width=32))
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
