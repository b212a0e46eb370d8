"""Result objects of the IK solvers: one pose (:class:`IKResult`), many poses (:class:`IKBatch`)."""

from __future__ import annotations

import operator
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .labels import aspect_number, generic_name


@dataclass(frozen=True)
class IKResult:
    """All inverse-kinematics solutions of one pose.

    Attributes
    ----------
    q : ``(k, 6)`` joint values in radians, wrapped to ``(-pi, pi]``, sorted
        lexicographically; ``k`` may be 0 (unreachable pose). They are the robot's own joint
        values: the DH angles of a bare arm, a URDF's joint values for a robot with a joint
        map (:mod:`transpressor.cell`; ``Transpressor.to_dh`` gives the DH angles).
    residuals : ``(k,)`` ``|p(q) - p_E| / ell + ||R(q) - R_E||_F`` of each row, ``ell`` the
        solver's length unit (:func:`transpressor.ik.batch.length_unit`: the power of 16 with
        ``1 <= (a2 + d4 + a5 + |d1|) / ell < 16``; 1 for an arm of size 1 to 16), so the same
        bound (``1e-12``) holds in any length unit.
    labels : ``(k, 4)`` int8, columns ``shoulder, elbow, sign_c3, sign_b`` (see :mod:`.labels`).
    infinite : the pose has a continuum of solutions; ``q`` is then empty.
    method : solver that produced the result.
    pose : the ``(4, 4)`` target (rotation projected onto SO(3)).
    config_names : configuration names given by a closed-form solver, if any.
    near_continuum : a warning (measured, not a proof): the pose is within rounding reach of
        the continuum family (``p_E`` on the ``z1`` axis, ``z_E = +-z1``, inside
        :func:`~transpressor.ik.continua.continuum_band`) without being a continuum itself, so
        the number of isolated IKS here depends on rounding; treat the pose as singular
        (threshold :data:`~transpressor.ik.exact.NEAR_CONTINUUM`). Never set with ``infinite``.
    near_singular : the runtime check of Theorem 3 (docs/aspects.md, "The runtime check";
        :mod:`~transpressor.ik.multiplicity`): the rows are not ``k`` per aspect (so the count is
        not the ``4k`` of a regular pose, or a row is on the singular set), or a row is
        (near-)double. The pose is within the solver's precision of a fold: the count here
        depends on rounding. :attr:`multiplicity` and :attr:`partner` name the rows concerned.
    multiplicity : ``(k,)`` int8, how many solutions each row stands for: 1, or ``>= 2`` for a
        row the solver merged from several candidates that are one solution at the pose's
        precision, or a lone near-double root (Theorem 3 fails, the row is within 1e-3 of
        ``det J = 0`` and has no partner: its fold partner coincides with it or was lost).
    partner : ``(k,)`` int8, index (within this result) of the row that forms a near-double
        pair with this one (closer than 1e-3 in every joint), ``-1`` if none.
    complete : the method finds every IKS (exact and closed form). ``False`` for
        ``"sampling"``: solutions between two samples or at double roots can be missing.
    """

    q: np.ndarray
    residuals: np.ndarray
    labels: np.ndarray
    infinite: bool
    method: str
    pose: np.ndarray = field(repr=False)
    config_names: tuple[str, ...] | None = field(default=None, repr=False)
    near_continuum: bool = False
    near_singular: bool = False
    multiplicity: np.ndarray | None = field(default=None, repr=False)
    partner: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        k = len(self.q)
        if self.multiplicity is None:
            object.__setattr__(self, "multiplicity", np.ones(k, dtype=np.int8))
        if self.partner is None:
            object.__setattr__(self, "partner", np.full(k, -1, dtype=np.int8))

    @property
    def complete(self) -> bool:
        """The method finds every IKS (exact, closed form); ``False`` for ``"sampling"``."""
        return self.method != "sampling"

    @property
    def near_double_pairs(self) -> list[tuple[int, int]]:
        """The near-double pairs ``(i, j)``, ``i < j``, from :attr:`partner`."""
        return sorted({(min(i, int(j)), max(i, int(j))) for i, j in enumerate(self.partner) if j >= 0})

    @classmethod
    def _trusted(
        cls, q, residuals, labels, infinite: bool, method: str, pose, config_names, near_continuum: bool = False,
        near_singular: bool = False, multiplicity=None, partner=None,
    ) -> "IKResult":
        """A result from arrays the batch solver made, without the dataclass ``__init__``.

        The frozen ``__init__`` sets each field through ``object.__setattr__`` (about half
        of the result cost of a single :meth:`~transpressor.Transpressor.ik` call); it
        checks nothing, so filling the instance dictionary directly gives the same object.
        """
        self = object.__new__(cls)
        self.__dict__.update(
            q=q, residuals=residuals, labels=labels, infinite=infinite, method=method, pose=pose,
            config_names=config_names, near_continuum=near_continuum, near_singular=near_singular,
            multiplicity=np.ones(len(q), dtype=np.int8) if multiplicity is None else multiplicity,
            partner=np.full(len(q), -1, dtype=np.int8) if partner is None else partner,
        )
        return self

    @property
    def shoulder(self) -> np.ndarray:
        return self.labels[:, 0]

    @property
    def elbow(self) -> np.ndarray:
        return self.labels[:, 1]

    @property
    def sign_c3(self) -> np.ndarray:
        return self.labels[:, 2]

    @property
    def sign_b(self) -> np.ndarray:
        return self.labels[:, 3]

    @property
    def general_labels(self) -> list[str]:
        """The general labels of each row (every pose): shoulder, elbow and aspect, e.g.
        ``"shoulder toward p5, elbow above, aspect 1 (c3+ B-)"`` (see :mod:`.labels`)."""
        return [generic_name(*map(int, row)) for row in self.labels]

    @property
    def paper_names(self) -> list[str] | None:
        """The paper's configuration names (Sect. 3.3-3.4 families, closed form only), else ``None``."""
        return None if self.config_names is None else list(self.config_names)

    @property
    def names(self) -> list[str]:
        """One name per row: the paper's where a closed form gave one, else the general labels.

        The two schemes are never mixed in one string: the paper's "elbow up" is a triangle
        orientation (Table 1: ``theta2 = pi/2 - alpha``), the general "elbow above" is geometric.
        """
        return self.paper_names or self.general_labels

    @property
    def aspects(self) -> np.ndarray:
        """Aspect number ``0..3`` of each row (:data:`~.labels.ASPECTS` order), ``-1`` if near-singular."""
        return np.array([aspect_number(c, b) for c, b in zip(self.sign_c3, self.sign_b)], dtype=int)

    def __len__(self) -> int:
        return len(self.q)

    @property
    def count(self) -> int:
        """Number of isolated solutions (0 when :attr:`infinite`)."""
        return len(self.q)

    @property
    def classes(self) -> list[tuple[int, int]]:
        """Aspect class ``(sign c3, sign B)`` of each solution."""
        return [(int(c), int(b)) for c, b in zip(self.sign_c3, self.sign_b)]

    def table(self, det_j=None, convention: str | None = None) -> str:
        """Plain-text table of the solutions (with a ``det J`` column when ``det_j`` is given;
        ``convention``, e.g. :func:`transpressor.cell.convention`, is printed above the columns)."""
        if self.infinite:
            return "infinitely many solutions (a continuous family)"
        lines = [f"{self.count} solution(s) [{self.method}]"]
        if not self.complete:
            lines.append(INCOMPLETE_WARNING)
        if self.near_continuum:
            lines.append(NEAR_CONTINUUM_WARNING)
        if self.near_singular:
            lines.append(self._near_singular_warning())
        if self.count:
            paper = self.paper_names
            det = "" if det_j is None else "      det J"
            if convention:
                lines.append(convention)
            hdr = "  # " + "".join(f"{'q' + str(i + 1):>10}" for i in range(6)) + f"   residual{det}  general labels"
            lines.append(hdr + ("  |  the paper's name" if paper else ""))
            for i, (q, r, g) in enumerate(zip(self.q, self.residuals, self.general_labels)):
                d = "" if det_j is None else f"  {float(det_j[i]):+9.4f}"
                row = f"{i:3d} " + "".join(f"{v:10.5f}" for v in q) + f"  {r:9.1e}{d}  {g}"
                lines.append(row + (f"  |  {paper[i]}" if paper else "") + self._marker(i))
        return "\n".join(lines)

    def _marker(self, i: int) -> str:
        """The table's marker of a (near-)double row: ``  <- double with row j`` / ``  <- x2``."""
        parts = []
        if self.partner[i] >= 0:
            parts.append(f"near-double with row {int(self.partner[i])}")
        if self.multiplicity[i] > 1:
            parts.append(f"multiplicity {int(self.multiplicity[i])}")
        return ("  <- " + ", ".join(parts)) if parts else ""

    def _near_singular_warning(self) -> str:
        what = [f"rows {i} and {j}" for i, j in self.near_double_pairs]
        what += [f"row {i} (x{int(m)})" for i, m in enumerate(self.multiplicity) if m > 1]
        named = ("; near-double: " + ", ".join(what)) if what else "; no row is near-double: IKS may be missing"
        return (
            "warning: near a fold (not k IKS per aspect, Theorem 3, or a near-double solution): "
            "the count here depends on rounding" + named
        )

    def to_dict(self, det_j=None) -> dict:
        """JSON-ready dictionary: ``{"pose", "count", "infinite", "near_continuum",
        "near_singular", "complete", "method", "solutions"}`` with one :func:`solution_record`
        per row (``det_J`` when ``det_j`` is given, else ``None``; ``multiplicity`` and
        ``partner`` as the attributes)."""
        paper = self.paper_names
        return {
            "pose": np.asarray(self.pose, dtype=float).tolist(),
            "count": self.count,
            "infinite": self.infinite,
            "near_continuum": bool(self.near_continuum),
            "near_singular": bool(self.near_singular),
            "complete": self.complete,
            "method": self.method,
            "solutions": [
                solution_record(self.q[i], self.labels[i], None if det_j is None else float(det_j[i]),
                                float(self.residuals[i]), None if paper is None else paper[i],
                                int(self.multiplicity[i]), int(self.partner[i]) if self.partner[i] >= 0 else None)
                for i in range(self.count)
            ],
        }


