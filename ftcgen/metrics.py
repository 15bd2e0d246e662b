"""Closed-loop performance indexes from ZOH-sampled signals (SPEC Sec. 5, 8).

All signals are sampled once per tick at a fixed step dt and held in between,
so integrals are rectangle sums over the samples (exact for the held signal).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class Metrics:
    """Indexes of one run; ``None`` where an index does not apply (JSON friendly)."""

    overshoot_pct: float | None  # set-point only
    offset: float  # mean of r - y over the last 10% of the run
    offset_pct: float | None  # offset in % of the set-point
    ise: float  # integral of e^2 over the last period (or the last second)
    settling_time: float | None  # 2% band, set-point only; None if it never settles
    u_peak: float

    def as_dict(self) -> dict[str, float | None]:
        return asdict(self)


def _step(t: ArrayLike) -> float:
    tt = np.asarray(t, dtype=np.float64)
    return float(tt[1] - tt[0]) if tt.size > 1 else 0.0


def overshoot_pct(y: ArrayLike, r_final: float, y0: float) -> float:
    """Largest excursion beyond the set-point, in % of the step r_final - y0 (0 if none)."""
    step = r_final - y0
    if step == 0:
        return 0.0
    beyond = (np.asarray(y, dtype=np.float64) - r_final) * math.copysign(1.0, step)
    return float(max(0.0, np.max(beyond)) / abs(step) * 100.0)


def offset(y: ArrayLike, r: ArrayLike) -> float:
    """Mean error r - y over the last 10% of the samples (the steady-state error)."""
    e = np.asarray(r, dtype=np.float64) - np.asarray(y, dtype=np.float64)
    tail = max(1, len(e) // 10)
    return float(np.mean(e[-tail:]))


def ise(t: ArrayLike, y: ArrayLike, r: ArrayLike, period: float | None) -> float:
    """sum(e^2) dt over the last full period (or the last second when period is None)."""
    dt = _step(t)
    e = np.asarray(r, dtype=np.float64) - np.asarray(y, dtype=np.float64)
    window = period if period is not None else 1.0
    count = min(len(e), max(1, int(round(window / dt)))) if dt > 0 else len(e)
    return float(np.sum(e[-count:] ** 2) * dt)


def settling_time(t: ArrayLike, y: ArrayLike, r_final: float, y0: float, band: float = 0.02) -> float | None:
    """First time after which |y - r_final| stays within band * |step|; None if never."""
    tt = np.asarray(t, dtype=np.float64)
    outside = np.abs(np.asarray(y, dtype=np.float64) - r_final) > band * abs(r_final - y0)
    if not outside.any():
        return float(tt[0])
    last = int(np.nonzero(outside)[0][-1])
    if last == len(tt) - 1:
        return None
    return float(tt[last + 1])


def compute(t: ArrayLike, y: ArrayLike, r: ArrayLike, u: ArrayLike, *,
            setpoint: float | None, period: float | None) -> Metrics:
    """All indexes of SPEC Sec. 8; set-point indexes only when ``setpoint`` is given."""
    yy = np.asarray(y, dtype=np.float64)
    off = offset(yy, r)
    if setpoint is not None:
        y0 = float(yy[0])
        over: float | None = overshoot_pct(yy, setpoint, y0)
        settle = settling_time(t, yy, setpoint, y0)
        off_pct = off / setpoint * 100.0 if setpoint != 0 else None
    else:
        over, settle, off_pct = None, None, None
    return Metrics(
        overshoot_pct=over,
        offset=off,
        offset_pct=off_pct,
        ise=ise(t, yy, r, period),
        settling_time=settle,
        u_peak=float(np.max(np.abs(np.asarray(u, dtype=np.float64)))),
    )
