"""Static analysis of generated C: cppcheck with the MISRA C:2012 addon, and gcc -fanalyzer.

The accepted deviations live in ``docs/misra.md`` (the single source): the first
column of the table under the heading ``## Deviations`` holds the cppcheck id of
each accepted finding, e.g. ``misra-c2012-15.5`` or ``variableScope``.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from ftcgen.codegen.resources import misra_doc
from ftcgen.firmware.toolchain import run

MISRA_DOC = misra_doc()
DEVIATIONS_HEADING = "## Deviations"

# ILP32 like arm-none-eabi, so that essential-type checks see the target's int sizes.
CPPCHECK_FLAGS = ("--addon=misra", "--platform=unix32", "--std=c99", "--language=c", "--quiet",
                  "--enable=warning,style,portability,performance")
TEMPLATE = "{file}\t{line}\t{id}\t{message}"
ANALYZER_FLAGS = ("-std=c99", "-O2", "-fanalyzer", "-Wall", "-Wextra", "-Werror")


class AnalysisError(RuntimeError):
    """The analyser itself failed (e.g. the MISRA addon is not installed)."""


@dataclass(frozen=True)
class Finding:
    file: str
    line: int
    id: str  # cppcheck id: misra-c2012-<rule> or a cppcheck check name
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: [{self.id}] {self.message}"


def run_cppcheck_misra(sources: Sequence[Path], include_dirs: Sequence[Path] = ()) -> list[Finding]:
    """cppcheck + MISRA addon over ``sources`` analysed together (one program).

    Analysing several controllers in one run checks the cross-unit rules too
    (5.6/5.9: unique typedef and internal names in one firmware). System headers
    are not passed: cppcheck models the standard library from its own std.cfg.
    """
    sources = [Path(s) for s in sources]
    dirs = list(dict.fromkeys([*(s.parent for s in sources), *map(Path, include_dirs)]))
    cmd = ["cppcheck", *CPPCHECK_FLAGS, f"--template={TEMPLATE}",
           *(f"-I{d}" for d in dirs), *map(str, sources)]
    proc = run(cmd, check=False, timeout=300)
    if proc.returncode != 0 or "Bailing out" in proc.stderr or "addon" in proc.stdout.lower():
        raise AnalysisError(f"exit {proc.returncode}: {' '.join(cmd)}\n{proc.stdout}{proc.stderr}")
    findings = []
    for line in proc.stderr.splitlines():
        parts = line.split("\t", 3)
        if len(parts) != 4:
            raise AnalysisError(f"unexpected cppcheck output line: {line!r}\n{proc.stderr}")
        file, lineno, ident, message = parts
        findings.append(Finding(file, int(lineno) if lineno.isdigit() else 0, ident, message))
    return findings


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
