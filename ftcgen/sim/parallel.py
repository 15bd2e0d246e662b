"""Bounds on parallel runs: how many worker processes, which scheduler address, how long to wait for it.

A worker process costs a CPU core to be useful and about :data:`WORKER_BYTES` of memory
(an idle Dask worker with ftcgen, NumPy and a compiled batch module loaded is ~120 MB;
the margin covers the cffi build). ``--workers``/``--jobs`` beyond either are capped, with
one line on stderr: more processes than cores only add start-up and memory, never speed.

A remote scheduler is reached with a deadline on the whole exchange (TCP connect, Dask's
handshake, one ``identity`` request), because Dask's own connect waits for the
handshake without a timeout: a server that accepts and never answers would hang the run,
one that answers garbage raises whatever its bytes decode to (a 3 EiB frame length is a
MemoryError). Either is bad input at ``--scheduler``. After that first answer, every wait
on the scheduler (the client's start, compiling on the workers, the runs, gathering,
cancelling, closing) is watched by :class:`SchedulerWatch`: a scheduler that stops
answering, or trickles, is bad input too, within :data:`SILENT_S` + :data:`PROBE_S` +
:data:`PROBE_TIMEOUT_S` + :data:`CLOSE_S` seconds of its last answer.
"""

from __future__ import annotations

import asyncio
import ipaddress
import os
import re
import shutil
import signal
import sys
import tempfile
import threading
import time
from types import FrameType, TracebackType
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

from ftcgen.errors import InputError, shown

WORKER_BYTES = 256 * 2**20
CONNECT_S = 10.0  # connect + handshake + identity of a remote scheduler, in all
WORKERS_S = 15.0  # how long a scheduler without workers is given for one to join
PROBE_S = 2.0  # pause between two identity requests of the watch
PROBE_TIMEOUT_S = 5.0  # one identity request: connect, handshake, reply
SILENT_S = 20.0  # no answer for this long: the scheduler has stopped answering
CLOSE_S = 2.0  # closing the client of a scheduler that has stopped answering
ADDRESS_FORM = "expected local or tcp://HOST:PORT"
_LABEL = re.compile(r"[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?")


