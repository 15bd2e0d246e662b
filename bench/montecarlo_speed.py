#!/usr/bin/env python3
"""Monte Carlo speed on Dask: runs per second per worker against the in-process batch runner, 2 workers against 1.

The 4-second SEA closed loop of ``sea.yaml`` (1 kHz, tanh friction, the RK4 substeps ``auto`` resolves for the stiffest sampled plant: 16),
every true-plant parameter drawn from ``rel(0.2)`` (so every run has its own plant: the
C plant's generic variant, as ``ftcgen montecarlo`` runs it by default). The same
samples three ways, in ``--rounds`` slices that each run all three ways (the order rotated
from round to round, so that a change in the machine's load hits all three alike):

* ``in_process``: ``make_cases`` + ``Batch.run`` on all samples in this process (one core);
* ``dask_1``: ``ftcgen.sim.montecarlo_run.run_distributed`` on a ``LocalCluster`` of 1 worker;
* ``dask_2``: the same on a ``LocalCluster`` of 2 workers.

Each Dask figure is the run phase (first task submitted to last result), after the
cluster has started and every worker has compiled the module (reported separately as
start-up). The metrics of the three must be bit-identical (checked). Wall times on a
shared 2-core machine are noisy: the ratios, measured side by side, are what counts,
and the load average before and after is printed with them.

    python bench/montecarlo_speed.py [--samples 20000] [--rounds 5] [--json OUT] [--markdown BENCHMARKS.md]

``--markdown FILE`` replaces (or appends) this benchmark's section of FILE; ``make bench``
runs it after ``bench/run_all.py`` has written the rest.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from ftcgen.codegen.lower_plant import SIM_METRICS
from ftcgen.sim.batch import build_batch, make_cases
from ftcgen.sim.montecarlo_run import run_distributed, warm
from ftcgen.pipeline import read_file
from ftcgen.sim.montecarlo_spec import plan
from ftcgen.sim.parallel import scratch_directory
from mdsection import put_section

ROOT = Path(__file__).resolve().parent.parent
GOAL_PER_WORKER = 0.9
GOAL_SPEEDUP = 1.7
BEGIN, END = "<!-- montecarlo_speed: begin -->", "<!-- montecarlo_speed: end -->"
VARY = ["simulation.parameters.*=rel(0.2)"]


def _cpu_seconds() -> float:
    """User + system CPU time of this (worker) process."""
    t = os.times()
    return t.user + t.system


class _Path:
    """One way of running: accumulates wall time, CPU time and the metrics of its slices."""

    def __init__(self, name: str, workers: int, runs: int) -> None:
        self.name, self.workers = name, workers
        self.seconds = self.cpu = self.startup = 0.0
        self.rounds: list[float] = []  # runs/s of each round
        self.metrics = np.full((runs, len(SIM_METRICS)), np.nan)

    def add(self, a: int, b: int, seconds: float, cpu: float, metrics: np.ndarray) -> None:
        self.seconds += seconds
        self.cpu += cpu
        self.rounds.append((b - a) / seconds)
        self.metrics[a:b] = metrics

    def report(self) -> dict[str, Any]:
        runs = len(self.metrics)
        return {"workers": self.workers, "runs": runs, "seconds": self.seconds, "runs_per_s": runs / self.seconds,
                "cpu_s": self.cpu, "runs_per_cpu_s": runs / self.cpu, "startup_s": self.startup,
                "rounds_runs_per_s": self.rounds}


def measure(samples: int, model: Path, rounds: int) -> dict[str, Any]:
    """``rounds`` slices of the samples; each slice runs in-process, on 1 worker and on 2 workers, the
    order rotated from round to round, so that a change of the machine's load hits all three alike."""
    import dask
    from distributed import Client, LocalCluster

    p = plan(read_file(model), VARY, samples, 0)
    load0 = os.getloadavg()
    paths = {"in_process": _Path("in_process", 1, p.runs), "dask_1": _Path("dask_1", 1, p.runs),
             "dask_2": _Path("dask_2", 2, p.runs)}
    with contextlib.ExitStack() as stack:
        tmp = stack.enter_context(tempfile.TemporaryDirectory(prefix="ftcgen-mc-speed-"))
        scratch = str(stack.enter_context(scratch_directory()))  # no dask-scratch-space/ left behind
        stack.enter_context(dask.config.set({"temporary-directory": scratch}))
        batch = build_batch(p.model, Path(tmp))
        clients = {}
        for key, workers in (("dask_1", 1), ("dask_2", 2)):
            t0 = time.perf_counter()
            cluster = stack.enter_context(LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                       dashboard_address=":0", silence_logs=logging.ERROR,
                                                       local_directory=scratch))
            clients[key] = stack.enter_context(Client(cluster))
            clients[key].run(warm, batch.source)  # every worker compiles before any clock starts
            paths[key].startup = time.perf_counter() - t0
        edges = np.linspace(0, p.runs, rounds + 1).astype(int)
        order = list(paths)
        for r, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
            for key in order[r % 3:] + order[: r % 3]:
                if key == "in_process":
                    t0, c0 = time.perf_counter(), time.process_time()
                    metrics = batch.run(p.config, make_cases(p.model, batch.spec, *p.rows(a, b), exact_all=False)).metrics
                    paths[key].add(a, b, time.perf_counter() - t0, time.process_time() - c0, metrics)
                    continue
                client = clients[key]
                c0 = sum(client.run(_cpu_seconds).values())
                out = run_distributed(batch.source, p.config, p.model, int(b - a),
                                      lambda x, y, a=a: p.rows(a + x, a + y), client=client, progress=False)
                paths[key].add(a, b, out.seconds, sum(client.run(_cpu_seconds).values()) - c0, out.metrics)
    ref = paths["in_process"].metrics
    identical = all(np.array_equal(paths[k].metrics, ref, equal_nan=True) for k in ("dask_1", "dask_2"))
    local, one, two = (paths[k].report() for k in ("in_process", "dask_1", "dask_2"))
    per_worker = one["runs_per_s"] / local["runs_per_s"]
    per_cpu = one["runs_per_cpu_s"] / local["runs_per_cpu_s"]
    speedup = two["runs_per_s"] / one["runs_per_s"]
    return {
        "model": str(model.relative_to(ROOT) if model.is_relative_to(ROOT) else model), "samples": samples,
        "rounds": rounds, "vary": VARY, "duration_s": p.model.simulation.duration, "machine": platform.machine(),
        "cpus": os.cpu_count(), "load_before": list(load0), "load_after": list(os.getloadavg()),
        "in_process": local, "dask_1": one, "dask_2": two, "identical": identical,
        "per_worker_ratio": per_worker, "per_cpu_second_ratio": per_cpu, "speedup_2_vs_1": speedup,
        "goals": {"per_worker_ratio": {"goal": GOAL_PER_WORKER, "value": per_worker, "met": per_worker >= GOAL_PER_WORKER},
                  "speedup_2_vs_1": {"goal": GOAL_SPEEDUP, "value": speedup, "met": speedup >= GOAL_SPEEDUP}},
        "command": f"python bench/montecarlo_speed.py --samples {samples} --rounds {rounds}",
    }


