"""The generated controller and the generated true plant in one cffi module: closed-loop runs in batches.

``build_batch`` emits ``<name>.c`` (the controller, unchanged) and ``<name>_sim.c``
(plant, sensors, runner; ``ftcgen.codegen.lower_plant``), checks both with the strict
warning set and compiles them together. A :class:`Batch` runs many parameter sets
(controller gains and true-plant parameters per run) entirely in C; the NumPy
bench (``closedloop.run``) stays the reference it is tested against. The C reduces
each run to sums over the windows of :func:`sim_config`; :func:`summarize` turns them
into the indexes of ``ftcgen.sim.metrics``, with its constants and definitions.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp
from numpy.typing import NDArray

from ftcgen.codegen.lower_plant import SIM_METRICS, SIM_STATUS, exact_slots
from ftcgen.codegen.plant_row import row_values
from ftcgen.errors import InputError
from ftcgen.model import T, Model, ReferenceKind
from ftcgen.pipeline import Artefact, EmitOptions, Emission, check_plant, emit
from ftcgen.sim import metrics
from ftcgen.sim.excursion import StateBounds, loop_speed, nominal_generators, state_bounds
from ftcgen.sim.cbuild import build_module, load_module, strict_check, write_sources
from ftcgen.sim.stiffness import resolved
from ftcgen.sim.verdict import LIMIT_SLACK, Judgement, RunSummary, classify, reference_size, tolerance_of

# Plant and controller are compiled as the bench compiles the controller alone
# (cbuild: -O2 -std=c99), so _step behaves bit for bit as in closedloop.run; no
# FMA contraction, which would change the RK4 arithmetic against NumPy's.
COMPILE_FLAGS = ("-std=c99", "-ffp-contract=off")


@dataclass(frozen=True)
class SimConfig:
    """Ticks per run and the metric windows (``<name>_sim_config``)."""

    ticks: int
    r_from: int  # first tick at which the reference is evaluated
    ise_ticks: int
    tail_ticks: int
    band: float = metrics.SETTLING_BAND
    ise_from_band: bool = False  # set-point: ISE from the first tick in the band (metrics.ise_setpoint)
    # The verdict (ftcgen.sim.verdict): the same reference and x0 for every run, so one size and tolerance
    size: float = math.nan
    tolerance: float = math.nan
    stopped: str | None = None  # the reference itself is not finite at a tick: every run is diverged
    slack: float = LIMIT_SLACK
    bounds: StateBounds = StateBounds()  # every state over the whole run (ftcgen.sim.excursion)

    @property
    def swing(self) -> float:
        """The swing count's hysteresis: twice the tolerance (0 before one is known)."""
        return 2 * self.tolerance if math.isfinite(self.tolerance) else 0.0


def sim_config(model: Model, gains: NDArray[np.float64] | None = None) -> SimConfig:
    """The windows ``ftcgen.sim.metrics`` uses for this model's run (ISE period or last second, last 10 %).

    ``gains``: the rows (k1..kn, tau, ell, ...) the runs will use, for the state bounds'
    loop speed (the fastest of them); the file's own gains without.
    """
    rate = model.controller.rate_hz
    ticks = int(round(model.simulation.duration * rate))
    if ticks < 2:
        raise InputError("simulation.duration", f"must cover at least 2 control ticks, got {ticks}")
    ise_ticks = metrics.ise_samples(metrics.reference_period(model), 1.0 / rate, ticks)
    tail_ticks = metrics.tail_samples(ticks)
    # A set-point needs y_r at every tick (settling time); a trajectory only in the windows.
    setpoint = model.reference.kind is ReferenceKind.CONSTANT
    r_from = 0 if setpoint else ticks - max(ise_ticks, tail_ticks)
    r = reference_samples(model, ticks)
    x0 = model.simulation.x0
    size = reference_size(r, float(r[0]) - (x0[0] if x0 is not None else 0.0))
    bad = np.nonzero(~np.isfinite(r))[0]
    stopped = f"the reference is not finite at tick {int(bad[0])}" if bad.size else None
    tolerance = tolerance_of(model.simulation.verdict, size)
    return SimConfig(ticks, r_from, ise_ticks, tail_ticks, ise_from_band=setpoint, size=size,
                     tolerance=tolerance, stopped=stopped, bounds=run_bounds(model, ticks, size, tolerance, gains))


