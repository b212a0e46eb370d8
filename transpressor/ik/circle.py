"""The circle-tangency condition (paper Sect. 3.2) as a trigonometric polynomial.

``p5`` lies on the circle ``S`` of radius ``a5`` about ``p_E`` in the ``x_E y_E``
plane, ``p5 = p_E + a5 r(phi)`` with ``r = cos(phi) x_E + sin(phi) y_E``, and axis 5
must be the tangent ``t = -sin(phi) x_E + cos(phi) y_E``; equivalently ``z_4 . t = 0``.

Writing the 3R chain in the arm plane (see :mod:`.regional`) gives, with
``p = p5 - d1 e_z``, ``L2 = |p|^2``, ``h = p_z``, ``tc = t . p``, ``tz = t_z``,
``K = (L2 + d4^2 - a2^2) / (2 d4)`` and ``rho^2 = L2 - h^2``::

    z4 . t = [K tc  -+  s sqrt(L2 - K^2) (L2 tz - h tc) / rho] / L2

for the four shoulder/elbow branches. Squaring away both square roots:

    P(phi) = rho^2 (L2 - a2^2 + d4^2)^2 tc^2 - Delta (h tc - L2 tz)^2,
    Delta  = 4 a2^2 L2 - (a2^2 - d4^2 + L2)^2  (= 4 d4^2 (L2 - K^2)).

Every factor is a trigonometric polynomial of degree 1 or 2 in ``phi``, so ``P`` has
degree <= 6; its ``e^{6 i phi}`` coefficient cancels identically (the leading parts
of the two products are equal), so ``P`` has degree 5, i.e. at most 10 real roots.
``P`` is computed from 16 exact samples by a fixed linear map to the coefficients of
``(1 + u^2)^5 P(phi0 + 2 atan(u))``, a real polynomial of degree 10 in ``u``.
"""

from __future__ import annotations

import numpy as np
from .._jit import njit

DEGREE = 5
N_SAMPLES = 16


@njit(cache=True, inline="always")
def circle_frame_cs(TE, c, s, a5, d1):
    """:func:`circle_frame` from ``(cos(phi), sin(phi))``."""
    px = TE[0, 3] + a5 * (c * TE[0, 0] + s * TE[0, 1])
    py = TE[1, 3] + a5 * (c * TE[1, 0] + s * TE[1, 1])
    pz = TE[2, 3] + a5 * (c * TE[2, 0] + s * TE[2, 1]) - d1
    tx = c * TE[0, 1] - s * TE[0, 0]
    ty = c * TE[1, 1] - s * TE[1, 0]
    tz = c * TE[2, 1] - s * TE[2, 0]
    return px, py, pz, tx, ty, tz


@njit(cache=True, inline="always")
def circle_frame(TE, phi, a5, d1):
    """Point of ``S`` relative to the shoulder ``(0, 0, d1)`` and the unit tangent, as 6 floats."""
    return circle_frame_cs(TE, np.cos(phi), np.sin(phi), a5, d1)


@njit(cache=True)
def tangency_terms_cs(TE, c, s, a2, d4, a5, d1):
    """The two products whose difference is ``P(phi)``, ``Delta`` (reachability of ``p5``), and
    ``bound``: both products with ``|tc| <= |p|`` and ``|tz| <= 1`` put in, so ``|P| <= bound``
    whatever the direction of the tangent."""
    px, py, h, tx, ty, tz = circle_frame_cs(TE, c, s, a5, d1)
    L2 = px * px + py * py + h * h
    tc = tx * px + ty * py + tz * h
    delta = 4 * a2 * a2 * L2 - (a2 * a2 - d4 * d4 + L2) ** 2
    k = L2 - a2 * a2 + d4 * d4
    lhs = (L2 - h * h) * k * k * tc * tc
    rhs = delta * (h * tc - L2 * tz) ** 2
    lp = np.sqrt(L2)
    bound = (L2 - h * h) * k * k * L2 + abs(delta) * (abs(h) * lp + L2) ** 2
    return lhs, rhs, delta, bound


@njit(cache=True)
def tangency_terms(TE, phi, a2, d4, a5, d1):
    """:func:`tangency_terms_cs` at angle ``phi``."""
    return tangency_terms_cs(TE, np.cos(phi), np.sin(phi), a2, d4, a5, d1)


@njit(cache=True)
def tangency_parts(px, py, h, tx, ty, tz, a2, d4):
    """``(ok, u, v, scale)`` with ``G_sigma = u + sigma v`` (see :func:`tangency_branch`) from a
    point of ``S`` and its tangent (:func:`circle_frame`): one evaluation serves both signs."""
    L2 = px * px + py * py + h * h
    rho = np.sqrt(px * px + py * py)
    tc = tx * px + ty * py + tz * h
    k = (L2 + d4 * d4 - a2 * a2) / (2.0 * d4)
    disc = L2 - k * k
    if disc < -1e-12 * L2:
        return False, 0.0, 0.0, 0.0
    root = np.sqrt(max(disc, 0.0))
    u = k * tc * rho
    v = root * (L2 * tz - h * tc)
    # Scale from |tc| <= |p| and |tz| <= 1, so that it does not vanish with tc (vertical z_E).
    lp = np.sqrt(L2)
    return True, u, v, abs(k) * rho * lp + root * (L2 + abs(h) * lp) + 1e-300