INCOMPLETE_WARNING = (
    "warning: method sampling is not complete: IKS between two samples or at double roots "
    "can be missing (use --method exact or auto for all of them)"
)

NEAR_CONTINUUM_WARNING = (
    "warning: near a continuum of IKS (p_E near the z1 axis, z_E near +-z1): "
    "the number of isolated IKS here depends on rounding; treat the pose as singular"
)


def solution_record(
    q, labels, det_j: float | None, residual: float | None, paper_name: str | None,
    multiplicity: int | None = None, partner: int | None = None,
) -> dict:
    """The one JSON record of an IKS, shared by ``ik --json`` and ``cusp --json``.

    ``{"q"`` (the robot's 6 joint values, rad: DH angles unless a URDF joint map is set), ``"residual"``, ``"det_J"``, ``"aspect"`` (number ``0..3`` of
    :data:`~.labels.ASPECTS`, ``None`` when near-singular), ``"signs"`` (``[sign c3, sign B]``),
    ``"shoulder"``, ``"elbow"`` (``+1/-1/0``), ``"labels"`` (the general labels in words),
    ``"paper_name"`` (the paper's name, closed-form families only, else ``None``),
    ``"multiplicity"`` (solutions the row stands for, :attr:`IKResult.multiplicity`; ``None``
    where not computed), ``"partner"`` (index of its near-double partner row, else ``None``)``}``.
    """
    sh, el, c3, b = (int(v) for v in labels)
    k = aspect_number(c3, b)
    return {
        "q": [float(v) for v in q],
        "residual": residual,
        "det_J": det_j,
        "aspect": None if k < 0 else k,
        "signs": [c3, b],
        "shoulder": sh,
        "elbow": el,
        "labels": generic_name(sh, el, c3, b),
        "paper_name": paper_name,
        "multiplicity": multiplicity,
        "partner": partner,
    }


