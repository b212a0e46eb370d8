"""The meshcat server this project starts: bound to one interface, ending with its parent.

``meshcat.Visualizer()`` spawns ``meshcat.servers.zmqserver``, whose tornado HTTP/websocket
server listens on every interface (``app.listen(port)`` without an address; meshcat 0.3.2
has no option for it) while it prints a 127.0.0.1 URL, and whose process outlives a parent
that is killed. Here the same server (meshcat's ``ZMQWebSocketBridge``, unpatched) runs in a
child started by :class:`ViewerServer`:

- the HTTP/websocket server listens on ``host`` only (default ``127.0.0.1``); the ZeroMQ
  command socket, which only this process talks to, always on ``127.0.0.1``;
- the child ends with its parent: ``prctl(PR_SET_PDEATHSIG, SIGTERM)`` (Linux, set by the
  child itself, so no ``preexec_fn`` runs between fork and exec) and, everywhere, a watchdog
  that stops it once its parent pid changes (the parent died and it was re-parented);
- requests are checked as the explorer's (:func:`host_allowed`, :func:`_guarded_app`): a
  ``Host`` of this server (DNS rebinding), an ``Origin`` of this server for the websocket,
  and a token for the scene: ``web_url`` ends with ``?token=...`` (a new secret per server);
- the parent stops it with :meth:`ViewerServer.close`, :func:`stop_all` (also at exit), or
  :func:`ending_with_signals`, which turns SIGTERM/SIGHUP into ``SystemExit`` so the
  ``finally`` clauses run, as Ctrl-C does with ``KeyboardInterrupt``.

Run as ``python -m viz.server --host H --parent-pid P``: prints
``zmq_url=...`` and ``web_url=...`` on stdout, then nothing more.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import ipaddress
import re
import os
import signal
import socket
import subprocess
import sys
from typing import Iterator

LOOPBACK = "127.0.0.1"
STOP_TIMEOUT = 5.0  # seconds between SIGTERM and SIGKILL for a server that does not stop
WATCHDOG_MS = 500

_running: set["ViewerServer"] = set()


def is_loopback(host: str) -> bool:
    """``host`` is ``localhost`` or a loopback address (then no other machine can connect)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a host name: it may resolve to any interface


def exposure_warning(host: str) -> str | None:
    """One-line warning when the viewer listens on ``host`` reachable from other machines."""
    if is_loopback(host):
        return None
    return (
        f"warning: the viewer listens on {host}: it is reachable from other machines "
        "(anyone who has the printed URL sees the scene: its token travels in clear over HTTP)"
    )


def check_bindable(host: str) -> None:
    """Raise ``ValueError`` naming ``host`` unless a socket can listen on it here.

    meshcat's port search takes any ``OSError`` for "port in use" and would try 1000 ports
    (each with a name look-up) for an address that is not this machine's.
    """
    if not isinstance(host, str) or not host:
        raise ValueError(f"host must be a non-empty host name or address, got {host!r}")
    try:
        infos = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except OSError as exc:
        raise ValueError(f"host {host!r} does not resolve: {exc}") from None
    err: OSError | None = None
    for family, kind, proto, _name, addr in infos:
        try:
            with socket.socket(family, kind, proto) as s:
                s.bind(addr)
            return
        except OSError as exc:
            err = exc
    raise ValueError(f"cannot listen on host {host!r} on this machine: {err}")


