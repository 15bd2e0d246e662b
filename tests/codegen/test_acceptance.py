"""The acceptance rule of ``_set_params`` in Python (symbolic.acceptance) against the compiled C.

Seeded random and edge-case parameter sets, in float and double, on chain and
physical coordinates and on gains of either sign: near-singular Hurwitz polynomials
(a root pair a few ulps from the imaginary axis), tau a few ulps from -1/n, ell at
the overflow of ell^n / G, non-finite entries and limits. Every verdict must agree.
Then ``ftcgen generate`` refuses (exit 2, naming the key) what the C would refuse.
"""

from __future__ import annotations

import math
import subprocess
import sys
import zlib
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import pytest

from conftest import EXAMPLES, ROOT
from ftcgen.errors import InputError
from ftcgen.pipeline import load_model
from ftcgen.symbolic.acceptance import DTYPES, SetParamsRule, fits
from ftcgen.symbolic.poly import K_from_poles, is_hurwitz

SEA, PAPER = EXAMPLES[0], ROOT / "examples" / "sea_paper.yaml"
NEG_INPUT, NEG_CHAIN = ROOT / "tests" / "models" / "neg_input.yaml", ROOT / "tests" / "models" / "neg_chain.yaml"
CONFIGS = [(SEA, ()), (PAPER, ()), (NEG_INPUT, ()), (NEG_CHAIN, ()),
           (NEG_INPUT, ("controller.coordinates=physical", "controller.poles=null", "controller.ell=1",
                        "controller.K=[-0.5, -0.01, -0.1, -0.01]")),
           (ROOT / "tests" / "models" / "chain6.yaml", ())]
IDS = ["sea", "sea_paper-physical", "neg_input", "neg_chain", "neg_input-physical", "chain6"]
SETS = 2500


def _nudge(value: float, t: type, ulps: int) -> float:
    """``value`` rounded to the type and moved by ``ulps`` units in the last place there."""
    v = t(value)
    step = t(np.inf) if ulps > 0 else t(-np.inf)
    for _ in range(abs(ulps)):
        v = np.nextafter(v, step)
    return float(v)


def _hurwitz_K(rng: np.random.Generator, n: int, margin: float) -> list[float]:
    """K of random stable poles; ``margin`` > 0 puts one pair that close (relative) to the axis."""
    poles: list[complex] = []
    scale = 10 ** rng.uniform(-1, 1)
    if margin and n >= 2:
        im = scale * rng.uniform(0.5, 2)
        poles += [complex(-margin * im, im), complex(-margin * im, -im)]
    while len(poles) < n:
        if n - len(poles) >= 2 and rng.random() < 0.4:
            re, im = -scale * rng.uniform(0.1, 2), scale * rng.uniform(0.1, 2)
            poles += [complex(re, im), complex(re, -im)]
        else:
            poles.append(complex(-scale * rng.uniform(0.1, 3)))
    return [float(k) for k in K_from_poles(poles)]


def _ell_top(rule: SetParamsRule) -> float:
    """The ell where |ell^n / G| reaches the largest finite number of the type (in logs: no overflow)."""
    return 10 ** ((math.log10(float(np.finfo(rule.t).max)) - math.log10(abs(float(rule.inv_G)))) / rule.n)


