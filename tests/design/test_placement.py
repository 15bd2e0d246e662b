"""Closed-loop pole placement (docs/design-and-checks.md, pole placement): what `check` reports is what was asked for.

Checked on every example and on random plants of the model class (n = 2..6,
nonlinear phi, gains of either sign, set-points away from the origin), and
cross-checked with python-control: the poles of feedback(ss(A, B, I, 0), Kx),
the ZOH spectral radius of c2d, and place(A, B, poles).
"""

from __future__ import annotations

import math
from pathlib import Path

import control
import numpy as np
import pytest

import ftcgen
from conftest import EXAMPLES, ROOT
from ftcgen.designs.synthesis import Pattern, fastest_design, pattern_poles

RTOL = 1e-6


def _distinct_poles(rng: np.random.Generator, n: int, scale: float) -> list[complex]:
    poles: list[complex] = []
    while len(poles) < n:
        if n - len(poles) >= 2 and rng.random() < 0.5:
            re, im = -scale * rng.uniform(1.0, 2.0), scale * rng.uniform(0.2, 1.0)
            poles += [complex(re, im), complex(re, -im)]
        else:
            poles.append(complex(-scale * rng.uniform(1.0, 2.0)))
    return poles


def _yaml_poles(poles: list[complex]) -> list[object]:
    return [[p.real, p.imag] if p.imag else p.real for p in poles]


def _assert_poles(reported: list[list[float]], requested: list[complex]) -> None:
    got = sorted((complex(re, im) for re, im in reported), key=lambda p: (p.real, p.imag))
    want = sorted(requested, key=lambda p: (p.real, p.imag))
    for g, w in zip(got, want, strict=True):
        assert abs(g - w) <= RTOL * abs(w), f"pole {g} instead of {w} (relative {abs(g - w) / abs(w):.2e})"


def _random_plant(rng: np.random.Generator, n: int) -> dict[str, object]:
    states = [f"x{i}" for i in range(1, n + 1)]
    params: dict[str, float] = {}
    dynamics = {}
    for i, s in enumerate(states):
        succ = states[i + 1] if i + 1 < n else "u"
        g = float(rng.choice([-1, 1]) * rng.uniform(0.5, 3.0))
        params[f"g{i + 1}"] = g
        terms = [f"a{i + 1}*sin({s})"]
        params[f"a{i + 1}"] = float(rng.uniform(-1, 1))
        if i > 0:
            terms.append(f"b{i + 1}*tanh({states[i - 1]})*{s}")
            terms.append(f"c{i + 1}*{states[0]}**2")
            params[f"b{i + 1}"] = float(rng.uniform(-1, 1))
            params[f"c{i + 1}"] = float(rng.uniform(-0.5, 0.5))
        dynamics[s] = f"g{i + 1}*{succ} + " + " + ".join(terms)
    setpoint = bool(rng.random() < 0.5)
    return {"name": f"random{n}", "parameters": params, "states": states, "input": "u", "dynamics": dynamics,
            "reference": 0.3 if setpoint else "0.2*sin(2*t)",
            "controller": {"tau": -0.05, "ell": 1.0, "rate_hz": 1000}}


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: Path(p).stem)
def test_examples_get_the_requested_closed_loop_poles(path: Path) -> None:
    base = ftcgen.load(path)
    fastest = max(abs(p[0] + 1j * p[1]) for p in ftcgen.check(base, run=False).continuous_poles)
    poles = _distinct_poles(np.random.default_rng(len(str(path))), base.n, 2.0 * fastest)
    model = ftcgen.load(path, set=["controller.K=null", "controller.poles=null", "controller.closed_loop_poles=null",
                                   f"controller.closed_loop_poles={_yaml_poles(poles)}"])
    _assert_poles(ftcgen.check(model, run=False).continuous_poles, poles)


