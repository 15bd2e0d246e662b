"""Lower the ``simulation:`` section to a :class:`PlantUnit`: the true plant, sensors and batch runner in C.

The C mirrors the NumPy bench (``ftcgen.bench.plant`` and ``closedloop.run``)
operation by operation wherever that is possible: the same RK4 update
expressions in the same evaluation order, the same sensor arithmetic
(``q * rint(x / q)`` is NumPy's round-half-even, ``f += alpha * (d - f)`` even
for alpha = 1). The one unavoidable difference is the right-hand side: NumPy
folds the true parameter values into SymPy Floats before printing, while here
the parameters stay run-time values (plant mismatch per run), with every
parameter-only subexpression hoisted into a per-run constant. Both are correctly
rounded double expressions of the same function, so they differ by a few ulp.

Every C string is produced here; ``templates/plant.*.jinja`` only loop over them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import sympy as sp

from .cprinter import ScalarCPrinter
from .errors import InputError
from .lower import CUnit
from .model import T, Model, Scalar
from .schedule import Schedule, schedule

# Per-run result slots of <name>_sim_run, in this order (``<NAME>_SIM_M_<KEY>`` in C).
SIM_METRICS = (
    "status",        # 0 ran, 1 _set_params rejected the gains, 2 the true state became non-finite
    "bad_rc",        # ticks whose _step did not return OK
    "y0",            # true x1 at tick 0
    "y_min", "y_max",  # extremes of the true x1 over the run (overshoot)
    "r_last",        # y_r at the last tick (the set-point of a constant reference)
    "ise",           # dt * sum (r - y)^2 over the last ise_ticks ticks
    "offset",        # mean (r - y) over the last tail_ticks ticks
    "e_final",       # r - y at the last tick
    "e_tail_max",    # max |r - y| over the last tail_ticks ticks
    "u_peak",        # max |u| over the run
    "last_outside",  # last tick with |y - r| > band |r - y0| (-1: none); valid when r_from = 0
)
SIM_STATUS = {"OK": 0, "EPARAM": 1, "DIVERGED": 2}  # <NAME>_SIM_<KEY>, the first slot of every result


@dataclass(frozen=True)
class PlantUnit:
    """The true plant and batch runner as C fragments (see ``templates/plant.*.jinja``)."""

    name: str
    NAME: str
    header: str  # the controller's header, e.g. "sea.h"
    sim_header: str  # e.g. "sea_sim.h"
    banner: tuple[str, ...]
    real: str  # the controller's scalar type
    n: int
    n_params: int
    p_stride: int  # doubles per run in the plant-parameter array (>= 1: no empty arrays)
    n_const_alloc: int  # size of the per-run constant array (>= 1: C99 has no empty arrays)
    param_names: tuple[str, ...]  # order of p[] (Python side only; names never reach the C)
    default_params: tuple[float, ...]  # the true values: model parameters with simulation overrides
    x0: tuple[str, ...]
    constants_body: tuple[str, ...]  # c[j] = f(p)
    rhs_body: tuple[str, ...]  # dx[i] = f(p, c, x, u)
    substeps: int
    h: str  # RK4 substep dt / substeps
    half_h: str  # 0.5 * h, as NumPy forms it before scaling k1, k2
    h_sixth: str  # h / 6.0
    dt: str
    input_bias: str
    zero: str
    noise_body: tuple[str, ...]  # raw[i] += sd * gauss, in the NumPy draw order
    quantize_body: tuple[str, ...]
    velocity_first: tuple[str, ...]  # tick 0: the estimate is the true value
    velocity_update: tuple[str, ...]  # backward difference and low-pass
    metric_defines: tuple[str, ...]
    status_defines: tuple[str, ...]
    metrics: tuple[str, ...]
    operation_count: int


def lower_plant(model: Model, unit: CUnit, cse: bool = True) -> PlantUnit:
    """Print the C of the true plant of ``model.simulation`` next to the controller ``unit``."""
    sim = model.simulation
    n = model.n
    names = list(model.parameters)
    params = {sp.Symbol(p, real=True): f"p[{j}]" for j, p in enumerate(names)}
    states = {s: f"x[{i}]" for i, s in enumerate(model.state_symbols)}
    exprs = []
    for name, f in zip(model.states, model.dynamics):
        total = f + sim.disturbance.get(name, sp.Integer(0))
        if T in total.free_symbols:
            # The NumPy bench has no time in its plant either; refuse rather than guess.
            raise InputError(f"simulation.disturbance.{name}", "uses time t; the true plant must be autonomous")
        exprs.append(total)
    consts: dict[sp.Expr, sp.Symbol] = {}
    hoisted = [_hoist(e, set(params), consts) for e in exprs]
    const_syms = {sym: f"c[{j}]" for j, sym in enumerate(consts.values())}
    printer = ScalarCPrinter(Scalar.DOUBLE, params)
    const_sched = schedule((), list(consts), {}, cse)
    constants_body = _statements(const_sched, printer, list(const_syms.values()))
    printer = ScalarCPrinter(Scalar.DOUBLE, {**params, **const_syms, **states, model.input_symbol: "u"})
    rhs_sched = schedule((), hoisted, {}, cse)
    rhs_body = _statements(rhs_sched, printer, [f"dx[{i}]" for i in range(n)])
    lit = printer.literal
    dt = 1.0 / model.controller.rate_hz  # exactly as the NumPy bench forms dt, h, 0.5 h, h / 6
    h = dt / sim.substeps
    index = {s: i for i, s in enumerate(model.states)}
    true_values = {**model.parameters, **sim.parameters}
    return PlantUnit(
        name=model.name,
        NAME=model.name.upper(),
        header=unit.header,
        sim_header=f"{model.name}_sim.h",
        banner=unit.banner,
        real=unit.real,
        n=n,
        n_params=len(names),
        p_stride=max(1, len(names)),
        n_const_alloc=max(1, len(consts)),
        param_names=tuple(names),
        default_params=tuple(float(true_values[p]) for p in names),
        x0=tuple(lit(v) for v in (sim.x0 if sim.x0 is not None else (0.0,) * n)),
        constants_body=constants_body,
        rhs_body=rhs_body,
        substeps=sim.substeps,
        h=lit(h),
        half_h=lit(0.5 * h),
        h_sixth=lit(h / 6.0),
        dt=lit(dt),
        input_bias=lit(sim.input_bias),
        zero=lit(0.0),
        noise_body=tuple(
            f"raw[{i}] += {lit(sd)} * {model.name}_sim_gauss(&s->rng);"
            for i, sd in sorted((index[k], v) for k, v in sim.noise.items())
        ),
        quantize_body=tuple(
            f"raw[{index[k]}] = {lit(q)} * rint(raw[{index[k]}] / {lit(q)});" for k, q in sim.quantize.items()
        ),
        velocity_first=tuple(
            line
            for k in sim.estimate_velocity
            for line in (f"m[{index[k]}] = x[{index[k]}];", f"s->filt[{index[k]}] = x[{index[k]}];")
        ),
        velocity_update=tuple(
            line
            for k, v in sim.estimate_velocity.items()
            for line in (
                f"s->filt[{index[k]}] += {lit(_lowpass_alpha(v.cutoff_hz, dt))} * "
                f"((raw[{index[v.of]}] - s->prev[{index[v.of]}]) / {lit(dt)} - s->filt[{index[k]}]);",
                f"m[{index[k]}] = s->filt[{index[k]}];",
            )
        ),
        metric_defines=tuple(f"{model.name.upper()}_SIM_M_{m.upper()} {j}" for j, m in enumerate(SIM_METRICS)),
        status_defines=tuple(f"{model.name.upper()}_SIM_{k} {v}" for k, v in SIM_STATUS.items()),
        metrics=SIM_METRICS,
        operation_count=const_sched.operation_count() + rhs_sched.operation_count(),
    )


def _lowpass_alpha(cutoff_hz: float, dt: float) -> float:
    """The NumPy bench's coefficient (``plant._lowpass_alpha``), recomputed so the bits agree."""
    if cutoff_hz <= 0:
        return 1.0
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)


