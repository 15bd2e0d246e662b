"""The drive features (docs/c-api.md, drive features): the slew limit and the following-error trip.

Tick by tick in closed loop on sea.yaml, the compiled C against the NumPy mirror
(``sim.reference.DriveReference`` after the NumPy law on the state the C was given), in
float and double, full-state (``sensors: null``, ``_step``) and encoder-only (sea.yaml's
sensors, ``_step_meas``); the rate bit and the trip's tick against counts computed here
from the documented rule; ``_set_params`` against ``acceptance.DriveRule``.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from conftest import ROOT, within
from ftcgen.cli import main
from ftcgen.model import EFAULT
from ftcgen.sim.closedloop import Trace, run
from ftcgen.sim.estimators import MeasuredController
from ftcgen.sim.reference import DriveReference, Gains, ReferenceLaw
from ftcgen.symbolic.acceptance import SetParamsRule

SEA = ROOT / "sea.yaml"
RTOL = {"double": 1e-12, "float": 1e-4}
TICKS = 1500
RATE = 2.0  # u per second: du = 0.002 a tick, which sea's full-state sine run meets on about a quarter of its ticks
RATES = {"full": RATE, "encoder": 20.0}  # encoder-only: the estimate's chatter moves u by more, and more often
TRIP = "controller.following_error={limit: 0.02, time: 0.02}"  # floor(0.02 * 1000) + 1 = 21 ticks
SENSORS = {"full": ["sensors=null"], "encoder": []}


class Recorder:
    """A controller of the closed loop that also records ``_status`` after each step and what x the C used."""

    def __init__(self, ctrl: Any, encoder: bool) -> None:
        self.inner = MeasuredController(ctrl) if encoder else ctrl
        self.ctrl, self.dtype, self.encoder = ctrl, ctrl.dtype, encoder
        self.status: list[int] = []
        self.used: list[np.ndarray] = []

    @property
    def tick(self) -> int:
        return int(self.inner.tick)

    def reference(self) -> np.ndarray:
        return self.inner.reference()

    def step(self, x: Any) -> tuple[int, float]:
        result = self.inner.step(x)
        self.status.append(self.ctrl.status())
        self.used.append(self.ctrl.estimate() if self.encoder else np.asarray(x, dtype=np.float64))
        return result


def bits(module: Any) -> dict[str, int]:
    prefix = module.unit.NAME + "_S_"
    return {m[len(prefix):]: int(v.rstrip("u"), 16) for m, v, _ in module.unit.status_macros}


def mirror(model: Any, trace: Trace, rec: Recorder, drive: DriveReference,
           clear_at: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(rc, u, acted, law's u, scale) of the NumPy law + drive mirror on the x and x* the C used."""
    law, gains = ReferenceLaw(model), Gains.of(model)
    out = []
    for k, (x, xs) in enumerate(zip(rec.used, trace.xstar)):
        if k == clear_at:
            drive.clear_fault()
        u_law, scale = law.control(x, xs, gains)
        rc, u, acted = drive.step(u_law, float(x[0] - xs[0]))
        out.append((rc, u, acted, u_law, scale))
    rc, u, acted, u_law, scale = (np.array(v) for v in zip(*out))
    return rc.astype(int), u, acted.astype(bool), u_law, scale


