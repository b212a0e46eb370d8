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

Every number is checked by :func:`check_args` before any work is queued (finite, within
:data:`BOUNDS`; unknown parameters refused): one-line ``{"error"}`` with status 400.

Access (as Jupyter and Bokeh do, :func:`access_problem`): requests whose ``Host`` is not this
server's (:func:`allowed_hosts`, DNS rebinding) or whose ``Origin`` is another site get 403,
and so does any request without the token, a ``secrets.token_urlsafe(32)`` made at start-up
and printed in the page's URL ``http://127.0.0.1:PORT/?token=...``. The page receives it in
its HTML and sends it with each API call as the ``X-Transpressor-Token`` header (scripts may
use ``?token=``); opening the page also sets an HttpOnly, SameSite=Strict cookie, which lets
a reload of ``/`` in but is never taken by the API: so no other page (an ``<img src>``, a
form, a page of ``localhost:another-port``) can make the server work.

Work runs in :class:`Lane` s with bounded queues (503 ``busy`` beyond): the pose solve on a
thread of this process, pair searches and plans each in its own child process, which is
killed when the request's client goes away (``on_connection_close``), so a solve never waits
behind a plan and abandoned plans do not pile up.
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
import logging
import threading
import warnings
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache
from html import escape as html_escape

import numpy as np
from scipy.spatial.transform import Rotation

from transpressor.cell import to_world
from transpressor.limits import find_path_within_limits
from transpressor.poses import paper_pose, pose_from_xyz_rpy
from transpressor.robot import Transpressor
from transpressor.validation import bounded_number, index_pair

from .page import STATIC, encode_commands, meshcat_js_path
from .record import commands_of, recording_viewer
from .scene import path_scene, plan_scene, show_solutions
from .server import LOOPBACK, check_bindable, host_allowed

POSE_FIELDS = ("x", "y", "z", "roll", "pitch", "yaw")
DESIGN_FIELDS = ("a2", "d4", "a5", "d1")
END_FIELDS = tuple("end_" + k for k in POSE_FIELDS)
PLAN_SAMPLES = 41  # initial samples of s (refined adaptively): modest, the page waits for it


POSITION_BOUND = 1e6  # m: far beyond any robot; beyond, sums of squares lose all digits
DESIGN_BOUND = 1e6  # lengths: the design itself is checked by the solver's envelope (transpressor.envelope)
ANGLE_BOUND = 1e3  # rad: far beyond any use; larger angles only lose the digits of their 2 pi remainder
BOUNDS = {**{k: (POSITION_BOUND, " m") for k in ("x", "y", "z", "end_x", "end_y", "end_z")},
          **{k: (ANGLE_BOUND, " rad") for k in ("roll", "pitch", "yaw", "end_roll", "end_pitch", "end_yaw")},
          **{k: (DESIGN_BOUND, "") for k in DESIGN_FIELDS}}
FLAGS = ("certify", "full")
PARAMETERS = {  # what each endpoint takes (``token`` aside): anything else is refused
    "solve": POSE_FIELDS + DESIGN_FIELDS,
    "path": POSE_FIELDS + DESIGN_FIELDS + ("i", "j", "full"),
    "plan": POSE_FIELDS + DESIGN_FIELDS + END_FIELDS + ("start", "certify"),
    "default": (),
}


def _number(args: dict, name: str) -> float:
    """The query parameter ``name`` through :func:`transpressor.validation.bounded_number`
    (finite and within :data:`BOUNDS`: ``end_x=1e308`` would overflow into NaN geometry)."""
    raw = args.get(name)
    if raw is None or str(raw).strip() == "":
        raise ValueError(f"{name} is missing")
    try:
        v = float(raw)
    except ValueError:
        raise ValueError(f"{name} must be a number, got {raw!r}") from None
    bound, unit = BOUNDS[name]
    return bounded_number(v, name, bound, unit)


