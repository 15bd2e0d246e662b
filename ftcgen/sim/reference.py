"""An independent NumPy implementation of the law, written from docs/mathematics.md, the generators and the law.

It shares nothing with the generator beyond the parsed model and the one definition
of the chain weights c_i, G (``ftcgen.symbolic.weights``, evaluated at the nominal
parameters): the generators are derived here by plain repeated differentiation (no
jets, no CSE), the reference derivatives by ``sympy.diff`` in t, and the law is
evaluated in float64.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import mpmath
import numpy as np
from numpy.typing import ArrayLike
import sympy as sp

from ftcgen.errors import InputError
from ftcgen.model import T, Discretisation, Disturbance, Model, ReferenceKind
from ftcgen.sim.implicit_law import implicit_v
from ftcgen.symbolic.disturbance import disturbance_design
from ftcgen.symbolic.weights import implicit_steps
from ftcgen.symbolic.weights import nominal_chain_weights as chain_weights  # c_i, G of docs/mathematics.md, the law


def numeric(model: Model, expr: sp.Expr) -> sp.Expr:
    """``expr`` with the model's nominal parameters replaced by their values."""
    return expr.xreplace(model.parameter_values)


def naive_generators(model: Model) -> tuple[tuple[sp.Symbol, ...], list[sp.Expr]]:
    """x*_1..x*_n, u* as closed forms in r_0..r_n, by d/dt = sum_j r_{j+1} d/dr_j."""
    n = model.n
    r = sp.symbols(f"q0:{n + 1}", real=True)
    states = model.state_symbols

    def ddt(e: sp.Expr) -> sp.Expr:
        return sp.Add(*(sp.diff(e, r[j]) * r[j + 1] for j in range(n)))

    xs: list[sp.Expr] = [r[0]]
    for i in range(n):
        _refuse_kinks(model, i, xs[i], r)
        dyn = numeric(model, model.dynamics[i])
        succ = model.input_symbol if i == n - 1 else states[i + 1]
        g = sp.diff(dyn, succ)
        phi = dyn - g * succ
        phi_at_star = phi.xreplace({states[j]: xs[j] for j in range(i + 1)})
        xs.append((ddt(xs[i]) - phi_at_star) / g)
    return r, xs


def _refuse_kinks(model: Model, i: int, x: sp.Expr, r: tuple[sp.Symbol, ...]) -> None:
    """InputError when x*_(i+1), which is differentiated next, holds a kink or jump along the reference.

    The C's derivation refuses the same model (``dynamics.<state>: must be smooth along the
    reference``); d/dt of sign or abs would be SymPy's DiracDelta, which no run can evaluate.
    """
    if i == 0:
        return
    for kink in sorted(x.atoms(sp.Abs, sp.sign), key=sp.default_sort_key):
        if kink.args[0].free_symbols & set(r):
            phis = [numeric(model, model.dynamics[j]) for j in range(i)]
            j = next((j for j, phi in enumerate(phis) if phi.has(kink.func)), i - 1)
            raise InputError(f"dynamics.{model.states[j]}", f"must be smooth along the reference: {str(kink.func).lower()}() "
                                                            f"is not differentiable where its argument crosses 0")


def reference_derivatives(model: Model) -> list[sp.Expr]:
    """y_r, y_r', ..., y_r^(n) as expressions in t (numeric parameters)."""
    y = numeric(model, model.reference.expr)
    out = [y]
    for _ in range(model.n):
        out.append(sp.diff(out[-1], T))
    return out


@dataclass(frozen=True)
class Gains:
    K: tuple[float, ...]
    tau: float
    ell: float
    u_min: float
    u_max: float

    @staticmethod
    def of(model: Model) -> "Gains":
        c = model.controller
        lo, hi = c.u_limits if c.u_limits is not None else (-np.inf, np.inf)
        return Gains(tuple(c.K), c.tau, c.ell, lo, hi)


