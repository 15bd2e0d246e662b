#!/usr/bin/env python3
"""Worst-case instructions per step on Cortex-M4F of every spow x trig variant ("Deployable C" items 8-9).

For the model (default ``sea.yaml``) in float and double, with ``spow`` libm|fast|fast16 and
``trig`` exact|recurrence, the generated controller is traced on QEMU exactly as
``ftcgen report`` traces it (``ftcgen.firmware.worstcase``): every step of one full
reference period of a closed loop recorded on the host bench, then adversarial inputs
from a fresh ``_init``. Reported: median, period maximum, adversarial maximum, worst
case, worst / median, the per-function split of the median and of the worst tick, and
the issue-22 goals (float, ``spow: fast``: worst <= 380 instructions, with ``trig:
recurrence`` too <= 310; ``spow: fast16``: <= 350 and <= 280; worst within 5 % of the
median). Instruction counts repeat exactly; nothing here is timed.

    python bench/worst_case.py [--model sea.yaml] [--scalar float|double ...] [--json OUT]
                               [--markdown OUT.md] [--clock-mhz 168]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any, Sequence

from ftcgen.firmware import footprint, toolchain, worstcase
from ftcgen.firmware.clock import DEFAULT_CLOCK_MHZ
from ftcgen.firmware.host import generate_system, record_loop
from ftcgen.pipeline import load_model

ROOT = Path(__file__).resolve().parent.parent
VARIANTS = {  # key -> (label, overrides)
    "libm": ("`spow: libm`, `trig: exact` (the defaults)", ()),
    "fast": ("`spow: fast`, `trig: exact`", ("controller.spow=fast",)),
    "recurrence": ("`spow: libm`, `trig: recurrence`", ("controller.trig=recurrence",)),
    "lean": ("`spow: fast`, `trig: recurrence`", ("controller.spow=fast", "controller.trig=recurrence")),
    "fast16": ("`spow: fast16`, `trig: exact`", ("controller.spow=fast16",)),
    "lean16": ("`spow: fast16`, `trig: recurrence`", ("controller.spow=fast16", "controller.trig=recurrence")),
}
GOALS = {"fast": 380, "lean": 310, "fast16": 350, "lean16": 280}  # float worst case, instructions (issue 22)
SPREAD = 1.05  # worst within 5 % of the median
# Before issue "Deployable C", item 9: median / worst of the float step; and before issue 22 (the
# <= 4 ulp float power in floating point, exponents split on the 2^-12 grid: about 64 a term).
BEFORE = {"fast": (756, 769), "lean": (542, 791), "fast16": (756, 769), "lean16": (542, 791)}
PREVIOUS = {"fast": (590, 592), "lean": (521, 525), "fast16": (590, 592), "lean16": (521, 525)}
# Flash (.text of the controller object, bytes; no .data or .bss) before issue 22, commit 520e061, built by
# toolchain.compile_object as below; fast16 did not exist, so its row shows fast's.
FLASH_BEFORE = {"float": {"libm": 4700, "fast": 5904, "recurrence": 5224, "lean": 6428, "fast16": 5904, "lean16": 6428},
                "double": {"libm": 7332, "fast": 8396, "recurrence": 9124, "lean": 10188, "fast16": 8396,
                           "lean16": 10188}}


def measure(model_path: Path, scalar: str, key: str, work: Path) -> dict[str, Any]:
    _, overrides = VARIANTS[key]
    g = generate_system(load_model(model_path, overrides), scalar, work / "src")  # a bench: reads its file here
    model, system, unit, c_file = g.model, g.system, g.unit, g.c_file
    period = worstcase.reference_period(model, system)
    rec = record_loop(g, work / "host", ticks=period.ticks)
    wc = worstcase.measure_worst(c_file, unit.name, model.n, period, rec.x, work / "trace")
    obj = toolchain.compile_object(c_file, work / "obj")
    own = footprint.defined_symbols(obj)
    text, data, bss = footprint.section_sizes(obj)

    def split(profile: dict[str, int]) -> dict[str, int]:
        out = {"controller": 0, "libm": 0, "libgcc": 0}
        for f, v in profile.items():
            out[footprint.symbol_origin(f, own)] += v
        return out

    return {"median": wc.median, "period_max": wc.period_max, "period_argmax": wc.period_argmax,
            "adversarial": wc.adversarial, "adversarial_max": list(wc.adversarial_max), "worst": wc.worst,
            "period_ticks": period.ticks, "period": period.text, "rate_hz": model.controller.rate_hz,
            "median_profile": dict(wc.period_profile.most_common()),
            "worst_profile": dict(wc.worst_profile.most_common()),
            "median_split": split(wc.period_profile), "worst_split": split(wc.worst_profile),
            "flash": text + data, "ram": data + bss}


def goals(res: dict[str, Any]) -> list[dict[str, Any]]:
    out = []
    for key, limit in GOALS.items():
        r = res.get("float", {}).get(key)
        if r is None:
            continue
        before = BEFORE[key]
        out.append({"variant": key, "limit": limit, "worst": r["worst"], "median": r["median"],
                    "met": r["worst"] <= limit, "spread": r["worst"] / r["median"],
                    "spread_met": r["worst"] <= SPREAD * r["median"], "before": before,
                    "previous": PREVIOUS[key]})
    return out


def markdown(res: dict[str, Any], cmd: str, clock: float, versions: dict[str, str]) -> str:
    """The BENCHMARKS.md section."""
    scalars = [s for s in ("float", "double") if s in res]
    any_r = next(iter(res[scalars[0]].values()))
    rate = any_r["rate_hz"]
    L = ["", "## Worst case per step on Cortex-M4F (issue \"Deployable C\", items 8-9)", "",
         f"Reproduce: `{cmd}`. Every generated variant, traced as `ftcgen report` traces it "
         f"(`ftcgen.firmware.worstcase`): every step of {any_r['period']} ({any_r['period_ticks']} ticks "
         f"at {rate} Hz) of a closed loop recorded on the host bench, then adversarial inputs from a fresh "
         f"`_init` ({', '.join(worstcase.ADVERSARIAL)}, {worstcase.TICKS_EACH} ticks each). QEMU "
         "`-d in_asm,exec,nochain` counts every executed instruction; "
         f"{versions.get('arm-none-eabi-gcc', '')}; {versions.get('qemu', '')}. Time at {clock:g} MHz is a "
         "lower bound (one instruction per cycle; see `ftcgen report`).", ""]
    L += ["### Goals (issue 22, float)", ""]
    rows = []
    for g in goals(res):
        label = VARIANTS[g["variant"]][0]
        status = "**met**" if g["met"] else f"**missed** by {g['worst'] - g['limit']} ({g['worst'] / g['limit'] - 1:.0%})"
        rows.append([f"{label}: worst <= {g['limit']}", status,
                     f"{g['worst']} worst, {g['median']} median (before issue 22: {g['previous'][1]} worst, "
                     f"{g['previous'][0]} median; before item 9: {g['before'][1]} worst, {g['before'][0]} median)"])
        rows.append([f"{label}: worst within {SPREAD - 1:.0%} of the median",
                     "**met**" if g["spread_met"] else "**missed**", f"worst / median = {g['spread']:.3f}"])
    L += _table(["goal", "status", "measured"], rows, "lll")
    for scalar in scalars:
        L += ["", f"### {scalar}", ""]
        body = []
        for key, (label, _) in VARIANTS.items():
            r = res[scalar].get(key)
            if r is None:
                continue
            kind, adv = r["adversarial_max"]
            us = worstcase.micros(r["worst"], clock)
            body.append([label, r["median"], f"{r['period_max']} (tick {r['period_argmax']})", f"{adv} ({kind})",
                         f"**{r['worst']}**", f"{r['worst'] / r['median']:.3f}",
                         f"{us:.2f} us ({worstcase.percent_of_tick(r['worst'], clock, rate):.2f} %)",
                         f"{r['flash']} ({FLASH_BEFORE[scalar][key]})"])
        L += _table(["variant", "median", "period max", "adversarial max", "worst", "worst / median",
                     f"worst at {clock:g} MHz", "flash, B (before issue 22)"], body, "lrrrrrrr")
        L += ["", "Where the instructions go, median tick / worst tick (controller / libm / libgcc):", ""]
        body = []
        for key, (label, _) in VARIANTS.items():
            r = res[scalar].get(key)
            if r is None:
                continue
            top = ", ".join(f"`{f}` {v}" for f, v in list(r["median_profile"].items())[:6])
            m, w = r["median_split"], r["worst_split"]
            body.append([label, f"{m['controller']} / {m['libm']} / {m['libgcc']}",
                         f"{w['controller']} / {w['libm']} / {w['libgcc']}", top])
        L += _table(["variant", "median tick", "worst tick", "median tick per function"], body, "lrrl")
    L += ["", *notes(res), ""]
    return "\n".join(L)


def notes(res: dict[str, Any]) -> list[str]:
    out = ["Reading it:"]
    f = res.get("float", {})
    lean, fast = f.get("lean"), f.get("fast")
    if lean:
        p = lean["median_profile"]
        law = sum(v for k, v in p.items() if k.endswith("_step_finish"))
        rest = lean["median"] - law
        out.append(f"- `spow: fast` + `trig: recurrence`, float: {law} of the {lean['median']} instructions are "
                   "`_step_finish`: x* straight from the phase (table row, remainder polynomials and angle "
                   "addition, then one short sum of sin and cos per x*_i: the reference jet composed into the "
                   "generators at generation time), the law's four terms in one loop with the integer-form "
                   "power inlined (each exponent prepared by `_set_params`: q = p 2^32, c and the bound of the "
                   "fast path; the tables' addresses loaded once per step), the saturation of u, the test of x "
                   "(only when the result is not finite), the status, the tick and the 96-bit phase advance; "
                   f"the other {rest} are `_step`: the pending-set check and the jump (docs/fast-power.md).")
    worst_nan = [k for k in ("fast", "lean", "fast16", "lean16")
                 if k in f and f[k]["adversarial_max"][0] == "NaN in x_1 only" and f[k]["worst"] > f[k]["median"]]
    if worst_nan:
        out.append("- The worst tick of " + ", ".join(f"`{k}`" for k in worst_nan) + " is a NaN in x_1: `_step` tests x "
                   "only when the result is not finite, so that tick runs the law (its NaN term through the fast "
                   "power's out-of-line path) and then classifies x. Testing all of x up front instead (one bit test "
                   "per state before the law) was measured at 24 more instructions at the median and 2 to 9 more in "
                   "the worst case, so the spread goal is missed in exchange for a lower worst case.")
    out.append("- The goals are missed by what the step's own code still costs: `_step_finish` holds the reference "
               "(96-bit phase, table row, remainder polynomials), x* (one sum of sin and cos per x*_i), four terms "
               "of the law and the saturation. One term of the law's loop, power included, is about 48 (`fast`) "
               "or 42 (`fast16`) instructions on the fast path, of which about 16 are the term's own loads, "
               "accumulation and loop control (counted in the golden `sea.c` at -O2; docs/fast-power.md).")
    if fast and lean:
        out.append(f"- `trig: exact` costs {fast['median'] - lean['median']} more per step than the table of "
                   "`trig: recurrence`: newlib `sinf` and `cosf` of |x| <= pi/4 (the quarter turn comes from the "
                   "integer phase, so libm does no argument reduction any more).")
    out.append("- No variant has a data-dependent slow path left in the period: the re-anchor ticks of "
               "`trig: recurrence` are gone (the table is read every tick), and newlib's argument reduction "
               "is no longer reached. Adversarial inputs cost less than the period's worst tick except a "
               "subnormal spow argument, which takes the fast power's rare path (+~45 instructions per "
               "term); non-finite x costs a finite step plus the test of x.")
    return out


def _table(header: Sequence[str], rows: Sequence[Sequence[object]], align: str) -> list[str]:
    marks = {"l": "---", "r": "---:"}
    return ["| " + " | ".join(header) + " |", "| " + " | ".join(marks[a] for a in align) + " |",
            *("| " + " | ".join(str(c) for c in row) + " |" for row in rows)]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=ROOT / "sea.yaml")
    parser.add_argument("--scalar", action="append", choices=("float", "double"))
    parser.add_argument("--json", type=Path)
    parser.add_argument("--markdown", type=Path, help="append the BENCHMARKS.md section to this file")
    parser.add_argument("--clock-mhz", type=float, default=DEFAULT_CLOCK_MHZ)
    args = parser.parse_args(argv)
    toolchain.require()
    scalars = args.scalar or ["float", "double"]
    res: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="ftcgen-worst-") as tmp:
        for scalar in scalars:
            res[scalar] = {}
            for key in VARIANTS:
                r = measure(args.model, scalar, key, Path(tmp) / scalar / key)
                res[scalar][key] = r
                print(f"{scalar:6s} {key:10s} median {r['median']:6d}  worst {r['worst']:6d}", flush=True)
    versions = {tool: toolchain.version_line([tool, "--version"]) for tool in ("arm-none-eabi-gcc",)}
    versions["qemu"] = toolchain.version_line(["qemu-system-arm", "--version"])
    shown = "python bench/worst_case.py" + "".join(f" --scalar {s}" for s in (args.scalar or []))
    out = {"results": res, "goals": goals(res), "clock_mhz": args.clock_mhz, "versions": versions,
           "markdown": markdown(res, shown, args.clock_mhz, versions)}
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    if args.markdown:
        with open(args.markdown, "a", encoding="utf-8") as fh:
            fh.write(out["markdown"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
