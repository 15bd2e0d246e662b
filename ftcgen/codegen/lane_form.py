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

The calls are taken out while the SymPy expressions are printed
(:class:`ftcgen.codegen.printer.LaneCalls`); this module orders the resulting
items into blocks and writes the loops as statement nodes.
"""

from __future__ import annotations

from typing import Sequence

from ftcgen.codegen.printer import Assign, Declare, For, LaneCalls, LaneItem, Stmt, Temp

_NO_RUN = "no run in this lane: no call"


def _segments(items: Sequence[LaneItem]) -> list[tuple[bool, list[LaneItem]]]:
    """Alternate call-free and call blocks, each taking every item whose temporaries are ready.

    Every temporary is assigned once, so moving an item ahead of another that it does
    not read changes no value; fewer blocks mean fewer passes over the lanes.
    """
    ready: set[Temp] = set()
    left = list(items)
    out: list[tuple[bool, list[LaneItem]]] = []
    call, idle = False, 0
    while left:
        block: list[LaneItem] = []
        for it in list(left):
            if it.call == call and it.reads <= ready:
                block.append(it)
                left.remove(it)
                if it.writes is not None:
                    ready.add(it.writes)
        if block:
            out.append((call, block))
            idle = 0
        elif (idle := idle + 1) == 2:
            raise ValueError(f"lane block: {left[0].target} reads a temporary that nothing writes")
        call = not call
    return out


def lane_nodes(items: Sequence[LaneItem], lanes: str, active: str) -> tuple[Stmt, ...]:
    """Statements computing ``items`` over ``lanes`` lanes, calls only over the ``active`` ones.

    The statements declare their own temporaries and ``l``.
    """
    temps = sorted({it.writes for it in items if it.writes is not None})
    nodes: list[Stmt] = [Declare("double", tuple(f"{t.name}[{lanes}]" for t in temps))] if temps else []
    nodes.append(Declare("size_t", ("l",)))
    for call, block in _segments(items):
        if call:
            nodes += [For("l", "0", active, tuple(Assign(it.target, it.rhs) for it in block)),
                      For("l", active, lanes, tuple(Assign(it.target, it.pad) for it in block), comment=_NO_RUN)]
        else:
            nodes.append(For("l", "0", lanes, tuple(Assign(it.target, it.rhs) for it in block)))
    return tuple(nodes)


def lane_block(printer: LaneCalls, lanes: str, active: str) -> tuple[str, ...]:
    """The C lines of the assignments printed so far through ``printer`` (:meth:`LaneCalls.assign`)."""
    return printer.lines(lane_nodes(printer.items, lanes, active))
