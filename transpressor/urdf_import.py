"""A Transpressor from any URDF of its family: fit the DH structure to the file's joint axes.

Frame conventions differ between files (joint origins with rpy, axes not along ``z``, flipped
axes, extra fixed links), the kinematics do not: at ``q = 0`` the six revolute joints are six
*lines* in space (point and direction, computed by chaining the joint origins from ``base_link``).
The Transpressor (paper Fig. 1c) is the set of line sextuples with

- axes 1-2, 3-4, 4-5 perpendicular and intersecting (``alpha = pi/2, -pi/2, pi/2``, ``a = 0``);
- axes 2-3 parallel at distance ``a2 > 0`` (``alpha2 = 0``), the 1-2 and 3-4 intersection points
  at the same height along them (``d2 + d3 = 0``: DH puts both offsets at 0);
- axes 5-6 perpendicular at distance ``a5 > 0`` (``alpha5 = -pi/2``), the common normal leaving
  axis 5 at the 4-5 intersection (``d5 = 0``), and ``d4 > 0`` between the 3-4 and 4-5 points.

Each relation is checked to ``tol`` (radians, and lengths relative to the arm's size); any other
file gets a ``ValueError`` naming the axis pair, the value found and the value expected. The
DH frames then follow from the lines; the only freedom left (which way each ``z_i`` points,
the base frame's origin on axis 1 and its ``x``, the flange's ``x``) is fixed canonically:
``T_1`` sits at the foot of the perpendicular from the origin of the robot's own base link (the
parent of joint 1) to axis 1, with ``x_1`` the projection of that link's ``x``; ``x_E`` is the
projection of the ``x`` of the robot's own flange link (the child of joint 6); and among the
axis directions consistent with ``a2, d4, a5 > 0`` the simplest description wins (base and tool
nearest the identity, then the smallest offsets, then the fewest flips against the file's axes). What remains is a joint map
``theta = joint_sign * q + joint_offset`` (``q`` the file's joint values), the ``base``
``T_base_link_T1`` and the ``tool`` ``T_E^-1 T_tip``; the result is checked against the file's
own forward kinematics before it is returned.
"""

from __future__ import annotations

import io
import itertools
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from .cell import as_transform, inverse, kinematic_key
from .dh import dh_table, fk as dh_fk, wrap_angle

FIT_TOL = 1e-9
SNAP = 1e-14  # |base - I|, |tool - I|, |offset| this small are rounding of an identity


@dataclass(frozen=True)
class UrdfSource:
    """The user's URDF behind a robot: text, mesh folders and the chain's end links."""

    xml: str
    package_dirs: tuple[str, ...]
    base_link: str
    tip_link: str
    joints: tuple[str, ...]
    mount: tuple[float, ...] | None = None  # base_link in the world (16 floats), if the user gave one
    tcp: tuple[float, ...] | None = None  # TCP in tip_link (16 floats), if the user gave one
    kinematics: tuple | None = None  # transpressor.cell.kinematic_key of the robot fitted to the file

    def models(self):
        """Pinocchio models of the file's sub-tree from ``base_link`` (cached), TCP frame ``tip_link``.

        Movable joints off the chain are locked (made fixed at 0) and continuous chain joints
        become revolute, so the model's ``q`` is exactly the six chain joint values.
        """
        return _source_models(self)


@lru_cache(maxsize=16)
def _source_models(src: UrdfSource):
    from .pinocchio_model import models_from_urdf_string

    tip = src.tip_link if src.tcp is None else "tcp"
    return models_from_urdf_string(pinocchio_xml(src), tool_frame=tip, package_dirs=list(src.package_dirs))


