"""Cuspidality at one pose (paper Sect. 4, for any pose): all IKS, their aspect classes
``(sign c3, sign B)`` and, for every pair of IKS, a certified singularity-free path or the
reason none exists."""

from __future__ import annotations

import itertools
import math

import numpy as np

from . import cell
from .limits import path_within_limits
from .paths import certify_path, find_path, sample_polyline, shortest_lift
from .poses import as_pose_batch, describe_pose, paper_pose
from .robot import Transpressor
from .ik.result import solution_record
from .singularity import ASPECTS, aspect_class, aspect_index

FACTORS = ("c3", "B")  # the two factors of det J = -a2 c3 B, in the column order of aspect_class
TABLE1_NAMES = ("left, elbow up, no wrist flip", "right, elbow up, wrist flipped")  # theta^0, theta^1


def _num(x) -> float | None:
    """A JSON-safe number: ``None`` for a missing or non-finite value (JSON has no NaN)."""
    return None if x is None or not math.isfinite(float(x)) else float(x)


def _signs(s) -> str:
    return f"c3{'+' if s[0] > 0 else '-'}, B{'+' if s[1] > 0 else '-'}"


def cusp_report(robot: Transpressor | None = None, T=None, progress: bool = False) -> dict:
    """All IKS of the pose ``T``, their aspect classes and the verdict on every pair.

    Parameters
    ----------
    robot : the design (default: the paper's ``a2=3, d4=2, a5=1/2``).
    T : ``(4, 4)`` pose (of ``T_E`` in ``T_1``; with a tool or base the TCP in the world), validated like the IK's poses
        (:func:`transpressor.poses.as_pose_batch`; ``ValueError`` otherwise). Default: the
        paper's pose (Eq. 1) at ``p_Ez = sqrt(5)``; other heights via ``paper_pose(p_ez)``.
    progress : show a progress bar over the pairs (stderr).

    Returns
    -------
    A JSON-ready dict with the same keys for every pose (no NaN: missing numbers are ``None``):

    - ``robot``: :meth:`Transpressor.record` (``{"a2", "d4", "a5", "d1", "tool", "base"}``).
    - ``pose``: the validated 4x4 pose (rotation projected onto SO(3)), row by row;
      ``pose_label``: the pose in words (:func:`transpressor.poses.describe_pose`).
    - ``ik_method``: the IK solver used (``"analytic"`` for the paper's families, else ``"exact"``).
    - ``count``: number of isolated IKS (0 for an unreachable pose or a continuum);
      ``infinite``: the pose has a continuum of IKS (then no solutions and no pairs).
    - ``convention``: the joint convention in words (:func:`transpressor.cell.convention`).
    - ``solutions``: per IKS, in the order and numbering of :meth:`Transpressor.ik` (and of
      ``ik``, ``view`` and ``track``'s start branches), the record of
      :func:`transpressor.ik.result.solution_record` (the same fields as ``ik --json``: ``"q"``
      (the robot's joint values: a URDF's for a robot with a joint map), ``"q_dh"`` (the DH
      angles ``theta = joint_sign * q + joint_offset``), ``"residual"``, ``"det_J"``, ``"aspect"``,
      ``"signs"``, ``"shoulder"``, ``"elbow"``, ``"labels"``, ``"paper_name"``) plus ``"c3"``,
      ``"B"`` (the factors' values at ``q_dh``) and ``"singular"`` (a sign within
      :data:`transpressor.singularity.SINGULAR_TOL` of 0; then ``"aspect"`` is ``None``).
    - ``aspects``: ``{"k": [IKS indices]}`` of the aspects present, numbered ``0..3`` in the
      fixed order of :data:`transpressor.singularity.ASPECTS` ``(+,+), (+,-), (-,+), (-,-)``;
      ``aspect_signs``: ``{"k": [sign c3, sign B]}``;
      ``singular``: indices of the near-singular IKS (in no class).
    - ``table1``: the paper's Table 1 linear path ``theta^0 -> theta^1`` where the closed form
      names those two IKS (the paper's pose family), else ``None``:
      ``{"i", "j", "certified", "lower_bound", "sampled_min"}``.
    - ``pairs``: one entry per unordered pair ``i < j``: ``{"i", "j", "kind"`` (``"same_class"``,
      ``"cross_class"`` or ``"singular_end"``), ``"status"`` (``"certified"``, ``"impossible"``
      or ``"not_found"``, from :func:`transpressor.paths.find_path`), ``"reason"`` (the
      construction used, or why there is no path), ``"factors"`` (for cross-class pairs the
      factors whose sign differs at the two ends, ``["c3"]``, ``["B"]`` or both; else ``[]``),
      ``"min_abs_det"`` (certified lower bound of ``|det J|`` on the path, ``None`` unless
      certified), ``"sampled_min_abs_det"`` (smallest ``|det J|`` met by the certifier),
      ``"waypoints"`` (the joint polyline in joint values, not wrapped, or ``None``), ``"within_limits"``
      (whether a certified path stays inside :attr:`Transpressor.joint_limits`, else ``None``)``}``.
    - ``summary``: counts ``{"same_class", "certified", "not_found", "cross_class",
      "impossible", "singular_end", "outside_limits"}`` (``certified``/``not_found`` among the
      same-class pairs, ``impossible`` among the cross-class pairs, ``outside_limits`` among the
      certified ones).
    """
    robot = robot or Transpressor()
    if T is None:
        T = paper_pose()
    if np.shape(T) != (4, 4):
        raise ValueError(f"T must be one 4x4 pose, got shape {np.shape(T)}; for the paper's pose at height p use paper_pose(p)")
    T = as_pose_batch(T, name="T")[0][0]
    res = robot.ik(T)
    n = res.count
    q = res.q
    signs = aspect_class(robot, q) if n else np.zeros((0, 2), dtype=int)
    c3, b = robot.det_factors(q) if n else (np.zeros(0), np.zeros(0))
    det = robot.det_jacobian(q) if n else np.zeros(0)
    singular = (signs == 0).any(axis=1)
    cls = aspect_index(signs)  # fixed aspect numbers, -1 when near-singular
    paper = res.paper_names
    q_dh = robot.to_dh(q) if n else np.zeros((0, 6))
    solutions = [
        {
            **solution_record(
                q[i], res.labels[i], _num(det[i]), _num(res.residuals[i]), None if paper is None else paper[i],
                int(res.multiplicity[i]), int(res.partner[i]) if res.partner[i] >= 0 else None,
            ),
            "q_dh": [float(v) for v in q_dh[i]],  # the DH angles theta = joint_sign * q + joint_offset
            "signs": [int(v) for v in signs[i]],  # aspect_class's signs (the same tolerance)
            "c3": float(c3[i]),
            "B": float(b[i]),
            "singular": bool(singular[i]),
        }
        for i in range(n)
    ]
    pairs = []
    combos = list(itertools.combinations(range(n), 2))
    it = combos
    if progress and combos:
        from tqdm import tqdm

        it = tqdm(combos, desc="pairs", unit="pair")
    for i, j in it:
        if singular[i] or singular[j]:
            kind, factors = "singular_end", []
        elif cls[i] == cls[j]:
            kind, factors = "same_class", []
        else:
            kind = "cross_class"
            factors = [f for f, si, sj in zip(FACTORS, signs[i], signs[j]) if si != sj]
        p = find_path(robot, q[i], q[j], limits=robot.joint_limits)
        cert = p.certificate
        ok = p.status == "certified" and cert is not None
        pairs.append(
            {
                "i": i,
                "j": j,
                "kind": kind,
                "status": p.status,
                "reason": p.reason,
                "factors": factors,
                "min_abs_det": _num(cert.lower_bound) if ok else None,
                "sampled_min_abs_det": None if cert is None else _num(cert.min_abs_det),
                "waypoints": None if cert is None else np.asarray(cert.waypoints, dtype=float).tolist(),
                # a certified path is usable only inside the joint limits (exact: by convexity of the box)
                "within_limits": bool(path_within_limits(cert.waypoints, robot.joint_limits)) if ok else None,
            }
        )
    summary = {
        "same_class": sum(p["kind"] == "same_class" for p in pairs),
        "certified": sum(p["kind"] == "same_class" and p["status"] == "certified" for p in pairs),
        "not_found": sum(p["kind"] == "same_class" and p["status"] == "not_found" for p in pairs),
        "cross_class": sum(p["kind"] == "cross_class" for p in pairs),
        "impossible": sum(p["kind"] == "cross_class" and p["status"] == "impossible" for p in pairs),
        "outside_limits": sum(p["within_limits"] is False for p in pairs),
        "singular_end": sum(p["kind"] == "singular_end" for p in pairs),
    }
    return {
        "robot": robot.record(),
        "pose": T.tolist(),
        "pose_label": describe_pose(T),
        "convention": cell.convention(robot),
        "ik_method": res.method,
        "count": n,
        "infinite": bool(res.infinite),
        "solutions": solutions,
        "aspects": {str(k): [int(i) for i in np.flatnonzero(cls == k)] for k in range(len(ASPECTS)) if (cls == k).any()},
        "aspect_signs": {str(k): list(ASPECTS[k]) for k in range(len(ASPECTS)) if (cls == k).any()},
        "singular": [int(i) for i in np.flatnonzero(singular)],
        "table1": _table1(robot, q, res.config_names),
        "pairs": pairs,
        "summary": summary,
    }


