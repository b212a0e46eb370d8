"""Design sweeps: per-design figures against direct computations, a 20 x 20 sweep on a
2-worker LocalCluster identical to the in-process run, resume, heat maps and CLI."""

import numpy as np
import pytest
from click.testing import CliRunner

from transpressor import Transpressor
from transpressor.chunked import Engine
from transpressor.cli import main
from transpressor.conditions import check
from transpressor.sweep import SweepSpec, design_poses, design_sweep, plot_sweep, unit_sample

SMALL = SweepSpec(a2_over_d4=(1.05, 4.0, 20), a5_over_d4=(0.02, 1.5, 20), poses=25, seed=1)


@pytest.fixture(scope="module")
def small_sweep():
    return design_sweep(SMALL, progress=False)


def test_unit_sample_is_uniform_in_ball_and_so3():
    p, R = unit_sample(20000, 0)
    r = np.linalg.norm(p, axis=1)
    assert r.max() <= 1 and abs(np.mean(r**3) - 0.5) < 0.02  # r^3 ~ U(0, 1)
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1)
    assert np.abs(R.mean(axis=0)).max() < 0.02  # Haar: E[R] = 0
    p2, R2 = unit_sample(20000, 0)
    assert np.array_equal(p, p2) and np.array_equal(R, R2)


def test_per_design_figures_match_direct_computation(small_sweep):
    res = small_sweep
    unit = unit_sample(SMALL.poses, SMALL.seed)
    for i, j in [(0, 0), (5, 9), (19, 19), (3, 14)]:
        robot = Transpressor(a2=float(res.a2_over_d4[j]), d4=1.0, a5=float(res.a5_over_d4[i]))
        counts = np.array([len(r.q) for r in robot.ik_batch(design_poses(robot, unit))])
        assert res.max_count[i, j] == counts.max()
        assert res.hist[i, j, :5].tolist() == [int((counts == k).sum()) for k in (0, 4, 8, 12, 16)]
        reach = (counts > 0).sum()
        assert res.frac16[i, j] == pytest.approx((counts == 16).sum() / max(reach, 1))
        rep = check(robot)
        assert (res.right_angle[i, j], res.certified[i, j]) == (rep.triangles, rep.certified)


def test_paper_design_region_is_certified(small_sweep):
    res = small_sweep
    assert res.certified.any() and not res.certified.all()
    assert not (res.certified & ~res.right_angle).any()  # certified only where the pose exists
    j = np.argmin(abs(res.a2_over_d4 - 1.5))
    i = np.argmin(abs(res.a5_over_d4 - 0.25))
    assert res.right_angle[i, j]


def test_sweep_20x20_on_a_2_worker_local_cluster_is_bit_identical(small_sweep, dask_scheduler):
    on_cluster = design_sweep(SMALL, engine=Engine(scheduler=dask_scheduler), progress=False, designs_per_chunk=17)
    for name in ("hist", "max_count", "right_angle", "certified"):
        a, b = getattr(small_sweep, name), getattr(on_cluster, name)
        assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert small_sweep.max_count.shape == (20, 20)


def test_sweep_resumes_from_its_store(tmp_path, small_sweep):
    spec = SweepSpec(a2_over_d4=(1.05, 4.0, 20), a5_over_d4=(0.02, 1.5, 20), poses=25, seed=1)
    store = tmp_path / "store"
    first = design_sweep(spec, store=store, designs_per_chunk=50, progress=False)
    files = sorted(store.glob("chunk_*.npz"))
    assert len(files) == 8
    for f in files[::3]:
        f.unlink()
    again = design_sweep(spec, store=store, designs_per_chunk=50, progress=False)
    assert np.array_equal(again.hist, first.hist) and np.array_equal(again.hist, small_sweep.hist)


