"""All real roots of a real polynomial: Bernstein subdivision, with a recursion on derivatives
as the fallback for whatever the subdivision cannot decide.

Contract of :func:`real_roots`: a sorted superset of the real roots, a multiple root reported
once, and a critical point where ``|p|`` is at rounding level (:data:`TOUCH_TOL`) reported as
well. Such a point may be a double root that rounding turned into a close pair or a complex
pair; the exact IK relies on it on the vertical ``z_E`` poses, whose tangency polynomial has
exact double roots.

Rounding level is relative to the *touch scale* ``s(u) = sum_k (|c_k| + noise_k) |u|^k``
(:func:`_horner`), where ``noise_k`` is the size of the terms whose rounding errors ``c_k``
carries (the caller's bound; zero for exact coefficients). ``sum_k |c_k| |u|^k`` alone
vanishes with ``c_0`` at ``u = 0``: a double root there (``c_0``, ``c_1`` rounding residues of
cancelling terms, as when a symmetric pose puts it at the solver's first sample angle) would
have ``|p| / scale`` of order 1 and never count as a touch.

Fast path (:func:`bernstein_roots`). The real line is ``|u| <= RHO`` plus ``|u| >= RHO``, i.e.
the four polynomials ``p(RHO x)``, ``p(-RHO x)``, ``x^n p(RHO / x)``, ``x^n p(-RHO / x)`` on
``x`` in ``[0, 1]`` (no root bound is needed, and large ``|u|`` is as accurate as small; the
scaling by ``RHO^k`` is exact). Each is split in halves (:mod:`.descartes`) until every piece is
decided:

- *discarded* when its Bernstein coefficients prove ``|f| > 2 TOUCH_TOL sum_k (|f_k| + fn_k)``
  on it (hull property, with the coefficients' rounding-error bound subtracted; ``fn`` the
  noise carried along with the coefficients). The ratio ``|f(x)| / sum_k (|f_k| + fn_k) x^k``
  equals the recursion's ``|p(u)| / s(u)`` at the corresponding ``u`` on every side, so this
  proves no root of ``p`` there and no point that the touch test (``|p| <= TOUCH_TOL s``)
  could report;
- *discarded* or *one root* when the coefficients strictly increase or decrease by more than
  their error (``f`` proven strictly monotone: no critical point, hence no touch, and at most
  one root) and the end values have proven signs: the root, if the signs differ, is then
  found by the safeguarded Newton :func:`_refine` to the same tolerance as the recursion;
- *solved* when their differences change sign exactly once, each by more than its error
  (``f'`` has exactly one root there, proven; only below ``CRIT_DEPTH``, splitting is cheaper
  above): that critical point is refined, tested and reported exactly as the recursion does
  at a root of ``p'`` (touch test, then a sign-change root on either monotone side). This
  decides the near-double roots of the vertical ``z_E`` poses without the recursion. On the
  ``|u| > RHO`` sides the critical point is that of ``x^n p(RHO / x)``, which sits within
  rounding-level distance of the one of ``p`` at a near-double root (about 1e-6 relative on
  the IK families, where the IK polishes each candidate anyway).

Proven (up to the stated rounding-error bounds, which carry a factor 2 of slack): every piece
so decided holds exactly the roots reported for it, and a touch point is reported exactly where
the piece holds a critical point of its ``f`` with ``|f|`` at touch level. For ``|u| < RHO``
that is the recursion's rule; for ``|u| > RHO`` the critical points are those of
``x^n p(RHO / x)``, not of ``p``: the same near-double roots, located slightly differently
(measured within 1e-6 relative). The floating-point approximations are the refined values. Not decided (an end value within
rounding of 0, a piece still undecided at width ``2^-MAX_DEPTH``, more than ``MAX_PIECES``
splits, a degree outside ``1 .. MAX_FAST_DEGREE``, non-finite coefficients, and, as a
heuristic exit for speed, an undecided piece at depth ``CRIT_DEPTH`` or more with ``|f|`` at
touch level at its midpoint): the whole polynomial goes to
:func:`real_roots_recursive`, so triple roots, touching pairs and exact zeros at piece ends get
exactly the recursion's answer.

Fallback (:func:`real_roots_recursive`). The real roots of ``p^(k)`` split the line into
intervals on which ``p^(k-1)`` is monotone, so each interval holds at most one root of
``p^(k-1)`` and a sign change brackets it exactly. Starting from the linear ``p^(n-1)`` this
isolates every real root of ``p`` without sampling. A multiple root of ``p`` is a root of
``p'`` and is caught at an interval end where ``|p|`` is at rounding level. All roots lie
within Fujiwara's bound, and by Gauss-Lucas so do those of every derivative.
"""