def check_args(endpoint: str, args: dict) -> None:
    """Refuse (``ValueError`` naming the parameter) unknown parameters, numbers that are not
    finite or out of :data:`BOUNDS`, and flags other than ``0``/``1``; before any work is queued."""
    allowed = PARAMETERS[endpoint]
    for k in args:
        if k != "token" and k not in allowed:
            raise ValueError(f"unknown parameter {k!r} for /api/{endpoint} (it takes {', '.join(allowed) or 'none'})")
    for k in allowed:
        if k in BOUNDS:
            _number(args, k)
        elif k in FLAGS and args.get(k, "0") not in ("0", "1"):
            raise ValueError(f"{k} must be 0 or 1, got {args[k]!r}")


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
    i, j = index_pair((i, j), n, "i and j")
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
    for which, T in (("start", T0), ("end", T1)):
        # A pose out of reach (or outside the joint limits) has no IKS: no plan, said at once,
        # instead of tracking into nothing and searching changes of solution at the border.
        sol = robot.ik(T)
        if sol.count == 0 and not sol.infinite:
            why = f"the {which} pose is out of reach: it has no IKS" + (" within the joint limits" if robot.limits is not None else "")
            return {"feasible": False, "reason": why, "summary": why, "certified": False,
                    "steps": "certified" if certify else "sampled"}
    P = plan(robot, LinearMove(T0, T1), start=start, samples=PLAN_SAMPLES, certify=certify)
    out = {"feasible": P.feasible, "reason": P.reason, "summary": P.summary(), "certified": P.certified,
           "steps": "certified" if certify else "sampled"}
    if P.feasible:
        vis = recording_viewer()
        out["path"] = plan_scene(robot, vis, P)
        out["commands"] = encode_commands(commands_of(vis))
    return out


# ----------------------------------------------------------------- access: Host, Origin, token
LOCAL_NAMES = ("127.0.0.1", "localhost", "[::1]")
TOKEN_HEADER = "X-Transpressor-Token"


def allowed_hosts(port: int, host: str = LOOPBACK, extra: tuple[str, ...] = ()) -> frozenset[str]:
    """The ``Host`` header values the server answers (lower case, ``name:port``).

    The loopback names at ``port``, the interface it listens on (unless a wildcard), and
    ``extra``: ``name`` (at ``port``) or ``name:port``. A browser sends the name it resolved as
    ``Host``: a page of ``evil.example`` whose name was rebound to 127.0.0.1 (DNS rebinding)
    sends ``evil.example:port``, which no list holds.
    """
    names = set(LOCAL_NAMES)
    if host not in ("0.0.0.0", "::", ""):
        names.add(f"[{host}]" if ":" in host else host)
    out = {f"{n}:{port}".lower() for n in names}
    for e in extra:
        e = str(e).strip().lower()
        if not e or "/" in e or e.startswith(("http:", "https:")):
            raise ValueError(f"allowed host {e!r} must be a host name or address with an optional :port")
        if e.startswith("["):
            has_port = "]:" in e
        elif e.count(":") > 1:
            raise ValueError(f"allowed host {e!r}: write an IPv6 address in brackets ([::1]:8765)")
        else:
            has_port = ":" in e
        if has_port and not e.rsplit(":", 1)[1].isdigit():
            raise ValueError(f"allowed host {e!r}: the port must be a number")
        out.add(e if has_port else f"{e}:{port}")
    return frozenset(out)


class HostCheck(frozenset):
    """:func:`allowed_hosts`, and, when the server listens off loopback (``bound``), any IP
    address at ``port`` (:func:`viz.server.host_allowed`): a rebound name is never an address."""

    def __new__(cls, names, port: int, bound: str):
        self = super().__new__(cls, names)
        self.port, self.bound = port, bound
        return self

    def __contains__(self, host) -> bool:
        return super().__contains__(host) or host_allowed(host, self.port, self.bound)


