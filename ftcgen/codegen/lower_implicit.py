"""Lower the implicit law (``controller.discretisation: implicit``, docs/implicit.md): v by a fixed-count solve.

The explicit law's v = -sum k_i sig(z_i)^p_i becomes the v of the implicit Euler step of the nominal
chain, z+_i = z_i + h_i z+_(i+1), z+_n = z_n + h_n v, with v = -sum k_i sig(z+_i)^p_i. The step
writes z+ = a + s v (a, s from z and h_i = ell step_i, s_i > 0), starts from the terms t_i at v = 0
(their sum S0 bounds the root: it lies between 0 and -S0) and takes a fixed number of Newton
steps on g_i(t_i) = a_i - s_i sum t, g_i(t) = sig(t / k_i)^(1 / p_i), whose Jacobian is diagonal
plus rank one. v = -sum t, projected onto [min(0, -S0), max(0, -S0)]; the step's tail forms u and
saturates it as for the explicit law. ``ftcgen.sim.implicit_law`` is the NumPy twin, operation for
operation.

The inverse powers have exponents 1 / p_i > 1: libm's pow takes them directly; the fast powers take
exponents in [2^-5, 1], so ``spow: fast`` (and fast16) evaluates sig(u)^(1 / (32 p_i)) and squares
it five times (32 p_i >= 1 since p_i >= 2^-5): the relative error grows 32-fold (float: about
64 ulp, well inside what a Newton step needs; the converged root's error is bounded by it).
"""

from __future__ import annotations

from dataclasses import replace

from ftcgen.codegen.cunit import PowerFragments
from ftcgen.codegen.printer import Assign, Declare, Eval, For, Function, If, Return, ScalarCPrinter, Stmt
from ftcgen.model import Model, Scalar, Spow
from ftcgen.symbolic.weights import implicit_steps

ROOT_SQUARINGS = 5  # the fast inverse power: (|u|^(q / 32))^32, q = 1 / p_i


def lower_implicit(model: Model, printer: ScalarCPrinter, power: PowerFragments) -> PowerFragments:
    """``power`` with the law's statements replaced by the implicit solve and its derived members added."""
    name, NAME, n = model.name, model.name.upper(), model.n
    real = f"{name}_real"
    fast = model.codegen.spow is not Spow.LIBM
    steps = implicit_steps(model)
    table = Declare(f"static const {real}", (f"{name}_link[{NAME}_N]",),
                    value=printer.initializer([printer.literal(float(h)) for h in steps]),
                    comment="h_i / ell of the implicit Euler step of the nominal chain (docs/implicit.md)")
    support = (*power.support, *printer.lines([table]))
    fields, cdef, fill, copy = _members(model, printer, fast)
    if fast:
        support = (*support, *printer.lines([_fast_inverse(model, printer)]))
    return replace(power, support=support, law_locals=printer.lines(_locals(real, NAME)),
                   law_body=printer.lines(_law(model, printer, fast)),
                   derived_fields=(*power.derived_fields, *fields), cdef_derived=(*power.cdef_derived, *cdef),
                   fill_body=(*power.fill_body, *fill), copy_body=(*power.copy_body, *copy))


def _prepared_names(scalar: Scalar) -> tuple[str, ...]:
    return ("iexpo_q", "iexpo_c", "iexpo_lim") if scalar is Scalar.FLOAT else ("iexpo_hi", "iexpo_lo", "iexpo_lim")


