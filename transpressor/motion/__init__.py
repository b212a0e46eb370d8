"""Cuspidal-aware motion along Cartesian tool paths (issue 14).

``toolpath`` (linear / arc / polyline / file paths), ``tracking`` (every IKS branch, folds,
joint limits), ``stepcert`` (rigorous per-step certificates), ``planning`` (follow branches
and change solution without crossing a singularity).
"""

from .planning import Plan, Segment, plan
from .toolpath import ArcMove, LinearMove, Polyline, ToolPath, path_from_file
from .tracking import ASPECTS, Branch, Fold, Tracking, track

__all__ = [
    "ASPECTS", "ArcMove", "Branch", "Fold", "LinearMove", "Plan", "Polyline", "Segment",
    "ToolPath", "Tracking", "path_from_file", "plan", "track",
]
