"""Integer encoders (sensors.counts_per_unit): the velocity estimate does not depend on how far the counts are from 0.

The same motion is fed to the C's ``_step_counts`` as counts from 0 and offset by N whole
turns of each encoder (the int32 counter wrapping during the run for the last offsets), and
the velocity estimates are compared with ``==``: C against C, and the NumPy mirror against
itself. The real-valued ``_step_meas`` of the same model without counts shows what that
buys in float (the velocity error grows with the position).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import pytest

from conftest import ROOT, within
from ftcgen.cli import main
from ftcgen.errors import InputError
from ftcgen.pipeline import load_model
from ftcgen.sim.estimators import EstimatorReference, to_counts, wrap_int32

SEA = ROOT / "sea.yaml"
PER_TURN = {"q_l": 4096, "q_m": 8192}  # sea's encoders: 1024 and 2048 lines, quadrature
COUNTS = "sensors.counts_per_unit={" + ", ".join(f"{s}: {n / (2 * np.pi)!r}" for s, n in PER_TURN.items()) + "}"
LEVANT = ["sensors.cutoff_hz=null", "sensors.lipschitz={q_l: 100.0, q_m: 1000.0}", "sensors.estimator=levant"]
ESTIMATORS = {"difference": [], "levant": LEVANT}
TURNS = (159, 1592, 15915, 2**18, 2**19)  # 2^18 turns: q_m's counter crosses 2^31 mid-run; 2^19: q_l's
TICKS = 1000
SPEED = 2.0  # rad/s


def _motion() -> np.ndarray:
    """True positions (q_l, q_m) at each tick: 2 rad/s through 0 at mid-run, a ripple on top."""
    t = np.arange(TICKS) / 1000.0
    q = SPEED * (t - 0.5) + 0.01 * np.sin(40.0 * t)
    return np.stack([q, 1.5 * q], axis=1)


def _counts(turns: int) -> np.ndarray:
    """The encoders' int32 counters over the motion, started ``turns`` whole turns from 0 (wrapped like hardware)."""
    per_unit = tuple(n / (2 * np.pi) for n in PER_TURN.values())
    start = [turns * n for n in PER_TURN.values()]
    return np.array([[wrap_int32(c + s) for c, s in zip(to_counts(q, per_unit), start)] for q in _motion()])


