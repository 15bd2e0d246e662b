"""Tables II and III in the paper's layout: the paper's value beside ours, and whether the trend agrees.

Ours are converted to the paper's inferred units (paper_values.UNITS). The trend of a
row is the direction of change from the previous row of its block (Table II) or, for
FTC1/FTC2, from its OC partner (Table III), for overshoot, |offset| and ISE; a change
smaller than ``FLAT`` (relative) is flat. Offsets are compared in magnitude: the
paper's sign convention is not stated and its claim is "lower steady error".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from paper.designs import Design
from paper.paper_values import UNITS, PaperRow, paper_row
from paper.runs import Run

FLAT = 0.02  # relative change below which a metric is flat (the paper prints 2 decimals of values ~10-700)
METRICS = ("overshoot", "offset", "ise")
SHORT = {"overshoot": "OS", "offset": "offset", "ise": "ISE"}  # offset: in magnitude


@dataclass(frozen=True)
class Row:
    design: Design
    step: Run
    traj: Run

    def ours(self) -> dict[str, float | None]:
        """Our three indexes in the paper's inferred units (None: undefined or diverged)."""
        m, q = self.step.metrics, self.traj.metrics
        raw = {"overshoot": m.get("overshoot_pct"), "offset": m.get("offset"), "ise": q.get("ise")}
        return {k: None if v is None else float(v) * UNITS[k][1] for k, v in raw.items()}

    def paper(self) -> PaperRow:
        return paper_row(*self.design.key)


def direction(before: float | None, after: float | None) -> str:
    """↑, ↓ or = (within FLAT), "?" when either value is missing."""
    if before is None or after is None or not (math.isfinite(before) and math.isfinite(after)):
        return "?"
    scale = max(abs(before), abs(after))
    if scale == 0 or abs(after - before) <= FLAT * scale:
        return "="
    return "↑" if after > before else "↓"


def _value(metric: str, v: float | None) -> float | None:
    return None if v is None else (abs(v) if metric == "offset" else v)


def trend(previous: Row, row: Row) -> tuple[str, int, int]:
    """The trend cell from ``previous`` to ``row``, agreements and comparable metrics."""
    cells, agree, total = [], 0, 0
    p0, p1, o0, o1 = previous.paper(), row.paper(), previous.ours(), row.ours()
    for m in METRICS:
        dp = direction(_value(m, getattr(p0, m)), _value(m, getattr(p1, m)))
        do = direction(_value(m, o0[m]), _value(m, o1[m]))
        ok = dp == do and do != "?"
        if do != "?":
            total += 1
            agree += ok
        cells.append(f"{SHORT[m]} {dp}/{do} {'agree' if ok else ('n/a' if do == '?' else 'disagree')}")
    return "; ".join(cells), agree, total


def fmt(v: float | None, digits: int = 3) -> str:
    if v is None or not math.isfinite(v):
        return "–"
    if v == 0:
        return "0"
    return f"{v:.{digits}g}".replace("-", "−")


def paper_fmt(v: float) -> str:
    return f"{v:.2f}".replace("-", "−")


HEADER = ("| Methods | Parameters | Overshoot (%): paper | ours | Offset (mrad*): paper | ours "
          "| ISE (mrad² s*): paper | ours | ripple p-p (mrad) | peak \\|u\\| (N m) | trend vs {ref} (paper/ours) |")
RULE = "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |"


def _line(method: str, row: Row, trend_cell: str) -> str:
    p, o = row.paper(), row.ours()
    rip = row.step.metrics.get("ripple")
    extra = [fmt(None if rip is None else float(rip) * 1e3),
             fmt(max((float(r.metrics["u_peak"]) for r in (row.step, row.traj) if r.metrics), default=None))]
    if row.step.diverged or row.traj.diverged:
        trend_cell = ("diverged (" + ", ".join(k for k, r in (("set-point", row.step), ("trajectory", row.traj))
                                                if r.diverged) + ") " + trend_cell)
    return (f"| {method} | {row.design.label} | {paper_fmt(p.overshoot)} | {fmt(o['overshoot'])} | "
            f"{paper_fmt(p.offset)} | {fmt(o['offset'])} | {paper_fmt(p.ise)} | {fmt(o['ise'])} | "
            f"{' | '.join(extra)} | {trend_cell} |")


def table_ii(blocks: dict[str, list[Row]]) -> tuple[list[str], dict[str, tuple[int, int]]]:
    """Table II's layout; per block (agreeing steps, comparable steps) summed over the three metrics."""
    lines = [HEADER.format(ref="previous row"), RULE]
    score: dict[str, tuple[int, int]] = {}
    for name, rows in blocks.items():
        a = t = 0
        for i, row in enumerate(rows):
            method = ("PD" if name == "PD" else "FTC") if i == 0 else ""
            cell = "–"
            if i:
                cell, da, dt = trend(rows[i - 1], row)
                a, t = a + da, t + dt
            lines.append(_line(method, row, cell))
        score[name] = (a, t)
    return lines, score


def table_iii(rows: Sequence[Row]) -> tuple[list[str], tuple[int, int]]:
    """Table III's layout: OC1, OC2, FTC1, FTC2; FTCk's trend cell is the change from OCk."""
    lines = [HEADER.format(ref="its OC"), RULE]
    by = {r.design.label: r for r in rows}
    a = t = 0
    for r in rows:
        cell = "–"
        if r.design.block == "FTC":
            cell, da, dt = trend(by["OC" + r.design.label[-1]], r)
            a, t = a + da, t + dt
        method = r.design.block if r.design.label.endswith("1") else ""
        lines.append(_line(method, r, cell))
    return lines, (a, t)


def score_text(score: dict[str, tuple[int, int]]) -> str:
    return "Trend agreement (steps × metrics that agree / comparable): " + ", ".join(
        f"{name} {a}/{t}" for name, (a, t) in score.items()) + "."


def plain_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A markdown table (first column left-aligned, the rest right-aligned)."""
    return ["| " + " | ".join(header) + " |", "| --- |" + " ---: |" * (len(header) - 1),
            *("| " + " | ".join(r) + " |" for r in rows)]
