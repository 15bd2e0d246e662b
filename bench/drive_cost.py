#!/usr/bin/env python3
"""Worst-case Cortex-M4F instructions per step with and without the drive features (issue 21 items 4, 6).

For sea.yaml (``--model``), each scalar type and base variant (``libm``: the defaults; ``lean``:
``spow: fast``, ``trig: recurrence``), the step is traced on QEMU exactly as
``bench/worst_case.py`` traces it (``ftcgen.firmware.worstcase``: one reference period of
the host closed loop, then the adversarial inputs) with neither feature, with
``u_rate_limit: 20``, with ``following_error: {limit: 0.05, time: 0.02}`` and with both.
The recorded loop never trips (its |e| stays below 0.01 rad), so these are the costs of a
running loop; instruction counts repeat exactly.

    python bench/drive_cost.py [--model sea.yaml] [--scalar float|double ...] [--base libm|lean ...] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any, Sequence

sys.path.insert(0, str(Path(__file__).resolve().parent))
import worst_case  # noqa: E402 - the bench's own measure(), beside this file

BASES = {"libm": (), "lean": ("controller.spow=fast", "controller.trig=recurrence")}
FEATURES = {"off": (), "rate": ("controller.u_rate_limit=20",),
            "trip": ("controller.following_error={limit: 0.05, time: 0.02}",),
            "both": ("controller.u_rate_limit=20", "controller.following_error={limit: 0.05, time: 0.02}")}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=worst_case.ROOT / "sea.yaml")
    parser.add_argument("--scalar", action="append", choices=("float", "double"))
    parser.add_argument("--base", action="append", choices=tuple(BASES))
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    rows: dict[str, Any] = {}
    print("| scalar | variant | drive | median | worst | flash (B) |\n|---|---|---|---:|---:|---:|")
    for scalar in args.scalar or ["float", "double"]:
        for base in args.base or list(BASES):
            for feature, extra in FEATURES.items():
                key = f"{base}+{feature}"
                worst_case.VARIANTS[key] = (key, (*BASES[base], *extra))
                with tempfile.TemporaryDirectory(prefix="ftcgen-drive-") as tmp:
                    r = worst_case.measure(args.model, scalar, key, Path(tmp))
                rows[f"{scalar} {key}"] = {k: r[k] for k in ("median", "period_max", "worst", "flash")}
                print(f"| {scalar} | {base} | {feature} | {r['median']} | {r['worst']} | {r['flash']} |", flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
