"""`ftcgen montecarlo` on a real Dask cluster, and its parts.

The cluster is real: ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1
(free ports, torn down after). The same Monte Carlo through ``tcp://``, through a
one-worker ``LocalCluster``, through the process pool (dask "missing") and through the
in-process batch runner must give bit-identical metrics (NaN = NaN): every run's
arithmetic depends on its row alone, and sample i's row on ``default_rng([S, i])``
alone. A worker killed mid-run (SIGKILL) must not change the result either.
The model is the SEA with measurement noise (so the per-sample noise seeds matter),
0.2 s per run.
"""

from __future__ import annotations

import contextlib
import json
import math
import shlex
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest

from conftest import ROOT
from ftcgen.pipeline import read_file
from ftcgen.cli import main
from ftcgen.codegen.lower_plant import SIM_METRICS
from ftcgen.errors import InputError
from ftcgen.sim import montecarlo_run
from ftcgen.sim.batch import build_batch, make_cases
from ftcgen.sim.montecarlo_report import columns, montecarlo, summary, wilson
from ftcgen.sim.montecarlo_spec import draw, parse_dist, plan, yaml_number
from ftcgen.pipeline import load_model
from ftcgen.sim.closedloop import run
from ftcgen.sim.estimators import firmware_controller
from ftcgen.sim.simulate import trace_metrics

distributed = pytest.importorskip("distributed")

SEA = ROOT / "sea.yaml"
SHORT = ["simulation.duration=0.2"]
NOISY = [*SHORT, "simulation.noise={q_l: 1.0e-4, q_m: 1.0e-4}"]
VARY = ["simulation.parameters.*=rel(0.2)", "controller.tau=uniform(-0.15, 0)", "controller.ell=loguniform(150, 250)"]
SAMPLES = 24


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def dask_cluster(tmp: Path, workers: int = 2) -> Iterator[tuple[str, list[subprocess.Popen]]]:
    """``dask scheduler`` + ``workers`` x ``dask worker --no-nanny`` (a killed one stays dead)."""
    dask = str(Path(sys.executable).parent / "dask")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    log = open(tmp / "dask.log", "wb")
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              stdout=log, stderr=log)]
    try:
        for k in range(workers):
            procs.append(subprocess.Popen(
                [dask, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1",
                 "--name", f"w{k}", "--local-directory", str(tmp / f"w{k}")], stdout=log, stderr=log))
        with distributed.Client(address, timeout="60s") as client:
            client.wait_for_workers(workers, timeout=120)
        yield address, procs[1:]
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        log.close()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    with dask_cluster(tmp_path_factory.mktemp("dask")) as (address, _):
        yield address


def _in_process(vary: list[str], sets: list[str], samples: int, seed: int, tmp: Path,
                exact_all: bool = False) -> np.ndarray:
    """The reference: the same plan's rows through one Batch.run in this process."""
    p = plan(read_file(SEA), vary, samples, seed, sets)
    batch = build_batch(p.model, tmp)
    return batch.run(p.config, make_cases(p.model, batch.spec, *p.rows(), exact_all=exact_all)).metrics


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=True))


# ------------------------------------------------------------------ the cluster


