"""The verdict of one closed-loop run: ok, diverged, limit-cycle, offset or tripped (docs/verdicts.md).

A run is judged on its output error ``e = r - y`` and its control u, with the
thresholds of ``simulation.verdict:`` (:class:`ftcgen.model.VerdictThresholds`):

* the size S of the run is ``max(max r - min r, |e_0|)``: how far the reference moves
  and how far the loop starts from it (the step of a set-point, twice the amplitude
  of a sine);
* the tolerance is ``tolerance`` or, without it, ``tolerance_pct`` % of S;
* the tail is the last 10 % of the ticks (``metrics.TAIL_FRACTION``, the offset's).

In that order, the first that holds decides:

1. ``diverged``: a value of the run is not finite (state, u or reference);
   ``tripped``: else, the controller's following-error trip latched (``controller.following_error``:
   a step returned ``<NAME>_EFAULT``), whatever the error did after it;
   ``diverged``: else, a state leaves its bound anywhere in the run
   (``|x_i| > max |x*_i| + diverge_factor * E_i``, :mod:`ftcgen.sim.excursion`), or the
   tail's peak ``|e|`` exceeds ``diverge_factor * max(S, tolerance)``;
2. ``limit-cycle``: u sits at a limit for more than ``limit_fraction`` of the tail,
   or e reverses by more than twice the tolerance at least ``swings`` times in it;
3. ``offset``: the tail's peak ``|e|`` exceeds the tolerance;
4. ``ok``.

The classifier (:func:`classify`) sees a :class:`RunSummary`; the NumPy trace
(:func:`judge`) and the C batch's per-run reductions (sweeps, Monte Carlo) both
reduce to one, so a run gets the same verdict from either.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from ftcgen.model import EFAULT, VerdictThresholds
from ftcgen.sim.metrics import tail_samples

__all__ = ["Judgement", "RunSummary", "Verdict", "VerdictThresholds", "at_limit", "classify", "count_swings",
           "judge", "judge_signals", "reference_size", "tolerance_of", "trip_reason"]

LIMIT_SLACK = 1e-6  # u within this relative distance of a limit sits at it (the C clamps to the limit's own rounding)


class Verdict(str, enum.Enum):
    """The class of a closed-loop run; its value is what is printed and written to JSON and CSV."""

    OK = "ok"
    DIVERGED = "diverged"
    LIMIT_CYCLE = "limit-cycle"
    OFFSET = "offset"
    TRIPPED = "tripped"  # the following-error trip latched (last: the counts' order of earlier versions is kept)


@dataclass(frozen=True)
class Judgement:
    """A verdict and the one line, with its numbers, that says why."""

    verdict: Verdict
    reason: str

    @property
    def ok(self) -> bool:
        return self.verdict is Verdict.OK

    def line(self) -> str:
        return f"verdict: {self.verdict.value} ({self.reason})"

    def as_dict(self) -> dict[str, str]:
        return {"verdict": self.verdict.value, "reason": self.reason}


@dataclass(frozen=True)
class RunSummary:
    """What the classifier needs of one run.

    ``stopped``: why a value of the run is not finite (then nothing else counts), else None.
    ``tail_peak``: max |e| over the tail; ``at_limit``: fraction of the tail's ticks with u at a
    limit; ``swings``: reversals of e by more than twice ``tolerance`` in the tail;
    ``excess``: the run's largest ``(|x_i| - max |x*_i|) / E_i`` and ``excess_state`` the state
    that reached it (:class:`ftcgen.sim.excursion.StateBounds`); ``tripped``: where the
    following-error trip latched, else None.
    """

    stopped: str | None
    size: float
    tolerance: float
    tail_peak: float
    at_limit: float
    swings: int
    excess: float = -math.inf
    excess_state: str = ""
    tripped: str | None = None  # when the following-error trip latched (the reason), else None


class Run(Protocol):
    """A recorded closed-loop run (``ftcgen.sim.closedloop.Trace``)."""

    @property
    def y(self) -> np.ndarray: ...

    @property
    def u(self) -> np.ndarray: ...

    @property
    def xstar(self) -> np.ndarray: ...

    @property
    def t(self) -> np.ndarray: ...

    @property
    def diverged_at(self) -> int | None: ...

    @property
    def u_limits(self) -> tuple[float, float] | None: ...

    @property
    def rc(self) -> np.ndarray: ...


def reference_size(r: ArrayLike, e0: float) -> float:
    """S = max(max r - min r, |e_0|), over the finite samples of r."""
    rr = np.asarray(r, dtype=float)
    rr = rr[np.isfinite(rr)]
    span = float(np.max(rr) - np.min(rr)) if rr.size else 0.0
    size = max(span, abs(e0)) if math.isfinite(e0) else math.inf
    return size if math.isfinite(size) else math.inf


def tolerance_of(thresholds: VerdictThresholds, size: float) -> float:
    """The tail tolerance in output units: the file's, or ``tolerance_pct`` % of the size."""
    if thresholds.tolerance is not None:
        return thresholds.tolerance
    return thresholds.tolerance_pct / 100.0 * size


