"""ftcgen: finite-time tracking controllers from a YAML plant model to verified C99.

Pipeline (data flows one way)::

    YAML --frontend--> Model --symbolic--> SymbolicSystem --codegen--> CUnit --render--> files

The public Python API (:mod:`ftcgen.api`) is re-exported here: ``ftcgen.load``,
``loads``, ``from_dict``, ``generate``, ``check``, ``simulate``, ``design``,
``linearize``, ``sweep``; bad input raises ``ftcgen.InputError``. It is imported
on first use, so that ``import ftcgen.codegen.render`` stays free of SymPy.
"""

from __future__ import annotations

TYPE_CHECKING = False  # typing costs ~30 ms at start-up, in which a signal would still be Python's (ftcgen.entry)
if TYPE_CHECKING:
    from typing import Any

from ftcgen.version import __version__

_API = ("InputError", "Model", "DesignReport", "Design", "Simulation", "LinearSystem", "Verdict", "load", "loads", "from_dict",
        "generate", "check", "simulate", "design", "linearize", "sweep")
__all__ = ["__version__", *_API]


def __getattr__(name: str) -> Any:
    if name in _API:
        from ftcgen import api

        return getattr(api, name)
    raise AttributeError(f"module 'ftcgen' has no attribute {name!r}")
