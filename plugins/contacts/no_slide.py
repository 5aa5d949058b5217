r"""Planar no-slide (welded) contact: the object is fixed to the pad at the contact.

Rows (3): the two position rows at the fixed pad point ``s_ref`` and the relative angle,

.. math::  ω_{ang} = (γ - γ_{ref}) - (ψ - ψ_{ref}) = 0 .

Adds no coordinate; removes 3 DOF. The contact also transmits a moment about z.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from underact.plugins.contacts.base import FloatArray
from underact.plugins.contacts.planar import PlanarDiscContact

if TYPE_CHECKING:
    from underact.kinematics import KinematicState


class PlanarNoSlide(PlanarDiscContact):
    """A disc welded to a planar pad at one point."""

    name = "no-slide"
    rows = 3
    dof_removed = 3
    n_coords = 0
    row_labels = ("x", "y", "angle")

    def set_reference(self, state: KinematicState) -> None:
        # The weld point is where the object's centre projects onto the pad.
        self.s_ref = self.curve.closest_parameter(self.object_centre_on_pad(state))
        super().set_reference(state)

    def residual(self, state: KinematicState) -> FloatArray:
        return self._rows(state)[0]

    def jacobian(self, state: KinematicState) -> FloatArray:
        return self._rows(state)[1]

    def curvature(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        return self._curvature3(state, lam, 1.0)

    def moment(self, state: KinematicState, lam: FloatArray) -> float:
        """The moment about z the weld transmits [N·m]."""
        force = -np.asarray(lam[:2])
        # Torque on the object about its centre from the angle row is +λ_ang; take away the
        # torque of the contact force applied at the contact point c − R n.
        n = state.vector(self.pad_frame, self.curve.normal(self.s_ref))[:2]
        arm = -self.obj.radius * n
        return float(lam[2] - (arm[0] * force[1] - arm[1] * force[0]))
