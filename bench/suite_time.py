#!/usr/bin/env python3
"""Where the test suite's time goes: CPU seconds per test, per directory and per xdist worker.

Wall clock on a shared machine says more about the neighbours than about the tests, so each
test's cost is taken as the CPU seconds of its process and of the children it waited for
(compilers, ``ftcgen`` subprocesses, Dask workers). As a pytest plugin this file appends one
JSON line per test to ``$SUITE_TIME_DIR/<worker>.jsonl``; run as a script it sums them up:

    rm -rf /tmp/ftcgen-suite-time
    PYTHONPATH=bench .venv/bin/python -m pytest -p suite_time -n 2 --dist loadfile --ignore=tests/firmware
    .venv/bin/python bench/suite_time.py

The serial estimate is the sum over all tests; the parallel one is the busiest worker's sum
(what an otherwise idle machine with one core per worker would take).
"""

from __future__ import annotations

import collections
import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Iterator

import pytest

RECORDS = Path(os.environ.get("SUITE_TIME_DIR", Path(tempfile.gettempdir()) / "ftcgen-suite-time"))


def _cpu() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: Any, nextitem: Any) -> Iterator[None]:
    cpu, wall = _cpu(), time.monotonic()
    yield
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    RECORDS.mkdir(parents=True, exist_ok=True)
    with open(RECORDS / f"{worker}.jsonl", "a", encoding="utf-8") as out:
        out.write(json.dumps({"id": item.nodeid, "cpu": _cpu() - cpu, "wall": time.monotonic() - wall}) + "\n")


def _directory(nodeid: str) -> str:
    path = nodeid.split("::")[0]
    return path.rsplit("/", 1)[0] + "/" if path.count("/") > 1 else "tests/*.py"


def main() -> int:
    files = sorted(RECORDS.glob("*.jsonl"))
    if not files:
        print(f"no records in {RECORDS}: run pytest with -p suite_time first", file=sys.stderr)
        return 2
    per_dir: dict[str, list[float]] = collections.defaultdict(lambda: [0, 0.0])
    per_worker: dict[str, float] = collections.defaultdict(float)
    for path in files:
        for line in path.read_text(encoding="utf-8").splitlines():
            row = json.loads(line)
            per_dir[_directory(row["id"])][0] += 1
            per_dir[_directory(row["id"])][1] += row["cpu"]
            per_worker[path.stem] += row["cpu"]
    print("| directory | tests | CPU s |\n| --- | ---: | ---: |")
    for name, (count, cpu) in sorted(per_dir.items(), key=lambda kv: -kv[1][1]):
        print(f"| {name} | {count:.0f} | {cpu:.0f} |")
    total, busiest = sum(per_worker.values()), max(per_worker.values())
    print(f"\nserial estimate {total:.0f} s; {len(per_worker)} worker(s), busiest {busiest:.0f} s: "
          f"{total / busiest:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
