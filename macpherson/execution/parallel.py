"""One execution layer for embarrassingly parallel work (Monte Carlo chunks, design variants).

Work is cut into *chunks*, each carrying a few hundred to a few thousand solves and, for
sampling, its own seed from ``np.random.SeedSequence(seed).spawn(n_chunks)`` (:func:`chunk_seeds`),
so a result depends only on the seed and the chunk size, never on the executor or the number of
workers: chunk results are always assembled in chunk order.

Each worker builds a *context* (e.g. the model and its position models) once, with
``initializer(*initargs)``, and then runs many chunks ``fn(context, *chunk)``. Executors:

* ``"serial"``: this process;
* ``"processes"``: local processes of a :class:`concurrent.futures.ProcessPoolExecutor`,
  started by ``fork`` on Linux and by the platform's default elsewhere (``spawn`` on Windows
  and macOS), or as ``start_method=`` or the environment variable ``MACPHERSON_START_METHOD``
  say (:func:`pick_start_method`); a worker process that dies (killed, out of memory, crashed)
  breaks the pool: the pool is rebuilt and only the unfinished chunks are resubmitted;
* ``"dask"``: a Dask ``distributed`` cluster, either a running scheduler (``scheduler=
  "tcp://HOST:PORT"``), an existing ``distributed.Client``, or a ``LocalCluster`` with
  ``workers`` worker processes started for the run and closed after it. ``initializer`` and
  ``initargs`` are scattered once to every worker (not shipped per task) and each worker keeps
  the context it built in a small cache keyed by the content of ``initargs`` (and the thread),
  so a model is built once per worker, not per chunk. Tasks of a lost worker are recomputed by
  the scheduler; chunks the scheduler gives up on (``KilledWorker``) are resubmitted here.

Every chunk is accounted for exactly once (a chunk returned twice, or a missing one, is an
:class:`~macpherson.exceptions.ExecutionError`). A run interrupted by ``KeyboardInterrupt``
either raises (``on_interrupt="raise"``, the default) or returns the chunks completed so far,
in chunk order, with ``interrupted=True`` (``on_interrupt="partial"``). See ``docs/parallel.md``.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import hashlib
import multiprocessing as mp_
import os
import pickle
import re
import signal
import socket
import sys
import threading
import time
import uuid
from collections import OrderedDict
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

import numpy as np

from macpherson.exceptions import ExecutionError
from macpherson.execution.chunks import ChunkResults, chunk_seeds
from macpherson.output.io import sigint_deferred

__all__ = [
    "EXECUTORS",
    "ChunkResults",
    "run_chunks",
    "chunk_seeds",
    "default_workers",
    "pick_start_method",
    "connect",
    "local_cluster",
    "executor_session",
]

#: Executor names understood by :func:`run_chunks` (``"auto"``: dask when a scheduler is given,
#: else serial for one worker or one chunk, else local processes).
EXECUTORS = ("auto", "serial", "processes", "dask")
#: Seconds allowed to reach a Dask scheduler.
CONNECT_TIMEOUT = 10.0
#: Environment variable choosing how local worker processes start (:func:`pick_start_method`).
START_METHOD_ENV = "MACPHERSON_START_METHOD"
#: Default number of times a run may lose workers (processes: pool rebuilds; dask: times one
#: chunk is resubmitted) before it fails.
MAX_RETRIES = 3
#: Contexts a Dask worker process keeps (least recently used dropped first).
WORKER_CACHE_SIZE = 8
#: Seconds a Dask run waits while the cluster has no worker (every worker lost, or none yet)
#: before it fails with an :class:`~macpherson.exceptions.ExecutionError`.
NO_WORKER_TIMEOUT = 30.0
#: Seconds between two looks at a Dask run's futures (and, every 10th, at its workers).
_POLL = 0.05

_ADDRESS = re.compile(r"^(tcp|tls)://[^\s:/]+:\d{1,5}$")
_STATE: dict[str, Any] = {}
_WORKER_CONTEXTS: OrderedDict[tuple[str, int], Any] = OrderedDict()
_WORKER_LOCK = threading.Lock()


def default_workers() -> int:
    """All local cores (at least 1)."""
    return max(
        1,
        len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1),
    )


def pick_start_method(method: str | None = None) -> str:
    """How local worker processes are started.

    Args:
        method: ``"fork"``, ``"spawn"`` or ``"forkserver"`` (those the platform has);
            ``None``: the environment variable ``MACPHERSON_START_METHOD`` if set, else
            ``"fork"`` on Linux (cheapest: the model is not imported again) and the
            platform's default elsewhere (``"spawn"`` on Windows and macOS).

    Raises:
        ExecutionError: a method this platform does not have (the message names where it
            came from and the valid ones).
    """
    where = "start_method"
    if method is None and os.environ.get(START_METHOD_ENV, "").strip():
        method, where = os.environ[START_METHOD_ENV].strip(), START_METHOD_ENV
    valid = mp_.get_all_start_methods()
    if method is None:
        return "fork" if sys.platform.startswith("linux") and "fork" in valid else valid[0]
    if method not in valid:
        raise ExecutionError(
            f"{where} = {method!r} is not a start method of this platform ({', '.join(valid)})"
        )
    return method


class _Run:
    """Book-keeping of one run: results by chunk index, each stored exactly once."""

    def __init__(self, n: int, bar):
        self.n = n
        self.results: dict[int, Any] = {}
        self.bar = bar
        self.resubmitted = 0
        self.restarts = 0
        self.workers = 1

    def store(self, i: int, value: Any) -> None:
        if i in self.results:
            raise ExecutionError(f"chunk {i} returned twice: results would be counted twice")
        self.results[i] = value
        if self.bar is not None:
            self.bar.update()

    def pending(self) -> list[int]:
        return [i for i in range(self.n) if i not in self.results]


def _one_thread():
    """Limit BLAS/OpenMP to one thread while it lives (a worker is one core; the same thread
    count everywhere also keeps the arithmetic the same whatever the executor). Needs
    ``threadpoolctl``; without it, a no-op."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1)


