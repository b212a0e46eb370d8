"""IK throughput and completeness, all solvers side by side in one run.

    .venv/bin/python benchmarks/ik.py [--poses 10000] [--oracle-poses 100] [--repeat 3] [--no-cold]

Completeness is the fraction of the oracle's solutions (multi-start Newton, 2000 starts,
tests/oracle.py) that a solver returns, on the first ``--oracle-poses`` poses. Times are the
minimum of ``--repeat`` runs (the machine may be shared). The speed table puts side by side:
the naive root step (numpy ``eigvals`` of one 10x10 companion matrix per pose, batched), the
public ``ik_batch`` end to end on 1 and 2 threads, vertical and ``z1``-axis family poses
through the default ``method="auto"``, the single call ``robot.ik(T)``, and the cold start:
the first call in a fresh process with an empty ``NUMBA_CACHE_DIR`` (its kernels compile),
the set-up step ``transpressor warm`` on an empty cache (every kernel compiles), and the
first call in a fresh process after that step (its kernels load from the cache).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # numpy's BLAS on one core (the eigvals baseline)

import argparse  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from families import vertical_poses, zaxis_poses  # noqa: E402
from oracle import match, multistart_solutions  # noqa: E402

from transpressor import Transpressor  # noqa: E402
from transpressor.ik import solve_arrays  # noqa: E402


def _timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def _as_lists(q, cnt):
    return np.split(q, np.cumsum(cnt)[:-1])


def _best(fn, repeat: int) -> float:
    """Minimum wall time of ``repeat`` runs of ``fn``."""
    return min(_timed(fn)[1] for _ in range(repeat))


_COLD = """
import time
t = time.perf_counter()
import numpy as np
from transpressor import Transpressor
r = Transpressor()
r.ik(r.fk(np.array([0.3, -0.5, 1.0, 0.2, 0.7, -0.4])))
print(time.perf_counter() - t)
"""


_WARM = "from transpressor.cli import main; main(['warm'])"


def _fresh(script: str, cache: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    return subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True)


def cold_start() -> tuple[float, float, float]:
    """Seconds from ``import transpressor`` to the first ``ik`` result in a fresh process:
    ``(empty cache, the warm step on an empty cache, after the warm step)``."""
    with tempfile.TemporaryDirectory() as cache:
        compiled = float(_fresh(_COLD, cache).stdout.split()[-1])
    with tempfile.TemporaryDirectory() as cache:
        t = time.perf_counter()
        _fresh(_WARM, cache)
        warm = time.perf_counter() - t
        loaded = float(_fresh(_COLD, cache).stdout.split()[-1])
    return compiled, warm, loaded


def speed_table(robot, Ts, repeat: int, cold: bool) -> None:
    """The speed rows (see the module docstring), per pose and relative to the naive root step."""
    n = len(Ts)
    rng = np.random.default_rng(1)
    comp = np.zeros((n, 10, 10))
    comp[:, 1:, :-1] = np.eye(9)
    comp[:, :, -1] = rng.normal(size=(n, 10))  # a companion matrix per pose: time does not depend on values
    vert = vertical_poses(n, 2, robot.reach)
    vert[:, 2, 3] += robot.d1
    zax = zaxis_poses(n, 3, robot.reach, robot.d1)
    n_single = min(n, 3000)
    cases = [
        ("naive root step (numpy eigvals, 10x10 per pose)", n, lambda: np.linalg.eigvals(comp)),
        ("ik_batch, generic poses, 1 thread", n, lambda: robot.ik_batch(Ts, threads=1)),
        ("ik_batch, generic poses, 2 threads", n, lambda: robot.ik_batch(Ts, threads=2)),
        ("ik_batch auto, vertical z_E poses, 2 threads", n, lambda: robot.ik_batch(vert, threads=2)),
        ("ik_batch auto, z1-axis poses, 2 threads", n, lambda: robot.ik_batch(zax, threads=2)),
        ("ik_batch auto, vertical z_E poses, 1 thread", n, lambda: robot.ik_batch(vert, threads=1)),
        ("single call robot.ik(T), loop", n_single, lambda: [robot.ik(T) for T in Ts[:n_single]]),
    ]
    for _name, _n, fn in cases[1:]:
        fn()  # warm (cache load) outside the timings
    per = [(name, _best(fn, repeat) / m * 1e6) for name, m, fn in cases]
    base = per[0][1]
    print(f"{'case':50s} {'us/pose':>9s} {'vs eigvals':>11s}")
    for name, us in per:
        print(f"{name:50s} {us:9.2f} {us / base:11.2f}")
    gen1, gen2 = per[1][1], per[2][1]
    print(f"\n1 -> 2 threads: {gen1 / gen2:.2f}x; family / generic (2 threads): vertical {per[3][1] / gen2:.2f}, z1 axis {per[4][1] / gen2:.2f}")
    if cold:
        compiled, warm, loaded = cold_start()
        print(f"cold start, empty NUMBA_CACHE_DIR (fresh process, import to first ik, compiles): {compiled:.1f} s")
        print(f"warm step on an empty cache (transpressor warm, every kernel, ./run set-up): {warm:.1f} s")
        print(f"cold start after the warm step (fresh process, import to first ik, cache load): {loaded:.1f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--poses", type=int, default=10_000)
    ap.add_argument("--oracle-poses", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-cold", action="store_true", help="skip the cold-start measurement (it compiles everything)")
    args = ap.parse_args()

    robot = Transpressor()
    rng = np.random.default_rng(args.seed)
    Ts = robot.fk(rng.uniform(-np.pi, np.pi, (args.poses, 6)))
    sub = Ts[: args.oracle_poses]
    # Warm up every compiled kernel (JIT or cache load), serial and parallel, outside the timings.
    for m in ("exact", "sampling"):
        solve_arrays(robot.table, Ts[:200], m)
        solve_arrays(robot.table, Ts[:2], m)
    robot.ik_batch(Ts[:200])
    robot.ik(Ts[0])

    print(f"transpressor IK benchmark, {args.poses} random poses of the default robot (a2=3, d4=2, a5=1/2)")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; python {platform.python_version()}; load {os.getloadavg()[0]:.2f}\n")
    speed_table(robot, Ts, args.repeat, not args.no_cold)
    if args.oracle_poses <= 0:
        return
    print("\ncompleteness (one run each, default threads; times include the results)")
    oracle, t_oracle = _timed(lambda: [multistart_solutions(robot, T, starts=2000, seed=k) for k, T in enumerate(sub)])
    n_oracle = sum(len(o) for o in oracle)
    print(f"oracle: multi-start Newton, 2000 starts, {len(sub)} poses, {n_oracle} solutions, {t_oracle:.1f} s\n")

    def completeness(sols):
        found = sum(int(match(o, s).sum()) for o, s in zip(oracle, sols))
        return found / max(n_oracle, 1)

    rows = []

    def row(name, sols_all, seconds, n_poses, sols_sub=None):
        sols_sub = sols_all[: len(sub)] if sols_sub is None else sols_sub
        per_pose = sum(len(s) for s in sols_sub) / len(sols_sub)  # on the oracle's poses, for all rows
        rows.append((name, n_poses / seconds, completeness(sols_sub), per_pose))

    (Q, R, cnt, _), dt = _timed(lambda: solve_arrays(robot.table, Ts, "exact"))
    row("exact, batch (arrays)", _as_lists(Q, cnt), dt, len(Ts))
    worst = float(R.max(initial=0.0))
    res, dt = _timed(lambda: robot.ik_batch(Ts))
    row("exact, batch (IKBatch, results)", [r.q for r in res], dt, len(Ts))
    n_single = min(len(Ts), 3000)
    res, dt = _timed(lambda: [robot.ik(T) for T in Ts[:n_single]])
    row("exact, single-call loop", [r.q for r in res], dt, n_single)
    for n in (50, 500):
        (Q, R, cnt, _), dt = _timed(lambda n=n: solve_arrays(robot.table, Ts, "sampling", n))
        row(f"paper sampling, n={n}", _as_lists(Q, cnt), dt, len(Ts))
    ms, dt = _timed(lambda: [multistart_solutions(robot, T, starts=100, seed=10_000 + k) for k, T in enumerate(sub)])
    row("multi-start Newton, 100 starts", ms, dt, len(sub))

    base = rows[0][1]
    print(f"oracle IKS/pose on those poses: {n_oracle / len(sub):.2f}\n")
    print(f"{'solver':34s} {'poses/s':>12s} {'vs exact':>9s} {'complete':>9s} {'IKS/pose':>9s}")
    for name, rate, comp, per in rows:
        print(f"{name:34s} {rate:12,.0f} {rate / base:9.3f} {comp:9.2%} {per:9.2f}")
    print(f"\nworst residual of the exact batch over all {len(Ts)} poses: {worst:.1e}")


if __name__ == "__main__":
    main()
