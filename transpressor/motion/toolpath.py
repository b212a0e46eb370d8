"""Cartesian tool paths ``X(s)``, ``s`` in ``[0, 1]``, for branch tracking.

Every path is a chain of primitives, each defined exactly by stored floats, so the same
mathematical curve is evaluated in floating point (:meth:`ToolPath.poses`) and enclosed
rigorously in arb balls (:meth:`ToolPath.ball`, used by the step certificates of
:mod:`.stepcert`):

- :class:`LinearMove`: ``p(s) = p0 + s (p1 - p0)``, ``R(s) = R0 Exp(s r)`` with
  ``r = log(R0^T R1)`` (slerp; the world angular velocity ``R0 r`` is constant);
- :class:`ArcMove`: position on the circle through three points, orientation slerped from
  the first to the last pose (the middle pose contributes its position only);
- :class:`Polyline`: linear moves between waypoint poses, waypoint ``k`` of ``m`` at
  ``s = k / (m - 1)``; :func:`path_from_file` reads one.

Poses are 4x4 in the base frame ``T_1``; twists ``dX/ds`` are ``(v, omega)`` in world axes,
the rows of the robot's ``LOCAL_WORLD_ALIGNED`` Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from flint import arb, arb_mat
from scipy.spatial.transform import Rotation

from ..poses import as_pose_batch
from ..validation import pose_batch, pose_file, real_array


def _as_s(s) -> np.ndarray:
    arr = np.atleast_1d(real_array(s, "s"))  # the dtype rule of every entry point: no bool, complex, strings
    if arr.ndim != 1 or not np.all(np.isfinite(arr)) or (arr < 0).any() or (arr > 1).any():
        raise ValueError(f"s must be finite path parameters in [0, 1], got {s!r}")
    return arr


def _one_pose(T, name: str) -> np.ndarray:
    if real_array(T, name).shape != (4, 4):
        raise ValueError(f"{name} must be a (4, 4) pose, got shape {np.shape(T)}")
    return as_pose_batch(T, name)[0][0]


def _arb_interval(lo: float, hi: float) -> arb:
    """An arb ball containing ``[lo, hi]`` (both floats, ``lo <= hi``)."""
    return arb(lo).union(arb(hi))


def _rodrigues_ball(r: np.ndarray, t: arb) -> list[list[arb]]:
    """Enclosure of ``Exp(t r)`` (3x3) for all ``t`` in the ball ``t``; Rodrigues' formula."""
    th = float(np.linalg.norm(r))
    if th == 0.0:
        return [[arb(1.0 if i == j else 0.0) for j in range(3)] for i in range(3)]
    ra = [arb(float(x)) for x in r]
    n = (ra[0] * ra[0] + ra[1] * ra[1] + ra[2] * ra[2]).sqrt()
    k = [x / n for x in ra]
    ang = t * n
    sn, cs = ang.sin(), ang.cos()
    K = [[arb(0), -k[2], k[1]], [k[2], arb(0), -k[0]], [-k[1], k[0], arb(0)]]
    K2 = [[sum((K[i][m] * K[m][j] for m in range(3)), arb(0)) for j in range(3)] for i in range(3)]
    return [[(arb(1.0) if i == j else arb(0)) + sn * K[i][j] + (1 - cs) * K2[i][j] for j in range(3)] for i in range(3)]


@dataclass(frozen=True)
class PathBall:
    """Arb enclosures over an ``s`` interval: position ``p`` (3), rotation ``R`` (3x3 ``arb_mat``),
    ``dp = dp/ds`` (3) and world angular velocity ``w = omega(s)`` (3)."""

    p: list
    R: arb_mat
    dp: list
    w: list


