"""The interactive explorer: a local tornado server with one page around meshcat's viewer.

The page (``viz/static/explore.html``) embeds meshcat's own viewer script and asks this server
for scenes over a small JSON API; the 3D commands are the ones meshcat-python would send a
meshcat server (recorded by :mod:`.record`), so meshcat stays the renderer.

API (``GET``, query parameters; errors are ``{"error": message}`` with status 400):

- ``/api/solve?x&y&z&roll&pitch&yaw&a2&d4&a5&d1``: all IKS of the pose ``pose_from_xyz_rpy``
  of the design: ``{"meta"`` (solutions with names, classes, det J, residuals; see
  :func:`viz.scene.show_solutions`), ``"commands"`` (base64 meshcat commands), ``"pairs"``
  (``n x n``: ``{"status", "reason"}``, the cross-class pairs already ``"impossible"``, the
  same-class ones ``"pending"``)``}``.
- ``/api/path?...&i&j[&full=1]``: the verdict of :func:`transpressor.paths.find_path` on the
  pair, ``{"status", "reason", "bound"}``, and with ``full=1`` and a certified path the
  playback (``"path"``: joint trajectory ``q``, ``det_j(t)``, the moving robot's placements)
  and its scene ``"commands"``.
- ``/api/plan?...&end_x&end_y&end_z&end_roll&end_pitch&end_yaw&start[&certify=1]``: the
  :func:`transpressor.motion.plan` of the linear move from the pose to the end pose, from IKS
  ``start`` (an index into ``/api/solve``'s solutions) or ``start=any``; tracking with
  ``PLAN_SAMPLES`` samples, the steps certified only with ``certify=1`` (else sampled; a
  reconfiguration is always certified). ``{"feasible", "reason", "summary", "certified"}`` and,
  when feasible, the playback (``"path"``, :func:`viz.scene.plan_scene`) and its ``"commands"``.
- ``/api/default``: the paper's pose and design as input values.

All computing runs on one worker thread, so the server answers while a path is searched and
the solver's state is never shared between threads.
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
import math
import threading
import warnings
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

from transpressor.cell import to_world
from transpressor.limits import find_path_within_limits
from transpressor.poses import paper_pose, pose_from_xyz_rpy
from transpressor.robot import Transpressor

from .page import STATIC, encode_commands, meshcat_js_path
from .record import commands_of, recording_viewer
from .scene import path_scene, plan_scene, show_solutions
from .server import LOOPBACK, check_bindable

POSE_FIELDS = ("x", "y", "z", "roll", "pitch", "yaw")
DESIGN_FIELDS = ("a2", "d4", "a5", "d1")
END_FIELDS = tuple("end_" + k for k in POSE_FIELDS)
PLAN_SAMPLES = 41  # initial samples of s (refined adaptively): modest, the page waits for it


def _number(args: dict, name: str) -> float:
    raw = args.get(name)
    if raw is None or str(raw).strip() == "":
        raise ValueError(f"{name} is missing")
    try:
        v = float(raw)
    except ValueError:
        raise ValueError(f"{name} must be a number, got {raw!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {raw!r}")
    return v


def make_robot(args: dict, cell: Transpressor | None = None) -> Transpressor:
    """The design from the request (``a2, d4, a5, d1``): the one place the explorer builds robots.

    ``cell``: the robot given on the command line (``--urdf``, ``--tool``, ``--base``); its tool,
    base, limits and joint map are kept and the page's design fields replace its lengths.
    """
    design = {k: _number(args, k) for k in DESIGN_FIELDS}
    if cell is None:
        return Transpressor(**design)
    if design == dict(zip(DESIGN_FIELDS, cell.params)):
        return cell
    return dataclasses.replace(cell, **design)


def make_pose(args: dict) -> np.ndarray:
    """The target from the request: position ``x, y, z`` and roll-pitch-yaw (rad, ``Rz Ry Rx``)."""
    v = [_number(args, k) for k in POSE_FIELDS]
    return pose_from_xyz_rpy(v[:3], v[3:])


def default_inputs(cell: Transpressor | None = None) -> dict:
    """The paper's pose (Eq. 1 at ``p_Ez = sqrt(5)``) and design as input values (with a
    ``cell``: its design, and the TCP pose whose flange pose is the paper's)."""
    robot = cell or Transpressor()
    T = paper_pose()
    if cell is not None:
        T = to_world(cell, T)
    with warnings.catch_warnings():  # R = Ry(pi/2): pitch pi/2 is the gimbal lock, roll and yaw 0 represent it
        warnings.simplefilter("ignore", UserWarning)
        rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")
    values = [*T[:3, 3], *rpy, *robot.params]
    return dict(zip(POSE_FIELDS + DESIGN_FIELDS, [float(v) + 0.0 for v in values]))  # + 0.0: no "-0" in the inputs


