"""Bounded parallelism and bounded waits for `montecarlo` and `sweep --scheduler`.

Hostile schedulers are real sockets: a thread server on 127.0.0.1 that accepts and never
answers, one that answers garbage, one that trickles a byte every two seconds; a real
`dask scheduler` with no workers. Each must end the command with exit 2 and one line
naming --scheduler, well within 30 s. Worker counts beyond the cores (or the memory)
are capped with one line; a real LocalCluster run leaves no `dask-scratch-space/`
behind, in the working directory or the temporary one, also when the run fails.
"""

from __future__ import annotations

import contextlib
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Callable, Iterator

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from conftest import ROOT
from ftcgen.pipeline import read_file
from ftcgen.cli import main
from ftcgen.errors import InputError
from ftcgen.sim import parallel
from ftcgen.sim.montecarlo_report import montecarlo
from ftcgen.sim.parallel import CONNECT_S, WORKER_BYTES, WORKERS_S, cap_workers, check_address

distributed = pytest.importorskip("distributed")
psutil = pytest.importorskip("psutil")

SEA = ROOT / "sea.yaml"
VARY = "controller.tau=uniform(-0.1, 0)"
SHORT = "simulation.duration=0.05"
# 50 ms runs end inside the transient (verdict offset, exit 1); where only the worker cap is checked, a wide tolerance
WIDE = "simulation.tolerance=0.1"
BOUND_S = 30.0  # the documented promise; the deadline itself is CONNECT_S


def _argv(command: str, scheduler: str) -> list[str]:
    if command == "montecarlo":
        return ["montecarlo", str(SEA), "--samples", "2", "--vary", VARY, "--set", SHORT, "--scheduler", scheduler]
    return ["sweep", str(SEA), "--grid", "controller.tau=-0.1,0", "--set", SHORT, "--scheduler", scheduler]


def _one_line_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str], *needles: str) -> str:
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1, err
    assert captured.out == ""
    for needle in needles:
        assert needle in err[0], err[0]
    return err[0]


# ------------------------------------------------------------------ hostile servers

Serve = Callable[[socket.socket], None]


def _serve_silent(conn: socket.socket) -> None:
    conn.recv(1)  # holds the connection open, says nothing


def _serve_garbage(conn: socket.socket) -> None:
    conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Type: text/html\r\n\r\n" + b"\xff\x00<html>" * 512)


def _serve_trickle(conn: socket.socket) -> None:
    while True:  # one byte every 2 s: Dask's 8-byte frame header alone takes 16 s
        conn.sendall(b"\x01")
        time.sleep(2.0)


@contextlib.contextmanager
def hostile(serve: Serve) -> Iterator[str]:
    """A TCP server on 127.0.0.1 running ``serve(conn)`` for every connection; its tcp:// address."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(16)
    conns: list[socket.socket] = []

    def accept() -> None:
        while True:
            try:
                conn, _ = listener.accept()
            except OSError:  # closed: the test is over
                return
            conns.append(conn)
            threading.Thread(target=_quietly, args=(serve, conn), daemon=True).start()

    threading.Thread(target=accept, daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{listener.getsockname()[1]}"
    finally:
        listener.close()
        for conn in conns:
            conn.close()


def _quietly(serve: Serve, conn: socket.socket) -> None:
    with contextlib.suppress(OSError):
        serve(conn)


SILENT = "did not answer as a dask scheduler within"


@pytest.mark.parametrize("command, serve, says", [
    ("montecarlo", _serve_silent, SILENT), ("sweep", _serve_silent, SILENT),
    ("montecarlo", _serve_garbage, "answered, but not as a dask scheduler"),
    ("sweep", _serve_garbage, "answered, but not as a dask scheduler"),
    ("montecarlo", _serve_trickle, SILENT),
])
def test_hostile_scheduler_is_exit_2_within_the_bound(command: str, serve: Serve, says: str,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    with hostile(serve) as address:
        start = time.monotonic()
        line = _one_line_exit_2(_argv(command, address), capsys, "--scheduler", says, address)
        elapsed = time.monotonic() - start
    assert elapsed < CONNECT_S + 5 < BOUND_S, (elapsed, line)


def test_silent_scheduler_ends_the_process_within_30_s() -> None:
    """The whole process, imports included, as a user runs it."""
    with hostile(_serve_silent) as address:
        start = time.monotonic()
        proc = subprocess.run([sys.executable, "-m", "ftcgen", *_argv("montecarlo", address)],
                              capture_output=True, text=True, timeout=120)
        elapsed = time.monotonic() - start
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "--scheduler" in proc.stderr
    assert elapsed < BOUND_S, elapsed


def test_refused_port_is_exit_2_at_once(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # bound, never listening: connections are refused
        start = time.monotonic()
        _one_line_exit_2(_argv("montecarlo", f"tcp://127.0.0.1:{port}"), capsys, "--scheduler", "cannot connect")
    assert time.monotonic() - start < CONNECT_S


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_scheduler_without_workers_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A real `dask scheduler` that no worker joins: the tasks would wait forever."""
    dask = str(Path(sys.executable).parent / "dask")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    with open(tmp_path / "dask.log", "wb") as log:
        proc = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                                stdout=log, stderr=log, cwd=tmp_path)
        try:
            with distributed.Client(address, timeout="60s"):
                pass  # up and answering
            start = time.monotonic()
            _one_line_exit_2(_argv("montecarlo", address), capsys, "--scheduler", "has no workers")
            assert WORKERS_S <= time.monotonic() - start < WORKERS_S + BOUND_S
        finally:
            proc.terminate()
            proc.wait(timeout=30)