class ToolPath:
    """Base class: a pose curve ``X(s)`` on ``[0, 1]`` made of primitives.

    Subclasses give ``segments``: a list of ``(s_lo, s_hi, primitive)`` covering ``[0, 1]``,
    where each primitive maps a local parameter ``u`` in ``[0, 1]`` to poses.
    """

    segments: list

    @property
    def breakpoints(self) -> np.ndarray:
        """Parameters where the primitives meet (the twist may jump there), including 0 and 1."""
        return np.unique([0.0, 1.0, *[lo for lo, _, _ in self.segments]])

    def _locate(self, s: np.ndarray):
        los = np.array([lo for lo, _, _ in self.segments])
        idx = np.clip(np.searchsorted(los, s, side="right") - 1, 0, len(self.segments) - 1)
        return idx

    def poses(self, s) -> np.ndarray:
        """``(N, 4, 4)`` poses at path parameters ``s`` (scalar or ``(N,)``)."""
        s = _as_s(s)
        out = np.empty((len(s), 4, 4))
        idx = self._locate(s)
        for k in np.unique(idx):
            lo, hi, prim = self.segments[k]
            m = idx == k
            out[m] = prim.poses((s[m] - lo) / (hi - lo))
        return out

    def twists(self, s) -> np.ndarray:
        """``(N, 6)`` derivatives ``dX/ds`` as ``(v, omega)`` in world axes (right-sided at breakpoints)."""
        s = _as_s(s)
        out = np.empty((len(s), 6))
        idx = self._locate(s)
        for k in np.unique(idx):
            lo, hi, prim = self.segments[k]
            m = idx == k
            out[m] = prim.twists((s[m] - lo) / (hi - lo)) / (hi - lo)
        return out

    def ball(self, s_lo: float, s_hi: float) -> PathBall:
        """Rigorous enclosure of ``p, R, dp/ds, omega`` for every ``s`` in ``[s_lo, s_hi]``."""
        if not (0.0 <= s_lo <= s_hi <= 1.0):
            raise ValueError(f"need 0 <= s_lo <= s_hi <= 1, got {s_lo}, {s_hi}")
        balls = []
        for lo, hi, prim in self.segments:
            a, b = max(lo, s_lo), min(hi, s_hi)
            if a > b or (a == b and len(self.segments) > 1 and not (lo <= s_lo <= hi)):
                continue
            # local parameter u = (s - lo) / (hi - lo), enclosed with arb arithmetic
            scale = arb(hi) - arb(lo)
            u = (_arb_interval(a, b) - arb(lo)) / scale
            balls.append(prim.ball(u, scale))
        out = balls[0]
        for b in balls[1:]:
            out = PathBall(
                [x.union(y) for x, y in zip(out.p, b.p)],
                arb_mat([[out.R[i, j].union(b.R[i, j]) for j in range(3)] for i in range(3)]),
                [x.union(y) for x, y in zip(out.dp, b.dp)],
                [x.union(y) for x, y in zip(out.w, b.w)],
            )
        return out


class _LinearPrimitive:
    def __init__(self, T0: np.ndarray, T1: np.ndarray):
        self.p0, self.p1 = T0[:3, 3].copy(), T1[:3, 3].copy()
        self.R0 = T0[:3, :3].copy()
        self.r = Rotation.from_matrix(self.R0.T @ T1[:3, :3]).as_rotvec()
        self.w = self.R0 @ self.r  # Exp(s r) r = r: constant world angular velocity

    def poses(self, u):
        out = np.tile(np.eye(4), (len(u), 1, 1))
        out[:, :3, 3] = self.p0 + u[:, None] * (self.p1 - self.p0)
        out[:, :3, :3] = self.R0 @ Rotation.from_rotvec(u[:, None] * self.r).as_matrix()
        return out

    def twists(self, u):
        return np.tile(np.concatenate([self.p1 - self.p0, self.w]), (len(u), 1))

    def ball(self, u: arb, scale: arb) -> PathBall:
        p = [arb(float(a)) + u * (arb(float(b)) - arb(float(a))) for a, b in zip(self.p0, self.p1)]
        E = arb_mat(_rodrigues_ball(self.r, u))
        R = arb_mat([[float(x) for x in row] for row in self.R0]) * E
        dp = [(arb(float(b)) - arb(float(a))) / scale for a, b in zip(self.p0, self.p1)]
        Ra = arb_mat([[float(x) for x in row] for row in self.R0])
        wv = Ra * arb_mat([[float(x)] for x in self.r])
        return PathBall(p, R, dp, [wv[i, 0] / scale for i in range(3)])


