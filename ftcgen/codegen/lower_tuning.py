"""Lower the estimator's settings to run-time fields of ``<name>_params`` (docs/mathematics.md, the estimator).

``cutoff_hz`` (difference) or ``lipschitz`` (levant), one entry per differentiated
state, are members of ``<name>_params`` with the file's values as defaults, so the
filter is tuned by ``_set_params`` without reflashing. ``_derive`` validates them with
the rule of the frontend (cutoff in [0, rate / 2), L > 0) in the scalar type, and turns
them into the constants the update uses (``<name>_derived``): the low-pass coefficient
a = 1 - exp(-2 pi cutoff h), or Levant's h^2 lambda0 L, h lambda1 sqrt(L),
h^2 lambda1^2 L and h lambda0 L, each required to be a normal number (as the gains'
scales are), so no flush-to-zero build behaves differently. The Python mirror of this
rule is in ``symbolic.acceptance.SetParamsRule`` (its last check), from the same
constants (``acceptance.tuning_constants``).
"""

from __future__ import annotations

from dataclasses import replace

from ftcgen.codegen.cunit import TuningFragments
from ftcgen.codegen.printer import Assign, Declare, For, If, Return, ScalarCPrinter, Stmt
from ftcgen.model import Estimator, Model
from ftcgen.symbolic.acceptance import LEVANT_FIELDS, tuning_constants


def tuning_field(model: Model) -> str:
    """``cutoff_hz`` or ``lipschitz``: the params member (and ``sensors:`` key) of the model's estimator."""
    assert model.sensors is not None
    return model.sensors.field


def lower_tuning(model: Model, printer: ScalarCPrinter) -> TuningFragments:
    """The fragments of the model's estimator settings in the printer's scalar type."""
    spec = model.sensors
    values = spec.values(model.states) if spec is not None else ()
    if spec is None or not values:
        return TuningFragments()
    real, lit = f"{model.name}_real", printer.literal
    field, count = spec.field, len(values)
    states = ", ".join(f"x[{i}]" for i in spec.differentiated(model.states))
    const = {key: lit(v) for key, v in tuning_constants(model.controller.rate_hz).items()}
    rule = _levant if spec.estimator is Estimator.LEVANT else _difference
    what, derived, check, fill, copy, locals_ = rule(model, printer, field, count, states, const)

    def loop(body: tuple[Stmt, ...]) -> tuple[str, ...]:
        return printer.lines([For("i", "0", str(count), body)])

    return TuningFragments(
        field=field, count=count,
        params_fields=printer.lines([Declare(real, (f"{field}[{count}]",), comment=what)]),
        derived_fields=printer.lines([derived]),
        default_init=f", {{ {', '.join(lit(v) for v in values)} }}",
        derive_locals=printer.lines(locals_),
        check_body=loop(check),
        fill_body=loop(fill),
        copy_body=loop(copy),
        params_doc=("takes effect at the start of the next step. Also required: the estimator's settings",
                    "(cutoff_hz finite in [0, RATE_HZ / 2); lipschitz finite and > 0, with h^2 lambda0 L,",
                    "h lambda1 sqrt(L), h^2 lambda1^2 L and h lambda0 L normal numbers); a new setting takes",
                    "effect with the set and keeps the estimator's state (no restart)."),
        cdef_params=printer.lines([Declare(real, (f"{field}[{count}]",))]),
        cdef_derived=printer.lines([replace(derived, comment="")]),
    )


_Rule = tuple[str, Declare, tuple[Stmt, ...], tuple[Stmt, ...], tuple[Stmt, ...], tuple[Stmt, ...]]


def _levant(model: Model, printer: ScalarCPrinter, field: str, count: int, states: str,
            const: dict[str, str]) -> _Rule:
    """Levant's L: > 0 and finite, its four constants normal numbers."""
    name, NAME, real = model.name, model.name.upper(), f"{model.name}_real"
    p = f"p->{field}[i]"
    arrays = tuple(f"{f}[{count}]" for f in LEVANT_FIELDS)
    normal = " && ".join(f"{name}_normal({f}[i])" for f in LEVANT_FIELDS)
    check = (If(f"!({name}_finite({p}) && {p} > {printer.literal(0.0)})", (Return(f"{NAME}_EPARAM"),)),
             Assign("lc[i]", f"{const['lc']} * {p}"),
             Assign("lb[i]", f"{const['lb']} * {printer.func('sqrt')}({p})"),
             Assign("lb2[i]", f"{const['lb2']} * {p}"),
             Assign("lstep[i]", f"{const['lstep']} * {p}"),
             If(f"!({normal})", (Return(f"{NAME}_EPARAM",
                                        comment="L so small or so large that a constant is not a normal number"),)))
    return (f"levant: L, a bound on |x_i''|, > 0 and finite; one per differentiated state ({states})",
            Declare(real, arrays, comment="levant: h^2 l0 L, h l1 sqrt(L), h^2 l1^2 L, h l0 L"),
            check,
            tuple(Assign(f"d->{f}[i]", f"{f}[i]") for f in LEVANT_FIELDS),
            tuple(Assign(f"dst->{f}[i]", f"src->{f}[i]") for f in LEVANT_FIELDS),
            (Declare(real, arrays),))


def _difference(model: Model, printer: ScalarCPrinter, field: str, count: int, states: str,
                const: dict[str, str]) -> _Rule:
    """The difference's low-pass corner: finite, in [0, rate / 2); its coefficient a (1: no low-pass)."""
    NAME, real, lit = model.name.upper(), f"{model.name}_real", printer.literal
    p, zero, one = f"p->{field}[i]", lit(0.0), lit(1.0)
    check = (If(f"!({model.name}_finite({p}) && {p} >= {zero} && {p} < {const['nyquist']})",
                (Return(f"{NAME}_EPARAM"),)),)
    low_pass = f"{one} - {printer.func('exp')}({const['minus_2pi_h']} * {p})"
    fill = (Assign("d->a[i]", f"({p} == {zero}) ? {one} : {low_pass}"),)
    return (f"difference: low-pass corner in Hz, 0 (none) <= . < {NAME}_RATE_HZ / 2; one per differentiated "
            f"state ({states})",
            Declare(real, (f"a[{count}]",), comment="difference: 1 - exp(-2 pi cutoff_hz h), 1 without low-pass"),
            check, fill, (Assign("dst->a[i]", "src->a[i]"),), ())
