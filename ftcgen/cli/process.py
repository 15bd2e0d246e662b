"""The process around one command: its outcome as an exit code and one stderr line, signals, stdout.

Exit codes: 0 success, 1 a design check failed or a run diverged, 2 bad input, a missing
tool or an exhausted budget (one line on stderr: ``<file>: <key path>: <problem>``; one
such line per missing or unknown key, all of a file's at once),
3 an internal defect (one line too), 128 + signal number when interrupted (130, 143, 129), 141 quietly
when stdout is a pipe whose reader has gone. docs/cli.md has the table, the environment
(compiler, TMPDIR, encodings), failed stdout writes and when a signal is acted on.
"""

from __future__ import annotations

import errno
import os
import signal
import sys
import warnings
from dataclasses import dataclass
from typing import Any, Sequence, TextIO, cast

from ftcgen.cli.common import EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_INTERNAL, EXIT_OK, say as _say
from ftcgen.cli.parser import COMMANDS, HANDLERS, build_parser, unknown_options as _unknown_options
from ftcgen.util.writer import HANDLED_SIGNALS, Interrupted, disarm_signals, signal_fired, signals_raise
from ftcgen.errors import MAX_SOURCE_CHARS, CheckFailed, InputError, clean, reset_limits, resource_error, set_limit

_SIGNAL_EXITS = {128 + sig for sig in HANDLED_SIGNALS}


class OutputFailed(Exception):
    """A write to standard output failed (a full device, a closed pipe): told apart from the files' errors."""

    def __init__(self, exc: OSError) -> None:
        super().__init__(exc.errno, exc.strerror)
        self.errno, self.strerror = exc.errno, exc.strerror or str(exc)


class _Stdout:
    """``sys.stdout`` during a command: its failures raise :class:`OutputFailed`, unencodable text is escaped.

    An ASCII-only stdout (``PYTHONIOENCODING=ascii``, a unit "°") gets ``\\xb0`` as stderr
    does, rather than losing the run; a failed write is the run's error, not silence.
    """

    def __init__(self, stream: TextIO | None) -> None:
        self._stream = stream  # None when the process started with descriptor 1 closed (`>&-`)

    def write(self, text: str) -> int:
        if self._stream is None:
            raise OutputFailed(OSError(errno.EBADF, os.strerror(errno.EBADF)))
        try:
            try:
                return self._stream.write(text)
            except UnicodeEncodeError:  # nothing was written: TextIOWrapper encodes before it buffers
                encoding = getattr(self._stream, "encoding", None) or "ascii"
                return self._stream.write(text.encode(encoding, "backslashreplace").decode(encoding))
        except OSError as exc:
            raise OutputFailed(exc) from None

    def flush(self) -> None:
        if self._stream is None:
            return  # nothing can have been written
        try:
            self._stream.flush()
        except OSError as exc:
            raise OutputFailed(exc) from None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


