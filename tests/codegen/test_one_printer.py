"""C statements come from one printer: no other codegen module formats one.

The lowering builds statement nodes (``ftcgen.codegen.printer``: Assign, Declare, If,
For, Function, ...) and the printer writes every ``;``, block brace and comment
delimiter. This scan reads the source of every other module in ``ftcgen/codegen/``
and fails on a string (plain, f-string, ``str.format`` or ``%`` template) that has
the shape of C statement text: ending in ``;``, a ``;`` before a comment or a
brace, an opening block brace at its end, a closing one at its start, a comment
delimiter, or a preprocessor definition. Docstrings are prose and are skipped.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import ftcgen.codegen

CODEGEN = Path(ftcgen.codegen.__file__).parent
PRINTER = "printer.py"
STATEMENT_SHAPES = re.compile(
    r";\s*$"                   # a statement's end
    r"|;\s*(?:/\*|\})"         # a statement, then its comment or the block's end
    r"|\)\s*\{\s*(?:/\*.*)?$"  # if (...) {, for (...) {, a function's head and brace
    r"|^\s*\}"                 # a block's end, } else {
    r"|/\*|\*/"                # a comment made by hand
    r"|^\s*#\s*define\b"       # a preprocessor definition
)
HOLE = "\x00"  # where an f-string or a template takes a value


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the docstring constants (module, class, function)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                out.add(id(first.value))
    return out


def _text(node: ast.AST) -> str | None:
    """The literal text of a string node, each interpolated value as HOLE; None if not a string."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if isinstance(node, ast.JoinedStr):
        return "".join(v.value if isinstance(v, ast.Constant) else HOLE for v in node.values)  # type: ignore[misc]
    return None


def _format_strings(tree: ast.AST) -> list[ast.AST]:
    """Every string literal and f-string that is not inside another f-string."""
    joined = [node for node in ast.walk(tree) if isinstance(node, ast.JoinedStr)]
    inner = {id(v) for node in joined for v in ast.walk(node) if v is not node}
    return [n for n in ast.walk(tree) if _text(n) is not None and id(n) not in inner]


def statement_text(source: str) -> list[tuple[int, str]]:
    """(line, text) of each string of ``source`` shaped like C statement text."""
    tree = ast.parse(source)
    skip = _docstrings(tree)
    found = []
    for node in _format_strings(tree):
        text = _text(node)
        assert text is not None
        if id(node) in skip:
            continue
        template = re.sub(r"\{[^{}]*\}|%[-#0 +]*\d*(?:\.\d+)?[sdrfgx]", HOLE, text)  # str.format / % holes
        if STATEMENT_SHAPES.search(text) or STATEMENT_SHAPES.search(template):
            found.append((getattr(node, "lineno", 0), text))
    return found


@pytest.mark.parametrize("module", sorted(p.name for p in CODEGEN.glob("*.py") if p.name != PRINTER))
def test_no_c_statement_is_formatted_outside_the_printer(module: str) -> None:
    found = statement_text((CODEGEN / module).read_text(encoding="utf-8"))
    assert not found, f"{module} formats C statements outside printer.py: {found[:5]}"


@pytest.mark.parametrize("snippet", [
    'x = f"{a} = {b};"',
    'x = "return 0; /* done */"',
    'x = f"for (i = 0; i < {n}; ++i) {{"',
    'x = "} else {"',
    'x = "{} = {};".format(a, b)',
    'x = "%s = %s;" % (a, b)',
    'x = f"#define {NAME}_N {n}"',
    'x = (f"if ({c}) {{ /* " + "why */")',
])
def test_the_scan_finds_statement_text(snippet: str) -> None:
    """The scan is not vacuous: each of these hand-made statements is caught."""
    assert statement_text(snippet)


def test_the_scan_passes_expressions_and_docstrings() -> None:
    source = '"""Writes ``x = y;`` lines."""\nx = f"d->k[{i}] * pow({a}, {b})"\ny = "(uint32_t)(h >> 62)"\n'
    assert statement_text(source) == []


def test_printer_writes_statements_of_nodes() -> None:
    """The nodes that replaced the formatted text print as the C they stand for."""
    from ftcgen.codegen.printer import Assign, Block, Declare, For, Function, If, Return, ScalarCPrinter
    from ftcgen.model import Scalar

    p = ScalarCPrinter(Scalar.FLOAT, {})
    body = (Declare("int", ("i",)), For("i", "0", "N", (Assign("v", "x[i]", "+="),), inclusive=True),
            If("v > 0.0f", (Return("v"),), (Block((Return("-v", comment="why */ not"),)),)))
    assert p.lines([Function("static float f(const float x[N])", body, comment="sum")]) == (
        "/* sum */", "static float f(const float x[N])", "{", "    int i;", "    for (i = 0; i <= N; ++i) {",
        "        v += x[i];", "    }", "    if (v > 0.0f) {", "        return v;", "    } else {", "        {",
        "            return -v; /* why * / not */", "        }", "    }", "}")