def _random_sets(rng: np.random.Generator, rule: SetParamsRule, K0: list[float], ell0: float) -> Iterator[dict]:
    t, n = rule.t, rule.n
    big = float(np.finfo(t).max)
    ell_top = _ell_top(rule)
    for _ in range(SETS):
        kind = rng.integers(6)
        if rule.a0:  # physical: the closed-loop rule, around the model's own K
            K = [k * 10 ** rng.uniform(-1.5, 1.5) * (-1 if rng.random() < 0.15 else 1) for k in K0]
        elif kind == 0:
            K = _hurwitz_K(rng, n, 0.0)
        elif kind in (1, 2):  # near-singular: a root pair 1e-12 .. 1e-3 (relative) from the axis
            K = _hurwitz_K(rng, n, 10 ** rng.uniform(-12, -3))
            K = [_nudge(k, t, int(rng.integers(-3, 4))) for k in K]
        elif kind == 3:  # on the axis, then nudged by a few ulps either way
            K = [_nudge(k, t, int(rng.integers(-4, 5))) for k in _hurwitz_K(rng, n, 1e-300)]
        else:
            K = list(rng.uniform(-1, 10, n))
        r = rng.random()
        if r < 0.25:
            tau = _nudge(-1.0 / n, t, int(rng.integers(-3, 6)))
        elif r < 0.35:
            tau = -1.0 / n + 10 ** rng.uniform(-17, -7)  # rounds onto -1/n in float
        elif r < 0.5:
            tau = 0.0
        else:
            tau = -rng.uniform(0, 1.0 / n)
        r = rng.random()
        if r < 0.3:
            ell = ell_top * (1 + rng.uniform(-3, 3) * float(np.finfo(t).eps))
        elif r < 0.4:
            ell = _nudge(1.0, t, int(rng.integers(-2, 3)))
        elif r < 0.5:
            ell = 10 ** rng.uniform(0, math.log10(ell_top) * 1.3)
        else:
            ell = ell0 * 10 ** rng.uniform(-0.5, 0.5)
        limits = [(-1.0, 1.0), (-math.inf, math.inf), (1.0, -1.0), (math.nan, 1.0), (math.inf, math.inf),
                  (-math.inf, -math.inf), (0.5, 0.5), (-2.0, math.inf)][rng.integers(8)]
        u_safe = [0.0, 0.3, -7.0, math.nan, math.inf][rng.integers(5)] if rng.random() < 0.3 else 0.0
        if rng.random() < 0.05:
            K[rng.integers(n)] = [math.nan, math.inf, -math.inf, big][rng.integers(4)]
        if rng.random() < 0.03:
            tau = [math.nan, -math.inf, math.inf][rng.integers(3)]
        if rng.random() < 0.03:
            ell = [math.nan, math.inf, -1.0][rng.integers(3)]
        yield dict(K=K, tau=tau, ell=ell, u_min=limits[0], u_max=limits[1], u_safe=u_safe)


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("path, overrides", CONFIGS, ids=IDS)
def test_python_rule_agrees_with_the_c(path: Path, overrides: tuple[str, ...], scalar: str, build: Callable) -> None:
    model, module = build(path, [*overrides, f"controller.scalar={scalar}"])
    ctrl = module.new()
    rule = SetParamsRule(model)
    assert ctrl.init_rc == 0 and rule.accepts(model.controller.K, model.controller.tau, model.controller.ell,
                                              *(model.controller.u_limits or (-math.inf, math.inf)))
    rng = np.random.default_rng(zlib.crc32(repr((path.stem, overrides, scalar)).encode()))
    verdicts = {True: 0, False: 0}
    edge = {True: 0, False: 0}  # sets whose ell is within a few ulps of the overflow
    for p in _random_sets(rng, rule, list(model.controller.K), model.controller.ell):
        mine = rule.refusal(**p)
        theirs = ctrl.set_params(**p)
        assert (mine is None) == (theirs == 0), (p, mine, theirs)
        verdicts[mine is None] += 1
    assert verdicts[True] > SETS // 50 and verdicts[False] > SETS // 50, verdicts
    # The knife edges: ell^n / G right at the top of the type, tau at -1/n, K on the axis.
    t, n = rule.t, rule.n
    top = _ell_top(rule)
    K0, tau0, ell0 = list(model.controller.K), model.controller.tau, model.controller.ell
    for ulps in range(-40, 41):
        for p in (dict(K=K0, tau=tau0, ell=_nudge(top, t, ulps), u_min=-1.0, u_max=1.0),
                  dict(K=K0, tau=_nudge(-1.0 / n, t, ulps), ell=ell0, u_min=-1.0, u_max=1.0)):
            ok = rule.accepts(**p)
            assert ok == (ctrl.set_params(**p) == 0), p
            edge[ok] += 1
    assert edge[True] and edge[False], edge


