"""The C true plant + batch runner against the NumPy bench, and `ftcgen sweep`.

Tolerance of the tick-by-tick comparison: none; the traces must be bit-identical.
The C repeats NumPy's operations in NumPy's order (the folded right-hand side with
lambdify's literals, the RK4 update, the sensor arithmetic) and calls the same
libm, so nothing is rounded differently; and nothing looser would do, because the
SEA's tanh friction (slope 2.3e6 1/s) is stiff for RK4 at h = 0.1 ms: in the stick
phases a one-ulp difference grows into a visibly different trajectory within a
few hundred ticks. The metrics are compared at 1e-12 relative: NumPy sums the
ISE with a pairwise dot product, the C in tick order.
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from conftest import ROOT
from ftcgen.pipeline import read_file
from ftcgen.sim.batch import Batch, build_batch, default_rows, make_cases, sim_config, summarize
from ftcgen.sim.closedloop import Trace, run
from ftcgen.sim.estimators import firmware_controller
from ftcgen.sim.plant import true_rhs
from ftcgen.cli import main
from ftcgen.codegen.lower_plant import SIM_METRICS
from ftcgen.model import Model
from ftcgen.pipeline import load_model
from ftcgen.sim.simulate import trace_metrics
from ftcgen.sim.sweep_grid import parse_grid

SEA, FLEX = ROOT / "sea.yaml", ROOT / "examples" / "flexible_joint.yaml"
SENSORS_SEA = ["simulation.quantize={q_l: 1.534e-3, q_m: 7.67e-4}",
               "simulation.estimate_velocity={dq_l: {of: q_l, cutoff_hz: 100}, dq_m: {of: q_m}}", "sensors=null"]
LEVANT = ["sensors.estimator=levant", "sensors.cutoff_hz=null", "sensors.lipschitz={q_l: 1000, q_m: 10000}"]
CONFIGS = {
    "sea": (SEA, []),  # Coulomb friction on the motor (tanh), ideal encoders, velocities estimated in the C
    "sea_full_state": (SEA, ["sensors=null"]),  # _step on the true state
    "sea_encoders_levant_float": (SEA, ["simulation.quantize={q_l: 1.534e-3, q_m: 7.67e-4}", "controller.scalar=float",
                                        "sensors.estimator=levant", "sensors.cutoff_hz=null",
                                        "sensors.lipschitz={q_l: 1000, q_m: 10000}", "simulation.duration=2.0"]),
    # integer encoders: the NumPy bench feeds _step_counts, the C plant _step_meas (which rounds y to the same counts)
    "sea_counts_float": (SEA, ["sensors.counts_per_unit={q_l: 651.8986469044033, q_m: 1303.7972938088067}",
                               "controller.scalar=float", "simulation.duration=2.0"]),
    "sea_counts_levant": (SEA, ["sensors.counts_per_unit=1303.7972938088067", *LEVANT, "simulation.duration=2.0"]),
    "pendulum_drive": (ROOT / "examples" / "pendulum_drive.yaml", ["simulation.quantize={th: 1.534e-3}"]),
    "sea_sensors_float": (SEA, [*SENSORS_SEA, "controller.scalar=float", "simulation.input_bias=0.002",
                                "simulation.x0=[0.1, 0, 0.1, 0]", "simulation.duration=2.0"]),
    "sea_setpoint": (SEA, [*SENSORS_SEA, "reference=0.5", "simulation.duration=2.0"]),
    "flexible_joint_friction_sensors": (FLEX, [
        "simulation.disturbance={dq2: -0.05*tanh(dq2/0.01)/J}",
        "simulation.quantize={q1: 1.534e-3, q2: 7.67e-4}",
        "simulation.estimate_velocity={dq1: {of: q1, cutoff_hz: 200}, dq2: {of: q2}}"]),
    # sin, cos, tanh, exp, squares in the model; sign, abs, sqrt, 1/sqrt, a quotient, a cube and a
    # non-integer power in the disturbance: every way lambdify prints an operation.
    "chain6_nonlinear": (ROOT / "tests" / "models" / "chain6.yaml", [
        "simulation.disturbance={x2: 0.01*sign(x1) - 0.02*abs(x3), x6: 0.1*sqrt(1 + x1**2) + 0.05/(2 + x2**2)"
        " + 0.01*x3**3 + 1/sqrt(3 + x4**2) + (1 + x5**2)**1.5}"]),
}


@pytest.fixture(scope="session")
def batch(tmp_path_factory: pytest.TempPathFactory, build: Callable) -> Callable[..., tuple[Model, Batch, object]]:
    """batch(path, overrides) -> (model, batch module, compiled controller alone), built once per session."""
    cache: dict[tuple[str, tuple[str, ...]], tuple[Model, Batch, object]] = {}

    def _batch(path: Path, overrides: list[str]) -> tuple[Model, Batch, object]:
        key = (str(path), tuple(overrides))
        if key not in cache:
            model, module = build(path, overrides)
            cache[key] = (model, build_batch(model, tmp_path_factory.mktemp("sim")), module)
        return cache[key]

    return _batch


def _c_run(model: Model, b: Batch, plant: np.ndarray | None = None, seed: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    g, p, s = default_rows(model)
    p = p if plant is None else plant
    cases = make_cases(model, b.spec, g[None], p[None], np.array([s if seed is None else seed], dtype=np.uint64))
    res = b.run(sim_config(model), cases, record=True)
    assert res.trace is not None
    return res.metrics[0], res.trace[0]


def _assert_identical(model: Model, trace: np.ndarray, ref: Trace) -> None:
    n = model.n
    for name, got, want in (("x", trace[:, :n], ref.x), ("measured", trace[:, n:2 * n], ref.measured),
                            ("u", trace[:, 2 * n], ref.u), ("r", trace[:, 2 * n + 1], ref.xstar[:, 0]),
                            ("rc", trace[:, 2 * n + 2], ref.rc)):
        assert got.shape == want.shape, name
        diff = np.abs(got - want)
        assert np.array_equal(got, want), f"{name}: first difference at tick {np.argmax(diff.reshape(len(diff), -1).max(axis=1) > 0)}, max {diff.max():.3g}"


def _assert_metrics(model: Model, metrics: np.ndarray, ref: Trace) -> None:
    want = trace_metrics(model, ref)
    got = summarize(model, sim_config(model), metrics)
    assert got["status"] == "ok"
    for key, value in want.items():
        if value is None:
            assert got[key] is None, key
        else:
            assert got[key] == pytest.approx(value, rel=1e-12, abs=1e-300), key


@pytest.mark.parametrize("config", list(CONFIGS), ids=list(CONFIGS))
def test_c_plant_reproduces_numpy_bench_tick_by_tick(config: str, batch: Callable) -> None:
    path, overrides = CONFIGS[config]
    model, b, module = batch(path, overrides)
    assert b.spec.exact_template is not None
    metrics, trace = _c_run(model, b)
    ref = run(model, firmware_controller(model, module.new()))  # type: ignore[attr-defined]
    _assert_identical(model, trace, ref)
    _assert_metrics(model, metrics, ref)
    assert np.ptp(trace[:, 0]) > 0 and np.ptp(trace[:, 2 * model.n]) > 0  # the loop really ran


def test_mismatch_row_matches_numpy_with_the_same_mismatch(batch: Callable, build: Callable) -> None:
    """One compiled module, the true k per run: the same trace as NumPy with simulation.parameters.k set."""
    model, b, module = batch(SEA, [])
    plant = np.array([{**model.parameters, "k": 0.15}[p] for p in model.parameters])
    metrics, trace = _c_run(model, b, plant)
    mismatched = load_model(SEA, ["simulation.parameters={k: 0.15}"])
    ref = run(mismatched, firmware_controller(mismatched, module.new()))  # type: ignore[attr-defined]
    _assert_identical(mismatched, trace, ref)
    _assert_metrics(mismatched, metrics, ref)
    _, nominal = _c_run(model, b)
    assert np.max(np.abs(nominal[:, 0] - trace[:, 0])) > 1e-4  # and it did change the run


def test_generic_variant_agrees_to_rounding(batch: Callable) -> None:
    """A row whose folded right-hand side has another shape (b_m = 0 drops a term) runs the generic C."""
    model, b, _ = batch(SEA, [])
    plant = np.array([{**model.parameters, "b_m": 0.0}[p] for p in model.parameters])
    g, _, seed = default_rows(model)
    cases = make_cases(model, b.spec, np.array([g, g]), np.array([plant, default_rows(model)[1][:len(plant)]]),
                       np.array([seed, seed], dtype=np.uint64))
    assert cases.exact.tolist() == [0, 1]
    rhs = true_rhs(load_model(SEA, ["simulation.parameters={b_m: 0.0}"]))
    rng = np.random.default_rng(5)
    for _ in range(50):
        x, u = rng.normal(size=4) * [0.5, 5, 0.5, 5], float(rng.normal())
        want = rhs(x, u)
        got = b.rhs(plant, None, x, u)
        assert np.allclose(got, want, rtol=1e-13, atol=1e-13 * np.max(np.abs(want)))
    # The flexible joint without friction is not stiff: generic and exact runs agree to rounding.
    flex, fb, _ = batch(*CONFIGS["flexible_joint_friction_sensors"])
    g, p, seed = default_rows(flex)
    both = make_cases(flex, fb.spec, np.array([g, g]), np.array([p, p]), np.array([seed, seed], dtype=np.uint64))
    both.exact[0] = 0
    res = fb.run(sim_config(flex), both)
    ise = res.metrics[:, SIM_METRICS.index("ise")]
    assert ise[0] == pytest.approx(ise[1], rel=1e-6)


def test_noise_matches_numpy_statistically(batch: Callable) -> None:
    """Our PRNG is not NumPy's stream: equal in law (measurement noise, closed-loop ISE), not tick by tick."""
    sets = ["simulation.noise={q_l: 1.0e-4, q_m: 5.0e-5}", "simulation.duration=2.0",
            "simulation.estimate_velocity={dq_l: {of: q_l, cutoff_hz: 100}, dq_m: {of: q_m, cutoff_hz: 100}}",
            "sensors=null"]
    model, b, module = batch(SEA, sets)
    g, p, _ = default_rows(model)
    runs = 32
    cases = make_cases(model, b.spec, np.tile(g, (runs, 1)), np.tile(p, (runs, 1)), np.arange(runs, dtype=np.uint64))
    res = b.run(sim_config(model), cases, record=True)
    assert res.trace is not None
    noise = res.trace[:, :, 4] - res.trace[:, :, 0]
    assert abs(noise.std() / 1e-4 - 1) < 0.01 and abs(noise.mean()) < 1e-6
    again = b.run(sim_config(model), cases.part(3, 4)).metrics
    assert np.array_equal(again, res.metrics[3:4])  # seeded: reproducible
    assert len(set(res.metrics[:, SIM_METRICS.index("ise")])) == runs  # and the seeds differ
    numpy_ise = [trace_metrics(model, run(load_model(SEA, [*sets, f"simulation.seed={s}"]), firmware_controller(model, module.new())))["ise"]  # type: ignore[attr-defined]
                 for s in range(3)]
    c_ise = res.metrics[:, SIM_METRICS.index("ise")]
    assert np.mean(numpy_ise) == pytest.approx(np.mean(c_ise), rel=0.06)


