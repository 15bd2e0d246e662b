"""Pole placement for `ftcgen design`: gains from closed-loop poles, a pole pattern, or the fastest pattern the rate allows.

A pattern of bandwidth W puts the n closed-loop poles at W times the normalised
poles of a prototype: ``repeated`` (all at -1), ``butterworth`` (on the unit
circle) or ``bessel`` (scipy's ``besselap`` with ``norm='mag'``: -3 dB at 1 rad/s).
``--bandwidth max`` searches the largest W whose loop as run at ``rate_hz``
(``ftcgen.designs.loop``: estimators, delay, input gain) has a spectral radius at
or below ``max_radius`` (and whose K passes the Hurwitz rule): a geometric scan
finds the feasible interval, bisection its upper end.

With a ``judge`` (the CLI passes ``ftcgen.loopcheck.run_judgement``: the closed-loop
run of the file, limits, sensors and friction included) every bandwidth choice must
also *run* ``ok``: from the chosen bandwidth (the linear maximum, or the given W) the
bandwidth is halved until a design runs ok, then bisected between that one and the
next faster, which did not. The same caveat as for the rate: the search finds one
edge between designs that run ok and designs that do not, the fastest only if
"runs ok" is monotone in the bandwidth. ``design`` cannot import ``ftcgen.sim``
(sibling layers), hence the callable.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass
from typing import Callable, Sequence, cast

import numpy as np
from scipy.signal import besselap, buttap

from ftcgen.designs.linear import zoh_spectral_radius
from ftcgen.designs.loop import run_loop
from ftcgen.errors import CheckFailed, InputError
from ftcgen.model import GainSource, Model
from ftcgen.symbolic.linearize import law_row, linearize
from ftcgen.symbolic.operating import operating_point
from ftcgen.symbolic.placement import gains_for_closed_loop_poles

DEFAULT_MAX_RADIUS = 0.9
_SCAN_DECADES = (-2.0, 7.0)  # W from 1e-2 to 1e7 rad/s
_SCAN_POINTS = 91
_BISECTIONS = 60
_RUN_HALVINGS = 12  # down to 1/4096 of the first bandwidth before giving up
_RUN_BISECTIONS = 4  # the fastest design that runs ok to within 2**(1/16), about 4 %

RunJudge = Callable[[Model], tuple[bool, str]]  # (the run is ok, "<verdict> (<reason>)")


class Pattern(enum.Enum):
    REPEATED = "repeated"
    BUTTERWORTH = "butterworth"
    BESSEL = "bessel"


@dataclass(frozen=True)
class Design:
    """A designed ``controller:`` block and the figures behind it."""

    model: Model  # the input model with K replaced (gain source K)
    poles: tuple[complex, ...]  # the requested closed-loop poles, rad/s
    K: tuple[float, ...]
    ell: float
    zoh_spectral_radius: float  # the ideal sampled loop (exact states, no delay, the nominal actuator)
    rate_hz: int
    run_spectral_radius: float = math.nan  # the loop as run (ftcgen.designs.loop): what --max-radius bounds
    notes: tuple[str, ...] = ()  # what the closed-loop runs of the search said, one comment line each

    def controller_yaml(self) -> str:
        """The ``controller:`` keys that change, as YAML (K; closed_loop_poles as a comment)."""
        poles = ", ".join(_pole_text(p) for p in self.poles)
        return "\n".join([
            "controller:",
            f"  K: [{', '.join(repr(float(k)) for k in self.K)}]",
            f"  ell: {self.ell!r}",
            f"  # closed-loop poles (tau = 0, linearised): [{poles}] rad/s",
            f"  # ZOH spectral radius at {self.rate_hz} Hz: {self.zoh_spectral_radius:.4g} (ideal loop), "
            f"{self.run_spectral_radius:.4g} (the loop as run)",
            *(f"  # {note}" for note in self.notes),
        ])


def _pole_text(p: complex) -> str:
    return f"[{p.real!r}, {p.imag!r}]" if p.imag else repr(float(p.real))


def pattern_poles(pattern: Pattern, n: int, bandwidth: float) -> tuple[complex, ...]:
    """n poles of ``pattern`` scaled to ``bandwidth`` rad/s, conjugates adjacent."""
    if pattern is Pattern.REPEATED:
        unit = np.full(n, -1.0 + 0j)
    elif pattern is Pattern.BUTTERWORTH:
        unit = buttap(n)[1]
    else:
        unit = besselap(n, norm="mag")[1]
    ordered = sorted((complex(p) for p in unit), key=lambda p: (p.real, abs(p.imag), p.imag))
    return tuple(bandwidth * p for p in ordered)


def design(model: Model, poles: Sequence[complex]) -> Design:
    """K at the model's ell that gives ``poles`` (docs/design-and-checks.md, pole placement); InputError if the Hurwitz rule refuses it."""
    c = model.controller
    K = gains_for_closed_loop_poles(model, poles, c.ell)
    designed = dataclasses.replace(model, controller=dataclasses.replace(c, K=K, gain_source=GainSource.K, poles=()))
    return Design(designed, tuple(complex(p) for p in poles), K, c.ell, _radius(designed), c.rate_hz,
                  run_loop(designed).radius(c.rate_hz))


