"""The lowered controller: C fragments only, ready for the templates (no SymPy here)."""

from __future__ import annotations

from dataclasses import dataclass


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
    default_k: str  # initializer of k[]: "k1, k2, ..."
    default_tau: str
    default_ell: str
    default_u_min: str
    default_u_max: str
    weights: tuple[str, ...]  # c_1..c_n
    inv_G: str
    one: str
    zero: str
    pow: str
    includes: tuple[str, ...]  # extra system headers, e.g. "<string.h>"
    support: tuple[str, ...]  # static helper functions (fast power, 128-bit phase), may be empty
    state_fields: tuple[str, ...]  # extra members of <name>_ctrl
    anchor_body: tuple[str, ...]  # sets the reference state from c->tick (init, set_tick)
    advance_body: tuple[str, ...]  # moves the reference state one tick on (after each step)
    reference_body: tuple[str, ...]  # statements filling r[0..n] at c->tick
    generator_body: tuple[str, ...]  # statements filling xs[0..n] from r[0..n]
    admissible_body: tuple[str, ...]  # statements filling poly[0..n-1], which must be Hurwitz
    law_body: tuple[str, ...]  # v -= k_i sig(z_i)^p_i, unrolled over i
    operation_count: int
