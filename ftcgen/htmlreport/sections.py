"""The sections of the HTML report as plain data: strings, table rows, Markup and PNG bytes.

Nothing here writes HTML from user text: strings stay strings (the template's
autoescape escapes them); only MathML (:mod:`.mathml`, from validated names) is Markup.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any

from markupsafe import Markup

from ftcgen.designs.check import DesignReport, loop_matrices
from ftcgen.errors import CheckFailed
from ftcgen.htmlreport import figures, mathml
from ftcgen.loopcheck import checked
from ftcgen.model import Law, Model, ReferenceKind, Simulation
from ftcgen.sim.closedloop import Trace
from ftcgen.sim.metric_table import metric_label
from ftcgen.sim.plots import law_label
from ftcgen.sim.simulate import run_judgement, simulate_model, trace_metrics
from ftcgen.sim.verdict import Judgement
from ftcgen.sim.stiffness import resolved
from ftcgen.symbolic.derive import SymbolicSystem

Row = list[Any]


def _g(value: float | None, digits: int = 4) -> str:
    return "-" if value is None else f"{value:.{digits}g}"


def _complex(re_: float, im: float) -> str:
    return f"{re_:.5g} {'+' if im >= 0 else '-'} {abs(im):.5g}j" if im else f"{re_:.5g}"


def model_section(model: Model) -> dict[str, Any]:
    c, g = model.controller, model.codegen
    if c.gain_source.value == "K":
        gains = f"K = {list(c.K)}"
    else:
        gains = f"{c.gain_source.value} = [{', '.join(_complex(p.real, p.imag) for p in c.poles)}] -> K = " \
                f"[{', '.join(f'{k:.6g}' for k in c.K)}]"
    limits = "none" if c.u_limits is None else f"[{c.u_limits[0]:g}, {c.u_limits[1]:g}]"
    external = model.reference.kind is ReferenceKind.EXTERNAL
    return {
        "parameters": [[name, f"{value:.6g} {model.units.unit(name)}".rstrip()] for name, value in model.parameters.items()],
        "states": ", ".join(model.units.label(s) for s in model.states),
        "input": model.units.label(model.input),
        "equations": mathml.dynamics(model),
        "reference": [] if external else [mathml.reference(model)],
        "reference_text": "external: passed to _step_ref at run time" if external else str(model.reference.expr),
        "controller": [
            ["law", f"{model.baseline.law.value} (the C is always the finite-time law)"],
            ["coordinates", c.coordinates.value], ["gains", gains], ["tau", f"{c.tau:g}"], ["ell", f"{c.ell:g}"],
            ["rate_hz", str(c.rate_hz)], ["u_limits", limits], ["scalar", g.scalar.value],
            ["spow", g.spow.value], ["trig", g.trig.value + (f" (reanchor every {g.reanchor_ticks} ticks)"
                                                              if g.trig.value == "recurrence" else "")],
            *_drive_rows(model),
        ],
    }


def _drive_rows(model: Model) -> list[list[str]]:
    """The drive features' rows, only when the model sets them (docs/c-api.md, drive features)."""
    c, rows = model.controller, []
    if c.u_rate_limit is not None:
        rows.append(["u_rate_limit", f"{c.u_rate_limit:g} {model.units.unit(model.input)}/s".replace(" /s", "/s")])
    if c.following_error is not None:
        fe = c.following_error
        rows.append(["following_error", f"|e| > {fe.limit:g} for more than {fe.time:g} s: u = u_safe until "
                                        f"_clear_fault"])
    return rows


def generator_section(system: SymbolicSystem) -> dict[str, Any]:
    rows, extra = mathml.generators(system)
    n = system.model.n
    legend = mathml.math(f"<mrow><msub><mi>r</mi><mi>j</mi></msub><mo>=</mo><mfrac><mrow><msup><mi>d</mi><mi>j</mi>"
                         f"</msup><msub><mi>y</mi><mi>r</mi></msub></mrow><mrow><mi>d</mi><msup><mi>t</mi><mi>j</mi>"
                         f"</msup></mrow></mfrac><mo>,</mo><mspace width=\"1em\"/><mi>j</mi><mo>=</mo><mn>0</mn>"
                         f"<mo>,</mo><mo>&#x2026;</mo><mo>,</mo><mn>{n}</mn></mrow>", display=False)
    return {"rows": rows, "extra": extra, "legend": legend}


