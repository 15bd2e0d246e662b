"""Finite-time convergence of the nominal homogeneous loop behind ``ftcgen check`` (docs/mathematics.md, the law and stability).

Whether the nominal finite-time loop (a chain of integrators closed by
``v = -sum k_i sig(z_i)^p_i``) really converges for the pair (K, tau): a Hurwitz K
is necessary but, for tau < 0, not enough. NumPy/SciPy only.

Conventions follow docs/mathematics.md, the law: ``K = [k1, ..., kn]`` are the coefficients of
``s^n + k_n s^(n-1) + ... + k_2 s + k_1`` (k1 is the constant term).
"""

from __future__ import annotations

import math
import warnings
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import ode

from ftcgen.symbolic.poly import is_hurwitz

__all__ = ["finite_time_settling", "finite_time_converges"]

FloatArray = NDArray[np.float64]

# Half-width of a smooth linear zone in sig(w)^p, on the unit homogeneous sphere.
# Without it the Jacobian is infinite wherever a w_i crosses zero and LSODA's
# Newton iteration fails. The zone scales with the dilation (see below), so the
# regularised flow is still exactly homogeneous; 1e-10 is far below the
# smallest component of any invariant ray that converges within the default
# horizon (about 6e-8 for K = [1, 4, 6, 4] at the boundary tau = -0.205).
_EPS = 1e-10
_LOG_DIVERGED = math.log(1e6)  # homogeneous norm grown by 1e6: call it divergent
_MAX_OUTPUTS = 200_000  # safety net on the output loop; never reached in practice


def _check_k_tau(K: ArrayLike, tau: float) -> FloatArray:
    k = np.asarray(K, dtype=float).ravel()
    n = k.size
    if n == 0 or not np.all(np.isfinite(k)):
        raise ValueError("K must be a non-empty vector of finite numbers")
    if not (-1.0 / n < tau <= 0.0):
        raise ValueError(f"tau must be in (-1/{n}, 0], got {tau}")
    return k


def _default_points(n: int, n_random: int, seed: int) -> FloatArray:
    """The n coordinate directions, then n_random seeded standard-normal points.

    The closed loop is odd (f(-z) = -f(z)), so -e_i would only mirror the
    trajectory from e_i. e_1 comes first: it starts next to the slow invariant
    ray and is usually the slowest point, which makes early exit effective.
    """
    rng = np.random.default_rng(seed)
    return np.vstack([np.eye(n), rng.standard_normal((n_random, n))])


def _to_sphere(v: FloatArray, r: FloatArray) -> FloatArray:
    """Dilate each row of v onto ``rho(w) = 1`` (w_i = v_i / rho(v)^r_i)."""
    rho = np.sqrt(np.sum(np.abs(v) ** (2.0 / r), axis=1))
    if np.any(rho == 0):
        raise ValueError("initial points must be nonzero")
    out: FloatArray = v / rho[:, None] ** r
    return out


def _polar_field(k: FloatArray, tau: float) -> tuple[FloatArray, Callable[[float, FloatArray], list[float]]]:
    """(r, the right-hand side in theta of y = (w, s, t)) of :func:`_settle_time`'s polar coordinates."""
    n = k.size
    r = 1.0 + tau * np.arange(n, dtype=np.float64)  # dilation weights r_i
    p = (1.0 + n * tau) / r  # controller exponents p_i (r_i p_i = 1 + n tau)
    half = (p - 1.0) / 2.0
    two_r = 2.0 / r  # rho(w)^2 = sum |w_i|^(2/r_i)
    inv_r = 1.0 / r
    eps2 = _EPS * _EPS
    # Plain floats: called about a million times per trajectory on stiff loops, and for the
    # handful of states a chain has, Python arithmetic costs a third of what NumPy's
    # dispatch on tiny arrays does. The sums run in state order, so nothing depends on
    # the BLAS kernel a dot product would pick.
    ks, rs, halves, two_rs, inv_rs = (v.tolist() for v in (k, r, half, two_r, inv_r))
    ms, mlast = tuple(zip(rs, ks, halves, two_rs, inv_rs)), n - 1
    pow_, copysign, exp = math.pow, math.copysign, math.exp

    def rhs(_theta: float, y: FloatArray) -> list[float]:
        w = y.tolist()
        # sig(w)^p ~ w (w^2 + eps^2)^((p-1)/2): equal to it for |w| >> eps, smooth at 0.
        v = 0.0
        big_p = 0.0
        for wi, (_, ki, hi, tri, _) in zip(w, ms):
            v -= ki * wi * pow_(wi * wi + eps2, hi)
            big_p += pow_(abs(wi), tri)
        # g = <grad(rho^2)/2, f> / rho^2, the rate of ln(rho); f_i = w_(i+1), f_n = v.
        g = 0.0
        for i, (_, _, _, tri, iri) in enumerate(ms):
            wi = w[i]
            if wi != 0.0:
                fi = w[i + 1] if i < mlast else v
                g += copysign(pow_(abs(wi), tri - 1.0), wi) * fi * iri
        g /= big_p
        # The extra (P - 1) term makes the sphere P = 1 attracting; without it
        # rounding drift off the sphere grows whenever g < 0.
        pull = g + big_p - 1.0
        out = [(w[i + 1] if i < mlast else v) - ri * w[i] * pull for i, (ri, _, _, _, _) in enumerate(ms)]
        out.append(g)
        out.append(exp(-tau * w[n]))
        return out

    return r, rhs