def access_problem(headers, query_token: str | None, allowed, token: str, cookie: str | None,
                   page: bool = False, needs_token: bool = True) -> str | None:
    """Why a request is refused (403), or ``None``: its ``Host`` is not in ``allowed``, its
    ``Origin`` is another site, it comes from another site's page (``Sec-Fetch-Site``), or it
    lacks the token. The API takes the token only from the ``X-Transpressor-Token`` header or
    the ``token`` query parameter, never from a cookie, which a browser attaches to any
    request, ``<img src>`` of a page of the same site (``localhost:another-port``) included;
    the page (``page=True``) also takes the cookie set when it was opened with the token.
    ``needs_token=False`` (the favicon): only ``Host`` and ``Origin`` are checked."""
    import hmac

    host = (headers.get("Host") or "").lower()
    if host not in allowed:  # ``allowed``: a set, or a :class:`HostCheck`
        return f"Host {host or '(none)'!r} is not allowed (allowed: {', '.join(sorted(allowed))}; more with --allow-host)"
    origin = headers.get("Origin")
    if origin is not None and origin.lower().removeprefix("http://") not in allowed:
        return f"Origin {origin!r} is not allowed: requests from other sites' pages are refused"
    if not needs_token:
        return None
    site = headers.get("Sec-Fetch-Site")
    if not page and site in ("cross-site", "same-site"):
        return f"a request from another site's page ({site}) is refused"
    # The cookie lets in a reload or a bookmark, not a navigation started by another page (a
    # page of localhost:another-port is same-site and its browser would attach the cookie).
    ambient = cookie if page and site not in ("cross-site", "same-site") else None
    given = [t for t in (headers.get(TOKEN_HEADER), query_token, ambient) if t]
    if not any(hmac.compare_digest(t.encode(), token.encode()) for t in given):
        what = "a wrong token" if given else "no token"
        return (f"{what}: open the URL printed by `transpressor explore` (http://127.0.0.1:PORT/?token=...)"
                if page else f"{what}: API requests need the {TOKEN_HEADER} header or the token query parameter")
    return None


# ----------------------------------------------------------------- work lanes
class Busy(Exception):
    """A lane's queue is full (status 503)."""


class WorkerError(Exception):
    """A job failed in a worker process (a bug, or the process died): status 500."""


class _Worker:
    """A child process (``python -m viz.explore --worker``) running jobs one at a time over a
    socket pair; killing it cancels the job it runs. It ends with its parent (see
    :func:`viz.server._die_with_parent`) and when its socket closes."""

    def __init__(self) -> None:
        import os
        import socket
        import subprocess
        import sys
        from multiprocessing.connection import Connection

        ours, theirs = socket.socketpair()
        env = dict(os.environ)
        here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        env["PYTHONPATH"] = os.pathsep.join(p for p in (here, env.get("PYTHONPATH", "")) if p)
        fd = theirs.fileno()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "viz.explore", "--worker", str(fd), "--parent-pid", str(os.getpid())],
            pass_fds=(fd,), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            env=env, start_new_session=True,
        )
        theirs.close()
        self.conn = Connection(ours.detach())

    @property
    def pid(self) -> int:
        return self.proc.pid

    def call(self, name: str, args: dict, cell):
        """Run job ``name`` (blocking: from a thread); ``("ok", result)``, ``("value", message)``,
        ``("internal", message)`` or ``("gone", message)`` when the process ended."""
        try:
            self.conn.send((name, args, None if cell is None else _init_fields(cell)))
            return self.conn.recv()
        except (EOFError, OSError):
            code = self.proc.wait()
            self.conn.close()
            return ("gone", f"the worker process ended (exit code {code})")

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()


