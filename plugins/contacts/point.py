r"""Spatial point contact that neither slides nor moves on either surface (holonomic).

At grasp assembly the contact fixes a material point ``r_f`` of the pad (the pad point nearest
the object's centre) and a material point ``r_o`` of the object (the surface point in that
direction). The three rows keep them together,

.. math::  ω = (c + R_o\, r_o) - (o_f + R_f\, r_f) \quad (\text{object minus finger}),

so the force on the object is ``−λ``; its normal part is along the object's inward surface
normal. True spatial rolling is non-holonomic (paper §4.1); this model is for instantaneous
analysis and for grasps that do not roll far.

The rows, their Jacobian, the curvature and the force components broadcast over a leading batch
axis (``batched = True``), so the map solves a spatial hand's frontier as one batch.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from underact.description.types import PadAnnotation
from underact.kinematics import cross_matrix, matvec
from underact.objects import ObjectShape
from underact.plugins.contacts.base import ContactModel, FloatArray

if TYPE_CHECKING:
    from underact.kinematics import KinematicState
    from underact.model import HandModel

#: Weighted second-derivative terms of one frame, ``(r, weight, point)`` with ``r`` in world
#: axes, as :meth:`KinematicState.weighted_second_derivative_world` takes them.
Terms = list[tuple[FloatArray, FloatArray, bool]]


class SpatialPoint(ContactModel):
    """Point contact with no slip and no rolling: 3 rows, removes 3 DOF."""

    name = "point"
    motion = "spatial"
    rows = 3
    dof_removed = 3
    row_labels = ("x", "y", "z")
    batched = True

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

    # The rows of one state are computed once and shared by the residual and the Jacobian;
    # the curvature contracts the second derivatives with the multipliers as it builds them
    # (KinematicState.weighted_second_derivative), never forming the (3, nv, nv) tensors.
    def _rows(self, state: KinematicState) -> tuple[FloatArray, FloatArray]:
        """ω and Ω, ``(..., rows)`` and ``(..., rows, nv)`` (computed once per state)."""
        key = (id(self), "rows")
        out = state.memo.get(key)
        if out is None:
            out = self._compute_rows(state)
            state.memo[key] = out
        return out  # type: ignore[return-value]

    def _compute_rows(self, state: KinematicState) -> tuple[FloatArray, FloatArray]:
        return self._position_rows(state)

    def _world_points(self, state: KinematicState) -> tuple[FloatArray, FloatArray]:
        """``R_o r_o`` and ``R_f r_f``, the reference points from their frames' origins in
        world axes (once per state: the rows and the curvature share them)."""
        key = (id(self), "world points")
        out = state.memo.get(key)
        if out is None:
            out = (
                matvec(state.rotation(self.object_frame), self.object_point),
                matvec(state.rotation(self.pad_frame), self.finger_point),
            )
            state.memo[key] = out
        return out  # type: ignore[return-value]

    def _position_rows(self, state: KinematicState) -> tuple[FloatArray, FloatArray]:
        """The three position rows ``c + R_o r_o − o_f − R_f r_f`` and their Jacobian
        ``J_v − [R r]× J_ω`` of each point (:meth:`KinematicState.point_jacobian`)."""
        obj, pad = self.object_frame, self.pad_frame
        r_o, r_f = self._world_points(state)
        value = (state.position(obj) + r_o) - (state.position(pad) + r_f)
        j_o, j_f = state.jacobian(obj), state.jacobian(pad)
        jac = (j_o[..., :3, :] - cross_matrix(r_o) @ j_o[..., 3:, :]) - (
            j_f[..., :3, :] - cross_matrix(r_f) @ j_f[..., 3:, :]
        )
        return value, jac

    def residual(self, state: KinematicState) -> FloatArray:
        """The three rows [m], ``(..., 3)`` (batched)."""
        return self._rows(state)[0]

    def jacobian(self, state: KinematicState) -> FloatArray:
        """``∂ω/∂q``, ``(..., 3, nv)`` (batched)."""
        return self._rows(state)[1]

    def _second_derivative_terms(
        self, state: KinematicState, lam: FloatArray
    ) -> tuple[Terms, Terms]:
        """The weighted terms of ``Σ λ_k ∇²ω_k`` on the object's and on the pad's frame (for
        :meth:`KinematicState.weighted_second_derivative_world`): ``λ·∇²(c + R_o r_o)`` and
        ``−λ·∇²(o_f + R_f r_f)``."""
        w = np.asarray(lam)[..., :3]
        r_o, r_f = self._world_points(state)
        return [(r_o, w, True)], [(r_f, -w, True)]

    def curvature(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        """``Σ_k λ_k ∇²ω_k``, ``(..., nv, nv)``, symmetric (batched)."""
        if state.order < 2:
            raise RuntimeError("curvature needs a KinematicState of order 2")
        on_object, on_pad = self._second_derivative_terms(state, lam)
        out = state.weighted_second_derivative_world(self.object_frame, on_object)
        out += state.weighted_second_derivative_world(self.pad_frame, on_pad)
        first = self._first_order_curvature(state, lam)
        if first is not None:
            out += first
        sym = out + out.swapaxes(-1, -2)
        sym *= 0.5
        return sym

    def _first_order_curvature(self, state: KinematicState, lam: FloatArray) -> FloatArray | None:
        """Products of first derivatives in the curvature (``None``: none, as for the position
        rows)."""
        return None

    def inward_normal(self, state: KinematicState) -> FloatArray:
        """Unit normal into the object at the contact, world axes, ``(..., 3)``."""
        return -state.vector(self.object_frame, self.obj.outward_normal(self.object_point))

    def force_components(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        """``(N, S1, S2)`` [N] of ``F = −λ``: along the inward normal ``n``, along ``t1`` (the
        pad tangent made orthogonal to ``n``) and along ``t2 = n × t1`` (batched)."""
        force = -np.asarray(lam)[..., :3]
        n = self.inward_normal(state)
        t = state.vector(self.pad_frame, self.curve.t0)
        t1 = t - np.sum(t * n, axis=-1, keepdims=True) * n
        t1 = t1 / np.linalg.norm(t1, axis=-1, keepdims=True)
        t2 = np.cross(n, t1)
        return np.stack(
            [np.sum(force * n, axis=-1), np.sum(force * t1, axis=-1), np.sum(force * t2, axis=-1)],
            axis=-1,
        )

    def force_jacobian(
        self, state: KinematicState, lam: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        r"""Exact ``∂(N, S1, S2)/∂q`` and ``∂(N, S1, S2)/∂λ`` of :meth:`force_components`.

        With ``f = −λ_xyz``, ``n = −R_o n_o``, ``t = R_f t_0``, ``u = t − (t·n) n``,
        ``t1 = u/|u|`` and ``t2 = n × t1``:

        .. math::  ∂t_1 = (I − t_1 t_1ᵀ)\,∂u/|u|, \quad
                   ∂u = ∂t − n (nᵀ∂t + tᵀ∂n) − (t·n)\,∂n, \quad
                   ∂t_2 = −[t_1]_×\,∂n + [n]_×\,∂t_1,

        and ``∂F/∂q = fᵀ ∂(n, t1, t2)``, ``∂F/∂λ = −(n, t1, t2)ᵀ`` on the position rows (zero
        on any further row).
        """
        force = -np.asarray(lam, dtype=float)[:3]
        normal_local = self.obj.outward_normal(self.object_point)
        n = -state.vector(self.object_frame, normal_local)
        jn = -state.vector_jacobian(self.object_frame, normal_local)
        t = state.vector(self.pad_frame, self.curve.t0)
        jt = state.vector_jacobian(self.pad_frame, self.curve.t0)
        tn = float(t @ n)
        u = t - tn * n
        norm = float(np.linalg.norm(u))
        t1 = u / norm
        ju = jt - np.outer(n, n @ jt + t @ jn) - tn * jn
        jt1 = (np.eye(3) - np.outer(t1, t1)) @ ju / norm
        t2 = np.cross(n, t1)
        jt2 = -cross_matrix(t1) @ jn + cross_matrix(n) @ jt1
        dq = np.vstack([force @ jn, force @ jt1, force @ jt2])
        dlam = np.zeros((3, self.rows))
        dlam[:, :3] = -np.vstack([n, t1, t2])
        return dq, dlam
