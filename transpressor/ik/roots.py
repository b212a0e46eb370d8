"""All real roots of a real polynomial: Bernstein subdivision, with a recursion on derivatives
as the fallback for whatever the subdivision cannot decide.

Contract of :func:`real_roots`: a sorted superset of the real roots, a multiple root reported
once, and a critical point where ``|p|`` is at rounding level (:data:`TOUCH_TOL`) reported as
well. Such a point may be a double root that rounding turned into a close pair or a complex
pair; the exact IK relies on it on the vertical ``z_E`` poses, whose tangency polynomial has
exact double roots.

Fast path (:func:`bernstein_roots`). The real line is ``[-1, 1]`` in ``u`` plus ``[-1, 1]`` in
``v = 1/u``, i.e. the four polynomials ``p(x)``, ``p(-x)``, ``q(x)``, ``q(-x)`` on ``[0, 1]``
with ``q(v) = v^n p(1/v)`` (so no root bound is needed and large ``|u|`` is as accurate as
small). Each is split in halves (:mod:`.descartes`) until every piece is decided:

- *discarded* when its Bernstein coefficients prove ``|f| > 2 TOUCH_TOL sum_k |f_k| x^k`` on it
  (hull property, with the coefficients' rounding-error bound subtracted). The ratio
  ``|f(x)| / sum_k |f_k| |x|^k`` is the same for ``q`` at ``v`` as for ``p`` at ``u = 1/v``, so
  this proves no root of ``p`` there and no point that the derivative recursion's touch test
  (``|p| <= TOUCH_TOL`` times that scale) could report;
- *discarded* or *one root* when the coefficients strictly increase or decrease by more than
  their error (``f`` proven strictly monotone: no critical point, hence no touch, and at most
  one root) and the end values have proven signs: the root, if the signs differ, is then
  found by the safeguarded Newton :func:`_refine` to the same tolerance as the recursion.

Proven (up to the stated rounding-error bounds, which carry a factor 2 of slack): every piece
so decided holds exactly the roots reported for it and no touch point. Not decided (an end
value within rounding of 0, a piece still undecided at width ``2^-MAX_DEPTH``, a degree
outside ``1 .. MAX_FAST_DEGREE``, more than ``MAX_PIECES`` splits, non-finite coefficients): the whole polynomial goes to
:func:`real_roots_recursive`, so near-double roots, clusters and exact zeros get exactly the
recursion's answer. The fast path leaves no decision to a heuristic; its only floating-point
approximations are the refined root values themselves.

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
from .descartes import DISCARD, ROOT, UNDECIDED, classify, split_half, to_bernstein

TOUCH_TOL = 1e-8  # |p(x)| / sum|c_k x^k| below this at a critical point counts as a (multiple) root
EPS = 2.220446049250313e-16
INTERMEDIATE_XTOL = 1e-9
# Fast path: a piece is discarded only if |p| / scale exceeds HULL_TOL on it, a margin of 2 over
# the touch test (whose critical points are themselves found only to INTERMEDIATE_XTOL).
HULL_TOL = 2.0 * TOUCH_TOL
MAX_DEPTH = 24  # pieces narrower than 2^-24 of [0, 1] go to the recursion (near-double roots)
MAX_FAST_DEGREE = 40
MAX_PIECES = 256  # per call; more (many close roots, non-finite input) goes to the recursion


@njit(cache=True, inline="always")
def _horner(c, deg, x):
    """``p(x)``, ``p'(x)`` and ``sum |c_k| |x|^k`` (the rounding scale of ``p(x)``)."""
    v = c[deg]
    dv = 0.0
    scale = abs(c[deg])
    ax = abs(x)
    for k in range(deg - 1, -1, -1):
        dv = dv * x + v
        v = v * x + c[k]
        scale = scale * ax + abs(c[k])
    return v, dv, scale


