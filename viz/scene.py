"""Browser viewer (meshcat): every IKS of a pose from the real URDF model, the paper's circle
construction (Fig. 3), and animated certified changes of solution.

Each solution is its own Pinocchio ``MeshcatVisualizer`` on one shared ``meshcat.Visualizer``,
under ``ik/sol_07_<configuration name>``, so the meshcat tree shows and hides them one by one.
Colours group solutions by aspect class: class ``k`` owns a quarter of the hue circle and
its members take distinct hues inside it. Known meshcat 0.3.2 pitfalls avoided: no
Pinocchio camera helpers (they call methods that do not exist there) and primitive geometry
only (colours are ignored on ``.dae`` meshes).
"""

from __future__ import annotations

import colorsys
import re
from dataclasses import dataclass, field

import meshcat
import meshcat.geometry as mg
import meshcat.transformations as tf
import numpy as np
import pinocchio as pin
from meshcat.visualizer import ViewerWindow
from pinocchio.visualize import MeshcatVisualizer

from transpressor.paths import find_path, sample_polyline
from transpressor.robot import Transpressor
from transpressor.singularity import aspect_class, class_index

from .server import LOOPBACK, ViewerServer


class _Window(ViewerWindow):
    """meshcat's window on a :class:`~.server.ViewerServer`: it owns the server
    (``server_proc``, as meshcat's own does) and prints no URL (the caller says whether the
    server stays up)."""

    def __init__(self, server: ViewerServer) -> None:
        self.server = server
        self.server_proc = server.proc
        self.zmq_url = server.zmq_url
        self.web_url = server.web_url
        self.connect_zmq()


def start_viewer(host: str = LOOPBACK) -> meshcat.Visualizer:
    """A ``meshcat.Visualizer`` on a new server listening on ``host`` only (default loopback).

    The server is a child process that ends with this one (see :mod:`.server`);
    ``vis.window.server.close()`` stops it earlier.
    """
    return meshcat.Visualizer(window=_Window(ViewerServer(host)))


def solution_colours(class_ids: np.ndarray) -> list[tuple[float, float, float]]:
    """RGB per solution: hue sector by class, distinct hues within a class."""
    out = []
    for i, k in enumerate(class_ids):
        members = np.flatnonzero(class_ids == k)
        rank = int(np.flatnonzero(members == i)[0])
        hue = (int(k) * 0.25 + rank * 0.25 / max(len(members), 1)) % 1.0
        out.append(colorsys.hsv_to_rgb(hue, 0.85, 0.95))
    return out


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_")[:60]


@dataclass
class SolutionView:
    """What :func:`show_solutions` built: the shared viewer, one Pinocchio visualizer per IKS."""

    viewer: meshcat.Visualizer
    visualizers: list[MeshcatVisualizer]
    q: np.ndarray
    names: list[str]
    nodes: list[str]
    colours: list[tuple[float, float, float]]
    offsets: np.ndarray
    messages: list[str] = field(default_factory=list)

    def static_html(self) -> str:
        """Self-contained HTML of the scene (animation included), opens offline."""
        return self.viewer.static_html()


def frame_camera(vis: meshcat.Visualizer, center: np.ndarray, distance: float) -> None:
    """Aim the default camera at ``center`` from ``distance`` (meshcat's own properties only)."""
    vis["/Cameras/default"].set_transform(tf.translation_matrix(center))
    # The camera node lives in a y-up frame: (x, y, z) there is world (x, z, -y).
    vis["/Cameras/default/rotated/<object>"].set_property("position", [0.7 * distance, 0.55 * distance, 0.7 * distance])