def _find_float_only_refusal() -> list[float]:
    """A K that is Hurwitz in double (is_hurwitz) but not in the float C: a pair ~1e-9 from the axis."""
    model = load_model(SEA, ["controller.scalar=float"])
    rule = SetParamsRule(model)
    rng = np.random.default_rng(5)
    for _ in range(20000):
        K = _hurwitz_K(rng, 4, 10 ** rng.uniform(-10, -7))
        if is_hurwitz(K) and not rule.accepts(K, -0.1, 200.0, -1.0, 1.0):
            return K
    raise AssertionError("no K found")


def _generate(tmp_path: Path, path: Path, *sets: str) -> subprocess.CompletedProcess:
    args = [sys.executable, "-m", "ftcgen", "generate", str(path), "-o", str(tmp_path / "out")]
    for item in sets:
        args += ["--set", item]
    return subprocess.run(args, capture_output=True, text=True, cwd=ROOT)


@pytest.mark.parametrize("sets, key", [
    (("controller.scalar=float", "controller.ell=1e10"), "controller.ell"),  # ell^4 overflows float
    (("controller.ell=1e80",), "controller.ell"),  # ... and double
    (("controller.scalar=float", "controller.tau=-0.2499999999"), "controller.tau"),  # -0.25 in float
    (("controller.scalar=float", "controller.poles=null", "controller.K=[1e39, 4, 6, 4]"), "controller.K"),
    (("controller.scalar=float", "controller.u_limits=[-1e39, 1]"), "controller.u_limits"),
    (("controller.scalar=float", "parameters.m_m=1e-34"), "parameters.m_m"),  # 1/G below FLT_MIN
    (("controller.scalar=float", "parameters.m_l=1e-40"), "parameters.m_l"),  # c_3 = k/m_l overflows
])
def test_generate_refuses_what_the_c_would_refuse(tmp_path: Path, sets: tuple[str, ...], key: str) -> None:
    done = _generate(tmp_path, SEA, *sets)
    assert done.returncode == 2, done.stderr
    assert f": {key}:" in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_generate_refuses_k_that_is_hurwitz_only_in_double(tmp_path: Path) -> None:
    K = _find_float_only_refusal()
    base = ("controller.poles=null", f"controller.K={K}")
    assert _generate(tmp_path / "d", SEA, *base).returncode == 0  # fine in double
    done = _generate(tmp_path / "f", SEA, *base, "controller.scalar=float")
    assert done.returncode == 2 and ": controller.K:" in done.stderr and "float" in done.stderr, done.stderr


def test_load_applies_the_rule_too() -> None:
    with pytest.raises(InputError, match="controller.ell"):
        load_model(SEA, ["controller.scalar=float", "controller.ell=1e10"])
    load_model(SEA, ["controller.ell=1e10"])  # double holds 1e40 * 6.3e-11


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_fits(scalar: str) -> None:
    from ftcgen.model import Scalar

    s, t = Scalar(scalar), DTYPES[Scalar(scalar)]
    info = np.finfo(t)
    assert fits(0.0, s) and fits(1.0, s) and fits(float(info.max), s) and fits(float(info.tiny), s)
    assert not fits(float(info.max) * 2, s) and not fits(float(info.tiny) / 2, s) and not fits(math.nan, s)


# ------------------------------------------------------------------ estimator settings (sensors:)

LEVANT = ("sensors.estimator=levant", "sensors.cutoff_hz=null", "sensors.lipschitz={q_l: 1000, q_m: 10000}")
SENSOR_CONFIGS = [("difference", ("sensors.cutoff_hz={q_l: 50, q_m: 0}",)), ("levant", LEVANT)]


