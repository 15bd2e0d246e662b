"""Every emitted byte is the same under the lowest library versions pyproject.toml allows.

``make test`` installs SymPy, mpmath, NumPy, SciPy and Jinja2 at their lower bounds into
``.venv/minpins`` (tools/min_pins.py); here every golden variant is emitted again in a fresh
interpreter with those ahead on ``sys.path`` and must hash as the checked-in record does
(which this process's newest versions wrote and test_golden.py checks). NumPy 1.24 prints a
float32 as ``15909091000.0`` where NumPy 2 prints ``1.5909091e+10``: that is why float
literals are formatted by ftcgen itself (``codegen.printer.float32_text``).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from importlib.metadata import PathDistribution
from pathlib import Path

from conftest import ROOT
from goldens import fastpow_literals
from test_machine_independence import _record

sys.path.insert(0, str(ROOT / "tools"))
from min_pins import lower_bounds  # noqa: E402

MINPINS = ROOT / ".venv" / "minpins"


def _installed(target: Path) -> dict[str, str]:
    out = {}
    for info in target.glob("*.dist-info"):
        dist = PathDistribution(info)
        out[dist.metadata["Name"].lower()] = dist.version
    return out


def test_the_lowest_allowed_versions_are_what_is_installed_for_the_test() -> None:
    assert MINPINS.is_dir(), "run `make test` (it installs .venv/minpins with tools/min_pins.py)"
    installed = _installed(MINPINS)
    for name, version in lower_bounds().items():
        assert installed.get(name) is not None, f"{name} is not in {MINPINS}: run `make test`"
        assert tuple(int(p) for p in installed[name].split(".")[:2]) == tuple(int(p) for p in version.split(".")[:2]), \
            f"{MINPINS} holds {name} {installed[name]}, pyproject.toml's lower bound is {version}: run `make test`"


def test_emitted_bytes_do_not_depend_on_library_versions() -> None:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(MINPINS), str(ROOT), str(ROOT / "tests")]))
    probe = subprocess.run([sys.executable, "-c", "import numpy, scipy, sympy, mpmath, jinja2; "
                            "print(numpy.__version__, scipy.__version__, sympy.__version__, mpmath.__version__, "
                            "jinja2.__version__)"], env=env, capture_output=True, text=True, timeout=120)
    assert probe.returncode == 0, probe.stderr[-2000:]
    assert probe.stdout.split() == [_installed(MINPINS)[n] for n in ("numpy", "scipy", "sympy", "mpmath", "jinja2")]
    done = subprocess.run([sys.executable, str(ROOT / "tests" / "goldens.py")], env=env,
                          capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, done.stderr[-3000:]
    got: dict[str, str] = json.loads(done.stdout)
    derived = got.pop("tools/derive_fastpow.py")
    here = hashlib.sha256(json.dumps({v: fastpow_literals(v) for v in ("float", "float16", "double")}, sort_keys=True,
                                     default=str).encode("utf-8")).hexdigest()
    assert derived == here, f"under {probe.stdout.strip()} tools/derive_fastpow.py derives other coefficients"
    record = _record()
    assert got == record, f"under {probe.stdout.strip()} the emitted files differ from tests/golden/: " + ", ".join(
        sorted(k for k in set(got) | set(record) if got.get(k) != record.get(k)))
