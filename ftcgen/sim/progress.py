"""Progress on stderr for long runs: sweeps, Monte Carlo, and ``simulate`` runs projected past two seconds.

tqdm (rate and ETA) when it is installed, else :class:`Progress`, a plain bar with the
same information. On a terminal the bar redraws one line; when stderr is not a
terminal (a log, CI) a sweep writes a line per 10 %, and ``simulate`` writes nothing.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any, Callable, TextIO

SHOW_AFTER_S = 2.0  # simulate: a bar only for a run projected to take longer than this
PROJECT_AFTER_S = 0.2  # ... judged once this much of it has run (earlier projections are noise)
CHECK_EVERY = 64  # ticks between looks at the clock


def eta_text(seconds: float) -> str:
    """``1:05`` (minutes:seconds), ``1:02:03`` past an hour."""
    whole = max(0, int(round(seconds)))
    hours, rest = divmod(whole, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}" if hours else f"{rest // 60}:{rest % 60:02d}"


class Progress:
    """A one-line progress bar with rate and ETA (a line per 10 % when ``stream`` is not a terminal)."""

    def __init__(self, total: int, stream: TextIO | None = None, width: int = 30, what: str = "sweep",
                 unit: str = "runs") -> None:
        self.total, self.width, self.what, self.unit = total, width, what, unit
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.start = time.perf_counter()
        self.shown = -1

    def update(self, done: int) -> None:
        elapsed = max(time.perf_counter() - self.start, 1e-9)
        frac = done / self.total if self.total else 1.0
        if not self.tty and int(10 * frac) == self.shown and done < self.total:
            return
        self.shown = int(10 * frac)
        bar = "#" * int(self.width * frac) + "-" * (self.width - int(self.width * frac))
        rate = done / elapsed
        eta = f", ETA {eta_text((self.total - done) / rate)}" if 0 < done < self.total else ""
        text = f"{self.what} [{bar}] {done}/{self.total} {self.unit}, {rate:,.0f} {self.unit}/s{eta}"
        self.stream.write(("\r" + text) if self.tty else (text + "\n"))
        if self.tty and done >= self.total:
            self.stream.write("\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self.shown >= 0 and self.shown < 10:
            self.stream.write("\n")
            self.stream.flush()


def bar(total: int, show: bool, unit: str = "run", what: str = "sweep", initial: int = 0) -> Any:
    """A tqdm bar on stderr (rate and ETA), or :class:`Progress` without tqdm; None when not ``show``."""
    if not show:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return Progress(total, what=what, unit=unit + "s")
    tty = sys.stderr.isatty()
    sized = tty and _columns() > 0  # a pseudo-terminal may report a 0 x 0 screen: tqdm would draw nothing
    return tqdm(total=total, initial=initial, unit=unit, desc=what, file=sys.stderr, dynamic_ncols=sized,
                ncols=None if sized else 80, nrows=None if sized else 20, smoothing=0.1, mininterval=0.2 if tty else 10.0)


def _columns() -> int:
    try:
        return os.get_terminal_size(sys.stderr.fileno()).columns
    except (OSError, ValueError):
        return 0


def advance(progress: Any, done: int, step: int) -> None:
    """Move either kind of bar to ``done`` (tqdm counts steps, Progress takes the total so far)."""
    if progress is None:
        return
    if hasattr(progress, "update") and hasattr(progress, "n"):
        progress.update(step)
    else:
        progress.update(done)


def projected_long(elapsed: float, done: int, total: int) -> bool:
    """Whether a run ``done`` of ``total`` ticks into ``elapsed`` seconds will take over SHOW_AFTER_S in all."""
    if done <= 0 or elapsed < PROJECT_AFTER_S:
        return False
    return elapsed * total / done > SHOW_AFTER_S


class TickProgress:
    """``simulate``'s per-tick callback: a bar appears once the run is projected past two seconds.

    Only on a terminal; the decision and the bar cost one clock read per CHECK_EVERY ticks.
    The clock starts at the first tick, so compiling the controller does not count.
    """

    def __init__(self, total: int, stream: TextIO | None = None,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = self.stream.isatty()
        self.clock = clock
        self.start: float | None = None
        self.first = 0
        self.bar: Any = None
        self.done = 0

    def __call__(self, done: int) -> None:
        if not self.enabled:
            return
        if self.start is None:
            self.start, self.first = self.clock(), done
        if done % CHECK_EVERY:
            return
        if self.bar is None:
            if not projected_long(self.clock() - self.start, done - self.first, self.total - self.first):
                return
            self.bar = bar(self.total, True, unit="tick", what="simulate", initial=done)
            self.done = done
            return
        advance(self.bar, done, done - self.done)
        self.done = done

    def close(self) -> None:
        if self.bar is not None:
            advance(self.bar, self.total, self.total - self.done)
            self.bar.close()
            self.bar = None
