"""The warm step (``transpressor warm``): it fills the kernel cache, and a later process loads
every kernel from it without compiling."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numba
import pytest
from click.testing import CliRunner

from transpressor import _jit, warm
from transpressor.cli import main

ROOT = Path(__file__).resolve().parents[1]

# Warms the cache (CLI), then lists the cached kernels that no step compiled.
_FILL = """
import json, sys
from transpressor.cli import main
from transpressor.warm import cached_kernels
main(["warm"], standalone_mode=False)
kernels = cached_kernels()
print(json.dumps({"kernels": len(kernels), "uncompiled": [d.py_func.__module__ + "." + d.__name__ for d in kernels if not d.signatures]}))
"""

# A fresh process on the warm cache: the first ik() (generic and family pose), then every step again.
_LOAD = """
import json
import numpy as np
from transpressor import Transpressor
from transpressor.poses import paper_pose
from transpressor.warm import cached_kernels, warm
r = Transpressor()
first = [r.ik(r.fk(np.array([0.3, -0.5, 1.0, 0.2, 0.7, -0.4]))).count, r.ik(paper_pose()).count]
misses_first = sum(sum(d.stats.cache_misses.values()) for d in cached_kernels())
report = warm(force=True)
misses = sum(sum(d.stats.cache_misses.values()) for d in cached_kernels())
hits = sum(sum(d.stats.cache_hits.values()) for d in cached_kernels())
print(json.dumps({"first": first, "misses_first": misses_first, "misses": misses, "hits": hits, "compiled": report["compiled"]}))
"""


def _run(script: str, cache: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=1800)
    assert out.returncode == 0, out.stderr[-3000:]
    return out


def _files(cache: Path) -> dict[str, tuple[int, int]]:
    # the marker is rewritten by every warm run; the kernels must not be
    return {str(p.relative_to(cache)): (p.stat().st_size, p.stat().st_mtime_ns) for p in cache.rglob("*") if p.is_file() and p.name != warm.MARKER}


@pytest.mark.slow  # compiles every kernel from scratch: 1-3 minutes on the 2-core machine
def test_warm_fills_an_empty_cache_and_a_fresh_process_only_loads(tmp_path):
    cache = tmp_path / "numba"
    fill = _run(_FILL, cache)
    info = json.loads(fill.stdout.splitlines()[-1])
    assert info["kernels"] > 40 and info["uncompiled"] == [], info  # every cached kernel was reached
    progress = [line for line in fill.stderr.splitlines() if line.startswith("warm: [")]
    assert len(progress) == len(warm._steps()) and progress[-1].startswith(f"warm: [{len(progress)}/{len(progress)}]")
    [subdir] = cache.iterdir()  # the directory keyed by this source version
    assert (subdir / warm.MARKER).is_file() and any(p.suffix == ".nbi" for p in subdir.rglob("*"))
    before = _files(cache)
    load = json.loads(_run(_LOAD, cache).stdout.splitlines()[-1])
    assert load["first"][1] == 16  # the paper's pose: 16 IKS (Sect. 3.4), solved from loaded kernels
    assert load["misses_first"] == 0 and load["misses"] == 0 and load["compiled"] == 0, load
    assert load["hits"] > 10, load
    assert _files(cache) == before  # nothing written: no index or object file added or rewritten


def test_warm_command_help():
    out = CliRunner().invoke(main, ["warm", "--help"])
    assert out.exit_code == 0 and "--force" in out.output and "cache" in out.output


def test_a_marked_cache_is_left_alone_and_a_stale_marker_is_not(tmp_path, monkeypatch):
    monkeypatch.setattr(_jit, "CACHE_DIR", str(tmp_path))

    def must_not_run():
        raise AssertionError("a warm cache ran the steps")

    monkeypatch.setattr(warm, "_steps", must_not_run)
    assert not warm.is_warm()  # no marker
    (tmp_path / warm.MARKER).write_text(json.dumps({"stamp": warm._stamp()}))
    assert warm.is_warm() and warm.warm()["skipped"]
    stale = dict(warm._stamp(), numba="0.0." + numba.__version__)  # written by another numba
    (tmp_path / warm.MARKER).write_text(json.dumps({"stamp": stale}))
    assert not warm.is_warm()
    with pytest.raises(AssertionError, match="ran the steps"):
        warm.warm()
    (tmp_path / warm.MARKER).write_text("{not json")
    assert not warm.is_warm()
