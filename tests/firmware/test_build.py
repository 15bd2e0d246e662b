"""Every example's generated C cross-compiles for Cortex-M4F with the strict flags (-Werror).

Also what the object needs at link time: no mutable static data (docs/c-api.md), only
libm, libgcc helpers and memset/memcpy, and in float mode no double arithmetic at all.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from fwutil import CONFIG_IDS, CONFIGS, CROSS, EXAMPLES, need, sources
from ftcgen.firmware import footprint, toolchain

DOUBLE_HELPER = re.compile(r"__aeabi_(d\w+|[a-z0-9]+2d|d2\w+)|__\w*df\d?")


@pytest.fixture(scope="module")
def gen(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("gen")


@pytest.mark.parametrize("path,scalar,overrides", CONFIGS, ids=CONFIG_IDS)
def test_cross_compiles_strict(path: Path, scalar: str, overrides: tuple[str, ...], gen: Path,
                               tmp_path: Path) -> None:
    need(CROSS, newlib=True)
    _, unit, c_file = sources(path, scalar, overrides, gen)
    obj = toolchain.compile_object(c_file, tmp_path)  # raises on any warning
    assert obj.with_suffix(".su").is_file()
    rep = footprint.resource_report(obj)
    assert rep.text > 0
    assert rep.data == 0 and rep.bss == 0, "the controller must not have mutable static data"
    assert set(rep.other) <= {"memset", "memcpy"}, rep.other
    assert all(kind == "static" for kind in rep.stack_kind.values()), rep.stack_kind
    assert {f"{unit.name}_step", f"{unit.name}_step_ref", f"{unit.name}_set_params"} <= set(rep.stack)
    if scalar == "float":
        assert all(sym.endswith("f") for sym in rep.libm), rep.libm
        assert not [s for s in rep.runtime if DOUBLE_HELPER.fullmatch(s)], rep.runtime
    else:
        assert not [s for s in rep.libm if s.endswith("f") and s[:-1] in rep.libm], rep.libm


def test_several_controllers_link_into_one_firmware(gen: Path, tmp_path: Path) -> None:
    """docs/c-api.md: one instance struct per controller, no clashing external symbols."""
    need(CROSS, newlib=True)
    objs = []
    for path in EXAMPLES:
        _, unit, c_file = sources(path, "float", (), gen)
        objs.append(toolchain.compile_object(c_file, tmp_path / unit.name))
    # A partial link fails on any external symbol defined twice.
    toolchain.run(["arm-none-eabi-ld", "-r", *objs, "-o", tmp_path / "all.o"])
