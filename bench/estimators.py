#!/usr/bin/env python3
"""Issue 11 evidence: which velocity estimator the encoder-only SEA should ship with.

    python bench/estimators.py [--markdown BENCHMARKS.md] [--skip-m4f] [--json OUT]

For the SEA chain design of sea.yaml (ell = 200, 5 mN m tanh Coulomb friction on the
motor) with the paper's encoders (quantisation 1.534e-3 rad on q_l, 7.67e-4 rad on
q_m), in closed loop with the generated C (NumPy plant, ``ftcgen simulate``'s bench),
at tau = 0 and tau = -0.15, one row per velocity source:

- true velocities: the full-state C (`sensors: null`) given quantised positions and
  the exact velocities (what no rig has, the yardstick);
- `difference` at several low-pass corners; `levant` at several L.

Columns: trajectory ISE over one steady-state period of 0.5 sin(5 t) (rad^2 s), offset
of the 0.5 rad set-point (rad, the mean error over its last 0.5 s), peak |u| of the
trajectory run (N m) and the chattering, the total variation of u per second over the
trajectory run's second half (N m / s). With ``--markdown FILE`` the section (and,
unless ``--skip-m4f``, the Cortex-M4F cost of ``_step_meas``) replaces its old copy in FILE.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ftcgen.firmware import meas_cost
from ftcgen.pipeline import load_model
from ftcgen.sim.simulate import simulate_model, trace_metrics
from mdsection import put_section

ROOT = Path(__file__).resolve().parent.parent

BEGIN, END = "<!-- estimators: begin -->", "<!-- estimators: end -->"
SEA = ROOT / "sea.yaml"
ENCODERS = ("simulation.quantize={q_l: 1.534e-3, q_m: 7.67e-4}",)  # sea.yaml's own friction (0.1 rad/s band)
TRUE_VELOCITIES = ("sensors=null",)
CUTOFFS_HZ = (0, 200, 100, 50, 20)
LIPSCHITZ = ((100, 1000), (1000, 10000), (3000, 30000), (10000, 100000), (100000, 1000000))  # (q_l, q_m)
TAUS = (0.0, -0.15)
TRAJECTORY, SETPOINT = "0.5*sin(5*t)", "0.5"


def rows() -> list[tuple[str, tuple[str, ...]]]:
    """(label, overrides) of every velocity source."""
    out: list[tuple[str, tuple[str, ...]]] = [("true velocities (full-state `_step`)", TRUE_VELOCITIES)]
    for fc in CUTOFFS_HZ:
        out.append((f"difference, cutoff_hz {fc}" + (" (none)" if fc == 0 else ""),
                    ("sensors.estimator=difference", "sensors.lipschitz=null", f"sensors.cutoff_hz={fc}")))
    for ll, lm in LIPSCHITZ:
        out.append((f"levant, L = {ll:g} / {lm:g}",
                    ("sensors.estimator=levant", "sensors.cutoff_hz=null", f"sensors.lipschitz={{q_l: {ll}, q_m: {lm}}}")))
    return out


def run_one(overrides: Sequence[str]) -> dict[str, float]:
    """The four columns of one row at one tau (two closed loops: trajectory and set-point)."""
    model = load_model(SEA, [*ENCODERS, *overrides, f"reference={TRAJECTORY}"])
    trace = simulate_model(model)
    m = trace_metrics(model, trace)
    half = len(trace.u) // 2
    rate = model.controller.rate_hz
    tv = float(np.sum(np.abs(np.diff(trace.u[half:]))) / ((len(trace.u) - half) / rate))
    sp_model = load_model(SEA, [*ENCODERS, *overrides, f"reference={SETPOINT}", "simulation.duration=2.0"])
    offset = float(trace_metrics(sp_model, simulate_model(sp_model))["offset"])
    return {"ise": float(m["ise"]), "offset": offset, "u_peak": float(np.max(np.abs(trace.u))), "tv_per_s": tv}


def measure() -> dict[str, Any]:
    results = []
    for label, overrides in rows():
        for tau in TAUS:
            r = run_one([*overrides, f"controller.tau={tau}"])
            results.append({"label": label, "overrides": list(overrides), "tau": tau, **r})
            print(f"{label:40s} tau={tau:+.2f}  ise={r['ise']:.3g} offset={r['offset']:.3g} "
                  f"u_peak={r['u_peak']:.3g} tv={r['tv_per_s']:.3g}", file=sys.stderr)
    return {"rows": results, "command": "python bench/estimators.py --markdown BENCHMARKS.md"}


def cost() -> list[meas_cost.MeasCost]:
    """Cortex-M4F cost of `_step_meas`, float and double: sea.yaml's difference, and levant at L = 1000 / 10000."""
    out = []
    with tempfile.TemporaryDirectory(prefix="ftcgen-estimators-") as tmp:
        for name, overrides in (("difference", ()),  # sea.yaml's own: 50 Hz low-pass
                                ("levant", ("sensors.estimator=levant", "sensors.cutoff_hz=null",
                                            "sensors.lipschitz={q_l: 1000, q_m: 10000}"))):
            for scalar in ("float", "double"):
                out.append(meas_cost.measure_meas(load_model(SEA, overrides), scalar, Path(tmp) / f"{name}_{scalar}"))
    return out