def _velocities(module, counts: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    ctrl = module.new()
    out = []
    for c in counts:
        ctrl.step_counts(c)
        out.append(ctrl.estimate()[[1, 3]])
    return np.array(out)


def test_the_offsets_wrap_the_int32_counter() -> None:
    """The largest offsets put each counter across 2^31 during the run (the test below runs the wrap)."""
    for turns, k in ((2**18, 1), (2**19, 0)):
        jumps = np.abs(np.diff(_counts(turns)[:, k]))
        assert jumps.max() > 2**31 and np.abs(np.diff(_counts(0)[:, k])).max() < 100


@pytest.mark.parametrize("scalar", ["float", "double"])
@pytest.mark.parametrize("estimator", sorted(ESTIMATORS))
def test_velocity_is_bit_identical_at_every_offset(estimator: str, scalar: str, build: Callable) -> None:
    model, module = build(SEA, [COUNTS, *ESTIMATORS[estimator], f"controller.scalar={scalar}"])
    base = _velocities(module, _counts(0))
    assert abs(np.median(base[TICKS // 2:, 0]) - SPEED) < 0.05  # a velocity estimate, not zeros
    reference = EstimatorReference(model)
    mirror = np.array([reference.observe(c)[0][[1, 3]] for c in _counts(0)])
    for turns in TURNS:
        assert np.array_equal(_velocities(module, _counts(turns)), base), f"{turns} turns"
        reference.reset()
        assert np.array_equal(np.array([reference.observe(c)[0][[1, 3]] for c in _counts(turns)]), mirror)


def test_position_keeps_counting_across_the_wrap(build: Callable) -> None:
    """The position is the first sample's int32 count plus every increment since, times 1 / counts_per_unit:
    across the counter's wrap it keeps counting (an int64 count, no 2^32 jump)."""
    _, module = build(SEA, [COUNTS, "controller.scalar=double"])
    per_unit = np.array([n / (2 * np.pi) for n in PER_TURN.values()])
    turns = 2**19
    true = np.array([to_counts(q, tuple(per_unit)) for q in _motion()]) + turns * np.array(list(PER_TURN.values()))
    wrapped = _counts(turns)
    expected = wrapped[0] + (true - true[0])  # in counts
    assert expected[-1, 0] > 2**31 - 1  # q_l's position went past the int32 range
    ctrl = module.new()
    got = []
    for c in wrapped:
        ctrl.step_counts(c)
        got.append(ctrl.estimate()[[0, 2]])
    assert np.allclose(np.array(got), expected / per_unit, rtol=1e-12, atol=0)


def test_real_positions_lose_the_velocity_in_float(build: Callable) -> None:
    """Without counts, the float estimator's velocity at 15,915 turns is far from its value at 0 turns."""
    _, module = build(SEA, ["controller.scalar=float"])
    motion = _motion()

    def run(offset: float) -> np.ndarray:
        ctrl = module.new()
        out = []
        for q in motion:
            ctrl.step_meas(q + offset * np.array([1.0, 1.0]))
            out.append(ctrl.estimate()[[1, 3]])
        return np.array(out)

    error_at = {turns: float(np.max(np.abs(run(turns * 2 * np.pi) - run(0.0)))) for turns in (0, 15915)}
    assert error_at[0] == 0 and error_at[15915] > 0.1


@pytest.mark.parametrize("value, problem", [
    ("0", "must be > 0"), ("-3", "must be > 0"), (".inf", "non-finite"), (".nan", "non-finite"), ("1e400", "non-finite"), ("[1]", "expected a number"),
    ("{q_l: 100}", "missing"), ("{q_l: 100, q_m: 100, dq_l: 5}", "is not a measured state"),
])
def test_bad_counts_per_unit_names_the_key(value: str, problem: str, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError) as err:
        load_model(SEA, [f"sensors.counts_per_unit={value}"])
    assert "sensors.counts_per_unit" in str(err.value) and problem in str(err.value)
    out = tmp_path / "out"
    assert main(["generate", str(SEA), "-o", str(out), "--set", f"sensors.counts_per_unit={value}"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "sensors.counts_per_unit" in lines[0] and not out.exists()


def test_bench_quantisation_must_be_the_count() -> None:
    with pytest.raises(InputError) as err:
        load_model(SEA, [COUNTS, "simulation.quantize={q_l: 1.0e-3}"])
    assert "simulation.quantize.q_l" in str(err.value) and "one count" in str(err.value)
    model = load_model(SEA, [COUNTS, f"simulation.quantize={{q_l: {2 * np.pi / 4096!r}}}"])
    assert model.simulation.quantize["q_m"] == 1.0 / (8192 / (2 * np.pi))


OK, EINPUT = 0, 2
API = {"levant_float": [COUNTS, *LEVANT, "controller.scalar=float"], "difference_double": [COUNTS]}


def _kicked(ticks: int, seed: int) -> np.ndarray:
    """Counts no closed loop would give: a drift, random kicks of up to 2^30 counts, starting near the wrap."""
    rng = np.random.default_rng(seed)
    steps = rng.integers(-40, 40, size=(ticks, 2))
    steps[rng.random(ticks) < 0.05] = rng.integers(-2**30, 2**30, size=2)
    raw = 2**31 - 500 + np.cumsum(steps, axis=0)
    return np.array([[wrap_int32(int(v)) for v in row] for row in raw])


@pytest.mark.parametrize("variant", list(API))
def test_step_counts_is_step_on_the_estimate_and_matches_numpy(variant: str, build: Callable) -> None:
    """_step_counts forms xhat, then is _step on it bit for bit; the estimate follows the NumPy mirror."""
    model, module = build(SEA, API[variant])
    counted, full = module.new(), module.new()
    reference = EstimatorReference(model)
    got, want, scale = [], [], []
    for c in _kicked(400, seed=5):
        rc, u = counted.step_counts(c)
        xhat = counted.estimate()
        assert (rc, u, counted.status()) == (*full.step(xhat), full.status())
        xr, sc = reference.observe(c)
        got.append(xhat)
        want.append(xr)
        scale.append(sc)
    rtol = 1e-4 if "float" in variant else 1e-12
    ok, worst = within(np.array(got), np.array(want), rtol, np.array(scale))
    assert ok, worst


@pytest.mark.parametrize("variant", list(API))
def test_step_meas_rounds_y_to_counts(variant: str, build: Callable) -> None:
    """_step_meas of a counted model is _step_counts on rint(y * counts_per_unit), bit for bit (_ref too)."""
    model, module = build(SEA, API[variant])
    assert model.sensors is not None
    per_unit = model.sensors.counts()
    dtype = np.float32 if "float" in variant else np.float64
    meas, counted = module.new(), module.new()
    rng = np.random.default_rng(2)
    for k, q in enumerate(_motion()[:300]):
        y = (q + rng.normal(0.0, 1e-3, 2)).astype(dtype)  # between counts: the rounding matters
        c = np.rint(y * np.array(per_unit, dtype=dtype)).astype(np.int64)  # the product in the C's type
        r = np.full(model.n + 1, 0.01 * k)
        a = meas.step_meas(y) if k % 2 else meas.step_meas_ref(y, r)
        b = counted.step_counts(c) if k % 2 else counted.step_counts_ref(c, r)
        assert a == b and np.array_equal(meas.estimate(), counted.estimate())


@pytest.mark.parametrize("bad", [np.nan, np.inf, 1e12, -1e12])
def test_unusable_y_gives_einput_and_leaves_the_estimator(bad: float, build: Callable) -> None:
    """A y that is not finite or whose count is outside int32: its state's bit, EINPUT, the estimator as it was."""
    model, module = build(SEA, API["levant_float"])
    hit, clean = module.new(), module.new()
    for k, q in enumerate(_motion()[:60]):
        if k == 30:
            for j in range(2):
                before, tick = hit.estimate(), hit.tick
                y_bad = q.copy()
                y_bad[j] = bad
                rc, u = hit.step_meas(y_bad)
                assert rc == EINPUT and hit.status() == 1 << hit.measured[j] and hit.tick == tick + 1
                assert np.array_equal(hit.estimate(), before)
                rc, u = hit.step_meas_ref(y_bad, np.zeros(model.n + 1))
                assert rc == EINPUT and np.array_equal(hit.estimate(), before)
        hit.step_meas(q)
        clean.step_meas(q)
        assert np.array_equal(hit.estimate(), clean.estimate())


def test_non_finite_r_still_advances_the_estimator_and_reset_restarts_the_position(build: Callable) -> None:
    model, module = build(SEA, API["difference_double"])
    hit, clean = module.new(), module.new()
    counts = _counts(2**19)
    for k, c in enumerate(counts[:40]):
        r = np.zeros(model.n + 1)
        r[1] = np.nan if k == 20 else 0.0
        rc, _ = hit.step_counts_ref(c, r)
        assert rc == (EINPUT if k == 20 else OK) and (k != 20 or hit.status() & (1 << model.n))
        clean.step_counts_ref(c, np.zeros(model.n + 1))
        assert np.array_equal(hit.estimate(), clean.estimate())
    per_unit = np.array(model.sensors.counts())  # type: ignore[union-attr]
    for c in counts[40:]:
        hit.step_counts(c)
    assert hit.estimate()[0] * per_unit[0] > 2**31  # q_l's position counted past the int32 range
    hit.reset_estimator()
    hit.step_counts(counts[-1])
    assert np.array_equal(hit.estimate()[[0, 2]], counts[-1] / per_unit)  # the int32 value again, D = 0
    assert np.array_equal(hit.estimate()[[1, 3]], np.zeros(2))


def test_bench_hands_a_y_without_a_count_to_step_meas(build: Callable) -> None:
    """A diverged bench (y not finite, or past the int32 counts) is refused by the C, not a Python error."""
    from ftcgen.sim.estimators import MeasuredController

    model, module = build(SEA, [COUNTS, "controller.scalar=double"])
    ctrl = MeasuredController(module.new())
    x = np.zeros(model.n)
    assert ctrl.step(x)[0] == OK and len(ctrl.counts) == 1
    for bad in (np.nan, np.inf, 2.0**31 / (4096 / (2 * np.pi))):
        x[0] = bad
        assert ctrl.step(x)[0] == EINPUT and ctrl.ctrl.status() == 1  # SEA_S_X0: q_l
        assert ctrl.step_ref(x, np.zeros(model.n + 1))[0] == EINPUT
    assert len(ctrl.counts) == 1  # only the tick with a count went to _step_counts
