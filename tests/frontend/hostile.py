"""Helpers of the attack corpus: run the CLI in-process, check the one-line promise, snapshot a directory."""

from __future__ import annotations

import contextlib
import io
import os
import stat
import subprocess
import sys
import time
from typing import Any
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from ftcgen.cli import main
from ftcgen.errors import MAX_REPORTED, clean

ROOT = Path(__file__).resolve().parents[2]
SEA = ROOT / "sea.yaml"
SEA_TEXT = SEA.read_text()
MAX_LINE = 900  # file name (<= 400) + key path (<= 200) + problem (<= 240) + separators


@dataclass(frozen=True)
class Outcome:
    rc: int
    out: str
    err: str
    seconds: float


def run(argv: Sequence[str]) -> Outcome:
    """``ftcgen argv`` in this process, stdout and stderr captured; ``seconds`` is CPU time.

    CPU time, not wall time, so that a budget test does not flake on a loaded machine.
    """
    out, err = io.StringIO(), io.StringIO()
    start = time.process_time()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(list(argv))
    return Outcome(rc, out.getvalue(), err.getvalue(), time.process_time() - start)


def run_subprocess(argv: Sequence[str], timeout: float = 60, **kwargs: object) -> Outcome:
    """``python -m ftcgen argv`` in a child (for what could block or needs signals)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "ftcgen", *argv], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT, env=env, **kwargs)  # type: ignore[call-overload]
    return Outcome(done.returncode, done.stdout, done.stderr, time.perf_counter() - start)


KEY_PRESENCE = (": unknown ", ": missing", ": give exactly one of", "more missing or unknown keys")


def assert_one_line(outcome: Outcome, source: str | Path | None, rc: int = 2, *needles: str) -> str:
    """Exit ``rc``, one stderr line per problem, each starting with the file name, printable, bounded.

    Only key-presence problems (missing and unknown keys) come several at once
    (``errors.InputErrors``, at most ``errors.MAX_REPORTED`` lines); returns the first line.
    """
    assert outcome.rc == rc, outcome.err
    assert outcome.err.endswith("\n"), repr(outcome.err)
    lines = outcome.err[:-1].split("\n")
    if len(lines) > 1:
        assert len(lines) <= MAX_REPORTED, len(lines)
        assert all(any(k in line for k in KEY_PRESENCE) for line in lines), lines
        for line in lines[1:]:
            _assert_line(line, source)
    line = lines[0]
    _assert_line(line, source)
    for needle in needles:
        assert needle in line, line
    return line


def _assert_line(line: str, source: str | Path | None) -> None:
    assert line.isprintable(), repr(line)  # no raw newline, NUL, ESC, bidi control
    assert len(line) <= MAX_LINE, len(line)
    assert "Traceback" not in line and "internal error" not in line, line
    if source is not None:
        assert line.startswith(clean(str(source), 400) + ": "), line


def model_file(tmp_path: Path, text: str | bytes, name: str = "model.yaml") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def replace_once(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, old
    return text.replace(old, new)


def snapshot(root: Path) -> dict[str, tuple[str, int, bytes]]:
    """Every entry under ``root`` (not following links): kind, mode and content of files."""
    if not os.path.lexists(root):
        return {}
    found: dict[str, tuple[str, int, bytes]] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            path = Path(dirpath) / name
            info = os.lstat(path)
            kind = ("dir" if stat.S_ISDIR(info.st_mode) else "link" if stat.S_ISLNK(info.st_mode)
                    else "file" if stat.S_ISREG(info.st_mode) else "other")
            data = path.read_bytes() if kind == "file" else os.readlink(path).encode() if kind == "link" else b""
            found[str(path.relative_to(root))] = (kind, stat.S_IMODE(info.st_mode), data)
    return found


def yaml_paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key path of a loaded YAML document (mapping keys and list indices), parents first."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += yaml_paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += yaml_paths(v, (*prefix, i))
    return out
