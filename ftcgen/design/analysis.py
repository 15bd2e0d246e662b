"""Linear and homogeneous design analysis behind ``ftcgen check`` (SPEC Sec. 3, 5, 8).

The functions here look at one design in isolation, with NumPy/SciPy only:

* the continuous closed loop ``A - B F`` of the tau = 0 counterpart,
* the same loop sampled with a zero-order hold at ``rate_hz`` and the lowest
  rate at which that sampled loop is still stable,
* whether the nominal finite-time loop (a chain of integrators closed by
  ``v = -sum k_i sig(z_i)^p_i``) really converges for the pair (K, tau),
* the K <-> poles conversion and a strict Routh-Hurwitz test.

Conventions follow SPEC Sec. 3: ``K = [k1, ..., kn]`` are the coefficients of
``s^n + k_n s^(n-1) + ... + k_2 s + k_1`` (k1 is the constant term).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import ode
from scipy.linalg import expm

from ftcgen.symbolic.poly import K_from_poles, is_hurwitz

__all__ = [
    "continuous_closed_loop",
    "zoh_discretize",
    "zoh_closed_loop_matrix",
    "zoh_spectral_radius",
    "min_stable_rate_hz",
    "finite_time_settling",
    "finite_time_converges",
    "K_from_poles",
    "is_hurwitz",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


# --------------------------------------------------------------------------
# Linear loop: continuous and zero-order hold
# --------------------------------------------------------------------------


def _state_input(A: ArrayLike, B: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Validate (A, B) and return them as (n, n) and (n, 1) float arrays."""
    a = np.atleast_2d(np.asarray(A, dtype=float))
    n = a.shape[0]
    if a.shape != (n, n):
        raise ValueError(f"A must be square, got shape {a.shape}")
    b = np.asarray(B, dtype=float)
    if b.size != n:  # single input: B may be (n,) or (n, 1)
        raise ValueError(f"B must have {n} entries, got shape {b.shape}")
    return a, b.reshape(n, 1)


