"""Attack corpus, by class: whatever the input, exit 2 and one escaped line naming the file and key path.

Each class is a parametrized test with several members; a class holds when every
member of it gives exactly one printable, bounded line on stderr that starts with
the file name (and the key path where there is one), no traceback, nothing written.
"""

from __future__ import annotations

import os
import re
import resource
from pathlib import Path

import pytest

from hostile import SEA, SEA_TEXT, assert_one_line, model_file, replace_once, run, run_subprocess


def generate(tmp_path: Path, text: str | bytes, *extra: str) -> tuple[Path, "object"]:
    src = model_file(tmp_path, text)
    out = tmp_path / "out"
    outcome = run(["generate", str(src), "-o", str(out), *extra])
    assert not out.exists() or outcome.rc == 0, "a failed run created the output directory"
    return src, outcome


def laughs(levels: int, fan: int = 10) -> str:
    lines = [f"l0: &l0 [{', '.join(['lol'] * fan)}]"]
    for i in range(1, levels):
        lines.append(f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * fan)}]")
    return "\n".join(lines) + "\n"


def laugh_maps(levels: int) -> str:
    lines = ["m0: &m0 {" + ", ".join(f"k{j}: lol" for j in range(10)) + "}"]
    for i in range(1, levels):
        lines.append(f"m{i}: &m{i} {{" + ", ".join(f"k{j}: *m{i - 1}" for j in range(10)) + "}")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ files that are not model files


@pytest.mark.parametrize("target", ["dir", "devzero", "fifo", "missing", "dangling"])
def test_non_regular_or_missing_file_never_blocks(target: str, tmp_path: Path) -> None:
    path = {"dir": tmp_path, "devzero": Path("/dev/zero"), "missing": tmp_path / "nope.yaml",
            "fifo": tmp_path / "pipe.yaml", "dangling": tmp_path / "dangling.yaml"}[target]
    if target == "fifo":
        os.mkfifo(path)  # no writer: a blocking open or read would hang
    if target == "dangling":
        path.symlink_to(tmp_path / "gone.yaml")
    outcome = run_subprocess(["generate", str(path), "-o", str(tmp_path / "out")], timeout=60)
    assert outcome.seconds < 30
    assert_one_line(outcome, path, 2, "cannot read file")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("data", [
    SEA_TEXT.encode() + b"\xff\xfe\n",
    b"name: \xc3\x28\n",  # invalid continuation
    b"name: \xc0\xaf\n",  # overlong encoding
    b"name: \xed\xa0\x80\n",  # an encoded surrogate
    "name: sea\n".encode("utf-16"),
    b"\x00\x00\x00name: sea\n",
], ids=["trailing", "continuation", "overlong", "surrogate", "utf16", "nul"])
def test_non_utf8_or_binary_bytes(data: bytes, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, data)
    assert_one_line(outcome, src, 2)


@pytest.mark.parametrize("size", [1_000_001, 5_000_000])
def test_oversized_file(size: int, tmp_path: Path) -> None:
    text = SEA_TEXT + "#" * (size - len(SEA_TEXT)) + "\n"
    src, outcome = generate(tmp_path, text)
    assert_one_line(outcome, src, 2, "file size", "--limit file_bytes=N", "FTCGEN_MAX_FILE_BYTES")
    assert outcome.seconds < 5


def test_file_limit_can_be_raised(tmp_path: Path) -> None:
    text = SEA_TEXT + "#" * 1_000_100 + "\n"
    src, outcome = generate(tmp_path, text, "--limit", "file_bytes=2000000")
    assert outcome.rc == 0, outcome.err


# ------------------------------------------------------------------ YAML structure


@pytest.mark.parametrize("text", [
    SEA_TEXT + "description: " + "[" * 5000 + "]" * 5000 + "\n",
    SEA_TEXT + "description: " + "{a: " * 3000 + "1" + "}" * 3000 + "\n",
    "".join("  " * i + f"k{i}:\n" for i in range(300)) + "  " * 300 + "v: 1\n",
    "- " * 2000 + "x\n",
    SEA_TEXT.replace("tau: -0.1", "tau: " + "[" * 70 + "]" * 70),
], ids=["flow-list", "flow-map", "block-map", "block-list", "just-over"])
def test_deep_yaml_is_refused_while_composing(text: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, text)
    assert_one_line(outcome, src, 2, "YAML nesting depth", "yaml_depth")


