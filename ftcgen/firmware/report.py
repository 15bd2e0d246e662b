"""Cortex-M4F resource report of a model's generated controller, in float and double.

``report_text(model, "sea.yaml")`` cross-compiles the generated C (ftcgen.firmware flags),
reads section sizes, per-function stack (``-fstack-usage``, ``-fcallgraph-info``),
the libm functions it needs and what linking them costs, measures the peak stack
and counts the instructions of every ``_step`` on QEMU while replaying one full
reference period of a closed loop recorded on the host bench, then of adversarial
inputs (``ftcgen.firmware.worstcase``): median and worst case, in instructions and in
microseconds at a stated clock. The text is deterministic for a given toolchain.

    python -m ftcgen.firmware.report sea.yaml [-o generated/REPORT.md] [--clock-mhz 168]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from ftcgen.version import __version__
from ftcgen.codegen.cunit import CUnit
from ftcgen.firmware import footprint, pil, toolchain, worstcase
from ftcgen.firmware.clock import DEFAULT_CLOCK_MHZ
from ftcgen.firmware.worstcase import WorstCase, markdown_table as _table
from ftcgen.codegen.writer import commit_files, write_scratch
from ftcgen.model import Model, Scalar
from ftcgen.pipeline import HOST_BENCH, EmitOptions, Emission, emit, load_model
from ftcgen.symbolic.derive import SymbolicSystem

if TYPE_CHECKING:
    from ftcgen.firmware import meas_cost

SCALARS = ("float", "double")
LOOP_TICKS = 200          # closed loop recorded on the host (PIL tests, bench baselines)
PROFILE_ROWS = 10


@dataclass(frozen=True)
class Generated:
    """One scalar type of a model emitted into a build directory: the emission and its C file there."""

    emission: Emission
    c_file: Path

    @property
    def model(self) -> Model:
        return self.emission.model

    @property
    def unit(self) -> CUnit:
        return self.emission.unit

    @property
    def system(self) -> SymbolicSystem:
        return self.emission.system


def generate_system(model: Model, scalar: str, out_dir: Path, estimator: bool = True) -> Generated:
    """Emit ``model`` in ``scalar`` ("float" or "double") into ``out_dir`` (``estimator=False``: without
    ``sensors:``); the emission carries the cffi declarations for :func:`record_loop`."""
    emission = emit(model, EmitOptions(HOST_BENCH.artefacts, Scalar(scalar), estimator))
    write_scratch(Path(out_dir), emission.files)
    return Generated(emission, Path(out_dir) / emission.c_file)


@dataclass(frozen=True)
class Recording:
    """A host closed loop: what the C was given and what it returned, per tick."""

    start_tick: int
    x: np.ndarray         # measured states, in the controller's scalar type
    r: np.ndarray | None  # reference jets passed to _step_ref (None: _step was used)
    u: np.ndarray
    rc: np.ndarray
    xhat: np.ndarray | None = None  # meas: the estimate of each _step_meas (what _step would be given)


def record_loop(generated: Generated, workdir: Path, ticks: int = LOOP_TICKS,
                start_tick: int = 0, step_ref: bool = False, meas: bool = False) -> Recording:
    """Run the model's closed loop on the host bench with the C compiled by cffi.

    ``meas`` runs it encoder-only (``_step_meas``): the recording holds the measured states y.
    """
    from ftcgen.sim import closedloop
    from ftcgen.sim.cbuild import compile_unit
    from ftcgen.sim.estimators import MeasuredController
    from ftcgen.sim.reference import ReferenceLaw

    model = generated.model
    module = compile_unit(generated.emission, Path(workdir))
    raw = module.new()
    raw.set_tick(start_tick)
    ctrl = MeasuredController(raw) if meas else raw
    law = ReferenceLaw(model) if step_ref else None
    trace = closedloop.run(model, ctrl, law, ticks=ticks, use_step_ref=step_ref)
    dtype = module.dtype
    r = None
    if law is not None:
        r = np.array([law.reference_jet(start_tick + k, exact_time=True) for k in range(ticks)])
        r = r.astype(dtype)
    x: np.ndarray = trace.measured.astype(dtype)
    xhat: np.ndarray | None = None
    if isinstance(ctrl, MeasuredController):
        x, xhat = np.array(ctrl.samples).astype(dtype), np.array(ctrl.estimates).astype(dtype)
    return Recording(start_tick, x, r, trace.u.astype(dtype), trace.rc.astype(int), xhat)


@dataclass
class ScalarReport:
    """Everything measured for one scalar type."""

    scalar: str
    res: footprint.ResourceReport
    chain: dict[str, int]          # worst static stack through own callees
    external: dict[str, list[str]]  # external callees reachable per function
    ctrl_size: int
    footprint: Counter[str]
    stack_peak: int
    insns: list[int]               # instructions of every step of the reference period
    profile: Counter[str]          # instructions per function of the median step
    worst: WorstCase

    @property
    def worst_insns(self) -> int:
        """Worst case over the period and the adversarial inputs."""
        return self.worst.worst


def measure(model: Model, scalar: str, workdir: Path) -> ScalarReport:
    """Build, link, run and trace one scalar type of the model's controller."""
    workdir = Path(workdir)
    gen = generate_system(model, scalar, workdir / "src")
    model, system, unit, c_file = gen.model, gen.system, gen.unit, gen.c_file
    obj = toolchain.compile_object(c_file, workdir / "obj", extra_flags=("-fcallgraph-info=su",))
    res = footprint.resource_report(obj)
    chain, external = footprint.call_graph_stack(obj.with_suffix(".ci"))
    ctrl_type = f"{unit.name}_ctrl"
    ctrl_size = footprint.target_sizeof(c_file.with_suffix(".h"), [ctrl_type])[ctrl_type]
    linked = footprint.link_footprint(obj, c_file.parent, unit.name, workdir / "footprint")
    period = worstcase.reference_period(model, system)
    rec = record_loop(gen, workdir / "host", ticks=period.ticks)
    probe = pil.pil(c_file, unit.name, rec.x, workdir / "probe", defines=("PIL_STACK_PROBE",),
                    timeout=600.0)
    if not (np.array_equal(probe.codes, rec.rc) and probe.stack_peak is not None):
        raise toolchain.FirmwareError(f"PIL run of {unit.name} ({scalar}) disagrees with the host bench")
    worst = worstcase.measure_worst(c_file, unit.name, model.n, period, rec.x, workdir / "trace")
    return ScalarReport(scalar, res, chain, external, ctrl_size, linked, probe.stack_peak,
                        worst.period_insns, worst.period_profile, worst)


