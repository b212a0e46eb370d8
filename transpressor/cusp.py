"""Paper Sect. 4 reproduced: the 16 IKS of the paper's pose, their aspect classes, and a
certified singularity-free path (or the certificate that none exists) for every pair."""

from __future__ import annotations

import itertools
import math

import numpy as np

from .paths import certify_path, find_path, sample_polyline
from .poses import paper_pose
from .robot import Transpressor
from .singularity import aspect_class, class_index


def cusp_report(robot: Transpressor | None = None, p_ez: float = math.sqrt(5.0), progress: bool = False) -> dict:
    """All IKS of Eq. (endeffectorpose) at ``p_ez``, classes and the verdict on every pair.

    Returns the JSON-ready dict ``{"robot", "pose", "solutions", "classes", "table1", "pairs"}``
    with one ``pairs`` entry per unordered pair (status ``certified``, ``impossible`` or
    ``not_found``, the certified lower bound ``min_abs_det`` of ``|det J|`` and the waypoints).
    """
    robot = robot or Transpressor()
    T = paper_pose(p_ez)
    res = robot.ik(T)
    cls = aspect_class(robot, res.q)
    idx, keys = class_index(cls)
    solutions = [
        {"q": [float(v) for v in q], "name": n, "class": int(k), "signs": [int(a), int(b)]}
        for q, n, k, (a, b) in zip(res.q, res.config_names or res.names, idx, cls)
    ]
    classes = {str(k): [int(i) for i in np.flatnonzero(idx == k)] for k in range(len(keys))}
    pairs = []
    combos = list(itertools.combinations(range(res.count), 2))
    it = combos
    if progress:
        from tqdm import tqdm

        it = tqdm(combos, desc="pairs", unit="pair")
    for i, j in it:
        p = find_path(robot, res.q[i], res.q[j])
        cert = p.certificate
        pairs.append(
            {
                "i": i,
                "j": j,
                "status": p.status,
                "reason": p.reason,
                "min_abs_det": None if cert is None else cert.lower_bound,
                "sampled_min_abs_det": None if cert is None else cert.min_abs_det,
                "waypoints": None if cert is None else cert.waypoints.tolist(),
            }
        )
    table1 = None
    names = list(res.config_names or [])
    if "left, elbow up, no wrist flip" in names and "right, elbow up, wrist flipped" in names:
        i0, i1 = names.index("left, elbow up, no wrist flip"), names.index("right, elbow up, wrist flipped")
        q0 = res.q[i0]
        q1 = q0 + np.mod(res.q[i1] - q0 + np.pi, 2 * np.pi) - np.pi
        c = certify_path(robot, np.stack([q0, q1]))
        table1 = {"i": i0, "j": i1, "certified": c.certified, "lower_bound": c.lower_bound, "sampled_min": c.min_abs_det}
    return {
        "robot": {"a2": robot.a2, "d4": robot.d4, "a5": robot.a5, "d1": robot.d1},
        "pose": T.tolist(),
        "solutions": solutions,
        "classes": classes,
        "class_signs": {str(k): list(v) for k, v in enumerate(keys)},
        "table1": table1,
        "pairs": pairs,
    }


def format_report(rep: dict) -> str:
    """Plain-text summary of :func:`cusp_report`."""
    sols, pairs = rep["solutions"], rep["pairs"]
    lines = [f"{len(sols)} IKS of the paper's pose, {len(rep['classes'])} aspect classes (sign c3, sign B):"]
    for k, members in rep["classes"].items():
        s = rep["class_signs"][k]
        lines.append(f"  class {k} (c3{'+' if s[0] > 0 else '-'}, B{'+' if s[1] > 0 else '-'}): IKS {members}")
    lines.append("")
    lines.append("  #  class  " + "".join(f"{'theta' + str(i + 1):>9}" for i in range(6)) + "  name")
    for i, s in enumerate(sols):
        lines.append(f"{i:3d}  {s['class']:5d}  " + "".join(f"{v:9.4f}" for v in s["q"]) + f"  {s['name']}")
    if rep["table1"]:
        t = rep["table1"]
        lines.append(
            f"\nTable 1 linear path theta^0 (#{t['i']}) -> theta^1 (#{t['j']}): "
            + ("certified singularity-free" if t["certified"] else "NOT certified")
            + f", |det J| >= {t['lower_bound']:.4g} (sampled minimum {t['sampled_min']:.4g})"
        )
    same = [p for p in pairs if sols[p["i"]]["class"] == sols[p["j"]]["class"]]
    cross = [p for p in pairs if sols[p["i"]]["class"] != sols[p["j"]]["class"]]
    n_cert = sum(p["status"] == "certified" for p in same)
    n_imp = sum(p["status"] == "impossible" for p in cross)
    lines.append(f"\nsame-class pairs: {n_cert} of {len(same)} joined by certified singularity-free paths")
    for p in same:
        bound = f"|det J| >= {p['min_abs_det']:.3g}" if p["min_abs_det"] is not None else ""
        lines.append(f"  {p['i']:2d} - {p['j']:2d}  {p['status']:10s} {bound:22s} {p['reason']}")
    lines.append(f"cross-class pairs: {n_imp} of {len(cross)} certified impossible (a factor of det J changes sign)")
    return "\n".join(lines)


def plot_paths(robot: Transpressor, rep: dict, path) -> None:
    """``det J`` and both factors along every certified same-class path, one panel per class."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ncls = len(rep["classes"])
    fig, axes = plt.subplots(3, ncls, figsize=(3.2 * ncls, 7), dpi=110, sharex=True, squeeze=False)
    t = np.linspace(0, 1, 400)
    for p in rep["pairs"]:
        if p["status"] != "certified":
            continue
        k = rep["solutions"][p["i"]]["class"]
        q = sample_polyline(np.array(p["waypoints"]), len(t))
        c3, b = robot.det_factors(q)
        for row, (vals, label) in enumerate(((robot.det_jacobian(q), "det J"), (c3, "c3"), (b, "B"))):
            ax = axes[row, int(k)]
            ax.plot(t, vals, lw=1, label=f"{p['i']}-{p['j']}")
            ax.axhline(0, color="k", lw=0.6)
            if int(k) == 0:
                ax.set_ylabel(label)
    for k, members in rep["classes"].items():
        s = rep["class_signs"][k]
        axes[0, int(k)].set_title(f"class {k}: c3{'+' if s[0] > 0 else '-'} B{'+' if s[1] > 0 else '-'}  IKS {members}", fontsize=8)
        axes[0, int(k)].legend(fontsize=6)
        axes[2, int(k)].set_xlabel("path parameter t")
    fig.suptitle("certified singularity-free changes of solution (paper pose, p_Ez = sqrt(5))", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