def pinocchio_xml(src: UrdfSource) -> str:
    """The file's sub-tree from ``base_link`` with only the six chain joints movable (see :meth:`UrdfSource.models`)."""
    root = ET.fromstring(src.xml)
    children: dict[str, list[ET.Element]] = {}
    for j in root.findall("joint"):
        children.setdefault(j.find("parent").get("link"), []).append(j)
    keep_links, keep_joints, todo = {src.base_link}, [], [src.base_link]
    while todo:
        for j in children.get(todo.pop(), []):
            keep_joints.append(j)
            keep_links.add(j.find("child").get("link"))
            todo.append(j.find("child").get("link"))
    for el in list(root):
        if (el.tag == "link" and el.get("name") not in keep_links) or (el.tag == "joint" and el not in keep_joints):
            root.remove(el)
        elif el.tag in ("transmission", "gazebo"):
            root.remove(el)
    for j in keep_joints:
        if j.get("name") not in src.joints:
            j.set("type", "fixed")
        elif j.get("type") == "continuous":
            j.set("type", "revolute")
            if j.find("limit") is None:
                ET.SubElement(j, "limit", lower="-1e3", upper="1e3", effort="0", velocity="0")
    from .urdf import _rpy

    for flat, parent, child in ((src.mount, "world", src.base_link), (src.tcp, src.tip_link, "tcp")):
        if flat is None:
            continue
        T = np.array(flat).reshape(4, 4)
        j = ET.SubElement(root, "joint", name=f"{child}_mount_joint", type="fixed")
        ET.SubElement(j, "parent", link=parent)
        ET.SubElement(j, "child", link=child)
        ET.SubElement(j, "origin", xyz=" ".join(repr(float(v)) for v in T[:3, 3]), rpy=" ".join(repr(v) for v in _rpy(T[:3, :3])))
        ET.SubElement(root, "link", name=parent if child == src.base_link else child)
    return ET.tostring(root, encoding="unicode")


# ----------------------------------------------------------------- reading the chain
def _check_xml(text: str, where: str) -> None:
    """Refuse text that is not XML with a ``<robot>`` root, naming the line and the problem
    (yourdfpy only logs those and fails later on ``None``)."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        line, col = exc.position
        what = str(exc).split(":")[0]  # "syntax error", "not well-formed (invalid token)", "no element found"
        raise ValueError(f"{where} is not valid URDF/XML: {what} at line {line}, column {col + 1}") from None
    if root.tag != "robot":
        raise ValueError(f"{where} is not a URDF: its root element is <{root.tag}>, a URDF's is <robot>")


def _load(urdf):
    import yourdfpy

    text = urdf if isinstance(urdf, str) and urdf.lstrip().startswith("<") else None
    if text is None:
        path = Path(urdf)
        if not path.is_file():
            raise ValueError(f"urdf must be URDF text or the path of a file, got {urdf!r}")
        try:
            text = path.read_text()
        except UnicodeDecodeError as exc:
            raise ValueError(f"{path} is not a URDF: not a text file ({exc.reason} at byte {exc.start})") from None
    where = "the URDF text" if text is urdf else str(urdf)
    _check_xml(text, where)
    try:
        robot = yourdfpy.URDF.load(io.BytesIO(text.encode()), build_scene_graph=False, load_meshes=False)
    except Exception as exc:  # yourdfpy raises lxml and its own errors
        what = f"an element lacks the attribute {exc}" if isinstance(exc, KeyError) else " ".join(str(exc).split())
        raise ValueError(f"cannot read {where} as URDF: {what or type(exc).__name__}") from exc
    if robot is None or getattr(robot, "robot", None) is None:  # yourdfpy logs some errors and returns nothing
        raise ValueError(f"cannot read {where} as URDF: yourdfpy found no robot in it")
    return robot, text, None if text is urdf else str(Path(urdf).resolve().parent)


def _rotation(axis: np.ndarray, t: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(axis * t).as_matrix()
    return T


def _chain(robot, base_link: str, tip_link: str):
    """Joints from ``base_link`` to ``tip_link`` (in order), or a ``ValueError``."""
    by_child = {j.child: j for j in robot.joint_map.values()}
    links = set(robot.link_map)
    for name, link in (("base_link", base_link), ("tip_link", tip_link)):
        if link not in links:
            raise ValueError(f"{name} {link!r} is not a link of the URDF (links: {sorted(links)})")
    chain, link = [], tip_link
    while link != base_link:
        if link not in by_child:
            raise ValueError(f"tip_link {tip_link!r} is not below base_link {base_link!r}")
        chain.append(by_child[link])
        link = by_child[link].parent
    return chain[::-1]


def _default_tip(robot, base_link: str) -> str:
    kids: dict[str, list] = {}
    for j in robot.joint_map.values():
        kids.setdefault(j.parent, []).append(j)
    leaves, todo = [], [(base_link, 0)]
    while todo:
        link, n = todo.pop()
        if link not in kids:
            leaves.append((link, n))
        for j in kids.get(link, []):
            todo.append((j.child, n + (j.type != "fixed")))
    six = sorted(link for link, n in leaves if n == 6)
    if len(six) == 1:
        return six[0]
    if "tool0" in six:
        return "tool0"
    raise ValueError(f"give tip_link: the leaf links with 6 movable joints below {base_link!r} are {six or 'none'}")


def joint_lines(robot, chain):
    """Axis lines at ``q = 0`` in ``base_link`` coordinates: points ``(6, 3)``, unit directions ``(6, 3)``,
    the tip pose, the joint names, and at ``q = 0`` the poses of joint 1's parent link (the robot's own
    base) and of joint 6's child link (its flange)."""
    T = np.eye(4)
    pts, dirs, names, T_ref = [], [], [], None
    for j in chain:
        if j.mimic is not None:
            raise ValueError(f"joint {j.name!r} mimics another joint; a Transpressor has 6 independent joints")
        if j.type != "fixed" and T_ref is None:
            T_ref = T.copy()  # the robot's own base link: the parent of joint 1
        T = T @ (np.eye(4) if j.origin is None else np.asarray(j.origin, float))
        if j.type == "fixed":
            continue
        if j.type not in ("revolute", "continuous"):
            raise ValueError(f"joint {j.name!r} is {j.type}; a Transpressor has 6 revolute joints")
        ax = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), float)
        pts.append(T[:3, 3].copy())
        T_link = T.copy()  # after the last one: the robot's own flange link (child of joint 6)
        dirs.append(T[:3, :3] @ (ax / np.linalg.norm(ax)))
        names.append(j.name)
    if len(names) != 6:
        raise ValueError(f"the chain has {len(names)} movable joints ({', '.join(names) or 'none'}); a Transpressor has 6")
    return np.array(pts), np.array(dirs), T, tuple(names), T_ref, T_link