@pytest.mark.parametrize("sensors", SENSORS)
@pytest.mark.parametrize("scalar", ["double", "float"])
def test_slew_limit_matches_the_mirror_and_its_bit(scalar: str, sensors: str, build: Callable) -> None:
    model, module = build(SEA, [*SENSORS[sensors], f"controller.scalar={scalar}",
                                f"controller.u_rate_limit={RATES[sensors]}"])
    rec = Recorder(module.new(), sensors == "encoder")
    trace = run(model, rec, ReferenceLaw(model), ticks=TICKS)
    rc, u_ref, acted, u_law, scale = mirror(model, trace, rec, DriveReference(model))
    assert np.all(trace.rc == 0) and np.all(rc == 0)
    ok, worst = within(trace.u, u_ref, RTOL[scalar], scale)
    assert ok, f"u differs from the mirror by {worst:.3g} (relative)"
    t = module.dtype
    du = t(RATES[sensors]) / t(model.controller.rate_hz)  # the C's du, in its type
    prev = np.concatenate([[0.0], trace.u[:-1]]).astype(t)  # u_(-1) = 0 after _init
    status = np.array(rec.status)
    rate_bit = (status & bits(module)["RATE"]) != 0
    # Where the bit is set u moved by exactly du (the C's sum in its type), elsewhere by at most du.
    moved = np.where(trace.u.astype(t) > prev, prev + du, prev - du)
    assert np.all(trace.u[rate_bit].astype(t) == moved[rate_bit])
    assert np.all(np.abs(trace.u[~rate_bit].astype(t) - prev[~rate_bit]) <= du)
    # The bit is set on exactly the ticks where the saturated law's u is more than du from the last u
    # (ticks whose margin is within rounding of the bound are not judged).
    want = np.abs(u_law - prev.astype(np.float64)) > float(du)
    clear = np.abs(np.abs(u_law - prev.astype(np.float64)) - float(du)) > 10 * RTOL[scalar] * scale
    assert np.array_equal(rate_bit[clear], want[clear]), np.nonzero(rate_bit[clear] != want[clear])[0][:5]
    assert 20 < np.sum(rate_bit) < TICKS - 20 and np.sum(clear) > 0.9 * TICKS
    assert np.array_equal(rate_bit, acted) or scalar == "float"  # the mirror's own verdict, exact in double
    if sensors == "full":  # the closed loop's own u_ref goes through the same mirror
        ok, worst = within(trace.u, trace.u_ref, RTOL[scalar], trace.u_scale)
        assert ok, worst


def _trip_ticks(e: np.ndarray, limit: float, count: int, start: int) -> int | None:
    """The first tick >= start at which |e| has been over ``limit`` for ``count`` consecutive ticks from start."""
    run_ = 0
    for k in range(start, len(e)):
        run_ = run_ + 1 if abs(e[k]) > limit else 0
        if run_ == count:
            return k
    return None


@pytest.mark.parametrize("sensors", SENSORS)
@pytest.mark.parametrize("scalar", ["double", "float"])
def test_trip_latches_after_the_documented_ticks_and_clear_rearms(scalar: str, sensors: str,
                                                                  build: Callable) -> None:
    """An actuator wired backwards (input_gain -1): |e| grows past the limit, the trip latches after exactly
    floor(time * rate) + 1 = 21 ticks over it, u = u_safe (not slewed) on every tick until _clear_fault;
    the step after the clear outputs the law's u again (slewed from u_safe) and the trip latches again 21
    ticks later."""
    model, module = build(SEA, [*SENSORS[sensors], f"controller.scalar={scalar}", "simulation.input_gain=-1",
                                TRIP, f"controller.u_rate_limit={RATE}"])
    ctrl = module.new()
    u_safe, clear_at = 0.25, 600
    assert ctrl.call("set_params", ctrl.c, ctrl.params(u_safe=u_safe)) == 0  # adopted by the first step
    rec = Recorder(ctrl, sensors == "encoder")
    drive = DriveReference(model)
    drive.u_safe = u_safe

    def on_tick(k: int) -> None:
        if k == clear_at:
            assert ctrl.clear_fault() == 0

    trace = run(model, rec, ReferenceLaw(model), ticks=900, on_tick=on_tick)
    used, status = np.array(rec.used), np.array(rec.status)
    e = used[:, 0] - trace.xstar[:, 0]
    first = _trip_ticks(e, 0.02, 21, 0)
    assert first is not None and 21 <= first < clear_at - 1
    second = _trip_ticks(e, 0.02, 21, clear_at + 1)  # the clearing step resets the count after its own
    assert second == clear_at + 21
    fault = (status & bits(module)["FAULT"]) != 0
    latched = np.zeros(len(e), dtype=bool)
    latched[first:clear_at] = latched[second:] = True
    assert np.array_equal(trace.rc == EFAULT, latched) and np.array_equal(fault, latched)
    assert np.all(trace.rc[~latched] == 0)
    assert np.all(trace.u[latched] == np.float32(u_safe) if scalar == "float" else trace.u[latched] == u_safe)
    assert abs(trace.u[first] - trace.u[first - 1]) > RATE / 1000  # the fault output is immediate, not slewed
    slack = 1e-5 if scalar == "float" else 1e-12  # u_safe + du rounded in the C's type
    assert abs(trace.u[clear_at] - u_safe) <= RATE / 1000 * (1 + slack)  # back to the law, slewed from u_safe
    rc, u_ref, _, _, scale = mirror(model, trace, rec, drive, clear_at)
    assert np.array_equal(rc, trace.rc)
    ok, worst = within(trace.u, u_ref, RTOL[scalar], scale)
    assert ok, f"u differs from the mirror by {worst:.3g} (relative)"