def at_limit(u: ArrayLike, limits: tuple[float, float] | None) -> np.ndarray:
    """Per sample: u is at (or beyond) a finite limit, within LIMIT_SLACK of its size."""
    uu = np.asarray(u, dtype=float)
    if limits is None:
        return np.zeros(uu.shape, dtype=bool)
    lo, hi = limits
    with np.errstate(invalid="ignore"):  # an infinite limit gives nan bounds, never met
        upper = uu >= hi - LIMIT_SLACK * abs(hi) if math.isfinite(hi) else np.zeros(uu.shape, dtype=bool)
        lower = uu <= lo + LIMIT_SLACK * abs(lo) if math.isfinite(lo) else np.zeros(uu.shape, dtype=bool)
    return np.asarray(upper | lower)


def count_swings(e: ArrayLike, band: float) -> int:
    """Reversals of e by more than ``band`` (a zigzag with hysteresis: noise below the band is not counted).

    The first leg sets the direction; every later turn that e then moves back by more
    than ``band`` counts once. The C batch runs the same recurrence per tick.
    """
    values = [float(v) for v in np.asarray(e, dtype=float)]
    if not values:
        return 0
    lo = hi = ext = values[0]
    direction, swings = 0, 0
    for v in values[1:]:
        if direction == 0:
            lo, hi = min(lo, v), max(hi, v)
            if v - lo > band:
                direction, ext = 1, v
            elif hi - v > band:
                direction, ext = -1, v
        elif direction * (v - ext) > 0:
            ext = v
        elif direction * (ext - v) > band:
            direction, ext, swings = -direction, v, swings + 1
    return swings


def classify(s: RunSummary, thresholds: VerdictThresholds) -> Judgement:
    """The verdict of a summarised run (the order of the module's docstring)."""
    if s.stopped is not None:
        return Judgement(Verdict.DIVERGED, s.stopped)
    if s.tripped is not None:
        return Judgement(Verdict.TRIPPED, s.tripped)
    if not s.excess <= thresholds.diverge_factor and not math.isnan(s.excess):
        return Judgement(Verdict.DIVERGED, f"{s.excess_state or 'a state'} left its bound: (|{s.excess_state}| - max |"
                                           f"{s.excess_state}*|) reached {s.excess:.3g} x its error scale "
                                           f"(> diverge_factor {thresholds.diverge_factor:g})")
    bound = thresholds.diverge_factor * max(s.size, s.tolerance)
    if not s.tail_peak <= bound:  # nan too
        return Judgement(Verdict.DIVERGED, f"tail |e| {s.tail_peak:.3g} > {thresholds.diverge_factor:g} x "
                                           f"max(size {s.size:.3g}, tolerance {s.tolerance:.3g}) = {bound:.3g}")
    if s.at_limit > thresholds.limit_fraction:
        return Judgement(Verdict.LIMIT_CYCLE, f"u at a limit for {100 * s.at_limit:.0f} % of the tail "
                                              f"(> {100 * thresholds.limit_fraction:g} %)")
    if s.swings >= thresholds.swings:
        return Judgement(Verdict.LIMIT_CYCLE, f"e reverses {s.swings} times by > {2 * s.tolerance:.3g} in the tail "
                                              f"(>= {thresholds.swings}; tolerance {s.tolerance:.3g})")
    if s.tail_peak > s.tolerance:
        return Judgement(Verdict.OFFSET, f"tail |e| {s.tail_peak:.3g} > tolerance {s.tolerance:.3g}")
    return Judgement(Verdict.OK, f"tail |e| {s.tail_peak:.3g} <= tolerance {s.tolerance:.3g}")


