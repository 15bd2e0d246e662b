"""The fast paths under value-changing flags: finite steps still equal the law.

``controller.spow: fast`` and ``controller.trig: recurrence`` lean on exact integer and
bit operations (the power's integer part of y, the phase's table row); no flag may fold
them. Each case builds the controller with one flag set and one host compiler (gcc,
clang), runs the closed loop against the NumPy plant and compares every finite u with
the NumPy law on the same state and x* (``conftest.assert_matches_reference``), at the
same tolerance as without the flags. The build is also warning-free under the strict
set plus the flags. The Cortex-M4F counterpart is tests/firmware/test_fast_math_m4f.py.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import EXAMPLES, ROOT, assert_matches_reference
from ftcgen.util.cflags import STRICT_FLAGS
from ftcgen.model import Model
from ftcgen.pipeline import HOST_BENCH, emit, load_model
from ftcgen.sim.cbuild import CompiledModule, build_module, load_module, write_sources
from ftcgen.sim.closedloop import run
from ftcgen.sim.reference import ReferenceLaw

# -fassociative-math acts only with -fno-signed-zeros and -fno-trapping-math (gcc ignores it
# otherwise), so it is given with them; the others are given alone.
FLAG_SETS = {"ffast-math": ["-O2", "-ffast-math"], "Ofast": ["-Ofast"],
             "fassociative-math": ["-O2", "-fassociative-math", "-fno-signed-zeros", "-fno-trapping-math"],
             "freciprocal-math": ["-O2", "-freciprocal-math"], "ffinite-math-only": ["-O3", "-ffinite-math-only"],
             "fno-signed-zeros": ["-O2", "-fno-signed-zeros"]}
COMPILERS = ["gcc", "clang"]
LEAN = ("controller.spow=fast", "controller.trig=recurrence")
RTOL = {"double": 1e-12, "float": 1e-4}  # as tests/sim/test_closed_loop.py
TICKS = 1500


def _compiler(cc: str) -> str:
    path = shutil.which(cc)
    if path is None:
        pytest.fail(f"{cc} not installed (.ci/run installs it)")
    return path


def _build(path: Path, overrides: tuple[str, ...], cc: str, flags: list[str], tmp: Path,
           monkeypatch: pytest.MonkeyPatch) -> tuple[Model, CompiledModule]:
    model = load_model(path, list(overrides))
    emission = emit(model, HOST_BENCH)
    unit, files = emission.unit, emission.controller_sources()
    assert emission.cdef is not None
    write_sources(files, tmp)
    source = tmp / f"{unit.name}.c"
    strict = subprocess.run([cc, *STRICT_FLAGS, *flags, "-c", str(source), "-o", str(tmp / "strict.o")],
                            capture_output=True, text=True)
    assert strict.returncode == 0 and strict.stderr == "", strict.stderr
    monkeypatch.setenv("CC", cc)  # cffi's build takes the compiler from CC
    tag = hashlib.sha256(f"{cc} {flags}".encode()).hexdigest()[:6]
    modname, so_path = build_module(f"_ftcfm{tag}_{unit.name}", emission.cdef,
                                    f'#include "{unit.header}"', files, [source.name], tmp, [*flags, "-std=c99"])
    # the compiler really was cc: clang stamps its version into the object's .comment section
    assert (b"clang version" in Path(so_path).read_bytes()) == ("clang" in Path(cc).name)
    module = load_module(modname, so_path)
    return model, CompiledModule(unit, module.ffi, module.lib)


def _check(path: Path, scalar: str, cc: str, flags: list[str], tmp: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    model, module = _build(path, (*LEAN, f"controller.scalar={scalar}"), _compiler(cc), flags, tmp, monkeypatch)
    assert any("fast_spow_prepared" in line for line in module.unit.power.law_body)
    assert "_sine_table[" in "\n".join((*module.unit.reference_function, *module.unit.xstar_body))
    law = ReferenceLaw(model)
    trace = run(model, module.new(), law, ticks=TICKS)
    assert np.all(trace.rc == 0) and np.all(np.isfinite(trace.u))
    assert np.ptp(trace.u) > 0.1 * np.max(np.abs(trace.u)) > 0  # the loop moved: u is not stuck
    assert_matches_reference(trace, model, law, RTOL[scalar])


@pytest.mark.parametrize("flags", FLAG_SETS, ids=list(FLAG_SETS))
@pytest.mark.parametrize("cc", COMPILERS)
@pytest.mark.parametrize("scalar", ["double", "float"])
def test_sea_lean_paths_equal_the_law_under_flags(scalar: str, cc: str, flags: str, tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    _check(EXAMPLES[0], scalar, cc, FLAG_SETS[flags], tmp_path, monkeypatch)


@pytest.mark.parametrize("flags", ["ffast-math", "Ofast"])
@pytest.mark.parametrize("cc", COMPILERS)
@pytest.mark.parametrize("scalar", ["double", "float"])
def test_chain6_lean_paths_equal_the_law_under_flags(scalar: str, cc: str, flags: str, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """Six states, nonlinear phi_i: more terms of the power per step."""
    _check(ROOT / "tests" / "models" / "chain6.yaml", scalar, cc, FLAG_SETS[flags], tmp_path, monkeypatch)
