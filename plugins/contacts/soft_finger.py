r"""Spatial soft-finger contact: a point contact that also resists twist about the normal.

Rows (4): the three rows of :class:`~underact.plugins.contacts.point.SpatialPoint` and a
holonomic twist row. With ``b`` the pad tangent and ``c = n × b`` in the pad frame, and
``a = R_oᵀ R_f b`` fixed in the object at assembly,

.. math::  ω_4 = (R_o a) \cdot (R_f c),

zero at assembly, with gradient the relative rotation about the pad normal. Its multiplier is
the twisting moment [N·m] (``moment = −λ_4``). Batched as the point contact.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from underact.plugins.contacts.base import FloatArray
from underact.plugins.contacts.point import SpatialPoint, Terms

if TYPE_CHECKING:
    from underact.kinematics import KinematicState


class SpatialSoftFinger(SpatialPoint):
    """Point contact plus torsional friction about the normal: 4 rows, removes 4 DOF."""

    name = "soft-finger"
    rows = 4
    dof_removed = 4
    row_labels = ("x", "y", "z", "twist")
    batched = True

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

    def _twist_vectors(self, state: KinematicState) -> tuple[FloatArray, ...]:
        """``a = R_o a_o`` and ``c = R_f c_f`` (world, ``(..., 3)``) with their Jacobians
        ``(..., 3, nv)`` (computed once per state)."""
        key = (id(self), "twist vectors")
        out = state.memo.get(key)
        if out is None:
            obj, pad = self.object_frame, self.pad_frame
            out = (
                state.vector(obj, self.object_a),
                state.vector_jacobian(obj, self.object_a),
                state.vector(pad, self.finger_c),
                state.vector_jacobian(pad, self.finger_c),
            )
            state.memo[key] = out
        return out  # type: ignore[return-value]

    def _compute_rows(self, state: KinematicState) -> tuple[FloatArray, FloatArray]:
        """The position rows and the twist row ``a·c`` with gradient ``J_aᵀ c + J_cᵀ a``."""
        value, jac = self._position_rows(state)
        a, ja, c, jc = self._twist_vectors(state)
        twist = np.sum(a * c, axis=-1)
        grad = (c[..., None, :] @ ja)[..., 0, :] + (a[..., None, :] @ jc)[..., 0, :]
        return (
            np.concatenate([value, twist[..., None]], axis=-1),
            np.concatenate([jac, grad[..., None, :]], axis=-2),
        )

    def _second_derivative_terms(
        self, state: KinematicState, lam: FloatArray
    ) -> tuple[Terms, Terms]:
        r"""The position rows' terms and those of the twist row,
        ``λ_4 ∇²(a·c) = λ_4 (c·∇²a + a·∇²c + J_aᵀ J_c + J_cᵀ J_a)``: ``λ_4 c`` on the object's
        vector ``a``, ``λ_4 a`` on the pad's vector ``c`` (the products of first derivatives
        in :meth:`_first_order_curvature`)."""
        on_object, on_pad = super()._second_derivative_terms(state, lam)
        a, _, c, _ = self._twist_vectors(state)  # R_o a_o and R_f c_f: the terms' vectors
        k4 = np.asarray(lam)[..., 3, None]
        on_object.append((a, k4 * c, False))
        on_pad.append((c, k4 * a, False))
        return on_object, on_pad

    def _first_order_curvature(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        """``λ_4 (J_aᵀ J_c + J_cᵀ J_a)``."""
        _, ja, _, jc = self._twist_vectors(state)
        cross = ja.swapaxes(-1, -2) @ jc
        return np.asarray(np.asarray(lam)[..., 3, None, None] * (cross + cross.swapaxes(-1, -2)))

    def moment(self, state: KinematicState, lam: FloatArray) -> float:
        """The twisting moment about the normal [N·m], ``−λ_4``."""
        return -float(lam[3])
