"""Rate sensitivity: the chain design and the printed gains at 500 Hz, 1, 2 and 5 kHz (tau = 0 and -0.15),
with the law discretised explicitly (sample and hold) and implicitly (docs/implicit.md).

The linear check (ZOH radius of the tau = 0 counterpart, largest stable input gain)
says what sampling does to the linear loop; the runs say what the homogeneous law
does. They differ for negative tau because sig(z)^p with p < 1 is a gain that depends
on the error's size: :func:`cycle_text` computes the describing-function gains at the
amplitudes of the printed gains' 5 kHz cycle and the poles of the loop with those
gains; a run without friction and quantisation separates this from the sensors.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ftcgen.designs.input_gain import max_stable_input_gain, radius_at_gain, true_loop
from ftcgen.pipeline import load_model
from ftcgen.sim.reference import ReferenceLaw

from paper.conditions import Condition
from paper.designs import ELL_CHAIN, K_CHAIN, K_PAPER, Design, ftc, implicit
from paper.runs import Run, Task
from paper.tables import fmt, plain_table

RATES = (500.0, 1000.0, 2000.0, 5000.0)
TAUS = (0.0, -0.15)


def design(setting: str, tau: float) -> Design:
    K, ell = (K_PAPER, 1.0) if setting == "literal" else (K_CHAIN, ELL_CHAIN)
    return ftc("rate", f"τ = {tau:g}".replace("-", "−"), K, ell, tau)


def conditions() -> list[Condition]:
    return [Condition(s, rate_hz=r) for s in ("literal", "chain") for r in RATES]


def clean_condition() -> Condition:
    return Condition("literal", rate_hz=5000.0, sensors=False,
                     note="Diagnostic: the 5 kHz limit cycle without friction and sensors.")


def tasks(setpoint: str, trajectory: str) -> list[Task]:
    out = [Task(c, d, ref) for c in conditions() for tau in TAUS for d in (design(c.setting, tau), implicit(design(c.setting, tau)))
           for ref in (setpoint, trajectory)]
    out += [Task(clean_condition(), design("literal", -0.15), ref) for ref in (setpoint, trajectory)]
    return out


def linear(c: Condition) -> tuple[float, float]:
    """(ZOH radius at input gain 1, largest stable input gain) of the tau = 0 counterpart at the rate."""
    m = load_model(c.path, [*c.overrides(), *design(c.setting, 0.0).overrides])
    return radius_at_gain(m, 1.0, rate_hz=c.rate_hz), max_stable_input_gain(m, rate_hz=c.rate_hz)


def describing_gains(run: Run, tau: float, window_s: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """(A_i, N_i): the amplitude of each error z_i = x_i - x*_i (physical, ell = 1, set-point) over the last
    ``window_s`` and the describing-function gain of sig(z)^p_i at that amplitude (1 for p = 1).

    N(A) = 2 Gamma(p/2 + 1) / (sqrt(pi) Gamma(p/2 + 3/2)) A^(p - 1): the first harmonic of sig(A sin)^p over A.
    """
    n = run.x.shape[1]
    model = load_model(run.task.condition.path, run.task.overrides())
    law = ReferenceLaw(model)
    xstar = law.generators(law.reference_jet(0))[:n]
    keep = run.t >= run.t[-1] - window_s
    amp = np.abs(run.x[keep] - xstar).max(axis=0)
    p = np.array([(1 + n * tau) / (1 + i * tau) for i in range(n)])
    c = np.array([2 * math.gamma(q / 2 + 1) / (math.sqrt(math.pi) * math.gamma(q / 2 + 1.5)) for q in p])
    return amp, c * amp ** (p - 1)


def equivalent_poles(run: Run, gains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Continuous poles of the tau = 0 loop, and of the loop with each gain k_i scaled by ``gains``."""
    model = load_model(run.task.condition.path, [*run.task.overrides(), "controller.tau=0"])
    A, B, F = true_loop(model)
    return (np.linalg.eigvals(A - np.outer(B, F)), np.linalg.eigvals(A - np.outer(B, F * gains)))


def cycle_hz(run: Run, window_s: float = 0.5) -> float:
    """The output's oscillation frequency over the last ``window_s`` (mean crossings)."""
    keep = run.t >= run.t[-1] - window_s
    y = run.y[keep]
    return float(np.count_nonzero(np.diff(np.sign(y - y.mean())))) / 2 / window_s


