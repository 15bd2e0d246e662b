"""Worst-case instructions per control step on Cortex-M4F, for ``ftcgen report``.

The step is traced on QEMU (``pil.trace_steps``) over

* one full period of the reference (``reference_period``): the closed loop recorded on
  the host bench for that many ticks, replayed; 10 s when the reference is not
  periodic (a constant or external reference, a term in t, incommensurate frequencies,
  or a period above 10 s);
* adversarial inputs (``ADVERSARIAL``) from a fresh ``_init``: zero errors (x = x* as
  the target computes it), subnormal errors (x = x* + a subnormal: at tick 0, where
  x*_1 = 0 for a sine, the first error is subnormal), subnormal, huge, largest finite,
  infinite and NaN states.

Instructions are converted to time at a stated clock as a lower bound: a Cortex-M4
needs at least one cycle per instruction (loads and stores 2 unless pipelined, taken
branches 2-4, VDIV/VSQRT 14, and flash wait states on top), so cycles >= instructions.
"""

from __future__ import annotations

import math
import statistics
from collections import Counter
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Sequence

import numpy as np

from ftcgen.firmware import pil
from ftcgen.model import T, Model, ReferenceKind
from ftcgen.symbolic.derive import SymbolicSystem

NOT_PERIODIC_S = 10.0
CYCLES_NOTE = ("Time = instructions / clock, i.e. one instruction per cycle: a lower bound. A Cortex-M4 "
               "retires at most one instruction per cycle; loads and stores take 2 cycles unless "
               "pipelined, taken branches 2-4, VDIV/VSQRT 14, and flash wait states add more (a 168 MHz "
               "STM32F4 runs its flash at 5 wait states behind the ART cache). Measure cycles with "
               "DWT->CYCCNT on the part for the real figure.")



@dataclass(frozen=True)
class Period:
    """The ticks one full reference period takes, or the 10 s stand-in."""

    ticks: int
    periodic: bool
    text: str  # how it was chosen, for the report


