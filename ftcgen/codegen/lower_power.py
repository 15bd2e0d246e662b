"""Lower the signed powers of the law: libm's ``pow`` behind ``<name>_spow``, or the fast power.

With ``controller.spow: fast`` each exponent p_i is prepared once per accepted parameter
set (``_derive``: its exact split and the bound of the fast path, members of
``<name>_derived``), and the law calls the prepared power in a loop, so a step neither
splits p_i nor tests its range, and the power's constants stay in registers across the
terms (``templates/fastpow_<scalar>.c.inc``).
"""

from __future__ import annotations

from dataclasses import replace

from ftcgen.codegen.cunit import PowerFragments
from ftcgen.codegen.printer import Assign, Declare, Eval, For, Function, If, Return, ScalarCPrinter, Stmt
from ftcgen.util.resources import template_dir
from ftcgen.model import Model, Scalar, Spow

FRAGMENT_PREFIX = "ftc_fast_spow"  # the fragment's own function prefix, renamed after the model
_PREPARED = ("expo_hi", "expo_lo", "expo_lim")


def lower_power(model: Model, printer: ScalarCPrinter) -> PowerFragments:
    """The powers of the model's law in the printer's scalar type."""
    if model.codegen.spow is Spow.FAST:
        return _fast(model, printer)
    return _libm(model, printer)


def _term(i: str, call: str, *extra: str) -> Assign:
    """v -= k_i sig(scale_i (x_i - x*_i))^p_i through ``call`` (its further arguments ``extra``)."""
    args = ", ".join((f"d->scale[{i}] * (x[{i}] - xs[{i}])", f"d->expo[{i}]", *extra))
    return Assign("v", f"d->k[{i}] * {call}({args})", "-=")


def _libm(model: Model, printer: ScalarCPrinter) -> PowerFragments:
    name, real = model.name, f"{model.name}_real"
    one, zero, pow_ = printer.literal(1.0), printer.literal(0.0), printer.func("pow")
    function = Function(f"static inline {real} {name}_spow({real} a, {real} p)", (
        If(f"p == {one}", (Return("a"),)),
        If(f"a > {zero}", (Return(f"{pow_}(a, p)"),)),
        If(f"a < {zero}", (Return(f"-{pow_}(-a, p)"),)),
        Return("a", comment="zero or NaN")),
        comment="sig(a)^p = sign(a) |a|^p, sig(0)^p = 0; p == 1 (tau = 0) is exactly linear.")
    law = printer.lines([_term(str(i), f"{name}_spow") for i in range(model.n)])
    return PowerFragments((), (), printer.lines([function]), (), law, (), (), (), ())


def _fast(model: Model, printer: ScalarCPrinter) -> PowerFragments:
    name, NAME, n = model.name, model.name.upper(), model.n
    scalar = model.codegen.scalar
    real, bits = f"{name}_real", ("uint32_t" if scalar is Scalar.FLOAT else "uint64_t")
    text = (template_dir() / f"fastpow_{scalar.value}.c.inc").read_text(encoding="utf-8")
    lines = text.replace(FRAGMENT_PREFIX, f"{name}_fast_spow").splitlines()
    includes = tuple(line.split(None, 1)[1] for line in lines if line.startswith("#include"))
    support = tuple(line for line in lines if not line.startswith("#include"))
    hi, lo, lim = (f"d->{f}[i]" for f in _PREPARED)

    def loop(*body: Stmt) -> tuple[str, ...]:
        return printer.lines([For("i", "0", f"{NAME}_N", body)])

    law = loop(_term("i", f"{name}_fast_spow_prepared", hi, lo, lim))
    lim_decl = Declare(bits, (f"expo_lim[{NAME}_N]",))
    declared = printer.lines([
        Declare(real, (f"expo_hi[{NAME}_N]", f"expo_lo[{NAME}_N]"), comment="p_i split for the fast power"),
        replace(lim_decl, comment="its fast path's bound (0: p_i == 1)", align=len(printer.lines([lim_decl])[0]) + 10)])
    cdef = printer.lines([Declare(real, (f"expo_hi[{n}]", f"expo_lo[{n}]")), Declare(bits, (f"expo_lim[{n}]",))])
    fill = loop(Eval(f"{name}_fast_spow_prepare(d->expo[i], &{hi}, &{lo}, &{lim})"))
    copy = loop(*(Assign(f"dst->{f}[i]", f"src->{f}[i]") for f in _PREPARED))
    return PowerFragments(includes, support, (), printer.lines([Declare("int", ("i",))]), law, declared, cdef, fill,
                          copy)
