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
from typing import Callable

import mpmath
import sympy as sp

from ftcgen.codegen.printer import (Assign, Comment, Declare, Eval, Function, Return, ScalarCPrinter, Stmt, Table,
                                    hex_literal, schedule_nodes)
from ftcgen.symbolic.derive import Phase, SymbolicSystem
from ftcgen.model import T, ReferenceKind, Scalar, Trig
from ftcgen.symbolic.schedule import Schedule, schedule

EIGHTH = 1 << 61  # 1/8 turn in 2^-64 turns


@dataclass(frozen=True)
class ReferenceC:
    body: tuple[Stmt, ...]  # fills r[0..n] from c (tick and phase state)
    support: tuple[str, ...]  # static helpers and tables the phase needs
    fields: tuple[str, ...]  # extra members of <name>_ctrl (the phase state)
    anchor: tuple[Stmt, ...]  # sets the phase state from c->tick exactly
    advance: tuple[Stmt, ...]  # moves the phase state one tick on
    operation_count: int
    xstar: tuple[str, ...] = ()  # fills xs[0..n] (x* and u*) from c directly, when cheaper than r then the generators


_UNUSED_C = (Eval("(void)c"),)


def lower_reference(system: SymbolicSystem, values: dict[sp.Symbol, sp.Float], generator_ops: int = 0) -> ReferenceC:
    """The reference jet's C; and, when it takes fewer operations than the jet's plus the generators'
    (``generator_ops``), x* straight from the phase, the jet composed into the generators."""
    model = system.model
    options = model.codegen
    scalar, name, n = options.scalar, model.name, model.n
    ctype = f"{name}_real"
    targets = [f"r[{j}]" for j in range(n + 1)]
    printer = ScalarCPrinter(scalar, {T: "t"})
    if model.reference.kind is ReferenceKind.EXTERNAL:
        body: tuple[Stmt, ...] = tuple(Assign(t, f"c->r[{j}]") for j, t in enumerate(targets))
        return ReferenceC(body, (), (), _UNUSED_C, _UNUSED_C, 0)
    carried: dict[sp.Expr, sp.Symbol] = {}
    names: dict[sp.Symbol, str] = {T: "t"}
    for k, ph in enumerate(system.phases):
        s_k, c_k = sp.Symbol(f"ref_s{k}"), sp.Symbol(f"ref_c{k}")
        carried[sp.sin(ph.symbol)], carried[sp.cos(ph.symbol)] = s_k, c_k
        names[s_k], names[c_k] = f"sn{k}", f"cs{k}"
    printer.names.update(names)
    defs = tuple((s, e.xreplace(carried)) for s, e in system.reference_defs)
    outputs = tuple(e.xreplace(carried) for e in system.reference)
    sched = schedule(defs, outputs, values, options.cse)
    body = _jet_nodes(system, sched, printer, targets, ctype)
    composed = _composed(system, defs, outputs, values, options.cse)
    xstar: tuple[str, ...] = ()
    if composed.operation_count() <= sched.operation_count() + generator_ops:
        xs_printer = ScalarCPrinter(scalar, dict(names))
        xstar = xs_printer.lines(_jet_nodes(system, composed, xs_printer, [f"xs[{i}]" for i in range(n + 1)], ctype))
    phases = system.phases
    if not phases:
        return ReferenceC(body, (), (), _UNUSED_C, _UNUSED_C, sched.operation_count(), xstar)
    table = options.trig is Trig.RECURRENCE
    fields, anchor, advance = _phase_state(phases, values, model.controller.rate_hz, name, scalar)
    support = (*(_mulhi64(name) if scalar is Scalar.DOUBLE else ()),
               *(_sine_table(name, options.reanchor_ticks, scalar, ctype) if table else ()))
    return ReferenceC(body, printer.lines(support), printer.lines(fields), anchor, advance, sched.operation_count(),
                      xstar)