class Lane:
    """A queue of jobs run ``slots`` at a time, at most ``queue`` waiting (then :class:`Busy`).

    ``processes=False``: in this process, on one thread (short jobs: the pose solve).
    ``processes=True``: in child processes (:class:`_Worker`), so that a job whose client went
    away is cancelled for real: :meth:`run` cancelled while the job runs kills its process
    (a spare is started at once); a job still waiting just leaves the queue. Lanes do not
    share threads or processes: a solve never waits behind a plan.
    """

    def __init__(self, name: str, slots: int = 1, queue: int = 4, processes: bool = False) -> None:
        self.name, self.slots, self.queue, self.processes = name, slots, queue, processes
        self.waiting = 0
        self.running = 0
        self.cancelled = 0  # running jobs killed because their client went away
        self.killed_pids: list[int] = []
        self._sem = asyncio.Semaphore(slots)
        self._threads = ThreadPoolExecutor(max_workers=slots, thread_name_prefix=f"explore-{name}")
        self._idle: list[_Worker] = []
        self._busy: set[_Worker] = set()
        self._closed = False

    def start(self, warm=None) -> None:
        """Start the processes ahead of the first job (importing the solver takes seconds);
        in a thread lane, run ``warm()`` first (loading the compiled kernels takes seconds too)."""
        if warm is not None and not self.processes:
            self._threads.submit(warm)
        if self.processes:
            while len(self._idle) + len(self._busy) < self.slots:
                self._idle.append(_Worker())

    @property
    def pids(self) -> list[int]:
        return [w.pid for w in (*self._idle, *self._busy)]

    async def run(self, name: str, fn, args: dict, cell):
        if self.waiting >= self.queue:
            raise Busy(f"busy: {self.waiting} /api/{self.name} requests are already waiting; try again when they are done")
        self.waiting += 1
        try:
            await self._sem.acquire()
        finally:
            self.waiting -= 1
        self.running += 1
        try:
            loop = asyncio.get_running_loop()
            if not self.processes:
                return await loop.run_in_executor(self._threads, fn, args, cell)
            worker = self._idle.pop() if self._idle else _Worker()
            self._busy.add(worker)
            try:
                kind, value = await loop.run_in_executor(self._threads, worker.call, name, args, cell)
            except BaseException as exc:  # asyncio.CancelledError: the client went away; stop its work now
                self._busy.discard(worker)
                if isinstance(exc, asyncio.CancelledError):
                    self.cancelled += 1
                    self.killed_pids = [*self.killed_pids[-99:], worker.pid]
                self._replace(worker)
                raise
            self._busy.discard(worker)
            if kind == "gone":
                self._replace(worker)
                raise WorkerError(value)
            self._idle.append(worker)
            if kind == "value":
                raise ValueError(value)
            if kind == "internal":
                raise WorkerError(value)
            return value
        finally:
            self.running -= 1
            self._sem.release()

    def _replace(self, worker: _Worker) -> None:
        worker.kill()
        if not self._closed:
            self.start()

    def close(self) -> None:
        self._closed = True
        for w in (*self._idle, *self._busy):
            w.kill()
        self._idle.clear()
        self._busy.clear()
        self._threads.shutdown(wait=False, cancel_futures=True)


def _warm(cell: Transpressor | None) -> None:
    """The page's first solve, ahead of the page (errors are the page's to show, not ours)."""
    try:
        solve({k: repr(v) for k, v in default_inputs(cell).items()}, cell)
    except Exception:
        pass


@lru_cache(maxsize=4)
def _cell_cached(key: bytes) -> Transpressor:
    import pickle

    return Transpressor(**pickle.loads(key))


def _cell(**fields) -> Transpressor:
    """The command line's robot in a worker, built once per worker (its caches key on it)."""
    import pickle

    return _cell_cached(pickle.dumps(fields))


JOBS = {"solve": solve, "path": path, "plan": plan_request, "default": lambda args, cell: default_inputs(cell)}


def _init_fields(robot: Transpressor) -> dict:
    """The constructor's arguments of ``robot``. A worker rebuilds the cell with them rather than
    unpickling it: an unpickled robot's arrays lose their read-only flag, a type the compiled
    kernels were not cached for (the first call would compile them for minutes)."""
    return {f.name: getattr(robot, f.name) for f in dataclasses.fields(robot) if f.init}


def _worker_main(fd: int, parent_pid: int) -> None:
    """The child's side of :class:`_Worker`: run jobs until the socket closes."""
    import os
    import signal
    from multiprocessing.connection import Connection

    from .server import _die_with_parent

    _die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C in the terminal: the parent stops us
    conn = Connection(fd)
    while True:
        try:
            name, args, fields = conn.recv()
        except (EOFError, OSError):
            os._exit(0)
        try:
            cell = None if fields is None else _cell(**fields)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the page shows results and errors, not the server's stderr
                out = ("ok", JOBS[name](args, cell))
        except ValueError as exc:
            out = ("value", str(exc))
        except Exception as exc:
            out = ("internal", f"{type(exc).__name__}: {exc}")
        conn.send(out)


