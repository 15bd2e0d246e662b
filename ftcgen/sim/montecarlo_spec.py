"""What `ftcgen montecarlo` varies and how: ``--vary KEY=DIST`` parsed and validated, samples drawn.

A DIST is ``normal(mu, sd)``, ``uniform(lo, hi)``, ``loguniform(lo, hi)`` or ``rel(p)``
(uniform within +-p of the file's value: ``v (1 + p (2 U - 1))``). Its arguments are
constant expressions as in the file (``1e-3``, ``sqrt(2)/2``). The keys are
``ftcgen sweep``'s (``sweep_grid.bind_key``: its table, bindings and validation),
restricted to one number per key (``controller.K[i]``, not ``controller.K``);
``simulation.parameters.*`` stands for every true-plant parameter not varied by name.

Sample i of seed S (docs/montecarlo.md) takes ``rng = numpy.random.default_rng([S, i])``,
draws its measurement-noise seed first (``rng.integers(2**64)``), then one value per
key in the order of ``--vary``; so a sample never depends on how samples are split.
With ``--grid``, every design point runs the same samples (common random numbers).

Validation, before anything is compiled or run: each distribution's arguments; then,
like the file (``model_from_tree`` with the value as a ``--set``), the ends of each
bounded support and the smallest and largest value actually drawn per key. Every
rule of the file on one of these numbers is an interval (tau, ell, u_limits entries,
finite true parameters), so the extremes stand for all values; what only fails in
combination (u_min > u_max, a non-Hurwitz K) is refused per sample by the C
``_set_params`` before any run (``montecarlo_report``'s probe).
"""

from __future__ import annotations

import math
import re
import shlex
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from ftcgen.codegen.plant_row import plant_row
from ftcgen.errors import InputError, check_limit, limit, over_limit, shown, stage
from ftcgen.frontend.readers import real_number
from ftcgen.model import Model, ReferenceKind
from ftcgen.pipeline import ModelFile
from ftcgen.sim.batch import METRIC_COLUMNS, SimConfig, default_rows, sim_config
from ftcgen.sim.simulate import run_ticks
from ftcgen.sim.stiffness import resolve, resolve_runs
from ftcgen.sim.sweep_grid import Binding, Grid, bind_key, build_grid, plant_key, swept_base

DISTRIBUTIONS = {"normal": ("mu", "sd"), "uniform": ("lo", "hi"), "loguniform": ("lo", "hi"), "rel": ("p",)}
_DIST = re.compile(r"\s*([a-z]+)\s*\((.*)\)\s*\Z", re.S)

# Keys of the file that are compiled into the C plant: they cannot change per run.
NOT_PER_RUN = (
    (re.compile(r"simulation\.disturbance(\..*)?"), "a disturbance term is compiled into the C plant; vary its "
                                                    "multiplier simulation.disturbance_scale.<state>, or write its "
                                                    "coefficient as a parameter and vary simulation.parameters.<name>"),
    (re.compile(r"simulation\.(quantize|estimate_velocity|x0|substeps|duration|seed)(\..*)?"),
     "the same for every run (compiled into the C plant, or the run's length)"),
)
ALL_PARAMETERS = "simulation.parameters.*"
FAIL_METRICS = METRIC_COLUMNS
SETPOINT_METRICS = ("overshoot_pct", "settling_time", "offset_pct")
_RULE = re.compile(r"\s*([a-z_]+)\s*(>=|<=|>|<)\s*(.+?)\s*\Z")


@dataclass(frozen=True)
class Dist:
    kind: str
    args: tuple[float, ...]
    text: str  # normalised: ``uniform(0.0, 0.01)``

    def draw(self, rng: np.random.Generator, nominal: float) -> float:
        """One value; consumes the stream of ``rng`` as this kind always does."""
        if self.kind == "normal":
            return float(self.args[0] + self.args[1] * rng.standard_normal())
        u = float(rng.random())
        if self.kind == "uniform":
            return self.args[0] + (self.args[1] - self.args[0]) * u
        if self.kind == "loguniform":
            lo, hi = math.log(self.args[0]), math.log(self.args[1])
            return math.exp(lo + (hi - lo) * u)
        return nominal * (1.0 + self.args[0] * (2.0 * u - 1.0))

    def support(self, nominal: float) -> tuple[float, float] | None:
        """The closed interval every draw lies in; None: unbounded (normal with sd > 0)."""
        if self.kind == "normal":
            return (self.args[0], self.args[0]) if self.args[1] == 0 else None
        if self.kind == "rel":
            a, b = sorted((nominal * (1.0 - self.args[0]), nominal * (1.0 + self.args[0])))
            return a, b
        return self.args[0], self.args[1]


