"""The generation pipeline: file -> Model (frontend, admission) -> SymbolicSystem -> CUnit -> texts.

:func:`emit` is the one way from a :class:`~ftcgen.model.Model` to C: every file and
build fragment a model yields (the controller, its estimator, the plant twin of the
bench, the cffi declarations) comes out of it as data, chosen by typed
:class:`EmitOptions`; ``ftcgen.util.writer`` is the one way onto disk.
:func:`load_model` is the edge that reads a file (called by the CLI and the API).
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence, TypeVar

from ftcgen.codegen.cunit import CUnit
from ftcgen.codegen.lower_controller import lower
from ftcgen.codegen.lower_plant import PlantUnit, lower_plant
from ftcgen.codegen.printer import NotCError
from ftcgen.codegen.render import render, render_cdef, render_plant, render_plant_cdef
from ftcgen.errors import Budget, InputError, stage
from ftcgen.frontend.parse import apply_overrides, parse_model, read_tree
from ftcgen.model import Law, Model, ReferenceKind, Scalar
from ftcgen.symbolic.acceptance import admit_c
from ftcgen.symbolic.admission import admit
from ftcgen.symbolic.derive import SymbolicSystem, derive


def load_model(path: str | Path, overrides: Sequence[str] = ()) -> Model:
    """Read, override (``key.path=value``), validate and admit a model file."""
    return model_from_tree(read_tree(path, overrides), str(path))


@dataclass(frozen=True)
class ModelFile:
    """A model file read once, at the edge (``cli/``, ``api.py``): its YAML tree and the name errors carry.

    Sweeps and Monte Carlo runs vary keys of the file (``--grid``, ``--vary`` are YAML key
    paths), so they take the tree, never the path: each variant is the tree with its
    overrides, validated again, and the file is not read twice.
    """

    tree: Any
    source: str

    def model(self, overrides: Sequence[str] = ()) -> Model:
        """The tree with ``overrides`` (``key.path=value``) applied, validated and admitted."""
        return model_from_tree(apply_overrides(self.tree, overrides), self.source)


def read_file(path: str | Path) -> ModelFile:
    """The edge's one read of a model file (YAML only; validation comes with :meth:`ModelFile.model`)."""
    return ModelFile(read_tree(path), str(path))


def model_from_tree(raw: Any, source: str = "") -> Model:
    """Validate and admit an already-loaded YAML tree; errors carry ``source`` as their file name."""
    with stage("", source):
        return admit(parse_model(raw))


def generation_notes(model: Model) -> list[str]:
    """Warnings about a valid model's C: today, an input with no saturation at all."""
    if model.controller.u_limits is None:
        return [f"controller.u_limits: warning: u is unbounded: without u_limits the C never saturates "
                f"{model.input}, so any finite state gives a finite u with status OK, however large; "
                "set controller.u_limits: [u_min, u_max]"]
    return []


class Artefact(enum.Enum):
    """What :func:`emit` renders."""

    CONTROLLER = "controller"  # <name>.h, .c (with the estimator of sensors:), .cmake, .mk
    PLANT = "plant"            # <name>_sim.h, _sim.c: the true plant twin and batch runner of the bench
    CFFI = "cffi"              # the cffi declarations of what else is asked (build fragments, not files)


@dataclass(frozen=True)
class EmitOptions:
    """How to emit a model.

    ``scalar``: the C scalar type, None for the model's own (``controller.scalar``).
    ``estimator=False`` emits the model as if it had no ``sensors:`` section (full-state
    ``_step`` only), e.g. to weigh what the estimator costs.
    """

    artefacts: frozenset[Artefact] = frozenset({Artefact.CONTROLLER})
    scalar: Scalar | None = None
    estimator: bool = True


HOST_BENCH = EmitOptions(frozenset({Artefact.CONTROLLER, Artefact.CFFI}))  # the controller, to load with cffi


