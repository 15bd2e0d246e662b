"""Whether the host C compiler can build the controller, asked once before a run that needs it.

A compiler that is blank, missing or failing, or one that cannot write its temporary
files (``TMPDIR`` on a full or read-only file system), is the machine's problem, not
ftcgen's: the command line reports it as bad environment (exit 2, one line) before any
work, instead of an internal error when the controller's C is first compiled. A C file
of one function is compiled with the flags the controller gets, in a temporary directory
as the real build does; what fails there would fail there.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import tempfile
from pathlib import Path

from ftcgen.util.cflags import STRICT_FLAGS

PROBE_C = "int ftcgen_probe(int x);\nint ftcgen_probe(int x) { return x + 1; }\n"
PROBE_SECONDS = 120  # a compiler that hangs on one line is not one to wait for


def compiler_argv() -> list[str]:
    """The compiler the controller is built with: ``CC`` split as a shell would (``ccache gcc``), else gcc."""
    return shlex.split(os.environ.get("CC", "gcc"))


def compiler_problem() -> str | None:
    """Why the controller's C could not be compiled here, in one line, or None when it can."""
    try:
        argv = compiler_argv()
    except ValueError as exc:  # an unbalanced quote
        return f"CC cannot be split into words: {exc}"
    if not argv:
        return "CC is set but empty: unset it (gcc is used) or name a C compiler"
    cc = argv[0]
    if shutil.which(cc) is None:
        return f"needs a C compiler: {cc} not found on PATH (apt-get install gcc, or set CC)"
    try:
        with tempfile.TemporaryDirectory(prefix="ftcgen-cc-") as tmp:
            source = Path(tmp) / "probe.c"
            source.write_text(PROBE_C, encoding="ascii")
            obj = Path(tmp) / "probe.o"
            done = subprocess.run([*argv, *STRICT_FLAGS, "-O2", "-c", str(source), "-o", str(obj)],
                                  capture_output=True, text=True, errors="replace", timeout=PROBE_SECONDS)
            # A "compiler" that exits 0 and writes nothing (CC=true, CC=echo) would only fail later,
            # when the module it did not build is loaded.
            wrote = obj.is_file() and obj.stat().st_size > 0
    except subprocess.TimeoutExpired:
        return f"the C compiler {cc} (CC) did not finish a one-line C file in {PROBE_SECONDS} s"
    except OSError as exc:  # the temporary directory itself: TMPDIR full or read-only
        return f"cannot write temporary files in {tempfile.gettempdir()} (TMPDIR): {exc.strerror or exc}"
    if done.returncode != 0:
        first = next((line.strip() for line in done.stderr.splitlines() if line.strip()),
                     f"exit status {done.returncode}, no message")
        return f"the C compiler {cc} (CC) fails on a one-line C file: {first}"
    if not wrote:
        return f"the C compiler {cc} (CC) exits 0 on a one-line C file but writes no object file"
    said = next((line.strip() for line in done.stderr.splitlines() if line.strip()), None)
    if said is not None:  # the file is warning-free: what it prints would flood every build's stderr
        return f"the C compiler {cc} (CC) prints messages on a warning-free one-line C file: {said}"
    return None
