"""Sanitised host fuzzing of the generated C (firmware/fuzz_main.c under ASan + UBSan).

At least 10^5 calls of _set_params, _set_tick, _step and _step_ref per configuration
with random, huge, tiny, subnormal, NaN and Inf values; no sanitiser report, no
crash, and the contract checks of the driver (see its header comment) all hold.
"""

from __future__ import annotations

import re
import zlib
from pathlib import Path

import pytest

from fwutil import CONFIG_IDS, CONFIGS, host_cc, sources
from ftcgen.firmware import fuzz

ITERATIONS = 120_000  # about 95% of them are calls of the four entry points
MIN_CALLS = 100_000


@pytest.fixture(scope="module")
def gen(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("gen")


@pytest.mark.parametrize("path,scalar,overrides", CONFIGS, ids=CONFIG_IDS)
def test_fuzz_sanitised(path: Path, scalar: str, overrides: tuple[str, ...], gen: Path,
                        tmp_path: Path) -> None:
    cc = host_cc()
    _, unit, c_file = sources(path, scalar, overrides, gen)
    exe = fuzz.build_fuzz(c_file, unit.name, unit.real, tmp_path, cc=cc)
    seed = zlib.crc32(f"{unit.name}-{scalar}-{overrides}".encode())
    res = fuzz.run_fuzz(exe, seed, ITERATIONS)
    assert res.clean, f"seed {seed}:\n{res.output[-4000:]}"
    c = res.counts
    assert c["calls"] >= MIN_CALLS, c
    # Every outcome was exercised: accepted and rejected parameters, good and bad inputs.
    assert c["ok"] > 0 and c["einput"] > 0 and c["eparam"] > 0 and c["accepted"] > 0, c


def test_fuzz_driver_catches_out_of_bounds(gen: Path, tmp_path: Path) -> None:
    """The sanitisers are live: one read past x[N] in _step must abort the run."""
    cc = host_cc()
    _, unit, c_file = sources(*CONFIGS[0], gen)
    text = c_file.read_text()
    step = re.compile(rf"(int\s+{unit.name}_step\s*\([^)]*\)\s*\{{)")
    assert step.search(text), "cannot find the step function to mutate"
    bad = tmp_path / "src" / c_file.name
    bad.parent.mkdir()
    bad.write_text(step.sub(rf"\1\n    volatile {unit.name}_real sink = x[{unit.NAME}_N]; (void)sink;",
                            text, count=1))
    (bad.parent / unit.header).write_text(c_file.with_name(unit.header).read_text())
    res = fuzz.run_fuzz(fuzz.build_fuzz(bad, unit.name, unit.real, tmp_path, cc=cc), 1, 1000)
    assert not res.clean and "heap-buffer-overflow" in res.output, res.output[-2000:]


def test_fuzz_driver_fuzzes_the_estimator_settings() -> None:
    """The driver is built to randomise cutoff_hz / lipschitz whenever the params carry them (and only then)."""
    from conftest import ROOT

    golden = ROOT / "tests" / "golden"
    header = (golden / "sea" / "sea.h").read_text(encoding="utf-8")
    assert fuzz._tuning_flags(header, "sea") == ["-DFUZZ_TUNING=cutoff_hz", "-DFUZZ_TUNING_N=2"]
    header = (golden / "pendulum_drive" / "pendulum_drive.h").read_text(encoding="utf-8")
    assert fuzz._tuning_flags(header, "pendulum_drive") == ["-DFUZZ_TUNING=lipschitz", "-DFUZZ_TUNING_N=1",
                                                            "-DFUZZ_LEVANT"]
    assert fuzz._tuning_flags((golden / "sea_full_state" / "sea.h").read_text(encoding="utf-8"), "sea") == []
