"""A resumable store of finished chunks of one job: one directory, checked chunk by chunk.

Layout of a store directory:

- ``job.json``: ``{"format": "transpressor chunk store 1", "id": <job id>, "job": <spec>}``, to
  refuse (rather than mix) a store made for other parameters, to mark the directory as a store
  (only then is anything in it removed), and for people to read;
- ``chunk_00012.npz``: one finished chunk, its payload arrays plus a ``__chunk__`` record
  ``{"job": <job id>, "index": 12, "sha256": <payload digest>}``;
- ``.lock``: the lock of the run using the store (its pid inside).

Why every chunk carries the job's identity: ``job.json`` alone says nothing about files that
were copied in, left over from an earlier job whose ``job.json`` was lost, or damaged. On load a
chunk must name this job (the hash of its canonical spec) and this index, its payload must match
its checksum, and it must have the shapes, dtypes and values the job can produce (a
:class:`Layout`). Anything else is rejected with a one-line warning naming the file and
recomputed; a file that cannot be removed is a :class:`StoreError` naming it.

Files of the store are opened without following symbolic links (``O_NOFOLLOW``) and only if
they are regular files (a FIFO would block the run), and a chunk's sizes are checked against the
bytes on disk before anything is allocated (a forged ``.npy`` header is a rejected chunk, not a
terabyte allocation). A directory is used or emptied only if its ``job.json`` is a store's (or it
has none and every file named like a chunk is provably a store's chunk): an arbitrary
``--store`` never loses a file. A store that cannot be written is used read-only.

Why an exclusive lock rather than a private directory per run: a store exists so that a rerun
resumes; per-run directories would either give that up or need the same ownership rule to decide
which directory a rerun may take over. ``fcntl.flock`` is released by the kernel when the holding
process dies (also on ``kill -9``), so a crashed run never leaves a stale lock, and a second run on
the same store fails at once (:class:`StoreBusy`) instead of both writing and deleting the same
files.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import logging
import math
import os
import re
import stat
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

ChunkResult = dict[str, np.ndarray]
Validator = Callable[[int, ChunkResult], "str | None"]  # (chunk index, payload) -> problem or None

META = "__chunk__"  # the npz member holding a chunk's record
LOCK = ".lock"
STORE_FORMAT = "transpressor chunk store 1"  # job.json's "format": what marks a directory as a store
CHUNK_NAME = re.compile(r"chunk_(\d{5,})\.npz")
TEMP_NAME = re.compile(r"\.(chunk_\d{5,}|job)\.[A-Za-z0-9_]+\.(npz|json)")  # save()'s and _check_spec()'s temporaries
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


# ----------------------------------------------------------------------------- reading files safely
class _Refused(Exception):
    """A store entry that is not read (a symbolic link, not a regular file, too large)."""


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISLNK, "a symbolic link, not followed"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISDIR, "a directory"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device")):
        if test(mode):
            return name
    return "not a regular file"


def _open_regular(path: Path) -> int:
    """Read-only fd of the regular file ``path``. Never follows a symbolic link (``O_NOFOLLOW``),
    never blocks on a FIFO (checked with ``lstat`` first, opened ``O_NONBLOCK`` in case it is
    swapped in between); :class:`_Refused` for anything but a regular file."""
    st = os.lstat(path)
    if not stat.S_ISREG(st.st_mode):
        raise _Refused(f"is {_kind(st.st_mode)}")
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise _Refused("is a symbolic link, not followed") from None
        raise
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise _Refused(f"is {_kind(mode)}")
    return fd


def _read_array(member, name: str, room: int) -> np.ndarray:
    """One ``.npy`` member, its header checked before anything is allocated: the array it claims
    must be exactly the ``room`` bytes the member holds (a forged shape cannot ask for more)."""
    version = np.lib.format.read_magic(member)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(member)
    elif version == (2, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(member)
    else:
        raise ValueError(f"{name}: npy format {version[0]}.{version[1]}, not one this store writes")
    if dtype.hasobject or dtype.itemsize == 0:
        raise ValueError(f"{name}: dtype {dtype} is not one this store writes")
    nbytes = math.prod(shape) * dtype.itemsize  # Python ints: no overflow
    if nbytes != room - member.tell():
        raise ValueError(f"{name}: header claims shape {shape} of {dtype} ({nbytes:,} bytes) in a member of {room:,} bytes")
    buf = bytearray(nbytes)
    if member.readinto(buf) != nbytes:
        raise EOFError(f"{name}: ends early")
    return np.frombuffer(buf, dtype=dtype).reshape(shape, order="F" if fortran else "C")


def _read_npz(path: Path) -> ChunkResult:
    """The arrays of the ``np.savez`` archive at ``path``, reading at most the file's size.

    Only what :meth:`ChunkStore.save` writes is accepted (uncompressed ``.npy`` members, no
    pickles), and every size is checked against the bytes on disk before it is used, so a forged
    header fails here instead of asking for terabytes."""
    fd = _open_regular(path)
    with os.fdopen(fd, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        with zipfile.ZipFile(fh) as zf:
            out = {}
            for info in zf.infolist():
                name = info.filename
                if not name.endswith(".npy"):
                    raise ValueError(f"member {name!r} is not an array")
                if info.compress_type != zipfile.ZIP_STORED or info.file_size != info.compress_size or info.file_size > size:
                    raise ValueError(f"member {name!r} claims {info.file_size:,} bytes stored in {info.compress_size:,}, in a file of {size:,}")
                with zf.open(info) as member:
                    out[name[:-4]] = _read_array(member, name, info.file_size)
    return out


def _read_json(path: Path, limit: int = 1 << 20) -> Any:
    fd = _open_regular(path)
    with os.fdopen(fd, "rb") as fh:
        raw = fh.read(limit + 1)
    if len(raw) > limit:
        raise _Refused(f"is over {limit:,} bytes")
    return json.loads(raw)


def _chunk_record(data: ChunkResult) -> dict | None:
    """The ``__chunk__`` record of a loaded chunk (removed from ``data``), if well-formed."""
    raw = data.pop(META, None)
    try:
        rec = json.loads(str(raw[()])) if raw is not None else None
        return rec if isinstance(rec["job"], str) and isinstance(rec["index"], int) and isinstance(rec["sha256"], str) else None
    except (TypeError, ValueError, KeyError, IndexError):
        return None


def _written_by_a_store(f: Path) -> bool:
    """Whether ``f`` is provably a chunk written by :meth:`ChunkStore.save` (of any job): a regular
    file whose record names its index and whose payload matches the record's checksum."""
    m = CHUNK_NAME.fullmatch(f.name)
    try:
        data = _read_npz(f)
    except (_Refused, OSError, ValueError, EOFError, zipfile.BadZipFile):
        return False
    rec = _chunk_record(data)
    return m is not None and rec is not None and rec["index"] == int(m.group(1)) and rec["sha256"] == payload_digest(data)


