#!/usr/bin/env python3
"""The implicit law's convergence table (docs/implicit.md): Newton steps against the solve's error, in the C.

For each model (set-point reference, no u_limits), scalar type (float, double) and power (``spow: libm``,
``fast``), the controller is generated with 1..8 Newton steps and compiled; ``_step_ref`` is fed

* a grid of states: every law coordinate z_i = c_i (x_i - x*_i) / ell^(i-1) log-uniform in
  [1e-9, 1] with a random sign (seeded), 300 states;
* the states of a closed loop with the implicit law (the shipped step count) from the file's x0.

The error of a step count is max |v - v*| / max(|v*|, sum_i |k_i sig(z+_i(v*))^p_i|) over the states
(relative to the law's own scale: v is a sum of terms that cancel near the origin), v = (u - u*) / gain
from the C and v* the NumPy twin (``ftcgen.sim.implicit_law``) with 40 steps in float64 on the same x
(after rounding to the C's type) and x*, where it has converged.

    python bench/implicit_convergence.py [--markdown OUT.md]      # about 15 min on 2 busy cores
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

import numpy as np

from ftcgen.model import Model
from ftcgen.pipeline import HOST_BENCH, emit, load_model
from ftcgen.sim.cbuild import compile_unit
from ftcgen.sim.closedloop import run
from ftcgen.sim.implicit_law import implicit_v, prediction, spow
from ftcgen.sim.reference import Gains, ReferenceLaw
from ftcgen.symbolic.weights import implicit_steps

ROOT = Path(__file__).resolve().parent.parent
MODELS = {  # label -> (file, overrides)
    "sea_paper.yaml, tau = -0.15 (physical)": ("examples/sea_paper.yaml", ["controller.tau=-0.15"]),
    "sea.yaml (chain, ell = 200)": ("sea.yaml", ["reference=0.5", "sensors=null"]),
    "double_integrator.yaml": ("examples/double_integrator.yaml", []),
}
STEPS = (1, 2, 3, 4, 6, 8)
GRID = 300


def _model(path: str, sets: list[str], scalar: str, spow: str, steps: int | None = None) -> Model:
    model = load_model(ROOT / path, [*sets, "controller.u_limits=null", "controller.discretisation=implicit",
                                     f"controller.scalar={scalar}", f"controller.spow={spow}"])
    if steps is None:
        return model
    return dataclasses.replace(model, controller=dataclasses.replace(model.controller, implicit_iterations=steps))


def _grid_states(model: Model, xs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """x = x* + e with z = c (e) / ell^(i-1) log-uniform in [1e-9, 1], random signs."""
    law = ReferenceLaw(model)
    n, ell = model.n, model.controller.ell
    z = 10.0 ** rng.uniform(-9, 0, (GRID, n)) * rng.choice([-1.0, 1.0], (GRID, n))
    return xs[:n] + z * ell ** np.arange(n) / law.weights


def _states(path: str, sets: list[str], scalar: str, spow: str, work: Path) -> tuple[np.ndarray, np.ndarray]:
    """(x rows, x*) : the grid and a closed loop's states, rounded to the scalar type."""
    model = _model(path, sets, scalar, spow)
    ctrl = compile_unit(emit(model, HOST_BENCH), work / "loop").new()
    xs = ctrl.reference()
    trace = run(model, ctrl, None, ticks=2000)
    rows = np.vstack([_grid_states(model, xs, np.random.default_rng(26)), trace.measured])
    dtype = np.float32 if scalar == "float" else np.float64
    return rows.astype(dtype).astype(np.float64), xs


def _errors(path: str, sets: list[str], scalar: str, spow: str, rows: np.ndarray, xs: np.ndarray,
            work: Path) -> list[tuple[float, float]]:
    """Worst relative error of v per step count: over the grid (the first GRID rows), over the loop's states."""
    base = _model(path, sets, scalar, spow)
    gains, law = Gains.of(base), ReferenceLaw(base)
    n = base.n
    i = np.arange(n)
    p = (1 + n * gains.tau) / (1 + i * gains.tau)
    h = gains.ell * implicit_steps(base)
    k = np.asarray(gains.K, dtype=np.float64)
    gain = gains.ell ** n / law.G
    zs = [law.weights * (x - xs[:n]) / gains.ell ** i for x in rows]
    exact = np.array([implicit_v(z, h, k, p, 40) for z in zs])
    scale = np.array([max(abs(v), _terms(z, h, k, p, v)) for z, v in zip(zs, exact)])
    r = np.zeros(n + 1)
    r[0] = float(xs[0])
    out = []
    for steps in STEPS:
        ctrl = compile_unit(emit(_model(path, sets, scalar, spow, steps), HOST_BENCH), work / f"{steps}").new()
        v = np.array([(ctrl.step_ref(x, r)[1] - xs[n]) / gain for x in rows])
        rel = np.where(scale > 0, np.abs(v - exact) / np.where(scale > 0, scale, 1.0), 0.0)
        out.append((float(rel[:GRID].max()), float(rel[GRID:].max())))
    return out


def _terms(z: np.ndarray, h: np.ndarray, k: np.ndarray, p: np.ndarray, v: float) -> float:
    """sum |k_i sig(z+_i)^p_i| at v: the magnitude v is the (cancelling) sum of."""
    a, s = prediction(z, h)
    return float(sum(abs(k[i] * spow(a[i] + s[i] * v, p[i])) for i in range(len(a))))


def table() -> list[str]:
    head = ["model", "scalar, spow", *(f"{m} step{'s' if m > 1 else ''}: grid / loop" for m in STEPS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, (path, sets) in MODELS.items():
        for scalar in ("float", "double"):
            for spow in ("libm", "fast"):
                with tempfile.TemporaryDirectory() as tmp:
                    rows, xs = _states(path, sets, scalar, spow, Path(tmp))
                    errs = _errors(path, sets, scalar, spow, rows, xs, Path(tmp))
                lines.append(f"| {label} | {scalar}, {spow} | " + " | ".join(f"{g:.1e} / {c:.1e}" for g, c in errs) + " |")
                print(lines[-1], file=sys.stderr, flush=True)
    return lines


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", type=Path)
    args = ap.parse_args()
    text = "\n".join(table()) + "\n"
    if args.markdown:
        args.markdown.write_text(text, encoding="utf-8")
    print(text, end="")
