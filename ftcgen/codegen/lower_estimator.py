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
    measured = spec.measured_index(model.states)
    diffs = spec.differentiated(model.states)
    counts = spec.counts()
    arrays = _arrays(spec.estimator, bool(counts))
    nd = max(1, len(diffs))  # a C array needs one element even when all states are measured
    try:
        observe = _observe_body(model, printer, measured, diffs)
        check = _counts_check(printer, NAME, measured, counts) if counts else _real_check(printer, name, NAME, measured)
    except LiteralRangeError as exc:
        key = "counts_per_unit" if counts and exc.value in _count_constants(counts, model.controller.rate_hz) \
            else tuning_field(model)
        raise InputError(f"sensors.{key}", f"an estimator constant, {exc.value:.9g}, does not fit "
                                           f"{model.codegen.scalar.value}") from None
    est = EstimatorUnit(
        name=name, NAME=NAME, zero=printer.literal(0.0),
        restart_body=printer.lines([Assign("e->started", "0u")]),
        check_body=check,
        observe_body=observe,
        store_r=store_r,
        counts=bool(counts),
    )
    types, init = _state(model, printer, len(measured), nd, arrays, bool(counts))
    cdef = _cdef(name, len(measured), n, bool(counts))
    return EstimatorFragments(
        measured=measured,
        counts_per_unit=counts,
        types=printer.lines(types),
        fields=printer.lines([Declare(f"{name}_estimator", ("est",))]),
        init=printer.lines([init]),
        units=(est,),
        api=printer.lines(_api(name, NAME) + (_counts_api(name, NAME) if counts else ())),
        cdef=printer.lines(cdef),
    )


def _state(model: Model, printer: ScalarCPrinter, m: int, nd: int, arrays: tuple[str, ...],
           counts: bool) -> tuple[tuple[Stmt, ...], Block]:
    """The header's <NAME>_M and estimator struct, and the statements of _init that clear it."""
    name, NAME = model.name, model.name.upper()
    real, zero = f"{name}_real", printer.literal(0.0)
    levant = model.sensors is not None and model.sensors.estimator is Estimator.LEVANT
    what = "Levant differentiator (z0, z1)" if levant else "last sample, filtered difference"
    if counts:
        what = "Levant differentiator (z0 - the last sample, z1)" if levant else "filtered difference"
    started = Declare("uint32_t", ("started",))
    count_fields = (Declare("int32_t", (f"cnt[{NAME}_M]",), comment="the last counts given"),
                    Declare("int64_t", (f"pos[{NAME}_M]",), comment="counts: the first sample since a restart, "
                                                                     "plus every increment since")) if counts else ()
    types = (Define(f"{NAME}_M", str(m), comment="measured states: the length of y[] of _step_meas"),
             Blank(),
             Comment(("Estimator state (internal): per differentiated state, " + what + ".",)),
             Struct(f"{name}_estimator", (
                 *count_fields,
                 Declare(real, tuple(f"{a}[{nd}]" for a in arrays)),
                 Declare(real, (f"xhat[{NAME}_N]",), comment="the estimate the last step used"),
                 replace(started, comment="0: the next sample is k = 0", align=len(printer.lines([started])[0]) + 4))),
             Blank())
    count_init = (For("i", "0", f"{NAME}_M", (Assign("c->est.cnt[i]", "0"), Assign("c->est.pos[i]", "0"))),) \
        if counts else ()
    init = Block((Declare("int", ("i",)),
                  For("i", "0", str(nd), tuple(Assign(f"c->est.{a}[i]", zero) for a in arrays)),
                  *count_init,
                  For("i", "0", f"{NAME}_N", (Assign("c->est.xhat[i]", zero),)),
                  Assign("c->est.started", "0u")))
    return types, init


