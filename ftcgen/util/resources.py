"""Where the shipped data files are: templates, the firmware harness, the MISRA deviations.

An installed wheel carries them inside the package (see ``pyproject.toml``); a
checkout has them at the repository root, beside the package.
"""

from __future__ import annotations

import os
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent.parent


def _shipped(packaged: str, checkout: str, probe: str) -> Path:
    for candidate in (_PACKAGE / packaged, _PACKAGE.parent / checkout):
        if (candidate / probe).exists():
            return candidate
    raise FileNotFoundError(f"ftcgen data folder {checkout}/ not found (broken installation)")


def template_dir() -> Path:
    return _shipped("templates", "templates", "controller.c.jinja")


def firmware_dir() -> Path:
    """The bare-metal harness; ``FTCGEN_FIRMWARE_DIR`` points elsewhere for a user's own."""
    override = os.environ.get("FTCGEN_FIRMWARE_DIR")
    return Path(override) if override else _shipped("firmware_harness", "firmware", "startup.c")


def misra_doc() -> Path:
    return _shipped("docs", "docs", "misra.md") / "misra.md"