def markdown(r: dict[str, Any], costs: Sequence[meas_cost.MeasCost]) -> str:
    head = ["velocity source", *(f"{k} (tau = {t:g})" for t in TAUS for k in ("ISE", "offset", "peak abs u", "TV(u)/s"))]
    body = []
    for label, _ in rows():
        cells: list[str] = [label]
        for tau in TAUS:
            x = next(e for e in r["rows"] if e["label"] == label and e["tau"] == tau)
            cells += [f"{x['ise']:.3g}", f"{x['offset']:.2g}", f"{x['u_peak']:.3g}", f"{x['tv_per_s']:.3g}"]
        body.append(cells)
    lines = [BEGIN, "## Encoder-only velocity estimators (issue 11)", "",
             "sea.yaml's chain design (ell = 200) with the paper's encoders (1.534e-3 rad on q_l, "
             "7.67e-4 rad on q_m) and sea.yaml's 5 mN m tanh Coulomb friction on the motor (smoothed over 0.1 rad/s), "
             "in closed loop with the generated C on the NumPy plant (RK4, `substeps: auto`). ISE over one steady-state period of "
             "0.5 sin(5 t) (rad^2 s); offset of the 0.5 rad set-point (`ftcgen.sim.metrics.offset`: the steady-state error over the last 10 % of a 2 s run, rad); "
             "peak |u| (N m) and total variation of u per second over the trajectory run's second half "
             "(N m/s, the chattering). L is q_l / q_m in rad/s^2.", "",
             "| " + " | ".join(head) + " |", "| --- |" + " ---: |" * (len(head) - 1),
             *("| " + " | ".join(c) + " |" for c in body), "",
             f"Reproduce: `{r['command']}` (add `--skip-m4f` to leave out the Cortex-M4F table)."]
    if costs:
        lines += ["", "### Cortex-M4F cost of `sea_step_meas` (issue 11, item 5)", "",
                  "sea.yaml's `difference` (50 Hz low-pass on both encoders) and `levant` at L = 1000 / 10000; "
                  "the goal is on the float step.", *meas_cost.render("sea", costs)[1:]]
    lines += [END, ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", type=Path, metavar="FILE", help="write this benchmark's section into FILE")
    ap.add_argument("--json", type=Path, metavar="OUT", help="write the raw numbers here")
    ap.add_argument("--skip-m4f", action="store_true", help="leave out the Cortex-M4F cost (no QEMU needed)")
    args = ap.parse_args(argv)
    r = measure()
    costs = [] if args.skip_m4f else cost()
    if args.json:
        args.json.write_text(json.dumps(r, indent=2), encoding="utf-8")
    text = markdown(r, costs)
    if args.markdown:
        put_section(args.markdown, text, BEGIN, END)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
