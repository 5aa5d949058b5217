r"""Spatial soft-finger contact: a point contact that also resists twist about the normal.

Rows (4): the three rows of :class:`~underact.plugins.contacts.point.SpatialPoint` and a
holonomic twist row. With ``b`` the pad tangent and ``c = n × b`` in the pad frame, and
``a = R_oᵀ R_f b`` fixed in the object at assembly,

.. math::  ω_4 = (R_o a) \cdot (R_f c),

zero at assembly, with gradient the relative rotation about the pad normal. Its multiplier is
the twisting moment [N·m] (``moment = −λ_4``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from underact.plugins.contacts.base import FloatArray
from underact.plugins.contacts.point import SpatialPoint

if TYPE_CHECKING:
    from underact.kinematics import KinematicState


class SpatialSoftFinger(SpatialPoint):
    """Point contact plus torsional friction about the normal: 4 rows, removes 4 DOF."""

    name = "soft-finger"
    rows = 4
    dof_removed = 4
    row_labels = ("x", "y", "z", "twist")

    def set_reference(self, state: KinematicState) -> None:
        super().set_reference(state)
        s = self.curve.closest_parameter(self.finger_point)
        n = self.curve.normal(s)
        self.finger_b = self.curve.tangent(s)
        self.finger_c = np.cross(n, self.finger_b)
        Rf = state.rotation(self.pad_frame)
        Ro = state.rotation(self.object_frame)
        self.object_a = Ro.T @ Rf @ self.finger_b

    def reference(self) -> dict[str, object]:
        out = super().reference()
        out["object_a"] = self.object_a.tolist()
        out["finger_c"] = self.finger_c.tolist()
        return out

    def _twist(
        self, state: KinematicState, order: int
    ) -> tuple[float, FloatArray, FloatArray | None]:
        a = state.vector(self.object_frame, self.object_a)
        c = state.vector(self.pad_frame, self.finger_c)
        ja = state.vector_jacobian(self.object_frame, self.object_a)
        jc = state.vector_jacobian(self.pad_frame, self.finger_c)
        value = float(a @ c)
        grad = ja.T @ c + jc.T @ a
        if order < 2:
            return value, grad, None
        ha = state.vector_hessian(self.object_frame, self.object_a)
        hc = state.vector_hessian(self.pad_frame, self.finger_c)
        cross = ja.T @ jc
        hess = np.einsum("k,kab->ab", c, ha) + np.einsum("k,kab->ab", a, hc) + cross + cross.T
        return value, grad, 0.5 * (hess + hess.T)

    def residual(self, state: KinematicState) -> FloatArray:
        return np.append(super().residual(state), self._twist(state, 1)[0])

    def jacobian(self, state: KinematicState) -> FloatArray:
        return np.vstack([super().jacobian(state), self._twist(state, 1)[1][None, :]])

    def curvature(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        _, _, hess = self._twist(state, 2)
        assert hess is not None
        return super().curvature(state, lam) + lam[3] * hess

    def moment(self, state: KinematicState, lam: FloatArray) -> float:
        """The twisting moment about the normal [N·m], ``−λ_4``."""
        return -float(lam[3])
