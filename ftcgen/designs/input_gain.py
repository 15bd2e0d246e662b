"""How far the actuator gain may be off: the largest ``simulation.input_gain`` the gains stand at ``rate_hz``.

``check``'s loop (docs/design-and-checks.md: the tau = 0 counterpart linearised at the
reference's equilibrium, closed with ``u = -Kx x``, zero-order hold at
``rate_hz``), with two changes that make it the *true* plant's loop: the
linearisation uses the true parameters (``simulation.parameters`` overriding the
nominal ones) and B is multiplied by the input gain g (plant input g u). Kx stays
the controller's, built from the nominal model, as the C computes it.

Disturbance terms are left out of the linearisation on purpose: a smoothed Coulomb
friction ``c tanh(w / eps)`` linearised at rest is a damping c / eps that exists only
inside the smoothing band; it would make almost any gain look stable.

The stable gains of a sampled loop form an interval (0 < g_lo, g_hi) at best (g -> 0
opens the loop, too much gain moves the ZOH poles out of the unit circle); this
finds g_hi: a scan over a log grid for the largest stable grid point followed by
an unstable one, then bisection on ``zoh_spectral_radius(A, g B, Kx, rate) = 1``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable, Sequence

import numpy as np

from ftcgen.designs.linear import bisect_geometric, zoh_spectral_radius
from ftcgen.model import Model
from ftcgen.symbolic.linearize import law_row, linearize
from ftcgen.symbolic.operating import operating_point

GRID = np.logspace(-4, 4, 161)  # gains scanned before the bisection (20 points per decade)


def true_loop(model: Model, K: Sequence[float] | None = None,
              ell: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, Kx) of the tau = 0 loop on the true plant at unit input gain; K, ell default to the file's."""
    c = model.controller
    true_model = dataclasses.replace(model, parameters=model.true_parameters)
    A, B = linearize(true_model, operating_point(model))
    return A, B, law_row(model, c.K if K is None else K, c.ell if ell is None else ell)


def radius_at_gain(model: Model, gain: float, rate_hz: float | None = None, K: Sequence[float] | None = None,
                   ell: float | None = None) -> float:
    """ZOH spectral radius of the true loop with plant input ``gain * u``."""
    A, B, F = true_loop(model, K, ell)
    return zoh_spectral_radius(A, gain * B, F, model.controller.rate_hz if rate_hz is None else rate_hz)


def max_stable_input_gain(model: Model, rate_hz: float | None = None, K: Sequence[float] | None = None,
                          ell: float | None = None, rtol: float = 1e-9) -> float:
    """The largest input gain g with a ZOH spectral radius < 1 at ``rate_hz`` (default: the file's).

    0.0 if no gain on the scanned grid (1e-4 .. 1e4) is stable; ``inf`` if the largest one is.
    """
    A, B, F = true_loop(model, K, ell)
    rate = model.controller.rate_hz if rate_hz is None else rate_hz

    def stable(g: float) -> bool:
        return zoh_spectral_radius(A, g * B, F, rate) < 1.0

    return largest_stable_gain(stable, rtol)


def largest_stable_gain(stable: Callable[[float], bool], rtol: float = 1e-9) -> float:
    """The largest gain on :data:`GRID` for which ``stable(gain)``, refined by bisection up to the next one.

    0.0 if none is stable, ``inf`` if the largest is (any loop, e.g. ``loop.RunLoop`` with its ``input_gain``).
    """
    flags = [stable(float(g)) for g in GRID]
    if flags[-1]:
        return math.inf
    last = max((i for i, ok in enumerate(flags) if ok), default=None)
    if last is None:
        return 0.0
    return bisect_geometric(stable, float(GRID[last]), float(GRID[last + 1]), rtol)  # stable at lo, not at hi
