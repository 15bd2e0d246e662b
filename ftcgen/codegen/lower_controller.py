"""Lower a :class:`SymbolicSystem` to a :class:`CUnit`: statement nodes, written by the one printer.

The templates only loop over the printed lines of the unit; they decide nothing.
"""

from __future__ import annotations

import math

from ftcgen.version import __version__
from ftcgen.codegen.printer import (Assign, Blank, Block, Declare, Define, Eval, For, Function, If, LiteralRangeError,
                                    Return, ScalarCPrinter, Stmt, comment_text, statements)
from ftcgen.codegen.cunit import CUnit
from ftcgen.errors import InputError
from ftcgen.symbolic.acceptance import law_constants, physical_polynomial
from ftcgen.symbolic.derive import SymbolicSystem
from ftcgen.model import Controller, Coordinates, Discretisation, Model, ReferenceKind, Scalar
from ftcgen.codegen.lower_reference import ReferenceC, lower_reference
from ftcgen.codegen.lower_estimator import lower_estimator
from ftcgen.codegen.lower_tuning import lower_tuning
from ftcgen.codegen.lower_power import lower_power
from ftcgen.codegen.lower_disturbance import hold_macro, lower_disturbance
from ftcgen.codegen.lower_drive import lower_drive
from ftcgen.codegen.lower_implicit import lower_implicit
from ftcgen.symbolic.schedule import Schedule, schedule


VALID_READY = "0x6a09e667u"  # first 32 fraction bits of sqrt(2): nothing-up-my-sleeve magic words
VALID_WAITING = "0xbb67ae85u"  # (sqrt(3)); see the valid member in templates/controller.h.jinja
STATUS_NO_PARAMS_BIT = 31
_BITS = {Scalar.DOUBLE: ("uint64_t", 64, 52), Scalar.FLOAT: ("uint32_t", 32, 23)}


def lower(system: SymbolicSystem) -> CUnit:
    """Print the C for ``system`` in the model's scalar type."""
    model = system.model
    scalar = model.codegen.scalar
    printer = ScalarCPrinter(scalar, {})
    lit = printer.literal
    gen, gen_body, ref = _schedules(system)
    c = model.controller
    name, NAME, n = model.name, model.name.upper(), model.n
    lo, hi = c.u_limits if c.u_limits is not None else (-math.inf, math.inf)
    huge = "HUGE_VALF" if scalar is Scalar.FLOAT else "HUGE_VAL"
    power = lower_power(model, printer)
    if c.discretisation is Discretisation.IMPLICIT:
        power = lower_implicit(model, printer, power)
    weights, inv_G = law_constants(model)
    external = model.reference.kind is ReferenceKind.EXTERNAL
    rotating = bool(ref.fields)  # the reference keeps state (trig: recurrence): anchor and advance it
    advance_call = printer.lines([Eval(f"{name}_advance(c)")] if rotating else [])
    store_r = printer.lines([_store_r(NAME)] if external else [])
    return CUnit(
        name=name, NAME=NAME, header=f"{name}.h", banner=_banner(model), real=scalar.value, n=n, rate_hz=c.rate_hz,
        status_macros=_status_macros(model),
        status_defines=printer.lines([Define(m, v, comment=text) for m, v, text in _status_macros(model)]),
        valid_ready=VALID_READY,
        valid_waiting=VALID_WAITING,
        default_k=", ".join(lit(k) for k in c.K),
        default_tau=lit(c.tau),
        default_ell=lit(c.ell),
        default_u_min=lit(lo) if math.isfinite(lo) else f"-{huge}",
        default_u_max=lit(hi) if math.isfinite(hi) else huge,
        default_u_safe=lit(0.0),
        weights=tuple(lit(w) for w in weights),
        inv_G=lit(inv_G),
        one=lit(1.0),
        zero=lit(0.0),
        includes=tuple(dict.fromkeys(("<string.h>", *power.includes))),
        **_bit_masks(scalar),
        xstar_body=ref.xstar or printer.lines(_xstar_body(name, NAME)),
        support=power.support + ref.support,
        state_fields=printer.lines(_r_field(name) if external else ()) + ref.fields,
        state_functions=printer.lines(_state_functions(name, ref.anchor, ref.advance) if rotating else ()),
        anchor_call=printer.lines([Eval(f"{name}_anchor(c)")] if rotating else []),
        advance_call=advance_call,
        init_r=printer.lines([_init_r(NAME, lit(0.0))] if external else []),
        store_r=store_r,
        reference_function=() if ref.xstar else printer.lines([_reference_function(name, NAME, ref.body)]),
        generator_body=gen_body,
        admissible_body=printer.lines(_admissible_body(model, printer)),
        power=power,
        tuning=lower_tuning(model, printer),
        estimator=lower_estimator(model, printer, store_r),
        operation_count=gen.operation_count() + ref.operation_count,
        disturbance=lower_disturbance(model, printer),
        drive=lower_drive(model, printer),
    )