def run_bounds(model: Model, ticks: int, size: float, tolerance: float,
               gains: NDArray[np.float64] | None = None) -> StateBounds:
    """The state bounds (``ftcgen.sim.excursion``) of runs of ``model`` with these gains rows (the file's without)."""
    n = model.n
    if gains is None:
        pairs = [(model.controller.K, model.controller.ell)]
    else:
        distinct = np.unique(np.asarray(gains, dtype=np.float64).reshape(len(gains), -1)[:, [*range(n), n + 1]], axis=0)
        pairs = [(tuple(row[:n]), float(row[n])) for row in distinct]
    x0 = model.simulation.x0 if model.simulation.x0 is not None else (0.0,) * n
    return state_bounds(nominal_generators(model, ticks), x0, max(size, tolerance), loop_speed(model, pairs))


def reference_samples(model: Model, ticks: int) -> NDArray[np.float64]:
    """y_r at every tick t_k = k / rate_hz, from the file's expression (the verdict's size)."""
    t = np.arange(ticks) / model.controller.rate_hz
    expr = model.reference.expr.xreplace(model.parameter_values)
    with np.errstate(all="ignore"):  # exp(1000 t) overflows: the verdict reads inf as not finite
        values = sp.lambdify(T, expr, modules="numpy")(t)
    return np.broadcast_to(np.asarray(values, dtype=np.float64), t.shape).copy()


@dataclass(frozen=True)
class BatchSpec:
    """Everything a worker process needs to load a built module (picklable)."""

    so_path: str
    modname: str
    name: str
    n: int
    p_stride: int
    s_stride: int
    param_names: tuple[str, ...]  # the plant row (``codegen.plant_row``)
    n_folded: int  # the first n_folded entries enter the right-hand side
    default_params: tuple[float, ...]
    exact_template: str | None
    nominal_slots: tuple[float, ...]
    n_tuning: int = 0  # the estimator's settings after u_max in the gains row (sensors:)

    @property
    def n_gains(self) -> int:
        return self.n + 4 + self.n_tuning

    @property
    def n_trace(self) -> int:
        return 2 * self.n + 3


@dataclass(frozen=True)
class Cases:
    """Rows of runs: gains (k1..kn, tau, ell, u_min, u_max, estimator settings), plant rows, exact-variant slots."""

    gains: NDArray[np.float64]  # (runs, n + 4 + settings)
    plant: NDArray[np.float64]  # (runs, p_stride): ``codegen.plant_row``
    slots: NDArray[np.float64]  # (runs, s_stride)
    exact: NDArray[np.int32]  # (runs,): 1 = NumPy's folded right-hand side, 0 = generic
    seeds: NDArray[np.uint64]  # (runs,)

    def __len__(self) -> int:
        return len(self.gains)

    def part(self, start: int, stop: int) -> "Cases":
        return Cases(self.gains[start:stop], self.plant[start:stop], self.slots[start:stop],
                     self.exact[start:stop], self.seeds[start:stop])


def make_cases(model: Model, spec: BatchSpec, gains: NDArray[np.float64], plant: NDArray[np.float64],
               seeds: NDArray[np.uint64], exact_all: bool = True) -> Cases:
    """Attach to each row the slots of its folded values (one lambdify per distinct row).

    ``plant`` rows may be shorter than the plant row (e.g. the true parameters alone):
    the columns they lack keep the file's values.
    ``exact_all=False``: only rows with the file's own folded values get the exact
    variant; every other row runs the generic one (run-time parameters, agrees with
    the NumPy bench to rounding) and costs no SymPy (a Monte Carlo of distinct rows).
    """
    count = len(gains)
    names = spec.param_names[: spec.n_folded]
    given = np.asarray(plant, dtype=np.float64).reshape(count, -1)
    p = np.tile(np.asarray(spec.default_params, dtype=np.float64), (count, 1))
    p[:, : given.shape[1]] = given
    slots = np.zeros((count, spec.s_stride))
    exact = np.zeros(count, dtype=np.int32)
    known: dict[tuple[float, ...], tuple[float, ...] | None] = {spec.default_params[: spec.n_folded]: spec.nominal_slots}
    for j in range(count):
        key = tuple(float(v) for v in p[j, : len(names)])
        if key not in known and not exact_all:
            known[key] = None
        if key not in known:
            known[key] = exact_slots(model, spec.exact_template, dict(zip(names, key))) if spec.exact_template else None
        row = known[key] if spec.exact_template is not None else None
        if row is not None:
            slots[j, : len(row)] = row
            exact[j] = 1
    g = np.ascontiguousarray(gains, dtype=np.float64).reshape(count, spec.n_gains)
    return Cases(g, p, slots, exact, np.ascontiguousarray(seeds, dtype=np.uint64).reshape(count))


@dataclass(frozen=True)
class BatchResult:
    metrics: NDArray[np.float64]  # (runs, len(SIM_METRICS))
    trace: NDArray[np.float64] | None  # (runs, ticks, 2n + 3): x, measured, u, r, rc per tick


