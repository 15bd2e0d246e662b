"""paper/: the paper's printed tables, its settings, the equal-initial-torque rule, the exact C forms of the
baselines that the Monte Carlo runs, and the table layout (fast; `make paper` itself is not rerun here)."""

from __future__ import annotations

import re
from typing import Callable

import numpy as np
import pytest

from conftest import ROOT
from ftcgen.sim.baselines import PD, Predictive

from paper import designs as D
from paper import tables
from paper.conditions import Condition, SETPOINT, TRAJECTORY
from paper.designs import Design
from paper.paper_values import SAME_SETTING, TABLE_II, TABLE_III, UNITS, paper_row
from paper.runs import Run, Task

NUMBER = r"(−?\d+\.\d\d)"


def test_paper_values_match_the_printed_tables() -> None:
    text = (ROOT / "paper" / "paper_tables.txt").read_text().replace("\ufffd", "ℓ")
    label = r"((?:kp|τ|ℓ|k1) = −?[\d.]+|OC\d|FTC\d)"
    found = [(m.group(1), tuple(float(g.replace("−", "-")) for g in m.groups()[1:]))
             for m in re.finditer(label + rf" {NUMBER} {NUMBER} {NUMBER}", text)]
    printed = [(p, (r.overshoot, r.offset, r.ise)) for (_, p), r in [*TABLE_II.items(), *TABLE_III.items()]]
    assert len(found) == 20
    assert found == printed


def test_rows_the_paper_prints_twice_are_one_setting_in_ours() -> None:
    designs = {d.key: d for ds in D.table_ii("literal").values() for d in ds}
    designs.update({d.key: d for d in D.table_iii()})
    for a, b in SAME_SETTING:
        assert paper_row(*a) == paper_row(*b)
        assert designs[a].overrides == designs[b].overrides


def test_equal_initial_torque_rule(build: Callable) -> None:
    """The OC horizon gives the predictive law (NumPy) the first torque of its FTC (the generated C)."""
    for ftc, oc in ((D.ftc1(), D.table_iii()[0]), (D.ftc2(), D.table_iii()[1])):
        _, module = build(D.FILES["literal"], ["controller.u_limits=[-100, 100]", f"reference={SETPOINT}",
                                               *ftc.overrides])
        _, u_ftc = module.new().step(np.zeros(4))
        pred = Predictive(D.literal_model(oc, ["controller.u_limits=[-100, 100]"]))
        _, u_oc = pred.step(np.zeros(4))
        assert 0.1 < u_ftc < 1.0
        assert u_oc == pytest.approx(u_ftc, rel=1e-9)


@pytest.mark.parametrize("reference", [SETPOINT, TRAJECTORY])
def test_predictive_is_the_physical_linear_law_with_its_row(build: Callable, reference: str) -> None:
    """On the linear SEA the predictive law is u* - F (x - x*) for any reference: the Monte Carlo's C form."""
    T = 0.0074
    F = D.predictive_row(T)
    lim = "controller.u_limits=[-1000, 1000]"
    _, module = build(D.FILES["literal"], [lim, f"reference={reference}", "controller.tau=0", "controller.ell=1",
                                           f"controller.K=[{', '.join(repr(float(v)) for v in F)}]"])
    pred = Predictive(D.literal_model(D.predictive("OC", T), [lim, f"reference={reference}"]))
    ctrl, rng = module.new(), np.random.default_rng(1)
    for _ in range(50):
        x = rng.normal(scale=[0.3, 2.0, 0.3, 2.0])
        _, u_c = ctrl.step(x)
        _, u_p = pred.step(x)
        assert u_p == pytest.approx(u_c, rel=1e-9, abs=1e-9 * np.abs(F) @ np.abs(x))


def test_pd_at_an_input_gain_is_the_scaled_physical_law(build: Callable) -> None:
    """PD's torque at input gain g = the C law with K = [g kp, g kd, 0, 0] at gain 1 (set-point)."""
    g, kp, kd = 0.19, 0.5, 0.01
    _, module = build(D.FILES["literal"], ["controller.u_limits=[-100, 100]", f"reference={SETPOINT}",
                                           "controller.tau=0", "controller.ell=1", f"controller.K=[{g * kp}, {g * kd}, 0, 0]"])
    pd = PD(D.literal_model(D.pd(kp, kd), ["controller.u_limits=[-100, 100]"]))
    ctrl, rng = module.new(), np.random.default_rng(2)
    for _ in range(50):
        x = rng.normal(scale=[0.3, 2.0, 0.3, 2.0])
        _, u_c = ctrl.step(x)
        _, u_p = pd.step(x)
        assert u_c == pytest.approx(g * u_p, rel=1e-12, abs=1e-15)