@lru_cache(maxsize=8)
def _solved(robot: Transpressor, pose_key: tuple):
    T = np.array(pose_key).reshape(4, 4)
    return show_solutions(robot, T, layout="overlay", viewer=recording_viewer())


@lru_cache(maxsize=512)
def _verdict(robot: Transpressor, pose_key: tuple, i: int, j: int):
    """find_path's verdict on the pair, in the robot's joint values, inside the joint limits."""
    view = _solved(robot, pose_key)
    result, _waypoints, inside = find_path_within_limits(robot, view.q[i], view.q[j])
    if result.status == "certified" and not inside:
        return dataclasses.replace(result, status="outside_limits", reason="the certified path leaves the joint limits")
    return result


def _key(T: np.ndarray) -> tuple:
    return tuple(float(v) for v in np.asarray(T).ravel())


def solve(args: dict, cell: Transpressor | None = None) -> dict:
    """``/api/solve``: the scene and table data of all IKS of the requested pose and design."""
    robot, T = make_robot(args, cell), make_pose(args)
    view = _solved(robot, _key(T))
    n = len(view.q)
    classes = [s["class"] for s in view.meta["solutions"]]
    pairs = [[None] * n for _ in range(n)]
    for i in range(n):
        for j in range(n):
            if i != j:
                if classes[i] == classes[j]:
                    pairs[i][j] = {"status": "pending", "reason": "same class: searching for a certified path"}
                else:  # find_path proves these at once: a factor of det J has opposite signs at the ends
                    r = _verdict(robot, _key(T), min(i, j), max(i, j))
                    pairs[i][j] = {"status": r.status, "reason": r.reason}
    return {"meta": view.meta, "commands": encode_commands(commands_of(view.viewer)), "pairs": pairs,
            "messages": view.messages}


def path(args: dict, cell: Transpressor | None = None) -> dict:
    """``/api/path``: the verdict on the pair ``i, j`` and, with ``full``, its playback."""
    robot, T = make_robot(args, cell), make_pose(args)
    view = _solved(robot, _key(T))
    n = len(view.q)
    try:
        i, j = int(args.get("i", "")), int(args.get("j", ""))
    except ValueError:
        raise ValueError(f"i and j must be solution indices, got {args.get('i')!r} and {args.get('j')!r}") from None
    if not (0 <= i < n and 0 <= j < n) or i == j:
        raise ValueError(f"i and j must be two different indices in [0, {n - 1}], got {i} and {j}")
    r = _verdict(robot, _key(T), i, j)  # in the order asked: the playback is this very path
    out = {"i": i, "j": j, "status": r.status, "reason": r.reason,
           "bound": None if r.certificate is None else float(r.certificate.lower_bound)}
    if r.status == "certified" and args.get("full") == "1":
        vis = recording_viewer()
        # the verdict's own path (its certificate is about the waypoints in joint values, a joint map or not)
        _, data = path_scene(robot, vis, view.q, i, j, view.colours, result=r)
        out["path"] = data
        out["commands"] = encode_commands(commands_of(vis))
    return out


