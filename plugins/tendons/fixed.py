r"""Fixed route: a linear combination of joint coordinates, ``a(q) = a_0 + Σ_i c_i q_i``.

MuJoCo's ``<tendon><fixed>`` (``length = Σ coef_i · q_i``) and the input of a mimic synergy
(:func:`underact.description.parse.synergy_inputs`). ``q_i`` is the total coordinate of joint
``i`` [rad or m] (for a flexure, its total bending angle ``1ᵀ B θ``); ``c_i`` is in the
tendon's unit per unit of ``q_i``. ``α`` is in rad when every joint crossed is revolute or
continuous, in m when every one is prismatic (a mix is refused: its ``α`` would have no
unit). Linear in ``q``, so the curvature term ``μ ∇²a`` is zero. Unlike a pulley route, no
sign convention is implied: which way closes the hand is found from the hand's geometry
(``docs/vendor-hands.md``).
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


class FixedRoute(TendonRoute):
    """A tendon whose length is a fixed linear combination of joint coordinates."""

    name = "fixed"
    batched = True
    linear = True  # curvature() is zero

    def __init__(self, tendon: TendonAnnotation, hand: HandModel) -> None:
        super().__init__(tendon, hand)
        if not tendon.coefficients:
            raise ModelError(f"{tendon.source}: fixed tendon {tendon.name!r} crosses no joint")
        self._row = np.zeros(hand.n_theta)
        kinds = set()
        for joint_name, coefficient in tendon.coefficients:
            joint = hand.joint(joint_name)
            kinds.add("length" if joint.urdf.type == "prismatic" else "angle")
            self._row[joint.coords] += coefficient * joint.model.angle_row
        if len(kinds) > 1:
            raise ModelError(
                f"{tendon.source}: fixed tendon {tendon.name!r} crosses revolute and prismatic "
                "joints, so its input has no one unit; split it or use a pulley route"
            )
        self._unit = kinds.pop()

    def unit(self) -> str:
        return self._unit

    def joints(self) -> list[str]:
        return [name for name, _ in self.tendon.coefficients]

    def describe(self) -> str:
        unit = "rad" if self._unit == "angle" else "m"
        terms = " + ".join(f"{c:.4g}·{name}" for name, c in self.tendon.coefficients)
        offset = f" {self.tendon.rest_length:+.4g} {unit}" if self.tendon.rest_length else ""
        return f"α = {terms}{offset}"

    def length(self, state: KinematicState) -> FloatArray:
        return self.tendon.rest_length + np.asarray(state.q)[..., : self._row.size] @ self._row

    def jacobian(self, state: KinematicState) -> FloatArray:
        grad = np.zeros((*state.shape, state.nv))
        grad[..., : self._row.size] = self._row
        return grad

    def curvature(self, state: KinematicState, mu: float | FloatArray) -> FloatArray:
        return np.zeros((*state.shape, state.nv, state.nv))
