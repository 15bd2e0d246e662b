#!/usr/bin/env python3
"""Step cost: instructions per control step of the same law written four ways (issue 5, item 2).

Variants, each in double and float, all exposing ``<name>_init``, ``<name>_set_tick``
and ``<name>_step`` so that one harness (``firmware/pil_main.c``) drives them all:

* ``generated``   -- ``ftcgen`` output for the model (``sea.c``).
* ``hand``        -- ``bench/hand_sea.c``, written by hand from docs/mathematics.md, the generators and the law (SEA only).
* ``sympy_plain`` -- x*_1..x*_n, u* as closed forms (``ftcgen.sim.reference.naive_generators``
  with the reference derivatives substituted), printed by ``sympy.ccode`` without CSE,
  wrapped in the same law (signed powers, chain weights, clamp) with literal constants.
* ``casadi``      -- the whole law built symbolically in CasADi (SX: reference, generators by
  ``jacobian`` in t, law), emitted by ``casadi.CodeGenerator``, called from a thin wrapper.
* ``hand_finite``, ``hand_finite_params`` -- ablations: the hand-written code plus the generated
  one's non-finite checks (``-DHAND_SEA_CHECK_FINITE``), and plus run-time gains and limits
  (``-DHAND_SEA_RUNTIME_PARAMS``), to say where the generated code's extra instructions go.

Targets:

* ``x86``: gcc -O2 -std=c99, glibc libm. The harness (``ftcgen.firmware.pil.build_host``)
  replays a recorded closed loop (``ftcgen.firmware.host.record_loop``, the generated
  controller on the host bench) and ``valgrind --tool=callgrind --toggle-collect=<name>_step``
  counts the instructions executed inside the step and its callees. Per step =
  (Ir(T2 ticks) - Ir(T1 ticks)) / (T2 - T1): one-time costs (lazy PLT binding of libm) cancel.
* ``m4f``: arm-none-eabi-gcc -O2 for Cortex-M4F (hard float, newlib), QEMU instruction
  counts per translation block, instructions between ``pil_mark_begin``/``pil_mark_end``
  (``ftcgen.firmware.pil.trace_steps``, the count of ``ftcgen.firmware.report``): the
  median over every step of one reference period (1257 ticks for the SEA's 0.5 sin 5t).

Every variant's u is also compared with the generated controller's on the same states
(``max_du``), so the table cannot compare different laws.

    python bench/step_cost.py [--model sea.yaml] [--variant V ...] [--scalar S ...]
                              [--target x86|m4f ...] [--json OUT] [--keep DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import sympy as sp

from ftcgen.firmware import footprint, pil, toolchain, worstcase
from ftcgen.firmware import host as fw_host
from ftcgen.model import Model, ReferenceKind, Spow, Trig
from ftcgen.util.writer import write_scratch
from ftcgen.pipeline import emit, load_model
from ftcgen.sim.reference import Gains, chain_weights, naive_generators, reference_derivatives

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
VARIANTS = ("generated", "generated_fast", "generated_lean", "generated_fast16", "generated_lean16", "hand", "sympy_plain",
            "casadi", "hand_finite", "hand_finite_params")
SCALARS = ("double", "float")
TARGETS = ("x86", "m4f")
TICKS = 1000            # closed loop recorded on the host (1 s of the SEA run)
X86_T1 = 200            # per step = (Ir(TICKS) - Ir(X86_T1)) / (TICKS - X86_T1)
# Cortex-M4F: every step of one reference period (ftcgen.firmware.worstcase.reference_period,
# 1257 ticks for sea.yaml), the median per variant; worst cases: bench/worst_case.py.
# Not the strict warning set: the hand-written and CasADi variants need not pass it.
X86_FLAGS = ("-O2", "-std=c99")
M4F_FLAGS = (*toolchain.CPU_FLAGS, "-O2", "-std=c99")


class Skip(Exception):
    """A variant that cannot be built here (e.g. casadi not installed)."""


@dataclass
class Variant:
    key: str
    name: str                     # C prefix: <name>.h, <name>_step, ...
    sources: list[Path]           # <name>.h sits next to the first
    defines: list[str] = field(default_factory=list)


# --------------------------------------------------------------------- variants

def c_number(value: float, single: bool) -> str:
    """A C literal that round-trips in the target type."""
    if single:
        text = str(np.float32(value))
        if not any(ch in text for ch in ".en"):
            text += ".0"
        return text + "f"
    text = repr(float(value))
    return text if any(ch in text for ch in ".en") else text + ".0"


def _header(name: str, n: int, rate: int, real: str) -> str:
    up = name.upper()
    return f"""/* {name}: bench variant written by bench/step_cost.py (issue 5). */
