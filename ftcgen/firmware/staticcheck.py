"""Static analysis of generated C: cppcheck with the MISRA C:2012 addon, and gcc -fanalyzer.

The accepted deviations live in ``docs/misra.md`` (the single source): the first
column of the table under the heading ``## Deviations`` holds the cppcheck id of
each accepted finding, e.g. ``misra-c2012-15.5`` or ``variableScope``.

cppcheck can skip code silently: it reads no system headers, so a ``#if`` on a
``<float.h>`` macro is false and an ``#error`` behind it ends the configuration with
no finding at all (the fast power's binary32 guard did exactly that). Every run
therefore (1) defines the target's values of the standard macros the sources test
in ``#if`` (``TARGET_MACROS``), (2) checks in cppcheck's dump that every function
the source defines was tokenised, and (3) appends a probe function that breaks
rule 14.4 to a copy of each source and requires that finding at the probe's line:
a configuration that was not analysed to its end raises ``AnalysisError``.
"""

from __future__ import annotations

import os
import re
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from ftcgen.util.resources import misra_doc
from ftcgen.util.writer import write_scratch
from ftcgen.firmware.toolchain import run

MISRA_DOC = misra_doc()
DEVIATIONS_HEADING = "## Deviations"

# ILP32 like arm-none-eabi, so that essential-type checks see the target's int sizes.
CPPCHECK_FLAGS = ("--addon=misra", "--dump", "--platform=unix32", "--std=c99", "--language=c", "--quiet",
                  "--enable=warning,style,portability,performance")
TEMPLATE = "{file}\t{line}\t{id}\t{message}"
ANALYZER_FLAGS = ("-std=c99", "-O2", "-fanalyzer", "-Wall", "-Wextra", "-Werror")

# <float.h> (and friends) on the target, IEEE-754 binary32/binary64 as on Cortex-M4F with
# newlib and on x86-64: the values a compiler sees in #if, which cppcheck does not.
TARGET_MACROS = {
    "FLT_RADIX": "2", "FLT_MANT_DIG": "24", "FLT_MAX_EXP": "128", "FLT_MIN_EXP": "(-125)",
    "DBL_MANT_DIG": "53", "DBL_MAX_EXP": "1024", "DBL_MIN_EXP": "(-1021)", "FLT_EVAL_METHOD": "0",
    "CHAR_BIT": "8", "UINT32_MAX": "4294967295u",
}
# Always at least one -D: cppcheck then analyses exactly that configuration (the compiler's),
# instead of guessing combinations of the #ifdef'd macros.
BASE_DEFINES = ("__STDC_VERSION__=199901L",)
PROBE_RULE = "misra-c2012-14.4"


def _probe(stem: str) -> str:
    name = re.sub(r"\W", "_", stem) + "_misra_probe"
    return (f"\n/* ftcgen static-analysis probe: {PROBE_RULE} must be reported below. */\n"
            f"static int {name}(int a);\nstatic int {name}(int a)\n{{\n    int b = a;\n"
            f"    if (b) {{\n        b = 2;\n    }}\n    return b;\n}}\n")


class AnalysisError(RuntimeError):
    """The analyser failed, or did not analyse all of a source (see the module docstring)."""


@dataclass(frozen=True)
class Finding:
    file: str
    line: int
    id: str  # cppcheck id: misra-c2012-<rule> or a cppcheck check name
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: [{self.id}] {self.message}"


@dataclass
class Analysis:
    """One cppcheck run: the findings and what cppcheck provably analysed."""

    findings: list[Finding]
    defines: list[str]                                                  # -D given to cppcheck
    functions: dict[str, list[str]] = field(default_factory=dict)      # source -> functions tokenised
    tokens: dict[str, int] = field(default_factory=dict)               # source -> tokens in the dump


# ----------------------------------------------------------------- C scanning

