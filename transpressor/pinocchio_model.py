"""Pinocchio models built from the generated URDF (FK and Jacobians of ``tool0``)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin

from .dh import as_joint_batch
from .urdf import generate_urdf


@dataclass(frozen=True)
class PinocchioModels:
    """A Pinocchio kinematic model with its visual and collision geometry."""

    model: pin.Model
    visual: pin.GeometryModel
    collision: pin.GeometryModel
    tool_frame: int

    def data(self) -> pin.Data:
        """A fresh ``Data`` for :attr:`model` (Pinocchio keeps state in ``Data``, not ``Model``)."""
        return self.model.createData()


def models_from_urdf_string(xml: str, tool_frame: str = "tool0", package_dirs: list[str] | None = None) -> PinocchioModels:
    """Build model and geometry models from URDF text; ``package_dirs`` resolve ``package://`` meshes."""
    model = pin.buildModelFromXML(xml)
    dirs = list(package_dirs or [])
    visual = pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.VISUAL, package_dirs=dirs)
    collision = pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.COLLISION, package_dirs=dirs)
    if not model.existFrame(tool_frame):
        raise ValueError(f"URDF has no frame named {tool_frame!r}")
    return PinocchioModels(model, visual, collision, model.getFrameId(tool_frame))


@lru_cache(maxsize=64)
def transpressor_models(a2: float, d4: float, a5: float, d1: float) -> PinocchioModels:
    """Cached Pinocchio models of one Transpressor design."""
    return models_from_urdf_string(generate_urdf(a2, d4, a5, d1))


def frame_placements(models: PinocchioModels, q, frame: int | None = None) -> np.ndarray:
    """Homogeneous placement of ``frame`` (default ``tool0``): ``(4, 4)`` or ``(N, 4, 4)``."""
    qs, single = as_joint_batch(q)
    fid = models.tool_frame if frame is None else frame
    data = models.data()
    out = np.empty((len(qs), 4, 4))
    for n, qn in enumerate(qs):
        pin.framesForwardKinematics(models.model, data, qn)
        out[n] = data.oMf[fid].homogeneous
    return out[0] if single else out


def frame_jacobians(models: PinocchioModels, q, reference=pin.ReferenceFrame.LOCAL_WORLD_ALIGNED) -> np.ndarray:
    """6x6 Jacobian(s) of ``tool0``, rows ``(v, omega)``, in ``reference`` (default world-aligned)."""
    qs, single = as_joint_batch(q)
    data = models.data()
    out = np.empty((len(qs), 6, 6))
    for n, qn in enumerate(qs):
        out[n] = pin.computeFrameJacobian(models.model, data, qn, models.tool_frame, reference)
    return out[0] if single else out