def file_fk(chain, q) -> np.ndarray:
    """The file's own forward kinematics of the tip (``(N, 4, 4)`` for ``(N, 6)``), joint by joint."""
    out = []
    for qn in np.atleast_2d(q):
        T, k = np.eye(4), 0
        for j in chain:
            T = T @ (np.eye(4) if j.origin is None else np.asarray(j.origin, float))
            if j.type != "fixed":
                ax = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), float)
                T = T @ _rotation(ax / np.linalg.norm(ax), qn[k])
                k += 1
        out.append(T)
    return np.array(out)


def _limits(chain) -> np.ndarray:
    lim = []
    for j in chain:
        if j.type == "fixed":
            continue
        if j.type == "continuous" or j.limit is None or j.limit.lower is None or j.limit.upper is None:
            lim.append((-math.inf, math.inf))
        else:
            lim.append((float(j.limit.lower), float(j.limit.upper)))
    return np.array(lim)


# ----------------------------------------------------------------- the fit
def _closest(p, u, q, v):
    """Closest points of the lines ``p + s u`` and ``q + t v`` (not parallel)."""
    w = p - q
    b, d, e = u @ v, u @ w, v @ w
    den = 1.0 - b * b
    s, t = (b * e - d) / den, (e - b * d) / den
    return p + s * u, q + t * v


def _angle(u, v) -> float:
    """Angle between the *lines* of unit directions ``u``, ``v``, in ``[0, pi/2]``."""
    return math.atan2(np.linalg.norm(np.cross(u, v)), abs(float(u @ v)))


def _unit(v):
    return v / np.linalg.norm(v)


def _rot_angle(R) -> float:
    return math.acos(min(1.0, max(-1.0, (np.trace(R) - 1.0) / 2.0)))


