#!/usr/bin/env python3
"""controller.disturbance compared: none / integral / observer on sea.yaml's encoder loop (docs/disturbance.md).

Every run is the generated C (cffi, ``_step_meas`` on the two encoders as sea.yaml's firmware
runs it) in closed loop with the NumPy RK4 plant of the file (its 5 mN m friction included).
Scenarios: the file as it is; a 0.2 N m load stepped on at t = 1.5 s; the reference ramp
0.5 t under the 0.2 N m load; the 0.2 N m load with the true plant's m_m, k, b_m 10 % high and
m_l, b_l 10 % low (the acceptance case of tests/sim/test_disturbance.py). Columns: ISE over
the run, tail max |y - y_r| (last second), u chatter (std of u_k - u_(k-1) over the last
second) and the ticks whose estimate anti-windup held.

With ``--cost`` also the worst-case Cortex-M4F instructions per step of each option (float and
double, ``spow: libm``, ``_step`` on the recorded states), traced on QEMU as bench/worst_case.py traces them.

    python bench/disturbance.py [--cost] [--markdown OUT.md]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))

from ftcgen.pipeline import HOST_BENCH, emit, load_model  # noqa: E402
from ftcgen.sim.cbuild import compile_unit  # noqa: E402
from ftcgen.sim.estimators import firmware_controller  # noqa: E402
from ftcgen.sim.plant import Sensors, rk4_hold, true_rhs  # noqa: E402
from ftcgen.sim.stiffness import resolved  # noqa: E402

SEA = ROOT.parent / "sea.yaml"
OPTIONS = ("none", "integral", "observer")
LOAD_NM = 0.2
MISMATCH = "simulation.parameters={m_m: 2.42e-6, k: 0.154, b_m: 1.1e-3, m_l: 3.6e-6, b_l: 0.9e-3}"
SCENARIOS: dict[str, tuple[str, tuple[str, ...], float]] = {  # key -> (label, overrides, load step time, s)
    "nominal": ("sea.yaml as it is (no load)", (), float("inf")),
    "load step": ("0.2 N m stepped on at 1.5 s", (), 1.5),
    "ramp": ("reference 0.5 t, 0.2 N m load", ("reference=0.5*t",), 0.0),
    "mismatch": ("0.2 N m load, plant 10 % off", (MISMATCH,), 0.0),
}


def closed_loop(model: Any, module: Any, load_at: float) -> dict[str, float]:
    """One run: the C on its encoders, the file's true plant plus LOAD_NM from ``load_at`` s on."""
    model = resolved(model)
    sim, rate = model.simulation, model.controller.rate_hz
    rhs, sensors = true_rhs(model), Sensors(model)
    raw = module.new()
    ctrl = firmware_controller(model, raw)
    m_m = model.true_parameters["m_m"]
    x = np.zeros(model.n)
    ticks = int(round(sim.duration * rate))
    e, u, held = np.zeros(ticks), np.zeros(ticks), 0
    hold_bit = 1 << (model.n + 6)
    for k in range(ticks):
        load = -LOAD_NM / m_m if k / rate >= load_at else 0.0
        xstar = ctrl.reference()
        rc, u[k] = ctrl.step(sensors.measure(x))
        assert rc == 0, f"step returned {rc}"
        held += bool(raw.status() & hold_bit) if model.controller.disturbance.value != "none" else 0
        e[k] = x[0] - xstar[0]
        plant: Callable[[np.ndarray, float], np.ndarray] = (
            lambda s, v, load=load: rhs(s, v) + np.eye(model.n)[model.n - 1] * load)
        x = rk4_hold(plant, x, u[k], 1.0 / rate, sim.substeps)
    tail = slice(ticks - rate, ticks)
    return {"ise": float(np.sum(e ** 2) / rate), "tail": float(np.max(np.abs(e[tail]))),
            "chatter": float(np.std(np.diff(u[tail]))), "held": held}


def comparison(work: Path) -> dict[str, dict[str, dict[str, float]]]:
    out: dict[str, dict[str, dict[str, float]]] = {}
    for key, (_, sets, load_at) in SCENARIOS.items():
        out[key] = {}
        for option in OPTIONS:
            model = load_model(SEA, [*sets, f"controller.disturbance={option}"])
            module = compile_unit(emit(model, HOST_BENCH), work / f"{key.replace(' ', '_')}_{option}")
            out[key][option] = closed_loop(model, module, load_at)
    return out


def cost(work: Path) -> dict[str, dict[str, dict[str, int]]]:
    """Worst-case and median instructions per _step on Cortex-M4F, per scalar and option."""
    import worst_case  # bench/worst_case.py: the same trace

    out: dict[str, dict[str, dict[str, int]]] = {}
    for option in OPTIONS:
        worst_case.VARIANTS[option] = (option, (f"controller.disturbance={option}",))
        for scalar in ("float", "double"):
            r = worst_case.measure(SEA, scalar, option, work / f"cost_{scalar}_{option}")
            out.setdefault(scalar, {})[option] = {"median": r["median"], "worst": r["worst"], "flash": r["flash"]}
    return out


def markdown(res: dict[str, Any], costs: dict[str, Any] | None, cmd: str) -> str:
    lines = [f"Reproduce: `{cmd}`.", "",
             "| scenario | option | ISE, rad^2 s | tail max abs(e), mrad | u chatter, N m | ticks held |",
             "|---|---|---:|---:|---:|---:|"]
    for key, (label, _, _) in SCENARIOS.items():
        for option in OPTIONS:
            r = res[key][option]
            lines.append(f"| {label} | {option} | {r['ise']:.3g} | {1e3 * r['tail']:.3f} | {r['chatter']:.3g} | "
                         f"{r['held']} |")
    if costs:
        lines += ["", "Cortex-M4F instructions per `_step` (sea.yaml, `spow: libm`, QEMU trace as "
                      "bench/worst_case.py):", "",
                  "| scalar | option | median | worst | flash, B |", "|---|---|---:|---:|---:|"]
        for scalar, rows in costs.items():
            for option, r in rows.items():
                lines.append(f"| {scalar} | {option} | {r['median']} | {r['worst']} | {r['flash']} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cost", action="store_true", help="also the Cortex-M4F instructions per step (QEMU)")
    parser.add_argument("--markdown", type=Path, help="write the tables to this file")
    args = parser.parse_args()
    cmd = "python bench/disturbance.py" + (" --cost" if args.cost else "")
    with tempfile.TemporaryDirectory() as tmp:
        res = comparison(Path(tmp))
        costs = cost(Path(tmp)) if args.cost else None
    text = markdown(res, costs, cmd)
    sys.stdout.write(text)
    if args.markdown:
        args.markdown.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