def _cdef(name: str, m: int, n: int, counts: bool) -> tuple[Function, ...]:
    """The bench's cffi declarations of the estimator's functions."""
    real = f"{name}_real"
    return (Function(f"int {name}_step_meas({name}_ctrl *c, const {real} y[{m}], {real} *u)"),
            Function(f"int {name}_step_meas_ref({name}_ctrl *c, const {real} y[{m}], const {real} r[{n + 1}], "
                     f"{real} *u)"),
            *((Function(f"int {name}_step_counts({name}_ctrl *c, const int32_t counts[{m}], {real} *u)"),
               Function(f"int {name}_step_counts_ref({name}_ctrl *c, const int32_t counts[{m}], "
                        f"const {real} r[{n + 1}], {real} *u)")) if counts else ()),
            Function(f"void {name}_estimate(const {name}_ctrl *c, {real} xhat[{n}])"),
            Function(f"void {name}_reset_estimator({name}_ctrl *c)"))


def _arrays(estimator: Estimator, counts: bool) -> tuple[str, ...]:
    """The estimator's real arrays, one entry per differentiated state.

    With counts the difference needs no last sample (the increment is formed in integers) and Levant's z0 is
    kept as its distance from the last sample, so neither depends on how far from 0 the counts are.
    """
    if estimator is Estimator.LEVANT:
        return ("zeta", "z1") if counts else ("z0", "z1")
    return ("d",) if counts else ("prev", "d")


def _count_constants(counts: tuple[float, ...], rate_hz: int) -> set[float]:
    """The literals the counts bring (a float overflow of one of them names sensors.counts_per_unit)."""
    return {v for c in counts for v in (c, 1.0 / c, rate_hz / c)}


def _real_check(printer: ScalarCPrinter, name: str, NAME: str, measured: tuple[int, ...]) -> tuple[str, ...]:
    return printer.lines([If(f"!{name}_finite(y[{k}])", (Assign("status", f"{NAME}_S_X{i}", "|="),))
                          for k, i in enumerate(measured)])


def _counts_check(printer: ScalarCPrinter, NAME: str, measured: tuple[int, ...],
                  counts: tuple[float, ...]) -> tuple[str, ...]:
    """_step_meas of integer encoders: counts[k] = rint(y[k] * counts_per_unit), the state's bit unless it is
    finite and in the int32 range (the finiteness test first: the comparisons alone would pass no NaN, but
    a build with finite-math assumptions may fold them)."""
    lit, rint, name = printer.literal, printer.func("rint"), NAME.lower()
    nodes: list[Stmt] = []
    for k, i in enumerate(measured):
        bad = Assign("status", f"{NAME}_S_X{i}", "|=")
        inside = f"(v >= {lit(-2147483648.0)}) && (v < {lit(2147483648.0)})"
        convert = (Declare(f"{name}_real", ("v",), f"{rint}(y[{k}] * {lit(counts[k])})", const=True),
                   If(inside, (Assign(f"counts[{k}]", "(int32_t)v"),), (bad,)))
        nodes.append(Assign(f"counts[{k}]", "0"))
        nodes.append(If(f"!{name}_finite(y[{k}])", (bad,), convert))
    return printer.lines(nodes)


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


def _counts_api(name: str, NAME: str) -> tuple[Stmt, ...]:
    real = f"{name}_real"
    return (
        Comment(("As _step_meas, from integer encoder counts: counts[k] of the k-th state of sensors.measured,",
                 "read from a free-running int32 counter (it may wrap). The increments are formed in integers, so",
                 "the velocity estimate does not depend on how far the counts are from 0; the position is",
                 "the counts times 1 / counts_per_unit. _step_meas takes y[k] = counts[k] / counts_per_unit",
                 f"(rounded to the nearest count; {NAME}_EINPUT outside the int32 range).")),
        Function(f"int {name}_step_counts({name}_ctrl *c, const int32_t counts[{NAME}_M], {real} *u)"),
        Comment(("As _step_meas_ref, from integer encoder counts (the counts advance the estimator even when r",
                 "is not finite).")),
        Function(f"int {name}_step_counts_ref({name}_ctrl *c, const int32_t counts[{NAME}_M],\n"
                 f"                        const {real} r[{NAME}_N + 1], {real} *u)"),
    )


