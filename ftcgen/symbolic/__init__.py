"""Symbolic stage: takes a :class:`ftcgen.model.Model` and gives the mathematics the
later stages print or check. ``derive`` builds the steady-state generators x*_i and the
feed-forward u* on derivative jets (``jets``; a :class:`~ftcgen.symbolic.derive.SymbolicSystem`);
``weights`` defines the chain weights c_i, G; ``linearize`` gives the Jacobians at the
operating point (``operating``) and the admissibility polynomial of the Hurwitz rule that
``admission`` applies; ``plant`` folds the true plant of the bench, for NumPy and its C
twin alike; ``poly`` holds the polynomial helpers; ``schedule`` turns expressions into an
ordered, CSE-shared list of assignments. No C and no Jinja here.
"""
