"""Property test over a grammar of hostile model files: every promise of docs/cli.md (exit codes) at once.

Documents are built from sea.yaml: any value may be replaced by a fragment of the
grammar below (numbers of every range, expression trees over the whitelist and
beyond it, deep nesting, alias bombs, recursive aliases, complex and duplicate keys,
control characters), and the bytes may be corrupted. For each one, in-process:

* the exit code is 0, 1 or 2, never 3;
* on 2, exactly one printable stderr line that starts with the file name;
* on anything but 0, the output directory is exactly as it was;
* the run ends within its budget.

Fixed examples in CI (derandomized); FTCGEN_FUZZ_RANDOM=1 FTCGEN_FUZZ_EXAMPLES=500 to hunt.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from hostile import SEA_TEXT, assert_one_line, run, snapshot

STATES = ["q_l", "dq_l", "q_m", "dq_m"]
NAMES = [*STATES, "F_m", "k", "m_l", "m_m", "b_l", "b_m", "t", "zeta", "__class__", "sin", "x\u202e"]
FUNCS = ["sin", "cos", "tan", "exp", "log", "sqrt", "tanh", "sinh", "cosh", "atan", "abs", "sign", "exec", "open"]
NUMBERS = ["0", "1", "2.5", "-0.3", "1e3", "1e-300", "1e308", "1e400", "10**400", "2**64**64", "9" * 60, "0x1f",
           "1/0", "(-2)**0.5", ".5", "1_000"]

leaf = st.one_of(st.sampled_from(NAMES), st.sampled_from(NUMBERS))


def _extend(children: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    return st.one_of(
        st.tuples(children, st.sampled_from(["+", "-", "*", "/", "**", "//", " if 1 else "]), children)
        .map(lambda p: f"({p[0]}{p[1]}{p[2]})"),
        st.tuples(st.sampled_from(FUNCS), children).map(lambda p: f"{p[0]}({p[1]})"),
        children.map(lambda c: f"-{c}"),
        st.tuples(children, st.integers(2, 64)).map(lambda p: f"({p[0]})**{p[1]}"),
        st.tuples(st.sampled_from(FUNCS[:6]), st.integers(20, 70), children)
        .map(lambda p: f"{p[0]}(" * p[1] + p[2] + ")" * p[1]),
    )


expressions = st.recursive(leaf, _extend, max_leaves=12)


def _quoted(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _laughs(levels: int, fan: int) -> str:
    parts = [f"&a0 [{', '.join(['lol'] * fan)}]"]
    parts += [f"&a{i} [{', '.join([f'*a{i - 1}'] * fan)}]" for i in range(1, levels)]
    return "[" + ", ".join(parts) + "]"


control = st.lists(st.sampled_from(["\\e", "\\n", "\\0", "\\x07", "\\r", "\\u202e", "\\t", "a", "[31m"]),
                   max_size=6).map("".join)
scalars = st.one_of(
    st.sampled_from(NUMBERS + [".inf", "-.inf", ".nan", "true", "null", "~", "2001-02-30", "!!binary aGk=", "'1e3'",
                               "!!python/name:os.system", "!foo bar", "1:2:3:4:5", "0b" + "1" * 80]),
    st.integers(-2**80, 2**80).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    expressions.map(_quoted),
    control.map(lambda s: f'"{s}"'),
)
hostile_values = st.one_of(
    scalars,
    st.lists(scalars, max_size=5).map(lambda xs: "[" + ", ".join(xs) + "]"),
    st.integers(1, 120).map(lambda d: "[" * d + "]" * d),
    st.tuples(st.integers(2, 9), st.integers(2, 12)).map(lambda p: _laughs(*p)),
    st.just("&r [*r]"),
    st.dictionaries(st.sampled_from(["of", "cutoff_hz", "x", "\\e"]), scalars, max_size=3)
    .map(lambda d: "{" + ", ".join(f'"{k}": {v}' for k, v in d.items()) + "}"),
)

# Where a value can be replaced: (line prefix in sea.yaml, indentation of the value's key).
SLOTS = [line for line in SEA_TEXT.splitlines() if ":" in line and not line.lstrip().startswith("#")]
extra_entries = st.one_of(
    st.sampled_from(["name: again", "  tau: -0.1", "? [a, b]\n: 1", "? {x: 1}\n: 2", "dynamics: {}"]),
    st.tuples(control, scalars).map(lambda p: f'"{p[0]}": {p[1]}'),
)


@st.composite
def documents(draw: st.DrawFn) -> bytes:
    lines = SEA_TEXT.splitlines()
    for _ in range(draw(st.integers(0, 3))):
        i = draw(st.sampled_from([n for n, line in enumerate(lines) if line in SLOTS]))
        key = lines[i].split(":", 1)[0]
        lines[i] = f"{key}: {draw(hostile_values)}"
    for _ in range(draw(st.integers(0, 2))):
        at = draw(st.integers(0, len(lines)))
        entry = draw(extra_entries)
        if at and lines[at - 1].startswith("  ") and not entry.startswith("  "):
            at = len(lines)  # a top-level entry goes after the last block
        lines[at:at] = entry.split("\n")
    data = ("\n".join(lines) + "\n").encode("utf-8")
    if draw(st.integers(0, 9)) == 0:  # sometimes raw bytes: invalid UTF-8, NUL, a BOM in the middle
        at = draw(st.integers(0, len(data)))
        data = data[:at] + draw(st.sampled_from([b"\xff", b"\x00", b"\xc3(", b"\xef\xbb\xbf", b"\x1b[2J"])) + data[at:]
    return data


@settings(max_examples=int(os.environ.get("FTCGEN_FUZZ_EXAMPLES", "150")), deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
          derandomize="FTCGEN_FUZZ_RANDOM" not in os.environ)
@given(documents(), st.sampled_from(["generate", "generate", "generate", "check"]))
def test_hostile_documents_keep_every_promise(data: bytes, command: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "m.yaml"
        src.write_bytes(data)
        out = Path(tmp) / "out"
        out.mkdir()
        (out / "sea.c").write_text("/* an older build */\n")
        before = snapshot(out)
        argv = [command, str(src), "--limit", "derive_ops=8000"]
        outcome = run(argv + (["-o", str(out)] if command == "generate" else []))
        event(f"exit {outcome.rc}")
        assert outcome.rc in (0, 1, 2), outcome.err
        if outcome.rc == 2:
            assert_one_line(outcome, src, 2)
        if outcome.rc != 0:
            assert snapshot(out) == before
        assert outcome.seconds < 20, (outcome.seconds, outcome.err)
