"""URDF generation from the DH table.

Each DH step ``Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` becomes a revolute joint
about the local ``z`` (the ``Rz`` part) followed by the fixed origin of the next
joint, ``xyz = (a_i, 0, d_i)``, ``rpy = (alpha_i, 0, 0)``. So the frame of
``link_i`` is ``T_i Rz(theta_i)``, a zero URDF angle is a zero DH angle, and the
fixed frame ``tool0`` is ``T_7 = T_E``.

Geometry is primitive (cylinders, boxes) on purpose: meshcat ignores colours on
meshes, and a primitive arm is sized from the parameters.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np

JOINT_COLOURS = {
    "axis1": (0.85, 0.20, 0.20),
    "axis2": (0.20, 0.70, 0.25),
    "axis3": (0.20, 0.35, 0.90),
    "axis4": (0.95, 0.75, 0.10),
    "axis5": (0.75, 0.25, 0.80),
    "axis6": (0.10, 0.75, 0.80),
}
LINK_COLOUR = (0.62, 0.64, 0.68)
BASE_COLOUR = (0.25, 0.25, 0.28)
JOINT_LIMIT = 2 * math.pi  # revolute with +-2pi: paths may cross +-pi without leaving the limits


def _f(x: float) -> str:
    return repr(float(x)) if abs(x) > 1e-300 else "0.0"


def _origin(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> str:
    return f'<origin xyz="{" ".join(_f(v) for v in xyz)}" rpy="{" ".join(_f(v) for v in rpy)}"/>'


def _visual_and_collision(geometry: str, origin: str, material: str | None) -> str:
    mat = f'<material name="{material}"/>' if material else ""
    return (
        f"    <visual>{origin}<geometry>{geometry}</geometry>{mat}</visual>\n"
        f"    <collision>{origin}<geometry>{geometry}</geometry></collision>\n"
    )


def _segment(start: np.ndarray, end: np.ndarray, radius: float, material: str) -> str:
    """Cylinder from ``start`` to ``end`` (both on a link axis) in the link frame."""
    v = np.asarray(end, float) - np.asarray(start, float)
    length = float(np.linalg.norm(v))
    if length < 1e-12:
        return ""
    mid = (np.asarray(start) + np.asarray(end)) / 2
    # URDF cylinders lie along their local z; rotate z onto the segment direction.
    u = v / length
    pitch = math.atan2(math.hypot(u[0], u[1]), u[2])
    yaw = math.atan2(u[1], u[0])
    geom = f'<cylinder radius="{_f(radius)}" length="{_f(length)}"/>'
    return _visual_and_collision(geom, _origin(mid, (0.0, pitch, yaw)), material)


def _inertial(mass: float, size: float) -> str:
    i = mass * size**2 / 6
    return (
        f'    <inertial><mass value="{_f(mass)}"/>{_origin()}'
        f'<inertia ixx="{_f(i)}" ixy="0.0" ixz="0.0" iyy="{_f(i)}" iyz="0.0" izz="{_f(i)}"/></inertial>\n'
    )


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw of a rotation matrix (``R = Rz(y) Ry(p) Rx(r)``)."""
    from .poses import rpy_from_rotation  # not at module level: poses imports the validation kernels

    return tuple(float(v) for v in rpy_from_rotation(R))


