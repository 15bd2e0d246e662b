"""The documentation: it builds with warnings as errors, lists every key of the model file, cites nothing outside the
repository, and its examples (the Python tour, the annotated model file, the C main loops) run or compile as printed."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest

import ftcgen

ROOT = Path(__file__).resolve().parent.parent
SCHEMA = ROOT / "ftcgen" / "frontend" / "model.schema.json"


class _Code(HTMLParser):
    """The text of every ``<code>`` element of a page (where the key table puts each key)."""

    def __init__(self) -> None:
        super().__init__()
        self.depth = 0
        self.texts: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "code":
            self.depth += 1
            self.texts.append("")

    def handle_endtag(self, tag: str) -> None:
        if tag == "code":
            self.depth -= 1

    def handle_data(self, data: str) -> None:
        if self.depth:
            self.texts[-1] += data


def _keys(node: dict[str, Any], path: str) -> set[str]:
    """Every key path of the schema, written independently of docs/conf.py's table."""
    found: set[str] = set()
    for key, sub in node.get("properties", {}).items():
        name = f"{path}.{key}" if path else key
        found |= {name} | _keys(sub, name)
    for alternative in node.get("oneOf", []) + node.get("anyOf", []):
        found |= _keys(alternative, path)
    if isinstance(node.get("additionalProperties"), dict):
        found |= _keys(node["additionalProperties"], f"{path}.<state>")
    return found


def test_docs_build_without_warnings_and_list_every_key(tmp_path: Path) -> None:
    out = tmp_path / "html"
    done = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                           str(ROOT / "docs"), str(out)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-4000:]
    assert "ftcgen.api.load" in (out / "python-api.html").read_text(encoding="utf-8")  # autodoc ran
    page = _Code()
    page.feed((out / "model-format.html").read_text(encoding="utf-8"))
    keys = _keys(json.loads(SCHEMA.read_text(encoding="utf-8")), "")
    assert len(keys) > 40  # the schema was read, not an empty walk
    missing = sorted(keys - set(page.texts))
    assert not missing, f"docs/model-format.md lacks keys: {missing}"


OUTSIDE = "SP" "EC"  # the outside document's name, in two parts so that grepping the tree finds only citations


def test_no_page_cites_an_outside_specification() -> None:
    cited = [str(p.relative_to(ROOT)) for p in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
             if OUTSIDE in p.read_text(encoding="utf-8")]
    assert not cited, f"pages citing a document outside the repository: {cited}"


@pytest.mark.parametrize("page", ["README.md", "docs/python-api.md"])
def test_python_tour_runs(page: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The Python examples run as printed, on a copy of sea.yaml in an empty directory."""
    blocks = _blocks(ROOT / page, "python")
    assert blocks, f"{page} has no Python block"
    shutil.copy(ROOT / "sea.yaml", tmp_path / "sea.yaml")
    monkeypatch.chdir(tmp_path)  # generate() writes ./generated, never the checked-in one
    for block in blocks:
        exec(compile(block, page, "exec"), {})  # noqa: S102 - the page's own code, the point of the test
    assert sorted(p.name for p in (tmp_path / "generated").iterdir()) == ["sea.c", "sea.cmake", "sea.h", "sea.mk"]


def _blocks(page: Path, language: str) -> list[str]:
    """The fenced code blocks of one language on a Markdown page, in order."""
    return re.findall(rf"^```{language}\n(.*?)^```", page.read_text(encoding="utf-8"), flags=re.S | re.M)


def test_annotated_model_file_loads() -> None:
    """The annotated file of docs/model-format.md is a valid model, not a sketch of one."""
    model = ftcgen.loads(_blocks(ROOT / "docs" / "model-format.md", "yaml")[0], source="model-format.md")
    assert model.name == "sea"


# The C main loops of the pages are compiled against the generated header by tests/test_doc_blocks.py
# (every c block, with the board-support prototypes of tests/hal.h).
