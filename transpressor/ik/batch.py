"""Batch IK with memory proportional to the solutions found, and a streaming path.

The compiled drivers (:func:`.drivers.solve_compact` for :func:`ik_batch`, every method per
pose; :func:`.exact.solve_batch_exact` and :func:`.sampling.solve_batch_sampling` for
:func:`solve_arrays`; each also as a ``prange`` twin on numba's threads, :mod:`.threads`)
write into buffers of :data:`~.exact.MAX_SOL` = 32 rows per pose (room for any count: a 6R
arm has at most 16 isolated solutions; random poses of the Transpressor have 8 on average).
They are fed :data:`CHUNK` poses at a time and only the rows found are kept, so that
scratch is bounded by the chunk and a result holds about 62 bytes per solution plus 107
per pose (:class:`~.result.IKBatch`) instead of 1.8 KB per pose in buffers.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Iterator

import numpy as np

from ..validation import pose_batch, real_array
from .analytic import NAMES, family_codes, solve_analytic_pose
from .drivers import compact_all, solve_batch_parallel, solve_compact
from .exact import compact_into, solve_batch_exact, solve_batch_exact_parallel
from .result import ClosedNames, IKBatch, IKResult, closed_names
from .sampling import solve_batch_sampling, solve_batch_sampling_parallel
from .threads import parallel_launch, resolve_threads, use_parallel

METHODS = ("auto", "exact", "analytic", "sampling")
# The solver's length unit: the power of 16 with 1 <= a2 + d4 + a5 + |d1| < 16 units (see length_unit).
UNIT_BASE = 16.0
CHUNK = 8192  # poses per kernel call: 8192 x 32 rows x 7 floats = 14.7 MB of scratch


def _check_args(method: str, n, chunk, methods=METHODS) -> None:
    if method not in methods:
        raise ValueError(f"unknown IK method {method!r}; choose one of {methods}")
    if method == "sampling" and (isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 3):
        raise ValueError(f"sampling needs n >= 3 circle samples (an integer), got {n!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, numbers.Integral) or chunk < 1:
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")


def _check_table(table) -> np.ndarray:
    arr = real_array(table, "table")
    if arr.shape != (6, 5) or not np.all(np.isfinite(arr)):
        raise ValueError(f"table must be a robot's finite (6, 5) DH table (Transpressor.table), got shape {arr.shape}")
    return np.ascontiguousarray(arr)


def length_unit(table: np.ndarray) -> float:
    """The solver's length unit ``ell`` of a DH table: the power of 16 with ``1 <= L / ell < 16``,
    ``L = a2 + d4 + a5 + |d1|`` the arm's size.

    Every solve runs on the arm and poses measured in this unit (:func:`normalised`), so its
    tolerances, made for arms of size O(1), hold in any length unit (millimetres, metres, ...).
    A power of two because dividing by it is exact: the normalised problem is the user's one
    exactly, and arms with ``1 <= L < 16`` (``ell = 1``) are solved bit for bit as given.
    Residuals are reported in this unit: ``|p(q) - p| / ell + ||R(q) - R||_F``.
    """
    item = table.item  # Python floats: numpy scalars cost microseconds on the single-call path
    size = abs(item(1, 1)) + abs(item(3, 0)) + abs(item(4, 1)) + abs(item(0, 0))
    ell = 1.0
    if not (math.isfinite(size) and size > 0.0):
        return ell
    while size >= UNIT_BASE * ell:
        ell *= UNIT_BASE
    while size < ell:
        ell /= UNIT_BASE
    return ell


def normalised(table: np.ndarray, Ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(table, Ts)`` with every length (DH ``d``, ``a`` and the poses' translations) in the
    solver's length unit (:func:`length_unit`); the inputs themselves when that unit is 1.

    Angles, hence the solutions, do not change; the residuals come out in that unit.
    """
    ell = length_unit(table)
    if ell == 1.0:
        return table, Ts
    t = np.array(table, dtype=float)
    t[:, :2] /= ell  # columns (d_i, a_i); the alpha columns are angles
    T = np.array(Ts, dtype=float)
    T[..., :3, 3] /= ell
    return t, T


def _kernel(table: np.ndarray, Ts: np.ndarray, method: str, n: int, threads: int = 1):
    """One compiled call on ``(m, 4, 4)`` poses: ``(Q (m, 32, 6), R (m, 32), count, infinite)``.

    On ``threads`` threads (:mod:`.threads`); the parallel drivers give the same bits. The solve
    runs in the solver's length unit (:func:`normalised`), so the residuals are in that unit.
    """
    table, Ts = normalised(table, Ts)
    Ts = np.ascontiguousarray(Ts)
    if not use_parallel(threads, len(Ts)):
        return solve_batch_exact(Ts, table) if method == "exact" else solve_batch_sampling(Ts, table, int(n))
    with parallel_launch(threads):
        if method == "exact":
            return solve_batch_exact_parallel(Ts, table)
        return solve_batch_sampling_parallel(Ts, table, int(n))


