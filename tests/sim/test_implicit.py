"""controller.discretisation: implicit (docs/implicit.md): the C against its NumPy twin, and what the scheme buys.

* Closed loop, tick by tick, full-state and encoder-only: u from the C equals the NumPy
  implicit law (``ftcgen.sim.implicit_law``) on the same measured x (or estimate) and x*.
* On the nominal chain of integrators the implicit law brings z to zero (below 10 machine
  epsilons of the initial error) in finitely many ticks, where the explicit law keeps chattering.
* On examples/sea_paper.yaml at input gain 0.19 (exact states, no friction, 1 kHz, tau = -0.15,
  the setting of paper/clean.py) the implicit ripple is at least 10x smaller, its ISE no worse.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import ROOT, assert_estimated_loop_matches, assert_matches_reference
from ftcgen.designs.check import check_design, loop_matrices
from ftcgen.designs.linear import zoh_spectral_radius
from ftcgen.errors import InputError
from ftcgen.model import Model
from ftcgen.pipeline import HOST_BENCH, emit, load_model
from ftcgen.sim import metrics
from ftcgen.sim.closedloop import run
from ftcgen.sim.estimators import MeasuredController
from ftcgen.sim.implicit_law import implicit_v, prediction, spow
from ftcgen.sim.reference import Gains, ReferenceLaw
from ftcgen.sim.simulate import run_judgement, simulate_run
from ftcgen.symbolic.weights import implicit_steps

from paper.clean import task
from paper.runs import ripple

IMPLICIT = "controller.discretisation=implicit"
RTOL = {"double": 1e-12, "float": 1e-4}
TICKS = 1500
SEA, PAPER, DINT = ROOT / "sea.yaml", ROOT / "examples" / "sea_paper.yaml", ROOT / "examples" / "double_integrator.yaml"
EPS = float(np.finfo(np.float64).eps)


@pytest.mark.parametrize("spow", ["libm", "fast"])
@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("path", [SEA, PAPER, DINT], ids=["sea", "sea_paper", "double_integrator"])
def test_step_matches_reference(path: Path, scalar: str, spow: str, build: Callable) -> None:
    """Full-state _step: the C's u is the NumPy implicit law's on the same x and x*, every tick."""
    model, module = build(path, [IMPLICIT, f"controller.scalar={scalar}", f"controller.spow={spow}"])
    assert any("_link[i]" in line for line in module.unit.power.fill_body)  # the implicit law was emitted
    law = ReferenceLaw(model)
    trace = run(model, module.new(), law, ticks=TICKS)
    assert np.all(trace.rc == 0)
    assert_matches_reference(trace, model, law, RTOL[scalar])
    assert np.ptp(trace.u) > 0 and np.ptp(trace.y) > 0


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_fast16_matches_reference(scalar: str, build: Callable) -> None:
    """spow: fast16 (float: the 2^-16 power, whose inverse power is 32 times coarser) within the bench tolerance."""
    model, module = build(SEA, [IMPLICIT, f"controller.scalar={scalar}", "controller.spow=fast16", "sensors=null"])
    law = ReferenceLaw(model)
    trace = run(model, module.new(), law, ticks=TICKS)
    assert np.all(trace.rc == 0)
    assert_matches_reference(trace, model, law, RTOL[scalar])


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_step_meas_matches_reference(scalar: str, build: Callable) -> None:
    """Encoder-only _step_meas on sea.yaml: u is the NumPy implicit law on the C's estimate and x*."""
    model, module = build(SEA, [IMPLICIT, f"controller.scalar={scalar}", "controller.spow=fast"])
    assert model.sensors is not None
    law = ReferenceLaw(model)
    ctrl = MeasuredController(module.new())
    trace = run(model, ctrl, law, ticks=TICKS)
    assert_estimated_loop_matches(model, ctrl, law, trace, RTOL[scalar])


def test_explicit_is_the_default_and_unchanged(build: Callable) -> None:
    """Without the key the law is the explicit one: no solve in the C."""
    model, module = build(DINT)
    assert model.controller.discretisation.value == "explicit"
    assert not any("_link" in line for line in (*module.unit.support, *module.unit.power.fill_body))


