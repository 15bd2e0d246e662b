"""Every code block of README.md and docs/ runs or is checked by its language.

A block's info string is its language and, optionally, one marker in braces:

- ``python``: executed (in a fresh temporary directory holding the repository's files);
- ``yaml``: parsed; a model (it has ``states``) must load with ``ftcgen.loads``, and a fragment
  must load once put in place of the same top-level keys of ``sea.yaml``, or, marked
  ``{merge: FILE}``, of FILE in the page's working directory (written back, for the blocks after it);
- ``c``: compiled with the strict flags against the header generated from ``sea.yaml``;
  ``{summary}`` (an abridged listing of the header) instead has every ``sea_``/``SEA_`` name in it
  declared by that header;
- ``cmake`` / ``make``: built into a program that links the generated controller;
- ``sh`` / ``console``: run with bash (exit 0, or 1 for a verdict; never 2 or 3), in order, in one working directory per page (so a later block
  sees the files an earlier one wrote); ``{synopsis}`` (a usage listing with ``[optional]`` parts)
  instead has every ``--option`` it names in that subcommand's ``--help``;
- ``text``: ``{illustrative}``, an example of output or layout, not compared;
- any language, ``{no-run: why}``: not run, for a reason that must be given; at most a few.

Indented blocks and blocks without a language fail. Directive blocks (``{toctree}``,
``{literalinclude}``, ...) are Sphinx's, checked by the build in tests/test_docs.py.

To stay fast the pages' commands run on a copy of sea.yaml whose simulation lasts
``SHORT_RUN`` s instead of 4 s and with ``--samples N`` capped at ``MAX_SAMPLES``; otherwise
they run as printed.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
from markdown_it import MarkdownIt

import ftcgen
from ftcgen.util.cflags import STRICT_FLAGS

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted(p for p in (ROOT / "docs").rglob("*.md")  # not _build/, _generated/
                                     if not any(part.startswith("_") for part in p.relative_to(ROOT / "docs").parts))]
SHORT_RUN = 0.3
MAX_SAMPLES = 8
MAX_NO_RUN = 4
BIN = Path(sys.executable).parent


@dataclass(frozen=True)
class Block:
    page: Path
    line: int
    language: str
    marker: str  # "" or the text inside the braces
    text: str

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def _parse_info(info: str) -> tuple[str, str]:
    language, _, rest = info.strip().partition(" ")
    rest = rest.strip()
    if rest and not (rest.startswith("{") and rest.endswith("}")):
        raise AssertionError(f"info string {info!r}: the marker goes in braces")
    return language, rest[1:-1].strip()


def blocks(page: Path) -> list[Block]:
    """Every code block of a page, Sphinx directives left out; an indented block has language ''."""
    found = []
    for token in MarkdownIt("commonmark").parse(page.read_text(encoding="utf-8")):
        if token.type not in ("fence", "code_block") or token.info.startswith("{"):
            continue
        language, marker = _parse_info(token.info) if token.type == "fence" else ("", "")
        found.append(Block(page, token.map[0] + 1 if token.map else 0, language, marker, token.content))
    return found


ALL = [b for page in PAGES for b in blocks(page)]


def test_every_block_names_a_known_language() -> None:
    known = {"python", "yaml", "c", "cmake", "make", "sh", "console", "text"}
    unknown = [f"{b.where}: {b.language or 'no language (indented or bare fence)'}" for b in ALL
               if b.language not in known]
    assert not unknown, f"blocks this test cannot run or check: {unknown}"
    assert len(ALL) > 30  # the pages were read


def test_few_blocks_are_not_run_and_each_says_why() -> None:
    skipped = [b for b in ALL if b.marker.startswith("no-run")]
    assert all(len(b.marker.partition(":")[2].strip()) > 15 for b in skipped), [b.where for b in skipped]
    assert len(skipped) <= MAX_NO_RUN, [b.where for b in skipped]
    text = [b for b in ALL if b.language == "text"]
    assert all(b.marker == "illustrative" for b in text), [b.where for b in text if b.marker != "illustrative"]


def _workdir(tmp: Path) -> Path:
    """The repository's model files, sea.yaml's run shortened, and its generated C, in ``tmp``."""
    sea = (ROOT / "sea.yaml").read_text(encoding="utf-8")
    short = re.sub(r"(?m)^(  duration: )4\.0", rf"\g<1>{SHORT_RUN}", sea)
    assert short != sea  # the run really was shortened
    (tmp / "sea.yaml").write_text(short, encoding="utf-8")
    shutil.copytree(ROOT / "examples", tmp / "examples", ignore=shutil.ignore_patterns("__pycache__"))
    ftcgen.generate(ftcgen.load(tmp / "sea.yaml"), tmp / "generated")
    return tmp


def _env(cwd: Path) -> dict[str, str]:
    """``ftcgen`` on PATH is ``python -m ftcgen`` of this tree (an installed entry point may be another's)."""
    shim = cwd / ".bin"
    if not (shim / "ftcgen").is_file():
        shim.mkdir(exist_ok=True)
        (shim / "ftcgen").write_text(f'#!/bin/sh\nexec "{sys.executable}" -m ftcgen "$@"\n', encoding="utf-8")
        (shim / "ftcgen").chmod(0o755)
    return {**os.environ, "PATH": os.pathsep.join([str(shim), str(BIN), os.environ["PATH"]]), "PYTHONPATH": str(ROOT),
            "MPLBACKEND": "Agg"}


def _check_yaml(block: Block, cwd: Path) -> None:
    tree = yaml.safe_load(block.text)
    assert isinstance(tree, dict), f"{block.where}: not a mapping"
    if "states" in tree:
        ftcgen.loads(block.text, source=block.where)
        return
    target = cwd / (block.marker.partition(":")[2].strip() if block.marker.startswith("merge") else "sea.yaml")
    base: dict[str, Any] = yaml.safe_load(target.read_text(encoding="utf-8"))
    merged = {**base, **tree}
    ftcgen.from_dict(merged, source=block.where)  # raises InputError naming the key when the fragment is wrong
    if block.marker.startswith("merge"):
        target.write_text(yaml.safe_dump(merged, sort_keys=False), encoding="utf-8")


def _compile(block: Block, cwd: Path) -> None:
    header = (cwd / "generated" / "sea.h").read_text(encoding="utf-8")
    if block.marker == "summary":
        names = set(re.findall(r"\b(?:sea|SEA)_\w+", block.text))
        missing = sorted(n for n in names if not re.search(rf"\b{n}\b", header))
        assert names and not missing, f"{block.where}: not in the generated header: {missing}"
        return
    source = cwd / f"block{block.line}.c"
    source.write_text(block.text, encoding="utf-8")
    done = subprocess.run(["gcc", *STRICT_FLAGS, "-O2", f"-I{cwd / 'generated'}", "-include", str(ROOT / "tests" / "hal.h"),
                           "-c", str(source), "-o", str(source.with_suffix(".o"))],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"{block.where}:\n{done.stderr}"


MAIN = '#include "sea.h"\nint main(void) { static sea_ctrl c; return sea_init(&c); }\n'


def _build(block: Block, cwd: Path) -> None:
    (cwd / "main.c").write_text(MAIN, encoding="utf-8")
    if block.language == "cmake":
        (cwd / "CMakeLists.txt").write_text("cmake_minimum_required(VERSION 3.13)\nproject(fw C)\n"
                                            "add_executable(my_firmware main.c)\n" + block.text, encoding="utf-8")
        steps = [["cmake", "-S", ".", "-B", "build"], ["cmake", "--build", "build"]]
    else:
        (cwd / "Makefile").write_text(block.text, encoding="utf-8")
        steps = [["make", "firmware.elf"]]
    for step in steps:
        done = subprocess.run(step, cwd=cwd, capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, f"{block.where}: {' '.join(step)}:\n{done.stdout[-2000:]}{done.stderr[-2000:]}"


def _synopsis(block: Block, cwd: Path) -> None:
    helps: dict[str, str] = {}
    for line in block.text.replace("\\\n", " ").splitlines():
        words = line.split("#")[0].split()
        if not words or words[0] != "ftcgen":
            continue
        sub = words[1] if len(words) > 1 and not words[1].startswith("-") and "." not in words[1] else ""
        if sub not in helps:
            done = subprocess.run(["ftcgen", *([sub] if sub else []), "--help"], cwd=cwd, env=_env(cwd),
                                  capture_output=True, text=True, timeout=120)
            helps[sub] = done.stdout
        for option in re.findall(r"(?<![\w-])--[a-z][\w-]*", line.split("#")[0]):
            assert option in helps[sub], f"{block.where}: ftcgen {sub} --help does not name {option}"


def _run_shell(block: Block, cwd: Path) -> None:
    if block.marker == "synopsis":
        _synopsis(block, cwd)
        return
    script = re.sub(r"--samples \d+", f"--samples {MAX_SAMPLES}", block.text)
    # Exit 1 is a verdict (a sweep point or a run that is not ok), a documented outcome; 2 (bad
    # input), 3 (internal defect) or a missing command stop the block and fail the test.
    guard = "trap 'rc=$?; [ $rc -le 1 ] || exit $rc' ERR\n"
    done = subprocess.run(["bash", "-o", "pipefail", "-c", guard + script], cwd=cwd, env=_env(cwd),
                          capture_output=True, text=True, timeout=120)
    shown = f"{block.where}: exit {done.returncode}\n{done.stdout[-3000:]}{done.stderr[-3000:]}"
    assert done.returncode in (0, 1) and "Traceback" not in done.stderr, shown  # a crash also exits 1


def _run_python(block: Block, cwd: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(cwd)
    exec(compile(block.text, block.where, "exec"), {})  # noqa: S102 - the page's own code, the point of the test


RUNNERS = {"yaml": _check_yaml, "c": _compile, "cmake": _build, "make": _build, "sh": _run_shell, "console": _run_shell}


@pytest.mark.parametrize("page", [p for p in PAGES if any(b.language != "text" for b in blocks(p))],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_blocks_of_a_page_run(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    cwd = _workdir(tmp_path)
    ran = 0
    for block in blocks(page):
        if block.marker.startswith("no-run") or block.language == "text":
            continue
        if block.language == "python":
            _run_python(block, cwd, monkeypatch)
        else:
            RUNNERS[block.language](block, cwd)
        ran += 1
    assert ran, f"{page}: nothing ran"
