"""The true actuator and the per-run plant row: input_gain, input_bias, delay_ticks, disturbance_scale, noise.

The C twin must reproduce the NumPy closed loop bit for bit (see test_sweep.py for
why nothing looser would do on the SEA), both when the values are in the file the
C was compiled from and when they come per run in the plant row of a module
compiled from the plain file. The NumPy loop's own semantics are checked against
independent constructions: an open-loop replay of the delayed, scaled input, and
the input gain written as a disturbance term instead.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from conftest import ROOT
from ftcgen.codegen.plant_row import plant_row
from ftcgen.model import Model
from ftcgen.pipeline import load_model
from ftcgen.sim.batch import Batch, build_batch, default_rows, make_cases, sim_config
from ftcgen.sim.closedloop import Trace, run
from ftcgen.sim.plant import rk4_hold, true_rhs

SEA = ROOT / "sea.yaml"
SHORT = ["simulation.duration=0.5", "simulation.substeps=16", "sensors=null"]  # full state: run() below steps with x
ACTUATOR = ["simulation.input_gain=0.8", "simulation.input_bias=0.001", "simulation.delay_ticks=2",
            "simulation.disturbance_scale={dq_m: 0.5}"]


@pytest.fixture(scope="module")
def plain(tmp_path_factory: pytest.TempPathFactory, build: Callable) -> tuple[Model, Batch, object]:
    model, module = build(SEA, SHORT)
    return model, build_batch(model, tmp_path_factory.mktemp("plain")), module


def _c_trace(model: Model, b: Batch, plant: np.ndarray, seed: int = 0) -> np.ndarray:
    g, _, _ = default_rows(model)
    res = b.run(sim_config(model), make_cases(model, b.spec, g[None], plant[None], np.array([seed], dtype=np.uint64)),
                record=True)
    assert res.trace is not None
    return res.trace[0]


def _identical(model: Model, trace: np.ndarray, ref: Trace) -> None:
    n = model.n
    assert np.array_equal(trace[:, :n], ref.x)
    assert np.array_equal(trace[:, n:2 * n], ref.measured)
    assert np.array_equal(trace[:, 2 * n], ref.u)


def test_file_values_compiled_in(tmp_path: Path, build: Callable) -> None:
    model, module = build(SEA, [*SHORT, *ACTUATOR])
    b = build_batch(model, tmp_path)
    _identical(model, _c_trace(model, b, default_rows(model)[1]), run(model, module.new()))  # type: ignore[attr-defined]


def test_per_run_row_matches_numpy_with_the_same_values_set(plain) -> None:
    """One module from the plain file; the actuator and friction scale per run, as --set gives them to NumPy."""
    model, b, module = plain
    row = plant_row(model)
    plant = default_rows(model)[1].copy()
    for name, value in (("input_gain", 0.8), ("input_bias", 0.001), ("delay_ticks", 2.0),
                        ("disturbance_scale.dq_m", 0.5)):
        plant[row.index(name)] = value
    trace = _c_trace(model, b, plant)
    target = load_model(SEA, [*SHORT, *ACTUATOR])
    _identical(target, trace, run(target, module.new()))  # type: ignore[attr-defined]
    nominal = _c_trace(model, b, default_rows(model)[1])
    assert np.max(np.abs(nominal[:, 0] - trace[:, 0])) > 1e-4  # the row did change the run
    for name, value in (("input_gain", 0.8), ("delay_ticks", 2.0), ("disturbance_scale.dq_m", 0.5),
                        ("input_bias", 0.001)):
        one = default_rows(model)[1].copy()
        one[row.index(name)] = value
        assert not np.array_equal(_c_trace(model, b, one)[:, 0], nominal[:, 0]), name  # each entry matters


def test_noise_level_per_run(plain) -> None:
    """Noise set per run on a module compiled without any: the level is the row's, 0 is the noise-free run."""
    model, b, _ = plain
    row = plant_row(model)
    nominal = _c_trace(model, b, default_rows(model)[1])
    quiet = default_rows(model)[1].copy()
    quiet[row.index("noise.q_l")] = 0.0
    assert np.array_equal(_c_trace(model, b, quiet, seed=5), nominal)
    noisy = []
    for seed in range(8):
        p = default_rows(model)[1].copy()
        p[row.index("noise.q_l")] = 2e-4
        t = _c_trace(model, b, p, seed=seed)
        noisy.append(t[:, model.n] - t[:, 0])  # measured q_l - true q_l
        assert np.array_equal(t[:, model.n + 2], t[:, 2])  # q_m is still measured exactly
    z = np.concatenate(noisy)
    assert abs(z.std() / 2e-4 - 1) < 0.03 and abs(z.mean()) < 2e-5


def test_delay_and_gain_replay_open_loop(build: Callable) -> None:
    """Feed the loop's own u, shifted by d ticks and scaled, to the plant open loop: the same states bit for bit."""
    d, gain, bias = 3, 0.7, 0.002
    model, module = build(SEA, [*SHORT, f"simulation.delay_ticks={d}", f"simulation.input_gain={gain}",
                                f"simulation.input_bias={bias}"])
    trace = run(model, module.new())  # type: ignore[attr-defined]
    rhs, dt = true_rhs(model), 1.0 / model.controller.rate_hz
    x = trace.x[0].copy()
    for k in range(len(trace.u) - 1):
        v = gain * trace.u[k - d] + bias if k >= d else 0.0
        x = rk4_hold(rhs, x, v, dt, model.simulation.substeps)
        assert np.array_equal(x, trace.x[k + 1]), k
    assert np.all(trace.x[: d + 1] == 0.0) and np.any(trace.x[d + 1] != 0.0)  # at rest until the first u acts


def test_input_gain_is_the_input_scaled(build: Callable) -> None:
    """input_gain g against the same true plant written with an extra term (g - 1) F_m / m_m."""
    g = 0.6
    base = [*SHORT, "simulation.disturbance=null", "simulation.substeps=20"]
    scaled, module = build(SEA, [*base, f"simulation.input_gain={g}"])
    written = load_model(SEA, [*SHORT, f"simulation.disturbance={{dq_m: {g - 1}*F_m/m_m}}", "simulation.substeps=20"])
    a, b = run(scaled, module.new()), run(written, module.new())  # type: ignore[attr-defined]
    assert np.allclose(a.x, b.x, rtol=1e-9, atol=1e-12 * np.max(np.abs(b.x)))
    unit = run(load_model(SEA, base), module.new())  # type: ignore[attr-defined]
    assert np.max(np.abs(unit.x[:, 0] - a.x[:, 0])) > 1e-4
