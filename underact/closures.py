r"""Hand closures: the constraint rows a hand imposes on itself, whatever it touches.

Two kinds (``docs/derivations.md``, "Couplings and loop closures"):

* a **coupling** (a URDF ``<mimic>`` in ``mimic="rigid"`` mode, an MJCF joint equality) holds a
  follower joint on its leader, one row

  .. math::  c(q) = q_f - m\, q_l - o = 0

  with ``q_j = 1ᵀ B θ_j`` the joint's total coordinate [rad or m]: linear, so its Jacobian
  row is constant and its curvature zero;
* a **loop closure** (``<underact:loop>``, an MJCF ``connect``) makes a point ``r_a`` fixed on
  link ``a`` and a point ``r_b`` fixed on link ``b`` coincide,

  .. math::  c(q) = (o_b + R_b r_b) - (o_a + R_a r_a) = 0

  in the palm frame: rows ``x, y`` for a planar hand (its motion keeps ``z``), ``x, y, z`` for
  a spatial one; Jacobian and curvature from the links' frame Jacobians and kinematic
  Hessians (:class:`~underact.kinematics.KinematicState`). A spatial **hinge** adds two rows
  aligning the axis ``w = R_b u_b`` with ``R_a u_a``: ``c_k = w · (R_a p_k)``, ``p_1, p_2`` an
  orthonormal pair orthogonal to ``u_a`` (a planar hand's hinge is its point rows). A
  **weld** holds link ``b``'s frame at the orientation ``R0`` (``rpy``) in link ``a``'s frame:
  besides the point rows, the rotation rows

  .. math::  c_{rot}(q) = \tfrac12 \sum_{k=1}^{3} (R_a e_k) \times (R_b R_0^T e_k)
             = \operatorname{vee}\big(\operatorname{skew}(R_b R_0^T R_a^T)\big)
             = \sin\phi \; n

  (``φ``, ``n``: angle and palm-frame axis of the rotation error ``R_b R_0ᵀ R_aᵀ``) [1]:
  bilinear in the links' frame axes, so exact first and second derivatives come from the same
  vector Jacobians and Hessians as a hinge's; to first order the error rotation vector. Rows
  ``rx, ry, rz`` in a spatial hand, ``rz`` (``sin`` of the angle error about the motion-plane
  normal) in a planar one; a half-turn error (``sin φ = 0`` again) is outside their reach.

The rows sit in the grasp's ``ω`` after the contacts' (:class:`~underact.grasp.Grasp`), and
stay imposed for the free hand (``use_contacts=False`` drops the contacts' rows only). Their
multipliers ``ν`` are the constraint forces: for a coupling the generalised force ``−ν`` on the
follower [N·m or N] (and ``+m ν`` on the leader); for a loop the force ``−ν`` [N] that link
``a`` exerts on link ``b`` at the common point, palm axes (a weld's rotation rows: to first
order the moment ``−ν`` [N·m], palm axes). Every method broadcasts over a batch
state's leading axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from underact.description.types import CouplingAnnotation, LoopAnnotation
from underact.errors import ModelError

if TYPE_CHECKING:
    from underact.kinematics import KinematicState
    from underact.model import HandModel

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class _Loop:
    annotation: LoopAnnotation
    frame_a: int
    frame_b: int
    xyz_a: FloatArray
    xyz_b: FloatArray
    hinge: bool = False  # also two axis rows (a spatial hinge)
    axis_b: FloatArray = field(default_factory=lambda: np.zeros(3))
    normals_a: tuple[FloatArray, ...] = ()  # two unit vectors ⊥ axis_a, link a's frame
    weld: bool = False  # also the rotation rows
    weld_b: FloatArray = field(default_factory=lambda: np.eye(3))  # R0: row k is R0ᵀ e_k


#: The permutation (Levi-Civita) symbol: ``(u × v)_i = ε_ijk u_j v_k``.
_EPSILON = np.zeros((3, 3, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _EPSILON[_i, _j, _k], _EPSILON[_i, _k, _j] = 1.0, -1.0


def rpy_matrix(rpy: tuple[float, float, float]) -> FloatArray:
    """``Rz(yaw) Ry(pitch) Rx(roll)``, the URDF origin convention [rad → 1]."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return np.asarray(rz @ ry @ rx)


