"""The simulator's stiffness guard: how many RK4 substeps the true plant needs (docs/simulation.md, substeps).

Classical RK4 is stable for h lambda on the real axis down to about -2.79; we ask
h |lambda|max <= 2 (a margin for complex pairs and for the nonlinearity) of the
Jacobian of the true plant (``ftcgen.symbolic.plant``: model dynamics, true
parameters, disturbance terms with their scales), evaluated numerically at the
initial state (u = 0) and at the steady state x*(t), u*(t) of the reference
(``ftcgen.sim.reference``) sampled over the run. A friction term such as
``tanh(dq_m/0.002)/m_m`` is steepest where the velocity crosses zero, which both
the initial state at rest and a moving reference visit.

``substeps: auto`` takes the smallest power of two, at least :data:`MIN_AUTO`, that
meets the bound, capped at :data:`CAP` (with a note: past that a run costs minutes in
NumPy, and a model that needs more is better rewritten, e.g. a smoother friction);
an explicit count that violates it runs as given, with a warning line naming the
state equation that dominates and the substeps needed. After a ``simulate`` run,
:func:`recheck` evaluates the same Jacobian at the states and inputs the run actually
visited (a transient can cross a steep region that neither x0 nor x*(t) touches) and
warns, in one line, when they needed more substeps than the run had.

A sweep or Monte Carlo changes the true plant per run (parameters, disturbance scales),
and one stiffer run (a lighter motor, twice the friction) can need more substeps than the
file's: :func:`resolve_runs` evaluates the same points for every run's folded values (up
to :data:`RUNS_CHECKED` of them, always including the runs where each value is smallest
and largest) and resolves ``auto`` for the stiffest, since the C batch runs one substep
count for all of them.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
import sympy as sp
from scipy.linalg import matrix_balance

from ftcgen.model import Model, ReferenceKind
from ftcgen.sim.reference import ReferenceLaw
from numpy.typing import NDArray

from ftcgen.symbolic.plant import folded_names, true_dynamics, true_values
from ftcgen.model import symbol, symbol_values

BOUND = 2.0  # h |lambda|max allowed
MIN_AUTO = 8
CAP = 1024
SAMPLES = 256  # points of the reference over the run
VISITED = 20_000  # ticks of a finished run re-checked (all of a run up to 20 s at 1 kHz)
EIG_BATCH = 512  # eigenvalue problems solved at a time
BOUND_BATCH = 65536  # (run, point) Jacobians evaluated per vectorised call
REFINED = 8  # steepest ticks whose neighbouring segments a failed re-check searches
SEGMENT = 64  # points per segment searched
RUNS_CHECKED = 16384  # distinct plants of a sweep / Monte Carlo checked at most (besides each value's extremes)


@dataclass(frozen=True)
class Stiffness:
    """The largest |eigenvalue| of the true plant's Jacobian over the sampled points."""

    lam: float  # 1/s
    state: str  # the state equation with the largest row of the Jacobian there (Gershgorin)
    t: float | None  # time of the reference point; None: the initial state

    def needed(self, dt: float) -> int:
        """Fewest substeps of a tick of length ``dt`` with h |lambda|max <= BOUND."""
        return max(1, math.ceil(dt * self.lam / BOUND * (1.0 - 1e-12)))


def auto_substeps(needed: int) -> int:
    """The smallest power of two >= max(needed, MIN_AUTO), at most CAP."""
    return min(CAP, max(MIN_AUTO, 1 << max(0, needed - 1).bit_length()))


def _points(model: Model) -> list[tuple[np.ndarray, float, float | None]]:
    """(x, u, t) where the Jacobian is evaluated: x0 with u = 0, then x*(t), u*(t) along the reference."""
    sim = model.simulation
    n = model.n
    points: list[tuple[np.ndarray, float, float | None]] = [
        (np.array(sim.x0 if sim.x0 is not None else [0.0] * n, dtype=np.float64), 0.0, None)]
    if model.reference.kind is ReferenceKind.EXTERNAL:
        return points
    law = ReferenceLaw(model)
    rate = model.controller.rate_hz
    ticks = max(1, int(round(sim.duration * rate)))
    for tick in np.unique(np.linspace(0, ticks, min(SAMPLES, ticks + 1)).round().astype(int)):
        xs = law.generators(law.reference_jet(int(tick)))
        points.append((xs[:n], float(xs[n]), int(tick) / rate))
    return points