def _observe_body(model: Model, printer: ScalarCPrinter, measured: tuple[int, ...],
                  diffs: tuple[int, ...]) -> tuple[str, ...]:
    """Statements of ``_estimator_update``: the derivative estimates, then xhat, then the finiteness checks."""
    spec = model.sensors
    assert spec is not None
    source = {i: k for k, i in enumerate(measured)}  # state index -> y index
    levant = spec.estimator is Estimator.LEVANT
    counts = spec.counts()
    first: list[Stmt] = []
    update: list[Stmt] = []
    rate = model.controller.rate_hz
    for j, i in enumerate(diffs):
        k = source[i]
        if counts:
            first += [Assign(f"e->{a}[{j}]", printer.literal(0.0)) for a in _arrays(spec.estimator, True)]
            update += (_levant_update(printer, j, _increment(printer, k, 1.0 / counts[k], model.name), rate,
                                      model.name, relative=True) if levant
                       else _counts_difference(printer, j, _increment(printer, k, rate / counts[k], model.name)))
        elif levant:
            first += [Assign(f"e->z0[{j}]", f"y[{k}]"), Assign(f"e->z1[{j}]", printer.literal(0.0))]
            update += _levant_update(printer, j, f"y[{k}]", rate, model.name)
        else:
            first += [Assign(f"e->prev[{j}]", f"y[{k}]"), Assign(f"e->d[{j}]", printer.literal(0.0))]
            update += _difference_update(printer, j, f"y[{k}]", rate)
    nodes: list[Stmt] = [] if diffs else [Eval("(void)d", comment="every state is measured: no settings")]
    if counts:
        first, update = _count_first(len(measured)) + first, _count_update(model.name, len(measured)) + update
    nodes.append(If("e->started == 0u", (*first, Assign("e->started", "1u")), tuple(update) if update else None,
                    comment="k = 0: D = 0"))
    nodes += _xhat_lines(model, printer, source, diffs, "e->z1" if levant else "e->d")
    checks = [f"e->xhat[{i}]" for i in range(model.n) if i not in source]
    checks += [f"e->{'zeta' if counts else 'z0'}[{j}]" for j in range(len(diffs))] if levant else []
    for value in checks:  # a finite y can still overflow (|y| near the top of the type)
        overflow = Assign("status", f"{model.name.upper()}_S_OVERFLOW", "|=")
        nodes.append(If(f"!{model.name}_finite({value})", (overflow,)))
    return printer.lines(nodes)


def _increment(printer: ScalarCPrinter, k: int, scale: float, name: str) -> str:
    """The increment of y[k] since the last sample times ``scale``: from the integer increment dc[k]."""
    return f"(({name}_real)dc[{k}] * {printer.literal(scale)})"


def _count_first(m: int) -> list[Stmt]:
    """k = 0 of the counts: the position starts at the first sample (its int32 value)."""
    return [stmt for k in range(m) for stmt in (Assign(f"e->cnt[{k}]", f"counts[{k}]"),
                                                Assign(f"e->pos[{k}]", f"(int64_t)counts[{k}]"))]


def _count_update(name: str, m: int) -> list[Stmt]:
    """The increments dc[k] since the last sample (wrap-safe, integer), added to the positions."""
    return [Declare("int32_t", (f"dc[{m}]",)),
            *(stmt for k in range(m) for stmt in (Assign(f"dc[{k}]", f"{name}_count_step(counts[{k}], e->cnt[{k}])"),
                                                  Assign(f"e->cnt[{k}]", f"counts[{k}]"),
                                                  Assign(f"e->pos[{k}]", f"(int64_t)dc[{k}]", "+=")))]


def _counts_difference(printer: ScalarCPrinter, j: int, raw: str) -> list[Stmt]:
    """The difference of counts: raw = dc * rate / counts_per_unit, then as ``_difference_update``."""
    return [If(f"d->a[{j}] == {printer.literal(1.0)}", (Assign(f"e->d[{j}]", raw),),
               (Assign(f"e->d[{j}]", f"d->a[{j}] * ({raw} - e->d[{j}])", "+="),))]