def _schedules(system: SymbolicSystem) -> tuple[Schedule, tuple[str, ...], ReferenceC]:
    """The generators' schedule and statements, and the reference's C.

    A constant the scalar type cannot hold is an InputError naming the section."""
    model = system.model
    values, scalar = model.parameter_values, model.codegen.scalar
    try:
        gen = schedule(system.generator_defs, system.xstar, values, model.codegen.cse)
        gen_body = _generator_body(system, gen, scalar)
    except LiteralRangeError as exc:
        raise InputError("parameters", f"a constant of the steady-state generators, {exc.value:.9g}, does not fit "
                                       f"{scalar.value} (overflow, or below the normal range); rescale the units") from None
    try:
        ref = lower_reference(system, values, gen.operation_count())
    except LiteralRangeError as exc:
        raise InputError("reference", f"a constant of the reference, {exc.value:.9g}, does not fit {scalar.value}") from None
    return gen, gen_body, ref


def _r_field(name: str) -> tuple[Stmt, ...]:
    return (Declare(f"{name}_real", (f"r[{name.upper()}_N + 1]",), comment="the r last passed to _step_ref"),)


def _store_r(NAME: str) -> Stmt:
    """_step_ref (external reference): keep the r passed in when it is finite."""
    copy = For("i", "0", f"{NAME}_N", (Assign("c->r[i]", "r[i]"),), inclusive=True)
    return If(f"(status & {NAME}_S_R) == 0u", (copy,), comment="keep r when it is finite")


def _init_r(NAME: str, zero: str) -> Stmt:
    """_init (external reference): r = 0."""
    return Block((Declare("int", ("i",)), For("i", "0", f"{NAME}_N", (Assign("c->r[i]", zero),), inclusive=True)))


def _status_macros(model: Model) -> tuple[tuple[str, str, str], ...]:
    """(macro, value, comment) of every ``_status`` bit (docs/c-api.md): x_i, r, overflow, saturation, and when
    the model has them the drive features' (slew limit n + 4, following-error trip n + 5) and the held
    disturbance estimate (n + 6)."""
    NAME, n, c = model.name.upper(), model.n, model.controller
    hold = hold_macro(model)
    bits = [(f"{NAME}_S_X{i}", i, f"x[{i}] was not finite") for i in range(n)]
    bits += [(f"{NAME}_S_R", n, "r was not finite (_step_ref)"),
             (f"{NAME}_S_OVERFLOW", n + 1, "the result overflowed from finite inputs"),
             (f"{NAME}_S_SAT_LOW", n + 2, "u saturated at u_min"),
             (f"{NAME}_S_SAT_HIGH", n + 3, "u saturated at u_max")]
    if c.u_rate_limit is not None:
        bits.append((f"{NAME}_S_RATE", n + 4, "the slew limit held u within du of the last u"))
    if c.following_error is not None:
        bits.append((f"{NAME}_S_FAULT", n + 5, "the following-error trip is latched: u = u_safe, EFAULT"))
    if hold is not None:
        bits.append(hold)
    bits.append((f"{NAME}_S_NO_PARAMS", STATUS_NO_PARAMS_BIT, "no parameter set accepted: the steps return EPARAM"))
    return tuple((macro, f"0x{1 << bit:08x}u", comment) for macro, bit, comment in bits)


