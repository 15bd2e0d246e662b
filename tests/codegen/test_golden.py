"""Golden records: the emitted C of every example and variant, byte for byte.

The records under ``tests/golden/`` were first made before the architecture move
and are refreshed only by ``make regen`` (``pytest tests/codegen/test_golden.py
--update-golden``); this test fails while any of them is stale, so a change of
the emitted C is always a reviewed change of a checked-in file.
"""

from __future__ import annotations

import pytest

from goldens import GOLDEN, VARIANTS, emitted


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
