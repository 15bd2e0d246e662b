"""Lower a :class:`SymbolicSystem` to a :class:`CUnit`: every C string is made here.

The templates only loop over the fields of the unit; they decide nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp

from . import __version__
from .cprinter import ScalarCPrinter
from .derive import SymbolicSystem
from .linearize import charpoly_affine, linearize
from .model import Coordinates, Model, Scalar, Spow
from .resources import template_dir
from .lower_reference import lower_reference, statements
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
    pow: str
    includes: tuple[str, ...]  # extra system headers, e.g. "<string.h>"
    support: tuple[str, ...]  # static helper functions (fast power, 128-bit phase), may be empty
    state_fields: tuple[str, ...]  # extra members of <name>_ctrl
    anchor_body: tuple[str, ...]  # sets the reference state from c->tick (init, set_tick)
    advance_body: tuple[str, ...]  # moves the reference state one tick on (after each step)
    reference_body: tuple[str, ...]  # statements filling r[0..n] at c->tick
    generator_body: tuple[str, ...]  # statements filling xs[0..n] from r[0..n]
    admissible_body: tuple[str, ...]  # statements filling poly[0..n-1], which must be Hurwitz
    law_body: tuple[str, ...]  # v -= k_i sig(z_i)^p_i, unrolled over i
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
    ref = lower_reference(system, values, cse)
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
        pow=fast.function or printer.func("pow"),
        includes=fast.includes,
        support=fast.lines + ref.support,
        state_fields=ref.fields,
        anchor_body=ref.anchor,
        advance_body=ref.advance,
        reference_body=ref.body,
        generator_body=gen_body,
        admissible_body=_admissible_body(model, printer),
        law_body=tuple(
            f"v -= c->p.k[{i}] * {model.name}_spow(c->scale[{i}] * (x[{i}] - xs[{i}]), c->expo[{i}]);"
            for i in range(model.n)
        ),
        operation_count=gen.operation_count() + ref.operation_count,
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


def _generator_body(system: SymbolicSystem, gen: Schedule, scalar: Scalar) -> tuple[str, ...]:
    names = {r: f"r[{j}]" for j, r in enumerate(system.r)}
    printer = ScalarCPrinter(scalar, names)
    targets = [f"xs[{i}]" for i in range(system.model.n + 1)]
    return tuple(statements(gen, printer, targets, f"{system.model.name}_real"))

