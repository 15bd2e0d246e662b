"""Golden records: the emitted C of every example and variant, byte for byte.

The records under ``tests/golden/`` were first made before the architecture move
and are refreshed only by ``make regen`` (``pytest tests/codegen/test_golden.py
--update-golden``); this test fails while any of them is stale, so a change of
the emitted C is always a reviewed change of a checked-in file.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from conftest import ROOT
from ftcgen.errors import InputError
from ftcgen.pipeline import generate_sources, load_model
from ftcgen.sim.batch import plant_sources

GOLDEN = ROOT / "tests" / "golden"
VARIANTS: dict[str, dict[str, object]] = yaml.safe_load((GOLDEN / "variants.yaml").read_text(encoding="utf-8"))


def emitted(variant: dict[str, object]) -> dict[str, str]:
    """Every file the pipeline emits for one variant: the controller, and its true plant if it has one."""
    model = load_model(ROOT / str(variant["model"]), [str(s) for s in variant["set"]])  # type: ignore[attr-defined]
    files = dict(generate_sources(model)[2])
    try:
        files.update(plant_sources(model)[1])
    except InputError:
        pass  # reference: external has no closed-loop run, hence no plant
    return files


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_emitted_c_matches_golden_record(name: str, request: pytest.FixtureRequest) -> None:
    folder = GOLDEN / name
    files = emitted(VARIANTS[name])
    if request.config.getoption("--update-golden"):
        folder.mkdir(exist_ok=True)
        for stale in set(p.name for p in folder.iterdir()) - set(files):
            (folder / stale).unlink()
        for fname, text in files.items():
            (folder / fname).write_text(text, encoding="utf-8", newline="\n")
    recorded = {p.name: p.read_text(encoding="utf-8") for p in sorted(folder.iterdir())} if folder.is_dir() else {}
    assert sorted(recorded) == sorted(files), f"{name}: files differ from the record; run `make regen`"
    for fname, text in files.items():
        assert text == recorded[fname], f"{name}/{fname} is stale; run `make regen` and review the diff"


def test_no_orphan_records() -> None:
    folders = {p.name for p in GOLDEN.iterdir() if p.is_dir()}
    assert folders == set(VARIANTS), "tests/golden/ holds folders that variants.yaml does not name"
