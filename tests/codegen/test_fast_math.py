"""Finite-math proof (docs/c-api.md): the promises hold under -ffast-math.

Every non-finite test of the emitted C looks at the bit pattern (memcpy into an
unsigned integer, exponent field all ones), so no flag can fold it away. A small C
driver, built with the controller under -O2 -ffast-math (and -Ofast, -O3
-ffinite-math-only), feeds NaN and +-Inf in every x_i and r_j and non-finite
parameters, and checks EINPUT with the finite safe value, the _status bits and
EPARAM. The driver itself makes its NaNs and checks finiteness through bits too.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT
from ftcgen.pipeline import generate_file

DRIVER = r"""
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include HEADER

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define FN(s) CAT(PREFIX, s)
#define M(s) CAT(NAME, s)
#define NX M(_N)

typedef FN(_real) real;
#ifdef REAL_FLOAT
typedef uint32_t bits_t;
static const bits_t EXPM = 0x7f800000u, QNAN = 0x7fc00001u, PINF = 0x7f800000u, NINF = 0xff800000u;
#else
typedef uint64_t bits_t;
static const bits_t EXPM = UINT64_C(0x7ff0000000000000), QNAN = UINT64_C(0x7ff8000000000001),
                    PINF = UINT64_C(0x7ff0000000000000), NINF = UINT64_C(0xfff0000000000000);
#endif

static real from_bits(bits_t b)
{
    volatile bits_t vb = b;
    bits_t c = vb;
    real v;
    memcpy(&v, &c, sizeof v);
    return v;
}

static int finite_bits(real v)
{
    bits_t b;
    memcpy(&b, &v, sizeof b);
    return (b & EXPM) != EXPM;
}

static int failures, checks;

static void check(int ok, const char *what, int i, int j)
{
    ++checks;
    if (!ok) {
        printf("FAIL %s %d %d\n", what, i, j);
        ++failures;
    }
}

static void zero(real x[NX], real r[NX + 1])
{
    int j;
    for (j = 0; j < NX; ++j) {
        x[j] = (real)0.0;
    }
    for (j = 0; j <= NX; ++j) {
        r[j] = (real)0.0;
    }
}

