"""The firmware section: what :func:`ftcgen.firmware.report.measure` returns, as a table.

The measurements are those of ``ftcgen report`` (the same build, link, PIL run and
QEMU instruction trace, in float and double). Without the Cortex-M4F toolchain or
QEMU the section says which packages are missing instead of failing; a measurement
that fails for another reason is shown as such too, and reported to the caller.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any, Sequence

from ftcgen.firmware import report as fw
from ftcgen.firmware import toolchain

from ftcgen.firmware import worstcase
from ftcgen.firmware.clock import checked_clock as clock
from ftcgen.model import Model


def _row(label: str, reports: Sequence[Any], fn: Any) -> tuple[str, list[str]]:
    return label, [str(fn(r)) for r in reports]


def table(reports: Sequence[fw.ScalarReport], name: str, clock_mhz: float, rate_hz: int) -> dict[str, Any]:
    """Rows of the firmware table, one column per scalar type."""
    def lib(r: Any, key: str) -> int:
        return int(r.footprint.get(key, 0))

    def flash(r: Any) -> int:
        return int(r.res.text + r.res.data + lib(r, "libm.a") + lib(r, "libgcc.a"))

    def micro(count: int) -> str:
        return f"{worstcase.micros(count, clock_mhz):.2f}"

    period = reports[0].worst.period.text if reports else ""
    rows = [
        _row("flash, linked with libm and libgcc (B)", reports, flash),
        _row("  of which the controller .text (B)", reports, lambda r: r.res.text),
        _row(f"RAM per instance, sizeof({name}_ctrl) (B)", reports, lambda r: r.ctrl_size),
        _row("static RAM, .data + .bss (B)", reports, lambda r: r.res.data + r.res.bss),
        _row(f"stack of {name}_step, measured peak (B)", reports, lambda r: r.stack_peak),
        _row(f"stack of {name}_step, static worst chain without libm (B)", reports,
             lambda r: r.chain.get(f"{name}_step", 0)),
        (f"instructions per step, median ({period})", [str(r.worst.median) for r in reports]),
        ("instructions per step, worst case (that period and adversarial inputs)",
         [str(r.worst.worst) for r in reports]),
        (f"µs per step at {clock_mhz:g} MHz, median", [micro(r.worst.median) for r in reports]),
        (f"µs per step at {clock_mhz:g} MHz, worst case", [micro(r.worst.worst) for r in reports]),
        (f"worst case, % of the {1e3 / rate_hz:g} ms tick",
         [f"{worstcase.percent_of_tick(r.worst.worst, clock_mhz, rate_hz):.2f}" for r in reports]),
        _row("libm functions", reports, lambda r: ", ".join(r.res.libm) or "none"),
    ]
    return {"header": ["", *(r.scalar for r in reports)], "rows": rows}


def firmware_section(model: Model, clock_mhz: float | None = None, enabled: bool = True) -> dict[str, Any]:
    """Measure the model's controller on Cortex-M4F; the section says why when it cannot."""
    mhz = clock(clock_mhz)
    base = {"rows": [], "header": [], "notes": [],
            "note": f"Cortex-M4F ({' '.join(toolchain.TARGET_FLAGS)}), measured as `ftcgen report` measures: "
                    "sizes from the linked object, the stack peak and the instructions of each step from "
                    f"processor-in-the-loop runs on QEMU; µs assume one instruction per cycle at {mhz:g} MHz "
                    "(no flash wait states), a lower bound."}
    if not enabled:
        return {**base, "notes": ["Not measured (firmware=False)."]}
    try:
        toolchain.require()
    except toolchain.ToolMissing as exc:
        return {**base, "notes": ["Not measured: the Cortex-M4F toolchain or QEMU is not installed "
                                  f"(apt-get install -y {' '.join(exc.packages)})."]}
    try:
        with tempfile.TemporaryDirectory(prefix="ftcgen-html-fw-") as tmp:
            reports = [fw.measure(model, scalar, Path(tmp) / scalar) for scalar in fw.SCALARS]
    except toolchain.FirmwareError as exc:
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        return {**base, "notes": [f"The measurement failed: {first}"]}
    return {**base, **table(reports, model.name, mhz, model.controller.rate_hz)}
