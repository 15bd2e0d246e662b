"""Generated names that cannot collide, and nothing emitted that is dead (docs/c-api.md).

The model-name rule (``frontend.readers.model_name``, data in ``frontend.cnames``)
refuses C keywords, standard library names, standard headers, reserved prefixes,
upper case, and any ``_``-segment that is the first word of an emitted suffix; the
suffix list is checked here against every identifier the variants emit, and two
models whose names extend each other link into one program with disjoint symbols.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT
from ftcgen.sim.stiffness import resolved
from ftcgen.errors import InputError
from ftcgen.frontend import cnames
from ftcgen.model import ReferenceKind
from ftcgen.pipeline import Artefact, EmitOptions, emit, generate_sources, load_model

SEA = EXAMPLES[0]
VARIANTS = [(SEA, ()), (SEA, ("controller.scalar=float", "controller.spow=fast", "controller.trig=recurrence")),
            (SEA, ("reference=external",)), (SEA, ("reference=0.5",)), (ROOT / "examples" / "sea_paper.yaml", ()),
            (ROOT / "tests" / "models" / "chain6.yaml", ("controller.trig=recurrence",)),
            (SEA, ("sensors.counts_per_unit=1303.7972938088067", "sensors.estimator=levant", "sensors.cutoff_hz=null",
                   "sensors.lipschitz=1000"))]
VARIANT_IDS = ["sea", "sea-float-fast-recurrence", "sea-external", "sea-setpoint", "sea_paper", "chain6-recurrence",
               "sea-counts-levant"]

REFUSED = {
    "keyword": ["int", "static", "bool", "inline", "restrict", "true"],
    "library": ["sin", "printf", "exit", "abs", "time", "signal", "errno", "assert", "offsetof", "va_arg", "cosf",
                "setjmp", "main", "clock"],
    "header": ["math", "stdint", "string", "stdio", "stdlib", "float", "limits", "ctype", "locale", "stdarg",
               "stddef", "stdbool", "iso646", "wchar", "wctype", "complex", "fenv", "inttypes", "tgmath", "threads"],
    "prefix": ["strain", "memo", "isx", "tox", "wcsx", "e1", "eta", "sigma", "sig_x", "lc_all", "fe_round", "int8_t",
               "uint_fast8_t", "prix", "atomic_x"],
    "form": ["Sea", "SEA", "sea__x", "sea_", "a_B", "_sea"],
    "segment": ["a_set", "sea_step", "x_sim", "my_params", "a_s", "a_n", "a_h", "arm_ctrl", "a_real", "b_init",
                "joint_status", "p_default", "q_weight", "x_inv", "k_tick", "y_reference", "z_derived"],
}
ACCEPTED = ["sea", "sea_paper", "double_integrator", "flexible_joint", "chain6", "pure_chain3", "neg_input",
            "neg_chain", "arm2", "e_x", "joint_a", "lc", "to", "s1", "arm_b_c"]


def _load_named(name: str):
    return load_model(SEA, [f"name={name}"])


@pytest.mark.parametrize("name", [n for names in REFUSED.values() for n in names])
def test_refused_model_names(name: str) -> None:
    with pytest.raises(InputError) as info:
        _load_named(name)
    assert info.value.path == "name", str(info.value)


@pytest.mark.parametrize("name", ACCEPTED)
def test_accepted_model_names(name: str) -> None:
    assert _load_named(name).name == name


def _emitted(path: Path, overrides: tuple[str, ...]) -> tuple[str, dict[str, str]]:
    model = resolved(load_model(path, overrides))  # the plant is lowered with its substeps resolved (auto)
    external = model.reference.kind is ReferenceKind.EXTERNAL  # no closed-loop run, so emit yields no plant
    artefacts = {Artefact.CONTROLLER} if external else {Artefact.CONTROLLER, Artefact.PLANT}
    return model.name, dict(emit(model, EmitOptions(frozenset(artefacts))).files)


def _identifiers(name: str, files: dict[str, str]) -> set[str]:
    text = "\n".join(files.values())
    found = set(re.findall(rf"\b({re.escape(name)}_\w+|{re.escape(name.upper())}_\w+)\b", text))
    found |= {Path(f).stem for f in files}
    return found


@pytest.mark.parametrize("path, overrides", VARIANTS, ids=VARIANT_IDS)
def test_every_emitted_suffix_starts_with_a_listed_word(path: Path, overrides: tuple[str, ...]) -> None:
    """The proof of the segment rule needs the complete list of the suffixes' first words."""
    name, files = _emitted(path, overrides)
    for ident in _identifiers(name, files):
        suffix = ident[len(name) + 1:] if len(ident) > len(name) else ""
        if not suffix:
            continue  # the file names sea.h, sea.c, ...
        first = suffix.split("_")[0].lower()
        assert first in cnames.SUFFIX_WORDS, f"{ident}: add {first!r} to cnames.SUFFIX_WORDS"


