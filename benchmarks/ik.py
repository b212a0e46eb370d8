"""IK throughput and completeness, all solvers side by side in one run (one core).

    .venv/bin/python benchmarks/ik.py [--poses 10000] [--oracle-poses 100]

Completeness is the fraction of the oracle's solutions (multi-start Newton, 2000 starts,
tests/oracle.py) that a solver returns, on the first ``--oracle-poses`` poses.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core, also for numpy's BLAS
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from oracle import match, multistart_solutions  # noqa: E402

from transpressor import Transpressor  # noqa: E402
from transpressor.ik import solve_arrays  # noqa: E402


def _timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def _as_lists(q, cnt):
    return np.split(q, np.cumsum(cnt)[:-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--poses", type=int, default=10_000)
    ap.add_argument("--oracle-poses", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    robot = Transpressor()
    rng = np.random.default_rng(args.seed)
    Ts = robot.fk(rng.uniform(-np.pi, np.pi, (args.poses, 6)))
    sub = Ts[: args.oracle_poses]
    # Warm up every compiled kernel (JIT or cache load) outside the timings.
    for m in ("exact", "sampling"):
        solve_arrays(robot.table, Ts[:2], m)
    robot.ik_batch(Ts[:2])
    robot.ik(Ts[0])

    print(f"transpressor IK benchmark, {args.poses} random poses of the default robot (a2=3, d4=2, a5=1/2)")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, one used; python {platform.python_version()}")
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