def _radius(model: Model) -> float:
    c = model.controller
    A, B = linearize(model, operating_point(model))
    return float(zoh_spectral_radius(A, B, law_row(model, c.K, c.ell)[None, :], c.rate_hz))


def _feasible(model: Model, pattern: Pattern, bandwidth: float, max_radius: float) -> Design | None:
    try:
        d = design(model, pattern_poles(pattern, model.n, bandwidth))
    except InputError:
        return None
    return d if d.run_spectral_radius <= max_radius else None


def fastest_design(model: Model, pattern: Pattern, max_radius: float = DEFAULT_MAX_RADIUS,
                   judge: RunJudge | None = None) -> Design:
    """The largest bandwidth of ``pattern`` whose loop as run has a spectral radius of at most ``max_radius``
    (``ftcgen.designs.loop``: the file's estimators, delay and input gain) and, with ``judge``, whose closed-loop run is ok: :func:`runs_ok`)."""
    bandwidth, best = _linear_fastest(model, pattern, max_radius)
    if judge is None:
        return best
    return runs_ok(model, pattern, bandwidth, best, judge, "the fastest the linear check allows")


def _linear_fastest(model: Model, pattern: Pattern, max_radius: float) -> tuple[float, Design]:
    """(W, design) of the largest bandwidth W whose loop as run has a spectral radius of at most ``max_radius``."""
    if not (0.0 < max_radius < 1.0):
        raise InputError("--max-radius", f"must be in (0, 1), got {max_radius:g}")
    grid = np.logspace(*_SCAN_DECADES, _SCAN_POINTS)
    ok = [w for w in grid if _feasible(model, pattern, float(w), max_radius) is not None]
    if not ok:
        raise InputError("--bandwidth", f"no {pattern.value} pattern from {grid[0]:g} to {grid[-1]:g} rad/s keeps the "
                                        f"spectral radius of the loop as run <= {max_radius:g} at {model.controller.rate_hz} Hz")
    lo = float(ok[-1])
    above = grid[grid > lo]
    if not above.size:
        raise InputError("--bandwidth", f"every bandwidth up to {lo:g} rad/s is stable: the search found no upper end")
    hi = float(above[0])
    for _ in range(_BISECTIONS):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if _feasible(model, pattern, mid, max_radius) is not None else (lo, mid)
        if hi / lo < 1 + 1e-9:
            break
    best = _feasible(model, pattern, lo, max_radius)
    assert best is not None  # lo stays feasible throughout the bisection
    return lo, best


def _trial(model: Model, pattern: Pattern, bandwidth: float, judge: RunJudge) -> tuple[Design | None, str]:
    """The design at ``bandwidth`` if its run is ok (else None) and what the run (or the Hurwitz rule) said."""
    try:
        d = design(model, pattern_poles(pattern, model.n, bandwidth))
    except InputError as exc:
        return None, exc.problem
    ok, said = judge(d.model)
    return (d if ok else None), said


