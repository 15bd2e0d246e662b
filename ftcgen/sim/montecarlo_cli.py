"""The ``ftcgen montecarlo`` options (argparse only: imported by ``ftcgen --help`` without NumPy)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

DESCRIPTION = """\
Closed-loop runs in C with values drawn per sample: sample i of --seed S draws from
numpy.random.default_rng([S, i]) (its noise seed first, then each --vary in order), so the
results are the same for any number of workers, any chunking, local or remote scheduler.

DIST: normal(mu, sd) | uniform(lo, hi) | loguniform(lo, hi) | rel(p) (uniform within +-p of
the file's value). KEY: controller.K[i], controller.tau, controller.ell, controller.u_limits[i],
simulation.parameters.<name>, or simulation.parameters.* (every true-plant parameter not varied
by name). Values are validated like the file before any run.

Not per run in the C plant today (rejected): simulation.input_bias and simulation.noise levels
(literals of the compiled plant; the noise seed does vary per sample), and a disturbance term:
write its coefficient as a parameter (parameters: {tau_c: 0.005}, disturbance:
-tau_c*tanh(dq_m/0.1)/m_m) and vary simulation.parameters.tau_c.

Rows whose true parameters differ from the file's run the C plant's generic variant (agrees
with `ftcgen simulate` to rounding); --exact-plant folds each sample as `simulate` does
(SymPy per sample, slower) so every noise-free row reproduces bit for bit.

Exit 0; 1 when a run fails (its verdict is not ok, docs/verdicts.md, or it is beyond a --fail-if
rule); 2 bad input;
128 + signal when interrupted (what finished is written, marked partial)."""


def add_montecarlo_parser(sub: Any) -> argparse.ArgumentParser:
    mc = sub.add_parser("montecarlo", help="many closed loops in C with sampled gains and plant (Dask distributed)",
                        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    mc.add_argument("file", type=Path)
    mc.add_argument("--samples", type=int, required=True, metavar="N", help="samples per design")
    mc.add_argument("--vary", action="append", default=[], required=True, metavar="KEY=DIST")
    mc.add_argument("--grid", action="append", default=[], metavar="KEY=VALUES",
                    help="designs, as for `ftcgen sweep`; every design runs the same N samples")
    mc.add_argument("--seed", type=int, default=0, metavar="S", help="Monte Carlo seed (default 0)")
    mc.add_argument("--scheduler", default="local", metavar="local|tcp://HOST:PORT",
                    help="local (default): a dask LocalCluster of --workers processes (a process pool without "
                         "dask); tcp://...: a running `dask scheduler` and its workers")
    mc.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: the usable CPU cores; never more than those "
                         "or the memory allows, said in one line when capped)")
    mc.add_argument("--chunk", type=int, metavar="RUNS", help="runs per task (default: about 1 s of C, "
                                                               ">= 4 tasks per worker)")
    mc.add_argument("--fail-if", action="append", default=[], metavar="'METRIC>X'",
                    help="a run beyond this counts as a failure (>, >=, <, <=; repeatable), e.g. 'ise>1e-4'")
    mc.add_argument("--exact-plant", action="store_true",
                    help="fold each sample's true plant as `simulate` does (bit-identical rows, slower)")
    mc.add_argument("--out", type=Path, metavar="FILE.csv|.parquet", help="one row per run")
    mc.add_argument("--json", type=Path, metavar="FILE", help="the summary as JSON")
    mc.add_argument("--plot", type=Path, metavar="FILE.png",
                    help="histograms; with a 2-D --grid also FILE_failures.png (failure fraction per design)")
    mc.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    return mc
