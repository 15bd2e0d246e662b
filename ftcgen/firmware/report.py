"""Cortex-M4F resource report of a model's generated controller, in float and double.

``report_text("sea.yaml")`` cross-compiles the generated C (ftcgen.firmware flags),
reads section sizes, per-function stack (``-fstack-usage``, ``-fcallgraph-info``),
the libm functions it needs and what linking them costs, measures the peak stack
and counts the instructions of ``_step`` on QEMU while replaying a closed loop
recorded on the host bench. The text is deterministic for a given toolchain.

    python -m ftcgen.firmware.report sea.yaml [-o generated/REPORT.md]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ftcgen.version import __version__
from ftcgen.codegen.cunit import CUnit
from ftcgen.firmware import footprint, pil, toolchain
from ftcgen.model import Model
from ftcgen.pipeline import load_model
from ftcgen.pipeline import generate_sources

SCALARS = ("float", "double")
LOOP_TICKS = 200          # closed loop recorded on the host
TRACE_FIRST, TRACE_TICKS = 100, 8  # ticks replayed under instruction tracing (slow)


def generate_c(model_path: str | Path, scalar: str, out_dir: Path,
               overrides: Sequence[str] = ()) -> tuple[Model, CUnit, Path]:
    """Generate the model's files in ``scalar`` into ``out_dir``; returns the .c path too."""
    model = load_model(model_path, [*overrides, f"controller.scalar={scalar}"])
    _, unit, files = generate_sources(model)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (out_dir / name).write_text(text, encoding="utf-8")
    return model, unit, out_dir / f"{unit.name}.c"


@dataclass(frozen=True)
class Recording:
    """A host closed loop: what the C was given and what it returned, per tick."""

    start_tick: int
    x: np.ndarray         # measured states, in the controller's scalar type
    r: np.ndarray | None  # reference jets passed to _step_ref (None: _step was used)
    u: np.ndarray
    rc: np.ndarray


def record_loop(model: Model, unit: CUnit, c_file: Path, workdir: Path, ticks: int = LOOP_TICKS,
                start_tick: int = 0, step_ref: bool = False) -> Recording:
    """Run the model's closed loop on the host bench with the C compiled by cffi."""
    from ftcgen.sim import closedloop
    from ftcgen.sim.cbuild import compile_unit
    from ftcgen.sim.reference import ReferenceLaw

    c_file = Path(c_file)
    files = {p.name: p.read_text(encoding="utf-8") for p in (c_file.with_suffix(".h"), c_file)}
    module = compile_unit(unit, files, Path(workdir))
    ctrl = module.new()
    ctrl.set_tick(start_tick)
    law = ReferenceLaw(model) if step_ref else None
    trace = closedloop.run(model, ctrl, law, ticks=ticks, use_step_ref=step_ref)
    dtype = module.dtype
    r = None
    if law is not None:
        r = np.array([law.reference_jet(start_tick + k, exact_time=True) for k in range(ticks)])
        r = r.astype(dtype)
    return Recording(start_tick, trace.measured.astype(dtype), r, trace.u.astype(dtype),
                     trace.rc.astype(int))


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
    insns: list[int]
    profile: Counter[str]          # instructions per function of the median step


def measure(model_path: str | Path, scalar: str, workdir: Path) -> ScalarReport:
    """Build, link, run and trace one scalar type of the model's controller."""
    workdir = Path(workdir)
    model, unit, c_file = generate_c(model_path, scalar, workdir / "src")
    obj = toolchain.compile_object(c_file, workdir / "obj", extra_flags=("-fcallgraph-info=su",))
    res = footprint.resource_report(obj)
    chain, external = footprint.call_graph_stack(obj.with_suffix(".ci"))
    ctrl_type = f"{unit.name}_ctrl"
    ctrl_size = footprint.target_sizeof(c_file.with_suffix(".h"), [ctrl_type])[ctrl_type]
    linked = footprint.link_footprint(obj, c_file.parent, unit.name, workdir / "footprint")
    rec = record_loop(model, unit, c_file, workdir / "host")
    probe = pil.pil(c_file, unit.name, rec.x, workdir / "probe", defines=("PIL_STACK_PROBE",))
    if not (np.array_equal(probe.codes, rec.rc) and probe.stack_peak is not None):
        raise toolchain.FirmwareError(f"PIL run of {unit.name} ({scalar}) disagrees with the host bench")
    rows = slice(TRACE_FIRST, TRACE_FIRST + TRACE_TICKS)
    trace_dir = workdir / "trace"
    trace_dir.mkdir(parents=True, exist_ok=True)
    data = pil.write_pil_data(trace_dir / "pil_data.h", rec.x[rows], start_tick=rec.start_tick + TRACE_FIRST)
    elf = pil.build_pil(c_file, unit.name, data, trace_dir)
    steps = pil.trace_steps(elf, trace_dir / "exec.log")
    return ScalarReport(scalar, res, chain, external, ctrl_size, linked, probe.stack_peak,
                        pil.step_totals(steps), pil.median_step(steps))


