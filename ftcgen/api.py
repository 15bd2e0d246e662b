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
from typing import Any, Mapping, Sequence, Union

import numpy as np

from ftcgen.util.writer import check_target, commit_files, write_files
from ftcgen.designs.check import DesignReport, check_design, loop_matrices
from ftcgen.designs.synthesis import DEFAULT_MAX_RADIUS, Design, design_gains
from ftcgen.errors import CheckFailed, InputError
from ftcgen.frontend.parse import apply_override
from ftcgen.frontend.yamlload import load_yaml
from ftcgen.loopcheck import checked, run_judgement as loop_judgement
from ftcgen.model import Model
from ftcgen.pipeline import emit, load_model, model_from_tree, read_file
from ftcgen.sim.simulate import run_judgement, simulate_model, trace_metrics
from ftcgen.sim.verdict import Verdict
from ftcgen.sim.sweep_run import SweepResult
from ftcgen.sim.sweep_run import sweep as _sweep

__all__ = ["InputError", "CheckFailed", "Model", "DesignReport", "Design", "Simulation", "LinearSystem", "Verdict",
           "SweepResult", "MonteCarlo", "load", "loads", "from_dict", "generate", "check", "simulate", "design",
           "linearize", "sweep", "montecarlo", "report", "html_report", "init", "schema"]

ModelLike = Union[Model, str, Path]  # a validated model, or the path of its YAML file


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


def _model(model: ModelLike) -> Model:
    """``model`` itself, or the model file it names read and validated."""
    return model if isinstance(model, Model) else load_model(model)


def generate(model: ModelLike, directory: str | Path = "generated") -> list[Path]:
    """Write ``<name>.h``, ``<name>.c``, ``<name>.cmake`` and ``<name>.mk`` into ``directory``.

    Parameters
    ----------
    model : Model, str or Path
        The model, or its YAML file.
    directory : str or Path, optional
        Where the files go (created; default ``generated``).

    Returns
    -------
    list of Path
        The files written (all or nothing).
    """
    return write_files(Path(directory), emit(_model(model)).files)


def check(model: ModelLike, run: bool = True) -> DesignReport:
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
    model = _model(model)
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


def design(model: Model, closed_loop_poles: Sequence[complex | Sequence[float]] | None = None,
           pattern: str | None = None, bandwidth: float | str | None = None,
           max_radius: float = DEFAULT_MAX_RADIUS, judged: bool = True) -> Design:
    """Gains K that place the closed-loop poles of the tau = 0 law, judged by a closed-loop run as ``ftcgen design``.

    Parameters
    ----------
    model : Model
        The plant, reference and controller settings (its ell and rate are kept).
    closed_loop_poles : sequence, optional
        n poles in rad/s, the roots of the closed loop's characteristic polynomial (as
        ``control.poles`` of the linearised loop): a complex pole as a complex number or
        [re, im], conjugates included.
    pattern : {'repeated', 'butterworth', 'bessel'}, optional
        Instead of explicit poles: a prototype scaled to ``bandwidth``.
    bandwidth : float or 'max', optional
        rad/s, or ``'max'``: the fastest pattern whose ZOH spectral radius at the
        model's rate is at most ``max_radius``.
    max_radius : float, optional
        The largest ZOH spectral radius ``bandwidth='max'`` accepts (default 0.9).
    judged : bool, optional
        True (default): every candidate also runs the file's closed loop (the generated C
        against the true plant of ``simulation:``, with its limits, sensors and friction),
        as ``ftcgen design`` does: a pattern's bandwidth is the fastest at or below the
        chosen one whose run's verdict is ``ok``, and explicit poles whose run is not ok
        raise ``CheckFailed``. False: the linear design alone, which can pick a loop
        faster than the actuator (a limit cycle in the run).

    Returns
    -------
    Design
        ``K``, ``ell``, ``poles``, ``zoh_spectral_radius``, ``notes`` (the run's verdict) and
        ``model`` (the input with the new K).

    Raises
    ------
    InputError
        Bad poles or options, or a plant that is not controllable at the operating point.
    CheckFailed
        ``judged`` and no candidate's closed-loop run is ok.
    """
    return design_gains(model, closed_loop_poles, pattern, bandwidth, max_radius,
                        judge=loop_judgement if judged else None)


