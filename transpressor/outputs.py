"""Atomic output files: every file a command writes appears whole or not at all.

Each output is written to a fresh temporary file in the target's own directory (so the final
rename stays on one file system), flushed to disk, then renamed over the target with
``os.replace``. Hence

- a write that fails midway (a full disk, a crash, an exception of the writer) leaves the old
  file as it was and no temporary behind;
- two runs writing the same path each write their own temporary: the last rename wins, and
  the file is always one complete output, never interleaved bytes;
- a symbolic link at the target is replaced by the file, not written through.

Errors are ``OSError`` naming the target file (``No space left on device: out/map.png``), which
the CLI prints as one line.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import IO, Callable, Iterator

__all__ = ["atomic_file", "staged", "write_with", "write_bytes", "write_text", "savefig", "save_npy", "savez_compressed"]


def _mode_for(path: Path) -> int:
    """The permission bits the file would get from a plain ``open``: those of the file it
    replaces, else 0o666 less the umask (``mkstemp`` makes 0o600)."""
    try:
        return os.stat(path).st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike, mode: str = "wb") -> Iterator[IO]:
    """Open a temporary file next to ``path`` for writing; on a clean exit it replaces ``path``.

    ``mode`` is ``"wb"`` or ``"w"`` (text, UTF-8). On any exception the temporary file is removed
    and ``path`` is untouched; ``OSError`` is re-raised naming ``path``.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w', got {mode!r}")
    path = Path(path)
    parent = path.parent
    tmp = None
    try:
        parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, mode, **({"encoding": "utf-8"} if mode == "w" else {})) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _mode_for(path))
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


@contextlib.contextmanager
def staged(*paths: str | os.PathLike) -> Iterator[list[Path]]:
    """Temporary paths for files that belong together (a plot and its data), renamed onto
    ``paths`` only when the block ends cleanly: then all are replaced, else none.

    Each temporary keeps its target's suffix (writers choose their format by it); errors name
    the target, not the temporary.
    """
    targets = [Path(p) for p in paths]
    temps: list[Path] = []
    try:
        for t in targets:
            t.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=t.parent, prefix=f".{t.name}.", suffix=f".tmp{t.suffix}")
            os.close(fd)
            temps.append(Path(tmp))
        try:
            yield temps
        except OSError as exc:
            name = {str(tmp): str(t) for tmp, t in zip(temps, targets)}.get(str(exc.filename), exc.filename)
            raise OSError(exc.errno, exc.strerror or str(exc), name) from exc
        for tmp, t in zip(temps, targets):
            try:
                os.chmod(tmp, _mode_for(t))
                os.replace(tmp, t)
            except OSError as exc:
                raise OSError(exc.errno, exc.strerror or str(exc), str(t)) from exc
    finally:
        for tmp in temps:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def write_with(path: str | os.PathLike, writer: Callable[[IO], object], mode: str = "wb") -> Path:
    """``writer(file)`` into a temporary file that then atomically becomes ``path``."""
    with atomic_file(path, mode) as fh:
        writer(fh)
    return Path(path)


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Atomically write ``data`` to ``path``."""
    return write_with(path, lambda fh: fh.write(data))


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Atomically write ``text`` (UTF-8) to ``path``."""
    return write_with(path, lambda fh: fh.write(text), mode="w")


def savefig(fig, path: str | os.PathLike, **kw) -> Path:
    """``fig.savefig`` atomically; the format comes from ``path``'s suffix (.png, .svg, .pdf)."""
    fmt = Path(path).suffix.lstrip(".").lower() or None
    return write_with(path, lambda fh: fig.savefig(fh, format=fmt, **kw))


def save_npy(path: str | os.PathLike, array) -> Path:
    """``np.save`` atomically (no pickles)."""
    import numpy as np

    return write_with(path, lambda fh: np.save(fh, array, allow_pickle=False))


def savez_compressed(path: str | os.PathLike, **arrays) -> Path:
    """``np.savez_compressed`` atomically (to exactly ``path``: no ``.npz`` is appended)."""
    import numpy as np

    return write_with(path, lambda fh: np.savez_compressed(fh, **arrays))
