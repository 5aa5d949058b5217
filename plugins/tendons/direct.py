r"""Direct drive: the actuator sets one joint's total angle, ``a(q) = 1ᵀ B θ_j``.

The default for a URDF without annotations (every joint directly actuated). ``α`` is in rad
(m for a prismatic joint); ``μ`` is the actuator's generalised force with the sign of a
constraint multiplier (``−μ`` is the torque the actuator applies).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from underact.description.types import TendonAnnotation
from underact.errors import ModelError
from underact.plugins.tendons.base import FloatArray, TendonRoute

if TYPE_CHECKING:
    from underact.kinematics import KinematicState
    from underact.model import HandModel


class DirectDrive(TendonRoute):
    """One joint driven directly by its own actuator."""

    name = "direct"
    batched = True
    linear = True  # curvature() is zero

    def __init__(self, tendon: TendonAnnotation, hand: HandModel) -> None:
        super().__init__(tendon, hand)
        if tendon.joint is None:
            raise ModelError(f"direct actuator {tendon.name!r} names no joint")
        joint = hand.joint(tendon.joint)
        self._unit = "length" if joint.urdf.type == "prismatic" else "angle"
        self._row = np.zeros(hand.n_theta)
        self._row[joint.coords] = joint.model.angle_row

    def unit(self) -> str:
        return self._unit

    def describe(self) -> str:
        return f"drives {self.tendon.joint} directly"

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
