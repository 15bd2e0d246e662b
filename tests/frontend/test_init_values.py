"""`ftcgen init`: nothing from the command line becomes YAML structure; limits are active; unbounded u warns."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hostile import assert_one_line, run

from ftcgen.frontend.yamlload import load_yaml

LINE_BREAKS = "\n\r\x85\u2028\u2029"
# What a user might pass: paths and URLs, YAML structure after a line break, any character.
_injected = st.sampled_from(["sensors: {measured: [a]}", "controller: {tau: -0.5}", "- 1", "name: x", "{", "#"])
_schema = st.one_of(
    st.text(max_size=40),
    st.tuples(st.text(st.characters(exclude_characters=LINE_BREAKS, exclude_categories=("Cs",)), max_size=20),
              st.sampled_from(LINE_BREAKS), _injected).map("".join),
)


def _tree(path: Path) -> object:
    return load_yaml(path.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def plain(tmp_path_factory: pytest.TempPathFactory) -> object:
    out = tmp_path_factory.mktemp("plain") / "m.yaml"
    assert run(["init", "plant", "--states", "a,b", "--input", "u", "-o", str(out)]).rc == 0
    return _tree(out)


@settings(max_examples=60, deadline=None)
@given(_schema)
def test_schema_never_becomes_yaml(tmp_path_factory: pytest.TempPathFactory, plain: object, schema: str) -> None:
    out = tmp_path_factory.mktemp("init") / "m.yaml"
    # --schema=VALUE: a value that begins with '-' (hypothesis found "-:") is an option to argparse otherwise
    outcome = run(["init", "plant", "--states", "a,b", "--input", "u", "-o", str(out), f"--schema={schema}"])
    if outcome.rc == 2:
        assert_one_line(outcome, None, 2, "--schema")
        assert not out.exists()
        assert not schema.isprintable()  # only a value that could end the comment line is refused
        return
    assert outcome.rc == 0, outcome.err
    assert _tree(out) == plain  # the same model whatever the value: it stayed in its comment
    assert out.read_text(encoding="utf-8").splitlines()[0] == f"# yaml-language-server: $schema={schema}"


@settings(max_examples=30, deadline=None)
@given(st.text(st.characters(exclude_characters="/\0", exclude_categories=("Cs",)), min_size=1, max_size=20)
       .filter(lambda s: s not in (".", "..")), st.booleans())
def test_any_file_name_stays_in_its_comments(tmp_path_factory: pytest.TempPathFactory, plain: object,
                                             stem: str, undecodable: bool) -> None:
    directory = tmp_path_factory.mktemp("names")
    name = os.fsdecode(os.fsencode(stem) + (b"\xff" if undecodable else b"") + b".yaml")
    outcome = run(["init", "plant", "--states", "a,b", "--input", "u", "-o", str(directory / name)])
    assert outcome.rc == 0, outcome.err
    assert all(line.isprintable() for line in outcome.out.split("\n")), outcome.out
    assert outcome.out.count("\n") == 6  # the path and five lines of next steps, whatever the name holds
    assert _tree(directory / name) == plain


def test_init_writes_active_limits(plain: object) -> None:
    """Written, not commented out, and loose enough that the starter (n = 2, unit step) never meets them."""
    assert isinstance(plain, dict) and plain["controller"]["u_limits"] == [-1000.0, 1000.0]


@settings(max_examples=4, deadline=None)
@given(st.lists(st.sampled_from(["p", "v", "w", "z1"]), min_size=1, max_size=3, unique=True), st.booleans())
def test_unbounded_u_is_one_warning_line(tmp_path_factory: pytest.TempPathFactory, states: list[str],
                                         limits: bool) -> None:
    directory = tmp_path_factory.mktemp("warn")
    src = directory / "m.yaml"
    assert run(["init", "plant", "--states", ",".join(states), "--input", "u", "-o", str(src)]).rc == 0
    extra = [] if limits else ["--set", "controller.u_limits=null"]
    outcome = run(["generate", str(src), "-o", str(directory / "g"), *extra])
    assert outcome.rc == 0, outcome.err
    if limits:
        assert outcome.err == ""
    else:
        assert outcome.err.count("\n") == 1 and outcome.err.startswith(f"ftcgen: {src}: controller.u_limits: warning: "
                                                                      "u is unbounded"), outcome.err
    assert (directory / "g" / "plant.c").exists()


def test_a_value_that_begins_with_a_dash_is_one_line_that_says_how_to_write_it(tmp_path: Path) -> None:
    outcome = run(["init", "plant", "--states", "a,b", "--input", "u", "-o", str(tmp_path / "m.yaml"), "--schema", "-:"])
    assert_one_line(outcome, None, 2, "--schema")
    assert "--option=VALUE" in outcome.err and not (tmp_path / "m.yaml").exists()