#ifndef {up}_H
#define {up}_H
#include <stdint.h>
#define {up}_N {n}
#define {up}_RATE_HZ {rate}
typedef {real} {name}_real;
typedef struct {{ uint64_t tick; }} {name}_ctrl;
int {name}_init({name}_ctrl *c);
void {name}_set_tick({name}_ctrl *c, uint64_t tick);
int {name}_step({name}_ctrl *c, const {name}_real x[{up}_N], {name}_real *u);
#endif
"""


def _tick_functions(name: str) -> str:
    return f"""int {name}_init({name}_ctrl *c)
{{
    c->tick = 0u;
    return 0;
}}

void {name}_set_tick({name}_ctrl *c, uint64_t tick)
{{
    c->tick = tick;
}}
"""


def _law_constants(model: Model) -> dict[str, Any]:
    n = model.n
    gains = Gains.of(model)
    weights, G = chain_weights(model)
    i = np.arange(n)
    return {
        "K": list(gains.K),
        "p": list((1 + n * gains.tau) / (1 + i * gains.tau)),
        "w": list(weights / gains.ell**i),
        "gain": gains.ell**n / G,
        "u_min": gains.u_min,
        "u_max": gains.u_max,
    }


def _check_model(model: Model) -> None:
    if model.reference.kind is ReferenceKind.EXTERNAL:
        raise Skip("the bench variants need a reference expression in t")


def prepare_generated(model_path: Path, scalar: str, work: Path) -> tuple[Variant, fw_host.Generated]:
    g = fw_host.generate_system(load_model(model_path), scalar, work / "generated")
    return Variant("generated", g.unit.name, [g.c_file]), g


def prepare_hand(model: Model, scalar: str, work: Path, key: str = "hand",
                 extra: Sequence[str] = ()) -> Variant:
    if model.name != "sea":
        raise Skip("bench/hand_sea.c is the SEA law only")
    return Variant(key, "hand_sea", [BENCH / "hand_sea.c"],
                   [*(["HAND_SEA_FLOAT"] if scalar == "float" else []), *extra])


def prepare_sympy_plain(model: Model, scalar: str, work: Path) -> Variant:
    """Closed forms by sympy.ccode without CSE, in a literal-constant law."""
    from sympy.codegen.ast import float32, real

    _check_model(model)
    single = scalar == "float"
    name, n, rate = "sympy_sea", model.n, model.controller.rate_hz
    r, xs = naive_generators(model)
    derivs = reference_derivatives(model)
    t = sp.Symbol("t", real=True)
    subs = {r[j]: derivs[j].subs(sp.Symbol("t", real=True), t) for j in range(n + 1)}
    aliases = {real: float32} if single else {}
    lines = [f"    xs[{i}] = {sp.ccode(e.xreplace(subs), standard='c99', type_aliases=aliases)};"
             for i, e in enumerate(xs)]
    free = set().union(*(e.xreplace(subs).free_symbols for e in xs))
    if free - {t}:
        raise Skip(f"closed forms still contain {sorted(map(str, free - {t}))}")
    k = _law_constants(model)
    L = lambda v: c_number(v, single)  # noqa: E731
    pw = "powf" if single else "pow"
    terms = " + ".join(f"{L(k['K'][i])} * spow({L(k['w'][i])} * (x[{i}] - xs[{i}]), {L(k['p'][i])})"
                       for i in range(n))
    clamp = []
    if np.isfinite(k["u_min"]):
        clamp.append(f"    if (out < {L(k['u_min'])}) {{\n        out = {L(k['u_min'])};\n    }}")
    if np.isfinite(k["u_max"]):
        clamp.append(f"    if (out > {L(k['u_max'])}) {{\n        out = {L(k['u_max'])};\n    }}")
    src = f"""/* {model.name}: plain SymPy ccode (no CSE) of the closed-form generators, in the law.
 * Written by bench/step_cost.py. */