from __future__ import annotations

import numpy as np
from .._jit import njit
from .descartes import DISCARD, ONE_CRITICAL, ROOT, SPLIT, UNDECIDED, classify, inverse_binomials, split_half, to_bernstein

TOUCH_TOL = 1e-8  # |p(x)| / s(x) below this at a critical point counts as a (multiple) root
EPS = 2.220446049250313e-16
INTERMEDIATE_XTOL = 1e-9
# Fast path: a piece is discarded only if |p| / scale exceeds HULL_TOL on it, a margin of 2 over
# the touch test (whose critical points are themselves found only to INTERMEDIATE_XTOL).
HULL_TOL = 2.0 * TOUCH_TOL
MAX_DEPTH = 24  # a piece still undecided at width 2^-24 sends the polynomial to the recursion
MAX_FAST_DEGREE = 16  # RHO^k = 9^k / 8^k stays exact in double up to k = 16
# The fast path splits the line at |u| = RHO and bisects on u = RHO x: u = +-1 (where the z1-axis
# family has exact roots: psi = +-pi/2 from the largest sample) is then never a piece end,
# which would leave the signs there undecided. Close to 1, since the polynomial is best
# conditioned on |u| <= 1 (P is sampled on the circle, its largest sample put at u = infinity).
RHO = 1.125
CRIT_DEPTH = 8  # pieces with one critical point are split above this depth, solved from it on
CRIT_WIDTH = 0.5**CRIT_DEPTH
MIN_WIDTH = 0.5**MAX_DEPTH
MAX_PIECES = 256  # per call; more (many close roots, non-finite input) goes to the recursion


@njit(cache=True, inline="always")
def _horner(c, noise, deg, x):
    """``p(x)``, ``p'(x)`` and the rounding scale ``sum_k (|c_k| + noise_k) |x|^k`` of ``p(x)``.

    ``noise_k`` (>= 0) is the size of the terms whose rounding errors ``c_k`` carries (see
    :func:`real_roots`): with it the scale does not vanish where ``p`` does only because its
    leading terms at ``x`` are themselves at rounding level (a double root at ``x = 0``).
    """
    v = c[deg]
    dv = 0.0
    scale = abs(c[deg]) + noise[deg]
    ax = abs(x)
    for k in range(deg - 1, -1, -1):
        dv = dv * x + v
        v = v * x + c[k]
        scale = scale * ax + (abs(c[k]) + noise[k])
    return v, dv, scale


@njit(cache=True)
def _refine(c, noise, deg, lo, hi, flo, fhi, xtol):
    """Root of ``c`` in ``[lo, hi]`` with ``flo``, ``fhi`` of opposite signs (safeguarded Newton).

    Stops at rounding level of ``c`` or when a step is below ``xtol * (1 + |x|)``.
    """
    x = lo - flo * (hi - lo) / (fhi - flo)  # regula falsi start
    if not (lo < x < hi):
        x = 0.5 * (lo + hi)
    for _ in range(100):
        f, df, scale = _horner(c, noise, deg, x)
        if abs(f) <= 8.0 * EPS * scale:
            return x
        if (f < 0) == (flo < 0):
            lo = x
            flo = f
        else:
            hi = x
        xn = x - f / df if df != 0.0 else 0.5 * (lo + hi)
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= xtol * (1.0 + abs(x)):
            return xn
        x = xn
    return x


@njit(cache=True, inline="always")
def _push(roots, nr, r):
    if nr == 0 or r - roots[nr - 1] > 1e-12 * (1.0 + abs(r)):
        roots[nr] = r
        nr += 1
    return nr