def _members(model: Model, printer: ScalarCPrinter,
             fast: bool) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    """The derived members (h_i, the inverse exponents), their cffi declaration, _derive's fill and _copy."""
    name, NAME, n, scalar = model.name, model.name.upper(), model.n, model.codegen.scalar
    real = f"{name}_real"
    members = [("hstep", real, "h_i = ell step_i: the implicit step's links"),
               ("iexpo", real, "1 / (32 p_i): the fast inverse power's exponent" if fast else "1 / p_i")]
    if fast:
        bits = "uint32_t" if scalar is Scalar.FLOAT else "uint64_t"
        pair = bits if scalar is Scalar.FLOAT else real
        q, c, lim = _prepared_names(scalar)
        members += [(q, pair, "1 / (32 p_i) prepared for the fast power"), (c, pair, ""), (lim, bits, "")]
    fields = printer.lines([Declare(t, (f"{m}[{NAME}_N]",), comment=text) for m, t, text in members])
    cdef = printer.lines([Declare(t, (f"{m}[{n}]",)) for m, t, _ in members])
    one = printer.literal(1.0)
    inverse = f"{one} / ({printer.literal(32.0)} * d->expo[i])" if fast else f"{one} / d->expo[i]"
    body: list[Stmt] = [If(f"!(p->k[i] > {printer.literal(0.0)})", (Return(f"{NAME}_EPARAM"),),
                           comment="the solve needs every term increasing in v (docs/implicit.md)"),
                        Assign("d->hstep[i]", f"p->ell * {name}_link[i]"), Assign("d->iexpo[i]", inverse)]
    if fast:
        q, c, lim = _prepared_names(scalar)
        body.append(Eval(f"{name}_fast_spow_prepare(d->iexpo[i], &d->{q}[i], &d->{c}[i], &d->{lim}[i])"))
    fill = printer.lines([For("i", "0", f"{NAME}_N", tuple(body))])
    copy = printer.lines([For("i", "0", f"{NAME}_N", tuple(Assign(f"dst->{m}[i]", f"src->{m}[i]") for m, _, _ in members))])
    return fields, cdef, fill, copy


def _fast_inverse(model: Model, printer: ScalarCPrinter) -> Function:
    """sig(a)^q from the fast power of exponent q / 32: five squarings, then a's sign."""
    name, real, scalar = model.name, f"{model.name}_real", model.codegen.scalar
    q, c, lim = _prepared_names(scalar)
    if scalar is Scalar.FLOAT:
        params, args = f"uint32_t {q}, uint32_t {c}, uint32_t {lim}", f"a, {q}, {c}, {lim}"
    else:
        params, args = f"{real} p, {real} {q}, {real} {c}, uint64_t {lim}", f"a, p, {q}, {c}, {lim}"
    squares = tuple(Assign("r", "r * r") for _ in range(ROOT_SQUARINGS))
    return Function(f"static inline {real} {name}_inverse_power({real} a, {params})", (
        Declare(real, ("r",), value=f"{name}_fast_spow_prepared({args})"),
        *squares,
        Return(f"(a < {printer.literal(0.0)}) ? -r : r")),
        comment="sig(a)^q, q = 32 times the prepared exponent: the fast power's sig(a)^(q / 32), squared five times.")


def _calls(model: Model, fast: bool) -> tuple[str, str]:
    """Format strings (argument ``{}``) of the forward power sig(.)^p_i and the inverse sig(.)^(1 / p_i)."""
    name, scalar = model.name, model.codegen.scalar
    if not fast:
        return f"{name}_spow({{}}, d->expo[i])", f"{name}_spow({{}}, d->iexpo[i])"
    q, c, lim = _prepared_names(scalar)
    if scalar is Scalar.FLOAT:
        return (f"{name}_fast_spow_prepared({{}}, d->expo_q[i], d->expo_c[i], d->expo_lim[i])",
                f"{name}_inverse_power({{}}, d->{q}[i], d->{c}[i], d->{lim}[i])")
    return (f"{name}_fast_spow_prepared({{}}, d->expo[i], d->expo_hi[i], d->expo_lo[i], d->expo_lim[i])",
            f"{name}_inverse_power({{}}, d->iexpo[i], d->{q}[i], d->{c}[i], d->{lim}[i])")


def _locals(real: str, NAME: str) -> tuple[Stmt, ...]:
    return (Declare(real, tuple(f"{a}[{NAME}_N]" for a in ("a", "s", "t")), comment="z+ = a + s v; the terms"),
            Declare(real, ("s0",)), Declare("int", ("i",)))


def _solve_locals(real: str, NAME: str, iterations: int) -> tuple[Stmt, ...]:
    """The Newton steps' own variables, declared in the branch that uses them."""
    names = ("g", "sum", "num", "den") if iterations >= 1 else ("sum",)
    out: list[Stmt] = [Declare(real, names)]
    if iterations >= 1:
        out.insert(0, Declare(real, (f"res[{NAME}_N]", f"e[{NAME}_N]"), comment="Newton's residuals, 1 / g_i'"))
    if iterations >= 2:
        out.append(Declare("int", ("it",)))
    return tuple(out)


