"""Front end: takes the user's YAML text (or an already-loaded tree plus ``--set``
overrides) and gives a frozen :class:`ftcgen.model.Model`. It loads YAML with a safe,
duplicate-rejecting loader, parses every expression through a whitelist over Python's
``ast`` (a file can never run code), and validates every key, type and range, raising
:class:`ftcgen.errors.InputError` with the key path on the first problem. It knows no
algebra beyond building SymPy trees: rules that need the linearisation (the Hurwitz
rule of docs/mathematics.md, the law) are applied by :mod:`ftcgen.symbolic` in ``pipeline.load_model``.
"""