def check_family(p: np.ndarray, u: np.ndarray, tol: float = FIT_TOL) -> dict:
    """Check the Transpressor's axis relations on lines ``(p_i, u_i)``; raise ``ValueError`` listing every mismatch.

    Returns the characteristic points (``o12, o34, o45, f5, f6``) and raw signed lengths.
    """
    L = max(1.0, float(np.max(np.linalg.norm(p - p[0], axis=1))))
    bad = []
    want = {(0, 1): "pi/2", (1, 2): "0 (parallel)", (2, 3): "pi/2", (3, 4): "pi/2", (4, 5): "pi/2"}
    for (i, j), w in want.items():
        ang = _angle(u[i], u[j])
        dev = ang if w.startswith("0") else math.pi / 2 - ang
        if abs(dev) > tol:
            bad.append(f"axes {i + 1} and {j + 1} make an angle of {ang:.6g} rad, expected {w} (off by {abs(dev):.3g} rad)")
    if bad:
        raise ValueError("not a Transpressor: " + "; ".join(bad))
    pts = {}
    for (i, j), name in (((0, 1), "o12"), ((2, 3), "o34"), ((3, 4), "o45"), ((4, 5), "f56")):
        a, b = _closest(p[i], u[i], p[j], u[j])
        dist = float(np.linalg.norm(a - b))
        if name != "f56" and dist > tol * L:
            bad.append(f"axes {i + 1} and {j + 1} do not intersect: distance {dist:.6g}, expected 0")
        pts[name] = (a + b) / 2 if name != "f56" else (a, b)
    f5, f6 = pts.pop("f56")
    if bad:
        raise ValueError("not a Transpressor: " + "; ".join(bad))
    o12, o34, o45 = pts["o12"], pts["o34"], pts["o45"]
    r23 = o34 - o12
    a2_vec = r23 - (r23 @ u[1]) * u[1]
    a2, d23 = float(np.linalg.norm(a2_vec)), float(r23 @ u[1])
    d4raw, d5 = float((o45 - o34) @ u[3]), float((f5 - o45) @ u[4])
    a5raw = float((f6 - f5) @ _unit(np.cross(u[5], u[4])))
    if abs(d23) > tol * L:
        bad.append(f"axes 2 and 3: the 1-2 and 3-4 intersection points are {abs(d23):.6g} apart along them, expected 0 (d2 + d3 = 0)")
    if abs(d5) > tol * L:
        bad.append(f"axis 5: the common normal of axes 5 and 6 leaves it {abs(d5):.6g} from the 4-5 intersection, expected 0 (d5 = 0)")
    for name, v, pair in (("a2", a2, "2 and 3"), ("d4", d4raw, "3-4 and 4-5 intersections on axis 4"), ("a5", a5raw, "5 and 6")):
        if abs(v) <= tol * L:
            bad.append(f"{name} = {abs(v):.3g} (axes {pair}), expected > 0")
    if bad:
        raise ValueError("not a Transpressor: " + "; ".join(bad))
    return dict(o12=o12, o34=o34, o45=o45, f5=f5, f6=f6, a2=a2, x3=a2_vec / a2, d4raw=d4raw, a5raw=a5raw)


def _perp_x(z, ref, alt):
    v = ref - (ref @ z) * z
    if np.linalg.norm(v) < 1e-6:
        v = alt - (alt @ z) * z
    return _unit(v)


def fit(p, u, T_tip, T_ref, T_link, tol: float = FIT_TOL) -> dict:
    """DH design, base, tool and joint map of lines ``(p, u)`` and, at ``q = 0``, the tip pose, the
    robot's own base link ``T_ref`` (``T_1`` is placed at the foot of the perpendicular from its
    origin to axis 1, ``x_1`` along its projected ``x``) and its flange link ``T_link`` (``x_E``
    along its projected ``x``)."""
    c = check_family(p, u, tol)
    s3 = math.copysign(1.0, u[1] @ u[2])  # z3 = z2 (alpha2 = 0)
    s4 = math.copysign(1.0, c["d4raw"])  # d4 > 0
    s56 = math.copysign(1.0, c["a5raw"])  # a5 > 0 along x6 = z6 x z5
    best = None
    for s1, s2, s5 in itertools.product((1.0, -1.0), repeat=3):
        s = np.array([s1, s2, s2 * s3, s4, s5, s5 * s56])
        z = u * s[:, None]
        O1 = p[0] + ((T_ref[:3, 3] - p[0]) @ z[0]) * z[0]  # foot of the perpendicular from T_ref's origin
        x = [
            _perp_x(z[0], T_ref[:3, 0], T_ref[:3, 1]),
            _unit(np.cross(z[0], z[1])),  # alpha1 = +pi/2
            c["x3"],
            _unit(np.cross(z[3], z[2])),  # alpha3 = -pi/2
            _unit(np.cross(z[3], z[4])),  # alpha4 = +pi/2
            _unit(np.cross(z[5], z[4])),  # alpha5 = -pi/2
            _perp_x(z[5], T_link[:3, 0], T_link[:3, 1]),
        ]
        theta0 = np.array([math.atan2(np.cross(x[i], x[i + 1]) @ z[i], x[i] @ x[i + 1]) for i in range(6)])
        base = np.eye(4)
        base[:3, :3] = np.column_stack([x[0], np.cross(z[0], x[0]), z[0]])
        base[:3, 3] = O1
        design = (c["a2"], float((c["o45"] - c["o34"]) @ z[3]), float((c["f6"] - c["f5"]) @ x[5]), float((c["o12"] - O1) @ z[0]))
        flange = base @ dh_fk(theta0, dh_table(*design))
        tool = inverse(flange) @ T_tip
        # Simplest description first: base and tool closest to the identity, then the smallest
        # offsets, then the fewest flipped axes (rounded so that rounding noise does not decide).
        score = (
            round(_rot_angle(base[:3, :3]) + _rot_angle(tool[:3, :3]), 9),
            round(float(np.abs(wrap_angle(theta0)).sum()), 9),
            int(np.sum(s < 0)),
        )
        if best is None or score < best[0]:
            best = (score, dict(design=design, base=base, tool=tool, joint_offset=theta0, joint_sign=s))
    return best[1]


