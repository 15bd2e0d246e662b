"""Cortex-M4F build, resource report and processor-in-the-loop (PIL) runs in QEMU.

The bare-metal harness lives in ``firmware/`` at the repository root (override with
``FTCGEN_FIRMWARE_DIR``). A PIL run writes ``pil_data.h`` from a NumPy array of
measured states, links it with ``firmware/pil_main.c`` and the controller, runs the
ELF on ``qemu-system-arm -M mps2-an386`` and parses the bit-exact results back.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from ftcgen.codegen.resources import firmware_dir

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
APT_PACKAGES = ("gcc-arm-none-eabi", NEWLIB_PACKAGE, "qemu-system-arm", "cppcheck")
# Host tools the firmware tests also use (fuzzing, CMake/Make integration); package = tool name.
HOST_TOOLS = ("gcc", "make", "cmake")
CHECK_TOOLS = (*TOOL_PACKAGES, *HOST_TOOLS)

CPU_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
WARN_FLAGS = (
    "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wconversion",
    "-Wdouble-promotion", "-Wshadow", "-Wstrict-prototypes", "-Wmissing-prototypes",
)
STRICT_FLAGS = CPU_FLAGS + ("-O2",) + WARN_FLAGS + ("-fstack-usage",)
LINK_FLAGS = ("-nostartfiles", "--specs=nano.specs", "-Wl,--gc-sections")
QEMU_MACHINE = ("-M", "mps2-an386", "-nographic", "-semihosting")
HARNESS_SOURCES = ("startup.c", "semihost.c", "pil_main.c")
FOOTPRINT_SOURCES = ("startup.c", "semihost.c", "footprint_main.c")
SANITIZE_FLAGS = ("-fsanitize=address,undefined", "-fsanitize=float-cast-overflow",
                  "-fno-sanitize-recover=all", "-fno-omit-frame-pointer")
LINKER_SCRIPT = "mps2_an386.ld"

_apt_updated = False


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


def have_newlib() -> bool:
    """True when newlib's hard-float Cortex-M4 libm.a is visible to arm-none-eabi-gcc."""
    gcc = shutil.which("arm-none-eabi-gcc")
    if gcc is None:
        return False
    out = subprocess.run([gcc, *CPU_FLAGS, "-print-file-name=libm.a"],
                         capture_output=True, text=True, check=False).stdout.strip()
    # gcc echoes the bare name back when it cannot find the file.
    return os.path.isabs(out) and os.path.exists(out)


def missing_packages(tools: Iterable[str] = TOOL_PACKAGES, newlib: bool = True) -> list[str]:
    """Debian packages to install so that ``tools`` (and newlib, if asked) are available."""
    missing = {TOOL_PACKAGES.get(name, name) for name, path in find_tools(tools).items()
               if path is None}
    if newlib and not have_newlib():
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
        _run([*prefix, "apt-get", "update"], env=env)
        _apt_updated = True
    _run([*prefix, "apt-get", "install", "-y", *wanted], env=env)
    return wanted


def qemu_version() -> tuple[int, int]:
    """(major, minor) of qemu-system-arm."""
    out = _run(["qemu-system-arm", "--version"]).stdout
    m = re.search(r"version (\d+)\.(\d+)", out)
    if m is None:
        raise FirmwareError(f"cannot parse qemu version from: {out!r}")
    return int(m.group(1)), int(m.group(2))


def _run(cmd: Sequence[str | os.PathLike[str]], *, timeout: float | None = None,
         env: dict[str, str] | None = None, check: bool = True) -> subprocess.CompletedProcess[str]:
    """Run a command with stdin closed; raise FirmwareError with its output on failure."""
    args = [str(c) for c in cmd]
    try:
        proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout,
                              env=env, stdin=subprocess.DEVNULL, check=False)
    except subprocess.TimeoutExpired as exc:
        raise FirmwareError(f"timed out after {timeout} s: {' '.join(args)}") from exc
    if check and proc.returncode != 0:
        raise FirmwareError(f"exit {proc.returncode}: {' '.join(args)}\n{proc.stdout}{proc.stderr}")
    return proc


# ------------------------------------------------------------------ cross-compile

