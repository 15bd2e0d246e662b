"""Every YAML 1.1 tag with any text, merge keys, and the node budget enforced while composing."""

from __future__ import annotations

import time
import tracemalloc
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from hostile import SEA_TEXT, assert_one_line, run

from ftcgen.errors import InputError
from ftcgen.frontend.yamlload import _BoundedLoader, load_yaml

TAGS = ["!!timestamp", "!!bool", "!!binary", "!!set", "!!omap", "!!pairs", "!!merge", "!!float", "!!int", "!!null",
        "!!str", "!!seq", "!!map", "!!value", "!!yaml", "!foo", "!<tag:example.com,2000:x>", "!!python/object"]
SCALARS = ["notadate", "maybe", "yes", "2001-13-45", "2001-01-01 99:99:99", "-", "0x", "0b", "1_", ".", "", "@@@",
           "aGVsbG8=", "1e999", "0o9", "1:2:3", "~", "-.inf", "2001-12-14t21:59:43.10-05:00", "0x1F", "=", "<<"]
# A scalar, or a flow collection of them, each maybe tagged: what a user may type after a key.
_scalar = st.tuples(st.sampled_from(["", *TAGS]), st.sampled_from(SCALARS) | st.text("0123456789:-.xbe_ ", max_size=8))
_leaf = _scalar.map(lambda p: f"{p[0]} '{p[1]}'" if p[0] else f"'{p[1]}'")
_value = st.recursive(_leaf, lambda inner: st.one_of(
    st.tuples(st.sampled_from(["", *TAGS]), st.lists(inner, max_size=3)).map(lambda p: f"{p[0]} [{', '.join(p[1])}]"),
    st.tuples(st.sampled_from(["", *TAGS]), st.lists(st.tuples(st.sampled_from(["a", "b", "<<", "!!merge m"]), inner),
                                                     max_size=3)).map(
        lambda p: f"{p[0]} {{{', '.join(f'{k}: {v}' for k, v in p[1])}}}")), max_leaves=6)


@settings(max_examples=300, deadline=None)
@given(_value)
def test_any_tagged_value_loads_or_is_one_input_error(value: str) -> None:
    """No tag and no text gives anything but a value or an InputError (never KeyError, AttributeError, ...)."""
    try:
        load_yaml(f"a: {value}\n")
    except InputError as exc:
        assert exc.problem and "\n" not in exc.problem


@settings(max_examples=25, deadline=None)
@given(st.sampled_from(["name: sea", "tau: -0.1", "rate_hz: 1000", "reference: 0.5*sin(5*t)", "scalar: double",
                        "description: Series elastic actuator, link position tracking (chain coordinates)"]),
       _value)
def test_tagged_values_in_a_model_are_exit_0_or_2(tmp_path_factory: pytest.TempPathFactory, line: str, value: str) -> None:
    src = tmp_path_factory.mktemp("tags") / "m.yaml"
    src.write_text(SEA_TEXT.replace(line, f"{line.split(':')[0]}: {value}", 1))
    outcome = run(["check", str(src)])
    assert outcome.rc in (0, 1, 2), outcome.err
    if outcome.rc == 2:
        assert_one_line(outcome, src, 2)


@pytest.mark.parametrize("value, needle", [
    ("!!timestamp notadate", "'notadate' is not a valid !!timestamp"),
    ("!!bool maybe", "'maybe' is not a valid !!bool"),
    ("!!int '-'", "'-' is not a valid !!int"),
    ("!!merge 3", "a merge (<< or !!merge) is allowed only as a mapping key"),
])
def test_bad_tagged_scalars_name_the_key_and_the_tag(tmp_path: Path, value: str, needle: str) -> None:
    src = tmp_path / "m.yaml"
    src.write_text(SEA_TEXT.replace("tau: -0.1", f"tau: {value}"))
    assert_one_line(run(["generate", str(src), "-o", str(tmp_path / "g")]), src, 2, "controller.tau", needle)


def test_merge_keys_are_supported(tmp_path: Path) -> None:
    """``<<: *base`` splices the anchored mapping in; a key given beside it wins, as YAML 1.1 says."""
    text = SEA_TEXT.replace("controller:\n", "base: &base {coordinates: chain, tau: -0.3, ell: 200}\ncontroller:\n  <<: *base\n")
    text = text.replace("  coordinates: chain\n", "").replace("  ell: 200\n", "")
    data = load_yaml(text.replace("base: &base", "x-base: &base"))
    assert data["controller"]["coordinates"] == "chain" and data["controller"]["ell"] == 200
    assert data["controller"]["tau"] == -0.1  # the explicit key overrides the merged one
    assert load_yaml("a: &a {x: 1}\nb: &b {y: 2}\nc: {<<: [*a, *b], z: 3}")["c"] == {"x": 1, "y": 2, "z": 3}
    src = tmp_path / "m.yaml"
    src.write_text(text)  # base: is no model key: refused as unknown, not as an unreadable merge
    outcome = run(["check", str(src)])
    assert_one_line(outcome, src, 2, "base")
    assert "constructor" not in outcome.err


@pytest.mark.parametrize("value, needle", [
    ("{<<: 3}", "expected a mapping or list of mappings for merging"),
    ("{<<: [1]}", "expected a mapping for merging"),
])
def test_bad_merge_values_say_so(value: str, needle: str) -> None:
    with pytest.raises(InputError, match=needle):
        load_yaml(f"a: {value}\n")


def test_recursive_merge_is_refused() -> None:
    with pytest.raises(InputError, match="recursive alias"):
        load_yaml("a: &a {<<: *a}\n")


@pytest.mark.parametrize("item", ["1", "{}", "[]"])
def test_node_budget_is_enforced_while_composing(item: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """A 1 MB document of 330k to 500k values is refused after the budget's nodes, not the file's.

    The budget is lowered to 10,000 so that the bound is sharp: composing the whole
    document first (and checking after) costs several hundred MB and many seconds.
    """
    monkeypatch.setenv("FTCGEN_MAX_YAML_NODES", "10000")
    text = "a: [" + ",".join([item] * (990_000 // (len(item) + 1))) + "]\n"
    tracemalloc.start()
    start = time.process_time()
    try:
        with pytest.raises(InputError, match="YAML values with aliases expanded at line 1"):
            load_yaml(text)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    seconds = time.process_time() - start
    assert peak < 30e6, peak  # the text itself is 1 MB; 10,000 nodes with their marks a few MB
    assert seconds < 20, seconds  # generous (tracemalloc slows PyYAML several times); the whole file: minutes


def test_alias_to_a_big_anchor_counts_its_expanded_size() -> None:
    text = "a: &a [" + ",".join(["1"] * 1000) + "]\nb: [" + ",".join(["*a"] * 200) + "]\n"
    with pytest.raises(InputError, match="YAML values with aliases expanded"):
        load_yaml(text)
    assert len(load_yaml(text.replace("* 200", "* 20").replace(",".join(["*a"] * 200), ",".join(["*a"] * 20)))["b"]) == 20


def test_safe_loader_only() -> None:
    """No tag runs code or builds an object: the python tags are refused, whatever they name."""
    for text in ("!!python/object/apply:os.system ['true']", "!!python/name:os.system", "!!python/module:os"):
        with pytest.raises(InputError):
            load_yaml(text)
    assert issubclass(_BoundedLoader, yaml.SafeLoader) and not issubclass(_BoundedLoader, yaml.UnsafeLoader)
