"""Lower the ``sensors:`` section to the C of the estimator (docs/mathematics.md, the estimator).

Every C statement of the estimator is built here (printer nodes): the per-state updates are unrolled, their
settings read from the accepted parameter set (``lower_tuning``: run-time members of
``<name>_params``); ``templates/estimator.c.jinja``
puts the functions around them. A model without ``sensors:``
lowers to empty fragments, so its C is the full-state controller alone.
"""

from __future__ import annotations

from dataclasses import replace

import sympy as sp


from ftcgen.codegen.cunit import EstimatorFragments, EstimatorUnit
from ftcgen.codegen.printer import (Assign, Blank, Block, Comment, Declare, Define, Eval, For, If, LiteralRangeError,
                                    Function, ScalarCPrinter, Stmt, Struct)
from ftcgen.errors import InputError
from ftcgen.codegen.lower_tuning import LEVANT_FIELDS, tuning_field
from ftcgen.model import Estimator, Model


def lower_estimator(model: Model, printer: ScalarCPrinter, store_r: tuple[str, ...]) -> EstimatorFragments:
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
        restart_body=printer.lines([Assign("e->started", "0u")]),
        check_body=printer.lines([If(f"!{name}_finite(y[{k}])", (Assign("status", f"{NAME}_S_X{i}", "|="),))
                                  for k, i in enumerate(measured)]),
        observe_body=observe,
        store_r=store_r,
    )
    zero = printer.literal(0.0)
    levant = spec.estimator is Estimator.LEVANT
    what = "Levant differentiator (z0, z1)" if levant else "last sample, filtered difference"
    started = Declare("uint32_t", ("started",))
    types = (Define(f"{NAME}_M", str(len(measured)), comment="measured states: the length of y[] of _step_meas"),
             Blank(),
             Comment(("Estimator state (internal): per differentiated state, " + what + ".",)),
             Struct(f"{name}_estimator", (
                 Declare(real, (f"{arrays[0]}[{nd}]", f"{arrays[1]}[{nd}]")),
                 Declare(real, (f"xhat[{NAME}_N]",), comment="the estimate the last step used"),
                 replace(started, comment="0: the next sample is k = 0", align=len(printer.lines([started])[0]) + 4))),
             Blank())
    init = Block((Declare("int", ("i",)),
                  For("i", "0", str(nd), tuple(Assign(f"c->est.{a}[i]", zero) for a in arrays)),
                  For("i", "0", f"{NAME}_N", (Assign("c->est.xhat[i]", zero),)),
                  Assign("c->est.started", "0u")))
    m = len(measured)
    cdef = (Function(f"int {name}_step_meas({name}_ctrl *c, const {real} y[{m}], {real} *u)"),
            Function(f"int {name}_step_meas_ref({name}_ctrl *c, const {real} y[{m}], const {real} r[{n + 1}], "
                     f"{real} *u)"),
            Function(f"void {name}_estimate(const {name}_ctrl *c, {real} xhat[{n}])"),
            Function(f"void {name}_reset_estimator({name}_ctrl *c)"))
    return EstimatorFragments(
        measured=measured,
        types=printer.lines(types),
        fields=printer.lines([Declare(f"{name}_estimator", ("est",))]),
        init=printer.lines([init]),
        units=(est,),
        api=printer.lines(_api(name, NAME)),
        cdef=printer.lines(cdef),
    )


def _api(name: str, NAME: str) -> tuple[Stmt, ...]:
    real = f"{name}_real"
    return (
        Comment(("As _step, from the measured states only: y[k] is the k-th state of sensors.measured. The",
                 "estimator forms xhat (measured states as given, the others from derivative estimates),",
                 f"then the step is exactly _step with xhat. A non-finite y: {NAME}_EINPUT with the safe value,",
                 "the estimator unchanged.")),
        Function(f"int {name}_step_meas({name}_ctrl *c, const {real} y[{NAME}_M], {real} *u)"),
        Comment(("As _step_ref, from the measured states only (a finite y advances the estimator even when r",
                 "is not finite).")),
        Function(f"int {name}_step_meas_ref({name}_ctrl *c, const {real} y[{NAME}_M],\n"
                  f"                      const {real} r[{NAME}_N + 1], {real} *u)"),
        Function(f"void {name}_estimate(const {name}_ctrl *c, {real} xhat[{NAME}_N])",
                  comment="The estimate xhat the last _step_meas / _step_meas_ref used (zeros after _init)."),
        Function(f"void {name}_reset_estimator({name}_ctrl *c)",
                  comment="The next sample is k = 0 again (e.g. after an encoder fault); "
                          "call it from the steps' context."),
    )


