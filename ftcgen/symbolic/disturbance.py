"""The disturbance estimate's design: gains of ``controller.disturbance`` (docs/disturbance.md).

The plant's last equation with a constant input-channel disturbance d (in units of x_n'):
x_n' = phi_n(x) + g_n u + d. Both options estimate d and the law outputs
u = u_law - d_hat / g_n, so that d_hat = d restores the nominal closed loop.

In the chain's scaled coordinates (z_i = c_i (x_i - x*_i) / ell^(i-1), time s = ell t) the
tau = 0 loop is the chain closed by v = -sum k_i z_i, and d enters as w = c_n d / ell^n
beside v. Hence the two designs:

- ``integral``: w_hat' = kI z_1 (scaled time) adds one root to the loop polynomial,
  s^(n+1) + k_n s^n + ... + k_1 s + kI. kI = k_1 b / ell puts the integral's corner
  (where kI / s equals the proportional k_1) at b in real time: b is
  ``disturbance_bandwidth``, default a quarter of the loop bandwidth ell k_1^(1/n) (the
  closed-loop poles' geometric mean magnitude; K is the file's, so the augmented roots
  are not placed one by one). In real time and units of
  d: d_hat' = k_1 ell^n b / c_n (x_1 - x*_1); generation refuses a b whose augmented
  polynomial is not Hurwitz.
- ``observer``: a linear extended-state observer of x_n and d from the state the step
  gets and the applied u, on the nominal model: with e = x_n - xhat_n,
  xhat_n' = phi_n(x) + g_n u + d_hat + 2 w e, d_hat' = w^2 e (both error poles at -w,
  w = ``disturbance_bandwidth``, default 2.5 times the loop bandwidth, at most
  0.8 rate_hz). Forward Euler at the tick: the error map has the double eigenvalue 1 - h w,
  so generation refuses h w > 1.

The gains are fixed at generation from the file's K and ell (``_set_params`` does not
retune them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from ftcgen.errors import InputError
from ftcgen.model import Disturbance, Model
from ftcgen.symbolic.poly import is_hurwitz
from ftcgen.symbolic.weights import nominal_chain_weights

INTEGRAL_RATIO = 0.25  # default b: this fraction of the loop bandwidth ell k_1^(1/n)
OBSERVER_RATIO = 2.5  # default w: this multiple of it
OBSERVER_MAX_HW = 0.8  # default w at most this fraction of the rate (the Euler map's eigenvalue 1 - h w >= 0.2)
KEY = "controller.disturbance_bandwidth"


@dataclass(frozen=True)
class DisturbanceDesign:
    """The numbers the C and the NumPy reference share (units: d in x_n' units, per tick)."""

    kind: Disturbance
    bandwidth: float  # rad/s: b (integral) or w (observer)
    h: float  # the tick, 1 / rate_hz
    g_n: float  # nominal g_n (u's coefficient in x_n')
    inv_g_n: float  # 1 / g_n: u = u_law - d_hat * inv_g_n
    ki_h: float  # integral: d_hat += ki_h (x_1 - x*_1) per tick
    l1_h: float  # observer: xhat += h (phi_n + g_n u + d_hat) + l1_h e
    l2_h: float  # observer: d_hat += l2_h e
    phi_n: sp.Expr  # observer: phi_n(x) at the nominal parameters, in the state symbols

    @property
    def active(self) -> bool:
        return self.kind is not Disturbance.NONE


def loop_bandwidth(model: Model) -> float:
    """The tau = 0 chain loop's poles' geometric mean magnitude in real time: ell k_1^(1/n).

    The product of the roots of s^n + k_n s^(n-1) + ... + k_1 is k_1 (up to sign), so this
    needs no root finding: it is exact and the same on every machine (np.roots of a repeated
    root such as (s + 1)^4 is off by 1e-4 and depends on the LAPACK kernel)."""
    return float(model.controller.ell * model.controller.K[0] ** (1.0 / model.n))


def _integral_gain(model: Model, b: float, c_n: float) -> float:
    """k_1 ell^n b / c_n after checking that s^(n+1) + k_n s^n + ... + k_1 s + k_1 b / ell is Hurwitz."""
    c = model.controller
    K = np.asarray(c.K, dtype=np.float64)
    if not is_hurwitz(np.concatenate(([K[0] * b / c.ell], K))):  # s^(n+1) + ... + k_1 s + kI, Routh
        raise InputError(KEY, f"{b:g} rad/s destabilises the loop with integral action "
                              f"(s^{model.n + 1} + ... + k1 s + k1 b/ell is not Hurwitz); choose a smaller one")
    return float(K[0] * c.ell ** model.n * b / c_n)


def disturbance_design(model: Model) -> DisturbanceDesign:
    """The design of ``model.controller.disturbance`` (a zero design for ``none``)."""
    c = model.controller
    n, h = model.n, 1.0 / c.rate_hz
    values = model.parameter_values
    g_n = float(model.gains[n - 1].xreplace(values))
    weights, _ = nominal_chain_weights(model)
    # only an active design needs the loop's bandwidth: with none, any K (physical ones may be negative)
    bandwidth = loop_bandwidth(model) if c.disturbance is not Disturbance.NONE else 0.0
    ki_h = l1_h = l2_h = 0.0
    b = 0.0
    if c.disturbance is Disturbance.INTEGRAL:
        b = c.disturbance_bandwidth if c.disturbance_bandwidth is not None else INTEGRAL_RATIO * bandwidth
        ki_h = h * _integral_gain(model, b, float(weights[n - 1]))
    elif c.disturbance is Disturbance.OBSERVER:
        default = min(OBSERVER_RATIO * bandwidth, OBSERVER_MAX_HW * c.rate_hz)
        b = c.disturbance_bandwidth if c.disturbance_bandwidth is not None else default
        if h * b > 1.0:
            raise InputError(KEY, f"{b:g} rad/s is above rate_hz = {c.rate_hz}: the observer's Euler step needs "
                                  f"bandwidth / rate_hz <= 1")
        l1_h, l2_h = 2.0 * b * h, b * b * h
    phi = sp.sympify(model.phis[n - 1]).xreplace(values) if c.disturbance is Disturbance.OBSERVER else sp.Integer(0)
    return DisturbanceDesign(kind=c.disturbance, bandwidth=b, h=h, g_n=g_n, inv_g_n=1.0 / g_n, ki_h=ki_h,
                             l1_h=l1_h, l2_h=l2_h, phi_n=phi)
