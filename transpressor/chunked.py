"""Run a job split into chunks on Dask, storing each finished chunk so a rerun resumes.

One code path for every engine: the job is a top-level function ``func(arg) -> dict of
arrays`` and one small argument per chunk (each chunk builds its own poses, so nothing large
travels to the workers). The engine is

- in-process (the default): Dask's synchronous local scheduler, no cluster, no pickling;
- ``workers=N``: a ``dask.distributed.LocalCluster`` of N single-threaded worker processes
  (numba kernels hold the GIL, so processes, not threads, give the parallelism);
- ``scheduler="tcp://host:port"``: an existing ``dask.distributed`` cluster.

Results come back to this process, which writes each chunk as ``chunk_00012.npz`` as soon as
it arrives (atomically, so a kill leaves no half chunk). Workers therefore need no shared
file system. ``job.json`` in the same directory records what the chunks were made for; a
store made for a different job is refused instead of silently mixed in.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import signal
import sys
import threading
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import numpy as np

ChunkResult = dict[str, np.ndarray]


@dataclass(frozen=True)
class Engine:
    """Where chunks run: in-process (default), ``workers`` local processes, or ``scheduler``."""

    workers: int | None = None
    scheduler: str | None = None

    def __post_init__(self) -> None:
        if self.workers is not None and self.scheduler is not None:
            raise ValueError("give either workers (a new LocalCluster) or scheduler (an existing cluster), not both")
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")

    def describe(self) -> str:
        if self.scheduler is not None:
            return f"dask.distributed cluster at {self.scheduler}"
        if self.workers is not None:
            return f"dask.distributed LocalCluster, {self.workers} worker process(es)"
        return "in-process (dask synchronous scheduler)"


class StoreMismatch(ValueError):
    """The chunk store holds chunks of a different job."""


class ChunkStore:
    """A directory of finished chunks of one job (``job.json`` + ``chunk_NNNNN.npz``)."""

    def __init__(self, path: Path, job: dict[str, Any]):
        self.path = Path(path)
        self.job = json.loads(json.dumps(job))  # normalise tuples to lists for the comparison
        spec = self.path / "job.json"
        if spec.exists():
            old = json.loads(spec.read_text())
            if old != self.job:
                raise StoreMismatch(
                    f"{self.path} holds chunks of a different job; delete it (or pass --fresh) to start over"
                )
        else:
            self.path.mkdir(parents=True, exist_ok=True)
            spec.write_text(json.dumps(self.job, indent=1, sort_keys=True))

    def _file(self, i: int) -> Path:
        return self.path / f"chunk_{i:05d}.npz"

    def done(self, n: int) -> set[int]:
        return {i for i in range(n) if self._file(i).exists()}

    def load(self, i: int) -> ChunkResult:
        with np.load(self._file(i)) as z:
            return {k: z[k] for k in z.files}

    def save(self, i: int, result: ChunkResult) -> None:
        tmp = self.path / f".chunk_{i:05d}.{os.getpid()}.npz"
        np.savez(tmp, **result)
        os.replace(tmp, self._file(i))



def remove_store(path: Path) -> None:
    """Delete a chunk store: only its own files (``--store`` may name a directory that holds more)."""
    path = Path(path)
    if not path.is_dir():
        return
    for f in [path / "job.json", *path.glob("chunk_*.npz"), *path.glob(".chunk_*.npz")]:
        f.unlink(missing_ok=True)
    with contextlib.suppress(OSError):
        path.rmdir()  # only if nothing else is in it


@contextlib.contextmanager
def _client(engine: Engine) -> Iterator[Any]:
    from distributed import Client, LocalCluster

    if engine.scheduler is not None:
        with Client(engine.scheduler) as client:
            yield client
        return
    # ":0": the scheduler's HTTP server (it cannot be switched off) on a free port, so that
    # two clusters on one machine do not fight over 8787.
    with LocalCluster(
        n_workers=engine.workers, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.ERROR
    ) as cluster, Client(cluster) as client:
        yield client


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

    run = uuid.uuid4().hex[:12]  # keys are global on a shared cluster: never reuse another job's
    with _client(engine) as client:
        futures = client.map(func, [a for _, a in todo], key=[f"transpressor-{run}-chunk-{i}" for i, _ in todo], pure=False)
        index = {f.key: i for f, (i, _) in zip(futures, todo)}
        for fut, result in as_completed(futures, with_results=True):
            on_result(index[fut.key], result)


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
    progress: bool = True,
    desc: str = "chunks",
) -> list[ChunkResult]:
    """``[func(a) for a in args]``, chunk by chunk on ``engine``, resuming from ``store``.

    ``func`` must be a module-level function (workers import it) returning a dict of
    arrays. Chunks already in ``store`` are loaded, not recomputed; each new result is saved
    there as it arrives, so an interrupted run loses at most the chunks in flight.
    """
    from tqdm.auto import tqdm

    n = len(args)
    results: list[ChunkResult | None] = [None] * n
    done = store.done(n) if store is not None else set()
    for i in done:
        results[i] = store.load(i)
    todo = [(i, args[i]) for i in range(n) if i not in done]
    bar = tqdm(total=n, initial=len(done), desc=desc, unit="chunk", disable=not progress, leave=False)

    def on_result(i: int, result: ChunkResult) -> None:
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
    engine: Engine = Engine(),
    store: Path | None = None,
    progress: bool = True,
    desc: str = "chunks",
) -> ChunkResult:
    """Items ``0..total-1`` in chunks ``func((payload, start, stop))`` of ``step`` items,
    concatenated along the first axis; ``job`` (with ``step``) keys the store at ``store``."""
    bounds = [(a, min(a + step, total)) for a in range(0, total, step)]
    st = ChunkStore(store, {**job, "step": step}) if store is not None else None
    parts = run_chunks(func, [(payload, a, b) for a, b in bounds], engine=engine, store=st, progress=progress, desc=desc)
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
