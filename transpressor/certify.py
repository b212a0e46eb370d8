"""Certified singularity-free joint paths under floating point (paper Sect. 4).

A path is piecewise linear in joint space, ``theta(lambda) = q_k + lambda (q_{k+1} - q_k)``
on segment ``k``, ``lambda`` in ``[0, 1]``, with the float waypoints taken as **exact
reals**. :func:`certify_path` proves that ``det J`` has no zero on it, or proves a sign
change (a zero), or says where it got stuck. The proof (full text in ``docs/certify.md``):

*Exact start.* ``det J`` depends only on ``theta2..theta5`` and is ``2 pi``-periodic in each.
Per segment and joint, ``q_k = 2 pi n + r`` exactly; ``r_hat`` is a float with
``|r - r_hat| <= delta`` (integer arithmetic with a ``2 pi`` of 1400 fractional bits, so any
finite float start, up to ``1.8e308``, reduces with ``delta`` of order ``1e-16``). The
direction ``d = q_{k+1} - q_k`` is formed exactly; ``d_hat`` is its float with
``|d - d_hat| <= eps``.

*Box.* On ``[m - h, m + h]`` every true angle lies within ``rho_j`` of the evaluated point
``t_hat_j = fl(r_hat_j + fl(m d_hat_j))``::

    theta_j(lambda) - t_hat_j = (lambda - m) d_hat_j + e_j,   |lambda - m| <= h,
    |e_j| <= o_j = delta_j + (|m| + h) eps_j + u (|fl(m d_hat_j)| + |t_hat_j|) + 2^-1074,
    rho_j = h |d_hat_j| + o_j,                                  u = 2^-53.

*Variation.* ``det J = sum_mon c prod(sin/cos)`` (:func:`_monomials`, 7 monomials of at most 4
trigonometric factors, ``c > 0`` up to sign). A product of unit-bounded ``sin``/``cos`` factors
moves by at most the sum of its factors' argument changes, and its second derivative along
``Delta`` is at most ``(sum |Delta_j|)^2``; so for ``Delta = theta - t_hat``::

    |f(theta) - f(t_hat)| <= min( sum_j C_j rho_j ,                       (first order)
                                  h |grad f(t_hat) . d_hat| + sum_j |d_j f(t_hat)| o_j
                                  + 1/2 sum_mon |c| (sum_{j in mon} rho_j)^2 )  (second order)

with ``C_j = sum_mon |c| (multiplicity of joint j in mon)``.

*Evaluation error.* The evaluated expressions use only ``+ - *`` on floats and on
``sin``/``cos`` values with absolute error ``<= tau = 4u`` (two ulps of 1). Those values
are not the platform's ``sin``/``cos`` (whose accuracy is a vendor's claim, not a proof):
:func:`sin_cos_within_tau` takes them from arb balls around the exact float argument and checks the
radius, so the bound holds on every machine. With at most 16 roundings on
any monomial's path through the expression tree, ``|f_hat - f(t_hat)| <= E_f = 2^-47 A`` and
``|g_hat_j - d_j f(t_hat)| <= E_j = 2^-47 C_j`` where ``A = sum |c|``, plus an underflow
allowance ``2^-1000 max(1, a2, d4, a5)^3``. Every bound is then computed from nonnegative
floats and multiplied by ``1 + 2^-44``, which dominates its own rounding. The compiled
kernels perform exactly these operations (bitwise equal to numpy's evaluation of the same
trees, checked in the tests: no fused multiply-add, no reordering).

*Acceptance.* An interval is accepted iff ``|f_hat| - E_f - bound > 0``: then ``det J`` keeps
the sign of ``f_hat`` on it and ``|det J| >= |f_hat| - E_f - bound``. The path is
certified only when accepted intervals, all of one sign, cover every segment. Two
accepted pieces (intervals or single points) of opposite signs prove a zero between them
(intermediate value theorem on the exact real path): ``status="zero"``.

The search subdivides leftmost first, in batches, stops at the first interval that fails
at the minimum width (``"undecided"`` unless a sign change is proven), and keeps at most
``max_evaluations`` evaluations (pending intervals never exceed
``initial + max_evaluations + 2 BATCH``), so every input returns quickly with bounded memory.
"""

