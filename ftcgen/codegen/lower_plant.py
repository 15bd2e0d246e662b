"""Lower the ``simulation:`` section to a :class:`PlantUnit`: the true plant, sensors and batch runner in C.

The C repeats the NumPy bench (``ftcgen.sim.plant``, ``ftcgen.sim.closedloop.run``)
operation by operation: the same RK4 update expressions in the same evaluation
order, the same sensor arithmetic (``q * rint(x / q)`` is NumPy's
round-half-even, ``f += alpha * (d - f)`` even for alpha = 1). Bit-for-bit
agreement matters: the SEA's tanh friction is stiff for RK4 at 10 kHz, so its
stick phases amplify a one-ulp difference to a different trajectory.

The right-hand side comes in two variants:

* ``exact``: the expression NumPy evaluates. ``ftcgen.symbolic.plant.true_plant``
  folds the true values into SymPy Floats and ``lambdify`` prints them with 15
  digits; this variant is printed from the same folded tree by
  ``printer.ExactPrinter`` (the C and Python printers share SymPy's Add and Mul
  printing, so operands come in the same order), with every Float replaced by a
  slot ``s[j]`` and powers as ``pow`` (Python's ``**``). A run's slots are the
  literals of the lambdified text for its true parameters, so a mismatch run is
  as exact as the nominal one.
* ``generic``: run-time parameters ``p[j]``, parameter-only subexpressions hoisted
  into per-run constants, CSE. Used for the rare rows whose folded text has a
  different shape (a term cancels, e.g. a zero damping); agrees to rounding.

Both are printed in lane form (``ftcgen.codegen.lane_form``): the runner integrates
``LANES`` runs of one variant side by side, every number stored per lane, so the
call-free arithmetic becomes SIMD code and the libm calls of independent runs
overlap; each lane's operations are the scalar ones, in the same order.

Every C statement is built here as printer nodes; ``templates/plant.*.jinja`` only loop over the printed lines.
"""

from __future__ import annotations

import io
import tokenize
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import sympy as sp

from ftcgen.codegen.cunit import CUnit
from ftcgen.codegen.lane_form import lane_block
from ftcgen.codegen.plant_row import plant_row, row_values
from ftcgen.codegen.printer import (Assign, Block, Declare, Define, ExactPrinter, If, LaneCalls, LanePrinter,
                                    ScalarCPrinter, Stmt, statements)
from ftcgen.model import MAX_DELAY_TICKS, Model, Scalar, symbol
from ftcgen.symbolic.plant import true_dynamics, true_plant
from ftcgen.symbolic.schedule import schedule

