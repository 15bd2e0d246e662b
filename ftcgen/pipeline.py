"""The generation pipeline: file -> Model (frontend, admission) -> SymbolicSystem -> CUnit -> texts."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from ftcgen.codegen.cunit import CUnit
from ftcgen.codegen.lower_controller import lower
from ftcgen.codegen.printer import NotCError
from ftcgen.codegen.render import render
from ftcgen.errors import Budget, InputError, stage
from ftcgen.frontend.parse import parse_model, read_tree
from ftcgen.model import Law, Model
from ftcgen.symbolic.admission import admit
from ftcgen.symbolic.derive import SymbolicSystem, derive


def load_model(path: str | Path, overrides: Sequence[str] = ()) -> Model:
    """Read, override (``key.path=value``), validate and admit a model file."""
    return model_from_tree(read_tree(path, overrides), str(path))


def model_from_tree(raw: Any, source: str = "") -> Model:
    """Validate and admit an already-loaded YAML tree; errors carry ``source`` as their file name."""
    with stage("", source):
        return admit(parse_model(raw))


def generation_notes(model: Model) -> list[str]:
    """Warnings about a valid model's C: today, an input with no saturation at all."""
    if model.controller.u_limits is None:
        return [f"controller.u_limits: warning: u is unbounded: without u_limits the C never saturates "
                f"{model.input}, so any finite state gives a finite u with status OK, however large; "
                "set controller.u_limits: [u_min, u_max]"]
    return []


def generate_sources(model: Model) -> tuple[SymbolicSystem, CUnit, dict[str, str]]:
    """Derive, lower and render; work past ``limit("derive_ops")`` is bad input at ``derivation``."""
    with stage("derivation"):
        system = derive(model, Budget("derive_ops", "derivation"))
        try:
            unit = lower(system)
        except NotCError as exc:  # admission refuses what folds to no C value; this is the printer's own net
            raise InputError("derivation", f"the C cannot express a derived value: {exc}") from None
        return system, unit, render(unit)


def generate_file(path: str | Path, overrides: Sequence[str] = (), notes: list[str] | None = None) -> dict[str, str]:
    """File name -> text of the C a model file describes; the file must ask for the FTC (``law: ftc``).

    ``notes`` (when given) receives the warning lines about the model (:func:`generation_notes`),
    for the caller to print once the files are written.
    """
    model = load_model(path, overrides)
    if model.baseline.law is not Law.FTC:
        raise InputError("controller.law", f"{model.baseline.law.value} is a NumPy baseline for "
                                           "`ftcgen simulate`; only the finite-time controller (ftc) is generated",
                         str(path))
    if notes is not None:
        notes += generation_notes(model)
    with stage("", str(path)):
        return generate_sources(model)[2]