def markdown(r: dict[str, Any]) -> str:
    g = r["goals"]

    def status(k: str) -> str:
        return "**met**" if g[k]["met"] else "**missed**"

    rows = [("in-process batch runner (`make_cases` + `Batch.run`), 1 core", r["in_process"], "")]
    rows += [(f"`run_distributed`, dask LocalCluster of {d['workers']} worker(s)", d, f"{d['startup_s']:.1f}")
             for d in (r["dask_1"], r["dask_2"])]
    lines = [BEGIN, "## Monte Carlo on Dask (`ftcgen montecarlo`)", "",
             f"{r['samples']:,} samples of the {r['duration_s']:g} s SEA closed loop of `{r['model']}`, "
             f"`--vary '{r['vary'][0]}'` (every run its own true plant), the same samples three ways, in "
             f"{r['rounds']} slices each run all three ways in rotated order (so that the machine's changing "
             f"load hits all three alike); the Dask rows time the run phase after the cluster started and "
             f"every worker compiled the module (start-up column). Machine: {r['machine']}, {r['cpus']} CPUs, load average "
             f"{r['load_before'][0]:.2f} before and {r['load_after'][0]:.2f} after (other work on the machine "
             f"shares the cores). Metrics bit-identical across the three: **{'yes' if r['identical'] else 'NO'}**.",
             "", "| path | runs | wall s | runs/s (wall) | CPU s | runs per CPU s | start-up s |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {label} | {d['runs']:,} | {d['seconds']:.1f} | {d['runs_per_s']:,.0f} | {d['cpu_s']:.1f} | "
              f"{d['runs_per_cpu_s']:,.0f} | {s} |" for label, d, s in rows]
    lines += ["", "| goal | target | measured | status |", "|---|---:|---:|---|",
              f"| runs/s per worker vs the in-process runner (1 worker / in-process) | >= {GOAL_PER_WORKER} | "
              f"{r['per_worker_ratio']:.3f} | {status('per_worker_ratio')} |",
              f"| the same per CPU second (the workers' user + system time; insensitive to other load) | "
              f">= {GOAL_PER_WORKER} | {r['per_cpu_second_ratio']:.3f} | "
              f"{'**met**' if r['per_cpu_second_ratio'] >= GOAL_PER_WORKER else '**missed**'} |",
              f"| 2 workers vs 1 | >= {GOAL_SPEEDUP}x | {r['speedup_2_vs_1']:.2f}x | {status('speedup_2_vs_1')} |",
              "", f"Reproduce: `{r['command']}`.", END, ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=ROOT / "sea.yaml")
    ap.add_argument("--samples", type=int, default=20_000)
    ap.add_argument("--rounds", type=int, default=5, help="slices, each run all three ways (rotated order)")
    ap.add_argument("--json", type=Path, metavar="OUT")
    ap.add_argument("--markdown", type=Path, metavar="FILE", help="write this benchmark's section into FILE")
    args = ap.parse_args(argv)
    r = measure(args.samples, args.model.resolve(), args.rounds)
    if args.json:
        args.json.write_text(json.dumps(r, indent=1))
    text = markdown(r)
    if args.markdown:
        put_section(args.markdown, text, BEGIN, END)
    print(text)
    return 0 if r["identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