def _normals(axis: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two orthonormal vectors orthogonal to the unit ``axis``."""
    trial = np.eye(3)[int(np.argmin(np.abs(axis)))]
    first = trial - (trial @ axis) * axis
    first /= np.linalg.norm(first)
    return first, np.cross(axis, first)


def _unit(v: tuple[float, float, float]) -> FloatArray:
    out = np.asarray(v, dtype=float)
    return np.asarray(out / np.linalg.norm(out))


class HandClosures:
    """The coupling rows then the loop rows of a hand.

    Args:
        hand: The hand model. Its description's couplings give rows only in ``rigid`` mimic
            mode (in ``synergy`` mode they became a tendon and springs); every loop gives rows.
        nv: Number of tangent coordinates of the grasp (the hand's come first).

    Attributes:
        couplings: The couplings imposed, in file order.
        loops: The loops, in file order.
        rows: Number of rows: one per coupling, 2 (planar) or 3 (spatial) per point loop, 5 per
            spatial hinge, 3 (planar) or 6 (spatial) per weld.
        labels: One label per row (``coupling.FOLLOWER``, ``loop.NAME.x``, ``loop.NAME.axis1``,
            ``loop.NAME.rz``).
    """

    def __init__(self, hand: HandModel, nv: int) -> None:
        desc = hand.description
        self.nv = nv
        self._n_theta = hand.n_theta
        self.couplings: tuple[CouplingAnnotation, ...] = (
            desc.couplings if desc.mimic == "rigid" else ()
        )
        self._coupling_rows = np.zeros((len(self.couplings), nv))
        for k, c in enumerate(self.couplings):
            follower, leader = hand.joint(c.follower), hand.joint(c.leader)
            self._coupling_rows[k, follower.coords] += follower.model.angle_row
            self._coupling_rows[k, leader.coords] -= c.multiplier * leader.model.angle_row
        self._offsets = np.array([c.offset for c in self.couplings], dtype=float)
        self.loops: tuple[LoopAnnotation, ...] = desc.loops
        self._axes = (0, 1) if hand.motion == "planar" else (0, 1, 2)
        self._loops: list[_Loop] = []
        for loop in desc.loops:
            if loop.kind not in ("point", "hinge", "weld"):
                raise ModelError(
                    f"{loop.source}: loop {loop.name!r}: kind {loop.kind!r} is not supported; "
                    "allowed: point, hinge, weld"
                )
            hinge = loop.kind == "hinge" and hand.motion == "spatial"
            self._loops.append(
                _Loop(
                    loop,
                    hand.link_frame(loop.link_a),
                    hand.link_frame(loop.link_b),
                    np.asarray(loop.xyz_a, dtype=float),
                    np.asarray(loop.xyz_b, dtype=float),
                    hinge,
                    _unit(loop.axis_b),
                    _normals(_unit(loop.axis_a)) if hinge else (),
                    loop.kind == "weld",
                    rpy_matrix(loop.rpy),  # row k is R0ᵀ e_k
                )
            )
        self.per_point = len(self._axes)
        # a weld's rotation rows: all three in a spatial hand, the plane normal's in a planar
        self._rotation_axes = [2] if hand.motion == "planar" else [0, 1, 2]
        self._loop_rows = [
            self.per_point + (2 if lp.hinge else 0) + (len(self._rotation_axes) if lp.weld else 0)
            for lp in self._loops
        ]
        self.rows = len(self.couplings) + sum(self._loop_rows)
        names = "xyz"
        self.labels: list[str] = [f"coupling.{c.follower}" for c in self.couplings]
        for lp in self._loops:
            name = lp.annotation.name
            self.labels += [f"loop.{name}.{names[a]}" for a in self._axes]
            if lp.hinge:
                self.labels += [f"loop.{name}.axis1", f"loop.{name}.axis2"]
            if lp.weld:
                self.labels += [f"loop.{name}.r{names[a]}" for a in self._rotation_axes]

    def frames(self) -> list[int]:
        """Pinocchio frames the loop rows read."""
        return [f for lp in self._loops for f in (lp.frame_a, lp.frame_b)]

    @property
    def dof_removed(self) -> int:
        """DOF the closures remove in the Grübler count: one per coupling, 2 (planar) or 3
        (spatial) per point loop, 5 per spatial hinge, 3 (planar) or 6 (spatial) per weld."""
        return self.rows

    def residual(self, state: KinematicState) -> FloatArray:
        """``c(q)``, shape ``(..., rows)`` [rad or m for couplings, m for points, 1 for axes and
        a weld's rotation rows]."""
        if not self.rows:  # a hand without couplings or loops (most): nothing to evaluate
            return np.zeros((*state.shape, 0))
        theta = np.asarray(state.q)[..., : self._n_theta]  # θ leads q and δq alike
        parts = [theta @ self._coupling_rows[:, : self._n_theta].T - self._offsets]
        axes = list(self._axes)
        for lp in self._loops:
            gap = state.point(lp.frame_b, lp.xyz_b) - state.point(lp.frame_a, lp.xyz_a)
            parts.append(gap[..., axes])
            if lp.hinge:
                w = state.vector(lp.frame_b, lp.axis_b)
                dots = [np.sum(w * state.vector(lp.frame_a, p), axis=-1) for p in lp.normals_a]
                parts.append(np.stack(dots, axis=-1))
            if lp.weld:
                rot = sum(
                    np.cross(state.vector(lp.frame_a, e), state.vector(lp.frame_b, b))
                    for e, b in zip(np.eye(3), lp.weld_b, strict=True)
                )
                parts.append(0.5 * np.asarray(rot)[..., self._rotation_axes])
        return np.concatenate(parts, axis=-1)

    def jacobian(self, state: KinematicState) -> FloatArray:
        """``∂c/∂q``, shape ``(..., rows, nv)``."""
        shape = state.shape
        if not self.rows:
            return np.zeros((*shape, 0, self.nv))
        parts = [np.broadcast_to(self._coupling_rows, (*shape, *self._coupling_rows.shape))]
        axes = list(self._axes)
        for lp in self._loops:
            jac = state.point_jacobian(lp.frame_b, lp.xyz_b) - state.point_jacobian(
                lp.frame_a, lp.xyz_a
            )
            parts.append(jac[..., axes, :])
            if lp.hinge:
                w = state.vector(lp.frame_b, lp.axis_b)
                dw = state.vector_jacobian(lp.frame_b, lp.axis_b)
                rows = []
                for p in lp.normals_a:
                    v = state.vector(lp.frame_a, p)
                    dv = state.vector_jacobian(lp.frame_a, p)
                    rows.append(
                        np.einsum("...k,...ka->...a", w, dv) + np.einsum("...k,...ka->...a", v, dw)
                    )
                parts.append(np.stack(rows, axis=-2))
            if lp.weld:  # ∂(u × v)_i = ε_ijk (∂u_j v_k + u_j ∂v_k)
                eps = _EPSILON[self._rotation_axes]
                jac = np.zeros((*shape, len(self._rotation_axes), self.nv))
                for e, b in zip(np.eye(3), lp.weld_b, strict=True):
                    u, du = state.vector(lp.frame_a, e), state.vector_jacobian(lp.frame_a, e)
                    v, dv = state.vector(lp.frame_b, b), state.vector_jacobian(lp.frame_b, b)
                    jac += np.einsum("ijk,...ja,...k->...ia", eps, du, v)
                    jac += np.einsum("ijk,...j,...ka->...ia", eps, u, dv)
                parts.append(0.5 * jac)
        return np.concatenate(parts, axis=-2)

    def curvature(self, state: KinematicState, nu: FloatArray) -> FloatArray:
        """``Σ_k ν_k ∇²c_k``, shape ``(..., nv, nv)``, symmetric (couplings add nothing)."""
        nu = np.asarray(nu, dtype=float)
        out = np.zeros((*state.shape, self.nv, self.nv))
        axes = list(self._axes)
        start = len(self.couplings)
        for lp, n_rows in zip(self._loops, self._loop_rows, strict=True):
            weight = nu[..., start : start + self.per_point]
            hess = state.point_hessian(lp.frame_b, lp.xyz_b) - state.point_hessian(
                lp.frame_a, lp.xyz_a
            )
            out += np.einsum("...k,...kab->...ab", weight, hess[..., axes, :, :])
            if lp.hinge:  # ∇²(w·v) = Σ_i (w_i ∇²v_i + v_i ∇²w_i) + ∇vᵀ∇w + ∇wᵀ∇v
                w = state.vector(lp.frame_b, lp.axis_b)
                dw = state.vector_jacobian(lp.frame_b, lp.axis_b)
                hw = state.vector_hessian(lp.frame_b, lp.axis_b)
                for k, p in enumerate(lp.normals_a):
                    v = state.vector(lp.frame_a, p)
                    dv = state.vector_jacobian(lp.frame_a, p)
                    hv = state.vector_hessian(lp.frame_a, p)
                    term = (
                        np.einsum("...i,...iab->...ab", w, hv)
                        + np.einsum("...i,...iab->...ab", v, hw)
                        + np.einsum("...ia,...ib->...ab", dv, dw)
                        + np.einsum("...ia,...ib->...ab", dw, dv)
                    )
                    out += nu[..., start + self.per_point + k, None, None] * term
            if lp.weld:  # ∇²(u × v)_i = ε_ijk (∇²u_j v_k + u_j ∇²v_k + ∇u_j ∇v_kᵀ + ∇v_k ∇u_jᵀ)
                first = start + n_rows - len(self._rotation_axes)
                eps = np.einsum(
                    "...i,ijk->...jk",
                    0.5 * nu[..., first : start + n_rows],
                    _EPSILON[self._rotation_axes],
                )
                for e, b in zip(np.eye(3), lp.weld_b, strict=True):
                    u, du = state.vector(lp.frame_a, e), state.vector_jacobian(lp.frame_a, e)
                    v, dv = state.vector(lp.frame_b, b), state.vector_jacobian(lp.frame_b, b)
                    hu = state.vector_hessian(lp.frame_a, e)
                    hv = state.vector_hessian(lp.frame_b, b)
                    out += np.einsum("...jk,...jab,...k->...ab", eps, hu, v)
                    out += np.einsum("...jk,...j,...kab->...ab", eps, u, hv)
                    cross = np.einsum("...jk,...ja,...kb->...ab", eps, du, dv)
                    out += cross + np.swapaxes(cross, -1, -2)
            start += n_rows
        return 0.5 * (out + np.swapaxes(out, -1, -2))

    def describe(self) -> list[dict[str, object]]:
        """One JSON-ready entry per coupling and loop, with its rows."""
        out: list[dict[str, object]] = [
            {
                "kind": "coupling",
                "follower": c.follower,
                "leader": c.leader,
                "multiplier": c.multiplier,
                "offset": c.offset,
                "rows": 1,
                "source": str(c.source),
            }
            for c in self.couplings
        ]
        out += [
            {
                "kind": "loop",
                "name": lp.annotation.name,
                "loop_kind": lp.annotation.kind,
                "link_a": lp.annotation.link_a,
                "link_b": lp.annotation.link_b,
                "rows": n_rows,
                "source": str(lp.annotation.source),
            }
            for lp, n_rows in zip(self._loops, self._loop_rows, strict=True)
        ]
        return out
