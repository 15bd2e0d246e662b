"""ftcgen: finite-time tracking controllers from a YAML plant model to verified C99.

Pipeline (data flows one way)::

    YAML --frontend--> Model --symbolic--> SymbolicSystem --codegen--> CUnit --render--> files

The public Python API (:mod:`ftcgen.api`) is re-exported here: ``ftcgen.load``, ``loads``,
``from_dict``, ``generate``, ``check``, ``simulate``, ``design``, ``linearize``, ``sweep``,
``montecarlo``, ``report``, ``html_report``, ``init``, ``schema``; bad input raises
``ftcgen.InputError``. It is imported on first use, so that ``import ftcgen.codegen.render``
stays free of SymPy; ``dir(ftcgen)`` lists it.
"""

TYPE_CHECKING = False  # typing costs ~30 ms at start-up, in which a signal would still be Python's (ftcgen.entry)

from ftcgen.version import __version__

if TYPE_CHECKING:  # what the names below are, for type checkers (at run time: ``__getattr__``)
    from ftcgen.api import (CheckFailed, Design, DesignReport, InputError, LinearSystem, Model, MonteCarlo,
                            Simulation, SweepResult, Verdict, check, design, from_dict, generate, html_report, init,
                            linearize, load, loads, montecarlo, report, schema, simulate, sweep)

del TYPE_CHECKING  # only the public names below are the module's

__all__ = ["__version__", "InputError", "CheckFailed", "Model", "DesignReport", "Design", "Simulation",
           "LinearSystem", "Verdict", "SweepResult", "MonteCarlo", "load", "loads", "from_dict", "generate",
           "check", "simulate", "design", "linearize", "sweep", "montecarlo", "report", "html_report", "init",
           "schema"]


def __getattr__(name: str) -> object:
    if name in __all__:
        from ftcgen import api

        return getattr(api, name)
    raise AttributeError(f"module 'ftcgen' has no attribute {name!r}")


def __dir__() -> list[str]:
    return list(__all__)
