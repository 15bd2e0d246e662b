"""``ftcgen montecarlo FILE``: its options (built by ``ftcgen --help`` without NumPy), then the runs and their files."""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ftcgen.cli.common import EXIT_OK, add_set, require_compiler
from ftcgen.errors import CheckFailed, InputError

if TYPE_CHECKING:  # the parser is built without NumPy
    from ftcgen.sim.montecarlo_report import Result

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


def add_parser(sub: Any) -> None:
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
    add_set(mc)


def run(args: argparse.Namespace) -> int:
    """Outputs checked first, then the runs, then every file at once and the summary on stdout."""
    from ftcgen.sim.montecarlo_report import failure_line, montecarlo, summary, summary_text

    require_compiler("montecarlo")
    _check_outputs(args)
    start = time.perf_counter()
    from ftcgen.pipeline import read_file

    result = montecarlo(read_file(args.file), args.vary, args.samples, args.seed, args.set, args.grid, args.fail_if,
                        args.scheduler, args.workers, args.chunk, args.exact_plant)
    s = summary(result)
    s["seconds_total"] = time.perf_counter() - start
    written = _write_outputs(args, result, s)
    print(summary_text(s))
    for target in written:
        print(target)
    if result.outcome.partial:
        return 128 + (result.outcome.signum or 2)
    line = failure_line(result)
    if line is not None:  # exit 1, one line: the counts are in the summary above
        raise CheckFailed("montecarlo", line)
    return EXIT_OK


def _heatmap(args: argparse.Namespace) -> Path | None:
    """The failure-fraction heatmap beside ``--plot`` of a 2-D grid."""
    plot = args.plot
    return plot.with_name(f"{plot.stem}_failures{plot.suffix}") if plot is not None and len(args.grid) == 2 else None


def _check_outputs(args: argparse.Namespace) -> None:
    """Every target writable and its format available before any run."""
    from ftcgen.util.writer import check_target

    out = args.out
    for flag, target in (("--out", out), ("--json", args.json), ("--plot", args.plot), ("--plot", _heatmap(args))):
        if target is not None:
            check_target(target, flag)
    if out is not None and out.suffix not in (".csv", ".parquet"):
        raise InputError("--out", f"must end in .csv or .parquet, got {out.name}")
    if out is not None and out.suffix == ".parquet":
        try:
            import pyarrow.parquet  # noqa: F401
        except ImportError:
            raise InputError("--out", "Parquet needs pyarrow: pip install 'ftcgen[distributed]'") from None
    if args.plot is not None:
        from ftcgen.sim.plots import check_plot_target

        check_plot_target(args.plot)  # a missing matplotlib or an unknown format: bad input before, not after, the runs


def _write_outputs(args: argparse.Namespace, result: Result, s: dict[str, Any]) -> list[Path]:
    """--out, --json and the plots as one transaction; the paths written."""
    from ftcgen.util.writer import commit_files
    from ftcgen.sim.montecarlo_report import columns, csv_text, parquet_bytes, plot_files
    from ftcgen.sim.simulate import json_text

    out, js, plot = args.out, args.json, args.plot
    outputs: dict[Path, str | bytes] = {}
    if out is not None:
        cols = columns(result)
        outputs[out] = parquet_bytes(cols) if out.suffix == ".parquet" else csv_text(cols)
    if js is not None:
        outputs[js] = json_text(s, indent=1)
    with tempfile.TemporaryDirectory(prefix="ftcgen-mc-plot-") as tmp:
        if plot is not None:
            outputs.update(plot_files(result, plot, Path(tmp)))
        if outputs:
            commit_files(outputs, "--out" if out is not None else "--json" if js is not None else "--plot")
    return list(outputs)
