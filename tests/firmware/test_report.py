"""The Cortex-M4F resource report (ftcgen.firmware.report) and its checked-in copy generated/REPORT.md."""

from __future__ import annotations

import re

import pytest

from fwutil import QEMU, ROOT, host_cc, need
from ftcgen.firmware.report import report_text

REPORT = ROOT / "generated" / "REPORT.md"


@pytest.fixture(scope="module")
def text() -> str:
    need(QEMU, newlib=True)
    host_cc()
    return report_text(str(ROOT / "sea.yaml"))


def _row(text: str, label: str) -> list[str]:
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells and cells[0].startswith(label):
            return cells[1:]
    raise AssertionError(f"no row {label!r} in the report")


def _ints(cells: list[str]) -> list[int]:
    return [int(re.match(r"\d+", c).group()) for c in cells]  # type: ignore[union-attr]


def test_report_has_flash_ram_stack_and_instructions(text: str) -> None:
    assert "| float | double |" in text
    text_b = _ints(_row(text, "controller `.text`"))
    assert all(v > 0 for v in text_b)
    assert _ints(_row(text, "controller `.data`")) == [0, 0]
    assert _ints(_row(text, "controller `.bss`")) == [0, 0]
    flash = _ints(_row(text, "flash linked"))
    assert all(f > t for f, t in zip(flash, text_b))
    ram = _ints(_row(text, "RAM per instance"))
    assert ram[0] < ram[1]  # float halves the instance
    static, peak = _ints(_row(text, "stack of `sea_step`, static")), _ints(_row(text, "stack of `sea_step`, measured"))
    assert all(0 < s <= p < 4096 for s, p in zip(static, peak))
    insns = _ints(_row(text, "instructions per `sea_step`"))
    assert 0 < insns[0] < insns[1]  # the M4F has no double-precision FPU
    libm_float, libm_double = (c.split(", ") for c in _row(text, "libm functions"))
    assert all(f.endswith("f") for f in libm_float), libm_float
    assert not set(libm_double) & {f + "f" for f in libm_double}, libm_double


def test_checked_in_report_is_fresh(text: str) -> None:
    """generated/REPORT.md is what the report gives now (toolchain line aside)."""
    def body(t: str) -> list[str]:
        return [re.sub(r"toolchain: .*", "", line) for line in t.splitlines()]
    assert REPORT.is_file(), "generated/REPORT.md missing: run `make regen`"
    assert body(REPORT.read_text()) == body(text), "generated/REPORT.md is stale: run `make regen`"

