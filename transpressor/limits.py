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
    Returns a read-only float copy. The dtype rule of every entry point
    (:func:`transpressor.validation.real_array`): real numbers only, no bool, complex or strings.
    """
    from .validation import real_array

    arr = np.array(real_array(limits, name), dtype=float)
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
    waypoints are mapped back, on the lift of ``q0``, the last one replaced by the float nearest
    the real ``2 pi`` lift of ``q1`` (``end_turns``, as in ``find_path``). The mapping back rounds, so the returned
    waypoints are certified again as they are (:func:`~transpressor.certify.certify_path` takes the
    joint map exactly); the result's certificate is that one. Returns ``(result, waypoints,
    inside)``: the path finder's result, the waypoints in the robot's joint values (``None`` if
    none was certified) and whether they lie inside :attr:`robot.joint_limits` (exact,
    :func:`path_within_limits`).
    """
    from .certify import certify_path  # here: certify imports robot, which imports this module
    from .paths import _snap_end, end_turns, find_path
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
    q1 = as_joint_batch(q1, "q1")[0][0]
    W = _snap_end(W, q1)  # the end: the float nearest the real lift of q1 (q1 itself where it is within pi)
    if W is None:
        why = f"the path found in DH angles ends, in joint values, at a 2 pi lift of q1 that float64 cannot hold within {LIFT_TOL:g} rad"
        return replace(result, status="not_found", reason=why, certificate=None, end_turns=None), None, False
    cert = certify_path(robot, W)
    if not cert.certified:  # rounding moved a waypoint onto a singularity: not expected, never hidden
        why = f"the path found in DH angles, mapped to the joint values, is not certified: {cert.reason}"
        return replace(result, status="not_found", reason=why, certificate=cert), None, False
    inside = path_within_limits(W, robot.joint_limits)
    return replace(result, certificate=cert, within_limits=inside, end_turns=end_turns(q1, W[-1])[0]), W, inside


# ----------------------------------------------------------------- exact 2 pi arithmetic
_TWO_PI_SHIFT = 1400  # fixed-point bits of 2 pi: exact reductions and lifts of any finite float
# round(2 pi 2^1400): |_TWO_PI / 2^1400 - 2 pi| <= 2^-1401 (checked against an arb ball in the tests)
_TWO_PI = int(
    "6487ed5110b4611a62633145c06e0e68948127044533e63a0105df531d89cd9128a5043cc71a026ef7ca8cd9"
    "e69d218d98158536f92f8a1ba7f09ab6b6a8e122f242dabb312f3f637a262174d31bf6b585ffae5b7a035bf6"
    "f71c35fdad44cfd2d74f9208be258ff324943328f6722d9ee1003e5c50b1df82cc6d241b0e2ae9cd348b1fd4"
    "7e9267afc1b2ae91ee51d6cb0e3179ab1042a95dcf6a9483b84b4b36b3861aa7255e4c0278ba3604650c10c",
    16,
)
LIFT_TOL = 1e-12  # a lift q + 2 pi k (k != 0) is returned only as a float within this of the real value
EXACT_LIFT = 2.0**14  # below this magnitude the nearest float is within 2^-40 < LIFT_TOL of any real
MAX_LIFTS = 2**20  # lifts(): at most this many rows are materialised (about 50 MB of joint vectors)
_FAST = 2.0**20  # |values| below this: float lifts x + fl(2 pi) k are within _FAST_ERR of the real ones
_FAST_ERR = 1e-9  # >= |k| |fl(2 pi) - 2 pi| + u (|fl(2 pi) k| + |v|) + ulp(v) / 2 for |x|, |v| <= 2^21


def _fixed(x: float) -> int:
    """``x 2^1400`` as an exact integer (every finite float's denominator is at most ``2^1074``)."""
    num, den = float(x).as_integer_ratio()
    return num << (_TWO_PI_SHIFT - (den.bit_length() - 1))


def nearest_turns(x: float, ref: float) -> int:
    """The integer ``k`` that puts ``x + 2 pi k`` nearest ``ref`` (exact arithmetic on the two floats).

    Exact up to the ``2^-1401`` per turn of the fixed-point ``2 pi``: a tie closer than that to
    a half turn may go either way.
    """
    D = _fixed(ref) - _fixed(x)
    return (2 * D + _TWO_PI) // (2 * _TWO_PI)


