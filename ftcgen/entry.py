"""The process entry point (the ``ftcgen`` console script, ``python -m ftcgen``): signals are caught first.

Importing the command line takes a tenth of a second or more (argparse, the error
module, the writer); until now a SIGINT in that time was Python's (a traceback) and a
SIGTERM killed the process without a word. Here they (and SIGHUP) are caught before anything else of
ftcgen is imported: the first one ends the start-up with ``ftcgen: interrupted (SIG…)``
and 128 + its number, later ones are ignored. Once the command line runs, its own
handlers (``cli.main``) take over. What remains uncovered is the interpreter's own
start-up, before any module of ftcgen runs (docs/cli.md, "Signals").
"""

# Only the C signal module: ``signal`` imports enum first, and every millisecond before
# the handlers are installed is one in which a signal gets Python's default action.
import _signal
import sys

_NAMES = {_signal.SIGINT: "SIGINT", _signal.SIGTERM: "SIGTERM", _signal.SIGHUP: "SIGHUP"}


class EarlyInterrupt(KeyboardInterrupt):
    """SIGINT, SIGTERM or SIGHUP during start-up; ``signum`` says which (as ``writer.Interrupted`` does later)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


_armed = [True]  # the first signal decides; a second one must not interrupt the line of the first
# The signal that was raised, kept: C code that imports (NumPy's, through PyCapsule_Import) turns
# the exception into an ImportError, and that must still be the interruption, not a defect.
_fired: list[int] = []


def _raise_once(signum: int, frame: object) -> None:
    if _armed:
        _armed.clear()
        _fired.append(signum)
        raise EarlyInterrupt(signum)


def main() -> int:
    """Install the handlers, then import and run the command line; its exit code."""
    for sig in _NAMES:
        _signal.signal(sig, _raise_once)
    try:
        from ftcgen.cli import main as run

        return run()
    except BaseException as exc:  # before the command line had its own handlers
        if not _fired and not isinstance(exc, KeyboardInterrupt):
            raise
        for sig in _NAMES:  # the interpreter's exit must not meet a further signal with Python's handlers
            _signal.signal(sig, _signal.SIG_IGN)
        signum = _fired[0] if _fired else getattr(exc, "signum", _signal.SIGINT)
        _say(f"ftcgen: interrupted ({_NAMES.get(signum, 'SIGINT')})")
        return 128 + signum


def _say(line: str) -> None:
    if sys.stderr is None:  # started with descriptor 2 closed
        return
    try:
        print(line, file=sys.stderr)
        sys.stderr.flush()
    except (OSError, ValueError):  # a closed or broken stderr: the exit code still tells
        pass


if __name__ == "__main__":
    sys.exit(main())