@pytest.mark.parametrize("text, path", [
    (laughs(9) + SEA_TEXT, ""),
    (laughs(7, 20) + SEA_TEXT, ""),
    (laughs(9) + SEA_TEXT.replace("rate_hz: 1000", "rate_hz: *l8"), ""),
    (laugh_maps(6) + SEA_TEXT, ""),
], ids=["lists", "wide", "at-a-key", "mappings"])
def test_alias_expansion_is_counted_before_construction(text: str, path: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, text)
    line = assert_one_line(outcome, src, 2)
    assert "YAML values with aliases expanded" in line or "unknown" in line or "YAML" in line, line
    assert outcome.seconds < 10


def test_billion_laughs_in_a_value_is_never_printed(tmp_path: Path) -> None:
    """Allowed by a raised limit, a ten-million-entry value is validated and reported without being expanded."""
    levels = ", ".join(f"&l{i} [{', '.join([f'*l{i - 1}' if i else 'lol'] * 10)}]" for i in range(7))
    src, outcome = generate(tmp_path, replace_once(SEA_TEXT, "tau: -0.1", f"tau: [{levels}]"),
                            "--limit", "yaml_nodes=100000000")
    assert_one_line(outcome, src, 2, ": controller.tau: expected a number, got a list")
    assert outcome.seconds < 20


@pytest.mark.parametrize("text", [
    "a: &a [*a]\n" + SEA_TEXT,
    "a: &a {b: *a}\n" + SEA_TEXT,
    "a: &a [1, [2, [3, *a]]]\n" + SEA_TEXT,
    SEA_TEXT.replace("controller:\n", "controller: &c\n  self: *c\n"),
], ids=["list", "map", "nested", "in-controller"])
def test_recursive_alias(text: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, text)
    assert_one_line(outcome, src, 2, "recursive alias")


@pytest.mark.parametrize("text, path", [
    ("? [a, b]\n: 1\n" + SEA_TEXT, ""),
    ("? {a: 1}\n: 1\n" + SEA_TEXT, ""),
    (SEA_TEXT.replace("  tau: -0.1\n", "  tau: -0.1\n  ? [1, 2]\n  : 3\n"), "controller"),
    (SEA_TEXT.replace("parameters: {", "parameters: {[k]: 1, "), "parameters"),
], ids=["list-key", "map-key", "nested", "flow"])
def test_complex_keys(text: str, path: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, text)
    assert_one_line(outcome, src, 2, "complex (non-scalar) mapping key", f": {path}: " if path else "")


@pytest.mark.parametrize("old, new, path", [
    ("name: sea\n", "name: sea\nname: sea\n", "name"),
    ("  tau: -0.1\n", "  tau: -0.1\n  tau: -0.1\n", "controller.tau"),
    ("simulation:\n", "simulation:\n  estimate_velocity:\n    dq_l: {of: q_l, of: q_m}\n",
     "simulation.estimate_velocity.dq_l.of"),
    ("parameters: {m_m: 2.2e-6,", "parameters: {m_m: 2.2e-6, m_m: 1,", "parameters.m_m"),
    ("  q_l: dq_l\n", "  q_l: dq_l\n  'q_l': dq_l\n", "dynamics.q_l"),
], ids=["top", "controller", "deep", "flow", "quoted"])
def test_duplicate_keys_name_the_full_path(old: str, new: str, path: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, replace_once(SEA_TEXT, old, new))
    assert_one_line(outcome, src, 2, f": {path}: duplicate key (line ")


@pytest.mark.parametrize("value", ["1" + "0" * 5000, "-" + "9" * 4400, "0x" + "f" * 3000, "0b" + "1" * 20000,
                                   ":".join(["59"] * 3000).replace("59", "1", 1), "0o" + "7" * 200])
def test_huge_integers(value: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, replace_once(SEA_TEXT, "rate_hz: 1000", f"rate_hz: {value}"))
    assert_one_line(outcome, src, 2, "controller.rate_hz")


