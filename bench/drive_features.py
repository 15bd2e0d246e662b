#!/usr/bin/env python3
"""Cortex-M4F cost of each drive feature and of the implicit law, one BENCHMARKS.md section.

Every row is sea.yaml's float step traced on QEMU exactly as ``bench/worst_case.py``
traces it (``ftcgen.firmware.worstcase``: one reference period of the host closed loop,
then the adversarial inputs), on three bases: the defaults (``spow: libm``), ``spow: fast``
and the lean variant (``spow: fast``, ``trig: recurrence``). Each feature is switched on alone, with
the settings below; the recorded loop never trips and never saturates, so these are the
costs of a running loop. The integer-encoder step is ``bench/encoder_counts.py``'s
measurement (``_step_counts`` against ``_step_meas`` over the recorded period).
Instruction counts repeat exactly.

    python bench/drive_features.py [--markdown BENCHMARKS.md] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any, Sequence

sys.path.insert(0, str(Path(__file__).resolve().parent))
import encoder_counts  # noqa: E402 - the bench's own scripts, beside this file
import worst_case  # noqa: E402
from mdsection import put_section  # noqa: E402

from ftcgen.firmware.worstcase import markdown_table  # noqa: E402

BASES = {"libm": (), "fast": ("controller.spow=fast",), "lean": ("controller.spow=fast", "controller.trig=recurrence")}
FEATURES = {
    "none": (),
    "u_rate_limit: 20": ("controller.u_rate_limit=20",),
    "following_error: {limit: 0.05, time: 0.02}": ("controller.following_error={limit: 0.05, time: 0.02}",),
    "disturbance: integral": ("controller.disturbance=integral",),
    "disturbance: observer": ("controller.disturbance=observer",),
    "discretisation: implicit": ("controller.discretisation=implicit",),
}
BEGIN, END = "<!-- drive-features: begin -->", "<!-- drive-features: end -->"
COMMAND = "python bench/drive_features.py --markdown BENCHMARKS.md"


def measure(model: Path) -> dict[str, dict[str, Any]]:
    """(base, feature) -> median, worst and flash of the float step."""
    rows: dict[str, dict[str, Any]] = {}
    for base, base_sets in BASES.items():
        for feature, sets in FEATURES.items():
            key = f"{base} | {feature}"
            worst_case.VARIANTS[key] = (key, (*base_sets, *sets))
            with tempfile.TemporaryDirectory(prefix="ftcgen-drive-") as tmp:
                r = worst_case.measure(model, "float", key, Path(tmp))
            rows[key] = {k: r[k] for k in ("median", "worst", "flash")}
            print(key, rows[key], file=sys.stderr, flush=True)
    return rows


def section(rows: dict[str, dict[str, Any]], counts: list[dict[str, Any]]) -> str:
    body = []
    for base in BASES:
        off = rows[f"{base} | none"]
        for feature in FEATURES:
            r = rows[f"{base} | {feature}"]
            body.append([base, feature, str(r["median"]), str(r["worst"]), f"{r['worst'] / off['worst']:.2f}",
                         str(r["flash"])])
    lines = ["## Drive features and the implicit law: instructions per step", "",
             f"Reproduce: `{COMMAND}`. sea.yaml, `scalar: float`, Cortex-M4F on QEMU, as the worst-case table "
             "above measures it; each feature alone on the defaults (`libm`), on `spow: fast` "
             "and on the lean variant (`spow: fast`, `trig: recurrence`). The ratio is the worst case against the same base without "
             "the feature.", "",
             *markdown_table(["base", "feature", "median", "worst", "worst / none", "flash (B)"], body), "",
             "Integer encoder counts (`sensors.counts_per_unit`, docs/c-api.md): the encoder step over one "
             "recorded reference period, median / worst (`python bench/encoder_counts.py`).", "",
             *encoder_counts.markdown(counts), ""]
    return "\n".join([BEGIN, *lines, END]) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=worst_case.ROOT / "sea.yaml")
    parser.add_argument("--markdown", type=Path)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    rows, counts = measure(args.model), encoder_counts.measure()
    text = section(rows, counts)
    if args.json:
        args.json.write_text(json.dumps({"features": rows, "counts": counts}, indent=1) + "\n")
    if args.markdown:
        put_section(args.markdown, text, BEGIN, END)
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