def closed_names(codes: np.ndarray, table: tuple[str, ...]) -> tuple[str, ...]:
    """The configuration names of one pose's rows from their int8 codes into ``table``."""
    return tuple([table[c] for c in codes.tolist()])


class ClosedNames(Mapping[int, tuple]):
    """``{pose index: configuration names}`` of a batch's closed-form poses, built on access.

    Stores one int8 code per solution row (into ``table``, the closed form's names) and one
    flag per pose, instead of a tuple of strings per pose.
    """

    def __init__(self, codes: np.ndarray, closed: np.ndarray, offsets: np.ndarray, table: tuple[str, ...]) -> None:
        self.codes, self.closed, self.offsets, self.table = codes, closed, offsets, table

    def __getitem__(self, i: int) -> tuple[str, ...]:
        if not (0 <= i < len(self.closed) and self.closed[i]):
            raise KeyError(i)
        return closed_names(self.codes[self.offsets[i] : self.offsets[i + 1]], self.table)

    def __iter__(self) -> Iterator[int]:
        return iter(np.flatnonzero(self.closed).tolist())

    def __len__(self) -> int:
        return int(np.count_nonzero(self.closed))

    def take(self, sel, rows, offsets) -> "ClosedNames":
        """The names of poses ``sel`` (rows ``rows``, new ``offsets``), as in :meth:`IKBatch._take`."""
        return ClosedNames(self.codes[rows], self.closed[sel], offsets, self.table)


