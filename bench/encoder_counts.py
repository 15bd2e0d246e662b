#!/usr/bin/env python3
"""Issue 21 item 2: Cortex-M4F cost of the integer-encoder step against the real-valued one.

    python bench/encoder_counts.py [--json OUT]

sea.yaml's closed loop recorded on the host for one reference period, for each estimator
(sea.yaml's difference at 50 Hz, levant at L = 1000 / 10000) and scalar type, twice: with
real positions (``_step_meas``), and with sea's encoders as integer counts
(``sensors.counts_per_unit``: 4096 and 8192 counts per turn), whose counts are replayed
through ``_step_counts`` and whose y through ``_step_meas`` (it rounds y to counts first).
Instructions per step from QEMU's trace (``ftcgen.firmware.meas_cost``), median and worst
over the period; ``_step`` on the same estimate is the law alone.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from ftcgen.firmware import meas_cost
from ftcgen.firmware.worstcase import markdown_table, median_insns
from ftcgen.pipeline import load_model

ROOT = Path(__file__).resolve().parent.parent
SEA = ROOT / "sea.yaml"
COUNTS = "sensors.counts_per_unit={q_l: 651.8986469044033, q_m: 1303.7972938088067}"  # 4096, 8192 a turn
ESTIMATORS = {"difference": (), "levant": ("sensors.estimator=levant", "sensors.cutoff_hz=null",
                                           "sensors.lipschitz={q_l: 1000, q_m: 10000}")}


def measure() -> list[dict[str, object]]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="ftcgen-counts-") as tmp:
        for name, overrides in ESTIMATORS.items():
            for scalar in ("float", "double"):
                real = meas_cost.measure_meas(load_model(SEA, overrides), scalar, Path(tmp) / f"{name}_{scalar}")
                counts = meas_cost.measure_meas(load_model(SEA, (*overrides, COUNTS)), scalar,
                                                Path(tmp) / f"{name}_{scalar}_counts")
                row = {"estimator": name, "scalar": scalar, "ticks": real.ticks,
                       "step_meas_real": [median_insns(real.meas), max(real.meas)],
                       "step_counts": [median_insns(counts.counts), max(counts.counts)],
                       "step_meas_counts": [median_insns(counts.meas), max(counts.meas)],
                       "step": [median_insns(real.step), max(real.step)],
                       "flash_real": real.flash, "flash_counts": counts.flash}
                print(row, file=sys.stderr)
                rows.append(row)
    return rows


def markdown(rows: list[dict[str, object]]) -> list[str]:
    def cell(v: object) -> str:
        median, worst = v  # type: ignore[misc]
        return f"{median} / {worst}"

    body = [[f"{r['estimator']} {r['scalar']}", cell(r["step_meas_real"]), cell(r["step_counts"]),
             cell(r["step_meas_counts"]), cell(r["step"]), f"{r['flash_real']} / {r['flash_counts']}"] for r in rows]
    return markdown_table(["sea.yaml", "`_step_meas`, real y", "`_step_counts`", "`_step_meas`, counts model",
                           "`_step` (law alone)", "flash real / counts (B)"], body)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    rows = measure()
    print("\n".join(["Instructions per step on Cortex-M4F, median / worst over one period:", "", *markdown(rows)]))
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "command": "python bench/encoder_counts.py"}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
