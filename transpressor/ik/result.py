"""Result objects of the IK solvers."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .labels import generic_name


@dataclass(frozen=True)
class IKResult:
    """All inverse-kinematics solutions of one pose.

    Attributes
    ----------
    q : ``(k, 6)`` DH joint angles in radians, wrapped to ``(-pi, pi]``, sorted
        lexicographically; ``k`` may be 0 (unreachable pose).
    residuals : ``(k,)`` ``|p(q) - p_E| + ||R(q) - R_E||_F`` of each row.
    labels : ``(k, 4)`` int8, columns ``shoulder, elbow, sign_c3, sign_b`` (see :mod:`.labels`).
    infinite : the pose has a continuum of solutions; ``q`` is then empty.
    method : solver that produced the result.
    pose : the ``(4, 4)`` target (rotation projected onto SO(3)).
    config_names : configuration names given by a closed-form solver, if any.
    """

    q: np.ndarray
    residuals: np.ndarray
    labels: np.ndarray
    infinite: bool
    method: str
    pose: np.ndarray = field(repr=False)
    config_names: tuple[str, ...] | None = field(default=None, repr=False)

    @property
    def shoulder(self) -> np.ndarray:
        return self.labels[:, 0]

    @property
    def elbow(self) -> np.ndarray:
        return self.labels[:, 1]

    @property
    def sign_c3(self) -> np.ndarray:
        return self.labels[:, 2]

    @property
    def sign_b(self) -> np.ndarray:
        return self.labels[:, 3]

    @property
    def names(self) -> list[str]:
        """One configuration name per row (the paper's words where a closed form gave them)."""
        generic = [generic_name(*map(int, row)) for row in self.labels]
        if self.config_names is None:
            return generic
        # The paper's elbow up/down is a triangle orientation (Table 1: theta2 = pi/2 - alpha),
        # the general label is geometric (elbow above the shoulder-p5 line); both are kept.
        return [f"{c} (general labels: {g})" for c, g in zip(self.config_names, generic)]

    def __len__(self) -> int:
        return len(self.q)

    @property
    def count(self) -> int:
        """Number of isolated solutions (0 when :attr:`infinite`)."""
        return len(self.q)

    @property
    def classes(self) -> list[tuple[int, int]]:
        """Aspect class ``(sign c3, sign B)`` of each solution."""
        return [(int(c), int(b)) for c, b in zip(self.sign_c3, self.sign_b)]

    def table(self) -> str:
        """Plain-text table of the solutions."""
        if self.infinite:
            return "infinitely many solutions (a continuous family)"
        lines = [f"{self.count} solution(s) [{self.method}]"]
        if self.count:
            hdr = "  # " + "".join(f"{'theta' + str(i + 1):>10}" for i in range(6)) + "   residual  configuration"
            lines.append(hdr)
            for i, (q, r, n) in enumerate(zip(self.q, self.residuals, self.names)):
                lines.append(f"{i:3d} " + "".join(f"{v:10.5f}" for v in q) + f"  {r:9.1e}  {n}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {
            "count": self.count,
            "infinite": self.infinite,
            "method": self.method,
            "solutions": [
                {
                    "q": [float(v) for v in q],
                    "residual": float(r),
                    "name": n,
                    "shoulder": int(s),
                    "elbow": int(e),
                    "class": [int(c), int(b)],
                }
                for q, r, n, s, e, c, b in zip(
                    self.q, self.residuals, self.names, self.shoulder, self.elbow, self.sign_c3, self.sign_b
                )
            ],
        }
