"""Lower the reference jet r_0..r_n (docs/mathematics.md, the time base) to C statements.

Every sin/cos argument ``omega t + b`` is a phase in turns, kept in the instance as a
fixed-point fraction (``c->ph[k]`` the top 64 bits, ``c->phl[k]`` 64 more in double,
32 in float): ``_init``/``_set_tick`` set it from the tick (tick times the increment
round(omega / (2 pi rate) 2^128) (2^96 in float), plus b / (2 pi) in turns), each step
adds the increment, so the phase stays exact to 2^-64 turn (2^-33 in float, far below
its resolution) after any uptime, and a step does no multiplication for it. (Being
advanced, not recomputed, the phase goes on smoothly across the wrap of the 64-bit tick
counter, 5.8e8 years at 1 kHz, where a recomputed one would restart at the tick-0 phase.) Per tick the phase gives sin/cos by

* ``controller.trig: exact``: the nearest quarter turn from the top bits, the rest
  (|angle| <= pi/4) through libm ``sin``/``cos`` (no argument reduction left for libm),
  and the quadrant's swap and signs;
* ``controller.trig: recurrence``: no libm at all: the top log2(N) bits pick a row of a
  table of sin/cos(2 pi i / N) (N = ``reanchor_ticks``), the rest (|x| <= pi/N) goes
  through short Taylor polynomials whose length is chosen for the scalar type, and one
  angle addition joins them. The work is the same on every tick (no anchor ticks), the
  few roundings never accumulate, and the table costs 2 N reals of flash.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mpmath
import sympy as sp

from ftcgen.codegen.printer import ScalarCPrinter, hex_literal, statements
from ftcgen.symbolic.derive import Phase, SymbolicSystem
from ftcgen.model import T, ReferenceKind, Scalar, Trig
from ftcgen.symbolic.schedule import schedule

EIGHTH = 1 << 61  # 1/8 turn in 2^-64 turns


@dataclass(frozen=True)
class ReferenceC:
    body: tuple[str, ...]  # fills r[0..n] from c (tick and phase state)
    support: tuple[str, ...]  # static helpers and tables the phase needs
    fields: tuple[str, ...]  # extra members of <name>_ctrl (the phase state)
    anchor: tuple[str, ...]  # sets the phase state from c->tick exactly
    advance: tuple[str, ...]  # moves the phase state one tick on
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
    carried = {}
    for k, ph in enumerate(system.phases):
        s_k, c_k = sp.Symbol(f"ref_s{k}"), sp.Symbol(f"ref_c{k}")
        carried[sp.sin(ph.symbol)], carried[sp.cos(ph.symbol)] = s_k, c_k
        printer.names[s_k], printer.names[c_k] = f"sn{k}", f"cs{k}"
    defs = tuple((s, e.xreplace(carried)) for s, e in system.reference_defs)
    outputs = tuple(e.xreplace(carried) for e in system.reference)
    sched = schedule(defs, outputs, values, options.cse)
    used = set().union(*(e.free_symbols for _, e in sched.assignments), *(e.free_symbols for e in sched.outputs))
    lines: list[str] = []
    if T in used:
        rate = c.rate_hz
        # Whole seconds and the tick within the second, each exact, then converted (MISRA 10.8).
        lines += [
            "const uint64_t tick = c->tick;",
            f"const uint64_t seconds = tick / {rate}u;",
            f"const uint64_t within = tick % {rate}u;",
            f"const {ctype} t = ({ctype})seconds + ({ctype})within * {printer.literal(1.0 / rate)};",
        ]
    phases = system.phases
    if not phases and T not in used:
        lines.append("(void)c;  /* constant reference */")
    table = options.trig is Trig.RECURRENCE
    support: list[str] = []
    if table and phases:
        support += _sine_table(name, options.reanchor_ticks, scalar, ctype)
    for k in range(len(phases)):
        pair = [sp.Symbol(f"ref_s{k}") in used, sp.Symbol(f"ref_c{k}") in used]
        if not any(pair):
            continue
        if table:
            lines += _table_lines(k, name, printer, ctype, options.reanchor_ticks)
        else:
            lines += _quadrant_lines(k, printer, ctype)
        lines += [f"(void){var}{k}; /* unused by this reference */" for var, u in zip(("sn", "cs"), pair) if not u]
    lines.extend(statements(sched, printer, targets, ctype))
    if not phases:
        return ReferenceC(tuple(lines), (), (), ("(void)c;",), ("(void)c;",), sched.operation_count())
    fields, anchor, advance = _phase_state(phases, values, c.rate_hz, name, scalar)
    helpers = _mulhi64(name) if scalar is Scalar.DOUBLE else ()
    return ReferenceC(tuple(lines), (*helpers, *support), fields, anchor, advance, sched.operation_count())


# ------------------------------------------------------------------ phase state

def _turns(value: mpmath.mpf, bits: int) -> int:
    """round(value * 2^bits) mod 2^bits for a value in turns."""
    return int(mpmath.nint(value * mpmath.mpf(2) ** bits)) % 2**bits


def _u64(v: int) -> str:
    return f"UINT64_C(0x{v:016x})"


def _phase_state(phases: tuple[Phase, ...], values: dict[sp.Symbol, sp.Float], rate: int, name: str,
                 scalar: Scalar) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    """Fields, anchor (phase = tick * increment + offset) and advance (phase += increment).

    double keeps 128 bits (ph: top 64, phl: low 64); float 96 (phl: low 32), whose
    truncated increment drifts by less than 2^-97 turn per tick (2^-33 turn after 2^64
    ticks, far below float resolution) and whose anchor needs no 128-bit product.
    """
    count = len(phases)
    low_bits = 64 if scalar is Scalar.DOUBLE else 32
    word, fmt = ("uint64_t", _u64) if low_bits == 64 else ("uint32_t", lambda v: f"0x{v:08x}u")
    fields = (f"uint64_t ph[{count}]; /* reference phases in turns: top 64 bits of the fraction */",
              f"{word} phl[{count}]; /* and the {low_bits} below them */")
    anchor, anchor_set = ["const uint64_t tick = c->tick;"], []  # declarations, then the stores
    advance, advance_set = [], []
    for k, ph in enumerate(phases):
        with mpmath.workdps(80):
            omega = mpmath.mpf(float(ph.omega.xreplace(values)))
            inc = _turns(omega / (2 * mpmath.pi * rate), 64 + low_bits)
            off = _turns(mpmath.mpf(float(ph.offset.xreplace(values))) / (2 * mpmath.pi), 64 + low_bits)
        mask = 2**low_bits - 1
        hi, lo, ohi, olo = inc >> low_bits, inc & mask, off >> low_bits, off & mask
        if low_bits == 64:
            # tick * (hi 2^64 + lo) mod 2^128 = (tick hi + mulhi(tick, lo)) 2^64 + tick lo
            low = f"tick * {fmt(lo)}"
            top = f"tick * {_u64(hi)} + {name}_mulhi64(tick, {fmt(lo)})"
        else:
            # tick * (hi 2^32 + lo) mod 2^96, tick = th 2^32 + tl: the top 64 bits are
            # tick hi + th lo + (tl lo >> 32), the low 32 bits (tl lo) mod 2^32
            anchor.append(f"const uint64_t tl{k} = (tick & 0xffffffffu) * {fmt(lo)};")
            low = f"(uint32_t)(tl{k} & 0xffffffffu)"
            top = f"tick * {_u64(hi)} + (tick >> 32) * {fmt(lo)} + (tl{k} >> 32)"
        if off == 0:
            anchor_set += [f"c->phl[{k}] = {low};", f"c->ph[{k}] = {top};"]
        else:
            anchor += [f"const {word} low{k} = {low};",
                       f"const {word} sum{k} = low{k} + {fmt(olo)}; /* + the offset b / (2 pi) */"]
            anchor_set += [f"c->phl[{k}] = sum{k};",
                           f"c->ph[{k}] = ({top}) + ({_u64(ohi)} + ((sum{k} < low{k}) ? UINT64_C(1) : UINT64_C(0)));"]
        if low_bits == 64:
            advance.append(f"const uint64_t low{k} = c->phl[{k}] + {fmt(lo)}; /* + one tick of omega / (2 pi rate) */")
            advance_set += [f"c->phl[{k}] = low{k};",
                            f"c->ph[{k}] += {_u64(hi)} + ((low{k} < {fmt(lo)}) ? UINT64_C(1) : UINT64_C(0));"]
        else:  # the 32-bit low word's carry from a 64-bit sum
            advance.append(f"const uint64_t low{k} = (uint64_t)c->phl[{k}] + {fmt(lo)}; /* + one tick of omega / (2 pi rate) */")
            advance_set += [f"c->phl[{k}] = (uint32_t)(low{k} & 0xffffffffu);",
                            f"c->ph[{k}] += {_u64(hi)} + (low{k} >> 32);"]
    anchor, advance = anchor + anchor_set, advance + advance_set
    return fields, tuple(anchor), tuple(advance)


def _mulhi64(prefix: str) -> tuple[str, ...]:
    return (
        "/* High 64 bits of the 128-bit product a * b, in portable C99 (_init and _set_tick only). */",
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


# ------------------------------------------------------------- trig: exact

def _quadrant_lines(k: int, printer: ScalarCPrinter, ctype: str) -> list[str]:
    """sn<k>, cs<k> = sin, cos of phase k: nearest quarter turn, libm on |angle| <= pi/4, quadrant fix-up.

    float reads the top 32 bits of the phase (2^-32 turn: below float resolution), double
    all 64 (2^-64 turn); the angle's magnitude m is the distance from 1/8 turn in the
    quarter, so m is converted from an unsigned integer and the sign kept apart.
    """
    sin_f, cos_f = printer.func("sin"), printer.func("cos")
    if printer.scalar is Scalar.FLOAT:
        lit = printer.literal(2 * math.pi / 2**32)
        lines = [f"const uint32_t h{k} = (uint32_t)(c->ph[{k}] >> 32) + 0x20000000u; /* + 1/8 turn */",
                 f"const uint32_t q{k} = h{k} >> 30; /* nearest quarter turn */",
                 f"const uint32_t w{k} = h{k} & 0x3fffffffu; /* 1/8 turn + the angle from it */",
                 f"const uint32_t n{k} = (w{k} >> 29) ^ 1u; /* 1: the angle is negative */",
                 f"const uint32_t m{k} = (n{k} != 0u) ? (0x20000000u - w{k}) : (w{k} - 0x20000000u);"]
    else:
        lit = printer.literal(2 * math.pi / 2**64)
        e = _u64(EIGHTH)
        lines = [f"const uint64_t h{k} = c->ph[{k}] + {e}; /* + 1/8 turn */",
                 f"const uint32_t q{k} = (uint32_t)(h{k} >> 62); /* nearest quarter turn */",
                 f"const uint64_t w{k} = h{k} & {_u64(2**62 - 1)}; /* 1/8 turn + the angle from it */",
                 f"const uint32_t n{k} = (uint32_t)(w{k} >> 61) ^ 1u; /* 1: the angle is negative */",
                 f"const uint64_t m{k} = (n{k} != 0u) ? ({e} - w{k}) : (w{k} - {e});"]
    return lines + [
        f"const {ctype} x{k} = ({ctype})m{k} * {lit}; /* |angle| in [0, pi/4] */",
        f"const {ctype} sa{k} = {sin_f}(x{k});",
        f"const {ctype} ca{k} = {cos_f}(x{k});",
        f"const {ctype} sv{k} = ((q{k} & 1u) != 0u) ? ca{k} : sa{k};",
        f"const {ctype} cv{k} = ((q{k} & 1u) != 0u) ? sa{k} : ca{k};",
        # sin < 0: quadrant 2 or 3, xor a negative angle in an even quadrant;
        # cos < 0: quadrant 1 or 2, xor a negative angle in an odd quadrant.
        f"const uint32_t ns{k} = ((q{k} >> 1) ^ (n{k} & ~q{k})) & 1u;",
        f"const uint32_t nc{k} = (((q{k} + 1u) >> 1) ^ (n{k} & q{k})) & 1u;",
        f"const {ctype} sn{k} = (ns{k} != 0u) ? -sv{k} : sv{k};",
        f"const {ctype} cs{k} = (nc{k} != 0u) ? -cv{k} : cv{k};",
    ]


# -------------------------------------------------------- trig: recurrence

def _table_lines(k: int, name: str, printer: ScalarCPrinter, ctype: str, rows: int) -> list[str]:
    """sn<k>, cs<k> from the table row of the phase's top bits and Taylor polynomials of the rest."""
    bits = rows.bit_length() - 1
    scalar, lit = printer.scalar, printer.literal
    if scalar is Scalar.FLOAT:
        width, word, read = 32, "uint32_t", f"(uint32_t)(c->ph[{k}] >> 32)"
        half, mask = (1 << (31 - bits)), (1 << (32 - bits)) - 1
        fmt = lambda v: f"0x{v:08x}u"  # noqa: E731
    else:
        width, word, read = 64, "uint64_t", f"c->ph[{k}]"
        half, mask = (1 << (63 - bits)), (1 << (64 - bits)) - 1
        fmt = _u64
    lines = [f"const {word} h{k} = {read} + {fmt(half)}; /* + half a row: the nearest row */"]
    row = (f"h{k} >> {width - bits}" if word == "uint32_t" else f"(uint32_t)(h{k} >> {width - bits})") \
        if bits else "0u"
    lines += [f"const uint32_t i{k} = {row}; /* the row */",
              f"const {word} w{k} = h{k} & {fmt(mask)};",
              f"const {ctype} x{k} = (({ctype})w{k} - {lit(float(half))}) * {lit(2 * math.pi / 2**width)};"
              f" /* |x| <= pi/{rows} */",
              f"const {ctype} xx{k} = x{k} * x{k};"]
    sin_terms, cos_terms = _taylor_terms(math.pi / rows, scalar)
    # sin x = x - x^3/3! + ...  as  x - x*xx*(1/3! - xx*(1/5! - ...));
    # 1 - cos x = xx*(1/2! - xx*(1/4! - ...)), kept apart so that the angle addition
    # adds small corrections to the table's exact-to-rounding values.
    lines.append(f"const {ctype} sx{k} = x{k} - x{k} * xx{k} * {_horner(sin_terms, f'xx{k}', lit)};"
                 if sin_terms else f"const {ctype} sx{k} = x{k};")
    lines.append(f"const {ctype} cm{k} = xx{k} * {_horner(cos_terms, f'xx{k}', lit)};")
    lines += [f"const {ctype} ts{k} = {name}_sine_table[i{k}][0];",
              f"const {ctype} tc{k} = {name}_sine_table[i{k}][1];",
              f"const {ctype} sn{k} = ts{k} + (tc{k} * sx{k} - ts{k} * cm{k});",
              f"const {ctype} cs{k} = tc{k} - (ts{k} * sx{k} + tc{k} * cm{k});"]
    return lines


