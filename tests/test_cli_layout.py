"""The command line's shape: one module per subcommand in ftcgen/cli/, no option parsing below it,
no function of the package over 60 lines, and the options make regen relies on (schema -o, report --markdown)."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

from conftest import ROOT
from ftcgen.cli import COMMANDS, main
from ftcgen.cli.parser import MODULES

PACKAGE = ROOT / "ftcgen"
LONGEST = 60


def _functions(path: Path) -> list[tuple[str, int]]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [(node.name, node.end_lineno - node.lineno + 1) for node in ast.walk(tree)  # type: ignore[operator]
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))]


def test_every_subcommand_is_its_own_module_of_the_cli_package() -> None:
    for name in COMMANDS:
        module = MODULES[name]
        assert module.__name__ == f"ftcgen.cli.{name}", module.__name__
        assert callable(module.add_parser) and callable(module.run)


def test_no_argparse_below_the_cli_package() -> None:
    """sim/, designs/, firmware/, frontend/ take values, never a command line."""
    users = []
    for path in PACKAGE.rglob("*.py"):
        if path.is_relative_to(PACKAGE / "cli"):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            if any(n.split(".")[0] == "argparse" for n in names):
                users.append(str(path.relative_to(ROOT)))
    assert users == []


def test_no_function_of_the_package_is_longer_than_60_lines() -> None:
    """build_parser (66 lines once), render_markdown (94), lower_plant (100), finite_time_settling (79) included."""
    paths = sorted(PACKAGE.rglob("*.py"))
    long = [f"{path.relative_to(ROOT)}:{name} ({lines})" for path in paths
            for name, lines in _functions(path) if lines > LONGEST]
    assert long == []


def test_schema_output_is_the_shipped_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`make regen` writes the shipped schema with `ftcgen schema -o`: the same bytes as `ftcgen schema`."""
    out = tmp_path / "model.schema.json"
    assert main(["schema", "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert out.read_text(encoding="utf-8") == (PACKAGE / "frontend" / "model.schema.json").read_text(encoding="utf-8")
    assert main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == json.loads(out.read_text(encoding="utf-8"))


def test_schema_output_into_a_missing_folder_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "no" / "such" / "dir" / "s.json"
    (tmp_path / "no").write_text("a file, not a folder")
    assert main(["schema", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "-o" in err, err
    assert not out.exists()


def test_report_markdown_and_html_exclude_each_other(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["report", str(ROOT / "sea.yaml"), "--html", str(tmp_path / "r.html"), "--markdown", str(tmp_path / "r.md")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--markdown" in err and "--html" in err, err
    assert list(tmp_path.iterdir()) == []


def test_report_markdown_into_an_unwritable_target_fails_before_any_tool(tmp_path: Path,
                                                                         capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["report", str(ROOT / "sea.yaml"), "--markdown", str(blocker / "REPORT.md")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--markdown" in err, err
