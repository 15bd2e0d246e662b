"""Plots of closed-loop runs (matplotlib is an optional extra: ``pip install .[plot]``)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from ftcgen.sim.closedloop import Trace
from ftcgen.errors import InputError


def _pyplot():  # type: ignore[no-untyped-def]
    try:
        import matplotlib

        matplotlib.use("Agg")  # files only, no screen needed
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError("--plot", "needs matplotlib: pip install 'ftcgen[plot]'") from None
    return plt


def plot_runs(runs: Sequence[tuple[str, Trace]], out: Path, title: str = "") -> Path:
    """Reference and output, tracking error and control of one or more runs (one legend entry each)."""
    if not out.parent.is_dir():
        raise InputError("--plot", f"directory {out.parent} does not exist")
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    first = runs[0][1]
    axes[0].plot(first.t, first.xstar[:, 0], "k--", lw=1.0, label="reference")
    for label, trace in runs:
        axes[0].plot(trace.t, trace.y, lw=1.0, label=label)
        axes[1].plot(trace.t, trace.xstar[:, 0] - trace.y, lw=1.0, label=label)
        axes[2].plot(trace.t, trace.u, lw=0.8, label=label)
    axes[0].set_ylabel("y (rad)")
    axes[1].set_ylabel("error y_r - y")
    axes[2].set_ylabel("u")
    axes[2].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
