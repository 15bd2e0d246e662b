"""The sampled loop as the simulation and the firmware run it, as one linear discrete-time system.

``ftcgen check`` used to analyse the ideal sampled loop: exact states at every tick,
u acting at once, the nominal actuator. The loop that runs differs in three linear
ways, and all three move the spectral radius (on ``examples/sea_paper.yaml`` the
ideal loop has 3.03, the same loop with backward-difference velocities 1.31):

* **estimators** -- the velocities are formed from samples: the bench's
  ``simulation.estimate_velocity`` (backward difference, optional low-pass), or the
  C's ``sensors:`` estimator, whose derivative estimate D is inverted through the
  model's equation ``x_i' = phi_i + g_i x_{i+1}`` (linearised: the nominal model, as
  the C holds it). ``levant`` is linear inside its boundary layer ``|w| <= c``:
  there ``z1 <- z1 - w / h = (y_k - y_(k-1)) / h`` and ``z0 <- y_k``, the backward
  difference without a low-pass; near the operating point ``w`` (a second
  difference of the samples) is small, so that is its linearisation;
* **delay** -- ``simulation.delay_ticks`` past values of u in a shift register;
* **input gain** -- the true actuator ``simulation.input_gain`` scales B, and the
  plant is linearised with the true parameters (``simulation.parameters``).

Quantisation, noise, friction and the output limits are not linear; the short
nonlinear run of ``check`` covers them (see docs/checks.md).

The state of the augmented system at the start of tick k is
``[x_k, p_(k-1), D_(k-1), u_(k-1) .. u_(k-d)]``: the plant, one previous sample and
one derivative estimate per estimated state, and the delay line.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ftcgen.designs.linear import bisect_geometric, zoh_discretize
from ftcgen.model import Estimator, Model
from ftcgen.symbolic.linearize import law_row, linearize
from ftcgen.symbolic.operating import operating_point

FloatArray = NDArray[np.float64]

__all__ = ["Velocity", "RunLoop", "run_loop", "min_stable_rate"]


@dataclass(frozen=True)
class Velocity:
    """One estimated entry of the controller's state vector.

    ``target`` is the index of xhat the estimate fills, ``source`` the measured state
    differentiated, ``cutoff_hz`` the low-pass corner (0: none). ``inverted``: the C's
    estimator, xhat_target solved from D through the model's equation of ``source``;
    otherwise (the bench's ``estimate_velocity``) xhat_target = D.
    """

    target: int
    source: int
    cutoff_hz: float
    inverted: bool

    def alpha(self, h: float) -> float:
        """Low-pass coefficient of ``D += alpha (raw - D)``; 1 without a low-pass."""
        return 1.0 if self.cutoff_hz <= 0 else 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * h)


@dataclass(frozen=True)
class RunLoop:
    """The linear loop as it runs: true plant, controller gain, estimators, delay, input gain.

    ``A``, ``B`` are the true plant at check's operating point (B at unit input gain),
    ``A_est`` the nominal linearisation the C's estimator inverts, ``Kx`` the tau = 0
    feedback row of the controller (u = u* - Kx (xhat - x*)).
    """

    A: FloatArray
    B: FloatArray
    A_est: FloatArray
    Kx: FloatArray
    velocities: tuple[Velocity, ...] = ()
    delay_ticks: int = 0
    input_gain: float = 1.0
    estimator: str = "exact states"

    @property
    def ideal(self) -> bool:
        """True when the loop as run is the ideal sampled loop (exact states, no delay, unit gain)."""
        return not self.velocities and self.delay_ticks == 0 and self.input_gain == 1.0

    def describe(self) -> str:
        """One line naming the loop analysed."""
        delay = f"{self.delay_ticks} tick{'s' if self.delay_ticks != 1 else ''}"
        return f"sampled loop as run: {self.estimator}, delay {delay}, input gain {self.input_gain:g}"

    def matrix(self, rate_hz: float) -> FloatArray:
        """Transition matrix of the augmented state over one tick at ``rate_hz``."""
        return _matrix(self, 1.0 / rate_hz)

    def radius(self, rate_hz: float) -> float:
        """Spectral radius at ``rate_hz``; ``inf`` when the plant's exponential overflows."""
        with np.errstate(over="ignore", invalid="ignore"):
            m = self.matrix(rate_hz)
        if not np.all(np.isfinite(m)):
            return math.inf
        return float(np.max(np.abs(np.linalg.eigvals(m))))


def _matrix(loop: RunLoop, h: float) -> FloatArray:
    n, m, d = loop.A.shape[0], len(loop.velocities), loop.delay_ticks
    size = n + 2 * m + d
    P, D, Q = n, n + m, n + 2 * m  # offsets of the previous samples, the estimates, the delay line
    eye = np.eye(size)
    d_new = []  # D_k of each estimate as a row over the augmented state
    for j, v in enumerate(loop.velocities):
        a = v.alpha(h)
        d_new.append((1.0 - a) * eye[D + j] + (a / h) * (eye[v.source] - eye[P + j]))
    xhat = [eye[i] for i in range(n)]
    for j, v in sorted(enumerate(loop.velocities), key=lambda item: item[1].target):
        if v.inverted:  # A_est[s, :s+1] xhat + A_est[s, s+1] xhat_(s+1) = D, in state order
            s = v.source
            known = sum((loop.A_est[s, i] * xhat[i] for i in range(s + 1)), np.zeros(size))
            xhat[v.target] = (d_new[j] - known) / loop.A_est[s, v.target]
        else:
            xhat[v.target] = d_new[j]
    u = -sum((loop.Kx[i] * xhat[i] for i in range(n)), np.zeros(size))
    acting = loop.input_gain * (u if d == 0 else eye[Q + d - 1])
    phi, gamma = zoh_discretize(loop.A, loop.B, h)
    out = np.zeros((size, size))
    out[:n, :n] = phi
    out[:n] += gamma @ acting[None, :]
    for j, v in enumerate(loop.velocities):
        out[P + j] = eye[v.source]
        out[D + j] = d_new[j]
    if d:
        out[Q] = u
        out[Q + 1:Q + d] = eye[Q:Q + d - 1]
    return out


def _velocities(model: Model) -> tuple[tuple[Velocity, ...], str]:
    """The estimated entries of xhat and a name for them."""
    spec = model.sensors
    if spec is not None:
        sources = spec.differentiated(model.states)
        cutoff = spec.estimator is Estimator.DIFFERENCE
        found = tuple(Velocity(i + 1, i, float(spec.tuning[model.states[i]]) if cutoff else 0.0, True)
                      for i in sources)
        if spec.estimator is Estimator.LEVANT:
            return found, "levant estimator (linear inside its boundary layer: a backward difference)"
        corners = sorted({v.cutoff_hz for v in found})
        return found, f"difference estimator, low-pass {', '.join(f'{c:g}' for c in corners) or '-'} Hz"
    index = model.states.index
    est = model.simulation.estimate_velocity
    found = tuple(Velocity(index(s), index(e.of), float(e.cutoff_hz), False) for s, e in est.items())
    if not found:
        return (), "exact states"
    return found, f"backward-difference {', '.join(est)} (simulation.estimate_velocity)"


def run_loop(model: Model) -> RunLoop:
    """The :class:`RunLoop` of ``model``: what ``simulate`` and the firmware run, linearised."""
    c, sim = model.controller, model.simulation
    point = operating_point(model)
    A, B = linearize(dataclasses.replace(model, parameters=model.true_parameters), point)
    A_est, _ = linearize(model, point)
    velocities, name = _velocities(model)
    return RunLoop(A=A, B=B.reshape(-1, 1), A_est=A_est, Kx=law_row(model, c.K, c.ell),
                   velocities=velocities, delay_ticks=sim.delay_ticks, input_gain=float(sim.input_gain),
                   estimator=name)


def min_stable_rate(loop: RunLoop, lo_hz: float = 1e-3, hi_hz: float = 1e7, rtol: float = 1e-9) -> float:
    """Lowest rate at which ``loop`` is stable, by bisection on log(rate) (as ``linear.min_stable_rate_hz``).

    ``inf`` if it is unstable at ``hi_hz``, ``0.0`` if it is stable at ``lo_hz``. The
    estimators' low-pass corners stay at their Hz as the rate changes, and the delay at
    its ticks. The same caveat as for the ideal loop holds: bisection finds one edge
    between stable and unstable rates, the lowest only if stability is monotone in rate.
    """
    def stable(rate: float) -> bool:
        return loop.radius(rate) < 1.0

    if not stable(hi_hz):
        return math.inf
    if stable(lo_hz):
        return 0.0
    return bisect_geometric(stable, lo_hz, hi_hz, rtol)
