"""Follow every IKS branch along a tool path (issue 14).

Along ``X(s)`` each IK solution moves on a continuous curve ``q(s)`` until it meets a
singularity and merges with another one (a fold), or leaves the joint limits. The tracker

1. solves the exact IK (:mod:`transpressor.ik.exact`) at an initial grid of ``s`` (plus the
   tool path's breakpoints), so every sample holds the complete IKS set;
2. carries each IKS of a sample to the next one with a predictor-corrector (RK4 on
   ``dq/ds = J^-1 dX/ds``, then the 6D Newton polish of :mod:`transpressor.ik.polish`) and
   matches the corrected point to the exact IKS there. A match is accepted only when the
   Newton point equals an exact IKS, the prediction is at least :data:`CLEAR_RATIO` times
   closer to it than to any other exact IKS, the matching is one-to-one and no joint moves
   more than ``max_step``; otherwise the step is halved (a new global sample, solved
   exactly). So two IKS are never connected by nearest neighbour alone, and the samples
   become dense where branches come close or ``det J`` is small (joint rates grow there);
3. when the counts differ, halving is bisection on the exact count: it stops at an interval
   of length ``fold_tol`` (1e-9), where the unmatched IKS end (or start) at a fold, paired
   with their partner;
4. applies joint limits to the continuous lifts (``2 pi`` lifts kept along each branch): a
   branch ends where its lift leaves the limits (located the same way), and a new one starts
   there when another lift of the same configuration is inside;
5. certifies each step (:func:`.stepcert.certify_step`: box chain with Krawczyk tests) and
   the joint polyline of each branch (:func:`transpressor.paths.certify_path`); a step that
   fails either is labelled ``sampled``.

Between samples the count is sampled: a pair of IKS born and dying inside one step (away from
every tracked branch) is not seen. The tracked branches themselves cannot be confused in a
certified step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import cell, dh
from ..ik.polish import newton_polish
from ..robot import Transpressor
from ..singularity import aspect_class
from ..urdf import JOINT_LIMIT
from ..singularity import ASPECTS  # aspect number -> (sign c3, sign B)
from .toolpath import ToolPath, reduce_to_flange

CLEAR_RATIO = 4.0
MATCH_TOL = 1e-6  # rad: a Newton point and an exact IKS this close are one solution
CONVERGED = 1e-11  # pose residual of an accepted corrector point
FOLD_TOL = 1e-9
MAX_SAMPLES = 20000
MIN_MAX_STEP = 1e-4  # rad: 100 x MATCH_TOL; finer steps cannot be told from the matching tolerance
TWO_PI = 2 * np.pi


@dataclass
class Branch:
    """One IKS branch: a continuous lifted joint curve on ``[s[0], s[-1]]``.

    Attributes
    ----------
    s, q : ``(K,)`` path parameters (every global sample in the interval) and ``(K, 6)``
        joint vectors: the robot's joint values (radians, continuous lifts, not wrapped; with a
        URDF joint map the file's, DH ``theta = joint_sign * q + joint_offset``).
    aspect : index into :data:`ASPECTS` of the class ``(sign c3, sign B)``, constant along it.
    start, end : ``"path_start"`` / ``"path_end"``, ``"fold"`` or ``"joint_limit"``.
    start_partner, end_partner : at a fold, the index of the branch it merges with.
    step_certified : ``(K-1,)`` each step proven (tube test and ``det J != 0``), else ``sampled``.
    step_notes : why a step is only sampled.
    """

    s: np.ndarray
    q: np.ndarray
    aspect: int = -1
    start: str = "path_start"
    end: str = "path_end"
    start_partner: int | None = None
    end_partner: int | None = None
    step_certified: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    step_notes: list = field(default_factory=list)

    @property
    def aspect_class(self) -> tuple[int, int]:
        return ASPECTS[self.aspect] if self.aspect >= 0 else (0, 0)

    @property
    def s_start(self) -> float:
        return float(self.s[0])

    @property
    def s_end(self) -> float:
        return float(self.s[-1])

    @property
    def certified(self) -> bool:
        """Every step certified (a single-sample branch has nothing to certify: ``False``)."""
        return bool(len(self.step_certified) and self.step_certified.all())

    @property
    def certified_fraction(self) -> float:
        """Share of the branch's ``s`` length covered by certified steps."""
        ds = np.diff(self.s)
        total = ds.sum()
        return float(ds[self.step_certified].sum() / total) if total > 0 else 0.0

    def at(self, s: float) -> np.ndarray:
        """Joint vector at a sample ``s`` of this branch (``ValueError`` otherwise)."""
        k = np.flatnonzero(self.s == s)
        if not k.size:
            raise ValueError(f"s = {s} is not a sample of this branch")
        return self.q[k[0]]


