"""Sphinx configuration of the ftcgen documentation (``make docs``; Markdown through myst-parser)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))  # autodoc imports this tree's ftcgen, not an installed one

from ftcgen.version import __version__  # noqa: E402

project = "ftcgen"
author = "the ftcgen authors"
copyright = "the ftcgen authors, MIT licence"  # noqa: A001 - Sphinx's name
version = release = __version__

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon"]
source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_generated"]
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3  # [text](page.md#a-heading) links resolve

napoleon_google_docstring = False
napoleon_numpy_docstring = True
autodoc_member_order = "bysource"
autodoc_typehints = "description"

html_theme = "alabaster"
html_title = f"ftcgen {__version__}"


def _cell(text: str) -> str:
    """One Markdown table cell: a ``|`` would end the cell, a newline the row."""
    return text.replace("|", "\\|").replace("\n", " ")


def _rows(node: dict[str, Any], path: str) -> list[str]:
    """A row per key of the shipped JSON Schema, depth first, in the schema's own order."""
    rows: list[str] = []
    for key, sub in node.get("properties", {}).items():
        name = f"{path}.{key}" if path else key
        default = f"`{json.dumps(sub['default'])}`" if "default" in sub else "(none)"
        rows.append(f"| `{name}` | {default} | {_cell(sub.get('description', ''))} |")
        rows += _rows(sub, name)
    for alternative in node.get("oneOf", []) + node.get("anyOf", []):
        rows += _rows(alternative, path)
    extra = node.get("additionalProperties")
    if isinstance(extra, dict):
        rows += _rows(extra, f"{path}.<state>")
    return rows


def write_key_table() -> Path:
    """docs/_generated/model-keys.md from ftcgen/frontend/model.schema.json, so the table never drifts."""
    schema = json.loads((ROOT / "ftcgen" / "frontend" / "model.schema.json").read_text(encoding="utf-8"))
    lines = ["| key | default | meaning |", "|-----|---------|---------|", *_rows(schema, "")]
    out = DOCS / "_generated" / "model-keys.md"
    out.parent.mkdir(exist_ok=True)
    text = "\n".join(lines) + "\n"
    if not out.is_file() or out.read_text(encoding="utf-8") != text:  # unchanged: no rebuild of the page
        out.write_text(text, encoding="utf-8")
    return out


write_key_table()