_MAGNITUDE = st.floats(min_value=-10.0, max_value=1.0)  # log10 |z_i|
_SIGN = st.sampled_from([-1.0, 1.0])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(_MAGNITUDE, _SIGN), min_size=4, max_size=4))
def test_the_solve_finds_the_root_of_the_implicit_step(z_parts: list[tuple[float, float]]) -> None:
    """Enough Newton steps give v with F(v) = v + sum k_i sig(a_i + s_i v)^p_i = 0 (to rounding), and the shipped
    count's v always lies in the proven bracket between 0 and -S0 (sea_paper, tau = -0.15: slopes up to 454)."""
    model = _PAPER_IMPLICIT
    gains, n = Gains.of(model), model.n
    h = gains.ell * implicit_steps(model)
    k, p = np.asarray(gains.K), (1 + n * gains.tau) / (1 + np.arange(n) * gains.tau)
    z = np.array([sign * 10.0 ** m for m, sign in z_parts])
    a, s = prediction(z, h)
    s0 = sum(k[i] * spow(a[i], p[i]) for i in range(n))
    for steps in (model.controller.implicit_iterations, 40):
        v = implicit_v(z, h, k, p, steps)
        assert min(0.0, -s0) <= v <= max(0.0, -s0)
    terms = [k[i] * spow(a[i] + s[i] * v, p[i]) for i in range(n)]
    assert abs(v + sum(terms)) <= 1e-9 * (abs(v) + sum(abs(t) for t in terms))


_PAPER_IMPLICIT = load_model(PAPER, [IMPLICIT, "controller.tau=-0.15"])


def _error(path: Path, discretisation: str, x0: list[float], extra: list[str], build: Callable) -> np.ndarray:
    """max_i |x_i - x*_i| per tick of a closed loop with reference 0 from x0."""
    sets = [f"controller.discretisation={discretisation}", "reference=0", f"simulation.x0={x0}", *extra]
    model, module = build(path, sets)
    trace = run(model, module.new(), None)
    assert trace.diverged_at is None
    return np.max(np.abs(trace.x[:, :model.n] - trace.xstar[:, :model.n]), axis=1)


CHAIN3 = ROOT / "tests" / "models" / "pure_chain3.yaml"  # x1' = 2 x2, x2' = x3 / 2, x3' = 3 u: a chain with gains


