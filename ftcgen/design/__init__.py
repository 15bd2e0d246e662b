"""Design analysis: takes a model and gives a verdict on its gains. ``linear`` holds the
linear loop (continuous and ZOH closed loops, lowest stable rate), ``finite_time`` the
finite-time convergence of the homogeneous loop; ``check`` applies them at the operating
point of SPEC Sec. 8 and gives the :class:`~ftcgen.design.check.DesignReport` of ``ftcgen check``.
"""
