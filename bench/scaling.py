#!/usr/bin/env python3
"""Generation cost and scaling: chains n = 2..12 with nonlinear phi_i.

phi_i = a_i sin(x_i) + b_i x_{i-1}^2 (x_0 := 0), g_i = 1. For each n: wall time of the
whole pipeline (parse -> derive -> lower -> render) and the emitted operation count
with and without CSE; for n <= 5 also the operation count of the expanded closed
forms (plain repeated differentiation), which grows exponentially.

    python bench/scaling.py [--max-n 12] [--json OUT] [--plot OUT.png]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import sympy as sp
from dataclasses import replace

from ftcgen.sim.reference import naive_generators
from ftcgen.symbolic.derive import derive
from ftcgen.codegen.lower_controller import lower
from ftcgen.pipeline import model_from_tree
from ftcgen.codegen.render import render

ROOT = Path(__file__).resolve().parent.parent


def chain_model(n: int) -> dict[str, object]:
    states = [f"x{i}" for i in range(1, n + 1)]
    dynamics = {}
    for i, s in enumerate(states):
        succ = states[i + 1] if i + 1 < n else "u"
        lower_sq = f" + b{i + 1}*{states[i - 1]}**2" if i > 0 else ""
        dynamics[s] = f"{succ} + a{i + 1}*sin({s}){lower_sq}"
    params = {f"a{i}": 0.1 + 0.01 * i for i in range(1, n + 1)} | {f"b{i}": 0.05 for i in range(2, n + 1)}
    return {
        "name": f"chain{n}", "parameters": params, "states": states, "input": "u", "dynamics": dynamics,
        "reference": "0.5*sin(2*t)",
        "controller": {"poles": [-1.0] * n, "tau": 0.0, "ell": 2.0},
    }


def measure(n: int, expanded_up_to: int) -> dict[str, float | int | None]:
    model = model_from_tree(chain_model(n))
    start = time.perf_counter()
    system = derive(model)
    unit = lower(system)
    render(unit)
    seconds = time.perf_counter() - start
    plain = lower(derive(replace(model, codegen=replace(model.codegen, cse=False))))
    expanded = None
    if n <= expanded_up_to:
        _, xs = naive_generators(model)
        expanded = int(sum(sp.count_ops(e) for e in xs))
    return {"n": n, "seconds": seconds, "ops_cse": unit.operation_count, "ops_no_cse": plain.operation_count,
            "ops_expanded": expanded}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--max-n", type=int, default=12)
    parser.add_argument("--expanded-up-to", type=int, default=5)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--plot", type=Path)
    args = parser.parse_args(argv)
    rows = []
    for n in range(2, args.max_n + 1):
        rows.append(measure(n, args.expanded_up_to))
        print(json.dumps(rows[-1]), flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    if args.plot:
        plot(rows, args.plot)
    return 0


def plot(rows: list[dict[str, float | int | None]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ns = [r["n"] for r in rows]
    ax1.loglog(ns, [r["ops_cse"] for r in rows], "o-", label="jets + CSE")
    ax1.loglog(ns, [r["ops_no_cse"] for r in rows], "s-", label="jets, no CSE")
    exp_rows = [r for r in rows if r["ops_expanded"] is not None]
    ax1.loglog([r["n"] for r in exp_rows], [r["ops_expanded"] for r in exp_rows], "^-", label="expanded closed form")
    ax1.set_xlabel("n (states)")
    ax1.set_ylabel("emitted operations")
    ax1.legend()
    ax1.grid(True, which="both", alpha=0.3)
    ax2.loglog(ns, [r["seconds"] for r in rows], "o-")
    ax2.set_xlabel("n (states)")
    ax2.set_ylabel("generation time (s)")
    ax2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
