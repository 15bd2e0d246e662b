"""ftcgen.designs.linear and .finite_time, and the K <-> poles tools of ftcgen.symbolic.poly, against
closed forms: ZOH, sampled-loop stability, homogeneous rays, Routh-Hurwitz."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from ftcgen.designs.finite_time import finite_time_converges, finite_time_settling
from ftcgen.designs.linear import (
    continuous_closed_loop,
    min_stable_rate_hz,
    zoh_closed_loop_matrix,
    zoh_discretize,
    zoh_spectral_radius,
)
from ftcgen.symbolic.poly import K_from_poles, is_hurwitz

DOUBLE_INTEGRATOR = (np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 1.0]))
K4 = [1.0, 4.0, 6.0, 4.0]  # (s + 1)^4


# -- continuous loop ---------------------------------------------------------


def test_double_integrator_poles() -> None:
    A, B = DOUBLE_INTEGRATOR
    # u = -(k1 x1 + k2 x2) gives s^2 + k2 s + k1.
    np.testing.assert_allclose(continuous_closed_loop(A, B, [2.0, 3.0]), [-2.0, -1.0])
    np.testing.assert_allclose(continuous_closed_loop(A, B, [[2.0, 2.0]]), [-1 - 1j, -1 + 1j])


def test_shapes_are_checked() -> None:
    A, B = DOUBLE_INTEGRATOR
    with pytest.raises(ValueError, match="F must have 2"):
        continuous_closed_loop(A, B, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="square"):
        continuous_closed_loop(np.ones((2, 3)), B, [1.0, 2.0])


def test_paper_gains_in_physical_coordinates() -> None:
    """docs/mathematics.md, stability: a pole near -4985 rad/s and a ZOH spectral radius of about 3 at 1 kHz."""
    m_m, m_l, k, b_m, b_l = 2.2e-6, 4e-6, 0.14, 1e-3, 1e-3
    A = np.array(
        [
            [0, 1, 0, 0],
            [-k / m_l, -b_l / m_l, k / m_l, 0],
            [0, 0, 0, 1],
            [k / m_m, 0, -k / m_m, -b_m / m_m],
        ]
    )
    B = np.array([0, 0, 0, 1 / m_m])
    F = [0.5, 0.01, 0.1, 0.01]
    poles = continuous_closed_loop(A, B, F)
    assert poles[0].real == pytest.approx(-4985, abs=1)
    assert np.all(poles.real < 0)
    assert zoh_spectral_radius(A, B, F, 1000.0) == pytest.approx(3.0, abs=0.05)
    rate = min_stable_rate_hz(A, B, F)
    assert 1000 < rate < 1e4
    assert zoh_spectral_radius(A, B, F, rate) < 1 < zoh_spectral_radius(A, B, F, rate * 0.999)


# -- zero-order hold ----------------------------------------------------------


@pytest.mark.parametrize("a", [-3.0, -0.5, 0.7, 2.0])
def test_zoh_scalar_closed_form(a: float) -> None:
    b, f, h = 1.5, 0.8, 0.05
    phi, gamma = zoh_discretize([[a]], [b], h)
    assert phi[0, 0] == pytest.approx(math.exp(a * h), rel=1e-13)
    assert gamma[0, 0] == pytest.approx((math.exp(a * h) - 1) * b / a, rel=1e-12)
    pole = math.exp(a * h) - (math.exp(a * h) - 1) * f * b / a
    assert zoh_closed_loop_matrix([[a]], [b], [f], 1 / h)[0, 0] == pytest.approx(pole, rel=1e-12)
    assert zoh_spectral_radius([[a]], [b], [f], 1 / h) == pytest.approx(abs(pole), rel=1e-12)


def test_zoh_singular_A() -> None:
    """The augmented-matrix exponential needs no A^-1: exact for the double integrator."""
    A, B = DOUBLE_INTEGRATOR
    h = 0.01
    phi, gamma = zoh_discretize(A, B, h)
    np.testing.assert_allclose(phi, np.array([[1.0, h], [0.0, 1.0]]), atol=1e-15)
    np.testing.assert_allclose(gamma, [[h * h / 2], [h]], rtol=1e-13)


def test_zoh_rejects_bad_rate() -> None:
    with pytest.raises(ValueError):
        zoh_closed_loop_matrix([[0.0]], [1.0], [1.0], 0.0)


# -- lowest stable rate --------------------------------------------------------


@pytest.mark.parametrize(("a", "b", "f"), [(1.0, 1.0, 3.0), (2.0, 0.5, 10.0), (0.0, 1.0, 50.0)])
def test_min_stable_rate_analytic_boundary(a: float, b: float, f: float) -> None:
    """x' = a x + b u, u = -f x: the ZOH pole crosses -1 at one h, solved in closed form."""
    # pole(h) = c - (c - 1) e^(a h) with c = f b / a; it decreases from 1 and
    # reaches -1 at e^(a h) = (c + 1) / (c - 1). For a = 0 it is 1 - f b h.
    if a == 0:
        h_max = 2 / (f * b)
    else:
        c = f * b / a
        h_max = math.log((c + 1) / (c - 1)) / a
    assert min_stable_rate_hz([[a]], [b], [f]) == pytest.approx(1 / h_max, rel=1e-8)


