r"""Kinematics of a grasp configuration, with first and second derivatives.

A :class:`KinematicState` is the hand and object evaluated at one grasp configuration. It
gives world positions, rotations, Jacobians and second derivatives of frames, of points fixed
on frames and of vectors fixed on frames, all with respect to the **grasp tangent coordinates**
(``nv`` columns: hand coordinates, contact parameters, object), through a constant map
``G = ∂v_pin/∂q``.

Conventions. Jacobians are LOCAL_WORLD_ALIGNED: rows ``(v; ω)`` in world axes, ``v`` of the
frame origin. The raw kinematic Hessian is ``H[:, a, b] = ∂J[:, a]/∂q_b``. Pinocchio 4.1 returns
it in a column-major buffer read as row-major (``docs/derivations.md``, "Kinematic second
derivatives"); :func:`kinematic_hessian` reorders it and the test suite checks it against finite
differences, so an upstream fix is caught.

Second derivatives of points and vectors are returned symmetrised,
``T[:, a, b] = ½(∂²x/∂q_a∂q_b + ∂²x/∂q_b∂q_a)``: on Euclidean coordinates that is the Hessian
itself; on the spatial object's Lie-group coordinates it is the second derivative along the
retraction ``q ⊕ δq``, which is what the pseudo-stiffness (eq. 7) needs.

A state is evaluated when it is built: Pinocchio runs once per configuration and the state
copies out the placements, Jacobians and (order 2) kinematic Hessians of the frames it is given
— for a grasp, the frames its plugins declare. It therefore keeps describing its own
configuration whatever is evaluated after it with the same Pinocchio data, and it refuses
(``KeyError``) any frame it was not given. Measured on the ihy-pinch report path, this costs
the same as reading the frames lazily from a shared data and less than a Pinocchio data per
state (``createData``, about 50 µs).

Batches. A state can hold ``B`` configurations at once (``q`` of shape ``(B, nq)``): every
quantity then gains a leading axis (``(B, 6, nv)`` Jacobians, ``(B, 3)`` points, ...), and the
methods broadcast over it, so code written with ``...`` indexing serves one configuration and a
batch alike; one configuration is evaluated as a batch of one. The assembly above the states is
vectorised over the batch (the map's frontier is solved this way).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

# [v]× = (v @ _CROSS).reshape(3, 3): _CROSS[k, 3 i + j] = −ε_ijk
_CROSS = np.zeros((3, 9))
for _i, _j, _k, _sign in ((0, 1, 2, 1), (1, 2, 0, 1), (2, 0, 1, 1)):
    _CROSS[_k, 3 * _i + _j] = -_sign
    _CROSS[_k, 3 * _j + _i] = _sign
# component i of a × b is a[_NEXT[i]] b[_PREV[i]] − a[_PREV[i]] b[_NEXT[i]]
_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])


def kinematic_hessian(model: pin.Model, data: pin.Data, frame_id: int) -> FloatArray:
    """Frame kinematic Hessian ``H[:, a, b] = ∂J[:, a]/∂v_b``, LOCAL_WORLD_ALIGNED.

    Call after ``computeJointJacobians``, ``updateFramePlacements`` and
    ``computeJointKinematicHessians``. Reorders Pinocchio 4.1's buffer
    (``docs/derivations.md``).
    """
    raw = pin.getFrameKinematicHessian(model, data, frame_id, _LWA)
    return _hessian_layout(np.asarray(raw))


def _hessian_layout(raw: FloatArray) -> FloatArray:
    """Reorder raw ``(..., 6, n, n)`` kinematic Hessians: Pinocchio 4.1 fills the buffer
    column-major, so ``H[i, a, b] = flat[i + 6 a + 6 n b]`` of the C-order flattening."""
    n = raw.shape[-1]
    return np.ascontiguousarray(_from_buffer(raw.reshape(*raw.shape[:-3], n, n, 6)))


def _from_buffer(flat: FloatArray) -> FloatArray:
    """``H[..., i, a, b]`` from Pinocchio's Hessian buffer read as ``flat[..., b, a, i]``."""
    return np.moveaxis(flat, (-3, -2, -1), (-1, -2, -3))


@dataclass(frozen=True)
class FrameSupport:
    """The joints that move a frame: its Jacobian's and kinematic Hessian's only non-zero
    columns.

    Attributes:
        index: Their Pinocchio velocity indices.
        G: The rows of ``G = ∂v_pin/∂q`` there.
        block: Index of the ``[index, index]`` block of an ``(nv_pin, nv_pin)`` array (slices
            when the indices are contiguous, so that taking it is a view).
    """

    index: NDArray[np.intp]
    G: FloatArray
    block: tuple[Any, ...]


