"""How far a run's states may stray before the run counts as diverged (docs/verdicts.md).

The tail check of :mod:`ftcgen.sim.verdict` sees only the end of a run; a loop can blow up
to 1e9 and come back, or grow without ever reaching infinity, inside the run. So every
state is bounded over the whole run, relative to the reference's size and the initial
error's:

    |x_i(t)| <= P_i + diverge_factor * E_i

* ``P_i = max_t |x*_i(t)|``: where the reference's generator takes state i (the file's
  reference through the nominal model's x*_i);
* ``E_i``, the error scale of state i: the largest of |x_i(0) - x*_i(0)|, the span of x*_i
  over the run and ``max(S, tolerance) * w^(i-1)``, with S the run's size (the verdict's) and
  w the largest |pole| of the linearised tau = 0 loop of the gains (a transient of size S
  through a loop of bandwidth w moves the (i-1)-th derivative by about S w^(i-1)).

For the output (i = 1) that is ``|y| <= max |r| + diverge_factor * max(S, tolerance)``.
The C batch runner reduces the same ratio ``(|x_i| - P_i) / E_i`` per tick (``x_excess``, and
which state reached it), so a simulation, a sweep point and a Monte Carlo sample agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import sympy as sp
from numpy.typing import NDArray

from ftcgen.errors import InputError
from ftcgen.model import T, Model
from ftcgen.sim.reference import ReferenceLaw, reference_derivatives
from ftcgen.symbolic.linearize import linearize
from ftcgen.symbolic.operating import operating_point
from ftcgen.symbolic.weights import nominal_chain_weights

__all__ = ["StateBounds", "loop_speed", "nominal_generators", "state_bounds"]


@dataclass(frozen=True)
class StateBounds:
    """P_i and 1 / E_i per state (module docstring); an empty bound checks nothing."""

    peak: tuple[float, ...] = ()
    inverse: tuple[float, ...] = ()

    def excess(self, x: NDArray[np.float64]) -> tuple[float, int]:
        """(max over ticks and states of (|x_i| - P_i) / E_i, the state that reached it) of a (ticks, n) record."""
        if not self.peak or x.size == 0:
            return -math.inf, 0
        xx = np.asarray(x, dtype=np.float64)[:, : len(self.peak)]
        with np.errstate(invalid="ignore", over="ignore"):
            ratio = (np.abs(xx) - np.asarray(self.peak)) * np.asarray(self.inverse)
        per_state = np.max(ratio, axis=0)
        i = int(np.argmax(per_state))
        return float(per_state[i]), i


def nominal_generators(model: Model, ticks: int) -> NDArray[np.float64]:
    """x*_1..x*_n of the file's reference at t_k = k / rate_hz through the nominal model, (ticks, n)."""
    t = np.arange(ticks) / model.controller.rate_hz
    jets = sp.lambdify(T, reference_derivatives(model), modules="numpy")
    with np.errstate(all="ignore"):  # a reference that overflows is the verdict's "not finite", not ours
        r = np.array([np.broadcast_to(np.asarray(v, dtype=np.float64), t.shape) for v in jets(t)])
        xs = ReferenceLaw(model).generators(r) if ticks else np.zeros((model.n + 1, 0))
    return np.array([np.broadcast_to(np.asarray(v, dtype=np.float64), t.shape) for v in xs[: model.n]]).T


def loop_speed(model: Model, gains: Sequence[tuple[Sequence[float], float]]) -> float:
    """Largest |pole| of the linearised tau = 0 loop over the given (K, ell) (analysis only: nothing reaches C)."""
    try:
        A, B = linearize(model, operating_point(model))
    except InputError:  # no finite slope at the point (sqrt(x) at 0): the bounds then use the sizes alone
        return 0.0
    A, B = np.asarray(A, dtype=np.float64), np.asarray(B, dtype=np.float64).reshape(-1)
    c, G = nominal_chain_weights(model)
    i = np.arange(model.n)
    fastest = 0.0
    for K, ell in gains:
        F = ell**model.n / G * np.asarray(K, dtype=np.float64) * c / ell**i  # linearize.feedback_row, weights once
        with np.errstate(all="ignore"):
            poles = np.linalg.eigvals(A - np.outer(B, F)) if np.all(np.isfinite(F)) else np.array([])
        speed = float(np.max(np.abs(poles))) if poles.size else 0.0
        fastest = max(fastest, speed) if math.isfinite(speed) else fastest
    return fastest


def state_bounds(xstar: NDArray[np.float64], x0: Sequence[float], scale: float, speed: float) -> StateBounds:
    """The bounds of a run whose generators are ``xstar`` (ticks, n), from ``x0``, of size ``max(S, tol)``."""
    xs = np.asarray(xstar, dtype=np.float64)
    finite = xs[np.all(np.isfinite(xs), axis=1)] if xs.size else xs
    if not finite.size or not math.isfinite(scale):
        return StateBounds()  # a reference that is not finite: the verdict says so before any bound
    peak = np.max(np.abs(finite), axis=0)
    span = np.max(finite, axis=0) - np.min(finite, axis=0)
    start = np.abs(np.asarray(x0, dtype=np.float64)[: xs.shape[1]] - finite[0])
    i = np.arange(xs.shape[1])
    with np.errstate(over="ignore", invalid="ignore"):
        transient = scale * float(speed) ** i  # past the doubles (x0 = 1e300): inf, that state is not bounded
    E = np.maximum.reduce([start, span, np.nan_to_num(transient, nan=0.0, posinf=np.inf)])
    with np.errstate(divide="ignore"):
        inverse = np.where(E > 0, 1.0 / E, 0.0)  # E = 0: a state nothing moves is not bounded here
    return StateBounds(tuple(float(v) for v in peak), tuple(float(v) for v in inverse))
