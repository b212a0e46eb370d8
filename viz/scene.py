"""meshcat scenes of the IKS of one pose: every solution from the URDF model, the paper's circle
construction (Fig. 3) and certified changes of solution.

Scene tree (one group per solution, so hiding a robot hides its ``p5``, label and target)::

    ik/class_<k>_<signs>/sol_<ii>_<name>/robot/visuals/...   the URDF's geometry
                                         p5                  the wrist point (on top)
                                         target/...          target frame and circle S (grid)
    target/...   target frame and circle S (overlay)
    path/...     start/end ghosts, the moving robot, the tool's trace (see :func:`path_scene`)

Colours: one colour-blind-safe hue per aspect class (Paul Tol's "bright" scheme, whose hues
stay apart under the common colour-vision deficiencies), members of a class told apart by
lightness. Only the URDF's coloured parts (the joint axes) take the solution's colour: its
grey links stay grey, so each solution still reads as a robot. Known meshcat 0.3.2 pitfalls
avoided: no Pinocchio camera helpers (they call methods that do not exist there) and
primitive geometry only (colours are ignored on ``.dae`` meshes).
"""

from __future__ import annotations

import colorsys
import dataclasses
import re
from dataclasses import dataclass, field

import meshcat
import meshcat.geometry as mg
import meshcat.transformations as tf
import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from transpressor.cell import convention, inverse
from transpressor.limits import find_path_within_limits, path_within_limits
from transpressor.paths import sample_polyline
from transpressor.poses import describe_pose
from transpressor.robot import Transpressor
from transpressor.singularity import aspect_class, class_index
from transpressor.validation import index_pair, pose

from .record import recording_viewer, start_viewer  # noqa: F401  (start_viewer: the public entry point)

# Paul Tol's "bright" blue, yellow, green, purple for the sign pairs (sign c3, sign B):
SIGN_PAIRS = ((1, 1), (1, -1), (-1, 1), (-1, -1))
CLASS_HEX = ("#4477AA", "#CCBB44", "#228833", "#AA3377")
SINGULAR_HEX = "#999999"  # a near-singular IKS belongs to no class
ON_TOP = 10  # renderOrder of the markers drawn over the robots (depthTest off)
FOV = 30.0  # degrees, vertical; narrower than meshcat's 75 so the grid is not distorted
VIEWS = {"grid": (12.0, 8.0), "overlay": (35.0, 22.0)}  # (azimuth, elevation) in degrees, from the front (-y)


def _hex_rgb(h: str) -> tuple[float, float, float]:
    return tuple(int(h[k : k + 2], 16) / 255 for k in (1, 3, 5))


def rgb_hex(rgb) -> str:
    return "#" + "".join(f"{round(255 * min(max(c, 0.0), 1.0)):02x}" for c in rgb[:3])


def class_colour(k: int) -> tuple[float, float, float]:
    """RGB of the sign pair ``SIGN_PAIRS[k]``; grey for ``k`` out of range (near-singular)."""
    return _hex_rgb(CLASS_HEX[k]) if 0 <= k < len(CLASS_HEX) else _hex_rgb(SINGULAR_HEX)


def solution_colours(class_ids: np.ndarray) -> list[tuple[float, float, float]]:
    """RGB per solution: the class's hue, members spread in lightness (HLS) from dark to light."""
    out = []
    for i, k in enumerate(np.asarray(class_ids)):
        members = np.flatnonzero(class_ids == k)
        rank = int(np.flatnonzero(members == i)[0])
        h, l, s = colorsys.rgb_to_hls(*class_colour(int(k)))
        if len(members) > 1:
            l = 0.30 + 0.30 * rank / (len(members) - 1)
        out.append(colorsys.hls_to_rgb(h, l, s))
    return out


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_")[:60]


_ABBREVIATIONS = (("shoulder ", ""), ("elbow ", ""), ("no wrist flip", "no flip"), ("not flipped", "no flip"),
                  ("wrist flipped", "flip"), ("flipped", "flip"))