def _jacobian(model: Model) -> Callable[[np.ndarray, float], Any]:
    """d f / d x of the true plant as a NumPy function of (x, u)."""
    xs, u = model.state_symbols, model.input_symbol
    f = sp.Matrix(true_dynamics(model)).xreplace(symbol_values(true_values(model)))
    # d sign / dx is a Dirac delta: zero wherever it can be evaluated.
    J = f.jacobian(xs).replace(sp.DiracDelta, lambda *args: sp.Integer(0))
    return sp.lambdify([xs, u], J, modules="numpy")


def _each(model: Model, points: Sequence[tuple[np.ndarray, float, float | None]]) -> list[Stiffness]:
    """|lambda| max at each of ``points`` (x, u, t); 0 where the Jacobian is not finite."""
    jac = _jacobian(model)
    out = []
    with np.errstate(all="ignore"):
        for x, uu, t in points:
            m = np.array(jac(x, uu), dtype=np.float64).reshape(model.n, model.n)
            if not np.all(np.isfinite(m)):
                out.append(Stiffness(0.0, model.states[-1], t))
                continue
            lam = float(np.max(np.abs(np.linalg.eigvals(m))))
            out.append(Stiffness(lam, model.states[int(np.argmax(np.abs(m).sum(axis=1)))], t))
    return out


def _worst(model: Model, points: Sequence[tuple[np.ndarray, float, float | None]]) -> Stiffness:
    """|lambda|max over ``points`` (x, u, t); non-finite Jacobians are skipped."""
    return max(_each(model, points), key=lambda s: s.lam, default=Stiffness(0.0, model.states[-1], None))


def stiffness(model: Model) -> Stiffness:
    """|lambda|max of d f / d x of the true plant over :func:`_points`."""
    return _worst(model, _points(model))


def _between(x: np.ndarray, acting: np.ndarray, k: int, rate: float) -> list[tuple[np.ndarray, float, float | None]]:
    """Points on the straight segments from tick k-1 to k and k to k+1 (the input held over each)."""
    points: list[tuple[np.ndarray, float, float | None]] = []
    for a in (k - 1, k):
        if 0 <= a and a + 1 < len(x):
            for f in np.linspace(0.0, 1.0, SEGMENT + 1)[1:-1]:
                points.append((x[a] + f * (x[a + 1] - x[a]), float(acting[a]), (a + float(f)) / rate))
    return points


def recheck(model: Model, x: np.ndarray, acting: np.ndarray) -> str | None:
    """After a run: the warning line if the visited states (rows of ``x``, the plant inputs ``acting``
    over each tick) needed more substeps than the run's, else None.

    Checks every tick, up to VISITED of them (evenly spread beyond). When they need more substeps than
    the run had, the segments between the REFINED steepest ticks and their neighbours are searched
    too: an unstable run jumps across a narrow steep band (a friction's zero crossing) and its ticks land
    on the band's flanks, and a count advised from the flanks is too few once the rerun passes the centre.
    A steep region crossed between two ticks that are themselves flat is not seen."""
    sim = model.simulation
    assert sim.substeps is not None
    if len(x) == 0:
        return None
    rate = model.controller.rate_hz
    ticks = np.unique(np.linspace(0, len(x) - 1, min(VISITED, len(x))).round().astype(int))
    each = _each(model, [(x[k], float(acting[k]), int(k) / rate) for k in ticks])
    s = max(each, key=lambda e: e.lam)
    if s.needed(1.0 / rate) <= sim.substeps:
        return None
    for i in sorted(range(len(each)), key=lambda i: -each[i].lam)[:REFINED]:
        s = max([s, *_each(model, _between(x, acting, int(ticks[i]), rate))], key=lambda e: e.lam)
    needed = s.needed(1.0 / rate)
    assert s.t is not None
    return (f"simulation.substeps: warning: on the way the run reached h |lambda|max = "
            f"{s.lam / rate / sim.substeps:.3g} > {BOUND:g} with {sim.substeps} substeps (the {s.state} equation "
            f"at t = {s.t:.4g} s, |lambda|max = {s.lam:.4g} 1/s, a state neither x0 nor the reference visits); "
            f"needs {needed} substeps: rerun with simulation.substeps={auto_substeps(needed) if needed <= CAP else needed}")


