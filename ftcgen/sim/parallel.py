"""Bounds on parallel runs: how many worker processes, which scheduler address, how long to wait for it.

A worker process costs a CPU core to be useful and about :data:`WORKER_BYTES` of memory
(an idle Dask worker with ftcgen, NumPy and a compiled batch module loaded is ~120 MB;
the margin covers the cffi build). ``--workers``/``--jobs`` beyond either are capped, with
one line on stderr: more processes than cores only add start-up and memory, never speed.

A remote scheduler is reached with a deadline on the whole exchange (TCP connect, Dask's
handshake, one ``identity`` request), because Dask's own connect waits for the
handshake without a timeout: a server that accepts and never answers would hang the run,
one that answers garbage raises whatever its bytes decode to (a 3 EiB frame length is a
MemoryError). Either is bad input at ``--scheduler``.
"""

from __future__ import annotations

import asyncio
import ipaddress
import os
import re
import shutil
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

from ftcgen.errors import InputError, shown

WORKER_BYTES = 256 * 2**20
CONNECT_S = 10.0  # connect + handshake + identity of a remote scheduler, in all
WORKERS_S = 15.0  # how long a scheduler without workers is given for one to join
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
