"""Bernstein coefficients on ``[0, 1]`` with a running error bound, and their subdivision.

On an interval ``I`` the Bernstein coefficients ``b_0 .. b_n`` of a polynomial ``f`` bound it
(convex hull property): ``min_i b_i <= f(x) <= max_i b_i`` for ``x`` in ``I``, and ``b_0``,
``b_n`` are ``f`` at the ends. The derivative's coefficients are ``n (b_{i+1} - b_i) / |I|``,
so coefficients that strictly increase (or decrease) prove ``f`` strictly monotone on ``I``.

Every routine here carries ``err``, a bound on ``|computed b_i - exact b_i|`` for each ``i``
under IEEE double rounding (derivations in the docstrings, with a factor 2 of slack), so the
tests in :func:`classify` decide for the exact polynomial, not only for its computed image.
"""

from __future__ import annotations

from .._jit import njit

EPS = 2.220446049250313e-16

DISCARD = 0  # no root of f on I, and |f| bounded away from the threshold there
ROOT = 1  # f strictly monotone on I with a proven sign change: exactly one (simple) root
SPLIT = 2  # not decided at this width
UNDECIDED = 3  # monotone or one critical point, but an end value is within rounding of 0
ONE_CRITICAL = 4  # f' has exactly one (simple) root on I, proven, and the end values proven signs


@njit(cache=True)
def inverse_binomials(n, r):
    """``r[j] = 1 / C(n, j)`` (rounded once) for ``j = 0 .. n``; the input of :func:`to_bernstein`."""
    binom = 1.0
    for j in range(n + 1):
        r[j] = 1.0 / binom
        binom = binom * (n - j) / (j + 1)  # exact: binomials of degree <= ~50 are integers below 2^53


@njit(cache=True)
def to_bernstein(f, rbinom, b):
    """Bernstein coefficients on ``[0, 1]`` of ``sum_k f[k] x^k`` into ``b``; returns the error bound.

    ``rbinom`` from :func:`inverse_binomials`. ``b_i = sum_{j <= i} C(i, j) / C(n, j) f_j``:
    scale by ``1 / C(n, j)``, then ``n`` passes of Pascal-triangle prefix sums. Every ``b_i``
    is a positive combination of the ``f_j`` whose weights sum (with ``|f_j|``) to at most
    ``sum_j |f_j|``, and each term passes at most ``n + 3`` roundings (the reciprocal, the
    product, ``n + 1`` sums), so the error is at most ``gamma_{n+3} sum_j |f_j|``; the bound
    returned has room for one more rounding of every ``f_j`` (a caller's scaling) and a
    factor 2 besides.
    """
    n = f.shape[0] - 1
    total = 0.0
    for j in range(n + 1):
        b[j] = f[j] * rbinom[j]
        total += abs(f[j])
    for k in range(1, n + 1):
        for i in range(n, k - 1, -1):
            b[i] += b[i - 1]
    return 2.0 * (n + 4) * EPS * total


@njit(cache=True, inline="always")
def split_half(b, err, left, right):
    """de Casteljau at ``t = 1/2``: ``b`` on ``I`` into its halves; returns the children's error bound.

    Each stage averages neighbours (the halving is exact, the sum rounds once), so every
    computed value is a convex combination of the parent's, off by at most ``n eps M``
    in total, with ``M = max |b_i| + err``; the parent's own error passes through the
    convex combinations unchanged. ``right`` may be ``b`` itself (split in place); ``left``
    must not alias either.
    """
    n = b.shape[0] - 1
    m = 0.0
    for i in range(n + 1):
        right[i] = b[i]
        m = max(m, abs(b[i]))
    left[0] = right[0]
    for k in range(1, n + 1):
        for i in range(n - k + 1):
            right[i] = 0.5 * (right[i] + right[i + 1])
        left[k] = right[0]
    # right[0 .. n] now holds the right half's coefficients in order: right[i] was last
    # written at stage n - i, as the de Casteljau triangle's right edge.
    return err + 2.0 * (n + 1) * EPS * (m + err)


@njit(cache=True, inline="always")
def classify(b, err, floor):
    """Decide ``f`` on the interval whose Bernstein coefficients are ``b`` (each off by at most ``err``).

    ``DISCARD`` if every ``b_i`` exceeds ``err + floor`` in absolute value with one sign
    (proven: ``|f| > floor`` on the interval), or if ``f`` is proven strictly monotone with
    end values of one proven sign. ``ROOT`` if strictly monotone with end values of
    opposite proven signs. ``ONE_CRITICAL`` if the differences ``b_{i+1} - b_i`` change sign
    exactly once, each by more than its error (``f'`` then has exactly one root on the
    interval, a simple one, and ``f`` is strictly monotone on either side of it), with end
    values of proven signs. ``UNDECIDED`` if one of the last two holds but an end value is
    within ``err`` of 0. ``SPLIT`` otherwise.
    """
    n = b.shape[0] - 1
    th = err + floor
    if b[0] > th:
        hull = 1
        for i in range(1, n + 1):
            if not (b[i] > th):
                hull = 0
                break
        if hull:
            return DISCARD
    elif b[0] < -th:
        hull = 1
        for i in range(1, n + 1):
            if not (b[i] < -th):
                hull = 0
                break
        if hull:
            return DISCARD
    # The computed difference of two values, each off by err, rounds once more. The
    # derivative's coefficients are n (b_{i+1} - b_i) / |I|: with every difference of proven
    # sign, their sign changes bound (Descartes) and match in parity the roots of f' on I.
    dth = 2.0 * err * (1.0 + 4.0 * EPS)
    changes = 0
    up = b[1] - b[0] > 0.0
    for i in range(n):
        d = b[i + 1] - b[i]
        if not (abs(d) > dth):
            return SPLIT
        if (d > 0.0) != up:
            changes += 1
            if changes > 1:
                return SPLIT
            up = d > 0.0
    if not (abs(b[0]) > err and abs(b[n]) > err):
        return UNDECIDED
    if changes == 1:
        return ONE_CRITICAL
    return ROOT if (b[0] < 0.0) != (b[n] < 0.0) else DISCARD
