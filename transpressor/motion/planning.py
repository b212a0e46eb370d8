"""Plan a joint trajectory along a tool path, changing solution without crossing a singularity.

A plan follows one branch of a :class:`~.tracking.Tracking`. Where that branch ends before
``s = 1`` (a fold, or a joint limit) the arm stops at a safe earlier sample ``s_r`` (``|det J|``
not small) and moves, off the tool path, along a *certified* singularity-free joint path
(:func:`transpressor.paths.find_path`) to another IKS of the same pose ``X(s_r)`` in the same
aspect whose branch goes on; then it follows that branch. On a cuspidal robot such an IKS
exists at every pose with 8 or more IKS (2 or more per aspect): the manoeuvre is impossible
on a non-cuspidal arm, where two IKS of one aspect are never joined without a singularity.
A change to another aspect is impossible without crossing ``det J = 0`` (by continuity), so
it is never proposed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..robot import Transpressor
from .toolpath import FlangePath, ToolPath, reduce_to_flange
from .tracking import Tracking, _inside, _wrapdiff, track

OBJECTIVES = ("joint_distance",)
MAX_RECONFIGURATIONS = 8


@dataclass(frozen=True)
class Segment:
    """One piece of a :class:`Plan`.

    ``kind``: ``"follow"`` (along branch ``branch`` on ``s`` in ``[s[0], s[-1]]``, the tool on
    the path) or ``"reconfigure"`` (at the fixed ``s`` value ``s[0]``, from branch
    ``branch[0]`` to ``branch[1]``, the tool off the path in between). ``q``: ``(K, 6)``
    joint waypoints (lifted, continuous with the neighbouring segments). ``certified``: every
    step proven (follow) or the joint path proven singularity-free (reconfigure).
    ``certificate``: the certified fraction of the steps (follow) or the
    :class:`~transpressor.paths.PathCertificate` (reconfigure). ``cost``: joint distance
    (sum of Euclidean norms of the waypoint differences, radians).
    """

    kind: str
    s: np.ndarray
    q: np.ndarray
    branch: object
    certified: bool
    certificate: object = field(repr=False)
    cost: float = 0.0


@dataclass
class Plan:
    """Outcome of :func:`plan`: ``feasible`` and the ``segments``, or ``reason`` why not."""

    feasible: bool
    reason: str
    segments: list
    start_branch: int | None
    tracking: Tracking = field(repr=False)

    @property
    def cost(self) -> float:
        return float(sum(seg.cost for seg in self.segments))

    @property
    def certified(self) -> bool:
        return self.feasible and all(seg.certified for seg in self.segments)

    @property
    def trajectory(self) -> np.ndarray:
        """``(N, 6)`` all joint waypoints in order (duplicate junction points removed)."""
        rows = []
        for seg in self.segments:
            rows.extend(seg.q if not rows else seg.q[1:])
        return np.array(rows).reshape(-1, 6)

    @property
    def trajectory_s(self) -> np.ndarray:
        """``(N,)`` the path parameter of each trajectory row (``nan`` inside a reconfiguration)."""
        out = []
        for seg in self.segments:
            s = seg.s if seg.kind == "follow" else np.r_[seg.s[0], np.full(len(seg.q) - 2, np.nan), seg.s[0]]
            out.extend(s if not out else s[1:])
        return np.array(out, dtype=float)

    def to_dict(self) -> dict:
        """JSON-ready: feasibility, reason, cost and each segment with its waypoints (joint
        values of the robot, named by ``"convention"``)."""
        from .. import cell

        return {
            "convention": cell.convention(self.tracking.robot),
            "feasible": self.feasible,
            "reason": self.reason,
            "start_branch": self.start_branch,
            "cost": self.cost,
            "certified": self.certified,
            "segments": [
                {
                    "kind": seg.kind,
                    "s": [float(v) for v in seg.s],
                    "q": [[float(v) for v in row] for row in seg.q],
                    "branch": list(seg.branch) if isinstance(seg.branch, tuple) else seg.branch,
                    "certified": bool(seg.certified),
                    "certificate": (
                        {"certified_fraction": float(seg.certificate)}
                        if seg.kind == "follow"
                        else {"lower_bound_abs_det": float(seg.certificate.lower_bound)}
                    ),
                    "cost": float(seg.cost),
                }
                for seg in self.segments
            ],
        }

    def summary(self) -> str:
        head = "feasible" if self.feasible else "INFEASIBLE"
        lines = [f"{head}: {self.reason}; cost {self.cost:.4f} rad, certified {self.certified}"]
        for seg in self.segments:
            if seg.kind == "follow":
                lines.append(f"  follow branch {seg.branch} on s in [{seg.s[0]:.9f}, {seg.s[-1]:.9f}] "
                             f"({len(seg.s)} samples, certified fraction {seg.certificate:.3f}), cost {seg.cost:.4f}")
            else:
                lines.append(f"  reconfigure at s = {seg.s[0]:.9f}: branch {seg.branch[0]} -> {seg.branch[1]} "
                             f"({len(seg.q)} waypoints, certified {seg.certified}, |det J| >= "
                             f"{seg.certificate.lower_bound:.3g}), cost {seg.cost:.4f}")
        return "\n".join(lines)


def _length(Q: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(Q, axis=0), axis=1).sum()) if len(Q) > 1 else 0.0


def _follow(T: Tracking, i: int, s0: float, s1: float, shift: np.ndarray) -> Segment:
    br = T.branches[i]
    k = (br.s >= s0) & (br.s <= s1)
    idx = np.flatnonzero(k)
    steps = idx[:-1]
    ds = np.diff(br.s[idx])
    cert = br.step_certified[steps] if len(steps) else np.zeros(0, dtype=bool)
    frac = float(ds[cert].sum() / ds.sum()) if ds.sum() > 0 else 1.0
    Q = br.q[idx] + shift
    return Segment("follow", br.s[idx], Q, i, bool(cert.all()) if len(cert) else True, frac, _length(Q))


def _switch_points(T: Tracking, i: int, s_cur: float, safe_fraction: float, tries: int) -> list[int]:
    """Sample indices of branch ``i`` (after ``s_cur``) to stop at: the latest with ``|det J|``
    at least ``safe_fraction`` of the branch's largest, then a few earlier ones."""
    br = T.branches[i]
    det = np.abs(T.robot.det_jacobian(br.q))
    ok = np.flatnonzero((det >= safe_fraction * det.max()) & (br.s >= s_cur))
    if not ok.size:
        return []
    picks = [int(ok[-1])]
    for frac in np.linspace(0.8, 0.0, tries - 1):
        k = int(ok[int(round(frac * (len(ok) - 1)))])
        if k not in picks:
            picks.append(k)
    return picks