def _first_bad(values: np.ndarray) -> int | None:
    bad = np.nonzero(~np.isfinite(values.reshape(len(values), -1)).all(axis=1))[0]
    return int(bad[0]) if bad.size else None


def judge_signals(y: ArrayLike, r: ArrayLike, u: ArrayLike, limits: tuple[float, float] | None,
                  thresholds: VerdictThresholds, stopped: str | None = None,
                  excess: tuple[float, str] = (-math.inf, ""), tripped: str | None = None) -> Judgement:
    """The verdict of sampled y, r and u (one sample per tick); ``stopped``, ``excess`` and ``tripped`` as in
    :class:`RunSummary`."""
    yy, rr, uu = (np.asarray(a, dtype=float) for a in (y, r, u))
    if not (yy.shape == rr.shape == uu.shape and yy.ndim == 1):
        raise ValueError("y, r and u must be 1-D of one length")
    if stopped is None:
        for name, values in (("the output", yy), ("the reference", rr), ("u", uu)):
            k = _first_bad(values)
            if k is not None:
                stopped = f"{name} is not finite at tick {k}"
                break
    if stopped is None and yy.size == 0:
        stopped = "the run has no ticks"
    if stopped is not None:
        return classify(RunSummary(stopped, math.nan, math.nan, math.nan, 0.0, 0), thresholds)
    with np.errstate(over="ignore", invalid="ignore"):  # huge values: a non-finite e is diverged, below
        e = rr - yy
    size = reference_size(rr, float(e[0]))
    tol = tolerance_of(thresholds, size)
    m = tail_samples(yy.size)
    tail = e[-m:]
    peak = float(np.max(np.abs(tail)))
    return classify(RunSummary(None, size, tol, peak, float(np.mean(at_limit(uu[-m:], limits))),
                               count_swings(tail, 2 * tol), *excess, tripped), thresholds)


def judge(run: Run, thresholds: VerdictThresholds, excess: tuple[float, str] = (-math.inf, "")) -> Judgement:
    """The verdict of a closed-loop run (``ftcgen.sim.closedloop.Trace``); ``excess`` as in :class:`RunSummary`."""
    stopped = None
    if run.diverged_at is not None:
        k = run.diverged_at
        dt = float(run.t[1] - run.t[0]) if len(run.t) > 1 else math.nan
        where = f" (t = {k * dt:g} s)" if math.isfinite(dt) else ""
        stopped = f"the true state is not finite at tick {k}{where}"
    return judge_signals(run.y, run.xstar[:, 0], run.u, run.u_limits, thresholds, stopped, excess, trip_reason(run))


def trip_reason(run: Run) -> str | None:
    """Where the following-error trip latched (the first step that returned ``<NAME>_EFAULT``), else None."""
    hits = np.nonzero(np.asarray(run.rc) == EFAULT)[0]
    if not hits.size:
        return None
    k = int(hits[0])
    when = f" (t = {float(run.t[k]):g} s)" if k < len(run.t) else ""
    return (f"the following-error trip latched at tick {k}{when}: u = u_safe from there on "
            f"({int(hits.size)} of {len(run.rc)} ticks)")