def frame_support(model: pin.Model, frame_id: int, G: FloatArray) -> FrameSupport:
    """The :class:`FrameSupport` of a frame, for grasp coordinates with ``∂v_pin/∂q = G``."""
    joint = model.frames[frame_id].parentJoint
    index = np.array(
        [
            v
            for j in model.supports[joint]
            if j > 0
            for v in range(model.joints[j].idx_v, model.joints[j].idx_v + model.joints[j].nv)
        ],
        dtype=np.intp,
    )
    return FrameSupport(index, G[index], _block(index))


def _block(index: NDArray[np.intp]) -> tuple[Any, ...]:
    """Index of the square block ``[index, index]``: slices when contiguous (a view)."""
    if index.size and np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        sl = slice(int(index[0]), int(index[0]) + index.size)
        return sl, sl
    return np.ix_(index, index)


def cross_matrix(v: FloatArray) -> FloatArray:
    """``[v]×`` such that ``[v]× w = v × w``; broadcasts over leading axes of ``v``."""
    if type(v) is not np.ndarray:
        v = np.asarray(v)
    return (v @ _CROSS).reshape((*v.shape[:-1], 3, 3))


def matvec(m: FloatArray, v: FloatArray) -> FloatArray:
    """``m v`` over the last two axes of ``m`` and the last axis of ``v``, broadcasting."""
    if type(v) is not np.ndarray:
        v = np.asarray(v)
    out: FloatArray = (m @ v[..., None])[..., 0]
    return out


def _sym(t: FloatArray) -> FloatArray:
    return 0.5 * (t + t.swapaxes(-1, -2))


