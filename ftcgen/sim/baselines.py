"""Baseline controllers of the paper's comparison, in NumPy (docs/simulation.md, baselines).

They share the step interface of the compiled C controller so the same closed
loop runs them: PD on x1 and x2, and the Chen-Ballance-Gawthrop predictive law
with control order r = 0. Linear state feedback needs no code of its own: it is
the FTC with tau = 0.
"""

from __future__ import annotations

from math import factorial
from typing import Callable, Protocol

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike

from ftcgen.model import Law, Model
from ftcgen.sim.reference import ReferenceLaw, numeric


class StepController(Protocol):
    """What the closed loop needs of a controller (the C one or a baseline)."""

    dtype: type

    @property
    def tick(self) -> int: ...

    def reference(self) -> np.ndarray: ...

    def step(self, x: ArrayLike) -> tuple[int, float]: ...

    def step_ref(self, x: ArrayLike, r: ArrayLike) -> tuple[int, float]: ...


class _NumpyController:
    """Common part: tick, reference jet from the model, output limits."""

    dtype: type = np.float64

    def __init__(self, model: Model) -> None:
        self.model = model
        self.law = ReferenceLaw(model)
        lo, hi = model.controller.u_limits or (-np.inf, np.inf)
        self.u_min, self.u_max = lo, hi
        self._tick = 0

    @property
    def tick(self) -> int:
        return self._tick

    def reference(self) -> np.ndarray:
        return self.law.generators(self.law.reference_jet(self._tick))

    def step(self, x: ArrayLike) -> tuple[int, float]:
        return self.step_ref(x, self.law.reference_jet(self._tick))

    def step_ref(self, x: ArrayLike, r: ArrayLike) -> tuple[int, float]:
        u = self.control(np.asarray(x, dtype=np.float64), np.asarray(r, dtype=np.float64))
        self._tick += 1
        if not np.isfinite(u):
            return 2, float(min(max(0.0, self.u_min), self.u_max))
        return 0, float(min(max(u, self.u_min), self.u_max))

    def control(self, x: np.ndarray, r: np.ndarray) -> float:
        raise NotImplementedError


class PD(_NumpyController):
    """The paper's PD: u = kp (y_r - x1) + kd (y_r' - x2)."""

    def __init__(self, model: Model) -> None:
        super().__init__(model)
        assert model.baseline.kp is not None and model.baseline.kd is not None
        self.kp, self.kd = model.baseline.kp, model.baseline.kd

    def control(self, x: np.ndarray, r: np.ndarray) -> float:
        return float(self.kp * (r[0] - x[0]) + self.kd * (r[1] - x[1]))


def predictive_kappa(rho: int) -> np.ndarray:
    """kappa_i = (2 rho + 1) rho! / ((rho + i + 1) i!), i = 0..rho-1."""
    return np.array([(2 * rho + 1) * factorial(rho) / ((rho + i + 1) * factorial(i)) for i in range(rho)])


class Predictive(_NumpyController):
    """Chen et al. (Automatica 2003) with r = 0: Lie derivatives of h = x1 by SymPy."""

    def __init__(self, model: Model) -> None:
        super().__init__(model)
        assert model.baseline.horizon is not None
        self.T = model.baseline.horizon
        self.rho = model.n  # relative degree of y = x1 in the triangular class
        self.kappa = predictive_kappa(self.rho)
        x, u = model.state_symbols, model.input_symbol
        f = [numeric(model, e) for e in model.dynamics]
        ys: list[sp.Expr] = [x[0]]
        for _ in range(self.rho):
            ys.append(sp.expand(sum(sp.diff(ys[-1], xj) * fj for xj, fj in zip(x, f))))
        top = ys[self.rho]
        self._outputs: Callable[..., list[float]] = sp.lambdify([x], ys[: self.rho], modules="numpy")
        self._drift: Callable[..., float] = sp.lambdify([x], top.xreplace({u: 0}), modules="numpy")
        self._gain: Callable[..., float] = sp.lambdify([x], sp.diff(top, u), modules="numpy")

    def control(self, x: np.ndarray, r: np.ndarray) -> float:
        y = np.asarray(self._outputs(x), dtype=np.float64)
        i = np.arange(self.rho)
        correction = np.sum(self.kappa * self.T ** (i - self.rho) * (y - r[: self.rho]))
        return float((r[self.rho] - self._drift(x) - correction) / self._gain(x))


BASELINES: dict[Law, type[_NumpyController]] = {Law.PD: PD, Law.PREDICTIVE: Predictive}
