"""The contact-model extension point.

A contact model joins one pad of the hand to the object. It contributes ``rows`` constraint
rows ``ω(q) = 0`` (eq. 2, 19), their Jacobian ``Ω`` and the curvature term ``Σ_i λ_i ∇²ω_i`` of
the pseudo-stiffness (eq. 7), and may add ``n_params`` coordinates of its own (the paper's
``θ5``: where along the pad the contact is).

Sign convention, shared by every built-in contact: the residual is *object side minus finger
side*, so the force the finger exerts on the object is ``−λ`` on the position rows (world
axes). :meth:`ContactModel.split_force` turns ``λ`` into a normal force (> 0 pushes the object,
< 0 would pull: not physical) and a shear force.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from underact.description.types import PadAnnotation
from underact.objects import ObjectShape
from underact.plugins.contacts.pad import PadCurve

if TYPE_CHECKING:
    from underact.kinematics import KinematicState
    from underact.model import HandModel

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ContactForce:
    """A contact force resolved at the contact.

    Attributes:
        normal: Normal force on the object [N]; positive pushes.
        shear: Tangential force on the object [N], world axes (2 components in the plane,
            3 in space).
        moment: Moment the contact transmits about its normal (spatial) or about z (planar
            welded contact) [N·m]; ``None`` for contacts that transmit none.
        tangential: Signed shear components [N] along the contact's tangent directions: the
            pad tangent ``t`` in the plane; ``t1`` (the pad tangent made orthogonal to the
            normal) and ``t2 = n × t1`` in space.
    """

    normal: float
    shear: FloatArray
    moment: float | None = None
    tangential: tuple[float, ...] = ()

    @property
    def shear_magnitude(self) -> float:
        """``|λ_S|`` [N]."""
        return float(np.linalg.norm(self.shear))


class ContactModel(ABC):
    """Base class of contact models.

    Class attributes:
        name: Registry name (the CLI's ``--contact`` value).
        motion: ``planar`` or ``spatial``: the hands it applies to.
        rows: Number of constraint rows.
        dof_removed: DOF the contact removes in the Grübler count, its own coordinates
            eliminated (planar rolling: 2).
        n_params: Coordinates the contact adds to ``q``.
        row_labels: One label per row.
        pad_shapes: Pad shapes the model accepts.
        batched: Whether :meth:`residual`, :meth:`jacobian`, :meth:`curvature` and
            :meth:`force_components` also accept a batch :class:`KinematicState` (arrays with a
            leading axis; see :mod:`underact.kinematics`). The map solves its frontier as one
            batch when every contact of the grasp is batched, node by node otherwise.
    """

    name: ClassVar[str]
    motion: ClassVar[str]
    rows: ClassVar[int]
    dof_removed: ClassVar[int]
    n_params: ClassVar[int] = 0
    row_labels: ClassVar[tuple[str, ...]]
    pad_shapes: ClassVar[tuple[str, ...]] = ("flat", "cylinder", "sphere")
    batched: ClassVar[bool] = False

    def __init__(self, pad: PadAnnotation, obj: ObjectShape) -> None:
        self.pad = pad
        self.obj = obj
        self.curve = PadCurve(pad)
        self.pad_frame = -1
        self.object_frame = -1
        self.param_index = -1

    def bind(self, model: HandModel, param_index: int) -> None:
        """Look up the pad's and the object's frames; ``param_index`` is where the contact's
        own coordinates start in ``q`` (and in the tangent space)."""
        self.pad_frame = model.link_frame(self.pad.link)
        self.object_frame = model.object_frame
        self.param_index = param_index

    def frames(self) -> list[int]:
        """Pinocchio frames the contact reads (a batch state evaluates only these)."""
        return [self.pad_frame, self.object_frame]

    def param_labels(self) -> list[str]:
        """Labels of the contact's own coordinates."""
        return []

    def param_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Bounds of the contact's own coordinates (the pad's extent)."""
        return np.zeros(0), np.zeros(0)

    def initial_params(self, state: KinematicState) -> FloatArray:
        """A first guess of the contact's own coordinates at ``state``."""
        return np.zeros(0)

    @abstractmethod
    def set_reference(self, state: KinematicState) -> None:
        """Fix the contact's reference (which material points touch) at ``state``.

        Called when a grasp is assembled; ``ω`` measures departure from this reference.
        """

    @abstractmethod
    def residual(self, state: KinematicState) -> FloatArray:
        """``ω(q)``, shape ``(rows,)`` [m, or rad for angular rows]."""

    @abstractmethod
    def jacobian(self, state: KinematicState) -> FloatArray:
        """``Ω = ∂ω/∂q``, shape ``(rows, nv)``."""

    @abstractmethod
    def curvature(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        """``Σ_i λ_i ∇²ω_i``, shape ``(nv, nv)``, symmetric."""

    @abstractmethod
    def split_force(self, state: KinematicState, lam: FloatArray) -> ContactForce:
        """Normal and shear parts of the force this contact exerts on the object."""

    def reference(self) -> dict[str, object]:
        """The reference fixed by :meth:`set_reference`, for reports and saving."""
        return {}

    def force_components(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        """``(normal, tangential...)`` of :meth:`split_force` as one vector [N]."""
        f = self.split_force(state, lam)
        return np.array([f.normal, *f.tangential])

    def force_jacobian(
        self, state: KinematicState, lam: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """``∂F/∂q`` (k × nv) and ``∂F/∂λ`` (k × rows) of :meth:`force_components`.

        This default differentiates the closed-form split by central differences (step 1e-7);
        contacts that can should override it with the exact derivative.
        """
        from underact.kinematics import KinematicState as _State

        h = 1e-7
        base = self.force_components(state, lam)
        dq = np.zeros((base.size, state.nv))
        for i in range(state.nv):
            cols = []
            for sign in (1.0, -1.0):
                e = np.zeros(state.nv)
                e[i] = sign * h
                q = _integrate_like(state, e)
                st = _State(state.model, state.data, q[0], state.G, q[1], order=1)
                cols.append(self.force_components(st, lam))
            dq[:, i] = (cols[0] - cols[1]) / (2 * h)
        dlam = np.zeros((base.size, lam.size))
        for i in range(lam.size):
            e = np.zeros(lam.size)
            e[i] = h
            dlam[:, i] = (
                self.force_components(state, lam + e) - self.force_components(state, lam - e)
            ) / (2 * h)
        # leave the shared Pinocchio data as the caller had it
        _State(state.model, state.data, state.q_pin, state.G, state.q, order=1)
        return dq, dlam

    def gap(self, state: KinematicState) -> float:
        """Signed distance [m] between the pad and the object's surface (< 0: penetrating).

        Measured from the pad point nearest the object's centre: along the pad normal for a
        surface pad, centre to point for a point pad. Used to find first contact.
        """
        oMf = state.data.oMf[self.pad_frame]
        centre = state.position(self.object_frame)
        local = oMf.rotation.T @ (centre - oMf.translation)
        s = self.curve.closest_parameter(local)
        p = oMf.translation + oMf.rotation @ self.curve.point(s)
        if self.pad.shape == "sphere" and self.pad.radius == 0.0:
            return float(np.linalg.norm(centre - p)) - self.obj.radius
        n = oMf.rotation @ self.curve.normal(s)
        return float((centre - p) @ n) - self.obj.radius

    def pad_point_world(self, state: KinematicState) -> FloatArray:
        """World position of the contact point on the pad [m]."""
        return state.point(self.pad_frame, self.curve.point(self._s(state)))

    def _s(self, state: KinematicState) -> float | FloatArray:
        """The contact parameter: a number, or ``(B,)`` for a batch."""
        if self.n_params:
            return np.asarray(state.q)[..., self.param_index]
        return float(getattr(self, "s_ref", 0.0))


# ---------------------------------------------------------------------- shared helpers
def _integrate_like(state: KinematicState, dv: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(q_pin ⊕ G dv, q ⊕ dv)`` without a Grasp: Pinocchio integrates its own part; the
    grasp vector is moved in its Euclidean part only (enough for the force split, which reads
    contact parameters from ``q`` and everything else from Pinocchio)."""
    import pinocchio as pin

    q_pin = pin.integrate(state.model, state.q_pin, state.G @ dv)
    q = np.array(state.q, dtype=float)
    n = min(q.size, dv.size)
    q[:n] += dv[:n]
    return q_pin, q


def angle_derivatives(
    v: FloatArray, jac: FloatArray, hess: FloatArray | None
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """``φ = atan2(v_y, v_x)`` of a world vector with its gradient and Hessian.

    ``jac`` is ``∂v/∂q`` (..., 3, nv), ``hess`` the symmetric ``∂²v/∂q∂q`` (..., 3, nv, nv);
    leading batch axes broadcast.
    """
    x, y = v[..., 0], v[..., 1]
    r2 = x * x + y * y
    jx, jy = jac[..., 0, :], jac[..., 1, :]
    num = x[..., None] * jy - y[..., None] * jx
    grad = num / r2[..., None]
    if hess is None:
        return np.arctan2(y, x), grad, None
    x2, y2, r2_2 = x[..., None, None], y[..., None, None], r2[..., None, None]
    dnum = (
        jy[..., :, None] * jx[..., None, :]
        - jx[..., :, None] * jy[..., None, :]
        + x2 * hess[..., 1, :, :]
        - y2 * hess[..., 0, :, :]
    )
    dr2 = 2.0 * (x[..., None] * jx + y[..., None] * jy)
    h = dnum / r2_2 - num[..., :, None] * dr2[..., None, :] / (r2_2 * r2_2)
    return np.arctan2(y, x), grad, 0.5 * (h + np.swapaxes(h, -1, -2))


def wrap_angle(a: float | FloatArray) -> FloatArray:
    """``a`` wrapped to ``(−π, π]``."""
    return np.arctan2(np.sin(a), np.cos(a))


def pad_point_derivatives(
    state: KinematicState,
    frame: int,
    curve: PadCurve,
    s: float | FloatArray,
    s_index: int | None,
    *,
    second: bool = True,
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """World pad point ``p(q, s)`` with ``∂p/∂(q, s)`` and, if ``second``, ``∂²p``
    (``s_index``: the column of ``s``)."""
    return _on_pad(
        state,
        frame,
        curve.point(s),
        curve.dpoint(s),
        curve.ddpoint(s),
        s_index,
        point=True,
        second=second,
    )


def pad_normal_derivatives(
    state: KinematicState,
    frame: int,
    curve: PadCurve,
    s: float | FloatArray,
    s_index: int | None,
    *,
    second: bool = True,
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """World pad normal ``n(q, s)`` with its first and (if ``second``) second derivatives."""
    return _on_pad(
        state,
        frame,
        curve.normal(s),
        curve.dnormal(s),
        curve.ddnormal(s),
        s_index,
        point=False,
        second=second,
    )


def _on_pad(
    state: KinematicState,
    frame: int,
    local: FloatArray,
    d1_local: FloatArray,
    d2_local: FloatArray,
    s_index: int | None,
    *,
    point: bool,
    second: bool,
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """A point (``point``) or vector ``local(s)`` of the pad frame, in the world, with its
    derivatives in ``q`` and in the pad parameter ``s``."""
    if point:
        value, jac = state.point(frame, local), state.point_jacobian(frame, local)
    else:
        value, jac = state.vector(frame, local), state.vector_jacobian(frame, local)
    hess = None
    if second and state.order >= 2:
        hess = state.point_hessian(frame, local) if point else state.vector_hessian(frame, local)
    if s_index is not None:
        _add_parameter_column(state, frame, d1_local, d2_local, s_index, jac, hess)
    return value, jac, hess


def _add_parameter_column(
    state: KinematicState,
    frame: int,
    d1_local: FloatArray,
    d2_local: FloatArray,
    index: int,
    jac: FloatArray,
    hess: FloatArray | None,
) -> None:
    """Add the ``s`` column: ``∂x/∂s = R d1``, ``∂²x/∂s∂q = ω × R d1``, ``∂²x/∂s² = R d2``."""
    jac[..., :, index] += state.vector(frame, d1_local)
    if hess is not None:
        mixed = state.vector_jacobian(frame, d1_local)
        hess[..., :, :, index] += mixed
        hess[..., :, index, :] += mixed
        hess[..., :, index, index] += state.vector(frame, d2_local)
