"""Lower the signed powers of the law: libm's ``pow`` behind ``<name>_spow``, or the fast power.

With ``controller.spow: fast`` (or ``fast16``) each exponent p_i is prepared once per
accepted parameter set (``_derive``: members of ``<name>_derived``), and the law calls the
prepared power in a loop, so a step neither converts p_i nor tests it, and the power's
constants stay in registers across the terms. Float: the integer-form power
(``templates/fastpow_float.c.inc``, <= 2.03 ulp; ``fastpow16_float.c.inc``, relative <= 2^-16),
prepared as q = p 2^32, c and the fast path's bound, all uint32_t. Double: its split
(hi, lo) and bound (``fastpow_double.c.inc``, relative <= 1e-12), for ``fast16`` too, whose
bound it meets.
"""

from __future__ import annotations

from dataclasses import replace

from ftcgen.codegen.cunit import PowerFragments
from ftcgen.codegen.printer import Assign, Declare, Eval, For, Function, If, Return, ScalarCPrinter, Stmt
from ftcgen.util.resources import template_dir
from ftcgen.model import FAST_POWER_MIN_EXPONENT, Model, Scalar, Spow

FRAGMENT_PREFIX = "ftc_fast_spow"  # the fragment's own function prefix, renamed after the model
_PREPARED = {Scalar.FLOAT: ("expo_q", "expo_c", "expo_lim"), Scalar.DOUBLE: ("expo_hi", "expo_lo", "expo_lim")}
# The fragment files of each fast power, in order: a float variant's tables and cores, then what both
# float variants share (the preparation of p, the rare path, the prepared power).
_TEMPLATES = {(Scalar.FLOAT, Spow.FAST): ("fastpow_float.c.inc", "fastpow_float_common.c.inc"),
              (Scalar.FLOAT, Spow.FAST16): ("fastpow16_float.c.inc", "fastpow_float_common.c.inc"),
              (Scalar.DOUBLE, Spow.FAST): ("fastpow_double.c.inc",),
              (Scalar.DOUBLE, Spow.FAST16): ("fastpow_double.c.inc",)}


def fast_power_source(scalar: Scalar, spow: Spow) -> str:
    """The C of one fast power (functions prefixed ``ftc_fast_spow``), as the controller includes it."""
    return "\n".join(template_dir().joinpath(f).read_text(encoding="utf-8") for f in _TEMPLATES[scalar, spow])


def lower_power(model: Model, printer: ScalarCPrinter) -> PowerFragments:
    """The powers of the model's law in the printer's scalar type."""
    if model.codegen.spow is not Spow.LIBM:
        return _fast(model, printer)
    return _libm(model, printer)


def _term(i: str, call: str, *extra: str) -> Assign:
    """v -= k_i sig(scale_i (x_i - x*_i))^p_i through ``call`` (after a, p_i or else ``extra``)."""
    args = ", ".join((f"d->scale[{i}] * (x[{i}] - xs[{i}])", *(extra or (f"d->expo[{i}]",))))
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
    text = fast_power_source(scalar, model.codegen.spow)
    lines = text.replace(FRAGMENT_PREFIX, f"{name}_fast_spow").splitlines()
    includes = tuple(line.split(None, 1)[1] for line in lines if line.startswith("#include"))
    support = tuple(line for line in lines if not line.startswith("#include"))
    fields = _PREPARED[scalar]
    hi, lo, lim = (f"d->{f}[i]" for f in fields)
    # float: q and c are uint32_t like the bound, and the power does not take p itself
    pair, what = (bits, "p_i 2^32 and c_i for the fast power") if scalar is Scalar.FLOAT else \
        (real, "p_i split for the fast power")

    def loop(*body: Stmt) -> tuple[str, ...]:
        return printer.lines([For("i", "0", f"{NAME}_N", body)])

    extra = (hi, lo, lim) if scalar is Scalar.FLOAT else ("d->expo[i]", hi, lo, lim)
    law = loop(_term("i", f"{name}_fast_spow_prepared", *extra))
    lim_decl = Declare(bits, (f"{fields[2]}[{NAME}_N]",))
    declared = printer.lines([
        Declare(pair, (f"{fields[0]}[{NAME}_N]", f"{fields[1]}[{NAME}_N]"), comment=what),
        replace(lim_decl, comment="its fast path's bound (0: p_i == 1)", align=len(printer.lines([lim_decl])[0]) + 10)])
    cdef = printer.lines([Declare(pair, (f"{fields[0]}[{n}]", f"{fields[1]}[{n}]")),
                          Declare(bits, (f"{fields[2]}[{n}]",))])
    fill = loop(Eval(f"{name}_fast_spow_prepare(d->expo[i], &{hi}, &{lo}, &{lim})"))
    copy = loop(*(Assign(f"dst->{f}[i]", f"src->{f}[i]") for f in fields))
    least = printer.literal(FAST_POWER_MIN_EXPONENT) if scalar is Scalar.FLOAT else ""
    return PowerFragments(includes, support, (), printer.lines([Declare("int", ("i",))]), law, declared, cdef, fill,
                          copy, least)