def test_largest_stable_gains_bracket_the_unit_circle_and_g_s_halves_the_smallest() -> None:
    rows_ = [D.pd(0.9), D.table_ii("literal")["ell"][-1], D.table_iii()[0]]  # PD, FTC and OC: the three paths
    gains = D.largest_stable_gains(rows_)
    g_s, g_min = D.stable_gain(gains)
    assert g_min == min(gains)
    assert 0.9 * g_min / 2 <= g_s <= g_min / 2
    A, B, rows = D.feedback_rows(rows_)
    from ftcgen.designs.linear import zoh_spectral_radius
    for F, g in zip(rows, gains):
        assert zoh_spectral_radius(A, 0.999 * g * B, F, 1000.0) < 1.0 < zoh_spectral_radius(A, 1.001 * g * B, F, 1000.0)


def _fake_run(design: Design, reference: str, os_: float, off: float, ise: float) -> Run:
    m = {"overshoot_pct": os_, "offset": off / UNITS["offset"][1], "ise": ise / UNITS["ise"][1], "u_peak": 0.1,
         "ripple": 0.0}
    z = np.zeros(2)
    return Run(Task(Condition("literal"), design, reference), m, z, z, z, z, z, False, 8)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_trend_column_agrees_with_a_copy_of_the_paper_and_not_with_its_mirror(sign: float) -> None:
    """Ours = the paper's own values (sign +1) agrees everywhere; mirrored around a constant it disagrees."""
    block = D.table_ii("literal")["tau"]
    rows = []
    for d in block:
        p = paper_row(*d.key)
        vals = [(v if sign > 0 else 1000.0 - v) for v in (p.overshoot, abs(p.offset), p.ise)]
        rows.append(tables.Row(d, _fake_run(d, SETPOINT, vals[0], vals[1], 0), _fake_run(d, TRAJECTORY, 0, 0, vals[2])))
    lines, score = tables.table_ii({"tau": rows})
    agree, total = score["tau"]
    assert total == 3 * (len(block) - 1)
    steps_flat = sum(tables.direction(abs(getattr(paper_row(*a.key), m)), abs(getattr(paper_row(*b.key), m))) == "="
                     for a, b in zip(block, block[1:]) for m in tables.METRICS)
    assert agree == (total if sign > 0 else steps_flat)
    cells = {re.sub(r"\\\|", "", line).count("|") for line in lines}  # escaped pipes are text, not columns
    assert len(cells) == 1


def test_describing_gains_are_the_first_harmonic_of_the_signed_power() -> None:
    """rates.describing_gains against a numerical Fourier integral, on a synthetic cycle around the set-point."""
    from paper import rates

    tau, amp = -0.15, np.array([0.08, 19.0, 0.15, 45.0])
    run0 = _fake_run(rates.design("literal", tau), SETPOINT, 0, 0, 0)
    t = np.arange(0, 1.0, 2e-4)
    xstar = np.array([0.5, 0.0, 0.5, 0.0])  # physical coordinates, set-point: x* = [r, 0, r, 0]
    x = xstar + amp * np.sin(2 * np.pi * 41.0 * t + 0.3)[:, None]
    run = Run(run0.task, run0.metrics, t, x[:, 0], np.full_like(t, 0.5), np.zeros_like(t), x, False, 8)
    got_amp, gains = rates.describing_gains(run, tau)
    np.testing.assert_allclose(got_amp, amp, rtol=1e-3)
    theta = np.linspace(0, 2 * np.pi, 200001)
    for i, (a, g) in enumerate(zip(got_amp, gains)):
        p = (1 + 4 * tau) / (1 + i * tau)
        s = np.sin(theta)
        first = np.trapezoid(np.sign(s) * np.abs(a * s) ** p * s, theta) / np.pi  # first sine harmonic
        assert g == pytest.approx(first / a, rel=1e-6)


