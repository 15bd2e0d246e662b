"""The verdict of every closed-loop run (ftcgen.sim.verdict, docs/verdicts.md).

Each verdict is reached by a real model through the CLI (exit code, the first printed
line, the JSON), the C batch's reductions give the NumPy trace's verdict on the same
run, and the classifier's properties hold on synthetic traces.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from conftest import ROOT
from ftcgen.cli import main
from ftcgen.codegen.lower_plant import SIM_METRICS
from ftcgen.model import VerdictThresholds
from ftcgen.pipeline import load_model
from ftcgen.sim.excursion import state_bounds
from ftcgen.sim.batch import build_batch, default_rows, make_cases, row_judgement, sim_config
from ftcgen.sim.metrics import tail_samples
from ftcgen.sim.simulate import run_judgement, simulate_run
from ftcgen.sim.stiffness import resolve
from ftcgen.sim.verdict import Verdict, at_limit, count_swings, judge, judge_signals, reference_size, tolerance_of

SEA = ROOT / "sea.yaml"
DI = ROOT / "examples" / "double_integrator.yaml"
# The pendulum: poles at -966 +- 558j with a +-2 actuator (design --bandwidth max picked them).
PENDULUM = """\
name: pendulum
description: a pendulum whose loop is faster than its actuator
parameters: {g: 9.81, L: 0.5, b: 0.1, m: 1.0}
states: [th, om]
input: u
dynamics:
  th: om
  om: -g/L*sin(th) - b*om + u/(m*L**2)
reference: 0.2
controller:
  coordinates: chain
  closed_loop_poles: [[-966, 558], [-966, -558]]
  tau: -0.1
  ell: 1
  rate_hz: 1000
  u_limits: [-2, 2]
simulation:
  duration: 2.0
