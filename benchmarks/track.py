"""Branch tracking vs the planners in common use, on the same tool paths.

    .venv/bin/python benchmarks/track.py [--samples 100 1000] [--certify-samples 100]

Per path: time per sample of ``track`` (exact IK at every sample, adaptive refinement, folds by
bisection; with and without the step certificates), the certified fraction, and side by side,
from every start IKS: our plan, the MoveIt-style nearest-IKS tracker with a jump threshold,
and the sampled-graph planner of Elias & Wen (graph over all IKS at the samples, edges under a
joint-distance threshold, shortest path). "Silent switch" = the baseline's waypoints leave
the branch they started on (located with the certified tracking) without reporting it.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from transpressor import Transpressor
from transpressor.motion import LinearMove, plan, track
from transpressor.motion.baselines import branch_switches, nearest_tracker, sampled_graph
from transpressor.poses import paper_pose, pose_from_xyz_rpy


def paths(robot):
    return {
        "generic 8->4 (README)": LinearMove(pose_from_xyz_rpy([-0.396, 0.9299, -1.4873], [-0.5225, 1.057, 2.3387]),
                                            pose_from_xyz_rpy([-0.3085, 0.7503, -1.2135], [0.2599, 0.9529, 3.1287])),
        "generic 8->12": LinearMove(robot.fk([-1.6845, 2.144, -0.6907, 2.9826, 0.787, 1.2166]),
                                    robot.fk([-1.72, 2.0496, -0.656, 3.0876, 0.8866, 1.5124])),
        "z1 axis 4.3->4.7 (16->8)": LinearMove(paper_pose(4.3), paper_pose(4.7)),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, nargs="+", default=[100, 1000])
    ap.add_argument("--certify-samples", type=int, nargs="*", default=[100])
    args = ap.parse_args()
    robot = Transpressor()
    robot.ik(paper_pose())  # compile once
    print("| path | samples | certify | time per sample | total | global samples | branches | folds | certified fraction |")
    print("|---|---|---|---|---|---|---|---|---|")
    reference = {}
    cases = paths(robot)
    for name, path in cases.items():
        for n in args.samples:
            for cert in (False, True):
                if cert and n not in args.certify_samples:
                    continue
                t = time.perf_counter()
                T = track(robot, path, samples=n, certify=cert)
                dt = time.perf_counter() - t
                print(f"| {name} | {n} | {'yes' if cert else 'no'} | {dt / n * 1e3:.2f} ms | {dt:.2f} s | {len(T.s)} | "
                      f"{len(T.branches)} | {len(T.folds)} | {T.certified_fraction:.3f} |", flush=True)
                if cert and n == args.certify_samples[0]:
                    reference[name] = T
        reference.setdefault(name, track(robot, path, samples=args.samples[0], certify=False))
    print()
    print("| path | start branch | its end | our plan | MoveIt-style (jump 10x mean) | Elias & Wen graph (0.5 rad) | times per path (100 / 1000 samples): MoveIt, graph |")
    print("|---|---|---|---|---|---|---|")
    for name, path in cases.items():
        T = reference[name]
        for i, b in enumerate(T.branches):
            if b.s_start != 0.0:
                continue
            P = plan(robot, path, start=b.q[0], tracking=T)
            ours = ("ok" if P.feasible else "infeasible") + (f", {sum(s.kind == 'reconfigure' for s in P.segments)} certified change(s)" if P.feasible else "")
            cells, times = [], []
            for fn in (lambda m: nearest_tracker(robot, path, b.q[0], samples=m),
                       lambda m: sampled_graph(robot, path, b.q[0], samples=m)):
                tt = []
                for m in (100, 1000):
                    t = time.perf_counter()
                    r = fn(m)
                    tt.append(time.perf_counter() - t)
                    if m == 100:
                        res = r
                sw = branch_switches(T, res.s, res.q, tol=0.05) if len(res.q) else []
                if not res.success:
                    cells.append(f"fails at s={res.fraction:.3f}: {res.reason}")
                elif sw:
                    cells.append(f"reports success, switches branch silently at s={sw[0][0]:.3f} ({sw[0][1]}->{sw[0][2]})")
                else:
                    cells.append("success on its branch")
                times.append(f"{tt[0] * 1e3:.0f} / {tt[1] * 1e3:.0f} ms")
            print(f"| {name} | {i} (aspect {b.aspect}) | {b.end} at s={b.s_end:.4f} | {ours} | {cells[0]} | {cells[1]} | {', '.join(times)} |", flush=True)


if __name__ == "__main__":
    main()