def compile_object(source: Path, out_dir: Path | None = None, *,
                   include_dirs: Sequence[Path] = (), defines: Sequence[str] = (),
                   extra_flags: Sequence[str] = ()) -> Path:
    """Cross-compile ``source`` for Cortex-M4F with STRICT_FLAGS (warnings are errors).

    Returns the object path; gcc writes the ``.su`` stack-usage file next to it.
    The source's own directory is on the include path.
    """
    source = Path(source)
    out_dir = Path(out_dir) if out_dir is not None else source.parent
    out_dir.mkdir(parents=True, exist_ok=True)
    obj = out_dir / (source.stem + ".o")
    incs = [f"-I{d}" for d in (source.parent, *include_dirs)]
    _run(["arm-none-eabi-gcc", *STRICT_FLAGS, *extra_flags, *incs,
          *(f"-D{d}" for d in defines), "-c", source, "-o", obj])
    return obj


def run_cppcheck(source: Path, include_dirs: Sequence[Path] = ()) -> list[str]:
    """cppcheck (C99, warning/style/portability/performance); returns its findings."""
    source = Path(source)
    proc = _run(["cppcheck", "--std=c99", "--enable=warning,style,portability,performance",
                 "--quiet", "--template={file}:{line}: {severity}: {message} [{id}]",
                 *(f"-I{d}" for d in (source.parent, *include_dirs)), source], check=False)
    return [line for line in proc.stderr.splitlines() if line.strip()]


# ---------------------------------------------------------------- resource report

@dataclass
class ResourceReport:
    """Static footprint of one object file."""

    text: int
    data: int
    bss: int
    stack: dict[str, int] = field(default_factory=dict)       # own frame per function, bytes
    stack_kind: dict[str, str] = field(default_factory=dict)  # static | dynamic | bounded
    libm: list[str] = field(default_factory=list)             # undefined symbols libm provides
    runtime: list[str] = field(default_factory=list)          # libgcc helpers (__aeabi_* ...)
    other: list[str] = field(default_factory=list)            # anything else it needs

    @property
    def max_stack(self) -> int:
        """Largest single frame. Frames of callees (and of libm) are not added up."""
        return max(self.stack.values(), default=0)

    def format(self) -> str:
        """Human-readable multi-line summary."""
        lines = [f"text {self.text} B, data {self.data} B, bss {self.bss} B",
                 f"largest stack frame {self.max_stack} B"]
        lines += [f"  {name}: {size} B ({self.stack_kind[name]})"
                  for name, size in sorted(self.stack.items(), key=lambda kv: -kv[1])]
        lines.append("libm: " + (", ".join(self.libm) or "none"))
        lines.append("runtime helpers: " + (", ".join(self.runtime) or "none"))
        if self.other:
            lines.append("other: " + ", ".join(self.other))
        return "\n".join(lines)


def section_sizes(path: Path) -> tuple[int, int, int]:
    """(text, data, bss) in bytes from ``arm-none-eabi-size`` (Berkeley format)."""
    out = _run(["arm-none-eabi-size", "-B", path]).stdout.splitlines()
    text, data, bss = (int(v) for v in out[1].split()[:3])
    return text, data, bss


def stack_usage(su_file: Path) -> dict[str, tuple[int, str]]:
    """Parse a gcc ``.su`` file: function -> (bytes, static|dynamic|bounded)."""
    result: dict[str, tuple[int, str]] = {}
    for line in Path(su_file).read_text().splitlines():
        location, size, kind = line.rsplit("\t", 2)
        result[location.rsplit(":", 1)[-1]] = (int(size), kind.strip())
    return result


def undefined_symbols(obj: Path) -> list[str]:
    """Undefined symbols of an object (what the linker must pull in)."""
    out = _run(["arm-none-eabi-nm", "-u", "--format=posix", obj]).stdout
    return sorted(line.split()[0] for line in out.splitlines() if line.strip())


def _libm_symbols() -> set[str]:
    """Symbols defined by newlib's hard-float Cortex-M4 libm.a."""
    libm = _run(["arm-none-eabi-gcc", *CPU_FLAGS, "-print-file-name=libm.a"]).stdout.strip()
    out = _run(["arm-none-eabi-nm", "--defined-only", "--format=posix", libm], check=False).stdout
    return {parts[0] for parts in (line.split() for line in out.splitlines())
            if len(parts) >= 2 and parts[1] in "TtWV"}


def resource_report(obj: Path) -> ResourceReport:
    """Sizes, per-function stack (from the sibling ``.su``) and external symbols of ``obj``."""
    obj = Path(obj)
    text, data, bss = section_sizes(obj)
    su = obj.with_suffix(".su")
    frames = stack_usage(su) if su.exists() else {}
    libm_defs = _libm_symbols()
    report = ResourceReport(text, data, bss,
                            stack={k: v[0] for k, v in frames.items()},
                            stack_kind={k: v[1] for k, v in frames.items()})
    for sym in undefined_symbols(obj):
        if sym in libm_defs:
            report.libm.append(sym)
        elif sym.startswith("__"):
            report.runtime.append(sym)
        else:
            report.other.append(sym)
    return report


