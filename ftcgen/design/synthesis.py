"""`ftcgen design`: gains from closed-loop poles, a pole pattern, or the fastest pattern the rate allows.

A pattern of bandwidth W puts the n closed-loop poles at W times the normalised
poles of a prototype: ``repeated`` (all at -1), ``butterworth`` (on the unit
circle) or ``bessel`` (scipy's ``besselap`` with ``norm='mag'``: -3 dB at 1 rad/s).
``--bandwidth max`` searches the largest W whose ZOH loop at ``rate_hz`` has a
spectral radius at or below ``max_radius`` (and whose K passes the Hurwitz rule):
a geometric scan finds the feasible interval, bisection its upper end.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence, cast

import numpy as np
import yaml
from scipy.signal import besselap, buttap

from ftcgen.codegen.writer import write_files
from ftcgen.frontend.parse import read_tree
from ftcgen.pipeline import load_model

from ftcgen.design.linear import zoh_spectral_radius
from ftcgen.errors import InputError
from ftcgen.model import GainSource, Model
from ftcgen.symbolic.linearize import feedback_row, linearize
from ftcgen.symbolic.operating import operating_point
from ftcgen.symbolic.placement import gains_for_closed_loop_poles

DEFAULT_MAX_RADIUS = 0.9
_SCAN_DECADES = (-2.0, 7.0)  # W from 1e-2 to 1e7 rad/s
_SCAN_POINTS = 91
_BISECTIONS = 60


class Pattern(enum.Enum):
    REPEATED = "repeated"
    BUTTERWORTH = "butterworth"
    BESSEL = "bessel"


@dataclass(frozen=True)
class Design:
    """A designed ``controller:`` block and the figures behind it."""

    model: Model  # the input model with K replaced (gain source K)
    poles: tuple[complex, ...]  # the requested closed-loop poles, rad/s
    K: tuple[float, ...]
    ell: float
    zoh_spectral_radius: float
    rate_hz: int

    def controller_yaml(self) -> str:
        """The ``controller:`` keys that change, as YAML (K; closed_loop_poles as a comment)."""
        poles = ", ".join(_pole_text(p) for p in self.poles)
        return "\n".join([
            "controller:",
            f"  K: [{', '.join(repr(float(k)) for k in self.K)}]",
            f"  ell: {self.ell!r}",
            f"  # closed-loop poles (tau = 0, linearised): [{poles}] rad/s",
            f"  # ZOH spectral radius at {self.rate_hz} Hz: {self.zoh_spectral_radius:.4g}",
        ])


def _pole_text(p: complex) -> str:
    return f"[{p.real!r}, {p.imag!r}]" if p.imag else repr(float(p.real))


def pattern_poles(pattern: Pattern, n: int, bandwidth: float) -> tuple[complex, ...]:
    """n poles of ``pattern`` scaled to ``bandwidth`` rad/s, conjugates adjacent."""
    if pattern is Pattern.REPEATED:
        unit = np.full(n, -1.0 + 0j)
    elif pattern is Pattern.BUTTERWORTH:
        unit = buttap(n)[1]
    else:
        unit = besselap(n, norm="mag")[1]
    ordered = sorted((complex(p) for p in unit), key=lambda p: (p.real, abs(p.imag), p.imag))
    return tuple(bandwidth * p for p in ordered)


def design(model: Model, poles: Sequence[complex]) -> Design:
    """K at the model's ell that gives ``poles`` (docs/design-and-checks.md, pole placement); InputError if the Hurwitz rule refuses it."""
    c = model.controller
    K = gains_for_closed_loop_poles(model, poles, c.ell)
    designed = dataclasses.replace(model, controller=dataclasses.replace(c, K=K, gain_source=GainSource.K, poles=()))
    return Design(designed, tuple(complex(p) for p in poles), K, c.ell, _radius(designed), c.rate_hz)


def _radius(model: Model) -> float:
    c = model.controller
    A, B = linearize(model, operating_point(model))
    return float(zoh_spectral_radius(A, B, feedback_row(model, c.K, c.ell)[None, :], c.rate_hz))


def _feasible(model: Model, pattern: Pattern, bandwidth: float, max_radius: float) -> Design | None:
    try:
        d = design(model, pattern_poles(pattern, model.n, bandwidth))
    except InputError:
        return None
    return d if d.zoh_spectral_radius <= max_radius else None


