"""Tests of the Cortex-M4F PIL harness (firmware/) and ftcgen.firmware, independent of the generator.

The "controllers" here are tiny hand-written C files with the Sec. 7 entry points the
harness calls, not real controllers. Without the cross tools the tests skip, naming
the Debian package; with CI=true they fail instead.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import fwutil

from ftcgen.firmware import footprint, pil, toolchain

CROSS, QEMU = fwutil.CROSS, fwutil.QEMU


def _need(tools: tuple[str, ...], newlib: bool = True) -> None:
    fwutil.need(tools, newlib)


HEADER = """\
#ifndef TINY_H
#define TINY_H
#include <stdint.h>
#define TINY_N 2
typedef {real} tiny_real;
typedef struct {{ uint64_t tick; }} tiny_ctrl;
int tiny_init(tiny_ctrl *c);
void tiny_set_tick(tiny_ctrl *c, uint64_t tick);
int tiny_step(tiny_ctrl *c, const tiny_real x[TINY_N], tiny_real *u);
int tiny_step_ref(tiny_ctrl *c, const tiny_real x[TINY_N], const tiny_real r[TINY_N + 1],
                  tiny_real *u);
#endif
"""

COMMON = """\
#include "tiny.h"
int tiny_init(tiny_ctrl *c) { c->tick = 0; return 0; }
void tiny_set_tick(tiny_ctrl *c, uint64_t tick) { c->tick = tick; }
"""

# Plain arithmetic, so the result is bit-for-bit predictable from NumPy.
ARITH = COMMON + """\
int tiny_step(tiny_ctrl *c, const tiny_real x[TINY_N], tiny_real *u)
{
    *u = x[0] * x[1] - (tiny_real)c->tick;
    c->tick++;
    return (int)(c->tick % 3u) - 1;
}
int tiny_step_ref(tiny_ctrl *c, const tiny_real x[TINY_N], const tiny_real r[TINY_N + 1],
                  tiny_real *u)
{
    *u = x[0] + r[2];
    c->tick++;
    return 7;
}
"""

# Hand-written Thumb-2: 6 + 2 n instructions for n = (unsigned)x[0] >= 1, returns n,
# u = x[0]. The VFP instructions also prove the reset code enabled the FPU.
COUNTED = COMMON + """\
__asm__(
    ".text\\n"
    ".syntax unified\\n"
    ".thumb\\n"
    ".global tiny_step\\n"
    ".type tiny_step, %function\\n"
    ".thumb_func\\n"
    "tiny_step:\\n"
    "    vldr s0, [r1]\\n"
    "    vstr s0, [r2]\\n"
    "    vcvt.u32.f32 s0, s0\\n"
    "    vmov r0, s0\\n"
    "    mov r3, r0\\n"
    "1:  subs r3, r3, #1\\n"
    "    bne 1b\\n"
    "    bx lr\\n"
    ".size tiny_step, . - tiny_step\\n");
