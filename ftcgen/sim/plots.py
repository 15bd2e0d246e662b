"""Plots of closed-loop runs and sweeps (matplotlib is an optional extra: ``pip install .[plot]``).

Closed loop (:func:`closed_loop_figure`, also the HTML report's): the output under its
reference, which is drawn last, on top and dashed (a tracking output would hide it);
the error; u with its finite limits as horizontal lines; optionally (``simulate
--plot-states``) one panel per further state against its steady-state generator x*_i.
Labels carry ``units:`` (the name alone without one); legends name the law's own
parameters (:func:`law_label`).

Heatmap (:func:`heatmap_figure`): a figure whose size is capped whatever the grid
(about 5.5 x 3.9 to 11 x 8.8 inches), the value written in each cell when cells are big
enough to hold it, tick labels thinned to stay legible, and cells without a value (the
metric is undefined there, or the run did not finish) drawn grey and named in a legend.

Formats (:func:`check_plot_target`, :func:`save_figure`): any format this matplotlib
writes, picked by the file's suffix and checked before a run starts; the bytes depend
on the figure only (no creation date, no tool version, fixed SVG ids, gzip without a
time stamp), so the same run gives the same file.
"""

from __future__ import annotations

import gzip
import io
import math
import os
import shutil
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import numpy as np

from ftcgen.errors import InputError, clean
from ftcgen.model import Law, Model
from ftcgen.sim.closedloop import Trace
from ftcgen.sim.metric_table import metric_label, value_text
from ftcgen.sim.sweep_run import SweepResult

DPI = 110
REFERENCE_ZORDER = 3  # above the outputs (matplotlib draws lines at 2)
LIMIT_COLOR = "C3"
NO_VALUE_COLOR = "0.82"
HEAT_SIZE = ((5.5, 11.0), (3.9, 8.8))  # (min, max) width and height in inches
CELL_TEXT_MIN = (0.62, 0.26)  # inches a cell needs to hold its value at FONT_CELL
FONT_CELL = 7
MAX_TICKS = 16  # per axis; more are thinned to every k-th


