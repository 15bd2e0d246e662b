"""Generated C: strict-flag clean, deterministic, float-pure, golden files fresh."""

from __future__ import annotations

import os
import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT
from ftcgen.util.cflags import STRICT_FLAGS
from ftcgen.pipeline import load_model
from ftcgen.pipeline import generate_file, generate_sources

MODELS = [*EXAMPLES, ROOT / "tests" / "models" / "chain6.yaml", ROOT / "tests" / "models" / "pure_chain3.yaml"]


# Template branches the examples do not reach on their own.
OPTIONS = [(), ("reference=external",), ("reference=0.1*t**2 + sin(3*t) - cos(t)",), ("controller.spow=fast",),
           ("controller.trig=recurrence",), ("controller.trig=recurrence", "reference=0.2*sin(t) + 0.1*cos(7*t + 1)")]
CASES = [(p, ()) for p in MODELS] + [(ROOT / "examples/flexible_joint.yaml", o) for o in OPTIONS[1:]]


@pytest.mark.parametrize("opt", ["-O0", "-O2"])
@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("path, options", CASES, ids=[p.stem + "".join(f"[{o}]" for o in opts) for p, opts in CASES])
def test_compiles_warning_free(path: Path, options: tuple[str, ...], scalar: str, opt: str, tmp_path: Path) -> None:
    files = generate_file(path, [f"controller.scalar={scalar}", *options])
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    c_file = next(n for n in files if n.endswith(".c"))
    done = subprocess.run(["gcc", *STRICT_FLAGS, opt, "-c", c_file, "-o", "out.o"],
                          cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    # The header on its own compiles cleanly too.
    header = next(n for n in files if n.endswith(".h"))
    (tmp_path / "use.c").write_text(f'#include "{header}"\nint use(void);\nint use(void) {{ return 0; }}\n')
    done = subprocess.run(["gcc", *STRICT_FLAGS, "-c", "use.c", "-o", "use.o"], cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("path", MODELS, ids=[p.stem for p in MODELS])
def test_float_mode_has_no_double_arithmetic(path: Path) -> None:
    source = generate_file(path, ["controller.scalar=float"])
    c_text = next(t for n, t in source.items() if n.endswith(".c"))
    code = re.sub(r"/\*.*?\*/", "", c_text, flags=re.S)
    literals = re.findall(r"(?<![\w.])(\d+\.\d*(?:e[-+]?\d+)?|\d+e[-+]?\d+)(f?)", code)
    assert literals and all(suffix == "f" for _, suffix in literals), [l for l in literals if l[1] != "f"]
    for fn in ("pow", "sin", "cos", "exp", "log", "sqrt", "tanh", "fabs", "tan", "atan"):
        assert not re.search(rf"\b{fn}\(", code), fn
    assert not re.search(r"\bdouble\b", re.sub(r"#include.*", "", code))


def test_output_is_deterministic_across_hash_seeds(tmp_path: Path) -> None:
    outputs = []
    for seed in ("0", "1", "12345", "random"):
        out = tmp_path / seed
        env = {**os.environ, "PYTHONHASHSEED": seed}
        subprocess.run([sys.executable, "-m", "ftcgen", "generate", str(ROOT / "tests/models/chain6.yaml"), "-o", str(out)],
                       check=True, env=env, capture_output=True, cwd=ROOT)
        subprocess.run([sys.executable, "-m", "ftcgen", str(ROOT / "sea.yaml"), "-o", str(out)],
                       check=True, env=env, capture_output=True, cwd=ROOT)
        outputs.append({p.name: p.read_bytes() for p in sorted(out.iterdir())})
    assert all(o == outputs[0] for o in outputs[1:])
    assert len(outputs[0]) >= 4


def test_generated_dir_is_fresh() -> None:
    """generated/ must equal what `make regen` writes now."""
    fresh = generate_file(ROOT / "sea.yaml")
    for name, text in fresh.items():
        on_disk = (ROOT / "generated" / name).read_text()
        assert on_disk == text, f"generated/{name} is stale: run `make regen`"


def test_no_timestamps_and_no_yaml_names_in_code(tmp_path: Path) -> None:
    evil = (ROOT / "sea.yaml").read_text().replace(
        "description: Series elastic actuator, link position tracking (chain coordinates)",
        'description: "evil */ int pwned; /* \\\\ \\n #include <stdio.h>"',
    )
    src = tmp_path / "evil.yaml"
    src.write_text(evil)
    _, _, files = generate_sources(load_model(src))
    text = files["sea.c"] + files["sea.h"]
    assert "pwned" in text  # the text is there, but only inside the comment:
    code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    assert "pwned" not in code and "#include <stdio.h>" not in code
    assert not re.search(r"20\d\d-\d\d-\d\d|\d\d:\d\d:\d\d", text)
    for state in ("q_l", "dq_l", "q_m", "dq_m", "F_m", "m_m", "b_l"):
        assert not re.search(rf"\b{state}\b", code), state


def test_cse_computes_each_subexpression_once() -> None:
    from ftcgen.symbolic.derive import derive
    from ftcgen.codegen.lower_controller import lower

    model = load_model(ROOT / "tests/models/chain6.yaml")
    plain = dataclasses.replace(model, codegen=dataclasses.replace(model.codegen, cse=False))
    with_cse, without = lower(derive(model)), lower(derive(plain))
    assert with_cse.operation_count < without.operation_count
    body = "\n".join(with_cse.generator_body)
    rhs = re.findall(r"= (.*);", body)
    calls = [c for line in rhs for c in re.findall(r"\b(?:sin|cos|exp|tanh)\([^()]*\)", line)]
    assert len(calls) == len(set(calls)), "a function call is evaluated twice"


def test_stage_boundaries() -> None:
    """The renderer imports no SymPy; the math stages import no Jinja."""
    probe = "import sys; import ftcgen.codegen.render; assert 'sympy' not in sys.modules, 'render pulls in sympy'"
    subprocess.run([sys.executable, "-c", probe], check=True, cwd=ROOT,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})
    probe_math = ("import sys; import ftcgen.symbolic.derive, ftcgen.symbolic.jets, ftcgen.codegen.lower_controller, ftcgen.symbolic.schedule, ftcgen.codegen.printer\n"
                  "assert 'jinja2' not in sys.modules, 'a math stage pulls in jinja2'")
    subprocess.run([sys.executable, "-c", probe_math], check=True, cwd=ROOT,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})
