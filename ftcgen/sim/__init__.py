"""Simulation bench: takes a model and its generated C and gives closed-loop traces and
metrics. ``cbuild`` compiles the C with cffi; ``plant`` and ``reference`` are the NumPy
true plant and an independent NumPy law; ``closedloop`` runs them tick by tick with the
sensors of ``simulation:``; ``baselines`` are the PD and predictive laws; ``batch`` runs
many closed loops in C (the generated plant twin); ``metrics`` defines the indexes;
``simulate``, ``sweep_grid``/``sweep_run``/``sweep_output`` and ``plots`` are what the CLI calls.
"""
