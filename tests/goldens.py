"""The golden variants (tests/golden/variants.yaml) and every file the pipeline emits for one.

Shared by the golden test and by the machine-independence test, which runs
``python tests/goldens.py`` in subprocesses under other BLAS kernels and hash seeds.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "golden"
VARIANTS: dict[str, dict[str, object]] = yaml.safe_load((GOLDEN / "variants.yaml").read_text(encoding="utf-8"))


def emitted(variant: dict[str, object]) -> dict[str, str]:
    """Every file ``ftcgen.pipeline.emit`` yields for one variant: the controller, and its true plant if it has one."""
    from ftcgen.errors import InputError
    from ftcgen.pipeline import Artefact, EmitOptions, check_plant, emit, load_model
    from ftcgen.sim.stiffness import resolved

    model = load_model(ROOT / str(variant["model"]), [str(s) for s in variant["set"]])  # type: ignore[attr-defined]
    try:
        check_plant(model)
    except InputError:  # reference: external has no closed-loop run, hence no plant
        return dict(emit(model).files)
    return dict(emit(resolved(model), EmitOptions(frozenset({Artefact.CONTROLLER, Artefact.PLANT}))).files)


def fastpow_literals(variant: str) -> dict[str, list[str]]:
    """What tools/derive_fastpow.py derives for one fragment ("float", "float16" or "double"): coefficients, tables."""
    spec = importlib.util.spec_from_file_location("derive_fastpow", ROOT / "tools" / "derive_fastpow.py")
    assert spec is not None and spec.loader is not None
    derive = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(derive)
    lits: dict[str, list[str]] = derive.derive(variant, verbose=False)
    return lits


def digest() -> dict[str, str]:
    """sha256 of every emitted file of every variant, and of the derived fast-power literals."""
    out = {f"{name}/{fname}": hashlib.sha256(text.encode("utf-8")).hexdigest()
           for name in sorted(VARIANTS) for fname, text in sorted(emitted(VARIANTS[name]).items())}
    lits = json.dumps({v: fastpow_literals(v) for v in ("float", "float16", "double")}, sort_keys=True, default=str)
    out["tools/derive_fastpow.py"] = hashlib.sha256(lits.encode("utf-8")).hexdigest()
    return out


if __name__ == "__main__":
    json.dump(digest(), sys.stdout, sort_keys=True)