def _jet_nodes(system: SymbolicSystem, sched: Schedule, printer: ScalarCPrinter, targets: list[str],
               ctype: str) -> tuple[Stmt, ...]:
    """t and the phases' sin/cos that ``sched`` uses, from c, then its statements into ``targets``."""
    model, phases = system.model, system.phases
    options, name = model.codegen, model.name
    used = set().union(*(e.free_symbols for _, e in sched.assignments), *(e.free_symbols for e in sched.outputs))
    nodes: list[Stmt] = _time_nodes(model.controller.rate_hz, printer, ctype) if T in used else []
    if not any(sp.Symbol(f"ref_{v}{k}") in used for k in range(len(phases)) for v in "sc") and T not in used:
        nodes.append(Eval("(void)c", comment="constant reference", align=9))
    table = options.trig is Trig.RECURRENCE
    for k in range(len(phases)):
        pair = [sp.Symbol(f"ref_s{k}") in used, sp.Symbol(f"ref_c{k}") in used]
        if not any(pair):
            continue
        nodes += _table_nodes(k, name, printer, ctype, options.reanchor_ticks) if table else \
            _quadrant_nodes(k, printer, ctype)
        nodes += [Eval(f"(void){var}{k}", comment="unused by this reference") for var, u in zip(("sn", "cs"), pair)
                  if not u]
    return (*nodes, *schedule_nodes(sched, printer, targets, ctype))


def _composed(system: SymbolicSystem, defs: tuple[tuple[sp.Symbol, sp.Expr], ...], outputs: tuple[sp.Expr, ...],
              values: dict[sp.Symbol, sp.Float], cse: bool) -> Schedule:
    """x* and u* in the phases' sin/cos and t: the jet ``outputs`` put in for r in the generators.

    Generators affine in r (phi linear in the state, as the SEA's) are expanded into one sum
    per x*_i over the jet's terms (a sin/cos pair for a sinusoid), whose coefficients are
    the products of the model's constants folded once at generation time, so a step
    computes each x*_i as a short dot product and never forms r; other generators keep
    their shape, with the jet's expressions in place of r."""
    rmap = dict(zip(system.r, outputs))
    gen_defs = tuple((w, e.xreplace(rmap)) for w, e in system.generator_defs)
    xstar = tuple(e.xreplace(rmap) for e in system.xstar)
    # Expanded only when that is a linear combination: generators affine in r, and a jet affine in
    # t and the phases' sin/cos (a sinusoid, a ramp). Any other jet, (sin t + cos t + 1)^60 say,
    # would multiply out into thousands of terms per derivative.
    basis = (T, *(sp.Symbol(f"ref_{v}{k}") for k in range(len(system.phases)) for v in "sc"))
    if not (_affine(system.generator_defs, system.xstar, system.r, values) and _affine(defs, outputs, basis, values)):
        return schedule(defs + gen_defs, xstar, values, cse)
    table = {sym: e.xreplace(values) for sym, e in defs + gen_defs}

    def inline(e: sp.Expr) -> sp.Expr:
        while True:
            nxt = e.xreplace(table)
            if nxt == e:
                return e
            e = nxt

    return schedule((), tuple(sp.expand(inline(e.xreplace(values))) for e in xstar), values, cse)


def _affine(defs: tuple[tuple[sp.Symbol, sp.Expr], ...], outputs: tuple[sp.Expr, ...], inputs: tuple[sp.Symbol, ...],
            values: dict[sp.Symbol, sp.Float]) -> bool:
    """Whether every output is a polynomial of degree <= 1 in ``inputs`` (through the named ``defs``)."""
    degree: dict[sp.Expr, int | None] = {s: 1 for s in inputs}

    def _deg(e: sp.Expr) -> int | None:
        parts = [deg(a) for a in e.args]
        if any(d is None for d in parts):
            return None
        ds = [d for d in parts if d is not None]
        if e.is_Add:
            return max(ds, default=0)
        if e.is_Mul:
            return sum(ds)
        if e.is_Pow and ds[1] == 0 and e.exp.is_Integer and int(e.exp) >= 0:
            return ds[0] * int(e.exp)
        return 0 if not any(ds) else None

    def deg(e: sp.Expr) -> int | None:  # memoised: expressions share their subtrees
        if e not in degree:
            degree[e] = _deg(e)
        return degree[e]

    for sym, e in defs:
        degree[sym] = deg(e.xreplace(values))
    return all(deg(e.xreplace(values)) in (0, 1) for e in outputs)


