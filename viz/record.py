"""A meshcat window that records the scene commands it is sent, with or without a server.

meshcat-python talks to its server over ZeroMQ; the browser receives the same commands as
msgpack blobs (``viewer.handle_command_bytearray`` in meshcat's JS). Recording those blobs
lets this package write a self-contained page (:mod:`.page`) or feed the explorer's embedded
viewer (:mod:`.explore`) without any meshcat server, and still drive a live server when one
is wanted (:func:`start_viewer`).
"""

from __future__ import annotations

import meshcat
import umsgpack
from meshcat.visualizer import ViewerWindow

from .server import LOOPBACK, ViewerServer


class RecordingWindow(ViewerWindow):
    """meshcat's window, recording every command (``commands``: msgpack blobs in order).

    Parameters
    ----------
    server : a running :class:`~.server.ViewerServer` to forward the commands to, or
        ``None`` (record only). The window owns the server (``server_proc``, as meshcat's
        own window does) and prints no URL: the caller says whether the server stays up.
    """

    def __init__(self, server: ViewerServer | None = None) -> None:
        self.server = server
        self.commands: list[bytes] = []
        self.server_proc = server.proc if server else None
        self.zmq_url = server.zmq_url if server else None
        self.web_url = server.web_url if server else None
        if server is not None:
            self.connect_zmq()

    def send(self, command) -> None:
        data = command.lower()
        if data["type"] == "delete" and data["path"] == "/meshcat":
            self.commands.clear()  # the whole scene is gone: what came before no longer matters
        self.commands.append(umsgpack.packb(data))
        if self.server is not None:
            super().send(command)

    def take(self) -> list[bytes]:
        """The commands recorded so far, and start a new record."""
        out, self.commands = self.commands, []
        return out

    def get_scene(self) -> str:
        if self.server is None:
            raise RuntimeError("no meshcat server behind this viewer: use viz.page for a static page")
        return super().get_scene()


def recording_viewer() -> meshcat.Visualizer:
    """A ``meshcat.Visualizer`` that only records (no server, no socket)."""
    return meshcat.Visualizer(window=RecordingWindow())


def start_viewer(host: str = LOOPBACK) -> meshcat.Visualizer:
    """A recording ``meshcat.Visualizer`` on a new meshcat server listening on ``host`` only.

    The server is a child process that ends with this one (see :mod:`.server`);
    ``vis.window.server.close()`` stops it earlier.
    """
    return meshcat.Visualizer(window=RecordingWindow(ViewerServer(host)))


def commands_of(vis: meshcat.Visualizer) -> list[bytes]:
    """The commands recorded by ``vis`` (a viewer from this module)."""
    window = vis.window
    if not isinstance(window, RecordingWindow):
        raise ValueError("viewer must come from viz.record (recording_viewer or start_viewer)")
    return list(window.commands)
