"""Lower the reference jet r_0..r_n (SPEC Sec. 4 time base) to C statements.

sin/cos of omega t + b get an exact phase: tick times a 128-bit increment in
integer arithmetic. With ``controller.trig: recurrence`` sin/cos are evaluated
only every ``reanchor_ticks`` = N ticks, at the anchor tick (a multiple of N), and
stored in the instance; in between, the angle-addition formula with a table of
cos(j omega/rate), sin(j omega/rate), j < N, gives the pair at anchor + j with a
few roundings that do not accumulate, so no trigonometry runs per tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mpmath
import sympy as sp

from ftcgen.codegen.printer import ScalarCPrinter, statements
from ftcgen.symbolic.derive import Phase, SymbolicSystem
from ftcgen.model import T, ReferenceKind, Scalar, Trig
from ftcgen.symbolic.schedule import schedule

PHASE_BITS = {Scalar.DOUBLE: 53, Scalar.FLOAT: 24}


@dataclass(frozen=True)
class ReferenceC:
    body: tuple[str, ...]  # fills r[0..n] from c (tick, r or the rotation state)
    support: tuple[str, ...]  # static helpers the phase needs
    fields: tuple[str, ...]  # extra members of <name>_ctrl (rotation state)
    anchor: tuple[str, ...]  # sets the rotation state from c->tick exactly
    advance: tuple[str, ...]  # moves the rotation state one tick on
    operation_count: int


def lower_reference(system: SymbolicSystem, values: dict[sp.Symbol, sp.Float]) -> ReferenceC:
    model = system.model
    c = model.controller
    options = model.codegen
    scalar, name, n = options.scalar, model.name, model.n
    ctype = f"{name}_real"
    targets = [f"r[{j}]" for j in range(n + 1)]
    if model.reference.kind is ReferenceKind.EXTERNAL:
        body = tuple(f"{t} = c->r[{j}];" for j, t in enumerate(targets))
        return ReferenceC(body, (), (), ("(void)c;",), ("(void)c;",), 0)
    printer = ScalarCPrinter(scalar, {T: "t"})
    rotating = options.trig is Trig.RECURRENCE and bool(system.phases)
    outputs = system.reference
    defs = system.reference_defs
    if rotating:
        carried = {}
        for k, ph in enumerate(system.phases):
            s_k, c_k = sp.Symbol(f"rot_s{k}"), sp.Symbol(f"rot_c{k}")
            carried[sp.sin(ph.symbol)], carried[sp.cos(ph.symbol)] = s_k, c_k
            printer.names[s_k], printer.names[c_k] = f"rs{k}", f"rc{k}"
        defs = tuple((s, e.xreplace(carried)) for s, e in defs)
        outputs = tuple(e.xreplace(carried) for e in outputs)
    sched = schedule(defs, outputs, values, options.cse)
    used = set().union(*(e.free_symbols for _, e in sched.assignments), *(e.free_symbols for e in sched.outputs))
    lines: list[str] = []
    if T in used or (not rotating and any(ph.symbol in used for ph in system.phases)):
        lines.append("const uint64_t tick = c->tick;")
    elif not rotating:
        lines.append("(void)c;  /* constant reference */")
    if T in used:
        rate = c.rate_hz
        # Whole seconds and the tick within the second, each exact, then converted (MISRA 10.8).
        lines += [
            f"const uint64_t seconds = tick / {rate}u;",
            f"const uint64_t within = tick % {rate}u;",
            f"const {ctype} t = ({ctype})seconds + ({ctype})within * {printer.literal(1.0 / rate)};",
        ]
    if not rotating:
        for k, ph in enumerate(system.phases):
            if ph.symbol in used:
                printer.names[ph.symbol] = f"th{k}"
                lines.extend(_phase_lines(k, ph, values, c.rate_hz, scalar, printer, name))
    else:
        lines.append(f"const uint64_t j = c->tick & {options.reanchor_ticks - 1}u; /* ticks since the anchor */")
        for k in range(len(system.phases)):
            # sin/cos(anchor + j delta) by angle addition: a few roundings, never accumulated.
            lines += [
                f"const {ctype} rs{k} = c->rot_s[{k}] * {name}_rot_cos{k}[j] + c->rot_c[{k}] * {name}_rot_sin{k}[j];",
                f"const {ctype} rc{k} = c->rot_c[{k}] * {name}_rot_cos{k}[j] - c->rot_s[{k}] * {name}_rot_sin{k}[j];",
            ]
    lines.extend(statements(sched, printer, targets, ctype))
    support = _mulhi64(name) if system.phases else ()
    if not rotating:
        return ReferenceC(tuple(lines), support, (), ("(void)c;",), ("(void)c;",), sched.operation_count())
    anchor, advance, fields, tables = _rotation(system, values, printer, name)
    return ReferenceC(tuple(lines), support + tables, fields, anchor, advance, sched.operation_count())


def _rotation(
    system: SymbolicSystem, values: dict[sp.Symbol, sp.Float], printer: ScalarCPrinter, name: str
) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    """Anchor (exact sin/cos at the last multiple of N), advance, state fields, angle tables."""
    c = system.model.controller
    count, span = len(system.phases), system.model.codegen.reanchor_ticks
    ctype = f"{name}_real"
    sin_f, cos_f = printer.func("sin"), printer.func("cos")
    anchor = [f"const uint64_t tick = c->tick & ~(uint64_t){span - 1}u; /* the anchor tick */"]
    advance = [f"if ((c->tick & {span - 1}u) == 0u) {{", f"    {name}_anchor(c);", "}"]
    tables: list[str] = []
    for k, ph in enumerate(system.phases):
        printer.names[ph.symbol] = f"th{k}"
        anchor += _phase_lines(k, ph, values, c.rate_hz, system.model.codegen.scalar, printer, name)
        anchor += [f"c->rot_s[{k}] = {sin_f}(th{k});", f"c->rot_c[{k}] = {cos_f}(th{k});"]
        with mpmath.workdps(40):
            delta = mpmath.mpf(float(ph.omega.xreplace(values))) / c.rate_hz
            cosines = [printer.literal(float(mpmath.cos(j * delta))) for j in range(span)]
            sines = [printer.literal(float(mpmath.sin(j * delta))) for j in range(span)]
        for kind, column in (("cos", cosines), ("sin", sines)):
            tables.append(f"static const {ctype} {name}_rot_{kind}{k}[{span}] = {{")
            tables += ["    " + ", ".join(column[i:i + 4]) + "," for i in range(0, span, 4)]
            tables.append("};")
    fields = (f"{ctype} rot_s[{count}], rot_c[{count}]; /* sin, cos of each reference phase at the anchor */",)
    return tuple(anchor), tuple(advance), fields, tuple(tables)


def _phase_lines(
    k: int, ph: Phase, values: dict[sp.Symbol, sp.Float], rate: int, scalar: Scalar, printer: ScalarCPrinter,
    prefix: str,
) -> list[str]:
    """theta = omega t + b with the phase in turns as an exact 64-bit fraction.

    The increment per tick is round(omega / (2 pi rate) 2^128), split in two
    64-bit words; tick * increment / 2^64 modulo 2^64 is then exact integer
    arithmetic but for the truncated low word (< 2^-64 turn, not accumulating), so
    the phase is exact to 1e-18 rad after any uptime, whatever the scalar type;
    only its top bits are converted to floating point.
    """
    omega = float(ph.omega.xreplace(values))
    offset = ph.offset.xreplace(values)
    with mpmath.workdps(80):
        turns = mpmath.mpf(omega) / (2 * mpmath.pi * rate)
        increment = int(mpmath.nint(turns * mpmath.mpf(2) ** 128)) % 2**128
    hi, lo = increment >> 64, increment & (2**64 - 1)
    bits = PHASE_BITS[scalar]
    scale = printer.literal(2 * math.pi / 2**bits)  # power-of-two scaling: exact
    text = f"({prefix}_real)top{k} * {scale}"
    if not offset.is_zero:
        text += f" + {printer.doprint(offset)}"
    return [
        f"const uint64_t ph{k} = tick * UINT64_C(0x{hi:016x}) + {prefix}_mulhi64(tick, UINT64_C(0x{lo:016x}));",
        f"const uint64_t top{k} = ph{k} >> {64 - bits};",
        f"const {prefix}_real th{k} = {text};",
    ]


def _mulhi64(prefix: str) -> tuple[str, ...]:
    return (
        "/* High 64 bits of the 128-bit product a * b, in portable C99. */",
        f"static uint64_t {prefix}_mulhi64(uint64_t a, uint64_t b)",
        "{",
        "    const uint64_t a_lo = a & 0xffffffffu, a_hi = a >> 32;",
        "    const uint64_t b_lo = b & 0xffffffffu, b_hi = b >> 32;",
        "    const uint64_t lo_lo = a_lo * b_lo, hi_lo = a_hi * b_lo;",
        "    const uint64_t lo_hi = a_lo * b_hi, hi_hi = a_hi * b_hi;",
        "    const uint64_t cross = (lo_lo >> 32) + (hi_lo & 0xffffffffu) + lo_hi; /* < 2^64 */",
        "    return hi_hi + (hi_lo >> 32) + (cross >> 32);",
        "}",
    )
