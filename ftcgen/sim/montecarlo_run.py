"""Running many closed loops on Dask distributed (or a local process pool): `ftcgen montecarlo`, `sweep --scheduler`.

A task is a chunk of consecutive runs: their rows (gains, true parameters, noise
seeds) and the batch module's *source* (``batch.BatchSource``, scattered to the
workers once). Each worker process compiles that source the first time it sees it
(cached by its digest: the C, the cffi wrapper and the compiler flags) and never
loads a shared object built elsewhere. Every run's arithmetic depends on its row
alone, so the metrics are bit-identical however the runs are chunked, whichever
worker runs them, and in whichever order chunks finish. A worker lost mid-run is
Dask's to handle: its chunks are recomputed elsewhere (and a task that raised is
retried), so the result is still complete and the same.

``scheduler="local"`` starts a ``LocalCluster`` of ``workers`` processes (one thread
each, no more than the cores and the memory allow, its scratch space in a temporary
directory removed after the run: ``parallel``); ``tcp://host:port`` connects to a running
``dask scheduler``, under a deadline (``parallel.reach_scheduler``), and every wait on it
after is watched (``parallel.SchedulerWatch``: one that stops answering is exit 2). Without dask
installed, ``local`` falls back to a ``multiprocessing`` pool running the same tasks
(the same results), and says so once on stderr.
"""

from __future__ import annotations

import logging
import math
import multiprocessing
import shutil
import signal
import sys
import tempfile
import threading
import time
import uuid
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Generator, Iterator, Union

import numpy as np
from numpy.typing import NDArray

from ftcgen.codegen.lower_plant import SIM_METRICS
from ftcgen.util.writer import SignalRecord, signals_to
from ftcgen.errors import InputError, shown
from ftcgen.model import Model
from ftcgen.sim.batch import Batch, BatchSource, Cases, SimConfig, compile_batch, make_cases
from ftcgen.sim.parallel import (CLOSE_S, CONNECT_S, WORKERS_S, SchedulerWatch, cap_workers, check_address,
                                 reach_scheduler, scratch_directory, usable_cores)
from ftcgen.sim.progress import advance, bar as progress_bar

STEPS_PER_CHUNK = 20_000_000  # RK4 steps (runs x ticks x substeps) a chunk aims at: about a second of C
MAX_CHUNK = 10_000
TASK_RETRIES = 3
POLL_S = 0.05  # how often the client looks for results and for a recorded Ctrl-C

Rows = Union[Cases, tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.uint64]]]
RowSource = Callable[[int, int], Rows]  # rows(start, stop): the runs of one chunk

# ------------------------------------------------------------------ the worker side

_BUILT: dict[str, Batch] = {}
_BUILD_LOCK = threading.Lock()


def worker_batch(source: BatchSource) -> Batch:
    """The batch module of ``source`` in this process: compiled here once, then cached by digest."""
    digest = source.digest
    with _BUILD_LOCK:
        batch = _BUILT.get(digest)
        if batch is None:
            workdir = Path(tempfile.mkdtemp(prefix="ftcgen-mc-worker-"))
            try:
                batch = compile_batch(source, workdir)
            finally:
                shutil.rmtree(workdir, ignore_errors=True)  # the loaded module stays mapped
            _BUILT[digest] = batch
    return batch


def run_chunk(source: BatchSource, config: SimConfig, model: Model, start: int, rows: Rows,
              exact_all: bool) -> tuple[int, NDArray[np.float64]]:
    """One task: the metrics rows (``SIM_METRICS``) of runs ``start..start+len(rows)-1``.

    ``rows``: ready ``Cases`` (a sweep), or (gains, true parameters, seeds) whose plant
    variant ``make_cases`` picks here, on the worker (``exact_all``: SymPy per distinct row).
    """
    batch = worker_batch(source)
    cases = rows if isinstance(rows, Cases) else make_cases(model, batch.spec, *rows, exact_all)
    return start, batch.run(config, cases).metrics


def warm(source: BatchSource) -> str:
    """Compile (once) in this worker process; returns the digest (a Batch does not pickle)."""
    worker_batch(source)
    return source.digest


def _pool_init(source: BatchSource) -> None:
    # Only the parent handles an interrupt (it ends the pool); a worker that raised too would print a traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    warm(source)


def _pool_task(args: tuple[Any, ...]) -> tuple[int, NDArray[np.float64]]:
    return run_chunk(*args)


# ------------------------------------------------------------------ the client side


