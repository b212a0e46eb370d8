"""Run a job split into chunks on Dask, storing each finished chunk so a rerun resumes.

One code path for every engine: the job is a top-level function ``func(arg) -> dict of
arrays`` and one small argument per chunk (each chunk builds its own poses, so nothing large
travels to the workers). The engine is

- in-process (the default): Dask's synchronous local scheduler, no cluster, no pickling; the
  IK kernels spread each chunk's poses over numba's threads (all cores, :mod:`.ik.threads`);
- ``workers=N``: a ``dask.distributed.LocalCluster`` of N worker processes with one thread
  and one numba thread each, every socket of it (scheduler, workers, nannies, dashboard)
  bound to 127.0.0.1, every connection TLS with a throw-away certificate of this run (no other
  local process can join it or run code in it); it pays only for long runs (``benchmarks/scaling.py``);
- ``scheduler="tcp://host:port"``: an existing ``dask.distributed`` cluster. Its results are
  unpickled in this process, so that cluster can run any code here: use only clusters you trust.

Results come back to this process, which writes each chunk into a :class:`.ChunkStore` as
soon as it arrives (atomically, so a kill leaves no half chunk). Workers therefore need no
shared file system. Every chunk, loaded or computed, is checked against the job's
:class:`.Layout` (shapes, dtypes, value ranges): a stored chunk that fails is recomputed, a
computed one stops the run (:class:`BadResult`), so nothing invalid is ever mixed in.
"""

from __future__ import annotations

import contextlib
import logging
import math
import signal
import sys
import threading
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import numpy as np

from . import __version__
from ._jit import _source_hash
from .chunkstore import (  # noqa: F401  (re-exported: the store is part of this module's API)
    ChunkResult,
    ChunkStore,
    Field,
    Layout,
    RunError,
    StoreBusy,
    StoreError,
    StoreMismatch,
    Validator,
    remove_store,
)

LOOPBACK = "127.0.0.1"


class EngineError(RunError):
    """The engine failed: scheduler unreachable or lost."""


class BadResult(RunError):
    """A freshly computed chunk is not what the job can produce (a bug or a hostile cluster)."""


@dataclass(frozen=True)
class Engine:
    """Where chunks run: in-process (default), ``workers`` local processes, or ``scheduler``.

    ``connect_timeout`` (seconds) bounds the wait for ``scheduler``; an unreachable one is an
    :class:`EngineError` after that long. Results from ``scheduler`` are unpickled here: that
    cluster can run code in this process, so use only clusters you trust.
    """

    workers: int | None = None
    scheduler: str | None = None
    connect_timeout: float = 10.0

    def __post_init__(self) -> None:
        if self.workers is not None and self.scheduler is not None:
            raise ValueError("give either workers (a new LocalCluster) or scheduler (an existing cluster), not both")
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")
        if not (math.isfinite(self.connect_timeout) and self.connect_timeout > 0):
            raise ValueError(f"connect_timeout must be a positive number of seconds, got {self.connect_timeout}")

    def describe(self) -> str:
        if self.scheduler is not None:
            return f"dask.distributed cluster at {self.scheduler}"
        if self.workers is not None:
            return f"dask.distributed LocalCluster, {self.workers} worker process(es)"
        return "in-process (dask synchronous scheduler)"


@contextlib.contextmanager
def _client(engine: Engine) -> Iterator[Any]:
    from distributed import Client, LocalCluster

    if engine.scheduler is not None:
        try:
            client = Client(engine.scheduler, timeout=engine.connect_timeout)
        except (OSError, ValueError) as exc:  # distributed's connect timeout is an OSError
            raise EngineError(f"cannot reach scheduler {engine.scheduler}: {exc}") from None
        with client:
            yield client
        return
    # Everything on loopback: the scheduler and worker sockets (host) and the scheduler's
    # HTTP server (dashboard_address; None would not switch it off but bind a fixed 8787), on
    # a free port so two clusters on one machine do not fight over it.
    # One numba thread per worker process: the processes are the parallelism (in-process runs
    # use numba's threads instead, transpressor.ik.threads), so N workers use N cores, not N^2.
    # Loopback is not private: any local process (any user) could connect to a plain tcp://
    # scheduler and run code in the workers and, through client.run, here. So the cluster speaks
    # TLS with mutual authentication, on a throw-away CA and certificate made for this run
    # (Security.temporary, kept in memory and handed to the workers it spawns): only holders of
    # that key, this process and its workers, can connect.
    security = _local_security()
    with LocalCluster(
        n_workers=engine.workers, threads_per_worker=1, processes=True, host=LOOPBACK, protocol="tls://", security=security,
        dashboard_address=f"{LOOPBACK}:0", silence_logs=logging.ERROR, env={"NUMBA_NUM_THREADS": "1"},
    ) as cluster, Client(cluster, security=security) as client:
        yield client


def _local_security():
    """TLS credentials for one LocalCluster: a fresh self-signed CA and key, required on every connection."""
    from distributed.security import Security

    try:
        return Security.temporary()  # require_encryption=True: no plain-tcp peer is accepted
    except ImportError as exc:  # Security.temporary needs the cryptography package (a dependency)
        raise EngineError(f"cannot secure the local cluster: {exc}; install the 'cryptography' package") from None


