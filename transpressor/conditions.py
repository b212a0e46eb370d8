"""Sufficient conditions for the paper's linear path ``theta^0 -> theta^1`` (Sect. 4), corrected.

Table 1 at the pose of Eq. 1 (the paper's end-effector pose) with height ``z``: ``theta^k`` has
``theta2 = pi/2 - alpha^k``, ``theta3 = pi/2 - beta^k``, ``theta4 = 0`` and
``theta2 + theta3 = gamma^k`` with ``(alpha, beta, gamma)`` the angles opposite
``(d4, z +- a5, a2)`` in ``Delta(d4, z + a5, a2)`` (k = 0) and ``Delta(d4, z - a5, a2)`` (k = 1).
On the linear path ``theta4 = 0`` throughout, and the *correct* factorisation
(see :func:`transpressor.determinant.det_theta4_zero`) with ``c2 = sin(alpha)`` is

    det J = -a2 d4 c3 K,   K = (d4 sin(gamma) - a2 sin(alpha)) s5 + a5 sin(gamma).

- ``c3 = sin(beta) > 0`` whenever both triangles exist, since ``beta(lambda)`` interpolates
  linearly inside ``(0, pi)``: the paper's "acute beta" is not needed.
- By the law of sines ``d4 sin(gamma^k) = a2 sin(alpha^k)``: ``g = d4 sin(gamma) - a2 sin(alpha)``
  vanishes at both ends, and ``|g''| <= d4 (dgamma)^2 + a2 (dalpha)^2`` on the path, so
  ``|g| <= (d4 dgamma^2 + a2 dalpha^2) / 8``; ``sin(gamma(lambda)) >= min_k sin(gamma^k)`` by
  concavity. Hence ``K > 0`` on the whole path if

      a5 min(sin gamma^0, sin gamma^1) > (d4 (gamma^1 - gamma^0)^2 + a2 (alpha^1 - alpha^0)^2) / 8.

  Nothing about ``a2 > 2 d4`` or the sign of ``sin(theta5)`` is needed: those came from
  the printed factorisation, whose bracket ``((s3 + s2 c3) d4 - a2) s5`` is wrong.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .paths import certify_path
from .robot import Transpressor


def _angles(a: float, b: float, c: float) -> tuple[float, float, float] | None:
    """Angles opposite sides a, b, c, or None for a degenerate or impossible triangle."""
    if min(a, b, c) <= 0 or a >= b + c or b >= a + c or c >= a + b:
        return None
    A = math.acos((b * b + c * c - a * a) / (2 * b * c))
    B = math.acos((a * a + c * c - b * b) / (2 * a * c))
    return A, B, math.pi - A - B


def default_height(robot: Transpressor) -> float | None:
    """The paper's right-angle choice ``z = sqrt(a2^2 - d4^2)`` (Sect. 4), measured from the shoulder."""
    return math.sqrt(robot.a2**2 - robot.d4**2) if robot.a2 > robot.d4 else None


def table1(robot: Transpressor, z: float) -> tuple[np.ndarray, np.ndarray] | None:
    """``(theta^0, theta^1)`` of Table 1 at height ``z`` above the shoulder, or None."""
    t0 = _angles(robot.d4, z + robot.a5, robot.a2)
    t1 = _angles(robot.d4, z - robot.a5, robot.a2)
    if t0 is None or t1 is None:
        return None
    (a0, b0, g0), (a1, b1, g1) = t0, t1
    th0 = np.array([0.0, math.pi / 2 - a0, math.pi / 2 - b0, 0.0, -math.pi / 2 - g0, 0.0])
    th1 = np.array([math.pi, math.pi / 2 - a1, math.pi / 2 - b1, 0.0, math.pi / 2 - g1, math.pi])
    return th0, th1


@dataclass(frozen=True)
class ConditionReport:
    triangles: bool  # both Delta(d4, z +- a5, a2) exist (then c3 > 0 on the path)
    corrected: bool  # the corrected sufficient condition holds (implies a certified path)
    corrected_margin: float  # a5 min sin(gamma) - (d4 dgamma^2 + a2 dalpha^2) / 8
    paper: bool  # the paper's conditions: acute beta^0, beta^1; a2 > 2 d4; sin(theta5) < 0 on the path
    certified: bool  # the linear path certified singularity-free by certify_path


def check(robot: Transpressor, z: float | None = None) -> ConditionReport:
    """Evaluate both sets of conditions and the certifier on the Table 1 path at height ``z``."""
    z = default_height(robot) if z is None else z
    if z is None:
        return ConditionReport(False, False, -math.inf, False, False)
    t0 = _angles(robot.d4, z + robot.a5, robot.a2)
    t1 = _angles(robot.d4, z - robot.a5, robot.a2)
    if t0 is None or t1 is None:
        return ConditionReport(False, False, -math.inf, False, False)
    (a0, b0, g0), (a1, b1, g1) = t0, t1
    margin = robot.a5 * min(math.sin(g0), math.sin(g1)) - (robot.d4 * (g1 - g0) ** 2 + robot.a2 * (a1 - a0) ** 2) / 8
    th0, th1 = table1(robot, z)
    t5 = (th0[4], th1[4])  # theta5 is linear on the path: sin < 0 throughout iff both ends lie in (-pi, 0)
    paper = b0 < math.pi / 2 and b1 < math.pi / 2 and robot.a2 > 2 * robot.d4 and all(-math.pi < t < 0 for t in t5)
    certified = certify_path(robot, np.stack([th0, th1])).certified
    return ConditionReport(True, margin > 0, margin, paper, certified)


def grid(a2_over_d4: np.ndarray, a5_over_d4: np.ndarray) -> dict[str, np.ndarray]:
    """The three verdicts on a grid of designs with ``d4 = 1`` at the right-angle height."""
    out = {k: np.zeros((len(a5_over_d4), len(a2_over_d4)), dtype=bool) for k in ("corrected", "paper", "certified")}
    for i, a5 in enumerate(a5_over_d4):
        for j, a2 in enumerate(a2_over_d4):
            rep = check(Transpressor(a2=float(a2), d4=1.0, a5=float(a5)))
            out["corrected"][i, j], out["paper"][i, j], out["certified"][i, j] = rep.corrected, rep.paper, rep.certified
    return out


def plot_grid(a2_over_d4: np.ndarray, a5_over_d4: np.ndarray, verdicts: dict[str, np.ndarray], path) -> None:
    """Regions where each verdict holds, side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), dpi=110, sharey=True)
    ext = [a2_over_d4[0], a2_over_d4[-1], a5_over_d4[0], a5_over_d4[-1]]
    titles = {
        "paper": "paper's conditions\n(acute beta, a2 > 2 d4, sin theta5 < 0)",
        "corrected": "corrected sufficient condition\n(this module)",
        "certified": "linear path certified\n(certify_path)",
    }
    for ax, key in zip(axes, ("paper", "corrected", "certified")):
        ax.imshow(verdicts[key], origin="lower", extent=ext, aspect="auto", cmap="Greens", vmin=0, vmax=1.3)
        ax.plot([3 / 2], [0.5 / 2], "r*", ms=10, label="paper's example a2=3, d4=2, a5=1/2")
        ax.set_title(titles[key], fontsize=9)
        ax.set_xlabel("a2 / d4")
    axes[0].set_ylabel("a5 / d4")
    axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Table 1 linear path at z = sqrt(a2^2 - d4^2): where it is proven singularity-free", fontsize=10)
    fig.tight_layout()
    from .outputs import savefig

    try:
        savefig(fig, path)
    finally:
        plt.close(fig)