def _tuning_sets(rng: np.random.Generator, rule: SetParamsRule) -> Iterator[list[float]]:
    """Random and knife-edge settings: cutoff around 0 and Nyquist, L around the normal range's floor."""
    t, count = rule.t, len(rule.tuning0)
    nyquist = float(rule.tuning_consts["nyquist"])
    floor = float(np.finfo(t).tiny) / float(rule.tuning_consts["lc"])  # lc * L becomes subnormal below
    specials = [math.nan, math.inf, -math.inf, -0.0, 0.0, -1e-30]
    for _ in range(SETS // 2):
        values = []
        for _ in range(count):
            r = rng.random()
            if r < 0.1:
                values.append(specials[rng.integers(len(specials))])
            elif rule.levant:
                values.append(_nudge(floor, t, int(rng.integers(-6, 7))) if r < 0.4 else 10 ** rng.uniform(-40, 38))
            elif r < 0.5:
                values.append(_nudge(nyquist, t, int(rng.integers(-6, 7))))
            else:
                values.append(rng.uniform(-50, 2 * nyquist))
        yield values


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("estimator, overrides", SENSOR_CONFIGS, ids=[c[0] for c in SENSOR_CONFIGS])
def test_python_rule_agrees_with_the_c_on_estimator_settings(estimator: str, overrides: tuple[str, ...], scalar: str,
                                                             build: Callable) -> None:
    model, module = build(SEA, [*overrides, f"controller.scalar={scalar}"])
    ctrl = module.new()
    rule = SetParamsRule(model)
    assert rule.tuning_field == ("lipschitz" if estimator == "levant" else "cutoff_hz") and len(rule.tuning0) == 2
    assert ctrl.default_params()["tuning"] == list(rule.tuning0)  # the file's values are the defaults
    c = model.controller
    limits = c.u_limits or (-math.inf, math.inf)
    rng = np.random.default_rng(zlib.crc32(repr((estimator, scalar)).encode()))
    verdicts = {True: 0, False: 0}
    for tuning in _tuning_sets(rng, rule):
        mine = rule.refusal(c.K, c.tau, c.ell, *limits, tuning=tuning)
        theirs = ctrl.set_params(c.K, c.tau, c.ell, *limits, tuning=tuning)
        assert (mine is None) == (theirs == 0), (tuning, mine, theirs)
        assert mine is None or mine.field == rule.tuning_field and mine.entry in (0, 1)
        verdicts[mine is None] += 1
    assert verdicts[True] > SETS // 50 and verdicts[False] > SETS // 50, verdicts
    # A bad gain still wins over good settings: the gains' checks come first, as in the C.
    refused = rule.refusal([math.nan, *c.K[1:]], c.tau, c.ell, *limits, tuning=rule.tuning0)
    assert refused is not None and refused.field == "K" and ctrl.set_params([math.nan, *c.K[1:]], c.tau, c.ell,
                                                                             *limits) != 0


@pytest.mark.parametrize("sets, bad, good, key", [
    (("controller.scalar=float",), "sensors.cutoff_hz=499.99999999", "sensors.cutoff_hz=499.9", "sensors.cutoff_hz"),
    (("controller.scalar=float",), "sensors.cutoff_hz={q_l: 10, q_m: 499.99999999}",
     "sensors.cutoff_hz={q_l: 10, q_m: 499.9}", "sensors.cutoff_hz.q_m"),  # 500.0f: the Nyquist rate
    (("controller.scalar=float", *LEVANT[:2]), "sensors.lipschitz=1e-33", "sensors.lipschitz=1e-31",
     "sensors.lipschitz"),  # h^2 lambda0 L below FLT_MIN
    (LEVANT[:2], "sensors.lipschitz={q_l: 1e-305, q_m: 1000}", "sensors.lipschitz={q_l: 1e-300, q_m: 1000}",
     "sensors.lipschitz.q_l"),  # ... below DBL_MIN
])
def test_generate_refuses_estimator_settings_the_c_would_refuse(tmp_path: Path, sets: tuple[str, ...], bad: str,
                                                                 good: str, key: str) -> None:
    done = _generate(tmp_path, SEA, *sets, bad)
    assert done.returncode == 2, done.stderr
    assert f": {key}:" in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
    assert _generate(tmp_path / "ok", SEA, *sets, good).returncode == 0  # the frontend alone accepts both
