"""The linear loop behind ``ftcgen check``: continuous and zero-order-hold closed loops (docs/mathematics.md, the law; docs/design-and-checks.md).

NumPy/SciPy only, one design in isolation:

* the continuous closed loop ``A - B F`` of the tau = 0 counterpart,
* the same loop sampled with a zero-order hold at ``rate_hz`` and the lowest
  rate at which that sampled loop is still stable.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

__all__ = [
    "continuous_closed_loop",
    "zoh_discretize",
    "zoh_closed_loop_matrix",
    "zoh_spectral_radius",
    "min_stable_rate_hz",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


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
    A, B : array_like
        State matrix (n, n) and single-input matrix, as in :func:`continuous_closed_loop`.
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
    ``[t_k, t_k + 1/rate_hz)`` (docs/mathematics.md, the time base), so ``x_{k+1} = (Phi - Gamma F) x_k``.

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
    return bisect_geometric(stable, lo_hz, hi_hz, rtol)


def bisect_geometric(good: Callable[[float], bool], lo: float, hi: float, rtol: float) -> float:
    """The end of [lo, hi] where ``good`` holds, once the bracket is narrower than ``rtol``.

    ``good(lo)`` and ``good(hi)`` must differ; the bracket is halved on a log scale,
    since rates and gains span decades.
    """
    good_at_lo = good(lo)
    while hi > lo * (1.0 + rtol):
        mid = math.sqrt(lo * hi)
        if good(mid) == good_at_lo:
            lo = mid
        else:
            hi = mid
    return lo if good_at_lo else hi
