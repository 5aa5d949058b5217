r"""Spatial point contact that neither slides nor moves on either surface (holonomic).

At grasp assembly the contact fixes a material point ``r_f`` of the pad (the pad point nearest
the object's centre) and a material point ``r_o`` of the object (the surface point in that
direction). The three rows keep them together,

.. math::  ω = (c + R_o\, r_o) - (o_f + R_f\, r_f) \quad (\text{object minus finger}),

so the force on the object is ``−λ``; its normal part is along the object's inward surface
normal. True spatial rolling is non-holonomic (paper §4.1); this model is for instantaneous
analysis and for grasps that do not roll far.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from underact.description.types import PadAnnotation
from underact.objects import ObjectShape
from underact.plugins.contacts.base import ContactModel, FloatArray

if TYPE_CHECKING:
    from underact.kinematics import KinematicState
    from underact.model import HandModel


class SpatialPoint(ContactModel):
    """Point contact with no slip and no rolling: 3 rows, removes 3 DOF."""

    name = "point"
    motion = "spatial"
    rows = 3
    dof_removed = 3
    row_labels = ("x", "y", "z")

    def __init__(
        self, pad: PadAnnotation, obj: ObjectShape, hand: HandModel, coordinate_index: int
    ) -> None:
        super().__init__(pad, obj, hand, coordinate_index)
        self.finger_point = np.zeros(3)
        self.object_point = np.zeros(3)

    def set_reference(self, state: KinematicState) -> None:
        rot_f, origin_f = state.rotation(self.pad_frame), state.position(self.pad_frame)
        rot_o, origin_o = state.rotation(self.object_frame), state.position(self.object_frame)
        centre_local = rot_f.T @ (origin_o - origin_f)
        if self.pad.shape == "sphere" and self.pad.radius > 0.0:
            d = centre_local - self.curve.centre
            norm = float(np.linalg.norm(d))
            d = d / norm if norm > 0 else self.curve.n0
            self.finger_point = self.curve.centre + self.pad.radius * d
        else:
            self.finger_point = self.curve.point(self.curve.closest_parameter(centre_local))
        finger_world = origin_f + rot_f @ self.finger_point
        self.object_point = self.obj.project_to_surface(rot_o.T @ (finger_world - origin_o))

    def reference(self) -> dict[str, object]:
        return {
            "finger_point": self.finger_point.tolist(),
            "object_point": self.object_point.tolist(),
        }

    def residual(self, state: KinematicState) -> FloatArray:
        return state.point(self.object_frame, self.object_point) - state.point(
            self.pad_frame, self.finger_point
        )

    def jacobian(self, state: KinematicState) -> FloatArray:
        return state.point_jacobian(self.object_frame, self.object_point) - state.point_jacobian(
            self.pad_frame, self.finger_point
        )

    def curvature(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        hess = state.point_hessian(self.object_frame, self.object_point) - state.point_hessian(
            self.pad_frame, self.finger_point
        )
        out = np.einsum("k,kab->ab", lam[:3], hess)
        return 0.5 * (out + out.T)

    def inward_normal(self, state: KinematicState) -> FloatArray:
        """Unit normal into the object at the contact, world axes."""
        return -state.vector(self.object_frame, self.obj.outward_normal(self.object_point))

    def force_components(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        """``(N, S1, S2)`` [N] of ``F = −λ``: along the inward normal ``n``, along ``t1`` (the
        pad tangent made orthogonal to ``n``) and along ``t2 = n × t1``."""
        force = -np.asarray(lam[:3])
        n = self.inward_normal(state)
        t = state.vector(self.pad_frame, self.curve.t0)
        t1 = t - (t @ n) * n
        t1 = t1 / np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        return np.array([force @ n, force @ t1, force @ t2])
