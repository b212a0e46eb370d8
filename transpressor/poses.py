"""Pose construction (4x4 homogeneous matrices, base frame ``T_1``); validation lives in :mod:`.validation`."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .validation import ORTHO_TOL, pose_batch  # noqa: F401  (ORTHO_TOL re-exported)


def as_pose_batch(T, name: str = "T") -> tuple[np.ndarray, bool]:
    """Validated poses as ``(N, 4, 4)`` float64 with rotations projected onto SO(3), and
    whether the input was one pose: :func:`transpressor.validation.pose_batch`."""
    return pose_batch(T, name)


def rpy_from_rotation(R) -> np.ndarray:
    """URDF roll-pitch-yaw ``(r, p, y)`` with ``R = Rz(y) Ry(p) Rx(r)``, for every rotation.

    At gimbal lock (``p = +-pi/2``) scipy sets the roll to zero and warns; the angles it returns
    still give ``R`` exactly (one of the equivalent triples), so the warning is silenced here
    instead of reaching the user's terminal.
    """
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Gimbal lock detected")
        return Rotation.from_matrix(np.asarray(R, dtype=float)).as_euler("xyz")


def pose_from_xyz_rpy(xyz, rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Pose from a position and URDF-style roll-pitch-yaw, ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", np.asarray(rpy, dtype=float)).as_matrix()
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T


def paper_pose(p_ez: float = float(np.sqrt(5.0)), rot_z: float = 0.0) -> np.ndarray:
    """The paper's pose (Eq. 1, Sect. 3.4): ``p_E = (0, 0, p_Ez)``, ``x_E = -z``, ``z_E = x``,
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
    rpy = rpy_from_rotation(T[:3, :3])
    xyz = ", ".join(f"{v:.6g}" for v in T[:3, 3])
    return f"p_E = ({xyz}), roll-pitch-yaw = ({', '.join(f'{v:.6g}' for v in rpy)}) rad"
