"""Any text a model can hold is safe in the C (trigraphs, non-ASCII, comment tokens) and in the HTML page."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import ROOT
from ftcgen.util.cflags import STRICT_FLAGS
from ftcgen.codegen.printer import comment_text
from ftcgen.htmlreport.page import display_path, unicode_safe
from ftcgen.pipeline import generate_sources, load_model

COMPILERS = [cc for cc in ("gcc", "clang") if shutil.which(cc)]
# Trigraphs on (as -std=c99 has them) and warned about: the strictest reading of a comment.
FLAG_SETS = [(*STRICT_FLAGS, "-Wtrigraphs"), (*STRICT_FLAGS, "-trigraphs", "-Wtrigraphs")]
C89 = ("-std=c89", "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wtrigraphs")  # the comments alone: C89 too
# What breaks a comment: its tokens, trigraph pieces, a line splice, and characters outside ASCII.
_hostile = st.text(st.sampled_from(list("?/\\*=()!<>-'#[] x")) | st.characters(min_codepoint=0x80), max_size=30)


def _compiles(source: str, tmp: Path, flag_sets: list[tuple[str, ...]] = FLAG_SETS) -> None:
    c = tmp / "text.c"
    c.write_text(source, encoding="ascii")  # the text is ASCII: writing it would fail otherwise
    for cc in COMPILERS:
        for flags in flag_sets:
            done = subprocess.run([cc, *flags, "-c", str(c), "-o", str(tmp / "text.o")], capture_output=True, text=True)
            assert done.returncode == 0 and not done.stderr, (cc, flags, done.stderr)


@settings(max_examples=25, deadline=None)
@given(st.lists(_hostile, min_size=1, max_size=8))
def test_comment_text_compiles_under_every_flag_set(tmp_path_factory: pytest.TempPathFactory, lines: list[str]) -> None:
    """Each line inside a comment, with code after it that must survive: nothing closes, splices or trigraphs."""
    body = "".join(f"/* Model: {comment_text(line)} */\nint f{i}(void);\nint f{i}(void) {{ return {i}; }}\n"
                   for i, line in enumerate(lines))
    assert "??" not in body and body.isascii()
    _compiles(body, tmp_path_factory.mktemp("c"), [*FLAG_SETS, C89])


def test_hostile_description_in_the_generated_c(tmp_path: Path) -> None:
    """``tail ??/`` (a line splice under trigraphs) and non-ASCII text: the controller compiles everywhere."""
    text = (ROOT / "sea.yaml").read_text().replace(
        "description: Series elastic actuator, link position tracking (chain coordinates)",
        'description: "tail ??/\\nnon-ASCII \\u00e9\\u00e9/ \\ud800 ?\\u00e9?= */ \\\\"')
    src = tmp_path / "m.yaml"
    src.write_text(text)
    _, _, files = generate_sources(load_model(src))
    for name in ("sea.c", "sea.h", "sea.mk", "sea.cmake"):
        assert files[name].isascii() and "??" not in files[name], name
    assert "tail ? ?/" in files["sea.c"] and "<U+00E9><U+00E9>/" in files["sea.c"] and "<U+D800>" in files["sea.c"]
    for name, content in files.items():
        (tmp_path / name).write_text(content)
    _compiles((tmp_path / "sea.c").read_text(), tmp_path)


@settings(max_examples=300, deadline=None)
@given(st.text())
def test_any_text_is_utf8_on_the_page(text: str) -> None:
    safe = unicode_safe(text)
    safe.encode("utf-8")
    if not re.search("[\ud800-\udfff]", text):
        assert safe == text  # only what UTF-8 cannot hold is rewritten


@settings(max_examples=300, deadline=None)
@given(st.binary(min_size=1, max_size=40).filter(lambda b: b"\0" not in b))
def test_any_file_name_is_shown_on_the_page(name: bytes) -> None:
    shown = display_path(os.fsdecode(name))
    shown.encode("utf-8")
    assert shown == name.decode("utf-8", "backslashreplace")


def test_page_of_a_surrogate_description_and_a_non_utf8_file_name(tmp_path: Path) -> None:
    from ftcgen.htmlreport import build_page

    text = (ROOT / "examples" / "double_integrator.yaml").read_text()
    text = re.sub(r"^description: .*$", lambda _: 'description: "lone \\ud800 and \\u00e9"', text, flags=re.M)
    src = Path(os.fsdecode(bytes(tmp_path) + b"/m\xff\xfe.yaml"))
    src.write_text(text)
    html, _ = build_page(load_model(src), src, firmware=False)
    html.encode("utf-8")
    assert "lone \\ud800 and \u00e9" in html and "m\\xff\\xfe.yaml" in html
