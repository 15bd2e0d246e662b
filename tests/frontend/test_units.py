"""The optional units: section (frontend/units.py): validated once, shown everywhere, never in the C."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

import ftcgen
from ftcgen.cli import main
from ftcgen.errors import InputError
from ftcgen.pipeline import generate_sources

ROOT = Path(__file__).resolve().parents[2]
SEA = yaml.safe_load((ROOT / "sea.yaml").read_text())


def sea_with_units(units: object) -> dict:
    return {**SEA, "units": units}


def test_sea_has_its_units_and_a_file_without_them_has_none() -> None:
    model = ftcgen.load(ROOT / "sea.yaml")
    assert model.units.unit("q_l") == "rad" and model.units.unit("F_m") == "N m" and model.units.time == "s"
    assert model.units.label("q_l") == "q_l (rad)" and model.units.dimension("F_m") == "(N m)"
    bare = ftcgen.from_dict({k: v for k, v in SEA.items() if k != "units"})
    assert bare.units.unit("q_l") == "" and bare.units.label("q_l") == "q_l"
    assert bare.units.dimension("q_l") == "[q_l]"


@pytest.mark.parametrize("units, path, problem", [
    ({"q_ll": "rad"}, "units.q_ll", "unknown name; did you mean 'q_l'?"),
    ({"nothing_like_it": "rad"}, "units.nothing_like_it", "unknown name"),
    ({"q_l": 3}, "units.q_l", "expected a unit as text"),
    ({"q_l": ""}, "units.q_l", "a unit is 1..24 characters"),
    ({"q_l": "r" * 25}, "units.q_l", "a unit is 1..24 characters"),
    ({"q_l": "$\\alpha$"}, "units.q_l", "a unit is letters, digits"),
    ({"q_l": "rad\nm"}, "units.q_l", "a unit is letters, digits"),
    ({"q_l": "rad\x1b[2J"}, "units.q_l", "a unit is letters, digits"),
    ({"time": "ms"}, "units.time", "must be s"),
    ("rad", "units", "expected a mapping of name: unit"),
])
def test_bad_units_are_one_line_naming_the_key(units: object, path: str, problem: str, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(InputError) as info:
        ftcgen.from_dict(sea_with_units(units))
    assert info.value.path == path and problem in info.value.problem
    src = tmp_path / "m.yaml"
    src.write_text(yaml.safe_dump(sea_with_units(units)))
    assert main(["check", str(src)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"{src}: {path}: ")
    assert err[:-1].isprintable()


def test_units_never_reach_the_c() -> None:
    """The generated C is byte for byte the same with any units, even ones that look like C."""
    bare = generate_sources(ftcgen.from_dict({k: v for k, v in SEA.items() if k != "units"}))[2]
    odd = sea_with_units({"q_l": "m*/ x", "F_m": "N m", "dq_l": "(rad/s)^2 %", "time": "s"})
    assert generate_sources(ftcgen.from_dict(odd))[2] == bare
    assert generate_sources(ftcgen.load(ROOT / "sea.yaml"))[2] == bare


def test_parameters_and_the_input_take_units_too() -> None:
    model = ftcgen.from_dict(sea_with_units({"k": "N m/rad", "F_m": "N m"}))
    assert model.units.unit("k") == "N m/rad" and model.units.unit("F_m") == "N m"