@njit(cache=True)
def roots_capacity(n):
    """Room :func:`real_roots` needs in ``out`` for a polynomial of degree ``n``: ``max(2 (n + 1), 2^n - 1)``.

    Proven worst cases (not typical counts: a generic degree-10 ``P`` gives at most 10):

    - fast path: at most ``2 (n + 1)`` values (its ``found`` buffer, checked before each write);
    - recursion: level ``m`` (the derivative of degree ``m``) splits the line at the
      ``c_{m-1}`` points of level ``m - 1`` into ``c_{m-1} + 1`` intervals and writes at most
      one sign-change root per interval (the ``if``/``elif`` of the loop) plus at most one touch
      point per interior point, so ``c_m <= 2 c_{m-1} + 1`` and, from ``c_0 = 0``,
      ``c_m <= 2^m - 1``. Nothing smaller holds under rounding: the sign changes counted are
      those of *computed* values, which near a cluster of roots need not respect the degree
      (``n`` real roots at most in exact arithmetic). The ``2 n + 2`` assumed before was
      exceeded (23 values at degree 10) by the equal-length design ``a2 = d4`` near the
      ``z1``-axis family.
    """
    return max(2 * (n + 1), (1 << n) - 1)


@njit(cache=True)
def real_roots_recursive(c, out, noise):
    """:func:`real_roots` by recursion on derivatives (any input; the fallback of the fast path).

    ``out`` needs room for ``2^n - 1`` values (:func:`roots_capacity`): the proven worst case.
    """
    n = c.shape[0] - 1
    if out.shape[0] < (1 << n) - 1:
        raise ValueError("internal: real_roots_recursive needs room for 2^n - 1 roots")
    lead = abs(c[n])
    bound = 0.0
    for k in range(1, n + 1):
        bound = max(bound, (abs(c[n - k]) / lead) ** (1.0 / k))
    bound = 2.0 * bound * (1.0 + 1e-12) + 1e-300
    # der[m] holds the (n - m)-th derivative, a polynomial of degree m (ascending coefficients),
    # dnoise[m] its coefficients' noise (differentiation scales both by the same k + 1).
    der = np.zeros((n + 1, n + 1))
    dnoise = np.zeros((n + 1, n + 1))
    der[n, :] = c
    dnoise[n, :] = noise
    for m in range(n - 1, 0, -1):
        for k in range(m + 1):
            der[m, k] = der[m + 1, k + 1] * (k + 1)
            dnoise[m, k] = dnoise[m + 1, k + 1] * (k + 1)
    # Level m writes at most 2 ncrit + 1 points (one sign-change root per each of the ncrit + 1
    # intervals, one touch per interior end; see roots_capacity), so each level's buffers are
    # sized from the previous count: exact worst cases, and small ones in the usual case.
    pts = np.empty(2)
    ncrit = 0
    for m in range(1, n + 1):
        # pts[1 : ncrit + 1] holds the roots of der[m - 1], sorted; pts has ncrit + 2 entries.
        roots = np.empty(2 * ncrit + 1)
        pts[0] = -bound
        pts[ncrit + 1] = bound
        nr = 0
        # Roots of derivatives only bound monotone intervals: 1e-9 is ample there (a root
        # of p lost within that distance of an interval end is caught by the touch test).
        xtol = 2.0 * EPS if m == n else INTERMEDIATE_XTOL
        fprev, _d, _s = _horner(der[m], dnoise[m], m, pts[0])
        for j in range(ncrit + 1):
            lo = pts[j]
            hi = pts[j + 1]
            fhi, _d, shi = _horner(der[m], dnoise[m], m, hi)
            if fprev == 0.0 and j > 0:
                nr = _push(roots, nr, lo)
            elif fhi != 0.0 and (fprev < 0) != (fhi < 0):
                nr = _push(roots, nr, _refine(der[m], dnoise[m], m, lo, hi, fprev, fhi, xtol))
            if j < ncrit and abs(fhi) <= TOUCH_TOL * shi:
                # A critical point where p is at rounding level: a (near-)multiple root.
                nr = _push(roots, nr, hi)
            fprev = fhi
        pts = np.empty(nr + 2)
        pts[1 : nr + 1] = roots[:nr]
        ncrit = nr
    out[:ncrit] = pts[1 : ncrit + 1]
    return ncrit


@njit(cache=True)
def _insertion_sort(x, n):
    for i in range(1, n):
        v = x[i]
        j = i - 1
        while j >= 0 and x[j] > v:
            x[j + 1] = x[j]
            j -= 1
        x[j + 1] = v


