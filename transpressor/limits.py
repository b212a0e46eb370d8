"""Joint limits and the ``2 pi`` lifts of IK solutions inside them.

An IK solution is a configuration, i.e. joint angles modulo ``2 pi`` (the solvers return the
representative in ``(-pi, pi]``). A joint whose limits span more than ``2 pi`` (the generated
URDF's ``+-2 pi``, or a real wrist's) can reach one configuration at several joint values
``q_j + 2 pi k``: its *lifts*. Limits are a ``(6, 2)`` array of ``[lower, upper]`` joint values in
the robot's own joint coordinates (the URDF's, see :mod:`transpressor.cell`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .dh import as_joint_batch
from .ik.result import IKResult
from .urdf import JOINT_LIMIT

TWO_PI = 2.0 * math.pi
DEFAULT_LIMITS = np.array([[-JOINT_LIMIT, JOINT_LIMIT]] * 6)  # the generated URDF's limits
DEFAULT_LIMITS.flags.writeable = False


def as_limits(limits, name: str = "limits") -> np.ndarray:
    """Validate joint limits: ``(6, 2)`` rows ``[lower, upper]`` with ``lower <= upper``, no NaN.

    Infinite bounds are allowed (a continuous joint); they cannot be lifted (see :func:`lifts`).
    Returns a read-only float copy.
    """
    arr = np.array(limits, dtype=float)
    if arr.shape != (6, 2):
        raise ValueError(f"{name} must have shape (6, 2) (lower, upper per joint), got {np.shape(limits)}")
    if np.isnan(arr).any():
        raise ValueError(f"{name} contains NaN")
    bad = np.flatnonzero(arr[:, 0] > arr[:, 1])
    if bad.size:
        j = int(bad[0])
        raise ValueError(f"{name}[{j}]: lower {arr[j, 0]} > upper {arr[j, 1]}")
    arr.flags.writeable = False
    return arr


def within(q, limits) -> np.ndarray:
    """Per row of ``q`` (``(6,)`` or ``(N, 6)``): are all joints inside the closed box ``limits``?"""
    qs, single = as_joint_batch(q)
    lim = as_limits(limits)
    ok = np.all((qs >= lim[:, 0]) & (qs <= lim[:, 1]), axis=1)
    return ok[0] if single else ok


def path_within_limits(waypoints, limits) -> bool:
    """Is the piecewise-linear joint path through ``waypoints`` (``(M, 6)``) inside the box ``limits``?

    Exact, not sampled: the box is convex and every point of a segment is a convex combination
    of its two end waypoints, so the whole path is inside iff every waypoint is.
    """
    return bool(np.all(within(np.atleast_2d(waypoints), limits)))


def find_path_within_limits(robot, q0, q1):
    """:func:`transpressor.paths.find_path` between joint vectors of ``robot``, kept only inside its limits.

    The path finder works on DH angles, so with a URDF's joint map the search runs on
    ``theta = joint_sign * q + joint_offset`` (an affine change of coordinates maps piecewise-linear
    paths to piecewise-linear paths, and ``det J`` only changes by ``prod(joint_sign)``) and the
    waypoints are mapped back, on the lift of ``q0``. The mapping back rounds, so the returned
    waypoints are certified again as they are (:func:`~transpressor.certify.certify_path` takes the
    joint map exactly); the result's certificate is that one. Returns ``(result, waypoints,
    inside)``: the path finder's result, the waypoints in the robot's joint values (``None`` if
    none was certified) and whether they lie inside :attr:`robot.joint_limits` (exact,
    :func:`path_within_limits`).
    """
    from .certify import certify_path  # here: certify imports robot, which imports this module
    from .paths import find_path
    from .robot import Transpressor

    q0 = as_joint_batch(q0, "q0")[0][0]
    sign = np.ones(6) if robot.joint_sign is None else np.asarray(robot.joint_sign, dtype=float)
    offset = np.zeros(6) if robot.joint_offset is None else np.asarray(robot.joint_offset, dtype=float)
    with np.errstate(invalid="ignore"):  # infinite bounds stay infinite
        ends = np.asarray(robot.joint_limits, dtype=float) * sign[:, None] + offset[:, None]
    dh_limits = np.sort(ends, axis=1)  # the box in DH angles (a flipped joint swaps its bounds)
    result = find_path(Transpressor(*robot.params), robot.to_dh(q0), robot.to_dh(q1), limits=dh_limits)
    if result.status != "certified":
        return result, None, False
    W = (np.asarray(result.certificate.waypoints, dtype=float) - offset) * sign
    W += q0 - W[0]  # a whole number of turns per joint (up to rounding): det J is 2 pi periodic
    W[0] = q0
    cert = certify_path(robot, W)
    if not cert.certified:  # rounding moved a waypoint onto a singularity: not expected, never hidden
        why = f"the path found in DH angles, mapped to the joint values, is not certified: {cert.reason}"
        return replace(result, status="not_found", reason=why, certificate=cert), None, False
    inside = path_within_limits(W, robot.joint_limits)
    return replace(result, certificate=cert, within_limits=inside), W, inside


def lifts(q, limits) -> tuple[np.ndarray, np.ndarray]:
    """All ``2 pi`` lifts of each row of ``q`` inside ``limits``.

    Returns ``(Q, row)``: ``Q`` ``(M, 6)`` holds every joint vector ``q_i + 2 pi k`` (``k`` in
    ``Z^6``) inside the closed box, grouped by input row in order and lexicographically sorted
    within a row; ``row[m]`` is the input row that ``Q[m]`` lifts. Joint ``j`` of a row has
    ``floor((hi - q_j) / 2pi) - ceil((lo - q_j) / 2pi) + 1`` lifts (checked again on the rounded
    values), and a row has the product over its joints, so no lift is missed or repeated.
    A joint with an infinite bound (continuous) is not lifted: infinitely many lifts would fit,
    and its given value stands for them.
    """
    qs, _ = as_joint_batch(q)
    lim = as_limits(limits)
    out, rows = [], []
    for i, qi in enumerate(qs):
        per_joint = []
        for j in range(6):
            if not np.all(np.isfinite(lim[j])):
                per_joint.append(qi[j : j + 1][(qi[j] >= lim[j, 0]) & (qi[j] <= lim[j, 1])])
                continue
            k = np.arange(math.ceil((lim[j, 0] - qi[j]) / TWO_PI) - 1, math.floor((lim[j, 1] - qi[j]) / TWO_PI) + 2)
            v = qi[j] + TWO_PI * k
            per_joint.append(v[(v >= lim[j, 0]) & (v <= lim[j, 1])])  # the +-1 margin and this check absorb rounding
        if any(len(v) == 0 for v in per_joint):
            continue
        grid = np.stack(np.meshgrid(*per_joint, indexing="ij"), axis=-1).reshape(-1, 6)
        out.append(grid)
        rows.append(np.full(len(grid), i))
    if not out:
        return np.zeros((0, 6)), np.zeros(0, dtype=int)
    return np.concatenate(out), np.concatenate(rows)


@dataclass(frozen=True)
class LimitedIKResult(IKResult):
    """IK solutions inside joint limits (an :class:`~transpressor.ik.IKResult` with three more fields).

    Attributes
    ----------
    solution : ``(k,)`` index of the (wrapped, unlimited) IKS each row lifts, in the order of the
        unlimited result; rows of one IKS are adjacent.
    nearest : row closest to the ``seed`` (Euclidean distance of joint values), or ``None``
        without a seed or without solutions.
    limits : the ``(6, 2)`` limits applied.
    """

    solution: np.ndarray = field(default=None, repr=False)
    nearest: int | None = None
    limits: np.ndarray = field(default=None, repr=False)


def apply_limits(res: IKResult, limits, lifts_: bool = False, seed=None) -> LimitedIKResult:
    """The solutions of ``res`` inside ``limits``.

    ``lifts_=False``: one row per IKS that has a lift inside the limits, the lift nearest to
    ``seed`` (or, without a seed, to the wrapped solution); IKS with no lift inside are dropped.
    ``lifts_=True``: every lift inside the limits (see :func:`lifts`). ``nearest`` marks the row
    nearest to ``seed``.
    """
    lim = as_limits(limits)
    if seed is not None:
        seed = as_joint_batch(seed, "seed")[0][0]
    q = np.asarray(res.q, dtype=float).reshape(-1, 6)
    Q, row = lifts(q, lim)
    if not lifts_ and len(Q):
        ref = seed if seed is not None else q[row]
        d = np.linalg.norm(Q - ref, axis=1)
        first = [np.flatnonzero(row == i)[np.argmin(d[row == i])] for i in np.unique(row)]
        Q, row = Q[first], row[first]
    nearest = None
    if seed is not None and len(Q):
        nearest = int(np.argmin(np.linalg.norm(Q - seed, axis=1)))
    names = None if res.config_names is None else tuple(res.config_names[i] for i in row)
    # The near-double partner of a row: the first row lifting its partner IKS (-1 if none kept).
    first_row = {int(s): k for k, s in reversed(list(enumerate(row)))}
    partner = np.array([first_row.get(int(res.partner[s]), -1) if res.partner[s] >= 0 else -1 for s in row], dtype=np.int8)
    return LimitedIKResult(
        q=Q, residuals=np.asarray(res.residuals)[row], labels=np.asarray(res.labels)[row], infinite=res.infinite,
        near_continuum=res.near_continuum, near_singular=res.near_singular,
        multiplicity=np.asarray(res.multiplicity)[row], partner=partner,
        method=res.method, pose=res.pose, config_names=names, solution=row, nearest=nearest, limits=lim,
    )
