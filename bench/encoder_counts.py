#!/usr/bin/env python3
"""Issue 21 item 2: Cortex-M4F cost of the integer-encoder step against the real-valued one.

    python bench/encoder_counts.py [--json OUT]
    python bench/encoder_counts.py --accuracy

sea.yaml's closed loop recorded on the host for one reference period, for each estimator
(sea.yaml's difference at 50 Hz, levant at L = 1000 / 10000) and scalar type, twice: with
real positions (``_step_meas``), and with sea's encoders as integer counts
(``sensors.counts_per_unit``: 4096 and 8192 counts per turn), whose counts are replayed
through ``_step_counts`` and whose y through ``_step_meas`` (it rounds y to counts first).
Instructions per step from QEMU's trace (``ftcgen.firmware.meas_cost``), median and worst
over the period; ``_step`` on the same estimate is the law alone.

``--accuracy`` (host only, seconds): the float link-velocity estimate of a 2 rad/s ramp from
0, 159, 1592 and 15,915 turns, fed as whole counts to ``_step_counts`` and as the same
counts in radians to ``_step_meas`` of the model without counts; the largest error over the
second half of a 1 s run, raw difference and sea.yaml's 50 Hz low-pass.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

from ftcgen.firmware import meas_cost
from ftcgen.firmware.worstcase import markdown_table, median_insns
from ftcgen.pipeline import load_model

ROOT = Path(__file__).resolve().parent.parent
SEA = ROOT / "sea.yaml"
COUNTS = "sensors.counts_per_unit={q_l: 651.8986469044033, q_m: 1303.7972938088067}"  # 4096, 8192 a turn
TURNS = (0, 159, 1592, 15915)
SPEED = 2.0  # rad/s
ESTIMATORS = {"difference": (), "levant": ("sensors.estimator=levant", "sensors.cutoff_hz=null",
                                           "sensors.lipschitz={q_l: 1000, q_m: 10000}")}


def measure() -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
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


def accuracy() -> list[str]:
    """The velocity error against the distance from 0, real positions against counts (markdown lines)."""
    import numpy as np

    from ftcgen.pipeline import HOST_BENCH, emit
    from ftcgen.sim.cbuild import compile_unit
    from ftcgen.sim.estimators import wrap_int32

    per_unit = (4096 / (2 * np.pi), 8192 / (2 * np.pi))
    body = []
    with tempfile.TemporaryDirectory(prefix="ftcgen-counts-") as tmp:
        for cutoff in (0, 50):
            errors: dict[str, list[str]] = {}
            for label, extra in (("real", []), ("counts", [COUNTS])):
                model = load_model(SEA, ["controller.scalar=float", f"sensors.cutoff_hz={cutoff}", *extra])
                module = compile_unit(emit(model, HOST_BENCH), Path(tmp) / f"{label}_{cutoff}")
                for turns in TURNS:
                    ctrl, worst = module.new(), 0.0
                    for k in range(1000):
                        q = SPEED * k / 1000 + turns * 2 * np.pi
                        counts = [round(q * p) for p in per_unit]
                        if extra:
                            ctrl.step_counts([wrap_int32(c) for c in counts])
                        else:
                            ctrl.step_meas([c / p for c, p in zip(counts, per_unit)])
                        worst = max(worst, abs(ctrl.estimate()[1] - SPEED)) if k >= 500 else worst
                    errors.setdefault(label, []).append(f"{worst:.3g}")
            body += [[f"cutoff_hz {cutoff}, {label}", *v] for label, v in errors.items()]
    return markdown_table(["float, 2 rad/s, max abs error (rad/s)", *(f"{t} turns" for t in TURNS)], body)


def markdown(rows: list[dict[str, Any]]) -> list[str]:
    def cell(v: list[int]) -> str:
        return f"{v[0]} / {v[1]}"

    body = [[f"{r['estimator']} {r['scalar']}", cell(r["step_meas_real"]), cell(r["step_counts"]),
             cell(r["step_meas_counts"]), cell(r["step"]), f"{r['flash_real']} / {r['flash_counts']}"] for r in rows]
    return markdown_table(["sea.yaml", "`_step_meas`, real y", "`_step_counts`", "`_step_meas`, counts model",
                           "`_step` (law alone)", "flash real / counts (B)"], body)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path)
    parser.add_argument("--accuracy", action="store_true", help="the velocity error against the turns (host only)")
    args = parser.parse_args()
    if args.accuracy:
        print("\n".join(accuracy()))
        return 0
    rows = measure()
    print("\n".join(["Instructions per step on Cortex-M4F, median / worst over one period:", "", *markdown(rows)]))
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "command": "python bench/encoder_counts.py"}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
