"""The four aspects of the Transpressor: the shoulder flip, and a certified grid picture.

``docs/aspects.md`` proves that for every design ``a2, d4, a5 > 0`` the non-singular joint
space has exactly four connected components (aspects), the classes ``(sign c3, sign B)``,
and that every regular pose has ``4k`` IKS, ``k`` in each aspect. This module holds the two
computational ingredients of the tests that back those proofs: the shoulder flip, which
swaps ``(c3, B) -> (-c3, -B)`` and keeps the pose, and :func:`aspect_grid`, a flood fill of
the ``(theta2, theta3, theta4, theta5)`` torus over cells whose sign pair is certain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .certify import TAU, sin_cos_within_tau
from .robot import Transpressor
from .singularity import ASPECTS, det_scale

CLASSES = ASPECTS  # the aspect numbers of singularity.ASPECTS


def shoulder_flip(q) -> np.ndarray:
    """``(t1 + pi, pi - t2, pi - t3, t4 + pi, t5, t6)`` for ``(..., 6)`` joint vectors (paper Remark 1).

    Keeps ``T_E`` (proof in ``docs/aspects.md``) and maps ``(c3, B)`` to ``(-c3, -B)``, so it
    swaps the aspects ``(+,+) <-> (-,-)`` and ``(+,-) <-> (-,+)``.
    """
    q = np.array(q, dtype=float)
    q[..., 0] += np.pi
    q[..., 1] = np.pi - q[..., 1]
    q[..., 2] = np.pi - q[..., 2]
    q[..., 3] += np.pi
    return q


# --------------------------------------------------------------------------- interval arithmetic
# Float intervals made outward by margins rather than by directed rounding: every cell is
# widened by CELL_PAD rad (so the closed cells overlap and cover the torus although their
# float borders are rounded), every sine or cosine by TRIG_PAD (the end values come from arb
# balls, within TAU = 4u < TRIG_PAD of the true ones on every machine: certify.sin_cos_within_tau),
# and B by B_PAD times its scale (B takes ~15 float operations on numbers of size <= det_scale,
# each with relative error <= 2^-53).
CELL_PAD = 1e-12
TRIG_PAD = 1e-15
assert TRIG_PAD > TAU
B_PAD = 1e-12


def _sin_range(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Enclosure of ``sin`` over ``[lo, hi]`` (elementwise, ``hi - lo < 2 pi``)."""
    a, b = sin_cos_within_tau(np.stack([lo, hi]))[1]  # one pass over both ends
    vmin, vmax = np.minimum(a, b), np.maximum(a, b)
    top = np.floor((hi - np.pi / 2) / (2 * np.pi)) >= np.ceil((lo - np.pi / 2) / (2 * np.pi))
    bot = np.floor((hi + np.pi / 2) / (2 * np.pi)) >= np.ceil((lo + np.pi / 2) / (2 * np.pi))
    return np.where(bot, -1.0, vmin - TRIG_PAD), np.where(top, 1.0, vmax + TRIG_PAD)


def _cos_range(lo, hi):
    return _sin_range(lo + np.pi / 2, hi + np.pi / 2)


def _mul(a, b):
    """Interval product of ``a = (lo, hi)`` and ``b = (lo, hi)`` (broadcasting)."""
    p = np.stack(np.broadcast_arrays(a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1]))
    return p.min(axis=0), p.max(axis=0)


