"""Property test: any mutation of a valid model gives exit 0 or 2, never an internal error."""

from __future__ import annotations

import copy
import os
import tempfile
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hostile import KEY_PRESENCE, yaml_paths

from ftcgen.cli import main

ROOT = Path(__file__).resolve().parents[2]
SEA = yaml.safe_load((ROOT / "sea.yaml").read_text())

TOKENS = ["q_l", "dq_l", "q_m", "dq_m", "F_m", "k", "m_l", "t", "sin(", "exp(", "abs(", "sign(", "(", ")",
          "+", "-", "*", "/", "**", "0", "1e308", "-0.3", "2", "1/0", "__x", ".", "[0]", "'s'", ",", "lambda"]
junk = st.one_of(
    st.none(), st.booleans(), st.integers(-10**20, 10**20), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12), st.lists(st.sampled_from(TOKENS), max_size=8).map("".join),
    st.lists(st.floats(-10, 10), max_size=6), st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
)


PATHS = yaml_paths(SEA)


def _set(doc: Any, path: tuple[Any, ...], value: Any) -> None:
    for key in path[:-1]:
        doc = doc[key]
    doc[path[-1]] = value


# Fixed examples in CI (reproducible); FTCGEN_FUZZ_RANDOM=1 FTCGEN_FUZZ_EXAMPLES=2000 to hunt.
@settings(max_examples=int(os.environ.get("FTCGEN_FUZZ_EXAMPLES", "200")), deadline=None,
          suppress_health_check=[HealthCheck.too_slow], derandomize="FTCGEN_FUZZ_RANDOM" not in os.environ)
@given(st.lists(st.tuples(st.sampled_from(PATHS), junk), min_size=1, max_size=3))
def test_mutated_models_never_crash(mutations: list[tuple[tuple[Any, ...], Any]]) -> None:
    doc = copy.deepcopy(SEA)
    for path, value in mutations:
        try:
            _set(doc, path, value)
        except (KeyError, IndexError, TypeError):
            pass  # an earlier mutation removed the parent: fine
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "m.yaml"
        src.write_text(yaml.safe_dump(doc))
        out = Path(tmp) / "out"
        with pytest.MonkeyPatch.context() as mp:
            captured: list[str] = []
            mp.setattr("sys.stderr", _Sink(captured))
            rc = main(["generate", str(src), "-o", str(out)])
        err = "".join(captured)
        assert rc in (0, 2), err
        assert "internal error" not in err and "Traceback" not in err
        if rc == 2:  # one line, or one per missing/unknown key (errors.InputErrors)
            lines = err.splitlines()
            assert len(lines) == 1 or all(any(k in line for k in KEY_PRESENCE) for line in lines), lines
            assert err.endswith("\n") and not out.exists()


class _Sink:
    def __init__(self, store: list[str]) -> None:
        self.store = store

    def write(self, text: str) -> int:
        self.store.append(text)
        return len(text)

    def flush(self) -> None:
        pass
