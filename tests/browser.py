"""Headless Chromium screenshots for the viewer tests (Debian's chromium, software WebGL)."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

FLAGS = [
    "--headless=new",
    "--no-sandbox",  # required as root
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--window-size=800,600",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing; .ci/run installs it with apt-get")
        pytest.skip("chromium not installed (apt-get install -y chromium)")
    return exe


def screenshot(url: str, out: Path, budget_ms: int = 5000) -> np.ndarray:
    """Screenshot of ``url`` after ``budget_ms`` of virtual time, as an (H, W, 3) float array."""
    import matplotlib.image as mpimg

    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [chromium(), *FLAGS, f"--user-data-dir={profile}", f"--virtual-time-budget={budget_ms}", f"--screenshot={out}", url],
            check=True,
            capture_output=True,
            timeout=120,
        )
    return mpimg.imread(out)[..., :3]


def hue_present(img: np.ndarray, changed: np.ndarray, rgb, tol: float = 0.02, min_pixels: int = 12) -> bool:
    """Whether enough changed pixels carry the hue of ``rgb`` (shading changes value, not hue)."""
    import colorsys

    from matplotlib.colors import rgb_to_hsv

    hsv = rgb_to_hsv(np.clip(img, 0, 1))
    h0 = colorsys.rgb_to_hsv(*rgb)[0]
    dh = np.abs((hsv[..., 0] - h0 + 0.5) % 1.0 - 0.5)
    hit = changed & (dh < tol) & (hsv[..., 1] > 0.45) & (hsv[..., 2] > 0.15)
    return int(hit.sum()) >= min_pixels



def live_screenshots(url: str, out_dir: Path, steps, wait_ms: int = 2500) -> list[np.ndarray]:
    """Screenshots of a live page (one with a websocket, where ``--virtual-time-budget`` may
    never run out) through Playwright on the same chromium: for each callable in ``steps``,
    call it, reload the page, wait ``wait_ms`` of real time and take a shot."""
    import matplotlib.image as mpimg
    from playwright.sync_api import sync_playwright

    shots = []
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(), args=["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
        page = b.new_page(viewport={"width": 800, "height": 600})
        for k, step in enumerate(steps):
            step()
            page.goto(url)
            page.wait_for_timeout(wait_ms)
            page.screenshot(path=out_dir / f"live_{k}.png")
            shots.append(mpimg.imread(out_dir / f"live_{k}.png")[..., :3])
        b.close()
    return shots
