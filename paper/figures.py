"""The figures: one per paper figure (Figs. 3-12) and condition, set-point or trajectory.

Left column the whole run, right column a zoom (the set-point transient, or the
last period of the trajectory); rows: link angle with the reference, tracking error,
motor torque command. Curves are drawn largest excursion first with distinct line
styles and some transparency, so a small response is never hidden under a big one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ftcgen.sim.plots import pyplot

from paper.conditions import Condition
from paper.runs import Run

FIGURE = {("PD", True): 3, ("PD", False): 4, ("tau", True): 5, ("ell", True): 6, ("k1", True): 7,
          ("tau", False): 8, ("ell", False): 9, ("k1", False): 10, ("III", True): 11, ("III", False): 12}
WHAT = {"PD": "PD, kp sweep (kd = 0.01)", "tau": "FTC, homogeneous degree τ", "ell": "FTC, bandwidth factor ℓ",
        "k1": "FTC, gain k1", "III": "optimal (predictive) vs finite-time controllers"}
ZOOM_S = 0.25  # the set-point transient
PERIOD_S = 2 * np.pi / 5
STYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1)))


def figure_number(block: str, setpoint: bool) -> int:
    return FIGURE[(block, setpoint)]


def plot_block(block: str, runs: Sequence[tuple[str, Run]], condition: Condition, out_dir: Path) -> Path:
    """One figure file for ``runs`` (label, run) of one block, all set-point or all trajectory."""
    plt = pyplot()
    setpoint = runs[0][1].setpoint
    number = figure_number(block, setpoint)
    fig, axes = plt.subplots(3, 2, figsize=(11, 8.5), sharex="col")
    ok = [(label, r) for label, r in runs if not r.diverged]
    order = sorted(range(len(ok)), key=lambda i: -float(np.ptp(ok[i][1].r - ok[i][1].y)))
    end = float(ok[0][1].t[-1]) if ok else 1.0
    windows = ((0.0, end), (0.0, ZOOM_S) if setpoint else (end - PERIOD_S, end))
    for col, (t0, t1) in enumerate(windows):
        for rank, i in enumerate(order):
            label, r = ok[i]
            keep = (r.t >= t0) & (r.t <= t1)
            style = dict(ls=STYLES[i % len(STYLES)], lw=1.3, alpha=0.85, zorder=2 + rank, color=f"C{i}")
            axes[0, col].plot(r.t[keep], r.y[keep], label=label, **style)
            axes[1, col].plot(r.t[keep], 1e3 * (r.r - r.y)[keep], **style)
            axes[2, col].plot(r.t[keep], r.u[keep], **style)
        if ok:
            ref = ok[0][1]
            keep = (ref.t >= t0) & (ref.t <= t1)
            axes[0, col].plot(ref.t[keep], ref.r[keep], color="k", lw=0.9, ls=":", label="reference", zorder=1)
        axes[2, col].set_xlabel("t (s)")
        axes[0, col].set_title("whole run" if col == 0 else ("zoom: set-point transient" if setpoint
                                                             else "zoom: last period (ISE window)"), fontsize=10)
    for col in range(2):
        axes[0, col].set_ylabel(r"link angle $q_l$ (rad)")
        axes[1, col].set_ylabel(r"error $q_{l,\mathrm{ref}} - q_l$ (mrad)")
        axes[2, col].set_ylabel(r"torque command $F_m$ (N m)")
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
    gone = [label for label, r in runs if r.diverged]
    axes[0, 0].legend(loc="best", fontsize=8)
    kind = "set-point 0.5 rad" if setpoint else "trajectory 0.5 sin 5t rad"
    note = f"; diverged: {', '.join(gone)}" if gone else ""
    fig.suptitle(f"Answers Fig. {number}: {WHAT[block]}, {kind}\n{short(condition)}{note}", fontsize=11)
    fig.tight_layout()
    out = out_dir / f"fig{number:02d}_{condition.key}.png"
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def short(c: Condition) -> str:
    coords = "printed gains, physical coordinates" if c.setting == "literal" else "chain design (ℓ₀ = 150)"
    extra = (", friction + quantised encoders" if c.sensors else ", no friction, exact state")
    return (f"{coords}; {c.rate_hz:g} Hz; input gain {c.input_gain:g}; delay {c.delay_ticks} tick(s){extra}")


def plot_rates(rows: Sequence[tuple[str, Run]], out: Path, title: str) -> Path:
    """Small multiples: one panel per run (set-point), error in mrad, the last 0.5 s beside the whole run."""
    plt = pyplot()
    fig, axes = plt.subplots(len(rows), 2, figsize=(11, 1.9 * len(rows) + 1), squeeze=False)
    for i, (label, r) in enumerate(rows):
        for col, (t0, t1) in enumerate(((0.0, float(r.t[-1]) if len(r.t) else 1.0),
                                        (float(r.t[-1]) - 0.5 if len(r.t) else 0.0, float(r.t[-1]) if len(r.t) else 1.0))):
            ax = axes[i, col]
            if r.diverged:
                ax.text(0.5, 0.5, "diverged", ha="center", transform=ax.transAxes)
                continue
            keep = (r.t >= t0) & (r.t <= t1)
            ax.plot(r.t[keep], 1e3 * (r.r - r.y)[keep], lw=1.0, color=f"C{i % 10}")
            ax.set_ylabel(r"$q_{l,\mathrm{ref}} - q_l$ (mrad)")
            ax.grid(True, alpha=0.3)
            ax.set_title(f"{label}" + (" (last 0.5 s)" if col else ""), fontsize=9)
        axes[i, 0].set_xlabel("t (s)")
        axes[i, 1].set_xlabel("t (s)")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out