def _time_nodes(rate: int, printer: ScalarCPrinter, ctype: str) -> list[Stmt]:
    """t from the tick: whole seconds and the tick within the second, each exact, then converted (MISRA 10.8)."""
    return [Declare("uint64_t", ("tick",), "c->tick", const=True),
            Declare("uint64_t", ("seconds",), f"tick / {rate}u", const=True),
            Declare("uint64_t", ("within",), f"tick % {rate}u", const=True),
            Declare(ctype, ("t",), f"({ctype})seconds + ({ctype})within * {printer.literal(1.0 / rate)}", const=True)]


# ------------------------------------------------------------------ phase state

def _turns(value: mpmath.mpf, bits: int) -> int:
    """round(value * 2^bits) mod 2^bits for a value in turns."""
    return int(mpmath.nint(value * mpmath.mpf(2) ** bits)) % 2**bits


def _u64(v: int) -> str:
    return f"UINT64_C(0x{v:016x})"


def _u32(v: int) -> str:
    return f"0x{v:08x}u"


def _carry(wrapped: str) -> str:
    """1 or 0 as a uint64_t: the carry out of a low word that ``wrapped`` detects."""
    return f"(({wrapped}) ? UINT64_C(1) : UINT64_C(0))"


def _let(ctype: str, name: str, value: str, comment: str = "") -> Declare:
    return Declare(ctype, (name,), value, const=True, comment=comment)


def _phase_state(phases: tuple[Phase, ...], values: dict[sp.Symbol, sp.Float], rate: int, name: str,
                 scalar: Scalar) -> tuple[tuple[Stmt, ...], tuple[Stmt, ...], tuple[Stmt, ...]]:
    """Fields, anchor (phase = tick * increment + offset) and advance (phase += increment).

    double keeps 128 bits (ph: top 64, phl: low 64); float 96 (phl: low 32), whose
    truncated increment drifts by less than 2^-97 turn per tick (2^-33 turn after 2^64
    ticks, far below float resolution) and whose anchor needs no 128-bit product.
    """
    count = len(phases)
    low_bits = 64 if scalar is Scalar.DOUBLE else 32
    word, fmt = ("uint64_t", _u64) if low_bits == 64 else ("uint32_t", _u32)
    fields = (Declare("uint64_t", (f"ph[{count}]",), comment="reference phases in turns: top 64 bits of the fraction"),
              Declare(word, (f"phl[{count}]",), comment=f"and the {low_bits} below them"))
    anchor: list[Stmt] = [_let("uint64_t", "tick", "c->tick")]  # declarations, then the stores
    anchor_set: list[Stmt] = []
    advance: list[Stmt] = []
    advance_set: list[Stmt] = []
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
            anchor.append(_let("uint64_t", f"tl{k}", f"(tick & 0xffffffffu) * {fmt(lo)}"))
            low = f"(uint32_t)(tl{k} & 0xffffffffu)"
            top = f"tick * {_u64(hi)} + (tick >> 32) * {fmt(lo)} + (tl{k} >> 32)"
        if off == 0:
            anchor_set += [Assign(f"c->phl[{k}]", low), Assign(f"c->ph[{k}]", top)]
        else:
            anchor += [_let(word, f"low{k}", low),
                       _let(word, f"sum{k}", f"low{k} + {fmt(olo)}", comment="+ the offset b / (2 pi)")]
            anchor_set += [Assign(f"c->phl[{k}]", f"sum{k}"),
                           Assign(f"c->ph[{k}]", f"({top}) + ({_u64(ohi)} + {_carry(f'sum{k} < low{k}')})")]
        if low_bits == 64:
            advance.append(_let("uint64_t", f"low{k}", f"c->phl[{k}] + {fmt(lo)}",
                                comment="+ one tick of omega / (2 pi rate)"))
            advance_set += [Assign(f"c->phl[{k}]", f"low{k}"),
                            Assign(f"c->ph[{k}]", f"{_u64(hi)} + {_carry(f'low{k} < {fmt(lo)}')}", "+=")]
        else:  # the 32-bit low word's carry from a 64-bit sum
            advance.append(_let("uint64_t", f"low{k}", f"(uint64_t)c->phl[{k}] + {fmt(lo)}",
                                comment="+ one tick of omega / (2 pi rate)"))
            advance_set += [Assign(f"c->phl[{k}]", f"(uint32_t)(low{k} & 0xffffffffu)"),
                            Assign(f"c->ph[{k}]", f"{_u64(hi)} + (low{k} >> 32)", "+=")]
    return fields, (*anchor, *anchor_set), (*advance, *advance_set)


