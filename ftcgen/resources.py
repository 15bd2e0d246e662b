"""Where the shipped data files (templates, C fragments) are."""

from __future__ import annotations

from pathlib import Path

# Installed wheels carry the templates inside the package; a checkout has them at the top.
_CANDIDATES = (Path(__file__).parent / "templates", Path(__file__).parent.parent / "templates")


def template_dir() -> Path:
    for candidate in _CANDIDATES:
        if (candidate / "controller.c.jinja").is_file():
            return candidate
    raise FileNotFoundError("ftcgen templates not found (broken installation)")