def test_min_stable_rate_special_cases() -> None:
    # Continuous loop unstable (a - b f > 0): no rate helps.
    assert min_stable_rate_hz([[1.0]], [1.0], [0.5]) == math.inf
    # Stable at every rate: pole = -0.5 + 1.5 e^(-h) stays in (-0.5, 1).
    assert min_stable_rate_hz([[-1.0]], [1.0], [0.5]) == 0.0
    # A loop so fast that even 1e7 Hz is too slow.
    assert min_stable_rate_hz([[0.0]], [1.0], [1e9]) == math.inf


def test_min_stable_rate_double_integrator() -> None:
    A, B = DOUBLE_INTEGRATOR
    F = K_from_poles([-100.0, -100.0])
    rate = min_stable_rate_hz(A, B, F)
    assert zoh_spectral_radius(A, B, F, rate) < 1.0
    assert zoh_spectral_radius(A, B, F, rate * (1 - 1e-6)) > 1.0


# -- finite-time convergence ----------------------------------------------------


def slow_ray(K: list[float], tau: float) -> tuple[float, np.ndarray]:
    """Slowest invariant ray z = (lam, g lam^r2, c3 g^2 lam^r3, ...) of the homogeneous loop.

    Along it z_1' = g z_1^(1+tau); g solves c_(n+1) g^n + sum k_i sig(c_i g^(i-1))^p_i = 0
    with c_i = r_1 ... r_(i-1). Independent of the simulator under test.
    """
    k = np.asarray(K)
    n = k.size
    r = 1 + tau * np.arange(n + 1)
    c = np.concatenate([[1.0], np.cumprod(r[:n])])
    p = (1 + n * tau) / r[:n]

    def h(g: float) -> float:
        w = c[:n] * g ** np.arange(n)
        return float(c[n] * g**n + k @ (np.sign(w) * np.abs(w) ** p))

    grid = -np.logspace(-6, 1, 4000)
    vals = np.array([h(g) for g in grid])
    i = int(np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0][0])
    g = brentq(h, grid[i], grid[i + 1], xtol=1e-15)
    return g, c[:n] * g ** np.arange(n)


def test_settling_along_the_slow_ray_matches_closed_form() -> None:
    tau, tol = -0.15, 1e-6
    g, w = slow_ray(K4, tau)
    r = 1 + tau * np.arange(4)
    lam0 = np.sum(np.abs(w) ** (2 / r)) ** -0.5  # z_1 where the ray meets the unit sphere
    lam_end = np.min((tol / np.abs(w)) ** (1 / r))  # z_1 once every |z_i| < tol
    # z_1^(-tau) falls linearly: d/dt z_1^(-tau) = -tau g.
    expected = (lam0**-tau - lam_end**-tau) / (tau * g)
    assert finite_time_settling(K4, tau, points=[w]) == pytest.approx(expected, rel=1e-4)


def test_linear_case_from_an_eigenvector() -> None:
    # tau = 0: (1, -1, 1, -1) is the eigenvector of (s+1)^4, so z(t) = e^-t z(0) with
    # |z(0)| = 1, i.e. max|z_i| = 0.5 e^-t.
    expected = math.log(0.5 / 1e-6)
    assert finite_time_settling(K4, 0.0, points=[[1, -1, 1, -1]]) == pytest.approx(expected, rel=1e-4)