# ------------------------------------------------------------------ addresses

MALFORMED = ["tcp://127.0.0.1:abc", "tcp://:1", "foo://x", "", "tcp://127.0.0.1:99999999999999999999",
             "tcp://127.0.0.1:0", "tcp://127.0.0.1", "tcp://127.0.0.1:", "tcp://[::1:8786", "tcp://a b:1",
             "tcp://é:1", "tcp://127.0.0.1:8786/x", "TCP://127.0.0.1:1", "tcp://127.0.0.1:+1", "tcp://h:１２"]


@pytest.mark.parametrize("command", ["montecarlo", "sweep"])
@pytest.mark.parametrize("address", MALFORMED)
def test_malformed_address_is_one_line_exit_2(command: str, address: str, capsys: pytest.CaptureFixture[str]) -> None:
    _one_line_exit_2(_argv(command, address), capsys, "--scheduler", "expected local or tcp://HOST:PORT")


_LABELS = st.from_regex(r"[a-z0-9]([a-z0-9-]{0,10}[a-z0-9])?", fullmatch=True)
_HOSTS = st.one_of(st.lists(_LABELS, min_size=1, max_size=4).map(".".join),
                   st.ip_addresses(v=4).map(str), st.ip_addresses(v=6).map(lambda a: f"[{a}]"))
_GOOD_PORTS = st.integers(1, 65535).map(str)
_BAD_PORTS = st.one_of(st.integers(65536, 10**40).map(str), st.just("0"), st.just(""),
                       st.text(min_size=1, max_size=8).filter(lambda t: not (t.isascii() and t.isdigit())))
_BAD_SCHEMES = st.sampled_from(["", "udp://", "tls://", "foo://", "tcp:/", "tcp:", "TCP://", " tcp://", "tcp//"])


@settings(max_examples=300, deadline=None)
@given(host=_HOSTS, port=_GOOD_PORTS, bad_port=_BAD_PORTS, scheme=_BAD_SCHEMES)
def test_addresses_are_accepted_exactly_when_well_formed(host: str, port: str, bad_port: str, scheme: str) -> None:
    check_address(f"tcp://{host}:{port}")  # well formed: accepted
    for wrong in (f"tcp://{host}:{bad_port}", f"{scheme}{host}:{port}", f"tcp://:{port}", f"tcp://{host}"):
        with pytest.raises(InputError) as info:
            check_address(wrong)
        assert info.value.path == "--scheduler" and "\n" not in info.value.problem


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(command=st.sampled_from(["montecarlo", "sweep"]), host=_HOSTS, bad_port=_BAD_PORTS, scheme=_BAD_SCHEMES)
def test_cli_refuses_malformed_addresses_in_one_line(command: str, host: str, bad_port: str, scheme: str,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    for wrong in (f"tcp://{host}:{bad_port}", f"{scheme}{host}:8786"):
        _one_line_exit_2(_argv(command, wrong), capsys, "--scheduler: expected local or tcp://HOST:PORT")


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=40))
def test_any_text_is_accepted_or_one_clear_error(text: str) -> None:
    try:
        check_address(text)
    except InputError as exc:
        assert exc.path == "--scheduler" and exc.problem.startswith("expected local or tcp://HOST:PORT")
        assert "\n" not in exc.problem
    else:
        assert text == "local" or text.startswith("tcp://")


