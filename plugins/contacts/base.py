"""The contact-model extension point.

A contact model joins one pad of the hand to the object. It contributes ``rows`` constraint
rows ``ω(q) = 0``, their Jacobian ``Ω`` and the curvature term ``Σ_i λ_i ∇²ω_i`` of the
pseudo-stiffness, and may add ``n_coords`` coordinates of its own (where along the pad the
contact is). ``docs/plugins.md`` describes the interface; ``docs/derivations.md`` the
conventions and derivatives.

Sign convention, shared by every built-in contact: the residual is *object side minus finger
side*, so the force the finger exerts on the object is ``−λ`` on the position rows (world
axes). :meth:`ContactModel.force_components` resolves it into a normal force (> 0 pushes the
object, < 0 would pull: not physical) and signed shear components; :meth:`ContactModel.split_force`
packs them, with the moment the contact transmits, into a :class:`ContactForce`.

The helpers below the classes (:func:`pad_point_derivatives`, :func:`pad_normal_derivatives`,
:func:`angle_derivatives`, :func:`contract`, :func:`wrap_angle`) are public: contact plugins
build their rows from them.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, NamedTuple

import numpy as np
from numpy.typing import NDArray

from underact.description.types import PadAnnotation
from underact.objects import ObjectShape
from underact.plugins.base import Plugin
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
        tangential: Signed shear components [N] along the contact's tangent directions: the
            pad tangent ``t`` in the plane; ``t1`` (the pad tangent made orthogonal to the
            normal) and ``t2 = n × t1`` in space.
        moment: Moment the contact transmits about its normal (spatial) or about z (planar
            welded contact) [N·m]; ``None`` for contacts that transmit none.
    """

    normal: float
    tangential: tuple[float, ...] = ()
    moment: float | None = None

    @property
    def shear_magnitude(self) -> float:
        """``|λ_S|`` [N], the length of the tangential components."""
        return float(np.linalg.norm(self.tangential))


class Derivatives(NamedTuple):
    """A value with its first and (when asked for) second derivatives in the grasp
    coordinates: ``value`` (..., k), ``jacobian`` (..., k, nv), ``hessian`` (..., k, nv, nv)
    or ``None``."""

    value: FloatArray
    jacobian: FloatArray
    hessian: FloatArray | None


