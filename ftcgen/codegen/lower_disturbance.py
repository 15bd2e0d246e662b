"""Lower ``controller.disturbance`` to C fragments (docs/disturbance.md): the estimate d_hat of a
constant input-channel disturbance, subtracted in the law as u = u_law - d_hat / g_n.

The estimate lives in ``<name>_ctrl`` (written by the steps, ``_init`` and
``_reset_disturbance`` only, like the tick). One static function moves it a tick on from
the step's x and the saturated u, after the saturation; it keeps d_hat (anti-windup, status
bit ``<NAME>_S_DIST_HOLD``) while u sits at a limit and the update would push u further
into it, or when the new value is not finite. The gains are the design's
(``symbolic.disturbance``); the NumPy mirror is ``sim.reference.DisturbanceReference``.
"""

from __future__ import annotations

import sympy as sp

from ftcgen.codegen.cunit import DisturbanceFragments
from ftcgen.codegen.printer import Assign, Declare, Eval, Function, If, LiteralRangeError, Return, ScalarCPrinter, Stmt
from ftcgen.errors import InputError
from ftcgen.model import Disturbance, Model
from ftcgen.symbolic.disturbance import DisturbanceDesign, disturbance_design

DIST_HOLD_BIT_OFFSET = 6  # bit n + 6 of _status (n + 4, n + 5: the drive's bits)


def hold_macro(model: Model) -> tuple[str, int, str] | None:
    """(macro, bit, comment) of the anti-windup status bit, None without an estimate."""
    if model.controller.disturbance is Disturbance.NONE:
        return None
    return (f"{model.name.upper()}_S_DIST_HOLD", model.n + DIST_HOLD_BIT_OFFSET,
            "the disturbance estimate was held this step (anti-windup, or a non-finite update)")


def lower_disturbance(model: Model, printer: ScalarCPrinter) -> DisturbanceFragments:
    """The fragments of the model's disturbance estimate in the printer's scalar type."""
    design = disturbance_design(model)
    if not design.active:
        return DisturbanceFragments()
    try:
        return _fragments(model, design, printer)
    except LiteralRangeError as exc:
        raise InputError("controller.disturbance", f"a constant of the estimate, {exc.value:.9g}, does not fit "
                                                   f"{model.codegen.scalar.value}; rescale the units") from None


def _fragments(model: Model, design: DisturbanceDesign, printer: ScalarCPrinter) -> DisturbanceFragments:
    name, NAME, real, lit = model.name, model.name.upper(), f"{model.name}_real", printer.literal
    observer = design.kind is Disturbance.OBSERVER
    reset: list[Stmt] = [Assign("c->dist_d", lit(0.0))]
    fields: list[Stmt] = [Declare(real, ("dist_d",), comment="d_hat, in units of x_n'")]
    if observer:
        reset += [Assign("c->dist_x", lit(0.0)), Assign("c->dist_primed", "0u")]
        fields += [Declare(real, ("dist_x",), comment="the observer's x_n"),
                   Declare("uint32_t", ("dist_primed",), comment="0 until a step set dist_x to its x_n")]
    call = (f"status = {name}_disturbance_update(c, x, *u, status)" if observer
            else f"status = {name}_disturbance_update(c, x[0] - xs[0], status)")
    getter = Function(f"{real} {name}_disturbance(const {name}_ctrl *c)", (Return("c->dist_d"),))
    resetter = Function(f"void {name}_reset_disturbance({name}_ctrl *c)", tuple(reset))
    api = (Function(f"{real} {name}_disturbance(const {name}_ctrl *c)",
                    comment="The disturbance estimate d_hat (units of x_n'): u = u_law - d_hat / g_n."),
           Function(f"void {name}_reset_disturbance({name}_ctrl *c)",
                    comment="d_hat = 0 (and the observer restarts from the next x): as after _init."))
    cdef = printer.lines([Function(f"{real} {name}_disturbance(const {name}_ctrl *c)"),
                          Function(f"void {name}_reset_disturbance({name}_ctrl *c)")])
    return DisturbanceFragments(
        fields=printer.lines(fields),
        init=printer.lines(reset),
        functions=(*printer.lines([_update(model, design, printer)]), ""),  # a blank line before _step_finish
        correct=printer.lines([Assign("out", f"out - c->dist_d * {lit(design.inv_g_n)}",
                                      comment="u = u_law - d_hat / g_n")]),
        update=printer.lines([Eval(call)]),
        api_functions=("", *printer.lines([getter]), "", *printer.lines([resetter])),  # after _status
        api=printer.lines(api),
        cdef=cdef,
    )


def _hold(model: Model, design: DisturbanceDesign, printer: ScalarCPrinter) -> str:
    """C condition: u is at a limit and d_hat += delta would move u = u_law - d_hat / g_n further into it."""
    NAME, zero = model.name.upper(), printer.literal(0.0)
    up, down = ("<", ">") if design.g_n > 0 else (">", "<")  # u grows when delta / g_n < 0
    return (f"((status & {NAME}_S_SAT_HIGH) != 0u && delta {up} {zero}) || "
            f"((status & {NAME}_S_SAT_LOW) != 0u && delta {down} {zero}) || !{model.name}_finite(next)")


def _update(model: Model, design: DisturbanceDesign, printer: ScalarCPrinter) -> Function:
    """The static function that moves d_hat (and the observer's x_n) one tick on."""
    name, NAME, real, lit = model.name, model.name.upper(), f"{model.name}_real", printer.literal
    tail: list[Stmt] = [
        Assign("next", "c->dist_d + delta"),
        If(_hold(model, design, printer), (Assign("held", f"{NAME}_S_DIST_HOLD", op="|="),),
           (Assign("c->dist_d", "next"),)),
        Return("held"),
    ]
    if design.kind is Disturbance.INTEGRAL:
        body: list[Stmt] = [Declare(real, ("delta",), value=f"{lit(design.ki_h)} * e1", const=True),
                            Declare(real, ("next",)), Declare("uint32_t", ("held",), value="status"), *tail]
        return Function(f"static uint32_t {name}_disturbance_update({name}_ctrl *c, {real} e1, uint32_t status)",
                        tuple(body), comment="Integral action: d_hat += ki h (x_1 - x*_1), held by anti-windup.")
    last = f"x[{model.n - 1}]"
    names = {s: f"x[{i}]" for i, s in enumerate(model.state_symbols)}
    phi = ScalarCPrinter(model.codegen.scalar, names).doprint(sp.sympify(design.phi_n))
    body = [
        Declare(real, ("e", "xnext", "delta", "next")), Declare("uint32_t", ("held",), value="status"),
        If("c->dist_primed == 0u", (Assign("c->dist_x", last), Assign("c->dist_primed", "1u"))),
        Assign("e", f"{last} - c->dist_x"),
        Assign("xnext", f"c->dist_x + {lit(design.h)} * (({phi}) + {lit(design.g_n)} * u + c->dist_d) + "
                        f"{lit(design.l1_h)} * e", comment="the nominal x_n' plus d_hat, corrected by 2 w e"),
        If(f"{name}_finite(xnext) != 0", (Assign("c->dist_x", "xnext"),)),
        Assign("delta", f"{lit(design.l2_h)} * e", comment="d_hat' = w^2 e"),
        *tail,
    ]
    return Function(f"static uint32_t {name}_disturbance_update({name}_ctrl *c, const {real} x[{NAME}_N], {real} u, "
                    "uint32_t status)", tuple(body),
                    comment="Extended-state observer of x_n and d_hat from x and the applied u, held by anti-windup.")
