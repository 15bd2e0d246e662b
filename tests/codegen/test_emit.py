"""``ftcgen.pipeline.emit``: the one way from a Model to its files, and the layering around it.

A variant asked for by a typed option must be byte for byte what the same variant read
from the file with ``--set`` gives, so that the firmware report (float and double, with
and without the estimator) measures exactly the C that ``ftcgen generate`` writes.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT
from ftcgen.errors import InputError
from ftcgen.model import Law, ReferenceKind, Scalar
from ftcgen.pipeline import HOST_BENCH, Artefact, EmitOptions, emit, generate_file, load_model
from ftcgen.sim.stiffness import resolved

PACKAGE = ROOT / "ftcgen"
FTC = [p for p in EXAMPLES if load_model(p).baseline.law is Law.FTC]


@pytest.mark.parametrize("path", FTC, ids=lambda p: p.stem)
@pytest.mark.parametrize("scalar", list(Scalar), ids=lambda s: s.value)
def test_the_scalar_option_is_the_scalar_override(path: Path, scalar: Scalar) -> None:
    emission = emit(load_model(path), EmitOptions(scalar=scalar))
    assert emission.model.codegen.scalar is scalar
    assert emission.unit.real == scalar.value
    assert dict(emission.files) == generate_file(path, [f"controller.scalar={scalar.value}"])


@pytest.mark.parametrize("scalar", list(Scalar), ids=lambda s: s.value)
def test_estimator_false_is_the_model_without_sensors(scalar: Scalar) -> None:
    model = load_model(ROOT / "sea.yaml")
    assert model.sensors is not None
    emission = emit(model, EmitOptions(scalar=scalar, estimator=False))
    assert emission.model.sensors is None and "sea_step_meas" not in emission.files["sea.h"]
    assert dict(emission.files) == generate_file(ROOT / "sea.yaml", [f"controller.scalar={scalar.value}", "sensors=null"])
    assert "sea_step_meas" in emit(model, EmitOptions(scalar=scalar)).files["sea.h"]


def test_a_scalar_the_defaults_do_not_fit_is_refused_as_the_override_is() -> None:
    """tau = -0.2499999999 is -1/4 in float: the C would refuse its own defaults (n = 4)."""
    model = load_model(EXAMPLES[0], ["controller.tau=-0.2499999999"])
    with pytest.raises(InputError) as typed:
        emit(model, EmitOptions(scalar=Scalar.FLOAT))
    with pytest.raises(InputError) as override:
        load_model(EXAMPLES[0], ["controller.tau=-0.2499999999", "controller.scalar=float"])
    assert typed.value.path == override.value.path == "controller.tau"


def test_artefacts_choose_what_is_emitted() -> None:
    model = resolved(load_model(ROOT / "sea.yaml"))
    plain = emit(model)
    assert sorted(plain.files) == ["sea.c", "sea.cmake", "sea.h", "sea.mk"]
    assert plain.plant is None and plain.cdef is None and plain.plant_cdef is None
    bench = emit(model, HOST_BENCH)
    assert bench.files == plain.files and bench.cdef is not None and "sea_step(" in bench.cdef
    assert bench.plant_cdef is None  # no plant asked for
    full = emit(model, EmitOptions(frozenset(Artefact)))
    assert sorted(full.files) == ["sea.c", "sea.cmake", "sea.h", "sea.mk", "sea_sim.c", "sea_sim.h"]
    assert full.plant is not None and full.plant.n == model.n
    assert full.plant_cdef is not None and "sea_sim_batch" in full.plant_cdef
    assert {k: full.files[k] for k in plain.files} == plain.files  # the plant changes no controller file
    assert emit(model, EmitOptions(frozenset({Artefact.PLANT}))).files.keys() == {"sea_sim.c", "sea_sim.h"}


def test_a_plant_needs_a_reference_in_the_file() -> None:
    model = load_model(ROOT / "sea.yaml", ["reference=external"])
    assert model.reference.kind is ReferenceKind.EXTERNAL
    with pytest.raises(InputError) as info:
        emit(model, EmitOptions(frozenset({Artefact.CONTROLLER, Artefact.PLANT})))
    assert info.value.path == "reference"
    assert sorted(emit(model).files) == ["sea.c", "sea.cmake", "sea.h", "sea.mk"]


def test_the_warning_notes_come_with_the_emission() -> None:
    bounded = emit(load_model(ROOT / "sea.yaml"))
    unbounded = emit(load_model(ROOT / "sea.yaml", ["controller.u_limits=null"]))
    assert bounded.notes == ()
    assert len(unbounded.notes) == 1 and unbounded.notes[0].startswith("controller.u_limits: warning")


def _modules() -> list[tuple[str, ast.Module]]:
    return [(str(p.relative_to(ROOT)), ast.parse(p.read_text(encoding="utf-8"))) for p in sorted(PACKAGE.rglob("*.py"))]


def _imported(tree: ast.Module) -> set[str]:
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def test_only_emit_renders_and_only_the_edges_take_a_model_path() -> None:
    """The renderer is imported by the pipeline alone; templates are fetched in the renderer (and the
    HTML page, whose own template docs/architecture.md explains); no function below the CLI and the
    API takes a ``model_path``; no module picks a variant by an override string."""
    renderers, templates, paths, strings = set(), set(), set(), set()
    for name, tree in _modules():
        if "ftcgen.codegen.render" in _imported(tree):
            renderers.add(name)
        for node in ast.walk(tree):
            called = node.attr if isinstance(node, ast.Attribute) else node.id if isinstance(node, ast.Name) else ""
            if called in ("get_template", "render_template"):
                templates.add(name)
            if isinstance(node, ast.arg) and node.arg == "model_path" and not name.startswith(("ftcgen/cli", "ftcgen/api")):
                paths.add(name)
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                    node.value.startswith(("controller.scalar=", "sensors=null")):
                strings.add(name)
    assert renderers == {"ftcgen/pipeline.py"}
    assert templates == {"ftcgen/codegen/render.py", "ftcgen/htmlreport/page.py"}
    assert paths == set()
    assert strings == set()


def test_only_the_edges_read_a_model_file() -> None:
    """A model file is read by ``cli/`` and ``api.py`` alone (``pipeline`` defines the readers they call);
    sweeps and Monte Carlo take the file's tree (``pipeline.ModelFile``), never a path."""
    readers = {"load_model", "read_tree", "read_file", "generate_file"}
    found = []
    for path in sorted((ROOT / "ftcgen").rglob("*.py")):
        name = path.relative_to(ROOT).as_posix()
        if name.startswith(("ftcgen/cli/", "ftcgen/api.py")):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call):
                called = node.func.id if isinstance(node.func, ast.Name) else \
                    node.func.attr if isinstance(node.func, ast.Attribute) else ""
                if called in readers:
                    found.append(f"{name}:{node.lineno} {called}")
    # the pipeline's own readers call one another; nothing else below the edges reads a file
    assert [f for f in found if not f.startswith("ftcgen/pipeline.py")] == []
    assert len(found) == 3, found