class IKBatch(Sequence[IKResult]):
    """All IK solutions of ``N`` poses, stored compactly (memory proportional to the solutions).

    A read-only sequence of :class:`IKResult` (``len``, indexing incl. negative indices,
    slicing, iteration): each result is built on access, as views into the shared arrays.
    Vectorised users read the arrays directly; the solutions of pose ``i`` are the rows
    ``offsets[i]:offsets[i + 1]`` of :attr:`q`, :attr:`residuals` and :attr:`labels`.

    Unlike a ``list``, :attr:`count` is the array of per-pose solution counts (the
    ``count(value)`` method of sequences makes no sense for results holding arrays).

    Parameters
    ----------
    q : ``(total, 6)`` float, the solutions of all poses, pose by pose (see :class:`IKResult`).
    residuals : ``(total,)`` float.
    labels : ``(total, 4)`` int8, columns ``shoulder, elbow, sign_c3, sign_b``.
    offsets : ``(N + 1,)`` int, non-decreasing, ``offsets[0] = 0``, ``offsets[-1] = total``.
    infinite : ``(N,)`` bool, the pose has a continuum of solutions (and no rows).
    near_continuum : ``(N,)`` bool or ``None`` (all False), the warning of
        :attr:`IKResult.near_continuum`: the count of that pose depends on rounding.
    near_singular : ``(N,)`` bool or ``None`` (all False), :attr:`IKResult.near_singular`.
    multiplicity, partner : ``(total,)`` int8 or ``None`` (1 and -1), per row as in
        :class:`IKResult` (``partner`` indexes the rows of the same pose).
    poses : ``(N, 3, 4)`` or ``(N, 4, 4)`` float, the targets (only the top three rows are kept).
    method : solver of the poses not in ``names``.
    names : ``{pose index: configuration names}`` of the poses solved in closed form
        (method ``"analytic"``); their names come from the closed-form solver. A dict, or a
        :class:`ClosedNames` (built per pose on access).
    """

    def __init__(
        self, q, residuals, labels, offsets, infinite, poses, method: str, names=None, near_continuum=None,
        near_singular=None, multiplicity=None, partner=None,
    ) -> None:
        offsets = np.asarray(offsets, dtype=np.int64)
        n = len(offsets) - 1
        total = int(offsets[-1]) if n >= 0 else -1
        checks = (
            ("offsets", n >= 0 and offsets[0] == 0 and bool((offsets[1:] >= offsets[:-1]).all()), "start at 0 and not decrease"),
            ("q", np.shape(q) == (total, 6), f"have shape ({total}, 6)"),
            ("residuals", np.shape(residuals) == (total,), f"have shape ({total},)"),
            ("labels", np.shape(labels) == (total, 4), f"have shape ({total}, 4)"),
            ("infinite", np.shape(infinite) == (n,), f"have shape ({n},)"),
            ("near_continuum", near_continuum is None or np.shape(near_continuum) == (n,), f"have shape ({n},)"),
            ("near_singular", near_singular is None or np.shape(near_singular) == (n,), f"have shape ({n},)"),
            ("multiplicity", multiplicity is None or np.shape(multiplicity) == (total,), f"have shape ({total},)"),
            ("partner", partner is None or np.shape(partner) == (total,), f"have shape ({total},)"),
            ("poses", np.shape(poses)[:1] == (n,) and np.shape(poses)[1:] in ((3, 4), (4, 4)), f"have shape ({n}, 3 or 4, 4)"),
        )
        for name, ok, what in checks:
            if not ok:
                raise ValueError(f"IKBatch: {name} must {what}")
        self._q = np.asarray(q, dtype=float)
        self._r = np.asarray(residuals, dtype=float)
        self._labels = np.asarray(labels, dtype=np.int8)
        self._offsets = offsets
        self._infinite = np.asarray(infinite, dtype=bool)
        self._near = np.zeros(n, dtype=bool) if near_continuum is None else np.asarray(near_continuum, dtype=bool)
        self._sing = np.zeros(n, dtype=bool) if near_singular is None else np.asarray(near_singular, dtype=bool)
        self._mult = np.ones(total, dtype=np.int8) if multiplicity is None else np.asarray(multiplicity, dtype=np.int8)
        self._partner = np.full(total, -1, dtype=np.int8) if partner is None else np.asarray(partner, dtype=np.int8)
        self._poses = np.asarray(poses, dtype=float)[:, :3, :]
        self._method = method
        self._names = names if isinstance(names, ClosedNames) else dict(names or {})

    @classmethod
    def _trusted(
        cls, q, residuals, labels, offsets, infinite, poses, method: str, names, near_continuum, near_singular, multiplicity, partner
    ) -> "IKBatch":
        """A batch from arrays the batch solver made (right dtypes and shapes): no checks, no copies."""
        self = cls.__new__(cls)
        self._q, self._r, self._labels, self._offsets, self._infinite = q, residuals, labels, offsets, infinite
        self._near = near_continuum
        self._sing, self._mult, self._partner = near_singular, multiplicity, partner
        self._poses, self._method, self._names = poses, method, {} if names is None else names
        return self

    # ----------------------------------------------------------------- arrays
    @property
    def q(self) -> np.ndarray:
        """``(total, 6)`` solutions of all poses, in pose order."""
        return self._q

    @property
    def residuals(self) -> np.ndarray:
        """``(total,)`` residual of each solution."""
        return self._r

    @property
    def labels(self) -> np.ndarray:
        """``(total, 4)`` int8 labels ``shoulder, elbow, sign_c3, sign_b`` of each solution."""
        return self._labels

    @property
    def offsets(self) -> np.ndarray:
        """``(N + 1,)``: pose ``i`` owns the solution rows ``offsets[i]:offsets[i + 1]``."""
        return self._offsets

    @property
    def count(self) -> np.ndarray:
        """``(N,)`` number of isolated solutions of each pose (0 when infinite)."""
        return np.diff(self._offsets)

    @property
    def infinite(self) -> np.ndarray:
        """``(N,)`` bool: the pose has a continuum of solutions."""
        return self._infinite

    @property
    def near_continuum(self) -> np.ndarray:
        """``(N,)`` bool: the warning of :attr:`IKResult.near_continuum` (count depends on rounding)."""
        return self._near

    @property
    def near_singular(self) -> np.ndarray:
        """``(N,)`` bool: :attr:`IKResult.near_singular` (Theorem 3 fails or a near-double row)."""
        return self._sing

    @property
    def multiplicity(self) -> np.ndarray:
        """``(total,)`` int8: :attr:`IKResult.multiplicity` of each row."""
        return self._mult

    @property
    def partner(self) -> np.ndarray:
        """``(total,)`` int8: :attr:`IKResult.partner` of each row (an index within its pose), -1 if none."""
        return self._partner

    @property
    def complete(self) -> bool:
        """Every pose's IKS are all found (exact or closed form); ``False`` for ``"sampling"``."""
        return self._method != "sampling"

    @property
    def pose_index(self) -> np.ndarray:
        """``(total,)`` index of the pose each solution belongs to."""
        return np.repeat(np.arange(len(self)), self.count)

    @property
    def poses(self) -> np.ndarray:
        """``(N, 4, 4)`` targets (a new array; rotations as projected onto SO(3) by the solver)."""
        out = np.zeros((len(self), 4, 4))
        out[:, :3, :] = self._poses
        out[:, 3, 3] = 1.0
        return out

    @property
    def method(self) -> str:
        """Solver of the poses not solved in closed form."""
        return self._method

    # ----------------------------------------------------------------- sequence
    def __len__(self) -> int:
        return len(self._offsets) - 1

    def _result(self, i: int) -> IKResult:
        lo, hi = self._offsets[i], self._offsets[i + 1]
        pose = np.zeros((4, 4))
        pose[:3] = self._poses[i]
        pose[3, 3] = 1.0
        names = self._names.get(i)
        return IKResult._trusted(
            self._q[lo:hi], self._r[lo:hi], self._labels[lo:hi], bool(self._infinite[i]),
            self._method if names is None else "analytic", pose, names, bool(self._near[i]),
            bool(self._sing[i]), self._mult[lo:hi], self._partner[lo:hi],
        )

    def __getitem__(self, index):
        if isinstance(index, slice):
            return self._take(index)
        try:
            i = operator.index(index)
        except TypeError:
            raise TypeError(f"IKBatch indices must be integers or slices, not {type(index).__name__}") from None
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"IKBatch index {i} out of range for {n} poses")
        return self._result(i % n)

    def __iter__(self) -> Iterator[IKResult]:
        for i in range(len(self)):
            yield self._result(i)

    def _take(self, sl: slice) -> "IKBatch":
        start, stop, step = sl.indices(len(self))
        n = len(range(start, stop, step))
        names = {}
        if not isinstance(self._names, ClosedNames):
            for i, v in self._names.items():
                k, rem = divmod(i - start, step)
                if rem == 0 and 0 <= k < n:
                    names[k] = v
        if step == 1:  # contiguous: views, no copy of the solutions
            sel = slice(start, start + n)
            offs = self._offsets[start : start + n + 1] - self._offsets[start]
            rows = slice(self._offsets[start], self._offsets[start + n])
        else:
            sel = np.arange(start, stop, step)
            cnt = self.count[sel]
            offs = np.concatenate([[0], np.cumsum(cnt)])
            # row r of the new batch is row r - offs[pose] of that pose's rows here
            rows = np.repeat(self._offsets[sel] - offs[:-1], cnt) + np.arange(offs[-1])
        if isinstance(self._names, ClosedNames):
            names = self._names.take(sel, rows, offs)
        return IKBatch(
            self._q[rows], self._r[rows], self._labels[rows], offs, self._infinite[sel], self._poses[sel], self._method, names,
            self._near[sel], self._sing[sel], self._mult[rows], self._partner[rows],
        )

    def __repr__(self) -> str:
        return (
            f"IKBatch({len(self)} poses, {len(self._q)} solutions, {int(self._infinite.sum())} infinite, "
            f"method={self._method!r}, {len(self._names)} in closed form)"
        )
