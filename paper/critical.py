"""Three facts about the paper's printed gains that need no simulation, computed with NumPy/SciPy alone.

Nothing here calls ftcgen: a reviewer can check each number by hand, and the tests
(tests/test_paper.py) compare them with what ftcgen's own checks find.

1. **The critical rate has a closed form.** The printed k4 = 0.01 acts on the motor
   velocity, whose own dynamics are m_m w' = -b_m w + u. Under a zero-order hold at
   period h the sampled velocity loop is w+ = (e^(-a h)(1 + r) - r) w with a = b_m/m_m
   and r = k4/b_m; it becomes unstable when that pole reaches -1, i.e. at
   h* = ln((r + 1)/(r - 1)) / a. For the paper's motor (a = 455 1/s, r = 10) that is
   2265 Hz: the rest of the plant moves the full 4-state loop's limit by under 0.1 %.
2. **The PD rows are unstable in continuous time.** u = -kp (q_l - r) - kd dq_l with
   kd = 0.01 on the link velocity only leaves the motor undamped but for b_m; the
   continuous closed loop has a pole pair in the right half-plane for every kp of
   Table II at input gain 1, so no sampling rate, filter or discretisation can rescue it;
   below an input gain of about 0.55-0.65 it is stable, which favours a gain (or units)
   reading of the paper over a rate one.
3. **The printed K is not Hurwitz as a chain polynomial.** s^4 + k4 s^3 + k3 s^2 + k2 s + k1
   with K = [0.5, 0.01, 0.1, 0.01] has a negative entry (-0.9) in the first column of its
   Routh array, so the paper's theorem (which needs a Hurwitz K in chain coordinates)
   does not cover its own experiment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from paper.designs import K_PAPER


@dataclass(frozen=True)
class SeaParameters:
    """The SEA of the paper's Table I (kg m^2, N m/rad, N m s/rad)."""

    m_m: float = 2.2e-6
    m_l: float = 4.0e-6
    k: float = 0.14
    b_m: float = 1.0e-3
    b_l: float = 1.0e-3

    def matrices(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(A, B) of x = (q_l, dq_l, q_m, dq_m), u = F_m (the model of examples/sea_paper.yaml)."""
        p = self
        A = np.array([[0.0, 1.0, 0.0, 0.0],
                      [-p.k / p.m_l, -p.b_l / p.m_l, p.k / p.m_l, 0.0],
                      [0.0, 0.0, 0.0, 1.0],
                      [p.k / p.m_m, 0.0, -p.k / p.m_m, -p.b_m / p.m_m]])
        B = np.array([[0.0], [0.0], [0.0], [1.0 / p.m_m]])
        return A, B


def velocity_loop_pole(h: float, k4: float = K_PAPER[3], sea: SeaParameters = SeaParameters()) -> float:
    """The sampled motor-velocity loop's pole at period ``h`` s: e^(-a h)(1 + r) - r."""
    a, r = sea.b_m / sea.m_m, k4 / sea.b_m
    return math.exp(-a * h) * (1.0 + r) - r


def critical_rate_hz(k4: float = K_PAPER[3], sea: SeaParameters = SeaParameters()) -> float:
    """The rate at which the velocity loop's pole reaches -1: a / ln((r + 1)/(r - 1)); 0 for r <= 1 (never)."""
    a, r = sea.b_m / sea.m_m, k4 / sea.b_m
    if r <= 1.0:
        return 0.0  # the pole stays above -1 at every period: no rate is too low for this loop alone
    return a / math.log((r + 1.0) / (r - 1.0))


def pd_poles(kp: float, kd: float = 0.01, gain: float = 1.0,
             sea: SeaParameters = SeaParameters()) -> NDArray[np.complex128]:
    """Continuous closed-loop poles of u = gain (-kp q_l - kd dq_l) on the SEA, sorted by real part, largest first."""
    A, B = sea.matrices()
    F = np.array([[kp, kd, 0.0, 0.0]])
    poles = np.linalg.eigvals(A - gain * B @ F)
    return poles[np.argsort(-poles.real, kind="stable")]


def pd_max_stable_gain(kp: float, kd: float = 0.01, sea: SeaParameters = SeaParameters()) -> float:
    """The largest input gain below 1 at which the PD loop is stable in continuous time (bisection, 1e-6)."""
    stable = lambda g: pd_poles(kp, kd, g, sea)[0].real < 0.0  # noqa: E731
    lo, hi = 1e-3, 1.0
    if not stable(lo) or stable(hi):
        raise ValueError(f"kp = {kp}: the PD loop is not stable at gain {lo} and unstable at {hi}")
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def routh_first_column(coefficients: Sequence[float]) -> list[float]:
    """The first column of the Routh array of the polynomial with ``coefficients`` (highest power first).

    A polynomial is Hurwitz iff every entry is positive (no zero appears for the ones used here).
    """
    c = [float(x) for x in coefficients]
    rows = [c[0::2], c[1::2]]
    while len(rows) < len(c):
        upper, lower = rows[-2], rows[-1] + [0.0] * (len(rows[-2]) - len(rows[-1]))
        if lower[0] == 0.0:
            raise ValueError("a zero in the first column: the Routh array needs the epsilon rule")
        rows.append([(lower[0] * upper[j + 1] - upper[0] * lower[j + 1]) / lower[0]
                     for j in range(len(upper) - 1)] or [0.0])
    return [row[0] for row in rows]


def chain_polynomial(K: Sequence[float] = K_PAPER) -> list[float]:
    """s^n + k_n s^(n-1) + ... + k_1, highest power first (K = [k1, ..., kn])."""
    return [1.0, *reversed([float(k) for k in K])]


def summary() -> str:
    """The three facts as markdown lines, with the numbers this module computes."""
    rate = critical_rate_hz()
    sea = SeaParameters()
    a, r = sea.b_m / sea.m_m, K_PAPER[3] / sea.b_m
    pd_lines = []
    for kp in (0.3, 0.5, 0.7, 0.9):
        top = pd_poles(kp)[0]
        pd_lines.append(f"kp = {kp:g}: {top.real:+.0f} ± {abs(top.imag):.0f}j rad/s "
                        f"(stable in continuous time up to input gain {pd_max_stable_gain(kp):.3f})")
    column = routh_first_column(chain_polynomial())
    return "\n".join([
        f"- Critical rate, closed form: a = b_m/m_m = {a:.1f} 1/s, r = k4/b_m = {r:g}, "
        f"f* = a / ln((r + 1)/(r - 1)) = {rate:.0f} Hz.",
        "- PD rows, continuous time, input gain 1 (rightmost pole pair): " + "; ".join(pd_lines) + ".",
        "- Routh first column of s^4 + 0.01 s^3 + 0.1 s^2 + 0.01 s + 0.5: "
        + ", ".join(f"{x:g}" for x in column) + ".",
    ])


if __name__ == "__main__":
    print(summary())
