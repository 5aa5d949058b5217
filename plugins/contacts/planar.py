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
from underact.kinematics import cross_matrix, matvec
from underact.objects import ObjectShape
from underact.plugins.contacts.base import (
    ContactModel,
    Derivatives,
    FloatArray,
    _on_pad,
    angle_derivatives,
    wrap_angle,
)

if TYPE_CHECKING:
    from underact.kinematics import KinematicState
    from underact.model import HandModel

_EX = np.array([1.0, 0.0, 0.0])  # the object's x axis, whose angle is ψ


class PlanarDiscContact(ContactModel):
    """Base of planar contacts between a pad and a disc-shaped object."""

    motion = "planar"
    batched = True

    def __init__(
        self, pad: PadAnnotation, obj: ObjectShape, hand: HandModel, coordinate_index: int
    ) -> None:
        super().__init__(pad, obj, hand, coordinate_index)
        self.s_ref = 0.0
        self.gamma_ref = 0.0
        self.psi_ref = 0.0
        self.sigma = 1.0
        # Whether the pad normal's in-plane length changes along the pad (a curved pad whose
        # normal or tangent leaves the x-y plane): only then has ∂²γ a first-order part (links
        # of a planar hand turn about z only, which keeps in-plane lengths; see
        # _angle_first_order).
        curve = self.curve
        self._curved = curve.rho > 0.0  # else n' = r'' = n'' = 0 along the pad
        self._normal_leaves_plane = curve.rho > 0.0 and (
            abs(curve.n0[2]) > 1e-12 or abs(curve.t0[2]) > 1e-12
        )

    def _s_index(self) -> int | None:
        """The tangent column of the contact parameter ``s`` (``None`` when it is fixed)."""
        return self.coords.start if self.n_coords else None

    # The geometry of one state is computed once and shared by the residual, the Jacobian and
    # the curvature (and, for the object, by every contact of the grasp). The curvature needs
    # no second-derivative tensors: it contracts them with the multipliers as it builds them
    # (KinematicState.weighted_second_derivative).
    def _curve_vectors(self, state: KinematicState) -> tuple[FloatArray, ...]:
        """The pad curve at the contact's ``s`` (pad frame): ``s``, ``r``, ``n``, ``r'``,
        ``n'``, ``r''``, ``n''``, evaluated once per state (read-only: shared by the rows, the
        curvature and the forces)."""
        key = (id(self), "curve")
        out = state.memo.get(key)
        if out is None:
            s = self.contact_parameter(state)
            out = (s, *self.curve.vectors(s))
            state.memo[key] = out
        return out  # type: ignore[return-value]

    def _world_vectors(
        self, state: KinematicState
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
        """``R r``, ``R n``, ``R r'`` and (a curved pad only; ``None`` on a straight one, where
        ``n' = 0``) ``R n'`` of :meth:`_curve_vectors` in world axes, ``R`` the pad frame's
        rotation, once per state: the rows and the curvature share them."""
        key = (id(self), "world")
        out = state.memo.get(key)
        if out is None:
            _, r, n, r1, n1, _, _ = self._curve_vectors(state)
            rot = state.rotation(self.pad_frame)
            n1_world = matvec(rot, n1) if self._curved else None
            out = (matvec(rot, r), matvec(rot, n), matvec(rot, r1), n1_world)
            state.memo[key] = out
        return out  # type: ignore[return-value]

    def _pad_geometry(
        self, state: KinematicState, second: bool = False
    ) -> tuple[tuple[FloatArray, FloatArray, FloatArray | None], ...]:
        """Pad point and pad normal, each with its first (and, if ``second``, second)
        derivatives (:func:`pad_point_derivatives`, :func:`pad_normal_derivatives`)."""
        key = (id(self), "pad", second)
        out = state.memo.get(key)
        if out is None and second:
            _, r, n, r1, n1, r2, n2 = self._curve_vectors(state)
            index, frame = self._s_index(), self.pad_frame
            out = (
                _on_pad(state, frame, r, r1, r2, index, point=True, second=True),
                _on_pad(state, frame, n, n1, n2, index, point=False, second=True),
            )
            state.memo[key] = out
        elif out is None:  # first derivatives: _on_pad's, from the world vectors at hand
            r, n, r1, n1 = self._world_vectors(state)
            jac = state.jacobian(self.pad_frame)
            omega = jac[..., 3:, :]
            p = state.position(self.pad_frame) + r
            jp = jac[..., :3, :] - cross_matrix(r) @ omega  # ∂(o + R r) = J_v + ω × R r
            jn = -cross_matrix(n) @ omega  # ∂(R n) = ω × R n
            index = self._s_index()
            if index is not None:  # the s column: R r', R n' (n' = 0 on a straight pad)
                jp[..., :, index] += r1
                if n1 is not None:
                    jn[..., :, index] += n1
            out = ((p, jp, None), (n, jn, None))
            state.memo[key] = out
        return out  # type: ignore[return-value]

    def _object_geometry(
        self, state: KinematicState, second: bool = False
    ) -> tuple[FloatArray, ...]:
        """Object centre ``c`` with its Jacobian (and Hessian), the object's x axis ``o`` with
        its Jacobian, and its angle ``ψ`` about z with gradient (and Hessian)."""
        key = ("planar object", self.object_frame, second)
        out = state.memo.get(key)
        if out is None:
            f = self.object_frame
            origin, ex = np.zeros(3), _EX
            c = state.position(f)
            # the centre's Jacobian is the frame's linear rows (a view: read, never written)
            jc = state.point_jacobian(f, origin) if second else state.jacobian(f)[..., :3, :]
            hc = state.point_hessian(f, origin) if second else None
            o = state.vector(f, ex)
            jo = -cross_matrix(o) @ state.jacobian(f)[..., 3:, :]  # vector_jacobian(f, ex)
            ho = state.vector_hessian(f, ex) if second else None
            out = (c, jc, hc, o, jo, *angle_derivatives(o, jo, ho))
            state.memo[key] = out
        return out  # type: ignore[return-value]

    def position_rows(self, state: KinematicState, second: bool = False) -> Derivatives:
        """The two position rows ``c − p − R n`` (x, y) with their Jacobian and, if
        ``second``, their Hessian tensor ``(..., 2, nv, nv)`` (computed once per state)."""
        key = (id(self), "position", second)
        out = state.memo.get(key)
        if out is None:
            (p, jp, hp), (n, jn, hn) = self._pad_geometry(state, second)
            c, jc, hc, *_ = self._object_geometry(state, second)
            R = self.obj.radius
            value = (c - p - R * n)[..., :2]
            jac = (jc - jp - R * jn)[..., :2, :]
            hess = None
            if hp is not None and hn is not None and hc is not None:
                hess = (hc - hp - R * hn)[..., :2, :, :]
            out = Derivatives(value, jac, hess)
            state.memo[key] = out
        return out

    def _angles(
        self, state: KinematicState, second: bool = False
    ) -> tuple[
        FloatArray, FloatArray, FloatArray | None, FloatArray, FloatArray, FloatArray | None
    ]:
        """``γ`` (pad normal) and ``ψ`` (object x axis) about z, with derivatives."""
        key = (id(self), "angles", second)
        out = state.memo.get(key)
        if out is None:
            _, (n, jn, hn) = self._pad_geometry(state, second)
            out = (*angle_derivatives(n, jn, hn), *self._object_geometry(state, second)[5:])
            state.memo[key] = out
        return out  # type: ignore[return-value]

    def _curvature3(self, state: KinematicState, lam: FloatArray, kappa: float) -> FloatArray:
        r"""``Σ λ_i ∇²ω_i`` of the two position rows and a third row ``κ (Δγ − Δψ)``.

        With ``w = (λ_x, λ_y, 0)``, ``u = (−n_y, n_x, 0)/|n|²`` (so that ``∇²γ = u·∇²n`` plus
        first-order terms) and ``v`` the same for the object's x axis ``o``:

        .. math::  w·∇²c − w·∇²p + (κλ_3 u − R w)·∇²n − κλ_3 v·∇²o
                   + κλ_3 (Γ_γ − Γ_ψ),

        ``Γ`` the first-order part of an angle's Hessian (see :func:`angle_derivatives`); the
        pad parameter ``s`` adds its mixed and second derivatives of ``p`` and ``n``.
        """
        if state.order < 2:
            raise RuntimeError("curvature needs a KinematicState of order 2")
        lam = np.asarray(lam)
        index = self._s_index()
        *_, r2_local, n2_local = self._curve_vectors(state)
        r, n_world, r1, n1 = self._world_vectors(state)
        _, (n, jn, _) = self._pad_geometry(state)
        w = np.zeros((*state.shape, 3))
        w[..., :2] = lam[..., :2]
        k3 = kappa * lam[..., 2, None]
        u = _angle_weight(n)
        v = self._object_angle_weight(state)
        w_p, w_n = -w, k3 * u - self.obj.radius * w
        pad, obj = self.pad_frame, self.object_frame
        out = state.weighted_second_derivative_world(pad, [(r, w_p, True), (n_world, w_n, False)])
        o = self._object_geometry(state)[3]  # R_o e_x
        out += state.weighted_second_derivative_world(obj, [(None, w, True), (o, -k3 * v, False)])
        if self._normal_leaves_plane:
            out += k3[..., None] * _angle_first_order(n, jn)
        if index is not None:
            # the pad parameter: ∂²x/∂s∂q_b = ω_b × R r', so w·(…) = (R r' × w)·ω_b, and
            # ∂²x/∂s² = R r'' (x = p with r the pad point, x = n with r the normal)
            # (a straight pad, ρ = 0: n' = r'' = n'' = 0, and their terms are left out)
            axis = matvec(cross_matrix(r1), w_p)
            if n1 is not None:  # a curved pad
                axis = axis + matvec(cross_matrix(n1), w_n)
            mixed = (axis[..., None, :] @ state.jacobian(pad)[..., 3:, :])[..., 0, :]
            out[..., :, index] += 2.0 * mixed  # symmetrised below: both the row and the column
            if self._curved:
                rot = state.rotation(pad)
                out[..., index, index] += np.sum(
                    w_p * matvec(rot, r2_local) + w_n * matvec(rot, n2_local),
                    axis=-1,
                )
        sym = out + out.swapaxes(-1, -2)
        sym *= 0.5
        return sym

    def _object_angle_weight(self, state: KinematicState) -> FloatArray:
        """:func:`_angle_weight` of the object's x axis (once per state, for every contact)."""
        key = ("planar object angle weight", self.object_frame)
        out = state.memo.get(key)
        if out is None:
            out = _angle_weight(self._object_geometry(state)[3])
            state.memo[key] = out
        return out

    def set_reference(self, state: KinematicState) -> None:
        s = float(self.contact_parameter(state))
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

    def initial_coordinates(self, state: KinematicState) -> FloatArray:
        """The pad point nearest the object's centre (when the contact has ``s``)."""
        if not self.n_coords:
            return np.zeros(0)
        return np.array([self.curve.closest_parameter(self.object_centre_on_pad(state))])

    def limits(self) -> tuple[FloatArray, FloatArray]:
        """``s ∈ [0, length]``: the pad's extent."""
        if not self.n_coords:
            return np.zeros(0), np.zeros(0)
        return np.array([0.0]), np.array([self.curve.length])

    def coordinate_labels(self) -> list[str]:
        """``PAD.s`` when the contact has its position along the pad as a coordinate."""
        return [f"{self.pad.name}.s"] if self.n_coords else []

    def force_components(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        """``(N, S)`` [N]: ``N = −λ_xy·n``, ``S = −λ_xy·t`` (batched)."""
        s = self.contact_parameter(state)
        n = state.vector(self.pad_frame, self.curve.normal(s))[..., :2]
        t = state.vector(self.pad_frame, self.curve.tangent(s))[..., :2]
        force = -np.asarray(lam)[..., :2]
        return np.stack([np.sum(force * n, axis=-1), np.sum(force * t, axis=-1)], axis=-1)

    def force_jacobian(
        self, state: KinematicState, lam: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Exact ``∂(N, S)/∂q`` and ``∂(N, S)/∂λ``: ``N = −λ_xy·n``, ``S = −λ_xy·t``."""
        s = self.contact_parameter(state)
        _, (n, jn, _) = self._pad_geometry(state)  # first derivatives, shared with the rows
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

    def _rows(self, state: KinematicState) -> tuple[FloatArray, FloatArray]:
        """ω and Ω: the two position rows and the contact's third row (:meth:`_third_row`)."""
        key = (id(self), "rows")
        out = state.memo.get(key)
        if out is None:
            pos, jpos, _ = self.position_rows(state)
            value, grad, _ = self._third_row(state)
            out = (
                np.concatenate([pos, np.asarray(value)[..., None]], axis=-1),
                np.concatenate([jpos, grad[..., None, :]], axis=-2),
            )
            state.memo[key] = out
        return out  # type: ignore[return-value]

    def _third_row(self, state: KinematicState) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """The third row's value and gradient (rolling: equal arc lengths; welded: angle)."""
        return self._angle_row(state)

    def _angle_row(
        self, state: KinematicState, second: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """``(γ − γ_ref) − (ψ − ψ_ref)`` [rad] with its derivatives."""
        gamma, jg, hg, psi, jpsi, hpsi = self._angles(state, second)
        value = wrap_angle(gamma - self.gamma_ref) - wrap_angle(psi - self.psi_ref)
        hess = None if hg is None or hpsi is None else hg - hpsi
        return value, jg - jpsi, hess


def _angle_weight(v: FloatArray) -> FloatArray:
    """``(−v_y, v_x, 0)/(v_x² + v_y²)``: ``∂²atan2(v_y, v_x)`` is this weight on ``∂²v`` plus
    first-order terms."""
    out = np.zeros(v.shape)
    r2 = v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1]
    out[..., 0] = -v[..., 1] / r2
    out[..., 1] = v[..., 0] / r2
    return out


def _angle_first_order(v: FloatArray, jac: FloatArray) -> FloatArray:
    """The first-order part of ``∂²atan2(v_y, v_x)``, up to an antisymmetric term (the caller
    symmetrises): ``−(x ∇y − y ∇x) ⊗ ∇(x² + y²) / (x² + y²)²``. It vanishes when the in-plane
    length of ``v`` is constant (``∇(x² + y²) = 0``): for any vector fixed on a link of a
    planar hand, whose links turn about z only."""
    x, y = v[..., 0, None], v[..., 1, None]
    jx, jy = jac[..., 0, :], jac[..., 1, :]
    r2 = x * x + y * y
    num = (x * jy - y * jx) / (r2 * r2)
    dr2 = 2.0 * (x * jx + y * jy)
    return np.asarray(-num[..., :, None] * dr2[..., None, :])
