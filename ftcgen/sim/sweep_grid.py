"""The grid of `ftcgen sweep`: ``--grid key=values`` parsed, validated and turned into rows of runs.

A value list is ``start:stop:step`` (decimal arithmetic, stop included) or a comma
list of YAML values (``[1, 4, 6, 4],[1, 6, 12, 8]`` for a vector key). The size of
the grid (values per key, and their product against ``limit("sweep_points")``) is
checked before any value is; then every distinct value is validated once, as the
YAML would be (the file's tree, read once, with the value as a ``--set`` override)
and read back as the numbers it means. What each key
means is a row of :data:`RULES`: its name, its pattern and how it binds to the
model (which row and columns of a run it writes, the overrides of one value, what
to read back from the validated model).
"""

from __future__ import annotations

import itertools
import json
import math
import re
from dataclasses import dataclass
from decimal import ROUND_FLOOR, Decimal, DecimalException
from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from ftcgen.codegen.plant_row import NOISE, plant_row
from ftcgen.errors import InputError, check_limit, shown, stage
from ftcgen.frontend.yamlload import load_yaml
from ftcgen.model import Model
from ftcgen.pipeline import ModelFile
from ftcgen.sim.batch import default_rows
from ftcgen.sim.simulate import run_ticks
from ftcgen.sim.stiffness import resolve
from ftcgen.symbolic.plant import SCALE

MAX_VALUES = 10_000  # per axis: a mistyped step should fail, not run for a day


@dataclass(frozen=True)
class Axis:
    """One --grid key: the validated numbers it writes into the gains or plant row, per value."""

    key: str
    labels: tuple[str, ...]  # CSV text of each value
    target: str  # "gains" (k1..kn, tau, ell, u_min, u_max, estimator settings) or "plant" (``codegen.plant_row``)
    columns: tuple[int, ...]
    values: tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class Grid:
    """The axes and every point of their product (value index per axis, first axis slowest)."""

    axes: tuple[Axis, ...]
    points: tuple[tuple[int, ...], ...]

    def rows(self, base: Model) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.uint64]]:
        """Gains, true-parameter rows and seeds of every point: the file's run with the axes' values written in.

        All runs share the file's noise seed (common random numbers: grid points
        differ by their parameters, not their noise).
        """
        g0, p0, seed = default_rows(base)
        total = len(self.points)
        gains, plant = np.tile(g0, (total, 1)), np.tile(p0, (total, 1))
        for j, point in enumerate(self.points):
            for a, i in zip(self.axes, point):
                (gains if a.target == "gains" else plant)[j, list(a.columns)] = a.values[i]
        return gains, plant, np.full(total, seed, dtype=np.uint64)


def point_label(axes: Sequence[Axis], point: Sequence[int]) -> str:
    """``key=value, key=value`` of one grid point."""
    return ", ".join(f"{a.key}={a.labels[i]}" for a, i in zip(axes, point))


# ------------------------------------------------------------------ grid syntax


def parse_grid(item: str) -> tuple[str, list[str]]:
    """``key=values`` -> (key, value texts as YAML)."""
    key, sep, spec = item.partition("=")
    key, spec = key.strip(), spec.strip()
    if not sep or not key or not spec:
        raise InputError("--grid", f"expected key=values, got {shown(item)}")
    where = f"--grid {key}"
    if ":" in spec and "[" not in spec:
        values = _expand_range(where, spec)
    else:
        values = _split_items(where, spec)
    if len(values) > MAX_VALUES:
        raise InputError(where, f"{len(values)} values; at most {MAX_VALUES} per key")
    return key, values


def _expand_range(where: str, spec: str) -> list[str]:
    parts = spec.split(":")
    bad = InputError(where, f"expected start:stop:step with three finite numbers, got {shown(spec)}")
    if len(parts) != 3:
        raise bad
    try:
        start, stop, step = (Decimal(p.strip()) for p in parts)
        if not all(d.is_finite() for d in (start, stop, step)):
            raise bad
        if step == 0:
            raise InputError(where, "step must not be 0")
        span = (stop - start) / step
    except DecimalException:  # InvalidOperation (not a number), Overflow of the exponent, ...
        raise bad from None
    if span < 0:
        raise InputError(where, f"step {step} goes away from stop {stop}")
    # Compared before any conversion: int() of a span like 1e999999999 would never finish.
    if span >= MAX_VALUES:
        raise InputError(where, f"more than {MAX_VALUES} values; at most {MAX_VALUES} per key")
    # Decimal arithmetic is exact for decimal inputs, so stop is included without
    # the float drift that makes -0.15 + 3 * 0.05 a positive tau.
    count = int(span.to_integral_value(rounding=ROUND_FLOOR)) + 1
    return [str(start + i * step) for i in range(count)]