@dataclass(frozen=True)
class Outcome:
    """Metrics of every run (NaN rows where a run did not finish), which finished, and how it ran."""

    metrics: NDArray[np.float64]  # (runs, len(SIM_METRICS))
    done: NDArray[np.bool_]  # (runs,)
    partial: bool  # interrupted: only the ``done`` rows are results
    signum: int | None  # the signal that interrupted it
    seconds: float  # the runs, from the first task submitted to the last result
    startup: float  # before: cluster start, connecting, compiling on every worker
    engine: str  # e.g. "dask LocalCluster, 2 worker process(es)"
    workers: int


def chunk_size(runs: int, workers: int, steps_per_run: int, chunk: int | None = None) -> int:
    """Runs per task: about a second of C each, at least four tasks per worker (progress), and a
    task count that is a multiple of the workers, so that no worker runs one chunk more than the
    others while they idle (with 13 chunks on 2 workers the last one ran alone: 8 % of the wall time)."""
    if chunk is not None:
        if chunk < 1:
            raise InputError("--chunk", f"must be >= 1, got {chunk}")
        return chunk
    workers = max(workers, 1)
    by_work = max(1, STEPS_PER_CHUNK // max(steps_per_run, 1))
    by_balance = max(1, math.ceil(runs / (4 * workers)))
    size = max(1, min(by_work, by_balance, MAX_CHUNK))
    tasks = workers * math.ceil(math.ceil(runs / size) / workers)
    return max(1, math.ceil(runs / tasks))


def have_dask() -> bool:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def _client(stack: ExitStack, scheduler: str, workers: int) -> tuple[Any, str, int, SchedulerWatch | None]:
    """A dask Client (and its LocalCluster) entered on ``stack``; the engine's name, worker count and,
    for a remote scheduler, the watch of its answers."""
    from distributed import Client, LocalCluster

    stack.callback(_quiet_teardown)  # runs last: after the client and the cluster are closed
    if scheduler == "local":
        import dask

        scratch = stack.enter_context(scratch_directory())  # removed after the cluster has closed
        # the scheduler (in this process) puts its own dask-scratch-space/ under temporary-directory
        stack.enter_context(dask.config.set({"temporary-directory": str(scratch)}))
        with _sigint_held():  # inherited by the worker processes: Ctrl-C is the client's to handle
            cluster = stack.enter_context(LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                       dashboard_address=":0", silence_logs=logging.CRITICAL,
                                                       local_directory=str(scratch)))
        client = stack.enter_context(Client(cluster))
        stack.callback(_quiet_teardown, True)  # runs first
        return client, f"dask LocalCluster, {workers} worker process(es)", workers, None
    identity = reach_scheduler(scheduler)  # bounded: Client() itself waits on a silent server forever
    watch = stack.enter_context(SchedulerWatch(scheduler))  # closed last: the client's close is watched too
    try:
        client = Client(scheduler, timeout=f"{CONNECT_S:g}s")
    except (OSError, TimeoutError) as exc:
        raise InputError("--scheduler", f"cannot connect to {shown(scheduler)}: {exc}") from None
    stack.callback(_close_client, client, watch)
    # the run's client is the current one, as entering it would make it (a caller's own client, e.g. a
    # watcher, must not become the default of these futures); closing stays _close_client's, bounded
    stack.enter_context(client.as_current())
    stack.callback(_quiet_teardown, True)
    if not identity.get("n_workers"):
        _wait_for_workers(client, scheduler)
    count = max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info().get("workers", {}).values()))
    return client, f"dask scheduler {scheduler}, {count} worker thread(s)", count, watch


def _close_client(client: Any, watch: SchedulerWatch) -> None:
    """Close the client; of a scheduler that stopped answering, within CLOSE_S and whatever happens."""
    if not watch.silent:
        client.close()
        return
    try:
        client.close(timeout=CLOSE_S)
    except Exception:  # it did not answer: that is already the run's one line
        pass


def _wait_for_workers(client: Any, scheduler: str) -> None:
    """A scheduler without workers would queue the tasks forever: one has :data:`WORKERS_S` to join."""
    try:
        client.wait_for_workers(1, timeout=WORKERS_S)
    except (OSError, TimeoutError):
        raise InputError("--scheduler", f"{shown(scheduler)} has no workers (none joined within {WORKERS_S:g} s)") from None


_LOG_LEVELS: dict[str, int] = {}


def _quiet_teardown(quiet: bool = False) -> None:
    """While our client and cluster close, dask's own loggers are silenced, then restored.

    A cancelled run's chunks still finish on the workers (a C call is not interruptible)
    and the scheduler logs, as CRITICAL, each result it can no longer report to the
    departed client; the results are already in hand, those lines are noise.
    """
    names = [n for n in logging.root.manager.loggerDict if n == "distributed" or n.startswith("distributed.")]
    if quiet:
        for name in names:
            logger = logging.getLogger(name)
            _LOG_LEVELS.setdefault(name, logger.level)
            logger.setLevel(logging.CRITICAL + 1)
        return
    for name, level in _LOG_LEVELS.items():
        logging.getLogger(name).setLevel(level)
    _LOG_LEVELS.clear()


