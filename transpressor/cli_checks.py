"""Errors a user can act on: one-line error reporting for the ``transpressor`` command and the
checks that run before any work starts.

Every failure of a command ends as one line on stderr, ``Error: <what, naming the option or
file>``, and a non-zero exit status (2 for usage errors, as click has it, 1 otherwise); no
traceback. Click's own usage errors keep their wording but lose the multi-line usage block
(the line ends with ``(see 'transpressor CMD --help')`` instead). Anything else a command
raises (``ValueError`` from validation, ``OSError`` from files, overflow, memory) is caught
once, at the root group (:class:`OneLineGroup`). A bug is never shown as the user's error:
an exception that none of our checks raised (:func:`is_internal`: numpy's own ``ValueError``, a
kernel's ``cannot assign slice``, a ``TypeError``), even when a command wrapped it, becomes
``internal error: <type>: <message>; this is a bug in transpressor, please report it ...``,
exit 1. ``TRANSPRESSOR_DEBUG=1`` in the environment, or ``transpressor --debug CMD``, lets
non-click exceptions through with their traceback.

Checks before starting: numbers must be finite (:data:`FINITE`), output paths writable with a
supported suffix (:func:`output_file`), pose files readable and well-formed
(:func:`load_pose_file`), and large jobs are refused unless ``--yes`` (:func:`check_size`),
with the estimate in the message.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any, Callable, Iterator

import click
import numpy as np

DEBUG_ENV = "TRANSPRESSOR_DEBUG"

IMAGE_SUFFIXES = (".png", ".svg", ".pdf")  # what matplotlib's Agg back end writes; the plots use it

# Work estimates. IK_RATE: the exact batch solver's throughput on one core (benchmarks/ik.py
# measures 32,220 poses/s). Without --yes a job may take MAX_SECONDS on one core and use
# at most MAX_MEMORY_FRACTION of the machine's memory (capped at MAX_MEMORY_BYTES).
IK_RATE = 30_000.0
MAX_SECONDS = 1800.0
MAX_MEMORY_BYTES = 4e9
MAX_MEMORY_FRACTION = 0.5
# Resident memory of one --workers LocalCluster worker process. benchmarks/worker_memory.py
# (2 workers, map 200x200 in chunks of ~4,096 poses) measured 74 MB idle and a 308 MB peak
# while solving (the solver, its kernels and one chunk's output); the guard counts the peak, rounded up.
WORKER_RSS_BYTES = 3.2e8


class OneLineError(click.ClickException):
    """A click error shown as exactly one line ``Error: ...`` on stderr."""

    def __init__(self, message: str, exit_code: int = 1):
        super().__init__(" ".join(str(message).split()))
        self.exit_code = exit_code

    def show(self, file=None) -> None:
        click.echo(f"Error: {self.format_message()}", err=True)


def describe(exc: BaseException) -> str:
    """A one-line account of an exception that the user can act on."""
    if isinstance(exc, OSError) and exc.filename is not None:
        what = exc.strerror or type(exc).__name__
        both = f"{exc.filename} -> {exc.filename2}" if exc.filename2 is not None else f"{exc.filename}"
        return f"{what}: {both}"
    text = str(exc).strip()
    if isinstance(exc, MemoryError):
        return f"out of memory ({text})" if text else "out of memory: the job is too large for this machine"
    if isinstance(exc, OverflowError):
        return f"numeric overflow ({text or 'a value is too large'}): a value given is too large"
    if isinstance(exc, FloatingPointError):
        return f"floating-point error: {text}"
    return text or type(exc).__name__


def _debug(ctx: click.Context | None) -> bool:
    if os.environ.get(DEBUG_ENV, "").strip() not in ("", "0"):
        return True
    return bool(ctx is not None and ctx.find_root().params.get("debug"))


_OWN_SOURCES = tuple(str(Path(__file__).resolve().parent.parent / d) + os.sep for d in ("transpressor", "viz"))


def is_internal(exc: BaseException) -> bool:
    """Whether ``exc`` is a bug rather than an error the user can act on.

    Our checks raise ``ValueError`` / ``RuntimeError`` / ``TypeError`` themselves, with a message
    naming the argument: the innermost frame of their traceback is a ``raise`` line of this
    package. The same types raised anywhere else (inside numpy, scipy, a compiled kernel's
    ``cannot assign slice``, a ``LinAlgError``) mean an input got past validation or a
    computation went wrong: a bug, shown as ``internal error`` (:func:`one_line_errors`).
    Files, memory and overflow (``OSError``, ``MemoryError``, ``OverflowError``,
    ``FloatingPointError``) are the user's environment or numbers, never internal; a
    ``ZeroDivisionError`` is judged like a ``ValueError``.
    """
    if isinstance(exc, (OSError, MemoryError, OverflowError, FloatingPointError, click.exceptions.Exit, click.Abort)):
        return False
    if getattr(exc, "internal", False):  # raised by us on purpose for a bug (ik.batch.IKInternalError)
        return True
    if isinstance(exc, click.ClickException):
        cause = exc.__cause__
        return cause is not None and not isinstance(cause, click.ClickException) and is_internal(cause)
    tb = exc.__traceback__
    if tb is None:  # constructed, never raised: our own wrapping
        return False
    while tb.tb_next is not None:
        tb = tb.tb_next
    filename = str(Path(tb.tb_frame.f_code.co_filename).resolve())
    if not filename.startswith(_OWN_SOURCES):
        return True
    import linecache

    return not linecache.getline(tb.tb_frame.f_code.co_filename, tb.tb_lineno).lstrip().startswith("raise")


def internal_error(exc: BaseException) -> OneLineError:
    """The one line of a bug: says so, asks for a report, names ``--debug`` (exit status 1)."""
    err = OneLineError(f"{type(exc).__name__}: {describe(exc)}; this is a bug in transpressor, please report it "
                       f"with the command (rerun with --debug, or {DEBUG_ENV}=1, for the traceback)")
    err.show = lambda file=None: click.echo(f"internal error: {err.format_message()}", err=True)  # not "Error:": not the user's
    return err


@contextlib.contextmanager
def one_line_errors(ctx: click.Context | None = None) -> Iterator[None]:
    """Turn every exception of a command into a :class:`OneLineError` (see the module docstring)."""
    try:
        yield
    except (click.exceptions.Exit, click.Abort):
        raise
    except click.ClickException as exc:
        if is_internal(exc):  # a bug wrapped as a user error by a command: shown as what it is
            if _debug(ctx):
                raise exc.__cause__ from None
            raise internal_error(exc.__cause__) from exc
        if isinstance(exc, OneLineError):
            raise
        if isinstance(exc, click.UsageError):
            hint = f" (see '{exc.ctx.command_path} --help')" if exc.ctx is not None else ""
            raise OneLineError(exc.format_message() + hint, exc.exit_code) from exc
        raise OneLineError(exc.format_message(), exc.exit_code) from exc
    except (ValueError, OSError, ArithmeticError, MemoryError, RuntimeError, TypeError) as exc:  # LinAlgError is a ValueError
        if _debug(ctx) or (isinstance(exc, OSError) and exc.errno == errno.EPIPE):
            raise  # a closed pipe (`transpressor urdf | head`): click ends quietly, as it should
        if is_internal(exc):
            raise internal_error(exc) from exc
        raise OneLineError(describe(exc)) from exc
    except Exception as exc:  # a bug: one line that says so, with the way to get the traceback
        if _debug(ctx):
            raise
        raise internal_error(exc) from exc


class OneLineGroup(click.Group):
    """Root group that reports every error of every subcommand as one line."""

    def make_context(self, info_name, args, parent=None, **extra):
        with one_line_errors():
            return super().make_context(info_name, args, parent=parent, **extra)

    def invoke(self, ctx: click.Context):
        with one_line_errors(ctx):
            return super().invoke(ctx)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """The command list with each command's whole first sentence, wrapped (click's default
        cuts it to the terminal width with "...", mid-phrase)."""
        rows = []
        for name in self.list_commands(ctx):
            cmd = self.get_command(ctx, name)
            if cmd is not None and not cmd.hidden:
                rows.append((name, cmd.get_short_help_str(limit=10_000)))
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


class FiniteFloat(click.ParamType):
    """A float option that refuses ``nan`` and ``inf`` while parsing, naming the option."""

    name = "float"

    def convert(self, value, param, ctx):
        v = click.FLOAT.convert(value, param, ctx)
        if not math.isfinite(v):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return v


FINITE = FiniteFloat()


# ----------------------------------------------------------------------------- output paths
def _nearest_existing(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def writable_dir_problem(directory: Path) -> str | None:
    """Why ``directory`` cannot be created or written into, or None.

    Probes by creating (and removing) a temporary file in the nearest existing ancestor:
    permission bits alone say nothing for root, and ``/proc`` or read-only mounts refuse
    files whatever the bits say.
    """
    directory = Path(directory)
    base = _nearest_existing(directory)
    if not base.is_dir():
        return f"cannot create directory {directory}: {base} is a file"
    try:
        fd, probe = tempfile.mkstemp(dir=base, prefix=".transpressor-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        return f"cannot write in {base}: {exc.strerror or exc}"
    return None


def output_file_problem(path: Path, suffixes: tuple[str, ...] | None = None) -> str | None:
    """Why ``path`` cannot be written as an output file (format, a directory in the way, permissions), or None."""
    path = Path(path)
    if suffixes is not None and path.suffix.lower() not in suffixes:
        return f"{path}: unsupported format '{path.suffix or '(no suffix)'}', use one of {', '.join(suffixes)}"
    if path.is_dir():
        return f"{path} is a directory"
    if path.exists() and not os.access(path, os.W_OK):
        return f"{path} is not writable"
    return writable_dir_problem(path.parent)


def output_file(suffixes: tuple[str, ...] | None = None, siblings: tuple[str, ...] = ()) -> Callable:
    """Click callback checking an output file option before anything runs.

    ``siblings``: suffixes of files written next to it (``.npz`` data of a plot), checked too.
    """

    def callback(ctx: click.Context, param: click.Parameter, value):
        if value is None or ctx.resilient_parsing:
            return value
        problem = output_file_problem(value, suffixes)
        for suffix in siblings:
            problem = problem or output_file_problem(Path(value).with_suffix(suffix))
        if problem:
            raise click.BadParameter(problem, ctx=ctx, param=param)
        return value

    return callback


def output_dir(ctx: click.Context, param: click.Parameter, value):
    """Click callback: ``value`` is (or can be created as) a writable directory."""
    if value is None or ctx.resilient_parsing:
        return value
    problem = f"{value} is a file, not a directory" if Path(value).is_file() else writable_dir_problem(Path(value))
    if problem:
        raise click.BadParameter(problem, ctx=ctx, param=param)
    return value


# ----------------------------------------------------------------------------- pose files
def load_pose_file(path: Path, option: str = "--file") -> np.ndarray:
    """Poses ``(N, 4, 4)`` from a file, in the dtype they were saved with (not yet validated as
    poses): :func:`transpressor.validation.pose_file`, the loader of the API too. Raises
    :class:`OneLineError` (exit 2) naming ``option`` and the file.
    """
    from .validation import pose_file

    try:
        return pose_file(path, option)
    except ValueError as exc:
        raise OneLineError(str(exc), exit_code=2) from exc


# ----------------------------------------------------------------------------- work estimates
def memory_limit() -> float:
    """Bytes a job may use without ``--yes``: half the physical memory, at most 4 GB."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        total = 2 * MAX_MEMORY_BYTES
    return min(MAX_MEMORY_BYTES, MAX_MEMORY_FRACTION * total)


