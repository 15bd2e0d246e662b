"""The whole generation pipeline in one call: file -> Model -> SymbolicSystem -> CUnit -> texts."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from .derive import SymbolicSystem, derive
from .cunit import CUnit
from .lower import lower
from .model import Model
from .parse import load_model
from .render import render


def generate_sources(model: Model, cse: bool = True) -> tuple[SymbolicSystem, CUnit, dict[str, str]]:
    system = derive(model)
    unit = lower(system, cse=cse)
    return system, unit, render(unit)


def generate_file(path: str | Path, overrides: Sequence[str] = ()) -> dict[str, str]:
    return generate_sources(load_model(path, overrides))[2]
