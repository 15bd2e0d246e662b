#!/usr/bin/env python3
"""`make firmware-check`: install the missing Debian packages when allowed, then run the
firmware tests (tests/test_firmware_*.py). Extra arguments go to pytest.

Without root or passwordless sudo nothing is installed; the tests then skip with a
message naming the missing package, or fail under CI=true.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ftcgen import firmware as fw  # noqa: E402


def _may_install() -> bool:
    if os.geteuid() == 0:
        return True
    return shutil.which("sudo") is not None and subprocess.run(
        ["sudo", "-n", "true"], capture_output=True, check=False).returncode == 0


def main(argv: list[str]) -> int:
    missing = fw.missing_packages(fw.CHECK_TOOLS)
    if missing and _may_install():
        print("firmware-check: installing " + " ".join(missing), flush=True)
        try:
            fw.install_missing(missing)
        except fw.FirmwareError as exc:
            print(f"firmware-check: installation failed: {exc}", file=sys.stderr)
    elif missing:
        print("firmware-check: not root and no sudo; missing Debian package(s): " + " ".join(missing),
              file=sys.stderr)
    tests = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "tests").glob("test_firmware_*.py"))
    return subprocess.call([sys.executable, "-m", "pytest", *tests, *argv], cwd=ROOT)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
