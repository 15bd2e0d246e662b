"""The lowered controller: C fragments only, ready for the templates (no SymPy here)."""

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
    advance_call: tuple[str, ...]  # the reference state one tick on, as in _step
    store_r: tuple[str, ...]  # keep a finite r (external reference), as in _step_ref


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
    spow_function: tuple[str, ...]  # static <name>_spow(a, p) through libm, or () (spow: fast)
    includes: tuple[str, ...]  # extra system headers, e.g. "<string.h>"
    bits_type: str  # unsigned integer type of the scalar's bit pattern (non-finite tests)
    sign_mask: str  # IEEE 754 masks of that pattern, as C constants
    exp_mask: str
    mant_mask: str
    check_all: tuple[str, ...]  # body of _check_all(x): one test of all x[i], unrolled
    support: tuple[str, ...]  # static helper functions (fast power, 128-bit phase), may be empty
    state_fields: tuple[str, ...]  # extra members of <name>_ctrl (external r, rotation state)
    state_functions: tuple[str, ...]  # static anchor/advance of a stateful reference, else empty
    anchor_call: tuple[str, ...]  # sets the reference state from c->tick (init, set_tick), may be empty
    advance_call: tuple[str, ...]  # moves it one tick on (after each step), may be empty
    init_r: tuple[str, ...]  # _init: r = 0 (external reference only)
    store_r: tuple[str, ...]  # _step_ref: keep the finite r (external reference only)
    reference_body: tuple[str, ...]  # statements filling r[0..n] at c->tick
    generator_body: tuple[str, ...]  # statements filling xs[0..n] from r[0..n]
    admissible_body: tuple[str, ...]  # statements filling poly[0..n-1], which must be Hurwitz
    law_locals: tuple[str, ...]  # declarations of the law's statements
    law_body: tuple[str, ...]  # v -= k_i sig(z_i)^p_i over i
    power_fill: tuple[str, ...]  # _derive: the prepared exponents of the fast power into d
    power_copy: tuple[str, ...]  # _copy: those members
    measured: tuple[int, ...]  # sensors: index in x of each y[k] of _step_meas; () without sensors
    estimator_types: tuple[str, ...]  # header: <NAME>_M, the estimator's state struct (lower_estimator)
    estimator_fields: tuple[str, ...]  # members of <name>_ctrl
    estimator_init: tuple[str, ...]  # statements of _init
    estimators: tuple[EstimatorUnit, ...]  # () or one: _step_meas, _step_meas_ref, _estimate, _reset_estimator
    estimator_api: tuple[str, ...]  # their prototypes
    estimator_cdef: tuple[str, ...]  # their cffi declarations (bench)
    tuning_field: str  # the estimator's <name>_params member (cutoff_hz, lipschitz), "" without one
    tuning_count: int  # its entries (one per differentiated state)
    params_fields: tuple[str, ...]  # further members of <name>_params (lower_tuning)
    derived_fields: tuple[str, ...]  # further members of <name>_derived
    default_tuning: str  # their part of the defaults' initializer: "" or ", { ... }"
    derive_locals: tuple[str, ...]  # _derive: declarations of the settings' constants
    tuning_check: tuple[str, ...]  # _derive: EPARAM unless the settings are admissible
    tuning_fill: tuple[str, ...]  # _derive: their constants into d
    tuning_copy: tuple[str, ...]  # _copy: their constants
    params_doc: tuple[str, ...]  # the end of _set_params' header comment (the settings' rule with sensors:)
    cdef_params: tuple[str, ...]  # cffi: the members above
    cdef_derived: tuple[str, ...]
    operation_count: int
