"""The robot in its cell: base and tool frames, and the joint map of a URDF's own conventions.

World/TCP terms. A robot with ``base = T_world_base`` (the pose of the paper's DH frame ``T_1``
in the world) and ``tool = T_flange_tcp`` (the TCP in the flange frame ``T_E = T_7``) reaches

    T_world_tcp(q) = base @ T_E(theta) @ tool,    theta = joint_sign * q + joint_offset,

where ``theta`` are the paper's DH angles and ``q`` the joint values of the robot's own URDF
(:func:`transpressor.urdf_import.from_urdf` recovers sign and offset; both default to the
identity map ``theta = q``). IK therefore reduces *exactly* to the flange problem
``T_E = base^-1 T tool^-1`` (rigid inverses, no iteration), whose solutions ``theta`` map back
to ``q = joint_sign * (theta - joint_offset)``, wrapped to ``(-pi, pi]``. The reduced pose, not
the TCP pose, decides whether the closed-form families of Sect. 3.3/3.4 apply.

Jacobians are unchanged in kind: rows ``(v, omega)`` of the TCP in world axes. ``det J`` does not
see the base (a rotation of both blocks) nor the tool (moving the reference point adds a
multiple of the ``omega`` rows to the ``v`` rows), so ``det J(q) = prod(joint_sign) * det J_DH(theta)``.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np

from . import dh
from .poses import as_pose_batch
from .validation import real_array


MAX_TRANSLATION = 1e3  # in arm sizes (a2 + d4 + a5 + |d1|): the solver works in the arm's own unit


def as_transform(T, name: str, size: float | None = None) -> np.ndarray | None:
    """``None`` or a fixed rigid transform validated like a pose (rotation projected onto SO(3)), read-only.

    ``size``: the arm's size ``a2 + d4 + a5 + |d1|`` in the same length unit; a translation
    longer than :data:`MAX_TRANSLATION` arm sizes is refused (``None``: only finiteness is checked).
    """
    if T is None:
        return None
    if np.shape(T) != (4, 4):
        raise ValueError(f"{name} must be a 4x4 homogeneous transform, got shape {np.shape(T)}")
    out = as_pose_batch(T, name)[0][0]
    dist = float(np.abs(out[:3, 3]).max())  # max-norm: no overflow of a sum of squares
    if size is not None and dist > MAX_TRANSLATION * size:
        # the cell's reduction to the flange (L X Rr) would cancel the target pose's digits
        # against a translation that many arm sizes long
        raise ValueError(f"{name} is {dist:g} from its frame's origin (largest coordinate), more than {MAX_TRANSLATION:g} "
                         f"arm sizes ({MAX_TRANSLATION * size:g})")
    out.flags.writeable = False
    return out


def as_joint_map(offset, sign) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Validate ``joint_offset`` (6 finite reals) and ``joint_sign`` (6 values in {-1, +1})."""
    out = []
    for name, v in (("joint_offset", offset), ("joint_sign", sign)):
        if v is None:
            out.append(None)
            continue
        a = np.array(real_array(v, name), dtype=float).reshape(-1)
        if a.shape != (6,) or not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be 6 finite numbers, got {v!r}")
        if name == "joint_sign" and not np.all(np.abs(a) == 1.0):
            raise ValueError(f"joint_sign entries must be +1 or -1, got {v!r}")
        a.flags.writeable = False
        out.append(a)
    return out[0], out[1]


def inverse(T: np.ndarray) -> np.ndarray:
    """Rigid inverse ``[R^T, -R^T p]`` of ``(..., 4, 4)`` transforms (exact transpose, no ``linalg.inv``)."""
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def _sign(robot) -> np.ndarray:
    return np.ones(6) if robot.joint_sign is None else robot.joint_sign


def _offset(robot) -> np.ndarray:
    return np.zeros(6) if robot.joint_offset is None else robot.joint_offset


def has_joint_map(robot) -> bool:
    """Whether ``robot`` has a joint map (its joint values ``q`` differ from the DH angles)."""
    return robot.joint_offset is not None or robot.joint_sign is not None


