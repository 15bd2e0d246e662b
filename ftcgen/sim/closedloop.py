"""Closed loop, tick by tick: the compiled C computes u, the NumPy plant moves.

At every tick the NumPy reference law sees the very state the C saw (rounded
to the C scalar type), so the two can be compared exactly where they should agree.
"""

from __future__ import annotations

import math

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ftcgen.model import Disturbance, Model
from ftcgen.sim.baselines import StepController
from ftcgen.sim.plant import Sensors, rk4_hold, true_rhs
from ftcgen.sim.reference import DisturbanceReference, DriveReference, Gains, ReferenceLaw
from ftcgen.sim.stiffness import resolved


@dataclass(frozen=True)
class Trace:
    """One closed-loop run; row k belongs to tick k (t_k = k / rate)."""

    t: np.ndarray
    x: np.ndarray  # true state at t_k, before u_k acts
    measured: np.ndarray  # what the controller was given
    u: np.ndarray  # from the C
    rc: np.ndarray
    xstar: np.ndarray  # C _reference at tick k: x*_1..x*_n, u*
    u_ref: np.ndarray  # from the NumPy reference law (NaN when not compared)
    u_scale: np.ndarray
    xstar_ref: np.ndarray
    acting: np.ndarray  # the plant input over tick k: input_gain * u_(k - delay) + input_bias, or 0
    diverged_at: int | None = None  # first tick whose true state is not finite (the run stops there)
    u_limits: tuple[float, float] | None = None  # the controller's, for the verdict (ftcgen.sim.verdict)

    @property
    def y(self) -> np.ndarray:
        return self.x[:, 0]


def _reference_law(law: ReferenceLaw | None, tick: int, r: np.ndarray | None, measured: np.ndarray, gains: Gains,
                   n: int, estimate: DisturbanceReference | None = None) -> tuple[np.ndarray, float, float]:
    """(x*, u, scale) of the NumPy law at ``tick`` on what the C was given; NaN without a law.

    With ``estimate`` (controller.disturbance) u is the law's minus d_hat / g_n, saturated, and
    the estimate moves one tick on, as the C's step does."""
    if law is None:
        return np.full(n + 1, np.nan), math.nan, math.nan
    r_ref = r if r is not None else law.reference_jet(tick, exact_time=True)
    xs_ref = law.generators(r_ref)
    if estimate is None:
        u_ref, scale = law.control(measured, xs_ref, gains)
        return xs_ref, u_ref, scale
    out, scale = law.output(measured, xs_ref, gains)
    scale += abs(estimate.d * estimate.design.inv_g_n)
    u_ref, _ = estimate.step(measured, xs_ref, out, gains)
    return xs_ref, u_ref, scale


TRACED = ("x", "measured", "u", "rc", "xstar", "u_ref", "u_scale", "xstar_ref", "acting")  # Trace's per-tick rows


def _mirrors(model: Model, law: ReferenceLaw | None,
             drive: DriveReference | None) -> tuple[DriveReference | None, DisturbanceReference | None]:
    """The NumPy mirrors of the features after the law: the drive's (when the model has one and there
    is a law to mirror; ``drive`` if given) and the disturbance estimate's."""
    c = model.controller
    if drive is None and law is not None and (c.u_rate_limit is not None or c.following_error is not None):
        drive = DriveReference(model)
    return drive, (DisturbanceReference(model) if c.disturbance is not Disturbance.NONE else None)


def _expected(law: ReferenceLaw | None, tick: int, r: np.ndarray | None, measured: np.ndarray, gains: Gains, n: int,
              estimate: DisturbanceReference | None,
              drive: DriveReference | None) -> tuple[np.ndarray, float, float]:
    """x*, u and its scale of the NumPy reference for one tick: the law (with the estimate), then the drive."""
    xs_ref, u_ref, scale = _reference_law(law, tick, r, measured, gains, n, estimate)
    if drive is not None and law is not None:  # on the state the law saw: NaN e when it is not finite
        e = float(measured[0] - xs_ref[0]) if np.all(np.isfinite(measured)) else math.nan
        _, u_ref, _ = drive.step(u_ref, e)
    return xs_ref, u_ref, scale


def run(
    model: Model,
    ctrl: StepController,
    law: ReferenceLaw | None = None,
    ticks: int | None = None,
    use_step_ref: bool = False,
    on_tick: Callable[[int], None] | None = None,
    drive: DriveReference | None = None,
) -> Trace:
    """Simulate ``ticks`` control periods (default: the simulation duration).

    A run whose true state stops being finite ends there, with ``diverged_at`` set
    (the rows hold the ticks before it); it never carries NaN or Inf on. The plant
    input over tick k is ``input_gain * u_(k - delay_ticks) + input_bias``, and 0
    while no computed u has arrived (k < delay_ticks); ``substeps: auto`` is resolved
    here if the caller has not (``ftcgen.sim.stiffness``).
    ``on_tick(k + 1)`` follows every tick k (``simulate``'s progress bar). With ``law``,
    ``u_ref`` is the law's u through the mirrors of the estimate and the drive features
    (``drive``: pass your own :class:`DriveReference` to call its ``clear_fault`` beside the C's).
    """
    model = resolved(model)
    sim = model.simulation
    assert sim.substeps is not None
    n = model.n
    rate = model.controller.rate_hz
    dt = 1.0 / rate
    count = ticks if ticks is not None else int(round(sim.duration * rate))
    rhs = true_rhs(model)
    sensors = Sensors(model)
    gains = Gains.of(model)
    drive, estimate = _mirrors(model, law, drive)
    if use_step_ref and law is None:
        raise ValueError("step_ref needs the reference law for r")
    x = np.array(sim.x0 if sim.x0 is not None else np.zeros(n), dtype=np.float64)
    out: dict[str, list[object]] = {k: [] for k in TRACED}
    start = ctrl.tick
    diverged_at = None
    computed: list[float] = []  # u of every tick so far: the delay line
    for k in range(count):
        measured = sensors.measure(x).astype(ctrl.dtype).astype(np.float64)
        r = law.reference_jet(start + k, exact_time=True) if (law is not None and use_step_ref) else None
        xstar = ctrl.reference()
        rc, u = ctrl.step_ref(measured, r) if r is not None else ctrl.step(measured)
        xs_ref, u_ref, scale = _expected(law, start + k, r, measured, gains, n, estimate, drive)
        for key, value in (("x", x), ("measured", measured), ("u", u), ("rc", rc), ("xstar", xstar),
                           ("u_ref", u_ref), ("u_scale", scale), ("xstar_ref", xs_ref)):
            out[key].append(value)
        computed.append(u)
        acting = sim.input_gain * computed[k - sim.delay_ticks] + sim.input_bias if k >= sim.delay_ticks else 0.0
        out["acting"].append(acting)
        with np.errstate(all="ignore"):  # overflow is detected just below, not warned about
            x = rk4_hold(rhs, x, acting, dt, sim.substeps)
        if not np.all(np.isfinite(x)):
            diverged_at = start + k + 1
            break
        if on_tick is not None:
            on_tick(k + 1)
    arrays: dict[str, Any] = {k: np.array(v) for k, v in out.items()}
    rows = len(out["x"])
    return Trace(t=(start + np.arange(rows)) * dt, **arrays, diverged_at=diverged_at, u_limits=model.controller.u_limits)
