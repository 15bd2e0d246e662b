"""The one error type a user ever sees: a key path and what is wrong with it."""

from __future__ import annotations


class InputError(Exception):
    """Bad user input, reported as ``<key path>: <problem>`` on one line (exit code 2)."""

    def __init__(self, path: str, problem: str) -> None:
        self.path = path
        self.problem = problem
        super().__init__(f"{path}: {problem}" if path else problem)
