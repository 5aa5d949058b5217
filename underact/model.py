"""HandModel: the Pinocchio model of a hand and its object, and the hand coordinates.

The hand coordinates ``θ`` are those of docs/method.md §1: one per ordinary joint, ``m`` per SCM
flexure (its mode amplitudes). Pinocchio sees the flexure as ``N`` revolute sub-joints whose
angles are ``φ = B θ_flex``; every hand coordinate enters Pinocchio's tangent space through one
constant matrix ``G_θ`` (``v_pin = G_θ δθ``).

The object is its own subtree of the same Pinocchio model, below the universe: for a planar
hand three joints PX → PY → RZ (coordinates ``x, y, ψ`` in the palm frame), for a spatial hand
a free-flyer (position and unit quaternion, tangent ``(v, ω)`` in the object's frame).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from underact import registry
from underact._native import captured_stderr, exception_line
from underact.description.types import HandDescription, JointAnnotation, UrdfJoint
from underact.errors import ModelError, UnknownNameError

if TYPE_CHECKING:
    from underact.bodies import BodyCoverage

FloatArray = NDArray[np.float64]

#: Name of the object's body frame in the Pinocchio model.
OBJECT_FRAME = "underact_object"


@dataclass(frozen=True)
class HandJoint:
    """One movable URDF joint as the hand model realises it.

    Attributes:
        urdf: The URDF joint.
        model: Its joint model (plain, spring, flexure, ...).
        coords: Slice of the hand coordinates ``θ`` it owns.
        pin_joints: Pinocchio joint ids of its sub-joints (one for a plain joint).
        v_indices: Pinocchio tangent indices of those sub-joints.
    """

    urdf: UrdfJoint
    model: Any
    coords: slice
    pin_joints: tuple[int, ...]
    v_indices: tuple[int, ...]


class HandModel:
    """A hand description realised on Pinocchio, with its object body.

    Args:
        description: A validated :class:`~underact.description.types.HandDescription`.

    Attributes:
        description: The description it was built from.
        motion: ``planar`` or ``spatial``.
        pin_model: Pinocchio model of hand (flexures expanded) and object.
        joints: Movable joints in URDF order, with their coordinate slices.
        n_theta: Number of hand coordinates.
        theta_labels: Label of each hand coordinate.
        G_theta: ``∂v_pin/∂θ``, shape ``(nv_pin, n_theta)``.
        object_q_indices / object_v_indices: The object's slices in ``q_pin`` / ``v_pin``.
    """

    def __init__(self, description: HandDescription) -> None:
        self.description = description
        self.motion = description.motion
        source = _build_urdf_model(description)
        annotations = {a.joint: a for a in description.joint_models}
        self.joints: list[HandJoint] = []
        self.pin_model = pin.Model()
        self.pin_model.name = description.name
        self._copy_with_expansions(source, description, annotations)
        self._add_object()
        self.pin_data = self.pin_model.createData()
        self.n_theta = sum(j.model.n_coords for j in self.joints)
        self.theta_labels: list[str] = [
            lab for j in self.joints for lab in j.model.coordinate_labels()
        ]
        self.theta_units: list[str] = [u for j in self.joints for u in j.model.coordinate_units()]
        self.G_theta = np.zeros((self.pin_model.nv, self.n_theta))
        for joint in self.joints:
            self.G_theta[np.array(joint.v_indices), joint.coords] = joint.model.coordinate_map
        self.q_neutral = pin.neutral(self.pin_model)
        self._frame_ids = {f.name: i for i, f in enumerate(self.pin_model.frames)}
        self._link_names = set(description.links)

    # ------------------------------------------------------------------ construction
    def _copy_with_expansions(
        self, src: pin.Model, desc: HandDescription, annotations: dict[str, JointAnnotation]
    ) -> None:
        dst = self.pin_model
        urdf_joints = {j.name: j for j in desc.joints}
        last_sub = {0: 0}  # src joint id -> dst joint id carrying its child body
        child_offset = {0: pin.SE3.Identity()}  # src joint id -> placement of its child frame
        theta_start = 0
        for jid in range(1, src.njoints):
            name = src.names[jid]
            parent = src.parents[jid]
            placement = child_offset[parent] * src.jointPlacements[jid]
            urdf = urdf_joints.get(name)
            if urdf is None:
                raise ModelError(f"Pinocchio joint {name!r} has no URDF joint of that name")
            if urdf.type in ("floating", "planar"):
                raise ModelError(
                    f"{urdf.source}: joint {name!r} is {urdf.type}; hand joints must be "
                    "revolute, continuous, prismatic or fixed"
                )
            annotation = annotations.get(name)
            model_name = annotation.model if annotation else "plain"
            cls = registry.joints.get(model_name)
            jmodel = cls(urdf, annotation.params if annotation else {})
            offsets, child = jmodel.sub_joint_offsets()
            ids: list[int] = []
            previous = last_sub[parent]
            for k, offset in enumerate(offsets):
                sub_placement = (
                    placement * pin.SE3(np.eye(3), np.asarray(offset))
                    if k == 0
                    else pin.SE3(np.eye(3), np.asarray(offset))
                )
                if len(offsets) == 1:
                    sub_model = src.joints[jid]
                    sub_name = name
                else:
                    sub_model = pin.JointModelRevoluteUnaligned(np.asarray(urdf.axis, dtype=float))
                    sub_name = f"{name}.seg{k}"
                previous = dst.addJoint(previous, sub_model, sub_placement, sub_name)
                ids.append(previous)
            last_sub[jid] = previous
            child_offset[jid] = pin.SE3(np.eye(3), np.asarray(child))
            dst.appendBodyToJoint(previous, src.inertias[jid], child_offset[jid])
            v_idx = tuple(int(dst.joints[i].idx_v) for i in ids)
            n = jmodel.n_coords
            self.joints.append(
                HandJoint(urdf, jmodel, slice(theta_start, theta_start + n), tuple(ids), v_idx)
            )
            theta_start += n
        # Frames: same order as in src, re-parented onto the last sub-joint.
        frame_map = {0: 0}
        for fid in range(1, len(src.frames)):
            frame = src.frames[fid]
            jp = frame.parentJoint
            new = pin.Frame(
                frame.name,
                last_sub[jp],
                frame_map.get(frame.parentFrame, 0),
                child_offset[jp] * frame.placement,
                frame.type,
            )
            frame_map[fid] = dst.addFrame(new, False)

    def _add_object(self) -> None:
        m = self.pin_model
        inertia = pin.Inertia(1e-3, np.zeros(3), 1e-7 * np.eye(3))
        if self.motion == "planar":
            jx = m.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "underact_object_x")
            jy = m.addJoint(jx, pin.JointModelPY(), pin.SE3.Identity(), "underact_object_y")
            jz = m.addJoint(jy, pin.JointModelRZ(), pin.SE3.Identity(), "underact_object_psi")
            last, first = jz, jx
        else:
            first = last = m.addJoint(
                0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "underact_object_pose"
            )
        m.appendBodyToJoint(last, inertia, pin.SE3.Identity())
        jf = m.addJointFrame(last, 0)
        self.object_frame = m.addBodyFrame(OBJECT_FRAME, last, pin.SE3.Identity(), jf)
        q0 = m.joints[first].idx_q
        v0 = m.joints[first].idx_v
        nq = 3 if self.motion == "planar" else 7
        nv = 3 if self.motion == "planar" else 6
        self.object_q_indices = slice(q0, q0 + nq)
        self.object_v_indices = slice(v0, v0 + nv)

    # ------------------------------------------------------------------ geometry
    def geometry_model(self, kind: str = "visual") -> pin.GeometryModel:
        """The URDF's visual or collision geometry on this model, ``package://`` resolved.

        Meshes are looked up in the description's ``package_dirs`` (the URDF's folder and its
        parents, and example-robot-data's share folder).

        Raises:
            ModelError: a mesh that cannot be found, naming it and the folders searched.
        """
        kinds = {"visual": pin.GeometryType.VISUAL, "collision": pin.GeometryType.COLLISION}
        if kind not in kinds:
            raise ModelError(f"geometry kind {kind!r}: allowed: visual, collision")
        dirs = [str(p) for p in self.description.package_dirs]
        with captured_stderr() as printed:
            try:
                return pin.buildGeomFromUrdfString(
                    self.pin_model,
                    self.description.urdf_xml.decode("utf-8"),
                    kinds[kind],
                    package_dirs=dirs,
                )
            except (RuntimeError, ValueError) as exc:
                failure = exception_line(str(exc))
        detail = printed.summary()
        raise ModelError(
            f"{self.description.urdf_path}: {failure}"
            + (f" ({detail})" if detail else "")
            + f" (searched package folders: {', '.join(dirs)})"
        )

    @property
    def body_coverage(self) -> BodyCoverage:
        """The hand's bodies and those body contacts cannot keep apart (no collision
        geometry they take: :func:`underact.bodies.body_coverage`), built on
        first use."""
        if not hasattr(self, "_body_coverage"):
            from underact.bodies import body_coverage

            self._body_coverage = body_coverage(self)
        return self._body_coverage

    def finger_clearance(self, q_pin: FloatArray) -> tuple[float, str] | None:
        """Smallest distance [m] between collision geometry on different fingers, and the pair.

        Fingers are the branches of the kinematic tree below the palm; geometry on the palm and
        on the object is not checked. Negative: the fingers interpenetrate (nothing in the
        mechanics stops one finger passing through another). ``None`` when the URDF has no
        collision geometry on two different fingers.
        """
        checker = self._clearance_checker()
        if checker is None:
            return None
        geometry, data, names = checker
        # returns the index of the closest pair
        k = pin.computeDistances(self.pin_model, self._clearance_data, geometry, data, q_pin)
        pair = geometry.collisionPairs[k]
        distance = data.distanceResults[k].min_distance
        return float(distance), f"{names[pair.first]} – {names[pair.second]}"

    def _clearance_checker(self) -> tuple[Any, Any, list[str]] | None:
        if hasattr(self, "_clearance"):
            return self._clearance
        self._clearance: tuple[Any, Any, list[str]] | None = None
        try:
            geometry = self.geometry_model("collision")
        except ModelError:
            return None
        model = self.pin_model
        hand_joints = {j for joint in self.joints for j in joint.pin_joints}

        def branch(joint_id: int) -> int:
            while model.parents[joint_id] != 0:
                joint_id = model.parents[joint_id]
            return joint_id

        objects = list(geometry.geometryObjects)
        for i, a in enumerate(objects):
            for j in range(i + 1, len(objects)):
                b = objects[j]
                if a.parentJoint not in hand_joints or b.parentJoint not in hand_joints:
                    continue
                if branch(a.parentJoint) != branch(b.parentJoint):
                    geometry.addCollisionPair(pin.CollisionPair(i, j))
        if len(geometry.collisionPairs) == 0:
            return None
        self._clearance_data = model.createData()
        self._clearance = (geometry, geometry.createData(), [o.name for o in objects])
        return self._clearance

    # ------------------------------------------------------------------ look-ups
    def frame_id(self, name: str) -> int:
        """Pinocchio frame id of ``name``; raises listing valid frames (Pinocchio does not)."""
        try:
            return self._frame_ids[name]
        except KeyError:
            raise UnknownNameError("frame", name, sorted(self._frame_ids)) from None

    def link_frame(self, link: str) -> int:
        """Frame id of a URDF link; raises :class:`UnknownNameError` listing the links."""
        if link not in self._link_names:
            raise UnknownNameError("link", link, self.description.links)
        return self._frame_ids[link]

    def joint(self, name: str) -> HandJoint:
        """The movable joint ``name``; raises :class:`UnknownNameError` listing them."""
        for joint in self.joints:
            if joint.urdf.name == name:
                return joint
        raise UnknownNameError("movable joint", name, [j.urdf.name for j in self.joints])

    @property
    def object_nq(self) -> int:
        """Dimension of the object's configuration (3 planar, 7 spatial)."""
        return self.object_q_indices.stop - self.object_q_indices.start

    @property
    def object_nv(self) -> int:
        """Dimension of the object's tangent space (3 planar, 6 spatial)."""
        return self.object_v_indices.stop - self.object_v_indices.start

    def theta_limits(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper bounds of the hand coordinates ``θ``."""
        lo = np.full(self.n_theta, -np.inf)
        hi = np.full(self.n_theta, np.inf)
        for joint in self.joints:
            lo[joint.coords], hi[joint.coords] = joint.model.limits()
        return lo, hi

    def hand_q_pin(self, theta: FloatArray) -> FloatArray:
        """Pinocchio configuration of the hand for coordinates ``θ`` (object at neutral);
        ``θ`` may be a batch ``(B, n_theta)``."""
        theta = np.asarray(theta)
        if self.pin_model.nq == self.pin_model.nv:  # revolute and prismatic: q ⊕ v = q + v
            return np.asarray(self.q_neutral + theta @ self.G_theta.T)
        if theta.ndim > 1:
            return np.array([self.hand_q_pin(t) for t in theta])
        return pin.integrate(self.pin_model, self.q_neutral, self.G_theta @ theta)

    def _batched_joints(self, theta: FloatArray) -> bool:
        return np.ndim(theta) == 1 or all(j.model.batched for j in self.joints)

    def elastic_energy(self, theta: FloatArray) -> float | FloatArray:
        """Elastic energy of the hand [J]; ``θ`` may be a batch ``(B, n_theta)``."""
        if not self._batched_joints(theta):
            return np.array([self.elastic_energy(t) for t in theta])
        total = sum(j.model.energy(theta[..., j.coords]) for j in self.joints)
        return float(total) if np.ndim(theta) == 1 else np.asarray(total) + np.zeros(len(theta))

    def elastic_gradient(self, theta: FloatArray) -> FloatArray:
        """``∂V_elastic/∂θ``."""
        if not self._batched_joints(theta):
            return np.array([self.elastic_gradient(t) for t in theta])
        g = np.zeros(np.shape(theta))
        for j in self.joints:
            g[..., j.coords] = j.model.energy_gradient(theta[..., j.coords])
        return g

    def elastic_hessian(self, theta: FloatArray) -> FloatArray:
        """``∂²V_elastic/∂θ²`` (block diagonal)."""
        if not self._batched_joints(theta):
            return np.array([self.elastic_hessian(t) for t in theta])
        h = np.zeros((*np.shape(theta), self.n_theta))
        for j in self.joints:
            h[..., j.coords, j.coords] = j.model.energy_hessian(theta[..., j.coords])
        return h

    def nominal_dof(self) -> int:
        """Grübler DOF of the hand: each joint counts its model's nominal DOF."""
        return sum(j.model.nominal_dof for j in self.joints)

    def internal_coordinates(self) -> list[str]:
        """Hand coordinates beyond the nominal DOF (a flexure's extra modes)."""
        out: list[str] = []
        for j in self.joints:
            out.extend(j.model.coordinate_labels()[j.model.nominal_dof :])
        return out


def _build_urdf_model(description: HandDescription) -> pin.Model:
    with captured_stderr() as printed:
        try:
            return pin.buildModelFromXML(description.urdf_xml.decode("utf-8"))
        except (RuntimeError, ValueError) as exc:  # Pinocchio raises RuntimeError on bad URDF
            failure = str(exc)
    detail = printed.summary()
    raise ModelError(
        f"{description.urdf_path}: Pinocchio could not build the model: "
        + (f"{detail} ({failure})" if detail else failure)
    )