@dataclass(frozen=True)
class Fold:
    """Two branches merging (``kind="merge"``: both end) or born (``"birth"``: both start)
    at ``s``, located within ``bracket`` (width <= ``fold_tol``) by bisection on the exact count."""

    s: float
    branches: tuple
    kind: str
    bracket: tuple


@dataclass
class Tracking:
    """Every branch of a tool path; see :func:`track`."""

    s: np.ndarray
    branches: list
    folds: list
    counts: np.ndarray
    robot: Transpressor = field(repr=False)
    path: ToolPath = field(repr=False)
    limits: np.ndarray = field(repr=False)

    def alive(self, s: float) -> list[int]:
        """Indices of the branches having a sample at ``s``."""
        return [i for i, b in enumerate(self.branches) if b.s[0] <= s <= b.s[-1] and (b.s == s).any()]

    @property
    def certified_fraction(self) -> float:
        """Share of all branch steps (weighted by ``s`` length) that are certified."""
        num = sum(float(np.diff(b.s)[b.step_certified].sum()) for b in self.branches)
        den = sum(float(b.s[-1] - b.s[0]) for b in self.branches)
        return num / den if den > 0 else 0.0

    def to_dict(self) -> dict:
        """The JSON shape of ``transpressor track --json`` (every ``"q"`` in the robot's joint
        values, named by ``"convention"``)."""
        return {
            "convention": cell.convention(self.robot),
            "s": [float(v) for v in self.s],
            "branches": [
                {
                    "aspect": int(b.aspect),
                    "s": [float(v) for v in b.s],
                    "q": [[float(v) for v in row] for row in b.q],
                    "start": b.start,
                    "end": b.end,
                    "certified": b.certified,
                }
                for b in self.branches
            ],
            "folds": [{"s": float(f.s), "branches": [f.branches[0], f.branches[1]]} for f in self.folds],
        }

    def summary(self) -> str:
        lines = [f"{len(self.s)} samples, {len(self.branches)} branches, {len(self.folds)} folds, "
                 f"certified fraction {self.certified_fraction:.3f}"]
        for i, b in enumerate(self.branches):
            ends = []
            for kind, partner, sv in ((b.start, b.start_partner, b.s_start), (b.end, b.end_partner, b.s_end)):
                ends.append(f"{kind}@{sv:.9f}" + (f"(with {partner})" if partner is not None else ""))
            lines.append(
                f"  {i:3d} aspect {b.aspect} {b.aspect_class}: {ends[0]} -> {ends[1]}, "
                f"{len(b.s)} samples, certified {b.certified_fraction:.3f}"
            )
        for f in self.folds:
            lines.append(f"  fold ({f.kind}) at s = {f.s:.10f}: branches {f.branches}")
        return "\n".join(lines)


def joint_jacobian(robot: Transpressor, q) -> np.ndarray:
    """``dX/dq`` of the flange in the robot's joint values: the DH Jacobian at
    ``theta = joint_sign * q + joint_offset`` times ``diag(joint_sign)`` (rows ``(v, omega)``)."""
    if not cell.has_joint_map(robot):
        return dh.jacobian(q, robot.table)
    return dh.jacobian(cell.to_dh(robot, q), robot.table) * cell.joint_map(robot)[0]


def polish(robot: Transpressor, q: np.ndarray, TE: np.ndarray, iters: int, fr: np.ndarray) -> tuple[np.ndarray, float]:
    """Newton polish of joint values ``q`` towards the flange pose ``TE``: run on the DH angles,
    returned as joint values next to ``q`` (not wrapped); ``(q, residual)``."""
    if not cell.has_joint_map(robot):
        return newton_polish(np.ascontiguousarray(q, dtype=float), TE, robot.table, iters, fr)
    th, res = newton_polish(np.ascontiguousarray(cell.to_dh(robot, q)), TE, robot.table, iters, fr)
    return cell.from_dh_lifted(robot, th), res


