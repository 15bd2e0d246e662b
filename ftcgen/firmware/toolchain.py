"""The Cortex-M4F cross toolchain: which tools and Debian packages, the flags, running a tool.

The bare-metal harness lives in ``firmware/`` at the repository root (override with
``FTCGEN_FIRMWARE_DIR``). ``compile_object`` cross-compiles one C file with the strict
warning set of ``ftcgen.util.cflags`` on top of the CPU flags. The other stages sit
on this module: ``footprint`` (sizes, stack, linked flash), ``pil`` (processor-in-the-loop
runs and instruction counts in QEMU) and ``fuzz`` (sanitised host fuzzing).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Iterator, Sequence

from ftcgen.util.cflags import STRICT_FLAGS
from ftcgen.util.resources import firmware_dir

FIRMWARE_DIR = firmware_dir()

# Tool -> Debian package that provides it.
TOOL_PACKAGES: dict[str, str] = {
    "arm-none-eabi-gcc": "gcc-arm-none-eabi",
    "arm-none-eabi-size": "binutils-arm-none-eabi",
    "arm-none-eabi-nm": "binutils-arm-none-eabi",
    "qemu-system-arm": "qemu-system-arm",
    "cppcheck": "cppcheck",
}
NEWLIB_PACKAGE = "libnewlib-arm-none-eabi"
# Host tools the firmware tests also use (fuzzing, CMake/Make integration); package = tool name.
HOST_TOOLS = ("gcc", "make", "cmake")
CHECK_TOOLS = (*TOOL_PACKAGES, *HOST_TOOLS)

CPU_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
# The harness's own C on the target, and compile_object's flags for the controller (adds .su).
HARNESS_FLAGS = (*CPU_FLAGS, "-O2", *STRICT_FLAGS)
TARGET_FLAGS = (*HARNESS_FLAGS, "-fstack-usage")
LINK_FLAGS = ("-nostartfiles", "--specs=nano.specs", "-Wl,--gc-sections")
LINKER_SCRIPT = "mps2_an386.ld"

_apt_updated = False
_command_logs: list[list[str]] = []


class FirmwareError(RuntimeError):
    """A tool failed; the message carries the command and its output."""


class ToolMissing(FirmwareError):
    """Required tools are not installed; ``packages`` names the Debian packages."""

    def __init__(self, packages: Sequence[str]) -> None:
        self.packages = list(packages)
        super().__init__("missing Debian package(s): " + " ".join(self.packages)
                         + " (apt-get install -y " + " ".join(self.packages) + ")")


# --------------------------------------------------------------------------- tools

def find_tools(names: Iterable[str] = TOOL_PACKAGES) -> dict[str, str | None]:
    """Map each tool name to its absolute path, or None when it is not on PATH."""
    return {name: shutil.which(name) for name in names}


def newlib_libm() -> Path | None:
    """newlib's hard-float Cortex-M4 ``libm.a`` as arm-none-eabi-gcc finds it, or None."""
    gcc = shutil.which("arm-none-eabi-gcc")
    if gcc is None:
        return None
    out = subprocess.run([gcc, *CPU_FLAGS, "-print-file-name=libm.a"], capture_output=True,
                         text=True, stdin=subprocess.DEVNULL, check=False).stdout.strip()
    # gcc echoes the bare name back when it cannot find the file.
    return Path(out) if os.path.isabs(out) and os.path.exists(out) else None


def missing_packages(tools: Iterable[str] = TOOL_PACKAGES, newlib: bool = True) -> list[str]:
    """Debian packages to install so that ``tools`` (and newlib, if asked) are available."""
    missing = {TOOL_PACKAGES.get(name, name) for name, path in find_tools(tools).items()
               if path is None}
    if newlib and newlib_libm() is None:
        missing.add(NEWLIB_PACKAGE)
    return sorted(missing)


def require(tools: Iterable[str] = TOOL_PACKAGES, newlib: bool = True) -> None:
    """Raise ToolMissing naming the Debian packages if any of ``tools`` is absent."""
    missing = missing_packages(tools, newlib)
    if missing:
        raise ToolMissing(missing)


