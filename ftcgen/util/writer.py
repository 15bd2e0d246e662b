"""Write output files all-or-nothing: stage every file, then rename them into place.

What a run promises (docs/cli.md, "Nothing half-written" and "Limits"):

* Only a regular file, or nothing, is ever replaced: a directory, FIFO, device or
  symbolic link at a target is refused (``os.lstat``) before anything is written.
* Nothing is left behind by a failed run: every temporary file is registered before
  it is created and removed on any exception, on SIGINT, SIGTERM and SIGHUP (handlers are
  installed while writing, the previous ones restored after); directories the run
  created are removed again, so a failed run creates no directory.
* Files that existed are kept until every new file is staged; each is then swapped
  in with ``os.replace`` (atomic on POSIX), its old version kept as a hard link, so a
  failure during the renames puts every old file back. What remains non-atomic:
  between the first and the last rename another process can see some files new and
  some old, and a SIGKILL or power loss in that window leaves it so (with ``.*.bak``
  links of the old versions beside them); a target that changes between the check
  and the rename (another process) is not detected.
* New files get mode 0666 minus the umask (0644 under umask 022), like any tool's output.
"""

from __future__ import annotations

import errno
import os
import secrets
import signal
import stat
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import ContextManager, Iterator, Mapping

from ftcgen.errors import InputError