def short_name(res, i: int) -> str:
    """A short name of IKS ``i`` for its label: the paper's family name where the closed form
    gave one, else the general shoulder/elbow label, abbreviated (``"left, up, no flip"``);
    the class is the label's colour."""
    name = res.config_names[i] if res.config_names is not None else ", ".join(res.names[i].split(", ")[:2])
    for long, short in _ABBREVIATIONS:
        name = name.replace(long, short)
    return name


def signs_text(signs) -> str:
    return " ".join(f"{f}{'+' if s > 0 else '-' if s < 0 else '0'}" for f, s in zip(("c3", "B"), signs))


# ----------------------------------------------------------------- geometry helpers
def _on_top(cls):
    """meshcat object type drawn after everything else and through it (``renderOrder``, no depth test)."""

    class OnTop(cls):
        def lower(self):
            data = super().lower()
            data["object"]["renderOrder"] = ON_TOP
            return data

    OnTop._type = cls._type
    return OnTop


OnTopMesh = _on_top(mg.Mesh)


def _on_top_material(rgb, opacity: float = 1.0) -> mg.MeshLambertMaterial:
    return mg.MeshLambertMaterial(color=int(rgb_hex(rgb)[1:], 16), opacity=opacity, transparent=True, depthTest=False, depthWrite=False)


def tube(points: np.ndarray, radius: float, sides: int = 10) -> mg.TriangularMeshGeometry:
    """A tube of ``radius`` along the polyline ``points`` ``(n, 3)`` (normals by parallel transport)."""
    P = np.asarray(points, dtype=float)
    t = np.gradient(P, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
    normals = np.empty_like(P)
    ref = np.eye(3)[np.argmin(np.abs(t[0]))]
    n = np.cross(t[0], ref)
    for k in range(len(P)):  # parallel transport: no twist along the curve
        n = n - np.dot(n, t[k]) * t[k]
        if np.linalg.norm(n) < 1e-9:
            n = np.cross(t[k], np.eye(3)[np.argmin(np.abs(t[k]))])
        normals[k] = n = n / np.linalg.norm(n)
    binormals = np.cross(t, normals)
    ang = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    ring = np.cos(ang)[None, :, None] * normals[:, None] + np.sin(ang)[None, :, None] * binormals[:, None]
    verts = (P[:, None] + radius * ring).reshape(-1, 3)
    k, s = np.meshgrid(np.arange(len(P) - 1), np.arange(sides), indexing="ij")
    a, b = k * sides + s, k * sides + (s + 1) % sides
    faces = np.concatenate([np.stack([a, b, b + sides], -1), np.stack([a, b + sides, a + sides], -1)]).reshape(-1, 3)
    return mg.TriangularMeshGeometry(verts.astype(np.float32), faces.astype(np.uint32))


def draw_target(vis: meshcat.Visualizer, robot: Transpressor, T: np.ndarray, scale: float) -> None:
    """Target frame (x red, y green, z blue) and the circle S of radius a5 about p_E in the
    x_E y_E plane (paper Fig. 3), drawn over the robots."""
    p = T[:3, 3]
    w = 0.012 * scale
    for axis, hexc in zip(range(3), ("#d62728", "#2ca02c", "#1f77b4")):
        seg = np.stack([p, p + 0.3 * scale * T[:3, axis]])
        vis[f"axis_{'xyz'[axis]}"].set_object(OnTopMesh(tube(seg, w, 8), _on_top_material(_hex_rgb(hexc))))
    # S lies about the flange p_E (the TCP target T with the tool taken off: T tool^-1, in the world)
    F = T if robot.tool is None else T @ inverse(robot.tool)
    phi = np.linspace(0, 2 * np.pi, 97)
    pts = F[:3, 3] + robot.a5 * (np.cos(phi)[:, None] * F[:3, 0] + np.sin(phi)[:, None] * F[:3, 1])
    vis["circle_S"].set_object(OnTopMesh(tube(pts, 0.6 * w, 6), _on_top_material((0.1, 0.1, 0.1))))


def fit_camera(lo: np.ndarray, hi: np.ndarray, azimuth: float, elevation: float, aspect: float = 4 / 3, fov: float = FOV):
    """Camera looking at the box ``[lo, hi]`` from (``azimuth``, ``elevation``) degrees off the
    front (``-y``), at the distance that fits the box in the frame. Returns ``(centre, offset)``
    (camera position = centre + offset). The page's script repeats this for the real aspect."""
    az, el = np.radians([azimuth, elevation])
    back = np.array([np.sin(az) * np.cos(el), -np.cos(az) * np.cos(el), np.sin(el)])  # from the centre to the camera
    right = np.cross([0.0, 0.0, 1.0], back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    centre = (lo + hi) / 2
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]) - centre
    th = np.tan(np.radians(fov) / 2)
    # Half the depth only: the box's near corners are mostly empty (as in viewer.js).
    dist = max(1.08 * np.abs(corners @ up).max() / th, np.abs(corners @ right).max() / (th * aspect)) + 0.5 * np.abs(corners @ back).max()
    return centre, 1.04 * dist * back