# ----------------------------------------------------------------- tornado
def make_app(cell: Transpressor | None = None, token: str = "", allowed: frozenset[str] = frozenset(),
             cookie_name: str = "transpressor-explore", lanes: dict[str, Lane] | None = None):
    """The tornado application; ``cell`` is the command line's robot (see :func:`make_robot`),
    ``token`` the secret every request needs (see :func:`access_problem`), ``allowed`` the
    ``Host`` values answered, ``lanes`` where the endpoints' work runs (:func:`make_lanes`)."""
    import tornado.web

    if not token:
        raise ValueError("the explorer needs a token")
    lanes = lanes if lanes is not None else make_lanes()

    def refuse(handler, reason: str, as_json: bool) -> None:
        handler.set_status(403)
        handler.set_header("Cache-Control", "no-store")
        if as_json:
            handler.set_header("Content-Type", "application/json")
            handler.finish(json.dumps({"error": reason}))
        else:
            handler.set_header("Content-Type", "text/plain; charset=utf-8")
            handler.finish(f"403 Forbidden: {reason}\n")

    class Guarded(tornado.web.RequestHandler):
        """Checks Host, Origin and the token before any handler runs."""

        page = False  # the page may take the token from the cookie
        needs_token = True

        def prepare(self):
            self.set_header("X-Frame-Options", "DENY")  # no framing by another page (clickjacking)
            self.set_header("Content-Security-Policy", "frame-ancestors 'none'")
            self.set_header("X-Content-Type-Options", "nosniff")
            why = access_problem(self.request.headers, self.get_query_argument("token", None), allowed, token,
                                 self.get_cookie(cookie_name), self.page, self.needs_token)
            if why is not None:
                refuse(self, why, as_json=not self.page and self.needs_token)

    class Api(Guarded):
        endpoint = ""
        lane = ""

        async def get(self):
            args = {k: self.get_argument(k) for k in self.request.arguments}
            self._task = None
            try:
                check_args(self.endpoint, args)
                args.pop("token", None)
                self._task = asyncio.ensure_future(lanes[self.lane].run(self.endpoint, JOBS[self.endpoint], args, cell))
                result = await self._task
            except asyncio.CancelledError:
                return  # the client went away (on_connection_close): nobody to answer
            except ValueError as exc:
                self.set_status(400)
                result = {"error": str(exc)}
            except Busy as exc:
                self.set_status(503)
                result = {"error": str(exc)}
            except WorkerError as exc:  # a bug in a worker: its type and message are already in the text
                self.set_status(500)
                result = {"error": f"internal error: {exc}"}
            except Exception as exc:  # a bug must not take the server down: report it on the page
                self.set_status(500)
                result = {"error": f"internal error: {type(exc).__name__}: {exc}"}
            self.set_header("Content-Type", "application/json")
            self.set_header("Cache-Control", "no-store")
            self.finish(json.dumps(result, allow_nan=False))

        def on_connection_close(self):
            task = getattr(self, "_task", None)
            if task is not None and not task.done():
                task.cancel()

    def api(endpoint: str, lane: str):
        return type(f"Api_{endpoint}", (Api,), {"endpoint": endpoint, "lane": lane})

    class Page(Guarded):
        page = True

        def get(self):
            # The cookie lets a reload of / (without ?token) in; SameSite=Strict and HttpOnly:
            # other sites' requests do not carry it, and scripts cannot read it.
            self.set_cookie(cookie_name, token, httponly=True, samesite="Strict", path="/")
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.set_header("Cache-Control", "no-store")
            meta = f'<meta name="transpressor-token" content="{html_escape(token)}">'
            page = (STATIC / "explore.html").read_text(encoding="utf-8").replace("<head>", "<head>\n" + meta, 1)
            self.write(page)

    class NoIcon(Guarded):
        needs_token = False

        def get(self):
            self.set_status(204)  # no favicon: an empty answer, not a 404 in the console

    class Static(tornado.web.StaticFileHandler):
        """Our scripts and meshcat's: no secret in them, but only under an allowed Host."""

        def prepare(self):
            host = (self.request.headers.get("Host") or "").lower()
            if host not in allowed:
                refuse(self, f"Host {host or '(none)'!r} is not allowed", as_json=False)

    static_dir = str(STATIC)
    meshcat_dir = str(meshcat_js_path().parent)
    def log(handler) -> None:
        # Refusals and errors only, and never the query: it may hold the token.
        status = handler.get_status()
        if status >= 400:
            logging.getLogger("tornado.access").warning(
                "%d %s %s (%s)", status, handler.request.method, handler.request.path, handler.request.remote_ip)

    app = tornado.web.Application([
        (r"/", Page),
        (r"/api/solve", api("solve", "solve")),
        (r"/api/path", api("path", "path")),
        (r"/api/plan", api("plan", "plan")),
        (r"/api/default", api("default", "solve")),
        (r"/favicon.ico", NoIcon),
        (r"/meshcat/(main\.min\.js)", Static, {"path": meshcat_dir}),
        (r"/static/(.*)", Static, {"path": static_dir}),
    ], log_function=log)
    app.lanes = lanes
    return app


