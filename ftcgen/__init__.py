"""ftcgen: finite-time tracking controllers from a YAML plant model to verified C99.

Pipeline (data flows one way)::

    YAML --parse--> Model --derive--> SymbolicSystem --lower--> CUnit --render--> files
"""

__version__ = "0.1.0"
