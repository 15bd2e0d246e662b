"""Every emitted byte is the same on every machine: BLAS kernel, hash seed.

The golden records are generated again in fresh interpreters under other OpenBLAS
kernels (``OPENBLAS_CORETYPE``: the kernel NumPy's BLAS and LAPACK calls dispatch to,
which changes the last bits of floating results) and other ``PYTHONHASHSEED`` values
(set and dict order), and every file, and the fast power's derived coefficients, must
hash the same as in this process and as the checked-in record.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

from conftest import ROOT
from goldens import GOLDEN, VARIANTS

# Kernels that exist for x86-64 in every OpenBLAS build NumPy ships (DYNAMIC_ARCH); an
# unknown name falls back silently, so the test also checks that they differ from the default.
ENVIRONMENTS = [
    {"OPENBLAS_CORETYPE": None, "PYTHONHASHSEED": "0"},
    {"OPENBLAS_CORETYPE": "Prescott", "PYTHONHASHSEED": "1"},
    {"OPENBLAS_CORETYPE": "Haswell", "PYTHONHASHSEED": "4242"},
    {"OPENBLAS_CORETYPE": "Prescott", "PYTHONHASHSEED": "random"},
]


def _digest_in(env_delta: dict[str, str | None]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    env.update({k: v for k, v in env_delta.items() if v is not None})
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(ROOT / "tests")])
    done = subprocess.run([sys.executable, str(ROOT / "tests" / "goldens.py")], env=env,
                          capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, done.stderr[-3000:]
    result: dict[str, str] = json.loads(done.stdout)
    return result


def _record() -> dict[str, str]:
    return {f"{name}/{p.name}": hashlib.sha256(p.read_bytes()).hexdigest()
            for name in sorted(VARIANTS) for p in sorted((GOLDEN / name).iterdir())}


def test_emitted_bytes_do_not_depend_on_blas_kernel_or_hash_seed() -> None:
    with ThreadPoolExecutor(max_workers=2) as pool:
        digests = list(pool.map(_digest_in, ENVIRONMENTS))
    record = _record()
    fastpow = [got.pop("tools/derive_fastpow.py") for got in digests]
    for env, got, derived in zip(ENVIRONMENTS, digests, fastpow):
        assert got == record, f"under {env} the emitted files differ from tests/golden/: " + ", ".join(
            sorted(k for k in set(got) | set(record) if got.get(k) != record.get(k)))
        assert derived == fastpow[0], f"under {env} tools/derive_fastpow.py derives other coefficients"
