"""Denavit-Hartenberg kinematics of the Transpressor (paper Sect. 2, Fig. 1c).

Convention (the paper's): ``T_{i+1} = T_i Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``
with ``T_1`` the world frame and ``T_E = T_7``. Joint ``i`` turns about ``z_i``,
the z axis of ``T_i``. Angles in radians, poses as 4x4 homogeneous matrices.

The scalar kernels here are compiled with numba because the IK solver calls them
inside its per-pose loop (Newton polish); the public batch functions below call
the same kernels, so there is exactly one implementation of the forward chain.
"""

from __future__ import annotations

import numpy as np
from ._jit import njit
from .validation import joint_batch

ALPHA = np.array([np.pi / 2, 0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, 0.0])


def dh_table(a2: float, d4: float, a5: float, d1: float) -> np.ndarray:
    """DH table as a ``(6, 5)`` array of rows ``(d_i, a_i, alpha_i, cos alpha_i, sin alpha_i)``.

    The cosines and sines are stored exactly (0 and +-1 for the paper's right angles),
    rather than as ``cos(pi/2) = 6e-17``.
    """
    d = np.array([d1, 0.0, 0.0, d4, 0.0, 0.0])
    a = np.array([0.0, a2, 0.0, 0.0, a5, 0.0])
    ca = np.round(np.cos(ALPHA), 15) + 0.0
    sa = np.round(np.sin(ALPHA), 15) + 0.0
    return np.column_stack([d, a, ALPHA, ca, sa])


@njit(cache=True)
def dh_step(out, i, ct, st, table):
    """``out[i + 1] = out[i] Rz(theta) Tz(d_i) Tx(a_i) Rx(alpha_i)`` from ``ct, st = cos, sin(theta)``.

    The one implementation of a DH link: :func:`frames_into` and :func:`frames_cs_into` (for
    the IK kernel, which holds some of the cosines and sines already) build every frame with it,
    so equal inputs give equal bits whichever route computed them.
    """
    d = table[i, 0]
    a = table[i, 1]
    ca = table[i, 3]
    sa = table[i, 4]
    # Right-multiply by Rz(theta) Tz(d) Tx(a) Rx(alpha), whose columns are
    # x = (ct, st, 0), y = (-st ca, ct ca, sa), z = (st sa, -ct sa, ca), o = (a ct, a st, d).
    for r in range(4):
        m0 = out[i, r, 0]
        m1 = out[i, r, 1]
        m2 = out[i, r, 2]
        out[i + 1, r, 0] = m0 * ct + m1 * st
        out[i + 1, r, 1] = ca * (m1 * ct - m0 * st) + sa * m2
        out[i + 1, r, 2] = sa * (m0 * st - m1 * ct) + ca * m2
        out[i + 1, r, 3] = a * (m0 * ct + m1 * st) + d * m2 + out[i, r, 3]


@njit(cache=True, fastmath=False)
def frames_into(q, table, out, upto=6, start=0):
    """Write the frames ``T_{start+2}..T_{upto+1}`` of one configuration into ``out`` (7, 4, 4).

    ``start = 0`` (default) computes from the world frame ``T_1`` (written too). With
    ``start > 0``, ``out[0..start]`` must already hold the frames of the same ``q[:start]``
    (from an earlier call with ``upto >= start``): the result is then bit-identical to the full
    recomputation, so a caller that changes only the later joints (the IK's wrist) does not
    redo the arm.
    """
    if start == 0:  # T_1, the world frame
        for r in range(4):
            for c in range(4):
                out[0, r, c] = 1.0 if r == c else 0.0
    for i in range(start, upto):
        dh_step(out, i, np.cos(q[i]), np.sin(q[i]), table)


@njit(cache=True, fastmath=False)
def frames_cs_into(q, table, out, cs, upto=6, start=0, known=False):
    """:func:`frames_into` that also keeps ``cs[i] = (cos q_i, sin q_i)`` (``cs`` (6, 2)) for
    ``start <= i < upto``: the very values the frames were built from, for callers that need
    them again (the IK kernel's labels) without calling ``cos``/``sin`` a second time.

    ``known``: ``cs[start:upto]`` already holds them (the IK's wrist computed them with its
    angles); only the frames are built.
    """
    if start == 0:  # T_1, the world frame
        for r in range(4):
            for c in range(4):
                out[0, r, c] = 1.0 if r == c else 0.0
    for i in range(start, upto):
        if not known:
            cs[i, 0] = np.cos(q[i])
            cs[i, 1] = np.sin(q[i])
        dh_step(out, i, cs[i, 0], cs[i, 1], table)


@njit(cache=True)
def jacobian_into(frames, out):
    """Geometric Jacobian of ``T_7`` in the world-aligned frame at the tool origin.

    Rows ``(v, omega)``: linear velocity of the tool origin, then angular velocity,
    both in world coordinates (Pinocchio's ``LOCAL_WORLD_ALIGNED``).
    """
    pe = frames[6, :3, 3]
    for i in range(6):
        z = frames[i, :3, 2]
        r = pe - frames[i, :3, 3]
        out[0, i] = z[1] * r[2] - z[2] * r[1]
        out[1, i] = z[2] * r[0] - z[0] * r[2]
        out[2, i] = z[0] * r[1] - z[1] * r[0]
        out[3, i] = z[0]
        out[4, i] = z[1]
        out[5, i] = z[2]


@njit(cache=True)
def _frames_batch(qs, table):
    out = np.empty((qs.shape[0], 7, 4, 4))
    for n in range(qs.shape[0]):
        frames_into(qs[n], table, out[n])
    return out


@njit(cache=True)
def _jacobian_batch(qs, table):
    out = np.empty((qs.shape[0], 6, 6))
    fr = np.empty((7, 4, 4))
    for n in range(qs.shape[0]):
        frames_into(qs[n], table, fr)
        jacobian_into(fr, out[n])
    return out


def as_joint_batch(q, name: str = "q") -> tuple[np.ndarray, bool]:
    """Validated joint input (``(6,)`` or ``(N, 6)`` finite radians) as ``(N, 6)`` float64,
    and whether it was one vector: :func:`transpressor.validation.joint_batch`."""
    return joint_batch(q, name)


def frames(q, table: np.ndarray) -> np.ndarray:
    """All frames ``T_1..T_7``: ``(7, 4, 4)`` for ``(6,)`` input, ``(N, 7, 4, 4)`` for ``(N, 6)``."""
    qs, single = as_joint_batch(q)
    out = _frames_batch(qs, table)
    return out[0] if single else out


def fk(q, table: np.ndarray) -> np.ndarray:
    """End-effector pose ``T_E = T_7``: ``(4, 4)`` or ``(N, 4, 4)``."""
    qs, single = as_joint_batch(q)
    out = _frames_batch(qs, table)[:, 6]
    return out[0] if single else out


def jacobian(q, table: np.ndarray) -> np.ndarray:
    """Geometric Jacobian, rows ``(v, omega)`` in world-aligned axes at the tool origin."""
    qs, single = as_joint_batch(q)
    out = _jacobian_batch(qs, table)
    return out[0] if single else out


def wrap_angle(q: np.ndarray) -> np.ndarray:
    """Wrap angles to ``(-pi, pi]``."""
    w = np.mod(np.asarray(q, dtype=float) + np.pi, 2 * np.pi) - np.pi
    return np.where(w <= -np.pi, w + 2 * np.pi, w)