def _mulhi64(prefix: str) -> tuple[Stmt, ...]:
    return (Function(f"static uint64_t {prefix}_mulhi64(uint64_t a, uint64_t b)", (
        Declare("uint64_t", ("a_lo", "a_hi"), const=True, inits=("a & 0xffffffffu", "a >> 32")),
        Declare("uint64_t", ("b_lo", "b_hi"), const=True, inits=("b & 0xffffffffu", "b >> 32")),
        Declare("uint64_t", ("lo_lo", "hi_lo"), const=True, inits=("a_lo * b_lo", "a_hi * b_lo")),
        Declare("uint64_t", ("lo_hi", "hi_hi"), const=True, inits=("a_lo * b_hi", "a_hi * b_hi")),
        _let("uint64_t", "cross", "(lo_lo >> 32) + (hi_lo & 0xffffffffu) + lo_hi", comment="< 2^64"),
        Return("hi_hi + (hi_lo >> 32) + (cross >> 32)")),
        comment="High 64 bits of the 128-bit product a * b, in portable C99 (_init and _set_tick only)."),)


# ------------------------------------------------------------- trig: exact

def _quadrant_nodes(k: int, printer: ScalarCPrinter, ctype: str) -> list[Stmt]:
    """sn<k>, cs<k> = sin, cos of phase k: nearest quarter turn, libm on |angle| <= pi/4, quadrant fix-up.

    float reads the top 32 bits of the phase (2^-32 turn: below float resolution), double
    all 64 (2^-64 turn); the angle is the signed distance from the quarter turn, an exact
    integer below 2^29 (2^61) turned into the type once. sin is odd and cos even in libm
    as in exact arithmetic (each a polynomial in x times x, or in x*x), so the angle's sign
    needs no separate handling; the quarter turn swaps sin and cos and sets the signs.
    """
    sin_f, cos_f = printer.func("sin"), printer.func("cos")
    if printer.scalar is Scalar.FLOAT:
        lit = printer.literal(2 * math.pi / 2**32)
        nodes: list[Stmt] = [
            _let("uint32_t", f"h{k}", f"(uint32_t)(c->ph[{k}] >> 32) + 0x20000000u", "+ 1/8 turn"),
            _let("uint32_t", f"q{k}", f"h{k} >> 30", "nearest quarter turn"),
            _let("uint32_t", f"w{k}", f"h{k} & 0x3fffffffu", "1/8 turn + the angle from it"),
            _let("int32_t", f"a{k}", f"(int32_t)w{k} - 0x20000000", "the angle, in [-2^29, 2^29)")]
    else:
        lit = printer.literal(2 * math.pi / 2**64)
        nodes = [_let("uint64_t", f"h{k}", f"c->ph[{k}] + {_u64(EIGHTH)}", "+ 1/8 turn"),
                 _let("uint32_t", f"q{k}", f"(uint32_t)(h{k} >> 62)", "nearest quarter turn"),
                 _let("uint64_t", f"w{k}", f"h{k} & {_u64(2**62 - 1)}", "1/8 turn + the angle from it"),
                 _let("int64_t", f"a{k}", f"(int64_t)w{k} - INT64_C(0x2000000000000000)",
                      "the angle, in [-2^61, 2^61)")]
    return nodes + [
        _let(ctype, f"x{k}", f"({ctype})a{k} * {lit}", "angle in [-pi/4, pi/4)"),
        _let(ctype, f"sa{k}", f"{sin_f}(x{k})"),
        _let(ctype, f"ca{k}", f"{cos_f}(x{k})"),
        _let(ctype, f"sv{k}", f"((q{k} & 1u) != 0u) ? ca{k} : sa{k}"),
        _let(ctype, f"cv{k}", f"((q{k} & 1u) != 0u) ? sa{k} : ca{k}"),
        # sin < 0 in quadrants 2 and 3, cos < 0 in quadrants 1 and 2.
        _let(ctype, f"sn{k}", f"((q{k} & 2u) != 0u) ? -sv{k} : sv{k}"),
        _let(ctype, f"cs{k}", f"(((q{k} + 1u) & 2u) != 0u) ? -cv{k} : cv{k}"),
    ]