from __future__ import annotations

import functools
import numbers
from dataclasses import dataclass, field

import numpy as np

from flint import arb, ctx

from ._jit import njit
from .determinant import bracket
# round(2 pi 2^1400), |_TWO_PI / 2^1400 - 2 pi| <= 2^-1401 (checked against an arb ball in the tests):
# defined in limits (its exact lifts use it too; limits cannot import this module, which imports the robot)
from .limits import _TWO_PI, _TWO_PI_SHIFT, _fixed
from .robot import Transpressor
from .validation import joint_batch

U = 2.0**-53  # unit roundoff of binary64, round to nearest
TAU = 4 * U  # absolute error of the sin/cos values, proven by sin_cos_within_tau (one rounding of an arb ball)
EVAL_ERR = 2.0**-47  # >= gamma_16 (1 + tau)^4 + (1 + tau)^4 - 1: evaluation error per unit of sum |c|
UP = 1.0 + 2.0**-44  # inflates a computed nonnegative bound over its own rounding (>= 1 + 2 gamma_60)
DOWN = 1.0 - 2.0**-51  # shrinks a computed positive difference below the exact one
TINY = 2.0**-1074  # absolute underflow error of one float multiplication
MIN_WIDTH = 2.0**-46  # an interval of lambda this short that still fails is where the search stops
ZERO_TOL = 2.0**-40  # a proven sign change is localised to this width of lambda
BATCH = 256  # intervals evaluated per step: the leftmost pending ones
MAX_INITIAL = 4096  # larger starting grids are clamped: a finer start proves nothing more
DEFAULT_BUDGET = 100_000  # evaluations of a path, plus SEGMENT_BUDGET + initial per segment (default_budget)
SEGMENT_BUDGET = 192  # default evaluations per segment beyond its initial grid: a longer path gets more work


def _monomials(robot: Transpressor):
    """``det J = -a2 c3 B`` as monomials ``(|coefficient|, joints of its trig factors)``.

    ``B = d4^2 s3 s5 c2 - a2 d4 s5 c2 + a5 a2 c4^2 c2 + a5 d4 s3 c2 - a5 a2 c2
    + d4^2 s2 c3 s5 + a5 d4 s2 c3``; every monomial also carries the ``c3`` in front.
    Joint numbers are 1-based as in the paper (``c4^2`` counts joint 4 twice).
    """
    a2, d4, a5 = robot.a2, robot.d4, robot.a5
    terms = [
        (d4 * d4, (3, 5, 2)),
        (a2 * d4, (5, 2)),
        (a5 * a2, (4, 4, 2)),
        (a5 * d4, (3, 2)),
        (a5 * a2, (2,)),
        (d4 * d4, (2, 3, 5)),
        (a5 * d4, (2, 3)),
    ]
    return [(a2 * c, (3, *j)) for c, j in terms]


def lipschitz_bound(robot: Transpressor, dq: np.ndarray, order: int = 1) -> float:
    """Bound on ``|d^order/dlambda^order det J(q + lambda dq)|`` valid for every ``q``.

    A product of unit-bounded ``sin``/``cos`` factors with rates ``r_j`` has its
    ``n``-th derivative bounded by ``(sum_j r_j)^n``.
    """
    rate = np.abs(np.asarray(dq, dtype=float))
    return float(sum(c * sum(rate[j - 1] for j in joints) ** order for c, joints in _monomials(robot)))


