r"""Grasp: a hand, an object, contacts and tendons (``docs/derivations.md``, "Coordinates").

Coordinates (labelled, in this order)::

    q = [ θ (hand: joints and flexure modes) ; s (contact parameters) ; u (object pose) ]

``u`` is ``(x, y, ψ)`` in the palm frame for a planar hand, and a position plus unit quaternion
(Pinocchio's ``x y z qx qy qz qw``) for a spatial one; then ``q`` has ``nq = nv + 1`` entries
and every derivative is with respect to the tangent ``δq`` (``nv`` entries; the object's part
is ``(v, ω)`` in the object frame), with ``q ⊕ δq`` by :meth:`Grasp.integrate`.

Constraint rows: every contact's rows in contact order, then the hand's own closure rows
(couplings, then loop closures: :mod:`underact.closures`), then one row per tendon,

.. math::  ω(q) = 0, \qquad a(q) = α ,

with Jacobians ``Ω`` and ``A`` (eq. 4). The closure rows are part of ``ω`` (and their
multipliers of ``λ``) but belong to no contact: a free hand (``use_contacts=False``) keeps them.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from underact import registry
from underact.closures import HandClosures
from underact.description.types import PadAnnotation
from underact.errors import GraspError, InvalidArgumentError, UnknownNameError
from underact.kinematics import KinematicState, frame_support
from underact.model import HandModel
from underact.objects import ObjectShape

if TYPE_CHECKING:
    from underact.bodies import BodyContacts

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Coordinate:
    """One tangent coordinate of the grasp: ``label``, unit dimension, and what owns it."""

    label: str
    unit: str
    group: str  # "hand", "contact" or "object"


@dataclass(frozen=True)
class ContactClosure:
    """Result of bringing the pads onto the object (:meth:`Grasp.close_contacts`).

    Attributes:
        q: The configuration reached.
        residual: ``|ω(q)|`` there [m / rad].
        iterations: Gauss–Newton iterations used.
        converged: ``residual`` below the tolerance.
        limits_violated: Labels of coordinates outside their limits at ``q``.
    """

    q: FloatArray
    residual: float
    iterations: int
    converged: bool
    limits_violated: tuple[str, ...]


def _check_planar_normal(hand: HandModel, pad: PadAnnotation) -> None:
    """Refuse a pad whose normal has no direction in a planar hand's plane.

    A planar contact measures the angle of the pad normal about z; a normal along ±z of the
    root frame (anywhere along the pad) has none. Checked at zero joint angles: the links of a
    planar hand turn about z only, which keeps in-plane lengths.

    Raises:
        InvalidArgumentError: naming the pad, its link and the fix.
    """
    from underact.description._urdf import joint_frames
    from underact.plugins.contacts.pad import PadCurve

    desc = hand.description
    frames = joint_frames(desc.root_link, desc.joints)
    rotation = next((frames[j.name][0] for j in desc.joints if j.child == pad.link), np.eye(3))
    curve = PadCurve(pad)
    samples = np.linspace(0.0, curve.length, 9) if curve.rho > 0.0 else np.zeros(1)
    in_plane = min(float(np.linalg.norm((rotation @ curve.normal(s))[:2])) for s in samples)
    if in_plane < 1e-6:
        raise InvalidArgumentError(
            f"pad {pad.name!r} on link {pad.link!r}: its normal is along z of the palm frame, "
            "so a planar contact cannot tell which way it faces; give the pad a normal in the "
            "hand's x–y plane (`underact init` writes one from the fingertip geometry)"
        )


def _pads_named(pads: Sequence[PadAnnotation], names: Sequence[str]) -> list[str]:
    """Pad names for ``names``: a pad's name, or a link's for every pad on it (file order).

    Raises:
        UnknownNameError: a name that is neither, listing the pads and the links with pads.
    """
    out: list[str] = []
    known = {p.name for p in pads}
    for name in names:
        if name in known:
            out.append(name)
            continue
        on_link = [p.name for p in pads if p.link == name]
        if not on_link:
            links = [p.link for p in pads if p.link not in known]
            valid = [p.name for p in pads] + list(dict.fromkeys(links))
            raise UnknownNameError("pad", name, valid)
        out.extend(on_link)
    return out


def default_contact(motion: str) -> str:
    """The contact type a grasp uses unless told: ``rolling`` (planar), ``point`` (spatial)."""
    return "rolling" if motion == "planar" else "point"


class Grasp:
    """A hand holding an object through contacts on its pads, driven by its tendons.

    Args:
        hand: The hand model.
        obj: The object's shape.
        contacts: One contact type for every pad (``"rolling"``), or one per pad in pad order;
            ``None``: :func:`default_contact` of the hand's motion on every pad.
        pads: Names of the pads in contact (default: every pad of the hand, in file order),
            each at most once; a link's name stands for every pad on that link.
        bodies: ``contact`` (the default): hand bodies and the object do not interpenetrate,
            every equilibrium keeps their gaps non-negative (:mod:`underact.bodies`), their
            contacts frictionless; ``friction``: as ``contact``, and a body contact does not
            slide (:class:`~underact.bodies.BodyAnchor`), its friction cost judged like the
            pads'; ``ignore``: only the pads touch.

    Raises:
        InvalidArgumentError: a contact type that does not fit the hand (planar/spatial) or the
            pad, the wrong number of contact types, or a pad named twice.
        UnknownNameError: an unknown contact type or pad, listing the valid ones.
    """

    def __init__(
        self,
        hand: HandModel,
        obj: ObjectShape,
        contacts: str | Sequence[str] | None = None,
        *,
        pads: Sequence[str] | None = None,
        bodies: str = "contact",
    ) -> None:
        from underact.bodies import check_bodies

        #: ``contact``, ``friction`` or ``ignore`` (see ``bodies`` above).
        self.body_mode = check_bodies(bodies)
        self.hand = hand
        self.obj = obj
        desc = hand.description
        all_pads = {p.name: p for p in desc.pads}
        pad_names = (
            _pads_named(desc.pads, pads) if pads is not None else [p.name for p in desc.pads]
        )
        if not pad_names:
            raise InvalidArgumentError(
                f"hand {desc.name!r} has no pads; a grasp needs at least one"
            )
        for k, name in enumerate(pad_names):
            if name in pad_names[:k]:
                raise InvalidArgumentError(
                    f"pads: {name!r} is named twice; each pad is in contact at most once",
                    parameter="pads",
                )
        if contacts is None:
            contacts = default_contact(hand.motion)
        kinds = [contacts] * len(pad_names) if isinstance(contacts, str) else list(contacts)
        if len(kinds) == 1 and len(pad_names) > 1:
            kinds = kinds * len(pad_names)
        if len(kinds) != len(pad_names):
            raise InvalidArgumentError(
                f"contacts: {len(kinds)} contact types for {len(pad_names)} pads "
                f"({', '.join(pad_names)}); give one type for all pads or one per pad",
                parameter="contacts",
            )
        self.n_theta = hand.n_theta
        self.contacts = []
        index = self.n_theta  # each contact's own coordinates follow the hand's
        for pad_name, kind in zip(pad_names, kinds, strict=True):
            cls = registry.contacts.get(kind)
            if cls.motion != hand.motion:
                fitting = [
                    n
                    for n in registry.contacts.names()
                    if registry.contacts.get(n).motion == hand.motion
                ]
                raise InvalidArgumentError(
                    f"contacts {kind}: a {cls.motion} contact, but hand {desc.name!r} is "
                    f"{hand.motion}; {hand.motion} contact types: {', '.join(fitting)}",
                    parameter="contacts",
                )
            pad = all_pads[pad_name]
            if pad.shape not in cls.pad_shapes:
                raise InvalidArgumentError(
                    f"contacts {kind}: pad {pad_name!r} is {pad.shape}; {kind} needs one of "
                    + ", ".join(cls.pad_shapes),
                    parameter="contacts",
                )
            if cls.motion == "planar":
                _check_planar_normal(hand, pad)
            contact = cls(pad, obj, hand, index)
            self.contacts.append(contact)
            index += contact.n_coords
        self.tendons = [registry.tendons.get(t.route)(t, hand) for t in desc.tendons]

        # --- coordinate layout -------------------------------------------------------
        self.n_params = index - self.n_theta
        self.object_q = slice(index, index + hand.object_nq)
        self.object_v = slice(index, index + hand.object_nv)
        self.nq = index + hand.object_nq
        self.nv = index + hand.object_nv
        self.G = np.zeros((hand.pin_model.nv, self.nv))
        self.G[:, : self.n_theta] = hand.G_theta
        self.G[hand.object_v_indices, self.object_v] = np.eye(hand.object_nv)
        self.coordinates = self._coordinates()
        #: The hand's coupling and loop-closure rows (imposed with or without contacts).
        self.closures = HandClosures(hand, self.nv)
        n_touch = sum(c.rows for c in self.contacts)
        #: Rows of ``ω`` (and ``λ``): the contacts' rows, then :attr:`closures`' rows.
        self.n_contact_rows = n_touch + self.closures.rows
        #: The closure rows' place in ``ω``, ``Ω`` and ``λ``.
        self.closure_rows = slice(n_touch, self.n_contact_rows)
        starts = np.cumsum([0] + [c.rows for c in self.contacts])
        #: Each contact's rows in ``ω``, ``Ω`` and ``λ`` (contact order), computed once.
        self.contact_rows: tuple[slice, ...] = tuple(
            slice(int(a), int(b)) for a, b in itertools.pairwise(starts)
        )
        self._limits: tuple[FloatArray, FloatArray] | None = None
        self._pin_data = hand.pin_model.createData()
        # the frames the contacts and tendons read (fixed when they are built), with supports
        frames = [f for c in self.contacts for f in c.frames()]
        frames += [f for t in self.tendons for f in t.frames()]
        frames += self.closures.frames()
        self._frames = list(dict.fromkeys(frames))
        self._supports = {f: frame_support(hand.pin_model, f, self.G) for f in self._frames}
        self._frame_lists: dict[tuple[int, ...], list[int]] = {}  # see _evaluated_frames
        if hand.motion == "spatial":  # the object's Lie group SE(3), as a Pinocchio model
            self._lie = pin.Model()
            self._lie.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "object")

    @property
    def body_friction(self) -> bool:
        """Whether body contacts do not slide (``bodies="friction"``)."""
        return self.body_mode == "friction"

    @property
    def bodies(self) -> BodyContacts | None:
        """The body pairs that can touch and their gaps (``None`` with ``bodies="ignore"`` or
        without collision geometry), built on first use."""
        if not hasattr(self, "_bodies"):
            from underact.bodies import TOUCHING_MODES, BodyContacts

            self._bodies = (
                BodyContacts.of(
                    self.hand,
                    self.obj,
                    [c.pad.link for c in self.contacts],
                    self.G,
                )
                if self.body_mode in TOUCHING_MODES
                else None
            )
        return self._bodies

    # ------------------------------------------------------------------ coordinates
    def _coordinates(self) -> list[Coordinate]:
        out = [
            Coordinate(label, unit, "hand")
            for label, unit in zip(self.hand.theta_labels, self.hand.theta_units, strict=True)
        ]
        for contact in self.contacts:
            out.extend(
                Coordinate(lab, unit, "contact")
                for lab, unit in zip(
                    contact.coordinate_labels(), contact.coordinate_units(), strict=True
                )
            )
        if self.hand.motion == "planar":
            names = [("object.x", "length"), ("object.y", "length"), ("object.psi", "angle")]
        else:
            names = [(f"object.{a}", "length") for a in ("x", "y", "z")]
            names += [(f"object.r{a}", "angle") for a in ("x", "y", "z")]
        out.extend(Coordinate(lab, unit, "object") for lab, unit in names)
        return out

    @property
    def labels(self) -> list[str]:
        """Labels of the tangent coordinates ``δq``."""
        return [c.label for c in self.coordinates]

    @property
    def constraint_labels(self) -> list[str]:
        """Labels of the rows of ``[Ω; A]``."""
        rows = [f"{c.pad.name}.{r}" for c in self.contacts for r in c.row_labels]
        return rows + self.closures.labels + [f"tendon.{t.label}" for t in self.tendons]

    def limits(self) -> tuple[FloatArray, FloatArray]:
        """Bounds on the tangent coordinates (joint limits, pad extents; object free)."""
        if self._limits is None:  # fixed by the hand and the pads: assembled once
            lo = np.full(self.nv, -np.inf)
            hi = np.full(self.nv, np.inf)
            lo[: self.n_theta], hi[: self.n_theta] = self.hand.theta_limits()
            for c in self.contacts:
                lo[c.coords], hi[c.coords] = c.limits()
            self._limits = (lo, hi)
        return self._limits[0].copy(), self._limits[1].copy()

    # ------------------------------------------------------------------ Lie group
    def to_pinocchio(self, q: FloatArray) -> FloatArray:
        """Pinocchio configuration for grasp configuration ``q`` (or a batch ``(B, nq)``)."""
        q = np.asarray(q)
        q_pin = self.hand.hand_q_pin(q[..., : self.n_theta])
        q_pin[..., self.hand.object_q_indices] = q[..., self.object_q]
        return q_pin

    def integrate(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """``q ⊕ δq``: addition, and Pinocchio's free-flyer ``integrate`` on SE(3) for a
        spatial object; broadcasts over the rows of a batch."""
        out = np.array(q, dtype=float)
        dq = np.asarray(dq)
        if self.hand.motion == "planar":  # q and δq alike: θ, s, then (x, y, ψ)
            out += dq
            return out
        n = self.object_q.start
        out[..., :n] += dq[..., :n]
        pose = out[..., self.object_q]
        twist = np.broadcast_to(dq[..., self.object_v], (*pose.shape[:-1], 6))
        # row by row: a Pinocchio call costs about 1 µs, less than an SE(3) exponential written
        # in numpy on the batches a map solves (up to several hundred rows)
        moved = [
            pin.integrate(self._lie, a, b)
            for a, b in zip(pose.reshape(-1, 7), twist.reshape(-1, 6), strict=True)
        ]
        out[..., self.object_q] = np.reshape(moved, pose.shape)
        return out

    def difference(self, q0: FloatArray, q1: FloatArray) -> FloatArray:
        """``q1 ⊖ q0``: the tangent ``δq`` with ``q0 ⊕ δq = q1`` (Pinocchio's free-flyer
        ``difference`` for a spatial object); broadcasts over the rows of a batch."""
        q0, q1 = np.asarray(q0), np.asarray(q1)
        if self.hand.motion == "planar":  # q and δq alike: θ, s, then (x, y, ψ)
            return np.subtract(q1, q0, dtype=np.float64)
        shape = np.broadcast_shapes(q0.shape, q1.shape)[:-1]
        out = np.zeros((*shape, self.nv))
        n = self.object_q.start
        out[..., :n] = q1[..., :n] - q0[..., :n]
        a = np.broadcast_to(q0[..., self.object_q], (*shape, 7)).reshape(-1, 7)
        b = np.broadcast_to(q1[..., self.object_q], (*shape, 7)).reshape(-1, 7)
        tangent = [pin.difference(self._lie, x, y) for x, y in zip(a, b, strict=True)]
        out[..., self.object_v] = np.reshape(tangent, (*shape, 6))
        return out

    def state(self, q: FloatArray, *, order: int = 2, frames: Sequence[int] = ()) -> KinematicState:
        """Kinematics at ``q`` (``order=2`` includes second derivatives).

        ``q`` of shape ``(B, nq)`` gives a batch state (see :mod:`underact.kinematics`). The
        state evaluates the frames the contacts and tendons declare (:attr:`frames`), and any
        further Pinocchio ``frames`` asked for, when it is built and keeps them: it describes
        ``q`` however many states are built after it. Any other frame raises ``KeyError``.
        """
        q = np.asarray(q)
        evaluated = self._frames
        if frames:
            evaluated = self._evaluated_frames(frames)
        return KinematicState(
            self.hand.pin_model,
            self._pin_data,
            self.to_pinocchio(q),
            self.G,
            q,
            evaluated,
            order=order,
            supports=self._supports,
        )

    def _evaluated_frames(self, frames: Sequence[int]) -> list[int]:
        """:attr:`frames` and then ``frames``, each once, checked (and their supports known).

        The same few lists of ``int`` ids are asked for state after state (a solve's body
        frames): each is checked once and kept (at most 256 of them); any other list is checked
        every time.
        """
        key = tuple(frames)
        plain = all(type(f) is int for f in key)  # (5.0 or True would hash as 5 or 1)
        evaluated = self._frame_lists.get(key) if plain else None
        if evaluated is None:
            n_frames = self.hand.pin_model.nframes
            bad = [f for f in frames if not (isinstance(f, int | np.integer) and 0 <= f < n_frames)]
            if bad:
                raise InvalidArgumentError(
                    f"frames: {bad[0]!r} is not a Pinocchio frame id of hand "
                    f"{self.hand.description.name!r}; ids run from 0 to {n_frames - 1} "
                    "(HandModel.frame_id(name) gives one)"
                )
            evaluated = list(dict.fromkeys([*self._frames, *map(int, frames)]))
            for f in evaluated:
                if f not in self._supports:
                    self._supports[f] = frame_support(self.hand.pin_model, f, self.G)
            if plain:
                if len(self._frame_lists) >= 256:
                    self._frame_lists.clear()
                self._frame_lists[key] = evaluated
        return evaluated

    @property
    def batched(self) -> bool:
        """Whether every contact, tendon and joint model accepts batch states."""
        return (
            all(c.batched for c in self.contacts)
            and all(t.batched for t in self.tendons)
            and all(j.model.batched for j in self.hand.joints)
        )

    # ------------------------------------------------------------------ constraints
    @property
    def frames(self) -> list[int]:
        """Pinocchio frames the contacts and tendons read (every state evaluates these)."""
        return list(self._frames)

    # Every assembly below broadcasts over a batch state's leading axis.
    def contact_residual(self, state: KinematicState) -> FloatArray:
        """``ω(q)``: every contact's rows in contact order, then the closure rows."""
        parts = [c.residual(state) for c in self.contacts]
        return np.concatenate([*parts, self.closure_residual(state)], axis=-1)

    def contact_jacobian(self, state: KinematicState) -> FloatArray:
        """``Ω(q)``, shape ``(n_contact_rows, nv)`` (contacts, then closures)."""
        parts = [c.jacobian(state) for c in self.contacts]
        return np.concatenate([*parts, self.closure_jacobian(state)], axis=-2)

    def contact_curvature(self, state: KinematicState, lam: FloatArray) -> FloatArray:
        """``Σ_i λ_i ∇²ω_i`` over every row of ``ω`` (contacts and closures)."""
        lam = np.asarray(lam, dtype=float)
        if self.closures.rows:
            out = self.closure_curvature(state, lam[..., self.closure_rows])
        else:  # no closure rows: their term is zero, and the sum starts at the first contact
            out = np.zeros((*state.shape, self.nv, self.nv))
        for c, rows in zip(self.contacts, self.contact_rows, strict=True):
            out += c.curvature(state, lam[..., rows])
        return out

    def closure_residual(self, state: KinematicState) -> FloatArray:
        """The hand's closure rows alone (couplings, loops): ``ω[closure_rows]``."""
        return self.closures.residual(state)

    def closure_jacobian(self, state: KinematicState) -> FloatArray:
        """``Ω[closure_rows]``, shape ``(n_closure_rows, nv)``."""
        return self.closures.jacobian(state)

    def closure_curvature(self, state: KinematicState, nu: FloatArray) -> FloatArray:
        """``Σ_k ν_k ∇²c_k`` over the closure rows (``nu``: their multipliers alone)."""
        return self.closures.curvature(state, nu)

    @property
    def n_closure_rows(self) -> int:
        """Rows of the hand's closures (couplings and loops)."""
        return self.closures.rows

    def tendon_lengths(self, state: KinematicState) -> FloatArray:
        """``a(q)`` of every tendon [m, or rad for a direct drive]."""
        if not self.tendons:
            return np.zeros((*state.shape, 0))
        return np.stack([np.asarray(t.length(state), dtype=float) for t in self.tendons], axis=-1)

    def actuation_jacobian(self, state: KinematicState) -> FloatArray:
        """``A(q)``, shape ``(n_tendons, nv)``."""
        if not self.tendons:
            return np.zeros((*state.shape, 0, self.nv))
        return np.stack([t.jacobian(state) for t in self.tendons], axis=-2)

    def tendon_curvature(self, state: KinematicState, mu: FloatArray) -> FloatArray:
        """``Σ_j μ_j ∇²a_j`` (a :attr:`~underact.plugins.tendons.base.TendonRoute.linear`
        route adds nothing and is left out)."""
        out = np.zeros((*state.shape, self.nv, self.nv))
        mu = np.asarray(mu, dtype=float)
        for j, t in enumerate(self.tendons):
            if t.linear:
                continue
            m = mu[..., j]
            out += t.curvature(state, float(m) if m.ndim == 0 else m)
        return out

    def constraint_jacobian(self, state: KinematicState) -> FloatArray:
        """``[Ω; A]`` (eq. 4), rows labelled by :attr:`constraint_labels`."""
        return np.concatenate(
            [self.contact_jacobian(state), self.actuation_jacobian(state)], axis=-2
        )

    # ------------------------------------------------------------------ energy
    def energy(self, q: FloatArray) -> float | FloatArray:
        """Elastic energy ``V(q)`` [J] (joint springs and flexures)."""
        return self.hand.elastic_energy(np.asarray(q)[..., : self.n_theta])

    def energy_gradient(self, q: FloatArray) -> FloatArray:
        """``∇V`` over the tangent coordinates."""
        q = np.asarray(q)
        g = np.zeros((*q.shape[:-1], self.nv))
        g[..., : self.n_theta] = self.hand.elastic_gradient(q[..., : self.n_theta])
        return g

    def energy_hessian(self, q: FloatArray) -> FloatArray:
        """``∇²V``."""
        q = np.asarray(q)
        h = np.zeros((*q.shape[:-1], self.nv, self.nv))
        h[..., : self.n_theta, : self.n_theta] = self.hand.elastic_hessian(q[..., : self.n_theta])
        return h

    # ------------------------------------------------------------------ assembling
    def initial_guess(self) -> FloatArray:
        """A configuration to start closing the contacts from.

        The hand at zero (its springs' rest for the bundled hands; clipped into the limits),
        or mid-range for a plain URDF without annotations; the object where the hand's
        annotations put it, else at the centroid of the pads; contact parameters at the pad
        point nearest the object's centre.
        """
        q = np.zeros(self.nq)
        lo, hi = self.hand.theta_limits()
        start = np.zeros(self.n_theta)
        if not self.hand.description.annotated:
            # A plain URDF has no springs, hence no rest posture: start mid-range, a neutral
            # pre-shape from which fingers reach an object more easily than from zero.
            finite = np.isfinite(lo) & np.isfinite(hi)
            start[finite] = 0.5 * (lo[finite] + hi[finite])
        for joint in self.hand.joints:
            rest = getattr(joint.model, "rest", None)
            if isinstance(rest, float):
                start[joint.coords] = rest
        q[: self.n_theta] = np.clip(start, lo, hi)
        if self.hand.motion == "spatial":
            q[self.object_q] = np.array([0, 0, 0, 0, 0, 0, 1.0])
        centre = self._object_start(q)
        if self.hand.motion == "planar":
            q[self.object_q] = [centre[0], centre[1], 0.0]
        else:
            q[self.object_q.start : self.object_q.start + 3] = centre
        state = self.state(q, order=1)
        for c in self.contacts:
            q[c.coords] = c.initial_coordinates(state)
        return q

    def _object_start(self, q: FloatArray) -> FloatArray:
        desc = self.hand.description
        if desc.object_xyz is not None:
            return np.asarray(desc.object_xyz, dtype=float)
        state = self.state(q, order=1)
        points = np.array([c.pad_point_world(state) for c in self.contacts])
        return np.asarray(points.mean(axis=0))

    def set_references(self, q: FloatArray) -> None:
        """Fix every contact's reference (which material points touch) at ``q``."""
        state = self.state(q, order=1)
        for c in self.contacts:
            c.set_reference(state)

    def close_contacts(
        self,
        q: FloatArray | None = None,
        *,
        tol: float = 1e-11,
        max_iterations: int = 200,
        slide: bool = True,
    ) -> ContactClosure:
        """Bring every pad onto the object by a minimum-norm Gauss–Newton projection.

        Starting from ``q`` (default :meth:`initial_guess`), ``δq = −W⁻¹Ωᵀ(ΩW⁻¹Ωᵀ)⁻¹ω`` is
        iterated, the object's coordinates weighted 100× so that the fingers move to the
        object rather than the reverse. A coordinate whose step would leave its limits is
        frozen for that step (an active set on the joint and pad limits). Tendons are ignored.

        With ``slide`` (the default) the contacts' references — which material points touch —
        are fixed anew every few iterations at the current configuration, so the pads slide
        over the object while they approach it and the contacts are made where the pads
        first meet the surface; without it the references already set are kept.
        """
        if q is None:
            q = self.initial_guess()
        q = np.array(q, dtype=float)
        lo, hi = self.limits()
        zero = self.initial_guess_zero()
        residual = np.inf
        iterations = 0
        rounds = max(1, max_iterations // 10) if slide else 1
        per_round = 10 if slide else max_iterations
        for _ in range(rounds):
            if slide:
                self.set_references(q)
            q, residual, used = self._project(q, lo, hi, zero, tol, per_round)
            iterations += used
            if residual < tol:
                break
        tangent = self.difference(zero, q)
        bad = tuple(
            self.labels[i]
            for i in range(self.nv)
            if tangent[i] < lo[i] - 1e-9 or tangent[i] > hi[i] + 1e-9
        )
        return ContactClosure(q, residual, iterations, residual < max(tol, 1e-9), bad)

    def _project(
        self,
        q: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        zero: FloatArray,
        tol: float,
        max_iterations: int,
    ) -> tuple[FloatArray, float, int]:
        weights = np.ones(self.nv)
        weights[self.object_v] = 1e-2
        for it in range(max_iterations + 1):
            state = self.state(q, order=1)
            omega = self.contact_residual(state)
            residual = float(np.linalg.norm(omega))
            if residual < tol or it == max_iterations:
                return q, residual, it
            jac = self.contact_jacobian(state)
            x = self.difference(zero, q)
            w_inv = weights.copy()
            step = np.zeros(self.nv)
            for _ in range(self.nv):  # freeze, one pass at a time, what would leave its box
                jw = jac * w_inv
                gram = jw @ jac.T + 1e-12 * np.eye(jac.shape[0])
                step = -w_inv * (jac.T @ np.linalg.lstsq(gram, omega, rcond=None)[0])
                blocked = (((x + step < lo) & (step < 0)) | ((x + step > hi) & (step > 0))) & (
                    w_inv > 0
                )
                if not blocked.any():
                    break
                w_inv[blocked] = 0.0
            norm = float(np.linalg.norm(step))
            if norm > 0.2:
                step *= 0.2 / norm
            q = self.integrate(q, step)
        return q, residual, max_iterations

    def initial_guess_zero(self) -> FloatArray:
        """The zero configuration (object at the origin, identity orientation)."""
        q = np.zeros(self.nq)
        if self.hand.motion == "spatial":
            q[self.object_q.stop - 1] = 1.0
        return q

    def assemble(self) -> ContactClosure:
        """Initial guess, contact references, and contacts closed: a configuration to analyse.

        Raises:
            GraspError: when the pads cannot be brought onto the object, with the residual.
        """
        closure = self.close_contacts()
        if not closure.converged:
            raise GraspError(
                f"could not bring the pads of {self.hand.description.name!r} onto the "
                f"{self.obj.spec()} object: contact residual {closure.residual:.3g} after "
                f"{closure.iterations} Gauss–Newton iterations (is the object within reach?)"
            )
        return closure