def _horner(coeffs: list[float], var: str, lit) -> str:
    """c0 - var*(c1 - var*(c2 - ...)) for the alternating Taylor series (coefficients > 0)."""
    text = lit(coeffs[-1])
    for cf in reversed(coeffs[:-1]):
        text = f"({lit(cf)} - {var} * {text})"
    return text


def _taylor_terms(xmax: float, scalar: Scalar) -> tuple[list[float], list[float]]:
    """1/3!, 1/5!, ... and 1/2!, 1/4!, ... up to the first term below the type's rounding at xmax."""
    tol = 2.0 ** -(26 if scalar is Scalar.FLOAT else 56)
    sin_c, cos_c = [], []
    k = 3
    while xmax ** k / math.factorial(k) >= tol * xmax:  # relative to sin x ~ x
        sin_c.append(1.0 / math.factorial(k))
        k += 2
    k = 2
    while True:
        cos_c.append(1.0 / math.factorial(k))
        k += 2
        if xmax ** k / math.factorial(k) < tol:
            break
    return sin_c, cos_c


def _sine_table(name: str, rows: int, scalar: Scalar, ctype: str) -> list[str]:
    """static const <real> <name>_sine_table[rows][2] = {{sin, cos}(2 pi i / rows), ...}."""
    out = [f"/* {{sin, cos}}(2 pi i / {rows}): the rows of trig: recurrence (correctly rounded). */",
           f"static const {ctype} {name}_sine_table[{rows}][2] = {{"]
    digits = 24 if scalar is Scalar.FLOAT else 53
    for i in range(rows):
        pair = []
        for fn in (mpmath.sin, mpmath.cos):
            with mpmath.workdps(60):
                v = fn(2 * mpmath.pi * mpmath.mpf(i) / rows)
            with mpmath.workprec(digits):
                v = +v  # rounded once to the type
            pair.append(0.0 if abs(v) < 1e-30 else float(v))  # exact zeros at multiples of pi/2
        out.append(f"    {{{hex_literal(pair[0], scalar)}, {hex_literal(pair[1], scalar)}}},")
    out.append("};")
    return out
