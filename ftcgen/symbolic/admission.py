"""Admit a parsed model: resolve its gains to K and apply the Hurwitz rule (docs/mathematics.md, the law).

The front end validates keys, types and ranges; what needs the model's algebra
(the roots of K, the linearised closed loop of physical coordinates) is decided
here, before any derivation, and reported with the same one-line key paths.
"""

from __future__ import annotations

import dataclasses

from ftcgen.errors import InputError
from ftcgen.model import Coordinates, GainSource, Model
from ftcgen.symbolic.acceptance import admit_c
from ftcgen.symbolic.linearize import admissibility_polynomial
from ftcgen.symbolic.placement import gains_for_closed_loop_poles
from ftcgen.symbolic.poly import K_from_poles, is_hurwitz
from ftcgen.symbolic.values import check_model_values


def admit(model: Model) -> Model:
    """``model`` with K resolved from its gain source, or InputError if the rule refuses it."""
    check_model_values(model)  # first: the linearisation below would meet zoo, I or AccumBounds
    c = model.controller
    if c.gain_source is GainSource.POLES:
        K = tuple(float(k) for k in K_from_poles(c.poles))
        model = dataclasses.replace(model, controller=dataclasses.replace(c, K=K))
    elif c.gain_source is GainSource.CLOSED_LOOP_POLES:
        K = gains_for_closed_loop_poles(model, c.poles, c.ell)
        model = dataclasses.replace(model, controller=dataclasses.replace(c, K=K))
    _check_hurwitz(model)
    admit_c(model)
    return model


def _check_hurwitz(model: Model) -> None:
    c = model.controller
    if is_hurwitz(tuple(admissibility_polynomial(model, c.K, c.ell))):
        return
    if c.coordinates is Coordinates.CHAIN:
        n = model.n
        raise InputError("controller.K", f"{list(c.K)} is not Hurwitz: s^{n} + k{n} s^{n - 1} + ... + k1 has a root with real part >= 0")
    raise InputError("controller", f"K = {list(c.K)} with ell = {c.ell:g} gives an unstable linearised closed loop (tau = 0, physical coordinates)")