@njit(cache=True)
def _det_grad(c2, s2, c3, s3, c4, s4, c5, s5, a2, d4, a5):
    """``(det J, d/dtheta2, .., d/dtheta5)`` from the sines and cosines (scalars).

    The operation order is the one the error bound counts (at most 11 roundings on any
    monomial's path through the expression tree): do not reorder.
    """
    b = bracket(c2, s2, c3, s3, c4, s5, a2, d4, a5)  # B = X c2 + Y s2
    X = (s3 * d4 * d4 - a2 * d4) * s5 + a5 * (a2 * c4 * c4 + d4 * s3 - a2)
    Y = d4 * c3 * (s5 * d4 + a5)
    db2 = -X * s2 + Y * c2
    db3 = (c3 * d4 * d4 * s5 + a5 * d4 * c3) * c2 - d4 * s3 * (s5 * d4 + a5) * s2
    db4 = -2.0 * a5 * a2 * c4 * s4 * c2
    db5 = (s3 * d4 * d4 - a2 * d4) * c5 * c2 + s2 * d4 * d4 * c3 * c5
    return (
        -a2 * c3 * b,
        -a2 * c3 * db2,
        -a2 * (-s3 * b + c3 * db3),
        -a2 * c3 * db4,
        -a2 * c3 * db5,
    )


@njit(cache=True)
def _det_grad_batch(c, s, a2, d4, a5):
    n = c.shape[0]
    det = np.empty(n)
    grad = np.empty((n, 4))
    for i in range(n):
        det[i], grad[i, 0], grad[i, 1], grad[i, 2], grad[i, 3] = _det_grad(
            c[i, 0], s[i, 0], c[i, 1], s[i, 1], c[i, 2], s[i, 2], c[i, 3], s[i, 3], a2, d4, a5
        )
    return det, grad