def resolve(model: Model) -> tuple[Model, str | None]:
    """The model with its substeps resolved, and the one line to tell (a cap note, a warning) or None."""
    s = stiffness(model)
    return _settle(model, s, _where(s))


def _where(s: Stiffness) -> str:
    return f"the {s.state} equation, " + ("at x0" if s.t is None else f"along the reference at t = {s.t:.4g} s")


def _settle(model: Model, s: Stiffness, where: str, what: str | None = None, scope: str = "") -> tuple[Model, str | None]:
    """``auto`` resolved for ``s`` (or an explicit count checked against it) and the line to tell, or None.

    ``what``: None for the file's own run; else what one run of a batch is called ("grid point", "run"),
    whose stiffest is ``s``: the lines say so, and a note tells when that needs more than the file's run."""
    sim = model.simulation
    dt = 1.0 / model.controller.rate_hz
    needed = s.needed(dt)
    stiffest = f" in the stiffest {what}" if what is not None else ""
    if sim.substeps is None:
        chosen = auto_substeps(needed)
        own = auto_substeps(stiffness(model).needed(dt)) if what is not None else chosen
        line = None
        if needed > CAP:
            line = (f"simulation.substeps: note: auto capped at {CAP}; h |lambda|max <= {BOUND:g} needs {needed}"
                    f"{stiffest} (|lambda|max = {s.lam:.4g} 1/s, {where}){scope}; RK4 may be unstable there")
        elif chosen > own:
            line = (f"simulation.substeps: note: auto gives {chosen} for every {what}, for the stiffest ({where}, "
                    f"|lambda|max = {s.lam:.4g} 1/s){scope}; the file's own run needs {own}")
        return dataclasses.replace(model, simulation=dataclasses.replace(sim, substeps=chosen)), line
    if needed > sim.substeps:
        return model, (f"simulation.substeps: warning: {sim.substeps} substeps give h |lambda|max = "
                       f"{dt / sim.substeps * s.lam:.3g} > {BOUND:g}{stiffest} ({where}, |lambda|max = "
                       f"{s.lam:.4g} 1/s){scope}; needs {needed} substeps (or auto)")
    return model, None


def _runs_jacobian(model: Model) -> Callable[..., list[Any]]:
    """The n*n entries of d f / d x of the true plant, NumPy functions of (x, u, folded values)."""
    xs, u = model.state_symbols, model.input_symbol
    J = sp.Matrix(true_dynamics(model)).jacobian(xs).replace(sp.DiracDelta, lambda *args: sp.Integer(0))
    return sp.lambdify([xs, u, [symbol(k) for k in folded_names(model)]], list(J), modules="numpy")


def _checked_rows(folded: NDArray[np.float64]) -> tuple[NDArray[np.intp], bool]:
    """Indices of the distinct rows to check, and whether that is all of them."""
    _, first = np.unique(folded, axis=0, return_index=True)
    if len(first) <= RUNS_CHECKED:
        return np.sort(first), True
    ends = {int(i) for col in folded.T for i in (np.argmin(col), np.argmax(col))}
    spread = np.linspace(0, len(folded) - 1, RUNS_CHECKED).round().astype(np.intp)
    return np.array(sorted(ends | {int(i) for i in spread}), dtype=np.intp), False


