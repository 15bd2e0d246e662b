"""Readers shared by the YAML validation stages: each checks one value and names its key path."""

from __future__ import annotations

import difflib
import keyword
import math
import re
from typing import Any, Iterable, Sequence

from ftcgen.errors import InputError, raise_all, shown
from ftcgen.frontend import cnames
from ftcgen.frontend.expr import FUNCTIONS, numeric_value, parse_expression

C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary".split()
)
# Names the emitted C or its headers already use; a model name equal to one would collide.
C_RESERVED = frozenset("NULL EOF errno math stdint uint64_t int64_t main".split())
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
MAX_NAME = 40
MAX_LISTED = 8  # a list of valid keys or values is shown only up to this many entries


def mapping(value: Any, path: str, required: Sequence[str], optional: Sequence[str]) -> dict[str, Any]:
    """``value`` as a mapping with every ``required`` key and no key outside both lists.

    Every unknown and missing key is reported at once (``errors.InputErrors``).
    """
    where = path or "(top level)"
    if not isinstance(value, dict):
        raise InputError(where, f"expected a mapping, got {kind(value)}")
    raise_all(key_problems(value, path, required, optional))
    return value


def key_problems(value: dict[Any, Any], path: str, required: Sequence[str], optional: Sequence[str],
                 what: str = "key") -> list[InputError]:
    """Unknown keys (in file order), then missing ones (in declared order), one error each."""
    allowed = [*required, *(k for k in optional if k not in required)]
    problems = [InputError(join(path, key), unknown(key, allowed, what))
                for key in value if not isinstance(key, str) or key not in allowed]
    problems += [InputError(join(path, key), "missing") for key in required if key not in value]
    return problems


def unknown(key: object, allowed: Sequence[str], what: str = "key") -> str:
    """``unknown key``, with "did you mean" for a near miss, else the valid names when they are few."""
    return f"unknown {what}{suggestion(key, allowed)}"


def suggestion(given: object, allowed: Iterable[str]) -> str:
    """``; did you mean 'tau'?`` for a near miss, else ``; expected one of a, b`` when short, else ''."""
    options = list(allowed)
    if isinstance(given, str):
        near = difflib.get_close_matches(given, options, n=1, cutoff=0.6)
        if not near:  # a case slip ("Tau") is a near miss too
            near = [o for o in options if o.lower() == given.lower()][:1]
        if near:
            return f"; did you mean {near[0]!r}?"
    if not options:
        return "; there are none to give here"
    if len(options) <= MAX_LISTED:
        return f"; expected one of {', '.join(options)}"
    return ""


def join(path: str, key: object) -> str:
    """``path.key``; the key as text (the error line escapes and shortens it)."""
    text = str(key) if key != "" else "''"
    return f"{path}.{text}" if path else text


def kind(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "a list", dict: "a mapping"}.get(type(value), type(value).__name__)


def identifier(value: Any, path: str) -> str:
    if not isinstance(value, str):
        raise InputError(path, f"expected a name, got {kind(value)}")
    if not _IDENT.match(value):
        raise InputError(path, f"{value!r} is not a C identifier (letters, digits, _; starting with a letter)")
    if len(value) > MAX_NAME:
        raise InputError(path, f"{value!r} is longer than {MAX_NAME} characters")
    if value in C_KEYWORDS or value in C_RESERVED:
        raise InputError(path, f"{value!r} is a C keyword or reserved name")
    if keyword.iskeyword(value) or value in FUNCTIONS or value == "t":
        raise InputError(path, f"{value!r} is reserved (a keyword, a function name or the time t)")
    return value


def real_number(value: Any, path: str) -> float:
    """A finite real: a YAML number or a constant expression string such as ``1e-3`` or ``sqrt(2)/2``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise InputError(path, f"expected a number, got {kind(value)}")
    expr = parse_expression(value, {}, path)
    number = numeric_value(expr)
    if not math.isfinite(number):
        raise InputError(path, f"non-finite number {shown(value)}")
    return number


def whole_number(value: Any, path: str, low: int, high: int, what: str) -> int:
    """A whole number in ``low..high``, also when written ``1e3``, ``1000.0`` or ``"1e3"``."""
    problem = f"must be {what}, got {shown(value)}"
    if isinstance(value, bool):
        raise InputError(path, problem)
    if isinstance(value, int):
        number = value
    else:
        try:
            real = real_number(value, path)
        except InputError:
            raise InputError(path, problem) from None
        if not real.is_integer():
            raise InputError(path, problem)
        number = int(real)
    if not low <= number <= high:
        raise InputError(path, problem)
    return number


def number_list(value: Any, path: str, length: int | None = None) -> tuple[float, ...]:
    if not isinstance(value, list):
        raise InputError(path, f"expected a list of numbers, got {kind(value)}")
    if length is not None and len(value) != length:
        raise InputError(path, f"expected {length} values (one per state), got {len(value)}")
    return tuple(real_number(v, f"{path}[{i}]") for i, v in enumerate(value))


def enum_value(value: Any, kind: type, path: str) -> Any:
    options = [m.value for m in kind]  # type: ignore[attr-defined]
    if value not in options:
        near = suggestion(value, options) if isinstance(value, str) else ""
        hint = near if near.startswith("; did") else ""
        raise InputError(path, f"must be one of {' | '.join(options)}, got {shown(value)}{hint}")
    return kind(value)


_MODEL_NAME = re.compile(r"[a-z][a-z0-9]*(?:_[a-z0-9]+)*\Z")


def model_name(value: Any, path: str) -> str:
    """The model ``name``: the prefix of every emitted symbol, macro, include guard and file (docs/c-api.md).

    The rule (docs/model-format.md, the `name` rule), so that no model's output can clash with C or
    with another model's output in one firmware:
    - lowercase letters, digits and single underscores between them, starting with a
      letter: the upper-case macro prefix is then a one-to-one image of the name;
    - not a C keyword, a C standard library identifier or a standard header's basename,
      and no prefix C99 reserves for future library use (``str``/``mem``/``is``/``to`` +
      letter, ``E`` + letter or digit as a macro, ``SIG``, ``LC_``, ``int..._t``, ...);
    - no ``_``-separated segment equal to the first word of a suffix ftcgen appends
      (``cnames.SUFFIX_WORDS``: init, set, step, params, ctrl, sim, ...). Every emitted
      identifier is ``<name>_<suffix>``; if ``a_x = b_y`` for names a != b, one name, say
      b, extends the other, b = a_w..., and the first word of x is a segment of b.
    """
    name = identifier(value, path)
    if not _MODEL_NAME.match(name):
        raise InputError(path, f"{name!r} must be lowercase letters and digits, with single underscores "
                               "between them (the macro prefix is its upper case)")
    if name in cnames.KEYWORDS or name in cnames.LIBRARY or name in cnames.HEADERS:
        raise InputError(path, f"{name!r} is a C keyword, a C standard library name or a standard header")
    for pattern, family in cnames.RESERVED_PREFIXES:
        if pattern.match(name):
            raise InputError(path, f"{name!r} starts with a prefix C reserves: {family}")
    clash = [s for s in name.split("_") if s in cnames.SUFFIX_WORDS]
    if clash:
        raise InputError(path, f"{name!r} has the segment {clash[0]!r}, the first word of an emitted suffix "
                               f"(e.g. {name}_... could equal another model's output)")
    return name