# ----------------------------------------------------------------------- PIL data

def c_literal(value: float, single: bool) -> str:
    """Exact C literal for a float/double value (hex float; builtins for inf/nan)."""
    suffix = "f" if single else ""
    v = float(value)
    if np.isnan(v):
        lit = f"__builtin_nan{suffix}(\"\")"
    elif np.isinf(v):
        lit = f"__builtin_inf{suffix}()"
    else:
        mantissa, exponent = v.hex().split("p")
        return mantissa.rstrip("0").rstrip(".") + "p" + exponent + suffix
    return ("-" if np.signbit(v) else "") + lit


def _c_array(name: str, rows: np.ndarray, single: bool) -> str:
    body = ",\n".join("    {" + ", ".join(c_literal(v, single) for v in row) + "}" for row in rows)
    return f"static const pil_real {name}[PIL_TICKS][{rows.shape[1]}] = {{\n{body}\n}};\n"


def pil_data_text(x: np.ndarray, r: np.ndarray | None = None,
                  start_tick: int | None = None) -> str:
    """Contents of ``pil_data.h`` for states ``x`` (ticks, n) and optional refs ``r`` (ticks, n+1).

    dtype float32 means the controller's ``_real`` is float, float64 means double.
    NaN payloads are not preserved (all NaNs become the default quiet NaN).
    """
    x = np.asarray(x)
    if x.ndim != 2 or x.shape[0] < 1 or x.dtype not in (np.float32, np.float64):
        raise ValueError("x must be a non-empty (ticks, n) float32 or float64 array")
    single = x.dtype == np.float32
    parts = ["/* Generated by ftcgen.firmware: PIL input data. */\n",
             f"#define PIL_TICKS {x.shape[0]}\n",
             f"#define PIL_DATA_N {x.shape[1]}\n",
             f"#define PIL_REAL_SIZE {x.dtype.itemsize}\n"]
    if start_tick is not None:
        parts.append(f"#define PIL_START_TICK {int(start_tick)}ull\n")
    parts.append(_c_array("pil_x", x, single))
    if r is not None:
        r = np.asarray(r)
        if r.dtype != x.dtype or r.shape != (x.shape[0], x.shape[1] + 1):
            raise ValueError(f"r must be {x.dtype} of shape {(x.shape[0], x.shape[1] + 1)}")
        parts.append("#define PIL_HAVE_REF 1\n")
        parts.append(_c_array("pil_r", r, single))
    return "".join(parts)


def write_pil_data(path: Path, x: np.ndarray, r: np.ndarray | None = None,
                   start_tick: int | None = None) -> Path:
    """Write ``pil_data.h`` (see ``pil_data_text``) and return its path."""
    path = Path(path)
    path.write_text(pil_data_text(x, r, start_tick))
    return path


# ------------------------------------------------------------------ PIL build/run

@dataclass
class PilResult:
    """Per-tick outputs of a PIL run: return codes and u, bit-exact."""

    codes: np.ndarray  # int, shape (ticks,)
    u: np.ndarray      # float32 or float64, shape (ticks,)
    stack_peak: int | None = None  # bytes below main's SP used by one step (PIL_STACK_PROBE)


def _harness_defines(name: str) -> list[str]:
    return [f'PIL_HEADER="{name}.h"', f"PIL_PREFIX={name}", f"PIL_N={name.upper()}_N"]


def build_pil(controller_c: Path, name: str, data_header: Path, out_dir: Path, *,
              firmware_dir: Path = FIRMWARE_DIR, defines: Sequence[str] = ()) -> Path:
    """Link harness + controller + ``data_header`` into ``out_dir/<name>_pil.elf``.

    The controller is compiled by ``compile_object`` (strict flags, ``.su``); its
    header ``<name>.h`` must sit next to ``controller_c``. Returns the ELF path.
    """
    out_dir = Path(out_dir)
    controller_c, data_header = Path(controller_c), Path(data_header)
    if data_header.name != "pil_data.h":
        raise ValueError("data_header must be named pil_data.h")
    obj = compile_object(controller_c, out_dir)
    elf = out_dir / f"{name}_pil.elf"
    _run(["arm-none-eabi-gcc", *CPU_FLAGS, "-O2", *WARN_FLAGS,
          *(f"-D{d}" for d in (*_harness_defines(name), *defines)),
          f"-I{data_header.parent}", f"-I{controller_c.parent}", f"-I{firmware_dir}",
          *(firmware_dir / s for s in HARNESS_SOURCES), obj,
          "-T", firmware_dir / LINKER_SCRIPT, *LINK_FLAGS, "-lm", "-o", elf])
    return elf