def simulate(model: ModelLike) -> Simulation:
    """Run the model's ``simulation:`` section in closed loop (the generated C, compiled with cffi).

    Parameters
    ----------
    model : Model, str or Path
        From :func:`load`, :func:`loads` or :func:`from_dict`, or a model file; change
        settings with ``load(path, set=[...])``, as ``--set`` does on the command line.

    Returns
    -------
    Simulation
        Per-tick arrays and the metrics ``ftcgen simulate`` prints.
    """
    model = _model(model)
    trace = simulate_model(model)
    judgement = run_judgement(model, trace)
    return Simulation(trace.t, trace.x, trace.y, trace.u, trace.xstar[:, 0], trace.xstar, trace.measured,
                      trace_metrics(model, trace), judgement.verdict, judgement.reason)


@dataclass(frozen=True)
class LinearSystem:
    """The model linearised where ``check`` linearises: x' = A x + B u, y = C x + D u, and the law's gain.

    ``Kx`` is the tau = 0 state feedback (u = u* - Kx (x - x*)); ``states``, ``input`` and
    ``output`` are the names the model gives x, u and y (= x_1).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Kx: np.ndarray
    states: tuple[str, ...] = ()
    input: str = "u"
    output: str = "y"

    def to_statespace(self) -> Any:
        """A ``control.StateSpace`` whose signals carry the model's names.

        Returns
        -------
        control.StateSpace
            ``sys.state_labels`` are the model's states, ``sys.input_labels`` its input and
            ``sys.output_labels`` ``[output]``. Needs the optional extra ``control``
            (``pip install 'ftcgen[control]'``).
        """
        try:
            import control
        except ImportError:
            raise InputError("control", "python-control is not installed: pip install 'ftcgen[control]'") from None
        states = list(self.states) or None  # None: python-control's own x[i]
        return control.ss(self.A, self.B, self.C, self.D, states=states, inputs=[self.input], outputs=[self.output])


def linearize(model: ModelLike) -> LinearSystem:
    """A, B at check's operating point (the set-point's equilibrium, else the origin); C = e_1^T, D = 0.

    Parameters
    ----------
    model : Model, str or Path
        The model, or its YAML file.

    Returns
    -------
    LinearSystem
        The matrices, the tau = 0 gain ``Kx`` and the names of the states, the input and
        the output (``y``, the first state measured: the output the reference tracks).
    """
    model = _model(model)
    A, B, Kx = loop_matrices(model)
    C = np.zeros((1, model.n))
    C[0, 0] = 1.0
    return LinearSystem(A, B, C, np.zeros((1, 1)), Kx, tuple(model.states), model.input, "y")


def sweep(path: str | Path, grid: Sequence[str], set: Sequence[str] = (), jobs: int = 1) -> SweepResult:  # noqa: A002
    """Closed-loop runs in C over a grid, as ``ftcgen sweep``.

    Parameters
    ----------
    path : str or Path
        The model file (each point re-reads it with the grid's values as overrides).
    grid : sequence of str
        ``key=start:stop:step`` or ``key=a,b,c`` (keys as ``--grid``: docs/cli.md).
    set : sequence of str, optional
        ``key.path=value`` overrides applied to every point.
    jobs : int, optional
        Worker processes.

    Returns
    -------
    SweepResult
        ``axes``, ``points`` and one ``rows`` dict of metrics and verdict per point.
    """
    return _sweep(read_file(path), grid, set, jobs)


@dataclass(frozen=True)
class MonteCarlo:
    """Closed-loop runs with sampled values, as ``ftcgen montecarlo``.

    Attributes
    ----------
    columns : dict
        One list per column, one entry per run (what ``--out`` writes): the design point's
        grid values, the sample index, the varied values, the metrics, the verdict.
    summary : dict
        What ``--json`` writes: per design point and metric mean, std, percentiles and the
        worst run; runs per verdict; the failure fraction with its 95 % interval.
    failures : int
        Runs whose verdict is not ok or that break a ``fail_if`` rule.
    partial : bool
        True when a signal stopped it (only the finished runs are in ``columns``).
    """

    columns: dict[str, list[Any]]
    summary: dict[str, Any]
    failures: int
    partial: bool

    @property
    def ok(self) -> bool:
        """Every planned run finished and none failed (the CLI's exit 0)."""
        return not self.partial and self.failures == 0


def montecarlo(path: str | Path, vary: Sequence[str], samples: int, seed: int = 0,
               set: Sequence[str] = (), grid: Sequence[str] = (), fail_if: Sequence[str] = (),  # noqa: A002
               scheduler: str = "local", workers: int | None = None, exact_plant: bool = False) -> MonteCarlo:
    """Closed-loop runs in C with values drawn per sample (docs/montecarlo.md).

    Parameters
    ----------
    path : str or Path
        The model file.
    vary : sequence of str
        ``KEY=DIST``, e.g. ``"simulation.parameters.*=rel(0.2)"`` (as ``--vary``).
    samples : int
        Samples per design point.
    seed : int, optional
        Sample i draws from ``numpy.random.default_rng([seed, i])``: the same for any workers.
    set, grid, fail_if : sequence of str, optional
        As ``--set``, ``--grid`` (designs) and ``--fail-if`` (e.g. ``"ise>1e-4"``).
    scheduler : str, optional
        ``"local"`` (a process pool, or a Dask LocalCluster) or ``"tcp://HOST:PORT"``.
    workers : int, optional
        Local worker processes (default: the usable cores).
    exact_plant : bool, optional
        Fold each sample's true plant as :func:`simulate` does (bit-identical rows, slower).

    Returns
    -------
    MonteCarlo
    """
    from ftcgen.sim.montecarlo_report import columns, montecarlo as _montecarlo, summary

    result = _montecarlo(read_file(path), vary, samples, seed, set, grid, fail_if, scheduler, workers, None,
                         exact_plant, progress=False)
    return MonteCarlo(columns(result), summary(result), int(result.failed.sum()), bool(result.outcome.partial))


def report(model: ModelLike, clock_mhz: float | None = None) -> str:
    """The Cortex-M4F resource report (markdown) of ``ftcgen report``, in float and double.

    Parameters
    ----------
    model : Model, str or Path
        The model, or its YAML file.
    clock_mhz : float, optional
        Core clock for the time per step (default 168).

    Returns
    -------
    str
        Flash, RAM, stack and instructions per step, measured with the arm-none-eabi
        toolchain and QEMU (``ftcgen.firmware.toolchain.ToolMissing`` names the packages
        when they are absent).
    """
    from ftcgen.firmware.clock import checked_clock
    from ftcgen.firmware.report import report_text

    clock = checked_clock(clock_mhz)
    m = _model(model)  # bad input is reported as such before any tool runs
    return report_text(m, str(model) if not isinstance(model, Model) else m.name, clock)


def html_report(path: str | Path, out: str | Path, set: Sequence[str] = (), firmware: bool = True,  # noqa: A002
                clock_mhz: float | None = None) -> tuple[Path, bool]:
    """One self-contained HTML page: model, generators, design check, simulation, firmware, C API.

    Parameters
    ----------
    path : str or Path
        The model file.
    out : str or Path
        The page to write (staged and renamed into place).
    set : sequence of str, optional
        ``--set`` overrides, applied to the model every section shows and measures.
    firmware : bool, optional
        False leaves out the Cortex-M4F measurements (the slowest part).
    clock_mhz : float, optional
        Core clock of the firmware section.

    Returns
    -------
    (Path, bool)
        The page written, and whether its closed-loop verdict is ok (``ftcgen report
        --html`` exits 1 when it is not).
    """
    from ftcgen.htmlreport import write_html_report

    page, context = write_html_report(load_model(path, set), path, out, set, firmware, clock_mhz)
    return page, bool(context["run_verdict"]["ok"])


def init(name: str, states: Sequence[str], input: str, output: str | Path | None = None,  # noqa: A002
         schema: str | None = None, force: bool = False) -> str:
    """A commented model file to fill in, as ``ftcgen init``: every key, its default and values.

    Parameters
    ----------
    name : str
        Model name: a lowercase C identifier, the prefix of the C.
    states : sequence of str
        State names x1..xn.
    input : str
        Name of the control input.
    output : str or Path, optional
        Write the file here too (refused if it exists, unless ``force``).
    schema : str, optional
        ``$schema`` of the first line (default: the shipped schema file).

    Returns
    -------
    str
        The file's text.
    """
    from ftcgen.frontend.scaffold import init_text

    target = None if output is None else Path(output)
    text = init_text(name, list(states), input, schema, None if target is None else target.name)
    if target is not None:
        check_target(target, "output")
        if target.exists() and not force:
            raise InputError("output", f"{target} exists; force=True replaces it")
        commit_files({target: text}, "output")
    return text


def schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of the model file, as ``ftcgen schema`` prints it."""
    from ftcgen.frontend.schema import model_schema

    return dict(model_schema())