def fastest_design(model: Model, pattern: Pattern, max_radius: float = DEFAULT_MAX_RADIUS) -> Design:
    """The largest bandwidth of ``pattern`` whose ZOH spectral radius is at most ``max_radius``."""
    if not (0.0 < max_radius < 1.0):
        raise InputError("--max-radius", f"must be in (0, 1), got {max_radius:g}")
    grid = np.logspace(*_SCAN_DECADES, _SCAN_POINTS)
    ok = [w for w in grid if _feasible(model, pattern, float(w), max_radius) is not None]
    if not ok:
        raise InputError("--bandwidth", f"no {pattern.value} pattern from {grid[0]:g} to {grid[-1]:g} rad/s keeps the "
                                        f"ZOH spectral radius <= {max_radius:g} at {model.controller.rate_hz} Hz")
    lo = float(ok[-1])
    above = grid[grid > lo]
    if not above.size:
        raise InputError("--bandwidth", f"every bandwidth up to {lo:g} rad/s is stable: the search found no upper end")
    hi = float(above[0])
    for _ in range(_BISECTIONS):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if _feasible(model, pattern, mid, max_radius) is not None else (lo, mid)
        if hi / lo < 1 + 1e-9:
            break
    best = _feasible(model, pattern, lo, max_radius)
    assert best is not None  # lo stays feasible throughout the bisection
    return best


def design_gains(model: Model, closed_loop_poles: Sequence[complex | Sequence[float]] | None = None,
           pattern: str | None = None, bandwidth: float | str | None = None,
           max_radius: float = DEFAULT_MAX_RADIUS) -> Design:
    """Gains K that place the closed-loop poles of the tau = 0 law (docs/design-and-checks.md, pole placement).

    Parameters
    ----------
    model : Model
        The plant, reference and controller settings (its ell and rate are kept).
    closed_loop_poles : sequence, optional
        n poles in rad/s; a complex pole as a complex number or [re, im], conjugates included.
    pattern : {'repeated', 'butterworth', 'bessel'}, optional
        Instead of explicit poles: a prototype scaled to ``bandwidth``.
    bandwidth : float or 'max', optional
        rad/s, or ``'max'``: the fastest pattern whose ZOH spectral radius at the
        model's rate is at most ``max_radius``.

    Returns
    -------
    Design
        ``K``, ``ell``, ``poles``, ``zoh_spectral_radius`` and ``model`` (the input with the new K).
    """
    if (closed_loop_poles is None) == (pattern is None):
        raise InputError("design", "give exactly one of closed_loop_poles or pattern (with bandwidth)")
    if closed_loop_poles is not None:
        poles = [complex(p[0], p[1]) if isinstance(p, (list, tuple)) else complex(cast(complex, p))  # also "1+2j"
                 for p in closed_loop_poles]
        return design(model, poles)
    shape = Pattern(pattern)
    if bandwidth == "max":
        return fastest_design(model, shape, max_radius)
    if not isinstance(bandwidth, (int, float)) or not bandwidth > 0:
        raise InputError("bandwidth", f"expected a positive number of rad/s or 'max', got {bandwidth!r}")
    return design(model, pattern_poles(shape, model.n, float(bandwidth)))



def design_command(path: Path, sets: Sequence[str], closed_loop_poles: str | None, pattern: str | None,
                   bandwidth: str | None, max_radius: float, output: Path | None) -> str:
    """What ``ftcgen design`` prints (and, with ``output``, the model file it writes)."""
    if (closed_loop_poles is None) == (pattern is None):
        raise InputError("design", "give exactly one of --closed-loop-poles or --pattern (with --bandwidth)")
    if closed_loop_poles is not None:
        overrides = [*sets, "controller.K=null", "controller.poles=null",
                     f"controller.closed_loop_poles={closed_loop_poles}"]
        model = load_model(path, overrides)
        result = design(model, model.controller.poles)
    else:
        if bandwidth is None:
            raise InputError("--bandwidth", "needed with --pattern: a number of rad/s or max")
        model = load_model(path, sets)
        shape = Pattern(pattern)
        if bandwidth == "max":
            result = fastest_design(model, shape, max_radius)
        else:
            result = design(model, pattern_poles(shape, model.n, _bandwidth(bandwidth)))
    if output is not None:
        _write_model(path, sets, result, output)
    return result.controller_yaml()


def _bandwidth(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError("--bandwidth", f"expected a number of rad/s or max, got {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise InputError("--bandwidth", f"must be a positive finite number, got {text!r}")
    return value


def _write_model(path: Path, sets: Sequence[str], result: Design, output: Path) -> None:
    tree = read_tree(path, sets)
    controller = {k: v for k, v in tree["controller"].items() if k not in ("K", "poles", "closed_loop_poles")}
    tree["controller"] = {"K": [float(k) for k in result.K], **controller}
    header = (f"# Written by ftcgen design from {path.name}: K places the closed-loop poles "
              f"{[_pole_text(p) for p in result.poles]} (rad/s). Comments of the input are not kept.\n")
    write_files(output.parent, {output.name: header + yaml.safe_dump(tree, sort_keys=False)})