def pyplot():  # type: ignore[no-untyped-def]
    """``matplotlib.pyplot`` on the file-only Agg backend; bad input (``--plot``) without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")  # files only, no screen needed
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError("--plot", "needs matplotlib: pip install 'ftcgen[plot]'") from None
    return plt


def law_label(model: Model) -> str:
    """The law and its own parameters: ``ftc tau=-0.1 ell=200``, ``pd kp=100 kd=20``, ``predictive horizon=0.1 s``."""
    b, c = model.baseline, model.controller
    if b.law is Law.PD:
        return f"pd kp={b.kp:g} kd={b.kd:g}"
    if b.law is Law.PREDICTIVE:
        return f"predictive horizon={b.horizon:g} {model.units.time}"
    return f"ftc tau={c.tau:g} ell={c.ell:g}"


# What each format would stamp with the date or the tool's version, switched off (None drops the key).
_NO_STAMP: dict[str, dict[str, None]] = {
    "png": {"Software": None},
    "pdf": {"Creator": None, "Producer": None, "CreationDate": None},
    "svg": {"Creator": None, "Date": None},
    "ps": {"Creator": None},
    "eps": {"Creator": None},
}


def plot_formats() -> dict[str, str]:
    """Suffix (no dot) -> description of every format this matplotlib can write."""
    pyplot()
    from matplotlib.figure import Figure

    return dict(Figure().canvas.get_supported_filetypes())


def check_plot_target(target: Path, flag: str = "--plot") -> str:
    """The format of ``target`` from its suffix, or bad input at ``flag`` (before any run); needs matplotlib."""
    formats = plot_formats()
    fmt = target.suffix[1:].lower()
    if fmt not in formats:
        what = f"the suffix .{clean(fmt, 20)}" if fmt else "no suffix"
        raise InputError(flag, f"{clean(target.name)} has {what}; the image format is one of {', '.join(sorted(formats))}")
    if fmt == "pgf":
        tex = str(pyplot().rcParams["pgf.texsystem"])
        if shutil.which(tex) is None:
            raise InputError(flag, f".pgf needs {tex} (LaTeX) on PATH: apt-get install texlive-xetex, or use .pdf or .svg")
    return fmt


@contextmanager
def _source_date() -> Iterator[None]:
    """PostScript takes its creation date from SOURCE_DATE_EPOCH only: a fixed one while saving."""
    old = os.environ.get("SOURCE_DATE_EPOCH")
    os.environ["SOURCE_DATE_EPOCH"] = "0"
    try:
        yield
    finally:
        if old is None:
            del os.environ["SOURCE_DATE_EPOCH"]
        else:
            os.environ["SOURCE_DATE_EPOCH"] = old


def save_figure(fig: Any, out: Path, dpi: int = DPI) -> Path:
    """Write ``fig`` to ``out`` in the format of its suffix, without time stamps; closes the figure."""
    try:
        if not out.parent.is_dir():
            raise InputError("--plot", f"directory {out.parent} does not exist")
        fmt = check_plot_target(out)
        stamp = _NO_STAMP.get("svg" if fmt == "svgz" else fmt)
        options: dict[str, Any] = {"dpi": dpi, "format": "svg" if fmt == "svgz" else fmt}
        if stamp is not None:
            options["metadata"] = stamp
        with _source_date(), pyplot().rc_context({"svg.hashsalt": "ftcgen"}):
            if fmt == "svgz":  # matplotlib's gzip carries the time: compress here with none
                buffer = io.BytesIO()
                fig.savefig(buffer, **options)
                out.write_bytes(gzip.compress(buffer.getvalue(), mtime=0))
            else:
                fig.savefig(out, **options)
    finally:
        pyplot().close(fig)
    return out


def _save(fig: Any, out: Path) -> Path:
    return save_figure(fig, out)


def closed_loop_figure(runs: Sequence[tuple[str, Trace]], model: Model | None = None, title: str = "",
                       states: bool = False) -> Any:
    """The figure of one or more runs (one legend entry each); ``model`` gives units and u_limits."""
    plt = pyplot()
    names = model.states if model is not None else tuple(f"x{i + 1}" for i in range(runs[0][1].x.shape[1]))
    extra = list(range(1, len(names))) if states else []
    fig, axes = plt.subplots(3 + len(extra), 1, figsize=(9, 7.5 + 1.6 * len(extra)), sharex=True, squeeze=False)
    axes = list(axes[:, 0])
    for index, (label, trace) in enumerate(runs):
        color = f"C{index}"
        axes[0].plot(trace.t, trace.y, color=color, lw=1.2, label=label)
        axes[1].plot(trace.t, trace.xstar[:, 0] - trace.y, color=color, lw=1.0, label=label)
        axes[2].plot(trace.t, trace.u, color=color, lw=0.9, label=label)
        for ax, i in zip(axes[3:], extra):
            ax.plot(trace.t, trace.x[:, i], color=color, lw=1.0, label=label)
    first = runs[0][1]
    axes[0].plot(first.t, first.xstar[:, 0], "k--", lw=1.1, label="reference y_r", zorder=REFERENCE_ZORDER)
    for ax, i in zip(axes[3:], extra):
        ax.plot(first.t, first.xstar[:, i], "k--", lw=1.0, label=f"x*_{i + 1}", zorder=REFERENCE_ZORDER)
    if model is not None and model.controller.u_limits is not None:
        _limit_lines(axes[2], model.controller.u_limits, [trace.u for _, trace in runs])
    units = model.units if model is not None else None
    label_of = units.label if units is not None else (lambda name: name)
    output = names[0]
    axes[0].set_ylabel(label_of(output))
    axes[1].set_ylabel(f"error y_r - {output}" + (f" ({units.unit(output)})" if units and units.unit(output) else ""))
    axes[2].set_ylabel(label_of(model.input) if model is not None else "u")
    for ax, i in zip(axes[3:], extra):
        ax.set_ylabel(label_of(names[i]))
    axes[-1].set_xlabel(f"t ({units.time if units is not None else 's'})")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    return fig


def _limit_lines(ax: Any, limits: tuple[float, float], signals: Sequence[np.ndarray]) -> None:
    """The finite u limits as dashed horizontal lines; one far off the signal's scale is named, not drawn."""
    values = np.concatenate([s[np.isfinite(s)] for s in signals] + [np.zeros(1)])
    lo, hi = float(np.min(values)), float(np.max(values))
    span = max(hi - lo, 1e-12)
    finite = [b for b in limits if math.isfinite(b)]
    drawn = [b for b in finite if lo - 2 * span <= b <= hi + 2 * span]
    for bound in drawn:
        ax.axhline(bound, color=LIMIT_COLOR, lw=1.0, ls="--")
    hidden = [f"{b:g}" for b in finite if b not in drawn]
    if drawn or hidden:
        text = "u_limits" + (f" ({', '.join(hidden)} off the scale)" if hidden else "")
        ax.plot([], [], color=LIMIT_COLOR, lw=1.0, ls="--", label=text)


def plot_runs(runs: Sequence[tuple[str, Trace]], out: Path, title: str = "", model: Model | None = None,
              states: bool = False) -> Path:
    """:func:`closed_loop_figure` written to ``out`` (the format from its suffix)."""
    return _save(closed_loop_figure(runs, model, title, states), out)