class _ArcPrimitive:
    def __init__(self, T0: np.ndarray, T1: np.ndarray, T2: np.ndarray):
        p0, p1, p2 = T0[:3, 3], T1[:3, 3], T2[:3, 3]
        a, b = p1 - p0, p2 - p0
        n = np.cross(a, b)
        nn = float(n @ n)
        if nn <= 1e-18 * max(float(a @ a) * float(b @ b), 1e-300):
            raise ValueError("arc: the three positions are (nearly) collinear; use a linear move")
        # circumcentre of the triangle p0 p1 p2
        c = p0 + (np.cross(n, a) * float(b @ b) + np.cross(b, n) * float(a @ a)) / (2 * nn)
        self.c = c
        self.rho = float(np.linalg.norm(p0 - c))
        self.u = (p0 - c) / self.rho
        nz = n / np.sqrt(nn)
        self.v = np.cross(nz, self.u)  # p1 and p2 lie ahead, counter-clockwise about n
        ang = lambda p: np.mod(np.arctan2((p - c) @ self.v, (p - c) @ self.u), 2 * np.pi)
        self.theta = float(ang(p2))
        self.rot = _LinearPrimitive(T0, T2)

    def poses(self, u):
        out = self.rot.poses(u)
        t = u * self.theta
        out[:, :3, 3] = self.c + self.rho * (np.cos(t)[:, None] * self.u + np.sin(t)[:, None] * self.v)
        return out

    def twists(self, u):
        out = self.rot.twists(u)
        t = u * self.theta
        out[:, :3] = self.rho * self.theta * (-np.sin(t)[:, None] * self.u + np.cos(t)[:, None] * self.v)
        return out

    def ball(self, u: arb, scale: arb) -> PathBall:
        rb = self.rot.ball(u, scale)
        t = u * arb(self.theta)
        sn, cs = t.sin(), t.cos()
        rho, th = arb(self.rho), arb(self.theta)
        p = [arb(float(c)) + rho * (cs * arb(float(x)) + sn * arb(float(y))) for c, x, y in zip(self.c, self.u, self.v)]
        dp = [rho * th * (-sn * arb(float(x)) + cs * arb(float(y))) / scale for x, y in zip(self.u, self.v)]
        return PathBall(p, rb.R, dp, rb.w)


class LinearMove(ToolPath):
    """Straight line from ``T0`` to ``T1``; orientation by slerp (shortest rotation)."""

    def __init__(self, T0, T1):
        self.T0, self.T1 = _one_pose(T0, "T0"), _one_pose(T1, "T1")
        self.segments = [(0.0, 1.0, _LinearPrimitive(self.T0, self.T1))]


class ArcMove(ToolPath):
    """Circular arc through the positions of ``T0, T1, T2`` (in that order), orientation
    slerped from ``R0`` to ``R2``; raises ``ValueError`` for collinear positions."""

    def __init__(self, T0, T1, T2):
        self.T0, self.T1, self.T2 = (_one_pose(T, n) for T, n in ((T0, "T0"), (T1, "T1"), (T2, "T2")))
        self.segments = [(0.0, 1.0, _ArcPrimitive(self.T0, self.T1, self.T2))]


class Polyline(ToolPath):
    """Linear moves through waypoint poses ``(m, 4, 4)``, ``m >= 2``; waypoint ``k`` at ``s = k/(m-1)``."""

    def __init__(self, Ts):
        self.Ts, _ = self._waypoints(Ts, "Ts")
        m = len(self.Ts)
        knots = np.linspace(0.0, 1.0, m)
        self.segments = [(float(knots[k]), float(knots[k + 1]), _LinearPrimitive(self.Ts[k], self.Ts[k + 1])) for k in range(m - 1)]

    @staticmethod
    def _waypoints(Ts, name: str):
        """The validation layer's poses (its dtype rule and the tolerance of the input's dtype), ``m >= 2``."""
        arr = real_array(Ts, name)
        if arr.ndim != 3 or arr.shape[1:] != (4, 4) or len(arr) < 2:
            raise ValueError(f"{name} must have shape (m >= 2, 4, 4), got {arr.shape}")
        return pose_batch(Ts, name, allow_single=False)


