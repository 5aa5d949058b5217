r"""Pulley route: constant moment arms, ``a(q) = a_0 − Σ_i r_i θ_i``.

``θ_i`` is the total angle of joint ``i`` (for a flexure, its total bending angle ``1ᵀ B θ``),
``r_i`` the moment arm [m] (positive: flexing shortens the tendon). Linear in ``q``, so the
curvature term ``μ ∇²a`` is zero. iHY: 9 mm at the proximal pulley, 4.25 mm at the flexure.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from underact.description.types import TendonAnnotation
from underact.plugins.tendons.base import FloatArray, TendonRoute

if TYPE_CHECKING:
    from underact.kinematics import KinematicState
    from underact.model import HandModel


class PulleyRoute(TendonRoute):
    """Tendon over pulleys of constant radius."""

    name = "pulley"
    batched = True
    linear = True  # curvature() is zero

    def __init__(self, tendon: TendonAnnotation, hand: HandModel) -> None:
        super().__init__(tendon, hand)
        self._row = np.zeros(hand.n_theta)
        for pulley in tendon.pulleys:
            joint = hand.joint(pulley.joint)
            self._row[joint.coords] -= pulley.radius * joint.model.angle_row

    def describe(self) -> str:
        return ", ".join(f"{p.joint} r={p.radius * 1e3:.4g} mm" for p in self.tendon.pulleys)

    def _gradient(self, state: KinematicState) -> FloatArray:
        grad = np.zeros((*state.shape, state.nv))
        grad[..., : self._row.size] = self._row
        return grad

    def length(self, state: KinematicState) -> FloatArray:
        return self.tendon.rest_length + np.asarray(state.q)[..., : self._row.size] @ self._row

    def jacobian(self, state: KinematicState) -> FloatArray:
        return self._gradient(state)

    def curvature(self, state: KinematicState, mu: float | FloatArray) -> FloatArray:
        return np.zeros((*state.shape, state.nv, state.nv))