def _versions() -> str:
    return "; ".join(toolchain.version_line([tool, "--version"])
                     for tool in ("arm-none-eabi-gcc", "qemu-system-arm"))


def render_markdown(name: str, source: str, reports: Sequence[ScalarReport],
                    clock_mhz: float = DEFAULT_CLOCK_MHZ, rate_hz: int = 1000, chosen: str = "",
                    meas: Sequence["meas_cost.MeasCost"] = ()) -> str:
    """The report as markdown, one column per scalar type (``chosen``: the model's own scalar).

    ``meas``: the cost of ``_step_meas`` (``ftcgen.firmware.meas_cost``) of a model with ``sensors:``.
    """
    from ftcgen.firmware import meas_cost

    step = f"{name}_step"
    cols = [r.scalar for r in reports]
    period = reports[0].worst.period

    def row(label: str, fn: Callable[[ScalarReport], object]) -> list[object]:
        return [label, *(fn(r) for r in reports)]

    def lib(r: ScalarReport, key: str) -> int:
        return r.footprint.get(key, 0)

    def micro(v: int) -> str:
        return f"{worstcase.micros(v, clock_mhz):.2f}"

    def total(r: ScalarReport, origin: str) -> int:
        """Instructions of the median step spent in controller | libm | libgcc."""
        return sum(v for f, v in r.profile.items() if footprint.symbol_origin(f, r.res.stack) == origin)

    lines = [f"# Cortex-M4F resource report: `{name}` ({Path(source).name})", "",
             f"Generated by `ftcgen report` (ftcgen {__version__}). Target flags: "
             f"`{' '.join(toolchain.TARGET_FLAGS)}`; toolchain: {_versions()}.", "",
             "## Summary", ""]
    lines += _table(["", *cols], [
        row("controller `.text` (B)", lambda r: r.res.text),
        row("controller `.data` (B)", lambda r: r.res.data),
        row("controller `.bss` (B)", lambda r: r.res.bss),
        row("flash linked with libm and libgcc (B)",
            lambda r: r.res.text + r.res.data + lib(r, "libm.a") + lib(r, "libgcc.a")),
        row("&nbsp;&nbsp;of which libm (B)", lambda r: lib(r, "libm.a")),
        row("&nbsp;&nbsp;of which libgcc (B)", lambda r: lib(r, "libgcc.a")),
        row(f"RAM per instance, `sizeof({name}_ctrl)` (B)", lambda r: r.ctrl_size),
        row(f"stack of `{step}`, static worst chain without libm (B)", lambda r: r.chain.get(step, 0)),
        row(f"stack of `{step}`, measured peak with libm (B)", lambda r: r.stack_peak),
        row(f"stack of `{name}_set_params`, static worst chain (B)", lambda r: r.chain.get(f"{name}_set_params", 0)),
        row(f"instructions per `{step}`, median over {period.ticks} ticks", lambda r: r.worst.median),
        row(f"instructions per `{step}`, worst case (period and adversarial inputs)", lambda r: r.worst.worst),
        row(f"worst case at {clock_mhz:g} MHz, us (lower bound: 1 instruction per cycle)",
            lambda r: micro(r.worst.worst)),
        row(f"worst case, % of the {1e3 / rate_hz:g} ms tick at {clock_mhz:g} MHz",
            lambda r: f"{worstcase.percent_of_tick(r.worst.worst, clock_mhz, rate_hz):.2f}"),
        row("libm functions", lambda r: ", ".join(r.res.libm) or "none"),
        row("runtime helpers (libgcc)", lambda r: ", ".join(r.res.runtime) or "none"),
        row("other symbols (libc)", lambda r: ", ".join(r.res.other) or "none"),
    ])
    lines += [""] + worstcase.render(name, cols, [r.worst for r in reports], clock_mhz, rate_hz, chosen)
    lines += ["", "## Stack per function", "",
              "Own frame from `-fstack-usage`; worst chain adds the deepest path through the "
              "controller's own callees (`-fcallgraph-info`), without the libm functions listed "
              "(float / double).", ""]
    funcs = sorted({f for r in reports for f in r.res.stack}, key=lambda f: (not f.startswith(name), f))
    header = ["function"]
    for c in cols:
        header += [f"{c} frame", f"{c} worst chain"]
    body = []
    for f in funcs:
        calls = [", ".join(e for e in r.external.get(f, []) if e in r.res.libm) for r in reports]
        label = f"`{f}`" + (" (calls " + " / ".join(dict.fromkeys(calls)) + ")" if any(calls) else "")
        cells: list[object] = [label]
        for r in reports:
            cells += [r.res.stack.get(f, "-"), r.chain.get(f, "-")]
        body.append(cells)
    lines += _table(header, body)
    lines += ["", f"## Where the instructions of one `{step}` go", "",
              "QEMU `-d in_asm,exec,nochain` (every translation block's size once, every run of it), "
              f"the median and the most expensive tick of the {period.ticks}-tick period, per function "
              "(median / worst).", ""]
    profiles = [(r.profile, r.worst.worst_profile) for r in reports]
    top = sorted({f for pair in profiles for p in pair for f in p},
                 key=lambda f: (-max(p.get(f, 0) for pair in profiles for p in pair), f))

    def cell(f: str | None) -> list[str]:
        return [" / ".join(str(p.get(f, 0) if f else sum(p.get(g, 0) for g in top[PROFILE_ROWS:]))
                           for p in pair) for pair in profiles]
    body = [[f"`{f}`", *cell(f)] for f in top[:PROFILE_ROWS]]
    if len(top) > PROFILE_ROWS:
        body.append([f"{len(top) - PROFILE_ROWS} other functions", *cell(None)])
    for origin in ("controller", "libm", "libgcc"):
        body.append([f"**median step in {origin}**", *(total(r, origin) for r in reports)])
    lines += _table(["function", *cols], body)
    lines += ["", "Measured peak stack: the harness paints 8 KiB below `main`'s frame before each "
              f"of the {period.ticks} steps and finds the deepest word written. Flash linked: the "
              "controller object plus the libm/libgcc input sections a program calling every entry "
              "point keeps after `--gc-sections` (GNU ld map).", ""]
    if meas:
        lines += [*meas_cost.render(name, meas, clock_mhz), ""]
    return "\n".join(lines)