def test_gaussian_generator(batch: Callable) -> None:
    _, b, _ = batch(SEA, [])
    rng = b.ffi.new("sea_sim_rng *")
    b.lib.sea_sim_seed(rng, 7)
    z = np.array([b.lib.sea_sim_gauss(rng) for _ in range(200_000)])
    assert abs(z.mean()) < 0.01 and abs(z.std() - 1) < 0.01
    assert abs(np.mean(z**4) - 3) < 0.1  # Gaussian tails, not merely unit variance
    assert abs(np.corrcoef(z[:-1], z[1:])[0, 1]) < 0.01


def test_divergence_and_rejection_are_reported(batch: Callable) -> None:
    model, b, _ = batch(SEA, [])
    g, p, seed = default_rows(model)
    rejected = g.copy()
    rejected[model.n] = 0.5  # tau > 0
    unstable = p.copy()
    unstable[list(model.parameters).index("m_m")] = -2.2e-6  # negative inertia: the plant blows up
    cases = make_cases(model, b.spec, np.array([rejected, g]), np.array([p, unstable]), np.array([seed, seed], dtype=np.uint64))
    res = b.run(sim_config(model), cases, record=True)
    rows = [summarize(model, sim_config(model), m) for m in res.metrics]
    assert [r["status"] for r in rows] == ["eparam", "diverged"]
    assert rows[1]["ise"] is None and res.trace is not None and np.isnan(res.trace[0]).all()
    assert np.isnan(res.trace[1, -1]).all() and np.isfinite(res.trace[1, 0]).all()


