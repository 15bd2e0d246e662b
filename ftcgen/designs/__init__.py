"""Design analysis and synthesis: takes a model and gives a verdict on its gains, or new gains.

``linear`` holds the linear loop (continuous and ZOH closed loops, lowest stable rate),
``finite_time`` the finite-time convergence of the homogeneous loop; ``check`` applies them
at the operating point of docs/design-and-checks.md and gives the
:class:`~ftcgen.designs.check.DesignReport` of ``ftcgen check``; ``synthesis`` places poles.

The package is ``designs`` (plural) so that the name ``ftcgen.design`` is free for the
public API's function (:func:`ftcgen.api.design`).
"""