# What a run turns into Interrupted: Ctrl-C, kill, and the terminal closing under it.
HANDLED_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupted(KeyboardInterrupt):
    """SIGINT, SIGTERM or SIGHUP arrived; ``signum`` says which (the CLI exits 128 + signum)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


@contextmanager
def signals_to(handler: object) -> Iterator[None]:
    """The handled signals (:data:`HANDLED_SIGNALS`) go to ``handler`` inside; the previous ones are restored after."""
    previous = {}
    try:
        for sig in HANDLED_SIGNALS:
            previous[sig] = signal.signal(sig, handler)  # type: ignore[arg-type]
    except ValueError:  # not the main thread: signals cannot be handled here
        pass
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


class _RaiseOnce:
    """The handler of :func:`signals_raise`: the first signal raises :class:`Interrupted`, later ones are ignored.

    A second Ctrl-C (or a SIGTERM after it) would otherwise land in the code that is
    already unwinding for the first one (removing temporary files, printing its line)
    and end the process with a traceback instead of the promised line.
    """

    def __init__(self) -> None:
        self.armed = True
        self.depth = 0  # nested signals_raise: only the outermost arms it again
        self.fired: int | None = None  # the signal raised: see :func:`signal_fired`

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        if self.armed:
            self.armed = False
            self.fired = signum
            raise Interrupted(signum)


_RAISE = _RaiseOnce()


def signal_fired() -> int | None:
    """The signal :func:`signals_raise` raised as :class:`Interrupted` in this run, or None.

    The exception does not always arrive as itself: raised while C code imports a module
    (NumPy's extension modules do, through ``PyCapsule_Import``) it comes out as an
    ``ImportError``. Whatever then reaches the top, the run was interrupted.
    """
    return _RAISE.fired


def disarm_signals() -> None:
    """From now on, inside :func:`signals_raise`, the handled signals are ignored (the outcome is decided)."""
    _RAISE.armed = False


class SignalRecord:
    """A handler for :func:`signals_to` that only records the signal; the loop acts on it between results.

    An exception raised from a handler can land in a callback that swallows it (dask runs
    some from the garbage collector), and the interrupt would be lost; a record is polled.
    """

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum: int, frame: object) -> None:
        if self.signum is None:
            self.signum = signum  # the first one names the interruption
        disarm_signals()  # the run stops and writes what finished; a further signal must not abort that


@contextmanager
def signals_raise(for_process: bool = False) -> Iterator[None]:
    """Inside: the first handled signal (SIGINT, SIGTERM, SIGHUP) raises :class:`Interrupted` (so ``finally`` blocks run), later ones
    are ignored; the previous handlers are restored after.

    ``for_process``: the command line's own run. Nothing is restored after: the signals
    stay ignored until the process exits, because the interpreter's handlers would end
    it with a traceback (SIGINT) or with no line at all (SIGTERM) after the outcome and
    its line are decided.
    """
    if _RAISE.depth == 0:
        _RAISE.armed, _RAISE.fired = True, None
    _RAISE.depth += 1
    try:
        if not for_process:
            with signals_to(_RAISE):
                yield
            return
        for sig in HANDLED_SIGNALS:
            signal.signal(sig, _RAISE)
        try:
            yield
        finally:
            _RAISE.armed = False
            for sig in HANDLED_SIGNALS:
                signal.signal(sig, signal.SIG_IGN)
    finally:
        _RAISE.depth -= 1


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISLNK, "a symbolic link"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a device"), (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def check_target(target: Path, flag: str) -> None:
    """Refuse an output path that could not be written, before any work: see the module notes.

    ``target`` must be absent or a regular file (not a symlink), and its directory must
    exist (a symlink to a directory is fine) and be writable.
    """
    try:
        mode = os.lstat(target).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise InputError(flag, f"cannot write {target}: {exc.strerror}") from None
    if mode is not None and not stat.S_ISREG(mode):
        raise InputError(flag, f"{target} is {_kind(mode)}; only a regular file is ever replaced")
    parent = target.parent
    if not parent.is_dir():
        raise InputError(flag, f"directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(flag, f"cannot write into {parent}: permission denied or read-only")


def check_directory(directory: Path, flag: str) -> None:
    """An output directory: absent (created by the write) or a directory; its nearest existing ancestor a directory."""
    probe = directory
    while True:
        try:
            mode = os.stat(probe).st_mode
        except FileNotFoundError:
            if probe.parent == probe:
                break
            probe = probe.parent
            continue
        except OSError as exc:
            raise InputError(flag, f"cannot use {probe}: {exc.strerror}") from None
        if not stat.S_ISDIR(mode):
            raise InputError(flag, f"{probe} is {_kind(mode) if not stat.S_ISREG(mode) else 'a file'}, not a directory")
        if not os.access(probe, os.W_OK | os.X_OK):
            raise InputError(flag, f"cannot write into {probe}: permission denied or read-only")
        break


def write_files(directory: Path, files: Mapping[str, str | bytes], flag: str = "-o") -> list[Path]:
    """Write every file of ``files`` into ``directory`` (created if absent); all or nothing."""
    return commit_files({directory / name: text for name, text in files.items()}, flag)


def commit_files(files: Mapping[Path, str | bytes], flag: str = "-o") -> list[Path]:
    """Write every ``path: text`` of ``files`` as one transaction (see the module notes)."""
    targets = list(files)
    for target in targets:
        check_directory(target.parent, flag)
        check_target_kind(target, flag)
    txn = _Transaction(flag)
    with signals_raise():
        try:
            for target in targets:
                txn.make_dirs(target.parent)
            for target, text in files.items():
                txn.stage(target, text)
            txn.swap_all()
        except BaseException as exc:
            txn.roll_back()
            if isinstance(exc, OSError):
                where = txn.current if txn.current is not None else exc.filename
                raise InputError(flag, f"cannot write {where}: {exc.strerror or exc}; nothing was changed") from None
            raise
    with _signals_ignored():  # committed: only the links to the old versions are left to remove
        txn.forget_backups()
    return targets


def check_target_kind(target: Path, flag: str) -> None:
    try:
        mode = os.lstat(target).st_mode
    except FileNotFoundError:
        return
    except NotADirectoryError:
        raise InputError(flag, f"cannot write {target}: a parent is not a directory") from None
    if not stat.S_ISREG(mode):
        raise InputError(flag, f"{target} is {_kind(mode)}; only a regular file is ever replaced")


class _Transaction:
    """The temporary files, backups and directories of one write, and how to undo them."""

    def __init__(self, flag: str) -> None:
        self.flag = flag
        self.current: Path | None = None  # the directory or target being worked on, for the message
        self.created_dirs: list[Path] = []
        self.staged: list[tuple[Path, Path]] = []  # (temporary, target)
        self.swapped: list[tuple[Path, Path | None]] = []  # (target, backup of the old file or None)
        self.backups: list[Path] = []

    def make_dirs(self, directory: Path) -> None:
        missing = []
        probe = directory
        while not probe.exists():
            missing.append(probe)
            probe = probe.parent
        for d in reversed(missing):
            self.current = d
            self.created_dirs.append(d)  # registered first: a signal between the two still removes it
            try:
                os.mkdir(d)
            except FileExistsError:
                self.created_dirs.pop()

    def _fresh(self, target: Path, tag: str) -> Path:
        return target.with_name(f".{target.name}.{secrets.token_hex(4)}.{tag}")

    def stage(self, target: Path, text: str | bytes) -> None:
        tmp = self._fresh(target, "tmp")
        self.current = target
        self.staged.append((tmp, target))  # registered before it exists
        data = text.encode("utf-8") if isinstance(text, str) else text
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o666)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)

    def swap_all(self) -> None:
        for tmp, target in self.staged:
            self.current = target
            check_target_kind(target, self.flag)  # still a regular file or nothing
            backup = None
            if target.exists():
                backup = self._fresh(target, "bak")
                self.backups.append(backup)
                try:
                    os.link(target, backup)
                except OSError as exc:
                    if exc.errno not in (errno.EPERM, errno.EXDEV, errno.EMLINK, errno.ENOTSUP, errno.EOPNOTSUPP):
                        raise
                    _copy(target, backup)
            self.swapped.append((target, backup))  # registered before the rename: undo restores or removes
            os.replace(tmp, target)
        self.staged = []

    def roll_back(self) -> None:
        """Undo everything, ignoring what is already gone; safe to interrupt only by SIGKILL."""
        with _signals_ignored():
            for target, backup in reversed(self.swapped):
                try:
                    if backup is not None:
                        os.replace(backup, target)
                    else:
                        os.unlink(target)
                except OSError:
                    pass
            for path in [tmp for tmp, _ in self.staged] + self.backups:
                try:
                    os.unlink(path)
                except OSError:
                    pass
            for d in reversed(self.created_dirs):
                try:
                    os.rmdir(d)
                except OSError:
                    pass

    def forget_backups(self) -> None:
        for backup in self.backups:
            try:
                os.unlink(backup)
            except OSError:
                pass


def _signals_ignored() -> ContextManager[None]:
    """Inside: the handled signals are ignored (undoing a write must not itself be interrupted)."""
    return signals_to(signal.SIG_IGN)


def _copy(source: Path, backup: Path) -> None:
    data = source.read_bytes()
    fd = os.open(backup, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        os.write(fd, data)
    finally:
        os.close(fd)


def write_scratch(directory: Path, files: Mapping[str, str | bytes]) -> list[Path]:
    """Write ``files`` into a build directory the caller owns (a compiler's scratch, created if absent).

    Each file is written to a temporary beside it and renamed into place, so a reader
    (a compiler, another worker) never sees half a file. Unlike :func:`commit_files` there
    is no transaction and no signal handling: the directory is throw-away, and the bench
    writes here inside runs whose own signal handlers must stay in place.
    """
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in files.items():
        target = directory / name
        tmp = target.with_name(f".{target.name}.{secrets.token_hex(4)}.tmp")
        try:
            tmp.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
            os.replace(tmp, target)
        finally:
            tmp.unlink(missing_ok=True)
        written.append(target)
    return written
