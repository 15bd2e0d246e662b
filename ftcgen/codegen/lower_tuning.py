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

from dataclasses import dataclass

from ftcgen.codegen.printer import ScalarCPrinter
from ftcgen.model import Estimator, Model
from ftcgen.symbolic.acceptance import LEVANT_FIELDS, tuning_constants


@dataclass(frozen=True)
class TuningFragments:
    """The C of the run-time estimator settings; all empty without one (no sensors, or nothing differentiated)."""

    field: str = ""  # the <name>_params member: "cutoff_hz" or "lipschitz"
    count: int = 0  # its entries: one per differentiated state, in state order
    params_fields: tuple[str, ...] = ()  # members of <name>_params
    derived_fields: tuple[str, ...] = ()  # members of <name>_derived
    default_init: str = ""  # appended to the initializer of the defaults: ", { v1, v2 }"
    derive_locals: tuple[str, ...] = ()  # _derive: declarations of the constants being checked
    check_body: tuple[str, ...] = ()  # _derive: return EPARAM unless the settings are admissible
    fill_body: tuple[str, ...] = ()  # _derive: the derived constants into d
    copy_body: tuple[str, ...] = ()  # _copy: the derived constants, member by member
    params_doc: tuple[str, ...] = ("takes effect at the start of the next step. */",)  # end of _set_params' comment
    cdef_params: tuple[str, ...] = ()  # the bench's cffi declaration of the params member
    cdef_derived: tuple[str, ...] = ()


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
    name, NAME, real, lit = model.name, model.name.upper(), f"{model.name}_real", printer.literal
    field, count = spec.field, len(values)
    states = ", ".join(f"x[{i}]" for i in spec.differentiated(model.states))
    k = lit(0.0)
    const = {key: lit(v) for key, v in tuning_constants(model.controller.rate_hz).items()}
    loop = f"for (i = 0; i < {count}; ++i) {{"
    if spec.estimator is Estimator.LEVANT:
        what = f"levant: L, a bound on |x_i''|, > 0 and finite; one per differentiated state ({states})"
        derived = (f"{real} {', '.join(f'{f}[{count}]' for f in LEVANT_FIELDS)}; /* levant: h^2 l0 L, h l1 sqrt(L), "
                   "h^2 l1^2 L, h l0 L */",)
        check = [loop, f"    if (!({name}_finite(p->{field}[i]) && p->{field}[i] > {k})) {{",
                 f"        return {NAME}_EPARAM;", "    }",
                 f"    lc[i] = {const['lc']} * p->{field}[i];",
                 f"    lb[i] = {const['lb']} * {printer.func('sqrt')}(p->{field}[i]);",
                 f"    lb2[i] = {const['lb2']} * p->{field}[i];",
                 f"    lstep[i] = {const['lstep']} * p->{field}[i];",
                 f"    if (!({name}_normal(lc[i]) && {name}_normal(lb[i]) && {name}_normal(lb2[i]) && "
                 f"{name}_normal(lstep[i]))) {{",
                 f"        return {NAME}_EPARAM; /* L so small or so large that a constant is not a normal number */",
                 "    }", "}"]
        fill = [loop, *(f"    d->{f}[i] = {f}[i];" for f in LEVANT_FIELDS), "}"]
        copy = [loop, *(f"    dst->{f}[i] = src->{f}[i];" for f in LEVANT_FIELDS), "}"]
        locals_ = f"{real} {', '.join(f'{f}[{count}]' for f in LEVANT_FIELDS)};"
    else:
        what = f"difference: low-pass corner in Hz, 0 (none) <= . < {NAME}_RATE_HZ / 2; one per differentiated " \
               f"state ({states})"
        derived = (f"{real} a[{count}]; /* difference: 1 - exp(-2 pi cutoff_hz h), 1 without low-pass */",)
        check = [loop, f"    if (!({name}_finite(p->{field}[i]) && p->{field}[i] >= {k} && "
                       f"p->{field}[i] < {const['nyquist']})) {{",
                 f"        return {NAME}_EPARAM;", "    }", "}"]
        fill = [loop, f"    d->a[i] = (p->{field}[i] == {k}) ? {lit(1.0)} : "
                      f"{lit(1.0)} - {printer.func('exp')}({const['minus_2pi_h']} * p->{field}[i]);", "}"]
        copy = [loop, "    dst->a[i] = src->a[i];", "}"]
        locals_ = ""
    return TuningFragments(
        field=field, count=count,
        params_fields=(f"{real} {field}[{count}]; /* {what} */",),
        derived_fields=derived,
        default_init=f", {{ {', '.join(lit(v) for v in values)} }}",
        derive_locals=(locals_,) if locals_ else (),
        check_body=tuple(check),
        fill_body=tuple(fill),
        copy_body=tuple(copy),
        params_doc=("takes effect at the start of the next step. Also required: the estimator's settings",
                    "(cutoff_hz finite in [0, RATE_HZ / 2); lipschitz finite and > 0, with h^2 lambda0 L,",
                    "h lambda1 sqrt(L), h^2 lambda1^2 L and h lambda0 L normal numbers); a new setting takes",
                    "effect with the set and keeps the estimator's state (no restart). */"),
        cdef_params=(f"{real} {field}[{count}];",),
        cdef_derived=(derived[0].split(" /*")[0],),
    )