def det_and_gradient(robot: Transpressor, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``det J`` and its partial derivatives in ``theta2..theta5`` at angles ``t`` of shape ``(K, 4)``."""
    t = np.ascontiguousarray(t, dtype=float)
    return _det_grad_batch(np.cos(t), np.sin(t), robot.a2, robot.d4, robot.a5)


@njit(cache=True)
def _interval_kernel(a, b, m, t, c, s, delta, d_hat, eps, C, coef, M, EF, EG, a2, d4, a5):
    """The acceptance test of the module docstring for each interval ``[a_i, b_i]`` (scalar loop).

    ``m = fl((a + b) / 2)``, ``t = fl(r_hat + fl(m d_hat))`` and ``c, s`` its cosines and sines
    within ``TAU`` (:func:`sin_cos_within_tau`). Returns
    ``(f_hat, ok, point_ok, lower)``.
    """
    n = a.shape[0]
    f = np.empty(n)
    ok = np.zeros(n, dtype=np.bool_)
    point_ok = np.zeros(n, dtype=np.bool_)
    lower = np.empty(n)
    o = np.empty(4)
    rho = np.empty(4)
    g = np.empty(4)
    for i in range(n):
        mi = m[i]
        h = max(b[i] - mi, mi - a[i]) * UP
        for j in range(4):
            o[j] = (delta[j] + (abs(mi) + h) * eps[j] + U * (abs(mi * d_hat[j]) + abs(t[i, j])) + TINY) * UP
            rho[j] = (h * abs(d_hat[j]) + o[j]) * UP
        fi, g[0], g[1], g[2], g[3] = _det_grad(
            c[i, 0], s[i, 0], c[i, 1], s[i, 1], c[i, 2], s[i, 2], c[i, 3], s[i, 3], a2, d4, a5
        )
        first = 0.0
        point1 = 0.0
        dot = 0.0
        gd = 0.0
        egd = 0.0
        lin = 0.0
        for j in range(4):
            first += rho[j] * C[j]
            point1 += o[j] * C[j]
            dot += g[j] * d_hat[j]
            gd += abs(g[j]) * abs(d_hat[j])
            egd += EG[j] * abs(d_hat[j])
            lin += (abs(g[j]) + EG[j]) * o[j]
        rem = 0.0
        rem0 = 0.0
        for k in range(coef.shape[0]):
            sr = 0.0
            so = 0.0
            for j in range(4):
                sr += M[j, k] * rho[j]
                so += M[j, k] * o[j]
            rem += coef[k] * sr * sr
            rem0 += coef[k] * so * so
        first *= UP
        slope = (abs(dot) + 5 * U * gd + egd) * UP
        second = (h * slope + lin + 0.5 * rem) * UP
        bound = (EF + min(first, second)) * UP
        point = (EF + min(point1 * UP, (lin + 0.5 * rem0) * UP)) * UP
        af = abs(fi)
        finite = np.isfinite(fi) and np.isfinite(bound)
        f[i] = fi
        lower[i] = (af - bound) * DOWN
        ok[i] = finite and lower[i] > 0
        point_ok[i] = finite and (af - point) * DOWN > 0
    return f, ok, point_ok, lower


def _det_along(robot: Transpressor, q0: np.ndarray, dq: np.ndarray, lam: np.ndarray, derivative: bool = False):
    """``det J(q0 + lam dq)`` for many ``lam`` (the closed form), and its ``lam``-derivative if asked."""
    q0, dq = np.asarray(q0, dtype=float), np.asarray(dq, dtype=float)
    t = q0[None, 1:5] + np.asarray(lam, dtype=float)[:, None] * dq[None, 1:5]
    if not derivative:
        c, s = np.cos(t), np.sin(t)
        b = bracket(c[:, 0], s[:, 0], c[:, 1], s[:, 1], c[:, 2], s[:, 3], robot.a2, robot.d4, robot.a5)
        return -robot.a2 * c[:, 1] * b
    det, grad = det_and_gradient(robot, t)
    return det, grad @ dq[1:5]


@dataclass(frozen=True)
class PathCertificate:
    """Outcome of :func:`certify_path`.

    ``status``: ``"certified"`` (``det J`` has no zero on the path and
    ``|det J| >= lower_bound`` everywhere), ``"zero"`` (a sign change of ``det J`` is proven:
    a zero lies in ``bracket``) or ``"undecided"`` (neither proven: ``|det J|`` could not be
    separated from 0 at ``zero_at`` under floating point, or the evaluation budget ran out
    there); ``reason`` says which. ``certified`` is ``status == "certified"``.
    Path parameters ``t`` run over ``[0, 1]``, segments of equal parameter length.
    ``zero_at`` (``None`` when certified): where the search stopped; ``det J`` is proven
    nonzero (of one sign) on ``[0, zero_at)``, so for ``"zero"`` the first zero of ``det J``
    lies in ``[zero_at, bracket[1]]`` and a sign change in ``bracket``.
    ``min_abs_det`` / ``t_min``: smallest evaluated ``|det J|`` and where (sampled, not proven;
    when certified the true minimum lies in ``[lower_bound, min_abs_det]`` up to rounding).
    ``sign``: the certified sign of ``det J`` (0 unless certified).
    """

    certified: bool
    lower_bound: float
    zero_at: float | None
    min_abs_det: float
    t_min: float
    waypoints: np.ndarray = field(repr=False)
    evaluations: int = 0
    status: str = "certified"
    reason: str = ""
    bracket: tuple[float, float] | None = None
    sign: int = 0


def _reduce(x: float, y: float = 0.0) -> tuple[float, float]:
    """``(r_hat, delta)``: ``|x + y - 2 pi n - r_hat| <= delta`` for some integer ``n``, ``|r_hat| <= ~pi``.

    Integer arithmetic on the exact real ``x + y`` (``y``: a joint map's offset, see
    :func:`certify_path`) and ``P = 2 pi`` to 1400 fractional bits: ``|n| < 2^1023`` for
    finite floats, so ``|n| |P - 2 pi| < 2^-378``; ``r_hat`` is the float nearest the exact
    ``x + y - n P``, so it adds at most half an ulp.
    """
    if y == 0.0 and abs(x) <= 4.0:  # n = 0: nothing to reduce, exact
        return x, 0.0
    P = _TWO_PI
    X = _fixed(x) + _fixed(y)  # (x + y) 2^K, exact
    n = (2 * X + P) // (2 * P)  # nearest integer to (x + y) / (2 pi)
    r_hat = (X - n * P) / (1 << _TWO_PI_SHIFT)  # int / int: correctly rounded
    return r_hat, (U * abs(r_hat) + TINY + 2.0**-378) * UP


_TRIG_PREC = 64  # bits of the arb sin/cos balls: radius ~2^-64, far inside TAU after one rounding
_TRIG_RAD = 2.0**-60  # accepted ball radius: |float(mid) - true| <= ulp(1) + radius < TAU


def sin_cos_within_tau(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``cos(t)``, ``sin(t)`` of float angles, each within ``TAU`` of the true value, proven.

    arb evaluates the exact float argument (any size: arb reduces it with as many bits as
    it needs) into a ball of radius ``r``; the float of the ball's midpoint differs from it by
    at most one ulp of a number of size ``<= 1 + r``, i.e. ``<= 2u``; a ball wider than
    :data:`_TRIG_RAD` is recomputed at a higher precision, so ``2u + 2^-60 < TAU``.
    About 1 microsecond per angle: the certificate pays this for not trusting the libm.
    """
    flat = np.asarray(t, dtype=float).ravel()
    c = np.empty(flat.shape)
    s = np.empty(flat.shape)
    saved = ctx.prec
    try:
        ctx.prec = _TRIG_PREC
        for i, x in enumerate(flat.tolist()):
            sb, cb = arb(x).sin_cos()
            prec = _TRIG_PREC
            while not (float(sb.rad()) <= _TRIG_RAD and float(cb.rad()) <= _TRIG_RAD):
                prec *= 2  # ctx is global: another thread may have lowered it, or x is huge
                ctx.prec = prec
                sb, cb = arb(x).sin_cos()
                ctx.prec = _TRIG_PREC
            s[i] = float(sb.mid())
            c[i] = float(cb.mid())
    finally:
        ctx.prec = saved
    return c.reshape(np.shape(t)), s.reshape(np.shape(t))


class _Segment:
    """One segment prepared for rigorous interval tests (exact start and direction)."""

    def __init__(self, robot: Transpressor, q0: np.ndarray, q1: np.ndarray, consts, sign: np.ndarray, offset: np.ndarray):
        self.robot = robot
        self.C, self.coef, self.M, self.EF, self.EG = consts
        # DH angles theta = sign q + offset: sign q is exact (sign = +-1), the sum is reduced exactly,
        # and the direction sign (q1 - q0) has the error of the float difference only.
        r = [_reduce(float(g * x), float(o)) for g, x, o in zip(sign[1:5], q0[1:5], offset[1:5])]
        self.r_hat = np.array([a for a, _ in r])
        self.delta = np.array([b for _, b in r])
        self.d_hat = sign[1:5] * (q1[1:5] - q0[1:5])
        self.abs_d = np.abs(self.d_hat)
        self.eps = U * self.abs_d  # |d - fl(d)| <= u |fl(d)|: subtraction is exact near underflow

    def test(self, a: np.ndarray, b: np.ndarray):
        """For intervals ``[a, b]`` of ``lambda``: ``(f_hat, m, ok, point_ok, lower)``.

        ``ok``: ``det J`` has the sign of ``f_hat`` on the whole interval, ``|det J| >= lower``.
        ``point_ok``: the sign of ``det J`` at the exact path point ``m`` is that of ``f_hat``.
        """
        m = 0.5 * (a + b)
        t = self.r_hat[None, :] + m[:, None] * self.d_hat[None, :]
        c, sn = sin_cos_within_tau(t)
        r = self.robot
        f, ok, point_ok, lower = _interval_kernel(
            a, b, m, t, c, sn, self.delta, self.d_hat, self.eps, self.C, self.coef, self.M, self.EF, self.EG, r.a2, r.d4, r.a5
        )
        return f, m, ok, point_ok, lower


@functools.lru_cache(maxsize=64)
def _constants(robot: Transpressor):
    """Coefficient data of the bounds: ``C_j``, ``|c|`` per monomial, multiplicities, ``E_f``, ``E_j``."""
    mons = _monomials(robot)
    coef = np.array([c for c, _ in mons])
    M = np.array([[joints.count(j) for j in (2, 3, 4, 5)] for _, joints in mons], dtype=float).T  # (4, 7)
    C = (M @ coef) * UP
    underflow = 2.0**-1000 * max(1.0, robot.a2, robot.d4, robot.a5) ** 3
    EF = (EVAL_ERR * coef.sum() + underflow) * UP
    EG = (EVAL_ERR * C + underflow) * UP
    return C, coef, M, EF, EG


JOINT_MAP_REFUSAL = (
    "paths are found in DH angles and this robot has a URDF joint map (joint_offset/joint_sign): "
    "use transpressor.limits.find_path_within_limits, or pass robot.to_dh(q) with Transpressor(*robot.params)"
)


def default_budget(segments: int, initial: int = 64) -> int:
    """The default ``max_evaluations`` of :func:`certify_path` for a path of ``segments`` segments.

    ``DEFAULT_BUDGET + segments * (initial + SEGMENT_BUDGET)``: every segment costs its
    ``initial`` grid at least, and gets ``SEGMENT_BUDGET`` more for refinement, so a path of many
    easy segments is not cut off by a fixed total (100 032 evaluations for 1563 waypoints at
    the old fixed 100 000), while the work stays proportional to the path's length in segments.
    """
    return DEFAULT_BUDGET + int(segments) * (min(int(initial), MAX_INITIAL) + SEGMENT_BUDGET)


def _validate(robot, waypoints, initial, max_evaluations) -> tuple[np.ndarray, int, int]:
    if not isinstance(robot, Transpressor):
        raise ValueError(f"robot must be a Transpressor, got {type(robot).__name__}")
    if np.shape(waypoints) == (6,):
        raise ValueError("waypoints must have shape (m >= 2, 6), got (6,) (a single joint vector: stack the two ends, np.stack([q0, q1]))")
    W, _ = joint_batch(waypoints, "waypoints", allow_single=False)
    if len(W) < 2:
        raise ValueError(f"waypoints must have shape (m >= 2, 6), got {W.shape}")
    with np.errstate(over="ignore"):
        steps = np.diff(W, axis=0)
    if not np.all(np.isfinite(steps)):
        raise ValueError("waypoints: a segment's joint difference overflows (|q_{k+1} - q_k| > 1.8e308)")
    if max_evaluations is None:
        if isinstance(initial, bool) or not isinstance(initial, numbers.Integral) or initial < 1:
            raise ValueError(f"initial must be an integer >= 1, got {initial!r}")
        max_evaluations = default_budget(len(W) - 1, initial)
    for name, v in (("initial", initial), ("max_evaluations", max_evaluations)):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
    return W, min(int(initial), MAX_INITIAL), int(max_evaluations)


class _Search:
    """Leftmost-first subdivision over all segments with one record of proven signs.

    A *piece* is a set of path points where the sign of ``det J`` is proven: an accepted
    interval ``[lo, hi]`` or a single point (``lo = hi``), positions exact as (segment,
    ``lambda``). Pieces never contradict each other (each is a proof), so sorted by position
    the first change of sign brackets a zero: ``(left, flip)``; ``sign`` is the sign of the
    leftmost piece (every piece's sign while no change is known). ``flip`` only moves left
    as pieces are added, and always lies in the segment being searched.
    """

    def __init__(self, robot, W, initial, budget):
        self.robot, self.W, self.initial, self.budget = robot, W, initial, budget
        self.nseg = len(W) - 1
        self.consts = _constants(robot)
        self.jsign = np.ones(6) if robot.joint_sign is None else np.asarray(robot.joint_sign, dtype=float)
        self.joffset = np.zeros(6) if robot.joint_offset is None else np.asarray(robot.joint_offset, dtype=float)
        self.sign = 0
        self.pieces: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self.flip: tuple[int, float] | None = None  # (segment, lambda) where the first proven change ends
        self.left = (0, 0.0)  # where it starts: a zero lies strictly between
        self.lower = np.inf
        self.best = (np.inf, 0.0)
        self.evals = 0

    def t(self, pos: tuple[int, float]) -> float:
        """Path parameter of a (segment, ``lambda``) position (rounded to a float)."""
        return (pos[0] + pos[1]) / self.nseg

    def _evidence(self, k, lam_lo, lam_pt, lam_hi, f, ok, point_ok):
        """Record the pieces of a batch of segment ``k``: intervals ``[lam_lo, lam_hi]``, midpoints ``lam_pt``."""
        certain = ok | point_ok
        if not certain.any():
            return
        lo = np.where(ok, lam_lo, lam_pt)[certain]
        hi = np.where(ok, lam_hi, lam_pt)[certain]
        sg = np.sign(f[certain])
        self.pieces.append((np.full(len(lo), k), lo, hi, sg))
        if self.sign == 0:
            self.sign = int(sg[np.argmin(lo)])
        if self.flip is None and np.all(sg == self.sign):
            return  # still one sign everywhere: nothing to locate
        seg, lo, hi, sg = (np.concatenate(x) for x in zip(*self.pieces))
        if self.flip is not None:  # only what lies before the known change can move it
            fk, fl = self.flip
            keep = (seg < fk) | ((seg == fk) & (lo < fl))
            seg, lo, hi, sg = seg[keep], lo[keep], hi[keep], sg[keep]
        order = np.lexsort((lo, seg))
        seg, lo, hi, sg = seg[order], lo[order], hi[order], sg[order]
        self.pieces = [(seg, lo, hi, sg)]
        self.sign = int(sg[0])
        change = np.flatnonzero(sg[1:] != sg[:-1])
        if change.size:
            i = int(change[0]) + 1
            j = int(np.lexsort((hi[:i], seg[:i]))[-1])  # the rightmost point proven before the change
            self.flip, self.left = (int(seg[i]), float(lo[i])), (int(seg[j]), float(hi[j]))

    def segment(self, k: int):
        """Certify segment ``k``: ``None`` when covered, else ``(why, F)`` with the frontier ``F``.

        ``[0, F)`` (in ``lambda``) is then covered by accepted intervals of the sign;
        ``why`` is ``"located"`` (a proven sign change lies within ``ZERO_TOL`` right of ``F``),
        ``"stuck"`` (an interval fails at the minimum width) or ``"budget"``.
        """
        seg = _Segment(self.robot, self.W[k], self.W[k + 1], self.consts, self.jsign, self.joffset)
        grid = np.linspace(0.0, 1.0, self.initial + 1)
        a, b = grid[:-1], grid[1:]
        while len(a):
            if self.flip is not None and self.flip[1] - a[0] <= ZERO_TOL:
                return "located", float(a[0])
            if self.evals >= self.budget:
                return "budget", float(a[0])
            K = min(BATCH, len(a), self.budget - self.evals)
            ba, bb = a[:K], b[:K]
            f, m, ok, point_ok, lower = seg.test(ba, bb)
            self.evals += K
            af = np.abs(f)
            j = int(np.argmin(af))
            if af[j] < self.best[0]:
                self.best = (float(af[j]), self.t((k, float(m[j]))))
            self._evidence(k, ba, m, bb, f, ok, point_ok)
            if ok.any():  # accepted intervals of either sign are proven: never split them
                self.lower = min(self.lower, float(lower[ok].min()))
            fail = ~ok
            rest_a, rest_b = a[K:], b[K:]
            # A zero is proven before the flip (in this segment): what lies right of it
            # cannot be the first zero.
            if self.flip is not None:
                fail &= ba < self.flip[1]
                keep = rest_a < self.flip[1]
                rest_a, rest_b = rest_a[keep], rest_b[keep]
            fa, fb = ba[fail], bb[fail]
            if ((fb - fa <= MIN_WIDTH) | (m[fail] <= fa) | (m[fail] >= fb)).any():
                return "stuck", float(fa.min())
            # Few failures (a zero or a tangency being localised): split them finer so that
            # one batch descends several levels; many failures: bisect.
            fan = int(min(64, max(2, BATCH // max(len(fa), 1))))
            pts = np.minimum(fa[:, None] + (fb - fa)[:, None] * (np.arange(fan + 1) / fan), fb[:, None])
            pts[:, -1] = fb  # children share end points exactly: the cover has no gap
            a = np.concatenate([pts[:, :-1].ravel(), rest_a])
            b = np.concatenate([pts[:, 1:].ravel(), rest_b])
        return None


def certify_path(
    robot: Transpressor, waypoints, initial: int = 64, max_evaluations: int | None = None
) -> PathCertificate:
    """Prove that ``det J`` has no zero on the piecewise-linear path through ``waypoints``, or prove one.

    Parameters
    ----------
    robot : Transpressor
    waypoints : array_like, shape ``(m >= 2, 6)``
        Joint vectors (radians, not wrapped: a segment moves by exactly the difference
        of its ends, so pick the ``2 pi`` lifts you mean). The float values are the exact
        path: any finite magnitude is handled without loss (exact reduction modulo ``2 pi``).
        They are the robot's joint values: with a URDF joint map the path in DH angles is
        ``joint_sign * q + joint_offset``, taken exactly (no rounded conversion), and the
        certificate's ``sign`` is that of ``det J`` in the robot's joint values.
    initial : int
        Starting subintervals per segment (``>= 1``; values above 4096 are clamped).
    max_evaluations : int, optional
        Work budget: evaluations of ``det J`` over the whole path; pending intervals are
        bounded by it too. When it runs out the result is ``"undecided"``. Default
        :func:`default_budget`: ``100 000 + (m - 1) (initial + 192)``, growing with the number
        of segments (a path of many waypoints gets the work its length needs).

    Returns
    -------
    PathCertificate
        ``status`` ``"certified"`` / ``"zero"`` / ``"undecided"``; see the module docstring
        for the theorem behind it and its floating-point error model.
    """
    W, initial, budget = _validate(robot, waypoints, initial, max_evaluations)
    S = _Search(robot, W, initial, budget)
    stop = None
    for k in range(S.nseg):
        stop = S.segment(k)
        if stop is not None or S.flip is not None:
            break
    common = dict(min_abs_det=S.best[0], t_min=S.best[1], waypoints=W, evaluations=S.evals)
    if stop is None and S.flip is None:
        # det J in the robot's joint values is prod(joint_sign) times det J in DH angles
        sign = S.sign * int(np.prod(S.jsign))
        return PathCertificate(True, float(S.lower), None, status="certified", reason="covered", sign=sign, **common)
    where = S.t((k, stop[1])) if stop is not None else S.t((k, 1.0))
    if S.flip is not None:
        lo, hi = S.t(S.left), S.t(S.flip)
        at = min(where, hi)
        first = S.sign * int(np.prod(S.jsign))  # in the robot's joint values
        why = (
            f"det J changes sign: proven {first:+d} at t = {lo:.17g} and {-first:+d} at t = {hi:.17g};"
            f" the first zero lies in [{at:.17g}, {hi:.17g}]"
        )
        return PathCertificate(False, 0.0, at, status="zero", reason=why, bracket=(lo, hi), **common)
    if stop[0] == "budget":
        why = f"evaluation budget ({budget}) exhausted: no zero on [0, {where:.17g}), undecided beyond"
    else:
        why = (
            f"no zero on [0, {where:.17g}); just after it |det J| is not separable from 0 under floating point"
            f" (interval of width <= {MIN_WIDTH:.3g} in the segment parameter)"
        )
    return PathCertificate(False, 0.0, where, status="undecided", reason=why, **common)