def set_camera(vis: meshcat.Visualizer, centre: np.ndarray, offset: np.ndarray) -> None:
    """meshcat's default camera at ``centre + offset``.

    meshcat-python cannot move the orbit controls' target (the world origin), so a live
    meshcat page looks at the origin from there; the pages of :mod:`.page` aim at ``centre``.
    """
    vis["/Cameras/default"].set_transform(np.eye(4))
    # The camera node lives in a y-up frame: world (x, y, z) is (x, z, -y) there.
    eye = np.asarray(centre) + offset
    cam = vis["/Cameras/default/rotated/<object>"]
    cam.set_property("position", [float(eye[0]), float(eye[2]), float(-eye[1])])
    cam.set_property("fov", FOV)


# ----------------------------------------------------------------- robots
def _coloured_visual(visual: pin.GeometryModel, rgb, alpha: float) -> pin.GeometryModel:
    """A copy of the URDF's visual model: its coloured parts in ``rgb``, its grey parts kept."""
    gm = visual.copy()
    for g in gm.geometryObjects:
        c = np.array(g.meshColor, dtype=float)
        if colorsys.rgb_to_hsv(*c[:3])[1] > 0.3:
            c[:3] = rgb
        c[3] = alpha
        g.meshColor = c
    return gm


def add_robot(vis: meshcat.Visualizer, robot: Transpressor, node: str, q, rgb, alpha: float = 1.0) -> MeshcatVisualizer:
    """One robot (the URDF's visual geometry) under ``node``, at ``q``."""
    models = robot.model()
    v = MeshcatVisualizer(models.model, None, _coloured_visual(models.visual, rgb, alpha))
    v.initViewer(viewer=vis, loadModel=False)
    v.loadViewerModel(rootNodeName=node)
    v.display(np.asarray(q, dtype=float))
    return v


def fixed_parts(robot: Transpressor) -> list[str]:
    """Names of the visual geometry fixed to the base (the same for every IKS)."""
    return [g.name for g in robot.model().visual.geometryObjects if g.parentJoint == 0]


def add_fixed_parts(vis: meshcat.Visualizer, robot: Transpressor, node: str) -> None:
    """The base's geometry alone, once, under ``node`` (the overlay's robots share it)."""
    models = robot.model()
    gm = models.visual.copy()
    for name in [g.name for g in gm.geometryObjects if g.parentJoint != 0]:
        gm.removeGeometryObject(name)
    v = MeshcatVisualizer(models.model, None, gm)
    v.initViewer(viewer=vis, loadModel=False)
    v.loadViewerModel(rootNodeName=node)
    v.display(np.zeros(models.model.nq))


