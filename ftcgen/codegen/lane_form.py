"""Right-hand sides in lane form: one loop over the runs of a group per block, calls apart.

The C plant twin integrates ``<NAME>_SIM_LANES`` runs side by side, every number
stored per lane (``x->v[i][l]``, ``g->s[j][l]``). A block of call-free
assignments becomes one loop over all lanes, which the compiler can turn into
SIMD code (each lane's IEEE operations unchanged: no FMA under
``-ffp-contract=off``, so a lane computes exactly what the scalar code computed).
A libm call (``tanh``, ``sin``, ``pow``, ...) cannot be vectorised without
changing its result, so each is taken out of its expression into its own loop
over the lanes that hold a run, its arguments and result in per-lane temporaries
(``fa<k>_<i>``, ``fc<k>``); a lane without a run copies the first argument instead
(finite, never read back). Taking a call out of its expression changes no
operation: the expression then reads the same double from a temporary.

Input is C text whose names are already lane-indexed (``... [l]``); only our own
printers produce it, so a call is exactly an identifier followed by ``(``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Sequence

INLINE_CALLS = frozenset({"fabs", "copysign"})  # compiled to bit operations: they stay in the loop
_CALL = re.compile(r"\b([A-Za-z_]\w*)\(")
_TEMP = re.compile(r"\b((?:t|fc|fa)\d+(?:_\d+)?)\[l\]")
_SIMPLE = re.compile(r"^(?:[A-Za-z_][\w>-]*(?:\[\w+\])+|-?[0-9][0-9.]*(?:e[+-]?[0-9]+)?)$")  # a lane load or a literal


@dataclass(frozen=True)
class _Item:
    call: bool
    target: str  # e.g. "fc0[l]", "t3[l]", "dx->v[1][l]"
    rhs: str
    pad: str = ""  # call items: what a lane without a run stores instead

    @property
    def reads(self) -> frozenset[str]:
        return frozenset(_TEMP.findall(self.rhs))

    @property
    def writes(self) -> str:
        m = _TEMP.fullmatch(self.target)
        return m.group(1) if m else ""


def _close(text: str, start: int) -> int:
    """Index of the ``)`` matching the ``(`` at ``start``."""
    depth = 0
    for i in range(start, len(text)):
        depth += {"(": 1, ")": -1}.get(text[i], 0)
        if depth == 0:
            return i
    raise ValueError(f"unbalanced parentheses in {text!r}")


def _split_args(text: str) -> list[str]:
    """Top-level comma-separated arguments of a call's argument text."""
    args, depth, last = [], 0, 0
    for i, ch in enumerate(text):
        depth += {"(": 1, ")": -1}.get(ch, 0)
        if ch == "," and depth == 0:
            args.append(text[last:i].strip())
            last = i + 1
    args.append(text[last:].strip())
    return args


def _innermost(text: str) -> tuple[int, int, str, str] | None:
    """(start, end, function, argument text) of the first call whose arguments contain no other call."""
    for m in _CALL.finditer(text):
        if m.group(1) in INLINE_CALLS:
            continue
        end = _close(text, m.end() - 1)
        inner = text[m.end():end]
        if not any(c.group(1) not in INLINE_CALLS for c in _CALL.finditer(inner)):
            return m.start(), end + 1, m.group(1), inner
    return None


def _extract(target: str, rhs: str, counter: list[int]) -> list[_Item]:
    """The assignment ``target = rhs`` as items: argument temporaries, calls, then what is left."""
    items: list[_Item] = []
    while (found := _innermost(rhs)) is not None:
        start, end, func, inner = found
        k = counter[0]
        counter[0] += 1
        args = []
        for i, arg in enumerate(_split_args(inner)):
            if _SIMPLE.match(arg):
                args.append(arg)
            else:
                items.append(_Item(False, f"fa{k}_{i}[l]", arg))
                args.append(f"fa{k}_{i}[l]")
        items.append(_Item(True, f"fc{k}[l]", f"{func}({', '.join(args)})", args[0]))
        rhs = rhs[:start] + f"fc{k}[l]" + rhs[end:]
    items.append(_Item(False, target, rhs))
    return items


def _segments(items: Sequence[_Item]) -> list[tuple[bool, list[_Item]]]:
    """Alternate call-free and call blocks, each taking every item whose temporaries are ready.

    Every temporary is assigned once, so moving an item ahead of another that it does
    not read changes no value; fewer blocks mean fewer passes over the lanes.
    """
    ready: set[str] = set()
    left = list(items)
    out: list[tuple[bool, list[_Item]]] = []
    call, idle = False, 0
    while left:
        block: list[_Item] = []
        for it in list(left):
            if it.call == call and it.reads <= ready:
                block.append(it)
                left.remove(it)
                if it.writes:
                    ready.add(it.writes)
        if block:
            out.append((call, block))
            idle = 0
        elif (idle := idle + 1) == 2:
            raise ValueError(f"lane block: {left[0].target} reads a temporary that nothing writes")
        call = not call
    return out


def lane_block(assignments: Sequence[tuple[str, str]], lanes: str, active: str) -> tuple[str, ...]:
    """C lines computing ``assignments`` (target, lane-indexed C expression) over ``lanes`` lanes.

    ``active`` names the count of lanes that hold a run (the calls' bound). The lines
    declare their own temporaries and ``l``.
    """
    counter = [0]
    items = [it for target, rhs in assignments for it in _extract(target, rhs, counter)]
    temps = sorted({it.writes for it in items if it.writes}, key=_temp_key)
    lines = [f"double {', '.join(f'{t}[{lanes}]' for t in temps)};"] if temps else []
    lines.append("size_t l;")
    for call, block in _segments(items):
        if call:
            lines += [f"for (l = 0; l < {active}; ++l) {{", *(f"    {it.target} = {it.rhs};" for it in block), "}"]
            lines += [f"for (l = {active}; l < {lanes}; ++l) {{ /* no run in this lane: no call */",
                      *(f"    {it.target} = {it.pad};" for it in block), "}"]
        else:
            lines += [f"for (l = 0; l < {lanes}; ++l) {{", *(f"    {it.target} = {it.rhs};" for it in block), "}"]
    return tuple(lines)


def _temp_key(name: str) -> tuple[str, int, int]:
    m = re.fullmatch(r"([a-z]+)(\d+)(?:_(\d+))?", name)
    assert m is not None
    return m.group(1), int(m.group(2)), int(m.group(3) or 0)
