"""Lower the drive features (``controller.u_rate_limit``, ``controller.following_error``) to C (docs/c-api.md).

Both are off unless the model file sets them; then every fragment here is empty and the
C is what it was without them. On, each is a member of ``<name>_params`` (the file's
value its default), validated by ``_derive`` with the rule of
``symbolic.acceptance.DriveRule`` and adopted torn-free with the rest of the set:

* the slew limit: after the saturation into [u_min, u_max], u_k is clamped into
  [u_(k-1) - R / rate_hz, u_(k-1) + R / rate_hz]; u_(-1) = 0 after ``_init`` (and after the
  first accepted ``_set_params`` of a never-initialised instance); u_safe (EINPUT, EFAULT)
  is output at once, not slewed, and becomes u_(k-1) of the next step. ``<NAME>_S_RATE``
  says the clamp acted.
* the following-error trip: on each step with a finite x, e = x_1 - x*_1 counts a tick when
  |e| > fe_limit (else the count restarts); at floor(fe_time * rate_hz) + 1 consecutive
  ticks the trip latches: that step and every later one outputs u_safe, returns
  ``<NAME>_EFAULT`` and sets ``<NAME>_S_FAULT`` until ``<name>_clear_fault`` (a request
  word the next step adopts, as ``_set_params``' sequence word is) clears latch and count.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ftcgen.codegen.cunit import DriveFragments
from ftcgen.codegen.printer import Assign, Declare, Define, Eval, Function, If, Return, ScalarCPrinter, Stmt
from ftcgen.model import EFAULT, Model
from ftcgen.symbolic.acceptance import TRIP_TICKS_BOUND


@dataclass
class _Parts:
    """The statements of the features, by destination, before printing."""

    params: list[Stmt] = field(default_factory=list)
    derived: list[Stmt] = field(default_factory=list)
    fields: list[Stmt] = field(default_factory=list)
    locals_: list[Stmt] = field(default_factory=list)
    check: list[Stmt] = field(default_factory=list)
    fill: list[Stmt] = field(default_factory=list)
    copy: list[Stmt] = field(default_factory=list)
    reset: list[Stmt] = field(default_factory=list)
    defaults: list[str] = field(default_factory=list)
    doc: list[str] = field(default_factory=list)


def lower_drive(model: Model, printer: ScalarCPrinter) -> DriveFragments:
    """The fragments of the model's drive features in the printer's scalar type."""
    c = model.controller
    rate, trip = c.u_rate_limit is not None, c.following_error is not None
    if not (rate or trip):
        return DriveFragments()
    parts = _Parts()
    if rate:
        _rate_parts(model, printer, parts)
    if trip:
        _trip_parts(model, printer, parts)
    name, real, p = model.name, f"{model.name}_real", printer.lines
    law_tail, functions = _trip_count(model, printer) if trip else ((), ())
    return DriveFragments(
        defines=p([Define(f"{name.upper()}_EFAULT ", str(EFAULT),
                          comment="the following-error trip latched: u = u_safe until _clear_fault")] if trip else []),
        params_fields=p(parts.params), derived_fields=p(parts.derived), ctrl_fields=p(parts.fields),
        default_init="".join(f", {v}" for v in parts.defaults),
        derive_locals=p(parts.locals_), check_body=p(parts.check), fill_body=p(parts.fill), copy_body=p(parts.copy),
        reset_body=p(parts.reset), functions=functions, law_tail=law_tail, finish_tail=p(_finish_tail(model, printer)),
        api_functions=p([_clear_fault(model)]) if trip else (),
        api=p([_clear_fault_prototype(name)]) if trip else (),
        params_doc=tuple(parts.doc),
        cdef_params=p([Declare(real, ("u_rate_limit",))] if rate else []) + p([Declare(real, ("fe_limit", "fe_time"))]
                                                                               if trip else []),
        cdef_derived=p([Declare(real, ("du",))] if rate else []) + p([Declare(real, ("fe_limit",)),
                                                                       Declare("uint32_t", ("fe_ticks",))]
                                                                      if trip else []),
        cdef=p([Function(f"int {name}_clear_fault({name}_ctrl *c)")] if trip else []),
    )


def _rate_parts(model: Model, printer: ScalarCPrinter, parts: _Parts) -> None:
    """The slew limit's members, checks (R > 0, du normal or +inf) and reset (u_(-1) = 0)."""
    name, NAME, real, lit = model.name, model.name.upper(), f"{model.name}_real", printer.literal
    assert model.controller.u_rate_limit is not None
    refuse = (Return(f"{NAME}_EPARAM"),)
    parts.params.append(Declare(real, ("u_rate_limit",), comment="slew limit of u per second, > 0; HUGE_VAL: none"))
    parts.derived.append(Declare(real, ("du",), comment="u_rate_limit / RATE_HZ: the largest change of u per tick"))
    parts.fields.append(Declare(real, ("u_last",), comment="u of the last step that set one (0 after _init)"))
    parts.locals_.append(Declare(real, ("du",)))
    parts.check += [If(f"!(p->u_rate_limit > {lit(0.0)})", refuse, comment="NaN too"),
                    Assign("du", f"p->u_rate_limit / ({real}){NAME}_RATE_HZ"),
                    If(f"{name}_finite(du) && !{name}_normal(du)", refuse, comment="below the normal range")]
    parts.fill.append(Assign("d->du", "du"))
    parts.copy.append(Assign("dst->du", "src->du"))
    parts.reset.append(Assign("c->u_last", lit(0.0)))
    parts.defaults.append(lit(model.controller.u_rate_limit))
    parts.doc.append("Also required: u_rate_limit > 0 (not NaN; HUGE_VAL: no limit), u_rate_limit / RATE_HZ normal "
                     "or +inf.")


