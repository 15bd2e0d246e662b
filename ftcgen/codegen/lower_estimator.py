"""Lower the ``sensors:`` section to the C of the estimator (docs/mathematics.md, the estimator).

Every C string of the estimator is made here: the per-state updates are unrolled, their
settings read from the accepted parameter set (``lower_tuning``: run-time members of
``<name>_params``); ``templates/estimator.c.jinja``
puts the functions around them. A model without ``sensors:``
lowers to empty fragments, so its C is the full-state controller alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ftcgen.codegen.cunit import EstimatorUnit
from ftcgen.codegen.printer import LiteralRangeError, ScalarCPrinter
from ftcgen.errors import InputError
from ftcgen.codegen.lower_tuning import LEVANT_FIELDS, tuning_field
from ftcgen.model import Estimator, Model


@dataclass(frozen=True)
class EstimatorFragments:
    """The estimator's C, by where it goes in the controller's files."""

    measured: tuple[int, ...] = ()  # index in x of each y[k]; () without sensors
    types: tuple[str, ...] = ()  # header: <NAME>_M and the estimator's state struct
    fields: tuple[str, ...] = ()  # members of <name>_ctrl
    init: tuple[str, ...] = ()  # statements of _init
    units: tuple[EstimatorUnit, ...] = ()  # what templates/estimator.c.jinja renders: () or one
    api: tuple[str, ...] = ()  # header prototypes
    cdef: tuple[str, ...] = ()  # the bench's cffi declarations


def lower_estimator(model: Model, printer: ScalarCPrinter, advance_call: tuple[str, ...],
                    store_r: tuple[str, ...]) -> EstimatorFragments:
    """The fragments of ``model.sensors`` (empty without one) in the printer's scalar type."""
    spec = model.sensors
    if spec is None:
        return EstimatorFragments()
    name, NAME, n = model.name, model.name.upper(), model.n
    real = f"{name}_real"
    measured = spec.measured_index(model.states)
    diffs = spec.differentiated(model.states)
    arrays = ("z0", "z1") if spec.estimator is Estimator.LEVANT else ("prev", "d")
    nd = max(1, len(diffs))  # a C array needs one element even when all states are measured
    try:
        observe = _observe_body(model, printer, measured, diffs)
    except LiteralRangeError as exc:
        raise InputError(f"sensors.{tuning_field(model)}", f"an estimator constant, {exc.value:.9g}, does not fit "
                                                         f"{model.codegen.scalar.value}") from None
    est = EstimatorUnit(
        name=name, NAME=NAME, zero=printer.literal(0.0),
        restart_body=("e->started = 0u;",),
        check_body=tuple(line for k, i in enumerate(measured)
                         for line in (f"if (!{name}_finite(y[{k}])) {{", f"    status |= {NAME}_S_X{i};", "}")),
        observe_body=observe,
        advance_call=advance_call,
        store_r=store_r,
    )
    zero = printer.literal(0.0)
    what = "Levant differentiator (z0, z1)" if spec.estimator is Estimator.LEVANT else "last sample, filtered difference"
    return EstimatorFragments(
        measured=measured,
        types=(f"#define {NAME}_M {len(measured)} /* measured states: the length of y[] of _step_meas */", "",
               "/* Estimator state (internal): per differentiated state, " + what + ". */",
               "typedef struct {",
               f"    {real} {arrays[0]}[{nd}], {arrays[1]}[{nd}];",
               f"    {real} xhat[{NAME}_N]; /* the estimate the last step used */",
               "    uint32_t started;     /* 0: the next sample is k = 0 */",
               f"}} {name}_estimator;", ""),
        fields=(f"{name}_estimator est;",),
        init=("{", "    int i;", f"    for (i = 0; i < {nd}; ++i) {{",
              f"        c->est.{arrays[0]}[i] = {zero};", f"        c->est.{arrays[1]}[i] = {zero};", "    }",
              f"    for (i = 0; i < {NAME}_N; ++i) {{", f"        c->est.xhat[i] = {zero};", "    }",
              "    c->est.started = 0u;", "}"),
        units=(est,),
        api=_api(name, NAME),
        cdef=(f"int {name}_step_meas({name}_ctrl *c, const {real} y[{len(measured)}], {real} *u);",
              f"int {name}_step_meas_ref({name}_ctrl *c, const {real} y[{len(measured)}], const {real} r[{n + 1}], "
              f"{real} *u);",
              f"void {name}_estimate(const {name}_ctrl *c, {real} xhat[{n}]);",
              f"void {name}_reset_estimator({name}_ctrl *c);"),
    )


def _api(name: str, NAME: str) -> tuple[str, ...]:
    real = f"{name}_real"
    return (
        "/* As _step, from the measured states only: y[k] is the k-th state of sensors.measured. The",
        " * estimator forms xhat (measured states as given, the others from derivative estimates),",
        f" * then the step is exactly _step with xhat. A non-finite y: {NAME}_EINPUT with the safe value,",
        " * the estimator unchanged. */",
        f"int {name}_step_meas({name}_ctrl *c, const {real} y[{NAME}_M], {real} *u);",
        "/* As _step_ref, from the measured states only (a finite y advances the estimator even when r",
        " * is not finite). */",
        f"int {name}_step_meas_ref({name}_ctrl *c, const {real} y[{NAME}_M],",
        f"                      const {real} r[{NAME}_N + 1], {real} *u);",
        "/* The estimate xhat the last _step_meas / _step_meas_ref used (zeros after _init). */",
        f"void {name}_estimate(const {name}_ctrl *c, {real} xhat[{NAME}_N]);",
        "/* The next sample is k = 0 again (e.g. after an encoder fault); call it from the steps' context. */",
        f"void {name}_reset_estimator({name}_ctrl *c);",
    )