def _grid_image(result: SweepResult, metric: str) -> np.ndarray:
    ya, xa = result.axes
    image = np.full((len(ya.values), len(xa.values)), np.nan)
    for (i, j), row in zip(result.points, result.rows):
        value = row[metric]
        image[i, j] = float(value) if isinstance(value, (int, float)) and math.isfinite(value) else np.nan
    return image


def heat_size(nx: int, ny: int) -> tuple[float, float]:
    """Figure inches for an nx x ny grid: grows with the grid, within HEAT_SIZE."""
    (w_lo, w_hi), (h_lo, h_hi) = HEAT_SIZE
    return min(max(2.6 + 0.75 * nx, w_lo), w_hi), min(max(1.8 + 0.45 * ny, h_lo), h_hi)


def cells_hold_text(nx: int, ny: int, size: tuple[float, float]) -> bool:
    """Whether a cell is big enough for its value (the axes take about 70 % x 75 % of the figure)."""
    return size[0] * 0.7 / nx >= CELL_TEXT_MIN[0] and size[1] * 0.75 / ny >= CELL_TEXT_MIN[1]


def _ticks(labels: Sequence[str]) -> tuple[list[int], list[str]]:
    step = max(1, math.ceil(len(labels) / MAX_TICKS))
    where = list(range(0, len(labels), step))
    return where, [labels[k] for k in where]


def _axis_label(key: str, model: Model) -> str:
    name = key.rpartition(".")[2]
    unit = model.units.unit(name) if key.startswith("simulation.parameters.") else ""
    return f"{key} ({unit})" if unit else key


def heatmap_figure(result: SweepResult, metric: str) -> Any:
    """A 2-D grid as an image of one metric (log colour scale when it spans decades)."""
    if len(result.axes) != 2:
        raise InputError("--plot", f"a heatmap needs exactly two --grid keys, got {len(result.axes)}")
    plt = pyplot()
    from matplotlib.colors import LogNorm  # the optional extra, present once pyplot() returned
    from matplotlib.patches import Patch

    ya, xa = result.axes
    image = _grid_image(result, metric)
    finite = image[np.isfinite(image)]
    norm = LogNorm() if finite.size and finite.min() > 0 and finite.max() > 10 * finite.min() else None
    size = heat_size(len(xa.values), len(ya.values))
    fig, ax = plt.subplots(figsize=size)
    cmap = plt.get_cmap("viridis").with_extremes(bad=NO_VALUE_COLOR)
    shown = ax.imshow(np.ma.masked_invalid(image), origin="lower", aspect="auto", norm=norm, cmap=cmap)
    if cells_hold_text(len(xa.values), len(ya.values), size):
        _annotate(ax, image, shown)
    xt, xl = _ticks(xa.labels)
    yt, yl = _ticks(ya.labels)
    ax.set_xticks(xt, xl, rotation=45 if len(xl) > 6 else 0, fontsize=8)
    ax.set_yticks(yt, yl, fontsize=8)
    ax.set_xlabel(_axis_label(xa.key, result.model))
    ax.set_ylabel(_axis_label(ya.key, result.model))
    ax.set_title(f"{result.model.name}: {metric}" + (" (partial)" if result.partial else ""))
    fig.colorbar(shown, ax=ax, label=metric_label(metric, result.model))
    missing = int(np.isnan(image).sum())
    if missing:  # a grey cell is explained, never silent
        why = "undefined or not run" if result.partial else "undefined"
        fig.legend(handles=[Patch(facecolor=NO_VALUE_COLOR, edgecolor="0.5", label=f"no value ({why}): {missing}")],
                   loc="lower left", fontsize=8, frameon=False)
    fig.tight_layout(rect=(0.0, 0.06 if missing else 0.0, 1.0, 1.0))
    return fig


def _annotate(ax: Any, image: np.ndarray, shown: Any) -> None:
    """Each cell's value (n/a where there is none), dark on light cells and light on dark ones."""
    for (i, j), value in np.ndenumerate(image):
        if np.isfinite(value):
            shade = float(np.mean(shown.cmap(shown.norm(value))[:3]))
            ax.text(j, i, f"{value:.3g}", ha="center", va="center", fontsize=FONT_CELL,
                    color="black" if shade > 0.5 else "white")
        else:
            ax.text(j, i, value_text(None), ha="center", va="center", fontsize=FONT_CELL, color="0.35")


def plot_heatmap(result: SweepResult, metric: str, out: Path) -> Path:
    """:func:`heatmap_figure` written to ``out``."""
    return _save(heatmap_figure(result, metric), out)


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
    return save_figure(fig, out, dpi=100)