def joint_map(robot) -> tuple[np.ndarray, np.ndarray]:
    """``(joint_sign, joint_offset)`` as float arrays (the identity map: ones and zeros)."""
    return _sign(robot), _offset(robot)


def from_dh_lifted(robot, theta) -> np.ndarray:
    """Joint values ``joint_sign * (theta - joint_offset)`` of DH angles, *not* wrapped (a
    continuous curve ``theta(s)`` stays continuous), ``(6,)`` or ``(N, 6)``."""
    ths, single = dh.as_joint_batch(theta, "theta")
    q = (ths - _offset(robot)) * _sign(robot)
    return q[0] if single else q


def convention(robot) -> str:
    """One line naming the joint convention of every table and ``"q"`` field: the robot's
    joint values, and how they relate to the paper's DH angles ``theta``."""
    if not has_joint_map(robot):
        return "joint values q1..q6 (rad): the DH angles theta of this arm"
    fmt = lambda a: "[" + ", ".join(f"{v:.6g}" for v in a) + "]"  # noqa: E731
    return (
        "joint values q1..q6 (rad) of the URDF: DH theta = joint_sign * q + joint_offset, "
        f"joint_sign {fmt(_sign(robot))}, joint_offset {fmt(_offset(robot))}"
    )


def to_dh(robot, q) -> np.ndarray:
    """DH angles ``theta = joint_sign * q + joint_offset`` of joint values ``q`` (``(6,)`` or ``(N, 6)``)."""
    qs, single = dh.as_joint_batch(q)
    th = qs * _sign(robot) + _offset(robot)
    return th[0] if single else th


def from_dh(robot, theta) -> np.ndarray:
    """Joint values ``q = joint_sign * (theta - joint_offset)``, wrapped to ``(-pi, pi]``."""
    ths, single = dh.as_joint_batch(theta, "theta")
    q = dh.wrap_angle((ths - _offset(robot)) * _sign(robot))
    return q[0] if single else q


def to_world(robot, TE: np.ndarray) -> np.ndarray:
    """Flange poses ``T_E`` (DH frame ``T_1``) to TCP poses in the world: ``base @ T_E @ tool``."""
    out = TE if robot.base is None else robot.base @ TE
    return out if robot.tool is None else out @ robot.tool


def to_flange(robot, T: np.ndarray) -> np.ndarray:
    """World TCP poses to flange poses in ``T_1``: ``base^-1 @ T @ tool^-1`` (the exact IK reduction)."""
    out = T if robot.base is None else inverse(robot.base) @ T
    return out if robot.tool is None else out @ inverse(robot.tool)


def fk(robot, q) -> np.ndarray:
    """TCP pose in the world, ``(4, 4)`` or ``(N, 4, 4)``."""
    return to_world(robot, dh.fk(to_dh(robot, q), robot.table))


def frames(robot, q) -> np.ndarray:
    """DH frames ``T_1..T_7`` in world coordinates (``T_7`` is the flange, not the TCP)."""
    fr = dh.frames(to_dh(robot, q), robot.table)
    return fr if robot.base is None else robot.base @ fr


def det_sign(robot) -> float:
    """``prod(joint_sign)``: the factor between ``det J(q)`` and the paper's ``det J_DH(theta)``."""
    return float(np.prod(_sign(robot)))