def geometry_transforms(v: MeshcatVisualizer, qs: np.ndarray) -> tuple[list[str], np.ndarray]:
    """Node paths of ``v``'s geometry and their placements along ``qs``: ``(frames, geoms, 16)``,
    column-major as three.js (and meshcat's ``set_transform``) want them."""
    gm, gd = v.visual_model, v.visual_data
    nodes = ["/meshcat/" + v.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in gm.geometryObjects]
    out = np.empty((len(qs), len(nodes), 16))
    for k, q in enumerate(qs):
        pin.forwardKinematics(v.model, v.data, q)
        pin.updateGeometryPlacements(v.model, v.data, gm, gd)
        for g, oMg in enumerate(gd.oMg):
            out[k, g] = oMg.homogeneous.T.ravel()
    return nodes, out


@dataclass
class SolutionView:
    """What :func:`show_solutions` built: the viewer, one Pinocchio visualizer per IKS and the
    page's metadata (``meta``: JSON-ready, read by ``viz/static/viewer.js``)."""

    viewer: meshcat.Visualizer
    visualizers: list[MeshcatVisualizer]
    q: np.ndarray
    names: list[str]
    nodes: list[str]
    colours: list[tuple[float, float, float]]
    offsets: np.ndarray
    meta: dict
    robot: Transpressor
    messages: list[str] = field(default_factory=list)

    def page(self) -> str:
        """Self-contained HTML page of the scene: header, legend, labels, path playback; opens offline."""
        from .page import static_page

        return static_page(self)

    static_html = page


