"""The one error type a user ever sees, its one-line form, and the budgets that raise it.

An :class:`InputError` is printed as ``<file>: <key path>: <problem>`` on one line
(exit code 2). The line is made safe here, once, whatever the message builders put
in it: every character that is not printable (newline, NUL, ANSI escape, bidi
control) is shown escaped as in ``repr``, and each part is cut to a bounded length
with ``...``. :func:`shown` is how a message embeds a user's value (escaped,
truncated, never expanded beyond a few entries, never converting a huge integer).

The budgets (:data:`LIMITS`) bound the work one input may cause; each has a default,
an environment variable ``FTCGEN_MAX_<NAME>`` and the CLI option ``--limit name=N``
(docs/cli.md, "Limits"). :func:`limit` reads the one in force, :func:`over_limit` builds the
error that names it and how to raise it.
"""

from __future__ import annotations

import decimal
import os
import reprlib
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Iterator

MAX_VALUE_CHARS = 80  # a value or one key of a path as a message shows it
MAX_PATH_CHARS = 200  # a whole key path
MAX_SOURCE_CHARS = 400  # a file name: cut only when absurd, so that the line starts with it
MAX_PROBLEM_CHARS = 240  # the problem part of a line (head and tail are kept)
ELLIPSIS = "..."


def clean(text: str, limit: int = MAX_VALUE_CHARS) -> str:
    """``text`` with every non-printable character escaped (``\\n``, ``\\x1b``, ...), cut to ``limit``."""
    if not text.isprintable():
        text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
    if len(text) <= limit:
        return text
    tail = max(limit // 4, 1)
    return text[: limit - tail - len(ELLIPSIS)] + ELLIPSIS + text[-tail:]


class _Shown(reprlib.Repr):
    """``repr`` with few entries per container and a short string (``reprlib``), safe on huge ints."""

    def __init__(self) -> None:
        super().__init__()
        self.maxlevel, self.maxlist, self.maxtuple, self.maxdict, self.maxset = 3, 6, 6, 4, 6
        self.maxstring, self.maxother, self.maxlong = MAX_VALUE_CHARS, MAX_VALUE_CHARS, 40

    def repr_int(self, x: int, level: int) -> str:
        if x.bit_length() > 128:  # str() of a very long int is slow, and refused past 4300 digits
            return f"<integer of {x.bit_length()} bits>"
        return super().repr_int(x, level)

    def repr_str(self, x: str, level: int) -> str:
        return super().repr_str(x[: 4 * MAX_VALUE_CHARS], level)


_SHOWN = _Shown()


def shown(value: Any) -> str:
    """A user's value as a message embeds it: ``repr``-like, escaped and at most ~80 characters."""
    try:
        text = _SHOWN.repr(value)
    except Exception:  # an exotic object whose repr fails: its type is enough
        text = f"<{type(value).__name__}>"
    return clean(text)


class InputError(Exception):
    """Bad user input, reported as ``<file>: <key path>: <problem>`` on one line (exit code 2).

    ``path`` is the key path (``controller.tau``), a flag (``--grid controller.tau``) or a
    stage (``derivation``); ``source`` the file name, added by whoever knows it (``at``).
    """

    def __init__(self, path: str, problem: str, source: str = "") -> None:
        self.path = path
        self.problem = problem
        self.source = source
        super().__init__(path, problem, source)

    def at(self, source: str) -> "InputError":
        """This error with ``source`` as its file name, unless it already names one."""
        return self if self.source or not source else type(self)(self.path, self.problem, source)

    def line(self) -> str:
        """The one line the user sees; nothing in it is raw control text or unbounded."""
        parts = [clean(self.source, MAX_SOURCE_CHARS)] if self.source else []
        if self.path:
            keys = self.path.split(".") if len(self.path) > MAX_VALUE_CHARS else [self.path]
            parts.append(clean(".".join(clean(k) for k in keys), MAX_PATH_CHARS))
        parts.append(clean(self.problem, MAX_PROBLEM_CHARS))
        return ": ".join(parts)

    def lines(self) -> list[str]:
        """Every line the user sees: one here, one per problem for :class:`InputErrors`."""
        return [self.line()]

    def __str__(self) -> str:
        return self.line()


class InputErrors(InputError):
    """Several independent problems of one file, found in one pass (every missing and unknown key).

    It is the first problem as an :class:`InputError` (``path``, ``problem``, ``line()``),
    so code that knows one error keeps working; :meth:`lines` has one line per problem.
    """

    def __init__(self, errors: "list[InputError] | tuple[InputError, ...]", source: str = "") -> None:
        if not errors:
            raise ValueError("InputErrors needs at least one error")
        self.errors = tuple(e.at(source) for e in errors)
        first = self.errors[0]
        super().__init__(first.path, first.problem, first.source)
        self.args = (self.errors, first.source)  # what pickling passes back to __init__

    def at(self, source: str) -> "InputErrors":
        return self if self.source or not source else InputErrors(list(self.errors), source)

    def lines(self) -> list[str]:
        return [e.line() for e in self.errors]

    def __str__(self) -> str:
        return "\n".join(self.lines())


MAX_REPORTED = 20  # lines of one InputErrors: a file of a million unknown keys must not flood the terminal


def raise_all(errors: "list[InputError]") -> None:
    """Raise nothing, the one error, or :class:`InputErrors` of all of them (at most MAX_REPORTED lines)."""
    if len(errors) == 1:
        raise errors[0]
    if len(errors) > MAX_REPORTED:
        rest = len(errors) - MAX_REPORTED + 1
        errors = [*errors[: MAX_REPORTED - 1], InputError("", f"{rest:,} more missing or unknown keys not shown")]
    if errors:
        raise InputErrors(errors)


class CheckFailed(InputError):
    """Not bad input but a result that fails (exit code 1), e.g. a closed loop that diverged; one line too."""


def resource_error(exc: BaseException, path: str) -> InputError | None:
    """The InputError an exception means when the input exhausted a resource, else None (a defect).

    Deep nesting (RecursionError), memory, arithmetic blowing up on the given numbers
    (OverflowError, a decimal error) and Python's limit on converting long integers to
    text are properties of the input, not bugs: they are bad input at ``path``.
    """
    if isinstance(exc, InputError):
        return exc
    if isinstance(exc, RecursionError):
        return InputError(path, "nested too deeply to process (recursion limit)")
    if isinstance(exc, MemoryError):
        return InputError(path, "too large to process (out of memory)")
    if isinstance(exc, (ArithmeticError, decimal.DecimalException)) or _non_finite_linear_algebra(exc):
        return InputError(path, f"arithmetic failed on these numbers ({type(exc).__name__}: {clean(str(exc))})")
    if isinstance(exc, ValueError) and "integer string conversion" in str(exc):
        return InputError(path, "an integer has too many digits")
    return None


@contextmanager
def stage(path: str, source: str = "") -> Iterator[None]:
    """Inside: an InputError gets ``source``; an exhausted resource becomes bad input at ``path``."""
    try:
        yield
    except InputError as exc:
        raise exc.at(source) from None
    except Exception as exc:  # RecursionError and MemoryError are Exceptions too
        mapped = resource_error(exc, path)
        if mapped is None:
            raise
        raise mapped.at(source) from None


class Budget:
    """A count of work against ``limit(name)``; ``spend`` raises the InputError at ``path`` past it."""

    def __init__(self, name: str, path: str) -> None:
        self.name, self.path = name, path
        self.left = limit(name)

    def spend(self, amount: int) -> None:
        self.left -= amount
        if self.left < 0:
            raise over_limit(self.name, self.path)


def _non_finite_linear_algebra(exc: BaseException) -> bool:
    """NumPy/SciPy refusing matrices that overflowed to inf or NaN (from the input's magnitudes)."""
    text = str(exc)
    return (type(exc).__name__ == "LinAlgError" or isinstance(exc, ValueError)) and (
        "infs or NaNs" in text or "inf or nan" in text.lower() or "non-finite" in text)


# ------------------------------------------------------------------ budgets


@dataclass(frozen=True)
class Limit:
    """One budget: ``--limit name=N`` or ``FTCGEN_MAX_<NAME>`` raises it."""

    name: str
    default: int
    what: str

    @property
    def env(self) -> str:
        return "FTCGEN_MAX_" + self.name.upper()


LIMITS: dict[str, Limit] = {lim.name: lim for lim in (
    Limit("file_bytes", 1_000_000, "file size in bytes"),
    Limit("yaml_depth", 64, "YAML nesting depth"),
    Limit("yaml_nodes", 100_000, "YAML values with aliases expanded"),
    Limit("expr_nodes", 4_000, "operations in one expression"),
    Limit("states", 64, "number of states"),
    Limit("derive_ops", 20_000, "derivation work (jet operations)"),
    Limit("sim_steps", 2_000_000, "RK4 steps of one run (ticks x substeps)"),
    Limit("sweep_points", 1_000_000, "sweep grid points"),
    Limit("sweep_steps", 10_000_000_000, "RK4 steps of the sweep (points x ticks x substeps)"),
    Limit("plot_values", 200, "heatmap values per axis"),
)}
_overrides: dict[str, int] = {}


def limit(name: str) -> int:
    """The budget in force: ``--limit``, else ``FTCGEN_MAX_<NAME>``, else the default."""
    lim = LIMITS[name]
    if name in _overrides:
        return _overrides[name]
    text = os.environ.get(lim.env)
    if text is None or not text.strip():
        return lim.default
    return _parse_limit(text, lim.env)


def set_limit(item: str) -> None:
    """Apply ``--limit name=N`` for this process."""
    name, sep, value = item.partition("=")
    name = name.strip()
    if not sep or name not in LIMITS:
        raise InputError("--limit", f"expected name=N with name one of {', '.join(LIMITS)}, got {shown(item)}")
    _overrides[name] = _parse_limit(value, f"--limit {name}")


def reset_limits() -> None:
    """Forget every ``--limit`` (the defaults and environment apply again)."""
    _overrides.clear()


def _parse_limit(text: str, where: str) -> int:
    digits = text.strip().replace("_", "")
    if not digits.isdigit() or len(digits) > 30 or int(digits) < 1:
        raise InputError(where, f"must be a positive whole number, got {shown(text)}")
    return int(digits)


def over_limit(name: str, path: str, count: int | str | None = None, where: str = "") -> InputError:
    """The error of exceeding budget ``name``: what, how much (if known), the limit and how to raise it."""
    lim = LIMITS[name]
    amount = "" if count is None else f": {count:,}" if isinstance(count, int) else f": {count}"
    return InputError(path, f"{lim.what}{where}{amount}, over the limit of {limit(name):,} "
                            f"(raise it with --limit {name}=N or {lim.env})")


def check_limit(name: str, count: int, path: str) -> None:
    """Raise :func:`over_limit` when ``count`` exceeds budget ``name``."""
    if count > limit(name):
        raise over_limit(name, path, count)