@dataclass(frozen=True)
class Emission:
    """Everything one model yields: the files (name -> text) and what callers derive from them."""

    model: Model  # as emitted: the options applied
    system: SymbolicSystem
    unit: CUnit
    files: Mapping[str, str]
    plant: PlantUnit | None = None  # with Artefact.PLANT
    cdef: str | None = None  # with Artefact.CFFI: the controller's declarations
    plant_cdef: str | None = None  # with Artefact.CFFI and Artefact.PLANT
    notes: tuple[str, ...] = field(default=())  # warnings about the model (generation_notes)

    @property
    def c_file(self) -> str:
        return f"{self.unit.name}.c"

    def controller_sources(self) -> dict[str, str]:
        """The controller's header and C file alone (what a compiler is given)."""
        return {n: self.files[n] for n in (self.unit.header, self.c_file)}


def emit(model: Model, options: EmitOptions = EmitOptions()) -> Emission:
    """Derive, lower and render ``model`` as ``options`` ask; work past ``limit("derive_ops")`` is bad input.

    The plant twin needs an explicit ``simulation.substeps`` (``ftcgen.sim.stiffness.resolved``).
    """
    model = variant(model, options)
    want = options.artefacts
    if Artefact.PLANT in want:
        check_plant(model)
    with stage("derivation"):
        system = derive(model, Budget("derive_ops", "derivation"))
        unit = _lowered(lambda: lower(system), "derivation", "the C cannot express a derived value")
    files = dict(render(unit)) if Artefact.CONTROLLER in want else {}
    plant = None
    if Artefact.PLANT in want:
        plant = _lowered(lambda: lower_plant(model, unit), "simulation", "the C plant cannot express a value")
        files.update(render_plant(plant))
    cffi = Artefact.CFFI in want
    return Emission(model, system, unit, files, plant, render_cdef(unit) if cffi else None,
                    render_plant_cdef(plant) if cffi and plant is not None else None,
                    tuple(generation_notes(model)))


def variant(model: Model, options: EmitOptions) -> Model:
    """``model`` with the options' scalar and estimator; a new scalar is admitted again (its C acceptance)."""
    if not options.estimator and model.sensors is not None:
        model = dataclasses.replace(model, sensors=None)
    if options.scalar is not None and options.scalar is not model.codegen.scalar:
        model = dataclasses.replace(model, codegen=dataclasses.replace(model.codegen, scalar=options.scalar))
        admit_c(model)  # what fits double may not fit float
    return model


_T = TypeVar("_T")


def _lowered(make: Callable[[], _T], key: str, what: str) -> _T:
    try:
        return make()
    except NotCError as exc:  # admission refuses what folds to no C value; this is the printer's own net
        raise InputError(key, f"{what}: {exc}") from None


def check_plant(model: Model) -> None:
    """The plant twin runs the generated FTC on a reference in the file; else bad input."""
    if model.baseline.law is not Law.FTC:
        raise InputError("controller.law", f"the C batch runs the generated FTC; law: {model.baseline.law.value} is NumPy-only")
    if model.reference.kind is ReferenceKind.EXTERNAL:
        raise InputError("reference", "a closed-loop run needs the reference in the file, not external")


def generate_sources(model: Model) -> tuple[SymbolicSystem, CUnit, dict[str, str]]:
    """The controller's (system, unit, files) of :func:`emit`."""
    e = emit(model)
    return e.system, e.unit, dict(e.files)


def generate_file(path: str | Path, overrides: Sequence[str] = (), notes: list[str] | None = None) -> dict[str, str]:
    """File name -> text of the C a model file describes; the file must ask for the FTC (``law: ftc``).

    The edge of ``ftcgen generate``: loads the file, then :func:`emit`. ``notes`` (when
    given) receives the warning lines about the model, for the caller to print once the
    files are written.
    """
    model = load_model(path, overrides)
    if model.baseline.law is not Law.FTC:
        raise InputError("controller.law", f"{model.baseline.law.value} is a NumPy baseline for "
                                           "`ftcgen simulate`; only the finite-time controller (ftc) is generated",
                         str(path))
    with stage("", str(path)):
        emission = emit(model)
    if notes is not None:
        notes += emission.notes
    return dict(emission.files)