def _bit_masks(scalar: Scalar) -> dict[str, str]:
    """The unsigned type of the scalar's bits and its IEEE 754 sign, exponent and mantissa masks."""
    utype, width, mant = _BITS[scalar]
    wrap = (lambda v: f"UINT64_C(0x{v:016x})") if width == 64 else (lambda v: f"0x{v:08x}u")
    return {"bits_type": utype, "sign_mask": wrap(1 << (width - 1)),
            "exp_mask": wrap(((1 << (width - 1 - mant)) - 1) << mant), "mant_mask": wrap((1 << mant) - 1)}


def _reference_function(name: str, NAME: str, body: tuple[Stmt, ...]) -> Stmt:
    """The static function filling r[0..n] at c->tick (when x* is not composed from the phase directly)."""
    return Function(f"static inline void {name}_reference_jet(const {name}_ctrl *c, {name}_real r[{NAME}_N + 1])",
                    body, comment="r[j] = d^j y_r / dt^j at c->tick.")


def _xstar_body(name: str, NAME: str) -> tuple[Stmt, ...]:
    """x* at c->tick: the reference jet, then the generators."""
    return (Declare(f"{name}_real", (f"r[{NAME}_N + 1]",)), Eval(f"{name}_reference_jet(c, r)"),
            Eval(f"{name}_generators(r, xs)"))


def _state_functions(name: str, anchor: tuple[Stmt, ...], advance: tuple[Stmt, ...]) -> tuple[Stmt, ...]:
    """The static functions that set the reference state from the tick and move it one tick on."""
    return (Function(f"static void {name}_anchor({name}_ctrl *c)", anchor,
                     comment="Reference state at c->tick from the tick alone (after _init and _set_tick)."),
            Blank(),
            Function(f"static inline void {name}_advance({name}_ctrl *c)", advance,
                     comment="Reference state one tick on (after each step)."))


def _admissible_body(model: Model, printer: ScalarCPrinter) -> tuple[Stmt, ...]:
    """C for the polynomial _set_params tests: K (chain) or the linearised closed loop (physical).

    The numbers and the order of the terms are those of ``acceptance.SetParamsRule``.
    """
    n = model.n
    if model.controller.coordinates is Coordinates.CHAIN:
        return tuple(Assign(f"poly[{i}]", f"p->k[{i}]") for i in range(n))
    a0, M = physical_polynomial(model)
    nodes = []
    for i in range(n):
        terms = [printer.literal(a0[i])]
        terms += [f"{printer.literal(M[i, j])} * (gain * p->k[{j}] * scale[{j}])" for j in range(n) if M[i, j] != 0]
        nodes.append(Assign(f"poly[{i}]", " + ".join(terms)))
    return tuple(nodes)


def _banner(model: Model) -> tuple[str, ...]:
    lines = [f"Generated by ftcgen {__version__}. Do not edit; regenerate from the model file."]
    for line in (model.description or "").splitlines() or [""]:
        safe = comment_text(line)
        if safe.strip():
            lines.append("Model: " + safe.strip())
    return tuple(lines)


def _generator_body(system: SymbolicSystem, gen: Schedule, scalar: Scalar) -> tuple[str, ...]:
    names = {r: f"r[{j}]" for j, r in enumerate(system.r)}
    printer = ScalarCPrinter(scalar, names)
    targets = [f"xs[{i}]" for i in range(system.model.n + 1)]
    return statements(gen, printer, targets, f"{system.model.name}_real")

