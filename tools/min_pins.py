"""Install the lowest versions pyproject.toml allows of the libraries that compute emitted numbers.

``make test`` runs this once (into ``.venv/minpins``); tests/codegen/test_version_independence.py
then emits every golden variant with those versions ahead on ``sys.path`` and compares bytes
with the record the newest versions give. The list is what reaches the C: SymPy (derivation,
printing), mpmath (constants rounded once), NumPy and SciPy (literal checks, analysis) and
Jinja2 (the templates).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("sympy", "mpmath", "numpy", "scipy", "jinja2")


def lower_bounds() -> dict[str, str]:
    """name -> the ``>=`` version of each of PACKAGES in pyproject.toml's dependencies."""
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    deps = text.split("dependencies = [", 1)[1].split("]", 1)[0]
    found = dict(re.findall(r'"([A-Za-z0-9_.-]+)>=([0-9][0-9.]*)"', deps))
    missing = [p for p in PACKAGES if p not in found]
    if missing:
        raise SystemExit(f"pyproject.toml: no lower bound for {', '.join(missing)} in [project] dependencies")
    return {p: found[p] for p in PACKAGES}


def main(target: str) -> int:
    pins = [f"{name}=={version}" for name, version in lower_bounds().items()]
    return subprocess.call([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--upgrade",
                            "--target", target, *pins])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else str(ROOT / ".venv" / "minpins")))
