"""Rate sensitivity: the chain design and the printed gains at 500 Hz, 1, 2 and 5 kHz (tau = 0 and -0.15).

The linear check (ZOH radius of the tau = 0 counterpart, largest stable input gain)
says what sampling does to the linear loop; the runs say what the homogeneous law
does. They differ for negative tau because d sig(z)^p / dz = p |z|^(p - 1) grows
without bound as z -> 0 (p < 1): near the set-point the law's incremental gain on
each error z_i exceeds any finite gain margin, and once it exceeds the loop's margin
at that rate the error cannot shrink further. :func:`thresholds` gives, per z_i, the
size below which that happens; a run without friction and quantisation separates
this from the sensors.
"""

from __future__ import annotations

from typing import Sequence

from ftcgen.design.input_gain import max_stable_input_gain, radius_at_gain
from ftcgen.pipeline import load_model

from paper.conditions import Condition
from paper.designs import ELL_CHAIN, K_CHAIN, K_PAPER, Design, ftc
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
    out = [Task(c, design(c.setting, tau), ref) for c in conditions() for tau in TAUS for ref in (setpoint, trajectory)]
    out += [Task(clean_condition(), design("literal", -0.15), ref) for ref in (setpoint, trajectory)]
    return out


def linear(c: Condition) -> tuple[float, float]:
    """(ZOH radius at input gain 1, largest stable input gain) of the tau = 0 counterpart at the rate."""
    m = load_model(c.path, [*c.overrides(), *design(c.setting, 0.0).overrides])
    return radius_at_gain(m, 1.0, rate_hz=c.rate_hz), max_stable_input_gain(m, rate_hz=c.rate_hz)


def thresholds(tau: float, margin: float, n: int = 4) -> list[float]:
    """|z_i| below which p_i |z_i|^(p_i - 1) > margin (the incremental gain exceeds the linear loop's margin)."""
    out = []
    for i in range(n):
        p = (1 + n * tau) / (1 + i * tau)
        out.append((p / margin) ** (1.0 / (1.0 - p)) if p < 1 else 0.0)
    return out


def table(runs: dict[Task, Run], setpoint: str, trajectory: str) -> list[str]:
    rows = []
    for c in [*conditions(), clean_condition()]:
        radius, gmax = linear(c)
        for tau in TAUS if c.sensors else (-0.15,):
            step, traj = runs[Task(c, design(c.setting, tau), setpoint)], runs[Task(c, design(c.setting, tau), trajectory)]
            m, q = step.metrics, traj.metrics
            rows.append([c.setting + ("" if c.sensors else " (clean)"), f"{c.rate_hz:g}", fmt(radius), fmt(gmax),
                         f"{tau:g}".replace("-", "−"), "diverged" if step.diverged else fmt(m.get("overshoot_pct")),
                         fmt(None if step.diverged else 1e3 * float(m["offset"])),
                         fmt(None if step.diverged else 1e3 * float(m["ripple"])),
                         "diverged" if traj.diverged else fmt(q.get("ise")),
                         fmt(max((float(r.metrics["u_peak"]) for r in (step, traj) if r.metrics), default=None)),
                         str(step.substeps)])
    header = ["setting", "rate (Hz)", "ZOH radius, τ = 0", "largest stable input gain", "τ", "overshoot (%)",
              "offset (mrad)", "ripple p-p (mrad)", "trajectory ISE (rad² s)", "peak \\|u\\| (N m)", "substeps"]
    return plain_table(header, rows)


def threshold_text(margin: float) -> str:
    z = thresholds(-0.15, margin)
    return ("At 5 kHz the printed gains' linear loop tolerates an input gain up to "
            f"{margin:.3g}; with τ = −0.15 the incremental gain p_i |z_i|^(p_i − 1) exceeds that margin for "
            + ", ".join(f"|z{i + 1}| < {fmt(v)}" for i, v in enumerate(z))
            + " (rad, rad/s, rad, rad/s with ℓ = 1): inside that box around the reference the sampled loop "
              "is locally unstable, so the error stalls at a limit cycle of about that size instead of "
              "converging, although the τ = 0 loop is stable.")


def rate_rows(runs: dict[Task, Run], setting: str, setpoint: str, tau: float) -> Sequence[tuple[str, Run]]:
    return [(f"{setting}, {c.rate_hz:g} Hz, τ = {tau:g}", runs[Task(c, design(setting, tau), setpoint)])
            for c in conditions() if c.setting == setting]