def runs_stiffness(model: Model, folded: NDArray[np.float64]) -> tuple[Stiffness, int, bool]:
    """|lambda|max over :func:`_points` for the runs whose folded values are the rows of ``folded``
    (``symbolic.plant.folded_names`` order); the run where it is largest; whether every run was checked.

    |lambda|max is at most the largest absolute row sum of T^-1 J T for any diagonal T (Gershgorin on a
    similar matrix; T balances the first run's Jacobians, so the bound is tight): the bound is computed
    for every run and point, and eigenvalues only for the (run, point) pairs whose bound, largest first,
    still beats the stiffest pair found."""
    entries = _runs_jacobian(model)
    points = _points(model)
    X = np.array([p[0] for p in points], dtype=np.float64).T
    U = np.array([p[1] for p in points], dtype=np.float64)
    n, P = model.n, len(points)
    values = np.asarray(folded, dtype=np.float64)
    rows, every = _checked_rows(values)

    def jacobians(run: NDArray[np.intp], at: NDArray[np.intp]) -> NDArray[np.float64]:
        """(len, n, n): the Jacobian of run ``run[i]`` at point ``at[i]``."""
        vals = entries(list(X[:, at]), U[at], list(values[run].T))
        return np.stack([np.broadcast_to(np.asarray(v, dtype=np.float64), run.shape) for v in vals],
                        axis=-1).reshape(len(run), n, n)

    with np.errstate(all="ignore"):
        def pairs(flat: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
            return rows[flat // P], flat % P  # (run, point) of flat index run-major

        first = np.abs(jacobians(*pairs(np.arange(P))))
        first = np.where(np.isfinite(first), first, 0.0).max(axis=0)
        scale = np.diag(matrix_balance(first, permute=False)[1]) if np.any(first) else np.ones(n)
        similar = scale[None, :] / scale[:, None]  # (T^-1 J T)_ij = J_ij t_j / t_i
        bound = np.empty(len(rows) * P)
        for lo in range(0, len(bound), BOUND_BATCH):
            M = jacobians(*pairs(np.arange(lo, min(lo + BOUND_BATCH, len(bound)))))
            b = (np.abs(M) * similar).sum(axis=2).max(axis=1)
            bound[lo:lo + BOUND_BATCH] = np.where(np.all(np.isfinite(M), axis=(1, 2)), b, -1.0)
        best, worst_run = Stiffness(0.0, model.states[-1], None), 0
        order = np.argsort(-bound, kind="stable")
        for lo in range(0, len(order), EIG_BATCH):
            pick = order[lo:lo + EIG_BATCH]
            pick = pick[bound[pick] > best.lam]
            if pick.size == 0:
                break
            run, at = pairs(pick)
            M = jacobians(run, at)
            lam = np.max(np.abs(np.linalg.eigvals(M)), axis=1)
            k = int(np.argmax(lam))
            if lam[k] > best.lam:
                best = Stiffness(float(lam[k]), model.states[int(np.argmax(np.abs(M[k]).sum(axis=1)))],
                                 points[int(at[k])][2])
                worst_run = int(run[k])
    return best, worst_run, every


def resolve_runs(model: Model, folded: NDArray[np.float64], what: str = "run") -> tuple[Model, str | None]:
    """:func:`resolve` for a batch of runs (a sweep's points, a Monte Carlo's samples) that share one substep
    count: ``auto`` for the stiffest run, or a warning when an explicit count is too few for one of them.

    ``folded``: each run's folded values (the first columns of its plant row, ``codegen.plant_row``).
    The line says which run (0-based, in the batch's order) needed the most."""
    s, run, every = runs_stiffness(model, folded)
    scope = "" if every else f" (checked on {RUNS_CHECKED} of the {len(folded)} runs and the extremes of every value)"
    return _settle(model, s, f"{what} {run}, {_where(s)}", what, scope)


def resolved(model: Model) -> Model:
    """The model with an int ``substeps`` (auto resolved, quietly); unchanged if already explicit."""
    return model if model.simulation.substeps is not None else resolve(model)[0]


def tell(line: str | None, source: str) -> None:
    """The line of :func:`resolve` on stderr (``ftcgen: <file>: ...``), once all input is validated.

    Bad input is exactly one line (docs/cli.md, exit codes), so callers tell only when the run starts.
    """
    if line is not None:
        print(f"ftcgen: {source}: {line}", file=sys.stderr)