@pytest.mark.parametrize("seed", range(15))
def test_random_plants_get_the_requested_closed_loop_poles(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 2 + seed % 5
    tree = _random_plant(rng, n)
    poles = _distinct_poles(rng, n, 30.0)
    tree["controller"]["closed_loop_poles"] = _yaml_poles(poles)  # type: ignore[index]
    model = ftcgen.from_dict(tree)
    _assert_poles(ftcgen.check(model, run=False).continuous_poles, poles)


def test_repeated_poles_match_in_the_characteristic_polynomial() -> None:
    """A triple pole at -20 (the pendulum of the issue): the polynomial is exact; eigenvalues of a
    defective matrix are only accurate to about eps^(1/3), which is all a double can resolve."""
    tree = {"name": "pendulum", "parameters": {"g": 9.81, "L": 0.5, "b": 0.1, "k": 2.0},
            "states": ["th", "om", "tq"], "input": "u",
            "dynamics": {"th": "om", "om": "-(g/L)*sin(th) - b*om + tq", "tq": "-k*tq + u"},
            "reference": 0.2, "controller": {"closed_loop_poles": [-20, -20, -20], "tau": -0.1, "ell": 20}}
    model = ftcgen.from_dict(tree)
    lin = ftcgen.linearize(model)
    closed = np.real(np.poly(lin.A - lin.B @ lin.Kx[None, :]))
    assert np.allclose(closed, np.poly([-20, -20, -20]), rtol=1e-9)
    for re, im in ftcgen.check(model, run=False).continuous_poles:
        assert abs(complex(re, im) + 20) < 20 * 1e-4


def test_slow_poles_are_refused_with_the_reason() -> None:
    with pytest.raises(ftcgen.InputError) as err:
        ftcgen.load(ROOT / "examples" / "flexible_joint.yaml",
                    set=["controller.closed_loop_poles=[-10, -15, -20, -25]"])
    text = str(err.value)
    assert text.startswith(str(ROOT / "examples" / "flexible_joint.yaml") + ": controller.closed_loop_poles:")
    assert "not Hurwitz" in text and "no ell helps" in text and "faster poles" in text


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: Path(p).stem)
def test_python_control_agrees(path: Path) -> None:
    model = ftcgen.load(path)
    lin = ftcgen.linearize(model)
    report = ftcgen.check(model, run=False)
    n = model.n
    loop = control.feedback(control.ss(lin.A, lin.B, np.eye(n), np.zeros((n, 1))), lin.Kx[None, :])
    _assert_poles(report.continuous_poles, list(control.poles(loop)))
    sampled = control.c2d(control.ss(lin.A, lin.B, np.eye(n), np.zeros((n, 1))), 1.0 / model.controller.rate_hz, "zoh")
    radius = float(np.max(np.abs(np.linalg.eigvals(sampled.A - sampled.B @ lin.Kx[None, :]))))
    assert math.isclose(radius, report.zoh_spectral_radius, rel_tol=1e-9)
    poles = [complex(re, im) for re, im in report.continuous_poles]
    distinct = min(abs(a - b) for i, a in enumerate(poles) for b in poles[i + 1:]) > 1e-3 * max(map(abs, poles))
    # scipy's place (behind control.place) refuses repeated poles; Ackermann takes them (the polynomial).
    Kx = np.asarray(control.place(lin.A, lin.B, poles) if distinct else
                    control.acker(lin.A, lin.B, np.roots(np.real(np.poly(lin.A - lin.B @ lin.Kx[None, :]))))).ravel()
    assert np.allclose(Kx, lin.Kx, rtol=1e-6), (Kx, lin.Kx)


@pytest.mark.parametrize("pattern", list(Pattern), ids=lambda p: p.value)
def test_bandwidth_max_is_stable_at_the_rate_with_the_stated_radius(pattern: Pattern) -> None:
    model = ftcgen.load(ROOT / "sea.yaml")
    best = fastest_design(model, pattern, max_radius=0.9)
    report = ftcgen.check(best.model, run=False)
    # --max-radius bounds the loop as run (sea.yaml: the C's difference estimator with its 50 Hz low-pass)
    assert report.run_spectral_radius <= 0.9 + 1e-12
    assert report.run_spectral_radius > 0.9 - 1e-3  # the search ends at the boundary, not anywhere below it
    lin = ftcgen.linearize(best.model)
    closed = np.real(np.poly(lin.A - lin.B @ lin.Kx[None, :]))
    assert np.allclose(closed, np.real(np.poly(best.poles)), rtol=1e-8)  # repeated poles: compare polynomials
    faster = [p * 1.05 for p in best.poles]
    # the linear design alone (judged=False): 5 % faster than the boundary is past it (its run is not the point here)
    assert ftcgen.check(ftcgen.design(model, closed_loop_poles=faster, judged=False).model,
                        run=False).run_spectral_radius > 0.9


def test_patterns_are_what_their_names_say() -> None:
    rep = pattern_poles(Pattern.REPEATED, 3, 10.0)
    assert all(p == -10 for p in rep)
    butter = pattern_poles(Pattern.BUTTERWORTH, 4, 10.0)
    assert np.allclose(np.abs(butter), 10.0) and all(p.real < 0 for p in butter)
    bessel = pattern_poles(Pattern.BESSEL, 4, 10.0)
    assert sorted(bessel, key=lambda p: (p.real, p.imag)) == sorted([np.conj(p) for p in bessel],
                                                                    key=lambda p: (p.real, p.imag))