def _wrapdiff(a, b):
    """``a - b`` wrapped to ``[-pi, pi)`` per joint."""
    return np.mod(a - b + np.pi, TWO_PI) - np.pi


def default_limits() -> np.ndarray:
    """The URDF's joint limits, ``(6, 2)``: ``+-2 pi`` for every joint."""
    return np.tile([-JOINT_LIMIT, JOINT_LIMIT], (6, 1))


def _check_limits(limits) -> np.ndarray:
    if limits is None:
        return default_limits()
    from ..validation import real_array

    lim = np.array(real_array(limits, "limits"), dtype=float)  # the dtype rule of every entry point
    if lim.shape == (2,):
        lim = np.tile(lim, (6, 1))
    if lim.shape != (6, 2) or not np.all(np.isfinite(lim)) or (lim[:, 0] >= lim[:, 1]).any():
        raise ValueError(f"limits must be (6, 2) finite (lower, upper) pairs with lower < upper, got {limits!r}")
    return lim


def _fit(q: np.ndarray, lim: np.ndarray) -> np.ndarray | None:
    """The lift ``q + 2 pi k`` inside the limits nearest to ``q`` (``None`` if none)."""
    out = q.copy()
    for j in range(6):
        k_lo = np.ceil((lim[j, 0] - q[j]) / TWO_PI)
        k_hi = np.floor((lim[j, 1] - q[j]) / TWO_PI)
        if k_lo > k_hi:
            return None
        out[j] = q[j] + TWO_PI * np.clip(0.0, k_lo, k_hi)
    return out


def _inside(q: np.ndarray, lim: np.ndarray) -> bool:
    return bool(np.all((q >= lim[:, 0]) & (q <= lim[:, 1])))


class _Tracker:
    def __init__(self, robot, path, samples, max_step, limits, fold_tol, max_samples):
        self.robot, self.path = robot, path
        self.max_step, self.fold_tol, self.max_samples = max_step, fold_tol, max_samples
        self.lim = limits
        self.fr = np.empty((7, 4, 4))
        grid = np.unique(np.concatenate([np.linspace(0.0, 1.0, samples), path.breakpoints]))
        res = self.robot.ik_batch(self.path.poses(grid), method="exact")
        self.exact = {}
        for k, (si, r) in enumerate(zip(grid, res)):
            if r.infinite:
                # an isolated pose with a continuum of IKS (a degenerate border): sample beside it
                if k in (0, len(grid) - 1):
                    raise ValueError(f"the tool path starts or ends at a pose with infinitely many IKS (s = {si})")
                si = si + 1e-3 * (grid[k + 1] - si)
                q = self.solve_one(si)
                if q is None:
                    raise ValueError(f"the tool path passes poses with infinitely many IKS near s = {si:.12g}")
                self.exact[float(si)] = q
            else:
                self.exact[float(si)] = r.q

    def solve_one(self, s: float) -> np.ndarray | None:
        """The exact IKS at ``s``, or ``None`` when the pose has a continuum of them."""
        r = self.robot.ik_batch(self.path.poses(s), method="exact")[0]
        return None if r.infinite else r.q

    def _twists(self, s: np.ndarray) -> np.ndarray:
        return self.path.twists(np.clip(s, 0.0, 1.0))

    def predict(self, Q: np.ndarray, a: float, b: float) -> np.ndarray:
        """One RK4 step of ``dq/ds = J(q)^-1 dX/ds`` for all rows of ``Q``."""
        h = b - a
        # evaluate the twist strictly inside [a, b): the path's primitives meet at grid samples
        ts = a + h * np.array([0.0, 0.5, 0.5, 1.0 - 1e-9])
        tw = self._twists(ts)

        def f(q, k):
            J = joint_jacobian(self.robot, q)
            rhs = np.broadcast_to(tw[k], (len(q), 6))[..., None]
            try:
                return np.linalg.solve(J, rhs)[..., 0]
            except np.linalg.LinAlgError:  # a row exactly singular: least squares for all rows
                return (np.linalg.pinv(J) @ rhs)[..., 0]

        k1 = f(Q, 0)
        k2 = f(Q + 0.5 * h * k1, 1)
        k3 = f(Q + 0.5 * h * k2, 2)
        k4 = f(Q + h * k3, 3)
        return Q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    def correct(self, q: np.ndarray, s: float) -> tuple[np.ndarray, float]:
        return polish(self.robot, q, self.path.poses(s)[0], 20, self.fr)

    def match(self, QA: np.ndarray, a: float, b: float, EB: np.ndarray, tiny: bool):
        """Match lifted ``QA`` at ``a`` to exact ``EB`` at ``b``.

        Returns ``(m, QB, ok)``: ``m[i]`` the index in ``EB`` or -1, ``QB`` the lifted values,
        ``ok`` when every row is matched one-to-one without ambiguity within ``max_step``.
        """
        nA, nB = len(QA), len(EB)
        m = -np.ones(nA, dtype=int)
        QB = np.full((nA, 6), np.nan)
        if nA == 0:
            return m, QB, nB == 0
        P = self.predict(QA, a, b)
        claims: dict[int, list[tuple[float, int]]] = {}

        def attempt(p):
            """Index of the exact IKS the corrector reaches from prediction ``p``, if it is clear."""
            if not np.all(np.isfinite(p)) or nB == 0:
                return None
            qc, res = self.correct(p, b)
            if res > CONVERGED:
                return None
            dc = np.abs(_wrapdiff(EB, qc)).max(axis=1)
            j = int(np.argmin(dc))
            if dc[j] > MATCH_TOL:
                return None
            dp = np.abs(_wrapdiff(EB, p)).max(axis=1)
            others = np.delete(dp, j)
            if others.size and not CLEAR_RATIO * dp[j] < others.min():
                return None
            return j, float(dp[j])

        for i in range(nA):
            got = attempt(P[i])
            if got is None and tiny:
                # within fold_tol of a fold the RK4 stages may step past it: Newton from q itself
                got = attempt(QA[i])
            if got is None:
                continue
            j, near = got
            claims.setdefault(j, []).append((near, i))
            QB[i] = QA[i] + _wrapdiff(EB[j], QA[i])
        for j, cl in claims.items():
            if len(cl) == 1:
                m[cl[0][1]] = j
        ok = nA == nB and (m >= 0).all()
        if ok and not tiny:
            ok = bool(np.abs(QB - QA).max() <= self.max_step)
        return m, QB, ok


