"""Self-contained HTML pages of a scene: meshcat's viewer script and ours inlined, the scene's
commands and metadata embedded, no network access needed (the page opens offline).

Web assets: ``viz/static/`` (ours, shipped as package data) and meshcat's own viewer
``meshcat/viewer/dist/main.min.js`` from the installed meshcat (no CDN, no copy here).
"""

from __future__ import annotations

import base64
import html
import json
from importlib import resources
from pathlib import Path

import meshcat

from .record import commands_of

STATIC = resources.files("viz") / "static"


def meshcat_js_path() -> Path:
    """meshcat's viewer script, as installed with meshcat-python."""
    return Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"


def asset(name: str) -> str:
    """Text of ``viz/static/<name>``."""
    return (STATIC / name).read_text(encoding="utf-8")


def _script(text: str) -> str:
    return "<script>" + text.replace("</script", "<\\/script") + "</script>"


def encode_commands(commands: list[bytes]) -> list[str]:
    """The recorded msgpack blobs as base64 strings (the page decodes them for meshcat)."""
    return [base64.b64encode(c).decode("ascii") for c in commands]


def static_page(view) -> str:
    """The page of a :class:`~.scene.SolutionView`: the 3D scene with header, legend, labels,
    and, with a path, its looping playback and det J readout."""
    data = {"meta": view.meta, "commands": encode_commands(commands_of(view.viewer)), "messages": view.messages}
    blob = json.dumps(data, allow_nan=False).replace("</", "<\\/")
    return (
        asset("view.html")
        .replace("{{title}}", html.escape(view.meta["title"]))
        .replace("{{style}}", "<style>" + asset("viewer.css") + "</style>")
        .replace("{{meshcat}}", _script(meshcat_js_path().read_text(encoding="utf-8")))
        .replace("{{viewer}}", _script(asset("viewer.js")))
        .replace("{{data}}", f'<script id="scene-data" type="application/json">{blob}</script>')
    )