@njit(cache=True)
def tangency_branch(TE, phi, sigma, a2, d4, a5, d1):
    """Unsquared tangency ``G_sigma = K tc rho + sigma sqrt(L2 - K^2) (L2 tz - h tc)`` and its scale.

    ``G_+ G_- = P / (4 d4^2)``: each real root of ``P`` is a root of one of the two
    (of both at a root where two elbow branches hold). Returns ``(ok, G, scale)``;
    ``ok`` is false where ``p5`` is out of the 3R chain's reach.
    """
    px, py, h, tx, ty, tz = circle_frame(TE, phi, a5, d1)
    ok, u, v, scale = tangency_parts(px, py, h, tx, ty, tz, a2, d4)
    return ok, u + sigma * v, scale


def tangency_poly(TE, phi, a2: float, d4: float, a5: float, d1: float = 0.0) -> np.ndarray:
    """``P(phi)`` for one pose and an array of circle angles (reference implementation)."""
    return np.array([np.subtract(*tangency_terms(TE, float(f), a2, d4, a5, d1)[:2]) for f in np.ravel(phi)])


def _sample_to_poly_matrix() -> np.ndarray:
    """Fixed ``(11, 16)`` map from samples ``P(phi0 + 2 pi j / 16)`` to coefficients in ``u``.

    ``e^{i k psi} (1 + u^2)^5 = (1 + i u)^{2k} (1 + u^2)^{5 - k}`` for ``psi = 2 atan(u)``.
    """
    n, m = DEGREE, N_SAMPLES
    psi = 2 * np.pi * np.arange(m) / m
    dft = [np.full(m, 1.0 / m)]
    basis = [np.polynomial.polynomial.polypow([1.0, 0.0, 1.0], n)]
    for k in range(1, n + 1):
        dft += [2.0 / m * np.cos(k * psi), 2.0 / m * np.sin(k * psi)]
        z = np.polynomial.polynomial.polymul(
            np.polynomial.polynomial.polypow([1.0, 1j], 2 * k), np.polynomial.polynomial.polypow([1.0, 0.0, 1.0], n - k)
        )
        basis += [z.real, z.imag]
    basis_m = np.zeros((2 * n + 1, 2 * n + 1))
    for j, b in enumerate(basis):
        basis_m[: len(b), j] = b
    return basis_m @ np.array(dft)


SAMPLE_TO_POLY = _sample_to_poly_matrix()
# |SAMPLE_TO_POLY|: how the samples' rounding errors (each a few ulps of the size of its terms)
# add up in each coefficient, the coefficient noise of :func:`.roots.real_roots`.
SAMPLE_TO_POLY_ABS = np.abs(SAMPLE_TO_POLY)
SAMPLE_COS = np.cos(2 * np.pi * np.arange(N_SAMPLES) / N_SAMPLES)
SAMPLE_SIN = np.sin(2 * np.pi * np.arange(N_SAMPLES) / N_SAMPLES)


@njit(cache=True)
def axis_crossings(TE, a5, d1, tol):
    """Circle angles where ``S`` meets the ``z1`` axis (at most 2), as ``(count, phis)``.

    There ``P`` vanishes but ``theta1`` cannot be read off ``p5`` (paper Sect. 3.4).
    """
    out = np.zeros(2)
    cnt = 0
    x = TE[:3, 0]
    y = TE[:3, 1]
    cx = TE[0, 3]
    cy = TE[1, 3]
    # a5 (cos, sin) . rows = -(cx, cy): two linear equations in the unit vector (cos, sin).
    m00, m01, m10, m11 = a5 * x[0], a5 * y[0], a5 * x[1], a5 * y[1]
    det = m00 * m11 - m01 * m10
    if abs(det) > 1e-9 * a5 * a5:
        c = (-cx * m11 + cy * m01) / det
        s = (-cy * m00 + cx * m10) / det
        if abs(np.hypot(c, s) - 1.0) <= tol:
            out[0] = np.arctan2(s, c)
            cnt = 1
        return cnt, out
    # Plane of S contains the z direction: both rows are parallel; use the stronger one.
    if m00 * m00 + m01 * m01 >= m10 * m10 + m11 * m11:
        ma, mb, rhs = m00, m01, -cx
    else:
        ma, mb, rhs = m10, m11, -cy
    nm = np.hypot(ma, mb)
    if nm < 1e-300:
        return 0, out
    proj = rhs / nm
    if abs(proj) > 1.0 + tol:
        return 0, out
    proj = min(1.0, max(-1.0, proj))
    base = np.arctan2(mb, ma)
    off = np.arccos(proj)
    for phi in (base + off, base - off):
        c = np.cos(phi)
        s = np.sin(phi)
        if abs(m00 * c + m01 * s + cx) + abs(m10 * c + m11 * s + cy) <= tol * (a5 + abs(cx) + abs(cy)):
            dup = False
            for j in range(cnt):
                if abs(np.sin(0.5 * (phi - out[j]))) < 1e-12:
                    dup = True
            if not dup:
                out[cnt] = phi
                cnt += 1
    return cnt, out
