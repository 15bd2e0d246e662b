"""Code generation: takes a :class:`~ftcgen.symbolic.derive.SymbolicSystem` (and, for the
bench's true plant, the model's ``simulation:`` section) and gives C text. Lowering makes
every C string with one printer (``printer``) into plain records (``CUnit``, ``PlantUnit``);
``render`` pours them through the Jinja2 templates of ``templates/`` and imports no SymPy;
``writer`` puts the files in place all-or-nothing. Nothing here runs a simulation.
"""