#include <math.h>
#include "{name}.h"

typedef {name}_real real;

static real spow(real a, real p)
{{
    if (a > {L(0)}) {{
        return {pw}(a, p);
    }}
    if (a < {L(0)}) {{
        return -{pw}(-a, p);
    }}
    return {L(0)};
}}

{_tick_functions(name)}
int {name}_step({name}_ctrl *c, const real x[{n}], real *u)
{{
    const real t = (real)c->tick / {L(rate)};
    real xs[{n + 1}];
    real out;
{chr(10).join(lines)}
    out = {L(k['gain'])} * (-({terms})) + xs[{n}];
{chr(10).join(clamp)}
    *u = out;
    c->tick += 1u;
    return 0;
}}
"""
    out = work / "sympy_plain"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.h").write_text(_header(name, n, rate, scalar))
    (out / f"{name}.c").write_text(src)
    return Variant("sympy_plain", name, [out / f"{name}.c"])


CASADI_FUNCS = ("sin", "cos", "tan", "exp", "log", "sqrt", "tanh", "sinh", "cosh", "atan", "sign")


def build_casadi_law(model: Model) -> Any:
    """casadi.Function (t, x) -> u: reference, generators (jacobian in t) and law, all in SX."""
    import casadi as ca

    _check_model(model)
    n = model.n
    funcs: dict[str, Any] = {f: getattr(ca, f) for f in CASADI_FUNCS}
    funcs["Abs"] = ca.fabs
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", n)
    y_r = sp.lambdify([sp.Symbol("t", real=True)], reference_derivatives(model)[0], modules=[funcs])(t)
    params = {sp.Symbol(k, real=True): sp.Float(v) for k, v in model.parameters.items()}
    states = model.state_symbols
    xs = [y_r * ca.SX(1)]
    for i in range(n):
        dyn = model.dynamics[i].xreplace(params)
        succ = model.input_symbol if i == n - 1 else states[i + 1]
        g = float(sp.diff(dyn, succ))
        phi = sp.lambdify(list(states[:i + 1]), dyn - g * succ, modules=[funcs])
        xs.append((ca.jacobian(xs[i], t) - phi(*xs[:i + 1])) / g)
    k = _law_constants(model)
    v = 0
    for i in range(n):
        z = k["w"][i] * (x[i] - xs[i])
        v = v - k["K"][i] * ca.sign(z) * ca.fabs(z) ** k["p"][i]
    out = k["gain"] * v + xs[n]
    if np.isfinite(k["u_min"]):
        out = ca.fmax(out, k["u_min"])
    if np.isfinite(k["u_max"]):
        out = ca.fmin(out, k["u_max"])
    return ca.Function("casadi_sea_law", [t, x], [out])


def prepare_casadi(model: Model, scalar: str, work: Path) -> Variant:
    try:
        import casadi as ca
    except ImportError as exc:
        raise Skip("casadi is not installed (pip install -e '.[bench]')") from exc
    fn = build_casadi_law(model)
    name, n, rate = "casadi_sea", model.n, model.controller.rate_hz
    out = work / "casadi"
    out.mkdir(parents=True, exist_ok=True)
    cwd = os.getcwd()
    os.chdir(out)
    try:
        cg = ca.CodeGenerator("casadi_sea_law.c", {"casadi_real": scalar, "with_header": True})
        cg.add(fn)
        cg.generate()
    finally:
        os.chdir(cwd)
    sizes = [max(1, int(s)) for s in (fn.sz_arg(), fn.sz_res(), fn.sz_iw(), fn.sz_w())]
    L = lambda v: c_number(v, scalar == "float")  # noqa: E731
    wrapper = f"""/* {model.name}: thin wrapper around casadi.CodeGenerator output. Written by bench/step_cost.py. */
#include "{name}.h"
#include "casadi_sea_law.h"

