"""Metrics as an engineer reads them: each with its unit, printed as an aligned table.

A metric's unit comes from ``units:`` (``Model.units``): the output is x1 and the
control is the input, so ``ise`` of a set-point in rad is ``rad^2 s`` and ``u_peak``
of an input in N m is ``N m``. Without a unit the name stands for it in brackets,
``[q_l]^2 s`` ("the unit of q_l squared, times seconds"), never a guessed ``rad``.
"""

from __future__ import annotations

import math
from typing import Mapping

from ftcgen.model import Model, ReferenceKind

# {y}: the output's unit, {u}: the input's, {t}: time's (Units.dimension, so compound units get parentheses).
METRIC_UNITS = {
    "overshoot_pct": "%", "offset": "{y}", "offset_pct": "%", "ise": "{y}^2 {t}", "settling_time": "{t}",
    "u_peak": "{u}", "e_final": "{y}", "e_tail_max": "{y}", "bad_rc": "ticks", "failure_fraction": "",
}
SETPOINT_ONLY = ("overshoot_pct", "offset_pct", "settling_time")


def metric_unit(metric: str, model: Model) -> str:
    """The unit of ``metric`` for this model ('' for a pure number)."""
    units = model.units
    template = METRIC_UNITS.get(metric, "")
    alone = {"{y}": model.states[0], "{u}": model.input}.get(template)
    if alone is not None:  # a unit by itself needs no parentheses: N m, not (N m)
        return units.unit(alone) or f"[{alone}]"
    return template.format(y=units.dimension(model.states[0]), u=units.dimension(model.input), t=units.time)


def metric_label(metric: str, model: Model) -> str:
    """``ise (rad^2 s)``: a metric named with its unit, for axis labels and headers."""
    unit = metric_unit(metric, model)
    return f"{metric} ({unit})" if unit else metric


def undefined_reason(metric: str, setpoint: bool) -> str:
    """Why ``metric`` has no number (metrics.Metrics' None), for the note column."""
    if metric in SETPOINT_ONLY and not setpoint:
        return "set-points only"
    if metric == "settling_time":
        return "did not stay in the 2 % band (or a zero step)"
    if metric == "ise" and setpoint:
        return "never entered the 2 % band"
    if metric == "offset_pct":
        return "zero set-point"
    if metric == "overshoot_pct":
        return "zero step"
    return "not finite"


def value_text(value: float | str | None) -> str:
    """Six significant digits; ``n/a`` for no number."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return value if isinstance(value, str) else f"{value:.6g}"


def metric_table(model: Model, values: Mapping[str, float | str | None]) -> str:
    """The metrics one per line: name, value (right-aligned), unit and, for n/a, why."""
    setpoint = model.reference.kind is ReferenceKind.CONSTANT
    rows = [("metric", "value", "unit", "")]
    for name, value in values.items():
        note = undefined_reason(name, setpoint) if value is None else ""
        rows.append((name, value_text(value), metric_unit(name, model), note))
    widths = [max(len(row[i]) for row in rows) for i in range(3)]
    lines = [f"{a:<{widths[0]}}  {b:>{widths[1]}}  {c:<{widths[2]}}  {d}".rstrip() for a, b, c, d in rows]
    return "\n".join(lines)