def test_odd_symmetry() -> None:
    a = finite_time_settling(K4, -0.1, points=[[1, 0, 0, 0]])
    b = finite_time_settling(K4, -0.1, points=[[-3, 0, 0, 0]])  # any scale: dilated to the sphere
    assert a == pytest.approx(b, rel=1e-6)


def test_converges_near_zero_tau() -> None:
    assert finite_time_converges(K4, 0.0)
    assert finite_time_converges(K4, -0.1)
    assert finite_time_converges([1.0, 2.0], -0.4)  # second order: any tau in (-1/2, 0)


def test_boundary_for_s_plus_1_to_the_4() -> None:
    """docs/mathematics.md, stability: tau = -0.2 barely converges; just beyond it the check fails."""
    t = finite_time_settling(K4, -0.2)
    assert 500 < t < 1000  # default horizon 1000 / min|Re pole| = 1000
    assert not finite_time_converges(K4, -0.21)
    assert not finite_time_converges(K4, -0.23)  # clearly failing: settling time far beyond 1e4
    assert not finite_time_converges(K4, -0.2, horizon=100.0)


def test_divergent_design_fails() -> None:
    # Hurwitz K, but with poles at -10 the homogeneous loop diverges from the sphere.
    # (The exponents p_i do not commute with scaling the poles; ell does.)
    K = K_from_poles([-10.0] * 4)
    assert finite_time_converges(K, -0.05, points=[[1.0, 0.0, 0.0, 0.0]])
    assert not finite_time_converges(K, -0.1)


def test_finite_time_rejects_bad_input() -> None:
    assert not finite_time_converges([1.0, 1.0, 1.0, 1.0], -0.1)  # not Hurwitz
    with pytest.raises(ValueError, match="tau"):
        finite_time_converges(K4, -0.25)
    with pytest.raises(ValueError, match="tau"):
        finite_time_converges(K4, 0.1)
    with pytest.raises(ValueError, match="columns"):
        finite_time_settling(K4, -0.1, points=[[1.0, 0.0]])


# -- K <-> poles, Routh-Hurwitz ---------------------------------------------------


def test_K_from_poles() -> None:
    np.testing.assert_allclose(K_from_poles([-1] * 4), K4)
    np.testing.assert_allclose(K_from_poles([-1 + 1j, -1 - 1j]), [2.0, 2.0])  # s^2 + 2 s + 2
    np.testing.assert_allclose(K_from_poles([-2.0]), [2.0])
    with pytest.raises(ValueError, match="conjugate"):
        K_from_poles([-1 + 1j, -2.0])
    with pytest.raises(ValueError):
        K_from_poles([])


@pytest.mark.parametrize(
    ("K", "expected"),
    [
        (K4, True),
        ([1.0], True),
        ([2.0, 2.0], True),
        ([1.0, 4.0, 6.0, -1.0], False),  # a negative coefficient
        ([1.0, 1.0, 1.0, 1.0], False),  # roots are 5th roots of unity, two with Re > 0
        ([1.0, 1.0, 1.0], False),  # (s + 1)(s^2 + 1): marginal
        ([2.0, 1.0, 1.0], False),  # all positive, Routh sign change
        ([0.5, 0.01, 0.1, 0.01], False),  # the paper's gains, read as a polynomial
        ([0.0, 1.0], False),
        ([-1.0], False),
        ([float("nan"), 1.0], False),
    ],
)
def test_is_hurwitz_cases(K: list[float], expected: bool) -> None:
    assert is_hurwitz(K) is expected


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(0.01, 10.0), min_size=1, max_size=7))
def test_is_hurwitz_agrees_with_roots(K: list[float]) -> None:
    worst = float(np.max(np.roots([1.0, *K[::-1]]).real))
    if abs(worst) > 1e-6:  # Routh and root finding may disagree only at the margin
        assert is_hurwitz(K) is (worst < 0)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-5.0, -0.1), min_size=1, max_size=6))
def test_poles_round_trip(poles: list[float]) -> None:
    K = K_from_poles(poles)
    assert is_hurwitz(K)
    coeffs = np.array([1.0, *K[::-1]])  # descending
    for p in poles:  # each pole is a root, up to rounding in the coefficients
        powers = float(p) ** np.arange(coeffs.size - 1, -1, -1)
        assert abs(coeffs @ powers) <= 1e-12 * (np.abs(coeffs) @ np.abs(powers))