def _grid_offsets(n: int, spacing: float) -> np.ndarray:
    cols = int(np.ceil(np.sqrt(max(n, 1))))
    return np.array([[spacing * (i % cols), -spacing * (i // cols), 0.0] for i in range(n)])


def _draw_target(vis, T, scale, prefix):
    vis[f"{prefix}/target"].set_object(mg.triad(scale))
    vis[f"{prefix}/target"].set_transform(T)


def _draw_circle(vis, robot, T, prefix):
    """The circle S of radius a5 about p_E in the x_E y_E plane (paper Fig. 3)."""
    phi = np.linspace(0, 2 * np.pi, 97)
    pts = T[:3, 3][:, None] + robot.a5 * (np.cos(phi) * T[:3, 0][:, None] + np.sin(phi) * T[:3, 1][:, None])
    vis[f"{prefix}/circle_S"].set_object(
        mg.Line(mg.PointsGeometry(pts.astype(np.float32)), mg.LineBasicMaterial(color=0xFF8800, linewidth=3))
    )


def show_solutions(
    robot: Transpressor,
    T: np.ndarray,
    layout: str = "overlay",
    viewer: meshcat.Visualizer | None = None,
    path: tuple[int, int] | None = None,
    opacity: float | None = None,
) -> SolutionView:
    """Show all IKS of pose ``T``; optionally animate the certified path between two of them.

    Parameters
    ----------
    layout : ``"overlay"`` (all at the base, semi-transparent) or ``"grid"`` (side by side,
        the target frame drawn at each copy).
    viewer : a ``meshcat.Visualizer`` to draw into (default: :func:`start_viewer`, a new
        server on 127.0.0.1).
    path : ``(I, J)`` solution indices to animate (meshcat ``Animation``) with the tool's trace.
    """
    if layout not in ("overlay", "grid"):
        raise ValueError(f"layout must be 'overlay' or 'grid', got {layout!r}")
    res = robot.ik(T)
    vis = viewer if viewer is not None else start_viewer()
    vis.delete()
    messages = [f"{res.count} solutions" + (" (a continuous family: none drawn)" if res.infinite else "")]
    models = robot.model()
    scale = robot.a2 + robot.d4 + robot.a5
    n = res.count
    offsets = _grid_offsets(n, 2.4 * scale) if layout == "grid" else np.zeros((n, 3))
    if n == 0 or layout == "overlay":
        _draw_target(vis, T, 0.3 * scale, "target")
        _draw_circle(vis, robot, T, "target")
    idx = class_index(aspect_class(robot, res.q))[0] if n else np.zeros(0, int)
    colours = solution_colours(idx)
    alpha = opacity if opacity is not None else (0.55 if layout == "overlay" else 1.0)
    names = res.config_names or res.names
    visualizers, nodes = [], []
    frames = robot.frames(res.q) if n else np.zeros((0, 7, 4, 4))
    for i in range(n):
        node = f"ik/sol_{i:02d}_{_slug(names[i])}"
        v = MeshcatVisualizer(models.model, models.collision, models.visual)
        v.initViewer(viewer=vis, loadModel=False)
        v.loadViewerModel(rootNodeName=node, visual_color=[*colours[i], alpha])
        off = tf.translation_matrix(offsets[i])
        vis[node].set_transform(off)
        v.display(res.q[i])
        p5 = frames[i, 4, :3, 3]
        vis[f"{node}_p5"].set_object(mg.Sphere(0.03 * scale), mg.MeshLambertMaterial(color=0xFF8800))
        vis[f"{node}_p5"].set_transform(off @ tf.translation_matrix(p5))
        if layout == "grid":
            _draw_target(vis, off @ T, 0.25 * scale, f"{node}_target")
            _draw_circle(vis, robot, off @ T, f"{node}_target")
        visualizers.append(v)
        nodes.append(node)
    if n and layout == "grid":
        lo, hi = offsets.min(axis=0), offsets.max(axis=0)
        frame_camera(vis, (lo + hi) / 2 + [0, 0, 0.3 * scale], 0.72 * np.linalg.norm(hi - lo) + 1.5 * scale)
    else:
        frame_camera(vis, np.array([0.0, 0.0, 0.4 * scale]), 1.9 * scale)
    view = SolutionView(vis, visualizers, res.q, list(names), nodes, colours, offsets, messages)
    if path is not None:
        animate_path(robot, view, *path)
    return view


def animate_path(robot: Transpressor, view: SolutionView, i: int, j: int, frames: int = 90) -> bool:
    """Animate solution ``i`` moving to ``j`` along a certified path; False (and a message) if none."""
    n = len(view.q)
    if not (0 <= i < n and 0 <= j < n) or i == j:
        raise ValueError(f"solution indices must be two different integers in [0, {n - 1}], got {i} and {j}")
    result = find_path(robot, view.q[i], view.q[j])
    if result.status != "certified":
        view.messages.append(f"no certified path between solutions {i} and {j}: {result.reason}")
        return False
    qs = sample_polyline(result.certificate.waypoints, frames)
    v = view.visualizers[i]
    off = tf.translation_matrix(view.offsets[i])
    anim = meshcat.animation.Animation(default_framerate=30)
    gm, gd = v.visual_model, v.visual_data
    for k, q in enumerate(qs):
        pin.forwardKinematics(v.model, v.data, q)
        pin.updateGeometryPlacements(v.model, v.data, gm, gd)
        with anim.at_frame(view.viewer, k) as frame:
            for g, oMg in zip(gm.geometryObjects, gd.oMg):
                frame[v.getViewerNodeName(g, pin.GeometryType.VISUAL)].set_transform(oMg.homogeneous)
    view.viewer.set_animation(anim, play=True, repetitions=0)
    trace = (off @ np.c_[robot.fk(qs)[:, :3, 3], np.ones(len(qs))].T)[:3]
    view.viewer["path/trace"].set_object(
        mg.Line(mg.PointsGeometry(trace.astype(np.float32)), mg.LineBasicMaterial(color=0x000000, linewidth=3))
    )
    bound = result.certificate.lower_bound
    view.messages.append(f"animating solution {i} -> {j}: certified singularity-free, |det J| >= {bound:.3g} ({result.reason})")
    return True