def _hoist(e: sp.Expr, params: set[sp.Symbol], consts: dict[sp.Expr, sp.Symbol]) -> sp.Expr:
    """Replace every maximal parameter-only subexpression by a per-run constant.

    The RK4 loop evaluates the right-hand side 4 * substeps times per tick; the
    divisions by masses and products of parameters are the same for the whole
    run, so they are computed once per run instead (``<name>_sim_constants``).
    """
    if e.is_Atom:
        return e  # a number, a parameter, a state or the input: already a single load
    if not (e.free_symbols - params):
        if e not in consts:
            consts[e] = sp.Symbol(f"plant_const_{len(consts)}")  # no assumptions: never equal to a model symbol
        return consts[e]
    if e.is_Add or e.is_Mul:
        fixed = [a for a in e.args if not (a.free_symbols - params)]
        moving = [_hoist(a, params, consts) for a in e.args if a.free_symbols - params]
        if len(fixed) > 1 or (fixed and not fixed[0].is_Atom):
            fixed = [_hoist(e.func(*fixed), params, consts)]
        return e.func(*fixed, *moving)
    return e.func(*(_hoist(a, params, consts) for a in e.args))


def _statements(sched: Schedule, printer: ScalarCPrinter, targets: Sequence[str]) -> tuple[str, ...]:
    lines = []
    for i, (sym, expr) in enumerate(sched.assignments):
        printer.names[sym] = f"t{i}"
        lines.append(f"const double t{i} = {printer.doprint(expr)};")
    lines += [f"{target} = {printer.doprint(expr)};" for target, expr in zip(targets, sched.outputs)]
    return tuple(lines)