def plan_request(args: dict, cell: Transpressor | None = None) -> dict:
    """``/api/plan``: the plan of the linear move from the pose to the end pose, and its playback."""
    from transpressor.motion import LinearMove, plan

    robot, T0 = make_robot(args, cell), make_pose(args)
    v = [_number(args, k) for k in END_FIELDS]
    T1 = pose_from_xyz_rpy(v[:3], v[3:])
    raw = str(args.get("start", "any")).strip()
    if raw == "any":
        start = "any"
    else:
        view = _solved(robot, _key(T0))
        try:
            i = int(raw)
        except ValueError:
            raise ValueError(f"start must be 'any' or a solution index, got {raw!r}") from None
        if not 0 <= i < len(view.q):
            raise ValueError(f"start must be 'any' or a solution index in [0, {len(view.q) - 1}], got {i}")
        start = view.q[i]
    certify = args.get("certify") == "1"
    P = plan(robot, LinearMove(T0, T1), start=start, samples=PLAN_SAMPLES, certify=certify)
    out = {"feasible": P.feasible, "reason": P.reason, "summary": P.summary(), "certified": P.certified,
           "steps": "certified" if certify else "sampled"}
    if P.feasible:
        vis = recording_viewer()
        out["path"] = plan_scene(robot, vis, P)
        out["commands"] = encode_commands(commands_of(vis))
    return out


# ----------------------------------------------------------------- tornado
def make_app(cell: Transpressor | None = None):
    """The tornado application; ``cell`` is the command line's robot (see :func:`make_robot`)."""
    import tornado.web

    executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="explore")

    class Api(tornado.web.RequestHandler):
        fn = None

        async def get(self):
            args = {k: self.get_argument(k) for k in self.request.arguments}
            try:
                result = await asyncio.get_running_loop().run_in_executor(executor, type(self).fn, args, cell)
            except ValueError as exc:
                self.set_status(400)
                result = {"error": str(exc)}
            except Exception as exc:  # a bug must not take the server down: report it on the page
                self.set_status(500)
                result = {"error": f"internal error: {type(exc).__name__}: {exc}"}
            self.set_header("Content-Type", "application/json")
            self.set_header("Cache-Control", "no-store")
            self.write(json.dumps(result, allow_nan=False))

    class Solve(Api):
        fn = staticmethod(solve)

    class Path(Api):
        fn = staticmethod(path)

    class Plan(Api):
        fn = staticmethod(plan_request)

    class Default(tornado.web.RequestHandler):
        def get(self):
            self.write(default_inputs(cell))

    class Page(tornado.web.RequestHandler):
        def get(self):
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.write((STATIC / "explore.html").read_text(encoding="utf-8"))

    class NoIcon(tornado.web.RequestHandler):
        def get(self):
            self.set_status(204)  # no favicon: an empty answer, not a 404 in the console

    static_dir = str(STATIC)
    meshcat_dir = str(meshcat_js_path().parent)
    return tornado.web.Application([
        (r"/", Page),
        (r"/api/solve", Solve),
        (r"/api/path", Path),
        (r"/api/plan", Plan),
        (r"/api/default", Default),
        (r"/favicon.ico", NoIcon),
        (r"/meshcat/(main\.min\.js)", tornado.web.StaticFileHandler, {"path": meshcat_dir}),
        (r"/static/(.*)", tornado.web.StaticFileHandler, {"path": static_dir}),
    ])


class ExplorerServer:
    """The explorer's HTTP server in a background thread (own event loop), on ``host`` only.

    ``port=0`` picks a free port; ``url`` is where the page is. ``close()`` stops it.
    """

    def __init__(self, host: str = LOOPBACK, port: int = 0, cell: Transpressor | None = None) -> None:
        check_bindable(host)
        self.host = host
        ready = threading.Event()
        self._error: BaseException | None = None

        def run():
            import tornado.httpserver
            import tornado.netutil

            self.loop = asyncio.new_event_loop()
            asyncio.set_event_loop(self.loop)
            try:
                sockets = tornado.netutil.bind_sockets(port, address=host)
                self.server = tornado.httpserver.HTTPServer(make_app(cell))
                self.server.add_sockets(sockets)
                self.port = sockets[0].getsockname()[1]
            except BaseException as exc:
                self._error = exc
                ready.set()
                return
            ready.set()
            self.loop.run_forever()

        self.thread = threading.Thread(target=run, name="explore-http", daemon=True)
        self.thread.start()
        ready.wait()
        if self._error is not None:
            raise ValueError(f"cannot listen on {host}:{port}: {self._error}")
        shown = f"[{host}]" if ":" in host else host
        self.url = f"http://{shown}:{self.port}/"

    def close(self) -> None:
        if self.thread.is_alive():
            self.loop.call_soon_threadsafe(self.server.stop)
            self.loop.call_soon_threadsafe(self.loop.stop)
            self.thread.join(5)

    def __enter__(self) -> "ExplorerServer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
