#!/usr/bin/env python3
"""Closed-loop simulation speed (issue 5, item 5): the C batch against the Python loops, in one run.

Three ways to run the 4-second SEA closed loop of ``sea.yaml`` (1 kHz, full state, tanh
friction on the motor), each with the same generated C controller:

* ``c_batch``: ``ftcgen.sim.batch`` -- the generated true plant and batch runner in C
  (what ``ftcgen sweep`` runs), a tau x ell grid of runs in one process: runs/s per core.
  Timed at two substep counts: 10 RK4 substeps per tick, the condition of issue 5's goal
  (>= 300 runs/s per core, judged there: ``goals.runs_per_s_per_core``), and the count that
  the file's ``substeps: auto`` resolves (16 for sea.yaml), which the other rows use.
* ``numpy_bench``: ``ftcgen.sim.closedloop.run``, the NumPy RK4 plant the C batch is
  tested against (bit-identical traces, checked here too).
* ``solve_ivp_loop``: the baseline of the issue, written plainly: a Python loop over the
  4000 ticks, the controller called once per tick, ``scipy.integrate.solve_ivp`` (default
  RK45 and tolerances) over each 1 ms with u held, the SEA equations written by hand.
  Timed twice: with the file's friction (stiff, so RK45 takes many small steps) and
  without it (the issue's "about 0.9 s" baseline). The C batch is timed on both plants
  too, and the goal ratio is the smaller of the two same-plant ratios at the goal's 10 substeps
  (both plants are timed at 10 and at the file's count).

Wall times are noisy, so the ratios are what counts: all three are measured in the same
process, one after the other, and the C batch takes the median of ``--repeat`` passes
(the two substep counts alternate pass by pass, so a slow phase of the machine hits both).

    python bench/sweep_speed.py [--model sea.yaml] [--runs 400] [--repeat 3] [--json OUT]

``--model`` must be the SEA (the solve_ivp baseline writes its equations by hand).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from ftcgen.sim.batch import build_batch, default_rows, make_cases, sim_config, summarize
from ftcgen.sim.cbuild import Controller, compile_unit
from ftcgen.sim.closedloop import run
from ftcgen.model import Model
from ftcgen.pipeline import load_model
from ftcgen.sim.stiffness import resolved
from ftcgen.pipeline import HOST_BENCH, emit
from ftcgen.sim.simulate import trace_metrics

ROOT = Path(__file__).resolve().parent.parent


GOAL_RUNS_PER_S = 300.0
GOAL_SUBSTEPS = 10  # issue 5: ">= 300 four-second SEA runs per second per core (10 RK4 substeps per tick)"
GOAL_RATIO = 200.0


def c_batch(models: dict[str, Model], workdir: Path, runs: int, repeat: int) -> dict[str, dict[str, Any]]:
    """Runs/s of the C batch on one core over a tau x ell grid (sweep-like work), per model.

    The passes alternate between the models, so each model's median sees the same machine.
    """
    jobs = {}
    for key, model in models.items():
        batch = build_batch(model, workdir / key)
        g, p, seed = default_rows(model)
        side = max(1, round(math.sqrt(runs)))
        taus, ells = np.linspace(-0.15, 0.0, side), np.linspace(100.0, 300.0, math.ceil(runs / side))
        gains = np.array([[*g[: model.n], tau, ell, *g[model.n + 2:]] for tau in taus for ell in ells])[:runs]
        cases = make_cases(model, batch.spec, gains, np.tile(p, (len(gains), 1)),
                           np.full(len(gains), seed, dtype=np.uint64))
        own = make_cases(model, batch.spec, g[None], p[None], np.array([seed], dtype=np.uint64))
        jobs[key] = (model, batch, cases, own, sim_config(model))
    times: dict[str, list[float]] = {key: [] for key in jobs}
    for _ in range(repeat):
        for key, (_, batch, cases, _, config) in jobs.items():
            start = time.perf_counter()
            batch.run(config, cases)
            times[key].append(time.perf_counter() - start)
    out = {}
    for key, (model, batch, cases, own, config) in jobs.items():
        result = batch.run(config, own, record=True)
        seconds = statistics.median(times[key])
        out[key] = {"runs": len(cases), "substeps": model.simulation.substeps, "seconds": seconds, "times": times[key],
                    "runs_per_s": len(cases) / seconds, "ise": summarize(model, config, result.metrics[0])["ise"],
                    "trace": result.trace[0] if result.trace is not None else None}
    return out


def numpy_bench(model: Model, ctrl_factory: Any, runs: int) -> dict[str, Any]:
    times, trace = [], None
    for _ in range(runs):
        start = time.perf_counter()
        trace = run(model, ctrl_factory())
        times.append(time.perf_counter() - start)
    assert trace is not None
    seconds = statistics.median(times)
    return {"runs": runs, "seconds_per_run": seconds, "times": times, "runs_per_s": 1.0 / seconds,
            "ise": trace_metrics(model, trace)["ise"], "trace": trace}


def solve_ivp_loop(model: Model, ctrl: Controller, friction_nm: float = 0.005) -> dict[str, Any]:
    """The plain baseline: one solve_ivp per 1 ms tick, u held, for one 4 s SEA run."""
    from scipy.integrate import solve_ivp

    prm = {**model.parameters, **model.simulation.parameters}
    m_m, m_l, k, b_m, b_l = (prm[name] for name in ("m_m", "m_l", "k", "b_m", "b_l"))

    def sea(t: float, x: np.ndarray, u: float) -> list[float]:
        q_l, dq_l, q_m, dq_m = x
        friction = -friction_nm * math.tanh(dq_m / 0.1)  # sea.yaml's Coulomb friction on the motor
        return [dq_l, k / m_l * (q_m - q_l) - b_l / m_l * dq_l,
                dq_m, (u - k * (q_m - q_l) - b_m * dq_m + friction) / m_m]

    dt = 1.0 / model.controller.rate_hz
    ticks = int(round(model.simulation.duration * model.controller.rate_hz))
    x = np.zeros(4)
    y, r = np.zeros(ticks), np.zeros(ticks)
    start = time.perf_counter()
    for tick in range(ticks):
        y[tick], r[tick] = x[0], ctrl.reference()[0]
        _, u = ctrl.step(x)
        x = solve_ivp(sea, (tick * dt, (tick + 1) * dt), x, args=(u,)).y[:, -1]
    seconds = time.perf_counter() - start
    window = int(round(2 * math.pi / 5 * model.controller.rate_hz))  # the last period of 0.5 sin(5 t)
    e = r[-window:] - y[-window:]
    return {"runs": 1, "seconds_per_run": seconds, "runs_per_s": 1.0 / seconds, "ise": float(dt * e @ e)}


def _times(ratio: float) -> str:
    return f"{ratio:,.0f}x" if ratio >= 10 else f"{ratio:.2g}x"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=ROOT / "sea.yaml")
    ap.add_argument("--runs", type=int, default=400, help="C batch runs per pass")
    ap.add_argument("--repeat", type=int, default=3, help="C batch passes (median)")
    ap.add_argument("--numpy-runs", type=int, default=2)
    ap.add_argument("--json", type=Path, metavar="OUT")
    args = ap.parse_args(argv)
    # Full state (sensors=null): issue 5's loop; substeps resolved by the stiffness guard (16 for sea.yaml).
    model = resolved(load_model(args.model, ["sensors=null"]))
    # The goal's condition: the same loop at 10 RK4 substeps per tick.
    goal = resolved(load_model(args.model, ["sensors=null", f"simulation.substeps={GOAL_SUBSTEPS}"]))
    # The same comparison on the plant without friction: the 0.9 s baseline, and
    # the C batch on that same plant, so each ratio compares equal work.
    smooth = resolved(load_model(args.model, ["sensors=null", "simulation.disturbance=null",
                                              f"simulation.substeps={model.simulation.substeps}"]))
    smooth_goal = resolved(load_model(args.model, ["sensors=null", "simulation.disturbance=null",
                                                   f"simulation.substeps={GOAL_SUBSTEPS}"]))
    with tempfile.TemporaryDirectory(prefix="ftcgen-sweep-speed-") as tmp:
        module = compile_unit(emit(model, HOST_BENCH), Path(tmp) / "ctrl")
        ivp = {"friction": solve_ivp_loop(model, module.new()),
               "no_friction": solve_ivp_loop(model, module.new(), friction_nm=0.0)}
        c = c_batch({"friction": model, "no_friction": smooth, "friction_goal_substeps": goal,
                     "no_friction_goal_substeps": smooth_goal}, Path(tmp) / "batch", args.runs, args.repeat)
        npb = numpy_bench(model, module.new, args.numpy_runs)
        ref_goal = run(goal, module.new())
    n = model.n
    ref = npb.pop("trace")
    traces = {k: v.pop("trace") for k, v in c.items()}

    def same(trace: np.ndarray, reference: Any) -> bool:
        return bool(np.array_equal(trace[:, :n], reference.x) and np.array_equal(trace[:, 2 * n], reference.u))

    identical = {"auto_substeps": same(traces["friction"], ref), "goal_substeps": same(traces["friction_goal_substeps"], ref_goal)}
    ratios = {k: c[k]["runs_per_s"] / ivp[k]["runs_per_s"] for k in ivp}
    # The goal's condition (10 substeps) for both plants, as for the runs/s goal; the file's auto count beside it.
    ratios_goal = {k: c[f"{k}_goal_substeps"]["runs_per_s"] / ivp[k]["runs_per_s"] for k in ivp}
    ratio, ratio_auto = min(ratios_goal.values()), min(ratios.values())
    rate, rate_auto = c["friction_goal_substeps"]["runs_per_s"], c["friction"]["runs_per_s"]
    auto = model.simulation.substeps
    report = {
        "model": str(args.model), "duration_s": model.simulation.duration, "rate_hz": model.controller.rate_hz,
        "substeps": auto, "goal_substeps": GOAL_SUBSTEPS, "machine": platform.machine(),
        "c_batch": c, "numpy_bench": npb, "solve_ivp_loop": ivp,
        "ratio_c_vs_solve_ivp": ratios, "ratio_c_vs_solve_ivp_goal_substeps": ratios_goal, "ratio_c_vs_numpy_bench": rate_auto / npb["runs_per_s"],
        "c_identical_to_numpy_bench": all(identical.values()), "c_identical_by_substeps": identical,
        "goals": {"runs_per_s_per_core": {"goal": GOAL_RUNS_PER_S, "substeps": GOAL_SUBSTEPS, "value": rate,
                                          "met": rate >= GOAL_RUNS_PER_S,
                                          "auto_substeps": auto, "value_auto_substeps": rate_auto},
                  "ratio_vs_solve_ivp": {"goal": GOAL_RATIO, "substeps": GOAL_SUBSTEPS, "value": ratio,
                                         "met": ratio >= GOAL_RATIO, "auto_substeps": auto,
                                         "value_auto_substeps": ratio_auto}},
        "command": "python bench/sweep_speed.py" + (f" --json {args.json}" if args.json else ""),
    }
    rows = [
        ("C batch (`ftcgen.sim.batch`), 1 core", "friction", GOAL_SUBSTEPS, c["friction_goal_substeps"], "friction"),
        ("C batch (`ftcgen.sim.batch`), 1 core", "friction", auto, c["friction"], "friction"),
        ("C batch (`ftcgen.sim.batch`), 1 core", "no friction", GOAL_SUBSTEPS, c["no_friction_goal_substeps"], "no_friction"),
        ("C batch (`ftcgen.sim.batch`), 1 core", "no friction", auto, c["no_friction"], "no_friction"),
        ("NumPy bench (`closedloop.run`)", "friction", auto, npb, "friction"),
        ("Python loop, `solve_ivp` per 1 ms tick", "friction", "RK45", ivp["friction"], "friction"),
        ("Python loop, `solve_ivp` per 1 ms tick", "no friction", "RK45", ivp["no_friction"], "no_friction"),
    ]
    print(f"{model.simulation.duration:g} s {model.name} closed loop at {model.controller.rate_hz} Hz, the generated C "
          f"controller in every row; RK4 substeps per tick: {GOAL_SUBSTEPS} (issue 5's goal condition) and "
          f"{auto} (the file's substeps: auto)\n")
    print("| path | plant | substeps | runs timed | s per run | runs/s | vs solve_ivp loop, same plant | ISE |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for label, plant, sub, d, key in rows:
        per_run = d.get("seconds_per_run", d.get("seconds", 0.0) / d["runs"])
        print(f"| {label} | {plant} | {sub} | {d['runs']} | {per_run:.3g} | {d['runs_per_s']:,.1f} | "
              f"{_times(d['runs_per_s'] / ivp[key]['runs_per_s'])} | {d['ise']:.3g} |")
    print(f"\nC batch: {rate:,.0f} runs/s per core at {GOAL_SUBSTEPS} substeps (goal >= {GOAL_RUNS_PER_S:.0f} at "
          f"{GOAL_SUBSTEPS}: {'met' if rate >= GOAL_RUNS_PER_S else 'missed'}), {rate_auto:,.0f} at the file's {auto}; "
          f"vs solve_ivp loop at {GOAL_SUBSTEPS} substeps: {ratios_goal['friction']:,.0f}x with friction, "
          f"{ratios_goal['no_friction']:,.0f}x without (goal >= {GOAL_RATIO:.0f}x at {GOAL_SUBSTEPS}: "
          f"{'met' if ratio >= GOAL_RATIO else 'missed'}), {ratios['friction']:,.0f}x / {ratios['no_friction']:,.0f}x "
          f"at {auto}; "
          f"C traces bit-identical to the NumPy bench: {identical['goal_substeps']} at {GOAL_SUBSTEPS} substeps, "
          f"{identical['auto_substeps']} at {auto}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