int tiny_step_ref(tiny_ctrl *c, const tiny_real x[TINY_N], const tiny_real r[TINY_N + 1],
                  tiny_real *u)
{
    (void)c;
    (void)r;
    return tiny_step(c, x, u);
}
"""

FAULTING = COMMON + """\
int tiny_step(tiny_ctrl *c, const tiny_real x[TINY_N], tiny_real *u)
{
    (void)c;
    (void)x;
    (void)u;
    __asm__ volatile("udf #0");
    return 0;
}
int tiny_step_ref(tiny_ctrl *c, const tiny_real x[TINY_N], const tiny_real r[TINY_N + 1],
                  tiny_real *u)
{
    (void)r;
    return tiny_step(c, x, u);
}
"""

# Initialised and zeroed statics: checks the reset code's .data copy and .bss clear.
STATICS = COMMON + """\
static int seed = 40;
static int zeroed;
int tiny_step(tiny_ctrl *c, const tiny_real x[TINY_N], tiny_real *u)
{
    (void)c;
    *u = x[0];
    return seed++ + 100 * zeroed++;
}
int tiny_step_ref(tiny_ctrl *c, const tiny_real x[TINY_N], const tiny_real r[TINY_N + 1],
                  tiny_real *u)
{
    (void)r;
    return tiny_step(c, x, u);
}
"""

LIBM = """\
#include <math.h>
double tiny_wave(double t);
double tiny_wave(double t) { return 0.5 * sin(5.0 * t); }
"""


def _controller(tmp_path: Path, body: str, real: str) -> Path:
    src = tmp_path / "src"
    src.mkdir()
    (src / "tiny.h").write_text(HEADER.format(real=real))
    (src / "tiny.c").write_text(body)
    return src / "tiny.c"


def _bits(a: np.ndarray) -> np.ndarray:
    return a.view(np.uint32 if a.dtype == np.float32 else np.uint64)


# ------------------------------------------------------------------ no tools needed

def test_pil_data_literals_are_exact() -> None:
    assert pil.c_literal(np.float32(0.1), single=True) == "0x1.99999ap-4f"
    assert pil.c_literal(0.1, single=False) == "0x1.999999999999ap-4"
    assert pil.c_literal(-0.0, single=False) == "-0x0p+0"
    assert pil.c_literal(np.float32(3.0), single=True) == "0x1.8p+1f"
    assert pil.c_literal(float("-inf"), single=True) == "-__builtin_inff()"
    assert pil.c_literal(float("nan"), single=False) == '__builtin_nan("")'
    text = pil.pil_data_text(np.zeros((3, 2), np.float32), np.ones((3, 3), np.float32), 5)
    assert "#define PIL_TICKS 3\n" in text and "#define PIL_REAL_SIZE 4\n" in text
    assert "#define PIL_HAVE_REF 1\n" in text and "#define PIL_START_TICK 5ull\n" in text
    with pytest.raises(ValueError):
        pil.pil_data_text(np.zeros((3, 2), np.float64), np.ones((3, 2), np.float64))
    with pytest.raises(ValueError):
        pil.pil_data_text(np.zeros((3, 2), np.int64))


def test_parse_pil_output() -> None:
    out = "noise\nPIL BEGIN\nT 0 0 3ff0000000000000\nT 1 -2 c000000000000000\nPIL END\n"
    res = pil.parse_pil_output(out, np.float64)
    assert res.codes.tolist() == [0, -2] and res.u.tolist() == [1.0, -2.0]
    with pytest.raises(toolchain.FirmwareError):
        pil.parse_pil_output("PIL BEGIN\nT 1 0 3f800000\nPIL END\n", np.float32)
    with pytest.raises(toolchain.FirmwareError):
        pil.parse_pil_output("PIL BEGIN\nT 0 0 3f800000\n", np.float32)


# ----------------------------------------------------------------- cross toolchain

def test_resource_report(tmp_path: Path) -> None:
    _need(CROSS)
    src = tmp_path / "wave.c"
    src.write_text(LIBM)
    rep = footprint.resource_report(toolchain.compile_object(src, tmp_path / "build"))
    assert rep.text > 0 and rep.data == 0 and rep.bss == 0
    assert "tiny_wave" in rep.stack and rep.stack_kind["tiny_wave"] == "static"
    assert rep.libm == ["sin"]
    assert "__aeabi_dmul" in rep.runtime  # the M4F FPU is single precision only
    assert "libm: sin" in rep.format()


def test_strict_flags_reject_double_promotion(tmp_path: Path) -> None:
    _need(CROSS)
    src = tmp_path / "bad.c"
    src.write_text("float bad(float a);\nfloat bad(float a) { return a * 0.5; }\n")
    with pytest.raises(toolchain.FirmwareError, match="double-promotion|conversion"):
        toolchain.compile_object(src, tmp_path)


# -------------------------------------------------------------------------- qemu

@pytest.mark.parametrize("dtype,real", [(np.float64, "double"), (np.float32, "float")])
def test_pil_step_is_bit_exact(tmp_path: Path, dtype: type, real: str) -> None:
    _need(QEMU)
    c_file = _controller(tmp_path, ARITH, real)
    rng = np.random.default_rng(0)
    x = rng.normal(size=(40, 2)).astype(dtype)
    x[3, 1] = np.inf
    start = 2**40 + 5
    res = pil.pil(c_file, "tiny", x, tmp_path / "run", start_tick=start)
    ticks = np.array([float(start + k) for k in range(len(x))]).astype(dtype)
    with np.errstate(invalid="ignore"):
        expected = x[:, 0] * x[:, 1] - ticks
    assert res.u.dtype == dtype
    assert np.array_equal(_bits(res.u), _bits(expected))
    assert res.codes.tolist() == [(start + k + 1) % 3 - 1 for k in range(len(x))]


def test_pil_step_ref(tmp_path: Path) -> None:
    _need(QEMU)
    c_file = _controller(tmp_path, ARITH, "float")
    x = np.arange(10, dtype=np.float32).reshape(5, 2)
    r = np.linspace(-1, 1, 15, dtype=np.float32).reshape(5, 3)
    res = pil.pil(c_file, "tiny", x, tmp_path / "run", r=r)
    assert np.array_equal(_bits(res.u), _bits(x[:, 0] + r[:, 2]))
    assert res.codes.tolist() == [7] * 5


def test_host_build_matches_qemu(tmp_path: Path) -> None:
    _need(QEMU)
    if shutil.which(os.environ.get("CC", "gcc")) is None:
        pytest.skip("no host C compiler")
    c_file = _controller(tmp_path, ARITH, "double")
    x = np.random.default_rng(1).normal(size=(20, 2))
    target = pil.pil(c_file, "tiny", x, tmp_path / "qemu")
    host = pil.pil(c_file, "tiny", x, tmp_path / "host", host=True)
    assert np.array_equal(_bits(target.u), _bits(host.u))
    assert np.array_equal(target.codes, host.codes)


def test_static_data_is_initialised(tmp_path: Path) -> None:
    _need(QEMU)
    c_file = _controller(tmp_path, STATICS, "double")
    res = pil.pil(c_file, "tiny", np.zeros((4, 2)), tmp_path / "run")
    assert res.codes.tolist() == [40 + 101 * k for k in range(4)]


def test_fault_exits_nonzero(tmp_path: Path) -> None:
    _need(QEMU)
    c_file = _controller(tmp_path, FAULTING, "float")
    data = pil.write_pil_data(tmp_path / "pil_data.h", np.zeros((1, 2), np.float32))
    elf = pil.build_pil(c_file, "tiny", data, tmp_path)
    proc = subprocess.run(pil.qemu_command(elf), capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=60)
    assert proc.returncode == 1
    assert "FAULT" in proc.stdout + proc.stderr
    with pytest.raises(toolchain.FirmwareError):
        pil.run_pil(elf, np.float32)


def test_instruction_count_of_known_code(tmp_path: Path) -> None:
    _need(QEMU)
    c_file = _controller(tmp_path, COUNTED, "float")
    n = np.array([1, 2, 5, 100, 1000], dtype=np.float32)
    x = np.stack([n, np.zeros_like(n)], axis=1)
    data = pil.write_pil_data(tmp_path / "pil_data.h", x)
    elf = pil.build_pil(c_file, "tiny", data, tmp_path)
    res = pil.run_pil(elf, np.float32)
    assert res.codes.tolist() == n.astype(int).tolist()
    assert np.array_equal(res.u, n)
    steps = pil.trace_steps(elf, tmp_path / "trace.log")
    assert [sum(s.values()) for s in steps] == (6 + 2 * n.astype(int)).tolist()
    assert set(steps[0]) == {"tiny_step"}
    assert pil.count_instructions(elf, tmp_path / "trace2.log") == (6 + 2 * n.astype(int)).tolist()