def test_clear_fault_refuses_an_instance_never_initialised(build: Callable) -> None:
    _, module = build(SEA, ["sensors=null", TRIP])
    raw = module.ffi.new("sea_ctrl *")  # zero-filled: never initialised
    assert module.lib.sea_clear_fault(raw) == 1  # EPARAM
    assert module.lib.sea_clear_fault(module.new().c) == 0


# ---------------------------------------------------------------- _set_params and the Python rule

EDGES = [0.0, -0.0, -1.0, math.nan, math.inf, -math.inf, 1e-320, 1e-300, 1e-42, 1e-36, 1e-3, 0.05, 2.0,
         2147483.0, 2147484.0, 1e30, 1e39]


def _accept(ctrl: Any, rule: SetParamsRule, **drive: float) -> tuple[int, bool]:
    defaults = ctrl.default_params()
    rc = ctrl.call("set_params", ctrl.c, ctrl.params(**drive))
    ok = rule.accepts(defaults["K"], defaults["tau"], defaults["ell"], defaults["u_min"], defaults["u_max"],
                      tuning=defaults.get("tuning"), **drive)
    return int(rc), ok


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_set_params_decides_the_drive_fields_as_the_python_rule(scalar: str, build: Callable) -> None:
    model, module = build(SEA, [f"controller.scalar={scalar}", TRIP, f"controller.u_rate_limit={RATE}"])
    ctrl, rule = module.new(), SetParamsRule(model)
    verdicts = set()
    for field in ("u_rate_limit", "fe_limit", "fe_time"):
        for v in EDGES:
            rc, ok = _accept(ctrl, rule, **{field: v})
            assert rc == (0 if ok else 1), (field, v, rc, ok)
            verdicts.add((field, ok))
    assert len(verdicts) == 6  # each field both accepted and refused
    for time in (0.0, 0.0005, 0.001, 0.02, 0.0999, 1.0):  # the trip's tick count as the rule states it
        assert ctrl.call("set_params", ctrl.c, ctrl.params(fe_time=time)) == 0
        ctrl.step_meas([0.0, 0.0])  # adopts the set
        assert ctrl.c.act.fe_ticks == rule.drive.trip_ticks(fe_time=time) == math.floor(
            module.dtype(time) * module.dtype(1000.0)) + 1


@settings(max_examples=60, deadline=None)
@given(rate=st.floats(allow_nan=True, allow_infinity=True), limit=st.floats(allow_nan=True, allow_infinity=True),
       time=st.floats(allow_nan=True, allow_infinity=True))
def test_set_params_property(rate: float, limit: float, time: float, drive_double: tuple[Any, Any]) -> None:
    model, module = drive_double
    rc, ok = _accept(module.new(), SetParamsRule(model), u_rate_limit=rate, fe_limit=limit, fe_time=time)
    assert rc == (0 if ok else 1)


@pytest.fixture(scope="module")
def drive_double(build: Callable) -> tuple[Any, Any]:
    return build(SEA, ["sensors=null", TRIP, f"controller.u_rate_limit={RATE}"])


STEP = st.one_of(st.tuples(st.just("x"), st.floats(-1.0, 1.0), st.integers(-8, 1)),
                 st.tuples(st.just("nan"), st.integers(0, 3), st.just(0)), st.tuples(st.just("clear"), st.just(0),
                                                                                      st.just(0)))


@settings(max_examples=30, deadline=None)
@given(rate=st.floats(1e-3, 1e3), limit=st.floats(1e-6, 1.0), time=st.floats(0.0, 0.01), u_safe=st.floats(-2.0, 2.0),
       steps=st.lists(STEP, min_size=1, max_size=80))