# Per-run result slots of <name>_sim_run, in this order (``<NAME>_SIM_M_<KEY>`` in C).
SIM_METRICS = (
    "status",        # 0 ran, 1 _set_params rejected the gains, 2 the true state became non-finite
    "bad_rc",        # ticks whose _step did not return OK
    "y0",            # true x1 at tick 0
    "y_min", "y_max",  # extremes of the true x1 over the run (overshoot)
    "r_last",        # y_r at the last tick (the set-point of a constant reference)
    "ise",           # dt * sum (r - y)^2 over the last ise_ticks ticks, or (set-point) from the first in the band
    "offset",        # mean (r - y) over the last tail_ticks ticks
    "e_final",       # r - y at the last tick
    "e_tail_max",    # max |r - y| over the last tail_ticks ticks
    "u_peak",        # max |u| over the run
    "last_outside",  # last tick with |y - r| > band |r - y0| (-1: none); valid when r_from = 0
    "at_limit",      # last tail_ticks ticks whose u sits at a finite limit (ftcgen.sim.verdict)
    "swings",        # reversals of r - y by more than cfg->swing over the last tail_ticks ticks (the verdict's)
    "x_excess",      # max over ticks and states of (|x_i| - cfg->x_peak[i]) * cfg->x_inverse[i] (ftcgen.sim.excursion)
    "x_excess_state",  # the state (0-based) that reached x_excess
)
SIM_STATUS = {"OK": 0, "EPARAM": 1, "DIVERGED": 2}  # <NAME>_SIM_<KEY>, the first slot of every result
# Runs integrated side by side. RK4 on one run is a chain of dependent operations, and a libm
# call has a long latency (glibc's tanh, the SEA's friction: ~40 ns): with 8 independent chains
# the core stays busy (SEA, 10 substeps: 4 lanes 1.02x, 8 lanes 1.21x, 16 lanes 1.20x the
# scalar runner of 4 lanes) and the SSE2 pairs are full.
LANES = 8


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
    n_folded_alloc: int  # rows of the per-lane folded values (>= 1)
    lanes: int  # runs integrated side by side (<NAME>_SIM_LANES)
    param_names: tuple[str, ...]  # order of p[] (``plant_row``; Python side only, names never reach the C)
    n_folded: int  # p[0..n_folded-1] enter the right-hand side: true parameters and disturbance scales
    default_params: tuple[float, ...]  # the file's row: true values, actuator, noise levels
    x0: tuple[str, ...]
    constants_body: tuple[str, ...]  # generic: c[j] = f(p), once per run
    generic_lanes: tuple[str, ...]  # generic, lane form: dx->v[i][l] = f(g->p, g->c, x->v, g->u)
    exact_lanes: tuple[str, ...]  # exact, lane form: dx->v[i][l] = f(g->s, x->v, g->u)
    n_slots_alloc: int
    exact_template: str | None  # lambdify's text with '#' for each Float; None: exact variant unusable
    nominal_slots: tuple[float, ...]  # the slots of the model's own true parameters
    substeps: int
    h: str  # RK4 substep dt / substeps
    half_h: str  # 0.5 * h, as NumPy forms it before scaling k1, k2
    h_sixth: str  # h / 6.0
    dt: str
    gain_index: int  # p[gain_index]: input gain; then input bias, delay ticks
    n_gains: int  # doubles per run in the gains array: k1..kn, tau, ell, u_min, u_max, estimator settings
    tuning_gains: tuple[str, ...]  # prm.<cutoff_hz|lipschitz>[j] from the gains row (sensors:), else ()
    gains_doc: str  # what the gains row holds, for the header's comment
    n_gains_c: str  # n_gains as the header writes it: (<NAME>_N + 4 + settings)
    bias_index: int
    delay_index: int
    noise_index: int  # p[noise_index + i]: noise standard deviation of state i
    ring: int  # computed u kept per run: the largest delay + 1
    zero: str
    noise_body: tuple[str, ...]  # raw[i] += sd_i * gauss where sd_i != 0, in the NumPy draw order (by state)
    quantize_body: tuple[str, ...]
    velocity_first: tuple[str, ...]  # tick 0: the estimate is the true value
    velocity_update: tuple[str, ...]  # backward difference and low-pass
    step_call: tuple[str, ...]  # rc = the controller's step on xm: _step, or _step_meas on the measured states
    defines: tuple[str, ...]  # #define <NAME>_SIM_M_<metric> j, then <NAME>_SIM_<status> v
    metrics: tuple[str, ...]
    operation_count: int