class ReferenceLaw:
    """x*(tick) and u(x, x*) per docs/mathematics.md, the law, in float64 (or mpmath for the time base)."""

    def __init__(self, model: Model) -> None:
        self.model = model
        self.n = model.n
        r, xs = naive_generators(model)
        self._generators: Callable[..., list[float]] = sp.lambdify([r], xs, modules="numpy")
        self.weights, self.G = chain_weights(model)
        self.rate = model.controller.rate_hz
        implicit = model.controller.discretisation is Discretisation.IMPLICIT
        self.steps = implicit_steps(model) if implicit else None  # h_i / ell of docs/implicit.md
        self._ref_np: Callable[..., list[Any]] | None = None
        self._ref_mp: Callable[..., list[Any]] | None = None
        if model.reference.kind is not ReferenceKind.EXTERNAL:
            derivs = reference_derivatives(model)
            self._ref_np = sp.lambdify(T, derivs, modules="numpy")
            self._ref_mp = sp.lambdify(T, derivs, modules="mpmath")

    def reference_jet(self, tick: int, exact_time: bool = False) -> np.ndarray:
        """r_0..r_n at t = tick / rate; ``exact_time`` evaluates with 40-digit mpmath."""
        assert self._ref_np is not None and self._ref_mp is not None, "external reference has no jet of its own"
        if exact_time:
            with mpmath.workdps(40):
                t = mpmath.mpf(tick) / self.rate
                return np.array([float(v) for v in self._ref_mp(t)], dtype=np.float64)
        return np.array(self._ref_np(tick / self.rate), dtype=np.float64)

    def generators(self, r: ArrayLike) -> np.ndarray:
        return np.array(self._generators(np.asarray(r, dtype=np.float64)), dtype=np.float64)

    def output(self, x: ArrayLike, xstar: np.ndarray, gains: Gains) -> tuple[float, float]:
        """(u, scale): the law's output before the saturation and the sum of the magnitudes it adds up.

        ``scale`` = |ell^n / G| times the |terms| of v + |u*| bounds the rounding error of any
        evaluation order, so comparisons are relative to it. Each term counts at least at
        the magnitude of what its error z_i is formed from, c_i (|x_i| + |x*_i|) / ell^(i-1):
        x_i - x*_i cancels, so one ulp of x*_i (the C's jets and this reference's closed
        forms round differently) reaches u through the gain however small z_i is.
        """
        n = self.n
        xv = np.asarray(x, dtype=np.float64)
        i = np.arange(n)
        p = (1 + n * gains.tau) / (1 + i * gains.tau)
        z = self.weights * (xv - xstar[:n]) / gains.ell**i
        terms = np.asarray(gains.K) * np.sign(z) * np.abs(z) ** p
        gain = gains.ell**n / self.G
        v = -terms.sum() if self.steps is None else \
            implicit_v(z, gains.ell * self.steps, np.asarray(gains.K, dtype=np.float64), p, self.model.controller.implicit_iterations)
        u = gain * v + xstar[n]
        formed = np.abs(self.weights) * (np.abs(xv) + np.abs(xstar[:n])) / gains.ell**i
        base = np.maximum(np.abs(z), formed)
        sensitivity = np.abs(gains.K) * p * formed * np.where(base > 0, base, 1.0) ** (p - 1)
        scale = abs(gain) * (np.abs(terms).sum() + sensitivity.sum() + (0.0 if self.steps is None else abs(v))) + abs(xstar[n])  # G, so gain, may be negative
        return float(u), float(scale)

    def control(self, x: ArrayLike, xstar: np.ndarray, gains: Gains) -> tuple[float, float]:
        """(u, scale): :meth:`output` saturated into [u_min, u_max] (the law without a disturbance estimate)."""
        u, scale = self.output(x, xstar, gains)
        return float(min(max(u, gains.u_min), gains.u_max)), scale

    def disturbed_run(self, xs: ArrayLike, xstars: ArrayLike, gains: Gains) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, scale, d_hat after each tick) of the law with ``controller.disturbance`` over a run.

        Row k: the x the C's step got at tick k and the x* it used; the estimate starts from
        its reset. ``scale`` adds |d_hat / g_n| to the law's (the subtraction rounds at it).
        """
        est = DisturbanceReference(self.model)
        u, scale, d = [], [], []
        for x, xstar in zip(np.asarray(xs, dtype=np.float64), np.asarray(xstars, dtype=np.float64)):
            out, s = self.output(x, xstar, gains)
            correction = abs(est.d * est.design.inv_g_n)
            value, _ = est.step(x, xstar, out, gains)
            u.append(value)
            scale.append(s + correction)
            d.append(est.d)
        return np.array(u), np.array(scale), np.array(d)


class DisturbanceReference:
    """The estimate of ``controller.disturbance`` tick by tick, as docs/disturbance.md states it, in float64.

    ``step(x, xstar, out)`` takes the law's unsaturated output ``out`` (u_law) on the x the C's
    step got, returns (u, held): u = sat(u_law - d_hat / g_n) and whether anti-windup froze the
    estimate; then the estimate moves one tick (unless frozen). The gains are the design's
    (``ftcgen.symbolic.disturbance``), the update is written here from the equations.
    """

    def __init__(self, model: Model) -> None:
        self.design = disturbance_design(model)
        self.n = model.n
        self._phi: Callable[..., float] = sp.lambdify([model.state_symbols], self.design.phi_n, modules="numpy")
        self.reset()

    def reset(self) -> None:
        self.d = 0.0
        self.xhat: float | None = None  # observer: primed with x_n by the first step

    def step(self, x: np.ndarray, xstar: np.ndarray, out: float, gains: Gains) -> tuple[float, bool]:
        de = self.design
        out = out - self.d * de.inv_g_n
        high, low = out > gains.u_max, out < gains.u_min
        u = min(max(out, gains.u_min), gains.u_max)
        if de.kind is Disturbance.INTEGRAL:
            delta = de.ki_h * (x[0] - xstar[0])
        else:
            if self.xhat is None:
                self.xhat = float(x[self.n - 1])
            e = x[self.n - 1] - self.xhat
            xnext = self.xhat + de.h * (float(self._phi(x)) + de.g_n * u + self.d) + de.l1_h * e
            if math.isfinite(xnext):
                self.xhat = xnext
            delta = de.l2_h * e
        grows = -delta * de.inv_g_n  # the change of u the update would make
        held = (high and grows > 0) or (low and grows < 0) or not math.isfinite(self.d + delta)
        if not held:
            self.d += delta
        return u, held


class DriveReference:
    """The drive features of the step after the law (docs/c-api.md, drive features), in float64.

    Written from the documented behaviour, not from the C: the slew limit clamps a law's
    (saturated) u into [u_(k-1) - R / rate_hz, u_(k-1) + R / rate_hz] with u_(-1) = 0; the
    following error e = x_1 - x*_1 of a step with a finite x counts consecutive ticks with
    |e| > limit and latches the trip at floor(time * rate_hz) + 1 of them; a latched trip
    outputs u_safe with EFAULT (not slewed), and u_safe becomes u_(k-1). ``clear_fault``
    takes effect in the next step, after its count, as the C's request word does.
    """

    def __init__(self, model: Model) -> None:
        c = model.controller
        rate = c.rate_hz
        self.du = c.u_rate_limit / rate if c.u_rate_limit is not None else np.inf
        fe = c.following_error
        self.limit = fe.limit if fe is not None else np.inf
        self.trip_ticks = int(np.floor(fe.time * rate)) + 1 if fe is not None else 0
        lo, hi = c.u_limits if c.u_limits is not None else (-np.inf, np.inf)
        self.u_safe = float(min(max(0.0, lo), hi))
        self.u_last, self.count, self.fault, self.clearing = 0.0, 0, False, False

    def clear_fault(self) -> None:
        self.clearing = True

    def step(self, u: float, e: float) -> tuple[int, float, bool]:
        """(rc, u, the slew limit acted) of a step whose law gave ``u`` (non-finite: EINPUT) with error ``e``."""
        rc = 0 if math.isfinite(u) else 2
        if self.trip_ticks and not self.fault and math.isfinite(e):  # e: NaN for a step with a non-finite x
            self.count = self.count + 1 if abs(e) > self.limit else 0
            self.fault = self.count >= self.trip_ticks
        if self.clearing:
            self.clearing, self.fault, self.count = False, False, 0
        acted = False
        if self.fault:
            rc, u = 3, self.u_safe
        elif rc == 2:
            u = self.u_safe
        else:
            lo, hi = self.u_last - self.du, self.u_last + self.du
            acted = not lo <= u <= hi
            u = min(max(u, lo), hi)
        self.u_last = u
        return rc, u, acted