def parse_dist(text: str, where: str) -> Dist:
    """``kind(a, b)`` -> Dist; the argument rules of each kind are checked here."""
    match = _DIST.match(text)
    if not match or match.group(1) not in DISTRIBUTIONS:
        raise InputError(where, f"expected normal(mu, sd), uniform(lo, hi), loguniform(lo, hi) or rel(p), got {shown(text)}")
    kind, names = match.group(1), DISTRIBUTIONS[match.group(1)]
    parts = [p.strip() for p in match.group(2).split(",")]
    if len(parts) != len(names) or not all(parts):
        raise InputError(where, f"{kind} takes {len(names)} argument(s) ({', '.join(names)}), got {shown(text)}")
    args = tuple(real_number(p, f"{where} {kind} {n}") for p, n in zip(parts, names))
    if kind == "normal" and args[1] < 0:
        raise InputError(where, f"normal: sd must be >= 0, got {args[1]:g}")
    if kind in ("uniform", "loguniform") and not args[0] < args[1]:
        raise InputError(where, f"{kind}: lo must be < hi, got {args[0]:g}, {args[1]:g}")
    if kind == "loguniform" and args[0] <= 0:
        raise InputError(where, f"loguniform: lo must be > 0, got {args[0]:g}")
    if kind == "rel" and not 0 < args[0]:
        raise InputError(where, f"rel: p must be > 0, got {args[0]:g}")
    return Dist(kind, args, f"{kind}({', '.join(repr(a) for a in args)})")


def yaml_number(x: float) -> str:
    """``repr(x)`` as YAML reads back the same double (``1e-06`` would be a string: ``1.0e-06``)."""
    if math.isinf(x):
        return ".inf" if x > 0 else "-.inf"
    text = repr(float(x))
    mantissa, e, exponent = text.partition("e")
    if e and "." not in mantissa:
        text = f"{mantissa}.0e{exponent}"
    return text


@dataclass(frozen=True)
class Varied:
    """One --vary key: its distribution, where it writes, the file's value it is relative to."""

    key: str
    dist: Dist
    binding: Binding
    nominal: float

    @property
    def target(self) -> str:
        return self.binding.target

    @property
    def column(self) -> int:
        return self.binding.columns[0]