@dataclass
class _Run:
    """What the outcome's line needs to know: the file and the command, once parsed."""

    source: str = ""
    command: str = "ftcgen"


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; every outcome is an exit code and, unless 0, exactly one line on stderr.

    Without ``argv`` this is the process itself (the console script, ``python -m ftcgen``):
    from the moment it starts to the exit, SIGINT, SIGTERM and SIGHUP give the promised line and
    128 + the signal, or, once the outcome is decided, are ignored (see docs/cli.md).
    """
    process = argv is None
    if process:  # the command line only writes files: a screen backend (or a misspelt one) is not for it
        os.environ["MPLBACKEND"] = "agg"
    args_list = list(sys.argv[1:] if argv is None else argv)
    if args_list and args_list[0] not in COMMANDS and not args_list[0].startswith("-"):
        args_list.insert(0, "generate")
    reset_limits()
    run, stdout = _Run(), cast("TextIO | None", sys.stdout)
    sys.stdout = _Stdout(stdout)  # type: ignore[assignment]
    try:
        return _guarded(args_list, run, stdout, process)
    finally:
        sys.stdout = stdout
        reset_limits()  # a --limit is this command's: an API call after main() in the same process has the defaults


def _guarded(args_list: list[str], run: _Run, stdout: TextIO | None, process: bool) -> int:
    """The command under ``signals_raise``: the one signal it acts on, wherever it lands, is the outcome."""
    try:
        with signals_raise(for_process=process):
            try:
                code, lines = _outcome(args_list, run)
                disarm_signals()  # decided: a signal from here on is ignored, not a traceback
                if not lines and code in _SIGNAL_EXITS:  # sweep, montecarlo: stopped by a signal, what finished written
                    lines = [_interrupted_line(run, code - 128)]
            except KeyboardInterrupt as exc:  # the one signal arrived after the command, before the decision
                code, lines = _interrupted(exc, run)
            for line in lines:
                _say(line)
            _settle(stdout, process)
        return code
    except KeyboardInterrupt as exc:  # in the instant between installing the handlers and the work
        code, lines = _interrupted(exc, run)
        if process:  # the interpreter's exit would put the default handlers back: no line, or a traceback
            for sig in HANDLED_SIGNALS:
                signal.signal(sig, signal.SIG_IGN)
        for line in lines:
            _say(line)
        return code


def _outcome(args_list: list[str], run: _Run) -> tuple[int, list[str]]:
    """The exit code of the command and its lines for stderr (none for 0)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # library warnings would break the one-line promise
            try:
                parser = build_parser()
                args = parser.parse_args(args_list)
            except InputError as exc:
                unknown = _unknown_options(parser, args_list)
                if "required" in str(exc) and unknown:
                    raise InputError("usage", f"unrecognized arguments: {' '.join(unknown)}") from None
                raise
            except SystemExit as exc:  # --help, --version: printed, then argparse exits
                sys.stdout.flush()
                return (exc.code if isinstance(exc.code, int) else EXIT_OK), []
            run.source, run.command = str(getattr(args, "file", "") or ""), args.command
            for item in getattr(args, "limit", None) or []:
                set_limit(item)
            code = HANDLERS[args.command](args)
            sys.stdout.flush()  # a full device or a closed pipe is this command's failure, not lost at exit
            return code, []
    except OutputFailed as exc:
        if exc.errno == errno.EPIPE:  # the reader is gone (`| head`): quiet, as a GNU tool killed by SIGPIPE
            return 128 + signal.SIGPIPE, []
        return EXIT_BAD_INPUT, [f"ftcgen: standard output: write failed: {exc.strerror}"]
    except CheckFailed as exc:
        return EXIT_CHECK_FAILED, [exc.at(run.source).line()]
    except InputError as exc:  # one line per problem: InputErrors collects every missing and unknown key
        return EXIT_BAD_INPUT, exc.at(run.source).lines() if run.source else [f"ftcgen: {line}" for line in exc.lines()]
    except KeyboardInterrupt as exc:
        return _interrupted(exc, run)
    except Exception as exc:
        fired = signal_fired()
        if fired is not None:  # the Interrupted came out as another exception (an ImportError from C code)
            return 128 + fired, [_interrupted_line(run, fired)]
        mapped = environment_error(exc, run.command)
        if mapped is not None:
            return EXIT_BAD_INPUT, [mapped.at(run.source).line() if run.source else f"ftcgen: {mapped.line()}"]
        return EXIT_INTERNAL, [f"ftcgen: internal error ({type(exc).__name__}: {clean(str(exc), 200)}); please report it"]


def _interrupted(exc: KeyboardInterrupt, run: _Run) -> tuple[int, list[str]]:
    # Interrupted, or entry.EarlyInterrupt when a signal lands while these handlers are being installed
    signum = exc.signum if isinstance(exc, Interrupted) else getattr(exc, "signum", signal.SIGINT)
    return 128 + signum, [_interrupted_line(run, signum)]


def _interrupted_line(run: _Run, signum: int) -> str:
    return f"{clean(run.source, MAX_SOURCE_CHARS) or 'ftcgen'}: interrupted ({signal.Signals(signum).name})"


def _settle(stdout: TextIO | None, process: bool) -> None:
    """After a failed stdout, the interpreter's own last flush must not fail again ("Exception ignored")."""
    if not process or stdout is None:
        return
    try:
        stdout.flush()
    except (OSError, ValueError):
        try:
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, stdout.fileno())
            os.close(null)
        except (OSError, ValueError):
            pass


def environment_error(exc: BaseException, command: str) -> InputError | None:
    """The one line of an exception the input or the machine caused, or None for a defect.

    A missing or failing tool (gcc, valgrind, the arm-none-eabi toolchain, qemu, cppcheck),
    an operating-system error (a missing file, no space, a read-only file system) and an
    exhausted resource (``errors.resource_error``) are not bugs of ftcgen.
    """
    mapped = resource_error(exc, command)
    if mapped is not None:
        return mapped
    try:
        from ftcgen.firmware.toolchain import FirmwareError, ToolMissing
    except ImportError:  # pragma: no cover - the package is whole
        FirmwareError = ToolMissing = ()  # type: ignore[misc,assignment]
    if isinstance(exc, ToolMissing):
        return InputError(command, f"needs {', '.join(exc.packages)}: apt-get install -y {' '.join(exc.packages)}")
    if isinstance(exc, FirmwareError):
        lines = str(exc).splitlines()
        return InputError(command, lines[0] if lines else type(exc).__name__)
    if isinstance(exc, ModuleNotFoundError) and exc.name and not exc.name.startswith("ftcgen"):
        return InputError(command, f"needs the Python package {exc.name.split('.')[0]} (pip install it)")
    if isinstance(exc, OSError):
        name = exc.filename if exc.filename is not None else ""
        if exc.errno == errno.ENOENT and name and os.sep not in str(name).lstrip("./"):
            return InputError(command, f"{name}: not found on PATH (is it installed?)")
        return InputError(command, f"{name}{': ' if name else ''}{exc.strerror or exc}")
    return None