def _write_denied(exc: OSError) -> bool:
    return exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS)


# ----------------------------------------------------------------------------- the lock
def _check_path(path: Any) -> Path:
    if path is None or (isinstance(path, (str, bytes)) and not path.strip()):
        # Path("") is the current directory: a store there would mix with (and could remove) the user's files
        raise StoreError("the chunk store path is empty; give a directory")
    return Path(path)


def _acquire(path: Path) -> tuple[int | None, bool]:
    """Create ``path`` if needed and take its lock without waiting: ``(fd, read_only)``.

    Writable store: an exclusive lock on ``.lock`` (created if needed). A store that cannot be
    written (permissions, a read-only file system) is opened read-only: a shared lock on an
    existing ``.lock`` (none if there is none), so its chunks can be reused. ``.lock`` is never
    followed if it is a symbolic link: :class:`StoreError`.
    """
    lock = path / LOCK
    while True:
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(f"cannot create store {path}: {exc.strerror or exc}") from None
        read_only = False
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, 0o644)
        except FileNotFoundError:  # the store was removed between mkdir and open
            continue
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise StoreError(f"{lock} is a symbolic link; not following it (remove it if the store is yours)") from None
            if not _write_denied(exc):
                raise StoreError(f"cannot open {lock}: {exc.strerror or exc}") from None
            read_only = True
            try:
                fd = os.open(lock, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
            except FileNotFoundError:
                return None, True  # nobody can take a lock here, nor write chunks
            except OSError as exc2:
                if exc2.errno == errno.ELOOP:
                    raise StoreError(f"{lock} is a symbolic link; not following it (remove it if the store is yours)") from None
                raise StoreError(f"cannot open {lock}: {exc2.strerror or exc2}") from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            mode = os.fstat(fd).st_mode
            os.close(fd)
            raise StoreError(f"{lock} is {_kind(mode)}, not a lock file of a chunk store")
        try:
            fcntl.flock(fd, (fcntl.LOCK_SH if read_only else fcntl.LOCK_EX) | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise StoreBusy(f"store {path} is in use by another run (pid {holder})") from None
        if read_only:
            return fd, True
        # The holder may have removed the store (and unlinked this very lock file) between our
        # open and flock: a lock on an unlinked file guards nothing, so start again.
        try:
            st = os.lstat(lock)
            current = (st.st_dev, st.st_ino) == (os.fstat(fd).st_dev, os.fstat(fd).st_ino)
        except FileNotFoundError:
            current = False
        if current:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            return fd, False
        os.close(fd)


def _entries(path: Path, pattern: re.Pattern) -> list[Path]:
    try:
        return sorted(path / n for n in os.listdir(path) if pattern.fullmatch(n))
    except FileNotFoundError:
        return []


def _store_job(path: Path) -> dict | None:
    """The record in ``path/job.json``: None if there is none; :class:`StoreError` if that file
    was not written by a chunk store (then nothing in ``path`` is ours to use or remove)."""
    spec = path / "job.json"
    if not os.path.lexists(spec):
        return None
    try:
        rec = _read_json(spec)
        ok = isinstance(rec, dict) and rec.get("format") == STORE_FORMAT and isinstance(rec.get("id"), str) and "job" in rec
    except (_Refused, OSError, ValueError) as exc:
        ok, why = False, str(exc)
    else:
        why = "no chunk-store record in it"
        if not ok and isinstance(rec, dict) and str(rec.get("code", "")).startswith("transpressor "):
            raise StoreError(f"{path} looks like a chunk store of an older transpressor (its {spec.name} has no store record); "
                             f"nothing in it is used or removed: delete it by hand to start over")
    if not ok:
        raise StoreError(
            f"{spec} was not written by a transpressor chunk store ({why}): {path} is not a store, so nothing in it "
            f"is used or removed; choose another --store"
        )
    return rec


# ----------------------------------------------------------------------------- the store
class ChunkStore:
    """The finished chunks of one job in directory ``path``, held under a lock.

    Opening takes the lock (:class:`StoreBusy` if another run has it) and checks ``job.json``
    (:class:`StoreMismatch` if it names another job, :class:`StoreError` if it is not a store's
    at all); :meth:`close` (or leaving a ``with`` block) releases the lock. Chunks are
    identified by :func:`job_id` of ``job``.

    Ownership: files are removed or replaced only in a directory whose ``job.json`` this
    class wrote. A directory without one becomes a store only if every ``chunk_NNNNN.npz`` in it
    is provably a store's chunk (:func:`_written_by_a_store`); otherwise :class:`StoreError`
    naming the file, which is left alone.

    A store that cannot be written (``read_only``) is used as it is: valid chunks are reused,
    missing or invalid ones are computed but neither stored nor removed.
    """

    def __init__(self, path: Path, job: Mapping[str, Any]):
        self.path = _check_path(path)
        self.job = json.loads(canonical(job))  # tuples -> lists, as job.json reads back
        self.id = job_id(job)
        had_dir, had_lock = os.path.lexists(self.path), os.path.lexists(self.path / LOCK)
        self._fd, self.read_only = _acquire(self.path)
        self._warned_unstored = False
        try:
            self._check_spec()
            if not self.read_only:
                for tmp in _entries(self.path, TEMP_NAME):  # half-written by a killed run; we hold the lock
                    with contextlib.suppress(FileNotFoundError):
                        os.unlink(tmp)
        except StoreError:
            if not had_lock and not self.read_only:  # not a store: leave the directory as it was found
                with contextlib.suppress(OSError):
                    os.unlink(self.path / LOCK)
                if not had_dir:
                    with contextlib.suppress(OSError):
                        self.path.rmdir()
            self.close()
            raise
        except BaseException:
            self.close()
            raise

    def _check_spec(self) -> None:
        old = _store_job(self.path)
        if old is not None:
            if old["id"] != self.id or old["job"] != self.job:
                raise StoreMismatch(f"{self.path} holds chunks of a different job; delete it (or pass --fresh) to start over")
            return
        # No job.json: the directory may be anybody's. It becomes ours only if every file that
        # bears a chunk's name is a store's chunk, so that nothing of the user's is ever replaced.
        for f in _entries(self.path, CHUNK_NAME):
            if not _written_by_a_store(f):
                raise StoreError(
                    f"{f} is not a chunk written by a transpressor chunk store, and {self.path} has no job.json: "
                    f"not using {self.path} as a store (nothing removed); choose another --store"
                )
        if self.read_only:
            return
        text = json.dumps({"format": STORE_FORMAT, "id": self.id, "job": self.job}, indent=1, sort_keys=True)
        fd, tmp = tempfile.mkstemp(dir=self.path, prefix=".job.", suffix=".json")  # O_EXCL: never through a link
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(text)
            os.replace(tmp, self.path / "job.json")
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise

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
        return {i for i in range(n) if os.path.lexists(self._file(i))}

    def load(self, i: int, validate: Validator | None = None) -> ChunkResult | None:
        """Chunk ``i`` if its file is present and valid; None if absent or rejected.

        A rejected file (unreadable, not a regular file, a forged size, another job's, failing
        its checks) is removed (so it will be recomputed) with a one-line warning naming it and
        why; if it cannot be removed, :class:`StoreError`. A read-only store keeps it.
        """
        f = self._file(i)
        if not os.path.lexists(f):
            return None
        try:
            data = _read_npz(f)
        except (_Refused, OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            problem = str(exc) if isinstance(exc, _Refused) else f"unreadable ({type(exc).__name__}: {exc})"
        else:
            problem = self._problem(i, data) or (validate(i, data) if validate is not None else None)
            if problem is None:
                return data
        if self.read_only:
            log.warning("%s: %s; the store is read-only, so it stays; recomputing it", f, problem)
            return None
        log.warning("%s: %s; recomputing it", f, problem)
        try:
            os.unlink(f)  # the entry itself: a link is removed, never its target
        except OSError as exc:
            raise StoreError(f"{f}: {problem}, and it cannot be removed ({exc.strerror}); delete it by hand") from None
        return None

    def _problem(self, i: int, data: ChunkResult) -> str | None:
        """Identity, index and checksum of a loaded chunk (``data`` loses its record)."""
        rec = _chunk_record(data)
        if rec is None:
            return "has no valid chunk record (not written for this job)"
        if rec["job"] != self.id:
            return f"belongs to another job (id {rec['job'][:12]}..., this job is {self.id[:12]}...)"
        if rec["index"] != i:
            return f"is chunk {rec['index']}, not chunk {i}"
        if rec["sha256"] != payload_digest(data):
            return "checksum mismatch (damaged)"
        return None

    def save(self, i: int, result: ChunkResult) -> None:
        """Write chunk ``i`` with its record; atomically (temp file + rename), so a kill leaves
        either no file or a whole one. A read-only store stores nothing (one warning)."""
        if META in result:
            raise ValueError(f"a chunk may not have an array named {META!r}")
        if self.read_only:
            if not self._warned_unstored:
                log.warning("store %s is read-only: chunks computed now are not stored", self.path)
                self._warned_unstored = True
            return
        record = json.dumps({"job": self.id, "index": i, "sha256": payload_digest(result)})
        fd, tmp = tempfile.mkstemp(dir=self.path, prefix=f".chunk_{i:05d}.", suffix=".npz")  # O_EXCL|O_CREAT: no link followed
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, **result, **{META: np.array(record)})
            os.replace(tmp, self._file(i))
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise


def remove_store(path: Path) -> None:
    """Delete a chunk store: only files a chunk store wrote (``--store`` may name a directory that holds more).

    Refuses (:class:`StoreError`, nothing removed) a directory whose ``job.json`` is not a store's;
    without a ``job.json``, only provable chunks (:func:`_written_by_a_store`) go. Takes the store's
    lock first, so a store in use is never pulled away from its run (:class:`StoreBusy`); the lock
    file goes last, while still held (see :func:`_acquire`). A read-only store is a :class:`StoreError`.
    """
    path = _check_path(path)
    if not path.is_dir():
        return
    rec = _store_job(path)  # before the lock: a foreign directory gets no .lock either
    fd, read_only = _acquire(path)
    try:
        if read_only:
            raise StoreError(f"store {path} is read-only: not removed")
        rec = _store_job(path)  # again, under the lock
        chunks = _entries(path, CHUNK_NAME)
        ours = chunks if rec is not None else [f for f in chunks if _written_by_a_store(f)]
        temps = _entries(path, TEMP_NAME) if rec is not None else []
        for f in [*ours, *temps, *([path / "job.json"] if rec is not None else [])]:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(f)
        left = sorted(set(chunks) - set(ours))
        if left:
            log.warning("%s: not removed, not written by a chunk store (and %d more)", left[0], len(left) - 1)
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path / LOCK)
    finally:
        if fd is not None:
            os.close(fd)
    try:
        path.rmdir()  # only if nothing else is in it
    except OSError:
        pass
