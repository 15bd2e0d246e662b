"""The strict warning set the generated C promises to compile cleanly under (any warning fails).

The one definition: the host bench (``ftcgen.sim.cbuild``), the Cortex-M4F build
(``ftcgen.firmware.toolchain``, with its CPU flags on top), the tests and the
Makefile's ``CFLAGS_STRICT`` (``python -m ftcgen.util.cflags`` prints it) all use it.
"""

from __future__ import annotations

STRICT_FLAGS = (
    "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wconversion",
    "-Wdouble-promotion", "-Wshadow", "-Wstrict-prototypes", "-Wmissing-prototypes",
)

if __name__ == "__main__":
    print(" ".join(STRICT_FLAGS))
