"""The encoder-only bench (docs/mathematics.md, the estimator): the C's ``_step_meas`` in the loop, and a NumPy estimator to check it.

:class:`EstimatorReference` is written from the text of docs/mathematics.md (the estimator) alone, in float64:
it shares no code with ``codegen.lower_estimator`` (its own list of differentiated
states, its own split of each equation into g_i x_{i+1} + phi_i, its own constants).
:class:`MeasuredController` drives a compiled controller as encoder-only firmware
does: only the measured states reach it, through ``_step_meas``.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike

from ftcgen.model import Estimator, Model
from ftcgen.sim.baselines import StepController
from ftcgen.sim.cbuild import Controller
from ftcgen.sim.reference import numeric

LAMBDA1, LAMBDA0 = 1.5, 1.1  # docs/mathematics.md, the estimator
INT32 = 2**32


def wrap_int32(n: int) -> int:
    """n as a free-running int32 counter reads it: modulo 2^32, in -2^31 .. 2^31 - 1."""
    return (int(n) + INT32 // 2) % INT32 - INT32 // 2


def to_counts(y: ArrayLike, counts_per_unit: tuple[float, ...]) -> np.ndarray:
    """The int32 counts of the samples y (the nearest count, in float64), wrapped as a counter reads them."""
    n = np.rint(np.asarray(y, dtype=np.float64) * np.asarray(counts_per_unit))
    return np.array([wrap_int32(int(v)) for v in n], dtype=np.int64)


class EstimatorReference:
    """xhat from the samples y_k, tick by tick, per docs/mathematics.md, the estimator."""

    def __init__(self, model: Model) -> None:
        spec = model.sensors
        assert spec is not None, "the model has no sensors: section"
        self.n = model.n
        self.h = 1.0 / model.controller.rate_hz
        self.rate = float(model.controller.rate_hz)
        self.levant = spec.estimator is Estimator.LEVANT
        self.slot = {model.states.index(s): k for k, s in enumerate(spec.measured)}  # state -> y index
        self.sources = [i for i in range(self.n - 1) if i in self.slot and i + 1 not in self.slot]
        self.tuning = [float(spec.tuning[model.states[i]]) for i in self.sources]
        self.counts = spec.counts()  # per y index; () when the samples are reals
        self.phi: list[Callable[..., float]] = []
        self.g: list[float] = []
        states = model.state_symbols
        for i in self.sources:
            f = numeric(model, model.dynamics[i])
            g = sp.diff(f, states[i + 1])
            self.g.append(float(g))
            self.phi.append(sp.lambdify([states], f - g * states[i + 1], modules="math"))
        self.reset()

    def reset(self) -> None:
        """The next sample is k = 0."""
        self.k = 0
        self.outside = 0  # levant updates outside the boundary layer |w| <= c (the square-root branch)
        self.state = [(0.0, 0.0) for _ in self.sources]  # (y_prev, D) or (z0, z1)
        self.peak = [0.0 for _ in self.sources]
        self.last = [0 for _ in self.counts]  # counts: the last sample (int32) and the position in counts
        self.pos = [0 for _ in self.counts]

    def observe(self, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(xhat, scale) after the sample y; ``scale`` is the magnitude each entry is formed from.

        A derivative estimate is formed from differences of samples over h, so its rounding
        error scales with |y| / h, not with |D|; and it carries the errors of earlier ticks
        (Levant's outer branch moves z1 by a fixed step, so nothing pulls an error back
        until the next step inside the boundary layer, and z0 sums h z1 errors meanwhile).
        The scale of D is therefore the peak of that magnitude since the last restart.
        """
        if self.counts:
            return self._observe_counts(y)
        yv = np.asarray(y, dtype=np.float64)
        xhat = np.zeros(self.n)
        scale = np.zeros(self.n)
        for i, k in self.slot.items():
            xhat[i] = yv[k]
            scale[i] = abs(yv[k])
        return self._estimate(xhat, scale, lambda j, i: self._derivative(j, float(yv[self.slot[i]])))

    def _observe_counts(self, counts: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Integer encoders: the int32 counts; increments in integers (modulo 2^32), the position in counts."""
        c = [int(v) for v in np.asarray(counts, dtype=np.int64)]
        dc = [0] * len(c)
        for k, v in enumerate(c):
            if self.k == 0:
                self.pos[k] = v
            else:
                dc[k] = wrap_int32(v - self.last[k])
                self.pos[k] += dc[k]
            self.last[k] = v
        xhat = np.zeros(self.n)
        scale = np.zeros(self.n)
        for i, k in self.slot.items():
            xhat[i] = float(self.pos[k]) * (1.0 / self.counts[k])
            scale[i] = abs(xhat[i])
        return self._estimate(xhat, scale, lambda j, i: self._derivative_counts(j, dc[self.slot[i]], self.counts[self.slot[i]]))

    def _estimate(self, xhat: np.ndarray, scale: np.ndarray,
                  derivative: Callable[[int, int], tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
        """The estimated states from the derivative estimates (xhat holds the measured ones)."""
        for j, i in enumerate(self.sources):
            D, formed = derivative(j, i)
            self.peak[j] = max(self.peak[j], formed)
            phi = self.phi[j](xhat)
            xhat[i + 1] = (D - phi) / self.g[j]
            scale[i + 1] = (self.peak[j] + abs(phi)) / abs(self.g[j])
        self.k += 1
        return xhat, scale

    def _derivative(self, j: int, sample: float) -> tuple[float, float]:
        """D_k of source j and the magnitude it is formed from (differences of samples over h)."""
        h = self.h
        if self.k == 0:
            self.state[j] = (sample, 0.0)
            return 0.0, 0.0
        a_, b_ = self.state[j]
        if not self.levant:
            cutoff = self.tuning[j]
            a = 1.0 if cutoff == 0 else 1.0 - math.exp(-2.0 * math.pi * cutoff * h)
            raw = (sample - a_) / h
            D = b_ + a * (raw - b_)
            self.state[j] = (sample, D)
            return D, (abs(sample) + abs(a_)) / h + abs(b_)
        L = self.tuning[j]
        z0, z1 = a_, b_
        w = z0 + h * z1 - sample
        c = h**2 * LAMBDA0 * L
        if abs(w) <= c:
            z1, z0 = z1 - w / h, sample
        else:
            self.outside += 1
            s = 2.0 * (abs(w) - c) / (h * LAMBDA1 * math.sqrt(L) + math.sqrt(h**2 * LAMBDA1**2 * L + 4.0 * (abs(w) - c)))
            z1, z0 = z1 - h * LAMBDA0 * L * math.copysign(1.0, w), sample + math.copysign(1.0, w) * s**2
        self.state[j] = (z0, z1)
        return z1, (abs(a_) + abs(sample)) / h + abs(b_)

    def _derivative_counts(self, j: int, dc: int, counts_per_unit: float) -> tuple[float, float]:
        """D_k of source j from the integer increment dc: the arithmetic depends on dc only, never on the counts.

        Levant keeps zeta = z0 - y_{k-1} in place of z0 (then z0 - y_k = zeta - dy), the difference no sample.
        """
        h = self.h
        if self.k == 0:
            self.state[j] = (0.0, 0.0)
            return 0.0, 0.0
        zeta, b_ = before = self.state[j]
        if not self.levant:
            cutoff = self.tuning[j]
            a = 1.0 if cutoff == 0 else 1.0 - math.exp(-2.0 * math.pi * cutoff * h)
            raw = float(dc) * (self.rate / counts_per_unit)
            D = raw if a == 1.0 else b_ + a * (raw - b_)
            self.state[j] = (0.0, D)
            return D, abs(raw) + abs(b_)
        L = self.tuning[j]
        dy = float(dc) * (1.0 / counts_per_unit)
        z1 = b_
        w = zeta + h * z1 - dy
        c = h**2 * LAMBDA0 * L
        if abs(w) <= c:
            z1, zeta = z1 - w / h, 0.0
        else:
            self.outside += 1
            s = 2.0 * (abs(w) - c) / (h * LAMBDA1 * math.sqrt(L) + math.sqrt(h**2 * LAMBDA1**2 * L + 4.0 * (abs(w) - c)))
            z1, zeta = z1 - h * LAMBDA0 * L * math.copysign(1.0, w), math.copysign(1.0, w) * s**2
        self.state[j] = (zeta, z1)
        return z1, (abs(before[0]) + abs(zeta) + abs(dy)) / h + abs(b_)


class MeasuredController:
    """A compiled controller with ``sensors:`` run as encoder-only firmware: ``_step_meas`` on y only
    (``_step_counts`` on y's counts with integer encoders).

    The closed loop hands it the full sensor vector (quantised, noisy); it keeps the
    measured entries, in the order of ``sensors.measured``, and records y and the
    C's ``_estimate`` after every step.
    """

    def __init__(self, ctrl: Controller) -> None:
        self.ctrl = ctrl
        self.dtype = ctrl.dtype
        self.index = list(ctrl.measured)
        self.counts_per_unit = ctrl.module.unit.counts_per_unit  # () without integer encoders
        self.samples: list[np.ndarray] = []  # y as the bench's sensors gave it
        self.counts: list[np.ndarray] = []  # integer encoders: what _step_counts was given (every tick with a count)
        self.estimates: list[np.ndarray] = []

    @property
    def tick(self) -> int:
        return self.ctrl.tick

    def reference(self) -> np.ndarray:
        return self.ctrl.reference()

    def step(self, x: ArrayLike) -> tuple[int, float]:
        y = np.asarray(x, dtype=np.float64)[self.index]
        counts = self._counts(y)
        result = self.ctrl.step_counts(counts) if counts is not None else self.ctrl.step_meas(y)
        self._record(y)
        return result

    def step_ref(self, x: ArrayLike, r: ArrayLike) -> tuple[int, float]:
        y = np.asarray(x, dtype=np.float64)[self.index]
        counts = self._counts(y)
        result = self.ctrl.step_counts_ref(counts, r) if counts is not None else self.ctrl.step_meas_ref(y, r)
        self._record(y)
        return result

    def status(self) -> int:
        return self.ctrl.status()

    def clear_fault(self) -> int:
        return self.ctrl.clear_fault()

    @property
    def observed(self) -> list[np.ndarray]:
        """What the C's estimator was given, tick by tick: the counts with integer encoders, else y."""
        return self.counts if self.counts_per_unit else self.samples

    def _counts(self, y: np.ndarray) -> np.ndarray | None:
        """The counts of y for ``_step_counts``, or None: no integer encoders, or a y without an int32 count.

        The bench quantised y to whole counts (``sensors.with_counts``): the firmware reads those counts.
        A y that is not finite or past the int32 range (a run that diverged) goes to ``_step_meas``,
        which refuses it (EINPUT, the state's bit) as it does in the C plant twin: the two stay identical.
        """
        if not self.counts_per_unit:
            return None
        n = y * np.asarray(self.counts_per_unit)
        if not np.all(np.isfinite(n)) or np.any(np.abs(np.rint(n)) >= 2.0**31):
            return None
        counts = to_counts(y, self.counts_per_unit)
        self.counts.append(counts)
        return counts

    def _record(self, y: np.ndarray) -> None:
        self.samples.append(y)
        self.estimates.append(self.ctrl.estimate())


def firmware_controller(model: Model, ctrl: Controller) -> StepController:
    """What the model's firmware runs: ``_step_meas`` with ``sensors:``, the full-state ``_step`` without."""
    return MeasuredController(ctrl) if model.sensors is not None else ctrl
