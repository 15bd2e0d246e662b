#!/usr/bin/env python3
"""`make firmware-check`: install the missing Debian packages when allowed, then run the
firmware tests (tests/firmware/). Extra arguments go to pytest.

Without root or passwordless sudo nothing is installed; the tests then skip with a
message naming the missing package, or fail under CI=true.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from ftcgen.firmware import toolchain

ROOT = Path(__file__).resolve().parent.parent


def _may_install() -> bool:
    if os.geteuid() == 0:
        return True
    return shutil.which("sudo") is not None and subprocess.run(
        ["sudo", "-n", "true"], capture_output=True, check=False).returncode == 0


def main(argv: list[str]) -> int:
    missing = toolchain.missing_packages(toolchain.CHECK_TOOLS)
    if missing and _may_install():
        print("firmware-check: installing " + " ".join(missing), flush=True)
        try:
            toolchain.install_missing(missing)
        except toolchain.FirmwareError as exc:
            print(f"firmware-check: installation failed: {exc}", file=sys.stderr)
    elif missing:
        print("firmware-check: not root and no sudo; missing Debian package(s): " + " ".join(missing),
              file=sys.stderr)
    return subprocess.call([sys.executable, "-m", "pytest", "tests/firmware", *argv], cwd=ROOT)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