@pytest.mark.parametrize("old, new", [
    ("description: Series", "description: 2001-02-30 #"),
    ("tau: -0.1", "tau: !!python/object/apply:os.system ['true']"),
    ("tau: -0.1", "tau: !custom 1"),
    ("tau: -0.1", "tau: -0.1\x01"),
    ("tau: -0.1", "tau: \"\\x00\""),
    ("tau: -0.1", "tau: !!binary aGVsbG8="),
    ("tau: -0.1", "tau: !!set {a, b}"),
    ("tau: -0.1", "tau: 2001-12-14t21:59:43.10-05:00"),
], ids=["date", "python", "unknown-tag", "control", "nul", "binary", "set", "timestamp"])
def test_odd_scalars_and_tags(old: str, new: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, replace_once(SEA_TEXT, old, new))
    assert_one_line(outcome, src, 2)


# ------------------------------------------------------------------ numbers


@pytest.mark.parametrize("value", [".inf", "-.inf", ".nan", "'1e400'", "1.0e+400", "1000.5", "-5", "0", "abc", "[1]",
                                   "true", "1.0e+8", "'inf'", "'1e3 + t'"])
def test_rate_rejected(value: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, replace_once(SEA_TEXT, "rate_hz: 1000", f"rate_hz: {value}"))
    assert_one_line(outcome, src, 2, ": controller.rate_hz: must be a positive whole number")


@pytest.mark.parametrize("value", ["1e3", "'1e3'", "1000.0", "1.0e+3", "0x3e8", "'2*500'"])
def test_rate_accepted(value: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, replace_once(SEA_TEXT, "rate_hz: 1000", f"rate_hz: {value}"))
    assert outcome.rc == 0, outcome.err
    assert re.search(r"SEA_RATE_HZ\s+\(?1000[uUlL]*\)?\s", (tmp_path / "out" / "sea.h").read_text())


@pytest.mark.parametrize("value", ["-1", str(2**64), str(2**70), "1.5", "x", "-.inf", str(-2**63)])
def test_seed_rejected(value: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, replace_once(SEA_TEXT, "simulation:\n", f"simulation:\n  seed: {value}\n"))
    assert_one_line(outcome, src, 2, ": simulation.seed: must be a whole number in 0..2^64-1")


@pytest.mark.parametrize("key, value", [
    ("controller.tau", "exp(exp(100))"),
    ("controller.tau", "sign(sin(exp(exp(100))))"),
    ("controller.tau", "abs(sin(exp(exp(50))))"),
    ("controller.ell", "10**400"),
    ("controller.ell", "(2**64)**64"),
    ("controller.ell", "2**64**64"),
    ("controller.ell", "1e308*10"),
    ("controller.ell", "sqrt(-1)"),
    ("controller.ell", "log(0)"),
    ("parameters.k", "1/(sqrt(2) - sqrt(2))"),
    ("parameters.k", "exp(1000)"),
    ("reference", "sign(sin(exp(exp(100))))*t"),
    ("dynamics.q_l", "dq_l*exp(exp(exp(10)))"),
    ("dynamics.q_l", "dq_l**exp(100)"),
], ids=lambda v: str(v)[:24])
def test_numbers_out_of_range_fail_fast(key: str, value: str, tmp_path: Path) -> None:
    src = model_file(tmp_path, SEA_TEXT)
    outcome = run(["generate", str(src), "-o", str(tmp_path / "out"), "--set", f"{key}={value!r}"])
    assert_one_line(outcome, src, 2, f": {key}: ")
    assert outcome.seconds < 5


@pytest.mark.parametrize("old, new", [
    ("  q_l: dq_l\n", "  q_l: sqrt(2)*dq_l\n"),
    ("  q_l: dq_l\n", "  q_l: exp(1)*dq_l\n"),
    ("  q_l: dq_l\n", "  q_l: sin(1)*dq_l/3\n"),
    ("  q_m: dq_m\n", "  q_m: dq_m*sqrt(k)\n"),
    ("reference: 0.5*sin(5*t)", "reference: sqrt(2)/4"),
    ("tau: -0.1", "tau: -sqrt(2)/20"),
], ids=["sqrt2", "e", "sin1", "sqrt-param", "constant-reference", "constant-tau"])
def test_exact_constants_are_accepted(old: str, new: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, replace_once(SEA_TEXT, old, new))
    assert outcome.rc == 0, outcome.err