def _loop_matrices(
    A: ArrayLike, B: ArrayLike, F: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Validate (A, B, F) and return them as (n, n), (n, 1), (1, n) float arrays."""
    a, b = _state_input(A, B)
    f = np.asarray(F, dtype=float)
    if f.size != a.shape[0]:  # F may be (n,) or (1, n)
        raise ValueError(f"F must have {a.shape[0]} entries, got shape {f.shape}")
    return a, b, f.reshape(1, -1)


def continuous_closed_loop(A: ArrayLike, B: ArrayLike, F: ArrayLike) -> ComplexArray:
    """Poles of the continuous state-feedback loop ``x' = (A - B F) x``.

    Parameters
    ----------
    A : (n, n) array_like
        State matrix.
    B : (n,) or (n, 1) array_like
        Input matrix (single input).
    F : (n,) or (1, n) array_like
        State-feedback gain, ``u = -F x``.

    Returns
    -------
    poles : (n,) ndarray of complex
        Eigenvalues of ``A - B F``, sorted by real part, then imaginary part
        (``numpy.sort_complex``), so the order is reproducible for JSON output.
    """
    a, b, f = _loop_matrices(A, B, F)
    return np.sort_complex(np.linalg.eigvals(a - b @ f).astype(np.complex128))


def zoh_discretize(
    A: ArrayLike, B: ArrayLike, dt: float
) -> tuple[FloatArray, FloatArray]:
    """Zero-order-hold discretisation ``x_{k+1} = Phi x_k + Gamma u_k``.

    ``Phi = expm(A dt)`` and ``Gamma = int_0^dt expm(A s) ds B`` both come from
    one matrix exponential of the augmented matrix ``[[A, B], [0, 0]] dt``,
    which stays correct when A is singular (no ``A^-1`` anywhere).

    Parameters
    ----------
    A : (n, n) array_like
        State matrix.
    B : (n,) or (n, 1) array_like
        Input matrix (single input).
    dt : float
        Hold interval in seconds, > 0.

    Returns
    -------
    Phi : (n, n) ndarray
        State transition over one interval.
    Gamma : (n, 1) ndarray
        Response to a unit input held over one interval.
    """
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt must be a positive finite number, got {dt}")
    a, b = _state_input(A, B)
    n = a.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = a * dt
    aug[:n, n:] = b * dt
    e = expm(aug)
    return e[:n, :n], e[:n, n:]


def zoh_closed_loop_matrix(
    A: ArrayLike, B: ArrayLike, F: ArrayLike, rate_hz: float
) -> FloatArray:
    """Sampled-data loop matrix ``Phi - Gamma F`` at ``rate_hz``.

    The controller measures ``x_k = x(t_k)`` and holds ``u_k = -F x_k`` over
    ``[t_k, t_k + 1/rate_hz)`` (SPEC Sec. 4), so ``x_{k+1} = (Phi - Gamma F) x_k``.

    Parameters
    ----------
    A, B, F : array_like
        As in :func:`continuous_closed_loop`.
    rate_hz : float
        Sampling (tick) rate in Hz, > 0.

    Returns
    -------
    M : (n, n) ndarray
        Closed-loop transition matrix over one tick.
    """
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise ValueError(f"rate_hz must be a positive finite number, got {rate_hz}")
    _, _, f = _loop_matrices(A, B, F)
    phi, gamma = zoh_discretize(A, B, 1.0 / rate_hz)
    return phi - gamma @ f


def zoh_spectral_radius(
    A: ArrayLike, B: ArrayLike, F: ArrayLike, rate_hz: float
) -> float:
    """Spectral radius of the ZOH loop; the sampled loop is stable iff it is < 1.

    Parameters
    ----------
    A, B, F : array_like
        As in :func:`continuous_closed_loop`.
    rate_hz : float
        Sampling rate in Hz.

    Returns
    -------
    radius : float
        ``max |eig(Phi - Gamma F)|``; ``inf`` when ``expm`` overflows, which
        happens only for intervals far too long for an unstable plant.
    """
    # min_stable_rate_hz probes rates down to 1e-3 Hz, where exp(A h) of an
    # unstable plant exceeds float64: that loop is unstable, not an error.
    with np.errstate(over="ignore", invalid="ignore"):
        m = zoh_closed_loop_matrix(A, B, F, rate_hz)
    if not np.all(np.isfinite(m)):
        return math.inf
    return float(np.max(np.abs(np.linalg.eigvals(m))))


def min_stable_rate_hz(
    A: ArrayLike,
    B: ArrayLike,
    F: ArrayLike,
    *,
    lo_hz: float = 1e-3,
    hi_hz: float = 1e7,
    rtol: float = 1e-9,
) -> float:
    """Lowest sampling rate at which the ZOH loop is stable.

    Bisection on ``log(rate)`` between ``lo_hz`` and ``hi_hz`` for the rate where
    the spectral radius of :func:`zoh_closed_loop_matrix` crosses 1.

    The search *assumes* that once the loop is stable at some rate it stays
    stable at every higher rate. That holds near the continuous limit (for
    ``h -> 0`` the loop matrix tends to ``I + h (A - B F)``), but sampled
    loops with lightly damped modes can have stability windows at low rates
    ("pathological sampling"); bisection then returns one of the edges
    between stable and unstable rates, not necessarily the lowest.

    Parameters
    ----------
    A, B, F : array_like
        As in :func:`continuous_closed_loop`.
    lo_hz, hi_hz : float, optional
        Search interval in Hz (default 1e-3 .. 1e7).
    rtol : float, optional
        Relative width of the final bracket (default 1e-9).

    Returns
    -------
    rate : float
        The lowest stable rate found (the stable end of the final bracket).
        ``inf`` if the continuous loop is not strictly stable or the ZOH loop
        is unstable even at ``hi_hz``; ``0.0`` if it is already stable at
        ``lo_hz`` (every rate in the searched range works).
    """
    if not 0 < lo_hz < hi_hz:
        raise ValueError(f"need 0 < lo_hz < hi_hz, got {lo_hz}, {hi_hz}")
    if np.max(continuous_closed_loop(A, B, F).real) >= 0:
        return math.inf

    def stable(rate: float) -> bool:
        return zoh_spectral_radius(A, B, F, rate) < 1.0

    if not stable(hi_hz):
        return math.inf
    if stable(lo_hz):
        return 0.0
    lo, hi = lo_hz, hi_hz  # invariant: unstable at lo, stable at hi
    while hi > lo * (1.0 + rtol):
        mid = math.sqrt(lo * hi)
        if stable(mid):
            hi = mid
        else:
            lo = mid
    return hi


# --------------------------------------------------------------------------
# Finite-time convergence of the nominal homogeneous loop
# --------------------------------------------------------------------------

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
    r = 1.0 + tau * np.arange(n, dtype=np.float64)  # dilation weights r_i
    p = (1.0 + n * tau) / r  # controller exponents p_i (r_i p_i = 1 + n tau)
    half = (p - 1.0) / 2.0
    two_r = 2.0 / r  # rho(w)^2 = sum |w_i|^(2/r_i)
    inv_r = 1.0 / r
    eps2 = _EPS * _EPS
    f = np.empty(n)
    dy = np.empty(n + 2)

    # Called a few thousand times per trajectory: plain ufuncs and dot products
    # only (np.sum's dispatch alone would cost a third of the time).
    def rhs(_theta: float, y: FloatArray) -> FloatArray:
        w = y[:n]
        f[:-1] = w[1:]
        # sig(w)^p ~ w (w^2 + eps^2)^((p-1)/2): equal to it for |w| >> eps, smooth at 0.
        f[-1] = -(k @ (w * (w * w + eps2) ** half))
        a = np.abs(w)
        big_p = (a**two_r).sum()
        # g = <grad(rho^2)/2, f> / rho^2, the rate of ln(rho).
        g = ((np.sign(w) * a ** (two_r - 1.0)) @ (f * inv_r)) / big_p
        # The extra (P - 1) term makes the sphere P = 1 attracting; without it
        # rounding drift off the sphere grows whenever g < 0.
        dy[:n] = f - r * w * (g + big_p - 1.0)
        dy[n] = g
        dy[n + 1] = math.exp(-tau * y[n])
        return dy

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

    Simulates the closed-loop chain of integrators of SPEC Sec. 3 with ell = 1,

        z_i' = z_{i+1},  z_n' = v,  v = -sum_i k_i sig(z_i)^p_i,
        p_i = (1 + n tau) / (1 + (i-1) tau),

    from points on the unit homogeneous sphere ``sum |z_i|^(2/r_i) = 1``
    (weights ``r_i = 1 + (i-1) tau``) and returns the largest time at which a
    trajectory first reaches ``max |z_i| < tol``. The vector field is
    homogeneous of degree tau, so the sphere stands for every initial state:
    a trajectory from ``Delta_lambda z0`` is the one from z0 with time scaled
    by ``lambda^-tau``. With the bandwidth factor ell real time is this
    divided by ell (ell only rescales time in the chain coordinates).

    See :func:`finite_time_converges` for what the number means for (K, tau).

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
        also when K is not Hurwitz (the design theory of the paper needs it).
    """
    k = _check_k_tau(K, tau)
    n = k.size
    if not tol > 0:
        raise ValueError(f"tol must be positive, got {tol}")
    if not is_hurwitz(k):
        return math.inf
    sigma = float(np.min(-np.roots(np.concatenate([[1.0], k[::-1]])).real))
    t_max = 1000.0 / sigma if horizon is None else float(horizon)
    r = 1.0 + tau * np.arange(n, dtype=np.float64)
    if points is None:
        raw = _default_points(n, n_random, seed)
    else:
        raw = np.atleast_2d(np.asarray(points, dtype=float))
        if raw.shape[1] != n:
            raise ValueError(f"points must have {n} columns, got shape {raw.shape}")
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


def finite_time_converges(
    K: ArrayLike,
    tau: float,
    *,
    tol: float = 1e-6,
    horizon: float | None = None,
    points: ArrayLike | None = None,
    n_random: int = 4,
    seed: int = 0,
) -> bool:
    """Whether the nominal loop for (K, tau) reaches ``tol`` within the horizon.

    True iff :func:`finite_time_settling` (same arguments) is finite: every
    sampled trajectory from the unit homogeneous sphere reaches
    ``max |z_i| < tol`` before ``horizon``. For tau = 0 the loop is linear and
    convergence is exponential, not finite-time; it passes for any Hurwitz K
    without an extreme transient (the default horizon is about 50 times the
    linear settling time).

    A Hurwitz K is not enough for tau < 0 (SPEC Sec. 5), and for some K the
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

    Parameters
    ----------
    K, tau, tol, horizon, points, n_random, seed
        As in :func:`finite_time_settling`.

    Returns
    -------
    ok : bool
    """
    t = finite_time_settling(
        K, tau, tol=tol, horizon=horizon, points=points, n_random=n_random, seed=seed
    )
    return math.isfinite(t)


# --------------------------------------------------------------------------
# K <-> poles
# --------------------------------------------------------------------------