# ------------------------------------------------------------------ facts without simulation (paper/critical.py)

def test_the_critical_rate_has_a_closed_form_that_the_full_loop_confirms() -> None:
    """f* = a / ln((r+1)/(r-1)) of the motor-velocity loop alone, against ftcgen's bisection on the whole
    4-state ZOH loop of the printed gains at tau = 0: within 0.1 %, and the pole is -1 exactly there."""
    from ftcgen.designs.linear import min_stable_rate_hz
    from paper import critical

    rate = critical.critical_rate_hz()
    assert critical.velocity_loop_pole(1.0 / rate) == pytest.approx(-1.0, abs=1e-12)
    assert critical.velocity_loop_pole(1.001 / rate) < -1.0 < critical.velocity_loop_pole(0.999 / rate)
    A, B, (F,) = D.feedback_rows([D.ftc("tau", "", D.K_PAPER, 1.0, 0.0)])
    assert abs(min_stable_rate_hz(A, B, F) / rate - 1.0) < 1e-3
    assert critical.critical_rate_hz(k4=0.5e-3) == 0.0  # r < 1: the velocity loop alone never goes unstable


def test_the_pd_rows_are_unstable_in_continuous_time_at_every_printed_kp() -> None:
    """The independent (A, B) is the literal model's, and the rightmost PD pole pair is in the right half-plane."""
    from ftcgen.designs.linear import continuous_closed_loop
    from paper import critical

    A_ours, B_ours = critical.SeaParameters().matrices()
    A, B, rows = D.feedback_rows([D.pd(kp) for kp in (0.3, 0.5, 0.7, 0.9)])
    np.testing.assert_allclose(A_ours, A, rtol=1e-12)
    np.testing.assert_allclose(B_ours, B, rtol=1e-12)
    for kp, F in zip((0.3, 0.5, 0.7, 0.9), rows):
        poles = critical.pd_poles(kp)
        np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(continuous_closed_loop(A, B, F)), rtol=1e-9)
        assert poles[0].real > 30.0 and abs(poles[0].imag) > 400.0, poles
        g = critical.pd_max_stable_gain(kp)  # a smaller actuator gain does rescue it
        assert 0.3 < g < 1.0 and critical.pd_poles(kp, gain=0.99 * g)[0].real < 0.0 < critical.pd_poles(kp, gain=1.01 * g)[0].real


def test_the_printed_K_is_not_hurwitz_as_a_chain_polynomial() -> None:
    from ftcgen.symbolic.poly import is_hurwitz
    from paper import critical

    column = critical.routh_first_column(critical.chain_polynomial())
    assert column[2] == pytest.approx(-0.9)
    assert not is_hurwitz(D.K_PAPER) and np.roots(critical.chain_polynomial()).real.max() > 0.0
    assert min(critical.routh_first_column(critical.chain_polynomial(D.K_CHAIN))) > 0.0  # (s + 1)^4 is


def test_the_discussion_states_the_computed_facts() -> None:
    from paper import critical

    text = (ROOT / "paper" / "discussion.md").read_text(encoding="utf-8")
    for line in critical.summary().splitlines():
        assert line in text, line


def test_the_as_run_page_is_current_and_restates_the_margin_on_the_simulated_loop() -> None:
    """paper/as_run.md is what paper/as_run.py computes now; the printed FTC's loop as run has radius 1.31 at
    input gain 1 (3.03 ideal) and a larger stable gain than the ideal loop, the PD rows a smaller one."""
    from paper import as_run

    found = as_run.rows()
    assert (ROOT / "paper" / "as_run.md").read_text(encoding="utf-8") == as_run.page_of(found)
    by_label = {r.design.label: r for r in found}
    ftc = by_label["τ = 0"]
    assert abs(ftc.run_radius - 1.306) < 5e-3 and ftc.run_gain > ftc.ideal_gain
    assert all(r.run_gain < r.ideal_gain for r in found if r.design.pd_gains is not None)
    worst = min(r.run_gain for r in found)
    discussion = (ROOT / "paper" / "discussion.md").read_text(encoding="utf-8")
    assert f"{20 * np.log10(worst / 0.19):.1f} to" in discussion


