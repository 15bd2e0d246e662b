#!/usr/bin/env python3
"""Rewrite generated/REPORT.md (the Cortex-M4F resource report of sea.yaml).

    python tools/regen_report.py [MODEL] [OUT]     # defaults: sea.yaml generated/REPORT.md
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # also works from a checkout without `pip install -e`

from ftcgen.report import write_report  # noqa: E402


def main(argv: list[str]) -> int:
    model = argv[0] if argv else str(ROOT / "sea.yaml")
    out = argv[1] if len(argv) > 1 else str(ROOT / "generated" / "REPORT.md")
    print(write_report(model, out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
