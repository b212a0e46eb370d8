"""All real roots of a real polynomial, by recursion on derivatives.

The real roots of ``p^(k)`` split the line into intervals on which ``p^(k-1)`` is
monotone, so each interval holds at most one root of ``p^(k-1)`` and a sign change
brackets it exactly. Starting from the linear ``p^(n-1)`` this isolates every real
root of ``p`` without sampling. A multiple root of ``p`` is a root of ``p'`` and is
caught at an interval end where ``|p|`` is at rounding level. All roots lie within
Fujiwara's bound, and by Gauss-Lucas so do those of every derivative.
"""

from __future__ import annotations

import numpy as np
from .._jit import njit

TOUCH_TOL = 1e-8  # |p(x)| / sum|c_k x^k| below this at a critical point counts as a (multiple) root
EPS = 2.220446049250313e-16
INTERMEDIATE_XTOL = 1e-9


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
def real_roots(c, out):
    """Real roots of ``sum_k c[k] u^k`` (``c[-1] != 0``), sorted, written to ``out``; returns the count.

    Multiple roots are reported once; a critical point where ``|p|`` is at rounding level
    is reported as well (it may be a double root), so the list is a superset of the
    real roots. ``out`` must have room for ``2 * len(c)`` values.
    """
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