# ------------------------------------------------------------------ the CLI


def test_grid_syntax() -> None:
    assert parse_grid("controller.tau=-0.15:0:0.05") == ("controller.tau", ["-0.15", "-0.10", "-0.05", "0.00"])
    assert parse_grid("controller.ell=100,200, 300") == ("controller.ell", ["100", "200", "300"])
    assert parse_grid("controller.K=[1, 4, 6, 4],[1,6,12,8]")[1] == ["[1, 4, 6, 4]", "[1,6,12,8]"]
    assert parse_grid("controller.ell=300:100:-100")[1] == ["300", "200", "100"]
    assert float(parse_grid("controller.tau=-0.15:0:0.05")[1][-1]) == 0.0  # not 2.8e-17


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_sweep_cli_writes_csv_and_heatmap(tmp_path: Path, capsys: pytest.CaptureFixture[str], batch: Callable) -> None:
    pytest.importorskip("matplotlib")
    out, png = tmp_path / "results.csv", tmp_path / "heat.png"
    args = ["sweep", str(SEA), "--grid", "controller.tau=-0.15:0:0.05", "--grid", "controller.ell=150,200",
            "--grid", "simulation.parameters.k=0.14,0.15", "--set", "simulation.duration=1.5"]
    assert main([*args, "--out", str(out)]) == 0
    rows = _csv(out)
    assert len(rows) == 4 * 2 * 2 and list(rows[0])[:4] == ["controller.tau", "controller.ell", "simulation.parameters.k", "status"]
    assert [r["controller.tau"] for r in rows[::4]] == ["-0.15", "-0.1", "-0.05", "0.0"]
    assert all(r["status"] == "ok" and float(r["ise"]) > 0 for r in rows)
    err = capsys.readouterr().err
    assert "16/16 runs" in err  # the progress bar
    # The row for tau = -0.1, ell = 200, k = 0.14 is the file's own run.
    model, b, _ = batch(SEA, ["simulation.duration=1.5"])
    own = summarize(model, sim_config(model), _c_run(model, b)[0])
    row = next(r for r in rows if r["controller.tau"] == "-0.1" and r["controller.ell"] == "200.0" and r["simulation.parameters.k"] == "0.14")
    assert float(row["ise"]) == own["ise"]
    # Two workers give the same file; a 2-D grid gives a heatmap.
    out2 = tmp_path / "jobs2.csv"
    assert main([*args, "--jobs", "2", "--out", str(out2)]) == 0
    assert out2.read_text() == out.read_text()
    assert main(["sweep", str(SEA), "--grid", "controller.tau=-0.1,0", "--grid", "controller.K[0]=0.5,1",
                 "--set", "simulation.duration=1.0", "--out", str(tmp_path / "k.csv"), "--plot", str(png)]) == 0
    assert png.stat().st_size > 1000


