"""A resumable store of finished chunks of one job: one directory, checked chunk by chunk.

Layout of a store directory:

- ``job.json``: the job spec, to refuse (rather than mix) a store made for other parameters
  and for people to read;
- ``chunk_00012.npz``: one finished chunk, its payload arrays plus a ``__chunk__`` record
  ``{"job": <job id>, "index": 12, "sha256": <payload digest>}``;
- ``.lock``: the lock of the run using the store (its pid inside).

Why every chunk carries the job's identity: ``job.json`` alone says nothing about files that
were copied in, left over from an earlier job whose ``job.json`` was lost, or damaged. On load a
chunk must name this job (the hash of its canonical spec) and this index, its payload must match
its checksum, and it must have the shapes, dtypes and values the job can produce (a
:class:`Layout`). Anything else is rejected with a one-line warning naming the file and
recomputed; a file that cannot be removed is a :class:`StoreError` naming it.

Why an exclusive lock rather than a private directory per run: a store exists so that a rerun
resumes; per-run directories would either give that up or need the same ownership rule to decide
which directory a rerun may take over. ``fcntl.flock`` is released by the kernel when the holding
process dies (also on ``kill -9``), so a crashed run never leaves a stale lock, and a second run on
the same store fails at once (:class:`StoreBusy`) instead of both writing and deleting the same
files.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

ChunkResult = dict[str, np.ndarray]
Validator = Callable[[int, ChunkResult], "str | None"]  # (chunk index, payload) -> problem or None

META = "__chunk__"  # the npz member holding a chunk's record
LOCK = ".lock"
log = logging.getLogger(__name__)


class RunError(RuntimeError):
    """A chunked run cannot go on (store in use, unremovable bad chunk, bad result, lost cluster)."""


class StoreError(RunError):
    """The chunk store cannot be used as it is."""


class StoreBusy(StoreError):
    """Another run holds the store's lock."""


class StoreMismatch(ValueError):
    """The chunk store's ``job.json`` describes a different job."""


def canonical(job: Mapping[str, Any]) -> str:
    """The job spec as canonical JSON (sorted keys, tuples as lists, no spaces)."""
    return json.dumps(job, sort_keys=True, separators=(",", ":"), allow_nan=False)


