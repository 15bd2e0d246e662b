"""Render lowered units through the Jinja2 templates (no SymPy here).

``ftcgen.pipeline.emit`` is the only caller: every file and build fragment a model
yields is rendered here, once, from the :class:`~ftcgen.codegen.cunit.CUnit` (and the
plant twin's :class:`~ftcgen.codegen.lower_plant.PlantUnit`) it was lowered to.
"""

from __future__ import annotations

from typing import Protocol

import jinja2

from ftcgen.codegen.cunit import CUnit
from ftcgen.util.resources import template_dir


class PlantTwin(Protocol):
    """What the renderer needs to name the plant twin's files (``lower_plant.PlantUnit``; that module
    imports SymPy, which the renderer must not, not even for a type)."""

    @property
    def name(self) -> str: ...

    @property
    def sim_header(self) -> str: ...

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


def render_plant(plant: PlantTwin) -> dict[str, str]:
    """File name -> text of the plant twin: ``<name>_sim.h`` and ``<name>_sim.c``."""
    env = environment()
    return {plant.sim_header: env.get_template("plant.h.jinja").render(plant=plant),
            f"{plant.name}_sim.c": env.get_template("plant.c.jinja").render(plant=plant)}


def render_cdef(unit: CUnit) -> str:
    """The controller's declarations for cffi (the host bench's build fragment)."""
    return environment().get_template("cffi_cdef.h.jinja").render(unit=unit)


def render_plant_cdef(plant: PlantTwin) -> str:
    """The plant twin's declarations for cffi (the batch module's build fragment)."""
    return environment().get_template("plant_cdef.h.jinja").render(plant=plant)
