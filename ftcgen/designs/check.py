"""`ftcgen check`: validation plus a design analysis of the tau = 0 counterpart.

The loop is linearised at the reference's equilibrium (the origin for a moving
reference), closed with u = -Kx x (Kx of the tau = 0 law, docs/design-and-checks.md, pole placement),
discretised with zero-order hold at rate_hz; the finite-time check simulates the
nominal chain with the pair (K, tau), since a Hurwitz K alone does not guarantee
it (docs/mathematics.md, stability). Poles are closed-loop poles in rad/s, as ``control.poles`` of
``feedback(ss(A, B, I, 0), Kx)`` gives them.

Stability at the rate is judged on the loop as it runs (``ftcgen.designs.loop``: the
file's estimators, measurement delay and input gain); the ideal ZOH loop's radius is
reported beside it. ``ftcgen.loopcheck`` adds the closed-loop run that "passed" also
needs (docs/checks.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ftcgen.designs.finite_time import finite_time_converges
from ftcgen.designs.linear import continuous_closed_loop, min_stable_rate_hz, zoh_closed_loop_matrix, zoh_discretize
from ftcgen.designs.loop import min_stable_rate, run_loop
from ftcgen.model import Model
from ftcgen.symbolic.linearize import law_row, linearize
from ftcgen.symbolic.operating import operating_point
from ftcgen.symbolic.poly import is_hurwitz


@dataclass(frozen=True)
class PoleInfo:
    """One continuous closed-loop pole and what a control engineer reads off it."""

    re: float
    im: float
    natural_frequency: float  # |p|, rad/s
    damping: float  # -Re(p) / |p|
    time_constant: float | None  # 1 / |Re(p)| in s; None on the imaginary axis

    def as_dict(self) -> dict[str, Any]:
        return {"re": self.re, "im": self.im, "natural_frequency": self.natural_frequency, "damping": self.damping,
                "time_constant": self.time_constant}


@dataclass(frozen=True)
class DesignReport:
    """The verdict of ``ftcgen check`` and the numbers behind it (docs/design-and-checks.md).

    ``A``, ``B`` are the linearisation, ``Kx`` the state-feedback gain of the tau = 0
    law in physical states (u = u* - Kx (x - x*)), ``Ad``, ``Bd`` the ZOH
    discretisation at ``rate_hz``.
    """

    ok: bool
    continuous_poles: list[list[float]]
    zoh_spectral_radius: float
    min_stable_rate_hz: float
    finite_time: bool
    poles: list[PoleInfo]
    discrete_poles: list[list[float]]  # eigenvalues of the ZOH loop at rate_hz, largest magnitude first
    rate_ratio: float | None  # rate_hz / (fastest |p| / 2 pi); None if every pole is at 0
    A: list[list[float]]
    B: list[list[float]]
    Kx: list[float]
    Ad: list[list[float]]
    Bd: list[list[float]]
    messages: list[str] = field(default_factory=list)
    # the sampled loop as the bench and the firmware run it (ftcgen.designs.loop): estimators, delay, input gain
    run_loop: str = ""
    run_spectral_radius: float = math.nan
    run_min_stable_rate_hz: float = math.nan
    # ``ok`` is ``linear_ok`` until ftcgen.loopcheck adds the short nonlinear run and ANDs its verdict in
    linear_ok: bool = True
    run: dict[str, Any] | None = None  # that run: duration, verdict, reason; None while not run

    def as_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "continuous_poles": self.continuous_poles,
            "zoh_spectral_radius": self.zoh_spectral_radius,
            "min_stable_rate_hz": self.min_stable_rate_hz,
            "finite_time": self.finite_time,
            "messages": self.messages,
            "poles": [p.as_dict() for p in self.poles],
            "discrete_poles": self.discrete_poles,
            "rate_ratio": self.rate_ratio,
            "A": self.A, "B": self.B, "Kx": self.Kx, "Ad": self.Ad, "Bd": self.Bd,
            "linear_ok": self.linear_ok,
            "run_loop": self.run_loop,
            "run_spectral_radius": self.run_spectral_radius,
            "run_min_stable_rate_hz": self.run_min_stable_rate_hz,
            "run": self.run,
        }

    def text(self) -> str:
        lines = ["closed-loop poles (tau = 0, linearised):",
                 f"  {'pole (rad/s)':>24}  {'wn (rad/s)':>11}  {'zeta':>6}  {'tau (s)':>9}"]
        for p in self.poles:
            pole = f"{p.re:.5g}{p.im:+.5g}j" if p.im else f"{p.re:.5g}"
            tc = "-" if p.time_constant is None else f"{p.time_constant:.3g}"
            lines.append(f"  {pole:>24}  {p.natural_frequency:11.4g}  {p.damping:6.3f}  {tc:>9}")
        discrete = ", ".join(f"{re:.4f}{im:+.4f}j" if im else f"{re:.4f}" for re, im in self.discrete_poles)
        lines += [
            f"discrete poles (ZOH): {discrete}",
            f"rate / fastest pole frequency: {'-' if self.rate_ratio is None else f'{self.rate_ratio:.3g}'}",
            f"ZOH spectral radius (ideal loop: exact states, no delay): {self.zoh_spectral_radius:.4g}",
            f"lowest stable rate (ideal loop): {self.min_stable_rate_hz:.4g} Hz",
            f"{self.run_loop}",
            f"  spectral radius: {self.run_spectral_radius:.4g}, lowest stable rate: {self.run_min_stable_rate_hz:.4g} Hz",
            f"finite-time convergence of (K, tau): {'yes' if self.finite_time else 'no'}",
            self._run_line(),
            *self.messages,
            "design check passed" if self.ok else "design check FAILED",
        ]
        return "\n".join(lines)

    def _run_line(self) -> str:
        if self.run is None:
            return "closed-loop run: none (passed covers the linear checks alone)"
        return f"closed-loop run of the file ({self.run['duration']:g} s): {self.run['verdict']} ({self.run['reason']})"


def loop_matrices(model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, Kx) of the tau = 0 loop at check's operating point."""
    c = model.controller
    A, B = linearize(model, operating_point(model))
    return A, B, law_row(model, c.K, c.ell)


