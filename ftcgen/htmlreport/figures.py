"""The page's figures as PNG bytes (matplotlib, Agg backend): pole maps, ZOH radius, closed loop."""

from __future__ import annotations

import io
import math
from typing import Any, Sequence

import numpy as np

from ftcgen.designs.check import DesignReport
from ftcgen.designs.linear import zoh_closed_loop_matrix
from ftcgen.sim.closedloop import Trace
from ftcgen.model import Model
from ftcgen.sim.plots import closed_loop_figure, pyplot

DPI = 100
RATE_POINTS = 60


def _png(fig: Any) -> bytes:
    plt = pyplot()
    buffer = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    plt.close(fig)
    return buffer.getvalue()


def pole_maps(report: DesignReport, rate_hz: int) -> bytes:
    """Continuous closed-loop poles in the s-plane beside the ZOH poles in the z-plane."""
    plt = pyplot()
    fig, (s_ax, z_ax) = plt.subplots(1, 2, figsize=(10, 4.2))
    poles = np.array([complex(re, im) for re, im in report.continuous_poles])
    s_ax.axvline(0.0, color="0.6", lw=0.8)
    s_ax.axhline(0.0, color="0.6", lw=0.8)
    reach = max(float(np.max(np.abs(poles))), 1e-9) * 1.15
    for zeta in (0.3, 0.5, 0.7, 0.9):  # lines of constant damping
        angle = math.acos(zeta)
        for sign in (1, -1):
            s_ax.plot([0, -reach * math.cos(angle)], [0, sign * reach * math.sin(angle)], ":", color="0.75", lw=0.8)
        s_ax.annotate(f"ζ={zeta}", (-reach * math.cos(angle), reach * math.sin(angle)), fontsize=7, color="0.5")
    s_ax.plot(poles.real, poles.imag, "x", color="C3", ms=9, mew=2)
    s_ax.set_xlim(-reach, 0.15 * reach)
    s_ax.set_ylim(-reach, reach)
    s_ax.set_xlabel("Re s (rad/s)")
    s_ax.set_ylabel("Im s (rad/s)")
    s_ax.set_title("closed-loop poles, s-plane (tau = 0, linearised)")
    s_ax.grid(True, alpha=0.3)
    z = np.array([complex(re, im) for re, im in report.discrete_poles])
    theta = np.linspace(0, 2 * np.pi, 361)
    z_ax.plot(np.cos(theta), np.sin(theta), color="0.5", lw=0.8)
    z_ax.plot(z.real, z.imag, "x", color="C0", ms=9, mew=2)
    z_ax.set_aspect("equal")
    z_ax.set_xlabel("Re z")
    z_ax.set_ylabel("Im z")
    z_ax.set_title(f"ZOH poles at {rate_hz} Hz, radius {report.zoh_spectral_radius:.4g}")
    z_ax.grid(True, alpha=0.3)
    return _png(fig)


def radius_against_rate(A: np.ndarray, B: np.ndarray, Kx: np.ndarray, report: DesignReport, rate_hz: int) -> bytes:
    """ZOH spectral radius of the tau = 0 loop over control rates around the model's."""
    plt = pyplot()
    low_rate = min(rate_hz / 10.0, max(report.min_stable_rate_hz, 1e-3) / 3.0)
    rates = np.logspace(math.log10(low_rate), math.log10(rate_hz * 10.0), RATE_POINTS)
    F = np.asarray(Kx, dtype=float)[None, :]
    radii = [float(np.max(np.abs(np.linalg.eigvals(zoh_closed_loop_matrix(A, B, F, float(f)))))) for f in rates]
    fig, ax = plt.subplots(figsize=(10, 3.6))
    ax.semilogx(rates, radii, color="C0", lw=1.5, label="ZOH spectral radius")
    ax.axhline(1.0, color="C3", lw=1.0, ls="--", label="stability limit 1")
    ax.axvline(rate_hz, color="k", lw=1.0, ls=":")
    ax.plot([rate_hz], [report.zoh_spectral_radius], "o", color="k", label=f"rate_hz = {rate_hz}")
    if math.isfinite(report.min_stable_rate_hz) and report.min_stable_rate_hz > 0:
        ax.axvline(report.min_stable_rate_hz, color="C3", lw=0.8, ls=":",
                   label=f"lowest stable rate {report.min_stable_rate_hz:.4g} Hz")
    ax.set_ylim(0.0, min(max(max(radii), 1.05) * 1.05, 3.0))
    ax.set_xlabel("control rate (Hz)")
    ax.set_ylabel("spectral radius")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return _png(fig)


def closed_loop(runs: Sequence[tuple[str, Trace]], model: Model) -> bytes:
    """y under its reference, the tracking error and u with its limits, for each run (``sim.plots``' figure)."""
    return _png(closed_loop_figure(runs, model))