def _newton(model: Model, printer: ScalarCPrinter, inverse: str | None) -> tuple[Stmt, ...]:
    """One Newton step on g_i(t_i) = a_i - s_i sum t; ``inverse`` None: the first, from the terms at v = 0
    (g_i(t_i) = a_i, so no power)."""
    NAME = model.name.upper()
    zero, one = printer.literal(0.0), printer.literal(1.0)
    slope = "(d->expo[i] * t[i]) / {g}"
    # a term at exactly 0: a linear one (p_i = 1, tau = 0) has 1 / g_i' = k_i there; one with p_i < 1 has an
    # infinite 1 / g_i' and stays at 0 for this tick's steps (docs/implicit.md, the solve)
    at_zero = f"((d->expo[i] == {one}) ? d->k[i] : {zero})"
    if inverse is None:
        term: tuple[Stmt, ...] = (Assign("res[i]", "s[i] * sum"),
                                  Assign("e[i]", f"(a[i] != {zero}) ? {slope.format(g='a[i]')} : {at_zero}"))
    else:
        term = (Assign("g", inverse.format("t[i] / d->k[i]")), Assign("res[i]", "(g - a[i]) + s[i] * sum"),
                Assign("e[i]", f"(g != {zero}) ? {slope.format(g='g')} : {at_zero}", comment="1 / g_i'(t_i)"))
    return (Assign("num", zero), Assign("den", one),
            For("i", "0", f"{NAME}_N", (*term, Assign("num", "res[i] * e[i]", "+="), Assign("den", "s[i] * e[i]", "+="))),
            Assign("g", "-num / den", comment="the change of sum t"),
            Assign("sum", zero),
            For("i", "0", f"{NAME}_N", (Assign("t[i]", "(res[i] + s[i] * g) * e[i]", "-="), Assign("sum", "t[i]", "+="))))


def _law(model: Model, printer: ScalarCPrinter, fast: bool) -> tuple[Stmt, ...]:
    """The solve: the prediction, the terms at v = 0, the Newton steps, the projection onto the bracket."""
    name, NAME = model.name, model.name.upper()
    zero, last = printer.literal(0.0), f"{NAME}_N - 1"
    forward, inverse = _calls(model, fast)
    iterations = model.controller.implicit_iterations
    steps: list[Stmt] = [*_solve_locals(f"{name}_real", NAME, iterations), Assign("sum", "s0")]
    if iterations >= 1:
        steps += _newton(model, printer, None)
    if iterations >= 2:
        steps.append(For("it", "1", str(iterations), _newton(model, printer, inverse),
                         comment="Newton on g_i(t_i) = a_i - s_i sum t: diagonal plus rank one"))
    project = (
        Assign("v", "-sum"),
        If(f"s0 > {zero}", (If("!(v >= -s0)", (Assign("v", "-s0"),)), If(f"v > {zero}", (Assign("v", zero),))),
           (If(f"!(v >= {zero})", (Assign("v", zero),)), If("v > -s0", (Assign("v", "-s0"),)))))
    return (
        Assign(f"a[{last}]", f"d->scale[{last}] * (x[{last}] - xs[{last}])"),
        Assign(f"s[{last}]", f"d->hstep[{last}]"),
        _backward(NAME),
        Assign("s0", zero),
        For("i", "0", f"{NAME}_N", (Assign("t[i]", f"d->k[i] * {forward.format('a[i]')}"), Assign("s0", "t[i]", "+="))),
        If(f"{name}_kind(s0) != 0", (Assign("v", "-s0", comment="not finite: as the explicit law, for the tail"),),
           (*steps, *project)))


def _backward(NAME: str) -> Stmt:
    """a_i = z_i + h_i a_(i+1), s_i = h_i s_(i+1), from i = n - 2 down to 0 (a countdown the printer's For cannot write)."""
    return For("i", "1", f"{NAME}_N", (
        Assign(f"a[{NAME}_N - 1 - i]",
               f"d->scale[{NAME}_N - 1 - i] * (x[{NAME}_N - 1 - i] - xs[{NAME}_N - 1 - i]) + "
               f"d->hstep[{NAME}_N - 1 - i] * a[{NAME}_N - i]"),
        Assign(f"s[{NAME}_N - 1 - i]", f"d->hstep[{NAME}_N - 1 - i] * s[{NAME}_N - i]")),
        comment="the prediction z+ = a + s v, from the last coordinate down")
