"""The step-cost baselines of bench/step_cost.py compute the generated controller's law.

No timing here (benchmarks are never timed assertions): each baseline (hand-written
bench/hand_sea.c, plain SymPy ccode, CasADi when installed) is built natively with the
harness the bench uses and replayed on a recorded closed loop; its u must match the
generated controller's to rounding.
"""

from __future__ import annotations

import importlib.util
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import ROOT

from ftcgen.firmware import pil
from ftcgen.firmware.report import record_loop

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


def _load_step_cost() -> Any:
    spec = importlib.util.spec_from_file_location("bench_step_cost", ROOT / "bench" / "step_cost.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


sc = _load_step_cost()
BASELINES = ["hand", "sympy_plain", "hand_finite_params"]  # casadi: bench-only extra, checked by make bench
TICKS = 300


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Any, Any, np.ndarray, np.ndarray, Path]]:
    """scalar -> (generated variant, model, states, generated u, work dir)."""
    out = {}
    for scalar in ("double", "float"):
        work = tmp_path_factory.mktemp(f"stepcost_{scalar}")
        gen, generated = sc.prepare_generated(ROOT / "sea.yaml", scalar, work)
        model = generated.model
        rec = record_loop(generated, work / "record", ticks=TICKS)
        u = _replay(gen, rec.x, work / "gen_run")
        assert np.array_equal(u, rec.u), "the native harness disagrees with the cffi bench"
        out[scalar] = (gen, model, rec.x, u, work)
    return out


def _replay(variant: Any, x: np.ndarray, d: Path) -> np.ndarray:
    d.mkdir(parents=True, exist_ok=True)
    exe = sc.build_x86(variant, pil.write_pil_data(d / "pil_data.h", x), d)
    return pil.run_host(exe, x.dtype).u


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("key", BASELINES)
def test_baseline_is_the_generated_law(recordings: dict[str, Any], key: str, scalar: str) -> None:
    _, model, x, u_gen, work = recordings[scalar]
    variant = sc.PREPARE[key](model, scalar, work / key)
    u = _replay(variant, x, work / key / "run")
    # float: the hand-written t = tick * 0.001f and its float constants differ from the
    # generated exact phase by a few float ulps of the reference; double agrees to ~1e-15.
    tol = 2e-5 if scalar == "float" else 1e-12
    peak = float(np.max(np.abs(u_gen)))
    assert peak > 1e-3  # the replayed loop really drives the actuator
    worst = float(np.max(np.abs(u.astype(np.float64) - u_gen.astype(np.float64))))
    assert worst <= tol * max(peak, 1.0), f"{key} {scalar}: max |du| = {worst:.3g}"


def test_callgrind_parser_reads_compressed_names() -> None:
    text = "\n".join([
        "events: Ir", "ob=(1) /x/prog", "fl=(1) a.c", "fn=(1) step", "10 5",
        "cob=(2) /lib/libm.so.6", "cfi=(2) p.c", "cfn=(2) pow", "calls=1 0", "12 100",
        "11 3", "ob=(2)", "fl=(2)", "fn=(2)", "0 100", "totals: 108",
    ])
    assert sc.parse_callgrind(text) == {"prog:step": 8, "libm.so.6:pow": 100}


def test_c_number_round_trips() -> None:
    for v in (0.6 / 0.7, 1e-6, 35000.0, -1.0, 6.285714285714286e-11):
        assert float(sc.c_number(v, False)) == v
        assert np.float32(sc.c_number(v, True).rstrip("f")) == np.float32(v)
