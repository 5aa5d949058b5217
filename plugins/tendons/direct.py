r"""Direct drive: the actuator sets one joint's total angle, ``a(q) = 1ᵀ B θ_j``.

The default for a URDF without annotations (every joint directly actuated). ``α`` is in rad
(m for a prismatic joint); ``μ`` is the actuator's generalised force with the sign of a
constraint multiplier (``−μ`` is the torque the actuator applies).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from underact.errors import ModelError
from underact.plugins.tendons.base import FloatArray, TendonRoute

if TYPE_CHECKING:
    from underact.kinematics import KinematicState
    from underact.model import HandModel


class DirectDrive(TendonRoute):
    """One joint driven directly by its own actuator."""

    name = "direct"
    batched = True

    def bind(self, model: HandModel) -> None:
        if self.tendon.joint is None:
            raise ModelError(f"direct actuator {self.tendon.name!r} names no joint")
        joint = model.joint(self.tendon.joint)
        self._unit = "length" if joint.urdf.type == "prismatic" else "angle"
        self._row = np.zeros(model.n_theta)
        self._row[joint.coords] = joint.model.angle_row

    def unit(self, model: HandModel) -> str:
        return self._unit

    def joints(self) -> list[str]:
        return [self.tendon.joint] if self.tendon.joint else []

    def length(self, state: KinematicState) -> FloatArray:
        return np.asarray(state.q)[..., : self._row.size] @ self._row

    def jacobian(self, state: KinematicState) -> FloatArray:
        grad = np.zeros((*state.shape, state.nv))
        grad[..., : self._row.size] = self._row
        return grad

    def curvature(self, state: KinematicState, mu: float | FloatArray) -> FloatArray:
        return np.zeros((*state.shape, state.nv, state.nv))