def lift_value(x: float, k: int) -> tuple[float, float]:
    """``(v, err)``: the float ``v`` nearest the real ``x + 2 pi k``, and ``err >= |v - (x + 2 pi k)|``.

    ``k = 0`` gives ``(x, 0.0)`` (the value itself, exactly). Otherwise one correctly rounded
    division of exact integers (``2 pi`` to 1400 fractional bits), so
    ``err = ulp(v) / 2 + |k| 2^-1401`` rounded up: at most ``2^-40 < LIFT_TOL`` for
    ``|v| < EXACT_LIFT``, and ``(+-inf, inf)`` when the lift overflows.
    """
    x, k = float(x), int(k)
    if k == 0:
        return x, 0.0
    N = _fixed(x) + k * _TWO_PI
    try:
        v = N / (1 << _TWO_PI_SHIFT)  # int / int: correctly rounded
        tail = math.ldexp(float(abs(k)), -1401)
    except OverflowError:
        return (math.inf if N > 0 else -math.inf), math.inf
    return v, math.nextafter(math.ulp(v) / 2 + tail + 2.0**-1074, math.inf)


def _first_turn(x: float, b: float, strict: bool) -> int:
    """Smallest ``k`` with ``lift_value(x, k)[0] >= b`` (``> b`` if ``strict``); ``b`` finite.

    Decided on the returned (rounded) lifts, which increase with ``k`` while ``|b| <= 2^50``
    (floats there are closer than ``2 pi``); beyond, on the real lifts (none of which is
    representable within :data:`LIFT_TOL` anyway).
    """
    def passes(v: float) -> bool:
        return v > b if strict else v >= b

    if abs(x) <= _FAST and abs(b) <= _FAST:  # float estimate; exact lifts only within _FAST_ERR of b
        k0 = math.ceil((b - x) / TWO_PI)
        prev = None
        for c in range(k0 - 2, k0 + 3):
            v = x + TWO_PI * c
            if v >= b + 2 * _FAST_ERR:
                ok = True
            elif v < b - 2 * _FAST_ERR:
                ok = False
            else:
                ok = passes(lift_value(x, c)[0])
            if ok:
                if prev is False:
                    return c
                break  # k0 - 2 already passes: the estimate is off, take the exact way
            prev = ok
    P = _TWO_PI
    k = -((_fixed(x) - _fixed(b)) // P)  # ceil of the real (b - x) / 2 pi, up to 2^-1401 per turn
    if abs(b) > 2.0**50:
        return k
    while passes(lift_value(x, k - 1)[0]):
        k -= 1
    while not passes(lift_value(x, k)[0]):
        k += 1
    return k


def _turn_range(x: float, lo: float, hi: float) -> tuple[int, int]:
    """``(kmin, kmax)``: the lifts ``lift_value(x, k)`` inside ``[lo, hi]`` are ``kmin <= k <= kmax``
    (empty if ``kmin > kmax``). A joint with an infinite bound is not lifted: ``(0, 0)`` if ``x`` is inside."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return (0, 0) if lo <= x <= hi else (1, 0)
    return _first_turn(x, lo, False), _first_turn(x, hi, True) - 1


def _exact_lift(x: float, k: int, what: str) -> float:
    """``lift_value(x, k)``, refused (``ValueError``) when it is not within :data:`LIFT_TOL` of the real lift."""
    v, err = lift_value(x, k)
    if err > LIFT_TOL:
        raise ValueError(
            f"{what}: the 2 pi lift {x:.17g} + 2 pi ({k}) = {v:.6g} is not representable in float64 within "
            f"{LIFT_TOL:g} rad (floats are {math.ulp(v) if math.isfinite(v) else math.inf:.3g} apart there); "
            f"lifts other than the value itself are exact only below {EXACT_LIFT:g} rad"
        )
    return v


def _ranges(qs: np.ndarray, lim: np.ndarray) -> list[list[tuple[int, int]]]:
    return [[_turn_range(float(x), float(lim[j, 0]), float(lim[j, 1])) for j, x in enumerate(row)] for row in qs]


def lift_counts(q, limits) -> np.ndarray:
    """Per row of ``q`` and joint, how many ``2 pi`` lifts lie inside ``limits``: ``(N, 6)`` object array of ints.

    Closed form (nothing is enumerated): the lifts of a joint are the ``k`` of an integer
    interval, decided on the rounded lifts (:func:`lift_value`). A row has the product over its
    joints. Python ints, since a count can exceed int64 (limits of ``+-1e300``). A joint with
    an infinite bound counts 1 (its value, if inside) or 0.
    """
    qs, _ = as_joint_batch(q)
    lim = as_limits(limits)
    out = np.empty((len(qs), 6), dtype=object)
    for i, row in enumerate(_ranges(qs, lim)):
        for j, (a, b) in enumerate(row):
            out[i, j] = max(0, b - a + 1)
    return out


def nearest_lifts(q, limits, ref=None, name: str = "limits") -> tuple[np.ndarray, np.ndarray]:
    """For each row of ``q`` with a lift inside ``limits``, the lift nearest ``ref`` (``(6,)`` or per row).

    Returns ``(Q, row)`` as :func:`lifts` does, one row per input row that has a lift. The
    Euclidean distance is a sum over joints, so the nearest lift is the nearest per joint
    (ties to the lower lift): closed form, ``O(N)``, for any limits. ``ref`` defaults to the row
    itself. A chosen lift other than the value itself must be representable within
    :data:`LIFT_TOL` (``ValueError`` naming ``name`` otherwise).
    """
    qs, _ = as_joint_batch(q)
    lim = as_limits(limits)
    refs = qs if ref is None else np.broadcast_to(np.asarray(ref, dtype=float), qs.shape)
    out, rows = [], []
    for i, ranges in enumerate(_ranges(qs, lim)):
        if any(a > b for a, b in ranges):
            continue
        v = np.empty(6)
        for j, (a, b) in enumerate(ranges):
            x, r = float(qs[i, j]), float(refs[i, j])
            if a == b:
                k = a
            elif abs(r - x) <= _FAST:
                t = (r - x) / TWO_PI
                k = round(t)
                if abs(t - k) > 0.5 - 1e-6:  # near a half turn: compare the two candidates
                    c = sorted({min(max(math.floor(t), a), b), min(max(math.ceil(t), a), b)})
                    d = [abs(lift_value(x, kk)[0] - r) for kk in c]
                    k = c[int(np.argmin(d))]
            else:
                k = nearest_turns(x, r)
            k = min(max(k, a), b)  # outside the interval: its nearer end (the distance is monotone)
            v[j] = _exact_lift(x, k, f"{name}[{j}]")
        out.append(v)
        rows.append(i)
    if not out:
        return np.zeros((0, 6)), np.zeros(0, dtype=int)
    return np.array(out), np.array(rows, dtype=int)


def lifts(q, limits, max_lifts: int = MAX_LIFTS) -> tuple[np.ndarray, np.ndarray]:
    """All ``2 pi`` lifts of each row of ``q`` inside ``limits``, at most ``max_lifts`` of them.

    Returns ``(Q, row)``: ``Q`` ``(M, 6)`` holds every joint vector ``q_i + 2 pi k`` (``k`` in
    ``Z^6``) inside the closed box, grouped by input row in order and lexicographically sorted
    within a row; ``row[m]`` is the input row that ``Q[m]`` lifts. The count is computed first in
    closed form (:func:`lift_counts`); more than ``max_lifts`` raises ``ValueError`` before
    anything is built (use :func:`nearest_lifts` for one lift per row). Each lift is the float
    nearest the real ``q_j + 2 pi k`` (:func:`lift_value`), decided inside the box on that float,
    and refused unless within :data:`LIFT_TOL` of it. A joint with an infinite bound
    (continuous) is not lifted: infinitely many lifts would fit, and its given value stands for them.
    """
    qs, _ = as_joint_batch(q)
    lim = as_limits(limits)
    ranges = _ranges(qs, lim)
    counts = [math.prod(max(0, b - a + 1) for a, b in row) for row in ranges]
    total = sum(counts)
    if total > max_lifts:
        i = int(np.argmax(np.array(counts, dtype=float)))
        per = ", ".join(str(max(0, b - a + 1)) for a, b in ranges[i])
        raise ValueError(
            f"limits: {total:.3g} 2 pi lifts of the {len(qs)} solutions fit inside (row {i}: {per} per joint), "
            f"more than max_lifts = {max_lifts}: narrow the limits, or take the nearest lift (lifts=False)"
        )
    out, rows = [], []
    for i, row in enumerate(ranges):
        if counts[i] == 0:
            continue
        per_joint = [np.array([_exact_lift(float(qs[i, j]), k, f"limits[{j}]") for k in range(a, b + 1)]) for j, (a, b) in enumerate(row)]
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
    ``seed`` (or, without a seed, to the wrapped solution); IKS with no lift inside are dropped
    (:func:`nearest_lifts`: closed form, any limits). ``lifts_=True``: every lift inside the
    limits (see :func:`lifts`; more than :data:`MAX_LIFTS` raises ``ValueError``). ``nearest``
    marks the row nearest to ``seed``. A lift differs from the real ``q + 2 pi k`` by at most
    :data:`LIFT_TOL`; its residual is the wrapped solution's.
    """
    lim = as_limits(limits)
    if seed is not None:
        seed = as_joint_batch(seed, "seed")[0][0]
    q = np.asarray(res.q, dtype=float).reshape(-1, 6)
    # closed form either way: the nearest lift per joint, or every lift after a count check (MAX_LIFTS)
    Q, row = lifts(q, lim) if lifts_ else nearest_lifts(q, lim, seed, "seed" if seed is not None else "limits")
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