def build_host(controller_c: Path, name: str, data_header: Path, out_dir: Path, *,
               firmware_dir: Path = FIRMWARE_DIR, cc: str | None = None) -> Path:
    """Build the same harness natively (``-DPIL_HOST``: stdio instead of semihosting)."""
    out_dir = Path(out_dir)
    controller_c, data_header = Path(controller_c), Path(data_header)
    exe = out_dir / f"{name}_host"
    _run([cc or os.environ.get("CC", "gcc"), "-O2", *WARN_FLAGS, "-DPIL_HOST",
          *(f"-D{d}" for d in _harness_defines(name)),
          f"-I{data_header.parent}", f"-I{controller_c.parent}", f"-I{firmware_dir}",
          firmware_dir / "semihost.c", firmware_dir / "pil_main.c", controller_c,
          "-lm", "-o", exe])
    return exe


def qemu_command(elf: Path, *extra: str) -> list[str]:
    """Command line that runs ``elf`` on the mps2-an386 board with semihosting."""
    return ["qemu-system-arm", *QEMU_MACHINE, *extra, "-kernel", str(elf)]


def parse_pil_output(text: str, dtype: np.dtype | type) -> PilResult:
    """Parse the harness's ``T <k> <rc> <hexbits>`` lines between PIL BEGIN/END."""
    dtype = np.dtype(dtype)
    lines = text.splitlines()
    try:
        begin, end = lines.index("PIL BEGIN"), lines.index("PIL END")
    except ValueError as exc:
        raise FirmwareError(f"no complete PIL output in:\n{text}") from exc
    codes, bits = [], []
    for k, line in enumerate(lines[begin + 1:end]):
        tag, idx, rc, hexbits = line.split()
        if tag != "T" or int(idx) != k or len(hexbits) != 2 * dtype.itemsize:
            raise FirmwareError(f"bad PIL line {line!r} (expected tick {k}, {dtype})")
        codes.append(int(rc))
        bits.append(int(hexbits, 16))
    uint = np.uint32 if dtype.itemsize == 4 else np.uint64
    peak = None
    for line in lines[end + 1:]:
        if line.startswith("STACK "):
            peak = int(line.split()[1])
            if peak < 0:
                raise FirmwareError("stack probe region exhausted: the step used all of it")
    return PilResult(np.array(codes, dtype=int), np.array(bits, dtype=uint).view(dtype), peak)


def run_pil(elf: Path, dtype: np.dtype | type, *, timeout: float = 60.0) -> PilResult:
    """Run a PIL ELF in qemu; the program must exit 0 and print complete output."""
    proc = _run(qemu_command(Path(elf)), timeout=timeout)
    # QEMU 7.2 writes the semihosting console to stderr, other versions may use stdout.
    return parse_pil_output(proc.stdout + proc.stderr, dtype)


def run_host(exe: Path, dtype: np.dtype | type, *, timeout: float = 60.0) -> PilResult:
    """Run a ``build_host`` executable and parse its output."""
    return parse_pil_output(_run([exe], timeout=timeout).stdout, dtype)


def pil(controller_c: Path, name: str, x: np.ndarray, workdir: Path,
        r: np.ndarray | None = None, start_tick: int | None = None, *,
        host: bool = False, timeout: float = 60.0, defines: Sequence[str] = ()) -> PilResult:
    """One call: write data, build, run in qemu (or natively with ``host=True``).

    ``defines`` go to the target harness build only (e.g. ``PIL_STACK_PROBE``).
    """
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    x = np.asarray(x)
    data = write_pil_data(workdir / "pil_data.h", x, r, start_tick)
    if host:
        return run_host(build_host(controller_c, name, data, workdir), x.dtype, timeout=timeout)
    return run_pil(build_pil(controller_c, name, data, workdir, defines=defines), x.dtype,
                   timeout=timeout)


# ------------------------------------------------------------ instruction counts

MARK_BEGIN = "pil_mark_begin"
MARK_END = "pil_mark_end"