def runs_ok(model: Model, pattern: Pattern, bandwidth: float, first: Design, judge: RunJudge, why: str) -> Design:
    """The fastest design of ``pattern`` at or below ``bandwidth`` (``first`` is its design) whose run is ok.

    Halving, then bisection on log(W) between the slowest that failed and the first that
    ran ok; CheckFailed (exit 1) naming the first run's verdict if none within
    ``_RUN_HALVINGS`` halvings is.
    """
    ok, said = judge(first.model)
    if ok:
        return dataclasses.replace(first, notes=(f"closed-loop run of the file: {said}",))
    hi, lo, found, found_said = bandwidth, bandwidth, None, said
    for _ in range(_RUN_HALVINGS):
        lo = lo / 2
        found, found_said = _trial(model, pattern, lo, judge)
        if found is not None:
            break
        hi = lo
    if found is None:
        raise CheckFailed("--bandwidth", f"no {pattern.value} design from {bandwidth:.4g} down to {lo:.4g} rad/s runs "
                                         f"ok within u_limits; at {bandwidth:.4g} rad/s the run is {said}")
    for _ in range(_RUN_BISECTIONS):
        mid = math.sqrt(lo * hi)
        trial, trial_said = _trial(model, pattern, mid, judge)
        if trial is not None:
            lo, found, found_said = mid, trial, trial_said
        else:
            hi = mid
    notes = (f"bandwidth {lo:.4g} rad/s: {bandwidth:.4g} rad/s ({why}) runs {said}",
             f"closed-loop run of the file: {found_said}")
    return dataclasses.replace(found, notes=notes)


def design_gains(model: Model, closed_loop_poles: Sequence[complex | Sequence[float]] | None = None,
           pattern: str | None = None, bandwidth: float | str | None = None,
           max_radius: float = DEFAULT_MAX_RADIUS, judge: RunJudge | None = None) -> Design:
    """Gains K that place the closed-loop poles of the tau = 0 law (docs/design-and-checks.md, pole placement).

    The parameters are those of the public :func:`ftcgen.api.design`, which documents them;
    ``judge(model) -> (ok, text)`` is the closed-loop run of a candidate
    (``ftcgen.loopcheck.run_judgement``, which this package may not import): a pattern's
    bandwidth is then the fastest at or below the chosen one whose run is ok, and explicit
    poles whose run is not ok are ``CheckFailed``. None: the linear design alone.
    """
    if (closed_loop_poles is None) == (pattern is None):
        raise InputError("design", "give exactly one of closed_loop_poles or pattern (with bandwidth)")
    if closed_loop_poles is not None:
        poles = [complex(p[0], p[1]) if isinstance(p, (list, tuple)) else complex(cast(complex, p))  # also "1+2j"
                 for p in closed_loop_poles]
        return judged_poles(design(model, poles), judge)
    shape = Pattern(pattern)
    if bandwidth == "max":
        return fastest_design(model, shape, max_radius, judge)
    if not isinstance(bandwidth, (int, float)) or not bandwidth > 0:
        raise InputError("bandwidth", f"expected a positive number of rad/s or 'max', got {bandwidth!r}")
    return at_bandwidth(model, shape, float(bandwidth), judge)


def at_bandwidth(model: Model, pattern: Pattern, bandwidth: float, judge: RunJudge | None) -> Design:
    """The pattern at ``bandwidth``; with ``judge``, the fastest at or below it whose run is ok."""
    first = design(model, pattern_poles(pattern, model.n, bandwidth))
    return first if judge is None else runs_ok(model, pattern, bandwidth, first, judge, "the one asked for")


def judged_poles(d: Design, judge: RunJudge | None) -> Design:
    """Explicit poles are the user's choice: kept if their run is ok, else CheckFailed saying what it is."""
    if judge is None:
        return d
    ok, said = judge(d.model)
    if not ok:
        raise CheckFailed("--closed-loop-poles", f"the closed-loop run of the file with these poles is {said}: "
                                                 "choose slower poles, or --pattern with --bandwidth max")
    return dataclasses.replace(d, notes=(f"closed-loop run of the file: {said}",))
