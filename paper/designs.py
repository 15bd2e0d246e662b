"""The controllers of Tables II and III at the paper's own settings, and the rules that fix what it leaves open.

Literal setting (the paper's printed numbers): PD kp in {0.3 .. 0.9}, kd = 0.01; FTC
K = [0.5, 0.01, 0.1, 0.01], ell = 1, tau in {0 .. -0.15}; ell in {1 .. 1.15} at
tau = -0.1; k1 in {0.3 .. 0.6} at tau = -0.1 and ell = 1.1 (the captions of Figs. 7
and 10); FTC1 = K [0.4, ...], ell 1.1, tau -0.1; FTC2 = K [0.5, ...], ell 1, tau -0.15
(Figs. 11-12). The predictive horizons are not printed: each OC gets the T whose
initial torque equals its FTC's (the paper's fairness rule, Sec. IV-E), computed by
:func:`equal_torque_horizon`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ftcgen.designs.input_gain import largest_stable_gain, max_stable_input_gain, true_loop
from ftcgen.designs.linear import zoh_spectral_radius
from ftcgen.model import Model
from ftcgen.pipeline import load_model
from ftcgen.sim.baselines import Predictive
from ftcgen.sim.reference import Gains, ReferenceLaw

from paper.conditions import FILES, SETPOINT, U_LIMIT

K_PAPER = (0.5, 0.01, 0.1, 0.01)
K_CHAIN = (1.0, 4.0, 6.0, 4.0)  # (s + 1)^4
ELL_CHAIN = 150.0


@dataclass(frozen=True)
class Design:
    """One row: its block and label in the paper's tables, and the overrides that make it."""

    block: str  # "PD", "tau", "ell", "k1", "OC", "FTC"
    label: str  # the paper's parameter label, e.g. "τ = −0.05"
    overrides: tuple[str, ...]
    pd_gains: tuple[float, float] | None = None  # (kp, kd) of a PD row
    horizon: float | None = None  # T of a predictive row (s)

    @property
    def key(self) -> tuple[str, str]:
        return (self.block, self.label)


def _num(x: float) -> str:
    return f"{x:g}".replace("-", "−")


def ftc(block: str, label: str, K: Sequence[float], ell: float, tau: float) -> Design:
    return Design(block, label, ("controller.poles=null", f"controller.K=[{', '.join(repr(float(k)) for k in K)}]",
                                 f"controller.ell={ell!r}", f"controller.tau={tau!r}"))


IMPLICIT = "controller.discretisation=implicit"


def implicit(design: Design) -> Design:
    """The same row with the implicit discretisation of the law (docs/implicit.md)."""
    return Design(design.block, design.label, (*design.overrides, IMPLICIT), design.pd_gains, design.horizon)


def pd(kp: float, kd: float = 0.01) -> Design:
    return Design("PD", f"kp = {_num(kp)}", ("controller.law=pd", f"controller.kp={kp!r}", f"controller.kd={kd!r}"),
                  pd_gains=(kp, kd))


def predictive(label: str, horizon: float) -> Design:
    return Design("OC", label, ("controller.law=predictive", f"controller.horizon={horizon!r}"), horizon=horizon)


def table_ii(setting: str) -> dict[str, list[Design]]:
    """Table II's blocks; in the chain setting ell is a factor on 150 and k1 a factor on 1 (k1 / 0.5)."""
    K0, ell0, k1_0 = (K_PAPER, 1.0, 0.5) if setting == "literal" else (K_CHAIN, ELL_CHAIN, 1.0)
    blocks: dict[str, list[Design]] = {}
    if setting == "literal":
        blocks["PD"] = [pd(kp) for kp in (0.3, 0.5, 0.7, 0.9)]
    blocks["tau"] = [ftc("tau", f"τ = {_num(t)}", K0, ell0, t) for t in (0.0, -0.05, -0.1, -0.15)]
    blocks["ell"] = [ftc("ell", f"ℓ = {_num(f)}", K0, ell0 * f, -0.1) for f in (1.0, 1.05, 1.1, 1.15)]
    blocks["k1"] = [ftc("k1", f"k1 = {_num(k1)}", (k1 / 0.5 * k1_0, *K0[1:]), ell0 * 1.1, -0.1)
                    for k1 in (0.3, 0.4, 0.5, 0.6)]
    return blocks


def ftc1() -> Design:
    return ftc("FTC", "FTC1", (0.4, *K_PAPER[1:]), 1.1, -0.1)


def ftc2() -> Design:
    return ftc("FTC", "FTC2", K_PAPER, 1.0, -0.15)


def table_iii() -> list[Design]:
    """OC1/OC2 with the horizon of equal initial torque to FTC1/FTC2, then FTC1 and FTC2."""
    return [predictive("OC1", equal_torque_horizon(ftc1())), predictive("OC2", equal_torque_horizon(ftc2())),
            ftc1(), ftc2()]


def literal_model(design: Design, extra: Sequence[str] = ()) -> Model:
    """The design on the literal file, set-point reference, the paper's command limits."""
    return load_model(FILES["literal"], [f"controller.u_limits=[{-U_LIMIT}, {U_LIMIT}]", f"reference={SETPOINT}",
                                         *design.overrides, *extra])


