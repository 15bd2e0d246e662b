"""Render a :class:`~ftcgen.codegen.cunit.CUnit` through the Jinja2 templates (no SymPy here)."""

from __future__ import annotations

import jinja2

from ftcgen.codegen.cunit import CUnit
from ftcgen.codegen.resources import template_dir
OUTPUTS = {
    "controller.h.jinja": "{name}.h",
    "controller.c.jinja": "{name}.c",
    "controller.cmake.jinja": "{name}.cmake",  # static library target <name>_ctrl
    "controller.mk.jinja": "{name}.mk",        # Make fragment: <NAME>_SRCS, _INC, _LDLIBS ...
}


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