def _Rx(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _Rz(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def generate_urdf(
    a2: float, d4: float, a5: float, d1: float, name: str = "transpressor",
    base: np.ndarray | None = None, tool: np.ndarray | None = None, joint_offset=None, joint_sign=None,
    limits: np.ndarray | None = None,
) -> str:
    """URDF text of the simplified Transpressor with the given DH parameters.

    Optional cell (see :mod:`transpressor.cell`): ``base`` adds a root link ``world`` with a
    fixed joint ``base_joint`` to ``base_link``; ``tool`` adds a fixed link ``tcp`` on ``tool0``;
    ``joint_offset``/``joint_sign`` make joint ``i`` turn about ``sign_i z`` from an origin
    turned by ``Rz(offset_i)``, so that the URDF's joint value ``q_i`` is the DH angle
    ``theta_i = sign_i q_i + offset_i`` (link frames stay ``T_i Rz(theta_i)``). ``limits``
    ``(6, 2)`` replaces the default ``+-2 pi`` (infinite bounds make the joint ``continuous``).
    """
    from .dh import dh_table

    offsets = np.zeros(6) if joint_offset is None else np.asarray(joint_offset, float)
    signs = np.ones(6) if joint_sign is None else np.asarray(joint_sign, float)

    table = dh_table(a2, d4, a5, d1)
    scale = a2 + d4 + a5
    r_link = 0.035 * scale
    r_axis = 0.05 * scale
    l_axis = 0.22 * scale
    out = [f'<?xml version="1.0"?>\n<robot name={quoteattr(name)}>\n']
    for mat, rgb in [("link", LINK_COLOUR), ("base", BASE_COLOUR), *JOINT_COLOURS.items()]:
        out.append(f'  <material name="{mat}"><color rgba="{" ".join(_f(c) for c in rgb)} 1.0"/></material>\n')

    # base_link is T_1, the world frame of the paper; a pedestal shows where it is.
    ped_h = 0.25 * scale
    if base is not None:
        out.append('  <link name="world"/>\n  <joint name="base_joint" type="fixed">\n')
        out.append(f'    <parent link="world"/><child link="base_link"/>\n    {_origin(base[:3, 3], _rpy(base[:3, :3]))}\n  </joint>\n')
    out.append('  <link name="base_link">\n')
    out.append(
        _visual_and_collision(
            f'<cylinder radius="{_f(2.2 * r_link)}" length="{_f(ped_h)}"/>', _origin((0, 0, -ped_h / 2)), "base"
        )
    )
    out.append(_inertial(5.0, scale))
    out.append("  </link>\n")

    parent = "base_link"
    prev_xyz, prev_alpha = (0.0, 0.0, 0.0), 0.0
    for i in range(6):
        d, a, alpha = table[i, :3]
        if offsets[i] != 0.0:  # the joint's zero turned by Rz(offset): Rx(alpha_{i-1}) Rz(offset_i)
            parent_origin = _origin(prev_xyz, _rpy(_Rx(prev_alpha) @ _Rz(offsets[i])))
        else:
            parent_origin = _origin(prev_xyz, (prev_alpha, 0.0, 0.0))
        link = f"link{i + 1}"
        lo, hi = (-JOINT_LIMIT, JOINT_LIMIT) if limits is None else limits[i]
        kind = "continuous" if not (math.isfinite(lo) and math.isfinite(hi)) else "revolute"
        out.append(f'  <joint name="joint{i + 1}" type="{kind}">\n')
        out.append(f'    <parent link="{parent}"/><child link="{link}"/>\n')
        out.append(f'    {parent_origin}<axis xyz="0 0 {"-1" if signs[i] < 0 else "1"}"/>\n')
        out.append(
            f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="100.0" velocity="2.0"/>\n'
            if kind == "revolute" else '    <limit effort="100.0" velocity="2.0"/>\n'
        )
        out.append("  </joint>\n")
        out.append(f'  <link name="{link}">\n')
        # Joint axis i as a coloured cylinder centred on the joint, along local z.
        out.append(
            _visual_and_collision(
                f'<cylinder radius="{_f(r_axis)}" length="{_f(l_axis)}"/>', _origin(), f"axis{i + 1}"
            )
        )
        corner = np.array([0.0, 0.0, d])
        out.append(_segment(np.zeros(3), corner, r_link, "link"))
        out.append(_segment(corner, np.array([a, 0.0, d]), r_link, "link"))
        if i == 5:
            fl = 0.6 * r_axis
            out.append(
                _visual_and_collision(
                    f'<box size="{_f(4 * fl)} {_f(4 * fl)} {_f(fl)}"/>', _origin((0, 0, l_axis / 2)), "link"
                )
            )
        out.append(_inertial(1.0, scale / 4))
        out.append("  </link>\n")
        parent = link
        prev_xyz, prev_alpha = (a, 0.0, d), alpha
        parent_origin = _origin((a, 0.0, d), (alpha, 0.0, 0.0))

    # tool0 = T_7: the last DH step has d6 = a6 = alpha6 = 0, so its origin is the identity.
    out.append('  <joint name="tool0_joint" type="fixed">\n')
    out.append(f'    <parent link="link6"/><child link="tool0"/>\n    {parent_origin}\n  </joint>\n')
    out.append('  <link name="tool0"/>\n')
    if tool is not None:
        out.append('  <joint name="tcp_joint" type="fixed">\n    <parent link="tool0"/><child link="tcp"/>\n')
        out.append(f'    {_origin(tool[:3, 3], _rpy(tool[:3, :3]))}\n  </joint>\n  <link name="tcp"/>\n')
    out.append("</robot>\n")
    return "".join(out)