class KinematicState:
    """Frames of the Pinocchio model at one configuration or a batch, in grasp coordinates.

    The state evaluates every frame it is given when it is built and keeps copies of their
    placements, Jacobians and (``order=2``) kinematic Hessians: it describes ``q`` for as long
    as it lives, whatever is evaluated afterwards with the same Pinocchio data, and any other
    frame raises ``KeyError``. One configuration is evaluated as a batch of one.

    Args:
        model: Pinocchio model.
        data: A Pinocchio data of ``model``, used as scratch space while the state is built
            (the state keeps no reference to it).
        q_pin: Pinocchio configuration ``(nq_pin,)``, or ``(B, nq_pin)`` for a batch.
        G: ``∂v_pin/∂q`` [shape ``(nv_pin, nv)``], constant.
        q: The grasp configuration itself, ``(nq,)`` or ``(B, nq)`` (contact plugins read
            their own coordinates from it).
        frames: The frames to evaluate (the state holds only these).
        order: 1 for Jacobians only, 2 for second derivatives too.
        supports: :func:`frame_support` of frames, where known: their kinematic Hessians are
            then kept on the supporting joints only (the rest is zero).
    """

    def __init__(
        self,
        model: pin.Model,
        data: pin.Data,
        q_pin: FloatArray,
        G: FloatArray,
        q: FloatArray,
        frames: Sequence[int],
        *,
        order: int = 2,
        supports: Mapping[int, FrameSupport] | None = None,
    ) -> None:
        self.model = model
        self.q_pin = q_pin
        self.q = q
        self.G = G
        self.nv = G.shape[1]
        self.order = order
        #: Leading batch shape: ``()`` for one configuration, ``(B,)`` for a batch.
        self.shape: tuple[int, ...] = tuple(np.shape(q_pin)[:-1])
        self._supports = supports or {}
        self._hess: dict[int, FloatArray] = {}
        #: Per-state scratch space for plugins: results reused by residual, Jacobian and
        #: curvature at the same configuration (keys are the plugin's own).
        self.memo: dict[object, object] = {}
        self._scratch = data  # reused by displaced(); the state reads nothing from it
        self._evaluate(data, list(dict.fromkeys(frames)))

    def _evaluate(self, data: pin.Data, frames: list[int]) -> None:
        """Evaluate the frames at every configuration (one for a single state) and keep their
        placements, Jacobians and Hessian buffers on their supports."""
        model = self.model
        q_pin = np.asarray(self.q_pin).reshape(-1, model.nq)
        n_batch, nvp = q_pin.shape[0], model.nv
        placement = np.empty((len(frames), n_batch, 4, 4))
        jac = np.empty((len(frames), n_batch, 6, nvp))
        second = self.order >= 2
        sup = [self._support(f) for f in frames]
        hess = [np.empty((n_batch, v.index.size, v.index.size, 6)) for v in sup] if second else []
        # the loop below runs once per configuration and frame: everything it reads is bound
        # to a local name first (Pinocchio's frame placements are a vector that lives in
        # ``data`` and is updated in place)
        oMf = data.oMf
        joint_jacobians, placements = pin.computeJointJacobians, pin.updateFramePlacements
        joint_hessians, jacobians = pin.computeJointKinematicHessians, pin.getFrameJacobian
        frame_hessian, buffer_shape = pin.getFrameKinematicHessian, (nvp, nvp, 6)
        per_frame = [
            (f, placement[i], jac[i], hess[i] if second else None, sup[i].block)
            for i, f in enumerate(frames)
        ]
        for k in range(n_batch):
            joint_jacobians(model, data, q_pin[k])
            placements(model, data)
            if second:
                joint_hessians(model, data)
            for f, place_f, jac_f, hess_f, block in per_frame:
                place_f[k] = oMf[f].homogeneous
                jac_f[k] = jacobians(model, data, f, _LWA)
                if hess_f is not None:
                    hess_f[k] = frame_hessian(model, data, f, _LWA).reshape(buffer_shape)[block]
        jac_q = jac @ self.G
        trans = np.ascontiguousarray(placement[..., :3, 3])
        rot = np.ascontiguousarray(placement[..., :3, :3])
        if not self.shape:  # one configuration: drop the batch axis of one
            trans, rot, jac_q = trans[:, 0], rot[:, 0], jac_q[:, 0]
            hess = [h[0] for h in hess]
        elif len(self.shape) > 1:  # a batch of several axes: restore them
            lead, n_f = self.shape, len(frames)
            trans = trans.reshape(n_f, *lead, 3)
            rot = rot.reshape(n_f, *lead, 3, 3)
            jac_q = jac_q.reshape(n_f, *lead, 6, self.nv)
            hess = [h.reshape(*lead, *h.shape[1:]) for h in hess]
        # per frame, views of the arrays above: (..., 3), (..., 3, 3), (..., 6, nv) and
        # Pinocchio's Hessian buffer on the frame's support, (..., s, s, 6) (order 2 only)
        self._trans = dict(zip(frames, trans, strict=True))
        self._rot = dict(zip(frames, rot, strict=True))
        self._jac = dict(zip(frames, jac_q, strict=True))
        self._flat = dict(zip(frames, hess, strict=True)) if second else {}

    def displaced(self, dv: FloatArray, *, order: int | None = None) -> KinematicState:
        """A state of the same frames at ``q ⊕ dv`` (one configuration), for finite differences.

        Pinocchio's configuration moves exactly, ``q_pin ⊕ G dv``, and every frame is read from
        it; the grasp vector ``q`` moves in its leading ``nv`` entries as if they were
        Euclidean — exact for the hand and contact coordinates a plugin reads from it, not for
        a spatial object's quaternion (whose placement comes from ``q_pin``).
        """
        if self.shape:
            raise ValueError("displaced() moves one configuration, not a batch")
        q_pin = pin.integrate(self.model, self.q_pin, self.G @ dv)
        q = np.array(self.q, dtype=float)
        n = min(q.size, np.size(dv))
        q[:n] += dv[:n]
        return KinematicState(
            self.model,
            self._scratch,
            q_pin,
            self.G,
            q,
            self.frames,
            order=self.order if order is None else order,
            supports=self._supports,
        )

    @property
    def frames(self) -> list[int]:
        """The frames this state evaluated (the only ones it can answer for)."""
        return list(self._jac)

    def _missing(self, frame_id: int) -> KeyError:
        return KeyError(
            f"frame {frame_id} was not evaluated in this batch or kept state: a state holds "
            f"only the frames its grasp's plugins declare (evaluated: {sorted(self._jac)}); "
            "declare it in the plugin's frames(), or ask Grasp.state(q, frames=[...]) for it"
        )

    def _second_order(self) -> None:
        if self.order < 2:
            raise RuntimeError(
                "KinematicState was evaluated with order=1; second derivatives need 2"
            )

    # ------------------------------------------------------------------ frames
    def position(self, frame_id: int) -> FloatArray:
        """World position of the frame origin [m], ``(..., 3)``."""
        trans = self._trans.get(frame_id)
        if trans is None:
            raise self._missing(frame_id)
        return trans

    def rotation(self, frame_id: int) -> FloatArray:
        """World rotation of the frame, ``(..., 3, 3)``."""
        rot = self._rot.get(frame_id)
        if rot is None:
            raise self._missing(frame_id)
        return rot

    def jacobian(self, frame_id: int) -> FloatArray:
        """``(v; ω)`` Jacobian of the frame in world axes, shape ``(..., 6, nv)``."""
        jac = self._jac.get(frame_id)
        if jac is None:
            raise self._missing(frame_id)
        return jac

    def hessian(self, frame_id: int) -> FloatArray:
        """Raw ``∂J[:, a]/∂q_b`` of the frame, shape ``(..., 6, nv, nv)`` (not symmetrised)."""
        self._second_order()
        hess = self._hess.get(frame_id)
        if hess is None:
            raw = _from_buffer(self._raw_hessian(frame_id))
            g = self._g_support(frame_id)
            hess = g.T @ raw @ g  # (..., 6, nv, nv): Gᵀ H_k G for each row k
            self._hess[frame_id] = hess
        return hess

    def _support(self, frame_id: int) -> FrameSupport:
        sup = self._supports.get(frame_id)
        if sup is None:  # a frame the grasp did not declare: the whole model
            index = np.arange(self.model.nv)
            sup = FrameSupport(index, self.G, (slice(None), slice(None)))
        return sup

    def _g_support(self, frame_id: int) -> FloatArray:
        """Rows of ``G`` on the frame's support."""
        return self._support(frame_id).G

    def _raw_hessian(self, frame_id: int) -> FloatArray:
        """Pinocchio's kinematic Hessian buffer on the frame's support, as
        ``F[..., b, a, i] = ∂J[i, a]/∂v_b`` (``a``, ``b`` the support's velocity indices)."""
        self._second_order()
        flat = self._flat.get(frame_id)
        if flat is None:
            raise self._missing(frame_id)
        return flat

    def weighted_hessian(self, frame_id: int, weight: FloatArray) -> FloatArray:
        """``Σ_k w_k ∂J[k, a]/∂q_b`` for a weight ``w`` (..., 6) on the ``(v; ω)`` rows,
        shape ``(..., nv, nv)`` (not symmetrised).

        Contracting before the change to grasp coordinates costs one ``(nv_pin)²`` matrix per
        frame instead of six.
        """
        flat = self._raw_hessian(frame_id)
        n = flat.shape[-2]
        lead = flat.shape[:-3]
        m = (flat.reshape(*lead, n * n, 6) @ weight[..., :, None]).reshape(*lead, n, n)
        g = self._g_support(frame_id)
        return np.asarray(g.T @ m.swapaxes(-1, -2) @ g)

    def weighted_second_derivative(
        self, frame_id: int, terms: Sequence[tuple[FloatArray | None, FloatArray, bool]]
    ) -> FloatArray:
        r"""``Σ_terms Σ_k w_k ∂²x_k/∂q_a∂q_b`` for points or vectors fixed in one frame, shape
        ``(..., nv, nv)``, not symmetrised.

        Each term is ``(local, w, point)``: a point (``point``) or vector ``local`` of the
        frame (``None`` for the frame origin) and a world weight ``w`` (..., 3). With
        ``r = R·local``, ``x = o + r`` (point) or ``r`` (vector):

        .. math::  w·∂_b(J_v^a + ω_a × r) = w·∂_b J_v^a + (r × w)·∂_b ω_a
                   + ω_a·\big((ω_b × r) × w\big),

        the first term only for a point. Equal to ``w`` contracted with
        :meth:`point_hessian`/:meth:`vector_hessian` (before symmetrising), at a fraction of
        the cost: one contraction of the frame's kinematic Hessian for all the terms.
        """
        rot = self.rotation(frame_id)
        world = [(None if r is None else matvec(rot, r), w, point) for r, w, point in terms]
        return self.weighted_second_derivative_world(frame_id, world)

    def weighted_second_derivative_world(
        self, frame_id: int, terms: Sequence[tuple[FloatArray | None, FloatArray, bool]]
    ) -> FloatArray:
        """:meth:`weighted_second_derivative` with each term's vector given in world axes,
        ``(r, w, point)`` with ``r = R·local`` (..., 3) (``None`` for the frame origin): for a
        caller that has ``r`` at hand already."""
        omega = self.jacobian(frame_id)[..., 3:, :]
        w6 = np.zeros((*self.shape, 6))  # (linear; angular) weight on the frame's Hessian
        m = np.zeros((*self.shape, 3, 3))  # ω_a·((ω_b × r) × w) = ω_aᵀ [w]× [r]× ω_b
        for r, weight, point in terms:
            if r is None:  # the frame origin: no rotation part
                w6[..., :3] += weight
                continue
            rx = cross_matrix(r)
            w6[..., 3:] += matvec(rx, weight)  # r × w
            if point:
                w6[..., :3] += weight
            m += cross_matrix(weight) @ rx
        out = self.weighted_hessian(frame_id, w6)
        out += omega.swapaxes(-1, -2) @ (m @ omega)
        return out

    # ------------------------------------------------------------------ points and vectors
    def point(self, frame_id: int, local: FloatArray) -> FloatArray:
        """World position of the point ``local`` [m] fixed in the frame, ``(..., 3)``."""
        return self.position(frame_id) + matvec(self.rotation(frame_id), local)

    def point_jacobian(self, frame_id: int, local: FloatArray) -> FloatArray:
        """``∂x/∂q`` of a point fixed in the frame, shape ``(..., 3, nv)``."""
        r = matvec(self.rotation(frame_id), local)
        jac = self.jacobian(frame_id)
        return jac[..., :3, :] - cross_matrix(r) @ jac[..., 3:, :]

    def point_hessian(self, frame_id: int, local: FloatArray) -> FloatArray:
        """Symmetrised ``∂²x/∂q∂q`` of a point fixed in the frame, shape ``(..., 3, nv, nv)``."""
        if not np.any(local):  # the frame origin
            return _sym(self.hessian(frame_id)[..., :3, :, :])
        r = matvec(self.rotation(frame_id), local)
        return _sym(self.hessian(frame_id)[..., :3, :, :] + self._rotating_raw(frame_id, r))

    def vector(self, frame_id: int, local: FloatArray) -> FloatArray:
        """World components of a vector fixed in the frame, ``(..., 3)``."""
        return matvec(self.rotation(frame_id), local)

    def vector_jacobian(self, frame_id: int, local: FloatArray) -> FloatArray:
        """``∂(R v)/∂q = ω_a × R v``, shape ``(..., 3, nv)``."""
        r = matvec(self.rotation(frame_id), local)
        return -cross_matrix(r) @ self.jacobian(frame_id)[..., 3:, :]

    def vector_hessian(self, frame_id: int, local: FloatArray) -> FloatArray:
        """Symmetrised ``∂²(R v)/∂q∂q``, shape ``(..., 3, nv, nv)``."""
        r = matvec(self.rotation(frame_id), local)
        return _sym(self._rotating_raw(frame_id, r))

    def _rotating_raw(self, frame_id: int, r: FloatArray) -> FloatArray:
        """Raw ``∂(ω_a × r)/∂q_b = (∂ω_a/∂q_b) × r + ω_a × (ω_b × r)`` for ``r = R v``."""
        hess_w = self.hessian(frame_id)[..., 3:, :, :]  # (..., 3, nv, nv): d omega_a / d q_b
        w = self.jacobian(frame_id)[..., 3:, :]  # (..., 3, nv)
        nv = w.shape[-1]
        rx = cross_matrix(r)
        lead = hess_w.shape[:-3]
        # h × r = −[r]× h
        term1 = -np.reshape(rx @ np.reshape(hess_w, (*lead, 3, nv * nv)), hess_w.shape)
        x = -rx @ w  # (..., 3, nv): omega_b × r
        # term2[i, a, b] = (omega_a × x_b)_i
        term2 = (
            w[..., _NEXT, :, None] * x[..., _PREV, None, :]
            - w[..., _PREV, :, None] * x[..., _NEXT, None, :]
        )
        return np.asarray(term1 + term2)

    def angular_jacobian_z(self, frame_id: int) -> FloatArray:
        """``∂φ/∂q`` of the frame's planar angle about world z, shape ``(..., nv)``."""
        return np.array(self.jacobian(frame_id)[..., 5, :])

    def angular_hessian_z(self, frame_id: int) -> FloatArray:
        """Symmetrised ``∂²φ/∂q∂q`` of the planar angle about world z."""
        return _sym(self.hessian(frame_id)[..., 5, :, :])
