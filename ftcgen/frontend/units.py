"""Validation of the optional ``units:`` section: a unit per state, input or parameter, and ``time: s``.

A unit is shown in plot labels, printed metrics and reports, never emitted into the C
(the controller's code does not depend on it, byte for byte). It is a short string of
letters, digits, spaces and ``/ * ^ . - ( ) % _`` (plus a few unit symbols: ``°``,
``µ``, ``Ω``); no ``$`` or backslash, so that matplotlib never reads it as mathtext and
no terminal or page sees a control character.
"""

from __future__ import annotations

import re
from typing import Any, Sequence

from ftcgen.errors import InputError, shown
from ftcgen.frontend.readers import join, key_problems, kind
from ftcgen.model import Units

MAX_UNIT = 24
_UNIT = re.compile(r"[A-Za-z0-9 /*^.()%_°µΩ+-]+\Z")
TIME_UNIT = "s"


def unit_names(states: Sequence[str], input_name: str, parameters: Sequence[str]) -> list[str]:
    """The keys ``units:`` accepts, in the order ``init`` and messages list them."""
    return [*states, input_name, *parameters, "time"]


def units_key_problems(value: Any, names: Sequence[str]) -> list[InputError]:
    """Unknown names in ``units:`` (a near miss suggested); nothing if it is not a mapping (parsed later)."""
    return key_problems(value, "units", (), names, "name") if isinstance(value, dict) else []


def parse_units(value: Any, names: Sequence[str]) -> Units:
    path = "units"
    if value is None:
        return Units()
    if not isinstance(value, dict):
        raise InputError(path, f"expected a mapping of name: unit, e.g. {{q: rad, u: N m}}, got {kind(value)}")
    units = {}
    for key, unit in value.items():
        if key not in names:
            raise InputError(join(path, key), "unknown name")  # check_keys reported it with a suggestion
        units[key] = _unit(unit, join(path, key))
    time = units.pop("time", TIME_UNIT)
    if time != TIME_UNIT:
        raise InputError("units.time", f"must be s: ftcgen's time is seconds (rate_hz, duration), got {shown(time)}")
    return Units(of=units, time=time)


def _unit(value: Any, path: str) -> str:
    if not isinstance(value, str):
        raise InputError(path, f"expected a unit as text, e.g. rad or N m, got {kind(value)}")
    text = value.strip()
    if not text or len(value) > MAX_UNIT:
        raise InputError(path, f"a unit is 1..{MAX_UNIT} characters, got {len(value)}")
    if not _UNIT.match(text):
        raise InputError(path, f"{shown(value)}: a unit is letters, digits, spaces and / * ^ . - ( ) % _ ° µ Ω")
    return text