def track(
    robot: Transpressor,
    path: ToolPath,
    samples: int = 101,
    max_step: float = 0.05,
    limits=None,
    certify: bool = True,
    fold_tol: float = FOLD_TOL,
    max_samples: int = MAX_SAMPLES,
    progress=None,
) -> Tracking:
    """Every IKS branch along ``path``.

    Parameters
    ----------
    robot : the arm.
    path : a :class:`~.toolpath.ToolPath`, ``s`` in ``[0, 1]``: TCP poses in the world for a
        robot with a tool or base (tracked as :class:`~.toolpath.FlangePath` by the arm without
        them). Every joint vector in and out is the robot's joint values (a URDF's joint map is
        kept: the branches start in the order of :meth:`~transpressor.Transpressor.ik`'s
        solutions at ``s = 0``, and the step certificates take the map exactly).
    samples : initial number of equally spaced samples (>= 2); refined adaptively.
    max_step : largest joint motion (rad, any joint) between consecutive samples of a branch.
    limits : ``(6, 2)`` joint limits on the continuous lifts, or ``(2,)`` for all joints;
        default the robot's :attr:`~transpressor.Transpressor.limits`, else the URDF's ``+-2 pi``.
    certify : run the step certificates (:mod:`.stepcert`) and ``certify_path``; without it
        every step is ``sampled``.
    fold_tol : length of the ``s`` bracket that locates a fold or a joint-limit exit.
    max_samples : refuse (``RuntimeError``) to refine beyond this many global samples.
    progress : optional ``progress(stage, done, total)``, called as the work advances:
        ``("tracking", s, 1.0)`` with the path parameter reached, then
        ``("certifying", steps_done, steps)``.

    Bounds (``ValueError`` with the reason): ``2 <= samples <= max_samples`` and
    ``max_step >=`` :data:`MIN_MAX_STEP`, so the work is bounded by ``max_samples`` global
    samples whatever the input.
    """
    from .. import paths

    if not isinstance(path, ToolPath):
        raise ValueError(f"path must be a ToolPath, got {type(path).__name__}")
    robot, path = reduce_to_flange(robot, path)  # a cell's TCP path, as its flange sees it
    from ..validation import real_scalar

    max_step = real_scalar(max_step, "max_step")
    if int(samples) < 2:
        raise ValueError(f"samples must be >= 2, got {samples}")
    if int(samples) > int(max_samples):
        raise ValueError(f"samples = {int(samples)} is more than max_samples = {int(max_samples)}, the most the tracker refines to; "
                         "use fewer samples (the tracker refines where needed)")
    if not max_step > 0:
        raise ValueError(f"max_step must be a positive number, got {max_step}")
    if max_step < MIN_MAX_STEP:
        raise ValueError(f"max_step = {max_step!r} rad is below {MIN_MAX_STEP:g} rad, 100 times the {MATCH_TOL:g} rad to which "
                         "samples are matched: a finer step cannot be resolved (and would need millions of samples)")
    if not (0 < fold_tol < 1e-3):
        raise ValueError(f"fold_tol must be in (0, 1e-3), got {fold_tol}")
    lim = _check_limits(limits if limits is not None else robot.limits)  # default: the robot's, else +-2 pi
    tr = _Tracker(robot, path, int(samples), float(max_step), lim, float(fold_tol), int(max_samples))

    # a track follows one IKS continuously (lifted); it shows as a branch while a lift is inside the limits
    tracks: list[dict] = []
    branches: list[Branch] = []
    folds: list[Fold] = []

    def open_track(q_wrapped, s, how):
        t = {"q": np.array(q_wrapped, dtype=float), "piece": None, "offset": None}
        tracks.append(t)
        fitted = _fit(t["q"], lim)
        if fitted is not None:
            start_piece(t, s, fitted, how)
        return t

    def start_piece(t, s, q_lift, how):
        t["offset"] = q_lift - t["q"]
        branches.append(Branch(s=[s], q=[q_lift.copy()], start=how))
        t["piece"] = len(branches) - 1

    def end_piece(t, how):
        if t["piece"] is not None:
            branches[t["piece"]].end = how
        t["piece"], t["offset"] = None, None

    s_list = sorted(tr.exact)
    a = s_list[0]
    active = [open_track(q, a, "path_start") for q in tr.exact[a]]
    global_s = [a]
    counts = [len(tr.exact[a])]
    pending = s_list[1:][::-1]  # stack, nearest on top
    while pending:
        b = pending[-1]
        EB = tr.exact[b]
        QA = np.array([t["q"] for t in active]).reshape(-1, 6)
        tiny = (b - a) <= tr.fold_tol
        if len(QA) != len(EB) and not tiny:
            ok, m, QB = False, None, None
        else:
            m, QB, ok = tr.match(QA, a, b, EB, tiny)
        events = False
        if ok or tiny:
            # joint-limit events: a shown lift leaves the limits, or a hidden track gets a lift inside
            for i, t in enumerate(active):
                if m[i] < 0:
                    continue
                if t["piece"] is not None:
                    events |= not _inside(QB[i] + t["offset"], lim)
                else:
                    events |= _fit(QB[i], lim) is not None
        if not tiny and (not ok or events):
            if len(tr.exact) >= tr.max_samples:
                raise RuntimeError(f"more than {tr.max_samples} samples needed near s = {a:.12g}; "
                                   "raise max_samples or max_step")
            for frac in (0.5, 0.4, 0.6, 0.3, 0.7):  # off a degenerate pose with a continuum of IKS
                mid = a + frac * (b - a)
                q_mid = tr.solve_one(mid)
                if q_mid is not None:
                    break
            else:
                raise ValueError(f"the tool path passes poses with infinitely many IKS near s = {a:.12g}")
            tr.exact[mid] = q_mid
            pending.append(mid)
            continue
        # commit the step a -> b
        pending.pop()
        new_active = []
        ending, matched_b = [], set()
        for i, t in enumerate(active):
            if m[i] < 0:
                ending.append(t)
                continue
            matched_b.add(int(m[i]))
            t["q"] = QB[i]
            if t["piece"] is not None:
                ql = QB[i] + t["offset"]
                if _inside(ql, lim):
                    br = branches[t["piece"]]
                    br.s.append(b)
                    br.q.append(ql)
                else:
                    end_piece(t, "joint_limit")
                    fitted = _fit(QB[i], lim)
                    if fitted is not None:
                        start_piece(t, b, fitted, "joint_limit")
            else:
                fitted = _fit(QB[i], lim)
                if fitted is not None:
                    start_piece(t, b, fitted, "joint_limit")
            new_active.append(t)
        born = [open_track(EB[j], b, "fold") for j in range(len(EB)) if j not in matched_b]
        ended = [t["piece"] for t in ending]
        for t in ending:
            end_piece(t, "fold")
        _pair_fold(branches, folds, ended, [t["piece"] for t in born], a, b,
                   [t["q"] for t in ending], [t["q"] for t in born])
        active = new_active + born
        global_s.append(b)
        counts.append(len(EB))
        a = b
        if progress is not None:
            progress("tracking", a, 1.0)
    for t in active:
        if t["piece"] is not None:
            branches[t["piece"]].end = "path_end"
    for br in branches:
        br.s = np.array(br.s, dtype=float)
        br.q = np.array(br.q, dtype=float).reshape(-1, 6)
        br.aspect = _aspect_of(robot, br.q)
        br.step_certified = np.zeros(max(len(br.s) - 1, 0), dtype=bool)
        br.step_notes = ["not certified (certify=False)"] * len(br.step_certified)
    if certify:
        total, done = sum(max(len(br.s) - 1, 0) for br in branches), 0

        def tick():
            nonlocal done
            done += 1
            progress("certifying", done, total)

        for br in branches:
            _certify_branch(robot, path, br, paths, tick if progress is not None else None)
    return Tracking(np.array(global_s), branches, folds, np.array(counts), robot, path, lim)