class ViewerServer:
    """A meshcat server in a child process; ``zmq_url`` for ``meshcat.Visualizer``, ``web_url`` for browsers.

    Parameters
    ----------
    host : interface for the HTTP/websocket server (``127.0.0.1`` by default; ``0.0.0.0``
        or ``::`` for every interface). The ZeroMQ socket is always on ``127.0.0.1``.
    """

    def __init__(self, host: str = LOOPBACK) -> None:
        check_bindable(host)
        self.host = host
        args = [sys.executable, "-u", "-m", __name__, "--host", host, "--parent-pid", str(os.getpid())]
        env = dict(os.environ)
        # The child imports this package from where the parent did (a source checkout too).
        here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        env["PYTHONPATH"] = os.pathsep.join(p for p in (here, env.get("PYTHONPATH", "")) if p)
        # Own process group: a Ctrl-C in the terminal reaches the parent only, which then stops
        # the server in order (and prints nothing half-way from the child).
        self.proc = subprocess.Popen(
            args, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, start_new_session=True
        )
        _running.add(self)
        try:
            self.zmq_url = self._read("zmq_url=")
            self.web_url = self._read("web_url=")
        except BaseException:
            self.close()
            raise
        # The child sends nothing more (its stdout and stderr now go to /dev/null): close our ends.
        self.proc.stdout.close()
        self.proc.stderr.close()

    def _read(self, key: str) -> str:
        line = self.proc.stdout.readline().decode("utf-8", "replace").strip()
        if not line.startswith(key):
            err = self.proc.stderr.read().decode("utf-8", "replace").strip() if self.proc.poll() is not None else ""
            raise RuntimeError(f"the meshcat server did not start on host {self.host!r}: {err.splitlines()[-1] if err else line!r}")
        return line[len(key):]

    @property
    def pid(self) -> int:
        return self.proc.pid

    def close(self) -> None:
        """Stop the server (SIGTERM, SIGKILL after :data:`STOP_TIMEOUT`) and reap it; idempotent."""
        _running.discard(self)
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(STOP_TIMEOUT)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        for f in (self.proc.stdout, self.proc.stderr):
            if f is not None and not f.closed:
                f.close()

    def __enter__(self) -> "ViewerServer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def stop_all() -> None:
    """Stop every server started by this process."""
    for server in list(_running):
        server.close()


atexit.register(stop_all)


def _exit_on_signal(signum, _frame):
    raise SystemExit(128 + signum)


@contextlib.contextmanager
def ending_with_signals() -> Iterator[None]:
    """Within: SIGTERM and SIGHUP raise ``SystemExit(128 + signum)`` (SIGINT raises
    ``KeyboardInterrupt`` as usual); on leaving, by any route, every server is stopped."""
    sigs = [signal.SIGTERM] + ([signal.SIGHUP] if hasattr(signal, "SIGHUP") else [])
    old = {s: signal.signal(s, _exit_on_signal) for s in sigs}
    try:
        yield
    finally:
        try:
            stop_all()
        finally:
            for s, h in old.items():
                signal.signal(s, h)


# ----------------------------------------------------------------- the child's side
def _die_with_parent(parent_pid: int) -> None:
    """SIGTERM to this process when its parent dies (Linux); exit now if it already has."""
    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(0)


def host_allowed(header: str, port: int, bound: str) -> bool:
    """Whether a request's ``Host`` header names this server: a loopback name at ``port``
    (``127.0.0.1``, ``localhost``, ``[::1]``), the address it is bound to, or, when bound off
    loopback, any IP address at ``port``. Names are refused: a page whose name an attacker
    rebinds to 127.0.0.1 (DNS rebinding) sends its own name, never an address."""
    header = (header or "").lower()
    name, sep, p = header.rpartition(":")
    if not sep or p != str(port) or (name.count(":") and not name.startswith("[")):
        return False
    if name in ("127.0.0.1", "localhost", "[::1]", f"[{bound}]" if ":" in bound else bound):
        return True
    if is_loopback(bound):
        return False
    try:
        ipaddress.ip_address(name.strip("[]"))
        return True
    except ValueError:
        return False