def _bounds(robot: Transpressor, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Box around each robot: its joint origins, the pedestal and a margin for the axis cylinders."""
    scale = robot.reach
    pts = robot.frames(q)[..., :3, 3]  # (n, 7, 3)
    base = np.broadcast_to([0.0, 0.0, robot.d1 - 0.25 * scale], (len(q), 1, 3))
    pts = np.concatenate([pts, base, np.zeros((len(q), 1, 3))], axis=1)
    m = 0.13 * scale
    return pts.min(axis=1) - m, pts.max(axis=1) + m


def grid_offsets(robot: Transpressor, q: np.ndarray, class_ids: np.ndarray, aspect: float = 1.6) -> np.ndarray:
    """One row per class (top to bottom in class order), members side by side along x, each
    robot centred in a cell of the largest robot's size; columns spread out to fill a frame of
    width/height ``aspect`` (the arms are tall and narrow: room for their labels)."""
    lo, hi = _bounds(robot, q)
    cell = (hi - lo).max(axis=0) * [1.08, 1.0, 1.08]
    rows = sorted(set(int(k) for k in class_ids))
    cols = max(int(np.sum(class_ids == k)) for k in rows)
    cell[0] = max(cell[0], 0.92 * aspect * cell[2] * len(rows) / cols)
    centre = (lo + hi) / 2
    offsets = np.zeros((len(q), 3))
    for r, k in enumerate(rows):
        members = np.flatnonzero(class_ids == k)
        for c, i in enumerate(members):
            offsets[i] = [c * cell[0] - centre[i, 0], -centre[i, 1], -r * cell[2] - centre[i, 2]]
    return offsets


def show_solutions(
    robot: Transpressor,
    T: np.ndarray,
    layout: str = "overlay",
    viewer: meshcat.Visualizer | None = None,
    path: tuple[int, int] | None = None,
    opacity: float | None = None,
) -> SolutionView:
    """Show all IKS of pose ``T``; optionally the certified path between two of them.

    Parameters
    ----------
    layout : ``"overlay"`` (all at the base, semi-transparent, the target frame, circle S
        and each ``p5`` drawn over them) or ``"grid"`` (one row per aspect class, seen from
        the front, each robot with its own target).
    viewer : a recording ``meshcat.Visualizer`` (:func:`viz.record.start_viewer` for a live
        server; default: :func:`viz.record.recording_viewer`, no server).
    path : ``(I, J)`` solution indices: the certified path between them (:func:`path_scene`);
        when there is none, a message says why and nothing is animated.
    """
    if layout not in ("overlay", "grid"):
        raise ValueError(f"layout must be 'overlay' or 'grid', got {layout!r}")
    T = pose(T, "T")  # validated before anything is drawn
    res = robot.ik(T)
    if path is not None:
        path = index_pair(path, res.count, "path")
    T = res.pose
    vis = viewer if viewer is not None else recording_viewer()
    vis.delete()
    n = res.count
    messages = [f"{n} solutions" + (" (a continuous family: none drawn)" if res.infinite else "")]
    scale = robot.reach
    classes = aspect_class(robot, res.q) if n else np.zeros((0, 2), int)
    order, present = class_index(classes) if n else (np.zeros(0, int), [])
    # Classes are numbered as in transpressor.cusp (those present, in the order of class_index);
    # their colour belongs to the sign pair, so it means the same at every pose. A near-singular
    # IKS (a sign 0) is in no class: grey, with its own legend entry.
    hue = np.array([SIGN_PAIRS.index(present[k]) if present[k] in SIGN_PAIRS else len(CLASS_HEX) for k in order], dtype=int)
    colours = solution_colours(hue)
    idx = np.asarray(order, dtype=int)
    alpha = opacity if opacity is not None else (0.45 if layout == "overlay" else 1.0)
    names = list(res.names)
    offsets = grid_offsets(robot, res.q, idx) if (layout == "grid" and n) else np.zeros((n, 3))
    frames = robot.frames(res.q) if n else np.zeros((0, 7, 4, 4))
    if layout == "overlay" or n == 0:
        draw_target(vis["target"], robot, T, scale)
    if layout == "overlay" and n:
        # The base is the same for all: drawn once, opaque, instead of 16 coincident copies
        # fighting in the depth buffer.
        add_fixed_parts(vis, robot, "base")
    visualizers, nodes, sols = [], [], []
    lo_all, hi_all = _bounds(robot, res.q) if n else (np.full((1, 3), -scale / 2), np.full((1, 3), scale / 2))
    for i in range(n):
        k = int(idx[i])
        signs = present[order[i]]
        group = f"ik/class_{k}_{_slug(signs_text(signs))}"
        node = f"{group}/sol_{i:02d}_{_slug(names[i])}"
        vis[node].set_transform(tf.translation_matrix(offsets[i]))
        visualizers.append(add_robot(vis, robot, f"{node}/robot", res.q[i], colours[i], alpha))
        if layout == "overlay":
            for name in fixed_parts(robot):
                vis[f"{node}/robot/visuals/{name}"].set_property("visible", False)
        vis[f"{node}/p5"].set_object(OnTopMesh(mg.Sphere(0.028 * scale), _on_top_material(colours[i])))
        vis[f"{node}/p5"].set_transform(tf.translation_matrix(frames[i, 4, :3, 3]))
        if layout == "grid":
            draw_target(vis[f"{node}/target"], robot, T, 0.8 * scale)
        nodes.append(node)
        top = np.array([(lo_all[i, 0] + hi_all[i, 0]) / 2, (lo_all[i, 1] + hi_all[i, 1]) / 2, hi_all[i, 2]])
        anchor = offsets[i] + (top if layout == "grid" else frames[i, 2, :3, 3])  # overlay: at the elbow
        # IKS sharing an elbow (they differ in the wrist): stack their labels upwards.
        anchor = anchor + [0, 0, 0.07 * scale * sum(np.linalg.norm(np.array(o["label"]) - anchor) < 0.05 * scale for o in sols)]
        sols.append({
            "i": i, "name": names[i], "short": short_name(res, i), "class": k, "signs": [int(s) for s in signs],
            "colour": rgb_hex(colours[i]), "node": "/meshcat/" + node, "label": [float(v) for v in anchor],
            "q": [float(v) for v in res.q[i]], "det_j": float(robot.det_jacobian(res.q[i])),
            "residual": float(res.residuals[i]),
        })
    if n:
        lo, hi = (lo_all + offsets).min(axis=0), (hi_all + offsets).max(axis=0)
    else:
        lo, hi = T[:3, 3] - scale / 2, T[:3, 3] + scale / 2
    az, el = VIEWS[layout]
    set_camera(vis, *fit_camera(lo, hi, az, el))
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])  # light: the class hues read best on it
    vis["/Background"].set_property("bottom_color", [0.86, 0.88, 0.91])
    if layout == "grid":
        for helper in ("/Grid", "/Axes"):  # the floor grid would cut through the rows
            vis[helper].set_property("visible", False)
    class_list = []
    for k in sorted(set(int(k) for k in idx)):
        members = [s["i"] for s in sols if s["class"] == k]
        class_list.append({"k": k, "signs": sols[members[0]]["signs"], "colour": rgb_hex(class_colour(int(hue[members[0]]))),
                           "members": members, "node": sols[members[0]]["node"].rsplit("/", 1)[0],
                           "singular": bool(hue[members[0]] >= len(CLASS_HEX))})
    meta = {
        "title": f"Transpressor: {n} IKS of {describe_pose(T)}",
        "design": {"a2": robot.a2, "d4": robot.d4, "a5": robot.a5, "d1": robot.d1},
        "pose": describe_pose(T), "count": n, "infinite": bool(res.infinite), "method": res.method,
        "convention": convention(robot),  # every "q" here: the robot's joint values
        "layout": layout, "solutions": sols, "classes": class_list,
        "camera": {"lo": [float(v) for v in lo], "hi": [float(v) for v in hi], "azimuth": az, "elevation": el, "fov": FOV},
        "path": None,
    }
    view = SolutionView(vis, visualizers, res.q, names, nodes, colours, offsets, meta, robot, messages)
    if path is not None:
        animate_path(robot, view, *path)
    return view


def path_scene(robot: Transpressor, vis: meshcat.Visualizer, q: np.ndarray, i: int, j: int, colours, frames: int = 120,
               offset=None, result=None):
    """The certified path from IKS ``q[i]`` to ``q[j]`` under ``path/``: start and end ghosts,
    the moving robot (opaque, in the class colour), the tool's trace as a tube.

    Returns ``(result, data)``: the :class:`transpressor.paths.PathResult` and, when certified,
    the page's path record ``{"i", "j", "nodes", "frames", "t", "det_j", "bound", "reason"}``
    (``frames``: ``(frames, geoms, 16)`` column-major placements of the moving robot's geometry,
    ``q``: the sampled joint trajectory). ``result``: :func:`transpressor.paths.find_path`'s
    verdict from ``q[i]`` to ``q[j]`` if already known.
    """
    if result is None:  # the search runs in DH angles (a URDF's joint map) and checks the joint limits
        result, waypoints, inside = find_path_within_limits(robot, q[i], q[j])
    else:
        waypoints = None if result.certificate is None else result.certificate.waypoints
        inside = waypoints is not None and path_within_limits(waypoints, robot.joint_limits)
    if result.status != "certified":
        return result, None
    if not inside:
        return dataclasses.replace(result, status="outside_limits", reason="the certified path leaves the joint limits"), None
    qs = sample_polyline(waypoints, frames)
    off = np.zeros(3) if offset is None else np.asarray(offset, float)
    vis["path"].set_transform(tf.translation_matrix(off))
    add_robot(vis, robot, "path/start", q[i], colours[i], 0.22)
    add_robot(vis, robot, "path/end", q[j], colours[j], 0.22)
    h, l, s = colorsys.rgb_to_hls(*colours[i])
    moving = add_robot(vis, robot, "path/moving", q[i], colorsys.hls_to_rgb(h, 0.5, min(1.0, s + 0.2)), 1.0)
    trace = robot.fk(qs)[:, :3, 3]
    vis["path/trace"].set_object(mg.Mesh(tube(trace, 0.012 * robot.reach), mg.MeshLambertMaterial(color=0x222222)))
    nodes, placements = geometry_transforms(moving, qs)
    det = robot.det_jacobian(qs)
    data = {
        "i": int(i), "j": int(j), "nodes": nodes, "frames": np.round(placements, 6).tolist(),
        "t": np.linspace(0, 1, frames).tolist(), "det_j": [float(v) for v in det], "q": qs.tolist(),
        "bound": float(result.certificate.lower_bound), "reason": result.reason,
    }
    lo, hi = _bounds(robot, np.vstack([qs[::8], qs[-1:]]))
    az, el = VIEWS["overlay"]
    data["camera"] = {"lo": (lo.min(axis=0) + off).tolist(), "hi": (hi.max(axis=0) + off).tolist(),
                      "azimuth": az, "elevation": el, "fov": FOV}
    return result, data


def animate_path(robot: Transpressor, view: SolutionView, i: int, j: int, frames: int = 120) -> bool:
    """Add the certified path ``i -> j`` to ``view`` (played in a loop by the page); False (and
    a message saying why) if there is none."""
    n = len(view.q)
    if not (0 <= i < n and 0 <= j < n) or i == j:
        raise ValueError(f"solution indices must be two different integers in [0, {n - 1}], got {i} and {j}")
    result, data = path_scene(robot, view.viewer, view.q, i, j, view.colours, frames, view.offsets[i])
    if data is None:
        view.messages.append(f"no certified path between solutions {i} and {j}: {result.status}, {result.reason}")
        return False
    view.meta["path"] = data
    view.meta["title"] = f"Transpressor: certified change of solution {i} -> {j} at {view.meta['pose']}"
    view.messages.append(
        f"animating solution {i} -> {j}: certified singularity-free, |det J| >= {data['bound']:.3g} ({result.reason})"
    )
    return True


def _segment_label(seg) -> str:
    """One line per plan segment, as the page lists it (certified or sampled said in words)."""
    if seg.kind == "follow":
        how = "every step certified" if seg.certified else f"steps certified: {100 * float(seg.certificate):.0f}%, the rest sampled"
        return f"follow branch {seg.branch} on s in [{seg.s[0]:.3f}, {seg.s[-1]:.3f}] ({how})"
    a, b = seg.branch
    return (f"reconfigure at s = {seg.s[0]:.3f}: branch {a} -> {b}, certified change of solution, "
            f"|det J| >= {seg.certificate.lower_bound:.3g} (the tool leaves the path)")


def plan_scene(robot: Transpressor, vis: meshcat.Visualizer, plan, frames: int = 160) -> dict:
    """A feasible :class:`transpressor.motion.Plan` under ``path/``, played like a certified path:
    start and end ghosts, the moving robot, the tool's trace as a tube, ``det J`` per frame.

    The frames are equally spaced in joint-space arc length along ``plan.trajectory`` (constant
    joint speed), so ``t`` in ``[0, 1]`` is the share of the plan's joint distance travelled;
    each segment covers ``[t0, t1]`` of it. Returns the page's path record (as
    :func:`path_scene`'s, ``bound`` ``None``) with ``"segments"`` (``kind``, ``t0``, ``t1``,
    ``certified``, ``bound`` for a reconfiguration, ``label``) and ``"s"`` (the path parameter
    per frame, ``None`` inside a reconfiguration, where the tool is off the path).
    Raises ``ValueError`` for an infeasible plan (nothing is drawn).
    """
    if not plan.feasible:
        raise ValueError(f"the plan is infeasible: {plan.reason}")
    if frames < 2:
        raise ValueError(f"frames must be at least 2, got {frames}")
    W, S = plan.trajectory, plan.trajectory_s
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(W, axis=0), axis=1))]
    u = arc / arc[-1] if arc[-1] > 0 else np.linspace(0, 1, len(W))
    t = np.linspace(0, 1, frames)
    qs = np.stack([np.interp(t, u, W[:, c]) for c in range(6)], axis=1)
    s_t = np.interp(t, u, np.nan_to_num(S, nan=-1.0))
    # inside a reconfiguration (s = nan between its end rows) the tool is off the path
    k = np.clip(np.searchsorted(u, t, side="right") - 1, 0, len(W) - 2)
    off_path = np.isnan(S[k]) | np.isnan(S[k + 1]) | (s_t < 0)
    segments, row = [], 0
    for seg in plan.segments:
        end = row + len(seg.q) - 1
        rec = {"kind": seg.kind, "t0": float(u[row]), "t1": float(u[end]), "certified": bool(seg.certified),
               "branch": list(seg.branch) if isinstance(seg.branch, tuple) else int(seg.branch),
               "label": _segment_label(seg)}
        if seg.kind == "reconfigure":
            rec["bound"] = float(seg.certificate.lower_bound)
            off_path |= (t > u[row]) & (t < u[end])
        segments.append(rec)
        row = end
    colour = _hex_rgb(CLASS_HEX[0])
    add_robot(vis, robot, "path/start", qs[0], colour, 0.22)
    add_robot(vis, robot, "path/end", qs[-1], _hex_rgb(CLASS_HEX[2]), 0.22)
    moving = add_robot(vis, robot, "path/moving", qs[0], colour, 1.0)
    trace = robot.fk(qs)[:, :3, 3]
    vis["path/trace"].set_object(mg.Mesh(tube(trace, 0.012 * robot.reach), mg.MeshLambertMaterial(color=0x222222)))
    nodes, placements = geometry_transforms(moving, qs)
    lo, hi = _bounds(robot, qs[:: max(1, frames // 16)])
    az, el = VIEWS["overlay"]
    return {
        "kind": "plan", "nodes": nodes, "frames": np.round(placements, 6).tolist(), "t": t.tolist(),
        "det_j": [float(v) for v in robot.det_jacobian(qs)], "q": qs.tolist(), "bound": None,
        "s": [None if o else float(v) for o, v in zip(off_path, s_t)], "segments": segments,
        "reason": plan.reason, "certified": bool(plan.certified),
        "camera": {"lo": lo.min(axis=0).tolist(), "hi": hi.max(axis=0).tolist(), "azimuth": az, "elevation": el, "fov": FOV},
    }


def show_plan(robot: Transpressor, plan, frames: int = 160, viewer: meshcat.Visualizer | None = None) -> SolutionView:
    """A page-ready view of a feasible plan (:func:`plan_scene`): its ``page()`` loops the plan
    with the det J plot, the segments on the time axis and their list. ``ValueError`` if infeasible."""
    vis = viewer if viewer is not None else recording_viewer()
    vis.delete()
    data = plan_scene(robot, vis, plan, frames)
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.86, 0.88, 0.91])
    path = plan.tracking.path
    ends = [describe_pose(T) for T in path.poses(np.array([0.0, 1.0]))]
    n_re = sum(seg["kind"] == "reconfigure" for seg in data["segments"])
    meta = {
        "title": f"Transpressor: plan along a tool path, {len(plan.segments)} segments, {n_re} change(s) of solution",
        "design": {"a2": robot.a2, "d4": robot.d4, "a5": robot.a5, "d1": robot.d1},
        "pose": f"{ends[0]} -> {ends[1]}", "count": len(plan.segments), "infinite": False, "method": "plan",
        "layout": "plan", "solutions": [], "classes": [], "camera": data["camera"], "path": data,
    }
    messages = ["plan", f"{plan.reason}; cost {plan.cost:.4f} rad; "
                + ("every step certified" if plan.certified else "some steps sampled, not certified")]
    return SolutionView(vis, [], np.asarray(data["q"]), [], [], [], np.zeros((0, 3)), meta, robot, messages)
