"""Contrast with a robot no one here wrote: the UR5 of ``example-robot-data``.

The UR5 is known to be non-cuspidal: each aspect (connected region of one ``det J``
sign) holds one IKS of a pose, so a same-sign pair of IKS cannot be joined without a
singularity. Its URDF is loaded through the same Pinocchio layer as the Transpressor
(``det J`` of Pinocchio's ``tool0`` Jacobian); its IKS come from an all-solutions
multi-start Newton search, and a Nelder-Mead waypoint search (:func:`search_waypoints`)
looks for a path along which ``det J`` keeps its sign (checked by dense sampling: there is
no closed-form ``det J`` to certify with, and a found path would contradict the literature).
"""

from __future__ import annotations

import sysconfig
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from .pinocchio_model import PinocchioModels, frame_jacobians, frame_placements, models_from_urdf_string
from .paths import joint_lifts


def example_robot_data_share() -> Path:
    """``share`` folder of example-robot-data 6.x (a data-only cmeel package)."""
    for base in {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}:
        share = Path(base) / "cmeel.prefix" / "share"
        if (share / "example-robot-data").is_dir():
            return share
    raise FileNotFoundError("example-robot-data is not installed (pip install example-robot-data)")


@lru_cache(maxsize=1)
def ur5_models() -> PinocchioModels:
    """Pinocchio model and geometry of the UR5, end frame ``tool0``."""
    share = example_robot_data_share()
    urdf = share / "example-robot-data" / "robots" / "ur_description" / "urdf" / "ur5_robot.urdf"
    return models_from_urdf_string(urdf.read_text(), "tool0", package_dirs=[str(share)])


def det_j(models: PinocchioModels, q) -> np.ndarray:
    """``det`` of Pinocchio's world-aligned ``tool0`` Jacobian, ``(k,)``."""
    return np.atleast_1d(np.linalg.det(frame_jacobians(models, np.atleast_2d(q))))


def all_ik(models: PinocchioModels, T: np.ndarray, starts: int = 400, iters: int = 80, seed: int = 0) -> np.ndarray:
    """All IKS found by damped Newton from ``starts`` random configurations (wrapped, distinct)."""
    rng = np.random.default_rng(seed)
    data = models.data()
    target = pin.SE3(T[:3, :3], T[:3, 3])
    found: list[np.ndarray] = []
    for q in rng.uniform(-np.pi, np.pi, (starts, models.model.nq)):
        for _ in range(iters):
            pin.framesForwardKinematics(models.model, data, q)
            err = pin.log6(data.oMf[models.tool_frame].actInv(target)).vector
            if np.linalg.norm(err) < 1e-13:
                break
            J = pin.computeFrameJacobian(models.model, data, q, models.tool_frame, pin.ReferenceFrame.LOCAL)
            dq = np.linalg.solve(J.T @ J + 1e-10 * np.eye(6), J.T @ err)
            q = q + dq * min(1.0, 0.5 / max(float(np.linalg.norm(dq)), 1e-300))  # trust region
        P = frame_placements(models, q)
        if np.linalg.norm(P[:3, 3] - T[:3, 3]) + np.linalg.norm(P[:3, :3] - T[:3, :3]) < 1e-10:
            q = np.mod(q + np.pi, 2 * np.pi) - np.pi
            if not any(np.max(np.abs(np.mod(q - f + np.pi, 2 * np.pi) - np.pi)) < 1e-6 for f in found):
                found.append(q)
    return np.array(sorted(found, key=tuple)).reshape(-1, 6)


class _Found(Exception):
    def __init__(self, x):
        super().__init__()
        self.x = np.array(x)


def _margin_along(det_along, W, sign, n=160):
    """Sampled ``min(sign * det J)`` along a polyline, the objective of the waypoint search."""
    t = np.linspace(0, 1, n)
    return min(float(np.min(sign * det_along(W[k], W[k + 1] - W[k], t))) for k in range(len(W) - 1))