def check_design(model: Model) -> DesignReport:
    c = model.controller
    A, B, Kx = loop_matrices(model)
    F = Kx[None, :]
    poles = continuous_closed_loop(A, B, F)
    h = 1.0 / c.rate_hz
    Ad, Bd = zoh_discretize(A, B, h)
    discrete = np.linalg.eigvals(zoh_closed_loop_matrix(A, B, F, c.rate_hz))
    radius = float(np.max(np.abs(discrete)))
    min_rate = float(min_stable_rate_hz(A, B, F))
    running = run_loop(model)  # what "stable" must be judged on: the loop the bench and the firmware run
    run_radius = running.radius(c.rate_hz)
    run_min_rate = float(min_stable_rate(running)) if continuous_ok_of(poles) else math.inf
    finite = bool(finite_time_converges(c.K, c.tau))
    infos = [_pole_info(p) for p in poles]
    fastest = max(p.natural_frequency for p in infos)
    messages = []
    continuous_ok = continuous_ok_of(poles)
    if not continuous_ok:
        messages.append("the linearised continuous loop is unstable: change K (or use chain coordinates)")
    if run_radius >= 1.0:
        what = "ZOH spectral radius" if running.ideal else "spectral radius of the loop as run"
        messages.append(
            f"unstable at {c.rate_hz} Hz ({what} {run_radius:.3g} >= 1): the fastest pole is "
            f"{np.min(np.real(poles)):.4g} rad/s; run at >= {run_min_rate:.4g} Hz, or lower ell / the gains"
        )
    if not finite and not is_hurwitz(c.K):
        messages.append(f"K = {list(c.K)} is not Hurwitz as the chain polynomial s^n + k_n s^(n-1) + ... + k1, "
                        "so the nominal chain cannot converge for any tau: choose K from poles")
    elif not finite:
        messages.append(f"(K, tau = {c.tau:g}) does not converge in finite time from the unit sphere: move tau towards 0")
    linear_ok = continuous_ok and run_radius < 1.0 and finite
    return DesignReport(
        ok=linear_ok,
        continuous_poles=[[float(p.real), float(p.imag)] for p in poles],
        zoh_spectral_radius=radius,
        min_stable_rate_hz=min_rate,
        finite_time=finite,
        poles=infos,
        discrete_poles=[[float(z.real), float(z.imag)] for z in sorted(discrete, key=lambda z: (-abs(z), z.imag))],
        rate_ratio=float(c.rate_hz / (fastest / (2 * math.pi))) if fastest > 0 else None,
        A=A.tolist(), B=B.tolist(), Kx=Kx.tolist(), Ad=Ad.tolist(), Bd=Bd.tolist(),
        messages=messages,
        run_loop=running.describe(), run_spectral_radius=run_radius, run_min_stable_rate_hz=run_min_rate,
        linear_ok=linear_ok,
    )


def continuous_ok_of(poles: np.ndarray) -> bool:
    """Every continuous closed-loop pole strictly in the left half-plane."""
    return bool(np.all(np.real(poles) < 0))


def _pole_info(p: complex) -> PoleInfo:
    wn = float(abs(p))
    return PoleInfo(re=float(p.real), im=float(p.imag), natural_frequency=wn,
                    damping=float(-p.real / wn) if wn > 0 else 1.0,
                    time_constant=float(1.0 / abs(p.real)) if p.real != 0 else None)