def _observe_body(model: Model, printer: ScalarCPrinter, measured: tuple[int, ...],
                  diffs: tuple[int, ...]) -> tuple[str, ...]:
    """Statements of ``_estimator_update``: the derivative estimates, then xhat, then the finiteness checks."""
    spec = model.sensors
    assert spec is not None
    source = {i: k for k, i in enumerate(measured)}  # state index -> y index
    levant = spec.estimator is Estimator.LEVANT
    first, update = [], []
    for j, i in enumerate(diffs):
        y = f"y[{source[i]}]"
        if levant:
            first += [f"e->z0[{j}] = {y};", f"e->z1[{j}] = {printer.literal(0.0)};"]
            update += _levant_update(printer, j, y, model.controller.rate_hz, model.name)
        else:
            first += [f"e->prev[{j}] = {y};", f"e->d[{j}] = {printer.literal(0.0)};"]
            update += _difference_update(printer, j, y, model.controller.rate_hz)
    lines = [] if diffs else ["(void)d; /* every state is measured: no settings */"]
    lines += ["if (e->started == 0u) { /* k = 0: D = 0 */", *("    " + s for s in first), "    e->started = 1u;"]
    lines += ["} else {", *("    " + s for s in update), "}"] if update else ["}"]
    lines += _xhat_lines(model, printer, source, diffs, "e->z1" if levant else "e->d")
    checks = [f"e->xhat[{i}]" for i in range(model.n) if i not in source]
    checks += [f"e->z0[{j}]" for j in range(len(diffs))] if levant else []
    for value in checks:  # a finite y can still overflow (|y| near the top of the type)
        lines += [f"if (!{model.name}_finite({value})) {{", f"    status |= {model.name.upper()}_S_OVERFLOW;", "}"]
    return tuple(lines)


def _difference_update(printer: ScalarCPrinter, j: int, y: str, rate_hz: int) -> list[str]:
    """D_k = D_{k-1} + a ((y_k - y_{k-1}) / h - D_{k-1}); with a = 1 (no low-pass) D_k is the raw difference.

    a is the run-time d->a[j] (``lower_tuning``); the branch keeps cutoff_hz = 0 the exact raw difference.
    """
    raw = f"({y} - e->prev[{j}]) * {printer.literal(float(rate_hz))}"  # / h, as a product: rate is exact
    return [f"if (d->a[{j}] == {printer.literal(1.0)}) {{", f"    e->d[{j}] = {raw};", "} else {",
            f"    e->d[{j}] += d->a[{j}] * ({raw} - e->d[{j}]);", "}", f"e->prev[{j}] = {y};"]


def _levant_update(printer: ScalarCPrinter, j: int, y: str, rate_hz: int, name: str) -> list[str]:
    """The implicit first-order differentiator (docs/mathematics.md, the estimator), s without cancellation.

    Its L-dependent constants are the run-time d->lc .. d->lstep (``lower_tuning``).
    """
    lit = printer.literal
    c, b, b2, step = (f"d->{f}[{j}]" for f in LEVANT_FIELDS)
    fabs, sqrt = printer.func("fabs"), printer.func("sqrt")
    return [
        "{",
        f"    const {name}_real w = e->z0[{j}] + {lit(1.0 / rate_hz)} * e->z1[{j}] - {y};",
        f"    const {name}_real aw = {fabs}(w);",
        f"    if (aw <= {c}) {{ /* inside the boundary layer: z0 lands on y */",
        f"        e->z1[{j}] -= w * {lit(float(rate_hz))};",
        f"        e->z0[{j}] = {y};",
        "    } else {",
        f"        const {name}_real excess = aw - {c};",
        f"        const {name}_real s = ({lit(2.0)} * excess) / ({b} + {sqrt}({b2} + {lit(4.0)} * excess));",
        f"        const {name}_real sg = (w > {lit(0.0)}) ? {lit(1.0)} : -{lit(1.0)};",
        f"        e->z1[{j}] -= sg * {step};",
        f"        e->z0[{j}] = {y} + sg * (s * s);",
        "    }",
        "}",
    ]


def _xhat_lines(model: Model, printer: ScalarCPrinter, source: dict[int, int], diffs: tuple[int, ...],
                derivative: str) -> list[str]:
    """xhat in state order: y for a measured state, (D_i - phi_i(xhat_1..xhat_i)) / g_i for x_{i+1}."""
    names = {s: f"e->xhat[{i}]" for i, s in enumerate(model.state_symbols)}
    local = ScalarCPrinter(printer.scalar, names)
    values = model.parameter_values
    lines = []
    for i in range(model.n):
        if i in source:
            lines.append(f"e->xhat[{i}] = y[{source[i]}];")
            continue
        j = diffs.index(i - 1)
        phi = sp.sympify(model.phis[i - 1]).xreplace(values)
        g = float(sp.sympify(model.gains[i - 1]).xreplace(values))
        rhs = f"{derivative}[{j}]" if phi == 0 else f"({derivative}[{j}] - ({local.doprint(phi)}))"
        lines.append(f"e->xhat[{i}] = {rhs};" if g == 1.0 else f"e->xhat[{i}] = {rhs} * {local.literal(1.0 / g)};")
    return lines