def _trip_parts(model: Model, printer: ScalarCPrinter, parts: _Parts) -> None:
    """The trip's members, checks (limit > 0; time finite, >= 0, below 2^31 ticks) and reset (all clear)."""
    name, NAME, real, lit = model.name, model.name.upper(), f"{model.name}_real", printer.literal
    fe = model.controller.following_error
    assert fe is not None
    refuse = (Return(f"{NAME}_EPARAM"),)
    parts.params.append(Declare(real, ("fe_limit", "fe_time"),
                                comment="following-error trip: |x_1 - x*_1| bound > 0 (HUGE_VAL: never), s >= 0"))
    parts.derived += [Declare(real, ("fe_limit",)),
                      Declare("uint32_t", ("fe_ticks",), comment="floor(fe_time * RATE_HZ) + 1: ticks over that trip")]
    parts.fields += [Declare("uint32_t", ("fe_count",), comment="consecutive ticks with |x_1 - x*_1| > fe_limit"),
                     Declare("uint32_t", ("fault",), comment="nonzero once the trip latched: u = u_safe, EFAULT"),
                     Declare("volatile uint32_t", ("clear_seq",), comment="_clear_fault's requests (it alone writes it)"),
                     Declare("uint32_t", ("clear_seen",), comment="the requests the steps have carried out")]
    parts.locals_.append(Declare(real, ("ticks",)))
    bounded = f"{name}_finite(p->fe_time) && p->fe_time >= {lit(0.0)} && ticks < {lit(TRIP_TICKS_BOUND)}"
    parts.check += [If(f"!(p->fe_limit > {lit(0.0)})", refuse, comment="NaN too"),
                    Assign("ticks", f"p->fe_time * ({real}){NAME}_RATE_HZ"),
                    If(f"!({bounded})", refuse, comment="the count is a uint32_t")]
    parts.fill += [Assign("d->fe_limit", "p->fe_limit"), Assign("d->fe_ticks", "(uint32_t)ticks + 1u")]
    parts.copy += [Assign("dst->fe_limit", "src->fe_limit"), Assign("dst->fe_ticks", "src->fe_ticks")]
    parts.reset += [Assign(f"c->{f}", "0u") for f in ("fe_count", "fault", "clear_seq", "clear_seen")]
    parts.defaults += [lit(fe.limit), lit(fe.time)]
    parts.doc.append("Also required: fe_limit > 0 (not NaN; HUGE_VAL: never trips); fe_time finite, >= 0, below 2^31 "
                     "ticks.")


