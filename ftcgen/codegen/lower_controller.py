"""Lower a :class:`SymbolicSystem` to a :class:`CUnit`: every C string is made here.

The templates only loop over the fields of the unit; they decide nothing.
"""

from __future__ import annotations

import math
import re

from ftcgen.version import __version__
from ftcgen.codegen.printer import LiteralRangeError, ScalarCPrinter, statements
from ftcgen.codegen.cunit import CUnit
from ftcgen.errors import InputError
from ftcgen.symbolic.acceptance import law_constants, physical_polynomial
from ftcgen.symbolic.derive import SymbolicSystem
from ftcgen.model import Coordinates, Model, ReferenceKind, Scalar
from ftcgen.codegen.lower_reference import lower_reference
from ftcgen.codegen.lower_estimator import lower_estimator
from ftcgen.codegen.lower_tuning import lower_tuning
from ftcgen.codegen.lower_power import lower_power
from ftcgen.symbolic.schedule import Schedule, schedule


VALID_READY = "0x6a09e667u"  # first 32 fraction bits of sqrt(2): nothing-up-my-sleeve magic words
VALID_WAITING = "0xbb67ae85u"  # (sqrt(3)); see the valid member in templates/controller.h.jinja
STATUS_NO_PARAMS_BIT = 31
_BITS = {Scalar.DOUBLE: ("uint64_t", 64, 52), Scalar.FLOAT: ("uint32_t", 32, 23)}


def lower(system: SymbolicSystem) -> CUnit:
    """Print the C for ``system`` in the model's scalar type."""
    model = system.model
    options = model.codegen
    scalar = options.scalar
    values = model.parameter_values
    printer = ScalarCPrinter(scalar, {})
    lit = printer.literal
    try:
        gen = schedule(system.generator_defs, system.xstar, values, options.cse)
        gen_body = _generator_body(system, gen, scalar)
    except LiteralRangeError as exc:
        raise InputError("parameters", f"a constant of the steady-state generators, {exc.value:.9g}, does not fit "
                                       f"{scalar.value} (overflow, or below the normal range); rescale the units") from None
    try:
        ref = lower_reference(system, values)
    except LiteralRangeError as exc:
        raise InputError("reference", f"a constant of the reference, {exc.value:.9g}, does not fit {scalar.value}") from None
    c = model.controller
    name, n = model.name, model.n
    lo, hi = c.u_limits if c.u_limits is not None else (-math.inf, math.inf)
    huge = "HUGE_VALF" if scalar is Scalar.FLOAT else "HUGE_VAL"
    power = lower_power(model, printer)
    weights, inv_G = law_constants(model)
    external = model.reference.kind is ReferenceKind.EXTERNAL
    rotating = bool(ref.fields)  # the reference keeps state (trig: recurrence): anchor and advance it
    r_field = (f"{name}_real r[{name.upper()}_N + 1]; /* the r last passed to _step_ref */",) if external else ()
    advance_call = (f"{name}_advance(c);",) if rotating else ()
    store_r = (f"if ((status & {name.upper()}_S_R) == 0u) {{ /* keep r when it is finite */",
               f"    for (i = 0; i <= {name.upper()}_N; ++i) {{", "        c->r[i] = r[i];", "    }", "}") if external else ()
    est = lower_estimator(model, printer, advance_call, store_r)
    tuning = lower_tuning(model, printer)
    return CUnit(
        name=name,
        NAME=name.upper(),
        header=f"{name}.h",
        banner=_banner(model),
        real=scalar.value,
        n=n,
        rate_hz=c.rate_hz,
        status_macros=_status_macros(name.upper(), n),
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
        spow_function=power.spow_function,
        includes=tuple(dict.fromkeys(("<string.h>", *power.includes))),
        **_bit_masks(scalar),
        check_all=_check_all(scalar, n),
        support=power.support + ref.support,
        state_fields=r_field + ref.fields,
        state_functions=_state_functions(name, ref.anchor, ref.advance) if rotating else (),
        anchor_call=(f"{name}_anchor(c);",) if rotating else (),
        advance_call=advance_call,
        init_r=("{", "    int i;", f"    for (i = 0; i <= {name.upper()}_N; ++i) {{", f"        c->r[i] = {lit(0.0)};",
                "    }", "}") if external else (),
        store_r=store_r,
        reference_body=ref.body,
        generator_body=gen_body,
        admissible_body=_admissible_body(model, printer),
        law_locals=power.law_locals,
        law_body=power.law_body,
        power_fill=power.fill_body,
        power_copy=power.copy_body,
        measured=est.measured,
        estimator_types=est.types,
        estimator_fields=est.fields,
        estimator_init=est.init,
        estimators=est.units,
        estimator_api=est.api,
        estimator_cdef=est.cdef,
        tuning_field=tuning.field,
        tuning_count=tuning.count,
        params_fields=tuning.params_fields,
        derived_fields=tuning.derived_fields + power.derived_fields,
        default_tuning=tuning.default_init,
        derive_locals=tuning.derive_locals,
        tuning_check=tuning.check_body,
        tuning_fill=tuning.fill_body,
        tuning_copy=tuning.copy_body,
        params_doc=tuning.params_doc,
        cdef_params=tuning.cdef_params,
        cdef_derived=tuning.cdef_derived + power.cdef_derived,
        operation_count=gen.operation_count() + ref.operation_count,
    )