def install_missing(packages: Sequence[str] | None = None) -> list[str]:
    """apt-get install the missing packages (as root or via passwordless sudo).

    Runs ``apt-get update`` at most once per process. Returns the packages it
    installed (empty when nothing was missing).
    """
    global _apt_updated
    wanted = list(packages) if packages is not None else missing_packages()
    if not wanted:
        return []
    if os.geteuid() == 0:
        prefix: list[str] = []
    elif shutil.which("sudo"):
        prefix = ["sudo", "-n"]
    else:
        raise FirmwareError("need root or sudo to run: apt-get install -y " + " ".join(wanted))
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    if not _apt_updated:
        run([*prefix, "apt-get", "update"], env=env)
        _apt_updated = True
    run([*prefix, "apt-get", "install", "-y", *wanted], env=env)
    return wanted


def qemu_version() -> tuple[int, int]:
    """(major, minor) of qemu-system-arm."""
    out = run(["qemu-system-arm", "--version"]).stdout
    m = re.search(r"version (\d+)\.(\d+)", out)
    if m is None:
        raise FirmwareError(f"cannot parse qemu version from: {out!r}")
    return int(m.group(1)), int(m.group(2))


def version_line(cmd: Sequence[str]) -> str:
    """First line a tool prints for ``cmd`` (e.g. ``["gcc", "--version"]``), or "not found"."""
    try:
        proc = subprocess.run(list(cmd), capture_output=True, text=True,
                              stdin=subprocess.DEVNULL, check=False)
    except OSError:
        return "not found"
    lines = (proc.stdout or proc.stderr).splitlines()
    return lines[0].strip() if lines else "not found"


@contextmanager
def recorded_commands() -> Iterator[list[str]]:
    """Inside the ``with`` block, the command line of every ``run`` is appended to the list."""
    log: list[str] = []
    _command_logs.append(log)
    try:
        yield log
    finally:
        _command_logs.remove(log)


def run(cmd: Sequence[str | os.PathLike[str]], *, timeout: float | None = None,
        env: dict[str, str] | None = None, check: bool = True) -> subprocess.CompletedProcess[str]:
    """Run a command with stdin closed; raise FirmwareError with its output on failure."""
    args = [str(c) for c in cmd]
    for log in _command_logs:
        log.append(" ".join(args))
    try:
        proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout,
                              env=env, stdin=subprocess.DEVNULL, check=False)
    except subprocess.TimeoutExpired as exc:
        raise FirmwareError(f"timed out after {timeout} s: {' '.join(args)}") from exc
    if check and proc.returncode != 0:
        raise FirmwareError(f"exit {proc.returncode}: {' '.join(args)}\n{proc.stdout}{proc.stderr}")
    return proc


# ------------------------------------------------------------------ cross-compile

def harness_defines(name: str) -> list[str]:
    """Macros that point the harness (``pil_main.c``, ``footprint_main.c``) at controller ``name``."""
    return [f'PIL_HEADER="{name}.h"', f"PIL_PREFIX={name}", f"PIL_N={name.upper()}_N"]


def sensor_defines(header: Path, name: str) -> list[str]:
    """``PIL_MEAS`` and ``PIL_M`` when the controller's header declares ``_step_meas`` (sensors:), else none."""
    text = Path(header).read_text(encoding="utf-8")
    return ["PIL_MEAS", f"PIL_M={name.upper()}_M"] if f"#define {name.upper()}_M " in text else []


def compile_object(source: Path, out_dir: Path | None = None, *,
                   include_dirs: Sequence[Path] = (), defines: Sequence[str] = (),
                   extra_flags: Sequence[str] = (), flags: Sequence[str] = TARGET_FLAGS) -> Path:
    """Cross-compile ``source`` for Cortex-M4F, by default with TARGET_FLAGS (warnings are errors).

    Returns the object path; with TARGET_FLAGS gcc writes the ``.su`` stack-usage file
    next to it. The source's own directory is on the include path.
    """
    source = Path(source)
    out_dir = Path(out_dir) if out_dir is not None else source.parent
    out_dir.mkdir(parents=True, exist_ok=True)
    obj = out_dir / (source.stem + ".o")
    incs = [f"-I{d}" for d in (source.parent, *include_dirs)]
    run(["arm-none-eabi-gcc", *flags, *extra_flags, *incs,
         *(f"-D{d}" for d in defines), "-c", source, "-o", obj])
    return obj
