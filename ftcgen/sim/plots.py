"""Plots of closed-loop runs and sweeps (matplotlib is an optional extra: ``pip install .[plot]``)."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ftcgen.errors import InputError
from ftcgen.sim.closedloop import Trace
from ftcgen.sim.sweep_run import SweepResult


def pyplot():  # type: ignore[no-untyped-def]
    """``matplotlib.pyplot`` on the file-only Agg backend; bad input (``--plot``) without matplotlib."""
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
    plt = pyplot()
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


def plot_heatmap(result: SweepResult, metric: str, out: Path) -> Path:
    """A 2-D grid as an image of one metric (log colour scale when it spans decades)."""
    if len(result.axes) != 2:
        raise InputError("--plot", f"a heatmap needs exactly two --grid keys, got {len(result.axes)}")
    plt = pyplot()
    from matplotlib.colors import LogNorm  # the optional extra, present once pyplot() returned

    ya, xa = result.axes
    image = np.full((len(ya.values), len(xa.values)), np.nan)
    for (i, j), row in zip(result.points, result.rows):
        value = row[metric]
        image[i, j] = float(value) if isinstance(value, (int, float)) else np.nan
    finite = image[np.isfinite(image)]
    norm = LogNorm() if finite.size and finite.min() > 0 and finite.max() > 10 * finite.min() else None
    fig, ax = plt.subplots(figsize=(1.2 + 0.9 * len(xa.values), 1.2 + 0.6 * len(ya.values)))
    shown = ax.imshow(image, origin="lower", aspect="auto", norm=norm, cmap="viridis")
    ax.set_xticks(range(len(xa.labels)), xa.labels, rotation=45 if len(xa.labels) > 6 else 0)
    ax.set_yticks(range(len(ya.labels)), ya.labels)
    ax.set_xlabel(xa.key)
    ax.set_ylabel(ya.key)
    ax.set_title(f"{result.model.name}: {metric}")
    fig.colorbar(shown, ax=ax, label=metric)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_histograms(values: Mapping[str, np.ndarray], out: Path, title: str = "") -> Path:
    """One histogram per metric with at least two distinct values (log bins and axis when positive over > 2 decades)."""
    plt = pyplot()
    shown_metrics = [(k, np.asarray(v, dtype=np.float64)) for k, v in values.items() if np.unique(v).size > 1]
    cols = 3
    rows = max(1, -(-len(shown_metrics) // cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    for ax, (name, v) in zip(axes.flat, shown_metrics):
        lo, hi = float(v.min()), float(v.max())
        logx = lo > 0 and hi > 100 * lo
        bins = np.geomspace(lo, hi, 41) if logx else 40
        ax.hist(v, bins=bins, color="tab:blue", alpha=0.85)
        if logx:
            ax.set_xscale("log")
        ax.set_yscale("log" if v.size >= 1000 else "linear")
        ax.set_xlabel(name)
        ax.set_ylabel("runs")
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(shown_metrics):]:
        ax.axis("off")
    if not shown_metrics:
        axes.flat[0].text(0.5, 0.5, "no metric varies", ha="center", va="center")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
