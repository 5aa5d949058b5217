r"""Shared mechanics of a planar pad touching a round object (disc of radius ``R``).

With ``p(q, s)`` the pad point and ``n(q, s)`` its outward normal in the world, the object's
centre ``c`` must sit at ``p + R n``; the two *position rows* are

.. math::  ω_{xy} = c - p(q, s) - R\, n(q, s) \quad (\text{object side minus finger side}),

so the force on the object is ``F = −λ_{xy}``, with normal part ``F·n`` (> 0 pushes) and
shear part ``F·t``. Angles are measured about the world z axis: ``γ`` of the pad normal,
``ψ`` of the object.

Every derivative here broadcasts over a leading batch axis (``batched = True``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from underact.description.types import PadAnnotation
from underact.objects import ObjectShape
from underact.plugins.contacts.base import (
    ContactForce,
    ContactModel,
    FloatArray,
    angle_derivatives,
    pad_normal_derivatives,
    pad_point_derivatives,
    wrap_angle,
)

if TYPE_CHECKING:
    from underact.kinematics import KinematicState


class PlanarDiscContact(ContactModel):
    """Base of planar contacts between a pad and a disc-shaped object."""

    motion = "planar"
    batched = True

    def __init__(self, pad: PadAnnotation, obj: ObjectShape) -> None:
        super().__init__(pad, obj)
        self.s_ref = 0.0
        self.gamma_ref = 0.0
        self.psi_ref = 0.0
        self.sigma = 1.0

    def _s_index(self) -> int | None:
        return self.param_index if self.n_params else None

    # The geometry of one state is computed once, with second derivatives when the state has
    # them, and shared by the residual, Jacobian and curvature (and, for the object, by every
    # contact of the grasp).
    def _pad_geometry(
        self, state: KinematicState
    ) -> tuple[tuple[FloatArray, FloatArray, FloatArray | None], ...]:
        """Pad point and pad normal, each with its first and second derivatives."""
        key = (id(self), "pad")
        out = state.memo.get(key)
        if out is None:
            second = state.order >= 2
            s, index = self._s(state), self._s_index()
            out = (
                pad_point_derivatives(state, self.pad_frame, self.curve, s, index, second=second),
                pad_normal_derivatives(state, self.pad_frame, self.curve, s, index, second=second),
            )
            state.memo[key] = out
        return out  # type: ignore[return-value]

    def _object_geometry(
        self, state: KinematicState
    ) -> tuple[
        FloatArray, FloatArray, FloatArray | None, FloatArray, FloatArray, FloatArray | None
    ]:
        """Object centre ``c`` and angle ``ψ`` (of its x axis about z), with derivatives."""
        key = ("planar object", self.object_frame)
        out = state.memo.get(key)
        if out is None:
            f, second = self.object_frame, state.order >= 2
            origin, ex = np.zeros(3), np.array([1.0, 0.0, 0.0])
            c = state.position(f)
            jc = state.point_jacobian(f, origin)
            hc = state.point_hessian(f, origin) if second else None
            ho = state.vector_hessian(f, ex) if second else None
            psi = angle_derivatives(state.vector(f, ex), state.vector_jacobian(f, ex), ho)
            out = (c, jc, hc, *psi)
            state.memo[key] = out
        return out  # type: ignore[return-value]

    def _position_rows(
        self, state: KinematicState, second: bool = True
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """``c − p − R n`` (x, y) with derivatives (second ones when the state has them)."""
        key = (id(self), "position")
        out = state.memo.get(key)
        if out is None:
            (p, jp, hp), (n, jn, hn) = self._pad_geometry(state)
            c, jc, hc, *_ = self._object_geometry(state)
            R = self.obj.radius
            value = (c - p - R * n)[..., :2]
            jac = (jc - jp - R * jn)[..., :2, :]
            hess = None
            if hp is not None and hn is not None and hc is not None:
                hess = (hc - hp - R * hn)[..., :2, :, :]
            out = (value, jac, hess)
            state.memo[key] = out
        return out  # type: ignore[return-value]

    def _angles(
        self, state: KinematicState, second: bool = True
    ) -> tuple[
        FloatArray, FloatArray, FloatArray | None, FloatArray, FloatArray, FloatArray | None
    ]:
        """``γ`` (pad normal) and ``ψ`` (object x axis) about z, with derivatives."""
        key = (id(self), "angles")
        out = state.memo.get(key)
        if out is None:
            _, (n, jn, hn) = self._pad_geometry(state)
            out = (*angle_derivatives(n, jn, hn), *self._object_geometry(state)[3:])
            state.memo[key] = out
        return out  # type: ignore[return-value]

    def set_reference(self, state: KinematicState) -> None:
        s = float(self._s(state))
        gamma, _, _, psi, _, _ = self._angles(state)
        self.s_ref = s
        self.gamma_ref = float(gamma)
        self.psi_ref = float(psi)
        n = state.vector(self.pad_frame, self.curve.normal(s))
        t = state.vector(self.pad_frame, self.curve.tangent(s))
        self.sigma = 1.0 if np.cross(t, n)[2] >= 0.0 else -1.0

    def reference(self) -> dict[str, object]:
        return {
            "s_ref": self.s_ref,
            "gamma_ref": self.gamma_ref,
            "psi_ref": self.psi_ref,
            "sigma": self.sigma,
        }

    def initial_params(self, state: KinematicState) -> FloatArray:
        if not self.n_params:
            return np.zeros(0)
        oMf = state.data.oMf[self.pad_frame]
        centre_local = oMf.rotation.T @ (state.position(self.object_frame) - oMf.translation)
        return np.array([self.curve.closest_parameter(centre_local)])

    def param_bounds(self) -> tuple[FloatArray, FloatArray]:
        if not self.n_params:
            return np.zeros(0), np.zeros(0)
        return np.array([0.0]), np.array([self.curve.length])

    def param_labels(self) -> list[str]:
        return [f"{self.pad.name}.s"] if self.n_params else []

    def split_force(self, state: KinematicState, lam: FloatArray) -> ContactForce:
        s = self._s(state)
        n = state.vector(self.pad_frame, self.curve.normal(s))[:2]
        t = state.vector(self.pad_frame, self.curve.tangent(s))[:2]
        force = -np.asarray(lam[:2])
        normal = float(force @ n)
        along = float(force @ t)
        return ContactForce(normal, along * t, self._moment(state, lam, force), (along,))

    def force_components(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        """``(N, S)`` [N]: ``N = −λ_xy·n``, ``S = −λ_xy·t`` (batched)."""
        s = self._s(state)
        n = state.vector(self.pad_frame, self.curve.normal(s))[..., :2]
        t = state.vector(self.pad_frame, self.curve.tangent(s))[..., :2]
        force = -np.asarray(lam)[..., :2]
        return np.stack([np.sum(force * n, axis=-1), np.sum(force * t, axis=-1)], axis=-1)

    def force_jacobian(
        self, state: KinematicState, lam: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Exact ``∂(N, S)/∂q`` and ``∂(N, S)/∂λ``: ``N = −λ_xy·n``, ``S = −λ_xy·t``."""
        s = self._s(state)
        n, jn, _ = pad_normal_derivatives(state, self.pad_frame, self.curve, s, self._s_index())
        t_local = self.curve.tangent(s)
        t = state.vector(self.pad_frame, t_local)
        jt = state.vector_jacobian(self.pad_frame, t_local)
        index = self._s_index()
        if index is not None:
            jt[:, index] += state.vector(self.pad_frame, self.curve.dtangent(s))
        lam_xy = np.asarray(lam[:2])
        dq = np.vstack([-lam_xy @ jn[:2], -lam_xy @ jt[:2]])
        dlam = np.zeros((2, self.rows))
        dlam[0, :2] = -n[:2]
        dlam[1, :2] = -t[:2]
        return dq, dlam

    def _moment(self, state: KinematicState, lam: FloatArray, force: FloatArray) -> float | None:
        return None

    @staticmethod
    def _contract(lam: FloatArray, hess: FloatArray) -> FloatArray:
        out = np.einsum("...k,...kab->...ab", lam, hess)
        return 0.5 * (out + np.swapaxes(out, -1, -2))

    def _rows(
        self, state: KinematicState, last: tuple[FloatArray, FloatArray, FloatArray | None]
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """The two position rows and a third row ``last`` (value, gradient, Hessian)."""
        pos, jpos, hpos = self._position_rows(state, second=last[2] is not None)
        value = np.concatenate([pos, np.asarray(last[0])[..., None]], axis=-1)
        jac = np.concatenate([jpos, last[1][..., None, :]], axis=-2)
        return value, jac, hpos

    def _curvature3(
        self, state: KinematicState, lam: FloatArray, third: FloatArray | None
    ) -> FloatArray:
        """``Σ λ_i ∇²ω_i`` over the two position rows and a third row of Hessian ``third``."""
        _, _, hpos = self._position_rows(state)
        if hpos is None or third is None:
            raise RuntimeError("curvature needs a KinematicState of order 2")
        lam = np.asarray(lam)
        return self._contract(lam[..., :2], hpos) + lam[..., 2, None, None] * third

    def _angle_row(
        self, state: KinematicState, second: bool = True
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """``(γ − γ_ref) − (ψ − ψ_ref)`` [rad] with its derivatives."""
        gamma, jg, hg, psi, jpsi, hpsi = self._angles(state, second)
        value = wrap_angle(gamma - self.gamma_ref) - wrap_angle(psi - self.psi_ref)
        hess = None if hg is None or hpsi is None else hg - hpsi
        return value, jg - jpsi, hess