def _settle_time(
    k: FloatArray,
    tau: float,
    w0: FloatArray,
    tol: float,
    horizon: float,
    dtheta: float,
    rtol: float,
    atol: float,
) -> float:
    """Time from w0 (on the unit sphere) until max|z_i| < tol; inf past horizon.

    Integrating z directly does not work for tau < 0: near the origin z_1 is
    orders of magnitude smaller than z_n (|z_i| ~ rho^r_i) and any fixed
    absolute tolerance destroys the small components. Homogeneity gives exact
    "polar" coordinates instead: z = Delta_rho w with rho(w) = 1, s = ln rho.
    With the time change d theta = rho^tau dt (f has degree tau),

        dw/dtheta = f(w) - (r * w) g(w),   ds/dtheta = g(w),   dt/dtheta = exp(-tau s),

    where g is the radial rate (plus a term that holds w on the sphere against
    rounding). w stays of order one all the way down, so
    rtol/atol mean the same thing at every scale and the stop test
    max_i exp(r_i s)|w_i| < tol is exact arithmetic on s. Returns nan when the
    solver reports failure.
    """
    n = k.size
    r, rhs = _polar_field(k, tau)
    log_tol = math.log(tol)

    def margin(y: FloatArray) -> float:
        # log(max_i |z_i| / tol); the 1e-300 keeps log() finite at w_i = 0.
        return float(np.max(r * y[n] + np.log(np.abs(y[:n]) + 1e-300))) - log_tol

    solver = ode(rhs).set_integrator("lsoda", rtol=rtol, atol=atol, nsteps=100_000)
    y = np.concatenate([w0, [0.0, 0.0]])
    solver.set_initial_value(y, 0.0)
    m_prev, t_prev = margin(y), 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # LSODA failures are reported via successful()
        for _ in range(_MAX_OUTPUTS):
            y = solver.integrate(solver.t + dtheta)
            if not solver.successful():
                return math.nan
            m, t = margin(y), float(y[n + 1])
            if m < 0:
                # Linear interpolation of t in the log margin between outputs.
                return t_prev + (t - t_prev) * m_prev / (m_prev - m)
            if t > horizon or y[n] > _LOG_DIVERGED:
                return math.inf
            m_prev, t_prev = m, t
    return math.inf


def _initial_points(points: ArrayLike | None, n: int, n_random: int, seed: int) -> FloatArray:
    """``points`` as an (m, n) array, or the default ones of :func:`finite_time_settling`."""
    if points is None:
        return _default_points(n, n_random, seed)
    raw: FloatArray = np.atleast_2d(np.asarray(points, dtype=float))
    if raw.shape[1] != n:
        raise ValueError(f"points must have {n} columns, got shape {raw.shape}")
    return raw


