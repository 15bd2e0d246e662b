"""`ftcgen check`: validation plus a design analysis of the tau = 0 counterpart.

The loop is linearised at the reference's equilibrium (the origin for a moving
reference), closed with u = -F x (F of SPEC Sec. 3 with tau = 0), discretised with
zero-order hold at rate_hz; the finite-time check simulates the nominal chain
with the pair (K, tau), since a Hurwitz K alone does not guarantee it (SPEC Sec. 5).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ftcgen.design.finite_time import finite_time_converges
from ftcgen.design.linear import continuous_closed_loop, min_stable_rate_hz, zoh_spectral_radius
from ftcgen.model import Model
from ftcgen.symbolic.linearize import feedback_row, linearize
from ftcgen.symbolic.operating import operating_point
from ftcgen.symbolic.poly import is_hurwitz


@dataclass(frozen=True)
class DesignReport:
    ok: bool
    continuous_poles: list[list[float]]
    zoh_spectral_radius: float
    min_stable_rate_hz: float
    finite_time: bool
    messages: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "continuous_poles": self.continuous_poles,
            "zoh_spectral_radius": self.zoh_spectral_radius,
            "min_stable_rate_hz": self.min_stable_rate_hz,
            "finite_time": self.finite_time,
            "messages": self.messages,
        }

    def text(self) -> str:
        poles = ", ".join(f"{re:.4g}{im:+.4g}j" if im else f"{re:.4g}" for re, im in self.continuous_poles)
        lines = [
            f"continuous poles (tau = 0, linearised): {poles}",
            f"ZOH spectral radius: {self.zoh_spectral_radius:.4g}",
            f"lowest stable rate: {self.min_stable_rate_hz:.4g} Hz",
            f"finite-time convergence of (K, tau): {'yes' if self.finite_time else 'no'}",
            *self.messages,
            "design check passed" if self.ok else "design check FAILED",
        ]
        return "\n".join(lines)


def check_design(model: Model) -> DesignReport:
    c = model.controller
    A, B = linearize(model, operating_point(model))
    F = feedback_row(model, c.K, c.ell)[None, :]
    poles = continuous_closed_loop(A, B, F)
    radius = float(zoh_spectral_radius(A, B, F, c.rate_hz))
    min_rate = float(min_stable_rate_hz(A, B, F))
    finite = bool(finite_time_converges(c.K, c.tau))
    messages = []
    continuous_ok = bool(np.all(np.real(poles) < 0))
    if not continuous_ok:
        messages.append("the linearised continuous loop is unstable: change K (or use chain coordinates)")
    if radius >= 1.0:
        messages.append(
            f"unstable at {c.rate_hz} Hz (ZOH spectral radius {radius:.3g} >= 1): the fastest pole is "
            f"{np.min(np.real(poles)):.4g} rad/s; run at >= {min_rate:.4g} Hz, or lower ell / the gains"
        )
    if not finite and not is_hurwitz(c.K):
        messages.append(f"K = {list(c.K)} is not Hurwitz as the chain polynomial s^n + k_n s^(n-1) + ... + k1, "
                        "so the nominal chain cannot converge for any tau: choose K from poles")
    elif not finite:
        messages.append(f"(K, tau = {c.tau:g}) does not converge in finite time from the unit sphere: move tau towards 0")
    return DesignReport(
        ok=continuous_ok and radius < 1.0 and finite,
        continuous_poles=[[float(p.real), float(p.imag)] for p in poles],
        zoh_spectral_radius=radius,
        min_stable_rate_hz=min_rate,
        finite_time=finite,
        messages=messages,
    )
