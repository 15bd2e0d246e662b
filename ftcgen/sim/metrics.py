"""Closed-loop performance indexes from sampled signals (docs/simulation.md, metrics).

The signals are what ``ftcgen simulate`` records, one sample per control tick
``t_k = t_0 + k dt``: the output y, the reference r and the control u. The
error is ``e = r - y`` throughout. Integrals use the rectangle rule
``sum(e_k^2) dt``: the controller sees one sample per tick and holds its
output over the tick (zero-order hold), so each sample stands for one interval
of length dt; the samples are not interpolated.

The indexes are those of the paper's Tables II-III (overshoot and offset for a
set-point, ISE over one steady-state period for a trajectory) plus the 2 %
settling time and the peak control effort.

ISE of a set-point (:func:`ise_setpoint`): over the whole run from the first sample
inside the 2 % settling band on. A finite-time loop is exactly at rest by its last
second, so an ISE of the last second is rounding noise (1e-31) for every design
and ranks nothing; over the whole run it would be dominated by the rise, which the
step size and u_limits set (the same for every design of a sweep). From the first
entry into the band it measures how the design lands: the overshoot beyond the band,
ringing, and the finite-time approach. A run that never enters the band has no ISE
(None); a zero step is in the band from sample 0 (the whole run).

The C batch (``ftcgen.sim.batch``) reduces its runs to the same indexes: it takes
its windows and band from the constants and window functions here and turns its
per-run sums into indexes with the scalar functions here (:func:`overshoot_of`,
:func:`percent_of_setpoint`, :func:`settle_sample`), so both have one definition.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftcgen.model import T, Model, ReferenceKind
from ftcgen.symbolic.derive import extract_phases

__all__ = [
    "ISE_WINDOW",
    "SETTLING_BAND",
    "TAIL_FRACTION",
    "Metrics",
    "compute",
    "ise",
    "ise_samples",
    "ise_setpoint",
    "offset",
    "offset_pct",
    "overshoot_of",
    "overshoot_pct",
    "percent_of_setpoint",
    "reference_period",
    "settle_sample",
    "settling_time",
    "tail_samples",
    "u_peak",
]

FloatArray = NDArray[np.float64]

SETTLING_BAND = 0.02  # half-width of the settling band, a fraction of the step (2 % settling time)
TAIL_FRACTION = 0.1  # the steady-state tail: the last 10 % of the samples (offset, final and peak error)
ISE_WINDOW = 1.0  # s: the ISE window of a reference without a period (a set-point)


# ------------------------------------------------------------------ windows


def tail_samples(n: int) -> int:
    """Number of samples in the last TAIL_FRACTION (10 %) of an n-sample run (at least one)."""
    return max(1, math.ceil(TAIL_FRACTION * n))


def ise_samples(period: float | None, dt: float, n: int) -> int:
    """Number of samples the ISE integrates: ``round(window / dt)``, at least one, at most n.

    The window is ``period`` or, without one, ISE_WINDOW (the last second).
    """
    window = ISE_WINDOW if period is None else float(period)
    if not window > 0:
        raise ValueError(f"period must be positive, got {period}")
    return min(max(1, round(window / dt)), n)


def reference_period(model: Model) -> float | None:
    """The common period of a reference made of sin/cos of omega t + b only, else None."""
    if model.reference.kind is not ReferenceKind.EXPRESSION:
        return None
    rest, phases = extract_phases(model.reference.expr)
    if T in rest.free_symbols or not phases:
        return None
    omegas = [abs(float(p.omega.xreplace(model.parameter_values))) for p in phases]
    base = min(omegas)
    if all(abs(w / base - round(w / base)) < 1e-9 for w in omegas):
        return 2 * math.pi / base
    return None


# ------------------------------------------------------------------ indexes from reduced signals


def overshoot_of(y_min: float, y_max: float, r_final: float, y0: float) -> float:
    """Overshoot in % of the step, from the extremes of the output (see :func:`overshoot_pct`)."""
    step = r_final - y0
    if step == 0:
        return math.nan
    beyond = (y_max - r_final) if step > 0 else (r_final - y_min)
    return 100.0 * max(0.0, beyond) / abs(step)


def percent_of_setpoint(value: float, r_final: float) -> float:
    """``100 * value / r_final``; nan if ``r_final`` is 0."""
    if r_final == 0:
        return math.nan
    return 100.0 * value / r_final


def settle_sample(last_outside: int, n: int) -> int | None:
    """The sample from which an n-sample output stays in the band, given the last one outside it.

    ``last_outside`` is -1 if no sample is outside (settled from sample 0). None if
    the last sample is outside: the run never settles.
    """
    if last_outside == n - 1:
        return None
    return last_outside + 1


# ------------------------------------------------------------------ indexes from sampled signals


def _signals(t: ArrayLike, *signals: ArrayLike) -> tuple[float, list[FloatArray]]:
    """Check that t is a uniform time grid and the signals match it; return (dt, arrays)."""
    tt = np.asarray(t, dtype=float)
    if tt.ndim != 1 or tt.size < 2:
        raise ValueError("t must be a 1-D array of at least 2 samples")
    out = [tt]
    for s in signals:
        a = np.asarray(s, dtype=float)
        if a.shape != tt.shape:
            raise ValueError(f"signal of shape {a.shape} does not match t of shape {tt.shape}")
        out.append(a)
    dt = float(tt[-1] - tt[0]) / (tt.size - 1)
    # Ticks are k / rate in floating point: allow rounding, not a different grid.
    if not dt > 0 or np.max(np.abs(np.diff(tt) - dt)) > 1e-6 * dt:
        raise ValueError("t must be increasing with a fixed step")
    return dt, out


def overshoot_pct(t: ArrayLike, y: ArrayLike, r_final: float, y0: float) -> float:
    """Peak overshoot of a step response, in % of the step size.

    Parameters
    ----------
    t : (N,) array_like
        Sample times (uniform step).
    y : (N,) array_like
        Output samples.
    r_final : float
        Final value of the reference (the set-point).
    y0 : float
        Output before the step.

    Returns
    -------
    overshoot : float
        ``100 * max(0, max_k s (y_k - r_final)) / |r_final - y0|`` with
        ``s = sign(r_final - y0)``, so a negative step overshoots downwards.
        0 if y never passes r_final; nan if the step is zero.
    """
    _, (_, yy) = _signals(t, y)
    return overshoot_of(float(np.min(yy)), float(np.max(yy)), r_final, y0)


def offset(t: ArrayLike, y: ArrayLike, r: ArrayLike) -> float:
    """Steady-state error: the mean of ``r - y`` over the last 10 % of the run.

    Parameters
    ----------
    t, y, r : (N,) array_like
        Sample times (uniform step), output and reference.

    Returns
    -------
    offset : float
        Mean of ``r_k - y_k`` over the last ``ceil(N / 10)`` samples; positive
        when the output stays below the reference.
    """
    _, (_, yy, rr) = _signals(t, y, r)
    m = tail_samples(yy.size)
    return float(np.mean(rr[-m:] - yy[-m:]))


def offset_pct(t: ArrayLike, y: ArrayLike, r: ArrayLike, r_final: float) -> float:
    """:func:`offset` in % of the set-point: ``100 * offset / r_final``.

    Positive when the output falls short of the set-point (lies between 0 and
    r_final), for negative set-points too; nan if ``r_final`` is 0.
    """
    return percent_of_setpoint(offset(t, y, r), r_final)


def ise(t: ArrayLike, y: ArrayLike, r: ArrayLike, period: float | None = None) -> float:
    """Integral of the squared error over the last period (or the last second).

    Parameters
    ----------
    t, y, r : (N,) array_like
        Sample times (uniform step dt), output and reference.
    period : float, optional
        Period of a periodic reference in seconds. None: use the last second,
        e.g. for a set-point.

    Returns
    -------
    ise : float
        ``dt * sum(e_k^2)`` over the last ``M = round(window / dt)`` samples
        (rectangle rule, one held tick per sample; window = period or 1 s).
        A run shorter than the window is integrated whole, so short runs
        (quick checks) still get a number; it then includes the transient.
    """
    dt, (_, yy, rr) = _signals(t, y, r)
    m = ise_samples(period, dt, yy.size)
    e = rr[-m:] - yy[-m:]
    return float(dt * np.dot(e, e))


def ise_setpoint(t: ArrayLike, y: ArrayLike, r: ArrayLike, r_final: float, y0: float,
                 band: float = SETTLING_BAND) -> float:
    """ISE of a set-point run: ``dt * sum(e_k^2)`` from the first sample with
    ``|y_k - r_final| <= band |r_final - y0|`` to the end (see the module's note); nan if none is."""
    dt, (_, yy, rr) = _signals(t, y, r)
    inside = np.nonzero(np.abs(yy - r_final) <= band * abs(r_final - y0))[0]
    if not inside.size:
        return math.nan
    e = rr[inside[0]:] - yy[inside[0]:]
    return float(dt * np.dot(e, e))


def settling_time(
    t: ArrayLike, y: ArrayLike, r_final: float, y0: float, band: float = SETTLING_BAND
) -> float:
    """Time after which the output stays within ``band`` of the step size.

    Parameters
    ----------
    t, y : (N,) array_like
        Sample times (uniform step) and output.
    r_final : float
        Final value of the reference (the set-point).
    y0 : float
        Output before the step.
    band : float, optional
        Half-width of the band as a fraction of ``|r_final - y0|`` (default
        0.02, the 2 % settling time).

    Returns
    -------
    t_s : float
        ``t_j - t_0`` for the first sample j from which every later sample has
        ``|y - r_final| <= band |r_final - y0|``; 0.0 if the output starts and
        stays in the band. ``inf`` if the last sample is outside the band (the
        run never settles: inf compares as later than any time); nan if the
        step is zero.
    """
    _, (tt, yy) = _signals(t, y)
    step = r_final - y0
    if step == 0:
        return math.nan
    outside = np.nonzero(np.abs(yy - r_final) > band * abs(step))[0]
    first = settle_sample(int(outside[-1]) if outside.size else -1, yy.size)
    if first is None:
        return math.inf
    return float(tt[first] - tt[0])


def u_peak(u: ArrayLike) -> float:
    """Peak control effort ``max |u_k|``."""
    uu = np.asarray(u, dtype=float)
    if uu.size == 0:
        raise ValueError("u is empty")
    return float(np.max(np.abs(uu)))


@dataclass(frozen=True)
class Metrics:
    """The indexes of one run; every field is a finite float or None.

    None means "no number to report": the index does not apply (overshoot,
    settling time and offset_pct on a trajectory reference, or a zero step /
    zero set-point), the output never settled within the run
    (settling_time), or the signals were not finite (a diverged simulation). This keeps :meth:`as_dict`
    valid JSON (no NaN or Infinity).
    """

    overshoot_pct: float | None
    offset: float | None
    offset_pct: float | None
    ise: float | None
    settling_time: float | None
    u_peak: float | None

    def as_dict(self) -> dict[str, float | None]:
        """The fields by name, in declaration order (for ``simulate --json``)."""
        return asdict(self)


def _finite(x: float | None) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def compute(
    t: ArrayLike,
    y: ArrayLike,
    r: ArrayLike,
    u: ArrayLike,
    *,
    setpoint: float | None,
    period: float | None,
) -> Metrics:
    """All indexes of a run.

    Parameters
    ----------
    t, y, r, u : (N,) array_like
        Tick times (uniform step), output, reference and control samples.
    setpoint : float or None
        The constant reference of a set-point run, or None for a trajectory.
        The step is taken from ``y[0]`` to ``setpoint``.
    period : float or None
        Period of a periodic reference (ISE over the last period), or None
        (a set-point: :func:`ise_setpoint`; another trajectory: the last second).

    Returns
    -------
    metrics : Metrics
        See :class:`Metrics` for when a field is None.
    """
    _, (tt, yy, rr, uu) = _signals(t, y, r, u)
    overshoot = settle = off_pct = None
    squared = None
    if setpoint is not None:
        y0 = float(yy[0])
        overshoot = overshoot_pct(tt, yy, setpoint, y0)
        settle = settling_time(tt, yy, setpoint, y0)
        off_pct = offset_pct(tt, yy, rr, setpoint)
        squared = ise_setpoint(tt, yy, rr, setpoint, y0)
    return Metrics(
        overshoot_pct=_finite(overshoot),
        offset=_finite(offset(tt, yy, rr)),
        offset_pct=_finite(off_pct),
        ise=_finite(ise(tt, yy, rr, period) if squared is None else squared),
        settling_time=_finite(settle),
        u_peak=_finite(u_peak(uu)),
    )