@dataclass(frozen=True)
class FailRule:
    metric: str
    op: str
    bound: float
    text: str

    def fails(self, values: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Per run: the rule holds (a missing value counts as +inf: never settled, or diverged)."""
        v = np.where(np.isnan(values), np.inf, values)
        return {">": v > self.bound, ">=": v >= self.bound, "<": v < self.bound, "<=": v <= self.bound}[self.op]


def parse_fail_if(text: str, model: Model) -> FailRule:
    """``metric OP number``, e.g. ``ise>1e-4``: a run for which it holds is a failure."""
    match = _RULE.match(text)
    if not match:
        raise InputError("--fail-if", f"expected METRIC>NUMBER (or >=, <, <=), got {shown(text)}")
    metric, op, bound = match.groups()
    if metric not in FAIL_METRICS:
        raise InputError("--fail-if", f"unknown metric {shown(metric)}; one of {', '.join(FAIL_METRICS)}")
    if metric in SETPOINT_METRICS and model.reference.kind is not ReferenceKind.CONSTANT:
        raise InputError("--fail-if", f"{metric} is defined for a set-point reference only")
    value = real_number(bound, f"--fail-if {metric}")
    return FailRule(metric, op, value, f"{metric}{op}{value!r}")


@dataclass(frozen=True)
class Plan:
    """A validated Monte Carlo: the file, the designs (grid points), the varied keys, the samples."""

    path: Path
    sets: tuple[str, ...]
    model: Model
    config: SimConfig
    grid: Grid | None
    varied: tuple[Varied, ...]
    samples: int
    seed: int
    rules: tuple[FailRule, ...]
    values: NDArray[np.float64]  # (samples, keys): the drawn values, sample i in row i
    noise_seeds: NDArray[np.uint64]  # (samples,)
    note: str | None = None  # the stiffness guard's line (``sim.stiffness.tell`` it when the runs start)

    @property
    def points(self) -> int:
        return len(self.grid.points) if self.grid is not None else 1

    @property
    def runs(self) -> int:
        return self.points * self.samples

    @cached_property
    def designs(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Gains and true-parameter rows of each design point (the file's run when there is no grid)."""
        if self.grid is not None:
            g, p, _ = self.grid.rows(self.model)
            return g, p
        g0, p0, _ = default_rows(self.model)
        return g0[None], p0[None]

    @property
    def noisy(self) -> bool:
        """Some run measures with noise: the file's levels, or a level varied or on the grid."""
        row, n = plant_row(self.model), self.model.n
        cols = {v.column for v in self.varied if v.target == "plant"}
        cols |= {c for a in (self.grid.axes if self.grid else ()) if a.target == "plant" for c in a.columns}
        return bool(self.model.simulation.noise) or any(row.noise <= c < row.noise + n for c in cols)

    def rows(self, start: int = 0, stop: int | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                                      NDArray[np.uint64]]:
        """Gains, true parameters and noise seeds of runs ``start..stop-1``: design point slowest, sample fastest."""
        run = np.arange(start, self.runs if stop is None else stop)
        point, sample = run // self.samples, run % self.samples
        g, p = self.designs
        gains, plant = g[point], p[point]  # copies (fancy indexing)
        for j, v in enumerate(self.varied):  # a key of several columns (sensors.cutoff_hz) writes them all
            (gains if v.target == "gains" else plant)[:, list(v.binding.columns)] = self.values[sample, j][:, None]
        return gains, plant, self.noise_seeds[sample]

    def reproduce(self, run: int) -> str:
        """The ``ftcgen simulate`` line of one run: the file's --set, then the design's and the sample's values."""
        gains, plant, seeds = (a[0] for a in self.rows(run, run + 1))
        sets = list(self.sets)
        touched = {(v.target, c) for v in self.varied for c in v.binding.columns}
        touched |= {(a.target, c) for a in (self.grid.axes if self.grid else ()) for c in a.columns}
        n = self.model.n
        if any(("gains", i) in touched for i in range(n)):
            sets += bind_key("controller.K", self.model).overrides(f"[{', '.join(yaml_number(k) for k in gains[:n])}]")
        for name, col in (("tau", n), ("ell", n + 1)):
            if ("gains", col) in touched:
                sets += bind_key(f"controller.{name}", self.model).overrides(yaml_number(gains[col]))
        if ("gains", n + 2) in touched or ("gains", n + 3) in touched:
            sets.append(f"controller.u_limits=[{yaml_number(gains[n + 2])}, {yaml_number(gains[n + 3])}]")
        spec = self.model.sensors
        if spec is not None and any(("gains", c) in touched for c in range(n + 4, len(gains))):
            states = [self.model.states[i] for i in spec.differentiated(self.model.states)]
            entries = ", ".join(f"{s}: {yaml_number(v)}" for s, v in zip(states, gains[n + 4:]))
            sets.append(f"sensors.{spec.field}={{{entries}}}")
        row = plant_row(self.model)
        for j, name in enumerate(row.names):
            if ("plant", j) in touched:
                sets += bind_key(plant_key(self.model, name), self.model).overrides(yaml_number(plant[j]))
        if self.noisy:
            sets.append(f"simulation.seed={int(seeds)}")
        if not any(s.startswith("simulation.substeps=") for s in self.sets):  # auto: resolved for all the runs
            sets.append(f"simulation.substeps={self.model.simulation.substeps}")
        return shlex.join(["ftcgen", "simulate", str(self.path), *(x for s in sets for x in ("--set", s))])


def draw(varied: Sequence[Varied], seed: int, start: int, stop: int) -> tuple[NDArray[np.float64], NDArray[np.uint64]]:
    """Values and noise seeds of samples ``start..stop-1`` (each from ``default_rng([seed, i])``)."""
    values = np.empty((stop - start, len(varied)))
    seeds = np.empty(stop - start, dtype=np.uint64)
    for row, i in enumerate(range(start, stop)):
        rng = np.random.default_rng([seed, i])
        seeds[row] = rng.integers(0, 2**64, dtype=np.uint64)
        for j, v in enumerate(varied):
            values[row, j] = v.dist.draw(rng, v.nominal)
    return values, seeds


def parse_vary(item: str) -> tuple[str, str]:
    """``KEY=DIST`` -> (key, DIST text); a key the C plant cannot change per run is refused, saying why."""
    key, sep, text = item.partition("=")
    key, text = key.strip(), text.strip()
    if not sep or not key or not text:
        raise InputError("--vary", f"expected KEY=DIST, e.g. controller.tau=uniform(-0.15, 0), got {shown(item)}")
    for pattern, why in NOT_PER_RUN:
        if pattern.fullmatch(key):
            raise InputError(f"--vary {key}", f"cannot vary per run: {why}")
    return key, text


def _varied(items: Sequence[str], base: Model, grid: Grid | None) -> tuple[Varied, ...]:
    parsed = [parse_vary(item) for item in items]
    named = {k for k, _ in parsed}
    expanded: list[tuple[str, str]] = []
    for key, text in parsed:
        if key == ALL_PARAMETERS:
            expanded += [(f"simulation.parameters.{p}", text) for p in base.parameters
                         if f"simulation.parameters.{p}" not in named]
        else:
            expanded.append((key, text))
    g0, p0, _ = default_rows(base)
    taken = {(a.target, c): f"--grid {a.key}" for a in (grid.axes if grid else ()) for c in a.columns}
    out = []
    for key, text in expanded:
        where = f"--vary {key}"
        try:
            binding = bind_key(key, base)
        except InputError as exc:  # the key tables are the sweep's: name the option this user typed
            path = "--vary" + exc.path[len("--grid"):] if exc.path.startswith("--grid") else exc.path
            raise InputError(path, exc.problem, exc.source) from None
        if not binding.scalar:
            raise InputError(where, "vary one number per key (controller.K[i], controller.u_limits[i])")
        for slot in ((binding.target, c) for c in binding.columns):
            if slot in taken:
                raise InputError(where, f"given twice, or overlaps {taken[slot]}")
            taken[slot] = where
        nominals = {float((g0 if binding.target == "gains" else p0)[c]) for c in binding.columns}
        dist = parse_dist(text, where)
        if binding.whole:
            raise InputError(where, f"takes whole numbers, which no DIST draws; run them as designs: "
                                    f"--grid {key}=0,1,2")
        nominal = float((g0 if binding.target == "gains" else p0)[binding.columns[0]])
        if dist.kind == "rel" and len(nominals) > 1:  # sensors.cutoff_hz given per state: relative to which?
            raise InputError(where, f"rel(p): the file's values differ per state; vary {key}.<state> instead")
        if dist.kind == "rel" and (nominal == 0 or not math.isfinite(nominal)):
            raise InputError(where, f"rel(p) is relative to the file's value, which is {nominal:g}; use uniform(lo, hi)")
        out.append(Varied(key, dist, binding, nominal))
    return tuple(out)


def _validate(file: ModelFile, sets: Sequence[str], v: Varied, value: float, why: str) -> None:
    """``value`` for key ``v`` as the file would take it; the error names the key, the DIST and why."""
    try:
        model = file.model([*sets, *v.binding.overrides(yaml_number(value))])
    except InputError as exc:
        raise InputError(f"--vary {v.key}", f"{v.dist.text}: {why} {value!r}, which the file refuses "
                                            f"({exc.path}: {exc.problem})") from None
    got = v.binding.extract(model)[0]
    if got != value:  # pragma: no cover - the key table reads back what it wrote
        raise InputError(f"--vary {v.key}", f"{value!r} reads back as {got!r}")


def plan(file: ModelFile, vary: Sequence[str], samples: int, seed: int = 0, sets: Sequence[str] = (),
         grid: Sequence[str] = (), fail_if: Sequence[str] = ()) -> Plan:
    """Validate everything a Monte Carlo takes and draw its samples; nothing is compiled or run."""
    if not vary:
        raise InputError("--vary", "give at least one --vary KEY=DIST")
    if samples < 1:
        raise InputError("--samples", f"must be >= 1, got {samples}")
    if not 0 <= seed < 2**64:
        raise InputError("--seed", f"must be a whole number in 0..2^64-1, got {seed}")
    raw, base, note = swept_base(file, sets)

    def budget(points: int) -> None:  # before any grid value is validated
        runs = points * samples
        check_limit("sweep_points", runs, "--samples")
        steps = run_ticks(base) * (base.simulation.substeps or 1) * runs
        if steps > limit("sweep_steps"):
            raise over_limit("sweep_steps", "--samples", steps)

    built = build_grid(file, sets, base, grid, budget=budget) if grid else None
    if built is None:
        budget(1)
    varied = _varied(vary, base, built)
    rules = tuple(parse_fail_if(r, base) for r in fail_if)
    for v in varied:
        for end in v.dist.support(v.nominal) or ():
            _validate(file, sets, v, end, "its support reaches")
    values, seeds = draw(varied, seed, 0, samples)
    for j, v in enumerate(varied):
        column = values[:, j]
        bad = np.nonzero(~np.isfinite(column))[0]
        if bad.size:
            raise InputError(f"--vary {v.key}", f"{v.dist.text}: sample {int(bad[0])} is not finite")
        ends = v.dist.support(v.nominal)
        for k in (int(np.argmin(column)), int(np.argmax(column))):
            if ends is None or not ends[0] <= column[k] <= ends[1]:
                _validate(file, sets, v, float(column[k]), f"sample {k} draws")
    first = Plan(Path(file.source), tuple(sets), base, sim_config(base), built, varied, samples, seed, rules, values, seeds)
    # one substep count for every run: the stiffest sampled plant's (a lighter motor, more friction)
    base, note = resolve_runs(raw, first.rows()[1][:, :len(plant_row(base).folded)])
    budget(first.points)
    # the state bounds' loop speed (ftcgen.sim.excursion): the fastest gains any run uses
    return replace(first, model=base, config=sim_config(base, first.rows()[0]), note=note)