def _aspect_of(robot: Transpressor, Q: np.ndarray) -> int:
    """The aspect of a branch: the class of its samples away from the singular set (the most common)."""
    cls = aspect_class(robot, Q)
    good = (cls != 0).all(axis=1)
    if not good.any():
        return -1
    keys = [tuple(map(int, c)) for c in cls[good]]
    best = max(set(keys), key=keys.count)
    return ASPECTS.index(best)


def _pair_fold(branches, folds, ended, born, a, b, q_end, q_born):
    """Pair the branches ending (born) in one fold bracket by proximity of their last (first) samples.

    Within ``fold_tol`` of a fold the merging pair is about ``sqrt(fold_tol)`` apart while
    other IKS are far, so proximity within the bracket identifies the partner.
    """
    for idx, qs, kind, s_fold in ((ended, q_end, "merge", a), (born, q_born, "birth", b)):
        left = list(range(len(idx)))
        while len(left) >= 2:
            best = None
            for x in range(len(left)):
                for y in range(x + 1, len(left)):
                    d = float(np.abs(_wrapdiff(qs[left[x]], qs[left[y]])).max())
                    if best is None or d < best[0]:
                        best = (d, left[x], left[y])
            _, x, y = best
            left.remove(x)
            left.remove(y)
            i, j = idx[x], idx[y]
            for u, v in ((i, j), (j, i)):
                if u is not None:
                    if kind == "merge":
                        branches[u].end_partner = v
                    else:
                        branches[u].start_partner = v
            if i is not None or j is not None:
                folds.append(Fold(0.5 * (a + b), (i, j), kind, (a, b)))


def _certify_branch(robot: Transpressor, path: ToolPath, br: Branch, paths_mod, tick=None) -> None:
    """Step certificates of one branch: the box chain per step, and ``certify_path`` on its joint polyline."""
    from .stepcert import certify_step

    n = len(br.s) - 1
    if n <= 0:
        return
    ok = np.zeros(n, dtype=bool)
    notes = [""] * n
    for k in range(n):
        c = certify_step(robot, path, float(br.s[k]), float(br.s[k + 1]), br.q[k], br.q[k + 1])
        ok[k] = c.certified
        notes[k] = "" if c.certified else f"sampled: {c.reason}"
        if tick is not None:
            tick()
    whole = paths_mod.certify_path(robot, br.q)
    if not whole.certified:
        for k in np.flatnonzero(ok):
            seg = paths_mod.certify_path(robot, br.q[k : k + 2])
            if not seg.certified:
                ok[k] = False
                notes[k] = "sampled: det J not bounded away from 0 on the joint segment"
    br.step_certified = ok
    br.step_notes = notes