def _poles(ev: np.ndarray) -> str:
    ordered = sorted(ev, key=lambda v: (v.real, abs(v.imag)))
    return ", ".join(f"{v.real:.4g}" + (f" ± {abs(v.imag):.4g}j" if abs(v.imag) > 1e-9 else "")
                     for v in ordered if v.imag >= -1e-9)


def cycle_text(runs: dict[Task, Run], setpoint: str) -> str:
    """Why the printed gains at 5 kHz limit-cycle with tau = -0.15 though the tau = 0 loop is stable."""
    run = runs[Task(clean_condition(), design("literal", -0.15), setpoint)]
    amp, gains = describing_gains(run, -0.15)
    linear_poles, cycle_poles = equivalent_poles(run, gains)
    radius = linear(Condition("literal", rate_hz=5000.0))[0]
    return ("Why the printed gains limit-cycle at 5 kHz with τ = −0.15 although their τ = 0 loop is stable "
            f"(continuous poles {_poles(linear_poles)} rad/s; ZOH radius {radius:.3g} at 5 kHz): over the last 0.5 s of "
            "the clean run (no friction, exact state) the errors z_i = x_i − x*_i have amplitudes "
            + ", ".join(fmt(a) for a in amp) + " (rad, rad/s, rad, rad/s). At those amplitudes sig(z)^p_i "
            "acts like a gain of " + ", ".join(fmt(g) for g in gains) + " times k_i (describing function; "
            "p_i < 1 amplifies errors below 1 and attenuates errors above 1), so the position terms stiffen "
            "and the velocity terms lose damping. The loop with those gains has poles "
            f"{_poles(cycle_poles)} rad/s: a pair on the imaginary axis at "
            f"{abs(max(cycle_poles, key=lambda v: v.real).imag) / (2 * math.pi):.3g} Hz, where the run oscillates "
            f"at {cycle_hz(run):.3g} Hz. The cycle belongs to the continuous-time homogeneous loop (its size is "
            "the same from 500 Hz to 5 kHz and without sensors), not to sampling or quantisation: the linear "
            "check speaks for τ = 0 only, and a Hurwitz (here: stable τ = 0) design is finite-time stable only "
            "for τ close enough to 0 (docs/mathematics.md, stability).")


def _cells(step: Run, traj: Run) -> list[str]:
    """Overshoot (%), offset and ripple (mrad) of the set-point run, ISE (rad² s) of the trajectory run."""
    m, q = step.metrics, traj.metrics
    return ["diverged" if step.diverged else fmt(m.get("overshoot_pct")),
            fmt(None if step.diverged else 1e3 * float(m["offset"])),
            fmt(None if step.diverged else 1e3 * float(m["ripple"])),
            "diverged" if traj.diverged else fmt(q.get("ise"))]


def table(runs: dict[Task, Run], setpoint: str, trajectory: str) -> list[str]:
    rows = []
    for c in [*conditions(), clean_condition()]:
        radius, gmax = linear(c)
        for tau in TAUS if c.sensors else (-0.15,):
            d = design(c.setting, tau)
            step, traj = runs[Task(c, d, setpoint)], runs[Task(c, d, trajectory)]
            implicit_cells = (_cells(runs[Task(c, implicit(d), setpoint)], runs[Task(c, implicit(d), trajectory)])
                              if c.sensors else ["", "", "", ""])
            rows.append([c.setting + ("" if c.sensors else " (clean)"), f"{c.rate_hz:g}", fmt(radius), fmt(gmax),
                         f"{tau:g}".replace("-", "−"), *_cells(step, traj),
                         fmt(max((float(r.metrics["u_peak"]) for r in (step, traj) if r.metrics), default=None)),
                         str(step.substeps), *implicit_cells])
    header = ["setting", "rate (Hz)", "ZOH radius, τ = 0", "largest stable input gain", "τ", "overshoot (%)",
              "offset (mrad)", "ripple p-p (mrad)", "trajectory ISE (rad² s)", "peak \\|u\\| (N m)", "substeps",
              "implicit: overshoot (%)", "offset (mrad)", "ripple p-p (mrad)", "trajectory ISE (rad² s)"]
    return plain_table(header, rows)


def rate_rows(runs: dict[Task, Run], setting: str, setpoint: str, tau: float) -> Sequence[tuple[str, Run]]:
    return [(f"{setting}, {c.rate_hz:g} Hz, τ = {tau:g}", runs[Task(c, design(setting, tau), setpoint)])
            for c in conditions() if c.setting == setting]