class ContactModel(Plugin):
    """Base class of contact models.

    Args:
        pad: The pad the contact is made on.
        obj: The object's shape.
        hand: The hand model (the pad's and the object's frames are looked up in it).
        coordinate_index: Where the contact's own coordinates start in ``q`` and in the
            tangent space (the grasp places them after the hand's).

    Class attributes:
        name: Registry name (the CLI's ``--contact`` value).
        motion: ``planar`` or ``spatial``: the hands it applies to.
        rows: Number of constraint rows.
        dof_removed: DOF the contact removes in the Grübler count, its own coordinates
            eliminated (planar rolling: 2).
        n_coords: Coordinates the contact adds to ``q``.
        row_labels: One label per row.
        pad_shapes: Pad shapes the model accepts.
        batched: Whether :meth:`residual`, :meth:`jacobian`, :meth:`curvature` and
            :meth:`force_components` also accept a batch :class:`KinematicState` (arrays with a
            leading axis; see :mod:`underact.kinematics`). The map solves its frontier as one
            batch when every contact of the grasp is batched, node by node otherwise.

    Attributes:
        pad_frame / object_frame: Pinocchio frames of the pad's link and of the object.
        coords: Slice of ``q`` (and of the tangent) holding the contact's own coordinates.
    """

    name: ClassVar[str]
    motion: ClassVar[str]
    rows: ClassVar[int]
    dof_removed: ClassVar[int]
    n_coords: int = 0
    row_labels: ClassVar[tuple[str, ...]]
    pad_shapes: ClassVar[tuple[str, ...]] = ("flat", "cylinder", "sphere")

    def __init__(
        self, pad: PadAnnotation, obj: ObjectShape, hand: HandModel, coordinate_index: int
    ) -> None:
        self.pad = pad
        self.obj = obj
        self.curve = PadCurve(pad)
        self.pad_frame = hand.link_frame(pad.link)
        self.object_frame = hand.object_frame
        self.coords = slice(coordinate_index, coordinate_index + self.n_coords)

    def frames(self) -> list[int]:
        """Pinocchio frames the contact reads (default: the pad's and the object's)."""
        return [self.pad_frame, self.object_frame]

    def coordinate_units(self) -> list[str]:
        """Unit dimension of the contact's own coordinates (positions along the pad)."""
        return ["length"] * self.n_coords

    def initial_coordinates(self, state: KinematicState) -> FloatArray:
        """A first guess of the contact's own coordinates at ``state``."""
        return np.zeros(self.n_coords)

    def describe(self) -> str:
        """One line: the model, its pad and its rows."""
        return (
            f"{self.name} contact on pad {self.pad.name!r} ({self.pad.shape}): "
            f"{self.rows} rows ({', '.join(self.row_labels)})"
        )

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
    def force_components(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        """The force on the object as ``(normal, tangential...)`` [N], shape ``(1 + n_t,)``:
        its normal part (> 0 pushes) and its signed components along the contact's tangent
        directions (see :class:`ContactForce`)."""

    def moment(self, state: KinematicState, lam: FloatArray) -> float | None:
        """Moment the contact transmits [N·m] (about its normal, or about z in the plane);
        ``None`` (the default) for a contact that transmits none."""
        return None

    def split_force(self, state: KinematicState, lam: FloatArray) -> ContactForce:
        """:meth:`force_components` and :meth:`moment` as a :class:`ContactForce`."""
        f = np.asarray(self.force_components(state, lam), dtype=float)
        return ContactForce(float(f[0]), tuple(float(x) for x in f[1:]), self.moment(state, lam))

    def reference(self) -> dict[str, object]:
        """The reference fixed by :meth:`set_reference`, for reports and saving."""
        return {}

    def force_jacobian(
        self, state: KinematicState, lam: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """``∂F/∂q`` (k × nv) and ``∂F/∂λ`` (k × rows) of :meth:`force_components`.

        This default differentiates the components by central differences (step 1e-7, on
        states :meth:`KinematicState.displaced` from ``state``); contacts that can should
        override it with the exact derivative.
        """
        h = 1e-7
        base = self.force_components(state, lam)
        dq = np.zeros((base.size, state.nv))
        for i in range(state.nv):
            e = np.zeros(state.nv)
            e[i] = h
            plus = self.force_components(state.displaced(e, order=1), lam)
            minus = self.force_components(state.displaced(-e, order=1), lam)
            dq[:, i] = (plus - minus) / (2 * h)
        dlam = np.zeros((base.size, lam.size))
        for i in range(lam.size):
            e = np.zeros(lam.size)
            e[i] = h
            dlam[:, i] = (
                self.force_components(state, lam + e) - self.force_components(state, lam - e)
            ) / (2 * h)
        return dq, dlam

    def gap(self, state: KinematicState) -> float:
        """Signed distance [m] between the pad and the object's surface (< 0: penetrating).

        Measured from the pad point nearest the object's centre: along the pad normal for a
        surface pad, centre to point for a point pad. Used to find first contact.
        """
        rot, origin = state.rotation(self.pad_frame), state.position(self.pad_frame)
        centre = state.position(self.object_frame)
        s = self.curve.closest_parameter(rot.T @ (centre - origin))
        p = origin + rot @ self.curve.point(s)
        if self.pad.shape == "sphere" and self.pad.radius == 0.0:
            return float(np.linalg.norm(centre - p)) - self.obj.radius
        n = rot @ self.curve.normal(s)
        return float((centre - p) @ n) - self.obj.radius

    def pad_point_world(self, state: KinematicState) -> FloatArray:
        """World position of the contact point on the pad [m]."""
        return state.point(self.pad_frame, self.curve.point(self.contact_parameter(state)))

    def object_centre_on_pad(self, state: KinematicState) -> FloatArray:
        """The object's centre in the pad link's frame [m]."""
        rot, origin = state.rotation(self.pad_frame), state.position(self.pad_frame)
        return np.asarray(rot.T @ (state.position(self.object_frame) - origin))

    def contact_parameter(self, state: KinematicState) -> float | FloatArray:
        """Where along the pad the contact is, ``s`` [m]: the contact's own coordinate when it
        has one (a number, or ``(B,)`` for a batch), else its fixed reference ``s_ref``."""
        if self.n_coords:
            return np.asarray(state.q)[..., self.coords.start]
        return float(getattr(self, "s_ref", 0.0))


# ---------------------------------------------------------------------- shared helpers
def contract(lam: FloatArray, hess: FloatArray) -> FloatArray:
    """``Σ_k λ_k ∇²ω_k``, symmetrised, for rows with Hessians ``hess`` (..., k, nv, nv) and
    multipliers ``lam`` (..., k): the curvature term of rows whose Hessians are at hand."""
    out = np.einsum("...k,...kab->...ab", lam, hess)
    return np.asarray(0.5 * (out + out.swapaxes(-1, -2)))


def angle_derivatives(v: FloatArray, jac: FloatArray, hess: FloatArray | None) -> Derivatives:
    """``φ = atan2(v_y, v_x)`` of a world vector with its gradient and Hessian.

    ``jac`` is ``∂v/∂q`` (..., 3, nv), ``hess`` the symmetric ``∂²v/∂q∂q`` (..., 3, nv, nv);
    leading batch axes broadcast.
    """
    x, y = v[..., 0], v[..., 1]
    jx, jy = jac[..., 0, :], jac[..., 1, :]
    if hess is None:  # the value and gradient alone, with the trailing axis kept
        x1, y1 = v[..., 0:1], v[..., 1:2]
        grad = (x1 * jy - y1 * jx) / (x1 * x1 + y1 * y1)
        return Derivatives(np.arctan2(y, x), grad, None)
    r2 = x * x + y * y
    num = x[..., None] * jy - y[..., None] * jx
    grad = num / r2[..., None]
    x2, y2, r2_2 = x[..., None, None], y[..., None, None], r2[..., None, None]
    dnum = (
        jy[..., :, None] * jx[..., None, :]
        - jx[..., :, None] * jy[..., None, :]
        + x2 * hess[..., 1, :, :]
        - y2 * hess[..., 0, :, :]
    )
    dr2 = 2.0 * (x[..., None] * jx + y[..., None] * jy)
    h = dnum / r2_2 - num[..., :, None] * dr2[..., None, :] / (r2_2 * r2_2)
    return Derivatives(np.arctan2(y, x), grad, 0.5 * (h + np.swapaxes(h, -1, -2)))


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
) -> Derivatives:
    """World pad point ``p(q, s)`` with ``∂p/∂(q, s)`` and, if ``second`` (and ``state`` is
    of order 2), ``∂²p``; ``s_index`` is the column of ``s`` in the tangent (``None`` for a
    contact whose ``s`` is fixed). ``s`` is a number or ``(B,)`` for a batch state."""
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
) -> Derivatives:
    """World pad normal ``n(q, s)`` with its first and (if ``second``) second derivatives,
    as :func:`pad_point_derivatives`."""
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
) -> Derivatives:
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
    return Derivatives(value, jac, hess)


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
