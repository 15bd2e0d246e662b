"""The validated, frozen description of one controller: what the YAML means.

Everything here has been checked once, at the edge (``ftcgen.frontend``, then the
Hurwitz rule in ``ftcgen.symbolic.admission``; ``ftcgen.pipeline.load_model`` runs
both); later stages rely on it without re-validating.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Mapping

import sympy as sp


class Coordinates(enum.Enum):
    """Where the tracking error is measured (docs/mathematics.md, the law)."""

    PHYSICAL = "physical"  # the paper's eq. 15 as printed: c_i = 1, G = 1
    CHAIN = "chain"  # chain-of-integrators coordinates of form (1)


class Discretisation(enum.Enum):
    """How the law is sampled (docs/implicit.md)."""

    EXPLICIT = "explicit"  # v from the sampled state, held over the tick
    IMPLICIT = "implicit"  # v from the implicit Euler step of the nominal chain: a fixed-count solve per tick


class Scalar(enum.Enum):
    """The C type of ``<name>_real``."""

    DOUBLE = "double"
    FLOAT = "float"


class Law(enum.Enum):
    """Which controller the bench runs; the emitted C is always the FTC (docs/simulation.md, baselines)."""

    FTC = "ftc"
    PD = "pd"  # u = kp (y_r - x1) + kd (y_r' - x2), the paper's PD
    PREDICTIVE = "predictive"  # Chen, Ballance, Gawthrop (2003), r = 0


class Spow(enum.Enum):
    """How the signed power |a|^p is evaluated in the C."""

    LIBM = "libm"  # pow / powf
    FAST = "fast"  # our fixed-point log2/exp2: float <= 2.03 ulp, double <= 1e-12 (templates/fastpow_*.c.inc)
    FAST16 = "fast16"  # float: relative error <= 2^-16 with smaller polynomials; double: as fast


# The least exponent p_i = (1 + n tau) / (1 + (i-1) tau) the float fast powers take (spow: fast
# and fast16, templates/fastpow*_float.c.inc): for p >= 2^-5, p 2^32 is an exact integer and
# 2^(p log2|a|) - |a| stays in range; _set_params and generation refuse 1 + n tau below it.
FAST_POWER_MIN_EXPONENT = 2.0 ** -5


# Newton iterations of the implicit law's solve per tick (docs/implicit.md: chosen from its convergence table).
IMPLICIT_ITERATIONS = 2


class Trig(enum.Enum):
    """How sin/cos of a periodic reference are evaluated per tick."""

    EXACT = "exact"  # sin/cos of the exact integer phase every tick
    RECURRENCE = "recurrence"  # rotate the stored pair each tick, re-anchor every reanchor_ticks


class Disturbance(enum.Enum):
    """How the law rejects a constant input-channel disturbance (docs/disturbance.md)."""

    NONE = "none"  # the law as derived: no estimate
    INTEGRAL = "integral"  # plain integral action on the tracking error, conditional integration
    OBSERVER = "observer"  # extended-state observer on x_n with the nominal phi_n + g_n u


class GainSource(enum.Enum):
    """Which key of ``controller:`` gave K (docs/mathematics.md, the law)."""

    K = "K"  # the coefficients themselves
    POLES = "poles"  # the roots of the K polynomial
    CLOSED_LOOP_POLES = "closed_loop_poles"  # the poles of the linearised tau = 0 loop (docs/design-and-checks.md, pole placement)


class ReferenceKind(enum.Enum):
    CONSTANT = "constant"
    EXPRESSION = "expression"
    EXTERNAL = "external"


T = sp.Symbol("t", real=True)
"""Time, the only free symbol a reference expression may use besides parameters."""


def symbol(name: str) -> sp.Symbol:
    """The SymPy symbol of a YAML name (state, input or parameter)."""
    return sp.Symbol(name, real=True)


def symbol_values(values: Mapping[str, float]) -> dict[sp.Symbol, sp.Float]:
    """Parameter name -> value as the substitution SymPy folds in: symbol -> Float."""
    return {symbol(k): sp.Float(v) for k, v in values.items()}


def postorder(expr: sp.Basic) -> list[sp.Basic]:
    """Distinct subexpressions of ``expr``, each after its arguments (iterative: a deep tree cannot recurse)."""
    seen: set[sp.Basic] = set()
    order: list[sp.Basic] = []
    stack: list[tuple[sp.Basic, bool]] = [(expr, False)]
    while stack:
        node, done = stack.pop()
        if done:
            order.append(node)
        elif node not in seen:
            seen.add(node)
            stack.append((node, True))
            stack.extend((a, False) for a in node.args if a not in seen)
    return order


@dataclass(frozen=True)
class Reference:
    kind: ReferenceKind
    expr: sp.Expr  # y_r(t); 0 for an external reference


@dataclass(frozen=True)
class FollowingError:
    """``controller.following_error``: trip when |x_1 - x*_1| > ``limit`` for more than ``time`` s (docs/c-api.md)."""

    limit: float  # > 0, units of the output
    time: float  # >= 0 s: trips after floor(time * rate_hz) + 1 consecutive ticks over the limit


EFAULT = 3  # <NAME>_EFAULT: what a step returns once the following-error trip has latched


@dataclass(frozen=True)
class Controller:
    """The law's own settings: what the C's ``<name>_params`` and tick rate hold (docs/mathematics.md, the law)."""

    coordinates: Coordinates
    K: tuple[float, ...]  # k1 (constant term) .. kn; () until ``symbolic.admission`` resolves ``poles``
    tau: float
    ell: float
    rate_hz: int
    u_limits: tuple[float, float] | None
    gain_source: GainSource = GainSource.K
    poles: tuple[complex, ...] = ()  # as given, when gain_source is POLES or CLOSED_LOOP_POLES
    u_rate_limit: float | None = None  # slew limit of u in units of u per second, after u_limits; None: none
    following_error: FollowingError | None = None  # the latched trip; None: none
    discretisation: Discretisation = Discretisation.EXPLICIT
    implicit_iterations: int = IMPLICIT_ITERATIONS  # Newton steps per tick (not a YAML key: docs/implicit.md's table)
    disturbance: Disturbance = Disturbance.NONE
    disturbance_bandwidth: float | None = None  # rad/s; None: the documented default (symbolic.disturbance)


@dataclass(frozen=True)
class CodegenOptions:
    """How the C is printed; none of these changes what the law computes beyond rounding."""

    scalar: Scalar = Scalar.DOUBLE
    spow: Spow = Spow.LIBM
    trig: Trig = Trig.EXACT
    reanchor_ticks: int = 64  # a power of two (recurrence only)
    cse: bool = True  # common-subexpression elimination of the generators and the plant


@dataclass(frozen=True)
class Baseline:
    """Which law the bench runs (``controller.law``); the emitted C is always the FTC."""

    law: Law = Law.FTC
    kp: float | None = None  # PD gains (law: pd)
    kd: float | None = None
    horizon: float | None = None  # predictive horizon T in s (law: predictive)


@dataclass(frozen=True)
class VelocityEstimate:
    of: str  # the measured position state differentiated
    cutoff_hz: float  # first-order low-pass corner; 0 disables it

    def alpha(self, dt: float) -> float:
        """Coefficient of the discrete low-pass ``f += alpha (raw - f)``; 1 means no filtering.

        The NumPy sensors and the C plant twin both use this value, so their bits agree.
        """
        if self.cutoff_hz <= 0:
            return 1.0
        return 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * dt)


class Estimator(enum.Enum):
    """How the C forms the derivative D_i of a measured state (docs/mathematics.md, the estimator)."""

    DIFFERENCE = "difference"  # backward difference, optional first-order low-pass
    LEVANT = "levant"  # first-order robust exact differentiator, implicit discretisation


LEVANT_LAMBDA1 = 1.5  # docs/mathematics.md, the estimator: the differentiator's fixed gains
LEVANT_LAMBDA0 = 1.1


@dataclass(frozen=True)
class SensorSpec:
    """The ``sensors:`` section: what the firmware measures and how the C estimates the rest.

    ``tuning`` holds, per differentiated state (a measured x_i whose successor is not
    measured), ``cutoff_hz`` (difference) or ``lipschitz`` (levant).
    """

    measured: tuple[str, ...]  # in the order of y[] of _step_meas
    estimator: Estimator
    tuning: Mapping[str, float]
    # Integer encoders: per measured state, counts per unit of the state (empty: the sensors are reals).
    counts_per_unit: Mapping[str, float] = field(default_factory=dict)

    def measured_index(self, states: tuple[str, ...]) -> tuple[int, ...]:
        """Index in x of each y[k]."""
        return tuple(states.index(s) for s in self.measured)

    def differentiated(self, states: tuple[str, ...]) -> tuple[int, ...]:
        """Indices i of the measured x_i whose successor x_{i+1} is estimated, in state order."""
        m = set(self.measured)
        return tuple(i for i in range(len(states) - 1) if states[i] in m and states[i + 1] not in m)

    def counts(self) -> tuple[float, ...]:
        """Counts per unit of each y[k], in the order of ``measured``; () when the sensors are reals."""
        return tuple(float(self.counts_per_unit[s]) for s in self.measured) if self.counts_per_unit else ()

    @property
    def field(self) -> str:
        """The estimator's setting: its ``sensors:`` key and its ``<name>_params`` member."""
        return "lipschitz" if self.estimator is Estimator.LEVANT else "cutoff_hz"

    def values(self, states: tuple[str, ...]) -> tuple[float, ...]:
        """The settings in the order of the ``<name>_params`` member: differentiated states in state order."""
        return tuple(float(self.tuning[states[i]]) for i in self.differentiated(states))