def bracket_enclosure(robot: Transpressor, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` of ``B`` on each cell of an ``n^4`` grid of ``(theta2, theta3, theta4, theta5)``.

    Uses ``B = (d4 s5 + a5)(d4 sin(theta2 + theta3) - a2 c2) + a2 a5 c4^2 c2`` (the closed form
    regrouped), arrays indexed ``[i2, i3, i4, i5]``, cell ``k`` of an axis being
    ``[-pi + k w, -pi + (k + 1) w]``, ``w = 2 pi / n``.
    """
    a2, d4, a5 = robot.a2, robot.d4, robot.a5
    w = 2 * np.pi / n
    lo = -np.pi + w * np.arange(n) - CELL_PAD
    hi = -np.pi + w * (np.arange(n) + 1) + CELL_PAD
    s5 = _sin_range(lo, hi)
    u = (d4 * s5[0] + a5, d4 * s5[1] + a5)
    c2 = _cos_range(lo, hi)
    s23 = _sin_range(lo[:, None] + lo[None, :], hi[:, None] + hi[None, :])
    v = (d4 * s23[0] - a2 * c2[1][:, None], d4 * s23[1] - a2 * c2[0][:, None])  # [i2, i3]
    c4 = _cos_range(lo, hi)
    c4sq = _mul(c4, c4)
    c4sq = (np.maximum(c4sq[0], 0.0), c4sq[1])
    uv = _mul((v[0][:, :, None], v[1][:, :, None]), (u[0][None, None, :], u[1][None, None, :]))  # [i2, i3, i5]
    pc = _mul((a2 * a5 * c4sq[0][None, :], a2 * a5 * c4sq[1][None, :]), (c2[0][:, None], c2[1][:, None]))  # [i2, i4]
    pad = B_PAD * det_scale(robot)
    blo = uv[0][:, :, None, :] + pc[0][:, None, :, None] - pad
    bhi = uv[1][:, :, None, :] + pc[1][:, None, :, None] + pad
    return blo, bhi


@dataclass(frozen=True)
class AspectGrid:
    """Outcome of :func:`aspect_grid` for one design.

    ``sizes[c]``: sizes (in cells, largest first) of the torus-connected components of the
    cells whose sign pair is certainly the class ``CLASSES[c]``; ``cells[c]``: one cell index
    ``(i2, i3, i4, i5)`` of each (:meth:`centre` gives its joint vector). ``certain``: fraction of all
    ``n^4`` cells whose sign pair is certain. Every component is a connected subset of one
    aspect (adjacent closed cells of one certain sign pair share a face).
    """

    n: int
    certain: float
    sizes: tuple[tuple[int, ...], ...]
    cells: tuple[tuple[tuple[int, ...], ...], ...]

    def centre(self, cell) -> np.ndarray:
        """Joint vector of a cell's centre (``theta1 = theta6 = 0``)."""
        w = 2 * np.pi / self.n
        return np.concatenate([[0.0], -np.pi + w * (np.asarray(cell) + 0.5), [0.0]])

    @property
    def largest_share(self) -> tuple[float, ...]:
        """Per class, the share of its certain cells in its largest component."""
        return tuple(s[0] / sum(s) for s in self.sizes)


def torus_components(mask: np.ndarray) -> tuple[list[int], list[tuple[int, ...]]]:
    """Face-connected components of ``mask`` on the torus (every axis wraps around).

    Returns their sizes (largest first) and one cell index of each, in the same order.
    ``scipy.ndimage.label`` labels the box; labels meeting across a wrapped face are merged
    by union-find.
    """
    labels, count = ndimage.label(mask)
    parent = np.arange(count + 1)

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for axis in range(mask.ndim):
        first = np.take(labels, 0, axis=axis).ravel()
        last = np.take(labels, -1, axis=axis).ravel()
        for x, y in {(int(a), int(b)) for a, b in zip(first, last) if a and b}:
            rx, ry = find(x), find(y)
            if rx != ry:
                parent[rx] = ry
    roots = np.array([find(x) for x in range(count + 1)])
    merged = roots[labels]
    sizes = np.bincount(merged[mask], minlength=count + 1)
    order = [r for r in np.argsort(-sizes, kind="stable") if sizes[r] and r]
    reps = [tuple(int(i) for i in np.argwhere(merged == r)[0]) for r in order]
    return [int(sizes[r]) for r in order], reps


def aspect_grid(robot: Transpressor, n: int = 32) -> AspectGrid:
    """Flood fill of the cells of certain sign pair ``(sign c3, sign B)`` on an ``n^4`` grid.

    ``theta1`` and ``theta6`` are left out: ``det J`` does not depend on them, so every
    aspect is (its image in the ``(theta2..theta5)`` torus) x T^2.
    """
    blo, bhi = bracket_enclosure(robot, n)
    w = 2 * np.pi / n
    c3lo, c3hi = _cos_range(-np.pi + w * np.arange(n) - CELL_PAD, -np.pi + w * (np.arange(n) + 1) + CELL_PAD)
    sc = np.where(c3lo > 0, 1, np.where(c3hi < 0, -1, 0))[None, :, None, None]
    sb = np.where(blo > 0, 1, np.where(bhi < 0, -1, 0))
    comps = [torus_components((sc == a) & (sb == b)) for a, b in CLASSES]
    certain = float(((sc != 0) & (sb != 0)).mean())
    return AspectGrid(n, certain, tuple(tuple(c[0]) for c in comps), tuple(tuple(c[1]) for c in comps))
