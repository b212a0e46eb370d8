"""Scaling on this machine: numba threads in one process against a dask cluster of processes.

    .venv/bin/python benchmarks/scaling.py [--sizes 1000 10000 100000] [--resolutions 100 200 400 800] [--repeat 2]

Part 1: ``ik_batch`` on random poses of the default robot with ``threads=1`` and ``threads=2``
(the default uses every core). Part 2: a workspace count map (``transpressor map`` at the
paper's orientation, so generic poses) in-process (the default: dask's
synchronous scheduler, numba's threads inside each chunk) against ``--workers 2`` (a
``LocalCluster`` of two single-threaded processes, each started and warmed per run, as the
CLI does), and the smallest resolution from which the cluster is faster. Times are the
minimum of ``--repeat`` runs; the load average is printed, since the machine may be shared.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from transpressor import Transpressor
from transpressor.chunked import Engine
from transpressor.maps import count_map, workspace_spec
from transpressor.poses import paper_pose


def _best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000])
    ap.add_argument("--resolutions", type=int, nargs="+", default=[100, 200, 400, 800])
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    robot = Transpressor()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; load {os.getloadavg()[0]:.2f}\n")

    rng = np.random.default_rng(0)
    Ts = robot.fk(rng.uniform(-np.pi, np.pi, (max(args.sizes), 6)))
    robot.ik_batch(Ts[:100], threads=1)
    robot.ik_batch(Ts[:100], threads=2)
    print(f"{'ik_batch poses':>14s} {'1 thread s':>11s} {'2 threads s':>12s} {'speed-up':>9s}")
    for n in args.sizes:
        t1 = _best(lambda n=n: robot.ik_batch(Ts[:n], threads=1), args.repeat)
        t2 = _best(lambda n=n: robot.ik_batch(Ts[:n], threads=2), args.repeat)
        print(f"{n:14,d} {t1:11.3f} {t2:12.3f} {t1 / t2:9.2f}")

    R = paper_pose()[:3, :3]
    print(f"\n{'map resolution':>14s} {'poses':>9s} {'in-process s':>13s} {'--workers 2 s':>14s} {'cluster / in-process':>21s}")
    crossover = None
    count_map(workspace_spec(robot, R, resolution=20), progress=False)  # warm the kernels
    for res in args.resolutions:
        spec = workspace_spec(robot, R, resolution=res)
        t_in = _best(lambda spec=spec: count_map(spec, progress=False), args.repeat)
        t_cl = _best(lambda spec=spec: count_map(spec, engine=Engine(workers=2), progress=False), args.repeat)
        print(f"{res:14d} {res * res:9,d} {t_in:13.2f} {t_cl:14.2f} {t_cl / t_in:21.2f}")
        if crossover is None and t_cl < t_in:
            crossover = res
    if crossover is None:
        print("\n--workers 2 never paid on these sizes: use the in-process default on this machine")
    else:
        print(f"\n--workers 2 starts to pay from resolution {crossover} ({crossover * crossover:,d} poses)")


if __name__ == "__main__":
    main()