def _split_items(where: str, spec: str) -> list[str]:
    """Split at commas outside brackets: ``[1, 2],[3, 4]`` is two items."""
    items: list[str] = []
    current: list[str] = []
    depth = 0
    for ch in spec:
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
            if depth < 0:
                raise InputError(where, f"unbalanced ']' in {shown(spec)}")
        if ch == "," and depth == 0:
            items.append("".join(current).strip())
            current = []
        else:
            current.append(ch)
    if depth != 0:
        raise InputError(where, f"unbalanced '[' in {shown(spec)}")
    items.append("".join(current).strip())
    if any(not i for i in items):
        raise InputError(where, f"empty value in {shown(spec)}")
    return items


# ------------------------------------------------------------------ the keys


@dataclass(frozen=True)
class Binding:
    """What one grid key means for a model: where its numbers go and how one value is tried."""

    target: str  # "gains" or "plant", as Axis.target
    columns: tuple[int, ...]
    overrides: Callable[[str], list[str]]  # the --set items that put one value text into the file
    extract: Callable[[Model], tuple[float, ...]]  # the numbers the validated model then holds
    scalar: bool = True  # CSV label: the number read back (True) or the value as JSON (vector keys)
    whole: bool = False  # only whole numbers (delay_ticks): not an interval rule, so no DIST fits it


Bind = Callable[[str, re.Match[str], Model], Binding]


def _set(key: str) -> Callable[[str], list[str]]:
    return lambda v: [f"{key}={v}"]


def _with_entry(entries: Sequence[float], i: int, value: str) -> str:
    """A YAML list of ``entries`` with entry i replaced by the value text."""
    texts = [repr(e) for e in entries]
    return f"[{', '.join(texts[:i] + [value] + texts[i + 1:])}]"


def _limits(m: Model) -> tuple[float, float]:
    return m.controller.u_limits if m.controller.u_limits is not None else (-math.inf, math.inf)


def _gain_vector(key: str, match: re.Match[str], base: Model) -> Binding:
    """controller.K or controller.poles: all of k1..kn (the other one is cleared)."""
    other = "controller.poles" if key == "controller.K" else "controller.K"
    return Binding("gains", tuple(range(base.n)), lambda v: [f"{key}={v}", f"{other}=null"],
                   lambda m: tuple(m.controller.K), scalar=False)


def _gain_entry(key: str, match: re.Match[str], base: Model) -> Binding:
    n, i = base.n, int(match.group(1))
    if i >= n:
        raise InputError(f"--grid {key}", f"K has {n} entries, k1..k{n} are K[0]..K[{n - 1}]")
    K = base.controller.K
    return Binding("gains", (i,), lambda v: [f"controller.K={_with_entry(K, i, v)}", "controller.poles=null"],
                   lambda m: (float(m.controller.K[i]),))


def _tau(key: str, match: re.Match[str], base: Model) -> Binding:
    return Binding("gains", (base.n,), _set(key), lambda m: (float(m.controller.tau),))


def _ell(key: str, match: re.Match[str], base: Model) -> Binding:
    return Binding("gains", (base.n + 1,), _set(key), lambda m: (float(m.controller.ell),))


def _limit_pair(key: str, match: re.Match[str], base: Model) -> Binding:
    return Binding("gains", (base.n + 2, base.n + 3), _set(key), _limits, scalar=False)


def _limit_entry(key: str, match: re.Match[str], base: Model) -> Binding:
    i = int(match.group(1))
    limits = base.controller.u_limits
    if limits is None:
        raise InputError(f"--grid {key}", "the model has no u_limits; grid controller.u_limits=[lo, hi],... instead")
    if i > 1:
        raise InputError(f"--grid {key}", "u_limits has two entries, [0] (lower) and [1] (upper)")
    return Binding("gains", (base.n + 2 + i,), lambda v: [f"controller.u_limits={_with_entry(limits, i, v)}"],
                   lambda m: (_limits(m)[i],))


def _true_parameter(key: str, match: re.Match[str], base: Model) -> Binding:
    name = match.group(1)
    if name not in base.parameters:
        raise InputError(f"--grid {key}", f"unknown parameter {shown(name)}; the model has {', '.join(base.parameters) or 'none'}")
    return Binding("plant", (list(base.parameters).index(name),), _set(key),
                   lambda m: (float(m.simulation.parameters[name]),))


