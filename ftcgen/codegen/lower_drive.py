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

from ftcgen.codegen.cunit import DriveFragments
from ftcgen.codegen.printer import Assign, Declare, Define, Eval, Function, If, Return, ScalarCPrinter, Stmt
from ftcgen.model import EFAULT, Model
from ftcgen.symbolic.acceptance import TRIP_TICKS_BOUND


def lower_drive(model: Model, printer: ScalarCPrinter) -> DriveFragments:
    """The fragments of the model's drive features in the printer's scalar type."""
    c = model.controller
    rate, trip = c.u_rate_limit is not None, c.following_error is not None
    if not (rate or trip):
        return DriveFragments()
    name, NAME, real, lit = model.name, model.name.upper(), f"{model.name}_real", printer.literal
    zero, hz = lit(0.0), f"({real}){NAME}_RATE_HZ"
    params: list[Stmt] = []
    derived: list[Stmt] = []
    fields: list[Stmt] = []
    locals_: list[Stmt] = []
    check: list[Stmt] = []
    fill: list[Stmt] = []
    copy: list[Stmt] = []
    reset: list[Stmt] = []
    defaults: list[str] = []
    doc: list[str] = []
    refuse = (Return(f"{NAME}_EPARAM"),)
    if rate:
        assert c.u_rate_limit is not None
        params.append(Declare(real, ("u_rate_limit",), comment="slew limit of u per second, > 0; HUGE_VAL: none"))
        derived.append(Declare(real, ("du",), comment="u_rate_limit / RATE_HZ: the largest change of u per tick"))
        fields.append(Declare(real, ("u_last",), comment="u of the last step that set one (0 after _init)"))
        locals_.append(Declare(real, ("du",)))
        check += [If(f"!(p->u_rate_limit > {zero})", refuse, comment="NaN too"),
                  Assign("du", f"p->u_rate_limit / {hz}"),
                  If(f"{name}_finite(du) && !{name}_normal(du)", refuse, comment="below the normal range")]
        fill.append(Assign("d->du", "du"))
        copy.append(Assign("dst->du", "src->du"))
        reset.append(Assign("c->u_last", zero))
        defaults.append(lit(c.u_rate_limit))
        doc.append("Also required: u_rate_limit > 0 (not NaN; HUGE_VAL: no limit), u_rate_limit / RATE_HZ normal or +inf.")
    if trip:
        fe = c.following_error
        assert fe is not None
        params.append(Declare(real, ("fe_limit", "fe_time"),
                              comment="following-error trip: |x_1 - x*_1| bound > 0 (HUGE_VAL: never), s >= 0"))
        derived += [Declare(real, ("fe_limit",)),
                    Declare("uint32_t", ("fe_ticks",), comment="floor(fe_time * RATE_HZ) + 1: ticks over that trip")]
        fields += [Declare("uint32_t", ("fe_count",), comment="consecutive ticks with |x_1 - x*_1| > fe_limit"),
                   Declare("uint32_t", ("fault",), comment="nonzero once the trip latched: u = u_safe, EFAULT"),
                   Declare("volatile uint32_t", ("clear_seq",), comment="_clear_fault's requests (it alone writes it)"),
                   Declare("uint32_t", ("clear_seen",), comment="the requests the steps have carried out")]
        locals_.append(Declare(real, ("ticks",)))
        check += [If(f"!(p->fe_limit > {zero})", refuse, comment="NaN too"),
                  Assign("ticks", f"p->fe_time * {hz}"),
                  If(f"!({name}_finite(p->fe_time) && p->fe_time >= {zero} && ticks < {lit(TRIP_TICKS_BOUND)})", refuse,
                     comment="the count is a uint32_t")]
        fill += [Assign("d->fe_limit", "p->fe_limit"), Assign("d->fe_ticks", "(uint32_t)ticks + 1u")]
        copy += [Assign("dst->fe_limit", "src->fe_limit"), Assign("dst->fe_ticks", "src->fe_ticks")]
        reset += [Assign(f"c->{f}", "0u") for f in ("fe_count", "fault", "clear_seq", "clear_seen")]
        defaults += [lit(fe.limit), lit(fe.time)]
        doc.append("Also required: fe_limit > 0 (not NaN; HUGE_VAL: never trips); fe_time finite, >= 0, below 2^31 ticks.")
    law_tail, functions = _trip_count(model, printer) if trip else ((), ())
    p = printer.lines
    return DriveFragments(
        defines=p([Define(f"{NAME}_EFAULT ", str(EFAULT),
                          comment="the following-error trip latched: u = u_safe until _clear_fault")] if trip else []),
        params_fields=p(params), derived_fields=p(derived), ctrl_fields=p(fields),
        default_init="".join(f", {v}" for v in defaults),
        derive_locals=p(locals_), check_body=p(check), fill_body=p(fill), copy_body=p(copy), reset_body=p(reset),
        functions=functions, law_tail=law_tail, finish_tail=p(_finish_tail(model, printer)),
        api_functions=p([_clear_fault(model)]) if trip else (),
        api=p([_clear_fault_prototype(name)]) if trip else (),
        params_doc=tuple(doc),
        cdef_params=p([Declare(real, ("u_rate_limit",))] if rate else []) + p([Declare(real, ("fe_limit", "fe_time"))]
                                                                               if trip else []),
        cdef_derived=p([Declare(real, ("du",))] if rate else []) + p([Declare(real, ("fe_limit",)),
                                                                       Declare("uint32_t", ("fe_ticks",))]
                                                                      if trip else []),
        cdef=p([Function(f"int {name}_clear_fault({name}_ctrl *c)")] if trip else []),
    )


def _trip_count(model: Model, printer: ScalarCPrinter) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The law branch's call (x finite: its x bits clear) and the static function counting the following error."""
    name, real = model.name, f"{model.name}_real"
    x_bits = f"0x{(1 << model.n) - 1:08x}u"
    count = (If(f"{printer.func('fabs')}(e) > d->fe_limit",
                (Assign("c->fe_count", "1u", "+="),
                 If("c->fe_count >= d->fe_ticks", (Assign("c->fault", "1u"),))),
                orelse=(Assign("c->fe_count", "0u"),)),)
    fn = Function(f"static inline void {name}_following({name}_ctrl *c, const {name}_derived *d, {real} e)",
                  (If("c->fault == 0u", count),),
                  comment="Following error e = x_1 - x*_1 of a step with a finite x: count the consecutive ticks "
                          "with |e| > fe_limit; latch the trip when they reach fe_ticks.")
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
                    comment="Clear the following-error trip: the next step re-arms it (latch and count cleared) and "
                            "outputs the law's u again. OK; EPARAM (nothing changed) for an instance never "
                            "initialised. Safe from the context that calls _set_params.")


def _clear_fault(model: Model) -> Function:
    name, NAME = model.name, model.name.upper()
    ready = f"c->valid == {NAME}_READY || c->valid == {NAME}_WAITING"
    body = (Declare("int", ("rc",), value=f"{NAME}_EPARAM"),
            If(ready, (Declare("uint32_t", ("s",), value="c->clear_seq", const=True),
                       Assign("c->clear_seq", "s + 1u", comment="the next step clears latch and count"),
                       Assign("rc", f"{NAME}_OK"))),
            Return("rc"))
    return Function(f"int {name}_clear_fault({name}_ctrl *c)", body)