def _reconfiguration(robot, T: Tracking, q_from, q_to, rest, search: bool = True):
    """A certified joint path from ``q_from`` to a lift ``q_to + shift`` such that the path and the
    branch after it (``rest + shift``) stay inside the limits: ``(PathResult, shift)``, or
    ``(None, why)``.

    Linear paths to the lifts inside the limits first (a segment between two points of the
    limit box stays in it), then :func:`transpressor.paths.find_path`.
    """
    from ..paths import PathResult, certify_path, find_path

    import itertools

    base = q_from + _wrapdiff(q_to, q_from)  # every joint the short way
    # every joint either the short way or the other way round: 64 lifts, fewest detours first
    other = np.where(base > q_from, -2 * np.pi, 2 * np.pi)
    flips = sorted(itertools.product((0, 1), repeat=6), key=sum)
    lifts = [base + np.array(f) * other for f in flips]
    lim = T.limits
    inside = []
    for lift in lifts:
        shift = 2 * np.pi * np.round((lift - q_to) / (2 * np.pi))
        if all(_inside(q, lim) for q in rest + shift):
            # End exactly at the next segment's first sample (the same float q_to + shift), not at
            # the lift computed the other way round: a certified chain has no gap, not even of an ulp.
            inside.append((q_to + shift, shift))
    for lift, shift in inside:
        cert = certify_path(robot, np.stack([q_from, lift]))
        if cert.certified:
            return PathResult("certified", "linear path", cert, within_limits=True), shift
    if not search:
        return None, "no certified path inside the limits (linear lifts)"
    # one intermediate waypoint, the midpoint moved along one joint (the paper's adjustment, any joint)
    for lift, shift in inside[:2]:
        mid = 0.5 * (q_from + lift)
        for amount in (0.5, -0.5, 1.0, -1.0):
            for jnt in range(6):
                w = mid.copy()
                w[jnt] += amount
                if not _inside(w, lim):
                    continue
                cert = certify_path(robot, np.stack([q_from, w, lift]))
                if cert.certified:
                    return PathResult("certified", f"midpoint moved by {amount:+g} rad in joint {jnt + 1}", cert, within_limits=True), shift
    res = find_path(robot, q_from, q_to, limits=lim)  # constructions inside the limits first
    if res.status != "certified":
        return None, f"find_path: {res.status} ({res.reason})"
    W = np.array(res.certificate.waypoints, dtype=float)
    shift = 2 * np.pi * np.round((W[-1] - q_to) / (2 * np.pi))
    if not (all(_inside(q, lim) for q in W) and all(_inside(q, lim) for q in rest + shift)):
        return None, "the certified paths found leave the joint limits"
    if not np.array_equal(W[-1], q_to + shift):  # end on the next segment's first sample, then prove that path
        W[-1] = q_to + shift
        cert = certify_path(robot, W)
        if not cert.certified or not _inside(W[-1], lim):
            return None, f"find_path's path, ended on the next branch's sample, is not certified: {cert.reason}"
        res = PathResult("certified", res.reason, cert, res.method, within_limits=True)
    return res, shift