{_tick_functions(name)}
int {name}_step({name}_ctrl *c, const {name}_real x[{n}], {name}_real *u)
{{
    const casadi_real t = (casadi_real)c->tick / {L(rate)};
    const casadi_real *arg[{sizes[0]}];
    casadi_real *res[{sizes[1]}];
    casadi_int iw[{sizes[2]}];
    casadi_real w[{sizes[3]}];
    int rc;
    arg[0] = &t;
    arg[1] = x;
    res[0] = u;
    rc = casadi_sea_law(arg, res, iw, w, 0);
    c->tick += 1u;
    return rc;
}}
"""
    (out / f"{name}.h").write_text(_header(name, n, rate, scalar))
    (out / f"{name}.c").write_text(wrapper)
    return Variant("casadi", name, [out / f"{name}.c", out / "casadi_sea_law.c"])


# ------------------------------------------------------------------ measuring

def build_x86(v: Variant, data_header: Path, out_dir: Path) -> Path:
    """The PIL harness and the variant, natively (``out_dir/<name>_host``)."""
    return pil.build_host(v.sources, v.name, data_header, out_dir, flags=X86_FLAGS, defines=v.defines)


def callgrind_total(exe: Path, func: str, out: Path) -> tuple[int, dict[str, int]]:
    """Instructions executed inside ``func`` (inclusive) over the whole run, and per function.

    The per-function map is keyed ``object:function`` (the object is the executable for
    the controller's own code, ``libm.so.6`` for libm, ...).
    """
    toolchain.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                   f"--toggle-collect={func}", exe])
    text = out.read_text()
    m = re.search(r"^(?:totals|summary):\s+(\d+)", text, re.M)
    if m is None:
        raise RuntimeError(f"no totals in {out}")
    return int(m.group(1)), parse_callgrind(text)


_NAME_KINDS = {"ob": "ob", "cob": "ob", "fn": "fn", "cfn": "fn",
               "fl": "fl", "fi": "fl", "fe": "fl", "cfi": "fl", "cfl": "fl"}


def parse_callgrind(text: str) -> dict[str, int]:
    """Self cost (first event) per ``object:function`` of a callgrind output file."""
    names: dict[str, dict[str, str]] = {"ob": {}, "fn": {}, "fl": {}}
    ob = fn = ""
    per: dict[str, int] = {}
    skip = False
    for line in text.splitlines():
        if skip:  # the cost line after calls= is the call's inclusive cost
            skip = False
            continue
        if not line:
            continue
        if line[0].isdigit() or line[0] in "+-*":
            parts = line.split()
            if fn and len(parts) >= 2:
                key = f"{Path(ob).name}:{fn}"
                per[key] = per.get(key, 0) + int(parts[1])
            continue
        key, _, val = line.partition("=")
        if key == "calls":
            skip = True
        elif key in _NAME_KINDS:
            kind = _NAME_KINDS[key]
            m = re.match(r"\((\d+)\)(?:\s+(.*))?$", val)
            if m:
                if m.group(2):
                    names[kind][m.group(1)] = m.group(2)
                val = names[kind].get(m.group(1), val)
            if key == "ob":
                ob = val
            elif key == "fn":
                fn = val
    return per


def _split(per: dict[str, float], exe_name: str) -> dict[str, float]:
    groups = {"own": 0.0, "libm": 0.0, "other": 0.0}
    for key, count in per.items():
        obj = key.split(":", 1)[0]
        group = "own" if obj == exe_name else "libm" if obj.startswith("libm") else "other"
        groups[group] += count
    return groups


def measure_x86(v: Variant, x: np.ndarray, work: Path) -> dict[str, Any]:
    totals, funcs = {}, {}
    u = None
    with toolchain.recorded_commands() as log:
        for ticks in (X86_T1, len(x)):
            d = work / f"x86_{ticks}"
            d.mkdir(parents=True, exist_ok=True)
            exe = build_x86(v, pil.write_pil_data(d / "pil_data.h", x[:ticks]), d)
            totals[ticks], funcs[ticks] = callgrind_total(exe, f"{v.name}_step", d / "callgrind.out")
            if ticks == len(x):
                u = pil.run_host(exe, x.dtype).u
    span = len(x) - X86_T1
    per_step = (totals[len(x)] - totals[X86_T1]) / span
    keys = set(funcs[len(x)]) | set(funcs[X86_T1])
    per_func = {k: (funcs[len(x)].get(k, 0) - funcs[X86_T1].get(k, 0)) / span for k in keys}
    per_func = {k: c for k, c in sorted(per_func.items(), key=lambda kv: -kv[1]) if abs(c) >= 0.05}
    return {"per_step": per_step, "totals": {str(k): t for k, t in totals.items()}, "u": u,
            "split": _split(per_func, f"{v.name}_host"), "functions": per_func, "commands": log}


def build_m4f(v: Variant, data_header: Path, out_dir: Path) -> tuple[Path, set[str]]:
    """Link harness + variant for the MPS2-AN386 board; returns the ELF and the variant's functions."""
    objs = [toolchain.compile_object(src, out_dir, defines=v.defines, flags=M4F_FLAGS)
            for src in v.sources]
    own = set().union(*(footprint.defined_symbols(obj) for obj in objs))
    elf = pil.link_pil(objs, v.name, data_header, v.sources[0].parent, out_dir, defines=v.defines)
    return elf, own


def measure_m4f(v: Variant, x: np.ndarray, work: Path) -> dict[str, Any]:
    d = work / "m4f"
    d.mkdir(parents=True, exist_ok=True)
    with toolchain.recorded_commands() as log:
        elf, own = build_m4f(v, pil.write_pil_data(d / "pil_data.h", x), d)
        steps = pil.trace_steps(elf, d / "exec.log")
        (d / "exec.log").unlink()
        u = pil.run_pil(elf, x.dtype).u
    insns = pil.step_totals(steps)
    prof = pil.median_step(steps)
    split = {"own": 0, "libm": 0, "libgcc": 0}
    for f, c in prof.items():
        origin = footprint.symbol_origin(f, own)
        split["own" if origin == "controller" else origin] += c
    pw = sum(c for f, c in prof.items() if "pow" in f)
    funcs = dict(sorted(prof.items(), key=lambda kv: -kv[1]))
    return {"per_step": sum(prof.values()), "min": min(insns), "max": max(insns), "pow": pw,
            "split": split, "functions": funcs, "u": u, "commands": log}


def record(model_path: Path, scalar: str, work: Path) -> tuple[Variant, Model, np.ndarray, int]:
    """The generated variant, the model, the recorded states and the ticks of one reference period."""
    g = fw_host.generate_system(load_model(model_path), scalar, work / "generated")
    period = worstcase.reference_period(g.model, g.system).ticks
    rec = fw_host.record_loop(g, work / "record", ticks=max(TICKS, period))
    return Variant("generated", g.unit.name, [g.c_file]), g.model, rec.x, period


def prepare_generated_with(model: Model, work: Path, key: str, **options: Any) -> Variant:
    """The generated controller with code-generation options changed (e.g. spow=Spow.FAST)."""
    variant = dataclasses.replace(model, codegen=dataclasses.replace(model.codegen, **options))
    emission = emit(variant)
    write_scratch(work / key, emission.files)
    return Variant(key, emission.unit.name, [work / key / emission.c_file])


PREPARE: dict[str, Callable[[Model, str, Path], Variant]] = {
    "generated_fast": lambda m, s, w: prepare_generated_with(m, w, "generated_fast", spow=Spow.FAST),
    "generated_lean": lambda m, s, w: prepare_generated_with(m, w, "generated_lean", spow=Spow.FAST,
                                                             trig=Trig.RECURRENCE),
    "generated_fast16": lambda m, s, w: prepare_generated_with(m, w, "generated_fast16", spow=Spow.FAST16),
    "generated_lean16": lambda m, s, w: prepare_generated_with(m, w, "generated_lean16", spow=Spow.FAST16,
                                                               trig=Trig.RECURRENCE),
    "hand": prepare_hand, "sympy_plain": prepare_sympy_plain, "casadi": prepare_casadi,
    "hand_finite": lambda m, s, w: prepare_hand(m, s, w, "hand_finite", ["HAND_SEA_CHECK_FINITE"]),
    "hand_finite_params": lambda m, s, w: prepare_hand(
        m, s, w, "hand_finite_params", ["HAND_SEA_CHECK_FINITE", "HAND_SEA_RUNTIME_PARAMS"]),
}


def run(model_path: Path, variants: Sequence[str], scalars: Sequence[str], targets: Sequence[str],
        work: Path, echo: Callable[[str], None] = print) -> dict[str, Any]:
    results: dict[str, Any] = {"model": str(model_path), "ticks": TICKS, "x86_t1": X86_T1,
                               "tools": tool_versions(targets), "x86": {}, "m4f": {}, "skipped": {}}
    for scalar in scalars:
        swork = work / scalar
        gen, model, x_all, period = record(model_path, scalar, swork)
        results["m4f_ticks"] = [0, period - 1]
        built: dict[str, Variant] = {"generated": gen}
        for key in variants:
            if key == "generated":
                continue
            try:
                built[key] = PREPARE[key](model, scalar, swork)
            except Skip as exc:
                results["skipped"][f"{key}/{scalar}"] = str(exc)
                echo(f"skip {key} {scalar}: {exc}")
        for target in targets:
            measure = measure_x86 if target == "x86" else measure_m4f
            missing = toolchain.missing_packages() if target == "m4f" else []
            if missing:
                results["skipped"][f"m4f/{scalar}"] = "missing: " + " ".join(missing)
                continue
            per: dict[str, Any] = {}
            x = x_all[:TICKS] if target == "x86" else x_all[:period]
            order = ["generated", *(k for k in variants if k != "generated")]
            for key in order:
                if key not in built:
                    continue
                per[key] = measure(built[key], x, swork / key)
            ref_u = per["generated"]["u"]
            for key, res in per.items():
                du = np.abs(res.pop("u").astype(np.float64) - ref_u.astype(np.float64))
                res["max_du"] = float(np.max(du))
                res["max_abs_u"] = float(np.max(np.abs(ref_u)))
                echo(f"{target:4s} {scalar:6s} {key:12s} {res['per_step']:10.1f} insn/step"
                     f"  max|u - u_generated| = {res['max_du']:.3g}")
            results[target][scalar] = {k: per[k] for k in variants if k in per}
    return results


def tool_versions(targets: Sequence[str]) -> dict[str, str]:
    first = toolchain.version_line
    out = {"gcc": first([os.environ.get("CC", "gcc"), "--version"]),
           "valgrind": first(["valgrind", "--version"]),
           "glibc": first(["ldd", "--version"])}
    if "m4f" in targets:
        out["arm-none-eabi-gcc"] = first(["arm-none-eabi-gcc", "--version"])
        out["qemu"] = first(["qemu-system-arm", "--version"])
    try:
        import casadi

        out["casadi"] = casadi.__version__
    except ImportError:
        out["casadi"] = "not installed"
    out["sympy"] = sp.__version__
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=ROOT / "sea.yaml")
    parser.add_argument("--variant", action="append", choices=VARIANTS)
    parser.add_argument("--scalar", action="append", choices=SCALARS)
    parser.add_argument("--target", action="append", choices=TARGETS)
    parser.add_argument("--json", type=Path, help="write all results here")
    parser.add_argument("--keep", type=Path, help="build in this directory and keep it")
    args = parser.parse_args(argv)
    variants = args.variant or list(VARIANTS)
    if "generated" not in variants:
        variants = ["generated", *variants]  # the agreement check needs it
    scalars, targets = args.scalar or list(SCALARS), args.target or list(TARGETS)
    if args.keep:
        args.keep.mkdir(parents=True, exist_ok=True)
        results = run(args.model, variants, scalars, targets, args.keep.resolve())
    else:
        with tempfile.TemporaryDirectory(prefix="ftcgen-stepcost-") as tmp:
            results = run(args.model, variants, scalars, targets, Path(tmp))
    if args.json:
        args.json.write_text(json.dumps(results, indent=1, default=_jsonable))
    return 0


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


if __name__ == "__main__":
    sys.exit(main())
