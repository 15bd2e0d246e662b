"""Shared fixtures: models, and compiled controllers cached per test session."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pytest

from ftcgen.sim.cbuild import CompiledModule, compile_unit
from ftcgen.model import Model
from ftcgen.pipeline import HOST_BENCH, emit, load_model

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = [ROOT / "sea.yaml", *sorted((ROOT / "examples").glob("*.yaml"))]


# The files that take longest (CPU seconds measured with bench/suite_time.py), run first: on
# pytest-xdist workers (make test) whole files are handed out in collection order, and one of
# these at the end would keep one worker busy alone. The order within each file is kept.
SLOWEST_FIRST = ("tests/firmware/test_static.py", "tests/firmware/test_report.py",
                 "tests/codegen/test_machine_independence.py", "tests/codegen/test_torn_free.py",
                 "tests/sim/test_montecarlo.py", "tests/test_cli_process.py", "tests/sim/test_sweep.py",
                 "tests/sim/test_closed_loop.py")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    def rank(item: pytest.Item) -> int:
        path = item.nodeid.split("::", 1)[0]
        return SLOWEST_FIRST.index(path) if path in SLOWEST_FIRST else len(SLOWEST_FIRST)
    items.sort(key=rank)  # stable: every other file, and every file's own tests, keep their order


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--update-golden", action="store_true",
                     help="rewrite tests/golden/ from the current pipeline (make regen) instead of comparing")


def within(actual: np.ndarray, expected: np.ndarray, rtol: float, scale: np.ndarray | None = None) -> tuple[bool, float]:
    """Relative agreement with an absolute floor of 10% of the run's peak.

    The error is taken relative to max(|expected|, scale, 0.1 max|expected|): ``scale``
    is the magnitude of the terms a value is summed from (the error scale of
    any floating-point sum), the floor keeps zero crossings meaningful.
    """
    expected = np.asarray(expected, dtype=np.float64)
    peak = np.max(np.abs(expected), axis=0) if expected.size else 0.0
    denom = np.maximum(np.abs(expected), 0.1 * peak)
    if scale is not None:
        denom = np.maximum(denom, scale)
    denom = np.where(denom == 0, 1.0, denom)
    worst = float(np.max(np.abs(np.asarray(actual) - expected) / denom))
    return worst <= rtol, worst


def assert_matches_reference(trace, model: Model, law, rtol: float) -> None:
    """The C of a closed-loop trace against the NumPy reference, in its two parts.

    The generators: ``_reference`` (x*, u*) against the NumPy generators at each tick.
    The law: u against the NumPy law on the same measured x and the same x* (the C's).
    Comparing u with the NumPy law on the NumPy x* instead mixes the two: where the loop
    tracks so closely that some z_i is within ~1e-12 of 0, sig(z)^p (p < 1) has an
    unbounded slope and turns the 1e-16 differences of x* into 1e-10 differences of u.
    """
    from ftcgen.model import Disturbance
    from ftcgen.sim.reference import Gains

    ok, worst = within(trace.xstar, trace.xstar_ref, rtol)
    assert ok, f"_reference differs from the NumPy generators by {worst:.3g} (relative)"
    gains = Gains.of(model)
    if model.controller.disturbance is not Disturbance.NONE:  # the estimate's state: run on, tick by tick
        u_ref, scale, _ = law.disturbed_run(trace.measured, trace.xstar, gains)
    else:
        u_ref, scale = np.array([law.control(x, xs, gains) for x, xs in zip(trace.measured, trace.xstar)]).T
    ok, worst = within(trace.u, u_ref, rtol, scale)
    assert ok, f"u differs from the NumPy law by {worst:.3g} (relative)"


def assert_estimated_loop_matches(model: Model, ctrl, law, trace, rtol: float):
    """An encoder-only closed loop (``ctrl`` a ``MeasuredController``) against the NumPy reference:
    the C's estimate against the NumPy estimator fed what the C was given (counts or y), then u
    against the NumPy law on the C's estimate and x*. Returns the NumPy estimator (its counters)."""
    from ftcgen.sim.estimators import EstimatorReference
    from ftcgen.sim.reference import Gains

    assert np.all(trace.rc == 0)
    xhat = np.array(ctrl.estimates)
    reference = EstimatorReference(model)
    xr, scale = map(np.array, zip(*(reference.observe(y) for y in ctrl.observed)))
    ok, worst = within(xhat, xr, rtol, scale)
    assert ok, f"_estimate differs from the NumPy estimator by {worst:.3g} (relative)"
    gains = Gains.of(model)
    u_ref, u_scale = np.array([law.control(x, xs, gains) for x, xs in zip(xhat, trace.xstar)]).T
    ok, worst = within(trace.u, u_ref, rtol, u_scale)
    assert ok, f"u differs from the NumPy law on the estimate by {worst:.3g}"
    return reference


@pytest.fixture(scope="session")
def build(tmp_path_factory: pytest.TempPathFactory) -> Callable[..., tuple[Model, CompiledModule]]:
    """build(path, overrides=()) -> (model, compiled module), compiled once per session."""
    cache: dict[tuple[str, tuple[str, ...], str], tuple[Model, CompiledModule]] = {}

    def _build(path: Path | str, overrides: Sequence[str] = (), opt: str = "-O2") -> tuple[Model, CompiledModule]:
        key = (str(path), tuple(overrides), opt)
        if key not in cache:
            model = load_model(path, overrides)
            tag = hashlib.sha256(repr(key).encode()).hexdigest()[:10]
            workdir = tmp_path_factory.mktemp(f"{model.name}_{tag}")
            cache[key] = (model, compile_unit(emit(model, HOST_BENCH), workdir, opt))
        return cache[key]

    return _build