def test_tcp_cluster_matches_local_pool_and_in_process(cluster: str, tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    ref = _in_process(VARY, NOISY, SAMPLES, 7, tmp_path / "ref")
    assert np.all(ref[:, SIM_METRICS.index("status")] == 0)
    remote = montecarlo(read_file(SEA), VARY, SAMPLES, 7, NOISY, scheduler=cluster, chunk=5, progress=False)
    assert remote.outcome.done.all() and not remote.outcome.partial
    assert _same(remote.outcome.metrics, ref)
    local = montecarlo(read_file(SEA), VARY, SAMPLES, 7, NOISY, scheduler="local", workers=1, progress=False)
    assert _same(local.outcome.metrics, ref)
    rerun = montecarlo(read_file(SEA), VARY, SAMPLES, 7, NOISY, scheduler=cluster, chunk=SAMPLES, progress=False)
    assert _same(rerun.outcome.metrics, ref)
    # Without dask, --scheduler local runs the same tasks on a process pool, saying so once.
    monkeypatch.setattr(montecarlo_run, "have_dask", lambda: False)
    capsys.readouterr()
    pool = montecarlo(read_file(SEA), VARY, SAMPLES, 7, NOISY, scheduler="local", workers=2, chunk=7, progress=False)
    assert _same(pool.outcome.metrics, ref)
    # sea.yaml's 10 substeps are below the stiffness guard's bound: its own warning line (test_stiffness.py)
    err = [line for line in capsys.readouterr().err.strip().splitlines() if "simulation.substeps" not in line]
    assert len(err) == 1 and "dask is not installed" in err[0]
    # Noise matters: another seed gives other noise seeds and other metrics.
    other = _in_process(VARY, NOISY, SAMPLES, 8, tmp_path / "other")
    assert not _same(other, ref)


def test_killed_worker_is_recomputed(tmp_path: Path) -> None:
    """SIGKILL one of two workers while it runs a chunk: the chunks it held run again on the other."""
    sets = ["simulation.duration=1.0"]
    samples = 160
    ref = _in_process(VARY, sets, samples, 3, tmp_path / "ref")
    with dask_cluster(tmp_path) as (address, workers), distributed.Client(address, timeout="30s") as watcher:
        victim = workers[0]
        name_of = {a: w["name"] for a, w in watcher.scheduler_info()["workers"].items()}
        held: list[int] = []

        def kill_while_busy(done: int) -> None:
            if victim.poll() is not None:
                return
            busy = [len(keys) for a, keys in watcher.processing().items() if name_of.get(a) == "w0"]
            if busy and busy[0] > 0:  # the victim holds at least one chunk right now
                held.append(busy[0])
                victim.send_signal(signal.SIGKILL)
                victim.wait(timeout=20)

        result = montecarlo(read_file(SEA), VARY, samples, 3, sets, scheduler=address, chunk=2, progress=False,
                            on_chunk=kill_while_busy)
        assert victim.returncode == -signal.SIGKILL and held and held[0] >= 1
        assert [w["name"] for w in watcher.scheduler_info()["workers"].values()] == ["w1"]
    assert result.outcome.done.all() and not result.outcome.partial
    assert _same(result.outcome.metrics, ref)


def test_exact_plant_reproduces_with_simulate(cluster: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--exact-plant: the worst run's --set line under `ftcgen simulate` gives the same ISE (to summation order)."""
    vary = ["simulation.parameters.k=rel(0.2)", "controller.tau=uniform(-0.15, 0)"]
    result = montecarlo(read_file(SEA), vary, 6, 1, SHORT, scheduler=cluster, exact_plant=True, progress=False)
    assert _same(result.outcome.metrics, _in_process(vary, SHORT, 6, 1, tmp_path, exact_all=True))
    worst = summary(result)["designs"][0]["metrics"]["ise"]["worst"]
    argv = worst["reproduce"].split()
    assert argv[:3] == ["ftcgen", "simulate", str(SEA)]
    capsys.readouterr()
    out = tmp_path / "worst.json"
    assert main([*argv[1:], "--json", str(out)]) == 0  # the printed table has 6 digits, the JSON all of them
    ise = json.loads(out.read_text())["metrics"]["ise"]
    assert math.isclose(ise, worst["value"], rel_tol=1e-12)


def test_interrupt_keeps_what_finished(cluster: str) -> None:
    def interrupt(done: int) -> None:
        raise KeyboardInterrupt

    result = montecarlo(read_file(SEA), VARY, 40, 0, SHORT, scheduler=cluster, chunk=4, progress=False, on_chunk=interrupt)
    o = result.outcome
    assert o.partial and o.signum == signal.SIGINT and 0 < o.done.sum() < 40
    assert summary(result)["partial"] is True
    assert len(columns(result)["sample"]) == int(o.done.sum())
    assert np.isnan(o.metrics[~o.done]).all()


def test_ctrl_c_writes_what_finished_marked_partial(tmp_path: Path) -> None:
    """SIGINT to the whole process group, as Ctrl-C in a terminal: exit 130, partial results, no worker traceback."""
    js, out, err = tmp_path / "s.json", tmp_path / "runs.csv", tmp_path / "err.txt"
    samples = 40_000
    with open(err, "wb") as stderr:
        proc = subprocess.Popen([str(Path(sys.executable).parent / "ftcgen"), "montecarlo", str(SEA), "--samples",
                                 str(samples), "--vary", "simulation.parameters.k=rel(0.2)", "--workers", "2",
                                 "--chunk", "20", "--set", "simulation.duration=1.0", "--json", str(js), "--out", str(out)],
                                stdout=subprocess.DEVNULL, stderr=stderr, start_new_session=True)
        deadline = time.monotonic() + 180
        while b"run/s" not in err.read_bytes() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(2.0)
        os.killpg(proc.pid, signal.SIGINT)
        rc = proc.wait(timeout=120)
    text = err.read_text(errors="replace")
    assert rc == 128 + signal.SIGINT, text[-2000:]
    assert "Traceback" not in text
    data = json.loads(js.read_text())
    assert data["partial"] is True and data["finished"] < samples
    assert len(out.read_text().splitlines()) == data["finished"] + 1


def test_cli_outputs_grid_and_fail_if(cluster: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, js, png = tmp_path / "runs.csv", tmp_path / "s.json", tmp_path / "h.png"
    rc = main(["montecarlo", str(SEA), "--samples", "5", "--vary", "simulation.parameters.k=rel(0.3)",
               "--grid", "controller.tau=-0.1,0", "--grid", "controller.ell=150,200", "--scheduler", cluster,
               "--fail-if", "ise>1e-6", "--out", str(out), "--json", str(js), "--plot", str(png), "--set", SHORT[0]])
    data = json.loads(js.read_text())
    assert rc == (1 if any(d["failures"] for d in data["designs"]) else 0)
    assert data["runs"] == data["finished"] == 20 and len(data["designs"]) == 4 and not data["partial"]
    assert {d["point"]["controller.ell"] for d in data["designs"]} == {"150.0", "200.0"}
    lines = out.read_text().splitlines()
    assert lines[0].split(",")[:4] == ["controller.tau", "controller.ell", "sample", "simulation.parameters.k"]
    assert len(lines) == 21 and "failed" in lines[0]
    assert png.exists() and (tmp_path / "h_failures.png").exists()
    assert "failures" in capsys.readouterr().out
    pq = pytest.importorskip("pyarrow.parquet")
    parquet = tmp_path / "runs.parquet"
    assert main(["montecarlo", str(SEA), "--samples", "3", "--vary", "controller.tau=uniform(-0.1, 0)",
                 "--scheduler", cluster, "--out", str(parquet), "--set", SHORT[0]]) == 0
    table = pq.read_table(parquet).to_pydict()
    assert table["sample"] == [0, 1, 2] and len(table["ise"]) == 3


def test_sweep_scheduler_matches_sweep(cluster: str, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["sweep", str(SEA), "--grid", "controller.tau=-0.1,0", "--grid", "simulation.parameters.k=0.13,0.15",
            "--set", SHORT[0]]
    rc = main(argv)  # 0.2 s runs: a point may not have converged yet (verdict offset, exit 1); the same on Dask
    assert rc in (0, 1)
    plain = capsys.readouterr().out
    assert main([*argv, "--scheduler", cluster]) == rc
    assert capsys.readouterr().out == plain


def test_bench_keys_vary_per_run_and_match_numpy(cluster: str, tmp_path: Path, build) -> None:
    """Input gain, bias, friction scale drawn per sample, delay on a --grid: each run is the NumPy loop with
    the same values set by --set (its reproduce line), and every run differs."""
    vary = ["simulation.input_gain=uniform(0.7, 1.3)", "simulation.input_bias=normal(0, 1e-3)",
            "simulation.disturbance_scale.dq_m=uniform(0, 2)"]
    grid = ["simulation.delay_ticks=0,2"]
    result = montecarlo(read_file(SEA), vary, 3, 4, SHORT, grid=grid, scheduler=cluster, exact_plant=True, progress=False)
    p = plan(read_file(SEA), vary, 3, 4, SHORT, grid)
    batch = build_batch(p.model, tmp_path)
    assert _same(result.outcome.metrics, batch.run(p.config, make_cases(p.model, batch.spec, *p.rows(),
                                                                         exact_all=True)).metrics)
    _, module = build(SEA, SHORT)
    ise = result.outcome.metrics[:, SIM_METRICS.index("ise")]
    assert len(set(ise.tolist())) == p.runs
    for r in range(p.runs):
        argv = shlex.split(p.reproduce(r))
        sets = [argv[i + 1] for i, a in enumerate(argv) if a == "--set"]
        assert any(s.startswith("simulation.disturbance_scale.dq_m=") for s in sets)
        model = load_model(SEA, sets)
        assert model.simulation.delay_ticks == (0 if r < 3 else 2)
        want = trace_metrics(model, run(model, firmware_controller(model, module.new())))["ise"]
        assert math.isclose(ise[r], want, rel_tol=1e-12), (r, sets)


def test_noise_level_varies_per_run(cluster: str, tmp_path: Path) -> None:
    """A noise level drawn per sample on a noise-free file: bit-identical to the in-process runner, and it matters."""
    vary = ["simulation.noise.q_l=uniform(0, 2e-4)", "simulation.noise.q_m=loguniform(1e-6, 1e-4)"]
    remote = montecarlo(read_file(SEA), vary, 8, 2, SHORT, scheduler=cluster, chunk=3, progress=False)
    ref = _in_process(vary, SHORT, 8, 2, tmp_path)
    assert _same(remote.outcome.metrics, ref)
    quiet = _in_process(["controller.tau=normal(-0.1, 0)"], SHORT, 1, 0, tmp_path / "q")
    ise = ref[:, SIM_METRICS.index("ise")]
    assert len(set(ise.tolist())) == 8 and not np.any(ise == quiet[0, SIM_METRICS.index("ise")])
    assert "simulation.seed=" in plan(read_file(SEA), vary, 8, 2, SHORT).reproduce(0)
    assert columns(remote)["noise_seed"] == [int(s) for s in plan(read_file(SEA), vary, 8, 2, SHORT).noise_seeds]


# ------------------------------------------------------------------ the parts


def test_dist_parser() -> None:
    assert parse_dist("normal(0.1, 2e-3)", "x").args == (0.1, 2e-3)
    assert parse_dist(" uniform ( -1 , sqrt(4) ) ", "x").args == (-1.0, 2.0)
    assert parse_dist("loguniform(1e-3, 1)", "x").kind == "loguniform"
    assert parse_dist("rel(0.2)", "x").support(5.0) == (4.0, 6.0)
    for bad, why in (("gauss(0, 1)", "expected normal"), ("normal(0)", "takes 2"), ("uniform(1, 1)", "lo must be < hi"),
                     ("normal(0, -1)", "sd must be >= 0"), ("loguniform(0, 1)", "lo must be > 0"),
                     ("rel(0)", "p must be > 0"), ("uniform(0, x)", "x"), ("uniform(0, inf)", "non-finite|unknown|expected")):
        with pytest.raises(InputError, match=why):
            parse_dist(bad, "--vary k")


def test_samples_do_not_depend_on_partitioning() -> None:
    p = plan(read_file(SEA), VARY, 50, 11, SHORT)
    values, seeds = draw(p.varied, 11, 0, 50)
    assert np.array_equal(values, p.values) and np.array_equal(seeds, p.noise_seeds)
    for a, b in ((0, 1), (17, 33), (49, 50)):
        v, s = draw(p.varied, 11, a, b)
        assert np.array_equal(v, values[a:b]) and np.array_equal(s, seeds[a:b])
    rng = np.random.default_rng([11, 17])
    assert int(rng.integers(0, 2**64, dtype=np.uint64)) == int(seeds[17])
    k = [v.key for v in p.varied]
    assert k[:5] == [f"simulation.parameters.{n}" for n in ("m_m", "m_l", "k", "b_m", "b_l")]
    assert np.all(np.abs(values[:, 2] / 0.14 - 1) <= 0.2) and np.all((values[:, 5] >= -0.15) & (values[:, 5] < 0))


def test_wilson_interval() -> None:
    lo, hi = wilson(5, 10)
    assert math.isclose(lo, 0.2365931, rel_tol=1e-6) and math.isclose(hi, 0.7634069, rel_tol=1e-6)
    assert wilson(0, 10) == (0.0, pytest.approx(3.8414588 / 13.8414588))
    assert wilson(10, 10) == (pytest.approx(10 / 13.8414588), 1.0)
    assert wilson(0, 0) == (0.0, 1.0)
    lo, hi = wilson(12, 10_000)
    assert lo < 12e-4 < hi and math.isclose(lo, 6.865e-4, rel_tol=1e-3)


def test_reproduce_line_and_yaml_numbers() -> None:
    assert yaml_number(1e-06) == "1.0e-06" and yaml_number(0.1) == "0.1" and yaml_number(-math.inf) == "-.inf"
    p = plan(read_file(SEA), ["controller.K[1]=rel(0.01)", "simulation.parameters.k=rel(0.1)"], 3, 2, SHORT)
    line = p.reproduce(2)
    assert line.startswith(f"ftcgen simulate {SEA} --set simulation.duration=0.2 --set 'controller.K=[")
    assert "controller.poles=null" in line and f"simulation.parameters.k={yaml_number(p.values[2, 1])}" in line


@pytest.mark.parametrize("args, message", [
    (["--vary", "controller.tau=uniform(-0.3, 0)"], "--vary controller.tau: uniform(-0.3, 0.0): its support reaches -0.3"),
    (["--vary", "controller.tau=normal(-0.1, 0.5)"], "--vary controller.tau: normal(-0.1, 0.5): sample"),
    (["--vary", "simulation.noise.q_l=rel(0.1)"], "rel(p) is relative to the file's value, which is 0"),
    (["--vary", "simulation.noise.q_z=uniform(0, 1)"], "unknown state 'q_z'"),
    (["--vary", "simulation.noise.q_l=uniform(-1e-4, 1e-4)"], "simulation.noise.q_l: must be >= 0"),
    (["--vary", "simulation.disturbance.dq_m=rel(0.1)"], "vary its multiplier simulation.disturbance_scale.<state>"),
    (["--vary", "simulation.disturbance_scale.q_l=rel(0.1)"], "no simulation.disturbance.q_l term to scale"),
    (["--vary", "simulation.delay_ticks=uniform(0, 3)"], "takes whole numbers, which no DIST draws; run them as designs: --grid simulation.delay_ticks=0,1,2"),
    (["--vary", "simulation.substeps=uniform(10, 20)"], "cannot vary per run"),
    (["--vary", "controller.K=rel(0.1)"], "one number per key"),
    (["--vary", "simulation.parameters.zz=rel(0.1)"], "unknown parameter 'zz'"),
    (["--vary", "controller.tau=rel(0.1)", "--vary", "controller.tau=rel(0.2)"], "given twice"),
    (["--vary", "controller.tau=rel(0.1)", "--grid", "controller.tau=-0.1,0"], "overlaps --grid controller.tau"),
    (["--vary", "controller.tau=rel(0.1)", "--fail-if", "ise=>1"], "--fail-if: expected METRIC>NUMBER"),
    (["--vary", "controller.tau=rel(0.1)", "--fail-if", "settling_time>1"], "set-point reference only"),
    (["--vary", "controller.tau=rel(0.1)", "--scheduler", "udp://x:1"], "expected local or tcp://HOST:PORT"),
    (["--vary", "controller.tau=rel(0.1)", "--out", "x.txt"], "must end in .csv or .parquet"),
    (["--vary", "controller.tau=rel(0.1)", "--samples", "0"], "--samples: must be >= 1"),
    (["--vary", "controller.tau=rel(0.1)", "--workers", "0"], "--workers: must be >= 1"),
])
def test_bad_input_is_one_line_exit_2(args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["montecarlo", str(SEA), *args] + ([] if "--samples" in args else ["--samples", "10"])
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and err[0].startswith(str(SEA)), err
    assert captured.out == ""


def test_no_worker_ever_gets_a_shared_object(tmp_path: Path) -> None:
    """A task carries the C source; the worker compiles it once per process (cache by digest)."""
    p = plan(read_file(SEA), ["controller.tau=uniform(-0.1, 0)"], 4, 0, SHORT)
    source = build_batch(p.model, tmp_path).source
    assert source is not None and not source.spec.so_path
    montecarlo_run._BUILT.clear()
    first = montecarlo_run.worker_batch(source)
    assert montecarlo_run.worker_batch(source) is first and len(montecarlo_run._BUILT) == 1
    start, metrics = montecarlo_run.run_chunk(source, p.config, p.model, 2, p.rows(2, 4), False)
    assert start == 2 and metrics.shape == (2, len(SIM_METRICS))
    assert not Path(first.spec.so_path).exists()  # built in a scratch directory, removed once loaded
    other = build_batch(p.model, tmp_path / "o0", opt="-O0").source  # the digest covers the flags too
    assert other is not None and other.digest != source.digest


LEVANT_Q = ["sensors.estimator=levant", "sensors.cutoff_hz=null", "sensors.lipschitz={q_l: 1000, q_m: 10000}",
            "simulation.quantize={q_l: 1.534e-3, q_m: 7.67e-4}"]


@pytest.mark.parametrize("sets, vary, grid", [
    (SHORT, ["sensors.cutoff_hz.q_l=uniform(0, 300)"], ["sensors.cutoff_hz.q_m=0,100"]),
    ([*SHORT, *LEVANT_Q], ["sensors.lipschitz=loguniform(30, 30000)"], []),  # one draw for both states
], ids=["difference-per-state", "levant-both"])
def test_estimator_settings_vary_per_run_and_match_numpy(sets: list[str], vary: list[str], grid: list[str],
                                                         tmp_path: Path, build) -> None:
    """cutoff_hz / lipschitz drawn per sample (and on a --grid): one build, _set_params per run; each run is
    bit for bit the NumPy loop of the controller its reproduce line generates."""
    p = plan(read_file(SEA), vary, 3, 7, sets, grid)
    batch = build_batch(p.model, tmp_path)
    gains, plant, seeds = p.rows()
    result = batch.run(p.config, make_cases(p.model, batch.spec, gains, plant, seeds), record=True)
    assert result.trace is not None
    n = p.model.n
    assert len({tuple(g[n + 4:]) for g in gains}) == p.runs  # every run has its own settings
    if not grid:
        assert all(g[n + 4] == g[n + 5] for g in gains)  # sensors.lipschitz: the same L for each state
    for r in range(p.runs):
        argv = shlex.split(p.reproduce(r))
        overrides = [argv[i + 1] for i, a in enumerate(argv) if a == "--set"]
        model, module = build(SEA, overrides)
        assert model.sensors is not None and list(model.sensors.values(model.states)) == list(gains[r, n + 4:])
        ref = run(model, firmware_controller(model, module.new()))
        for got, want in ((result.trace[r][:, :n], ref.x), (result.trace[r][:, 2 * n], ref.u)):
            assert np.array_equal(got, want), (r, overrides)
        want = trace_metrics(model, ref)["ise"]
        assert math.isclose(result.metrics[r, SIM_METRICS.index("ise")], want, rel_tol=1e-12), (r, overrides)


@pytest.mark.parametrize("args, message", [
    (["--vary", "sensors.cutoff_hz=uniform(0, 600)"],
     "uniform(0.0, 600.0): its support reaches 600.0, which the file refuses (sensors.cutoff_hz: must be below"),
    (["--set", "sensors.cutoff_hz={q_l: 50, q_m: 0}", "--vary", "sensors.cutoff_hz=rel(0.1)"],
     "rel(p): the file's values differ per state; vary sensors.cutoff_hz.<state> instead"),
    (["--vary", "sensors.lipschitz=rel(0.1)"], "belongs to the other estimator"),
    (["--vary", "sensors.cutoff_hz.q_l=rel(0.1)", "--grid", "sensors.cutoff_hz=0,10"], "overlaps --grid sensors.cutoff_hz"),
    (["--set", "sensors.estimator=levant", "--set", "sensors.cutoff_hz=null", "--set", "sensors.lipschitz=100",
      "--vary", "sensors.lipschitz.q_m=uniform(-1, 10)"], "which the file refuses (sensors.lipschitz.q_m: must be > 0"),
])
def test_bad_estimator_setting_is_one_line_exit_2(args: list[str], message: str,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["montecarlo", str(SEA), "--samples", "4", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


@pytest.mark.parametrize("runs, workers", [(4000, 2), (20000, 2), (10000, 3), (100000, 8), (999, 4)])
def test_chunks_come_in_whole_rounds_of_the_workers(runs: int, workers: int) -> None:
    """No worker runs one chunk more than the others while they idle (the 2-worker speedup)."""
    from ftcgen.sim.montecarlo_run import STEPS_PER_CHUNK, chunk_size

    steps = 4000 * 16  # the SEA: 4 s at 1 kHz, 16 substeps
    size = chunk_size(runs, workers, steps)
    count = math.ceil(runs / size)
    assert count % workers == 0 and count >= 4 * workers
    assert size <= max(1, STEPS_PER_CHUNK // steps)  # still about a second of C at most
    assert runs - (count - 1) * size > 0  # the last chunk is not empty
