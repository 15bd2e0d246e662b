"""Render a :class:`~ftcgen.lower.CUnit` through the Jinja2 templates (no SymPy here)."""

from __future__ import annotations

from pathlib import Path

import jinja2

from .lower import CUnit

# Installed wheels carry the templates inside the package; a checkout has them at the top.
_CANDIDATES = (Path(__file__).parent / "templates", Path(__file__).parent.parent / "templates")
OUTPUTS = {
    "controller.h.jinja": "{name}.h",
    "controller.c.jinja": "{name}.c",
    "controller.cmake.jinja": "{name}.cmake",  # static library target <name>_ctrl
    "controller.mk.jinja": "{name}.mk",        # Make fragment: <NAME>_SRCS, _INC, _LDLIBS ...
}


def template_dir() -> Path:
    for candidate in _CANDIDATES:
        if (candidate / "controller.c.jinja").is_file():
            return candidate
    raise FileNotFoundError("ftcgen templates not found (broken installation)")


def environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(template_dir())),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )


def render(unit: CUnit) -> dict[str, str]:
    """File name -> text for every output of ``unit``."""
    env = environment()
    context = {"unit": unit}
    return {out.format(name=unit.name): env.get_template(tpl).render(context) for tpl, out in OUTPUTS.items()}


def render_template(template: str, **context: object) -> str:
    """Render one auxiliary template (bench cdef, firmware fragments)."""
    return environment().get_template(template).render(context)


