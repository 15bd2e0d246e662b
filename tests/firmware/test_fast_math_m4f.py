"""Finite-math proof on the target: the controller cross-compiled with -ffast-math for
Cortex-M4F and run on QEMU (firmware/pil_main.c) still gives EINPUT and the finite safe
value for NaN and +-Inf in x and in r (the host variant is tests/codegen/test_fast_math.py).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fwutil import QEMU, ROOT, need, sources
from ftcgen.firmware import pil, toolchain

SEA = ROOT / "sea.yaml"
OK, EINPUT = 0, 2


@pytest.fixture(scope="module")
def gen(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("gen")


def _rows(n: int, dtype: type) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """States and references with one non-finite entry per row between finite rows; expected codes."""
    x, r, codes = [], [], []
    for bad in (np.nan, np.inf, -np.inf):
        for i in range(2 * n + 1):
            xi, ri = np.full(n, 0.01), np.zeros(n + 1)
            if i < n:
                xi[i] = bad  # x_0 .. x_(n-1)
            else:
                ri[i - n] = bad  # r_0 .. r_n
            x.append(xi)
            r.append(ri)
            codes.append(EINPUT)
            x.append(np.full(n, 0.01))
            r.append(np.zeros(n + 1))
            codes.append(OK)
    return np.array(x, dtype=dtype), np.array(r, dtype=dtype), np.array(codes)


@pytest.mark.parametrize("flag", ["-ffast-math", "-ffinite-math-only"])
@pytest.mark.parametrize("scalar", ["float", "double"])
def test_non_finite_inputs_under_fast_math_on_cortex_m4f(scalar: str, flag: str, gen: Path, tmp_path: Path) -> None:
    need(QEMU, newlib=True)
    model, unit, c_file = sources(SEA, scalar, (), gen)
    dtype = np.float32 if scalar == "float" else np.float64
    x, r, codes = _rows(model.n, dtype)
    obj = toolchain.compile_object(c_file, tmp_path / "obj", extra_flags=[flag])
    data = pil.write_pil_data(tmp_path / "pil_data.h", x, r)
    res = pil.run_pil(pil.link_pil([obj], unit.name, data, c_file.parent, tmp_path), dtype)
    assert res.codes.tolist() == codes.tolist()
    assert np.all(np.isfinite(res.u))
    assert np.all(res.u[codes == EINPUT] == 0.0)  # u_safe 0 clamped into [-1, 1]