@dataclass(frozen=True)
class BatchSource:
    """Everything needed to compile the batch module anywhere (picklable): the C, the cffi wrapper, the flags.

    ``spec`` has no ``so_path``/``modname`` yet; :func:`compile_batch` fills them in.
    ``digest`` names the source and flags, e.g. to cache one build per worker process.
    """

    files: dict[str, str]
    sources: tuple[str, ...]
    cdef: str
    preamble: str
    flags: tuple[str, ...]
    spec: BatchSpec

    @property
    def digest(self) -> str:
        text = "\0".join([*(f"{k}\0{v}" for k, v in sorted(self.files.items())), *self.sources, self.cdef,
                          self.preamble, *self.flags])
        return hashlib.sha256(text.encode()).hexdigest()


class Batch:
    """A loaded batch module; ``run`` executes rows of gains and plant parameters."""

    def __init__(self, spec: BatchSpec, source: BatchSource | None = None) -> None:
        self.spec = spec
        self.source = source  # what it was compiled from (None: loaded from spec.so_path alone)
        module = load_module(spec.modname, spec.so_path)
        self.ffi: Any = module.ffi
        self.lib: Any = module.lib
        self._batch = getattr(self.lib, f"{spec.name}_sim_batch")

    def run(self, config: SimConfig, cases: Cases, record: bool = False) -> BatchResult:
        """One closed-loop run per row of ``cases``, entirely in C."""
        s = self.spec
        count = len(cases)
        metrics = np.full((count, len(SIM_METRICS)), np.nan)
        trace = np.full((count, config.ticks, s.n_trace), np.nan) if record else None
        cfg = self.ffi.new(f"{s.name}_sim_config *")
        cfg.ticks, cfg.r_from, cfg.ise_ticks, cfg.tail_ticks, cfg.band = (
            config.ticks, config.r_from, config.ise_ticks, config.tail_ticks, config.band)
        cfg.ise_from_band = int(config.ise_from_band)
        cfg.swing, cfg.slack = config.swing, config.slack
        for i, (peak, inverse) in enumerate(zip(config.bounds.peak, config.bounds.inverse)):
            cfg.x_peak[i], cfg.x_inverse[i] = peak, inverse  # absent (no bound): 0 and 0, no state is bounded
        if count:
            buf = self.ffi.from_buffer
            self._batch(cfg, count, buf("double[]", cases.gains), buf("double[]", cases.plant),
                        buf("double[]", cases.slots), buf("int[]", cases.exact), buf("uint64_t[]", cases.seeds),
                        buf("double[]", metrics, require_writable=True),
                        buf("double[]", trace, require_writable=True) if trace is not None else self.ffi.NULL)
        return BatchResult(metrics, trace)

    def rhs(self, p: NDArray[np.float64], slots: NDArray[np.float64] | None, x: NDArray[np.float64],
            u: float) -> NDArray[np.float64]:
        """The C right-hand side f(x, u): exact variant with ``slots``, generic with ``p`` if None."""
        s = self.spec
        pp = np.array(s.default_params, dtype=np.float64)
        pp[: len(p)] = p
        ss = self.ffi.NULL
        if slots is not None:
            ss = self.ffi.from_buffer("double[]", np.ascontiguousarray(slots, dtype=np.float64))
        dx = np.zeros(s.n)
        getattr(self.lib, f"{s.name}_sim_rhs")(
            self.ffi.from_buffer("double[]", pp), ss,
            self.ffi.from_buffer("double[]", np.ascontiguousarray(x, dtype=np.float64)), float(u),
            self.ffi.from_buffer("double[]", dx, require_writable=True))
        return dx


def default_rows(model: Model) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
    """The run the model file describes: (gains row, plant row, seed).

    The gains row ends with the estimator's settings (``sensors:``; ``SensorSpec.values``), the
    run-time members of ``<name>_params`` that ``_set_params`` takes per run like the gains.
    """
    c = model.controller
    lo, hi = c.u_limits if c.u_limits is not None else (-math.inf, math.inf)
    tuning = model.sensors.values(model.states) if model.sensors is not None else ()
    gains = np.array([*c.K, c.tau, c.ell, lo, hi, *tuning], dtype=np.float64)
    return gains, np.array(row_values(model), dtype=np.float64), model.simulation.seed


def plant_emission(model: Model) -> Emission:
    """The controller, its true plant and their cffi declarations (:func:`ftcgen.pipeline.emit`)."""
    check_plant(model)  # before the stiffness resolution, which would integrate an external reference
    return emit(resolved(model), EmitOptions(frozenset(Artefact), None))