PROFILE_ROWS = 10


def _versions() -> str:
    return "; ".join(toolchain.version_line([tool, "--version"])
                     for tool in ("arm-none-eabi-gcc", "qemu-system-arm"))


def _table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> list[str]:
    align = ["---"] + ["---:"] * (len(header) - 1)
    return ["| " + " | ".join(header) + " |", "| " + " | ".join(align) + " |",
            *("| " + " | ".join(str(c) for c in row) + " |" for row in rows)]


def render_markdown(name: str, model_path: str, reports: Sequence[ScalarReport]) -> str:
    """The report as markdown, one column per scalar type."""
    step = f"{name}_step"
    cols = [r.scalar for r in reports]

    def row(label: str, fn: Callable[[ScalarReport], object]) -> list[object]:
        return [label, *(fn(r) for r in reports)]

    def lib(r: ScalarReport, key: str) -> int:
        return r.footprint.get(key, 0)

    def insn(r: ScalarReport) -> str:
        return f"{statistics.median_low(r.insns)} ({min(r.insns)}-{max(r.insns)})"

    def total(r: ScalarReport, origin: str) -> int:
        """Instructions of the median step spent in controller | libm | libgcc."""
        return sum(v for f, v in r.profile.items() if footprint.symbol_origin(f, r.res.stack) == origin)

    lines = [f"# Cortex-M4F resource report: `{name}` ({Path(model_path).name})", "",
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
        row(f"instructions per `{step}`, median (min-max of {TRACE_TICKS})", insn),
        row("libm functions", lambda r: ", ".join(r.res.libm) or "none"),
        row("runtime helpers (libgcc)", lambda r: ", ".join(r.res.runtime) or "none"),
        row("other symbols (libc)", lambda r: ", ".join(r.res.other) or "none"),
    ])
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
              f"QEMU `-d exec,nochain` with one instruction per block, ticks {TRACE_FIRST}-"
              f"{TRACE_FIRST + TRACE_TICKS - 1} of a {LOOP_TICKS}-tick closed loop recorded on the "
              "host bench; the median tick, per function.", ""]
    top = sorted({f for r in reports for f in r.profile},
                 key=lambda f: (-max(r.profile.get(f, 0) for r in reports), f))
    body = [[f"`{f}`", *(r.profile.get(f, 0) for r in reports)] for f in top[:PROFILE_ROWS]]
    if len(top) > PROFILE_ROWS:
        body.append([f"{len(top) - PROFILE_ROWS} other functions",
                     *(sum(r.profile.get(f, 0) for f in top[PROFILE_ROWS:]) for r in reports)])
    for origin in ("controller", "libm", "libgcc"):
        body.append([f"**total in {origin}**", *(total(r, origin) for r in reports)])
    lines += _table(["function", *cols], body)
    lines += ["", "Measured peak stack: the harness paints 8 KiB below `main`'s frame before each "
              f"of the {LOOP_TICKS} steps and finds the deepest word written. Flash linked: the "
              "controller object plus the libm/libgcc input sections a program calling every entry "
              "point keeps after `--gc-sections` (GNU ld map).", ""]
    return "\n".join(lines)


def report_text(model_path: str) -> str:
    """Markdown resource report for ``model_path`` in float and double (needs the cross tools)."""
    toolchain.require()
    name = load_model(model_path).name
    with tempfile.TemporaryDirectory(prefix="ftcgen-report-") as tmp:
        reports = [measure(model_path, s, Path(tmp) / s) for s in SCALARS]
    return render_markdown(name, str(model_path), reports)


def write_report(model_path: str, out_path: str | Path) -> Path:
    """Write ``report_text(model_path)`` to ``out_path`` (parent directories created)."""
    out = Path(out_path)
    text = report_text(model_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ftcgen.firmware.report", description=__doc__.splitlines()[0])
    parser.add_argument("model", help="model YAML file")
    parser.add_argument("-o", "--output", help="write the markdown here instead of stdout")
    args = parser.parse_args(argv)
    if args.output:
        print(write_report(args.model, args.output))
    else:
        sys.stdout.write(report_text(args.model))
    return 0


if __name__ == "__main__":
    sys.exit(main())
