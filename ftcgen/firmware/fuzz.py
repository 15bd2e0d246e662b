"""Sanitised host fuzzing: ``firmware/fuzz_main.c`` with the controller under ASan + UBSan."""

from __future__ import annotations

import re

import os
from dataclasses import dataclass
from pathlib import Path

from ftcgen.firmware.toolchain import FIRMWARE_DIR, run

FUZZ_FLAGS = ("-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror")
SANITIZE_FLAGS = ("-fsanitize=address,undefined", "-fsanitize=float-cast-overflow",
                  "-fno-sanitize-recover=all", "-fno-omit-frame-pointer")


@dataclass
class FuzzResult:
    """Outcome of one ``firmware/fuzz_main.c`` run."""

    returncode: int
    counts: dict[str, int]  # calls, ok, eparam, einput, accepted
    failed: dict[str, int]  # contract check -> number of violations
    output: str             # stdout + stderr (sanitiser reports land on stderr)

    @property
    def clean(self) -> bool:
        return self.returncode == 0 and not self.failed and "runtime error" not in self.output \
            and "Sanitizer" not in self.output


def build_fuzz(controller_c: Path, name: str, real: str, out_dir: Path, *,
               firmware_dir: Path = FIRMWARE_DIR, cc: str | None = None) -> Path:
    """Build the fuzz driver with the controller under ASan + UBSan (host compiler)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    exe = out_dir / f"{name}_fuzz"
    header = (Path(controller_c).parent / f"{name}.h").read_text(encoding="utf-8")
    meas = ["-DFUZZ_MEAS"] if f"#define {name.upper()}_M " in header else []  # sensors: _step_meas too
    meas += _tuning_flags(header, name)
    meas += [flag for flag, macro in (("-DFUZZ_RATE", "_S_RATE "), ("-DFUZZ_TRIP", "_EFAULT "))
             if f"#define {name.upper()}{macro}" in header]  # the drive features, when the model has them
    run([cc or os.environ.get("CC", "gcc"), *FUZZ_FLAGS,
         *SANITIZE_FLAGS, f'-DFUZZ_HEADER="{name}.h"', f"-DFUZZ_PREFIX={name}",
         f"-DFUZZ_NAME={name.upper()}", *(["-DFUZZ_FLOAT"] if real == "float" else []), *meas,
         f"-I{Path(controller_c).parent}", firmware_dir / "fuzz_main.c", controller_c,
         "-lm", "-o", exe])
    return exe


def _tuning_flags(header: str, name: str) -> list[str]:
    """-DFUZZ_TUNING=<member> -DFUZZ_TUNING_N=<entries> (-DFUZZ_LEVANT) when the params carry estimator settings."""
    found = re.search(rf"^\s*{name}_real (cutoff_hz|lipschitz)\[(\d+)\];", header, re.M)
    if found is None:
        return []
    field, count = found.groups()
    return [f"-DFUZZ_TUNING={field}", f"-DFUZZ_TUNING_N={count}", *(["-DFUZZ_LEVANT"] if field == "lipschitz" else [])]


def run_fuzz(exe: Path, seed: int, iterations: int, *, timeout: float = 120.0) -> FuzzResult:
    """Run a ``build_fuzz`` executable; sanitiser findings abort it with a nonzero status."""
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    proc = run([exe, str(seed), str(iterations)], timeout=timeout, env=env, check=False)
    out = proc.stdout + proc.stderr
    counts: dict[str, int] = {}
    failed: dict[str, int] = {}
    for line in proc.stdout.splitlines():
        if line.startswith("FUZZ "):
            counts = {k: int(v) for k, v in (kv.split("=") for kv in line.split()[1:])}
        elif line.startswith("FAILED "):
            _, check, count = line.split()
            failed[check] = int(count)
    return FuzzResult(proc.returncode, counts, failed, out)
