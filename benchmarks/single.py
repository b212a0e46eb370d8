"""Cost of one ``robot.ik(T)`` call against the bare compiled kernel on the same pose.

    .venv/bin/python benchmarks/single.py [--poses 3000] [--repeat 7]

Loops over ``--poses`` random generic poses of the default robot and prints, per call, the
public single call ``robot.ik(T)`` (validation, solve, :class:`~transpressor.ik.IKResult`),
the bare kernel :func:`transpressor.ik.drivers.solve_compact` on the same poses already
validated as ``(1, 4, 4)`` arrays (the solve with ``N = 1``, no Python around it), and their
difference: the Python overhead of the single call. The machine may be shared, so the two
loops alternate on blocks of :data:`BLOCK` poses and each block's time is its minimum over
``--repeat`` rounds: both figures are taken under the same load. Issue 16's goal:
``robot.ik(T)`` <= 25 us.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from transpressor import Transpressor
from transpressor.ik.drivers import solve_compact
from transpressor.validation import pose_batch

BLOCK = 100  # poses per timed block


def _per_call_us(fn, items) -> float:
    t = time.perf_counter_ns()
    for x in items:
        fn(x)
    return (time.perf_counter_ns() - t) / len(items) / 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--poses", type=int, default=3000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    robot = Transpressor()
    rng = np.random.default_rng(args.seed)
    poses = list(robot.fk(rng.uniform(-np.pi, np.pi, (args.poses, 6))))  # (4, 4) C-contiguous float64 each
    validated = [pose_batch(T, "T")[0] for T in poses]  # what the kernel gets inside robot.ik
    table = robot.table

    def single(T):
        return robot.ik(T)

    def kernel(Ts):  # method "auto": closed-form routing on, sampling off (as robot.ik passes them)
        return solve_compact(Ts, table, True, False, 50)

    single(poses[0])  # load the compiled kernels outside the timings
    kernel(validated[0])
    # Short blocks, the two loops alternating on each, the minimum per block over the rounds:
    # a burst of load from another process then spoils one block of one round, not a figure.
    blocks = range(0, len(poses), BLOCK)
    t_ik = np.full((args.repeat, len(blocks)), np.inf)
    t_kernel = np.full((args.repeat, len(blocks)), np.inf)
    for k in range(args.repeat):
        for j, s in enumerate(blocks):
            t_ik[k, j] = _per_call_us(single, poses[s : s + BLOCK])
            t_kernel[k, j] = _per_call_us(kernel, validated[s : s + BLOCK])
    sizes = np.array([len(poses[s : s + BLOCK]) for s in blocks])
    ik_us = float(t_ik.min(axis=0) @ sizes / sizes.sum())
    kernel_us = float(t_kernel.min(axis=0) @ sizes / sizes.sum())
    import transpressor

    print(f"single-call IK, {args.poses} random poses of the default robot, per block of {BLOCK} the min of {args.repeat} alternating rounds")
    print(f"code: {os.path.dirname(transpressor.__file__)}")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; load {os.getloadavg()[0]:.2f}\n")
    print(f"{'robot.ik(T)':40s} {ik_us:8.2f} us/call")
    print(f"{'bare kernel solve_compact, N = 1':40s} {kernel_us:8.2f} us/call")
    print(f"{'difference (Python around the kernel)':40s} {ik_us - kernel_us:8.2f} us/call")


if __name__ == "__main__":
    main()