def search_waypoints(det_along, accept, q0, lifts, sign, enough, max_waypoints=2, restarts=6, seed=0):
    """Place 1 to ``max_waypoints`` intermediate waypoints by Nelder-Mead on the sampled margin.

    ``det_along(q, dq, lam)`` evaluates ``det J`` on a segment; ``accept(W)`` returns a
    verdict object for a candidate polyline or ``None``. Returns ``(verdict, m)`` or ``(None, 0)``.
    (The Transpressor needs no search: :func:`transpressor.paths.find_path` constructs its paths.)
    """
    from scipy.optimize import minimize

    rng = np.random.default_rng(seed)
    for m in range(1, max_waypoints + 1):
        lam = np.linspace(0, 1, m + 2)[1:-1, None]
        for lift in lifts:
            straight = q0 + lam * (lift - q0)
            for r in range(restarts):
                x0 = (straight + (rng.normal(scale=0.5, size=straight.shape) if r else 0.0)).ravel()

                def objective(x, lift=lift):
                    margin = _margin_along(det_along, np.vstack([q0, x.reshape(m, 6), lift]), sign)
                    if margin > enough:
                        raise _Found(x)  # clearly positive: stop optimising, go check
                    return -margin

                try:
                    sol = minimize(objective, x0, method="Nelder-Mead", options={"maxfev": 1500, "xatol": 1e-4, "fatol": 1e-6})
                    x, margin = sol.x, -sol.fun
                except _Found as found:
                    x, margin = found.x, enough
                if margin > 0:
                    verdict = accept(np.vstack([q0, x.reshape(m, 6), lift]))
                    if verdict is not None:
                        return verdict, m
    return None, 0


def sign_preserving_path(models: PinocchioModels, q0: np.ndarray, q1: np.ndarray, keep: float = 0.05) -> np.ndarray | None:
    """Waypoints of a path along which ``sign(det J) det J`` stays above ``keep`` times the
    smaller end value, or ``None``.

    A sampled check alone is fooled where two factors of ``det J`` vanish at once (``det J``
    touches 0 without changing sign), so every sampled local minimum is refined by a
    bounded 1D minimisation before a path is accepted.
    """
    from scipy.optimize import minimize_scalar

    d0, d1 = det_j(models, np.stack([q0, q1]))
    sign = float(np.sign(d0))
    floor = keep * min(abs(d0), abs(d1))

    def det_along(q, dq, lam):
        return det_j(models, q + lam[:, None] * dq)

    def keeps_sign(W):
        t = np.linspace(0, 1, 2000)
        for a, b in zip(W[:-1], W[1:]):
            v = sign * det_along(a, b - a, t)
            if v.min() < floor:
                return None
            for i in np.flatnonzero((v[1:-1] <= v[:-2]) & (v[1:-1] <= v[2:])) + 1:
                res = minimize_scalar(
                    lambda x, a=a, b=b: sign * det_along(a, b - a, np.array([x]))[0],
                    bounds=(t[i - 1], t[i + 1]),
                    method="bounded",
                    options={"xatol": 1e-12},
                )
                if res.fun < floor:
                    return None
        return W

    lifts = list(joint_lifts(q0, q1))
    for lift in lifts:
        if keeps_sign(np.stack([q0, lift])) is not None:
            return np.stack([q0, lift])
    W, _m = search_waypoints(det_along, keeps_sign, q0, lifts[:3], sign, 2 * floor, max_waypoints=1, restarts=2)
    return W


def compare(poses: np.ndarray, starts: int = 400) -> list[dict]:
    """Per pose: the UR5's IKS count, ``det J`` signs and the path verdict for each same-sign pair."""
    models = ur5_models()
    rows = []
    for k, T in enumerate(poses):
        q = all_ik(models, T, starts=starts, seed=k)
        signs = np.sign(det_j(models, q)) if len(q) else np.zeros(0)
        pairs = [(i, j) for i in range(len(q)) for j in range(i + 1, len(q)) if signs[i] == signs[j]]
        joined = [(i, j) for i, j in pairs if sign_preserving_path(models, q[i], q[j]) is not None]
        rows.append({"pose": k, "iks": len(q), "positive": int((signs > 0).sum()), "same_sign_pairs": len(pairs), "joined": len(joined)})
    return rows


def ur5_test_poses(n: int = 3, seed: int = 0) -> np.ndarray:
    """Reachable UR5 poses from random configurations."""
    q = np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 6))
    return frame_placements(ur5_models(), q).reshape(-1, 4, 4)
