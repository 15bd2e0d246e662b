"""Design analysis: takes a model and gives a verdict on its gains. ``analysis`` holds the
numerical tools (continuous and ZOH closed loops, lowest stable rate, finite-time
convergence of the homogeneous loop); ``check`` applies them at the operating point of
SPEC Sec. 8 and gives the :class:`~ftcgen.design.check.DesignReport` of ``ftcgen check``.
"""