def usable_cores() -> int:
    """The CPUs this process may run on (its affinity mask, as taskset or a container's cpuset sets it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def available_memory() -> int | None:
    """Bytes of memory available to new processes without swapping (None: unknown here)."""
    try:
        import psutil  # a dependency of dask distributed, so present wherever workers start
    except ImportError:
        return _meminfo_available()
    try:
        return int(psutil.virtual_memory().available)
    except (OSError, RuntimeError, AttributeError):
        return _meminfo_available()


def _meminfo_available() -> int | None:
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def cap_workers(requested: int, option: str, work: int | None = None, say: bool = True,
                cores: int | None = None, memory: int | None = None) -> int:
    """``requested`` worker processes, no more than ``work`` (tasks to run), the usable cores or the memory.

    One line on stderr when the cores or the memory bind (``say``: the count was the user's);
    fewer workers than tasks is not worth a line. ``cores``/``memory``: for tests (default: this machine's).
    """
    if requested < 1:
        raise InputError(option, f"must be >= 1, got {requested}")
    wanted = max(1, min(requested, work)) if work is not None else requested
    cores = usable_cores() if cores is None else cores
    memory = available_memory() if memory is None else memory
    by_memory = max(1, memory // WORKER_BYTES) if memory is not None else wanted
    allowed = max(1, min(wanted, cores, by_memory))
    if allowed < wanted and say:
        reasons = [f"{cores} usable CPU core(s)"]
        if by_memory < wanted:
            reasons.append(f"memory for {by_memory} at {WORKER_BYTES // 2**20} MiB each")
        print(f"ftcgen: {option} {requested}: using {allowed} worker process(es) ({', '.join(reasons)})",
              file=sys.stderr)
    return allowed


def check_address(scheduler: str, option: str = "--scheduler") -> None:
    """``local`` or ``tcp://HOST:PORT`` (HOST a name, IPv4 or [IPv6]; PORT 1..65535), else bad input at ``option``."""
    if scheduler == "local":
        return
    if not scheduler.startswith("tcp://"):
        raise InputError(option, f"{ADDRESS_FORM}, got {shown(scheduler)}")
    rest = scheduler[len("tcp://"):]
    host, sep, port = rest.rpartition(":")
    if not sep:
        raise InputError(option, f"{ADDRESS_FORM}, got {shown(scheduler)}: no port")
    if not host:
        raise InputError(option, f"{ADDRESS_FORM}, got {shown(scheduler)}: no host")
    if not _valid_host(host):
        raise InputError(option, f"{ADDRESS_FORM}, got {shown(scheduler)}: {shown(host)} is not a host name or address")
    if not (port.isascii() and port.isdigit() and 1 <= int(port) <= 65535):
        raise InputError(option, f"{ADDRESS_FORM}, got {shown(scheduler)}: the port must be a whole number "
                                 f"1..65535, got {shown(port)}")


def _valid_host(host: str) -> bool:
    if host.startswith("[") and host.endswith("]"):
        try:
            return ipaddress.ip_address(host[1:-1]).version == 6
        except ValueError:
            return False
    if not host.isascii() or len(host) > 253:
        return False
    return all(_LABEL.fullmatch(label) for label in host.rstrip(".").split("."))


def reach_scheduler(address: str, option: str = "--scheduler", timeout: float = CONNECT_S) -> dict[str, Any]:
    """The scheduler's ``identity`` reply, or bad input at ``option`` within ``timeout`` seconds.

    Refused, unresolvable, silent, trickling or garbage-speaking servers all end here
    with one line; the event loop is our own and closed without waiting for a stuck
    name lookup (``asyncio.run`` would join its executor thread).
    """
    loop = asyncio.new_event_loop()
    try:
        reply = loop.run_until_complete(asyncio.wait_for(_identity(address, timeout), timeout))
    except (asyncio.TimeoutError, TimeoutError):
        raise InputError(option, f"{shown(address)} did not answer as a dask scheduler within {timeout:g} s") from None
    except OSError as exc:  # refused, unreachable, no such host (Dask retries these until the deadline)
        raise InputError(option, f"cannot connect to {shown(address)}: {shown(_first_line(exc))}") from None
    except Exception as exc:  # whatever a non-scheduler's bytes decode to (MemoryError, msgpack, pickle errors)
        raise InputError(option, f"{shown(address)} answered, but not as a dask scheduler "
                                 f"({type(exc).__name__}: {shown(_first_line(exc))})") from None
    finally:
        _close(loop)
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise InputError(option, f"{shown(address)} answered, but not as a dask scheduler")
    return reply


async def _identity(address: str, timeout: float) -> Any:
    from distributed.comm import connect

    host, _, port = address[len("tcp://"):].rpartition(":")
    # A plain connect first: a refused port fails at once (Dask's connect retries it until its timeout).
    _, writer = await asyncio.open_connection(host.strip("[]"), int(port))
    writer.close()
    try:
        await writer.wait_closed()
    except OSError:  # reset by a server that hung up first: it was reachable, which is all this asked
        pass
    comm = await connect(address, timeout=timeout)  # its handshake read has no deadline: ours bounds it
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


class SchedulerWatch:
    """While a run uses a remote scheduler: is it still answering? Bad input at ``option`` when not.

    A thread asks the scheduler for its identity over a connection of its own every
    :data:`PROBE_S` s, each request due within :data:`PROBE_TIMEOUT_S` s. A scheduler
    only routes messages, so a healthy one answers within milliseconds however long its
    workers compute: a slow run is never cut. When no answer has come for :data:`SILENT_S`
    s, :attr:`silent` is set and the main thread, wherever it waits on the scheduler (Dask
    gives most of those waits no deadline), is interrupted by a SIGALRM whose handler
    raises the one line (:meth:`raise_silent`). Callers then skip what would ask the
    scheduler again (cancelling) and close the client within :data:`CLOSE_S` s.
    """

    def __init__(self, address: str, option: str = "--scheduler", silent_s: float = SILENT_S) -> None:
        self.address, self.option, self.silent_s = address, option, silent_s
        self.silent = False
        self._stop = threading.Event()
        self._main = threading.main_thread().ident
        self._thread = threading.Thread(target=self._watch, name="ftcgen scheduler watch", daemon=True)
        self._previous: Any = None
        self._alarm = False  # SIGALRM is ours: the main thread can be interrupted

    def __enter__(self) -> "SchedulerWatch":
        if threading.current_thread() is threading.main_thread():  # else: only polled (``check``)
            self._previous = signal.signal(signal.SIGALRM, self._on_alarm)
            self._alarm = True
        self._thread.start()
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._stop.set()
        self._thread.join(PROBE_TIMEOUT_S + 1.0)
        if self._alarm:
            signal.signal(signal.SIGALRM, self._previous)

    def check(self) -> None:
        """Raise the one line if the scheduler has stopped answering (for loops that poll)."""
        if self.silent:
            self.raise_silent()

    def raise_silent(self) -> None:
        raise InputError(self.option, f"{shown(self.address)} stopped answering (no reply to a request of "
                                      f"its identity for {self.silent_s:g} s)")

    def _on_alarm(self, signum: int, frame: FrameType | None) -> None:
        if self.silent and not self._stop.is_set():
            self._stop.set()  # once: the clean-up that follows must not be interrupted again
            self.raise_silent()

    def _watch(self) -> None:
        loop = asyncio.new_event_loop()
        last = time.monotonic()  # the answer of reach_scheduler, just before
        try:
            while not self._stop.wait(PROBE_S):
                if _answers(loop, self.address):
                    last = time.monotonic()
                elif time.monotonic() - last > self.silent_s and not self._stop.is_set():
                    self.silent = True
                    if self._alarm and self._main is not None:
                        signal.pthread_kill(self._main, signal.SIGALRM)
                    return
        finally:
            _close(loop)


def _answers(loop: asyncio.AbstractEventLoop, address: str) -> bool:
    """Whether the scheduler answered one identity request within PROBE_TIMEOUT_S."""
    try:
        reply = loop.run_until_complete(asyncio.wait_for(_identity(address, PROBE_TIMEOUT_S), PROBE_TIMEOUT_S))
    except Exception:  # refused, timed out, garbage: not an answer
        return False
    return isinstance(reply, dict) and reply.get("type") == "Scheduler"


def _close(loop: asyncio.AbstractEventLoop) -> None:
    """Cancel what is left (a read of a silent server), then close without joining executor threads."""
    pending = [t for t in asyncio.all_tasks(loop) if not t.done()]
    for task in pending:
        task.cancel()
    if pending:
        loop.run_until_complete(asyncio.gather(*pending, return_exceptions=True))
    loop.close()


def _first_line(exc: BaseException) -> str:
    return (str(exc).strip().splitlines() or [""])[0]


@contextmanager
def scratch_directory() -> Iterator[Path]:
    """Dask's ``local_directory`` for a LocalCluster: a fresh temporary directory, removed on any exit.

    Left to itself Dask writes ``dask-scratch-space/`` (spill files, locks) into its
    temporary directory or the working directory, and keeps it after the run.
    """
    path = Path(tempfile.mkdtemp(prefix="ftcgen-dask-"))
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)
