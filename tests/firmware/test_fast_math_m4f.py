"""Finite-math proof on the target: the controller cross-compiled with -ffast-math for
Cortex-M4F and run on QEMU (firmware/pil_main.c) still gives EINPUT and the finite safe
value for NaN and +-Inf in x and in r (the host variant is tests/codegen/test_fast_math.py),
and with spow: fast and trig: recurrence under each value-changing flag set, the finite u
of every step equals the NumPy law.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import within
from fwutil import FAST, QEMU, RECURRENCE, ROOT, need, sources
from ftcgen.firmware import pil, toolchain
from ftcgen.sim.reference import Gains, ReferenceLaw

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


# The host counterpart is tests/codegen/test_fast_math_steps.py (gcc and clang, the same sets).
FLAG_SETS = {"ffast-math": ["-ffast-math"], "Ofast": ["-Ofast"],
             "fassociative-math": ["-fassociative-math", "-fno-signed-zeros", "-fno-trapping-math"],
             "freciprocal-math": ["-freciprocal-math"], "ffinite-math-only": ["-O3", "-ffinite-math-only"],
             "fno-signed-zeros": ["-fno-signed-zeros"]}
RTOL = {"float": 1e-4, "double": 1e-12}  # as the host closed-loop tests


def _near_reference(model, law: ReferenceLaw, ticks: int, scalar: str) -> tuple[np.ndarray, np.ndarray]:
    """States x*(k) + offsets of 1e-3..1e-1 (float: far above its x*'s rounding) or 1e-6..1e-1,
    and the NumPy law's (u, term scale) on them."""
    dtype = np.float32 if scalar == "float" else np.float64
    rng = np.random.default_rng(20)
    low = -3.0 if scalar == "float" else -6.0
    gains = Gains.of(model)
    x, ref = [], []
    for k in range(ticks):
        xs = law.generators(law.reference_jet(k, exact_time=True))
        offset = rng.choice([-1.0, 1.0], model.n) * 10.0 ** rng.uniform(low, -1.0, model.n)
        row = (xs[:model.n] + offset).astype(dtype)
        x.append(row)
        ref.append(law.control(row, xs, gains))
    return np.array(x), np.array(ref).T


@pytest.mark.parametrize("flags", FLAG_SETS, ids=list(FLAG_SETS))
@pytest.mark.parametrize("scalar", ["float", "double"])
def test_lean_paths_equal_the_law_under_flags_on_cortex_m4f(scalar: str, flags: str, gen: Path,
                                                            tmp_path: Path) -> None:
    """spow: fast and trig: recurrence on the target: every finite u of _step (its own reference
    at tick k) equals the NumPy law on the same x and x*(k)."""
    need(QEMU, newlib=True)
    model, unit, c_file = sources(SEA, scalar, (FAST, RECURRENCE), gen)
    law = ReferenceLaw(model)
    x, (u_ref, scale) = _near_reference(model, law, 300, scalar)
    obj = toolchain.compile_object(c_file, tmp_path / "obj", extra_flags=FLAG_SETS[flags])
    data = pil.write_pil_data(tmp_path / "pil_data.h", x)
    res = pil.run_pil(pil.link_pil([obj], unit.name, data, c_file.parent, tmp_path), x.dtype)
    assert res.codes.tolist() == [OK] * len(x) and np.all(np.isfinite(res.u))
    assert np.mean(np.abs(u_ref) < 0.99) > 0.9  # nearly all inside the limits: the law, not the clamp
    ok, worst = within(res.u, u_ref, RTOL[scalar], scale)
    assert ok, f"u differs from the NumPy law by {worst:.3g} (relative)"
