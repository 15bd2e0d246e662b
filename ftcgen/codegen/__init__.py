"""Code generation: takes a :class:`~ftcgen.symbolic.derive.SymbolicSystem` (and, for the
bench's true plant, ``ftcgen.symbolic.plant``) and gives C text. Lowering makes every C
string with the one printer module (``printer``: literals, expressions, statements) into
plain records (``CUnit``, ``PlantUnit``); ``render`` pours them through the Jinja2
templates of ``templates/`` and imports no SymPy; ``writer`` puts the files in place
all-or-nothing. Nothing here runs a simulation.
"""