def reference_period(model: Model, system: SymbolicSystem) -> Period:
    """Ticks of one period of y_r (rounded up), from the phases' frequencies."""
    rate = model.controller.rate_hz
    fallback = int(round(NOT_PERIODIC_S * rate))
    kind = model.reference.kind
    if kind is ReferenceKind.EXTERNAL:
        return Period(fallback, False, f"{NOT_PERIODIC_S:g} s: the reference is external")
    if not system.phases:
        return Period(fallback, False, f"{NOT_PERIODIC_S:g} s: the reference has no period (constant)")
    values = model.parameter_values
    if any(T in e.free_symbols for e in system.reference) or any(T in e.free_symbols for _, e in system.reference_defs):
        return Period(fallback, False, f"{NOT_PERIODIC_S:g} s: the reference is not periodic (a term in t)")
    omegas = [abs(float(ph.omega.xreplace(values))) for ph in system.phases]
    base = omegas[0]
    ratios = [Fraction(w / base).limit_denominator(1000) for w in omegas]
    if any(not math.isclose(float(r), w / base, rel_tol=1e-12) or r == 0 for r, w in zip(ratios, omegas)):
        return Period(fallback, False, f"{NOT_PERIODIC_S:g} s: incommensurate frequencies")
    lcm_den = math.lcm(*(r.denominator for r in ratios))
    fundamental = base / lcm_den * math.gcd(*(r.numerator * lcm_den // r.denominator for r in ratios))
    seconds = 2 * math.pi / fundamental
    if seconds > NOT_PERIODIC_S:
        return Period(fallback, False, f"{NOT_PERIODIC_S:g} s: the period, {seconds:.4g} s, is longer")
    ticks = math.ceil(seconds * rate - 1e-9)
    return Period(ticks, True, f"one reference period, 2 pi / {fundamental:.6g} rad/s = {seconds:.6g} s")


# ------------------------------------------------------------ adversarial inputs

ADVERSARIAL = ("subnormal errors", "zero errors", "subnormal x", "smallest subnormal x", "huge x",
               "largest finite x", "infinite x", "NaN x", "NaN in x_1 only")
TICKS_EACH = 3


def adversarial_rows(n: int, dtype: np.dtype | type) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(kind of each tick, the x or error rows, 1 where the row is added to x*) from tick 0."""
    dtype = np.dtype(dtype)
    info = np.finfo(dtype)
    sub = dtype.type(info.tiny) / dtype.type(2.0 ** 10)  # a subnormal well inside the range
    signs = np.array([(-1.0) ** i for i in range(n)])
    huge = 1e30 if dtype == np.float32 else 1e300
    rows = {
        "subnormal errors": (signs * sub, 1),
        "zero errors": (np.zeros(n), 1),
        "subnormal x": (signs * sub, 0),
        "smallest subnormal x": (signs * info.smallest_subnormal, 0),
        "huge x": (signs * huge, 0),
        "largest finite x": (signs * info.max, 0),
        "infinite x": (signs * np.inf, 0),
        "NaN x": (np.full(n, np.nan), 0),
        "NaN in x_1 only": (np.array([np.nan] + [0.0] * (n - 1)), 0),
    }
    kinds, x, rel = [], [], []
    for kind in ADVERSARIAL:
        values, relative = rows[kind]
        for _ in range(TICKS_EACH):
            kinds.append(kind)
            x.append(values)
            rel.append(relative)
    return kinds, np.array(x, dtype=dtype), np.array(rel, dtype=np.uint8)


# ------------------------------------------------------------------ measuring

def median_insns(insns: Sequence[int]) -> int:
    """The median tick's instructions: ``median_low``, a tick that ran, never a mean of two."""
    return int(statistics.median_low(insns))


@dataclass
class WorstCase:
    """Instructions per step over the period and the adversarial inputs, one scalar type."""

    period: Period
    period_insns: list[int]
    period_profile: Counter[str]   # per function, the median tick of the period
    worst_profile: Counter[str]    # per function, the most expensive tick of the period
    adversarial: dict[str, int] = field(default_factory=dict)  # kind -> most expensive of its ticks

    @property
    def median(self) -> int:
        return median_insns(self.period_insns)

    @property
    def period_max(self) -> int:
        return max(self.period_insns)

    @property
    def period_argmax(self) -> int:
        return int(np.argmax(self.period_insns))

    @property
    def adversarial_max(self) -> tuple[str, int]:
        kind = max(self.adversarial, key=lambda k: (self.adversarial[k], k))
        return kind, self.adversarial[kind]

    @property
    def worst(self) -> int:
        return max(self.period_max, *self.adversarial.values())


def trace(c_file: Path, name: str, x: np.ndarray, workdir: Path, rel: np.ndarray | None = None,
          start_tick: int | None = None, meas: bool = False, defines: Sequence[str] = ()) -> list[Counter[str]]:
    """Build a PIL ELF for the rows ``x`` and trace every step on QEMU (per function).

    With ``meas`` the rows are measured states and the step is ``_step_meas`` (``defines`` PIL_COUNTS:
    the rows are integer counts and the step is ``_step_counts``).
    """
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    data = pil.write_pil_data(workdir / "pil_data.h", x, start_tick=start_tick, rel=rel)
    elf = pil.build_pil(c_file, name, data, workdir, defines=[*pil.meas_defines(c_file, name, meas), *defines])
    steps = pil.trace_steps(elf, workdir / "exec.log")
    (workdir / "exec.log").unlink()  # hundreds of MB for a double period
    return steps


def measure_worst(c_file: Path, name: str, n: int, period: Period, x_period: np.ndarray,
                  workdir: Path) -> WorstCase:
    """Trace the recorded period and the adversarial inputs of one build."""
    steps = trace(c_file, name, x_period, Path(workdir) / "period")
    totals = pil.step_totals(steps)
    kinds, x_adv, rel = adversarial_rows(n, x_period.dtype)
    adv_totals = pil.step_totals(trace(c_file, name, x_adv, Path(workdir) / "adversarial", rel=rel))
    adversarial: dict[str, int] = {}
    for kind, count in zip(kinds, adv_totals):
        adversarial[kind] = max(adversarial.get(kind, 0), count)
    return WorstCase(period, totals, pil.median_step(steps), steps[int(np.argmax(totals))], adversarial)


# ------------------------------------------------------------------ reporting

def micros(insns: int, clock_mhz: float) -> float:
    return insns / clock_mhz


def percent_of_tick(insns: int, clock_mhz: float, rate_hz: int) -> float:
    return 100.0 * micros(insns, clock_mhz) * rate_hz / 1e6


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> list[str]:
    align = ["---"] + ["---:"] * (len(header) - 1)
    return ["| " + " | ".join(header) + " |", "| " + " | ".join(align) + " |",
            *("| " + " | ".join(str(c) for c in row) + " |" for row in rows)]


def render(name: str, scalars: Sequence[str], cases: Sequence[WorstCase], clock_mhz: float,
           rate_hz: int, chosen: str) -> list[str]:
    """The worst-case section of the report (markdown lines)."""
    step = f"{name}_step"
    period = cases[0].period

    def t(v: int) -> str:
        return f"{micros(v, clock_mhz):.2f} us ({percent_of_tick(v, clock_mhz, rate_hz):.2f} %)"

    lines = [f"## Worst case of one `{step}`", "",
             f"Every step of {period.text} ({period.ticks} ticks at {rate_hz} Hz, the closed loop recorded "
             "on the host bench and replayed on QEMU), and of adversarial inputs from a fresh `_init` "
             f"({TICKS_EACH} ticks each: {', '.join(ADVERSARIAL)}; \"errors\" are x - x* with x* computed on "
             f"the target). Time at {clock_mhz:g} MHz and its share of the {1e3 / rate_hz:g} ms tick: "
             + CYCLES_NOTE, ""]
    rows: list[list[object]] = [["median over the period (instructions)", *(c.median for c in cases)],
            ["max over the period (instructions)", *(f"{c.period_max} (tick {c.period_argmax})" for c in cases)],
            ["max over adversarial inputs (instructions)",
             *(f"{c.adversarial_max[1]} ({c.adversarial_max[0]})" for c in cases)],
            ["**worst case (instructions)**", *(f"**{c.worst}**" for c in cases)],
            ["worst / median", *(f"{c.worst / c.median:.3f}" for c in cases)],
            [f"median at {clock_mhz:g} MHz, lower bound", *(t(c.median) for c in cases)],
            [f"**worst case at {clock_mhz:g} MHz, lower bound**", *(f"**{t(c.worst)}**" for c in cases)]]
    lines += markdown_table(["", *scalars], rows)
    lines += ["", "Adversarial inputs, the most expensive of each kind's ticks:", ""]
    lines += markdown_table(["input", *scalars], [[k, *(c.adversarial[k] for c in cases)] for k in ADVERSARIAL])
    if chosen == "double":
        by = dict(zip(scalars, cases))
        ratio = f", {by['double'].worst / by['float'].worst:.0f}x the float build" if "float" in by else ""
        lines += ["", f"**Warning**: the model chooses `controller.scalar: double`, but the Cortex-M4F's FPU "
                  "(fpv4-sp-d16) is single precision: every double operation is a software call into libgcc "
                  f"(`__aeabi_d*`), {by['double'].worst} instructions in the worst case{ratio}. Use "
                  "`controller.scalar: float` on this core unless double precision is needed."]
    return lines
