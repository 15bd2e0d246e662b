"""The "stronger robustness" claim as Monte Carlo tables, through `ftcgen montecarlo` (ftcgen.sim.montecarlo_report).

Five controllers at the stable input gain g_s, on the set-point step: PD kp = 0.5
(the paper's chosen PD), tau = 0 (its linear state feedback), the FTC at tau = -0.1
and -0.15 (K = [0.5, 0.01, 0.1, 0.01], ell = 1), and the predictive OC2. Per sample:
every plant parameter +-20 % (uniform), the Coulomb level F_c uniform in 0 .. 10 mN m
(Stribeck peak 1.5 F_c), encoder quantisation and differenced velocities; all
controllers see the same samples (same seed: common random numbers).

The Monte Carlo runs the generated C, so PD and the predictive law enter in the FTC's
form, exactly: on a set-point u* = 0 and x* = [r, 0, r, 0], so PD at input gain g is
the physical tau = 0 law with K = [g kp, g kd, 0, 0], limits +-g and input gain 1
(the same plant torque), and the predictive law on the linear SEA is u* - F (x - x*)
with F read off the law (designs.predictive_row). tests/test_paper.py checks both
against the NumPy baselines.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from numpy.typing import NDArray

from ftcgen.pipeline import read_file
from ftcgen.sim.montecarlo_report import montecarlo, summary

from paper.conditions import DURATION, FILES, ROOT, QUANTIZE, SETPOINT, U_LIMIT, VELOCITY, sensor_overrides
from paper.designs import K_PAPER, ftc, predictive_row
from paper.tables import fmt, plain_table

F_C_MAX = 0.01  # N m: the file's level is the top of the range, so the stiffness guard resolves the worst case
VARY = ("simulation.parameters.*=rel(0.2)", f"simulation.parameters.F_c=uniform(0, {F_C_MAX})")
FAIL_IF = ("e_tail_max>0.01",)  # outside the 2 % band (10 mrad of the 0.5 rad step) over the last 10 % of the run
SEED = 2018


@dataclass(frozen=True)
class McDesign:
    label: str
    overrides: tuple[str, ...]  # gains, limits and input gain


def _k(K: "Sequence[float] | NDArray[Any]") -> str:
    return f"controller.K=[{', '.join(repr(float(k)) for k in K)}]"


def designs(gain: float, oc2_horizon: float) -> list[McDesign]:
    lim = f"controller.u_limits=[{-U_LIMIT}, {U_LIMIT}]"
    at_gain = (lim, f"simulation.input_gain={gain!r}")
    out = [McDesign("PD kp = 0.5 (kd = 0.01)", ("controller.tau=0.0", "controller.ell=1.0",
                                                _k([gain * 0.5, gain * 0.01, 0.0, 0.0]),
                                                f"controller.u_limits=[{-gain * U_LIMIT!r}, {gain * U_LIMIT!r}]",
                                                "simulation.input_gain=1.0"))]
    for tau, name in ((0.0, "τ = 0 (linear)"), (-0.1, "FTC τ = −0.1"), (-0.15, "FTC τ = −0.15 (FTC2)")):
        out.append(McDesign(name, (*ftc("", "", K_PAPER, 1.0, tau).overrides, *at_gain)))
    out.append(McDesign(f"OC2 (predictive, T = {oc2_horizon * 1e3:.3g} ms)",
                        ("controller.tau=0.0", "controller.ell=1.0", _k(predictive_row(oc2_horizon)), *at_gain)))
    return out


def base_sets() -> list[str]:
    return ["controller.rate_hz=1000", "simulation.delay_ticks=0", f"reference={SETPOINT}",
            f"simulation.duration={DURATION[SETPOINT]}", *sensor_overrides(F_C_MAX)]


def run(gain: float, oc2_horizon: float, samples: int, out_json: Path) -> list[dict[str, Any]]:
    """One Monte Carlo per design; the summaries (with the reproduce lines of the worst runs) go to ``out_json``."""
    results = []
    # The reproduce lines name the file as the repository does (run them from its root), not the
    # absolute path of the checkout that made them.
    file = dataclasses.replace(read_file(FILES["literal"]), source=FILES["literal"].relative_to(ROOT).as_posix())
    for d in designs(gain, oc2_horizon):
        sets = [*base_sets(), *d.overrides]
        r = montecarlo(file, VARY, samples, seed=SEED, sets=sets, fail_if=FAIL_IF, workers=2, progress=False)
        s = summary(r)
        s["label"] = d.label
        print(f"montecarlo {d.label}: {s['finished']} runs in {s['seconds']:.1f} s", flush=True)
        results.append(s)
    out_json.write_text(json.dumps(results, indent=1, allow_nan=False, default=str))
    return results


def table(results: Sequence[dict[str, Any]]) -> list[str]:
    rows = []
    for s in results:
        d = s["designs"][0]
        m = d["metrics"]
        ise, tail = m.get("ise", {}), m.get("e_tail_max", {})
        over = m.get("overshoot_pct", {})
        lo, hi = d["wilson95"]
        rows.append([s["label"], f"{d['runs']}", f"{d['diverged']}",
                     f"{100 * d['failure_fraction']:.2f} ({100 * lo:.2f} … {100 * hi:.2f})",
                     fmt(ise.get("p50")), fmt(ise.get("p95")), fmt(ise.get("p99")),
                     f"{fmt(ise.get('worst', {}).get('value'))} (#{ise.get('worst', {}).get('sample', '–')})",
                     fmt(1e3 * tail["p95"] if "p95" in tail else None),
                     f"{fmt(1e3 * tail['worst']['value'])} (#{tail['worst']['sample']})" if tail else "–",
                     fmt(over.get("p50")), fmt(over.get("p95"))])
    header = ["controller", "samples", "diverged", "failed % (95 % Wilson)", "ISE p50 (rad² s)", "ISE p95",
              "ISE p99", "ISE worst (sample)", "tail error p95 (mrad)", "tail error worst (sample)",
              "overshoot p50 (%)", "overshoot p95 (%)"]
    return plain_table(header, rows)


def caption(gain: float, samples: int) -> str:
    return (f"Conditions: literal file (examples/sea_paper.yaml), 1 kHz, input gain {gain:g} (PD in its exact FTC "
            f"form: gains × {gain:g}, limits ±{gain:g} N m, input gain 1), delay 0, command limits ±{U_LIMIT:g} N m; "
            f"set-point 0.5 rad over {DURATION[SETPOINT]:g} s; per sample: m_m, m_l, k, b_m, b_l uniform within "
            f"±20 %, Coulomb level F_c uniform in 0 … {F_C_MAX * 1e3:g} mN m (Stribeck peak 1.5 F_c), {samples} "
            f"samples, seed {SEED}, the same samples for every controller; `{QUANTIZE}`, `{VELOCITY}`. A run fails "
            f"if it diverges or leaves the 2 % band (10 mrad) in the last 10 % of the run ({FAIL_IF[0]}). "
            "The ISE of a set-point run runs from its first entry into the 2 % band to the end (ftcgen's set-point ISE, "
            "sim/metrics.py); the tail error is the "
            "largest |e| over the last 10 %. Worst runs are reproducible from paper/robustness.json "
            "(`reproduce` lines).")