@contextmanager
def _sigint_held() -> Iterator[None]:
    """SIGINT blocked in this thread inside; a SIGINT sent meanwhile stays pending and is handled after.

    Threads started inside (the cluster's event loop, which spawns the worker processes)
    inherit the blocked mask, and so do the workers (a mask survives fork and exec, and
    Python does not unblock it): a Ctrl-C to the whole process group is the client's to
    handle, never a worker's traceback. Ignoring SIGINT instead (SIG_IGN) would do the same
    for the workers but discard a SIGINT sent to us then: the run went on, and a later
    signal decided the outcome.
    """
    try:
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    except (AttributeError, OSError):  # no POSIX signal masks here
        yield
        return
    try:
        _start_resource_tracker()
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)  # a pending SIGINT reaches the handler now


def _start_resource_tracker() -> None:
    """multiprocessing's resource tracker, started now, in this thread, with SIGINT blocked again after.

    Started on first need, it unblocks SIGINT in the thread that starts it (it blocks it
    around its own spawn, then unblocks rather than restores): in the cluster's event-loop
    thread that undid the block for every worker process spawned after.
    """
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})


def check_scheduler(scheduler: str, reach: bool = False) -> None:
    """``local`` or ``tcp://HOST:PORT``; a remote scheduler needs dask installed.

    ``reach``: also ask the scheduler who it is (at most :data:`CONNECT_S` seconds), so a
    wrong address is bad input before anything is compiled.
    """
    check_address(scheduler)
    if scheduler == "local":
        return
    if not have_dask():
        raise InputError("--scheduler", "a remote scheduler needs dask: pip install 'ftcgen[distributed]'")
    if reach:
        reach_scheduler(scheduler)


def run_distributed(source: BatchSource, config: SimConfig, model: Model, runs: int, rows: RowSource,
                    exact_all: bool = False, scheduler: str = "local", workers: int | None = None,
                    chunk: int | None = None, progress: bool = True, client: Any = None,
                    on_chunk: Callable[[int], None] | None = None, option: str = "--workers") -> Outcome:
    """Every run's metrics, in run order; ``rows(start, stop)`` gives a chunk's rows (see :data:`Rows`).

    ``client``: an existing dask Client to use (the benchmark, tests). SIGINT (Ctrl-C), SIGTERM or
    SIGHUP cancels the tasks and returns what finished with ``partial`` set. The signal
    is only recorded by the handler and acted on between results (polled every
    :data:`POLL_S`): an exception raised from a handler can land in a callback that
    swallows it (dask runs some from the garbage collector), and the interrupt would be lost.
    """
    check_scheduler(scheduler)
    workers = _worker_count(workers, scheduler == "local" and client is None, option)
    steps = config.ticks * max(1, model.simulation.substeps or 1)
    metrics = np.full((runs, len(SIM_METRICS)), np.nan)
    done = np.zeros(runs, dtype=bool)
    start = time.perf_counter()
    stop = SignalRecord()
    with signals_to(stop), ExitStack() as stack:
        if client is None and scheduler == "local" and not have_dask():
            print(f"ftcgen: dask is not installed; running on a local process pool of {workers} worker(s) "
                  "instead (the same results; pip install 'ftcgen[distributed]' for Dask)", file=sys.stderr)
            engine, count = f"process pool, {workers} worker(s)", workers
            chunks = _chunks(runs, chunk_size(runs, count, steps, chunk))
            results = _pool_results(stack, source, config, model, rows, exact_all, chunks, workers)
        else:
            client, engine, count, watch = _dask_engine(stack, client, scheduler, workers)
            if stop.signum is None:  # a signal during the start-up: straight to the shutdown, nothing run
                _warm_all(client)(warm, source)  # every worker compiles now (timed as start-up, not as runs)
            chunks = _chunks(runs, chunk_size(runs, count, steps, chunk))
            results = _dask_results(client, source, config, model, rows, exact_all, chunks, watch) \
                if stop.signum is None else _no_results()
        startup = time.perf_counter() - start
        bar = progress_bar(runs, progress, what="runs")
        finished = 0
        try:
            for item in results:
                if stop.signum is not None:
                    break
                if item is None:  # nothing finished within POLL_S
                    continue
                first, part = item
                metrics[first:first + len(part)] = part
                done[first:first + len(part)] = True
                finished += len(part)
                advance(bar, finished, len(part))
                if on_chunk is not None:
                    on_chunk(finished)
        except KeyboardInterrupt as exc:  # raised where the handler is not ours (another thread's signal set-up)
            stop.signum = int(getattr(exc, "signum", signal.SIGINT) or signal.SIGINT)
        finally:
            results.close()  # cancels what is still queued or running
            if bar is not None and hasattr(bar, "close"):
                bar.close()
        seconds = time.perf_counter() - start - startup
    return Outcome(metrics, done, stop.signum is not None, stop.signum, seconds, startup, engine, count)