def _plan_from(T: Tracking, start: int, shift0: np.ndarray, safe_fraction: float, tries: int) -> Plan:
    robot = T.robot
    segments: list[Segment] = []
    i, s_cur, shift = start, 0.0, shift0.copy()
    for _ in range(MAX_RECONFIGURATIONS + 1):
        br = T.branches[i]
        if br.end == "path_end":
            segments.append(_follow(T, i, s_cur, 1.0, shift))
            n = sum(seg.kind == "reconfigure" for seg in segments)
            return Plan(True, f"reaches s = 1 with {n} change(s) of solution", segments, start, T)
        s_f = br.s_end
        # candidates: the same aspect, alive at the stop sample, and going on past this branch's end
        best = None
        tried = []
        searched: set[int] = set()  # the waypoint search runs once per target branch (it is slow)
        for k in _switch_points(T, i, s_cur, safe_fraction, tries):
            s_r = float(br.s[k])
            q_from = br.q[k] + shift
            for j in T.alive(s_r):
                other = T.branches[j]
                if j == i or other.aspect != br.aspect or other.s_end <= s_f:
                    continue
                q_to = other.at(s_r)
                res, new_shift = _reconfiguration(robot, T, q_from, q_to, other.q[other.s >= s_r], j not in searched)
                searched.add(j)
                tried.append((s_r, j, "certified" if res is not None else new_shift))
                if res is None:
                    continue
                W = res.certificate.waypoints
                cost = _length(W)
                key = (other.s_end < 1.0, cost)
                if best is None or key < best[0]:
                    best = (key, k, j, res, new_shift)
            if best is not None and best[0][0] is False:
                break  # a certified change to a branch that reaches s = 1: stop at the latest such sample
        if best is None:
            why = (f"branch {i} (aspect {br.aspect}) ends at a {br.end} at s = {s_f:.9f} and no certified change of "
                   f"solution to another branch of aspect {br.aspect} that goes on was found")
            if not tried:
                why += " (no such branch is alive at a safe stop point; changing aspect would cross a singularity)"
            else:
                why += f" ({len(tried)} candidate(s) tried: " + ", ".join(f"s={a:.4f}->{b}:{c}" for a, b, c in tried[:6]) + ")"
            if s_f > s_cur:
                segments.append(_follow(T, i, s_cur, s_f, shift))
            return Plan(False, why, segments, start, T)
        _, k, j, res, new_shift = best
        s_r = float(br.s[k])
        segments.append(_follow(T, i, s_cur, s_r, shift))
        W = res.certificate.waypoints
        segments.append(Segment("reconfigure", np.array([s_r]), W, (i, j), True, res.certificate, _length(W)))
        i, s_cur, shift = j, s_r, new_shift
    return Plan(False, f"more than {MAX_RECONFIGURATIONS} changes of solution needed", segments, start, T)