int main(void)
{
    static FN(_ctrl) c;
    FN(_params) p, good;
    real x[NX], r[NX + 1], u;
    real bad[3];
    int i, b, rc;

    bad[0] = from_bits(QNAN);
    bad[1] = from_bits(PINF);
    bad[2] = from_bits(NINF);
    check(FN(_init)(&c) == M(_OK), "init", 0, 0);
    FN(_default_params)(&good);
    good.u_min = (real)-1.0;
    good.u_max = (real)1.0;
    good.u_safe = (real)0.25;
    check(FN(_set_params)(&c, &good) == M(_OK), "set_params", 0, 0);
    for (b = 0; b < 3; ++b) {
        for (i = 0; i < NX; ++i) {
            zero(x, r);
            x[i] = bad[b];
            u = bad[0];
            rc = FN(_step)(&c, x, &u);
            check(rc == M(_EINPUT) && finite_bits(u) && u == (real)0.25, "step x", b, i);
            check(FN(_status)(&c) == ((uint32_t)1u << i), "status x", b, i);
            u = bad[0];
            rc = FN(_step_ref)(&c, x, r, &u);
            check(rc == M(_EINPUT) && finite_bits(u) && u == (real)0.25, "step_ref x", b, i);
        }
        for (i = 0; i <= NX; ++i) {
            zero(x, r);
            r[i] = bad[b];
            u = bad[0];
            rc = FN(_step_ref)(&c, x, r, &u);
            check(rc == M(_EINPUT) && finite_bits(u) && u == (real)0.25, "step_ref r", b, i);
            check(FN(_status)(&c) == M(_S_R), "status r", b, i);
        }
        for (i = 0; i < NX + 5; ++i) { /* a non-finite parameter is refused */
            p = good;
            if (i < NX) {
                p.k[i] = bad[b];
            } else if (i == NX) {
                p.tau = bad[b];
            } else if (i == NX + 1) {
                p.ell = bad[b];
            } else if (i == NX + 2) {
                p.u_safe = bad[b];
            } else if (i == NX + 3) {
                p.u_min = b == 1 ? bad[1] : bad[0]; /* NaN, +inf: no finite u above it */
            } else {
                p.u_max = b == 2 ? bad[2] : bad[0];
            }
            check(FN(_set_params)(&c, &p) == M(_EPARAM), "set_params rejects", b, i);
        }
    }
#ifdef MEAS
    /* Encoder-only (docs/mathematics.md, the estimator): a non-finite y is EINPUT with the safe value, an x bit, and
     * the estimator byte for byte as it was; a non-finite r with a finite y is EINPUT with S_R. */
    {
        real y[M(_M)];
        FN(_estimator) before;
        int j;
        for (b = 0; b < 3; ++b) {
            for (i = 0; i < M(_M); ++i) {
                for (j = 0; j < M(_M); ++j) {
                    y[j] = (real)0.01 * (real)(j + 1);
                }
                (void)FN(_step_meas)(&c, y, &u);
                y[i] = bad[b];
                memcpy(&before, &c.est, sizeof before);
                u = bad[0];
                rc = FN(_step_meas)(&c, y, &u);
                check(rc == M(_EINPUT) && finite_bits(u) && u == (real)0.25, "step_meas y", b, i);
                check(FN(_status)(&c) != 0u && (FN(_status)(&c) >> NX) == 0u, "status y", b, i);
                check(memcmp(&before, &c.est, sizeof before) == 0, "estimator kept", b, i);
                u = bad[0];
                zero(x, r);
                rc = FN(_step_meas_ref)(&c, y, r, &u);
                check(rc == M(_EINPUT) && finite_bits(u) && u == (real)0.25, "step_meas_ref y", b, i);
                check(memcmp(&before, &c.est, sizeof before) == 0, "estimator kept (ref)", b, i);
            }
            for (j = 0; j < M(_M); ++j) {
                y[j] = (real)0.0;
            }
            zero(x, r);
            r[0] = bad[b];
            rc = FN(_step_meas_ref)(&c, y, r, &u);
            check(rc == M(_EINPUT) && finite_bits(u) && u == (real)0.25, "step_meas_ref r", b, 0);
            check((FN(_status)(&c) & M(_S_R)) != 0u, "status r (meas)", b, 0);
        }
        for (j = 0; j < M(_M); ++j) { /* huge finite samples: u finite, OK or EINPUT */
            y[j] = (real)1e30;
        }
        rc = FN(_step_meas)(&c, y, &u);
        check((rc == M(_OK) || rc == M(_EINPUT)) && finite_bits(u), "huge y", 0, 0);
        FN(_estimate)(&c, x);
        for (j = 0; j < NX; ++j) {
            check(finite_bits(x[j]), "estimate finite", 0, j);
        }
    }
#endif
    /* A huge finite state: u stays finite, OK or EINPUT. */
    for (i = 0; i < NX; ++i) {
        x[i] = (real)1e30;
    }
    rc = FN(_step)(&c, x, &u);
    check((rc == M(_OK) || rc == M(_EINPUT)) && finite_bits(u) && u >= (real)-1.0 && u <= (real)1.0, "huge", 0, 0);
    printf("DONE checks=%d failures=%d\n", checks, failures);
    return failures != 0;
}
"""

FLAGS = {"fast-math": ["-O2", "-ffast-math"], "Ofast": ["-Ofast"], "finite-math-only": ["-O3", "-ffinite-math-only"]}
MODELS = [(EXAMPLES[0], ()), (EXAMPLES[0], ("controller.spow=fast", "controller.trig=recurrence")),
          (ROOT / "examples" / "sea_paper.yaml", ()), (ROOT / "examples" / "flexible_joint.yaml", ("reference=external",)),
          (ROOT / "tests" / "models" / "chain6.yaml", ()),
          (EXAMPLES[0], ("sensors.estimator=levant", "sensors.cutoff_hz=null", "sensors.lipschitz=1000")),
          (ROOT / "examples" / "pendulum_drive.yaml", ("controller.spow=fast",))]
MODEL_IDS = ["sea", "sea-fast-recurrence", "sea_paper", "flexible_joint-external", "chain6", "sea-levant",
             "pendulum_drive-fast"]
CLASSIFIERS = re.compile(r"\b(isfinite|isinf|isnan|isnormal|fpclassify|signbit|__builtin_is\w+|INFINITY|NAN)\b")


def _write(path: Path, overrides: tuple[str, ...], scalar: str, out: Path) -> str:
    files = generate_file(path, [*overrides, f"controller.scalar={scalar}"])
    out.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (out / name).write_text(text)
    return next(n for n in files if n.endswith(".c"))[:-2]


@pytest.mark.parametrize("path, overrides", MODELS, ids=MODEL_IDS)
def test_no_classification_macros_in_the_emitted_c(path: Path, overrides: tuple[str, ...]) -> None:
    for scalar in ("double", "float"):
        files = generate_file(path, [*overrides, f"controller.scalar={scalar}"])
        for name, text in files.items():
            if name.endswith((".c", ".h")):
                assert not CLASSIFIERS.search(text), (name, CLASSIFIERS.search(text))


@pytest.mark.parametrize("flags", FLAGS, ids=list(FLAGS))
@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("path, overrides", MODELS, ids=MODEL_IDS)
def test_non_finite_inputs_under_fast_math(path: Path, overrides: tuple[str, ...], scalar: str, flags: str,
                                           tmp_path: Path) -> None:
    cc = shutil.which("gcc")
    if cc is None:
        pytest.skip("no gcc")
    name = _write(path, overrides, scalar, tmp_path)
    (tmp_path / "driver.c").write_text(DRIVER)
    exe = tmp_path / "driver"
    defines = [f'-DHEADER="{name}.h"', f"-DPREFIX={name}", f"-DNAME={name.upper()}",
               *(["-DREAL_FLOAT"] if scalar == "float" else [])]
    if f"#define {name.upper()}_M " in (tmp_path / f"{name}.h").read_text():
        defines.append("-DMEAS")  # sensors: the Sec. 9 entry points too
    cmd = [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", *FLAGS[flags], *defines, "-I", str(tmp_path), str(tmp_path / "driver.c"),
           str(tmp_path / f"{name}.c"), "-lm", "-o", str(exe)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    done = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "failures=0" in done.stdout, done.stdout[-3000:]
    assert int(re.search(r"checks=(\d+)", done.stdout).group(1)) > 20