# ---------------------------------------------------------------------------------------
# Local processes


def _init_worker(initializer: Callable[..., Any], initargs: tuple) -> None:
    # Ctrl-C is for the parent: it stops the run and collects what is done
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _STATE["threads"] = _one_thread()  # kept for the life of the process
    try:
        _STATE["context"] = initializer(*initargs)
        _STATE.pop("error", None)
    except Exception as exc:  # re-raised by the first chunk, with its own type and message
        _STATE["error"] = exc


def _call(fn: Callable[..., Any], args: tuple) -> Any:
    if "error" in _STATE:
        raise _STATE["error"]
    return fn(_STATE["context"], *args)


def _terminate(pool: cf.ProcessPoolExecutor) -> None:
    """Stop a pool now: queued chunks cancelled, running ones killed."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    results = getattr(pool, "_result_queue", None)  # shutdown() forgets it
    manager = getattr(pool, "_executor_manager_thread", None)  # and this
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)
    # A worker killed while sending a large result leaves part of a message in the result
    # pipe; the pool's manager thread then waits in recv() for the rest, and the interpreter's
    # exit joins that thread for ever. The workers were the other writers: closing this
    # process's own writer end turns the wait into EOF, which the manager treats as a broken
    # pool and ends.
    writer = getattr(results, "_writer", None)
    if writer is not None and all(not p.is_alive() for p in procs):
        with contextlib.suppress(OSError):
            writer.close()
        # Let the manager thread end here: it closes its wake-up pipe as it ends, and the
        # interpreter's exit hook (concurrent.futures.process._python_exit, which takes no
        # lock in CPython 3.11) writes to that pipe unless it is closed: ending at the same
        # moment, the two race and the write fails with EBADF (a traceback after exit 130).
        if manager is not None:
            manager.join(timeout=5)


def _run_processes(
    fn, chunks, run: _Run, initializer, initargs, workers: int, max_retries: int, method: str
):
    ctx = mp_.get_context(method)
    while True:
        pending = run.pending()
        if not pending:
            return
        n = min(workers, len(pending))
        run.workers = max(run.workers, n)
        pool = cf.ProcessPoolExecutor(
            n, mp_context=ctx, initializer=_init_worker, initargs=(initializer, initargs)
        )
        futs: dict[cf.Future, int] = {}
        broken = False
        try:
            with sigint_deferred():  # submit forks: at-fork hooks would lose a Ctrl-C
                futs = {pool.submit(_call, fn, chunks[i]): i for i in pending}
            for f in cf.as_completed(futs):
                try:
                    value = f.result()
                except BrokenProcessPool:
                    broken = True  # every unfinished future of the pool fails the same way
                    continue
                run.store(futs[f], value)
        except BaseException:
            # keep chunks that finished but were not consumed yet (interrupt), then stop now
            for f, i in futs.items():
                if (
                    f.done()
                    and not f.cancelled()
                    and f.exception() is None
                    and i not in run.results
                ):
                    run.store(i, f.result())
            _terminate(pool)
            raise
        pool.shutdown(wait=True)
        if broken:
            run.restarts += 1
            left = run.pending()
            if run.restarts > max_retries:
                raise ExecutionError(
                    f"local worker processes died {run.restarts} times (max_retries = "
                    f"{max_retries}); {len(left)} of {run.n} chunks not completed"
                )
            run.resubmitted += len(left)


# ---------------------------------------------------------------------------------------
# Dask distributed


@dataclass(frozen=True)
class _Payload:
    """What every Dask worker needs once: how to build the context, and its cache key."""

    key: str
    initializer: Callable[..., Any]
    initargs: tuple


def _context_key(initializer: Callable[..., Any], initargs: tuple) -> str:
    try:
        blob = pickle.dumps((initializer, initargs), protocol=5)
    except Exception:  # not picklable by reference (lambda...): no reuse across runs
        return uuid.uuid4().hex
    return hashlib.blake2b(blob, digest_size=16).hexdigest()


def _worker_context(payload: _Payload) -> Any:
    """The context of ``payload`` in this worker process and thread, built at most once."""
    key = (payload.key, threading.get_ident())
    with _WORKER_LOCK:
        if "threads" not in _STATE:
            _STATE["threads"] = _one_thread()
        if key in _WORKER_CONTEXTS:
            _WORKER_CONTEXTS.move_to_end(key)
            return _WORKER_CONTEXTS[key]
    ctx = payload.initializer(*payload.initargs)
    with _WORKER_LOCK:
        _WORKER_CONTEXTS[key] = ctx
        while len(_WORKER_CONTEXTS) > WORKER_CACHE_SIZE:
            _WORKER_CONTEXTS.popitem(last=False)
    return ctx


def _dask_task(payload: _Payload, fn: Callable[..., Any], index: int, args: tuple):
    return index, fn(_worker_context(payload), *args)


def _need_distributed():
    try:
        import distributed
    except ImportError:
        raise ExecutionError(
            "the Dask executor needs the 'dask' and 'distributed' packages "
            "(pip install 'macpherson-rbdo[dask]')"
        ) from None
    return distributed


def _probe(address: str, timeout: float) -> None:
    """Fail at once when nothing listens at the scheduler's address (``distributed.Client``
    would retry a refused connection until its timeout)."""
    host, port = address.split("://", 1)[1].rsplit(":", 1)
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            pass
    except OSError as exc:
        if isinstance(exc, TimeoutError):
            reason = f"no answer within {timeout:g} s"
        else:
            reason = exc.strerror or type(exc).__name__
        raise ExecutionError(f"cannot reach a Dask scheduler at {address} ({reason})") from None


def connect(address: str, *, timeout: float | None = None):
    """A ``distributed.Client`` of the scheduler at ``address`` (``tcp://HOST:PORT``).

    Raises:
        ExecutionError: malformed address, or no scheduler answering within ``timeout``
            seconds (default :data:`CONNECT_TIMEOUT`); the message names the address.
    """
    if not isinstance(address, str) or not _ADDRESS.match(address.strip()):
        raise ExecutionError(f"scheduler address {address!r} is not tcp://HOST:PORT")
    distributed = _need_distributed()
    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    _probe(address.strip(), timeout)
    try:
        return distributed.Client(address.strip(), timeout=timeout, set_as_default=False)
    except Exception as exc:
        raise ExecutionError(
            f"cannot reach a Dask scheduler at {address} within {timeout:g} s ({exc})"
        ) from None


def local_cluster(workers: int):
    """Start a ``LocalCluster`` of ``workers`` single-threaded worker processes on 127.0.0.1
    (no dashboard); returns ``(cluster, client)``: close both (client first) when done."""
    distributed = _need_distributed()
    import logging

    cluster = distributed.LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
        silence_logs=logging.CRITICAL,  # losses are in the run's own account
    )
    return cluster, distributed.Client(cluster, set_as_default=False)


def _unfinished(run: _Run) -> str:
    done = len(run.results)
    return f"{done} of {run.n} chunks done, {run.n - done} not completed"


def _dask_workers(client, run: _Run) -> int:
    """Workers the scheduler has now (an ``ExecutionError`` if it does not answer)."""
    try:
        return len(client.nthreads())
    except Exception as exc:
        raise ExecutionError(
            f"the Dask scheduler stopped answering ({type(exc).__name__}: {exc}); "
            f"{_unfinished(run)}"
        ) from None


def _lost_every_worker(run: _Run, since: float) -> ExecutionError:
    return ExecutionError(
        f"every Dask worker was lost (none for {time.monotonic() - since:.0f} s, "
        f"NO_WORKER_TIMEOUT = {NO_WORKER_TIMEOUT:g} s); {_unfinished(run)}"
    )


def _scatter(client, payload: _Payload, run: _Run):
    """``payload`` on every worker, waiting up to :data:`NO_WORKER_TIMEOUT` for one."""
    since = time.monotonic()
    while True:
        if _dask_workers(client, run):
            try:
                return client.scatter(payload, broadcast=True, hash=False, timeout=5)
            except (TimeoutError, OSError):  # its last worker left meanwhile
                pass
        if time.monotonic() - since > NO_WORKER_TIMEOUT:
            raise _lost_every_worker(run, since)
        time.sleep(10 * _POLL)


def _run_dask(fn, chunks, run: _Run, initializer, initargs, client, max_retries: int):
    distributed = _need_distributed()
    try:
        from distributed.scheduler import KilledWorker
    except ImportError:  # pragma: no cover - older layouts
        KilledWorker = getattr(distributed, "KilledWorker", RuntimeError)
    run.workers = len(client.scheduler_info().get("workers", {})) or 1
    payload = _Payload(_context_key(initializer, initargs), initializer, tuple(initargs))
    token = uuid.uuid4().hex[:12]
    shared = _scatter(client, payload, run)
    attempts = dict.fromkeys(range(run.n), 0)
    index: dict[str, int] = {}
    live: dict[int, Any] = {}

    def submit(i: int):
        fut = client.submit(
            _dask_task,
            shared,
            fn,
            i,
            tuple(chunks[i]),
            key=f"macpherson-chunk-{token}-{i}-{attempts[i]}",
            pure=False,
            retries=0,  # a chunk's own error is deterministic (same seed): not retried
        )
        index[fut.key] = i
        live[i] = fut
        return fut

    ac = distributed.as_completed(loop=client.loop)
    try:
        for i in run.pending():
            ac.add(submit(i))
        alone_since: float | None = None  # since when the cluster has had no worker
        polls = 0
        while not ac.is_empty():
            batch = ac.next_batch(block=False)
            if not batch:
                polls += 1
                if polls % 10 == 0:
                    if _dask_workers(client, run):
                        alone_since = None
                    elif alone_since is None:
                        alone_since = time.monotonic()
                    elif time.monotonic() - alone_since > NO_WORKER_TIMEOUT:
                        raise _lost_every_worker(run, alone_since)
                time.sleep(_POLL)
                continue
            for fut in batch:
                i = index[fut.key]
                exc = None
                if fut.status == "finished":
                    try:
                        j, value = fut.result()
                    except (cf.CancelledError, OSError) as lost:
                        # finished, but its result went with its worker before it was fetched
                        exc = lost
                    else:
                        if j != i:
                            raise ExecutionError(f"task of chunk {i} returned chunk {j}")
                        run.store(i, value)
                        live.pop(i, None)
                        fut.release()  # the worker may drop it: not recomputed if it dies later
                        continue
                elif fut.status == "error":
                    exc = fut.exception()
                    if not isinstance(exc, KilledWorker):
                        fut.result()  # the chunk's own error, with its type and traceback
                attempts[i] += 1
                if attempts[i] > max_retries:
                    raise ExecutionError(
                        f"chunk {i} lost its worker {attempts[i]} times (max_retries = "
                        f"{max_retries}): {exc or fut.status}; {_unfinished(run)}"
                    )
                run.resubmitted += 1
                if shared.status != "finished":  # every copy of the context was lost
                    shared = _scatter(client, payload, run)
                ac.add(submit(i))
    except BaseException:
        for i, fut in list(live.items()):
            if fut.status == "finished" and i not in run.results:
                try:
                    j, value = fut.result(timeout=5)
                except Exception:
                    continue
                if j == i:
                    run.store(i, value)
        with contextlib.suppress(Exception):  # a dead scheduler must not mask the reason
            client.cancel(list(live.values()), force=True)
        raise
    finally:
        live.clear()


@contextlib.contextmanager
def executor_session(
    *, workers: int | None = None, scheduler: str | None = None, executor: str | Any = "auto"
) -> Iterator[dict[str, Any]]:
    """Keep one Dask client (and the ``LocalCluster`` it needs) open over several
    :func:`run_chunks` calls; yields the keywords to pass to them.

    With a scheduler or ``executor="dask"`` the client is opened here and closed at exit
    (a given ``distributed.Client`` is passed through, not closed); otherwise the keywords
    are passed through unchanged.
    """
    kind, client, n = _resolve(executor, scheduler, workers, 2)
    if kind != "dask" or client is not None:
        yield {"workers": workers, "scheduler": scheduler, "executor": executor}
        return
    if scheduler is not None:
        client = connect(scheduler)
        owned: tuple = (client,)
    else:
        cluster, client = local_cluster(n)
        owned = (client, cluster)
    try:
        yield {"workers": n, "scheduler": None, "executor": client}
    finally:
        for obj in owned:
            with contextlib.suppress(Exception):
                obj.close()


# ---------------------------------------------------------------------------------------


def _resolve(executor, scheduler, workers, n_chunks) -> tuple[str, Any, int]:
    client = None
    if not isinstance(executor, str):
        if not (hasattr(executor, "submit") and hasattr(executor, "scheduler_info")):
            raise ExecutionError(
                f"executor = {executor!r} is neither one of {', '.join(EXECUTORS)} nor a "
                "distributed.Client"
            )
        if scheduler is not None:
            raise ExecutionError("give either a distributed.Client or a scheduler address")
        client, executor = executor, "dask"
    if executor not in EXECUTORS:
        raise ExecutionError(f"executor = {executor!r} is not one of {', '.join(EXECUTORS)}")
    if scheduler is not None and executor in ("serial", "processes"):
        raise ExecutionError(f"scheduler = {scheduler!r} needs executor 'dask' (or 'auto')")
    if workers is None:
        workers = default_workers()
    elif isinstance(workers, bool) or not isinstance(workers, int | np.integer):
        raise ExecutionError(f"workers = {workers!r} must be a positive integer")
    workers = int(workers)
    if workers < 1:
        raise ExecutionError(f"workers = {workers} must be at least 1")
    if executor == "auto":
        if scheduler is not None:
            executor = "dask"
        elif workers == 1 or n_chunks <= 1:
            executor = "serial"
        else:
            executor = "processes"
    return executor, client, workers


def run_chunks(
    fn: Callable[..., Any],
    chunks: Sequence[tuple],
    *,
    initializer: Callable[..., Any],
    initargs: tuple = (),
    workers: int | None = None,
    scheduler: str | None = None,
    executor: str | Any = "auto",
    progress: bool = False,
    desc: str = "",
    on_interrupt: str = "raise",
    max_retries: int = MAX_RETRIES,
    start_method: str | None = None,
) -> ChunkResults:
    """Run ``fn(context, *chunk)`` for every chunk; results in chunk order.

    Args:
        fn: Module-level function (picklable) taking the worker context and a chunk.
        chunks: Arguments of each call (picklable).
        initializer: Builds the per-worker context (e.g. the model) from ``initargs``; it
            runs once per worker process (per thread for multi-threaded Dask workers).
        initargs: Arguments of ``initializer`` (picklable; for Dask, also the cache key).
        workers: Local processes, or workers of the ``LocalCluster`` started for a Dask run;
            ``None``: every local core. Ignored with a scheduler or a client.
        scheduler: Address ``tcp://HOST:PORT`` of a running Dask scheduler.
        executor: ``"auto"`` (dask with a scheduler, serial for one worker or one chunk, else
            processes), ``"serial"``, ``"processes"``, ``"dask"`` (the scheduler if given,
            else a ``LocalCluster`` of ``workers``), or an open ``distributed.Client``.
        progress: Show a tqdm progress bar over chunks.
        desc: Label of the progress bar.
        on_interrupt: ``"raise"``: a ``KeyboardInterrupt`` stops the workers and propagates;
            ``"partial"``: it stops the workers and returns the chunks completed so far.
        max_retries: Worker losses tolerated (processes: pool rebuilds in the run; dask:
            resubmissions of one chunk).
        start_method: How local worker processes start (:func:`pick_start_method`; ``None``:
            ``MACPHERSON_START_METHOD``, else the platform's choice). With ``"spawn"`` and
            ``"forkserver"``, ``fn``, ``initializer`` and every argument are pickled by
            reference: module-level callables of importable modules.

    Returns:
        The results, a :class:`ChunkResults` (a list) in chunk order.

    Raises:
        ExecutionError: bad option, unreachable scheduler, workers lost more than
            ``max_retries`` times, or chunks not accounted for exactly once.
    """
    if on_interrupt not in ("raise", "partial"):
        raise ExecutionError(f"on_interrupt = {on_interrupt!r} is not 'raise' or 'partial'")
    chunks = list(chunks)
    kind, client, workers = _resolve(executor, scheduler, workers, len(chunks))
    method = pick_start_method(start_method) if kind == "processes" else None
    if not chunks:
        return ChunkResults(executor=kind)
    bar = None
    if progress:
        from tqdm import tqdm

        # disable=None: no bar when stderr is not a terminal (a log file, a pipe, CI)
        bar = tqdm(total=len(chunks), desc=desc, unit="chunk", leave=False, disable=None)
    run = _Run(len(chunks), bar)
    interrupted = False
    own: tuple = ()
    try:
        if kind == "serial":
            with _one_thread():
                ctx = initializer(*initargs)
                for i, c in enumerate(chunks):
                    run.store(i, fn(ctx, *c))
        elif kind == "processes":
            _run_processes(fn, chunks, run, initializer, initargs, workers, max_retries, method)
        else:
            if client is None:
                if scheduler is not None:
                    client = connect(scheduler)
                    own = (client,)
                else:
                    cluster, client = local_cluster(workers)
                    own = (client, cluster)
            _run_dask(fn, chunks, run, initializer, initargs, client, max_retries)
    except KeyboardInterrupt:
        if on_interrupt == "raise":
            raise
        interrupted = True
    finally:
        for obj in own:  # closing a dying cluster must not mask the result
            with contextlib.suppress(Exception):
                obj.close()
        if bar is not None:
            bar.close()
    done = sorted(run.results)
    if not interrupted and done != list(range(len(chunks))):
        missing = sorted(set(range(len(chunks))) - set(done))
        raise ExecutionError(f"chunks {missing[:10]} did not return ({len(missing)} missing)")
    return ChunkResults(
        [run.results[i] for i in done],
        indices=done,
        n_chunks=len(chunks),
        interrupted=interrupted,
        executor=kind,
        workers=1 if kind == "serial" else run.workers,
        resubmitted=run.resubmitted,
        restarts=run.restarts,
        start_method=method,
    )