"""


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("pendulum") / "pendulum.yaml"
    path.write_text(PENDULUM)
    return path


def _simulate(path: Path, sets: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, dict]:
    out = tmp_path / "run.json"
    rc = main(["simulate", str(path), "--json", str(out), *(x for s in sets for x in ("--set", s))])
    captured = capsys.readouterr()
    data = json.loads(out.read_text())
    verdict = data["verdict"]
    assert captured.out.splitlines()[0] == f"verdict: {verdict['verdict']} ({verdict['reason']})"
    if verdict["verdict"] == "ok":
        assert rc == 0 and captured.err == ""
    else:  # exit 1 and one line that says which verdict and why
        assert rc == 1 and captured.err.count("\n") == 1, captured.err
        assert f"simulate: verdict {verdict['verdict']}: {verdict['reason']}" in captured.err
    return rc, data


# ---------------------------------------------------------------- each verdict, through the CLI

@pytest.mark.parametrize("path, sets, expected, needle", [
    # the actuator's sign flipped: q_l runs away, finite; the whole-run state bound says so first
    (SEA, ["simulation.input_gain=-1", "simulation.duration=1"], "diverged", "q_l left its bound"),
    (SEA, ["reference=0.5", "controller.rate_hz=100", "sensors=null", "controller.u_limits=null"], "diverged",
     "q_l left its bound"),  # a rate too low: overshoot 1.7e4 %, still finite
    # exp(1000 t) overflows within the run and is refused when the file is read; exp(100 t) reaches 5e34
    (SEA, ["reference=exp(100*t)", "simulation.duration=0.8"], "limit-cycle", "u at a limit"),
    (SEA, ["reference=exp(100*t)", "simulation.duration=0.8", "controller.u_limits=null"], "offset", "> tolerance 1e+33"),
    (SEA, ["controller.law=pd", "controller.kp=1e6", "controller.kd=1e3", "controller.u_limits=null",
           "controller.rate_hz=20", "sensors=null"], "diverged", "the true state is not finite"),
    (SEA, ["simulation.x0=[1e300, 0, 0, 0]", "simulation.duration=0.5"], "limit-cycle", "u at a limit"),
    (DI, ["simulation.input_bias=5"], "offset", "> tolerance"),  # the finite-time law has no integrator
    (DI, [], "ok", "<= tolerance"),
], ids=["input-gain-flipped", "rate-too-low", "exp-reference", "exp-reference-unlimited", "state-overflows", "x0-1e300",
        "bias", "ok"])
def test_each_verdict_through_the_cli(path: Path, sets: list[str], expected: str, needle: str, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    _, data = _simulate(path, sets, tmp_path, capsys)
    assert data["verdict"]["verdict"] == expected and needle in data["verdict"]["reason"], data["verdict"]


def test_a_reference_that_overflows_in_the_run_is_refused_before_it(capsys: pytest.CaptureFixture[str]) -> None:
    # exp(1000 t) leaves the doubles inside 0.8 s: no C value along the run, so the file is refused (exit 2)
    # at load (docs/model-values.md), before any run could be judged
    assert main(["simulate", str(SEA), "--set", "reference=exp(1000*t)", "--set", "simulation.duration=0.8"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "reference: its derivative of order 4 is not a finite real number at t = 0.683 s" in err, err


def test_the_pendulum_faster_than_its_actuator_is_a_limit_cycle(pendulum: Path, tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    _, data = _simulate(pendulum, [], tmp_path, capsys)
    assert data["verdict"]["verdict"] == "limit-cycle"
    tail = np.array(data["u"][-tail_samples(len(data["u"])):])
    assert np.all(np.abs(tail) == 2.0) and {-2.0, 2.0} <= set(tail.tolist())  # bang-bang: pinned at both limits
    # without the limits the loop is still too fast for 1 kHz: e swings instead
    _, free = _simulate(pendulum, ["controller.u_limits=null"], tmp_path, capsys)
    assert free["verdict"]["verdict"] == "limit-cycle" and "reverses" in free["verdict"]["reason"]


def test_a_stricter_tolerance_from_the_file_turns_ok_into_offset(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _, data = _simulate(DI, ["simulation.input_bias=0.2"], tmp_path, capsys)
    peak = float(data["verdict"]["reason"].split("|e| ")[1].split()[0])
    assert data["verdict"]["verdict"] == "ok"
    _, strict = _simulate(DI, ["simulation.input_bias=0.2", f"simulation.tolerance={peak / 2}"], tmp_path, capsys)
    assert strict["verdict"]["verdict"] == "offset"


@pytest.mark.parametrize("key, value, problem", [
    ("tolerance", "0", "must be > 0"), ("tolerance_pct", "-1", "must be > 0"), ("diverge_factor", "0.5", "must be >= 1"),
    ("limit_fraction", "1.5", "must be <= 1"), ("swings", "0", "a whole number in 1.."), ("tolerance", ".inf", "non-finite"),
])
def test_bad_thresholds_are_one_line(key: str, value: str, problem: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", str(DI), "--set", f"simulation.{key}={value}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"simulation.{key}: " in err and problem in err, err


# ---------------------------------------------------------------- the C batch judges a run as the trace does

@pytest.mark.parametrize("case", ["pendulum", "pendulum-free", "flipped", "ok", "exp"])
def test_batch_reductions_give_the_traces_verdict(case: str, pendulum: Path, tmp_path: Path) -> None:
    path, sets = {"pendulum": (pendulum, []), "pendulum-free": (pendulum, ["controller.u_limits=null"]),
                  "flipped": (SEA, ["simulation.input_gain=-1", "simulation.duration=0.5"]),
                  "ok": (DI, []), "exp": (SEA, ["reference=exp(100*t)", "simulation.duration=0.8", "controller.u_limits=null"])}[case]
    model, _ = resolve(load_model(path, sets))
    trace, _ = simulate_run(model)
    want = run_judgement(model, trace)
    batch = build_batch(model, tmp_path)
    g, p, seed = default_rows(model)
    config = sim_config(model)
    row = batch.run(config, make_cases(model, batch.spec, g[None], p[None], np.array([seed], dtype=np.uint64))).metrics[0]
    got = row_judgement(model, config, row)
    assert got.verdict is want.verdict
    if want.verdict is Verdict.DIVERGED and "not finite" in want.reason:
        return  # the C stops the run too; its counters are not written
    assert got.reason == want.reason
    m = tail_samples(len(trace.t))
    e = trace.xstar[-m:, 0] - trace.y[-m:]
    tol = tolerance_of(model.simulation.verdict, reference_size(trace.xstar[:, 0], float(trace.xstar[0, 0] - trace.y[0])))
    assert row[SIM_METRICS.index("at_limit")] == int(np.sum(at_limit(trace.u[-m:], trace.u_limits)))
    assert row[SIM_METRICS.index("swings")] == count_swings(e, 2 * tol)
    assert config.tolerance == pytest.approx(tol, rel=1e-12)
    excess, state = config.bounds.excess(trace.x)  # the C's whole-run reduction is the trace's, state and all
    assert row[SIM_METRICS.index("x_excess")] == pytest.approx(excess, rel=1e-9, abs=1e-12)
    assert row[SIM_METRICS.index("x_excess_state")] == state


# ---------------------------------------------------------------- the classifier on synthetic traces

N = 400
T = np.arange(N) / 100.0
TH = VerdictThresholds()
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)
scale = st.floats(min_value=1e-6, max_value=1e6)


def _reference(amplitude: float, offset: float, omega: float) -> np.ndarray:
    return offset + amplitude * np.sin(omega * T)


@settings(max_examples=60, deadline=None)
@given(amplitude=st.floats(0.01, 100), offset=finite, omega=st.floats(0.1, 3), frac=st.floats(0, 0.99), c=scale)
def test_an_error_within_the_tolerance_is_ok_at_any_scale(amplitude: float, offset: float, omega: float,
                                                           frac: float, c: float) -> None:
    r = _reference(amplitude, offset, omega)
    tol = tolerance_of(TH, reference_size(r, 0.0))
    y = r - frac * tol * np.cos(0.2 * T)  # a slow error below the tolerance: no swing, no offset
    assert judge_signals(y, r, np.zeros(N), None, TH).verdict is Verdict.OK
    assert judge_signals(c * y, c * r, np.zeros(N), None, TH).verdict is Verdict.OK  # relative thresholds


@settings(max_examples=60, deadline=None)
@given(amplitude=st.floats(0.01, 100), omega=st.floats(0.1, 1), k=st.floats(1.5, 9), sign=st.sampled_from([-1, 1]))
def test_a_steady_error_is_offset_then_diverged_past_the_factor(amplitude: float, omega: float, k: float, sign: int) -> None:
    r = _reference(amplitude, 0.0, omega)
    size = reference_size(r, 0.0)
    tol = tolerance_of(TH, size)
    assert judge_signals(r + sign * k * tol, r, np.zeros(N), None, TH).verdict is Verdict.OFFSET
    # growing from 0 (a constant error would be the initial error, which sets the size)
    growth = sign * 1.01 * TH.diverge_factor * max(size, tol) * (T / T[-1]) ** 4
    j = judge_signals(r + growth, r, np.zeros(N), None, TH)
    assert j.verdict is Verdict.DIVERGED and f"> {TH.diverge_factor:g} x" in j.reason


@settings(max_examples=60, deadline=None)
@given(tick=st.integers(0, N - 1), bad=st.sampled_from([math.nan, math.inf, -math.inf]),
       where=st.sampled_from(["y", "r", "u"]), huge=st.booleans())
def test_any_non_finite_value_is_diverged(tick: int, bad: float, where: str, huge: bool) -> None:
    signals = {"y": np.full(N, 1e300 if huge else 1.0), "r": np.ones(N), "u": np.zeros(N)}
    signals[where][tick] = bad
    j = judge_signals(signals["y"], signals["r"], signals["u"], (-1.0, 1.0), TH)
    assert j.verdict is Verdict.DIVERGED and f"tick {tick}" in j.reason


@settings(max_examples=60, deadline=None)
@given(amplitude=st.floats(2.2, 50), cycles=st.integers(3, 12), lo=st.floats(-100, -0.1), hi=st.floats(0.1, 100),
       pinned=st.integers(tail_samples(N) // 2 + 1, tail_samples(N)))
def test_swings_and_a_pinned_u_are_a_limit_cycle(amplitude: float, cycles: int, lo: float, hi: float,
                                                  pinned: int) -> None:
    r = np.ones(N)
    m = tail_samples(N)
    tol = tolerance_of(TH, reference_size(r, 1.0))  # 2 % of the step the run starts with (y[0] = 0)
    tail = np.arange(m)
    e = amplitude * tol * np.sign(np.sin(2 * np.pi * cycles * (tail + 0.5) / m))  # square wave of ~2 cycles / tail
    y = np.concatenate([np.zeros(N - m), 1.0 - e])
    y[0] = 0.0
    assert judge_signals(y, r, np.zeros(N), (lo, hi), TH).verdict is Verdict.LIMIT_CYCLE
    u = np.zeros(N)
    u[N - pinned:] = np.where(np.arange(pinned) % 2, lo, hi)  # more than half the tail at a limit
    settled = np.concatenate([np.zeros(N - m), np.ones(m)])
    assert judge_signals(settled, r, u, (lo, hi), TH).verdict is Verdict.LIMIT_CYCLE
    assert judge_signals(settled, r, u, None, TH).verdict is Verdict.OK  # no limits: u is never at one


@settings(max_examples=100, deadline=None)
@given(e=st.lists(st.floats(-10, 10), min_size=1, max_size=200), band=st.floats(0, 5), shift=st.integers(-100, 100))
def test_swing_count_is_symmetric_and_falls_with_the_band(e: list[float], band: float, shift: int) -> None:
    a = np.array(e)
    n = count_swings(a, band)
    assert n == count_swings(-a, band)  # sign of the error does not matter
    assert count_swings(a, band + 1.0) <= n <= max(0, len(e) - 2)  # a turn needs a sample after the first leg
    whole = np.round(a)  # integers: shifting them is exact, so the count must not change
    assert count_swings(whole + round(shift), band) == count_swings(whole, band)


# ---------------------------------------------------------------- sweeps and Monte Carlo count every verdict

def test_sweep_counts_each_verdict_and_ranks_only_ok_points(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "grid.csv"
    rc = main(["sweep", str(DI), "--grid", "simulation.input_gain=1,-1", "--grid", "simulation.input_bias=0,5",
               "--out", str(out)])
    captured = capsys.readouterr()
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    verdicts = [r["verdict"] for r in rows]
    assert verdicts[:2] == ["ok", "offset"] and verdicts[2:] == ["diverged", "diverged"]  # the sign flipped: both
    counts = {v.value: verdicts.count(v.value) for v in Verdict}
    line = "verdicts: " + ", ".join(f"{n} {k}" for k, n in counts.items())
    assert rc == 1 and line in captured.out
    last = captured.err.splitlines()[-1]  # after the progress bar: one line, the failure
    assert "sweep: not every point is ok: " in last and line in last
    best = min(float(r["ise"]) for r in rows if r["verdict"] == "ok")
    assert f"lowest ise: {best:.6g}" in captured.out  # a diverged point's ISE is larger anyway; an offset one's too


def test_montecarlo_counts_each_verdict_per_design(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, js = tmp_path / "runs.csv", tmp_path / "summary.json"
    rc = main(["montecarlo", str(DI), "--samples", "4", "--vary", "simulation.parameters.m=rel(0.2)",
               "--grid", "simulation.input_gain=1,-1", "--workers", "1", "--out", str(out), "--json", str(js)])
    captured = capsys.readouterr()
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    designs = json.loads(js.read_text())["designs"]
    for design in designs:
        mine = [r for r in rows if r["simulation.input_gain"] == design["point"]["simulation.input_gain"]]
        found = {v.value: sum(r["verdict"] == v.value for r in mine) for v in Verdict}
        assert design["verdicts"] == found and sum(found.values()) == len(mine) == 4
        assert design["failures"] == 4 - found["ok"] and design["diverged"] == found["diverged"]
    # the actuator's sign flipped: every sample runs away (a failure without any --fail-if)
    assert designs[0]["verdicts"]["ok"] == 4 and designs[1]["verdicts"]["diverged"] == 4
    assert rc == 1 and "montecarlo: 4 of 8 runs failed (4 ok, 4 diverged" in captured.err.splitlines()[-1]
    assert "failures 4 of 4 (100%; 95% Wilson" in captured.out and ": 4 diverged, 0 limit-cycle, 0 offset" in captured.out


# ---------------------------------------------------------------- the whole-run state bound (ftcgen.sim.excursion)

@settings(max_examples=60, deadline=None)
@given(amplitude=st.floats(0.01, 100), speed=st.floats(0.1, 1e3), where=st.floats(0.05, 0.85),
       over=st.floats(1.01, 1e6), state=st.integers(0, 2))
def test_a_state_that_leaves_its_bound_inside_the_run_is_diverged(amplitude: float, speed: float, where: float,
                                                                  over: float, state: int) -> None:
    # a set-point step that settles exactly, with one excursion in the middle that the tail never sees
    r = np.full(N, amplitude)
    xstar = np.zeros((N, 3))
    xstar[:, 0] = amplitude
    bounds = state_bounds(xstar, (0.0, 0.0, 0.0), amplitude, speed)
    x = np.array(xstar)
    k = int(where * N)
    limit = bounds.peak[state] + TH.diverge_factor / bounds.inverse[state]
    x[k, state] = limit * 0.999  # inside its bound: nothing but the tail decides
    inside = judge_signals(x[:, 0], r, np.zeros(N), None, TH, excess=(bounds.excess(x)[0], "x"))
    assert inside.verdict is Verdict.OK
    x[k, state] = -(bounds.peak[state] + TH.diverge_factor * over / bounds.inverse[state])  # outside, either side
    value, i = bounds.excess(x)
    assert i == state and value == pytest.approx(TH.diverge_factor * over, rel=1e-6)
    tail_only = judge_signals(x[:, 0], r, np.zeros(N), None, TH)
    assert tail_only.verdict is Verdict.OK  # what the verdict said before the bound existed
    judged = judge_signals(x[:, 0], r, np.zeros(N), None, TH, excess=(value, f"x{i + 1}"))
    assert judged.verdict is Verdict.DIVERGED and judged.reason.startswith(f"x{i + 1} left its bound")


def test_the_error_scale_of_a_state_grows_with_the_loop_speed_and_the_initial_error() -> None:
    xstar = np.zeros((10, 3))
    slow, fast = state_bounds(xstar, (0.0, 0.0, 0.0), 2.0, 10.0), state_bounds(xstar, (0.0, 0.0, 0.0), 2.0, 100.0)
    assert [1 / v for v in slow.inverse] == pytest.approx([2.0, 20.0, 200.0])
    assert [1 / v for v in fast.inverse] == pytest.approx([2.0, 200.0, 20000.0])
    started = state_bounds(xstar, (0.0, 5e3, 0.0), 2.0, 10.0)  # an initial velocity error of 5e3 is allowed for
    assert 1 / started.inverse[1] == pytest.approx(5e3)
    # past the doubles (x0 = 1e300 and a fast loop) a state is left unbounded rather than bounded by 0
    huge = state_bounds(xstar, (1e300, 0.0, 0.0), 1e300, 1e10)
    assert huge.inverse[1] == 0.0 and huge.inverse[2] == 0.0
