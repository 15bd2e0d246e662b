#!/usr/bin/env python3
"""`make paper`: the paper's Sec. IV-D/E experiments (Tables II-III, Figs. 3-12) in simulation.

Two settings, each under the same disturbance set (Coulomb friction on the motor,
encoder quantisation, backward-difference velocities):
  literal  the paper's eq. (15) gains in physical coordinates (examples/sea_paper.yaml)
  chain    a chain-coordinates design that is stable at 1 kHz (sea.yaml, ell = 150)
Every number in paper/README.md is computed here; nothing is tuned to match the paper.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from ftcgen.sim.closedloop import Trace
from ftcgen.design.check import DesignReport, check_design
from ftcgen.pipeline import load_model
from ftcgen.sim.plots import plot_runs
from ftcgen.sim.simulate import simulate_model, trace_metrics

ROOT = Path(__file__).resolve().parent.parent


OUT = ROOT / "paper"
SETPOINT, TRAJECTORY = "0.5", "0.5*sin(5*t)"
# Disturbance set: 5 mN m Coulomb friction on the motor (tanh-smoothed), encoders of
# 1024 (link) and 2048 (motor) pulses per revolution read in quadrature (x4 counts),
# velocities by backward difference without filtering.
DISTURBANCES = (
    "simulation.disturbance={dq_m: -0.005*tanh(dq_m/0.001)/m_m}",
    "simulation.quantize={q_l: 1.534e-3, q_m: 7.67e-4}",
    "simulation.estimate_velocity={dq_l: {of: q_l, cutoff_hz: 0}, dq_m: {of: q_m, cutoff_hz: 0}}",
    "sensors=null",  # full-state C with the bench's estimates, as the paper's tables were made
    "simulation.substeps=10",
    "controller.u_limits=[-1.0, 1.0]",
)
SETTINGS = {
    "literal": (ROOT / "examples" / "sea_paper.yaml", ("controller.K=[0.5, 0.01, 0.1, 0.01]", "controller.ell=1")),
    "chain": (ROOT / "sea.yaml", ("controller.poles=null", "controller.K=[1, 4, 6, 4]", "controller.ell=150")),
}
DURATION = {SETPOINT: "2.0", TRAJECTORY: "4.0"}


@dataclass(frozen=True)
class Run:
    label: str
    metrics: dict[str, object]
    trace: Trace


class Progress:
    def __init__(self, total: int) -> None:
        self.total, self.done, self.start = total, 0, time.perf_counter()

    def tick(self, label: str) -> None:
        self.done += 1
        elapsed = time.perf_counter() - self.start
        print(f"[{self.done:3d}/{self.total}] {elapsed:6.1f} s  {label}", flush=True)


def run(setting: str, reference: str, extra: Sequence[str], label: str, progress: Progress) -> Run:
    path, base = SETTINGS[setting]
    overrides = [*base, *DISTURBANCES, f"reference={reference}", f"simulation.duration={DURATION[reference]}", *extra]
    model = load_model(path, overrides)
    trace = simulate_model(model)
    progress.tick(f"{setting} {label} ({'set-point' if reference == SETPOINT else 'trajectory'})")
    return Run(label, trace_metrics(model, trace), trace)


def sweeps(setting: str) -> dict[str, list[tuple[str, list[str]]]]:
    ell0 = 1.0 if setting == "literal" else 150.0
    K = "[{k1}, 0.01, 0.1, 0.01]" if setting == "literal" else "[{k1}, 4, 6, 4]"
    k1_base = 0.5 if setting == "literal" else 1.0
    return {
        "tau": [(f"tau={tau:g}", [f"controller.tau={tau}"]) for tau in (0.0, -0.05, -0.1, -0.15)],
        "ell": [(f"ell={ell0 * f:g}", ["controller.tau=-0.1", f"controller.ell={ell0 * f}"]) for f in (1.0, 1.05, 1.1, 1.15)],
        "k1": [(f"k1={k1:g}", ["controller.tau=-0.1", f"controller.K={K.format(k1=k1)}"])
               for k1 in (k1_base * 0.6, k1_base * 0.8, k1_base, k1_base * 1.2)],
    }


PD = [(f"PD kp={kp:g}", ["controller.law=pd", f"controller.kp={kp}", "controller.kd=0.01"]) for kp in (0.3, 0.5, 0.7, 0.9)]
PREDICTIVE = [(f"predictive T={T:g}", ["controller.law=predictive", f"controller.horizon={T}"]) for T in (1 / 150, 0.01, 0.02)]


HIGH_ELL = [(f"ell=400 tau={tau:g}", ["controller.ell=400", f"controller.tau={tau}"]) for tau in (0.0, -0.15)]


def fmt(value: object, digits: int = 3) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def table(rows: list[tuple[str, Run, Run]]) -> list[str]:
    lines = ["| run | overshoot (%) | offset (rad) | ripple p-p (rad) | settling (s) | ISE, one period (rad^2 s) "
             "| peak \\|u\\| (N m) |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for label, step, traj in rows:
        m, q = step.metrics, traj.metrics
        lines.append(f"| {label} | {fmt(m['overshoot_pct'])} | {fmt(m['offset'])} | {fmt(ripple(step.trace))} | "
                     f"{fmt(m['settling_time'])} | {fmt(q['ise'])} | "
                     f"{fmt(max(float(m['u_peak']), float(q['u_peak'])))} |")
    return lines


def ripple(trace: Trace) -> float:
    """Peak-to-peak output over the last 10% of a set-point run: a limit cycle the offset hides."""
    tail = trace.y[-max(1, len(trace.y) // 10):]
    return float(tail.max() - tail.min())


def main() -> int:
    OUT.mkdir(exist_ok=True)
    groups = {s: sweeps(s) for s in SETTINGS}
    total = 2 * (sum(len(v) for g in groups.values() for v in g.values()) + len(PD)
                 + 2 * (len(PREDICTIVE) + 2) + len(HIGH_ELL))
    progress = Progress(total)
    sections: list[str] = []
    figures = 0
    for setting, group in groups.items():
        design = check_design(load_model(*_model_args(setting)))
        sections += [f"## Setting `{setting}`", "", _setting_text(setting, design), ""]
        if setting == "literal":
            rows = [(label, run(setting, SETPOINT, extra, label, progress), run(setting, TRAJECTORY, extra, label, progress))
                    for label, extra in PD]
            sections += ["### PD, kp sweep (Table II, first block)", "", *table(rows), ""]
            figures += _figures(setting, "pd", rows, sections)
        for name, runs in group.items():
            rows = [(label, run(setting, SETPOINT, extra, label, progress), run(setting, TRAJECTORY, extra, label, progress))
                    for label, extra in runs]
            sections += [f"### FTC, {name} sweep (Table II)", "", *table(rows), ""]
            figures += _figures(setting, name, rows, sections)
        rows = [(label, run(setting, SETPOINT, extra, label, progress), run(setting, TRAJECTORY, extra, label, progress))
                for label, extra in PREDICTIVE]
        best = [(label, run(setting, SETPOINT, extra, label, progress), run(setting, TRAJECTORY, extra, label, progress))
                for label, extra in [("FTC tau=-0.1", ["controller.tau=-0.1"]), ("FTC tau=-0.15", ["controller.tau=-0.15"])]]
        sections += ["### Predictive vs FTC (Table III)", "", *table(rows + best), ""]
        figures += _figures(setting, "predictive", rows + best, sections)
        if setting == "chain":
            high = [(label, run(setting, SETPOINT, extra, label, progress), run(setting, TRAJECTORY, extra, label, progress))
                    for label, extra in HIGH_ELL]
            sections += ["### Quantisation at high bandwidth (ell = 400)", "", *table(high), ""]
            figures += _figures(setting, "ell400", high, sections)
    (OUT / "README.md").write_text(_document(sections))
    print(f"wrote {OUT / 'README.md'} and {figures} figures")
    return 0


def _model_args(setting: str) -> tuple[Path, list[str]]:
    path, base = SETTINGS[setting]
    return path, [*base, "controller.tau=0"]


def _setting_text(setting: str, d: DesignReport) -> str:
    return (f"`ftcgen check` of the tau = 0 counterpart at 1 kHz: ZOH spectral radius "
            f"{d.zoh_spectral_radius:.3g}, lowest stable rate {d.min_stable_rate_hz:.4g} Hz "
            f"({'passes' if d.ok else 'fails'}).")


def _figures(setting: str, name: str, rows: list[tuple[str, Run, Run]], sections: list[str]) -> int:
    for kind in ("setpoint", "trajectory"):
        out = OUT / f"{setting}_{name}_{kind}.png"
        traces = [(label, (step if kind == "setpoint" else traj).trace) for label, step, traj in rows]
        plot_runs(traces, out, title=f"{setting}: {name} sweep, {kind}")
        sections.append(f"![{setting} {name} {kind}]({out.name})")
    sections.append("")
    return 2


def _document(sections: list[str]) -> str:
    head = (ROOT / "paper" / "discussion.md").read_text() if (ROOT / "paper" / "discussion.md").exists() else ""
    return "\n".join(["# The paper's experiments in simulation", "",
                      "Regenerated by `make paper` (paper/reproduce.py); figures and tables below are computed, "
                      "the discussion in paper/discussion.md is written by hand against them.", "",
                      head, "", *sections])


if __name__ == "__main__":
    sys.exit(main())