def _trip_count(model: Model, printer: ScalarCPrinter) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The law branch's call (x finite: its x bits clear) and the static function counting the following error."""
    name, real = model.name, f"{model.name}_real"
    x_bits = f"0x{(1 << model.n) - 1:08x}u"
    count = (If(f"{printer.func('fabs')}(e) > d->fe_limit",
                (Assign("c->fe_count", "1u", "+="),
                 If("c->fe_count >= d->fe_ticks", (Assign("c->fault", "1u"),), comment="latch")),
                orelse=(Assign("c->fe_count", "0u"),)),)
    fn = Function(f"static inline void {name}_following({name}_ctrl *c, const {name}_derived *d, {real} e)",
                  (If("c->fault == 0u", count),),
                  comment="e = x_1 - x*_1 of a step with a finite x: count the ticks in a row with |e| > fe_limit.")
    call = If(f"(status & {x_bits}) == 0u", (Eval(f"{name}_following(c, d, x[0] - xs[0])"),),
              comment="x finite: its e counts")
    return printer.lines([call]), printer.lines([fn])


def _finish_tail(model: Model, printer: ScalarCPrinter) -> list[Stmt]:
    """After u is formed: a pending _clear_fault, the latched trip's u_safe, then the slew limit of a law's u."""
    NAME, real, c = model.name.upper(), f"{model.name}_real", model.controller
    out: list[Stmt] = []
    if c.following_error is not None:
        out += [If("c->clear_seq != c->clear_seen",
                   (Assign("c->clear_seen", "c->clear_seq"), Assign("c->fault", "0u"), Assign("c->fe_count", "0u")),
                   comment="_clear_fault asked: re-arm"),
                If("c->fault != 0u", (Assign("*u", "d->u_safe"), Assign("rc", f"{NAME}_EFAULT"),
                                      Assign("status", f"{NAME}_S_FAULT", "|=")))]
    if c.u_rate_limit is not None:
        clamp = (Declare(real, ("lo", "hi"), const=True, inits=("c->u_last - d->du", "c->u_last + d->du")),
                 If("*u < lo", (Assign("*u", "lo"), Assign("status", f"{NAME}_S_RATE", "|=")),
                    orelse=(If("*u > hi", (Assign("*u", "hi"), Assign("status", f"{NAME}_S_RATE", "|=")),),)))
        out += [If(f"rc == {NAME}_OK", clamp, comment="the law's u, saturated, moves at most du; u_safe at once"),
                Assign("c->u_last", "*u")]
    return out


def _clear_fault_prototype(name: str) -> Function:
    return Function(f"int {name}_clear_fault({name}_ctrl *c)",
                    comment="The next step clears the latched trip and its count: OK (EPARAM if never initialised).")


def _clear_fault(model: Model) -> Function:
    name, NAME = model.name, model.name.upper()
    ready = f"c->valid == {NAME}_READY || c->valid == {NAME}_WAITING"
    body = (Declare("int", ("rc",), value=f"{NAME}_EPARAM"),
            If(ready, (Declare("uint32_t", ("s",), value="c->clear_seq", const=True),
                       Assign("c->clear_seq", "s + 1u", comment="the next step clears latch and count"),
                       Assign("rc", f"{NAME}_OK"))),
            Return("rc"))
    return Function(f"int {name}_clear_fault({name}_ctrl *c)", body)
