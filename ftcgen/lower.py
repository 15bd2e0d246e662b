"""Lower a :class:`SymbolicSystem` to a :class:`CUnit`: every C string is made here.

The templates only loop over the fields of the unit; they decide nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mpmath
import sympy as sp

from . import __version__
from .cprinter import ScalarCPrinter
from .derive import Phase, SymbolicSystem
from .linearize import charpoly_affine, linearize
from .model import T, Coordinates, Model, ReferenceKind, Scalar, Spow
from .resources import template_dir
from .schedule import Schedule, schedule


@dataclass(frozen=True)
class CUnit:
    """The generated controller as C fragments (see ``templates/controller.*.jinja``)."""

    name: str
    NAME: str
    header: str  # file name of the header, e.g. "sea.h"
    banner: tuple[str, ...]  # comment lines, already neutralised
    real: str
    n: int
    rate_hz: int
    default_k: tuple[str, ...]
    default_tau: str
    default_ell: str
    default_u_min: str
    default_u_max: str
    weights: tuple[str, ...]  # c_1..c_n
    inv_G: str
    one: str
    zero: str
    fabs: str
    pow: str
    includes: tuple[str, ...]  # extra system headers, e.g. "<string.h>"
    support: tuple[str, ...]  # static helper functions (fast power, 128-bit phase), may be empty
    reference_body: tuple[str, ...]  # statements filling r[0..n] at c->tick
    generator_body: tuple[str, ...]  # statements filling xs[0..n] from r[0..n]
    admissible_body: tuple[str, ...]  # statements filling poly[0..n-1], which must be Hurwitz
    law_body: tuple[str, ...]  # v -= k_i sig(z_i)^p_i, unrolled over i
    external: bool
    operation_count: int


def lower(system: SymbolicSystem, cse: bool = True) -> CUnit:
    """Print the C for ``system`` in the model's scalar type."""
    model = system.model
    scalar = model.controller.scalar
    values = {sp.Symbol(k, real=True): sp.Float(v) for k, v in model.parameters.items()}
    printer = ScalarCPrinter(scalar, {})
    lit = printer.literal
    gen = schedule(system.generator_defs, system.xstar, values, cse)
    gen_body = _generator_body(system, gen, scalar)
    ref_body, ref_ops = _reference_body(system, values, scalar, cse)
    c = model.controller
    lo, hi = c.u_limits if c.u_limits is not None else (-math.inf, math.inf)
    huge = "HUGE_VALF" if scalar is Scalar.FLOAT else "HUGE_VAL"
    fast = _fast_power(model) if c.spow is Spow.FAST else _FastPower((), (), "")
    return CUnit(
        name=model.name,
        NAME=model.name.upper(),
        header=f"{model.name}.h",
        banner=_banner(model),
        real=scalar.value,
        n=model.n,
        rate_hz=c.rate_hz,
        default_k=tuple(lit(k) for k in c.K),
        default_tau=lit(c.tau),
        default_ell=lit(c.ell),
        default_u_min=lit(lo) if math.isfinite(lo) else f"-{huge}",
        default_u_max=lit(hi) if math.isfinite(hi) else huge,
        weights=tuple(lit(float(w.xreplace(values))) for w in system.weights),
        inv_G=lit(float(1 / system.G.xreplace(values))),
        one=lit(1.0),
        zero=lit(0.0),
        fabs=printer.func("fabs"),
        pow=fast.function or printer.func("pow"),
        includes=fast.includes,
        support=fast.lines + (_mulhi64(model.name) if system.phases else ()),
        reference_body=ref_body,
        generator_body=gen_body,
        admissible_body=_admissible_body(model, printer),
        law_body=tuple(
            f"v -= c->p.k[{i}] * {model.name}_spow(c->scale[{i}] * (x[{i}] - xs[{i}]), c->expo[{i}]);"
            for i in range(model.n)
        ),
        external=model.reference.kind is ReferenceKind.EXTERNAL,
        operation_count=gen.operation_count() + ref_ops,
    )


@dataclass(frozen=True)
class _FastPower:
    includes: tuple[str, ...]
    lines: tuple[str, ...]
    function: str