def _dask_engine(stack: ExitStack, client: Any, scheduler: str, workers: int) -> tuple[Any, str, int, SchedulerWatch | None]:
    """``_client``'s, or for a given client (not ours to watch or close) its engine's name and worker threads."""
    if client is None:
        return _client(stack, scheduler, workers)
    count = max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info().get("workers", {}).values()))
    return client, f"dask scheduler {client.scheduler.address}, {count} worker thread(s)", count, None


def _worker_count(workers: int | None, local: bool, option: str) -> int:
    """Local worker processes: the usable cores by default, else ``workers`` capped (``parallel.cap_workers``).

    ``option``: the flag the count came from (``sweep --scheduler local`` passes ``--jobs``).
    A remote scheduler's workers are its own: the count is only checked.
    """
    if workers is None:
        return cap_workers(usable_cores(), option, say=False)
    if local:
        return cap_workers(workers, option)
    if workers < 1:
        raise InputError(option, f"must be >= 1, got {workers}")
    return workers


def _warm_all(client: Any) -> Callable[..., Any]:
    """``client.run``, a worker's failure to compile (no compiler there, say) as one line of bad input."""
    def run(fn: Callable[..., Any], *args: Any) -> Any:
        try:
            return client.run(fn, *args)
        except InputError:  # the scheduler stopped answering (SchedulerWatch)
            raise
        except Exception as exc:  # raised on a worker, re-raised here by dask
            first = (str(exc).strip().splitlines() or [""])[0]
            raise InputError("--scheduler", f"a worker could not build the batch module "
                                            f"({type(exc).__name__}: {shown(first)}); workers need ftcgen and a C compiler") from None
    return run


def _chunks(runs: int, size: int) -> list[tuple[int, int]]:
    return [(a, min(a + size, runs)) for a in range(0, runs, size)]


def _dask_results(client: Any, source: BatchSource, config: SimConfig, model: Model, rows: RowSource,
                  exact_all: bool, chunks: list[tuple[int, int]],
                  watch: SchedulerWatch | None = None) -> Generator[tuple[int, NDArray[np.float64]] | None, None, None]:
    """Submit every chunk, yield (first run, metrics) as they complete (None: none within POLL_S);
    closing cancels the rest (unless ``watch`` found the scheduler silent: it would not answer)."""
    from distributed import as_completed

    src, mdl = client.scatter([source, model], broadcast=True, hash=False)
    tag = uuid.uuid4().hex[:12]
    futures = []
    for k, (a, b) in enumerate(chunks):
        futures.append(client.submit(run_chunk, src, config, mdl, a, rows(a, b), exact_all,
                                     key=f"ftcgen-chunk-{tag}-{k}", pure=False, retries=TASK_RETRIES))
    pending = as_completed(futures)
    try:
        while not pending.is_empty():
            if watch is not None:
                watch.check()
            if not pending.has_ready():
                time.sleep(POLL_S)
                yield None
                continue
            for future in pending.next_batch(block=False):
                yield future.result()
                future.release()
    finally:
        if watch is None or not watch.silent:
            client.cancel(futures, force=True)
            client.cancel([src, mdl], force=True)


def _no_results() -> Generator[tuple[int, NDArray[np.float64]] | None, None, None]:
    yield from ()


def _pool_results(stack: ExitStack, source: BatchSource, config: SimConfig, model: Model, rows: RowSource,
                  exact_all: bool, chunks: list[tuple[int, int]], workers: int) -> Generator[tuple[int, NDArray[np.float64]] | None, None, None]:
    with _sigint_held():  # the workers start with SIGINT blocked, not only once _pool_init has run
        pool = multiprocessing.get_context("spawn").Pool(workers, initializer=_pool_init, initargs=(source,))
    stack.callback(pool.terminate)
    tasks = ((source, config, model, a, rows(a, b), exact_all) for a, b in chunks)
    results = pool.imap_unordered(_pool_task, tasks)
    try:
        while True:
            try:
                yield results.next(timeout=POLL_S)
            except multiprocessing.TimeoutError:
                yield None
            except StopIteration:
                return
    finally:
        pool.terminate()
        pool.join()
