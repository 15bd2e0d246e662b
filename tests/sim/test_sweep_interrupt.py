"""Ctrl-C in `ftcgen sweep` (sweep_run.run_cases with a SignalRecord): the finished rows are written, marked partial."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ftcgen.pipeline import read_file
from ftcgen.sim.sweep_output import csv_text
from ftcgen.sim.sweep_run import sweep

ROOT = Path(__file__).resolve().parents[2]
SEA = ROOT / "sea.yaml"
# 401 points of 12 times sea.yaml's 4 s: ~20 s of runs on one core, long enough to interrupt. Few
# long points rather than many short ones: the grid is built (each point's model read and
# checked) before the first run: 4901 points of 4 s spent ~40 CPU seconds there, more than the runs.
POINTS = 401
GRID = "controller.ell=100:500:1"
LONG = "simulation.duration=48"


@pytest.mark.parametrize("jobs", [1, 2])
def test_sigint_writes_the_finished_rows_marked_partial(jobs: int, tmp_path: Path) -> None:
    out, err_file = tmp_path / "rows.csv", tmp_path / "err.txt"
    with open(err_file, "wb") as stderr:
        proc = subprocess.Popen([str(Path(sys.executable).parent / "ftcgen"), "sweep", str(SEA), "--grid", GRID,
                                 "--set", LONG, "--jobs", str(jobs), "--out", str(out)],
                                stdout=subprocess.PIPE, stderr=stderr, start_new_session=True, cwd=ROOT)
        deadline = time.monotonic() + 240
        while b"runs/s" not in err_file.read_bytes() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)  # the bar's first line: the runs have started
        time.sleep(1.0)
        os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C in a terminal: the whole group, workers too
        stdout, _ = proc.communicate(timeout=120)
    text = err_file.read_text(errors="replace")
    assert proc.returncode == 128 + signal.SIGINT, text[-2000:]
    assert "Traceback" not in text  # the run ended as a result, not an error
    assert text.splitlines()[-1] == f"{SEA}: interrupted (SIGINT)", text[-2000:]  # and says so, as docs/cli.md promises
    summary = stdout.decode().splitlines()[-1]
    rows = list(csv.reader(out.read_text().splitlines()))
    finished = len(rows) - 1
    assert 0 < finished < POINTS, summary
    assert summary.startswith(f"PARTIAL: interrupted by SIGINT: {finished} of {POINTS} runs finished; "
                              f"the other {POINTS - finished} are not in the results."), summary
    assert rows[0][0] == "controller.ell"
    assert [float(r[0]) for r in rows[1:]] == [100.0 + k for k in range(finished)]  # the grid's first points
    # The finished rows are the very results of an uninterrupted sweep of the same points.
    head = min(finished, 6)
    whole = sweep(read_file(SEA), [f"controller.ell=100:{99 + head}:1"], [LONG], progress=False)
    assert csv_text(whole).splitlines()[1:] == out.read_text().splitlines()[1:head + 1]