# ------------------------------------------------------------------ worker counts

@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(requested=st.integers(1, 10**30), cores=st.integers(1, 512), memory=st.integers(0, 2**44),
       work=st.none() | st.integers(1, 10**6))
def test_workers_never_exceed_cores_memory_or_work(requested: int, cores: int, memory: int, work: int | None,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    got = cap_workers(requested, "--workers", work=work, cores=cores, memory=memory)
    err = capsys.readouterr().err.strip().splitlines()
    assert 1 <= got <= min(requested, cores)
    assert got <= max(1, memory // WORKER_BYTES)
    if work is not None:
        assert got <= work
    wanted = min(requested, work or requested)
    fits = wanted <= cores and wanted <= max(1, memory // WORKER_BYTES)  # one worker always runs
    assert (got == wanted) == fits  # capped only when it has to be
    assert (len(err) == 1) == (not fits) and len(err) <= 1  # and then says so, once
    if err:
        assert err[0].startswith(f"ftcgen: --workers {requested}: using {got} worker process(es)")


@settings(max_examples=50, deadline=None)
@given(st.integers(-10**30, 0))
def test_fewer_than_one_worker_is_bad_input_naming_the_option(n: int) -> None:
    for option in ("--workers", "--jobs"):
        with pytest.raises(InputError) as info:
            cap_workers(n, option)
        assert info.value.path == option and str(n) in info.value.problem


def test_usable_cores_follow_the_affinity_mask() -> None:
    import os

    if hasattr(os, "sched_getaffinity"):
        assert parallel.usable_cores() == len(os.sched_getaffinity(0))
    assert 1 <= parallel.usable_cores() <= (os.cpu_count() or 1)
    free = parallel.available_memory()
    assert free is None or free > 0


def test_sweep_jobs_beyond_the_cores_say_so_once(capsys: pytest.CaptureFixture[str]) -> None:
    cores = parallel.usable_cores()
    grid = "controller.tau=" + ",".join(f"-{0.01 * (k + 1):.2f}" for k in range(cores + 2))
    assert main(["sweep", str(SEA), "--grid", grid, "--set", SHORT, "--set", WIDE, "--jobs", "1000000000000"]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("ftcgen: --jobs")]
    assert err == [f"ftcgen: --jobs 1000000000000: using {cores} worker process(es) ({cores} usable CPU core(s))"]


# ------------------------------------------------------------------ a real LocalCluster

def _scratch_left(*roots: Path) -> list[Path]:
    return [p for root in roots for p in root.rglob("*") if "dask-scratch-space" in p.name or "ftcgen-dask" in p.name]


@pytest.fixture
def isolated(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Path, Path]:
    """A fresh working directory and a fresh temporary directory (this process's and its children's)."""
    cwd, tmp = tmp_path / "cwd", tmp_path / "tmp"
    cwd.mkdir()
    tmp.mkdir()
    monkeypatch.chdir(cwd)
    monkeypatch.setenv("TMPDIR", str(tmp))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    return cwd, tmp


def test_huge_workers_run_capped_and_leave_no_scratch(isolated: tuple[Path, Path],
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    cores = parallel.usable_cores()
    me = psutil.Process()
    seen: list[int] = []
    result = montecarlo(read_file(SEA), [VARY], 4, 0, [SHORT], workers=10**9, chunk=1, progress=False,
                        on_chunk=lambda _: seen.append(len(me.children(recursive=True))))
    assert bool(result.outcome.done.all()) and result.outcome.workers == cores
    assert seen and max(seen) <= 2 * cores + 2  # workers (each may be compiling: one cc child) + the resource tracker
    err = [line for line in capsys.readouterr().err.splitlines() if "--workers" in line]
    assert len(err) == 1 and err[0].startswith(f"ftcgen: --workers {10**9}: using {cores} worker process(es) "
                                               f"({cores} usable CPU core(s), memory for "), err
    assert _scratch_left(*isolated) == []


def test_failed_run_leaves_no_scratch(isolated: tuple[Path, Path]) -> None:
    def fail(_: int) -> None:
        assert any(p.name == "dask-scratch-space" for p in Path(tempfile.gettempdir()).rglob("*"))  # in use now
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        montecarlo(read_file(SEA), [VARY], 4, 0, [SHORT], workers=1, chunk=1, progress=False, on_chunk=fail)
    assert _scratch_left(*isolated) == []


def test_an_affinity_mask_of_one_core_caps_jobs_to_one() -> None:
    """As `taskset -c 0 ftcgen sweep --jobs 2` would run: the mask, not the machine's CPU count, is the cap."""
    code = ("import os, sys; os.sched_setaffinity(0, {min(os.sched_getaffinity(0))}); from ftcgen.cli import main; "
            "sys.exit(main(sys.argv[1:]))")
    argv = ["sweep", str(SEA), "--grid", "controller.tau=-0.1,-0.05,0", "--set", SHORT, "--set", WIDE, "--jobs", "2"]
    proc = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("ftcgen: --jobs")]
    assert lines == ["ftcgen: --jobs 2: using 1 worker process(es) (1 usable CPU core(s))"]
    assert "1 job(s)" in proc.stderr


# ------------------------------------------------------------------ a scheduler that stops answering later

DI = """name: di
states: [x1, x2]
input: u
dynamics: {x1: x2, x2: u}
reference: 0.5*sin(2*t)
controller: {poles: [-5, -5], tau: -0.1, ell: 4, rate_hz: 1000, u_limits: [-1000, 1000]}
simulation: {duration: 0.2}
"""


class Freezing:
    """A TCP proxy in front of a real scheduler: from the ``after``-th connection on (+ ``delay`` s)
    it stops forwarding anything ("stall") or passes the scheduler's bytes one a second ("trickle").

    The handshake and the identity request of the first connections are the real scheduler's,
    so ftcgen's check before the run passes and the failure comes after it.
    """

    def __init__(self, target: str, mode: str, after: int, delay: float) -> None:
        import asyncio

        host, _, port = target[len("tcp://"):].rpartition(":")
        self.target, self.mode, self.after, self.delay = (host, int(port)), mode, after, delay
        self.connections = 0
        self.frozen_at: float | None = None
        self.loop = asyncio.new_event_loop()
        ready = threading.Event()

        def run() -> None:
            asyncio.set_event_loop(self.loop)
            server = self.loop.run_until_complete(asyncio.start_server(self._handle, "127.0.0.1", 0))
            self.address = f"tcp://127.0.0.1:{server.sockets[0].getsockname()[1]}"
            ready.set()
            self.loop.run_forever()

        threading.Thread(target=run, daemon=True).start()
        assert ready.wait(10)

    def _freeze(self) -> None:
        if self.frozen_at is None:
            self.frozen_at = time.monotonic()

    async def _handle(self, reader: object, writer: object) -> None:
        import asyncio

        self.connections += 1
        if self.connections >= self.after:
            self.loop.call_later(self.delay, self._freeze)
        with contextlib.suppress(OSError):
            up_reader, up_writer = await asyncio.open_connection(*self.target)
            await asyncio.gather(self._pump(reader, up_writer, False), self._pump(up_reader, writer, True),
                                 return_exceptions=True)

    async def _pump(self, source: object, sink: object, down: bool) -> None:
        import asyncio

        while data := await source.read(65536):  # type: ignore[attr-defined]
            if self.frozen_at is not None and self.mode == "stall":
                await asyncio.sleep(3600)
            step = 1 if self.frozen_at is not None and down else len(data)
            for k in range(0, len(data), step):
                sink.write(data[k:k + step])  # type: ignore[attr-defined]
                await sink.drain()  # type: ignore[attr-defined]
                if step == 1:
                    await asyncio.sleep(1.0)

    def close(self) -> None:
        import asyncio

        async def shut() -> None:  # cancel the held connections first: no "Task was destroyed" at exit
            tasks = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
            for task in tasks:
                task.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)

        asyncio.run_coroutine_threadsafe(shut(), self.loop).result(10)
        self.loop.call_soon_threadsafe(self.loop.stop)


@pytest.fixture(scope="module")
def real_scheduler() -> Iterator[str]:
    """A real scheduler with one worker thread in this process, on TCP."""
    import logging

    cluster = distributed.LocalCluster(n_workers=1, processes=False, threads_per_worker=1, protocol="tcp",
                                       host="127.0.0.1", dashboard_address=":0", silence_logs=logging.CRITICAL)
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def _lines(err: str) -> list[str]:
    """stderr without the progress bar's frames."""
    lines = [part.split("\r")[-1] for part in err.split("\n")]
    return [line for line in lines if line.strip() and not line.lstrip().startswith("runs:")]


@pytest.mark.parametrize("command, mode, after, delay", [
    ("montecarlo", "stall", 5, 0.0),  # during the client's start (its connect waits for the handshake forever)
    ("montecarlo", "stall", 3, 1.0),  # later: compiling on the workers, scattering, the runs
    ("montecarlo", "trickle", 5, 0.0),
    ("sweep", "stall", 5, 0.0),
    ("sweep", "trickle", 3, 1.0),
])
def test_a_scheduler_that_stops_answering_after_the_check_is_exit_2_within_30_s(
        command: str, mode: str, after: int, delay: float, real_scheduler: str, tmp_path: Path) -> None:
    model = tmp_path / "di.yaml"
    model.write_text(DI, encoding="utf-8")
    proxy = Freezing(real_scheduler, mode, after, delay)
    try:
        # seconds of runs (the worker may have the batch module built already): the freeze comes first
        argv = ["montecarlo", str(model), "--samples", "4000", "--vary", VARY] if command == "montecarlo" else \
            ["sweep", str(model), "--grid", "controller.tau=-0.1:0:0.0005", "--grid", "controller.ell=2:20:2"]
        # a sweep's results come back as they finish: 2010 runs of 2 s could all be back before a freeze at 3 s
        argv += ["--set", "simulation.duration=2" if command == "montecarlo" else "simulation.duration=20"]
        proc = subprocess.run([sys.executable, "-m", "ftcgen", *argv, "--scheduler", proxy.address],
                              capture_output=True, text=True, timeout=240)
        ended = time.monotonic()
    finally:
        proxy.close()
    assert proxy.frozen_at is not None, "the run ended before the scheduler stopped answering"
    lines = _lines(proc.stderr)
    assert proc.returncode == 2 and len(lines) == 1, (proc.returncode, proc.stderr)
    assert "--scheduler" in lines[0] and proxy.address in lines[0], lines[0]
    assert "stopped answering" in lines[0] or "did not answer" in lines[0], lines[0]
    assert ended - proxy.frozen_at < BOUND_S + 5, ended - proxy.frozen_at  # the promise, and a margin for a busy machine


def test_the_watch_interrupts_a_wait_on_a_silent_scheduler_and_leaves_a_healthy_one_alone(real_scheduler: str) -> None:
    with parallel.SchedulerWatch(real_scheduler, silent_s=1.0) as watch:
        time.sleep(3 * parallel.PROBE_S)  # several probes, each answered
        watch.check()
    assert not watch.silent
    proxy = Freezing(real_scheduler, "stall", 1, 0.0)
    try:
        start = time.monotonic()
        with pytest.raises(InputError, match="stopped answering") as info:
            with parallel.SchedulerWatch(proxy.address, silent_s=1.0):
                time.sleep(60)  # a wait with no deadline of its own, in the main thread: the watch ends it
        elapsed = time.monotonic() - start
    finally:
        proxy.close()
    assert info.value.path == "--scheduler"
    assert elapsed < 1.0 + parallel.PROBE_S + parallel.PROBE_TIMEOUT_S + 2, elapsed