# ------------------------------------------------------------------ what the line shows


@pytest.mark.parametrize("key, shown", [
    ('"\\e[31mred"', "\\x1b[31mred"),
    ('"a\\nb"', "a\\nb"),
    ('"a\\0b"', "a\\x00b"),
    ('"\\u202eevil"', "\\u202eevil"),
    ('"\\x07bell"', "\\x07bell"),
], ids=["ansi", "newline", "nul", "bidi", "bell"])
def test_keys_are_escaped(key: str, shown: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, replace_once(SEA_TEXT, "  tau: -0.1\n", f"  tau: -0.1\n  {key}: 1\n"))
    assert_one_line(outcome, src, 2, f": controller.{shown}: unknown key")


@pytest.mark.parametrize("value", ['"\\e[2J\\e[H"', '"x\\ny"', '"\\0"', '"\\r\\rfake: line"', "x" * 3000,
                                   '"' + "\\t" * 500 + '"'])
def test_values_are_escaped_and_cut(value: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, replace_once(SEA_TEXT, "tau: -0.1", f"tau: {value}"))
    assert_one_line(outcome, src, 2, ": controller.tau: ")


@pytest.mark.parametrize("name", ["new\nline.yaml", "esc\x1b[31m.yaml", "tab\t.yaml", "x" * 200 + ".yaml"])
def test_file_names_are_escaped(name: str, tmp_path: Path) -> None:
    src = model_file(tmp_path, replace_once(SEA_TEXT, "tau: -0.1", "tau: -0.3"), name)
    outcome = run(["generate", str(src), "-o", str(tmp_path / "out")])
    line = assert_one_line(outcome, src, 2, "controller.tau: must be in")
    assert "\n" not in line and "\x1b" not in line


@pytest.mark.parametrize("argv", [
    ["--set", "controller.\x1b[2Jx=1"],
    ["--set", "controller.tau=\x1b[31m"],
    ["--set", "no equals sign\n"],
    ["--set", "states.x=1"],
    ["--set", "controller.tau=" + "[" * 100 + "]" * 100],
    ["--set", "controller.tau=&a [*a]"],
    ["--limit", "nope=1"],
    ["--limit", "derive_ops=-1"],
    ["--limit", "derive_ops=" + "9" * 100],
], ids=lambda v: repr(v[1])[:20])
def test_command_line_values_are_one_line(argv: list[str], tmp_path: Path) -> None:
    outcome = run(["generate", str(SEA), "-o", str(tmp_path / "out"), *argv])
    assert_one_line(outcome, SEA, 2)
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ budgets


def chain(n: int, extra: str = "", reference: str = "sin(t)") -> str:
    dyn = "".join(f"  x{i}: x{i + 1}{' + ' + extra.format(i=i) if extra else ''}\n" for i in range(1, n))
    return (f"name: c{n}\nstates: [{', '.join(f'x{i}' for i in range(1, n + 1))}]\ninput: u\n"
            f"dynamics:\n{dyn}  x{n}: u\nreference: {reference}\n"
            f"controller: {{poles: [{', '.join(['-1'] * n)}], tau: 0, ell: 10}}\n")


@pytest.mark.parametrize("text", [
    chain(24, extra="sin(sin(sin(x{i})))"),
    chain(16, extra="tan(x{i})**7*exp(x1)"),
    chain(6, extra="sin(" * 55 + "x1" + ")" * 55, reference="sin(" * 50 + "t" + ")" * 50),
], ids=["nested-24", "powers-16", "deep-6"])
def test_derivation_budget_fails_within_seconds(text: str, tmp_path: Path) -> None:
    src, outcome = generate(tmp_path, text)
    assert_one_line(outcome, src, 2, ": derivation: derivation work", "--limit derive_ops=N")
    assert outcome.seconds < 20