def _one_insn_flags() -> list[str]:
    """``-singlestep`` was deprecated in QEMU 8.1 for ``-accel tcg,one-insn-per-tb=on``."""
    return ["-accel", "tcg,one-insn-per-tb=on"] if qemu_version() >= (8, 1) else ["-singlestep"]


def trace_steps(elf: Path, log: Path, *, timeout: float = 300.0) -> list[Counter[str]]:
    """Executed instructions per function for every step call of a PIL ELF.

    QEMU runs one instruction per translation block without chaining, so each
    ``Trace`` line of ``-d exec`` is one executed instruction, tagged with its
    function. Lines between ``pil_mark_begin`` and ``pil_mark_end`` are the
    step call; the caller's own lines (argument set-up, the ``bl``) are dropped.
    """
    _run(qemu_command(Path(elf), *_one_insn_flags(), "-d", "exec,nochain", "-D", str(log)),
         timeout=timeout)
    steps: list[Counter[str]] = []
    current: Counter[str] | None = None
    caller: str | None = None
    with open(log, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if not line.startswith("Trace "):
                continue
            sym = line.rsplit("]", 1)[-1].strip()
            if sym == MARK_BEGIN:
                current, caller = Counter(), None
            elif sym == MARK_END:
                if current is not None:
                    steps.append(current)
                current = None
            elif current is not None:
                if caller is None:
                    caller = sym  # first line after the begin marker returns into the caller
                if sym != caller:
                    current[sym] += 1
    return steps


def count_instructions(elf: Path, log: Path, *, timeout: float = 300.0) -> list[int]:
    """Instructions executed inside the step function (and its callees), per tick."""
    return [sum(c.values()) for c in trace_steps(elf, log, timeout=timeout)]


# ------------------------------------------------------------- stack call graph

def call_graph_stack(ci_file: Path) -> tuple[dict[str, int], dict[str, list[str]]]:
    """Worst static stack of every function of a gcc ``-fcallgraph-info=su`` (.ci) file.

    Returns (function -> own frame plus the deepest chain of callees defined in the
    same file, function -> external functions reachable from it). External frames
    (libm, libgcc) are not known to gcc and count as zero here.
    """
    frames: dict[str, int | None] = {}
    names: dict[str, str] = {}
    edges: dict[str, list[str]] = {}
    text = Path(ci_file).read_text()
    for title, label in re.findall(r'node: \{ title: "([^"]+)" label: "([^"]+)"', text):
        names[title] = label.split("\\n", 1)[0]
        m = re.search(r"\\n(\d+) bytes", label)
        frames[title] = int(m.group(1)) if m else None
    for src, dst in re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
        edges.setdefault(src, []).append(dst)
    worst: dict[str, int] = {}
    ext: dict[str, set[str]] = {}

    def visit(node: str, path: tuple[str, ...]) -> None:
        if node in worst:
            return
        if node in path:
            raise FirmwareError(f"recursion through {names[node]} in {ci_file}")
        own, deepest, reach = frames.get(node) or 0, 0, set()
        for callee in edges.get(node, []):
            if frames.get(callee) is None:
                reach.add(names.get(callee, callee))
                continue
            visit(callee, path + (node,))
            deepest = max(deepest, worst[callee])
            reach |= ext[callee]
        worst[node], ext[node] = own + deepest, reach

    for node in frames:
        if frames[node] is not None:
            visit(node, ())
    return ({names[k]: v for k, v in worst.items()},
            {names[k]: sorted(v) for k, v in ext.items()})


# ----------------------------------------------------------- linked footprint

def target_sizeof(header: Path, types: Sequence[str]) -> dict[str, int]:
    """``sizeof`` of C types on the target, read from a compiled object's symbol sizes."""
    header = Path(header)
    src = "".join(f"const unsigned char sizeof_{i}[sizeof({t})] = {{0u}};\n"
                  for i, t in enumerate(types))
    work = header.parent / "sizeof_probe.c"
    work.write_text(f'#include "{header.name}"\n' + src)
    obj = work.with_suffix(".o")
    _run(["arm-none-eabi-gcc", *CPU_FLAGS, "-O2", "-std=c99", f"-I{header.parent}",
          "-c", work, "-o", obj])
    sizes = {}
    for line in _run(["arm-none-eabi-nm", "-S", "--format=posix", obj]).stdout.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[0].startswith("sizeof_"):
            sizes[types[int(parts[0][7:])]] = int(parts[3], 16)
    return sizes


def map_sizes(map_file: Path) -> Counter[str]:
    """Bytes of flash (.text, .rodata, .data image) per input file of a GNU ld map.

    Archive members are grouped by archive (``libm.a``, ``libgcc.a``, ``libc.a``),
    objects by file name. Discarded sections (--gc-sections) are not counted.
    """
    text = Path(map_file).read_text()
    text = text[text.find("Linker script and memory map"):]
    sizes: Counter[str] = Counter()
    pattern = re.compile(r"^ (\.(?:text|rodata|data)\S*)\s+0x[0-9a-f]+\s+0x([0-9a-f]+)\s+(\S+)$",
                         re.MULTILINE)
    # ld puts long section names on a line of their own: join them with the next line.
    for _, size, origin in pattern.findall(re.sub(r"^( \.\S+)\n\s+", r"\1 ", text,
                                                  flags=re.MULTILINE)):
        m = re.search(r"([^/]+\.a)\(", origin)
        sizes[m.group(1) if m else Path(origin).name] += int(size, 16)
    return sizes


def link_footprint(controller_obj: Path, header_dir: Path, name: str, out_dir: Path, *,
                   firmware_dir: Path = FIRMWARE_DIR) -> Counter[str]:
    """Link ``firmware/footprint_main.c`` (calls every entry point once) with the controller.

    ``header_dir`` holds ``<name>.h``.
    Returns flash bytes per input (see ``map_sizes``); the controller object is under
    its own file name, the harness under ``startup.o`` etc.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    elf, mapf = out_dir / f"{name}_footprint.elf", out_dir / f"{name}_footprint.map"
    objs = []
    for src in FOOTPRINT_SOURCES:
        obj = out_dir / (Path(src).stem + ".o")
        _run(["arm-none-eabi-gcc", *CPU_FLAGS, "-O2", *WARN_FLAGS,
              *(f"-D{d}" for d in _harness_defines(name)), f"-I{firmware_dir}",
              f"-I{header_dir}", "-c", firmware_dir / src, "-o", obj])
        objs.append(obj)
    _run(["arm-none-eabi-gcc", *CPU_FLAGS, *objs, controller_obj, "-T", firmware_dir / LINKER_SCRIPT,
          *LINK_FLAGS, f"-Wl,-Map={mapf}", "-lm", "-o", elf])
    return map_sizes(mapf)


# ------------------------------------------------------------ sanitised fuzzing

@dataclass
class FuzzResult:
    """Outcome of one ``firmware/fuzz_main.c`` run."""

    returncode: int
    counts: dict[str, int]  # calls, ok, eparam, einput, accepted
    failed: dict[str, int]  # contract check -> number of violations
    output: str             # stdout + stderr (sanitiser reports land on stderr)

    @property
    def clean(self) -> bool:
        return self.returncode == 0 and not self.failed and "runtime error" not in self.output \
            and "Sanitizer" not in self.output


def build_fuzz(controller_c: Path, name: str, real: str, out_dir: Path, *,
               firmware_dir: Path = FIRMWARE_DIR, cc: str | None = None) -> Path:
    """Build the fuzz driver with the controller under ASan + UBSan (host compiler)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    exe = out_dir / f"{name}_fuzz"
    _run([cc or os.environ.get("CC", "gcc"), "-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror",
          *SANITIZE_FLAGS, f'-DFUZZ_HEADER="{name}.h"', f"-DFUZZ_PREFIX={name}",
          f"-DFUZZ_NAME={name.upper()}", *(["-DFUZZ_FLOAT"] if real == "float" else []),
          f"-I{Path(controller_c).parent}", firmware_dir / "fuzz_main.c", controller_c,
          "-lm", "-o", exe])
    return exe


def run_fuzz(exe: Path, seed: int, iterations: int, *, timeout: float = 120.0) -> FuzzResult:
    """Run a ``build_fuzz`` executable; sanitiser findings abort it with a nonzero status."""
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    proc = _run([exe, str(seed), str(iterations)], timeout=timeout, env=env, check=False)
    out = proc.stdout + proc.stderr
    counts: dict[str, int] = {}
    failed: dict[str, int] = {}
    for line in proc.stdout.splitlines():
        if line.startswith("FUZZ "):
            counts = {k: int(v) for k, v in (kv.split("=") for kv in line.split()[1:])}
        elif line.startswith("FAILED "):
            _, check, count = line.split()
            failed[check] = int(count)
    return FuzzResult(proc.returncode, counts, failed, out)