def _observe_body(model: Model, printer: ScalarCPrinter, measured: tuple[int, ...],
                  diffs: tuple[int, ...]) -> tuple[str, ...]:
    """Statements of ``_estimator_update``: the derivative estimates, then xhat, then the finiteness checks."""
    spec = model.sensors
    assert spec is not None
    source = {i: k for k, i in enumerate(measured)}  # state index -> y index
    levant = spec.estimator is Estimator.LEVANT
    first: list[Stmt] = []
    update: list[Stmt] = []
    for j, i in enumerate(diffs):
        y = f"y[{source[i]}]"
        if levant:
            first += [Assign(f"e->z0[{j}]", y), Assign(f"e->z1[{j}]", printer.literal(0.0))]
            update += _levant_update(printer, j, y, model.controller.rate_hz, model.name)
        else:
            first += [Assign(f"e->prev[{j}]", y), Assign(f"e->d[{j}]", printer.literal(0.0))]
            update += _difference_update(printer, j, y, model.controller.rate_hz)
    nodes: list[Stmt] = [] if diffs else [Eval("(void)d", comment="every state is measured: no settings")]
    nodes.append(If("e->started == 0u", (*first, Assign("e->started", "1u")), tuple(update) if update else None,
                    comment="k = 0: D = 0"))
    nodes += _xhat_lines(model, printer, source, diffs, "e->z1" if levant else "e->d")
    checks = [f"e->xhat[{i}]" for i in range(model.n) if i not in source]
    checks += [f"e->z0[{j}]" for j in range(len(diffs))] if levant else []
    for value in checks:  # a finite y can still overflow (|y| near the top of the type)
        overflow = Assign("status", f"{model.name.upper()}_S_OVERFLOW", "|=")
        nodes.append(If(f"!{model.name}_finite({value})", (overflow,)))
    return printer.lines(nodes)


def _difference_update(printer: ScalarCPrinter, j: int, y: str, rate_hz: int) -> list[Stmt]:
    """D_k = D_{k-1} + a ((y_k - y_{k-1}) / h - D_{k-1}); with a = 1 (no low-pass) D_k is the raw difference.

    a is the run-time d->a[j] (``lower_tuning``); the branch keeps cutoff_hz = 0 the exact raw difference.
    """
    raw = f"({y} - e->prev[{j}]) * {printer.literal(float(rate_hz))}"  # / h, as a product: rate is exact
    return [If(f"d->a[{j}] == {printer.literal(1.0)}", (Assign(f"e->d[{j}]", raw),),
               (Assign(f"e->d[{j}]", f"d->a[{j}] * ({raw} - e->d[{j}])", "+="),)),
            Assign(f"e->prev[{j}]", y)]


def _levant_update(printer: ScalarCPrinter, j: int, y: str, rate_hz: int, name: str) -> list[Stmt]:
    """The implicit first-order differentiator (docs/mathematics.md, the estimator), s without cancellation.

    Its L-dependent constants are the run-time d->lc .. d->lstep (``lower_tuning``).
    """
    lit = printer.literal
    c, b, b2, step = (f"d->{f}[{j}]" for f in LEVANT_FIELDS)
    fabs, sqrt = printer.func("fabs"), printer.func("sqrt")
    real = f"{name}_real"

    def let(var: str, value: str) -> Declare:
        return Declare(real, (var,), value, const=True)

    inside = (Assign(f"e->z1[{j}]", f"w * {lit(float(rate_hz))}", "-="), Assign(f"e->z0[{j}]", y))
    outside = (let("excess", f"aw - {c}"),
               let("s", f"({lit(2.0)} * excess) / ({b} + {sqrt}({b2} + {lit(4.0)} * excess))"),
               let("sg", f"(w > {lit(0.0)}) ? {lit(1.0)} : -{lit(1.0)}"),
               Assign(f"e->z1[{j}]", f"sg * {step}", "-="),
               Assign(f"e->z0[{j}]", f"{y} + sg * (s * s)"))
    return [Block((let("w", f"e->z0[{j}] + {lit(1.0 / rate_hz)} * e->z1[{j}] - {y}"), let("aw", f"{fabs}(w)"),
                   If(f"aw <= {c}", inside, outside, comment="inside the boundary layer: z0 lands on y")))]


def _xhat_lines(model: Model, printer: ScalarCPrinter, source: dict[int, int], diffs: tuple[int, ...],
                derivative: str) -> list[Stmt]:
    """xhat in state order: y for a measured state, (D_i - phi_i(xhat_1..xhat_i)) / g_i for x_{i+1}."""
    names = {s: f"e->xhat[{i}]" for i, s in enumerate(model.state_symbols)}
    local = ScalarCPrinter(printer.scalar, names)
    values = model.parameter_values
    nodes: list[Stmt] = []
    for i in range(model.n):
        if i in source:
            nodes.append(Assign(f"e->xhat[{i}]", f"y[{source[i]}]"))
            continue
        j = diffs.index(i - 1)
        phi = sp.sympify(model.phis[i - 1]).xreplace(values)
        g = float(sp.sympify(model.gains[i - 1]).xreplace(values))
        rhs = f"{derivative}[{j}]" if phi == 0 else f"({derivative}[{j}] - ({local.doprint(phi)}))"
        nodes.append(Assign(f"e->xhat[{i}]", rhs if g == 1.0 else f"{rhs} * {local.literal(1.0 / g)}"))
    return nodes