def _table1(robot: Transpressor, q: np.ndarray, config_names) -> dict | None:
    """Table 1's linear path ``theta^0 -> theta^1`` (shortest lift), where the closed form named them."""
    names = list(config_names or [])
    if not all(nm in names for nm in TABLE1_NAMES):
        return None
    i0, i1 = (names.index(nm) for nm in TABLE1_NAMES)
    c = certify_path(robot, np.stack([q[i0], shortest_lift(q[i0], q[i1])]))
    return {
        "i": i0,
        "j": i1,
        "certified": bool(c.certified),
        "lower_bound": _num(c.lower_bound),
        "sampled_min": _num(c.min_abs_det),
    }


def format_report(rep: dict) -> str:
    """Plain-text summary of :func:`cusp_report`."""
    sols, pairs, s = rep["solutions"], rep["pairs"], rep["summary"]
    lines = [f"pose: {rep['pose_label']}"]
    if rep["infinite"]:
        lines.append("infinitely many IKS (a continuum) at this pose: no isolated solutions, no pairs to join")
        return "\n".join(lines)
    if not sols:
        lines.append("0 IKS of the pose: it is unreachable, there is nothing to join")
        return "\n".join(lines)
    lines.append(f"{len(sols)} IKS of the pose, in {len(rep['aspects'])} aspects (sign c3, sign B):")
    for k, members in rep["aspects"].items():
        lines.append(f"  aspect {k} ({_signs(rep['aspect_signs'][k])}): IKS {members}")
    if rep["singular"]:
        lines.append(f"  near-singular IKS (c3 or B within tolerance of 0, in no class): {rep['singular']}")
    lines.append("")
    if rep.get("convention"):
        lines.append(rep["convention"])
    lines.append("  # aspect " + "".join(f"{'q' + str(i + 1):>9}" for i in range(6)) + "      det J  name")
    for i, sol in enumerate(sols):
        k = "sing." if sol["aspect"] is None else str(sol["aspect"])
        name = sol["paper_name"] or sol["labels"]
        lines.append(f"{i:3d}  {k:>5s} " + "".join(f"{v:9.4f}" for v in sol["q"]) + f"  {sol['det_J']:+9.4f}  {name}")
    if rep["table1"]:
        t = rep["table1"]
        verdict = "certified singularity-free" if t["certified"] else "NOT certified"
        bound = f", |det J| >= {t['lower_bound']:.4g}" if t["certified"] else ""
        lines.append(
            f"\nTable 1 linear path theta^0 (#{t['i']}) -> theta^1 (#{t['j']}): {verdict}{bound}"
            f" (sampled minimum {t['sampled_min']:.4g})"
        )
    lines.append(
        f"\nsame-class pairs: {s['certified']} of {s['same_class']} joined by certified singularity-free paths"
        + (f", {s['not_found']} not found (not proven impossible either)" if s["not_found"] else "")
        + (f"; {s['outside_limits']} of those paths leave the joint limits" if s.get("outside_limits") else "")
    )
    for p in pairs:
        if p["kind"] != "same_class":
            continue
        bound = f"|det J| >= {p['min_abs_det']:.3g}" if p["min_abs_det"] is not None else ""
        note = " [leaves the joint limits]" if p.get("within_limits") is False else ""
        lines.append(f"  {p['i']:2d} - {p['j']:2d}  {p['status']:10s} {bound:18s} {p['reason']}{note}")
    cross = [p for p in pairs if p["kind"] == "cross_class"]
    by = {f: sum(p["factors"] == [f] for p in cross) for f in FACTORS}
    both = sum(len(p["factors"]) == 2 for p in cross)
    lines.append(
        f"cross-class pairs: {s['impossible']} of {s['cross_class']} certified impossible, a factor of det J changes sign"
        + (f" (c3 only: {by['c3']}, B only: {by['B']}, both: {both})" if cross else "")
    )
    if s["singular_end"]:
        lines.append(f"pairs with a near-singular end: {s['singular_end']}, not decided (the end's aspect is below the resolution)")
    return "\n".join(lines)