def plan(
    robot: Transpressor,
    path: ToolPath,
    start="any",
    objective: str = "joint_distance",
    tracking: Tracking | None = None,
    safe_fraction: float = 0.25,
    tries: int = 4,
    start_tol: float = 1e-6,
    **track_options,
) -> Plan:
    """A joint trajectory along ``path`` from ``start``.

    Parameters
    ----------
    start : ``"any"`` (every branch starting at ``s = 0``: the least-cost plan among the
        branches that reach ``s = 1`` without a change of solution if there are any, else the
        least-cost feasible plan) or a joint vector ``q0`` (6,), an IKS of the start pose (any ``2 pi`` lift;
        the plan starts at ``q0`` as given). Joint vectors in and out are the robot's joint
        values (a URDF's, with its joint map), as in :func:`~.tracking.track`.
    objective : ``"joint_distance"``: total joint-space length of the trajectory (radians).
    tracking : a :func:`~.tracking.track` result of the same robot and path to reuse;
        otherwise it is computed with ``track_options``.
    safe_fraction : a change of solution starts at a sample where ``|det J|`` is at least this
        share of the branch's largest value.
    tries : how many stop samples to try per ended branch.
    start_tol : ``q0`` must be this close (rad, every joint, wrapped) to an IKS of the start
        pose; the plan then starts at that IKS, lifted next to ``q0``.

    Returns a :class:`Plan`; when infeasible, ``reason`` says where and why, and ``segments``
    hold the part that can be followed.
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    if not (0 < safe_fraction < 1):
        raise ValueError(f"safe_fraction must be in (0, 1), got {safe_fraction}")
    given = path
    robot, path = reduce_to_flange(robot, path)  # a cell's TCP path, as its flange sees it
    T = tracking if tracking is not None else track(robot, path, **track_options)
    same_path = T.path is path or (
        # a cell's path reduced again: the same world path and the same flange reduction
        isinstance(T.path, FlangePath) and isinstance(path, FlangePath) and T.path.world is given
        and np.array_equal(T.path.L, path.L) and np.array_equal(T.path.Rr, path.Rr)
    )
    if T.robot != robot or not same_path:
        raise ValueError("tracking was computed for another robot or path")
    starts = [i for i, b in enumerate(T.branches) if b.s_start == 0.0]
    if isinstance(start, str):
        if start != "any":
            raise ValueError(f"start must be 'any' or a joint vector (6,), got {start!r}")
        if not starts:
            return Plan(False, "no IKS of the start pose within the joint limits", [], None, T)
        # branches that reach s = 1 need no change of solution: those plans are preferred
        direct = [i for i in starts if T.branches[i].end == "path_end"]
        if direct:
            return min((_plan_from(T, i, np.zeros(6), safe_fraction, tries) for i in direct), key=lambda p: p.cost)
        plans = [_plan_from(T, i, np.zeros(6), safe_fraction, tries) for i in starts]
        good = [p for p in plans if p.feasible]
        if good:
            return min(good, key=lambda p: p.cost)
        reasons = "; ".join(f"from branch {p.start_branch}: {p.reason}" for p in plans)
        best = max(plans, key=lambda p: p.segments[-1].s[-1] if p.segments else 0.0)
        return Plan(False, f"infeasible from every start: {reasons}", best.segments, best.start_branch, T)
    from ..validation import real_array

    q0 = real_array(start, "start")  # the dtype rule of every entry point: no bool, complex, strings
    if q0.shape != (6,) or not np.all(np.isfinite(q0)):
        raise ValueError(f"start must be 'any' or a finite joint vector of shape (6,), got shape {q0.shape}")
    for i in starts:
        d = _wrapdiff(q0, T.branches[i].q[0])
        if np.abs(d).max() <= start_tol:
            shift = 2 * np.pi * np.round((q0 - T.branches[i].q[0]) / (2 * np.pi))
            if not _inside(T.branches[i].q[0] + shift, T.limits):
                return Plan(False, "start is outside the joint limits", [], i, T)
            return _plan_from(T, i, shift, safe_fraction, tries)
    return Plan(False, f"start is not an IKS of the start pose within the joint limits (tolerance {start_tol:g} rad)", [], None, T)
