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
    print("| path | baseline | 100 samples | 1000 samples |")
    print("|---|---|---|---|")
    for name, path in cases.items():
        q0 = reference[name].branches[0].q[0]
        for label, fn in (("MoveIt-style nearest IKS", lambda m: nearest_tracker(robot, path, q0, samples=m)),
                          ("Elias & Wen graph", lambda m: sampled_graph(robot, path, q0, samples=m))):
            tt = []
            for m in (100, 1000):
                t = time.perf_counter()
                fn(m)
                tt.append(time.perf_counter() - t)
            print(f"| {name} | {label} | {tt[0] * 1e3:.0f} ms | {tt[1] * 1e3:.0f} ms |", flush=True)
    print()
    variants = (
        ("MoveIt-style, jump 10x mean", lambda path, q0: nearest_tracker(robot, path, q0, samples=100)),
        ("MoveIt-style, jump check off (jump_threshold = 0, MoveIt's default)",
         lambda path, q0: nearest_tracker(robot, path, q0, samples=100, jump_threshold=np.inf, max_jump=np.inf)),
        ("Elias & Wen graph, edges <= 0.5 rad", lambda path, q0: sampled_graph(robot, path, q0, samples=100, threshold=0.5)),
        ("Elias & Wen graph, edges <= pi", lambda path, q0: sampled_graph(robot, path, q0, samples=100, threshold=np.pi)),
    )
    print("| path | start branch | its end | our plan | " + " | ".join(v[0] for v in variants) + " |")
    print("|---|---|---|---|" + "---|" * len(variants))
    for name, path in cases.items():
        T = reference[name]
        for i, b in enumerate(T.branches):
            if b.s_start != 0.0:
                continue
            P = plan(robot, path, start=b.q[0], tracking=T)
            n_re = sum(s.kind == "reconfigure" for s in P.segments)
            ours = (f"reaches s=1, {n_re} certified change(s) of solution" if P.feasible else "infeasible (says why)")
            cells = []
            for _label, fn in variants:
                res = fn(path, b.q[0])
                sw = branch_switches(T, res.s, res.q, tol=0.05) if len(res.q) else []
                if not res.success:
                    cells.append(f"stops at s={res.fraction:.3f} ({res.reason.split(' at s')[0]})")
                elif sw:
                    jump = float(np.abs(np.diff(res.q, axis=0)).max())
                    cells.append(f"**reports success**, silent switch {sw[0][1]}->{sw[0][2]} at s={sw[0][0]:.3f} (jump {jump:.2f} rad)")
                else:
                    cells.append("success, stays on its branch")
            print(f"| {name} | {i} (aspect {b.aspect}) | {b.end} at s={b.s_end:.4f} | {ours} | " + " | ".join(cells) + " |", flush=True)

if __name__ == "__main__":
    main()
