#!/usr/bin/env python3
"""`make paper`: the paper's Sec. IV-D/E experiments (Tables II-III, Figs. 3-12) in simulation.

Blocks: the printed gains on the nominal plant; the same at the stable input gain
g_s (designs.stable_gain) and with a one-tick delay; a chain-coordinates design;
rate sensitivity; Monte Carlo robustness. Every number in paper/README.md is
computed here, nothing is tuned to match the paper; paper/discussion.md is written
by hand against the numbers. ``--samples`` sets the Monte Carlo size (the published
tables: 10^4).
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Sequence

from ftcgen.designs.input_gain import radius_at_gain
from ftcgen.pipeline import load_model

from paper import figures, rates, robustness
from paper.conditions import OUT, SETPOINT, TRAJECTORY, Condition
from paper.designs import (Design, all_literal, ftc1, ftc2, largest_stable_gains, near_limit_gain, pd,
                           stable_gain, table_ii, table_iii)
from paper.paper_values import UNITS_NOTE
from paper.runs import Run, Task, run_all
from paper.tables import Row, score_text
from paper import tables


def rows_of(runs: dict[Task, Run], c: Condition, designs: Sequence[Design]) -> list[Row]:
    return [Row(d, runs[Task(c, d, SETPOINT)], runs[Task(c, d, TRAJECTORY)]) for d in designs]


def both(c: Condition, designs: Sequence[Design]) -> list[Task]:
    return [Task(c, d, ref) for d in designs for ref in (SETPOINT, TRAJECTORY)]


def linear_note(c: Condition, design: Design) -> str:
    m = load_model(c.path, [*c.overrides(), *design.overrides, "controller.tau=0"])
    return (f"Linear check (the τ = 0 law with this block's K and ℓ, on the true plant): ZOH spectral radius "
            f"{radius_at_gain(m, c.input_gain, rate_hz=c.rate_hz):.4g} at input gain {c.input_gain:g} and {c.rate_hz:g} Hz.")


def figure_lines(block: str, rows: Sequence[Row], c: Condition) -> list[str]:
    out = []
    for setpoint in (True, False):
        runs = [(r.design.label, r.step if setpoint else r.traj) for r in rows]
        path = figures.plot_block(block, runs, c, OUT)
        out.append(f"![Fig. {figures.figure_number(block, setpoint)}, {c.key}]({path.name})")
    return out + [""]


def paper_section(title: str, c: Condition, runs: dict[Task, Run], blocks: dict[str, list[Design]],
                  table3: Sequence[Design] | None) -> list[str]:
    out = [f"## {title}", "", c.caption(), "", linear_note(c, blocks["tau"][0]), ""]
    rows = {name: rows_of(runs, c, ds) for name, ds in blocks.items()}
    lines, score = tables.table_ii(rows)
    out += ["### Table II", "", *lines, "", score_text(score), ""]
    for name, rs in rows.items():
        out += figure_lines(name, rs, c)
    if table3 is not None:
        r3 = rows_of(runs, c, table3)
        lines3, (a, t) = tables.table_iii(r3)
        horizons = ", ".join(f"{d.label}: T = {(d.horizon or 0.0) * 1e3:.4g} ms" for d in table3[:2])
        out += ["### Table III", "", f"Predictive horizons by equal initial torque: {horizons}.", "", *lines3, "",
                f"Trend agreement (FTC against its OC): {a}/{t}.", "", *figure_lines("III", r3, c)]
    return out


def delay_section(runs: dict[Task, Run], c0: Condition, c1: Condition, key: Sequence[Design]) -> list[str]:
    body = []
    for d in key:
        r0, r1 = Row(d, runs[Task(c0, d, SETPOINT)], runs[Task(c0, d, TRAJECTORY)]), \
            Row(d, runs[Task(c1, d, SETPOINT)], runs[Task(c1, d, TRAJECTORY)])
        p, o0, o1 = r0.paper(), r0.ours(), r1.ours()
        rip = r1.step.metrics.get("ripple")
        body.append([f"{d.block} {d.label}", tables.paper_fmt(p.overshoot), tables.fmt(o0["overshoot"]),
                     tables.fmt(o1["overshoot"]), tables.paper_fmt(p.offset), tables.fmt(o0["offset"]),
                     tables.fmt(o1["offset"]), tables.paper_fmt(p.ise), tables.fmt(o0["ise"]), tables.fmt(o1["ise"]),
                     tables.fmt(None if rip is None else 1e3 * float(rip))])
    header = ["row", "OS paper (%)", "OS d = 0", "OS d = 1", "offset paper (mrad*)", "d = 0", "d = 1",
              "ISE paper (mrad² s*)", "d = 0", "d = 1", "ripple p-p d = 1 (mrad)"]
    return ["## Key rows with a one-tick delay", "", c1.caption(), "", *tables.plain_table(header, body), ""]


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=10000, help="Monte Carlo samples per controller (published: 10000)")
    ap.add_argument("--assemble", action="store_true",
                    help="only rebuild README.md from discussion.md and the last run's results.md")
    args = ap.parse_args(argv)
    if args.assemble:
        (OUT / "README.md").write_text(assemble())
        return 0
    start = time.perf_counter()
    literal_ii, chain_ii, iii = table_ii("literal"), table_ii("chain"), table_iii()
    g_s, g_min = stable_gain(largest_stable_gains(all_literal()))
    g_hi = near_limit_gain(g_min)
    nominal, at_gain = Condition("literal"), Condition("literal", input_gain=g_s)
    near = Condition("literal", input_gain=g_hi)
    delayed, chain = Condition("literal", input_gain=g_s, delay_ticks=1), Condition("chain")
    key = [pd(0.5), literal_ii["tau"][0], literal_ii["tau"][2], ftc2(), ftc1(), *iii[:2]]
    literal_designs = [d for ds in literal_ii.values() for d in ds] + iii
    tasks = [*both(nominal, literal_designs), *both(at_gain, literal_designs), *both(delayed, key),
             *both(near, literal_designs),
             *both(chain, [d for ds in chain_ii.values() for d in ds]), *rates.tasks(SETPOINT, TRAJECTORY)]
    runs = run_all(tasks)
    assert iii[1].horizon is not None
    mc = robustness.run(g_s, iii[1].horizon, args.samples, OUT / "robustness.json")
    sections = [f"Input gain of the stable-gain blocks: g_s = {g_s:g}, half (a 6 dB gain margin) of the smallest "
                f"largest-stable input gain over every row of Tables II-III at 1 kHz ({g_min:.4g}, "
                "`ftcgen.designs.input_gain`, PD and predictive rows through their feedback rows).", "", UNITS_NOTE, ""]
    sections += paper_section("The printed gains on the nominal plant", nominal, runs, literal_ii, iii)
    sections += paper_section(f"The printed gains at input gain {g_s:g}", at_gain, runs, literal_ii, iii)
    sections += delay_section(runs, at_gain, delayed, key)
    sections += paper_section(f"The printed gains at input gain {g_hi:g} (90 % of the limit: the least damped "
                              "stable loop)", near, runs, literal_ii, iii)
    sections += paper_section("A chain-coordinates design (stable at 1 kHz at input gain 1)", chain, runs, chain_ii, None)
    sections += ["## Rate sensitivity", "", Condition("literal").caption().replace("1000 Hz", "500 … 5000 Hz")
                 + " Chain rows: chain coordinates, K from (s+1)⁴, ℓ = 150. Clean row: no friction, exact state.", "",
                 *rates.table(runs, SETPOINT, TRAJECTORY), "", rates.cycle_text(runs, SETPOINT), ""]
    for setting in ("literal", "chain"):
        out = figures.plot_rates([*rates.rate_rows(runs, setting, SETPOINT, -0.15)],
                                 OUT / f"rates_{setting}.png",
                                 f"Rate sensitivity, {setting}, τ = −0.15, set-point error (mrad)")
        sections.append(f"![rates {setting}]({out.name})")
    clean = rates.clean_condition()
    out = figures.plot_rates([("5 kHz, friction + sensors", runs[Task(Condition("literal", rate_hz=5000.0),
                                                                     rates.design("literal", -0.15), SETPOINT)]),
                              ("5 kHz, clean plant", runs[Task(clean, rates.design("literal", -0.15), SETPOINT)])],
                             OUT / "rates_5khz_limit_cycle.png", "Printed gains, τ = −0.15 at 5 kHz: the limit cycle")
    sections += [f"![5 kHz limit cycle]({out.name})", ""]
    sections += ["## Robustness (Monte Carlo)", "", robustness.caption(g_s, args.samples), "",
                 *robustness.table(mc), ""]
    wall = time.perf_counter() - start
    run_line = (f"Computed by `make paper` (`python -m paper.reproduce --samples {args.samples}`; this run took "
                f"{wall / 60:.1f} min of wall time on the shared 2-core machine).")
    (OUT / "results.md").write_text("\n".join(["# Computed results", "", run_line, "", *sections]) + "\n")
    (OUT / "README.md").write_text(assemble())
    print(f"wrote {OUT / 'README.md'} in {wall:.0f} s")
    return 0


def assemble() -> str:
    """README.md: the hand-written discussion, then the computed results (results.md) unchanged."""
    return "\n".join(["# The paper's experiments in simulation", "",
                      "Regenerated by `make paper`. The tables and figures (from paper/results.md) are computed; the "
                      "discussion (paper/discussion.md) is written by hand against them. Columns marked * are in "
                      "inferred units (see the note at the top of the results).", "",
                      (OUT / "discussion.md").read_text(), "", (OUT / "results.md").read_text()])


if __name__ == "__main__":
    sys.exit(main())