def batch_source(model: Model, opt: str = "-O2") -> BatchSource:
    """The C of controller + true plant and how to compile it, not yet checked or compiled."""
    e = plant_emission(model)
    plant = e.plant
    assert plant is not None and e.plant_cdef is not None
    files = {**e.controller_sources(), **{n: e.files[n] for n in (plant.sim_header, f"{plant.name}_sim.c")}}
    spec = BatchSpec("", "", plant.name, plant.n, plant.p_stride, plant.n_slots_alloc, plant.param_names,
                     plant.n_folded, plant.default_params, plant.exact_template, plant.nominal_slots,
                     plant.n_gains - plant.n - 4)
    return BatchSource(files, (f"{plant.name}.c", f"{plant.name}_sim.c"), e.plant_cdef,
                       f'#include "{plant.sim_header}"', (opt, *COMPILE_FLAGS), spec)


def compile_batch(source: BatchSource, workdir: Path) -> Batch:
    """Compile ``source`` into ``workdir`` (no strict check: see :func:`build_batch`) and load it."""
    write_sources(source.files, workdir)
    modname, so_path = build_module(f"_ftcsim_{source.spec.name}", source.cdef, source.preamble, source.files,
                                    source.sources, workdir, source.flags)
    return Batch(dataclasses.replace(source.spec, so_path=so_path, modname=modname), source)


def build_batch(model: Model, workdir: Path, opt: str = "-O2") -> Batch:
    """Emit, strictly check and compile controller + plant into ``workdir``; load the module."""
    source = batch_source(model, opt)
    write_sources(source.files, workdir)
    for src in source.sources:
        strict_check(workdir / src, workdir, opt)
    return compile_batch(source, workdir)


def summarize(model: Model, config: SimConfig, row: NDArray[np.float64]) -> dict[str, float | str | None]:
    """The user-facing metrics of one result row, as ``ftcgen.sim.metrics.compute`` defines them."""
    m = dict(zip(SIM_METRICS, (float(v) for v in row)))
    status = {v: k.lower() for k, v in SIM_STATUS.items()}.get(int(m["status"]), "?")
    out: dict[str, float | str | None] = {"status": status}
    setpoint = model.reference.kind is ReferenceKind.CONSTANT
    r, y0 = m["r_last"], m["y0"]
    overshoot = settle = offset_pct = None
    if setpoint and status == "ok":
        overshoot = metrics.overshoot_of(m["y_min"], m["y_max"], r, y0)
        offset_pct = metrics.percent_of_setpoint(m["offset"], r)
        first = metrics.settle_sample(int(m["last_outside"]), config.ticks) if r != y0 else None
        settle = None if first is None else first * (1.0 / model.controller.rate_hz)
    for key, value in (("ise", m["ise"]), ("offset", m["offset"]), ("offset_pct", offset_pct),
                       ("e_final", m["e_final"]), ("e_tail_max", m["e_tail_max"]), ("u_peak", m["u_peak"]),
                       ("overshoot_pct", overshoot), ("settling_time", settle)):
        out[key] = value if value is not None and math.isfinite(value) else None
    out["bad_rc"] = m["bad_rc"] if math.isfinite(m["bad_rc"]) else None
    out["verdict"] = row_judgement(model, config, row).verdict.value
    return out


def row_judgement(model: Model, config: SimConfig, row: NDArray[np.float64]) -> Judgement:
    """The verdict of one result row: the C's reductions of the tail, judged as ``verdict.judge`` judges a trace."""
    m = dict(zip(SIM_METRICS, (float(v) for v in row)))
    stopped = config.stopped
    if int(m["status"]) == SIM_STATUS["DIVERGED"]:
        stopped = "the true state became non-finite"
    elif int(m["status"]) != SIM_STATUS["OK"]:
        stopped = "the controller rejected its parameters"
    if stopped is not None:
        return classify(RunSummary(stopped, math.nan, math.nan, math.nan, 0.0, 0), model.simulation.verdict)
    tail = config.tail_ticks
    excess_state = model.states[int(m["x_excess_state"])] if 0 <= m["x_excess_state"] < model.n else ""
    return classify(RunSummary(None, config.size, config.tolerance, m["e_tail_max"], m["at_limit"] / tail,
                               int(m["swings"]), m["x_excess"], excess_state), model.simulation.verdict)


METRIC_COLUMNS = ("ise", "offset", "offset_pct", "e_final", "e_tail_max", "u_peak",
                  "overshoot_pct", "settling_time", "bad_rc")  # the numbers of a run
SUMMARY_COLUMNS = ("status", "verdict", *METRIC_COLUMNS)
