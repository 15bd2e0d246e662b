"""Cortex-M4F cost of the estimator (docs/mathematics.md, the estimator): instructions per ``_step_meas`` and flash.

The encoder-only closed loop is recorded on the host bench for one reference period;
its samples y are replayed through ``_step_meas`` on QEMU, and the estimates it used
through ``_step`` in a second run of the same build. Both steps then do the same law
work tick for tick, so the difference per tick is exactly what the estimator costs.
Flash is the controller object's ``.text + .data`` against the same model built
without ``sensors:``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ftcgen.firmware import footprint, pil, toolchain, worstcase
from ftcgen.firmware.clock import DEFAULT_CLOCK_MHZ
from ftcgen.firmware.host import Recording, generate_system, record_loop
from ftcgen.firmware.worstcase import markdown_table, median_insns
from ftcgen.model import Estimator, Model

GOAL = {Estimator.DIFFERENCE: 60, Estimator.LEVANT: 120}  # instructions added to the float step (issue 11)


@dataclass(frozen=True)
class MeasCost:
    """One scalar type of one estimator configuration."""

    scalar: str
    estimator: Estimator
    ticks: int
    meas: list[int]  # instructions of _step_meas, per tick of the period
    step: list[int]  # of _step on the estimate _step_meas used, same ticks
    flash: int  # controller .text + .data with sensors:
    flash_full: int  # the same without sensors:
    counts: list[int] = field(default_factory=list)  # integer encoders: _step_counts on the counts, same ticks

    @property
    def added(self) -> list[int]:
        """What the estimator adds to the step, tick by tick (instructions)."""
        return [a - b for a, b in zip(self.meas, self.step)]


def _flash(c_file: Path, workdir: Path) -> int:
    text, data, _ = footprint.section_sizes(toolchain.compile_object(c_file, workdir))
    return text + data


def measure_meas(model: Model, scalar: str, workdir: Path) -> MeasCost:
    """Record, replay and count one configuration (needs the cross tools and QEMU)."""
    workdir = Path(workdir)
    if model.sensors is None:
        raise toolchain.FirmwareError(f"{model.name} has no sensors: section")
    gen = generate_system(model, scalar, workdir / "src")
    model, unit, c_file = gen.model, gen.unit, gen.c_file
    assert model.sensors is not None
    period = worstcase.reference_period(model, gen.system)
    rec = record_loop(gen, workdir / "host", ticks=period.ticks, meas=True)
    assert rec.xhat is not None
    check = pil.pil(c_file, unit.name, rec.x, workdir / "check", meas=True, timeout=600.0)
    if not np.array_equal(check.codes, rec.rc):
        raise toolchain.FirmwareError(f"PIL run of {unit.name}_step_meas ({scalar}) disagrees with the host bench")
    meas = pil.step_totals(worstcase.trace(c_file, unit.name, rec.x, workdir / "meas", meas=True))
    step = pil.step_totals(worstcase.trace(c_file, unit.name, rec.xhat, workdir / "step"))
    full_c = generate_system(model, scalar, workdir / "full", estimator=False).c_file
    return MeasCost(scalar, model.sensors.estimator, period.ticks, meas, step,
                    _flash(c_file, workdir / "obj"), _flash(full_c, workdir / "obj_full"),
                    _counts_cost(c_file, unit.name, rec, scalar, workdir))


def _counts_cost(c_file: Path, name: str, rec: Recording, scalar: str, workdir: Path) -> list[int]:
    """Integer encoders: the recorded counts replayed through ``_step_counts`` (checked against the host first)."""
    if rec.counts is None:
        return []
    rows = rec.counts.astype(rec.x.dtype)
    if not np.array_equal(rows.astype(np.int64), rec.counts):
        raise toolchain.FirmwareError(f"the counts of {name} do not fit {scalar} exactly: no PIL rows for them")
    check = pil.pil(c_file, name, rows, workdir / "check_counts", meas=True, defines=["PIL_COUNTS"], timeout=600.0)
    if not np.array_equal(check.codes, rec.rc):
        raise toolchain.FirmwareError(f"PIL run of {name}_step_counts ({scalar}) disagrees with the host bench")
    return pil.step_totals(worstcase.trace(c_file, name, rows, workdir / "counts", meas=True, defines=["PIL_COUNTS"]))


def _counts_rows(costs: Sequence[MeasCost]) -> list[list[object]]:
    """Integer encoders: the rows of ``_step_counts`` (none when no configuration has counts)."""
    if not any(c.counts for c in costs):
        return []
    return [["median `_step_counts` (instructions)", *(median_insns(c.counts) if c.counts else "-" for c in costs)],
            ["worst `_step_counts` over the period (instructions)", *(max(c.counts) if c.counts else "-" for c in costs)]]


def render(name: str, costs: Sequence[MeasCost], clock_mhz: float = DEFAULT_CLOCK_MHZ) -> list[str]:
    """The report's section on ``_step_meas`` (markdown lines), one column per cost."""
    cols = [f"{c.estimator.value} {c.scalar}" for c in costs]
    rows: list[list[object]] = [
        ["median `_step_meas` (instructions)", *(median_insns(c.meas) for c in costs)],
        ["worst `_step_meas` over the period (instructions)", *(max(c.meas) for c in costs)],
        *_counts_rows(costs),
        ["median `_step` on the same estimate", *(median_insns(c.step) for c in costs)],
        ["**estimator: median added per step**", *(f"**{median_insns(c.added)}**" for c in costs)],
        ["estimator: worst added per step", *(max(c.added) for c in costs)],
        ["goal for the float step (added, instructions)",
         *(f"{GOAL[c.estimator]} ({'met' if max(c.added) <= GOAL[c.estimator] else 'missed'})"
           if c.scalar == "float" else "-" for c in costs)],
        [f"median `_step_meas` at {clock_mhz:g} MHz, us", *(f"{worstcase.micros(median_insns(c.meas), clock_mhz):.2f}" for c in costs)],
        ["controller `.text + .data` (B)", *(c.flash for c in costs)],
        ["the same without `sensors:` (B)", *(c.flash_full for c in costs)],
        ["**flash of the estimator (B)**", *(f"**{c.flash - c.flash_full}**" for c in costs)],
    ]
    return [f"## Encoder-only step `{name}_step_meas` (docs/mathematics.md, the estimator)", "",
            f"The encoder-only loop recorded on the host for one reference period ({costs[0].ticks} ticks), its "
            f"samples replayed through `{name}_step_meas` on QEMU and the estimates it used through `{name}_step` "
            "(same build, same law work per tick): the difference is the estimator's cost.", "",
            *markdown_table(["", *cols], rows)]
