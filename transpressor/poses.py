"""Pose construction and validation (4x4 homogeneous matrices, base frame ``T_1``)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ._jit import njit

ORTHO_TOL = 1e-9


@njit(cache=True)
def _check_and_project(Ts, tol):
    """Per pose: 0 ok, 1 non-finite, 2 last row, 3 not a rotation; projects R onto SO(3) in place."""
    n = Ts.shape[0]
    code = np.zeros(n, dtype=np.int64)
    err = np.zeros(n)
    for k in range(n):
        T = Ts[k]
        if not np.all(np.isfinite(T)):
            code[k] = 1
            continue
        if abs(T[3, 0]) > tol or abs(T[3, 1]) > tol or abs(T[3, 2]) > tol or abs(T[3, 3] - 1.0) > tol:
            code[k] = 2
            continue
        R = T[:3, :3].copy()
        e = 0.0
        for i in range(3):
            for j in range(3):
                d = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j] - (1.0 if i == j else 0.0)
                e += d * d
        err[k] = np.sqrt(e)
        if err[k] > tol or np.linalg.det(R) < 0:
            code[k] = 3
            continue
        # Newton's polar iteration R <- (3 R - R R^T R) / 2 squares the orthonormality error.
        for _ in range(3):
            R = 1.5 * R - 0.5 * (R @ R.T @ R)
        T[:3, :3] = R
        T[3, :3] = 0.0
        T[3, 3] = 1.0
    return code, err


def as_pose_batch(T, name: str = "T") -> tuple[np.ndarray, bool]:
    """Validate poses: ``(4, 4)`` or ``(N, 4, 4)``, finite, last row ``(0, 0, 0, 1)``,
    rotation part orthonormal with ``det = +1`` within :data:`ORTHO_TOL`.

    Returns a copy as ``(N, 4, 4)`` with the rotations projected exactly onto SO(3)
    (the solver then meets its residual bound against the projected pose), and
    whether the input was a single pose.
    """
    arr = np.array(T, dtype=float)
    single = arr.ndim == 2
    if single:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (4, 4):
        raise ValueError(f"{name} must have shape (4, 4) or (N, 4, 4), got {np.shape(T)}")
    arr = np.ascontiguousarray(arr)
    code, err = _check_and_project(arr, ORTHO_TOL)
    bad = np.flatnonzero(code)
    if bad.size:
        k = int(bad[0])
        msg = {
            1: "contains NaN or infinite values",
            2: "is not homogeneous: its last row must be (0, 0, 0, 1)",
            3: f"has a rotation part that is not a rotation matrix (|R^T R - I| = {err[k]:.2e}, det must be +1)",
        }[int(code[k])]
        raise ValueError(f"{name}[{k}] {msg}")
    return arr, single


def pose_from_xyz_rpy(xyz, rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Pose from a position and URDF-style roll-pitch-yaw, ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", np.asarray(rpy, dtype=float)).as_matrix()
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T


def paper_pose(p_ez: float = float(np.sqrt(5.0)), rot_z: float = 0.0) -> np.ndarray:
    """The pose of paper Eq. (endeffectorpose): ``p_E = (0, 0, p_Ez)``, ``x_E = -z``, ``z_E = x``,
    optionally rotated about ``z1`` by ``rot_z``. With ``p_Ez = sqrt(5)`` (the default) and the
    default robot, ``Delta(d4, p_Ez, a2)`` has a right angle at ``p_E`` (Sect. 4).
    """
    T = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, p_ez], [0.0, 0.0, 0.0, 1.0]])
    c, s = np.cos(rot_z), np.sin(rot_z)
    Rz = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    return Rz @ T


def right_angle_p_ez(a2: float, d4: float) -> float | None:
    """``p_Ez`` making ``Delta(d4, p_Ez, a2)`` right-angled at ``p_E``: ``sqrt(a2^2 - d4^2)`` (needs ``a2 > d4``)."""
    return float(np.sqrt(a2 * a2 - d4 * d4)) if a2 > d4 else None


def describe_pose(T) -> str:
    """One (validated) 4x4 pose in plain words, for reports and plot titles.

    Poses of the paper's family (Eq. 1: on the ``z1`` axis with ``x_E = -z1``, the pose of
    Sect. 3.4 and 4) are named by ``p_Ez`` and the rotation about ``z1``; any other pose by
    its position and roll-pitch-yaw (``R = Rz(yaw) Ry(pitch) Rx(roll)``, as :func:`pose_from_xyz_rpy`).
    """
    from .ik.analytic import family_of  # not at module level: the IK package imports this module

    T = np.asarray(T, dtype=float)
    if family_of(T) == "zaxis":
        rot = float(np.arctan2(T[1, 2], T[0, 2]))  # z_E = Rz(rot_z) x1
        turn = f", turned by {rot:.6g} rad about z1" if abs(rot) > 1e-12 else ""
        return f"the paper's pose (Eq. 1) at p_Ez = {T[2, 3]:.6g}{turn}"
    rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")
    xyz = ", ".join(f"{v:.6g}" for v in T[:3, 3])
    return f"p_E = ({xyz}), roll-pitch-yaw = ({', '.join(f'{v:.6g}' for v in rpy)}) rad"
