"""The true plant of the ``simulation:`` section and its sensors, in NumPy.

RK4 with substeps under zero-order hold integrates the plant between ticks;
sensors quantise, add seeded Gaussian noise and estimate velocities by
backward difference with an optional first-order low-pass (docs/model-format.md).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ftcgen.model import Model
from ftcgen.symbolic.plant import true_plant

Rhs = Callable[[np.ndarray, float], np.ndarray]


def true_rhs(model: Model) -> Rhs:
    """f(x, u) of the true plant (``ftcgen.symbolic.plant``): model dynamics, parameter overrides, extra terms."""
    fn = true_plant(model).function

    def rhs(x: np.ndarray, u: float) -> np.ndarray:
        try:
            return np.array(fn(x, u), dtype=np.float64)
        except (ValueError, ZeroDivisionError, OverflowError):
            # math.sqrt(-1), log(0), 1/0: where the C plant computes NaN or inf, the run is not finite
            # either; its verdict says so (diverged) instead of a Python exception ending the tool
            return np.full(len(x), np.nan)

    return rhs


def rk4_hold(rhs: Rhs, x: np.ndarray, u: float, dt: float, substeps: int) -> np.ndarray:
    """Integrate x' = rhs(x, u) over dt with u held, in ``substeps`` RK4 steps."""
    h = dt / substeps
    for _ in range(substeps):
        k1 = rhs(x, u)
        k2 = rhs(x + 0.5 * h * k1, u)
        k3 = rhs(x + 0.5 * h * k2, u)
        k4 = rhs(x + h * k3, u)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


class Sensors:
    """Measurement of the true state at each tick, with memory for velocity estimates."""

    def __init__(self, model: Model) -> None:
        sim = model.simulation
        self.index = {s: i for i, s in enumerate(model.states)}
        self.dt = 1.0 / model.controller.rate_hz
        self.quantize = {self.index[s]: q for s, q in sim.quantize.items()}
        self.noise = {self.index[s]: sd for s, sd in sim.noise.items()}
        self.velocity = {
            self.index[s]: (self.index[v.of], v.alpha(self.dt))
            for s, v in sim.estimate_velocity.items()
        }
        self.rng = np.random.default_rng(sim.seed)
        self.previous: np.ndarray | None = None
        self.filtered: dict[int, float] = {}

    def measure(self, x_true: np.ndarray) -> np.ndarray:
        raw = x_true.copy()
        for i, sd in sorted(self.noise.items()):
            raw[i] += self.rng.normal(0.0, sd)
        for i, q in self.quantize.items():
            raw[i] = q * np.round(raw[i] / q)
        measured = raw.copy()
        for i, (of, alpha) in self.velocity.items():
            if self.previous is None:
                measured[i] = x_true[i]
                self.filtered[i] = x_true[i]
                continue
            diff = (raw[of] - self.previous[of]) / self.dt
            self.filtered[i] += alpha * (diff - self.filtered[i])
            measured[i] = self.filtered[i]
        self.previous = raw
        return measured
