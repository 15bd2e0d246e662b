"""Progress with ETA (sim/progress.py): simulate shows a bar only on a terminal, only for runs past two seconds."""

from __future__ import annotations

import os
import pty
import re
import select
import subprocess
import sys
from pathlib import Path

from ftcgen.sim.progress import CHECK_EVERY, SHOW_AFTER_S, TickProgress, eta_text, projected_long

ROOT = Path(__file__).resolve().parents[2]
SEA = ROOT / "sea.yaml"


class FakeTerminal:
    def isatty(self) -> bool:
        return True


def test_projection_decides_from_the_rate_so_far() -> None:
    total = 10_000
    done = 1_000
    # 10 % done after 0.25 s projects 2.5 s in all: over the threshold; after 0.15 s it is too early to judge.
    assert projected_long(0.25, done, total) == (0.25 * total / done > SHOW_AFTER_S)
    assert projected_long(0.25, done, total)
    assert not projected_long(0.15, done, total)
    assert not projected_long(0.5, 5_000, total)  # 1 s in all
    assert not projected_long(1.0, 0, total)
    assert eta_text(65) == "1:05" and eta_text(3723) == "1:02:03"


def test_the_clock_starts_at_the_first_tick_and_the_bar_appears_when_projected_long() -> None:
    now = [100.0]  # compiling took 100 s before the first tick: it must not count
    progress = TickProgress(100 * CHECK_EVERY, stream=FakeTerminal(), clock=lambda: now[0])  # type: ignore[arg-type]
    progress(1)
    now[0] += 0.01
    progress(CHECK_EVERY)  # fast so far: 0.01 s per 63 ticks projects 1 s
    assert progress.bar is None
    now[0] += 0.4
    progress(2 * CHECK_EVERY)  # 0.41 s per 127 ticks projects ~20 s
    assert progress.bar is not None
    progress.close()
    assert progress.bar is None


def test_no_bar_when_stderr_is_not_a_terminal() -> None:
    done = subprocess.run([sys.executable, "-m", "ftcgen", "simulate", str(SEA), "--set", "simulation.duration=12"],
                          capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0 and done.stderr == ""
    assert done.stdout.splitlines()[0].startswith("verdict: ok (")  # the verdict first, then the table
    assert done.stdout.splitlines()[1].split() == ["metric", "value", "unit"]


def _in_pty(argv: list[str]) -> bytes:
    pid, fd = pty.fork()
    if pid == 0:  # the child: ftcgen with a terminal on stdin, stdout and stderr
        os.chdir(ROOT)
        os.execv(sys.executable, [sys.executable, "-m", "ftcgen", *argv])
    out = b""
    while select.select([fd], [], [], 120)[0]:
        try:
            data = os.read(fd, 65536)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        out += data
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0, out[-2000:]
    return out


def test_a_long_run_on_a_terminal_shows_progress_with_eta_and_a_short_one_does_not() -> None:
    long_run = _in_pty(["simulate", str(SEA), "--set", "simulation.duration=20"]).decode("utf-8", "replace")
    assert re.search(r"simulate:\s+\d+%.*\d+/20000 \[\d\d:\d\d<\d\d:\d\d", long_run), long_run[:500]
    assert long_run.rstrip().splitlines()[-1].split()[0] == "u_peak"  # the table follows the finished bar
    short_run = _in_pty(["simulate", str(SEA), "--set", "simulation.duration=0.5"]).decode("utf-8", "replace")
    assert "simulate:" not in short_run and "metric" in short_run