def test_the_negative_tau_limit_cycle_is_the_laws_not_the_sensors() -> None:
    """tau = -0.15 at g_s, 1 kHz, set-point: without friction and with exact states the ripple is larger than
    with friction and encoders (45.8 against 16 mrad), so quantisation does not cause it; both runs are the
    ones paper/clean.md prints, and the discussion no longer says "Quantisation limits a negative τ"."""
    from paper import clean
    from paper.runs import execute

    full, bare = execute(clean.task(-0.15, 1000.0, True)), execute(clean.task(-0.15, 1000.0, False))
    assert not full.diverged and not bare.diverged
    assert bare.metrics["ripple"] > 2.0 * full.metrics["ripple"] > 0.02, (bare.metrics["ripple"], full.metrics["ripple"])
    page = (ROOT / "paper" / "clean.md").read_text(encoding="utf-8")
    row = f"| τ = −0.15 | 1000 | {full.metrics['ripple'] * 1e3:.3g} | {bare.metrics['ripple'] * 1e3:.3g} |"
    assert row in page, row
    # the implicit columns (docs/implicit.md): the same rows with the implicit law, at least 10x less ripple clean
    full_i, bare_i = execute(clean.task(-0.15, 1000.0, True, True)), execute(clean.task(-0.15, 1000.0, False, True))
    assert 10 * bare_i.metrics["ripple"] < bare.metrics["ripple"] and bare_i.metrics["ise"] <= bare.metrics["ise"]
    row += f" {full_i.metrics['ripple'] * 1e3:.3g} | {bare_i.metrics['ripple'] * 1e3:.3g} |"
    assert row in page, row
    discussion = (ROOT / "paper" / "discussion.md").read_text(encoding="utf-8")
    assert "Quantisation limits a negative τ" not in discussion
    assert f"{bare.metrics['ripple'] * 1e3:.1f} mrad at 1 kHz" in discussion


def test_the_equal_torque_horizons_cannot_give_the_papers_oc1_oc2_difference() -> None:
    """paper/horizons.md: the rule's horizons are under 1 % apart and give OC2 the larger ISE (the page's ratio is
    recomputed from the two runs), where the paper prints OC2 32 % below OC1; the interpolation finds the horizon
    nearest OC1's on an exact power law."""
    from paper import horizons
    from paper.runs import run_all

    t1, t2 = horizons.rule_horizons_ms()
    assert 0.0 < t2 / t1 - 1.0 < 0.01
    runs = run_all([horizons.task(t1), horizons.task(t2)])
    ratio = runs[horizons.task(t2)].metrics["ise"] / runs[horizons.task(t1)].metrics["ise"]
    assert ratio > 1.0 > horizons.paper_ratio()
    page = (ROOT / "paper" / "horizons.md").read_text(encoding="utf-8")
    assert f"an OC2/OC1 ISE ratio of {ratio:.3f}" in page
    law = {t: t ** 10 for t in (4.0, 6.0, 7.0, 7.5, 8.0, 12.0)}
    assert horizons.horizon_for_ratio(law, 7.5, 0.5) == pytest.approx(7.5 * 0.5 ** 0.1, rel=1e-3)


def test_the_rate_table_has_the_implicit_law_and_it_is_current() -> None:
    """paper/results.md's rate table: the printed gains at input gain 1 and 1 kHz, tau = 0, whose explicit loop
    is unstable (ZOH radius 3.03), run with the implicit law: its row ends with those runs' cells, and the
    implicit loop settles (no overshoot, sub-mrad ripple)."""
    from paper import rates
    from paper.conditions import Condition, SETPOINT, TRAJECTORY
    from paper.designs import implicit
    from paper.runs import Task, execute

    c, d = Condition("literal", rate_hz=1000.0), implicit(rates.design("literal", 0.0))
    step, traj = execute(Task(c, d, SETPOINT)), execute(Task(c, d, TRAJECTORY))
    assert not step.diverged and step.metrics["overshoot_pct"] < 1 and step.metrics["ripple"] < 1e-3
    cells = " | ".join(rates._cells(step, traj))
    rows = [x for x in (ROOT / "paper" / "results.md").read_text(encoding="utf-8").splitlines() if x.startswith("| literal |")]
    line = next(x for x in rows if [c.strip() for c in x.split("|")][1:6:4] == ["literal", "0"] and "| 1000 | 3.03 |" in x)
    assert line.endswith(f"| {cells} |"), (line, cells)