def _guarded_app(bridge, host: str, token: str):
    """meshcat's application (viewer files at ``/static/``, the scene's websocket at ``/``) with
    the explorer's checks: a ``Host`` of this server (:func:`host_allowed`), an ``Origin`` of
    this server for the websocket, and the token for the websocket (the scene): the page
    ``/static/?token=...`` sets it as a cookie (HttpOnly, SameSite=Strict) that meshcat's
    viewer script sends with its websocket, a script may pass ``?token=`` itself."""
    import hmac
    from urllib.parse import urlsplit

    import tornado.web
    from meshcat.servers.zmqserver import VIEWER_HTML, VIEWER_ROOT, StaticFileHandlerNoCache, WebSocketHandler

    def port_of(handler) -> int:
        return handler.request.connection.stream.socket.getsockname()[1]

    def cookie_name(handler) -> str:
        return f"transpressor-meshcat-{port_of(handler)}"

    def right(value) -> bool:
        return bool(value) and hmac.compare_digest(value.encode(), token.encode())

    class Static(StaticFileHandlerNoCache):
        def prepare(self):
            if not host_allowed(self.request.host, port_of(self), host):
                raise tornado.web.HTTPError(403, "Host not allowed")
            if right(self.get_query_argument("token", None)):
                self.set_cookie(cookie_name(self), token, httponly=True, samesite="Strict", path="/")

    class Page(tornado.web.RequestHandler):
        """meshcat's page, its websocket given the page's own query (``?token=...``): so it
        connects without the cookie too, e.g. in a notebook's iframe of another site."""

        prepare = Static.prepare

        def get(self, _name=None):
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.set_header("Cache-Control", "no-store")
            with open(os.path.join(VIEWER_ROOT, VIEWER_HTML), encoding="utf-8") as f:
                page = f.read()
            self.write(page.replace("viewer.connect();", 'viewer.connect("ws://" + location.host + "/" + location.search);', 1))

    class Scene(WebSocketHandler):
        def prepare(self):
            if not host_allowed(self.request.host, port_of(self), host):
                raise tornado.web.HTTPError(403, "Host not allowed")
            if not (right(self.get_query_argument("token", None)) or right(self.get_cookie(cookie_name(self)))):
                raise tornado.web.HTTPError(403, "no token: open the URL printed with its token")

        def check_origin(self, origin: str) -> bool:  # a page of this server only
            return host_allowed(urlsplit(origin).netloc, port_of(self), host)

    return tornado.web.Application([
        (rf"/static/({re.escape(VIEWER_HTML)})?", Page),
        (r"/static/(.*)", Static, {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML}),
        (r"/", Scene, {"bridge": bridge}),
    ])


def _serve(host: str, parent_pid: int | None) -> None:
    import secrets

    import tornado.ioloop
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    token = secrets.token_urlsafe(32)

    class Bridge(ZMQWebSocketBridge):
        """meshcat's bridge with its HTTP/websocket server bound to ``host``, behind the checks
        of :func:`_guarded_app`."""

        def make_app(self):
            app = _guarded_app(self, host, token)
            listen = app.listen
            # meshcat calls app.listen(port, **ssl_kwargs) while it looks for a free port.
            app.listen = lambda port, **kw: listen(port, address=host, **kw)
            return app

    if parent_pid is not None:
        _die_with_parent(parent_pid)
    # The bridge's own host is the ZeroMQ interface and the host of its URL: loopback. A browser
    # on this machine reaches a wildcard bind there too; a specific address only at itself.
    bridge = Bridge(host=LOOPBACK)
    if host not in ("0.0.0.0", "::"):
        shown = f"[{host}]" if ":" in host else host  # an IPv6 literal in a URL
        bridge.web_url = bridge.web_url.replace(f"//{LOOPBACK}:", f"//{shown}:", 1)
    bridge.web_url += f"?token={token}"  # meshcat answers its "url" command with this too
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    # Nothing more reaches the parent's pipes, which it closes now: meshcat logs every websocket.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    if parent_pid is not None:
        def watchdog():
            if os.getppid() != parent_pid:
                bridge.ioloop.stop()

        tornado.ioloop.PeriodicCallback(watchdog, WATCHDOG_MS).start()
    bridge.run()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default=LOOPBACK, help="interface of the HTTP/websocket server")
    parser.add_argument("--parent-pid", type=int, default=None, help="end when this process ends")
    args = parser.parse_args(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop (SIGTERM)
    _serve(args.host, args.parent_pid)


if __name__ == "__main__":
    main()