def lower_plant(model: Model, unit: CUnit) -> PlantUnit:
    """Print the C of the true plant of ``model.simulation`` next to the controller ``unit``."""
    sim = model.simulation
    if sim.substeps is None:
        raise ValueError("simulation.substeps is auto: resolve it first (ftcgen.sim.stiffness.resolved)")
    n, name, NAME = model.n, model.name, model.name.upper()
    row = plant_row(model)
    rhs = _right_hand_side(model, row.folded)
    lit = ScalarCPrinter(Scalar.DOUBLE, {}).literal
    dt = 1.0 / model.controller.rate_hz  # exactly as the NumPy bench forms dt, h, 0.5 h, h / 6
    h = dt / sim.substeps
    return PlantUnit(
        name=name, NAME=NAME, header=unit.header, sim_header=f"{name}_sim.h", banner=unit.banner, real=unit.real,
        n=n,
        n_params=len(row.folded),
        p_stride=row.width,
        n_folded_alloc=max(1, len(row.folded)),
        lanes=LANES,
        param_names=row.names,
        n_folded=len(row.folded),
        default_params=row_values(model),
        x0=tuple(lit(v) for v in (sim.x0 if sim.x0 is not None else (0.0,) * n)),
        **rhs,
        substeps=sim.substeps,
        h=lit(h),
        half_h=lit(0.5 * h),
        h_sixth=lit(h / 6.0),
        dt=lit(dt),
        gain_index=row.gain,
        n_gains=n + 4 + unit.tuning_count,
        n_gains_c=f"({NAME}_N + {4 + unit.tuning_count})",
        gains_doc="k1..kn, tau, ell, u_min, u_max" + (f", {unit.tuning_field}[0..{unit.tuning_count - 1}]"
                                                     if unit.tuning_count else ""),
        tuning_gains=_PRINT.lines([Assign(f"prm.{unit.tuning_field}[{j}]", f"({name}_real)gains[{n + 4 + j}]")
                                   for j in range(unit.tuning_count)]),
        bias_index=row.bias,
        delay_index=row.delay,
        noise_index=row.noise,
        ring=MAX_DELAY_TICKS + 1,
        zero=lit(0.0),
        **_sensors(model, dt),
        step_call=_step_call(name, unit.measured),
        defines=_PRINT.lines([*(Define(f"{NAME}_SIM_M_{m.upper()}", str(j)) for j, m in enumerate(SIM_METRICS)),
                              *(Define(f"{NAME}_SIM_{k}", str(v)) for k, v in SIM_STATUS.items())]),
        metrics=SIM_METRICS,
    )


_PRINT = ScalarCPrinter(Scalar.DOUBLE, {})  # statements whose expressions the lowering composed (no SymPy tree)


def _right_hand_side(model: Model, folded: Sequence[str]) -> dict[str, Any]:
    """The PlantUnit fields of the two variants of the right-hand side, in lane form."""
    lanes, active = f"{model.name.upper()}_SIM_LANES", "lanes"
    params = {symbol(p): f"p[{j}]" for j, p in enumerate(folded)}
    states = {s: f"x->v[{i}][l]" for i, s in enumerate(model.state_symbols)}
    consts: dict[sp.Expr, sp.Symbol] = {}
    hoisted = [_hoist(e, set(params), consts) for e in true_dynamics(model)]
    const_syms = {sym: f"c[{j}]" for j, sym in enumerate(consts.values())}
    printer = ScalarCPrinter(Scalar.DOUBLE, params)
    const_sched = schedule((), list(consts), {}, model.codegen.cse)
    constants_body = (statements(const_sched, printer, list(const_syms.values()), "double")
                      or printer.lines([Assign("c[0]", sp.Float(0.0), comment="none")]))
    lane_params = {sym: f"g->{name}[l]" for sym, name in {**params, **const_syms}.items()}
    generic = LanePrinter({**lane_params, **states, model.input_symbol: "g->u[l]"})
    rhs_sched = schedule((), hoisted, {}, model.codegen.cse)
    for k, (sym, expr) in enumerate(rhs_sched.assignments):
        generic.assign(f"t{k}[l]", expr, generic.temp(sym, k))
    for i, expr in enumerate(rhs_sched.outputs[:model.n]):
        generic.assign(f"dx->v[{i}][l]", expr)
    # No CSE on the exact variant: CSE regroups sums, which would round differently from NumPy.
    exact = _LaneExactPrinter({**states, model.input_symbol: "g->u[l]"})
    plant = true_plant(model)
    for i, expr in enumerate(plant.exprs):
        exact.assign(f"dx->v[{i}][l]", expr)
    shape, slots = float_literals(plant.source)
    template: str | None = shape
    if len(slots) != len(exact.slots) or any(abs(a - b) > 1e-14 * abs(b) for a, b in zip(exact.slots, slots)):
        template = None  # the printers disagree on the order of literals: use the generic variant only
    return dict(n_const_alloc=max(1, len(consts)), constants_body=constants_body,
                generic_lanes=lane_block(generic, lanes, active), exact_lanes=lane_block(exact, lanes, active),
                n_slots_alloc=max(1, len(slots)), exact_template=template, nominal_slots=slots,
                operation_count=const_sched.operation_count() + rhs_sched.operation_count())


