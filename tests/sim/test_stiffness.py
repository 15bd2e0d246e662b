"""The stiffness guard (sim/stiffness.py): substeps: auto, the cap note, the warning of a low explicit count.

The stiff model is the SEA with a steep smoothed Coulomb friction on the motor,
-0.002 tanh(dq_m / 0.002) / m_m: its Jacobian at rest has |lambda| = 1/m_m = 4.5e5 1/s,
so 10 substeps per 1 ms tick give h |lambda| = 45 (RK4 needs about 2.8). The
count the guard needs is checked against an eigenvalue computation of our own (a
central-difference Jacobian of the NumPy plant), the auto run against a 300-substep
run (both converged: they agree to the integrator's floor, while 10 substeps do not).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from conftest import ROOT
from ftcgen.pipeline import read_file
from ftcgen.cli import main
from ftcgen.model import Model
from ftcgen.pipeline import load_model
from ftcgen.sim.batch import build_batch, default_rows, make_cases, sim_config
from ftcgen.sim.closedloop import run
from ftcgen.sim.plant import true_rhs
from ftcgen.sim.stiffness import BOUND, CAP, auto_substeps, resolve, resolve_runs, resolved, runs_stiffness, stiffness
from ftcgen.symbolic.plant import folded_names, true_values

SEA = ROOT / "sea.yaml"
STIFF = ["simulation.disturbance={dq_m: -0.002*tanh(dq_m/0.002)/m_m}", "simulation.duration=1.0",
         "sensors=null"]  # full state: the C twin and run() below get the same measurements


def _fd_lambda(model: Model, x: np.ndarray) -> float:
    rhs, n = true_rhs(model), model.n
    J = np.zeros((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1e-9
        J[:, j] = (rhs(x + e, 0.0) - rhs(x - e, 0.0)) / 2e-9
    return float(np.max(np.abs(np.linalg.eigvals(J))))


def _y_u(model: Model, tmp: Path) -> tuple[np.ndarray, np.ndarray]:
    b = build_batch(model, tmp)
    g, p, s = default_rows(model)
    res = b.run(sim_config(model), make_cases(model, b.spec, g[None], p[None], np.array([s], dtype=np.uint64)),
                record=True)
    assert res.trace is not None
    return res.trace[0, :, 0], res.trace[0, :, 2 * model.n]


def test_auto_is_the_power_of_two_our_eigenvalues_ask_for() -> None:
    model = load_model(SEA, [*STIFF, "simulation.substeps=auto"])
    lam = _fd_lambda(model, np.zeros(4))
    needed = math.ceil(1e-3 * lam / BOUND)
    assert needed > 100  # stiff indeed
    chosen, line = resolve(model)
    assert line is None
    assert chosen.simulation.substeps == 2 ** math.ceil(math.log2(needed))
    assert auto_substeps(1) == 8 and auto_substeps(9) == 16 and auto_substeps(10**6) == CAP
    # Without the friction the SEA is mild: the floor of 8.
    assert resolved(load_model(SEA, ["simulation.substeps=auto", "simulation.disturbance=null"])).simulation.substeps == 8


def test_auto_agrees_with_300_substeps_and_10_do_not(tmp_path: Path) -> None:
    auto = resolved(load_model(SEA, [*STIFF, "simulation.substeps=auto"]))
    assert auto.simulation.substeps is not None and auto.simulation.substeps < 300
    y_a, u_a = _y_u(auto, tmp_path / "auto")
    y_300, u_300 = _y_u(load_model(SEA, [*STIFF, "simulation.substeps=300"]), tmp_path / "s300")
    y_10, u_10 = _y_u(load_model(SEA, [*STIFF, "simulation.substeps=10"]), tmp_path / "s10")
    scale_y, scale_u = np.max(np.abs(y_300)), np.max(np.abs(u_300))
    err_auto = max(np.max(np.abs(y_a - y_300)) / scale_y, np.max(np.abs(u_a - u_300)) / scale_u)
    err_10 = max(np.max(np.abs(y_10 - y_300)) / scale_y, np.max(np.abs(u_10 - u_300)) / scale_u)
    assert err_auto < 1e-5 and err_10 > 100 * err_auto, (err_auto, err_10)


def test_numpy_and_c_use_the_resolved_substeps(tmp_path: Path, build: Callable) -> None:
    """An unresolved (auto) model given to the NumPy loop and to the C twin: the same run, bit for bit."""
    model, module = build(SEA, [*STIFF[:1], STIFF[2], "simulation.duration=0.03", "simulation.substeps=auto"])
    assert model.simulation.substeps is None
    ref = run(model, module.new())  # type: ignore[attr-defined]
    b = build_batch(model, tmp_path)
    g, p, s = default_rows(model)
    res = b.run(sim_config(model), make_cases(model, b.spec, g[None], p[None], np.array([s], dtype=np.uint64)),
                record=True)
    assert res.trace is not None and np.array_equal(res.trace[0, :, :4], ref.x)
    explicit = load_model(SEA, [*STIFF[:1], STIFF[2], "simulation.duration=0.03", "simulation.substeps=10"])
    assert not np.array_equal(run(explicit, module.new()).x, ref.x)  # type: ignore[attr-defined]


# 10-20 ms runs: the loop is still converging (tail |e| ~2e-3 rad), so their verdict would be offset;
# these tests are about the stiffness line, so the tolerance is the run's, set wide.
SHORT_RUN_TOLERANCE = "simulation.tolerance=0.01"

@pytest.mark.parametrize("sets, words", [
    ([*STIFF, "simulation.substeps=10"], ["warning: 10 substeps", "dq_m equation", "needs 228 substeps"]),
    (["simulation.disturbance={dq_m: -0.005*tanh(dq_m/0.001)/m_m}", "simulation.substeps=auto"],
     [f"note: auto capped at {CAP}", "dq_m equation", "needs 1137"]),  # the example band on this motor
])
def test_one_line_names_the_term_and_the_substeps(sets: list[str], words: list[str],
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    sets = [*sets, "simulation.duration=0.02", SHORT_RUN_TOLERANCE]
    assert main(["simulate", str(SEA), *(x for s in sets for x in ("--set", s))]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"ftcgen: {SEA}: simulation.substeps:"), err
    assert all(w in err[0] for w in words), err[0]


def test_a_safe_count_says_nothing(capsys: pytest.CaptureFixture[str]) -> None:
    sets = [*STIFF, "simulation.substeps=256", "simulation.duration=0.01", SHORT_RUN_TOLERANCE]
    assert main(["simulate", str(SEA), *(x for s in sets for x in ("--set", s))]) == 0
    assert capsys.readouterr().err == ""


# Steep only around dq_m = 0.5 rad/s: flat at rest and on the set-point (dq_m* = 0), so the guard
# before the run sees the soft plant; the encoder-only loop of sea.yaml (low-passed velocity
# estimates) lingers near 0.5 rad/s on its way in, at ticks the re-check sees.
OFF_PATH = ["reference=0.5", "simulation.duration=0.3", "simulation.disturbance={dq_m: -0.002*tanh((dq_m - 0.5)/0.002)/m_m}"]


def test_the_run_is_rechecked_along_the_states_it_visited(capsys: pytest.CaptureFixture[str]) -> None:
    from ftcgen.sim.simulate import simulate_model

    model = load_model(SEA, OFF_PATH)
    assert model.sensors is not None
    before, line = resolve(model)
    assert line is None and before.simulation.substeps == auto_substeps(1)  # x0 and x* see no stiffness
    trace = simulate_model(model, "off.yaml")
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("ftcgen: off.yaml: simulation.substeps: warning: on the way")
    lam = 0.002 / 0.002 / model.parameters["m_m"]  # d/d dq_m of the tanh term at its centre, 1/s
    # The oracle: that term's slope at every visited tick, lam sech^2((dq_m - 0.5)/0.002). With 8 substeps
    # the run is unstable in the band and jumps across it, so its ticks land on the flanks, where exactly
    # depends on the run's last bits; the re-check then searches between the steepest ticks.
    with np.errstate(over="ignore"):
        slope = lam / np.cosh((trace.x[:, 3] - 0.5) / 0.002) ** 2
    assert slope.max() > 10 * stiffness(model).lam  # far steeper than anything x0 and x* show
    needed = int(err.split("needs ")[1].split(" substeps")[0])
    at_ticks = slope.max() / model.controller.rate_hz / BOUND
    peak = lam / model.controller.rate_hz / BOUND  # the band's centre
    assert at_ticks * 0.98 <= needed <= math.ceil(peak) and needed > 0.9 * peak  # the segments cross the centre
    assert err.endswith(f"rerun with simulation.substeps={auto_substeps(needed)}")
    t = float(err.split(" at t = ")[1].split(" s")[0])
    k = int(t * model.controller.rate_hz)
    assert min(trace.x[k, 3], trace.x[k + 1, 3]) < 0.5 < max(trace.x[k, 3], trace.x[k + 1, 3])  # a crossing
    advised = load_model(SEA, [*OFF_PATH, f"simulation.substeps={auto_substeps(needed)}"])
    simulate_model(advised, "off.yaml")
    assert capsys.readouterr().err == ""  # at the advised count the visited states are fine


# ---------------------------------------------------------------- sweeps and Monte Carlo: one count for all runs

def _folded_row(model: Model, **changes: float) -> np.ndarray:
    values = {**true_values(model), **changes}
    return np.array([values[k] for k in folded_names(model)], dtype=np.float64)


@pytest.mark.parametrize("path", [SEA, ROOT / "examples" / "pendulum_drive.yaml", ROOT / "examples" / "flexible_joint.yaml"])
def test_one_run_is_the_files_own_stiffness(path: Path) -> None:
    model = load_model(path)
    s, run, every = runs_stiffness(model, _folded_row(model)[None])
    assert (run, every) == (0, True)
    assert s.lam == pytest.approx(stiffness(model).lam, rel=1e-12) and s.state == stiffness(model).state


def test_the_stiffest_run_sets_auto_and_its_own_resolve_agrees() -> None:
    """A lighter motor and twice the friction: the batch gets that run's own auto count, more than the file's."""
    model = load_model(SEA, ["sensors=null"])
    m_m = true_values(model)["m_m"]
    rows = np.array([_folded_row(model), _folded_row(model, m_m=0.8 * m_m, **{"disturbance_scale.dq_m": 2.0}),
                     _folded_row(model, m_m=1.2 * m_m, **{"disturbance_scale.dq_m": 0.0})])
    chosen, line = resolve_runs(model, rows, "sample")
    alone = resolve(load_model(SEA, ["sensors=null", f"simulation.parameters={{m_m: {0.8 * m_m!r}}}",
                                     "simulation.disturbance_scale={dq_m: 2.0}"]))[0]
    assert chosen.simulation.substeps == alone.simulation.substeps > resolved(model).simulation.substeps
    assert line is not None and "sample 1," in line and f"the file's own run needs {resolved(model).simulation.substeps}" in line
    explicit, warning = resolve_runs(load_model(SEA, ["sensors=null", "simulation.substeps=16"]), rows, "sample")
    assert explicit.simulation.substeps == 16 and warning is not None and "sample 1," in warning
    assert resolve_runs(model, rows[[0, 2]])[1] is None  # none stiffer than the file's: nothing to say


def test_past_the_checked_count_the_extremes_are_still_checked(monkeypatch: pytest.MonkeyPatch) -> None:
    import ftcgen.sim.stiffness as stiff
    monkeypatch.setattr(stiff, "RUNS_CHECKED", 8)
    model = load_model(SEA, ["sensors=null"])
    rng = np.random.default_rng(1)
    rows = np.array([_folded_row(model, **{"disturbance_scale.dq_m": float(v)}) for v in rng.uniform(0.0, 1.0, 200)])
    rows[137, -1] = 3.0  # the stiffest: the largest scale, not among the 8 evenly spread rows
    s, run, every = runs_stiffness(model, rows)
    assert (run, every) == (137, False)
    line = resolve_runs(load_model(SEA, ["sensors=null", "simulation.substeps=16"]), rows)[1]
    assert line is not None and "checked on 8 of the 200 runs" in line


def test_sweep_and_montecarlo_run_at_the_stiffest_runs_count(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from ftcgen.sim.montecarlo_spec import plan
    from ftcgen.sim.sweep_run import sweep
    result = sweep(read_file(SEA), ["simulation.disturbance_scale.dq_m=0,1,3"], ["sensors=null", "simulation.duration=0.2"],
                   progress=False, workdir=tmp_path)
    needed = resolve(load_model(SEA, ["sensors=null", "simulation.disturbance_scale={dq_m: 3.0}"]))[0].simulation.substeps
    assert result.model.simulation.substeps == needed == 64
    assert "grid point 2," in capsys.readouterr().err
    p = plan(read_file(SEA), ["simulation.disturbance_scale.dq_m=uniform(1.5, 2)"], 20, sets=["sensors=null"])
    assert p.model.simulation.substeps == 32 and p.note is not None
    assert "--set simulation.substeps=32" in p.reproduce(0)