@njit(cache=True, inline="always")
def _to_u(x, side):
    """``u`` of the point ``x`` of side ``side`` (see :func:`bernstein_roots`)."""
    if side == 0:
        return RHO * x
    if side == 1:
        return -RHO * x
    if side == 2:
        return RHO / x
    return -RHO / x


@njit(cache=True)
def _piece_roots(f, fn, fd, fdn, n, a, w, b, critical, side, found, nf):
    """Roots (and touch point) on a decided piece ``[a, a + w]`` of side ``side``, appended in ``u``.

    ``fn``, ``fdn``: the coefficient noise of ``f`` and ``fd`` (see :func:`_horner`).

    ``critical``: ``f'`` has exactly one root on the piece (``ONE_CRITICAL``); it is refined as
    the recursion refines the roots of ``p'`` (to :data:`INTERMEDIATE_XTOL`), ``f`` is tested
    there with the recursion's touch test, and each monotone side gets its sign-change root.
    Otherwise ``f`` is monotone with one root (``ROOT``). The end signs are proven
    (:func:`.descartes.classify`); ``f'`` at the ends is ``n (b_1 - b_0) / w`` and
    ``n (b_n - b_{n-1}) / w``.
    """
    hi = a + w
    if not critical:
        found[nf] = _to_u(_refine(f, fn, n, a, hi, b[0], b[n], 2.0 * EPS), side)
        return nf + 1
    xc = _refine(fd, fdn, n - 1, a, hi, n * (b[1] - b[0]) / w, n * (b[n] - b[n - 1]) / w, INTERMEDIATE_XTOL)
    fc, _d, sc = _horner(f, fn, n, xc)
    if fc == 0.0 or abs(fc) <= TOUCH_TOL * sc:
        found[nf] = _to_u(xc, side)
        nf += 1
    if fc != 0.0 and (b[0] < 0.0) != (fc < 0.0) and a < xc:
        found[nf] = _to_u(_refine(f, fn, n, a, xc, b[0], fc, 2.0 * EPS), side)
        nf += 1
    if fc != 0.0 and (fc < 0.0) != (b[n] < 0.0) and xc < hi:
        found[nf] = _to_u(_refine(f, fn, n, xc, hi, fc, b[n], 2.0 * EPS), side)
        nf += 1
    return nf