def _fast_power(model: Model) -> _FastPower:
    """The fast |a|^p fragment for the scalar type, its function renamed after the model."""
    text = (template_dir() / f"fastpow_{model.controller.scalar.value}.c.inc").read_text(encoding="utf-8")
    function = f"{model.name}_fast_spow"
    lines = text.replace("ftc_fast_spow", function).splitlines()
    includes = tuple(line.split(None, 1)[1] for line in lines if line.startswith("#include"))
    body = tuple(line for line in lines if not line.startswith("#include"))
    return _FastPower(includes, body, function)


def _admissible_body(model: Model, printer: ScalarCPrinter) -> tuple[str, ...]:
    """C for the polynomial _set_params tests (see ``linearize.admissibility_polynomial``)."""
    n = model.n
    if model.controller.coordinates is Coordinates.CHAIN:
        return tuple(f"poly[{i}] = p->k[{i}];" for i in range(n))
    a0, M = charpoly_affine(*linearize(model))
    lines = []
    for i in range(n):
        terms = [printer.literal(a0[i])]
        terms += [f"{printer.literal(M[i, j])} * (gain * p->k[{j}] * scale[{j}])" for j in range(n) if M[i, j] != 0]
        lines.append(f"poly[{i}] = {' + '.join(terms)};")
    return tuple(lines)


def _banner(model: Model) -> tuple[str, ...]:
    lines = [f"Generated by ftcgen {__version__}. Do not edit; regenerate from the model file."]
    for line in (model.description or "").splitlines() or [""]:
        # A comment must not be closable or continuable from user text.
        safe = "".join(ch if 32 <= ord(ch) < 127 else "?" for ch in line)
        safe = safe.replace("*/", "* /").replace("/*", "/ *").replace("\\", "/")
        if safe.strip():
            lines.append("Model: " + safe.strip())
    return tuple(lines)


def _statements(sched: Schedule, printer: ScalarCPrinter, targets: list[str], ctype: str) -> list[str]:
    lines = []
    for i, (sym, expr) in enumerate(sched.assignments):
        printer.names[sym] = f"t{i}"
        lines.append(f"const {ctype} t{i} = {printer.doprint(expr)};")
    for target, expr in zip(targets, sched.outputs):
        lines.append(f"{target} = {printer.doprint(expr)};")
    return lines


def _generator_body(system: SymbolicSystem, gen: Schedule, scalar: Scalar) -> tuple[str, ...]:
    names = {r: f"r[{j}]" for j, r in enumerate(system.r)}
    printer = ScalarCPrinter(scalar, names)
    targets = [f"xs[{i}]" for i in range(system.model.n + 1)]
    return tuple(_statements(gen, printer, targets, f"{system.model.name}_real"))


def _reference_body(
    system: SymbolicSystem, values: dict[sp.Symbol, sp.Float], scalar: Scalar, cse: bool
) -> tuple[tuple[str, ...], int]:
    model = system.model
    n = model.n
    targets = [f"r[{j}]" for j in range(n + 1)]
    if model.reference.kind is ReferenceKind.EXTERNAL:
        return tuple(f"{t} = c->r[{j}];" for j, t in enumerate(targets)), 0
    sched = schedule(system.reference_defs, system.reference, values, cse)
    used = set().union(*(e.free_symbols for _, e in sched.assignments), *(e.free_symbols for e in sched.outputs))
    printer = ScalarCPrinter(scalar, {T: "t"})
    ctype = f"{model.name}_real"
    lines: list[str] = []
    if not used:
        lines.append("(void)c;  /* constant reference */")
    else:
        lines.append("const uint64_t tick = c->tick;")
    if T in used:
        rate = model.controller.rate_hz
        # Whole seconds and the tick within the second, each exact, then converted (MISRA 10.8).
        lines += [
            f"const uint64_t seconds = tick / {rate}u;",
            f"const uint64_t within = tick % {rate}u;",
            f"const {ctype} t = ({ctype})seconds + ({ctype})within * {printer.literal(1.0 / rate)};",
        ]
    for k, ph in enumerate(system.phases):
        if ph.symbol in used:
            printer.names[ph.symbol] = f"th{k}"
            lines.extend(_phase_lines(k, ph, values, model.controller.rate_hz, scalar, printer, model.name))
    lines.extend(_statements(sched, printer, targets, ctype))
    return tuple(lines), sched.operation_count()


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

PHASE_BITS = {Scalar.DOUBLE: 53, Scalar.FLOAT: 24}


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
