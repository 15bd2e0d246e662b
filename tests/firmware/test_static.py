"""cppcheck + MISRA C:2012 addon and gcc -fanalyzer on the generated C.

Every configuration of fwutil.CONFIGS (each example in float and double, and the SEA in
every scalar x spow libm|fast x trig exact|recurrence) is analysed with the defines it
needs; ``staticcheck.analyse`` raises when cppcheck did not analyse a source to its end
(no tokens, a defined function missing from the dump, or the appended rule-14.4 probe
not reported). Any finding whose id is not in the deviation table of docs/misra.md
fails; so does a table row that no configuration reports any more (a stale deviation).
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from fwutil import CONFIG_IDS, CONFIGS, EXAMPLES, need, sources
from ftcgen.firmware import toolchain
from ftcgen.firmware import staticcheck as sc

_seen: Counter[str] = Counter()
_runs: set[str] = set()  # configurations analysed in this session


@pytest.fixture(scope="module")
def gen(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("gen")


@pytest.fixture(scope="module")
def deviations() -> dict[str, str]:
    return sc.documented_deviations()


def _check(run: str, findings: list[sc.Finding], deviations: dict[str, str]) -> None:
    _runs.add(run)
    _seen.update(f.id for f in findings)
    new = sc.undocumented(findings, deviations)
    assert not new, "findings not in docs/misra.md:\n" + "\n".join(map(str, new))


def test_misra_addon_runs(tmp_path: Path) -> None:
    """The addon is installed and reports: a non-Boolean condition (rule 14.4) must be found."""
    need(("cppcheck",))
    src = tmp_path / "bad.c"
    src.write_text("int f(int a);\nint f(int a)\n{\n    if (a) { goto out; }\n    a = 2;\nout:\n"
                   "    return a;\n}\n")
    ids = {f.id for f in sc.run_cppcheck_misra([src], probe=False)}
    assert "misra-c2012-14.4" in ids, ids


GUARDED = """#include <float.h>
#if FLT_RADIX != 2 || FLT_MANT_DIG != 24
#error "needs binary32"
#endif
int g(int a);
int g(int a)
{
    return a + 1;
}
"""


def test_skipped_configuration_fails(tmp_path: Path) -> None:
    """cppcheck sees no <float.h>: without the target's macros the #error hides all the code."""
    need(("cppcheck",))
    src = tmp_path / "guarded.c"
    src.write_text(GUARDED)
    with pytest.raises(sc.AnalysisError, match="no tokens|not analysed"):
        sc.analyse([src], defines=[])
    done = sc.analyse([src])
    assert done.defines == [*sc.BASE_DEFINES, "FLT_MANT_DIG=24", "FLT_RADIX=2"]
    assert "g" in done.functions[str(src)] and done.findings == []


def test_unreported_probe_fails(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The probe must be reported: a compliant stand-in makes the analysis fail."""
    need(("cppcheck",))
    src = tmp_path / "plain.c"
    src.write_text("int h(int a);\nint h(int a)\n{\n    return a;\n}\n")
    assert sc.analyse([src]).findings == []
    monkeypatch.setattr(sc, "_probe", lambda stem: "\nstatic int q(void);\nstatic int q(void)\n{\n    return 0;\n}\n")
    with pytest.raises(sc.AnalysisError, match="probe"):
        sc.analyse([src])


def test_defined_functions_scanner() -> None:
    text = ("/* f(x) { */\nstatic inline int a_b(const int *p,\n    int q)\n{\n    return g(p[0]) + q;\n}\n"
            "int c(void);\nconst char *s = \"d(e) {\";\nvoid e(void) { if (x) { y(); } }\n")
    assert sc.defined_functions(text) == ["a_b", "e"]


@pytest.mark.parametrize("path,scalar,overrides", CONFIGS, ids=CONFIG_IDS)
def test_cppcheck_misra(path: Path, scalar: str, overrides: tuple[str, ...], gen: Path,
                        deviations: dict[str, str]) -> None:
    need(("cppcheck",))
    _, unit, c_file = sources(path, scalar, overrides, gen)
    done = sc.analyse([c_file])
    assert f"{unit.name}_step" in done.functions[str(c_file)]
    _check(str(c_file), done.findings, deviations)


@pytest.mark.parametrize("scalar", ["float", "double"])
def test_cppcheck_misra_one_firmware(scalar: str, gen: Path, deviations: dict[str, str]) -> None:
    """All examples analysed as one program: the cross-unit rules (5.6, 5.9, 8.x)."""
    need(("cppcheck",))
    _check(f"all-{scalar}", sc.run_cppcheck_misra([sources(p, scalar, (), gen)[2] for p in EXAMPLES]),
           deviations)


@pytest.mark.parametrize("compiler", ["gcc", "arm-none-eabi-gcc"])
@pytest.mark.parametrize("path,scalar,overrides", CONFIGS, ids=CONFIG_IDS)
def test_gcc_analyzer_clean(compiler: str, path: Path, scalar: str, overrides: tuple[str, ...],
                            gen: Path) -> None:
    need((compiler,), newlib=compiler != "gcc")
    _, _, c_file = sources(path, scalar, overrides, gen)
    flags = toolchain.CPU_FLAGS if compiler != "gcc" else ()
    assert sc.run_analyzer(c_file, compiler, flags) == []


def test_every_documented_deviation_is_still_observed(deviations: dict[str, str]) -> None:
    """Runs after the checks above (file order): a row nobody reports is stale."""
    if len(_runs) < len(CONFIGS) + 2:
        pytest.skip("needs every cppcheck configuration above to have run in this session")
    stale = [d for d in deviations if d not in _seen]
    assert not stale, f"docs/misra.md lists deviations no configuration reports: {stale}"