def design_section(model: Model) -> dict[str, Any]:
    report: DesignReport = checked(model)  # "passed" needs the loop as run and a closed-loop run with verdict ok
    A, B, Kx = loop_matrices(model)
    rate = model.controller.rate_hz
    poles = [[_complex(p.re, p.im), f"{p.natural_frequency:.4g}", f"{p.damping:.3f}", _g(p.time_constant, 3)]
             for p in report.poles]
    summary = [
        ["verdict", "design check passed" if report.ok else "design check FAILED"],
        ["closed-loop run of the file", "not run (external reference)" if report.run is None else
         f"{report.run['verdict']} ({report.run['reason']})"],
        [report.run_loop, f"spectral radius {report.run_spectral_radius:.4g} (stable below 1), lowest stable rate "
                          f"{report.run_min_stable_rate_hz:.4g} Hz"],
        ["ZOH spectral radius at rate_hz (ideal loop)", f"{report.zoh_spectral_radius:.4g} (stable below 1)"],
        ["lowest stable rate (ideal loop)", f"{report.min_stable_rate_hz:.4g} Hz"],
        ["rate / fastest pole frequency", _g(report.rate_ratio, 3)],
        ["finite-time convergence of (K, tau)", "yes" if report.finite_time else "no"],
        ["discrete poles (ZOH)", ", ".join(_complex(re_, im) for re_, im in report.discrete_poles)],
    ]
    return {"ok": report.ok, "summary": summary, "poles": poles, "messages": list(report.messages),
            "pole_png": figures.pole_maps(report, rate),
            "radius_png": figures.radius_against_rate(A, B, Kx, report, rate)}


def nominal(model: Model) -> Model:
    """The model with the nominal true plant: no mismatch, disturbance, bias or sensor effects."""
    s = model.simulation
    return dataclasses.replace(model, simulation=Simulation(duration=s.duration, x0=s.x0, substeps=s.substeps,
                                                            seed=s.seed, verdict=s.verdict))


def _perturbations(model: Model) -> list[str]:
    s = model.simulation
    found = [f"true parameters {dict(s.parameters)}" if s.parameters else "",
             f"disturbance on {', '.join(s.disturbance)}" if s.disturbance else "",
             f"input bias {s.input_bias:g}" if s.input_bias else "",
             f"quantised {', '.join(s.quantize)}" if s.quantize else "",
             f"estimated velocities {', '.join(s.estimate_velocity)}" if s.estimate_velocity else "",
             f"noise on {', '.join(s.noise)}" if s.noise else ""]
    extra = [f.name for f in dataclasses.fields(s) if f.name not in {
        "duration", "x0", "substeps", "parameters", "disturbance", "input_bias", "quantize", "estimate_velocity",
        "noise", "seed", "verdict"} and getattr(s, f.name) != getattr(Simulation(), f.name)]
    return [item for item in found if item] + [f"{name} {getattr(s, name)}" for name in extra]


def simulation_section(model: Model) -> dict[str, Any]:
    """A nominal run and, if ``simulation:`` perturbs the plant or the sensors, the run it describes."""
    if model.reference.kind is ReferenceKind.EXTERNAL:
        return {"note": "The reference is external (given at run time): there is no run to show.", "png": None,
                "problems": [], "perturbations": [], "header": [], "metrics": [], "judgements": []}
    model = resolved(model)  # both runs integrate with the file's substeps (auto: the file's true plant decides)
    runs: list[tuple[str, Model]] = [("nominal", nominal(model))]
    perturbations = _perturbations(model)
    if perturbations:
        runs.append(("as in the file", model))
    traces: list[tuple[str, Trace]] = []
    metrics: list[Row] = []
    notes = []
    judgements: list[tuple[str, Judgement]] = []
    for label, m in runs:
        try:
            trace = simulate_model(m)
        except CheckFailed as exc:
            notes.append(f"{label}: {exc.line()}")
            continue
        traces.append((f"{label}: {law_label(m)}", trace))
        values = trace_metrics(m, trace)
        judgement = run_judgement(m, trace)
        judgements.append((label, judgement))
        metrics.append([label, judgement.verdict.value, *(_g(values.get(key)) for key in METRICS)])
    law = model.baseline.law
    what = "the generated C compiled on this machine" if law is Law.FTC else f"the NumPy {law.value} baseline"
    return {
        "note": f"{what}, {model.controller.rate_hz} Hz, {model.simulation.duration:g} s, "
                f"RK4 with {model.simulation.substeps} substeps per tick (zero-order hold on u)",
        "problems": notes,
        "perturbations": [f"The run of the file's simulation: section adds {'; '.join(perturbations)}."]
                         if perturbations else [],
        "header": ["run", "verdict", *(metric_label(key, model) for key in METRICS)],
        "metrics": metrics,
        "judgements": judgements,
        "png": figures.closed_loop(traces, model) if traces else None,
    }