@dataclass(frozen=True)
class VerdictThresholds:
    """How ``ftcgen.sim.verdict`` classifies a closed-loop run (``simulation.verdict:``; docs/verdicts.md).

    Every window is the run's tail, the last 10 % of its ticks (the offset's window).
    """

    tolerance: float | None = None  # output units: the largest tail error that is ok; None: tolerance_pct of the size
    tolerance_pct: float = 2.0  # % of the reference's size S (the 2 % settling band of a step) when tolerance is None
    diverge_factor: float = 10.0  # diverged: a tail error above this many times max(S, tolerance)
    limit_fraction: float = 0.5  # limit-cycle: u at a limit for more than this fraction of the tail
    swings: int = 4  # limit-cycle: at least this many reversals of e by more than 2 x tolerance in the tail


MAX_DELAY_TICKS = 64  # simulation.delay_ticks at most: the C plant twin holds a fixed ring of computed u per run (heap-free)


@dataclass(frozen=True)
class Simulation:
    """The true plant and its sensors, for the bench only (docs/model-format.md)."""

    duration: float = 4.0
    x0: tuple[float, ...] | None = None
    substeps: int | None = None  # None: auto, resolved by ``ftcgen.sim.stiffness`` before a run
    parameters: Mapping[str, float] = field(default_factory=dict)
    disturbance: Mapping[str, sp.Expr] = field(default_factory=dict)
    disturbance_scale: Mapping[str, float] = field(default_factory=dict)  # state -> multiplier (default 1)
    input_bias: float = 0.0
    input_gain: float = 1.0  # the true actuator: plant input = input_gain * u + input_bias
    delay_ticks: int = 0  # u computed at tick k acts from tick k + delay_ticks; 0 before the first one
    quantize: Mapping[str, float] = field(default_factory=dict)
    estimate_velocity: Mapping[str, VelocityEstimate] = field(default_factory=dict)
    noise: Mapping[str, float] = field(default_factory=dict)
    seed: int = 0
    verdict: VerdictThresholds = field(default_factory=VerdictThresholds)