@njit(cache=True)
def _refine(c, deg, lo, hi, flo, fhi, xtol):
    """Root of ``c`` in ``[lo, hi]`` with ``flo``, ``fhi`` of opposite signs (safeguarded Newton).

    Stops at rounding level of ``c`` or when a step is below ``xtol * (1 + |x|)``.
    """
    x = lo - flo * (hi - lo) / (fhi - flo)  # regula falsi start
    if not (lo < x < hi):
        x = 0.5 * (lo + hi)
    for _ in range(100):
        f, df, scale = _horner(c, deg, x)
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
def real_roots_recursive(c, out):
    """:func:`real_roots` by recursion on derivatives (any input; the fallback of the fast path)."""
    n = c.shape[0] - 1
    lead = abs(c[n])
    bound = 0.0
    for k in range(1, n + 1):
        bound = max(bound, (abs(c[n - k]) / lead) ** (1.0 / k))
    bound = 2.0 * bound * (1.0 + 1e-12) + 1e-300
    # der[m] holds the (n - m)-th derivative, a polynomial of degree m (ascending coefficients).
    der = np.zeros((n + 1, n + 1))
    der[n, :] = c
    for m in range(n - 1, 0, -1):
        for k in range(m + 1):
            der[m, k] = der[m + 1, k + 1] * (k + 1)
    cap = 2 * n + 2
    pts = np.empty(cap + 2)
    roots = np.empty(cap)
    ncrit = 0
    for m in range(1, n + 1):
        # pts[1 : ncrit + 1] already holds the roots of der[m - 1], sorted.
        pts[0] = -bound
        pts[ncrit + 1] = bound
        nr = 0
        # Roots of derivatives only bound monotone intervals: 1e-9 is ample there (a root
        # of p lost within that distance of an interval end is caught by the touch test).
        xtol = 2.0 * EPS if m == n else INTERMEDIATE_XTOL
        fprev, _d, _s = _horner(der[m], m, pts[0])
        for j in range(ncrit + 1):
            lo = pts[j]
            hi = pts[j + 1]
            fhi, _d, shi = _horner(der[m], m, hi)
            if fprev == 0.0 and j > 0:
                nr = _push(roots, nr, lo)
            elif fhi != 0.0 and (fprev < 0) != (fhi < 0):
                nr = _push(roots, nr, _refine(der[m], m, lo, hi, fprev, fhi, xtol))
            if j < ncrit and abs(fhi) <= TOUCH_TOL * shi:
                # A critical point where p is at rounding level: a (near-)multiple root.
                nr = _push(roots, nr, hi)
            fprev = fhi
        pts[1 : nr + 1] = roots[:nr]
        ncrit = nr
    out[:ncrit] = pts[1 : ncrit + 1]
    return ncrit


@njit(cache=True, inline="always")
def _abs_horner(fa, deg, x):
    """``sum_k fa[k] x^k`` for ``x >= 0`` (``fa`` holds absolute values): the rounding scale."""
    v = fa[deg]
    for k in range(deg - 1, -1, -1):
        v = v * x + fa[k]
    return v


@njit(cache=True)
def _insertion_sort(x, n):
    for i in range(1, n):
        v = x[i]
        j = i - 1
        while j >= 0 and x[j] > v:
            x[j + 1] = x[j]
            j -= 1
        x[j + 1] = v


@njit(cache=True)
def bernstein_roots(c, out):
    """Fast path of :func:`real_roots` (see the module docstring): the count, or -1 if not decided.

    On -1, ``out`` holds garbage and the caller must use :func:`real_roots_recursive`.
    """
    n = c.shape[0] - 1
    f = np.empty(n + 1)
    fa = np.empty(n + 1)
    stack = np.empty((MAX_DEPTH + 2, n + 1))
    start = np.empty(MAX_DEPTH + 2)
    depth = np.empty(MAX_DEPTH + 2, dtype=np.int64)
    errs = np.empty(MAX_DEPTH + 2)
    found = np.empty(n)
    nf = 0
    pieces = 0
    for side in range(4):
        # side 0: p(x), 1: p(-x), 2: q(x), 3: q(-x) with q(v) = v^n p(1/v); x in [0, 1].
        for k in range(n + 1):
            v = c[k] if side < 2 else c[n - k]
            if side % 2 == 1 and k % 2 == 1:
                v = -v
            f[k] = v
            fa[k] = abs(v)
        errs[0] = to_bernstein(f, stack[0])
        start[0] = 0.0
        depth[0] = 0
        top = 1
        while top > 0:
            top -= 1
            b = stack[top]
            a = start[top]
            d = depth[top]
            err = errs[top]
            w = 1.0 / (1 << d)  # exact: pieces are dyadic
            floor = HULL_TOL * _abs_horner(fa, n, a + w)
            kind = classify(b, err, floor)
            if kind == DISCARD:
                continue
            if kind == ROOT:
                if nf >= n:
                    return -1
                x = _refine(f, n, a, a + w, b[0], b[n], 2.0 * EPS)
                if side == 0:
                    found[nf] = x
                elif side == 1:
                    found[nf] = -x
                elif side == 2:
                    found[nf] = 1.0 / x
                else:
                    found[nf] = -1.0 / x
                nf += 1
                continue
            pieces += 1
            if kind == UNDECIDED or d >= MAX_DEPTH or pieces > MAX_PIECES:
                return -1
            # Right half in place, left half on top of it (aliasing is safe, see split_half).
            e = split_half(b, err, stack[top + 1], b)
            start[top] = a + 0.5 * w
            start[top + 1] = a
            depth[top] = d + 1
            depth[top + 1] = d + 1
            errs[top] = e
            errs[top + 1] = e
            top += 2
            if abs(stack[top - 1, n]) <= e + floor:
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
def real_roots(c, out):
    """Real roots of ``sum_k c[k] u^k`` (``c[-1] != 0``), sorted, written to ``out``; returns the count.

    Multiple roots are reported once; a critical point where ``|p|`` is at rounding level
    is reported as well (it may be a double root), so the list is a superset of the
    real roots. ``out`` must have room for ``2 * len(c)`` values. Bernstein subdivision
    (:func:`bernstein_roots`) where it decides, else the derivative recursion
    (:func:`real_roots_recursive`); see the module docstring for what each proves.
    """
    n = c.shape[0] - 1
    if 1 <= n <= MAX_FAST_DEGREE:
        nr = bernstein_roots(c, out)
        if nr >= 0:
            return nr
    return real_roots_recursive(c, out)