def _plant_column(base: Model, name: str) -> int:
    return plant_row(base).index(name)


def _actuator(key: str, match: re.Match[str], base: Model) -> Binding:
    """simulation.input_gain, input_bias or delay_ticks: one number of the run's plant row."""
    name = match.group(1)
    return Binding("plant", (_plant_column(base, name),), _set(key),
                   lambda m: (float(getattr(m.simulation, name)),), whole=name == "delay_ticks")


def _state_key(key: str, state: str, base: Model) -> None:
    if state not in base.states:
        raise InputError(f"--grid {key}", f"unknown state {shown(state)}; the model has {', '.join(base.states)}")


def _noise(key: str, match: re.Match[str], base: Model) -> Binding:
    state = match.group(1)
    _state_key(key, state, base)
    return Binding("plant", (_plant_column(base, NOISE + state),), _set(key),
                   lambda m: (float(m.simulation.noise.get(state, 0.0)),))


def _disturbance_scale(key: str, match: re.Match[str], base: Model) -> Binding:
    state = match.group(1)
    _state_key(key, state, base)
    if state not in base.simulation.disturbance:
        raise InputError(f"--grid {key}", f"the file has no simulation.disturbance.{state} term to scale")
    return Binding("plant", (_plant_column(base, SCALE + state),), _set(key),
                   lambda m: (float(m.simulation.disturbance_scale.get(state, 1.0)),))


def _estimator_setting(key: str, match: re.Match[str], base: Model) -> Binding:
    """sensors.cutoff_hz / sensors.lipschitz (every differentiated state) or .<state> (one): gains-row columns.

    They are members of ``<name>_params`` (``codegen.lower_tuning``), so one build serves every
    value, as for the gains. A per-state value is written into the file's mapping of all states,
    so the file may give the setting as one number or per state.
    """
    field, state = match.group(1), match.group(2) or None
    spec = base.sensors
    if spec is None:
        raise InputError(f"--grid {key}", "the model has no sensors: section (the C estimates nothing)")
    if spec.field != field:
        raise InputError(f"--grid {key}", f"belongs to the other estimator; sensors.estimator is "
                                          f"{spec.estimator.value}, whose setting is sensors.{spec.field}")
    targets = [base.states[i] for i in spec.differentiated(base.states)]
    if not targets:
        raise InputError(f"--grid {key}", "every state is measured: the estimator has no setting")
    first = base.n + 4
    if state is None:
        return Binding("gains", tuple(range(first, first + len(targets))), _set(key),
                       lambda m: _settings(m, targets))
    if state not in targets:
        raise InputError(f"--grid {key}", f"{shown(state)} is not a differentiated state; one of {', '.join(targets)}")
    others = {t: spec.tuning[t] for t in targets}

    def overrides(v: str) -> list[str]:
        entries = ", ".join(f"{t}: {v if t == state else repr(others[t])}" for t in targets)
        return [f"sensors.{field}={{{entries}}}"]

    return Binding("gains", (first + targets.index(state),), overrides, lambda m: _settings(m, [state]))


def _settings(m: Model, states: Sequence[str]) -> tuple[float, ...]:
    assert m.sensors is not None
    return tuple(float(m.sensors.tuning[s]) for s in states)


def plant_key(base: Model, name: str) -> str:
    """The file key of one entry of the plant row (``codegen.plant_row``)."""
    return f"simulation.parameters.{name}" if name in base.parameters else f"simulation.{name}"


@dataclass(frozen=True)
class KeyRule:
    name: str  # as the error for an unknown key lists it
    pattern: re.Pattern[str]  # matches the whole key
    bind: Bind