def finite_time_settling(
    K: ArrayLike,
    tau: float,
    *,
    tol: float = 1e-6,
    horizon: float | None = None,
    points: ArrayLike | None = None,
    n_random: int = 4,
    seed: int = 0,
) -> float:
    """Worst settling time of the nominal finite-time loop from the unit sphere.

    Simulates the closed-loop chain of integrators (docs/mathematics.md, the law) with ell = 1,

        z_i' = z_{i+1},  z_n' = v,  v = -sum_i k_i sig(z_i)^p_i,
        p_i = (1 + n tau) / (1 + (i-1) tau),

    from points on the unit homogeneous sphere ``sum |z_i|^(2/r_i) = 1``
    (weights ``r_i = 1 + (i-1) tau``) and returns the largest time at which a
    trajectory first reaches ``max |z_i| < tol``. The vector field is
    homogeneous of degree tau, so the sphere stands for every initial state
    (from ``Delta_lambda z0`` time scales by ``lambda^-tau``); with ell, real time
    is this divided by ell.

    Parameters
    ----------
    K : (n,) array_like
        Gains ``[k1, ..., kn]`` (k1 is the constant term of the polynomial).
    tau : float
        Homogeneous degree, in ``(-1/n, 0]``.
    tol : float, optional
        Convergence threshold on ``max |z_i|`` (default 1e-6).
    horizon : float, optional
        Give up after this much time; default ``1000 / sigma`` with sigma the
        slowest decay rate ``min(-Re p)`` of the K polynomial, i.e. about 50
        times the time the tau = 0 loop needs to reach ``tol``.
    points : (m, n) array_like, optional
        Initial states (any nonzero scale; each is dilated onto the unit
        sphere). Default: the n coordinate directions followed by
        ``n_random`` standard-normal points drawn with ``seed``.
    n_random, seed : int, optional
        Used only when ``points`` is None (defaults 4 and 0).

    Returns
    -------
    t_settle : float
        Worst time over the points, or ``inf`` if a trajectory does not reach
        ``tol`` within ``horizon``, diverges, or cannot be integrated, and
        also when K is not Hurwitz (the design theory of the paper needs it);
        :func:`finite_time_converges` says what it means for (K, tau).
    """
    k = _check_k_tau(K, tau)
    n = k.size
    if not tol > 0:
        raise ValueError(f"tol must be positive, got {tol}")
    if not is_hurwitz(k):
        return math.inf
    sigma = float(np.min(-np.roots(np.concatenate([[1.0], k[::-1]])).real))
    t_max = 1000.0 / sigma if horizon is None else float(horizon)
    return _worst_time(k, tau, _initial_points(points, n, n_random, seed), tol, t_max, sigma)


def _worst_time(k: FloatArray, tau: float, raw: FloatArray, tol: float, t_max: float, sigma: float) -> float:
    """The largest settling time from the points ``raw`` (dilated onto the sphere), inf past ``t_max``."""
    r = 1.0 + tau * np.arange(k.size, dtype=np.float64)
    worst = 0.0
    for w0 in _to_sphere(raw, r):
        # Output every 2/sigma of theta: short enough to stop near the horizon,
        # long enough that the Python loop costs nothing next to LSODA.
        t = _settle_time(k, tau, w0, tol, t_max, 2.0 / sigma, 1e-6, 1e-9)
        if math.isnan(t):  # rare LSODA failure: retry once, much tighter
            t = _settle_time(k, tau, w0, tol, t_max, 2.0 / sigma, 1e-8, 1e-11)
        if not t <= t_max:  # inf or still nan: no need to try the other points
            return math.inf
        worst = max(worst, t)
    return worst


def finite_time_converges(K: ArrayLike, tau: float, **options: Any) -> bool:
    """Whether the nominal loop for (K, tau) reaches ``tol`` within the horizon.

    True iff :func:`finite_time_settling` (same arguments; ``options`` are its
    keywords ``tol``, ``horizon``, ``points``, ``n_random``, ``seed``) is finite:
    every sampled trajectory from the unit homogeneous sphere reaches
    ``max |z_i| < tol`` before ``horizon``. For tau = 0 the loop is linear and
    convergence is exponential, not finite-time; it passes for any Hurwitz K
    without an extreme transient (the default horizon is about 50 times the
    linear settling time).

    A Hurwitz K is not enough for tau < 0 (docs/mathematics.md, stability), and for some K the
    answer depends on how long one is prepared to wait. For K = [1, 4, 6, 4]
    ((s+1)^4) the worst settling time from the unit sphere (tol = 1e-6) is

        tau     0     -0.10  -0.15  -0.18  -0.20  -0.205  -0.21  -0.22
        time    22.9  34.3   65.0   175    709    1236    2494   2.1e4

    The slow part is an invariant homogeneous ray next to e_1 along which
    ``z_1' = g z_1^(1 + tau)``, g being the negative root closest to 0 of
    ``c_(n+1) g^n + sum_i k_i sig(c_i g^(i-1))^p_i = 0`` with
    c_i = r_1 ... r_(i-1) (g = -0.0094 at tau = -0.2, -0.0028 at -0.21,
    -4e-4 at -0.22). That root shrinks roughly like (k1/k2)^(1/p_2) as tau
    approaches -1/n, so this loop still converges in finite time in theory,
    but in a time that grows without bound. With the default horizon (1000
    for this K) tau = -0.2 barely passes and the check fails for
    tau <= -0.2033 (bisected). Other K fail by divergence instead: with
    poles at -1, -2, -3, -4 trajectories from the sphere blow up from about
    tau = -0.18, and with four poles at -10 already at tau = -0.1 (the
    exponents p_i do not commute with scaling the poles, whereas ell is an
    exact time scaling; hence poles near -1 and speed from ell).
    """
    return math.isfinite(finite_time_settling(K, tau, **options))