@pytest.mark.parametrize("x0", [[1.0, 0.0], [-0.3, 2.0], [0.05, -0.5], [0.0, 1.0]], ids=str)
def test_chain_reaches_zero_where_explicit_chatters(x0: list[float], build: Callable) -> None:
    """The double integrator (tau = -0.2, RK4 plant under zero-order hold, exact states): the implicit error falls
    below 10 eps of its scale (the initial error) in finitely many ticks and stays there; the explicit law's
    error keeps moving, far above that."""
    scale = float(np.max(np.abs(x0)))
    implicit = _error(DINT, "implicit", x0, [], build)
    explicit = _error(DINT, "explicit", x0, [], build)
    floor = 10 * EPS * scale
    above = np.flatnonzero(implicit >= floor)
    settled = int(above[-1]) + 1  # from this tick on the error is zero at the floor's resolution
    assert settled <= len(implicit) // 2, f"implicit error above {floor:.3g} until tick {settled} of {len(implicit)}"
    tail = explicit[-len(explicit) // 5:]
    assert tail.min() > 1e3 * floor and np.ptp(tail) > 0, "the explicit law did not chatter"


@pytest.mark.parametrize("x0", [[0.2, 0.0, 0.0], [-0.1, 0.3, -1.0]], ids=str)
def test_three_state_chain_chatters_far_less(x0: list[float], build: Callable) -> None:
    """n = 3 (pure_chain3, tau = -0.2): the implicit Euler prediction is not the plant's zero-order hold, and a
    cycle remains (docs/implicit.md), but at least 10^4 times below the explicit law's."""
    extra = ["controller.tau=-0.2"]  # the file ships tau = 0 (linear feedback)
    implicit = _error(CHAIN3, "implicit", x0, extra, build)
    explicit = _error(CHAIN3, "explicit", x0, extra, build)
    fifth = len(explicit) // 5
    assert implicit[-fifth:].max() * 1e4 <= explicit[-fifth:].max(), (implicit[-fifth:].max(), explicit[-fifth:].max())


def test_sea_paper_ripple_ten_times_smaller(build: Callable) -> None:
    """paper/clean.py's clean setting, tau = -0.15 at 1 kHz: explicit ripple ~46 mrad; implicit >= 10x smaller."""
    t = task(-0.15, 1000.0, False)
    found = {}
    for disc in ("explicit", "implicit"):
        model, module = build(t.condition.path, [*t.overrides(), f"controller.discretisation={disc}"])
        trace = run(model, module.new(), None)
        assert trace.diverged_at is None
        r = np.full_like(trace.y, 0.5)
        found[disc] = (ripple(trace.y), metrics.ise_setpoint(trace.t, trace.y, r, 0.5, float(trace.y[0])))
    (rip_e, ise_e), (rip_i, ise_i) = found["explicit"], found["implicit"]
    assert rip_e > 0.04  # the limit cycle the issue measured (45.8 mrad)
    assert rip_i * 10 <= rip_e, found
    assert ise_i <= ise_e, found


def test_physical_coordinates_with_a_negative_gain_are_refused(tmp_path: Path) -> None:
    """implicit in physical coordinates needs every g_i > 0 (the prediction's slopes): one line naming the key.

    x2' = -u / m in physical coordinates with K = [-1, -2] is a stable explicit design, refused as implicit."""
    text = DINT.read_text().replace("coordinates: chain", "coordinates: physical").replace("x2: u/m", "x2: -u/m")
    src = tmp_path / "neg.yaml"
    src.write_text(text)
    sets = ["controller.poles=null", "controller.K=[-1, -2]"]
    emit(load_model(src, sets), HOST_BENCH)  # explicit: generated
    with pytest.raises(InputError) as info:
        emit(load_model(src, [*sets, IMPLICIT]), HOST_BENCH)
    assert info.value.path == "controller.discretisation" and "g_2 = -1" in info.value.problem


def _law_row(model: Model, delta: float = 1e-6) -> np.ndarray:
    """The NumPy law's u - u* per unit error of each state, at tau = 0 (a linear law, so exact columns)."""
    law, gains = ReferenceLaw(model), Gains.of(model)
    xs = law.generators(law.reference_jet(0, exact_time=True))
    base = xs[:model.n].copy()
    return np.array([-(law.control(base + delta * np.eye(model.n)[j], xs, gains)[0] - xs[model.n]) / delta
                     for j in range(model.n)])


def test_paper_literal_gains_at_1khz_are_stable_only_implicit() -> None:
    """The paper's printed gains (sea_paper.yaml, tau = 0 linearisation, 1 kHz, input gain 1): the explicit ZOH loop
    has spectral radius about 3 (docs/mathematics.md); the implicit law's linear feedback gives a stable loop."""
    radii = {}
    for disc in ("explicit", "implicit"):
        model = load_model(PAPER, ["controller.tau=0", "controller.u_limits=null", f"controller.discretisation={disc}"])
        A, B, Kx = loop_matrices(model)
        row = _law_row(model)
        np.testing.assert_allclose(row, Kx, rtol=1e-6)  # the check's feedback row is the NumPy law's, either way
        radii[disc] = zoh_spectral_radius(A, B, row[None, :], model.controller.rate_hz)
    assert radii["explicit"] > 2.5, radii
    assert radii["implicit"] < 1.0, radii
    # and ftcgen check judges the loop that runs: the implicit one's radius, not the explicit law's
    model = load_model(PAPER, ["controller.tau=0", "controller.u_limits=null", IMPLICIT])
    assert check_design(model).zoh_spectral_radius == pytest.approx(radii["implicit"], rel=1e-6)


@pytest.mark.parametrize("path", [SEA, DINT], ids=["sea", "double_integrator"])
def test_the_checks_row_is_the_implicit_laws_in_chain_coordinates(path: Path) -> None:
    """linearize.law_row (what check, design and the as-run loop use) against the NumPy implicit law at tau = 0."""
    model = load_model(path, ["controller.tau=0", "controller.u_limits=null", IMPLICIT])
    np.testing.assert_allclose(_law_row(model), loop_matrices(model)[2], rtol=1e-6)


def test_a_negative_k_is_refused_at_generation_and_by_set_params(build: Callable) -> None:
    """Physical coordinates admit K = [0.5, -0.001, 0.1, 0.01] (a stable explicit loop), not the implicit solve,
    whose terms must all grow with v: generation names the key, and the C's _set_params returns EPARAM."""
    bad = [0.5, -0.001, 0.1, 0.01]
    emit(load_model(PAPER, [f"controller.K={bad}"]), HOST_BENCH)  # explicit: generated
    with pytest.raises(InputError) as info:
        emit(load_model(PAPER, [f"controller.K={bad}", IMPLICIT]), HOST_BENCH)
    assert info.value.path == "controller.discretisation" and "k_2 = -0.001" in info.value.problem
    lib_rc = {}
    for disc in ("explicit", "implicit"):
        model, module = build(PAPER, [f"controller.discretisation={disc}"])
        ctrl = module.new()
        c = model.controller
        lib_rc[disc] = ctrl.set_params(bad, c.tau, c.ell, -0.5, 0.5)
        assert ctrl.set_params(list(c.K), c.tau, c.ell, -0.5, 0.5) == 0
    ok = 0
    assert lib_rc["explicit"] == ok and lib_rc["implicit"] != ok, lib_rc


@pytest.mark.parametrize("tau", [-0.1, -0.15])
def test_sea_with_encoders_ok_at_a_rate_where_explicit_cycles(tau: float) -> None:
    """sea.yaml (encoders, friction) at 400 Hz: the implicit law's verdict is ok where the explicit law's is a
    limit cycle (docs/implicit.md, the lowest rates per tau)."""
    verdicts = {}
    for disc in ("explicit", "implicit"):
        model = load_model(SEA, [f"controller.tau={tau}", "controller.rate_hz=400", f"controller.discretisation={disc}"])
        trace, _ = simulate_run(model)
        verdicts[disc] = run_judgement(model, trace).verdict.value
    assert verdicts == {"explicit": "limit-cycle", "implicit": "ok"}, verdicts
