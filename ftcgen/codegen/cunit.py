"""The lowered controller: printed C fragments only, ready for the templates (no SymPy here)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class EstimatorUnit:
    """The estimator's statements for ``templates/estimator.c.jinja`` (docs/mathematics.md, the estimator)."""

    name: str
    NAME: str
    zero: str
    restart_body: tuple[str, ...]  # the next sample is k = 0
    check_body: tuple[str, ...]  # status bits of non-finite y[k]
    observe_body: tuple[str, ...]  # derivative estimates, xhat, finiteness checks
    store_r: tuple[str, ...]  # keep a finite r (external reference), as in _step_ref
    counts: bool = False  # integer encoders: _estimator_update takes counts, check_body converts y to counts


@dataclass(frozen=True)
class PowerFragments:
    """The C of the law's signed powers (``lower_power``)."""

    includes: tuple[str, ...]  # system headers the fast fragment needs
    support: tuple[str, ...]  # the fast fragment (static functions), or ()
    spow_function: tuple[str, ...]  # the static <name>_spow(a, p) through libm, or ()
    law_locals: tuple[str, ...]  # declarations the law's statements need
    law_body: tuple[str, ...]  # v -= k_i sig(scale_i (x_i - x*_i))^p_i over i
    derived_fields: tuple[str, ...]  # members of <name>_derived: the prepared exponents
    cdef_derived: tuple[str, ...]  # the same for the bench's cffi declaration
    fill_body: tuple[str, ...]  # _derive: prepare d->expo[i] (after it is set)
    copy_body: tuple[str, ...]  # _copy: the prepared exponents, member by member
    min_degree: str = ""  # the least 1 + n tau the power takes (a C literal; "": any > 0)


@dataclass(frozen=True)
class TuningFragments:
    """The C of the run-time estimator settings (``lower_tuning``); all empty without one."""

    field: str = ""  # the <name>_params member: "cutoff_hz" or "lipschitz"
    count: int = 0  # its entries: one per differentiated state, in state order
    params_fields: tuple[str, ...] = ()  # members of <name>_params
    derived_fields: tuple[str, ...] = ()  # members of <name>_derived
    default_init: str = ""  # appended to the initializer of the defaults: ", { v1, v2 }"
    derive_locals: tuple[str, ...] = ()  # _derive: declarations of the constants being checked
    check_body: tuple[str, ...] = ()  # _derive: return EPARAM unless the settings are admissible
    fill_body: tuple[str, ...] = ()  # _derive: the derived constants into d
    copy_body: tuple[str, ...] = ()  # _copy: the derived constants, member by member
    params_doc: tuple[str, ...] = ("takes effect at the start of the next step.",)  # end of _set_params' comment
    cdef_params: tuple[str, ...] = ()  # the bench's cffi declaration of the params member
    cdef_derived: tuple[str, ...] = ()


@dataclass(frozen=True)
class EstimatorFragments:
    """The estimator's C, by where it goes in the controller's files (``lower_estimator``)."""

    measured: tuple[int, ...] = ()  # index in x of each y[k]; () without sensors
    counts_per_unit: tuple[float, ...] = ()  # integer encoders: per y[k] (_step_counts); () for real sensors
    types: tuple[str, ...] = ()  # header: <NAME>_M and the estimator's state struct
    fields: tuple[str, ...] = ()  # members of <name>_ctrl
    init: tuple[str, ...] = ()  # statements of _init
    units: tuple[EstimatorUnit, ...] = ()  # what templates/estimator.c.jinja renders: () or one
    api: tuple[str, ...] = ()  # header prototypes
    cdef: tuple[str, ...] = ()  # the bench's cffi declarations


@dataclass(frozen=True)
class DriveFragments:
    """The printed C of the drive features (``lower_drive``): by where it goes; all empty when both are off."""

    defines: tuple[str, ...] = ()  # header: <NAME>_EFAULT
    params_fields: tuple[str, ...] = ()  # members of <name>_params
    derived_fields: tuple[str, ...] = ()  # members of <name>_derived
    ctrl_fields: tuple[str, ...] = ()  # members of <name>_ctrl: u_(k-1), the trip's count, latch and request words
    default_init: str = ""  # appended to the initializer of the defaults
    derive_locals: tuple[str, ...] = ()
    check_body: tuple[str, ...] = ()  # _derive: EPARAM unless admissible
    fill_body: tuple[str, ...] = ()  # _derive: into d
    copy_body: tuple[str, ...] = ()  # _copy: member by member
    reset_body: tuple[str, ...] = ()  # _reset_state
    functions: tuple[str, ...] = ()  # static helpers, before _step_finish
    law_tail: tuple[str, ...] = ()  # _step_finish, end of the law's branch: count the following error
    finish_tail: tuple[str, ...] = ()  # _step_finish, u formed: the trip's u_safe, the slew limit
    api_functions: tuple[str, ...] = ()  # the public functions (_clear_fault)
    api: tuple[str, ...] = ()  # header prototypes
    params_doc: tuple[str, ...] = ()  # lines of _set_params' comment
    cdef_params: tuple[str, ...] = ()
    cdef_derived: tuple[str, ...] = ()
    cdef: tuple[str, ...] = ()  # the bench's cffi prototypes