def _status_macros(NAME: str, n: int) -> tuple[tuple[str, str, str], ...]:
    """(macro, value, comment) of every ``_status`` bit (docs/c-api.md): x_i, r, overflow, saturation."""
    bits = [(f"{NAME}_S_X{i}", i, f"x[{i}] was not finite") for i in range(n)]
    bits += [(f"{NAME}_S_R", n, "r was not finite (_step_ref)"),
             (f"{NAME}_S_OVERFLOW", n + 1, "the result overflowed from finite inputs"),
             (f"{NAME}_S_SAT_LOW", n + 2, "u saturated at u_min"),
             (f"{NAME}_S_SAT_HIGH", n + 3, "u saturated at u_max"),
             (f"{NAME}_S_NO_PARAMS", STATUS_NO_PARAMS_BIT, "no parameter set accepted: the steps return EPARAM")]
    return tuple((macro, f"0x{1 << bit:08x}u", comment) for macro, bit, comment in bits)


def _bit_masks(scalar: Scalar) -> dict[str, str]:
    """The unsigned type of the scalar's bits and its IEEE 754 sign, exponent and mantissa masks."""
    utype, width, mant = _BITS[scalar]
    wrap = (lambda v: f"UINT64_C(0x{v:016x})") if width == 64 else (lambda v: f"0x{v:08x}u")
    return {"bits_type": utype, "sign_mask": wrap(1 << (width - 1)),
            "exp_mask": wrap(((1 << (width - 1 - mant)) - 1) << mant), "mant_mask": wrap((1 << mant) - 1)}


def _check_all(scalar: Scalar, n: int) -> tuple[str, ...]:
    """Statements returning nonzero iff some x[i] is inf or NaN: the OR over i of
    (exp_mask & ~bits(x[i])) - 1 has its sign bit set exactly then.

    Written out over i, in scalars, rather than looped over an array: gcc -O2 neither
    unrolls the loop nor keeps a copied array in registers."""
    masks = _bit_masks(scalar)
    exp, sign, utype = masks["exp_mask"], masks["sign_mask"], masks["bits_type"]
    names = [f"b{i}" for i in range(n)]
    acc = " | ".join(f"(({exp} & ~{b}) - 1u)" for b in names)
    return (f"{utype} {', '.join(names)};", *(f"(void)memcpy(&{b}, &x[{i}], sizeof {b});" for i, b in enumerate(names)),
            f"return (({acc}) & {sign}) != 0u;")


def _state_functions(name: str, anchor: tuple[str, ...], advance: tuple[str, ...]) -> tuple[str, ...]:
    """The static functions that set the reference state from the tick and move it one tick on."""
    lines = ["/* Reference state at c->tick from the tick alone (after _init and _set_tick). */",
             f"static void {name}_anchor({name}_ctrl *c)", "{", *("    " + a for a in anchor), "}", "",
             "/* Reference state one tick on (after each step). */",
             f"static inline void {name}_advance({name}_ctrl *c)", "{", *("    " + a for a in advance), "}"]
    return tuple(lines)


def _admissible_body(model: Model, printer: ScalarCPrinter) -> tuple[str, ...]:
    """C for the polynomial _set_params tests: K (chain) or the linearised closed loop (physical).

    The numbers and the order of the terms are those of ``acceptance.SetParamsRule``.
    """
    n = model.n
    if model.controller.coordinates is Coordinates.CHAIN:
        return tuple(f"poly[{i}] = p->k[{i}];" for i in range(n))
    a0, M = physical_polynomial(model)
    lines = []
    for i in range(n):
        terms = [printer.literal(a0[i])]
        terms += [f"{printer.literal(M[i, j])} * (gain * p->k[{j}] * scale[{j}])" for j in range(n) if M[i, j] != 0]
        lines.append(f"poly[{i}] = {' + '.join(terms)};")
    return tuple(lines)


def _banner(model: Model) -> tuple[str, ...]:
    lines = [f"Generated by ftcgen {__version__}. Do not edit; regenerate from the model file."]
    for line in (model.description or "").splitlines() or [""]:
        safe = comment_text(line)
        if safe.strip():
            lines.append("Model: " + safe.strip())
    return tuple(lines)


def comment_text(line: str) -> str:
    """User text made safe inside a C comment (and the ``#`` comments of the build snippets).

    Printable ASCII only: other characters are written ``<U+00E9>`` (a source character
    set the C standard does not promise, and no ``?`` that could pair up); nothing can
    close or open a comment (``*/``, ``/*``), continue the line (``\\``) or form a
    trigraph (``??/`` is a backslash under ``-trigraphs``; ``-Wtrigraphs`` warns on every
    one), so a description compiles under every strict flag set.
    """
    safe = "".join(ch if 32 <= ord(ch) < 127 else f"<U+{ord(ch):04X}>" for ch in line)
    safe = safe.replace("\\", "/").replace("*/", "* /").replace("/*", "/ *")
    return re.sub(r"\?(?=\?)", "? ", safe)  # no two question marks in a row: no trigraph


def _generator_body(system: SymbolicSystem, gen: Schedule, scalar: Scalar) -> tuple[str, ...]:
    names = {r: f"r[{j}]" for j, r in enumerate(system.r)}
    printer = ScalarCPrinter(scalar, names)
    targets = [f"xs[{i}]" for i in range(system.model.n + 1)]
    return statements(gen, printer, targets, f"{system.model.name}_real")