def pose_residuals(robot, q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """``|p(q) - p| / ell + ||R(q) - R||_F`` of rows ``q`` against one TCP pose ``T``, in world
    terms, with ``ell`` the solver's length unit (:func:`transpressor.ik.batch.length_unit`, 1 for
    arms of size 1 to 16), as the solver reports its residuals."""
    from .ik.batch import length_unit

    if len(q) == 0:
        return np.zeros(0)
    F = fk(robot, q)
    dp = np.linalg.norm(F[:, :3, 3] - T[:3, 3], axis=1) / length_unit(robot.table)
    return dp + np.linalg.norm(F[:, :3, :3] - T[:3, :3], axis=(1, 2))


def ik_batch(robot, Ts, method: str = "auto", n: int = 50, threads=None) -> list:
    """All IKS of world TCP poses ``Ts`` ``(N, 4, 4)``: solved on the reduced flange poses.

    Each result carries the joint values ``q`` of the robot (sorted again after the joint map),
    the world TCP target as ``pose``, and residuals recomputed in world/TCP terms. ``threads``
    as in :func:`transpressor.ik.ik_batch`.
    """
    from .ik import ik_batch as dh_ik_batch

    targets, _ = as_pose_batch(Ts)
    flange = as_pose_batch(to_flange(robot, targets), "reduced flange pose")[0]
    out = []
    for T, res in zip(targets, dh_ik_batch(robot.table, flange, method, n, threads=threads)):
        q = from_dh(robot, res.q) if len(res.q) else res.q
        order = np.lexsort(q.T[::-1]) if len(q) else np.zeros(0, int)
        names = None if res.config_names is None else tuple(res.config_names[i] for i in order)
        inv = np.argsort(order)  # the near-double partner indices follow the new order
        partner = np.where(res.partner >= 0, inv[np.maximum(res.partner, 0)], -1).astype(np.int8)[order]
        out.append(
            replace(res, q=q[order], residuals=pose_residuals(robot, q[order], T), labels=res.labels[order],
                    pose=T, config_names=names, multiplicity=res.multiplicity[order], partner=partner)
        )
    return out


def _key(a) -> tuple | None:
    return None if a is None else tuple(float(x) for x in np.asarray(a).ravel())


def models(robot):
    """Cached Pinocchio models of the cell: from the robot's own URDF file when it came from one
    (:attr:`source`), else from the generated URDF with the ``world`` base joint and ``tcp`` link."""
    if uses_source(robot):
        return robot.source.models()
    return _generated_models(
        robot.params, _key(robot.base), _key(robot.tool), _key(robot.joint_offset), _key(robot.joint_sign), _key(robot.limits)
    )


def kinematic_key(robot) -> tuple:
    """What the kinematics depend on: design, base, tool and joint map (as float tuples)."""
    return (robot.params, _key(robot.base), _key(robot.tool), _key(robot.joint_offset), _key(robot.joint_sign))


def uses_source(robot) -> bool:
    """Whether the robot's model is its URDF file's: it came from one and still has the file's
    kinematics (``dataclasses.replace`` with another tool, say, falls back to the generated URDF)."""
    return robot.source is not None and robot.source.kinematics == kinematic_key(robot)


@lru_cache(maxsize=64)
def _generated_models(params, base, tool, offset, sign, limits=None):
    from .pinocchio_model import models_from_urdf_string

    xml = cell_urdf(params, base, tool, offset, sign, limits)
    return models_from_urdf_string(xml, tool_frame="tcp" if tool is not None else "tool0")


def cell_urdf(params, base=None, tool=None, offset=None, sign=None, limits=None) -> str:
    """Generated URDF of a design with its cell (arrays, flat tuples as made by :func:`_key`, or ``None``)."""
    from .urdf import generate_urdf

    as44 = lambda t: None if t is None else np.array(t).reshape(4, 4)  # noqa: E731
    lim = None if limits is None else np.array(limits, dtype=float).reshape(6, 2)
    return generate_urdf(*params, base=as44(base), tool=as44(tool), joint_offset=offset, joint_sign=sign, limits=lim)


def is_cell(robot) -> bool:
    """Whether the robot differs from the bare DH arm (a base, a tool or a joint map is set)."""
    return any(x is not None for x in (robot.base, robot.tool, robot.joint_offset, robot.joint_sign))


def hash_key(robot) -> tuple:
    """Hashable value identity of a robot (its arrays as float tuples): equal robots, equal keys."""
    return (
        robot.params, _key(robot.tool), _key(robot.base), _key(robot.limits),
        _key(robot.joint_offset), _key(robot.joint_sign), robot.source,
    )