@dataclass(frozen=True)
class CUnit:
    """The generated controller as C fragments (see ``templates/controller.*.jinja``)."""

    name: str
    NAME: str
    header: str  # file name of the header, e.g. "sea.h"
    banner: tuple[str, ...]  # comment lines, already neutralised
    real: str
    n: int
    rate_hz: int
    status_macros: tuple[tuple[str, str, str], ...]  # (macro, value, comment) of each _status bit
    status_defines: tuple[str, ...]  # their #define lines
    valid_ready: str  # magic word of an instance with an accepted set (member valid)
    valid_waiting: str  # magic word of an initialised instance without one
    default_k: str  # initializer of k[]: "k1, k2, ..."
    default_tau: str
    default_ell: str
    default_u_min: str
    default_u_max: str
    default_u_safe: str
    weights: tuple[str, ...]  # c_1..c_n
    inv_G: str
    one: str
    zero: str
    includes: tuple[str, ...]  # extra system headers, e.g. "<string.h>"
    bits_type: str  # unsigned integer type of the scalar's bit pattern (non-finite tests)
    sign_mask: str  # IEEE 754 masks of that pattern, as C constants
    exp_mask: str
    mant_mask: str
    xstar_body: tuple[str, ...]  # body of _xstar(c, xs): x* from the instance's reference
    support: tuple[str, ...]  # static helper functions (fast power, 128-bit phase), may be empty
    state_fields: tuple[str, ...]  # extra members of <name>_ctrl (external r, rotation state)
    state_functions: tuple[str, ...]  # static anchor/advance of a stateful reference, else empty
    anchor_call: tuple[str, ...]  # sets the reference state from c->tick (init, set_tick), may be empty
    advance_call: tuple[str, ...]  # moves it one tick on (after each step), may be empty
    init_r: tuple[str, ...]  # _init: r = 0 (external reference only)
    store_r: tuple[str, ...]  # _step_ref: keep the finite r (external reference only)
    reference_function: tuple[str, ...]  # static _reference_jet(c, r) filling r[0..n] at c->tick, or () when unused
    generator_body: tuple[str, ...]  # statements filling xs[0..n] from r[0..n]
    admissible_body: tuple[str, ...]  # statements filling poly[0..n-1], which must be Hurwitz
    power: PowerFragments
    tuning: TuningFragments
    estimator: EstimatorFragments
    operation_count: int
    disturbance: "DisturbanceFragments"
    drive: DriveFragments = DriveFragments()  # slew limit and following-error trip: empty when off

    @property
    def measured(self) -> tuple[int, ...]:
        """Sensors: the index in x of each y[k] of _step_meas; () without sensors."""
        return self.estimator.measured

    @property
    def counts_per_unit(self) -> tuple[float, ...]:
        """Integer encoders: counts per unit of each y[k] of _step_counts; () without them."""
        return self.estimator.counts_per_unit

    @property
    def tuning_field(self) -> str:
        """The estimator's <name>_params member (cutoff_hz, lipschitz), "" without one."""
        return self.tuning.field

    @property
    def tuning_count(self) -> int:
        """Its entries (one per differentiated state)."""
        return self.tuning.count


@dataclass(frozen=True)
class DisturbanceFragments:
    """The C of ``controller.disturbance`` (``lower_disturbance``); all empty for ``none``."""

    fields: tuple[str, ...] = ()  # members of <name>_ctrl: the estimate's state
    init: tuple[str, ...] = ()  # _reset_state: the estimate's reset
    functions: tuple[str, ...] = ()  # the static update and a blank line, before _step_finish
    correct: tuple[str, ...] = ()  # _step_finish, after out is formed: out -= d_hat / g_n
    update: tuple[str, ...] = ()  # _step_finish, after the saturation of a finite out: the update
    api_functions: tuple[str, ...] = ()  # the public getter and reset, each after a blank line
    api: tuple[str, ...] = ()  # their header prototypes
    cdef: tuple[str, ...] = ()  # the bench's cffi declarations