def job_id(job: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical job spec: the identity every chunk of the job carries."""
    return hashlib.sha256(canonical(job).encode()).hexdigest()


def payload_digest(result: Mapping[str, np.ndarray]) -> str:
    """SHA-256 over the arrays of a chunk: names, dtypes, shapes and bytes, in name order."""
    h = hashlib.sha256()
    for name in sorted(result):
        a = np.ascontiguousarray(result[name])
        h.update(json.dumps([name, a.dtype.str, list(a.shape)]).encode())
        h.update(a.tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class Field:
    """One array of a chunk: shape ``(items, *tail)``, ``dtype``, values in ``[lo, hi]`` (if given)."""

    dtype: str
    tail: tuple[int, ...] = ()
    lo: float | None = None
    hi: float | None = None


@dataclass(frozen=True)
class Layout:
    """What a valid chunk of ``items`` items is: exactly these fields, plus an optional ``rule``
    across fields (``payload -> problem or None``) for invariants a range cannot express."""

    fields: Mapping[str, Field]
    rule: Callable[[ChunkResult], str | None] | None = field(default=None, compare=False)

    def problem(self, result: Mapping[str, np.ndarray], items: int) -> str | None:
        """Why ``result`` is not a valid chunk of ``items`` items, or None if it is."""
        if set(result) != set(self.fields):
            return f"has arrays {sorted(result)}, expected {sorted(self.fields)}"
        for name, f in self.fields.items():
            a = np.asarray(result[name])
            if a.dtype != np.dtype(f.dtype):
                return f"{name} has dtype {a.dtype}, expected {np.dtype(f.dtype)}"
            if a.shape != (items, *f.tail):
                return f"{name} has shape {a.shape}, expected {(items, *f.tail)}"
            if a.size and ((f.lo is not None and a.min() < f.lo) or (f.hi is not None and a.max() > f.hi)):
                return f"{name} has values in [{a.min()}, {a.max()}], outside [{f.lo}, {f.hi}]"
        return self.rule(dict(result)) if self.rule is not None else None


def _acquire(path: Path) -> int:
    """Create ``path`` if needed and take its lock without waiting; returns the lock's fd."""
    while True:
        path.mkdir(parents=True, exist_ok=True)
        try:
            fd = os.open(path / LOCK, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except FileNotFoundError:  # the store was removed between mkdir and open
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise StoreBusy(f"store {path} is in use by another run (pid {holder})") from None
        # The holder may have removed the store (and unlinked this very lock file) between our
        # open and flock: a lock on an unlinked file guards nothing, so start again.
        try:
            st = os.stat(path / LOCK)
            current = (st.st_dev, st.st_ino) == (os.fstat(fd).st_dev, os.fstat(fd).st_ino)
        except FileNotFoundError:
            current = False
        if current:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            return fd
        os.close(fd)


def _own_files(path: Path) -> list[Path]:
    return [path / "job.json", *path.glob("chunk_*.npz"), *path.glob(".chunk_*.npz"), *path.glob(".job.*.json")]


class ChunkStore:
    """The finished chunks of one job in directory ``path``, held under an exclusive lock.

    Opening takes the lock (:class:`StoreBusy` if another run has it) and checks ``job.json``
    (:class:`StoreMismatch` if it names another job); :meth:`close` (or leaving a ``with``
    block) releases the lock. Chunks are identified by :func:`job_id` of ``job``.
    """

    def __init__(self, path: Path, job: Mapping[str, Any]):
        self.path = Path(path)
        self.job = json.loads(canonical(job))  # tuples -> lists, as job.json reads back
        self.id = job_id(job)
        self._fd: int | None = _acquire(self.path)
        try:
            self._check_spec()
            for tmp in self.path.glob(".chunk_*.npz"):  # half-written by a killed run; we hold the lock
                tmp.unlink(missing_ok=True)
        except BaseException:
            self.close()
            raise

    def _check_spec(self) -> None:
        spec = self.path / "job.json"
        try:
            old = json.loads(spec.read_text())
        except FileNotFoundError:
            old = None
        except (OSError, ValueError) as exc:
            log.warning("%s is unreadable (%s); rewriting it, chunks are checked one by one", spec, exc)
            old = None
        if old is not None and old != self.job:
            raise StoreMismatch(f"{self.path} holds chunks of a different job; delete it (or pass --fresh) to start over")
        if old is None:
            tmp = self.path / f".job.{os.getpid()}.json"
            tmp.write_text(json.dumps(self.job, indent=1, sort_keys=True))
            os.replace(tmp, spec)

    def close(self) -> None:
        """Release the lock (idempotent)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> "ChunkStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _file(self, i: int) -> Path:
        return self.path / f"chunk_{i:05d}.npz"

    def done(self, n: int) -> set[int]:
        """Indices below ``n`` with a chunk file (not yet checked)."""
        return {i for i in range(n) if self._file(i).exists()}

    def load(self, i: int, validate: Validator | None = None) -> ChunkResult | None:
        """Chunk ``i`` if its file is present and valid; None if absent or rejected.

        A rejected file is removed (so it will be recomputed) with a one-line warning naming it
        and why; if it cannot be removed, :class:`StoreError`.
        """
        f = self._file(i)
        if not os.path.lexists(f):
            return None
        try:
            with np.load(f, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            problem = f"unreadable ({type(exc).__name__}: {exc})"
        else:
            problem = self._problem(i, data) or (validate(i, data) if validate is not None else None)
            if problem is None:
                return data
        log.warning("%s: %s; recomputing it", f, problem)
        try:
            f.unlink()
        except OSError as exc:
            raise StoreError(f"{f}: {problem}, and it cannot be removed ({exc.strerror}); delete it by hand") from None
        return None

    def _problem(self, i: int, data: ChunkResult) -> str | None:
        """Identity, index and checksum of a loaded chunk (``data`` loses its record)."""
        raw = data.pop(META, None)
        try:
            rec = json.loads(str(raw[()])) if raw is not None else None
            job, index, digest = rec["job"], rec["index"], rec["sha256"]
        except (TypeError, ValueError, KeyError, IndexError):
            return "has no valid chunk record (not written for this job)"
        if job != self.id:
            return f"belongs to another job (id {str(job)[:12]}..., this job is {self.id[:12]}...)"
        if index != i:
            return f"is chunk {index}, not chunk {i}"
        if digest != payload_digest(data):
            return "checksum mismatch (damaged)"
        return None

    def save(self, i: int, result: ChunkResult) -> None:
        """Write chunk ``i`` with its record; atomically (temp file + rename), so a kill leaves
        either no file or a whole one."""
        if META in result:
            raise ValueError(f"a chunk may not have an array named {META!r}")
        record = json.dumps({"job": self.id, "index": i, "sha256": payload_digest(result)})
        tmp = self.path / f".chunk_{i:05d}.{os.getpid()}.npz"
        with open(tmp, "wb") as fh:
            np.savez(fh, **result, **{META: np.array(record)})
        os.replace(tmp, self._file(i))


def remove_store(path: Path) -> None:
    """Delete a chunk store: only its own files (``--store`` may name a directory that holds more).

    Takes the store's lock first, so a store in use is never pulled away from its run
    (:class:`StoreBusy`); the lock file goes last, while still held (see :func:`_acquire`).
    """
    path = Path(path)
    if not path.is_dir():
        return
    fd = _acquire(path)
    try:
        for f in _own_files(path):
            f.unlink(missing_ok=True)
        (path / LOCK).unlink(missing_ok=True)
    finally:
        os.close(fd)
    try:
        path.rmdir()  # only if nothing else is in it
    except OSError:
        pass
