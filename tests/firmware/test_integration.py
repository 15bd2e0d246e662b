"""The emitted build fragments: `<name>.cmake` (static library `<name>_ctrl`) and `<name>.mk`.

Two controllers go into one program each way, as in a firmware with several loops:
CMake on the host and for Cortex-M4F, and plain Make on the host.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from fwutil import CROSS, ROOT, host_cc, need
from ftcgen.firmware import toolchain
from ftcgen.pipeline import load_model
from ftcgen.pipeline import generate_sources

MODELS = (ROOT / "sea.yaml", ROOT / "examples" / "flexible_joint.yaml")

MAIN = """\
#include <math.h>
#include <stdio.h>
#include "sea.h"
#include "flexible_joint.h"

int main(void)
{
    sea_ctrl a;
    flexible_joint_ctrl b;
    const sea_real xa[SEA_N] = {0};
    const flexible_joint_real xb[FLEXIBLE_JOINT_N] = {0.5f, 0, 0.5f, 0};
    sea_real ua = 0;
    flexible_joint_real ub = 0;
    int rc;

    if (sea_init(&a) != SEA_OK || flexible_joint_init(&b) != FLEXIBLE_JOINT_OK) {
        return 2;
    }
    rc = sea_step(&a, xa, &ua) + flexible_joint_step(&b, xb, &ub);
    printf("rc=%d ua=%.9g ub=%.9g\\n", rc, (double)ua, (double)ub);
    return rc != 0 || !isfinite(ua) || !isfinite(ub);
}
"""


def _run(cmd: list[str | Path], cwd: Path) -> str:
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=300)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))}\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


@pytest.fixture(scope="module")
def gen(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """generated/<name>/ with every output file of the two models (float: a firmware's choice)."""
    base = tmp_path_factory.mktemp("gen")
    for path in MODELS:
        model = load_model(path, ["controller.scalar=float"])
        _, _, files = generate_sources(model)
        out = base / model.name
        out.mkdir()
        for name, text in files.items():
            (out / name).write_text(text)
    return base


def _project(tmp_path: Path, gen: Path) -> Path:
    (tmp_path / "main.c").write_text(MAIN)
    (tmp_path / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\n"
        "project(fw_demo C)\n"
        f'include("{gen}/sea/sea.cmake")\n'
        f'include("{gen}/flexible_joint/flexible_joint.cmake")\n'
        f'include("{gen}/sea/sea.cmake")  # a second include is harmless\n'
        "if(NOT CMAKE_CROSSCOMPILING)\n"
        "    add_executable(demo main.c)\n"
        "    target_link_libraries(demo PRIVATE sea_ctrl flexible_joint_ctrl)\n"
        "endif()\n")
    return tmp_path


def test_fragments_are_rendered(gen: Path) -> None:
    cmake = (gen / "sea" / "sea.cmake").read_text()
    mk = (gen / "sea" / "sea.mk").read_text()
    assert "add_library(sea_ctrl STATIC" in cmake and "C_STANDARD 99" in cmake
    assert "target_link_libraries(sea_ctrl PUBLIC m)" in cmake
    for var in ("SEA_SRCS", "SEA_INC", "SEA_CFLAGS", "SEA_LDLIBS := -lm"):
        assert var in mk
    assert str(gen) not in cmake + mk, "fragments must not hard-code where they were generated"


def test_cmake_host_build(gen: Path, tmp_path: Path) -> None:
    need(("cmake", "make"))
    host_cc()
    src = tmp_path / "src"
    src.mkdir()
    _project(src, gen)
    build = tmp_path / "build"
    _run(["cmake", "-S", src, "-B", build, "-DCMAKE_EXPORT_COMPILE_COMMANDS=ON",
          "-DCMAKE_C_FLAGS=-Wall -Wextra -Werror"], tmp_path)
    _run(["cmake", "--build", build], tmp_path)
    out = _run([build / "demo"], tmp_path)
    assert out.startswith("rc=0 "), out
    commands = json.loads((build / "compile_commands.json").read_text())
    ctrl = [c["command"] for c in commands if c["file"].endswith("sea.c")]
    assert ctrl and "-std=c99" in ctrl[0], ctrl


def test_cmake_cross_build(gen: Path, tmp_path: Path) -> None:
    need(("cmake", "make", *CROSS), newlib=True)
    src = tmp_path / "src"
    src.mkdir()
    _project(src, gen)
    toolchain_file = tmp_path / "arm.cmake"
    toolchain_file.write_text(
        "set(CMAKE_SYSTEM_NAME Generic)\n"
        "set(CMAKE_SYSTEM_PROCESSOR arm)\n"
        "set(CMAKE_C_COMPILER arm-none-eabi-gcc)\n"
        "set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)\n"
        f'set(CMAKE_C_FLAGS_INIT "{" ".join(toolchain.HARNESS_FLAGS)}")\n')
    build = tmp_path / "build"
    _run(["cmake", "-S", src, "-B", build, f"-DCMAKE_TOOLCHAIN_FILE={toolchain_file}"], tmp_path)
    _run(["cmake", "--build", build], tmp_path)
    lib = build / "libsea_ctrl.a"
    symbols = _run(["arm-none-eabi-nm", "--defined-only", lib], tmp_path)
    assert " T sea_step" in symbols and " T sea_step_ref" in symbols


def test_make_fragment_build(gen: Path, tmp_path: Path) -> None:
    need(("make",))
    cc = host_cc()
    (tmp_path / "main.c").write_text(MAIN)
    (tmp_path / "Makefile").write_text(
        f"include {gen}/sea/sea.mk\n"
        f"include {gen}/flexible_joint/flexible_joint.mk\n"
        "CFLAGS += -Wall -Wextra -Werror\n"
        "main.o: CPPFLAGS += $(SEA_CPPFLAGS) $(FLEXIBLE_JOINT_CPPFLAGS)\n"
        "demo: main.o $(SEA_OBJS) $(FLEXIBLE_JOINT_OBJS)\n"
        "\t$(CC) $(LDFLAGS) $^ $(SEA_LDLIBS) $(FLEXIBLE_JOINT_LDLIBS) -o $@\n"
        "main.o: $(SEA_HDRS) $(FLEXIBLE_JOINT_HDRS)\n")
    log = _run(["make", f"CC={cc}", "demo"], tmp_path)
    assert _run([tmp_path / "demo"], tmp_path).startswith("rc=0 ")
    assert (gen / "sea" / "sea.o").is_file()
    # The fragments' flags are target-specific: -std=c99 reaches the controllers only.
    compiles = [line for line in log.splitlines() if " -c " in f" {line} " or line.endswith(".c")]
    own = [line for line in compiles if "main.c" in line or "main.o" in line]
    ctrl = [line for line in compiles if "sea.c" in line or "flexible_joint.c" in line]
    assert own and ctrl, log
    assert all("-std=c99" not in line for line in own), own
    assert all("-std=c99" in line for line in ctrl), ctrl