def plot_paths(robot: Transpressor, rep: dict, path) -> None:
    """PNG of ``det J``, ``c3`` and ``B`` along every certified same-class path, one panel
    column per class that has same-class pairs; the title states the pose. A pose without
    such pairs (unreachable, a continuum, one IKS per class) gets a figure saying why."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = [p for p in rep["pairs"] if p["status"] == "certified" and p["waypoints"] is not None]
    shown = sorted({rep["solutions"][p["i"]]["aspect"] for p in rep["pairs"] if p["kind"] == "same_class"})
    title = f"certified singularity-free changes of solution; pose: {rep['pose_label']}"
    if not shown:
        if rep["infinite"]:
            why = "a continuum of IKS: no isolated solutions to join"
        elif not rep["solutions"]:
            why = "0 IKS: the pose is unreachable"
        else:
            why = f"{len(rep['solutions'])} IKS, no two of them in one aspect class: no path to draw"
        fig, ax = plt.subplots(figsize=(7, 2.5), dpi=110)
        ax.axis("off")
        ax.text(0.5, 0.5, why, ha="center", va="center", fontsize=10)
        fig.suptitle(title, fontsize=9, wrap=True)
        from .outputs import savefig

        try:
            savefig(fig, path)
        finally:
            plt.close(fig)
        return
    col = {k: c for c, k in enumerate(shown)}
    fig, axes = plt.subplots(3, len(shown), figsize=(3.2 * len(shown) + 0.6, 7), dpi=110, sharex=True, squeeze=False)
    t = np.linspace(0, 1, 400)
    for p in done:
        c = col[rep["solutions"][p["i"]]["aspect"]]
        q = sample_polyline(np.array(p["waypoints"]), len(t))
        c3, b = robot.det_factors(q)
        for row, vals in enumerate((robot.det_jacobian(q), c3, b)):
            axes[row, c].plot(t, vals, lw=1, label=f"{p['i']}-{p['j']}")
    for k, c in col.items():
        members = rep["aspects"][str(k)]
        axes[0, c].set_title(f"aspect {k} ({_signs(rep['aspect_signs'][str(k)])}): IKS {members}", fontsize=8)
        if any(rep["solutions"][p["i"]]["aspect"] == k for p in done):
            axes[0, c].legend(fontsize=6)
        else:
            axes[0, c].text(0.5, 0.5, "no certified path found", ha="center", va="center", transform=axes[0, c].transAxes)
        axes[2, c].set_xlabel("path parameter t")
        for row in range(3):
            axes[row, c].axhline(0, color="k", lw=0.6)
    for row, label in enumerate(("det J", "c3", "B")):
        axes[row, 0].set_ylabel(label)
    fig.suptitle(title, fontsize=9, wrap=True)
    fig.tight_layout()
    from .outputs import savefig

    try:
        savefig(fig, path)
    finally:
        plt.close(fig)