# -------------------------------------------------------- trig: recurrence

def _table_nodes(k: int, name: str, printer: ScalarCPrinter, ctype: str, rows: int) -> list[Stmt]:
    """sn<k>, cs<k> from the table row of the phase's top bits and Taylor polynomials of the rest."""
    bits = rows.bit_length() - 1
    scalar, lit = printer.scalar, printer.literal
    if scalar is Scalar.FLOAT:
        width, word, read = 32, "uint32_t", f"(uint32_t)(c->ph[{k}] >> 32)"
        half, mask, fmt = (1 << (31 - bits)), (1 << (32 - bits)) - 1, _u32
    else:
        width, word, read = 64, "uint64_t", f"c->ph[{k}]"
        half, mask, fmt = (1 << (63 - bits)), (1 << (64 - bits)) - 1, _u64
    row = (f"h{k} >> {width - bits}" if word == "uint32_t" else f"(uint32_t)(h{k} >> {width - bits})") \
        if bits else "0u"
    sin_terms, cos_terms = _taylor_terms(math.pi / rows, scalar)
    # sin x = x - x^3/3! + ...  as  x - x*xx*(1/3! - xx*(1/5! - ...));
    # 1 - cos x = xx*(1/2! - xx*(1/4! - ...)), kept apart so that the angle addition
    # adds small corrections to the table's exact-to-rounding values.
    sx = f"x{k} - x{k} * xx{k} * {_horner(sin_terms, f'xx{k}', lit)}" if sin_terms else f"x{k}"
    return [_let(word, f"h{k}", f"{read} + {fmt(half)}", "+ half a row: the nearest row"),
            _let("uint32_t", f"i{k}", row, "the row"),
            _let(word, f"w{k}", f"h{k} & {fmt(mask)}"),
            _let(ctype, f"x{k}", f"(({ctype})w{k} - {lit(float(half))}) * {lit(2 * math.pi / 2**width)}",
                 f"|x| <= pi/{rows}"),
            _let(ctype, f"xx{k}", f"x{k} * x{k}"),
            _let(ctype, f"sx{k}", sx),
            _let(ctype, f"cm{k}", f"xx{k} * {_horner(cos_terms, f'xx{k}', lit)}"),
            _let(ctype, f"ts{k}", f"{name}_sine_table[i{k}][0]"),
            _let(ctype, f"tc{k}", f"{name}_sine_table[i{k}][1]"),
            _let(ctype, f"sn{k}", f"ts{k} + (tc{k} * sx{k} - ts{k} * cm{k})"),
            _let(ctype, f"cs{k}", f"tc{k} - (ts{k} * sx{k} + tc{k} * cm{k})")]


def _horner(coeffs: list[float], var: str, lit: Callable[[float], str]) -> str:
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


def _sine_table(name: str, rows: int, scalar: Scalar, ctype: str) -> tuple[Stmt, ...]:
    """static const <real> <name>_sine_table[rows][2] = {{sin, cos}(2 pi i / rows), ...}."""
    digits = 24 if scalar is Scalar.FLOAT else 53
    table = []
    for i in range(rows):
        pair = []
        for fn in (mpmath.sin, mpmath.cos):
            with mpmath.workdps(60):
                v = fn(2 * mpmath.pi * mpmath.mpf(i) / rows)
            with mpmath.workprec(digits):
                v = +v  # rounded once to the type
            pair.append(0.0 if abs(v) < 1e-30 else float(v))  # exact zeros at multiples of pi/2
        table.append((hex_literal(pair[0], scalar), hex_literal(pair[1], scalar)))
    return (Comment((f"{{sin, cos}}(2 pi i / {rows}): the rows of trig: recurrence (correctly rounded).",)),
            Table(ctype, f"{name}_sine_table", tuple(table)))
