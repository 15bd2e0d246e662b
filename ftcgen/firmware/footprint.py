"""Static footprint on Cortex-M4F: section sizes, stack per function and per call chain,
the external symbols an object needs, ``sizeof`` on the target and the flash a linked
program spends per input file.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Container, Sequence

from ftcgen.firmware.toolchain import (CPU_FLAGS, FIRMWARE_DIR, HARNESS_FLAGS, LINK_FLAGS,
                                       LINKER_SCRIPT, FirmwareError, compile_object,
                                       harness_defines, newlib_libm, run, sensor_defines)

FOOTPRINT_SOURCES = ("startup.c", "semihost.c", "footprint_main.c")
# Soft-float and other helpers follow the libgcc naming scheme.
SOFT_FLOAT = re.compile(r"__aeabi_\w+"
                        r"|__(add|sub|mul|div|neg|cmp|eq|ne|lt|le|gt|ge|unord|float|fix|extend|trunc)\w*[sd]f\d?")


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
    out = run(["arm-none-eabi-size", "-B", path]).stdout.splitlines()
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
    out = run(["arm-none-eabi-nm", "-u", "--format=posix", obj]).stdout
    return sorted(line.split()[0] for line in out.splitlines() if line.strip())


def defined_symbols(path: Path, kinds: str = "Tt") -> set[str]:
    """Symbols an object or archive defines whose nm type is one of ``kinds`` (default: code)."""
    out = run(["arm-none-eabi-nm", "--defined-only", "--format=posix", path], check=False).stdout
    return {parts[0] for parts in (line.split() for line in out.splitlines())
            if len(parts) >= 2 and parts[1] in kinds}


def symbol_origin(func: str, own: Container[str]) -> str:
    """controller (in ``own``) | libgcc | libm, by name: libgcc helpers follow its naming scheme."""
    if func in own:
        return "controller"
    return "libgcc" if SOFT_FLOAT.fullmatch(func) else "libm"


def resource_report(obj: Path) -> ResourceReport:
    """Sizes, per-function stack (from the sibling ``.su``) and external symbols of ``obj``."""
    obj = Path(obj)
    text, data, bss = section_sizes(obj)
    su = obj.with_suffix(".su")
    frames = stack_usage(su) if su.exists() else {}
    libm = newlib_libm()
    libm_defs = defined_symbols(libm, "TtWV") if libm is not None else set()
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
    run(["arm-none-eabi-gcc", *CPU_FLAGS, "-O2", "-std=c99", f"-I{header.parent}",
         "-c", work, "-o", obj])
    sizes = {}
    for line in run(["arm-none-eabi-nm", "-S", "--format=posix", obj]).stdout.splitlines():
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
    objs = [compile_object(firmware_dir / src, out_dir, include_dirs=[header_dir],
                           defines=[*harness_defines(name), *sensor_defines(Path(header_dir) / f"{name}.h", name)],
                           flags=HARNESS_FLAGS)
            for src in FOOTPRINT_SOURCES]
    run(["arm-none-eabi-gcc", *CPU_FLAGS, *objs, controller_obj, "-T", firmware_dir / LINKER_SCRIPT,
         *LINK_FLAGS, f"-Wl,-Map={mapf}", "-lm", "-o", elf])
    return map_sizes(mapf)