@pytest.mark.parametrize("args, message", [
    (["--grid", "controller.tau=0:0.1:0.05"], "controller.tau: must be in"),
    (["--grid", "controller.zeta=1,2"], "unknown key 'controller.zeta'"),
    (["--grid", "simulation.parameters.q=1"], "unknown parameter 'q'"),
    (["--grid", "controller.K=[1, 2]"], "controller.K: expected 4 values"),
    (["--grid", "controller.tau=-0.1:0:0"], "step must not be 0"),
    (["--grid", "controller.tau=-0.1", "--grid", "controller.tau=0"], "given twice"),
    (["--grid", "controller.u_limits[0]=0.5", "--grid", "controller.u_limits[1]=0.2"], "not admissible together"),
    (["--grid", "controller.tau=-0.1", "--plot", "x.png"], "needs exactly two --grid keys"),
    (["--grid", "controller.tau=-0.1", "--jobs", "0"], "--jobs: must be >= 1"),
    (["--grid", "controller.tau=-0.1", "--metric", "speed"], "--metric: must be one of"),
])
def test_sweep_bad_input_exits_2_with_one_line(args: list[str], message: str, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r.csv"
    assert main(["sweep", str(SEA), *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_sweep_heatmap_without_matplotlib(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    assert main(["sweep", str(SEA), "--grid", "controller.tau=-0.1,0", "--grid", "controller.ell=150,200",
                 "--plot", str(tmp_path / "h.png")]) == 2
    assert "needs matplotlib" in capsys.readouterr().err


def test_settling_metrics_of_a_setpoint(batch: Callable) -> None:
    """Overshoot and settling time come out of the C summaries for a set-point (compared above at 1e-12)."""
    model, b, _ = batch(*CONFIGS["sea_setpoint"])
    row = summarize(model, sim_config(model), _c_run(model, b)[0])
    settle, peak = row["settling_time"], row["u_peak"]
    assert row["overshoot_pct"] is not None and isinstance(settle, float) and isinstance(peak, float)
    assert 0 < settle < model.simulation.duration and math.isfinite(peak)


# ------------------------------------------------------------------ hostile grids: sized first, one line, fast

@pytest.mark.parametrize("grid, message", [
    (["controller.tau=sNaN:1:1"], "three finite numbers"),
    (["controller.tau=Infinity:0:1"], "three finite numbers"),
    (["controller.tau=0:1e999999999:1e-999999999"], "three finite numbers"),
    (["controller.tau=0:1e99999:1e-99999"], "at most 10000 per key"),
    (["controller.tau=1e400:0:-1"], "at most 10000 per key"),
    (["controller.tau=0:1:1:1"], "three finite numbers"),
    (["controller.tau=0:x:1"], "three finite numbers"),
    (["controller.tau=[1,2"], "unbalanced"),
    (["controller.ell=1:20000:1"], "at most 10000 per key"),
    (["controller.tau=-0.2:0:0.0001", "controller.ell=1:1000:0.5"], "sweep grid points: 3,999,999, over the limit"),
    (["controller.tau=\x1b[2J,\n"], "--grid controller.tau"),
])
def test_hostile_grids_fail_before_any_value_is_validated(grid: list[str], message: str, capsys, monkeypatch) -> None:
    import time

    import ftcgen.sim.sweep_grid as sweep_grid

    if "points" in message or "at most" in message:
        monkeypatch.setattr(sweep_grid, "build_axis", lambda *a: pytest.fail("a value was validated"))
    start = time.process_time()  # CPU time: not flaky on a loaded machine
    rc = main(["sweep", str(SEA), *[x for g in grid for x in ("--grid", g)]])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err[:-1].isprintable() and message in err, repr(err)
    assert err.startswith(f"{SEA}: ") and time.process_time() - start < 10


def test_each_distinct_value_is_validated_once(monkeypatch) -> None:
    import ftcgen.pipeline as pipeline
    import ftcgen.sim.sweep_grid as sweep_grid

    base, file = load_model(SEA), read_file(SEA)
    calls: list[object] = []
    real = pipeline.model_from_tree
    monkeypatch.setattr(pipeline, "model_from_tree", lambda *a: calls.append(a) or real(*a))
    grid = sweep_grid.build_grid(file, [], base, ["controller.tau=-0.1,-0.1,0,-0.1,0", "controller.ell=100,100"])
    assert len(calls) == 3 and len(grid.points) == 10
    assert grid.axes[0].labels == ("-0.1", "-0.1", "0.0", "-0.1", "0.0")


def test_jobs_are_capped_by_points_and_cpus() -> None:
    from ftcgen.sim.parallel import usable_cores
    from ftcgen.sim.sweep_run import worker_count

    cpus = usable_cores()  # the affinity mask, not every CPU of the machine
    assert worker_count(10**9, 3) == min(3, cpus)
    assert worker_count(10**9, 10**6) == cpus
    assert worker_count(4, 1) == 1


@pytest.mark.parametrize("args, message", [
    (["--limit", "sweep_steps=100000", "--grid", "controller.tau=-0.1,-0.05,0"], "RK4 steps of the sweep"),
    (["--set", "simulation.duration=1e4", "--grid", "controller.tau=-0.1,0"], "simulation.duration: RK4 steps of one run"),
    (["--grid", "controller.tau=-0.2:0:0.001", "--grid", "controller.ell=100,200", "--plot", "h.png"],
     "heatmap values per axis: 201, over the limit of 200"),
    (["--limit", "sweep_points=3", "--grid", "controller.tau=-0.1,-0.05", "--grid", "controller.ell=100,200"],
     "sweep grid points: 4"),
])
def test_sweep_budgets(args: list[str], message: str, capsys, monkeypatch) -> None:
    monkeypatch.setattr("ftcgen.sim.sweep_run.build_batch", lambda *a: pytest.fail("compiled before the budget check"))
    rc = main(["sweep", str(SEA), *args])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and message in err, err


def test_sweep_over_the_actuator_and_friction_scale(build: Callable) -> None:
    """input_gain, delay_ticks and disturbance_scale as grid keys: each point is the NumPy loop with the same --set."""
    from ftcgen.errors import reset_limits
    from ftcgen.sim.sweep_run import sweep

    reset_limits()  # a --limit of an earlier main() call stays set until the next one
    sets = ["simulation.duration=0.3", "simulation.substeps=16"]  # auto would resolve per point in the NumPy runs
    grid = ["simulation.input_gain=0.7,1", "simulation.delay_ticks=0,1", "simulation.disturbance_scale.dq_m=0.5,2"]
    result = sweep(read_file(SEA), grid, sets, progress=False)
    _, module = build(SEA, sets)
    ise = [row["ise"] for row in result.rows]
    assert len(set(ise)) == 8
    for point, row in zip(result.points, result.rows):
        values = [f"{a.key}={a.labels[i]}" for a, i in zip(result.axes, point)]
        model = load_model(SEA, [*sets, *values])
        want = trace_metrics(model, run(model, firmware_controller(model, module.new())))  # type: ignore[attr-defined]
        assert row["ise"] == pytest.approx(want["ise"], rel=1e-12), values


@pytest.mark.parametrize("overrides, grid", [
    (["simulation.duration=0.5"], ["sensors.cutoff_hz=0,50,200"]),
    (["simulation.duration=0.5", "controller.scalar=float", "sensors.cutoff_hz={q_l: 50, q_m: 0}"],
     ["sensors.cutoff_hz.q_m=0,120", "controller.tau=-0.1,0"]),
    (["simulation.duration=0.5", *LEVANT, "simulation.quantize={q_l: 1.534e-3, q_m: 7.67e-4}"],
     ["sensors.lipschitz.q_l=30,1000,30000"]),  # quantised: L acts outside the boundary layer only
], ids=["difference", "difference-float-per-state", "levant-per-state"])
def test_estimator_settings_sweep_is_the_numpy_loop_with_the_same_set(overrides: list[str], grid: list[str],
                                                                     batch: Callable, build: Callable) -> None:
    """One build; each point's cutoff_hz / lipschitz goes through _set_params: bit for bit the NumPy closed loop
    of a controller generated with that value via --set (its default)."""
    from ftcgen.sim.sweep_grid import build_grid, point_label

    model, b, _ = batch(SEA, overrides)
    g = build_grid(read_file(SEA), overrides, model, grid)
    assert b.spec.n_gains == model.n + 4 + 2
    gains, plant, seeds = g.rows(model)
    cases = make_cases(model, b.spec, gains, plant, seeds)
    result = b.run(sim_config(model), cases, record=True)
    assert result.trace is not None
    traces = []
    for j, point in enumerate(g.points):
        sets = [_as_set(model, a.key, a.labels[i]) for a, i in zip(g.axes, point)]
        want_model, module = build(SEA, [*overrides, *sets])
        ref = run(want_model, firmware_controller(want_model, module.new()))  # type: ignore[attr-defined]
        assert module.new().default_params()["tuning"] == list(gains[j, model.n + 4:]), point_label(g.axes, point)
        _assert_identical(want_model, result.trace[j], ref)
        _assert_metrics(want_model, result.metrics[j], ref)
        traces.append(result.trace[j][:, 2 * model.n])
    assert len({t.tobytes() for t in traces}) == len(traces)  # every setting changed the run


def _as_set(model: Model, key: str, label: str) -> str:
    """The --set of one grid value as a user writes it; a per-state key names every state's value."""
    field, _, state = key.removeprefix("sensors.").partition(".")
    if not key.startswith("sensors.") or not state:
        return f"{key}={label}"
    assert model.sensors is not None
    entries = {**model.sensors.tuning, state: float(label)}
    return f"sensors.{field}={{{', '.join(f'{s}: {v!r}' for s, v in entries.items())}}}"


@pytest.mark.parametrize("overrides, grid, message", [
    ([], "sensors.lipschitz=100", "belongs to the other estimator; sensors.estimator is difference"),
    (["sensors=null", *SENSORS_SEA[:2]], "sensors.cutoff_hz=10", "the model has no sensors: section"),
    ([], "sensors.cutoff_hz.dq_l=10", "'dq_l' is not a differentiated state; one of q_l, q_m"),
    ([], "sensors.cutoff_hz=10,500", "sensors.cutoff_hz: must be below the Nyquist rate"),
    ([], "sensors.cutoff_hz.q_m=-1", "sensors.cutoff_hz.q_m: must be >= 0"),
    (LEVANT, "sensors.lipschitz=0", "sensors.lipschitz: must be > 0"),
    (["controller.scalar=float"], "sensors.cutoff_hz=499.99999999", "sensors.cutoff_hz: the C's _set_params would refuse"),
])
def test_estimator_setting_keys_are_validated_before_any_run(overrides: list[str], grid: str, message: str,
                                                             capsys, monkeypatch) -> None:
    monkeypatch.setattr("ftcgen.sim.sweep_run.build_batch", lambda *a: pytest.fail("compiled before validation"))
    rc = main(["sweep", str(SEA), *(x for o in overrides for x in ("--set", o)), "--grid", grid])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and message in err, err
