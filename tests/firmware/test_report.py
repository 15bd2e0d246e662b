"""The Cortex-M4F resource report (ftcgen.firmware.report) and its checked-in copy generated/REPORT.md."""

from __future__ import annotations

import re

import pytest

from fwutil import QEMU, ROOT, host_cc, need
from ftcgen.firmware import meas_cost, worstcase
from ftcgen.firmware.clock import DEFAULT_CLOCK_MHZ
from ftcgen.firmware.report import SCALARS, measure, render_markdown
from ftcgen.pipeline import generate_sources, load_model

REPORT = ROOT / "generated" / "REPORT.md"
SEA = ROOT / "sea.yaml"
CLOCK = 100.0  # not the default: the figures must follow --clock-mhz


@pytest.fixture(scope="module")
def texts(tmp_path_factory: pytest.TempPathFactory) -> dict[float, str]:
    """The report of sea.yaml at the default clock and at CLOCK (one measurement: what report_text does)."""
    need(QEMU, newlib=True)
    host_cc()
    tmp = tmp_path_factory.mktemp("report")
    model = load_model(SEA)
    reports = [measure(model, s, tmp / s) for s in SCALARS]
    costs = [meas_cost.measure_meas(model, s, tmp / f"meas_{s}") for s in SCALARS]  # sea.yaml has sensors:
    return {clock: render_markdown(model.name, str(SEA), reports, clock, model.controller.rate_hz,
                                   model.codegen.scalar.value, costs)
            for clock in (DEFAULT_CLOCK_MHZ, CLOCK)}


@pytest.fixture(scope="module")
def text(texts: dict[float, str]) -> str:
    return texts[CLOCK]


def _row(text: str, label: str) -> list[str]:
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells and cells[0].strip("*").startswith(label):
            return [c.strip("*") for c in cells[1:]]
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
    insns = _ints(_row(text, "instructions per `sea_step`, median over 1257 ticks"))
    assert 0 < insns[0] < insns[1]  # the M4F has no double-precision FPU
    libm_float, libm_double = (c.split(", ") for c in _row(text, "libm functions"))
    assert all(f.endswith("f") for f in libm_float), libm_float
    assert not set(libm_double) & {f + "f" for f in libm_double}, libm_double


def test_worst_case_over_a_period_and_adversarial_inputs(text: str) -> None:
    """0.5 sin 5t at 1 kHz: 1257 ticks; worst >= period max and every adversarial kind; time at the clock."""
    assert "one reference period, 2 pi / 5 rad/s = 1.25664 s (1257 ticks at 1000 Hz" in text
    median = _ints(_row(text, "median over the period"))
    period_max = _ints(_row(text, "max over the period"))
    adversarial = _ints(_row(text, "max over adversarial inputs"))
    worst = _ints(_row(text, "worst case (instructions)"))
    assert worst == [max(p, a) for p, a in zip(period_max, adversarial)]
    assert all(m <= p for m, p in zip(median, period_max))
    for kind in worstcase.ADVERSARIAL:
        assert all(0 < v <= w for v, w in zip(_ints(_row(text, kind)), worst)), kind
    micro = [float(c.split()[0]) for c in _row(text, f"worst case at {CLOCK:g} MHz, lower bound")]
    assert micro == pytest.approx([w / CLOCK for w in worst], abs=0.006)
    share = [float(c) for c in _row(text, "worst case, % of the 1 ms tick")]
    assert share == pytest.approx([w / CLOCK / 10 for w in worst], abs=0.006)
    assert "lower bound" in text and "cycles" in text.lower()
    # sea.yaml chooses double, which the single-precision FPU runs in software: the report says so
    assert "**Warning**: the model chooses `controller.scalar: double`" in text and "fpv4-sp-d16" in text


@pytest.mark.parametrize("reference,ticks,periodic", [
    ("0.5*sin(5*t)", 1257, True),
    ("0.3*sin(2*t) + 0.1*cos(3*t + 0.5)", 6284, True),   # fundamental 1 rad/s
    ("0.3*sin(2*t) + 0.1*sin(2.5*t)", 10000, False),     # fundamental 0.5 rad/s: 12.6 s > 10 s
    ("0.2*sin(t) + 0.1*sin(sqrt(2)*t)", 10000, False),   # incommensurate
    ("0.1*t + sin(3*t)", 10000, False),                  # a term in t
    ("0.5", 10000, False),                               # constant
    ("external", 10000, False),
])
def test_reference_period(reference: str, ticks: int, periodic: bool) -> None:
    model = load_model(ROOT / "sea.yaml", [f"reference={reference}"])
    system = generate_sources(model)[0]
    period = worstcase.reference_period(model, system)
    assert (period.ticks, period.periodic) == (ticks, periodic), period


def test_report_has_the_cost_of_step_meas(text: str) -> None:
    """Encoder-only section: _step_meas against _step on the same estimate, and the estimator's flash."""
    assert "## Encoder-only step `sea_step_meas`" in text
    meas, worst = _ints(_row(text, "median `_step_meas`")), _ints(_row(text, "worst `_step_meas`"))
    step, added = _ints(_row(text, "median `_step` on the same estimate")), _ints(_row(text, "estimator: median added"))
    assert all(w >= m > s > 0 for w, m, s in zip(worst, meas, step))  # the estimator costs something
    assert all(a > 0 for a in added)
    flash, full = _ints(_row(text, "controller `.text + .data`")), _ints(_row(text, "the same without"))
    estimator = _ints(_row(text, "flash of the estimator"))
    assert [f - g for f, g in zip(flash, full)] == estimator and all(e > 0 for e in estimator)
    us = [float(c) for c in _row(text, f"median `_step_meas` at {CLOCK:g} MHz")]
    assert us == pytest.approx([m / CLOCK for m in meas], abs=0.006)  # follows --clock-mhz


def test_checked_in_report_is_fresh(texts: dict[float, str]) -> None:
    """generated/REPORT.md is what the report gives now at the default clock (toolchain line aside)."""
    def body(t: str) -> list[str]:
        return [re.sub(r"toolchain: .*", "", line) for line in t.splitlines()]
    assert REPORT.is_file(), "generated/REPORT.md missing: run `make regen`"
    assert body(REPORT.read_text()) == body(texts[DEFAULT_CLOCK_MHZ]), \
        "generated/REPORT.md is stale: run `make regen`"


@pytest.mark.parametrize("clock", ["0", "-168", "nan", "inf", "1e5"])
def test_bad_clock_is_bad_input(clock: str, capsys: pytest.CaptureFixture[str]) -> None:
    """`ftcgen report --clock-mhz` outside (0, 10000): exit 2, one line naming the flag, no tool run."""
    from ftcgen.cli import main

    assert main(["report", str(SEA), "--clock-mhz", clock]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--clock-mhz" in err[0], err