RULES: tuple[KeyRule, ...] = tuple(KeyRule(name, re.compile(pattern), bind) for name, pattern, bind in (
    ("controller.K", r"controller\.K", _gain_vector),
    ("controller.K[i]", r"controller\.K\[(\d+)\]", _gain_entry),
    ("controller.poles", r"controller\.poles", _gain_vector),
    ("controller.tau", r"controller\.tau", _tau),
    ("controller.ell", r"controller\.ell", _ell),
    ("controller.u_limits", r"controller\.u_limits", _limit_pair),
    ("controller.u_limits[i]", r"controller\.u_limits\[(\d+)\]", _limit_entry),
    ("simulation.parameters.<name>", r"simulation\.parameters\.([A-Za-z][A-Za-z0-9_]*)", _true_parameter),
    ("simulation.disturbance_scale.<state>", r"simulation\.disturbance_scale\.([A-Za-z][A-Za-z0-9_]*)",
     _disturbance_scale),
    ("simulation.input_gain", r"simulation\.(input_gain)", _actuator),
    ("simulation.input_bias", r"simulation\.(input_bias)", _actuator),
    ("simulation.delay_ticks", r"simulation\.(delay_ticks)", _actuator),
    ("simulation.noise.<state>", r"simulation\.noise\.([A-Za-z][A-Za-z0-9_]*)", _noise),
    ("sensors.cutoff_hz", r"sensors\.(cutoff_hz)()", _estimator_setting),
    ("sensors.cutoff_hz.<state>", r"sensors\.(cutoff_hz)\.([A-Za-z][A-Za-z0-9_]*)", _estimator_setting),
    ("sensors.lipschitz", r"sensors\.(lipschitz)()", _estimator_setting),
    ("sensors.lipschitz.<state>", r"sensors\.(lipschitz)\.([A-Za-z][A-Za-z0-9_]*)", _estimator_setting),
))
KEYS = tuple(rule.name for rule in RULES)


def bind_key(key: str, base: Model) -> Binding:
    """The rule of ``key`` applied to the model; unknown keys and bad indexes are bad input."""
    for rule in RULES:
        match = rule.pattern.fullmatch(key)
        if match:
            return rule.bind(key, match, base)
    raise InputError("--grid", f"unknown key {shown(key)}; one of {', '.join(KEYS)}")


# ------------------------------------------------------------------ validation


def build_axis(file: ModelFile, sets: Sequence[str], binding: Binding, key: str, items: Sequence[str]) -> Axis:
    """Validate every distinct value of one key (the file's ``tree`` with it set) and read back its numbers."""
    checked: dict[str, tuple[tuple[float, ...], str]] = {}
    for item in items:
        if item not in checked:
            try:
                model = file.model([*sets, *binding.overrides(item)])
            except InputError as exc:  # the value's own --set: name it as the grid key it came from
                if exc.path.startswith(f"--set {key}") or exc.path.startswith("--set controller."):
                    raise InputError(f"--grid {key}", exc.problem, exc.source) from None
                raise
            numbers = binding.extract(model)
            checked[item] = (numbers, repr(numbers[0]) if binding.scalar else json.dumps(load_yaml(item, f"--grid {key}")))
    return Axis(key, tuple(checked[i][1] for i in items), binding.target, binding.columns,
                tuple(checked[i][0] for i in items))


def swept_base(file: ModelFile, sets: Sequence[str]) -> tuple[Model, Model, str | None]:
    """(the file's model with ``sets``, that model with ``substeps: auto`` resolved, the stiffness note): what
    every point or sample of a sweep or Monte Carlo varies. A run too long for the budget is refused before the
    stiffness guard is reached."""
    raw = file.model(sets)
    with stage("", file.source):
        run_ticks(raw)
    return (raw, *resolve(raw))


def build_grid(file: ModelFile, sets: Sequence[str], base: Model, grid: Sequence[str],
               budget: Callable[[int], None] | None = None) -> Grid:
    """Every ``--grid`` item as an axis (each key once, no two writing one column) and their product.

    The number of points is checked first (``limit("sweep_points")``, then ``budget(points)``
    if given), before any value is validated.
    """
    parsed = [parse_grid(item) for item in grid]
    keys = [k for k, _ in parsed]
    for k in keys:
        if keys.count(k) > 1:
            raise InputError(f"--grid {k}", "given twice")
    total = math.prod(len(values) for _, values in parsed)
    check_limit("sweep_points", total, "--grid")
    if budget is not None:
        budget(total)
    bindings = [bind_key(k, base) for k in keys]  # unknown keys and bad indexes, before the values
    seen: dict[tuple[str, int], str] = {}
    for k, b in zip(keys, bindings):
        for c in b.columns:
            if (b.target, c) in seen:
                raise InputError(f"--grid {k}", f"overlaps --grid {seen[(b.target, c)]}")
            seen[(b.target, c)] = k
    axes = tuple(build_axis(file, sets, b, k, values) for b, (k, values) in zip(bindings, parsed))
    return Grid(axes, tuple(itertools.product(*(range(len(a.values)) for a in axes))))
