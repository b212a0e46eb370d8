"""A non-editable ``pip install .`` gives working ``transpressor view`` and ``transpressor explore``:
the top-level ``viz`` package and its web assets are in the installed distribution."""

import os
import shutil
import subprocess
import sys
import sysconfig
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _sources(dst: Path) -> None:
    """The repository's files (tracked or not, without build products) copied to ``dst``, so the
    build leaves nothing in the checkout."""
    ignore = shutil.ignore_patterns(".git", ".venv", "build", "*.egg-info", "__pycache__", "out", "docs", "benchmarks", "*.chunks")
    shutil.copytree(ROOT, dst, ignore=ignore)


def test_non_editable_install_serves_view_and_explore(tmp_path):
    src, venv = tmp_path / "src", tmp_path / "venv"
    _sources(src)
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    r = subprocess.run([py, "-m", "pip", "install", "--no-deps", "--quiet", str(src)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    # The dependencies come from this environment (no download of numpy & co.): a .pth that adds
    # its site directory after the new one, so the installed copy of the package comes first.
    # (Written after the build, which must see only its own isolated setuptools.)
    site = subprocess.run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], capture_output=True, text=True, check=True).stdout.strip()
    Path(site, "parent_env.pth").write_text(f"import site; site.addsitedir({sysconfig.get_paths()['purelib']!r})\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    work = tmp_path / "work"  # not the checkout: nothing importable from the current directory
    work.mkdir()
    probe = (
        "import viz, transpressor, viz.page as p; "
        "print(viz.__file__); print(transpressor.__file__); "
        "print(all((p.STATIC / n).is_file() for n in ('view.html', 'explore.html', 'viewer.js', 'explore.js', 'viewer.css', 'explore.css'))); "
        "print(p.meshcat_js_path().is_file())"
    )
    out = subprocess.run([py, "-c", probe], capture_output=True, text=True, env=env, cwd=work, check=True).stdout.split()
    assert out[0].startswith(site) and out[1].startswith(site), out  # the installed copies, not the checkout
    assert out[2:] == ["True", "True"], out
    exe = venv / "bin" / "transpressor"
    r = subprocess.run([exe, "view", "--no-server", "--html", "v.html"], capture_output=True, text=True, env=env, cwd=work, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    page = (work / "v.html").read_text()
    assert "MeshCat.Viewer" in page and "TV.staticPage" in page
    proc = subprocess.Popen([exe, "explore", "--port", "0", "--no-browser"], stdout=subprocess.PIPE, text=True, env=env, cwd=work)
    try:
        url = proc.stdout.readline().split()[2]  # http://127.0.0.1:PORT/?token=...
        base = url.split("?")[0]
        for path in (url[len(base):], "static/explore.js", "static/viewer.js", "meshcat/main.min.js"):
            with urllib.request.urlopen(base + path, timeout=30) as resp:
                assert resp.status == 200 and len(resp.read()) > 1000, path
    finally:
        proc.terminate()
        proc.wait(10)
