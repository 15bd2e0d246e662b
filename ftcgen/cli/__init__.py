"""Command line: ``ftcgen FILE`` (= ``ftcgen generate FILE``), ``check``, ``simulate``, ``report``,
``sweep``, ``montecarlo``, ``design``, ``init``, ``schema``.

One module per subcommand (``add_parser(sub)`` builds its options, ``run(args)`` does it and
returns the exit code); :mod:`ftcgen.cli.parser` assembles them, :mod:`ftcgen.cli.common`
holds what they share, :mod:`ftcgen.cli.process` turns every outcome into an exit code and
one line (signals, a failed stdout). docs/cli.md is the user's side of it.
"""

from ftcgen.cli.common import EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_INTERNAL, EXIT_OK
from ftcgen.cli.parser import COMMANDS, build_parser
from ftcgen.cli.process import environment_error, main
from ftcgen.cli.report import _print_with_verdict  # noqa: F401 - tests call the text report's framing

__all__ = ["EXIT_BAD_INPUT", "EXIT_CHECK_FAILED", "EXIT_INTERNAL", "EXIT_OK", "COMMANDS", "build_parser",
           "environment_error", "main"]