def _run_local(func, todo: list[tuple[int, Any]], on_result: Callable[[int, ChunkResult], None]) -> None:
    import dask
    from dask.callbacks import Callback

    tasks = [dask.delayed(func, pure=True)(arg, dask_key_name=f"chunk-{i}") for i, arg in todo]
    index = {f"chunk-{i}": i for i, _ in todo}

    def posttask(key, result, dsk, state, worker_id):
        if key in index:
            on_result(index[key], result)

    with Callback(posttask=posttask):
        dask.compute(*tasks, scheduler="synchronous")


def _run_distributed(func, todo, on_result, engine: Engine) -> None:
    from distributed import as_completed
    from distributed.comm import CommClosedError

    run = uuid.uuid4().hex[:12]  # keys are global on a shared cluster: never reuse another job's
    with _client(engine) as client:
        futures = client.map(func, [a for _, a in todo], key=[f"transpressor-{run}-chunk-{i}" for i, _ in todo], pure=False)
        index = {f.key: i for f, (i, _) in zip(futures, todo)}
        try:
            for fut, result in as_completed(futures, with_results=True):
                on_result(index[fut.key], result)
        except CommClosedError as exc:  # the cluster went away mid-run (finished chunks are stored)
            raise EngineError(f"lost {engine.describe()}: {exc}") from None


@contextlib.contextmanager
def _stop_between_chunks() -> Iterator[Callable[[], bool]]:
    """In-process runs: Ctrl-C stops at the next chunk boundary (a KeyboardInterrupt raised
    inside a numba kernel surfaces as a SystemError instead); a second Ctrl-C interrupts at once."""
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    hit: list[bool] = []

    def handler(signum, frame):
        if hit:
            raise KeyboardInterrupt
        hit.append(True)
        print("\nstopping after the running chunk (Ctrl-C again to abort now)", file=sys.stderr, flush=True)

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield lambda: bool(hit)
    finally:
        signal.signal(signal.SIGINT, previous)


def run_chunks(
    func: Callable[[Any], ChunkResult],
    args: Sequence[Any],
    *,
    engine: Engine = Engine(),
    store: ChunkStore | None = None,
    validate: Validator | None = None,
    progress: bool = True,
    desc: str = "chunks",
) -> list[ChunkResult]:
    """``[func(a) for a in args]``, chunk by chunk on ``engine``, resuming from ``store``.

    ``func`` must be a module-level function (workers import it) returning a dict of
    arrays. Chunks in ``store`` that pass its checks and ``validate(i, result)`` (None: valid,
    else the problem) are loaded, not recomputed; the others are recomputed. Each new result must
    pass ``validate`` (else :class:`BadResult`) and is saved as it arrives, so an interrupted
    run loses at most the chunks in flight.
    """
    from tqdm.auto import tqdm

    n = len(args)
    results: list[ChunkResult | None] = [store.load(i, validate) if store is not None else None for i in range(n)]
    todo = [(i, args[i]) for i in range(n) if results[i] is None]
    bar = tqdm(total=n, initial=n - len(todo), desc=desc, unit="chunk", disable=not progress, leave=False)

    def on_result(i: int, result: ChunkResult) -> None:
        problem = validate(i, result) if validate is not None else None
        if problem is not None:
            raise BadResult(f"chunk {i} as computed by {engine.describe()}: {problem}; not stored")
        results[i] = result
        if store is not None:
            store.save(i, result)
        bar.update(1)
        if stop_requested():
            raise KeyboardInterrupt

    local = engine.workers is None and engine.scheduler is None
    # In-process, Ctrl-C waits for the chunk boundary. On a cluster the client only waits, so
    # Ctrl-C raises at once: deferring it could wait forever, since a terminal's Ctrl-C also
    # reaches (and stops) the LocalCluster's workers.
    with _stop_between_chunks() if local else contextlib.nullcontext(lambda: False) as stop_requested:
        try:
            if todo and local:
                _run_local(func, todo, on_result)
            elif todo:
                _run_distributed(func, todo, on_result, engine)
        finally:
            bar.close()
    return results  # type: ignore[return-value]


def run_ranges(
    func: Callable[[tuple[Any, int, int]], ChunkResult],
    payload: Any,
    total: int,
    step: int,
    *,
    job: dict[str, Any],
    layout: Layout,
    engine: Engine = Engine(),
    store: Path | None = None,
    progress: bool = True,
    desc: str = "chunks",
) -> ChunkResult:
    """Items ``0..total-1`` in chunks ``func((payload, start, stop))`` of ``step`` items,
    concatenated along the first axis; each chunk must be a valid ``layout`` of its items.

    The store at ``store`` (locked for the run) is keyed by ``job`` with ``step``, this
    package's version and the hash of its compiled solver's sources (:mod:`._jit`; a version
    number stays put while the solver changes), since all of them decide what a chunk holds.
    """
    bounds = [(a, min(a + step, total)) for a in range(0, total, step)]
    args = [(payload, a, b) for a, b in bounds]

    def validate(i: int, result: ChunkResult) -> str | None:
        return layout.problem(result, bounds[i][1] - bounds[i][0])

    with contextlib.ExitStack() as stack:
        st = None
        if store is not None:
            st = stack.enter_context(ChunkStore(store, {"code": f"transpressor {__version__} (kernels {_source_hash()})", **job, "step": step}))
        parts = run_chunks(func, args, engine=engine, store=st, validate=validate, progress=progress, desc=desc)
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