def make_lanes(path_queue: int = 8, plan_queue: int = 4) -> dict[str, Lane]:
    """The explorer's lanes: ``solve`` (the pose solve and the defaults, in this process),
    ``path`` (pair searches and path playbacks) and ``plan``, each in its own child process,
    cancelled when their client goes away; at most ``*_queue`` requests wait in each."""
    return {"solve": Lane("solve", 1, 16), "path": Lane("path", 1, path_queue, processes=True),
            "plan": Lane("plan", 1, plan_queue, processes=True)}


class ExplorerServer:
    """The explorer's HTTP server in a background thread (own event loop), on ``host`` only.

    ``port=0`` picks a free port. ``token``: the secret of every request (by default a new
    ``secrets.token_urlsafe(32)``); ``url`` is the page's address with it
    (``http://127.0.0.1:PORT/?token=...``), ``base_url`` the address without it.
    ``allow_hosts``: more ``Host`` values to answer than the loopback names (see
    :func:`allowed_hosts`). ``close()`` stops it and its worker processes.
    """

    def __init__(self, host: str = LOOPBACK, port: int = 0, cell: Transpressor | None = None,
                 token: str | None = None, allow_hosts: tuple[str, ...] = ()) -> None:
        import secrets

        check_bindable(host)
        self.host = host
        self.token = token or secrets.token_urlsafe(32)
        ready = threading.Event()
        self._error: BaseException | None = None
        allow_hosts = tuple(allow_hosts)
        allowed_hosts(1, host, allow_hosts)  # a bad --allow-host fails here, before listening

        def run():
            import tornado.httpserver
            import tornado.netutil

            self.loop = asyncio.new_event_loop()
            asyncio.set_event_loop(self.loop)
            try:
                sockets = tornado.netutil.bind_sockets(port, address=host)
                self.port = sockets[0].getsockname()[1]
                self.allowed = HostCheck(allowed_hosts(self.port, host, allow_hosts), self.port, host)

                async def setup():  # the lanes' semaphores belong to this loop
                    self.lanes = make_lanes()
                    for lane in self.lanes.values():
                        lane.start(warm=lambda: _warm(cell))
                    return make_app(cell, self.token, self.allowed, f"transpressor-explore-{self.port}", self.lanes)

                self.app = self.loop.run_until_complete(setup())
                self.server = tornado.httpserver.HTTPServer(self.app)
                self.server.add_sockets(sockets)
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
        if host in ("0.0.0.0", "::"):
            shown = LOOPBACK
        self.base_url = f"http://{shown}:{self.port}/"
        self.url = f"{self.base_url}?token={self.token}"

    def close(self) -> None:
        if self.thread.is_alive():
            self.loop.call_soon_threadsafe(self.server.stop)
            self.loop.call_soon_threadsafe(self.loop.stop)
            self.thread.join(5)
        for lane in getattr(self, "lanes", {}).values():
            lane.close()

    def __enter__(self) -> "ExplorerServer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def main(argv: list[str] | None = None) -> None:
    """``python -m viz.explore --worker FD --parent-pid P``: a worker process of :class:`Lane`."""
    import argparse

    parser = argparse.ArgumentParser(description="a worker process of the explorer (started by it)")
    parser.add_argument("--worker", type=int, required=True, help="file descriptor of the job socket")
    parser.add_argument("--parent-pid", type=int, required=True, help="end when this process ends")
    a = parser.parse_args(argv)
    _worker_main(a.worker, a.parent_pid)


if __name__ == "__main__":
    main()