def test_step_matches_the_mirror_on_random_inputs(rate: float, limit: float, time: float, u_safe: float,
                                                 steps: list[tuple[str, float, int]],
                                                 drive_double: tuple[Any, Any]) -> None:
    """Random settings and a random sequence of steps (x near x*, a NaN entry of x, _clear_fault): rc, u, the
    rate and fault bits of the C step equal the NumPy law + mirror's, step by step."""
    model, module = drive_double
    ctrl, law, gains = module.new(), ReferenceLaw(model), Gains.of(model)
    assert ctrl.call("set_params", ctrl.c, ctrl.params(u_rate_limit=rate, fe_limit=limit, fe_time=time,
                                                       u_safe=u_safe)) == 0
    drive = DriveReference(model)
    drive.du, drive.limit = rate / model.controller.rate_hz, limit
    drive.trip_ticks, drive.u_safe = math.floor(time * model.controller.rate_hz) + 1, min(max(u_safe, -1.0), 1.0)
    b = bits(module)
    for kind, value, exp in steps:
        if kind == "clear":
            assert ctrl.clear_fault() == 0
            drive.clear_fault()
            continue
        xs = ctrl.reference()
        x = xs[:4] + value * 10.0**exp * np.array([1.0, 10.0, 1.0, 10.0])
        if kind == "nan":
            x[int(value)] = math.nan
        rc, u = ctrl.step(x)
        u_law, scale = law.control(x, xs, gains)
        e = float(x[0] - xs[0]) if np.all(np.isfinite(x)) else math.nan  # a step with a non-finite x: no count
        want_rc, want_u, acted = drive.step(u_law, e)
        size = max(scale if math.isfinite(scale) else 0.0, abs(want_u), 1.0)  # a NaN x has no scale
        assert rc == want_rc and abs(u - want_u) <= 1e-12 * size, (kind, rc, u, want_u)
        status = ctrl.status()
        assert ((status & b["RATE"]) != 0) == acted and ((status & b["FAULT"]) != 0) == (rc == EFAULT)


# ---------------------------------------------------------------- the model file and the verdict

@pytest.mark.parametrize("setting, key", [
    ("controller.u_rate_limit=0", "controller.u_rate_limit"),
    ("controller.u_rate_limit=-3", "controller.u_rate_limit"),
    ("controller.u_rate_limit=1e-320", "controller.u_rate_limit"),  # R / rate_hz is not a normal number
    ("controller.u_rate_limit=[1, 2]", "controller.u_rate_limit"),
    ("controller.following_error={limit: 0, time: 1}", "controller.following_error.limit"),
    ("controller.following_error={limit: 1, time: -1}", "controller.following_error.time"),
    ("controller.following_error={limit: 1, time: 1e7}", "controller.following_error.time"),  # 1e10 ticks
    ("controller.following_error={limit: 1}", "controller.following_error.time"),
    ("controller.following_error={limit: 1, time: 1, tme: 2}", "controller.following_error.tme"),
    ("controller.following_error=3", "controller.following_error"),
])
def test_bad_drive_settings_are_one_line_exit_2(setting: str, key: str, tmp_path: Any,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["generate", str(SEA), "-o", str(tmp_path / "out"), "--set", setting])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and key in err[0], err
    assert not (tmp_path / "out").exists()


def test_a_tripped_simulation_is_exit_1_with_its_verdict(tmp_path: Any, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    out = tmp_path / "run.json"
    rc = main(["simulate", str(SEA), "--json", str(out), "--set", "simulation.duration=0.3", "--set",
               "simulation.input_gain=-1", "--set", TRIP])
    captured = capsys.readouterr()
    assert rc == 1 and "verdict: tripped (the following-error trip latched at tick " in captured.out
    err = captured.err.strip().splitlines()[-1]
    assert "simulate: verdict tripped: the following-error trip latched at tick " in err
    data = json.loads(out.read_text())
    assert data["verdict"]["verdict"] == "tripped"
    assert data["config"]["following_error"] == {"limit": 0.02, "time": 0.02} and data["config"]["u_rate_limit"] is None
    tick = int(data["verdict"]["reason"].split("at tick ")[1].split()[0])
    assert data["u"][tick:] == [0.0] * (len(data["u"]) - tick) and data["u"][tick - 1] != 0.0
    # Without the trip the same backwards actuator is judged on its error, never ok.
    rc = main(["simulate", str(SEA), "--set", "simulation.duration=0.3", "--set", "simulation.input_gain=-1"])
    assert rc == 1 and "verdict: tripped" not in capsys.readouterr().out


def test_the_html_report_lists_the_drive_settings_only_when_set() -> None:
    from ftcgen.htmlreport.sections import model_section
    from ftcgen.pipeline import load_model

    plain = dict(model_section(load_model(SEA))["controller"])
    assert "u_rate_limit" not in plain and "following_error" not in plain
    rows = dict(model_section(load_model(SEA, [f"controller.u_rate_limit={RATE}", TRIP]))["controller"])
    assert rows["u_rate_limit"] == "2 N m/s" and rows["following_error"].startswith("|e| > 0.02 for more than 0.02 s")