def initial_torque(model: Model) -> float:
    """u at tick 0 from the file's x0 (at rest) with the set-point, unsaturated (NumPy law of docs/mathematics.md, the law)."""
    law = ReferenceLaw(model)
    x0 = np.zeros(model.n) if model.simulation.x0 is None else np.asarray(model.simulation.x0, dtype=np.float64)
    gains = Gains.of(model)
    u, _ = law.control(x0, law.generators(law.reference_jet(0)), Gains(gains.K, gains.tau, gains.ell, -math.inf, math.inf))
    return u


def predictive_law(horizon: float = 0.01) -> Predictive:
    """The predictive baseline on the literal file (set-point); its horizon is the attribute ``T``."""
    return Predictive(literal_model(predictive("OC", horizon)))


def predictive_torque(ctrl: Predictive) -> float:
    """The predictive law's u at tick 0, at rest, with the set-point (unsaturated)."""
    return ctrl.control(np.zeros(ctrl.rho), ctrl.law.reference_jet(0))


def equal_torque_horizon(design: Design, rtol: float = 1e-12) -> float:
    """The horizon T at which the predictive law's initial torque equals ``design``'s (bisection in log T).

    The predictive torque falls monotonically with T (kappa_0 T^-4 on the step), so the root is unique.
    One SymPy build serves every T: the law reads its horizon from ``T`` at each call.
    """
    target = abs(initial_torque(literal_model(design)))
    ctrl = predictive_law()
    lo, hi = 1e-5, 1.0  # |u(lo)| > target > |u(hi)| for any torque between 1e-2 and 1e15 N m
    while hi > lo * (1 + rtol):
        ctrl.T = math.sqrt(lo * hi)
        if abs(predictive_torque(ctrl)) > target:
            lo = ctrl.T
        else:
            hi = ctrl.T
    return math.sqrt(lo * hi)


def predictive_row(horizon: float) -> np.ndarray:
    """The predictive law on the (linear) SEA as u = u* - F (x - x*): its row F, read off the law (affine in x)."""
    ctrl = predictive_law(horizon)
    r = np.zeros(ctrl.rho + 1)
    u0 = ctrl.control(np.zeros(4), r)
    return np.array([u0 - ctrl.control(np.eye(4)[j], r) for j in range(4)])


def feedback_rows(designs: Sequence[Design]) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """(A, B) of the literal file's nominal plant at the set-point and the tau = 0 row of each design."""
    base = literal_model(ftc("tau", "", K_PAPER, 1.0, 0.0))
    A, B, _ = true_loop(base)
    rows = []
    for d in designs:
        if d.pd_gains is not None:
            rows.append(np.array([*d.pd_gains, 0.0, 0.0]))
        elif d.horizon is not None:
            rows.append(predictive_row(d.horizon))
        else:
            m = literal_model(d, ["controller.tau=0"])
            rows.append(true_loop(m)[2])
    return A, B, rows


def largest_stable_gains(designs: Sequence[Design], rate_hz: float = 1000.0) -> list[float]:
    """max_stable_input_gain of each design at ``rate_hz`` (PD and OC through their feedback rows)."""
    A, B, rows = feedback_rows(designs)
    out = []
    for d, F in zip(designs, rows):
        if d.pd_gains is not None or d.horizon is not None:
            out.append(_bisect_gain(A, B, F, rate_hz))
        else:
            out.append(max_stable_input_gain(literal_model(d, ["controller.tau=0"]), rate_hz=rate_hz))
    return out


def _bisect_gain(A: np.ndarray, B: np.ndarray, F: np.ndarray, rate_hz: float) -> float:
    """The largest g < 1e4 with ZOH radius < 1 for (A, g B, F), as design.input_gain scans then bisects."""
    return largest_stable_gain(lambda g: zoh_spectral_radius(A, g * B, F, rate_hz) < 1.0)


GAIN_MARGIN = 2.0  # 6 dB, the textbook minimum


def stable_gain(largest: Sequence[float]) -> tuple[float, float]:
    """(g_s, g_min) from the largest stable gains of every row: g_min is their minimum, and g_s gives each
    row a gain margin of at least 2 (6 dB) at 1 kHz: g_min / 2, rounded down to 2 digits."""
    g_min = min(largest)
    digits = 10 ** (math.floor(math.log10(g_min / GAIN_MARGIN)) - 1)
    return math.floor(g_min / GAIN_MARGIN / digits) * digits, g_min


def near_limit_gain(g_min: float) -> float:
    """90 % of the smallest largest-stable gain, rounded down to 2 digits: every row stable, the least damped
    nearly oscillatory (the hypothesis that the paper's overshoots come from a loop close to its limit)."""
    digits = 10 ** (math.floor(math.log10(0.9 * g_min)) - 1)
    return math.floor(0.9 * g_min / digits) * digits


def all_literal() -> list[Design]:
    return [d for block in table_ii("literal").values() for d in block] + table_iii()