def path_from_file(path, name: str = "path") -> Polyline:
    """A :class:`Polyline` from ``(N, 4, 4)`` (or ``(N, 16)``) ``.npy``, or text with 16 numbers per line (row-major).

    Read by :func:`transpressor.validation.pose_file` (the loader of every ``--file``): the
    same dtype rule and tolerances as poses given to the API; errors name ``name`` and the file.
    """
    p = Path(path)
    arr = pose_file(p, name)
    if len(arr) < 2:
        raise ValueError(f"{name} {p}: a path needs at least 2 waypoint poses, got {len(arr)}")
    return Polyline(Polyline._waypoints(arr, f"{name} {p}: pose")[0])


class FlangePath(ToolPath):
    """A world TCP path ``X(s)`` seen by the flange: ``T_E(s) = L X(s) Rr`` with the constant
    ``L = base^-1`` and ``Rr = tool^-1`` of a cell (:mod:`transpressor.cell`, the same exact
    reduction as the IK's). Tracking a cell's path tracks this one with the bare arm.

    With ``L = (R_L, p_L)`` and ``Rr = (R_r, p_r)``: ``p_E = R_L (p + R p_r) + p_L``,
    ``R_E = R_L R R_r``, so ``omega_E = R_L omega`` and ``dp_E/ds = R_L (dp/ds + omega x R p_r)``;
    the arb enclosures follow the same formulas. ``L`` and ``Rr`` are the floats
    :func:`transpressor.cell.to_flange` uses, so the certified curve is the reduced one the IK
    solves (within rounding, ~1e-16, of the exact inverse of the cell's transforms).
    """

    def __init__(self, world: ToolPath, L: np.ndarray, Rr: np.ndarray):
        self.world = world
        self.L = np.array(L, dtype=float)
        self.Rr = np.array(Rr, dtype=float)

    @property
    def breakpoints(self) -> np.ndarray:
        return self.world.breakpoints

    def poses(self, s) -> np.ndarray:
        return self.L @ self.world.poses(s) @ self.Rr

    def twists(self, s) -> np.ndarray:
        tw = self.world.twists(s)
        R = self.world.poses(s)[:, :3, :3]
        RL, pr = self.L[:3, :3], self.Rr[:3, 3]
        w = tw[:, 3:]
        v = tw[:, :3] + np.cross(w, R @ pr)
        return np.concatenate([v @ RL.T, w @ RL.T], axis=1)

    def ball(self, s_lo: float, s_hi: float) -> PathBall:
        b = self.world.ball(s_lo, s_hi)
        RL = arb_mat(self.L[:3, :3].tolist())
        pL = [arb(float(x)) for x in self.L[:3, 3]]
        Rr = arb_mat(self.Rr[:3, :3].tolist())
        pr = [arb(float(x)) for x in self.Rr[:3, 3]]

        def mat_vec(M, x):
            return [sum((M[i, j] * x[j] for j in range(3)), arb(0)) for i in range(3)]

        def cross(a, c):
            return [a[1] * c[2] - a[2] * c[1], a[2] * c[0] - a[0] * c[2], a[0] * c[1] - a[1] * c[0]]

        Rpr = mat_vec(b.R, pr)
        p = [x + y for x, y in zip(mat_vec(RL, [pi + qi for pi, qi in zip(b.p, Rpr)]), pL)]
        dp = mat_vec(RL, [d + c for d, c in zip(b.dp, cross(b.w, Rpr))])
        return PathBall(p, RL * b.R * Rr, dp, mat_vec(RL, b.w))


def reduce_to_flange(robot, path: ToolPath):
    """``(arm, path)`` for tracking: a cell's robot without its tool and base, and its path as
    the flange sees it (:class:`FlangePath`); a bare arm and its path unchanged. A joint map (a
    URDF's own joint convention) is kept: tracking runs in the robot's joint values, the DH
    angles ``theta = joint_sign * q + joint_offset`` taken exactly where they are needed."""
    import dataclasses

    from .. import cell

    if robot.tool is None and robot.base is None:
        return robot, path
    eye = np.eye(4)
    L = eye if robot.base is None else cell.inverse(robot.base)
    Rr = eye if robot.tool is None else cell.inverse(robot.tool)
    return dataclasses.replace(robot, tool=None, base=None), FlangePath(path, L, Rr)