class _Rows:
    """Solution rows of a batch, grown chunk by chunk.

    ``ndarray.resize`` reallocates in place where the allocator can (large blocks are
    remapped, not copied), so the peak stays near the final size; the capacity follows the
    rate of solutions per pose seen so far, so a copying allocator grows only a few times.
    """

    def __init__(self, n_poses: int, full: bool = True) -> None:
        self.n_poses = n_poses
        self.used = 0
        self.q = np.empty((0, 6))
        self.r = np.empty(0)
        # labels and closed-form name codes (ik_batch), or only q and residuals (solve_arrays)
        self.labels = np.empty((0, 4), dtype=np.int8) if full else None
        self.codes = np.empty(0, dtype=np.int8) if full else None
        self.mult = np.empty(0, dtype=np.int8) if full else None
        self.partner = np.empty(0, dtype=np.int8) if full else None

    def _reserve(self, rows: int, done: int) -> slice:
        """Room for ``rows`` more rows, ``done`` poses solved after them; their slice."""
        need = self.used + rows
        if need > len(self.q):
            projected = need if done >= self.n_poses else int(need / max(done, 1) * self.n_poses * 1.02)
            self._resize(max(need, min(2 * need, projected)))
        sl = slice(self.used, need)
        self.used = need
        return sl

    def add_buffers(self, Q, R, cnt, done: int) -> None:
        """Add the rows found in a chunk's 32-row buffers (compacted straight into place)."""
        sl = self._reserve(int(cnt.sum()), done)
        compact_into(Q, R, cnt, self.q, self.r, sl.start)

    def add(self, q, r, codes, labels, done: int, mult, partner) -> None:
        """Add a chunk's compact rows with their name codes, labels, multiplicities and partners."""
        sl = self._reserve(len(q), done)
        self.q[sl], self.r[sl], self.codes[sl], self.labels[sl] = q, r, codes, labels
        self.mult[sl], self.partner[sl] = mult, partner

    def _resize(self, cap: int) -> None:
        self.q.resize((cap, 6), refcheck=False)  # no views of these buffers outlive a method call
        self.r.resize(cap, refcheck=False)
        if self.labels is not None:
            self.labels.resize((cap, 4), refcheck=False)
        if self.codes is not None:
            self.codes.resize(cap, refcheck=False)
            self.mult.resize(cap, refcheck=False)
            self.partner.resize(cap, refcheck=False)

    def finish(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
        if len(self.q) != self.used:
            self._resize(self.used)
        return self.q, self.r, self.labels, self.codes


def solve_arrays(table: np.ndarray, Ts: np.ndarray, method: str = "exact", n: int = 50, chunk: int = CHUNK, threads=None):
    """Raw batch solve of validated ``(N, 4, 4)`` poses, compact, without result objects.

    Returns ``(q, residuals, count, infinite)``: ``q`` ``(count.sum(), 6)`` holds the
    solutions of pose ``i`` in rows ``offsets[i]:offsets[i + 1]`` with
    ``offsets = np.concatenate([[0], np.cumsum(count)])``; ``residuals`` ``(count.sum(),)``;
    ``count`` ``(N,)`` int64; ``infinite`` ``(N,)`` bool. (Before the batch layer it returned
    the kernel's ``(N, 32, 6)`` buffers; only the first two entries changed.) Poses are
    validated like every pose input (:func:`transpressor.validation.pose_batch`: a
    ``ValueError`` names ``Ts``), rotations projected onto SO(3). ``threads`` (default
    ``None``: all cores) spreads the poses over numba's threads, same results.
    """
    _check_args(method, n, chunk, ("exact", "sampling"))
    threads = resolve_threads(threads)
    table = _check_table(table)
    Ts = pose_batch(Ts, "Ts", allow_single=False)[0]
    N = len(Ts)
    rows = _Rows(N, full=False)
    count = np.zeros(N, dtype=np.int64)
    infinite = np.zeros(N, dtype=bool)
    for s in range(0, N, chunk):
        e = min(s + chunk, N)
        Q, R, count[s:e], infinite[s:e] = _internal(_kernel, table, Ts[s:e], method, n, threads)
        rows.add_buffers(Q, R, count[s:e], e)
    q, r, _, _ = rows.finish()
    return q, r, count, infinite


class IKInternalError(RuntimeError):
    """A compiled IK kernel failed on validated input: a bug of the solver, never the input's fault."""

    internal = True  # the CLI shows it as an internal error (cli_checks.is_internal), not a user error


def _internal(kernel, *args):
    """``kernel(*args)``; its exceptions as :class:`IKInternalError` (the inputs were validated
    before, so an exception here is the solver's bug and must not read as a bad argument)."""
    try:
        return kernel(*args)
    except Exception as exc:
        raise IKInternalError(f"internal error in the IK solver ({type(exc).__name__}: {exc}); please report it with the pose") from exc


def _chunk_kernel(table: np.ndarray, Ts: np.ndarray, closed: bool, sampling: bool, n: int, threads: int):
    if not use_parallel(threads, len(Ts)):
        return solve_compact(Ts, table, closed, sampling, n)
    with parallel_launch(threads):
        Q, R, C, L, cnt, infinite, fam, near, M, P, sing = solve_batch_parallel(Ts, table, closed, sampling, n)
    q, r, c, lab, offsets, mult, partner = compact_all(Q, R, C, L, cnt, M, P)
    return q, r, c, lab, offsets, infinite, fam, near, mult, partner, sing


def _solve_chunk(table: np.ndarray, Ts: np.ndarray, closed: bool, sampling: bool, n: int, threads: int):
    """One chunk ``(m, 4, 4)`` through the compiled driver (:mod:`.drivers`) on ``threads``
    threads: ``(q, r, codes, labels, offsets, infinite, family, near_continuum, mult, partner,
    near_singular)``, compact (:mod:`.multiplicity` for the last three).

    The solve runs in the solver's length unit (:func:`normalised`): residuals in that unit."""
    table, Ts = normalised(table, Ts)
    return _internal(_chunk_kernel, table, np.ascontiguousarray(Ts), closed, sampling, n, threads)


def ik_batch(table: np.ndarray, T, method: str = "auto", n: int = 50, chunk: int = CHUNK, name: str = "T", threads=None) -> IKBatch:
    """All IK solutions of each pose in ``T`` (``(N, 4, 4)``, or ``(4, 4)`` for one pose).

    Methods as in :mod:`transpressor.ik`. The poses are validated first (``ValueError``
    naming ``name[k]`` for the first bad one), then solved ``chunk`` at a time; the result
    is an :class:`~.result.IKBatch` (a sequence of :class:`~.result.IKResult`).
    ``threads`` (default ``None``: all cores) spreads the poses over numba's threads
    (:mod:`.threads`); the results are the same bits for any count.
    """
    _check_args(method, n, chunk)
    threads = resolve_threads(threads)
    table = _check_table(table)
    Ts, _single = pose_batch(T, name)
    return solve_validated(table, Ts, method, n, chunk, threads)


def _prepare(Ts: np.ndarray, table: np.ndarray, method: str, n, chunk) -> tuple[bool, bool]:
    """The checks of a solve on validated poses; the driver's flags ``(closed, sampling)``.

    ``method="analytic"`` raises the family error of the first pose outside both families.
    """
    _check_args(method, n, chunk)
    if method == "analytic":
        fam = family_codes(normalised(table, Ts)[1])  # as the driver classifies: in the solver's unit
        if not fam.all():
            solve_analytic_pose(table, Ts[int(np.flatnonzero(fam == 0)[0])])  # raises the family error
    return method in ("auto", "analytic"), method == "sampling"


def solve_validated(table: np.ndarray, Ts: np.ndarray, method: str, n: int, chunk: int, threads: int) -> IKBatch:
    """:func:`ik_batch` on poses and a table already validated by it (``Ts`` from
    :func:`~transpressor.validation.pose_batch`, ``table`` a robot's), ``threads`` resolved.

    The one solve path of the package (:func:`_prepare` and :func:`_solve_chunk`);
    :meth:`Transpressor.ik <transpressor.Transpressor.ik>` takes it with ``N = 1`` through
    :func:`solve_one`, which skips building the batch around its one result.
    """
    closed, sampling = _prepare(Ts, table, method, n, chunk)
    N = len(Ts)
    if N <= chunk:  # one compiled call, exact-size outputs
        q, r, codes, labels, offsets, infinite, fam, near, mult, partner, sing = _solve_chunk(
            table, Ts, closed, sampling, int(n), threads
        )
        in_closed = fam != 0
    else:
        rows = _Rows(N)
        offsets = np.zeros(N + 1, dtype=np.int64)
        infinite = np.zeros(N, dtype=bool)
        near = np.zeros(N, dtype=bool)
        sing = np.zeros(N, dtype=bool)
        in_closed = np.zeros(N, dtype=bool)
        for s in range(0, N, chunk):
            e = min(s + chunk, N)
            qc, rc, cc, lc, oc, infinite[s:e], fam, near[s:e], mc, pc, sing[s:e] = _solve_chunk(
                table, Ts[s:e], closed, sampling, int(n), threads
            )
            rows.add(qc, rc, cc, lc, e, mc, pc)
            in_closed[s:e] = fam != 0
            offsets[s + 1 : e + 1] = offsets[s] + oc[1:]
        q, r, labels, codes = rows.finish()
        mult, partner = rows.mult, rows.partner
    names = ClosedNames(codes, in_closed, offsets, NAMES) if closed and in_closed.any() else None
    solver = "sampling" if sampling else "exact"
    if N == 1:  # a slice of the one pose is as contiguous as a copy of it
        return IKBatch._trusted(q, r, labels, offsets, infinite, Ts[:, :3], solver, names, near, sing, mult, partner)
    poses = np.ascontiguousarray(Ts[:, :3])  # the last row is exactly (0, 0, 0, 1) after validation
    return IKBatch._trusted(q, r, labels, offsets, infinite, poses, solver, names, near, sing, mult, partner)


def solve_one(table: np.ndarray, Ts: np.ndarray, method: str, n: int) -> IKResult:
    """``solve_validated(table, Ts, method, n, CHUNK, 1)[0]`` for one validated pose
    ``Ts`` ``(1, 4, 4)``, without building the batch around it.

    The path of :meth:`Transpressor.ik <transpressor.Transpressor.ik>`: the same checks, the
    same compiled chunk solve with ``N = 1`` (its outputs are that pose's rows already), and
    the :class:`~.result.IKResult` that :class:`~.result.IKBatch` would build for index 0.
    """
    closed, sampling = _prepare(Ts, table, method, n, CHUNK)
    q, r, codes, labels, _, infinite, fam, near, mult, partner, sing = _solve_chunk(table, Ts, closed, sampling, int(n), 1)
    names = closed_names(codes, NAMES) if fam[0] != 0 else None  # fam != 0 only when closed
    solver = "analytic" if names is not None else ("sampling" if sampling else "exact")
    # the validated pose's last row is exactly (0, 0, 0, 1), as IKBatch rebuilds it
    return IKResult._trusted(q, r, labels, bool(infinite[0]), solver, Ts[0], names, bool(near[0]), bool(sing[0]), mult, partner)


def ik_iter(
    table: np.ndarray, Ts, method: str = "auto", n: int = 50, chunk: int = CHUNK, solve=None, threads=None
) -> Iterator[IKBatch]:
    """Stream the IK solutions of many poses, one :class:`~.result.IKBatch` per chunk.

    ``Ts`` is either a numpy array of poses, ``(N, 4, 4)`` (or ``(4, 4)``), solved and
    yielded ``chunk`` poses at a time (a ``np.memmap`` streams from disk), or any other
    iterable of pose arrays, ``(m, 4, 4)`` or ``(4, 4)`` each, yielding one batch per item.
    Only the current chunk and its batch are held in memory. Each chunk is validated when
    it is reached: a bad pose raises ``ValueError`` naming it as ``Ts[start:stop][k]``
    (array) or ``Ts chunk j[k]`` (iterable), after the batches before it were yielded.
    ``threads`` as in :func:`ik_batch` (each chunk uses them).
    """
    _check_args(method, n, chunk)
    resolve_threads(threads)  # a bad count raises now, not at the first chunk
    if solve is None:  # a robot with a tool, base or limits passes its own batch solve

        def solve(part, name):
            return ik_batch(table, part, method, n, chunk, name, threads)

    if isinstance(Ts, np.ndarray):
        if Ts.ndim not in (2, 3) or Ts.shape[-2:] != (4, 4):
            raise ValueError(f"Ts must have shape (4, 4) or (N, 4, 4), got {Ts.shape}")
        arr = Ts[None] if Ts.ndim == 2 else Ts
        starts = range(0, len(arr), chunk)
        parts: Iterable = ((f"Ts[{s}:{min(s + chunk, len(arr))}]", arr[s : s + chunk]) for s in starts)
    elif isinstance(Ts, Iterable):
        parts = ((f"Ts chunk {j}", part) for j, part in enumerate(Ts))
    else:
        raise ValueError(f"Ts must be an array of poses or an iterable of pose arrays, got {type(Ts).__name__}")
    return (solve(np.asarray(part).reshape(-1, 4, 4) if np.shape(part) == (4, 4) else part, name) for name, part in parts)