@njit(cache=True)
def bernstein_roots(c, out, noise):
    """Fast path of :func:`real_roots` (see the module docstring): the count, or -1 if not decided.

    On -1, ``out`` holds garbage and the caller must use :func:`real_roots_recursive`.
    """
    n = c.shape[0] - 1
    m = n + 1
    # Depth-first: a split at depth d (width 2^-d) pops one piece and pushes its two halves, so
    # the stack holds at most one pending right half per depth plus the piece on top; no piece
    # is split at width <= MIN_WIDTH = 2^-MAX_DEPTH (return -1 first), so depth <= MAX_DEPTH and
    # top <= MAX_DEPTH + 1 < ns. ``found`` (2 m) is checked before each write (3 values at most).
    ns = MAX_DEPTH + 2
    # One allocation for all scratch (this runs once per pose).
    work = np.empty(ns * m + 3 * ns + 9 * m - 2)
    stack = work[: ns * m].reshape((ns, m))
    start = work[ns * m : ns * m + ns]
    width = work[ns * m + ns : ns * m + 2 * ns]
    errs = work[ns * m + 2 * ns : ns * m + 3 * ns]
    o = ns * m + 3 * ns
    g = work[o : o + m]
    f = work[o + m : o + 2 * m]
    fd = work[o + 2 * m : o + 3 * m - 1]
    found = work[o + 3 * m - 1 : o + 5 * m - 1]
    rbinom = work[o + 5 * m - 1 : o + 6 * m - 1]
    # The noise of g, f and fd (as the coefficients, without signs: it is a size).
    gn = work[o + 6 * m - 1 : o + 7 * m - 1]
    fn = work[o + 7 * m - 1 : o + 8 * m - 1]
    fdn = work[o + 8 * m - 1 : o + 9 * m - 2]
    inverse_binomials(n, rbinom)
    nf = 0
    pieces = 0
    power = 1.0
    for j in range(n + 1):
        g[j] = c[j] * power  # RHO^j is exact (j <= 16); the product rounds once (in to_bernstein's bound)
        gn[j] = noise[j] * power
        power *= RHO
    for side in range(4):
        # side 0: p(RHO x), 1: p(-RHO x), 2: x^n p(RHO / x), 3: x^n p(-RHO / x); x in [0, 1].
        total = 0.0
        for k in range(n + 1):
            j = k if side < 2 else n - k
            v = g[j]
            if side % 2 == 1 and j % 2 == 1:
                v = -v
            f[k] = v
            fn[k] = gn[j]
            total += abs(v) + gn[j]
        # sum_k (|f_k| + fn_k) x^k <= sum_k (|f_k| + fn_k) on [0, 1]: the touch scale (of
        # _horner), bounded once per side.
        floor = HULL_TOL * total
        for k in range(n):
            fd[k] = (k + 1) * f[k + 1]
            fdn[k] = (k + 1) * fn[k + 1]
        errs[0] = to_bernstein(f, rbinom, stack[0])
        start[0] = 0.0
        width[0] = 1.0
        top = 1
        while top > 0:
            top -= 1
            b = stack[top]
            a = start[top]
            w = width[top]  # exact: pieces are dyadic
            err = errs[top]
            kind = classify(b, err, floor)
            if kind == DISCARD:
                continue
            if kind == ONE_CRITICAL and w > CRIT_WIDTH:
                kind = SPLIT  # cheaper to split on: most such pieces are soon discarded
            if kind == ROOT or kind == ONE_CRITICAL:
                if nf + 3 > found.shape[0]:
                    return -1
                nf = _piece_roots(f, fn, fd, fdn, n, a, w, b, kind == ONE_CRITICAL, side, found, nf)
                continue
            pieces += 1
            if kind == UNDECIDED or w <= MIN_WIDTH or pieces > MAX_PIECES:
                return -1
            # Right half in place, left half on top of it (aliasing is safe, see split_half).
            e = split_half(b, err, stack[top + 1], b)
            start[top] = a + 0.5 * w
            start[top + 1] = a
            width[top] = 0.5 * w
            width[top + 1] = 0.5 * w
            errs[top] = e
            errs[top + 1] = e
            top += 2
            if w <= CRIT_WIDTH and abs(stack[top - 1, n]) <= e + floor:
                # Heuristic early exit, for speed only (the recursion is always correct): a
                # piece that is not monotone with |f| at touch level at its midpoint most
                # likely holds a near-double root, which no depth would decide.
                return -1
    _insertion_sort(found, nf)
    nr = 0
    for k in range(nf):
        nr = _push(out, nr, found[k])
    return nr


@njit(cache=True)
def real_roots(c, out, noise):
    """Real roots of ``sum_k c[k] u^k`` (``c[-1] != 0``), sorted, written to ``out``; returns the count.

    Multiple roots are reported once; a critical point where ``|p|`` is at rounding level
    is reported as well (it may be a double root), so the list is a superset of the
    real roots. ``out`` must have room for :func:`roots_capacity` ``(len(c) - 1)`` values (the
    proven worst case; ``2 len(c)`` was not enough). Bernstein subdivision
    (:func:`bernstein_roots`) where it decides, else the derivative recursion
    (:func:`real_roots_recursive`); see the module docstring for what each proves.

    ``noise`` (``len(c)``, >= 0): for each ``c[k]``, the size of the terms whose rounding
    errors it carries (a coefficient computed as a sum of terms of size ``T`` is off by a few
    ``eps T``, however small it comes out); zeros for exact coefficients. "Rounding level" is
    relative to ``sum_k (|c_k| + noise_k) |u|^k`` (:func:`_horner`): without the noise that
    scale vanishes at ``u = 0`` when ``c_0`` and ``c_1`` are rounding residues, and a double
    root there would not count as a touch.
    """
    n = c.shape[0] - 1
    if out.shape[0] < roots_capacity(n):
        raise ValueError("internal: real_roots needs room for roots_capacity(degree) roots")
    if 1 <= n <= MAX_FAST_DEGREE:
        nr = bernstein_roots(c, out, noise)
        if nr >= 0:
            return nr
    return real_roots_recursive(c, out, noise)
