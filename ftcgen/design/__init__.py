"""Design analysis: takes a model and gives a verdict on its gains. ``linear`` holds the
linear loop (continuous and ZOH closed loops, lowest stable rate), ``finite_time`` the
finite-time convergence of the homogeneous loop; ``check`` applies them at the operating
point of docs/design-and-checks.md and gives the :class:`~ftcgen.design.check.DesignReport` of ``ftcgen check``.
"""

import sys
import types
from typing import Any


class _DesignPackage(types.ModuleType):
    """``ftcgen.design`` is this package and, called, the API's ``ftcgen.design(model, ...)``.

    The issue asks for both names; a module object cannot otherwise be both a package
    and a function, and whichever of the two were bound last would win.
    """

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        from ftcgen.design.synthesis import design_gains

        return design_gains(*args, **kwargs)


sys.modules[__name__].__class__ = _DesignPackage