@pytest.mark.parametrize("text", [
    replace_once(SEA_TEXT, "  dq_l: k/m_l*(q_m - q_l) - b_l/m_l*dq_l\n",
                 "  dq_l: k/m_l*(q_m - q_l) - b_l/m_l*dq_l + (q_l + dq_l + k + m_l + b_l)**60*(q_l - dq_l + k)**60\n"),
    replace_once(SEA_TEXT, "  dq_l: k/m_l*(q_m - q_l) - b_l/m_l*dq_l\n",
                 "  dq_l: (k+m_l+b_l+b_m+m_m)**60*(q_m - q_l) - b_l/m_l*dq_l\n"),
    replace_once(SEA_TEXT, "  dq_l: k/m_l*(q_m - q_l) - b_l/m_l*dq_l\n",
                 "  dq_l: k*(q_m - q_l)*(1 + q_l) + (q_l + dq_l + k + m_l + b_l + b_m)**60\n"),
    chain(12, reference="sin(sin(sin(sin(sin(t)))))"),
    chain(10, reference="(sin(t) + cos(t) + 1)**60"),
    chain(4, extra="(x1 + 1)**64"),
], ids=["powers-phi", "power-gain", "expand", "nested-reference", "power-reference", "power-64"])
def test_symbolic_blowups_finish(text: str, tmp_path: Path) -> None:
    """Inputs that once ran for minutes (expand, simplify, n-fold diff): now an answer within seconds.

    In a child with a wall-clock timeout, so that a regression fails here instead of hanging the suite;
    the budget is the child's CPU time, which a loaded machine does not inflate."""
    src = model_file(tmp_path, text)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    outcome = run_subprocess(["generate", str(src), "-o", str(tmp_path / "out")], timeout=300)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    assert outcome.rc in (0, 2), outcome.err
    if outcome.rc == 2:
        assert_one_line(outcome, src, 2)
        assert not (tmp_path / "out").exists()
    assert (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime) < 30


def test_derivation_limit_is_raised_by_option_and_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert_one_line(run(["generate", str(SEA), "-o", str(tmp_path / "a"), "--limit", "derive_ops=50"]), SEA, 2,
                    "derive_ops")
    monkeypatch.setenv("FTCGEN_MAX_DERIVE_OPS", "50")
    assert_one_line(run(["generate", str(SEA), "-o", str(tmp_path / "b")]), SEA, 2, "over the limit of 50")
    assert run(["generate", str(SEA), "-o", str(tmp_path / "c"), "--limit", "derive_ops=100000"]).rc == 0
    monkeypatch.setenv("FTCGEN_MAX_DERIVE_OPS", "lots")
    assert_one_line(run(["generate", str(SEA), "-o", str(tmp_path / "d")]), SEA, 2, "FTCGEN_MAX_DERIVE_OPS")


@pytest.mark.parametrize("argv, needle", [
    (["--set", "simulation.duration=1e300"], "sim_steps"),
    (["--set", "simulation.duration=1e6"], "sim_steps"),
    (["--set", "simulation.duration=1e-300"], "at least 2 control ticks"),
    (["--set", "simulation.substeps=10001"], "simulation.substeps"),
    (["--set", "controller.rate_hz=10000000", "--set", "simulation.duration=1000"], "sim_steps"),
], ids=["huge", "long", "tiny", "substeps", "rate"])
def test_simulation_budget(argv: list[str], needle: str) -> None:
    outcome = run(["simulate", str(SEA), *argv])
    assert_one_line(outcome, SEA, 2, needle)
    assert outcome.seconds < 5


@pytest.mark.parametrize("text, needle", [
    (chain(65), "states"),
    (replace_once(SEA_TEXT, "  q_l: dq_l\n", "  q_l: dq_l" + " + q_l" * 600 + "\n"), "--limit expr_nodes"),
    (replace_once(SEA_TEXT, "  q_l: dq_l\n", "  q_l: " + "-" * 3000 + "dq_l\n"), "nested deeper"),
    (replace_once(SEA_TEXT, "  q_l: dq_l\n", "  q_l: dq_l" + " + q_l" * 1000 + "\n"), "longer than"),
], ids=["states", "expr-nodes", "unary-depth", "length"])
def test_model_size_budgets(text: str, needle: str, tmp_path: Path) -> None:
    extra = ["--limit", "expr_nodes=1000"] if needle == "--limit expr_nodes" else []
    src, outcome = generate(tmp_path, text, *extra)
    assert_one_line(outcome, src, 2, needle)