def report_text(model: Model, source: str, clock_mhz: float = DEFAULT_CLOCK_MHZ) -> str:
    """Markdown resource report of ``model`` (read from the file ``source``) in float and double
    (needs the cross tools)."""
    if not (clock_mhz > 0 and clock_mhz < 1e4):
        raise ValueError(f"clock must be in (0, 10000) MHz, got {clock_mhz}")
    toolchain.require()
    from ftcgen.firmware import meas_cost

    with tempfile.TemporaryDirectory(prefix="ftcgen-report-") as tmp:
        reports = [measure(model, s, Path(tmp) / s) for s in SCALARS]
        costs = [meas_cost.measure_meas(model, s, Path(tmp) / f"meas_{s}") for s in SCALARS] \
            if model.sensors is not None else []
    return render_markdown(model.name, source, reports, clock_mhz, model.controller.rate_hz,
                           model.codegen.scalar.value, costs)


def write_report(model: Model, source: str, out_path: Path, clock_mhz: float = DEFAULT_CLOCK_MHZ) -> Path:
    """Write ``report_text(model, source)`` to ``out_path`` (the atomic writer; parent directories created)."""
    out = Path(out_path)
    commit_files({out: report_text(model, source, clock_mhz)}, "-o")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ftcgen.firmware.report", description=__doc__.splitlines()[0])
    parser.add_argument("model", help="model YAML file")
    parser.add_argument("-o", "--output", help="write the markdown here instead of stdout")
    parser.add_argument("--clock-mhz", type=float, default=DEFAULT_CLOCK_MHZ,
                        help=f"core clock for the time per step (default {DEFAULT_CLOCK_MHZ:g})")
    args = parser.parse_args(argv)
    model = load_model(args.model)  # the edge: the file is read once, here
    if args.output:
        print(write_report(model, args.model, Path(args.output), args.clock_mhz))
    else:
        sys.stdout.write(report_text(model, args.model, args.clock_mhz))
    return 0


if __name__ == "__main__":
    sys.exit(main())