def _sensors(model: Model, dt: float) -> dict[str, Any]:
    """The sensor statements of the bench: noise, quantisation, velocity estimates (as NumPy orders them)."""
    sim, name, lit = model.simulation, model.name, _PRINT.literal
    index = {s: i for i, s in enumerate(model.states)}
    noise = [If(f"s->sd[{i}] != {lit(0.0)}", (Assign(f"raw[{i}]", f"s->sd[{i}] * {name}_sim_gauss(&s->rng)", "+="),),
                inline=True) for i in range(model.n)]
    quantize = [Assign(f"raw[{index[k]}]", f"{lit(q)} * rint(raw[{index[k]}] / {lit(q)})")
                for k, q in sim.quantize.items()]
    first: list[Stmt] = []
    update: list[Stmt] = []
    for k, v in sim.estimate_velocity.items():
        i, j = index[k], index[v.of]
        first += [Assign(f"m[{i}]", f"x[{i}]"), Assign(f"s->filt[{i}]", f"x[{i}]")]
        rate = f"(raw[{j}] - s->prev[{j}]) / {lit(dt)}"
        update += [Assign(f"s->filt[{i}]", f"{lit(v.alpha(dt))} * ({rate} - s->filt[{i}])", "+="),
                   Assign(f"m[{i}]", f"s->filt[{i}]")]
    return dict(noise_body=_PRINT.lines(noise), quantize_body=_PRINT.lines(quantize),
                velocity_first=_PRINT.lines(first), velocity_update=_PRINT.lines(update))


class _LaneExactPrinter(LaneCalls, ExactPrinter):
    """The exact variant with each run's slots in its lane: ``g->s[j][l]``."""

    def _slot(self, value: float) -> str:
        return f"g->{super()._slot(value)}[l]"


def _step_call(name: str, measured: tuple[int, ...]) -> tuple[str, ...]:
    """The firmware's call: the full state to _step, or (sensors:) the measured entries to _step_meas."""
    if not measured:
        return _PRINT.lines([Assign("rc", f"{name}_step(&ln->ctrl, xm, &uc)")])
    gather = [Assign(f"ym[{k}]", f"xm[{i}]") for k, i in enumerate(measured)]
    return _PRINT.lines([Block((Declare(f"{name}_real", (f"ym[{name.upper()}_M]",)), *gather,
                                Assign("rc", f"{name}_step_meas(&ln->ctrl, ym, &uc)")))])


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


def float_literals(text: str) -> tuple[str, tuple[float, ...]]:
    """``text`` with each float literal replaced by ``#``, and the literals' values (as Python parses them)."""
    parts, values, last = [], [], 0
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type == tokenize.NUMBER and not tok.string.isdigit():
            start, end = tok.start[1], tok.end[1]  # one line
            parts += [text[last:start], "#"]
            values.append(float(tok.string))
            last = end
    parts.append(text[last:])
    return "".join(parts), tuple(values)


def exact_slots(model: Model, template: str, values: Mapping[str, float]) -> tuple[float, ...] | None:
    """The slots of one run's true parameter values, or None if its folded text has another shape."""
    shape, slots = float_literals(true_plant(model, values).source)
    return slots if shape == template else None
