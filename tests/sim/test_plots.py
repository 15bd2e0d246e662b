"""Plots (sim/plots.py), inspected through matplotlib's artists and the PNGs written."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

import ftcgen
from ftcgen.cli import main
from ftcgen.sim.plots import (DPI, HEAT_SIZE, MAX_TICKS, closed_loop_figure, heat_size, heatmap_figure, law_label,
                              plot_heatmap, pyplot)
from ftcgen.sim.simulate import simulate_model
from ftcgen.sim.sweep_grid import Axis
from ftcgen.sim.sweep_run import SweepResult

ROOT = Path(__file__).resolve().parents[2]
DI = ROOT / "examples" / "double_integrator.yaml"
PD = ["controller.law=pd", "controller.kp=4", "controller.kd=3", "controller.u_limits=[-2, 2]",
      "simulation.duration=3"]


@pytest.fixture(scope="module")
def pd_run():  # type: ignore[no-untyped-def]
    model = ftcgen.load(DI, set=PD)
    return model, simulate_model(model)


def test_reference_is_dashed_and_on_top_u_limits_are_lines(pd_run) -> None:  # type: ignore[no-untyped-def]
    model, trace = pd_run
    fig = closed_loop_figure([(law_label(model), trace)], model)
    y_ax, e_ax, u_ax = fig.axes[:3]
    output, reference = y_ax.lines[0], y_ax.lines[-1]
    assert reference.get_label() == "reference y_r" and reference.get_linestyle() == "--"
    assert reference.get_zorder() > output.get_zorder()
    np.testing.assert_array_equal(reference.get_ydata(), trace.xstar[:, 0])
    limits = [ln for ln in u_ax.lines if ln.get_linestyle() == "--" and len(ln.get_ydata()) == 2]
    assert sorted(float(ln.get_ydata()[0]) for ln in limits) == [-2.0, 2.0]
    assert all(ln.get_ydata()[0] == ln.get_ydata()[1] for ln in limits)  # horizontal
    assert float(np.max(np.abs(trace.u))) == pytest.approx(2.0)  # the run saturates: the lines matter
    legend = [t.get_text() for t in u_ax.get_legend().get_texts()]
    assert legend == ["pd kp=4 kd=3", "u_limits"]
    assert (y_ax.get_ylabel(), u_ax.get_ylabel(), fig.axes[-1].get_xlabel()) == ("x1 (m)", "u (N)", "t (s)")
    assert e_ax.get_ylabel() == "error y_r - x1 (m)"
    pyplot().close(fig)


def test_state_panel_and_labels_without_units(pd_run) -> None:  # type: ignore[no-untyped-def]
    _, trace = pd_run
    bare = ftcgen.load(DI, set=[*PD, "units=null"])
    fig = closed_loop_figure([("run", trace)], bare, states=True)
    assert len(fig.axes) == 3 + (bare.n - 1)
    assert [ax.get_ylabel() for ax in fig.axes] == ["x1", "error y_r - x1", "u", "x2"]
    generator = fig.axes[3].lines[-1]
    assert generator.get_label() == "x*_2" and generator.get_linestyle() == "--"
    np.testing.assert_array_equal(fig.axes[3].lines[0].get_ydata(), trace.x[:, 1])
    pyplot().close(fig)


def test_legends_name_each_law_s_own_parameters() -> None:
    assert law_label(ftcgen.load(DI)) == "ftc tau=-0.2 ell=5"
    assert law_label(ftcgen.load(DI, set=PD)) == "pd kp=4 kd=3"
    predictive = ftcgen.load(DI, set=["controller.law=predictive", "controller.horizon=0.25"])
    assert law_label(predictive) == "predictive horizon=0.25 s"


def test_simulate_plot_states_writes_the_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "run.png"
    settled = [*PD, "simulation.duration=4"]  # at 3 s this PD is still 2.5 % short: verdict offset, exit 1
    assert main(["simulate", str(DI), "--plot", str(png), "--plot-states", *sum((["--set", s] for s in settled), [])]) == 0
    image = matplotlib.image.imread(png)
    assert image.shape[0] > image.shape[1] > 0  # a tall figure: four panels
    capsys.readouterr()
    assert main(["simulate", str(DI), "--plot-states"]) == 2
    assert capsys.readouterr().err.splitlines() == [f"{DI}: --plot-states: draws panels of --plot: give --plot OUT.png too"]


def grid_result(nx: int, ny: int, holes: set[tuple[int, int]]) -> SweepResult:
    model = ftcgen.load(ROOT / "sea.yaml")
    ya = Axis("controller.tau", tuple(f"{-0.005 * i:g}" for i in range(ny)), "gains", (4,),
              tuple((-0.005 * i,) for i in range(ny)))
    xa = Axis("simulation.parameters.k", tuple(f"{0.1 + 0.01 * j:g}" for j in range(nx)), "plant", (2,),
              tuple((0.1 + 0.01 * j,) for j in range(nx)))
    points = tuple((i, j) for i in range(ny) for j in range(nx))
    rows = tuple({"ise": None if (i, j) in holes else 1e-6 * (1 + i) * (1 + j) ** 2} for i, j in points)
    return SweepResult(model, (ya, xa), points, rows, 0.0, 1)


def test_small_heatmap_writes_each_value_and_explains_the_empty_cell(tmp_path: Path) -> None:
    result = grid_result(4, 2, {(1, 2)})
    fig = heatmap_figure(result, "ise")
    ax = fig.axes[0]
    texts = {(round(t.get_position()[1]), round(t.get_position()[0])): t.get_text() for t in ax.texts}
    assert len(texts) == 8
    for (i, j), row in zip(result.points, result.rows):
        assert texts[(i, j)] == ("n/a" if row["ise"] is None else f"{row['ise']:.3g}")
    legend = [t.get_text() for lg in fig.legends for t in lg.get_texts()]
    assert legend == ["no value (undefined): 1"]
    assert fig.axes[1].get_ylabel() == "ise (rad^2 s)"  # the colour bar, with units
    assert ax.get_xlabel() == "simulation.parameters.k (N m/rad)"
    pyplot().close(fig)
    png = matplotlib.image.imread(plot_heatmap(result, "ise", tmp_path / "h.png"))
    (w_lo, w_hi), (h_lo, h_hi) = HEAT_SIZE
    width, height = heat_size(4, 2)
    assert png.shape[:2] == (round(height * DPI), round(width * DPI))
    assert w_lo <= width <= w_hi and h_lo <= height <= h_hi  # not 330 x 396 px


def test_large_heatmap_keeps_a_readable_size_and_drops_cell_text(tmp_path: Path) -> None:
    result = grid_result(31, 46, {(3, 4)})
    fig = heatmap_figure(result, "ise")
    ax = fig.axes[0]
    assert all(t.get_text() == "" for t in ax.texts) or not ax.texts  # cells too small to hold a value
    assert len(ax.get_xticks()) <= MAX_TICKS and len(ax.get_yticks()) <= MAX_TICKS
    assert [t.get_text() for lg in fig.legends for t in lg.get_texts()] == ["no value (undefined): 1"]
    pyplot().close(fig)
    png = matplotlib.image.imread(plot_heatmap(result, "ise", tmp_path / "big.png"))
    (_, w_hi), (_, h_hi) = HEAT_SIZE
    assert png.shape[:2] == (round(h_hi * DPI), round(w_hi * DPI))  # capped, not 4686 x 2178
    grey = np.all(np.isclose(png[..., :3], 0.82, atol=0.01), axis=-1)
    assert grey.any()  # the undefined cell is drawn, in the colour the legend names


def test_partial_sweep_heatmap_says_so() -> None:
    whole = grid_result(3, 2, set())
    partial = SweepResult(whole.model, whole.axes, whole.points[:4], whole.rows[:4], 0.0, 1, True, 2, 6)
    fig = heatmap_figure(partial, "ise")
    assert fig.axes[0].get_title() == "sea: ise (partial)"
    assert [t.get_text() for lg in fig.legends for t in lg.get_texts()] == ["no value (undefined or not run): 2"]
    pyplot().close(fig)