def test_heat_maps_and_data(tmp_path, small_sweep):
    plot_sweep(small_sweep, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 10_000
    small_sweep.save(tmp_path / "s.npz")
    with np.load(tmp_path / "s.npz") as z:
        assert z["max_count"].shape == (20, 20) and np.array_equal(z["certified"], small_sweep.certified)


def test_spec_validation():
    with pytest.raises(ValueError, match="a2/d4"):
        SweepSpec(a2_over_d4=(0.0, 1.0, 3))
    with pytest.raises(ValueError, match="a5/d4"):
        SweepSpec(a5_over_d4=(0.5, float("inf"), 3))  # would make NaN designs (and no job identity)
    with pytest.raises(ValueError, match="poses"):
        SweepSpec(poses=0)


def test_cli_sweep_resume_and_mismatch(tmp_path):
    out = tmp_path / "sw.png"
    args = ["sweep", "--grid", "4", "--poses", "10", "-o", str(out), "--keep-chunks"]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 0, r.output
    assert "16 designs x 10 poses" in r.output and out.exists() and out.with_suffix(".npz").exists()
    first = np.load(out.with_suffix(".npz"))["hist"]
    store = tmp_path / "sw.chunks"
    assert store.is_dir()
    r = CliRunner().invoke(main, ["sweep", "--grid", "4", "--poses", "11", "-o", str(out)])
    assert r.exit_code != 0 and "different job" in r.output  # refused, not mixed
    next(store.glob("chunk_*.npz")).unlink()
    r = CliRunner().invoke(main, args[:-1])  # resume, then remove the store
    assert r.exit_code == 0, r.output
    assert np.array_equal(np.load(out.with_suffix(".npz"))["hist"], first) and not store.exists()


def test_cli_sweep_on_an_existing_cluster(tmp_path, dask_scheduler):
    out = tmp_path / "c.png"
    r = CliRunner().invoke(main, ["sweep", "--grid", "3", "--poses", "8", "--scheduler", dask_scheduler, "-o", str(out)])
    assert r.exit_code == 0, r.output
    local = design_sweep(SweepSpec((1.05, 4.0, 3), (0.02, 1.5, 3), 8, 0), progress=False)
    assert np.array_equal(np.load(out.with_suffix(".npz"))["hist"], local.hist)


@pytest.mark.parametrize("engine", [[], ["--workers", "2"]], ids=["in-process", "local-cluster"])
def test_ctrl_c_keeps_chunks_and_the_rerun_resumes(tmp_path, engine):
    """A real Ctrl-C (SIGINT to the whole process group, as a terminal sends it, so it also
    reaches the cluster's workers) during `transpressor sweep`, then the same command again."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "sw.png"
    cmd = [sys.executable, "-m", "transpressor.cli", "sweep", "--grid", "20", "--poses", "400", "-o", str(out), *engine]
    store = tmp_path / "sw.chunks"
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.time() + 120
    while len(list(store.glob("chunk_*.npz"))) < 2 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "rerun the same command to resume" in err
    kept = len(list(store.glob("chunk_*.npz")))
    assert 2 <= kept < 400 // 20  # 20 chunks of 20 designs; the interrupt came before the end
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    ref = design_sweep(SweepSpec((1.05, 4.0, 20), (0.02, 1.5, 20), 400, 0), progress=False)
    with np.load(out.with_suffix(".npz")) as z:
        assert np.array_equal(z["hist"], ref.hist) and np.array_equal(z["certified"], ref.certified)


def test_implausible_sweep_chunks_are_recomputed(tmp_path, small_sweep, caplog):
    """Chunks re-signed with a valid record but values no sweep can produce (a histogram that
    does not add up to the sample, a count above 16, certified without the pose, a largest count
    below one in the histogram) are rejected."""
    import json

    from transpressor.chunkstore import META, payload_digest

    def forge(f, edit):
        with np.load(f) as z:
            data = {k: z[k] for k in z.files}
        rec = json.loads(str(data.pop(META)))
        edit(data)
        rec["sha256"] = payload_digest(data)
        np.savez(f, **data, **{META: np.array(json.dumps(rec))})

    store = tmp_path / "store"
    design_sweep(SMALL, store=store, designs_per_chunk=50, progress=False)
    files = sorted(store.glob("chunk_*.npz"))
    forge(files[1], lambda d: d["hist"].__setitem__((0, 4), d["hist"][0, 4] + 1))
    forge(files[4], lambda d: d["max_count"].__setitem__(3, 20))
    forge(files[6], lambda d: (d["certified"].__setitem__(0, True), d["right_angle"].__setitem__(0, False)))
    forge(files[7], lambda d: d["max_count"].__setitem__(slice(None), 0))  # below the counts in the histogram
    with caplog.at_level("WARNING", logger="transpressor.chunkstore"):
        again = design_sweep(SMALL, store=store, designs_per_chunk=50, progress=False)
    for name in ("hist", "max_count", "right_angle", "certified"):
        assert np.array_equal(getattr(again, name), getattr(small_sweep, name)), name
    warned = [r.getMessage() for r in caplog.records]
    assert [w.split(":")[0] for w in warned] == [str(files[i]) for i in (1, 4, 6, 7)]
    assert "does not sum to 25" in warned[0] and "outside [0, 16]" in warned[1] and "right-angle" in warned[2]
    assert "histogram contradicts" in warned[3]
