"""Pose construction and validation (4x4 homogeneous matrices, base frame ``T_1``)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

ORTHO_TOL = 1e-9


def as_pose_batch(T, name: str = "T") -> tuple[np.ndarray, bool]:
    """Validate poses: ``(4, 4)`` or ``(N, 4, 4)``, finite, last row ``(0, 0, 0, 1)``,
    rotation part orthonormal with ``det = +1`` within :data:`ORTHO_TOL`.

    Returns ``(N, 4, 4)`` poses whose rotations are projected exactly onto SO(3)
    (the solver then meets its residual bound against the projected pose), and
    whether the input was a single pose.
    """
    arr = np.asarray(T, dtype=float)
    single = arr.ndim == 2
    if single:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (4, 4):
        raise ValueError(f"{name} must have shape (4, 4) or (N, 4, 4), got {np.shape(T)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    if np.any(np.abs(arr[:, 3] - [0.0, 0.0, 0.0, 1.0]) > ORTHO_TOL):
        raise ValueError(f"{name} is not homogeneous: its last row must be (0, 0, 0, 1)")
    R = arr[:, :3, :3]
    err = np.linalg.norm(np.swapaxes(R, 1, 2) @ R - np.eye(3), axis=(1, 2))
    bad = np.flatnonzero((err > ORTHO_TOL) | (np.linalg.det(R) < 0))
    if bad.size:
        raise ValueError(
            f"{name}[{bad[0]}] has a rotation part that is not a rotation matrix "
            f"(|R^T R - I| = {err[bad[0]]:.2e}, det = {np.linalg.det(R[bad[0]]):+.3f})"
        )
    u, _, vt = np.linalg.svd(R)
    out = arr.copy()
    out[:, :3, :3] = u @ vt
    out[:, 3] = [0.0, 0.0, 0.0, 1.0]
    return np.ascontiguousarray(out), single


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