def test_models_whose_names_extend_each_other_share_no_symbol(tmp_path: Path) -> None:
    """``a`` and ``a_b`` (and ``a_b_c``): disjoint identifiers, macros and guards; one program links both."""
    names = ["arm", "arm_b", "arm_b_c"]
    emitted = {}
    for n in names:
        model = load_model(SEA, [f"name={n}"])
        _, unit, files = generate_sources(model)
        emitted[n] = files
        for f, text in files.items():
            (tmp_path / f).write_text(text)
    ids = {n: _identifiers(n, files) for n, files in emitted.items()}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert not (ids[a] & ids[b]), ids[a] & ids[b]
    main = "".join(f'#include "{n}.h"\n' for n in names) + "int main(void)\n{\n    int rc = 0;\n"
    for n in names:
        main += f"    {{ static {n}_ctrl c; rc += {n}_init(&c); }}\n"
    (tmp_path / "main.c").write_text(main + "    return rc;\n}\n")
    done = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "main.c",
                           *(f"{n}.c" for n in names), "-lm", "-o", "both"], cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert subprocess.run([str(tmp_path / "both")]).returncode == 0


def _struct_members(header: str, typedef: str) -> list[str]:
    body = re.search(r"typedef struct \{([^{}]*)\}\s*" + typedef + ";", header).group(1)
    body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
    members = []
    for decl in body.split(";"):
        decl = re.sub(r"\[[^\]]*\]", "", decl).strip()
        if decl:
            members += [part.split()[-1] for part in decl.split(",")]
    return members


@pytest.mark.parametrize("path, overrides", VARIANTS, ids=VARIANT_IDS)
def test_nothing_emitted_is_dead(path: Path, overrides: tuple[str, ...]) -> None:
    """No empty function, no static function never called, no instance member never read."""
    model = load_model(path, overrides)
    _, unit, files = generate_sources(model)
    code = re.sub(r"/\*.*?\*/", "", files[f"{unit.name}.c"], flags=re.S)
    header = files[unit.header]
    assert not re.search(r"\)\s*\{\s*(\(void\)\w+;\s*)?\}", code), "an empty function"
    for fn in re.findall(r"^static [^=;(]*?\b(\w+)\(", code, re.M):
        assert len(re.findall(rf"\b{fn}\(", code)) >= 2, f"static {fn} is never called"
    for member in _struct_members(header, f"{unit.name}_ctrl"):
        reads = [m for m in re.finditer(rf"(&?)c->{member}\b(\[[^\]]*\])?(\s*(=(?!=)|\+=))?", code)
                 if not m.group(3)]
        assert reads, f"{unit.name}_ctrl.{member} is stored but never read"
    external = model.reference.kind.value == "external"
    assert (" r[" in _struct_members_text(header, unit.name)) == external


def _struct_members_text(header: str, name: str) -> str:
    return re.search(r"typedef struct \{([^{}]*)\}\s*" + name + "_ctrl;", header).group(1)