@dataclass(frozen=True)
class Units:
    """Physical units of the names (``units:``), for labels and printed numbers only; never in the C.

    A name without a unit is labelled by its name alone, and a quantity derived from it
    is written with ``[name]``, "the unit of name" (an ISE of q_l without a unit: ``[q_l]^2 s``).
    """

    of: Mapping[str, str] = field(default_factory=dict)  # state, input or parameter name -> unit
    time: str = "s"  # ftcgen's time is seconds (rate_hz, duration): the only unit accepted

    def unit(self, name: str) -> str:
        """The unit of ``name``, or '' when none is given."""
        return self.of.get(name, "")

    def label(self, name: str) -> str:
        """An axis label: ``q_l (rad)``, or ``q_l`` without a unit."""
        unit = self.unit(name)
        return f"{name} ({unit})" if unit else name

    def dimension(self, name: str) -> str:
        """The unit of ``name`` inside a derived unit: ``rad``, ``(N m)`` when compound, ``[q_l]`` when unknown."""
        unit = self.unit(name)
        if not unit:
            return f"[{name}]"
        return f"({unit})" if any(c in unit for c in " /*") else unit


@dataclass(frozen=True)
class Model:
    """A plant in the class of docs/mathematics.md (the plant class) plus its reference and controller.

    ``gains[i]`` and ``phis[i]`` split ``dynamics[i]`` as
    ``g_i * x_{i+1} + phi_i(x_1..x_i)`` (x_{n+1} is the input).
    """

    name: str
    description: str
    parameters: Mapping[str, float]
    states: tuple[str, ...]
    input: str
    dynamics: tuple[sp.Expr, ...]
    gains: tuple[sp.Expr, ...]
    phis: tuple[sp.Expr, ...]
    reference: Reference
    controller: Controller
    codegen: CodegenOptions
    baseline: Baseline
    simulation: Simulation
    units: Units = field(default_factory=Units)
    sensors: SensorSpec | None = None  # None: the firmware measures the full state (_step only)

    @property
    def n(self) -> int:
        return len(self.states)

    @property
    def state_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(symbol(s) for s in self.states)

    @property
    def input_symbol(self) -> sp.Symbol:
        return symbol(self.input)

    @property
    def parameter_values(self) -> dict[sp.Symbol, sp.Float]:
        """The nominal parameters (what the controller is designed for) as a substitution."""
        return symbol_values(self.parameters)

    @property
    def true_parameters(self) -> dict[str, float]:
        """The true plant's parameters: the nominal ones with ``simulation.parameters`` overriding."""
        return {**self.parameters, **self.simulation.parameters}
