"""The Python face of ftcgen: what the CLI does, as functions for scripts and notebooks.

Every function raises :class:`ftcgen.InputError` on bad input, carrying the same
one-line ``file: key.path: problem`` message the CLI prints before exiting with 2.

Examples
--------
>>> import ftcgen
>>> model = ftcgen.load("sea.yaml", set=["controller.tau=-0.15"])
>>> report = ftcgen.check(model)
>>> report.ok, round(report.zoh_spectral_radius, 3)
(True, 0.905)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ftcgen.codegen.writer import write_files
from ftcgen.design.check import DesignReport, check_design, loop_matrices
from ftcgen.design.synthesis import Design, design_gains as design
from ftcgen.errors import InputError
from ftcgen.frontend.parse import apply_override
from ftcgen.frontend.yamlload import load_yaml
from ftcgen.loopcheck import checked
from ftcgen.model import Model
from ftcgen.pipeline import emit, load_model, model_from_tree
from ftcgen.sim.simulate import run_judgement, simulate_model, trace_metrics
from ftcgen.sim.verdict import Verdict
from ftcgen.sim.sweep_run import SweepResult
from ftcgen.sim.sweep_run import sweep as _sweep

__all__ = ["InputError", "Model", "DesignReport", "Design", "Simulation", "LinearSystem", "Verdict", "load", "loads",
           "from_dict", "generate", "check", "simulate", "design", "linearize", "sweep"]


def load(path: str | Path, set: Sequence[str] = ()) -> Model:  # noqa: A002 - the CLI's --set
    """Read and validate a model file.

    Parameters
    ----------
    path : str or Path
        The YAML model file (docs/model-format.md).
    set : sequence of str, optional
        ``key.path=value`` overrides, as ``--set`` of the CLI (``value`` read as YAML,
        ``null`` removes the key).

    Returns
    -------
    Model
        The frozen, validated model, K resolved from ``K``, ``poles`` or ``closed_loop_poles``.
    """
    return load_model(path, set)


def loads(text: str, set: Sequence[str] = (), source: str = "<string>") -> Model:  # noqa: A002
    """Validate a model given as YAML text; messages name ``source`` as the file."""
    tree = load_yaml(text, source)
    for item in set:
        tree = apply_override(tree, item)
    return model_from_tree(tree, source)


def from_dict(tree: Mapping[str, Any], source: str = "<dict>") -> Model:
    """Validate a model given as the nested dict a YAML file would load to."""
    return model_from_tree(dict(tree), source)


def generate(model: Model, directory: str | Path = "generated") -> list[Path]:
    """Write ``<name>.h``, ``<name>.c``, ``<name>.cmake`` and ``<name>.mk`` into ``directory``.

    Returns
    -------
    list of Path
        The files written (all or nothing).
    """
    return write_files(Path(directory), emit(model).files)


def check(model: Model, run: bool = True) -> DesignReport:
    """The design analysis of ``ftcgen check``: poles, ZOH radius, lowest rate, finite time,
    the loop as run (estimators, delay, input gain) and a closed-loop run of the file.

    ``run=False`` leaves the closed-loop run out (no C compiler needed); ``ok`` is then
    the linear checks alone and ``report.run`` is None (docs/checks.md).

    Returns
    -------
    DesignReport
        ``ok`` is False when the CLI would exit with 1; ``continuous_poles`` are the
        closed-loop poles (rad/s) of ``feedback(ss(A, B, I, 0), Kx)``.
    """
    return checked(model) if run else check_design(model)


@dataclass(frozen=True)
class Simulation:
    """One closed-loop run; row k belongs to tick k (t_k = k / rate_hz).

    Attributes
    ----------
    t : (N,) ndarray
        Time of each tick in s.
    x : (N, n) ndarray
        True plant state at t_k, before u_k acts.
    y : (N,) ndarray
        True output x_1.
    u : (N,) ndarray
        Control input returned by the compiled C controller (or the baseline law).
    r : (N,) ndarray
        Reference y_r(t_k).
    xstar : (N, n + 1) ndarray
        x*_1..x*_n and u* at each tick, from the C's ``_reference``.
    measured : (N, n) ndarray
        What the controller was given (after quantisation, noise, velocity estimates).
    metrics : dict
        overshoot_pct, offset, offset_pct, ise, settling_time, u_peak (docs/simulation.md, metrics).
    verdict : Verdict
        ok, diverged, limit-cycle or offset (``ftcgen.sim.verdict``, docs/verdicts.md);
        a run that diverged ends at the tick its state stopped being finite.
    reason : str
        One line with the numbers that decided the verdict.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    r: np.ndarray
    xstar: np.ndarray
    measured: np.ndarray
    metrics: dict[str, Any]
    verdict: Verdict
    reason: str

    @property
    def ok(self) -> bool:
        return self.verdict is Verdict.OK


def simulate(model: Model) -> Simulation:
    """Run the model's ``simulation:`` section in closed loop (the generated C, compiled with cffi).

    Parameters
    ----------
    model : Model
        From :func:`load`, :func:`loads` or :func:`from_dict`; change settings with
        ``load(path, set=[...])``, as ``--set`` does on the command line.

    Returns
    -------
    Simulation
        Per-tick arrays and the metrics ``ftcgen simulate`` prints.
    """
    trace = simulate_model(model)
    judgement = run_judgement(model, trace)
    return Simulation(trace.t, trace.x, trace.y, trace.u, trace.xstar[:, 0], trace.xstar, trace.measured,
                      trace_metrics(model, trace), judgement.verdict, judgement.reason)


@dataclass(frozen=True)
class LinearSystem:
    """The model linearised where ``check`` linearises: x' = A x + B u, y = C x + D u, and the law's gain.

    ``Kx`` is the tau = 0 state feedback (u = u* - Kx (x - x*)).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Kx: np.ndarray

    def to_statespace(self) -> Any:
        """A ``control.StateSpace`` (needs the optional extra ``control``: pip install 'ftcgen[control]')."""
        try:
            import control
        except ImportError:
            raise InputError("control", "python-control is not installed: pip install 'ftcgen[control]'") from None
        return control.ss(self.A, self.B, self.C, self.D)


def linearize(model: Model) -> LinearSystem:
    """A, B at check's operating point (the set-point's equilibrium, else the origin); C = e_1^T, D = 0."""
    A, B, Kx = loop_matrices(model)
    C = np.zeros((1, model.n))
    C[0, 0] = 1.0
    return LinearSystem(A, B, C, np.zeros((1, 1)), Kx)


def sweep(path: str | Path, grid: Sequence[str], set: Sequence[str] = (), jobs: int = 1) -> SweepResult:  # noqa: A002
    """Closed-loop runs in C over a grid (``--grid`` syntax: ``key=start:stop:step`` or ``key=a,b,c``)."""
    return _sweep(Path(path), grid, set, jobs)