def _snap(T: np.ndarray, scale: float):
    return None if np.max(np.abs(T - np.eye(4)) / np.array([1, 1, 1, scale])) <= SNAP else T


def from_urdf(
    urdf, base_link: str | None = None, tip_link: str | None = None, package_dirs=None, tol: float = FIT_TOL,
    tool=None, base=None,
):
    """A :class:`~transpressor.robot.Transpressor` from a URDF (path or XML text), read with yourdfpy.

    Parameters
    ----------
    urdf : str or path
        The file, or its text.
    base_link, tip_link : str, optional
        Ends of the chain; default the URDF's root and the one leaf link below six movable
        joints (``tool0`` if several). ``fk`` is then the pose of ``tip_link`` in ``base_link``.
    package_dirs : list of str, optional
        Folders that resolve ``package://`` meshes for the viewer (default: the file's folder).
    tol : float
        Tolerance of the family check: radians, and lengths relative to the arm's size.
    tool, base : 4x4 arrays, optional
        A TCP in the frame of ``tip_link``, and the pose of ``base_link`` in the world, added to
        what the file says (the Pinocchio model gets a ``tcp`` link and a ``world`` root link).

    Returns a robot with ``joint_sign``/``joint_offset`` (so ``fk(q)`` takes the file's joint
    values), ``base``, ``tool`` (``None`` where they are the identity), ``limits`` from the file
    (``+-inf`` for continuous joints) and ``source`` (the file, for :meth:`model` and the viewer).
    Raises ``ValueError`` for a file that is not a Transpressor, saying what does not match.
    """
    from .robot import Transpressor

    robot, text, folder = _load(urdf)
    if base_link is None:
        roots = sorted(set(robot.link_map) - {j.child for j in robot.joint_map.values()})
        if len(roots) != 1:
            raise ValueError(f"give base_link: the URDF has {len(roots)} root links {roots}")
        base_link = roots[0]
    tip_link = tip_link or _default_tip(robot, base_link)
    chain = _chain(robot, base_link, tip_link)
    p, u, T_tip, names, T_ref, T_link = joint_lines(robot, chain)
    f = fit(p, u, T_tip, T_ref, T_link, tol)
    a2, d4, a5, d1 = f["design"]
    scale = a2 + d4 + a5 + abs(d1)
    off = np.where(np.abs(f["joint_offset"]) <= SNAP, 0.0, f["joint_offset"])
    dirs = tuple(package_dirs or ()) + ((folder,) if folder else ())
    dirs = tuple(dict.fromkeys(dirs + tuple(os.path.dirname(d) for d in dirs if d)))
    extra_tool, mount = as_transform(tool, "tool", scale), as_transform(base, "base", scale)
    f_tool = f["tool"] if extra_tool is None else f["tool"] @ extra_tool
    f_base = f["base"] if mount is None else mount @ f["base"]
    kw = dict(
        a2=a2, d4=d4, a5=a5, d1=d1,
        tool=_snap(f_tool, scale), base=_snap(f_base, scale), limits=_limits(chain),
        joint_offset=None if not off.any() else off,
        joint_sign=None if np.all(f["joint_sign"] > 0) else f["joint_sign"],
    )
    src = UrdfSource(
        text, dirs, base_link, tip_link, names,
        None if mount is None else tuple(mount.ravel().tolist()), None if extra_tool is None else tuple(extra_tool.ravel().tolist()),
        kinematic_key(Transpressor(**kw)),
    )
    out = Transpressor(**kw, source=src)
    # The fit is exact up to rounding for a file in the family: confirm on the file's own FK.
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (8, 6))
    ref = file_fk(chain, q)
    ref = ref if mount is None else mount @ ref
    ref = ref if extra_tool is None else ref @ extra_tool
    err = float(np.max(np.abs(out.fk(q) - ref)))
    if err > 1e3 * tol * scale:
        raise ValueError(f"not a Transpressor: the fitted model misses the file's forward kinematics by {err:.3g}")
    return out