METRICS = ("overshoot_pct", "offset", "ise", "settling_time", "u_peak")

_PROTOTYPE = re.compile(r"^[A-Za-z_][\w \*]*\b\w+\(")


def c_api(header: str, name: str) -> list[str]:
    """The function prototypes of the generated header, each with the comment above it."""
    lines = header.splitlines()
    body = lines[next((i for i, line in enumerate(lines) if line.startswith("typedef")), 0):]
    blocks: list[str] = []
    comment: list[str] = []
    proto: list[str] = []
    for line in body:
        if proto:
            proto.append(line)
            if ";" in line:
                blocks.append("\n".join(comment + proto))
                comment, proto = [], []
        elif line.lstrip().startswith(("/*", "*")) and not _PROTOTYPE.match(line):
            comment = [line] if line.lstrip().startswith("/*") else comment + [line]
        elif _PROTOTYPE.match(line) and f"{name}_" in line:
            proto = [line]
            if ";" in line:
                blocks.append("\n".join(comment + proto))
                comment, proto = [], []
        elif not line.strip() or line.startswith(("#", "}", "typedef")):
            comment = []
    return blocks


def main_loop(model: Model, header: str = "") -> str:
    """A bare-metal main loop at the model's rate around ``<name>_step`` (as in docs/c-api.md)."""
    name, up = model.name, model.name.upper()
    init = (f"    if ({name}_init(&ctrl) != {up}_OK) {{ /* defaults refused: cannot happen for a generated file */ }}"
            if f"int {name}_init(" in header else f"    {name}_init(&ctrl);")
    return "\n".join([
        f'#include "{name}.h"',
        "",
        f"static {name}_ctrl ctrl;",
        "static volatile int tick_due;",
        "",
        "void TIM2_IRQHandler(void) { tick_due = 1; /* clear the timer flag here */ }",
        "",
        "int main(void)",
        "{",
        init,
        f"    timer_start_hz({up}_RATE_HZ);                 /* your HAL */",
        "    for (;;) {",
        f"        {name}_real x[{up}_N], u;",
        "        while (!tick_due) { }",
        "        tick_due = 0;",
        f"        read_state(x);                           /* {', '.join(model.states)} */",
        f"        if ({name}_step(&ctrl, x, &u) != {up}_OK) {{ /* u is the safe value */ }}",
        f"        apply_input(u);                          /* {model.input} */",
        "    }",
        "}",
    ])


def api_section(model: Model, files: dict[str, str]) -> dict[str, Any]:
    header = files.get(f"{model.name}.h", "")
    guard = f"#define {model.name.upper()}_H"
    defines = [line for line in header.splitlines()
               if line.startswith(f"#define {model.name.upper()}_") and line.strip() != guard]
    return {"defines": "\n".join(defines), "prototypes": "\n\n".join(c_api(header, model.name)),
            "main_loop": main_loop(model, header),
            "files": ", ".join(sorted(files))}


def verdict_banner(judgements: list[tuple[str, Judgement]], problems: list[str]) -> dict[str, Any]:
    """The page's first line: every run's verdict; ``ok`` only when each run ran and is ok (then green, else red)."""
    if not judgements and not problems:
        return {"ok": True, "text": "closed-loop verdict: no run (the reference is external)"}
    parts = [f"{label}: {j.verdict.value} ({j.reason})" for label, j in judgements]
    ok = not problems and all(j.ok for _, j in judgements)
    return {"ok": ok, "text": "closed-loop verdict: " + "; ".join(parts + problems)}


def stability_badge(ok: bool) -> Markup:
    return Markup('<span class="ok">passed</span>') if ok else Markup('<span class="bad">FAILED</span>')