def format_seconds(s: float) -> str:
    for unit, size in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if s >= size:
            return f"{s / size:.3g} {unit}"
    return f"{s:.2g} s"


def format_bytes(b: float) -> str:
    for unit, size in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if b >= size:
            return f"{b / size:.3g} {unit}"
    return f"{b / 1e3:.3g} kB"


def check_size(what: str, seconds: float, nbytes: float, yes: bool, reduce: str, max_seconds: float = MAX_SECONDS) -> None:
    """Refuse a job estimated above ``max_seconds`` (:data:`MAX_SECONDS`) on one core or
    :func:`memory_limit` unless ``yes``; the message states the estimate and what to reduce."""
    limit = memory_limit()
    if yes or (seconds <= max_seconds and nbytes <= limit):
        return
    raise OneLineError(
        f"{what}: estimated {format_seconds(seconds)} on one core and {format_bytes(nbytes)} of memory, over the "
        f"limits without --yes ({format_seconds(max_seconds)}, {format_bytes(limit)}); reduce {reduce} or pass --yes",
        exit_code=2,
    )


# ----------------------------------------------------------------------------- JSON
def json_safe(obj: Any) -> Any:
    """``obj`` with numpy scalars and arrays as Python values and NaN / infinities as ``None``."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def dumps(obj: Any, **kw) -> str:
    """Strict JSON (no ``NaN`` / ``Infinity`` tokens): non-finite numbers become ``null``."""
    return json.dumps(json_safe(obj), allow_nan=False, **kw)