def _strip(text: str) -> str:
    """C text with comments, string/char literals and preprocessor lines blanked (lines kept)."""
    text = re.sub(r"/\*.*?\*/", lambda m: re.sub(r"[^\n]", " ", m.group()), text, flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    text = re.sub(r'"(?:\\.|[^"\\\n])*"' + r"|'(?:\\.|[^'\\\n])*'", '""', text)
    return re.sub(r"^[ \t]*#[^\n]*(?:\\\n[^\n]*)*", "", text, flags=re.M)


def defined_functions(text: str) -> list[str]:
    """Names of the functions a C source defines at file scope, in order."""
    code = _strip(text)
    names, depth, i = [], 0, 0
    ident = re.compile(r"[A-Za-z_]\w*")
    while i < len(code):
        ch = code[i]
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        elif depth == 0 and (m := ident.match(code, i)) and (i == 0 or not (code[i - 1].isalnum() or code[i - 1] == "_")):
            j = m.end()
            while j < len(code) and code[j].isspace():
                j += 1
            if j < len(code) and code[j] == "(":
                level, k = 0, j
                while k < len(code):
                    level += {"(": 1, ")": -1}.get(code[k], 0)
                    if level == 0:
                        break
                    k += 1
                rest = code[k + 1:].lstrip()
                if rest.startswith("{"):
                    names.append(m.group())
                i = k + 1
                continue
            i = m.end()
            continue
        i += 1
    return names


def preprocessor_defines(texts: Sequence[str]) -> list[str]:
    """``NAME=value`` for each macro of TARGET_MACROS that some text tests in ``#if``/``#elif``."""
    used: set[str] = set()
    for text in texts:
        for line in re.findall(r"^[ \t]*#[ \t]*(?:el)?if\b([^\n]*)", text, flags=re.M):
            used |= set(re.findall(r"[A-Za-z_]\w*", line))
    return [f"{name}={TARGET_MACROS[name]}" for name in sorted(used & TARGET_MACROS.keys())]


def _dump_coverage(dump: Path) -> tuple[list[str], int]:
    """Function scopes and token count over all configurations of a cppcheck dump file."""
    if not dump.is_file():
        return [], 0
    root = ET.parse(dump).getroot()
    funcs = [s.get("className", "") for s in root.iter("scope") if s.get("type") == "Function"]
    return funcs, sum(1 for _ in root.iter("token"))


# ------------------------------------------------------------------ cppcheck

def analyse(sources: Sequence[Path], include_dirs: Sequence[Path] = (), *,
            defines: Sequence[str] | None = None, probe: bool = True) -> Analysis:
    """cppcheck + MISRA addon over ``sources`` analysed together (one program), with coverage checks.

    Analysing several controllers in one run checks the cross-unit rules too
    (5.6/5.9: unique typedef and internal names in one firmware). System headers
    are not passed: cppcheck models the standard library from its own std.cfg.
    ``defines`` (default: ``preprocessor_defines`` of the sources) come after BASE_DEFINES. With ``probe``
    each source is analysed as a copy with the probe appended; findings at the
    probe's lines are checked and dropped, the others keep the original path.
    """
    sources = [Path(s) for s in sources]
    texts = [s.read_text(encoding="utf-8") for s in sources]
    defines = [*BASE_DEFINES, *(preprocessor_defines(texts) if defines is None else defines)]
    dirs = list(dict.fromkeys([*(s.parent for s in sources), *map(Path, include_dirs)]))
    with tempfile.TemporaryDirectory(prefix="ftcgen-cppcheck-") as tmp:
        copies, probe_line = [], {}
        for i, (src, text) in enumerate(zip(sources, texts)):
            copy = Path(tmp) / str(i) / src.name
            if probe:
                text = text.rstrip("\n") + "\n"
                probe_line[str(copy)] = (text.count("\n") + 1, str(src))
                text += _probe(src.stem)
            write_scratch(copy.parent, {copy.name: text})  # emitted C, copied: through the one writer
            copies.append(copy)
        cmd = ["cppcheck", *CPPCHECK_FLAGS, f"--template={TEMPLATE}", *(f"-D{d}" for d in defines),
               *(f"-I{d}" for d in dirs), *map(str, copies)]
        proc = run(cmd, check=False, timeout=300)
        if proc.returncode != 0 or "Bailing out" in proc.stderr or "addon" in proc.stdout.lower():
            raise AnalysisError(f"exit {proc.returncode}: {' '.join(cmd)}\n{proc.stdout}{proc.stderr}")
        result = Analysis([], defines)
        probed: set[str] = set()
        for line in proc.stderr.splitlines():
            parts = line.split("\t", 3)
            if len(parts) != 4:
                raise AnalysisError(f"unexpected cppcheck output line: {line!r}\n{proc.stderr}")
            file, lineno, ident, message = parts
            number = int(lineno) if lineno.isdigit() else 0
            if file in probe_line:
                start, original = probe_line[file]
                if number >= start:
                    if ident == PROBE_RULE:
                        probed.add(file)
                    continue
                file = original
            result.findings.append(Finding(file, number, ident, message))
        for copy, src, text in zip(copies, sources, texts):
            funcs, tokens = _dump_coverage(copy.with_name(copy.name + ".dump"))
            missing = [f for f in defined_functions(text) if f not in funcs]
            result.functions[str(src)], result.tokens[str(src)] = funcs, tokens
            if tokens == 0 or missing or (probe and str(copy) not in probed):
                why = ("no tokens" if tokens == 0 else f"functions not analysed: {missing}" if missing
                       else f"the probe's {PROBE_RULE} was not reported")
                raise AnalysisError(f"cppcheck did not analyse all of {src} (defines {defines}): {why}\n"
                                    f"{' '.join(cmd)}\n{proc.stdout}{proc.stderr}")
    return result


def run_cppcheck_misra(sources: Sequence[Path], include_dirs: Sequence[Path] = (), *,
                       defines: Sequence[str] | None = None, probe: bool = True) -> list[Finding]:
    """The findings of ``analyse`` (which raises when a source was not analysed)."""
    return analyse(sources, include_dirs, defines=defines, probe=probe).findings


def run_analyzer(source: Path, cc: str | None = None, extra_flags: Sequence[str] = ()) -> list[str]:
    """gcc -fanalyzer diagnostics for ``source`` (empty when clean)."""
    source = Path(source)
    cmd = [cc or os.environ.get("CC", "gcc"), *ANALYZER_FLAGS, *extra_flags, f"-I{source.parent}",
           "-c", str(source), "-o", os.devnull]
    proc = run(cmd, check=False, timeout=300)
    diagnostics = [line for line in proc.stderr.splitlines() if line.strip()]
    if proc.returncode != 0 and not diagnostics:
        diagnostics = [f"exit {proc.returncode}: {' '.join(cmd)}"]
    return diagnostics


def documented_deviations(doc: Path = MISRA_DOC) -> dict[str, str]:
    """id -> row text of the deviation table in ``docs/misra.md``."""
    rows: dict[str, str] = {}
    in_section = False
    for line in Path(doc).read_text(encoding="utf-8").splitlines():
        if line.startswith("## "):
            in_section = line.strip() == DEVIATIONS_HEADING
            continue
        if not in_section or not line.startswith("|"):
            continue
        cell = line.split("|")[1].strip().strip("`")
        if not cell or set(cell) <= set("-: ") or cell.lower() == "id":
            continue
        if not re.fullmatch(r"misra-c2012-\d+\.\d+|[A-Za-z][A-Za-z0-9_]*", cell):
            raise ValueError(f"{doc}: bad deviation id {cell!r}")
        rows[cell] = line
    if not rows:
        raise ValueError(f"{doc}: no table under {DEVIATIONS_HEADING!r}")
    return rows


def undocumented(findings: Sequence[Finding], allowed: Sequence[str] | dict[str, str]) -> list[Finding]:
    """The findings whose id is not an accepted deviation."""
    return [f for f in findings if f.id not in allowed]
