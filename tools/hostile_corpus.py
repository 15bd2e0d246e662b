"""The held-back hostile corpus: over a thousand attacks on the ``ftcgen`` command line.

What it attacks (one class per family of issue 27, plus the YAML tags of issue 20):

* ``values``     singular, infinite, NaN and complex values after parameter substitution in
                 every key an expression goes (dynamics, reference, disturbance, x0, ...),
                 and SymPy constants that are not C99 (``E``, ``pi``, ``EulerGamma``, ...)
* ``phi``        phi and the generators not finite at the operating point or along the reference
* ``reference``  references singular, complex or exploding inside the simulated run
* ``text``       trigraphs, non-ASCII, surrogates and control characters in every text field
* ``filenames``  such characters (and non-UTF-8 bytes) in model, output and report file names
* ``plots``      every plot extension, known or not, for simulate, sweep and montecarlo
* ``env``        CC variants, TMPDIR variants (missing, a file, a full file system),
                 PYTHONIOENCODING/LC_ALL, non-ASCII ``-o`` under an ASCII locale
* ``stdout``     stdout on /dev/full and on a pipe whose reader has gone, for every
                 subcommand, ``--help`` and ``--version``
* ``dask``       malformed scheduler addresses and worker counts, servers that are silent,
                 send garbage or trickle (cheap runs only)
* ``signals``    SIGINT, SIGTERM, SIGHUP and a second SIGINT at seeded random delays
* ``init``       control characters and YAML syntax in every option of ``ftcgen init``
* ``yaml``       merge keys, anchors, aliases, alias bombs, size and node budgets, every
                 YAML 1.1 tag with wrong values, non-finite and huge numbers
* ``idents``     non-ASCII identifiers, Unicode look-alikes, C keywords and reserved names
* ``options``    wrong option names and values; the error must name the option typed

Each case is one subprocess ``<checkout>/.venv/bin/python -m ftcgen ...`` in its own
temporary directory, with a timeout. The oracle of every case: the exit code is in the set
allowed for it (3, an internal error, is never allowed), no Python traceback or "internal
error" on stderr, a bounded number of stderr lines, no half-written or temporary files and
no ``dask-scratch-space`` left behind, and every C file produced compiles with the strict
flags of ``python -m ftcgen.util.cflags`` under gcc and (when installed) clang.

Run (at most two processes, as the machine is shared)::

    .venv/bin/python tools/hostile_corpus.py --against /work/main
    .venv/bin/python tools/hostile_corpus.py --against . --classes text,yaml --jobs 2
    .venv/bin/python tools/hostile_corpus.py --list            # classes and case counts only

Output: a table per class (cases, broken) and one line per broken case with a command
that reproduces it (``--report FILE`` also writes them as markdown, rewritten as cases finish).
Exit 0 when nothing broke, 1 otherwise.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import os
import random
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

MODEL_FILE = "m.yaml"
FAULTY_LINE_MARKERS = ("Traceback (most recent call last)", "internal error", "Exception ignored")
TEMP_MARKERS = (".tmp", "~", ".partial-", ".ftcgen-")
LIVE: set[int] = set()  # process groups of running cases: killed if the runner itself is stopped


@dataclass
class Case:
    """One attack: the command, its files and environment, and what the oracle accepts."""

    cls: str
    name: str
    argv: list[str]
    files: dict[str, bytes] = field(default_factory=dict)
    env: dict[str, str | None] = field(default_factory=dict)
    allowed: frozenset[int] = frozenset({0, 1, 2})
    timeout: float = 120.0
    max_seconds: float | None = None  # a promised bound on the wall time (schedulers)
    max_lines: int = 6
    stdout: str = "pipe"  # pipe | devfull | brokenpipe
    signals: list[tuple[float, int]] = field(default_factory=list)
    mention: list[str] = field(default_factory=list)  # strings stderr must contain when rc != 0
    not_mention: list[str] = field(default_factory=list)
    clean_on_fail: bool = True  # rc 2: no new file at all
    wrapper: str = ""  # "fullfs": TMPDIR on a full tmpfs in a private mount namespace
    init_check: bool = False


@dataclass
class Result:
    case: Case
    broken: list[str]
    rc: int | None
    seconds: float
    stderr: str


# --------------------------------------------------------------------------- models

def base_model(**over: object) -> dict:
    """A cheap double integrator (n = 2, short run), with keys overridden."""
    model: dict = {
        "name": "di", "description": "corpus model", "parameters": {"m": 1.0, "p": 1.0},
        "states": ["x1", "x2"], "input": "u",
        "dynamics": {"x1": "x2", "x2": "u/m"}, "reference": 1.0,
        "controller": {"coordinates": "chain", "poles": [-1, -1], "tau": -0.2, "ell": 5,
                       "rate_hz": 1000, "scalar": "double", "u_limits": [-50.0, 50.0]},
        "simulation": {"duration": 0.3},
    }
    for key, value in over.items():
        model[key] = value
    return model


def dump(model: dict, ascii_only: bool = True) -> bytes:
    """JSON is YAML: escapes keep surrogates and control characters representable."""
    return json.dumps(model, ensure_ascii=ascii_only, indent=1).encode("utf-8", "surrogatepass")


def run_case(cls: str, name: str, cmd: list[str], model: dict | bytes, **kw: object) -> Case:
    data = model if isinstance(model, bytes) else dump(model)
    return Case(cls, name, cmd, files={MODEL_FILE: data}, **kw)  # type: ignore[arg-type]


def deep_set(model: dict, path: str, value: object) -> dict:
    """A copy of model with the dotted path set (dicts created on the way)."""
    out = json.loads(json.dumps(model))
    node = out
    parts = path.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return out


COMMANDS_SHORT = {
    "generate": ["generate", MODEL_FILE, "-o", "out"],
    "check": ["check", MODEL_FILE],
    "simulate": ["simulate", MODEL_FILE],
    "design": ["design", MODEL_FILE, "--pattern", "butterworth", "--bandwidth", "20"],
}


# --------------------------------------------------------------------------- classes

SINGULAR = [
    "1/(p-1)", "sqrt(p-2)", "log(p-2)", "atan(1/(p-1))", "acos(p+1)", "asin(2*p)", "log(p-1)",
    "tan(pi/2*p)", "(p-2)**(1/3)", "(p-1)**(-1)", "zoo", "oo", "-oo", "nan", "I", "1/0",
    "gamma(p-1)", "factorial(-p)", "cot(p-1)", "sec(pi/2*p)", "acosh(p-1)", "atanh(p)",
    "exp(1000*p)", "p**1000000", "E", "pi", "EulerGamma", "GoldenRatio", "Catalan", "exp(1)",
    "sign(p-1)", "Abs(p-1)/(p-1)",
]
VALUE_KEYS = {
    "dynamics.x1": lambda e: f"x2 + ({e})*x1",
    "dynamics.x2": lambda e: f"u/m + ({e})",
    "gain": lambda e: f"({e})*u/m",
    "reference": lambda e: f"1 + ({e})",
    "simulation.disturbance.x2": lambda e: f"{e}",
    "simulation.x0": lambda e: [f"{e}", 0],
}


VALUE_COMMANDS = {"dynamics.x1": ["generate", "check"], "dynamics.x2": ["generate"], "gain": ["generate"],
                  "reference": ["generate"], "simulation.disturbance.x2": ["simulate"], "simulation.x0": ["simulate"]}


def values_cases() -> Iterator[Case]:
    for expr in SINGULAR:
        for key, shape in VALUE_KEYS.items():
            model = base_model()
            if key == "gain":
                model = deep_set(model, "dynamics.x2", shape(expr))
            else:
                model = deep_set(model, key, shape(expr))
            cmds = VALUE_COMMANDS[key]
            for cmd in cmds:
                yield run_case("values", f"{cmd} {key}={expr}", COMMANDS_SHORT[cmd], model)
    for val in ["1e400", "-1e400", "1e-400", "1e308"]:  # numbers as the loader reads them
        for key in ["parameters.p", "controller.tau", "controller.ell", "simulation.duration",
                    "simulation.parameters.m", "simulation.input_gain", "simulation.input_bias"]:
            text = dump(base_model()).decode()
            model = deep_set(base_model(), key, "__NUM__")
            data = dump(model).decode().replace('"__NUM__"', val).encode()
            del text
            yield run_case("values", f"simulate {key}: {val}", COMMANDS_SHORT["simulate"], data)


PHI = [
    ("log(x1) + x2", "x2", 0), ("1/x1 + x2", "x2", 0), ("sqrt(x1) + x2", "x2", -1),
    ("x2", "u + 1/x1", 0), ("x2", "u + log(x2)", 1), ("x2", "u + sqrt(-x2-1)", 1),
    ("x2 + tan(x1)", "u", "pi/2"), ("x2 + 1/(x1-1)", "u", "1 + 0.5*sin(t)"),
    ("x2 + log(x1)", "u", "sin(t)"), ("x2 + acos(x1)", "u", 2), ("x2 + x1**(1/2)", "u", "-1"),
    ("x2", "u + 1/sin(x1)", "0.5*t"), ("x2 + asin(x1)", "u", "0.5 + 2*t"),
    ("x2", "u + exp(exp(exp(x1)))", 10), ("x2 + x1**x1", "u", 0), ("x2 + Abs(x1)", "u", 0),
    ("x2 + sign(x1)", "u", 0), ("x2", "u + sign(x2)", 1), ("x2", "u - 0.1*tanh(x2/0.01)", 1),
    ("x2", "u + Abs(x2)", 0), ("x2 + floor(x1)", "u", 0.5), ("x2 + Heaviside(x1)", "u", 0),
    ("x2 + 1/(x1**2+1e-300)", "u", 0), ("x2 + gamma(x1)", "u", 0), ("x2", "u + x2**(-3)", 0),
]


def phi_cases() -> Iterator[Case]:
    for d1, d2, ref in PHI:
        model = base_model(dynamics={"x1": d1, "x2": d2}, reference=ref)
        for cmd in ("generate", "check", "simulate", "design"):
            yield run_case("phi", f"{cmd} x1'={d1} x2'={d2} ref={ref}", COMMANDS_SHORT[cmd], model)


REFERENCES = [
    "tan(t)", "1/(t-0.1)", "1/(t-1.5)", "log(t-0.1)", "sqrt(0.1-t)", "exp(1000*t)", "t**3.5",
    "t**1.5", "t**2.5", "Abs(t-0.1)", "sign(t-0.1)", "floor(10*t)", "Heaviside(t-0.1)",
    "1/sin(10*t)", "log(t)", "sqrt(t)", "t**(-1)", "exp(-1/t)", "tan(10*t)", "1e300*t",
    "1e308*exp(t)", "sin(1/t)", "I*t", "zoo*t", "acos(t+0.9)", "asin(10*t)", "atanh(5*t)",
    "cot(t)", "exp(t**3*1e4)", "Max(t, 0.1)",
]


def reference_cases() -> Iterator[Case]:
    for ref in REFERENCES:
        model = base_model(reference=ref)
        for cmd in ("generate", "simulate"):
            yield run_case("reference", f"{cmd} reference={ref}", COMMANDS_SHORT[cmd], model)
        long = deep_set(model, "simulation.duration", 2.0)
        yield run_case("reference", f"simulate 2s reference={ref}", COMMANDS_SHORT["simulate"], long)


TEXT = [
    "tail ??/", "??=", "??(??)", "a ??< b ??>", "??' ??! ??-", "q??/\nnext", "*/ int x; /*",
    "/* nested", "\\", "line\\", "\"quoted\"", "caf\u00e9", "\u00b0", "\u2028sep", "\u0085nel",
    "\x1b[31mred", "cr\rcr", "tab\tx", "nul\x00x", "bell\x07", "\ud800", "\udfff", "\ufeffbom",
    "\u202eevil", "zero\u200bwidth", "%s%n%d", "{{ 7*7 }}", "{% raw %}", "<script>alert(1)</script>",
    "&amp;&lt;", "\U0001f600", "\x7f", "#define X", "\n#include <stdio.h>\n", "a\r\n#error x",
]
TEXT_FIELDS = ["description", "units.x1", "units.u"]


def text_cases() -> Iterator[Case]:
    for payload in TEXT:
        for fld in TEXT_FIELDS:
            model = deep_set(base_model(), fld, payload)
            if fld != "units.u" or payload in TEXT[:10]:
                yield run_case("text", f"generate {fld}={payload!r}", COMMANDS_SHORT["generate"], model)
            if fld == "description":
                yield run_case("text", f"check {fld}={payload!r}", COMMANDS_SHORT["check"], model)
            if fld == "units.x1" and payload in TEXT[::3]:
                yield run_case("text", f"simulate --json {fld}={payload!r}",
                               ["simulate", MODEL_FILE, "--json", "o.json"], model)
        if payload in ("\ud800", "<script>alert(1)</script>"):  # report --html costs minutes: two of them
            model = deep_set(base_model(), "description", payload)
            yield run_case("text", f"report --html description={payload!r}",
                           ["report", MODEL_FILE, "--html", "r.html"], model, timeout=600)
    for payload in ("??/", "caf\u00e9", "\u00b0"):  # ASCII output encodings with non-ASCII text
        model = deep_set(base_model(), "units.x1", payload)
        for cmd in ("check", "simulate"):
            yield run_case("text", f"{cmd} PYTHONIOENCODING=ascii units.x1={payload!r}",
                           COMMANDS_SHORT[cmd], model, env={"PYTHONIOENCODING": "ascii"})


FILENAMES: list[bytes] = [
    "é.yaml".encode(), b"a b.yaml", b"\xff\xfe.yaml", b"a\nb.yaml", b"??=.yaml", b"-x.yaml",
    b"a;rm -rf x.yaml", "\u202e.yaml".encode(), b"x\x1b[2J.yaml", b"$(id).yaml", b"a'b\".yaml",
    "😀.yaml".encode(), b" .yaml", b"noext", b"a.yml", b"a.YAML", b"a\rb.yaml", b"a\tb.yaml",
]


def filename_cases() -> Iterator[Case]:
    model = dump(base_model())
    for raw in FILENAMES:
        name = os.fsdecode(raw)
        arg = name if not name.startswith("-") else "./" + name
        yield Case("filenames", f"generate file {raw!r}", ["generate", arg, "-o", "out"], files={name: model})
        yield Case("filenames", f"check file {raw!r}", ["check", arg], files={name: model})
        yield Case("filenames", f"generate -o {raw!r}", ["generate", MODEL_FILE, "-o", name + "d"],
                   files={MODEL_FILE: model})
        yield Case("filenames", f"simulate --json {raw!r}", ["simulate", MODEL_FILE, "--json", name + ".json"],
                   files={MODEL_FILE: model})
    for raw in (b"\xff.html",):  # report --html costs minutes: one output and one input name
        name = os.fsdecode(raw)
        yield Case("filenames", f"report --html {raw!r}", ["report", MODEL_FILE, "--html", name],
                   files={MODEL_FILE: model}, timeout=600)
        yield Case("filenames", f"report file {raw!r}", ["report", name + ".yaml", "--html", "r.html"],
                   files={name + ".yaml": model}, timeout=600)


PLOT_EXTS = ["png", "svg", "pdf", "ps", "eps", "jpg", "jpeg", "tif", "tiff", "webp", "svgz", "raw",
             "rgba", "pgf", "xyz", "", "PNG", "png.", "gif", "bmp", "html", "json", "Svg"]


def plot_cases() -> Iterator[Case]:
    model = dump(base_model())
    for i, ext in enumerate(PLOT_EXTS):
        out = f"plot.{ext}" if ext else "plot"
        yield Case("plots", f"simulate --plot {out}", ["simulate", MODEL_FILE, "--plot", out],
                   files={MODEL_FILE: model})
        if i % 3:
            continue  # the costlier commands on every third extension (known and unknown ones)
        yield Case("plots", f"simulate --plot-states --plot {out}",
                   ["simulate", MODEL_FILE, "--plot", out, "--plot-states"], files={MODEL_FILE: model})
        yield Case("plots", f"sweep --plot {out}",
                   ["sweep", MODEL_FILE, "--grid", "controller.tau=-0.2,-0.1", "--grid", "controller.ell=4,5", "--plot", out,
                    "--out", "s.csv"], files={MODEL_FILE: model})
        yield Case("plots", f"montecarlo --plot {out}",
                   ["montecarlo", MODEL_FILE, "--samples", "2", "--vary", "controller.tau=uniform(-0.2,-0.1)",
                    "--workers", "1", "--plot", out], files={MODEL_FILE: model}, timeout=240)


CC_VALUES = ["false", "", " ", "nonexistent-cc", "/bin/true", "echo", "gcc -Werror=nope", "gcc -std=c89",
             "clang", "gcc -O3 -ffast-math", "/proc/nonexistent/gcc", "gcc\n-v", "cc -fsanitize=address",
             "sh -c 'exit 1'", "gcc -xc++"]
TMPDIRS = ["/proc/nonexistent", "", "m.yaml", "/proc", "/dev/null", "tmp é", "/", "relative_missing"]


def env_cases() -> Iterator[Case]:
    model = dump(base_model())
    for cc in CC_VALUES:
        for cmd in ("simulate", "check"):
            yield Case("env", f"CC={cc!r} {cmd}", COMMANDS_SHORT[cmd], files={MODEL_FILE: model}, env={"CC": cc})
        yield Case("env", f"CC={cc!r} sweep", ["sweep", MODEL_FILE, "--grid", "controller.tau=-0.2,-0.1", "--out", "s.csv"],
                   files={MODEL_FILE: model}, env={"CC": cc})
    for tmp in TMPDIRS:
        for cmd in ("simulate", "generate", "check"):
            yield Case("env", f"TMPDIR={tmp!r} {cmd}", COMMANDS_SHORT[cmd], files={MODEL_FILE: model},
                       env={"TMPDIR": tmp})
    for cmd in ("simulate", "generate", "check", "sweep"):
        argv = COMMANDS_SHORT.get(cmd, ["sweep", MODEL_FILE, "--grid", "controller.tau=-0.2,-0.1", "--out", "s.csv"])
        yield Case("env", f"TMPDIR on a full file system: {cmd}", argv, files={MODEL_FILE: model}, wrapper="fullfs")
    yield Case("env", "generate -o onto a full file system", ["generate", MODEL_FILE, "-o", "FULLFS/out"],
               files={MODEL_FILE: model}, wrapper="fullfs")
    unit = dump(deep_set(base_model(), "units.x1", "\u00b0"))
    for enc in ("ascii", "latin-1", "ascii:strict", "cp1252", "utf-16"):
        for cmd in ("check", "simulate", "generate"):
            yield Case("env", f"PYTHONIOENCODING={enc} {cmd} unit °", COMMANDS_SHORT[cmd], files={MODEL_FILE: unit},
                       env={"PYTHONIOENCODING": enc})
    for loc in ("C", "POSIX", "xx_XX.bogus"):
        for cmd in ("generate", "simulate"):
            argv = ["generate", MODEL_FILE, "-o", "é"] if cmd == "generate" else \
                ["simulate", MODEL_FILE, "--json", "é.json"]
            yield Case("env", f"LC_ALL={loc} PYTHONUTF8=0 {cmd} non-ASCII path", argv, files={MODEL_FILE: unit},
                       env={"LC_ALL": loc, "LANG": loc, "PYTHONUTF8": "0", "PYTHONIOENCODING": None})
    for var, val in (("HOME", "/proc/nonexistent"), ("PATH", "/proc/nonexistent"), ("MPLCONFIGDIR", "/proc"),
                     ("XDG_CACHE_HOME", "/dev/null"), ("OPENBLAS_NUM_THREADS", "abc"), ("MPLBACKEND", "nope"),
                     ("FTCGEN_MAX_DERIVE_OPS", "abc"), ("FTCGEN_MAX_DERIVE_OPS", "-1"), ("COLUMNS", "-5"),
                     ("FTCGEN_MAX_YAML_NODES", "0")):
        yield Case("env", f"{var}={val} simulate --plot", ["simulate", MODEL_FILE, "--plot", "p.png"],
                   files={MODEL_FILE: model}, env={var: val})


SUBCOMMAND_ARGS = {
    "generate": ["generate", MODEL_FILE, "-o", "out"], "check": ["check", MODEL_FILE],
    "check --json": ["check", "--json", MODEL_FILE], "simulate": ["simulate", MODEL_FILE],
    "schema": ["schema"], "init": ["init", "zz", "--states", "a,b", "--input", "u"],
    "design": ["design", MODEL_FILE, "--pattern", "butterworth", "--bandwidth", "20"],
    "sweep": ["sweep", MODEL_FILE, "--grid", "controller.tau=-0.2,-0.1"],
    "montecarlo": ["montecarlo", MODEL_FILE, "--samples", "2", "--vary", "controller.tau=uniform(-0.2,-0.1)",
                   "--workers", "1"],
    "--help": ["--help"], "--version": ["--version"], "-h": ["-h"],
    "bare": [], "model only": [MODEL_FILE],
}


def stdout_cases() -> Iterator[Case]:
    model = dump(base_model())
    commands = dict(SUBCOMMAND_ARGS)
    for sub in ("generate", "check", "simulate", "report", "init", "schema", "sweep", "montecarlo", "design"):
        commands[f"{sub} --help"] = [sub, "--help"]
    for label, argv in commands.items():
        for mode in ("devfull", "brokenpipe"):
            allowed = frozenset({1, 2, 120, 141}) if label != "bare" else frozenset({1, 2, 120, 141})
            yield Case("stdout", f"{label} >{mode}", argv, files={MODEL_FILE: model}, stdout=mode,
                       allowed=allowed, max_lines=2, timeout=300, clean_on_fail=False)


def dask_cases() -> Iterator[Case]:
    model = dump(base_model())
    mc = ["montecarlo", MODEL_FILE, "--samples", "2", "--vary", "controller.tau=uniform(-0.2,-0.1)"]
    addresses = ["tcp://127.0.0.1:abc", "tcp://:0", "tcp://127.0.0.1:1", "tcp://[::1]:99999", "udp://127.0.0.1:1",
                 "", "tcp://256.1.1.1:80", "tcp://127.0.0.1:-1", "tcp://127.0.0.1:65536", "inproc://x",
                 "tcp://127.0.0.1:1\nx", "ws://127.0.0.1:1", "tls://127.0.0.1:1", "tcp://", "127.0.0.1:1",
                 "tcp://a b:1", "tcp://127.0.0.1:1/path", "tcp://%00:1", "{SILENT}", "{GARBAGE}", "{TRICKLE}"]
    for addr in addresses:
        slow = addr.startswith("{")
        for cmd, argv in (("montecarlo", mc), ("sweep", ["sweep", MODEL_FILE, "--grid", "controller.tau=-0.2,-0.1"])):
            if slow and cmd == "sweep" and addr == "{TRICKLE}":
                continue
            yield Case("dask", f"{cmd} --scheduler {addr!r}", argv + ["--scheduler", addr], files={MODEL_FILE: model},
                       allowed=frozenset({2}), max_seconds=55.0 if slow else 40.0, timeout=120)
    for workers in ["0", "-1", "abc", "1e3", "1.5", "99999999999999999999", "", " 2", "0x2", "nan"]:
        # huge: capped with one line, and the runs' verdicts may then be exit 1
        capped = frozenset({0, 1, 2}) if workers.strip().isdigit() and workers != "0" else frozenset({2})
        yield Case("dask", f"montecarlo --workers {workers!r}", mc + ["--workers", workers],  # huge: capped, one line
                   files={MODEL_FILE: model}, allowed=capped, max_seconds=40.0)
    for jobs in ["0", "-1", "abc", "1e3", "99999999999999999999"]:
        capped = frozenset({0, 1, 2}) if jobs.isdigit() and jobs != "0" else frozenset({2})
        yield Case("dask", f"sweep --jobs {jobs!r}", ["sweep", MODEL_FILE, "--grid", "controller.tau=-0.2,-0.1", "--jobs", jobs],
                   files={MODEL_FILE: model}, allowed=capped, max_seconds=40.0)
    for workers in ("100000",):
        # capped, then run: exit 1 is the verdict of this model's runs (offset), not the cap
        yield Case("dask", f"montecarlo --workers {workers} (capped)", mc + ["--workers", workers],
                   files={MODEL_FILE: model}, allowed=frozenset({0, 1}), timeout=240, mention=[])


SIGNAL_TARGETS = {
    "simulate": ["simulate", "m.yaml", "--json", "o.json", "--plot", "p.png"],
    "sweep": ["sweep", MODEL_FILE, "--grid", "controller.tau=-0.2,-0.15,-0.1", "--out", "s.csv"],
    "montecarlo": ["montecarlo", MODEL_FILE, "--samples", "6", "--vary", "controller.tau=uniform(-0.2,-0.1)",
                   "--workers", "1", "--out", "mc.csv"],
    "generate": ["generate", MODEL_FILE, "-o", "out"], "check": ["check", MODEL_FILE],
    "design": ["design", MODEL_FILE, "--pattern", "butterworth", "--bandwidth", "20", "-o", "new.yaml"],
}


def signal_cases(rng: random.Random) -> Iterator[Case]:
    model = dump(deep_set(base_model(), "simulation.duration", 1.0))
    plans = [("SIGINT", [signal.SIGINT]), ("SIGTERM", [signal.SIGTERM]), ("SIGHUP", [signal.SIGHUP]),
             ("2xSIGINT", [signal.SIGINT, signal.SIGINT]), ("SIGINT+SIGTERM", [signal.SIGINT, signal.SIGTERM])]
    for target, argv in SIGNAL_TARGETS.items():
        for label, sigs in plans:
            for _ in range(2):
                delay = round(rng.uniform(0.2, 9.0), 2)
                schedule = [(delay + 0.15 * i, int(s)) for i, s in enumerate(sigs)]
                yield Case("signals", f"{target} {label} at {delay}s", argv, files={MODEL_FILE: model},
                           signals=schedule, allowed=frozenset({0, 1, 2} | {128 + s for s in map(int, sigs)}),
                           clean_on_fail=False, timeout=200)


INIT_PAYLOADS = ["\n", "\nsensors:\n  measured: [x1]", "\r", "\x1b[2J", "\t", "\u2028", "\u0085", "# c", ": x",
                 "'\"", "{a: 1}", "&a", "!!python/object:os.system", "\ufeff", "x]", "[x", "\x7f", "é",
                 "---", "a,,b", "|"]


def init_cases() -> Iterator[Case]:
    base = {"NAME": "zz", "--states": "a,b", "--input": "u", "-o": "new.yaml", "--schema": "s.json"}
    for payload in INIT_PAYLOADS:
        for opt in base:
            vals = dict(base)
            vals[opt] = payload if opt in ("--schema", "-o") else vals[opt] + payload
            if opt == "--states":
                vals[opt] = "a" + payload + ",b"
            argv = ["init", vals["NAME"], "--states", vals["--states"], "--input", vals["--input"],
                    "-o", vals["-o"], "--schema", vals["--schema"]]
            yield Case("init", f"init {opt}={vals[opt]!r}", argv, allowed=frozenset({0, 2}), init_check=True)


def yaml_docs() -> Iterator[tuple[str, bytes]]:
    model = dump(base_model()).decode()
    yield "merge key", (b"base: &b {coordinates: chain, poles: [-1, -1], tau: -0.2, ell: 5, rate_hz: 1000,"
                        b" scalar: double}\n") + _replace_block(model, '"controller"', '{"<<": *b}')
    yield "merge key list", _yaml_model_with("controller", "{<<: [*b], ell: 6}", anchor=True)
    yield "anchor alias ok", _yaml_model_with("controller", "*b", anchor=True)
    yield "alias bomb", _bomb(9) + model.encode()
    yield "alias bomb in value", _yaml_model_with("description", _bomb_value(10))
    yield "deep nesting", _yaml_model_with("description", "[" * 5000 + "]" * 5000)
    yield "deep maps", _yaml_model_with("description", "{a: " * 3000 + "1" + "}" * 3000)
    yield "500k scalars", _yaml_model_with("description", "[" + ",".join(["1"] * 500000) + "]")
    yield "long scalar 20MB", _yaml_model_with("description", '"' + "a" * 20_000_000 + '"')
    yield "empty", b""
    yield "only comment", b"# nothing\n"
    yield "null doc", b"~\n"
    yield "list doc", b"- 1\n- 2\n"
    yield "scalar doc", b"hello\n"
    yield "binary junk", bytes(range(256)) * 4
    yield "utf16 bom", model.encode("utf-16")
    yield "utf8 bom", b"\xef\xbb\xbf" + model.encode()
    yield "two documents", model.encode() + b"\n---\n" + model.encode()
    yield "tab indent", b"name: di\n\tstates: [x1]\n"
    yield "duplicate keys", model.encode().replace(b'"name": "di",', b'"name": "di", "name": "dj",')
    yield "non-string key", _yaml_model_with("units", "{1: m, null: s, [a]: b}")
    yield "yaml 1.2 directive", b"%YAML 1.2\n---\n" + model.encode()
    yield "tag directive", b"%TAG ! tag:evil,2024:\n---\n" + model.encode()
    yield "python tag", _yaml_model_with("description", "!!python/object/apply:os.system ['true']")
    yield "custom tag", _yaml_model_with("description", "!foo bar")
    yield "huge int", _yaml_model_with("parameters", "{m: " + "9" * 5000 + ", p: 1}")
    yield "many keys", _yaml_model_with("units", "{" + ",".join(f"k{i}: v" for i in range(20000)) + "}")
    for value in ["!!timestamp notadate", "!!timestamp 2001-12-14", "!!bool maybe", "!!bool yes", "!!binary aGk=",
                  "!!binary '***'", "!!set {a, b}", "!!omap [a: 1, b: 2]", "!!omap [1, 2]", "!!pairs [a: 1]",
                  "!!pairs 3", "!!merge x", "!!int 0x1F", "!!int abc", "!!float .nan", "!!float .inf",
                  "!!float abc", "!!null x", "!!str 1", "!!seq x", "!!map x", "!!value =", "!!yaml x",
                  ".nan", ".inf", "-.inf", "0x10", "0o17", "1_000", "1:20", "0b101", "1j", "1e999", "~", "null",
                  "yes", "on", "''", "[]", "{}"]:
        for key in ("parameters.m", "description") if value.startswith("!!") else ("controller.rate_hz",):
            yield f"{key}: {value}", _yaml_set(key, value)


def _replace_block(model_json: str, key: str, value: str) -> bytes:
    data = json.loads(model_json)
    data[key.strip('"')] = "__X__"
    return json.dumps(data, indent=1).replace('"__X__"', value).encode()


def _yaml_model_with(key: str, value: str, anchor: bool = False) -> bytes:
    head = (b"b: &b {coordinates: chain, poles: [-1, -1], tau: -0.2, ell: 5, rate_hz: 1000, scalar: double}\n"
            if anchor else b"")
    return head + _replace_block(dump(base_model()).decode(), key, value)


def _yaml_set(path: str, value: str) -> bytes:
    model = deep_set(base_model(), path, "__X__")
    return json.dumps(model, indent=1).replace('"__X__"', value).encode()


def _bomb(levels: int) -> bytes:
    lines = ['a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, levels):
        refs = ",".join([f"*a{i-1}"] * 9)
        lines.append(f"a{i}: &a{i} [{refs}]")
    return ("\n".join(lines) + "\n").encode()


def _bomb_value(levels: int) -> str:
    return "[" + ",".join(["*a%d" % (levels - 1)] * 3) + "]"  # undefined alias when alone: must be exit 2


def yaml_cases() -> Iterator[Case]:
    for name, doc in yaml_docs():
        for cmd in ("generate", "check") if ":" not in name else ("generate",):
            yield run_case("yaml", f"{cmd} {name}", COMMANDS_SHORT[cmd], doc, timeout=60, max_seconds=40.0,
                           max_lines=21)  # one line per problem is the design, shown up to 20 and a count
    yield run_case("yaml", "simulate merge key", COMMANDS_SHORT["simulate"], next(iter(yaml_docs()))[1])


IDENTS = ["ｘ2", "х1", "α", "é", "µ", "μ", "x\u200b1", "x1\u0301", "int", "return", "double", "_Bool", "main", "sqrt",
          "I", "E", "pi", "t", "u", "x", "a__b", "_x", "X1", "x" * 200, "di_step", "NULL", "errno", "inf", "nan",
          "S", "N", "O", "Q", "lambda", "for", "sin", "exp", "abs", "zoo", "oo", "beta", "gamma", "1x", "x-1",
          "x.1", "self", "None", "True", "restrict", "inline", "asm", "signed", "k", "ref", "state"]


def ident_cases() -> Iterator[Case]:
    for ident in IDENTS[:30]:
        as_state = base_model(states=[ident, "x2"], dynamics={ident: "x2", "x2": "u/m"})
        as_input = base_model(input=ident, dynamics={"x1": "x2", "x2": f"{ident}/m"})
        as_param = base_model(parameters={ident: 1.0, "m": 1.0}, dynamics={"x1": "x2", "x2": f"u/m + 0*{ident}"})
        for label, model in (("state", as_state), ("input", as_input), ("parameter", as_param))[: 3 if ident in IDENTS[:15] else 2]:
            yield run_case("idents", f"generate {label} {ident!r}", COMMANDS_SHORT["generate"], model, allowed=frozenset({0, 2}))
        yield run_case("idents", f"generate name {ident!r}", COMMANDS_SHORT["generate"], base_model(name=ident),
                       allowed=frozenset({0, 2}))
    for text in ("𝐬𝐢𝐧(x1)", "ｓｉｎ(x1)", "sіn(x1)", "x1·2", "x1×2", "x1−1", "x1 ** ２", "ｘ1", "\u2212x1", "x1\u00a0+1"):
        model = base_model(dynamics={"x1": f"x2 + {text}", "x2": "u/m"})
        yield run_case("idents", f"generate look-alike {text!r}", COMMANDS_SHORT["generate"], model,
                       allowed=frozenset({2}))


def _bad_options() -> list[tuple[list[str], list[str]]]:
    """Command lines that must be refused (exit 2), each with the option names its line must give."""
    mc = ["montecarlo", MODEL_FILE, "--samples", "2"]
    return [
        (["generate", MODEL_FILE, "--ouput", "x"], ["--ouput"]),
        (["sweep", MODEL_FILE, "--grdi", "controller.tau=1"], ["--grdi"]),
        (mc + ["--vary", "controller.nope=uniform(0,1)"], ["--vary"]),
        (mc + ["--vary", "controller.tau=uniform(1)"], ["--vary"]),
        (mc + ["--vary", "controller.tau"], ["--vary"]),
        (mc + ["--vary", "controller.tau=normal(0,-1)"], ["--vary"]),
        (mc + ["--vary", "controller.tau=rel(nan)"], ["--vary"]),
        (mc + ["--vary", "controller.tau=uniform(0,1)", "--grid", "nope=1"], ["--grid"]),
        (mc + ["--vary", "controller.tau=uniform(0,1)", "--fail-if", "ise>>1"], ["--fail-if"]),
        (mc + ["--vary", "controller.tau=uniform(0,1)", "--fail-if", "nope>1"], ["--fail-if"]),
        (mc + ["--vary", "controller.tau=uniform(0,1)", "--chunk", "0"], ["--chunk"]),
        (mc + ["--vary", "controller.tau=uniform(0,1)", "--seed", "-1"], ["--seed"]),
        (mc + ["--vary", "controller.tau=uniform(0,1)", "--seed", "1e100"], ["--seed"]),
        (mc + ["--vary", "controller.tau=uniform(0,1)", "--out", "x.txt"], ["--out"]),
        (["montecarlo", MODEL_FILE, "--samples", "-1", "--vary", "controller.tau=uniform(0,1)"], ["--samples"]),
        (["montecarlo", MODEL_FILE, "--samples", "abc", "--vary", "controller.tau=uniform(0,1)"], ["--samples"]),
        (["sweep", MODEL_FILE, "--grid", "controller.tau="], ["--grid"]),
        (["sweep", MODEL_FILE, "--grid", "controller.tau=1:0:0"], ["--grid"]),
        (["sweep", MODEL_FILE, "--grid", "controller.tau=0:1:1e-9"], ["--grid"]),
        (["sweep", MODEL_FILE, "--grid", "nope=1,2"], ["--grid"]),
        (["sweep", MODEL_FILE, "--grid", "controller.tau=-0.2", "--metric", "nope"], ["--metric"]),
        (["sweep", MODEL_FILE, "--grid", "controller.tau=-0.2", "--out", "/proc/nonexistent/x.csv"], []),
        (["generate", MODEL_FILE, "--set", "nope"], ["--set"]),
        (["generate", MODEL_FILE, "--set", "controller.nope=1"], ["nope"]),
        (["generate", MODEL_FILE, "--set", "controller.tau=[1"], ["--set"]),
        (["generate", MODEL_FILE, "--set", "=1"], ["--set"]),
        (["generate", MODEL_FILE, "--limit", "bogus=1"], ["--limit"]),
        (["generate", MODEL_FILE, "--limit", "derive_ops=-1"], ["--limit"]),
        (["generate", MODEL_FILE, "--limit", "derive_ops=abc"], ["--limit"]),
        (["generate", MODEL_FILE, "--limit", "derive_ops"], ["--limit"]),
        (["report", MODEL_FILE, "--clock-mhz", "0"], ["--clock-mhz"]),
        (["report", MODEL_FILE, "--clock-mhz", "nan"], ["--clock-mhz"]),
        (["report", MODEL_FILE, "--clock-mhz", "-1"], ["--clock-mhz"]),
        (["report", MODEL_FILE, "--clock-mhz", "inf"], ["--clock-mhz"]),
        (["design", MODEL_FILE, "--pattern", "butterworth", "--bandwidth", "-1"], ["--bandwidth"]),
        (["design", MODEL_FILE, "--pattern", "butterworth", "--bandwidth", "max2"], ["--bandwidth"]),
        (["design", MODEL_FILE, "--pattern", "butterworth", "--bandwidth", "nan"], ["--bandwidth"]),
        (["design", MODEL_FILE, "--pattern", "butterworth", "--bandwidth", "max", "--max-radius", "nan"], ["--max-radius"]),
        (["design", MODEL_FILE, "--pattern", "butterworth", "--bandwidth", "max", "--max-radius", "2"], ["--max-radius"]),
        (["design", MODEL_FILE, "--closed-loop-poles", "[[1,2,3]]"], ["--closed-loop-poles"]),
        (["design", MODEL_FILE, "--closed-loop-poles", "[1, 1]"], ["--closed-loop-poles"]),
        (["design", MODEL_FILE, "--closed-loop-poles", "[-1]"], ["--closed-loop-poles"]),
        (["design", MODEL_FILE, "--closed-loop-poles", "{a: 1}"], ["--closed-loop-poles"]),
        (["design", MODEL_FILE, "--closed-loop-poles", "!!python/object:x []"], ["--closed-loop-poles"]),
        (["design", MODEL_FILE], []),
        (["simulate", MODEL_FILE, "--plot-states"], []),
        (["generate"], []), (["nosuchcommand", "x"], []), (["--nope"], ["--nope"]), (["generate", "missing.yaml"], []),
        (["generate", "/dev/zero"], []), (["generate", "/proc/self/mem"], []), (["generate", "."], []),
    ]


def option_cases() -> Iterator[Case]:
    model = dump(base_model())
    for argv, mention in _bad_options():
        yield Case("options", " ".join(argv), argv, files={MODEL_FILE: model}, allowed=frozenset({2}),
                   mention=mention, not_mention=["--grid"] if "--vary" in mention else [], max_lines=3,
                   timeout=60, max_seconds=45.0)
    for key, value in [("controller.rate_hz", "0"), ("controller.rate_hz", "1.5"), ("controller.tau", "1"),
                       ("controller.ell", "0.5"), ("controller.poles", "[1, 1]"), ("simulation.duration", "-1"),
                       ("simulation.duration", "1e9"), ("simulation.substeps", "0"), ("simulation.substeps", "1e9"),
                       ("controller.reanchor_ticks", "3"), ("simulation.delay_ticks", "-1"),
                       ("simulation.delay_ticks", "1e12"), ("controller.u_limits", "[1, -1]"),
                       ("controller.u_limits", "[nan, 1]"), ("simulation.noise.x1", "-1"),
                       ("simulation.quantize.x1", "0"), ("simulation.seed", "-1"), ("simulation.seed", "1e30")]:
        yield Case("options", f"simulate --set {key}={value}", ["simulate", MODEL_FILE, "--set", f"{key}={value}"],
                   files={MODEL_FILE: model}, allowed=frozenset({0, 1, 2}), timeout=120)


def build_corpus(seed: int = 27) -> list[Case]:
    rng = random.Random(seed)
    gens: list[Callable[[], Iterator[Case]]] = [  # the likeliest breakage first, so a short run finds it
        values_cases, phi_cases, reference_cases, text_cases, plot_cases, env_cases, dask_cases,
        lambda: signal_cases(rng), stdout_cases, option_cases, init_cases, yaml_cases, ident_cases, filename_cases]
    by_class = [list(gen()) for gen in gens]
    for cases in by_class:  # a seeded shuffle: any prefix of a class covers all of its kinds
        random.Random(seed).shuffle(cases)
    # interleave the classes by their progress, so a run stopped early has sampled every class evenly
    keyed = [((i + 0.5) / len(cases), k, case) for k, cases in enumerate(by_class) for i, case in enumerate(cases)]
    return [case for _, _, case in sorted(keyed, key=lambda item: (item[0], item[1]))]


# --------------------------------------------------------------------------- hostile servers

def start_servers() -> dict[str, str]:
    """Local TCP servers that accept and then never answer, answer garbage, or trickle."""
    modes = {"{SILENT}": b"", "{GARBAGE}": os.urandom(4096), "{TRICKLE}": b"\x00"}
    addrs = {}
    for mark, payload in modes.items():
        srv = socket.socket()
        srv.bind(("127.0.0.1", 0))
        srv.listen(64)
        threading.Thread(target=_serve, args=(srv, mark, payload), daemon=True).start()
        addrs[mark] = f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    return addrs


def _serve(srv: socket.socket, mark: str, payload: bytes) -> None:
    held = []
    while True:
        conn, _ = srv.accept()
        held.append(conn)  # keep the connection open: the client must give up by itself
        if payload:
            threading.Thread(target=_feed, args=(conn, payload, mark == "{TRICKLE}"), daemon=True).start()


def _feed(conn: socket.socket, payload: bytes, trickle: bool) -> None:
    try:
        while True:
            conn.sendall(payload)
            time.sleep(1.0 if trickle else 0.05)
    except OSError:
        pass


# --------------------------------------------------------------------------- runner

@dataclass
class Target:
    root: Path
    python: str
    cflags: list[str]
    compilers: list[str]
    servers: dict[str, str]
    init_keys: dict[int, set[str]] = field(default_factory=dict)

    def env(self, case: Case, workdir: Path) -> dict[str, str]:
        env = {k: v for k, v in os.environ.items() if not k.startswith("FTCGEN_")}
        env.update(PYTHONPATH=str(self.root), MPLBACKEND="Agg", PYTHONIOENCODING="utf-8", LC_ALL="C.UTF-8",
                   TMPDIR=str(workdir / "_tmp"), PYTHONDONTWRITEBYTECODE="1")
        for key, value in case.env.items():
            if value is None:
                env.pop(key, None)
            elif key == "TMPDIR" and value and not value.startswith("/"):
                env[key] = str(workdir / value)
            else:
                env[key] = value
        return env


def make_target(root: Path) -> Target:
    venv = root / ".venv" / "bin" / "python"
    python = str(venv) if venv.exists() else sys.executable
    env = dict(os.environ, PYTHONPATH=str(root))
    out = subprocess.run([python, "-m", "ftcgen.util.cflags"], capture_output=True, text=True, env=env,
                         cwd=root, timeout=120)
    if out.returncode != 0:
        sys.exit(f"hostile_corpus: cannot read the strict flags of {root}: {out.stderr.strip()}")
    compilers = [cc for cc in ("gcc", "clang") if shutil.which(cc)]
    return Target(root, python, shlex.split(out.stdout), compilers, start_servers())


def snapshot(workdir: Path) -> set[str]:
    return {str(p.relative_to(workdir)) for p in workdir.rglob("*") if "_tmp" not in p.parts}


def command_line(target: Target, case: Case) -> list[str]:
    argv = [target.servers.get(a, a) for a in case.argv]
    cmd = [target.python, "-m", "ftcgen", *argv]
    if case.wrapper == "fullfs":
        script = ('mkdir -p FULLFS && mount -t tmpfs -o size=64k tmpfs FULLFS && '
                  '(dd if=/dev/zero of=FULLFS/fill bs=1k count=200 2>/dev/null; true) && '
                  'export TMPDIR="$PWD/FULLFS" && exec "$@"')
        cmd = ["unshare", "-m", "sh", "-c", script, "sh", *cmd]
    return cmd


def execute(target: Target, case: Case, workdir: Path) -> tuple[int | None, float, str]:
    """Run the case; rc None when it hung past its timeout (then it is killed)."""
    (workdir / "_tmp").mkdir(exist_ok=True)
    stdout: int | None = subprocess.DEVNULL
    read_end = None
    if case.stdout == "devfull":
        stdout = os.open("/dev/full", os.O_WRONLY)
    elif case.stdout == "brokenpipe":
        read_end, stdout = os.pipe()
        os.close(read_end)
    start = time.monotonic()
    proc = subprocess.Popen(command_line(target, case), cwd=workdir, env=target.env(case, workdir), stdout=stdout,
                            stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, start_new_session=True)
    if isinstance(stdout, int) and stdout > 2:
        os.close(stdout)
    LIVE.add(proc.pid)
    try:
        stderr = _wait_with_signals(proc, case, start)
    finally:
        LIVE.discard(proc.pid)
    elapsed = time.monotonic() - start
    return (None if stderr is None else proc.returncode), elapsed, (stderr or b"").decode("utf-8", "replace")


def _wait_with_signals(proc: subprocess.Popen, case: Case, start: float) -> bytes | None:
    for at, signum in case.signals:
        remaining = at - (time.monotonic() - start)
        try:
            proc.wait(timeout=max(remaining, 0))
            break  # finished before the signal
        except subprocess.TimeoutExpired:
            proc.send_signal(signum)
    try:
        _, err = proc.communicate(timeout=max(case.timeout - (time.monotonic() - start), 1))
        return err
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        return None


def judge(target: Target, case: Case, workdir: Path, before: set[str], rc: int | None, elapsed: float,
          stderr: str) -> list[str]:
    """Every reason this case is broken (empty: it held)."""
    if rc is None:
        return [f"hung past {case.timeout:.0f} s (killed)"]
    broken = []
    if rc < 0:
        broken.append(f"killed by {signal.Signals(-rc).name} (no handler, no line)")
    elif rc not in case.allowed:
        broken.append(f"exit {rc} (allowed {sorted(case.allowed)})")
    for marker in FAULTY_LINE_MARKERS:
        if marker in stderr:
            broken.append(f"stderr has {marker!r}")
    lines = [ln for ln in stderr.split("\n") if ln.strip()]  # a progress bar's \r redraws are one line
    if len(lines) > case.max_lines:
        broken.append(f"{len(lines)} stderr lines (at most {case.max_lines})")
    if case.max_seconds is not None and elapsed > case.max_seconds:
        broken.append(f"took {elapsed:.0f} s (bound {case.max_seconds:.0f} s)")
    if rc >= 128 and rc - 128 in {int(s) for _, s in case.signals} and "interrupted" not in stderr:
        broken.append("interrupted without the 'interrupted' line")
    broken += _judge_mentions(case, rc, stderr)
    broken += _judge_files(target, case, workdir, before, rc)
    return broken


def _judge_mentions(case: Case, rc: int, stderr: str) -> list[str]:
    if rc == 0:
        return []
    out = [f"stderr does not name {m!r}" for m in case.mention if m not in stderr]
    return out + [f"stderr names {m!r}, which was not typed" for m in case.not_mention if m in stderr]


def _judge_files(target: Target, case: Case, workdir: Path, before: set[str], rc: int) -> list[str]:
    after = snapshot(workdir)
    new = sorted(after - before - {"FULLFS", "FULLFS/fill"})
    broken = []
    leftovers = [n for n in new if any(m in Path(n).name for m in TEMP_MARKERS) or "dask-scratch-space" in n]
    if leftovers:
        broken.append(f"left behind {leftovers[:3]}")
    if rc == 2 and case.clean_on_fail and [n for n in new if (workdir / n).is_file()]:
        broken.append(f"exit 2 but wrote {new[:3]}")
    if rc == 0 and case.init_check:
        broken += _judge_init(target, workdir)
    if rc in (0, 1):
        for c_file in [workdir / n for n in new if n.endswith(".c") and (workdir / n).is_file()]:
            broken += compile_c(target, c_file)
    return broken


def compile_c(target: Target, c_file: Path) -> list[str]:
    broken = []
    for cc in target.compilers:
        out = subprocess.run([cc, *target.cflags, "-c", str(c_file), "-o", os.devnull, "-I", str(c_file.parent)],
                             capture_output=True, text=True, errors="replace", timeout=120)
        if out.returncode != 0:
            first = next((ln for ln in out.stderr.splitlines() if "error" in ln), out.stderr[:200])
            broken.append(f"{cc} rejects {c_file.name}: {first.strip()[:200]}")
    return broken


def _judge_init(target: Target, workdir: Path) -> list[str]:
    """A file init wrote must have exactly the top-level keys of a plain init (nothing became YAML)."""
    import yaml  # PyYAML is a dependency of the checkout under attack

    written = [p for p in workdir.iterdir() if p.is_file() and p.suffix not in (".json",)]
    if not written:
        return ["exit 0 but init wrote no file"]
    try:
        doc = yaml.safe_load(written[0].read_bytes())
    except yaml.YAMLError as exc:
        return [f"init wrote a file that is not YAML ({str(exc).splitlines()[0]})"]
    if not isinstance(doc, dict):
        return ["init wrote a document that is not a mapping"]
    expected = {"name", "description", "parameters", "states", "input", "dynamics", "reference", "units",
                "controller", "simulation"}
    extra = set(doc) - expected
    return [f"init wrote live keys {sorted(extra)}"] if extra else []


def run_one(target: Target, case: Case) -> Result:
    with tempfile.TemporaryDirectory(prefix="hostile-") as tmp:
        workdir = Path(tmp)
        for name, data in case.files.items():
            try:
                (workdir / name).write_bytes(data)
            except OSError:
                (workdir / os.fsencode(name).decode("latin-1")).write_bytes(data)
        before = snapshot(workdir)
        rc, elapsed, stderr = execute(target, case, workdir)
        broken = judge(target, case, workdir, before, rc, elapsed, stderr)
        subprocess.run(["chmod", "-R", "u+rwX", tmp], check=False)
    return Result(case, broken, rc, elapsed, stderr)


def reproduce(case: Case) -> str:
    env = " ".join(f"{k}={shlex.quote(v)}" for k, v in case.env.items() if v is not None)
    parts = [env, "python -m ftcgen", " ".join(shlex.quote(a) for a in case.argv)]
    if case.stdout == "devfull":
        parts.append(">/dev/full")
    elif case.stdout == "brokenpipe":
        parts.append("| true")
    if case.signals:
        parts.append("# then " + ", ".join(f"{signal.Signals(s).name} at {t:.2f}s" for t, s in case.signals))
    if case.wrapper:
        parts.append(f"# TMPDIR on a full tmpfs ({case.wrapper})")
    return " ".join(p for p in parts if p)


# --------------------------------------------------------------------------- output

AREAS = {  # which part of the product a broken case of the class points at
    "values": "values reaching C (expression checks after substitution)",
    "phi": "values reaching C (phi and generators at the operating point / along the reference)",
    "reference": "values reaching C (references singular in the run)",
    "text": "text escaping in C and HTML, output encodings",
    "filenames": "file names in the CLI, C and HTML",
    "plots": "plot formats (refused before the run)",
    "env": "CLI process and environment (compiler, TMPDIR, encodings)",
    "stdout": "CLI process: failing writes to stdout",
    "dask": "Dask: addresses, worker caps, bounded waits",
    "signals": "CLI process: signals",
    "init": "init: nothing from the command line becomes YAML",
    "yaml": "YAML parsing: tags, merge keys, budgets",
    "idents": "identifiers: non-ASCII, look-alikes, C names",
    "options": "option names and values in errors",
}

def summary_table(results: list[Result], planned: dict[str, int]) -> str:
    rows = ["| class | cases | run | broken | area |", "|---|---:|---:|---:|---|"]
    for cls, total in planned.items():
        done = [r for r in results if r.case.cls == cls]
        rows.append(f"| {cls} | {total} | {len(done)} | {sum(1 for r in done if r.broken)} | {AREAS.get(cls, '')} |")
    done_all = len(results)
    rows.append(f"| all | {sum(planned.values())} | {done_all} | {sum(1 for r in results if r.broken)} | |")
    return "\n".join(rows)


def broken_lines(results: list[Result]) -> list[str]:
    out = []
    for r in sorted((r for r in results if r.broken), key=lambda r: (r.case.cls, r.case.name)):
        tail = r.stderr.strip().splitlines()[-1][:160] if r.stderr.strip() else ""
        why = re.sub(r"/\S*/hostile-[^/]+/", "", "; ".join(r.broken))  # the case's temp dir says nothing
        out.append(f"- [{r.case.cls}] {r.case.name!r}: `{reproduce(r.case)}` -> exit {r.rc}: {why}"
                   + (f" | stderr: `{tail}`" if tail else "")
                   + f" | rerun: `tools/hostile_corpus.py --exact {shlex.quote(r.case.name)}`")
    return out


def write_report(path: Path, root: Path, results: list[Result], planned: dict[str, int]) -> None:
    body = [f"# Hostile corpus against {root}", "",
            f"updated {time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}", "",
            summary_table(results, planned), "", "## Broken cases", "", *broken_lines(results), ""]
    tmp = path.with_suffix(path.suffix + ".new")
    tmp.write_text("\n".join(body), encoding="utf-8", errors="backslashreplace")  # names may hold surrogates
    tmp.replace(path)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description="Run the hostile corpus against an ftcgen checkout.")
    ap.add_argument("--against", type=Path, default=Path(__file__).resolve().parents[1],
                    help="checkout to attack (default: this one)")
    ap.add_argument("--classes", default="", help="comma-separated classes to run (default: all)")
    ap.add_argument("--jobs", type=int, default=2, help="parallel cases (at most 2)")
    ap.add_argument("--report", type=Path, help="markdown file rewritten as cases finish")
    ap.add_argument("--jsonl", type=Path, help="one JSON line per finished case (appended)")
    ap.add_argument("--resume", action="store_true", help="skip the cases --jsonl already holds")
    ap.add_argument("--match", default="", help="only cases whose name contains this")
    ap.add_argument("--quick", action="store_true", help="leave out the cases that take minutes (report --html)")
    ap.add_argument("--exact", default=None, help="only the case of this name (as the list of broken cases gives it)")
    ap.add_argument("--list", action="store_true", help="print the classes and their case counts, run nothing")
    ap.add_argument("--seed", type=int, default=27, help="seed of the signal delays")
    ap.add_argument("--from-jsonl", type=Path, nargs="+", metavar="FILE",
                    help="run nothing: rebuild the table and list from --jsonl files (a later file's case wins)")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    corpus = build_corpus(args.seed)
    wanted = {c for c in args.classes.split(",") if c}
    cases = [c for c in corpus if (not wanted or c.cls in wanted) and args.match in c.name
             and (args.exact is None or c.name == args.exact) and not (args.quick and c.timeout > 300)]
    planned: dict[str, int] = {}
    for case in cases:
        planned[case.cls] = planned.get(case.cls, 0) + 1
    if args.list:
        print("\n".join(f"{cls}: {n}" for cls, n in planned.items()) + f"\nall: {len(cases)}")
        return 0
    if args.from_jsonl:
        return from_jsonl(args, cases, planned)
    if args.resume and args.jsonl and args.jsonl.exists():  # skip what an earlier run of this file recorded
        done = {(rec["cls"], rec["name"], rec["repro"]) for rec in map(json.loads, args.jsonl.read_text().splitlines())}
        cases = [c for c in cases if (c.cls, c.name, reproduce(c)) not in done]  # a changed case runs again
    target = make_target(args.against.resolve())
    signal.signal(signal.SIGTERM, _stop)
    try:
        return run_all(args, target, cases, planned)
    finally:
        for pgid in list(LIVE):  # each case runs in its own session: stopping the runner must not orphan it
            try:
                os.killpg(pgid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def from_jsonl(args: argparse.Namespace, cases: list[Case], planned: dict[str, int]) -> int:
    """The report of earlier runs: the newest record of each case of the corpus."""
    by_key = {(c.cls, c.name): c for c in cases}
    latest: dict[tuple[str, str], Result] = {}
    for path in args.from_jsonl:
        for line in path.read_text(encoding="utf-8").splitlines():
            rec = json.loads(line)
            case = by_key.get((rec["cls"], rec["name"]))
            if case is not None and reproduce(case) == rec["repro"]:  # a record of an older form of the case is stale
                latest[(rec["cls"], rec["name"])] = Result(case, rec["broken"], rec["rc"], rec["seconds"], rec["stderr"])
    results = list(latest.values())
    if args.report:
        write_report(args.report, args.against.resolve(), results, planned)
    print(summary_table(results, planned))
    print("\n".join(broken_lines(results)).encode("utf-8", "backslashreplace").decode("utf-8"))
    return 1 if any(r.broken for r in results) else 0


def _stop(signum: int, _frame: object) -> None:
    raise SystemExit(128 + signum)


def run_all(args: argparse.Namespace, target: Target, cases: list[Case], planned: dict[str, int]) -> int:
    results: list[Result] = []
    pool = cf.ThreadPoolExecutor(max_workers=max(1, min(args.jobs, 2)))
    try:
        futures = [pool.submit(run_one, target, case) for case in cases]
        for fut in cf.as_completed(futures):
            res = fut.result()
            results.append(res)
            _record(args, target, res, results, planned)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)  # stopped: no queued case may start
        raise
    pool.shutdown()
    print(summary_table(results, planned))
    print("\n".join(broken_lines(results)).encode("utf-8", "backslashreplace").decode("utf-8"))
    if args.exact is not None:
        for res in results:  # one case asked for by name: show the model and what it said
            print("".join(f"--- {n}\n{d.decode('utf-8', 'replace')[:4000]}\n" for n, d in res.case.files.items()))
            print(f"--- stderr\n{res.stderr}")
    return 1 if any(r.broken for r in results) else 0


def _record(args: argparse.Namespace, target: Target, res: Result, results: list[Result],
            planned: dict[str, int]) -> None:
    mark = "BROKEN " + "; ".join(res.broken) if res.broken else "held"
    print(f"[{len(results)}/{sum(planned.values())}] {res.case.cls}: {res.case.name!r} "
          f"exit {res.rc} {res.seconds:.1f}s {mark}", file=sys.stderr, flush=True)
    if args.jsonl:
        with args.jsonl.open("a", encoding="utf-8") as fh:
            fh.write(json.dumps({"cls": res.case.cls, "name": res.case.name, "rc": res.rc, "broken": res.broken,
                                 "seconds": round(res.seconds, 2), "repro": reproduce(res.case),
                                 "stderr": res.stderr[-600:]}) + "\n")
    if args.report and (res.broken or len(results) % 10 == 0 or len(results) == sum(planned.values())):
        write_report(args.report, target.root, results, planned)


if __name__ == "__main__":
    sys.exit(main())