def _difference_update(printer: ScalarCPrinter, j: int, y: str, rate_hz: int) -> list[Stmt]:
    """D_k = D_{k-1} + a ((y_k - y_{k-1}) / h - D_{k-1}); with a = 1 (no low-pass) D_k is the raw difference.

    a is the run-time d->a[j] (``lower_tuning``); the branch keeps cutoff_hz = 0 the exact raw difference.
    """
    raw = f"({y} - e->prev[{j}]) * {printer.literal(float(rate_hz))}"  # / h, as a product: rate is exact
    return [If(f"d->a[{j}] == {printer.literal(1.0)}", (Assign(f"e->d[{j}]", raw),),
               (Assign(f"e->d[{j}]", f"d->a[{j}] * ({raw} - e->d[{j}])", "+="),)),
            Assign(f"e->prev[{j}]", y)]


def _levant_update(printer: ScalarCPrinter, j: int, y: str, rate_hz: int, name: str,
                   relative: bool = False) -> list[Stmt]:
    """The implicit first-order differentiator (docs/mathematics.md, the estimator), s without cancellation.

    Its L-dependent constants are the run-time d->lc .. d->lstep (``lower_tuning``). ``relative`` (counts):
    ``y`` is the increment since the last sample and e->zeta is z0 minus the last sample, so the same
    arithmetic runs at every distance from 0 (z0 - y_k = zeta + y_{k-1} - y_k).
    """
    lit = printer.literal
    c, b, b2, step = (f"d->{f}[{j}]" for f in LEVANT_FIELDS)
    fabs, sqrt = printer.func("fabs"), printer.func("sqrt")
    real = f"{name}_real"
    z0, landed = (f"e->zeta[{j}]", lit(0.0)) if relative else (f"e->z0[{j}]", y)

    def let(var: str, value: str) -> Declare:
        return Declare(real, (var,), value, const=True)

    inside = (Assign(f"e->z1[{j}]", f"w * {lit(float(rate_hz))}", "-="), Assign(z0, landed))
    outside = (let("excess", f"aw - {c}"),
               let("s", f"({lit(2.0)} * excess) / ({b} + {sqrt}({b2} + {lit(4.0)} * excess))"),
               let("sg", f"(w > {lit(0.0)}) ? {lit(1.0)} : -{lit(1.0)}"),
               Assign(f"e->z1[{j}]", f"sg * {step}", "-="),
               Assign(z0, "sg * (s * s)" if relative else f"{y} + sg * (s * s)"))
    return [Block((let("w", f"{z0} + {lit(1.0 / rate_hz)} * e->z1[{j}] - {y}"), let("aw", f"{fabs}(w)"),
                   If(f"aw <= {c}", inside, outside, comment="inside the boundary layer: z0 lands on y")))]


def _xhat_lines(model: Model, printer: ScalarCPrinter, source: dict[int, int], diffs: tuple[int, ...],
                derivative: str) -> list[Stmt]:
    """xhat in state order: y for a measured state, (D_i - phi_i(xhat_1..xhat_i)) / g_i for x_{i+1}."""
    names = {s: f"e->xhat[{i}]" for i, s in enumerate(model.state_symbols)}
    local = ScalarCPrinter(printer.scalar, names)
    values = model.parameter_values
    counts = model.sensors.counts() if model.sensors is not None else ()
    nodes: list[Stmt] = []
    for i in range(model.n):
        if i in source:
            k = source[i]
            nodes.append(Assign(f"e->xhat[{i}]", f"{model.name}_count_real(e->pos[{k}]) * {local.literal(1.0 / counts[k])}"
                                if counts else f"y[{k}]"))
            continue
        j = diffs.index(i - 1)
        phi = sp.sympify(model.phis[i - 1]).xreplace(values)
        g = float(sp.sympify(model.gains[i - 1]).xreplace(values))
        rhs = f"{derivative}[{j}]" if phi == 0 else f"({derivative}[{j}] - ({local.doprint(phi)}))"
        nodes.append(Assign(f"e->xhat[{i}]", rhs if g == 1.0 else f"{rhs} * {local.literal(1.0 / g)}"))
    return nodes
