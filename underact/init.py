r"""``underact init``: a sidecar of annotations that lets any hand grasp an object of a size.

:func:`init_sidecar` reads a hand (plain or annotated URDF, bundled or example-robot-data name)
and writes what a grasp needs and a plain URDF does not say:

* **Pads** on the fingertips (the leaf links), from each link's first collision primitive (its
  first visual primitive if it has no collision one): a ``box`` gives a flat pad on the face
  that looks most toward the object, along its longer side; a ``sphere`` gives a sphere pad; a
  ``cylinder`` gives a flat pad on its end cap when the object is off its end, else an arc of
  its side (±60° about the direction of the object) — or, on a planar hand whose cylinder lies
  in the plane, a flat pad along its side. A leaf link with no primitive (a mesh only, or
  nothing) gets no pad, named in the notes; no pad at all is refused.
* **Springs and tendons**, for a plain hand only, and said to be assumptions (in the summary and
  as XML comments): a *finger* is the chain of movable joints from the palm to a fingertip. A
  joint *flexes* its finger when it belongs to that finger only, moves its fingertip
  (``|a × r| ≥ 0.3 |r|``, ``a`` the axis, ``r`` from the joint to the fingertip) and turns about
  the axis most of those joints share (an abduction joint turns about another). Closing is the
  side that moves the fingertip toward the object (the centroid of the fingertips) when that is
  clear (``|(a × r)·d| ≥ 0.3 |r|``, ``d`` the unit direction to it), else the side of the
  larger range of motion from zero (fingers flex farther than they extend). Each finger's flexing
  joints get one pulley tendon (radius ``±max(2 mm, 0.1 |r|)`` on the first, half the previous
  one's on each further joint, at least 2 mm; signed so that pulling closes) and a torsion
  spring (50 mN·m/rad on the first, four times stiffer at each further joint, rest at the URDF's
  zero clipped into the limits), the proportions of the paper's iHY finger (Odhner & Dollar
  2015: 9/4.25 mm pulleys, 44/195 mN·m/rad); every other movable joint
  keeps its direct drive and no spring.
* **object_xyz**, where the closing fingers meet an object of that size. First guess: the
  centroid of the fingertip primitives' centres at the start posture. The guess is checked by
  closing the tendons on it (the first step of the initial grasp); if they cannot bring every
  pad onto the object there, the object is placed where the minimum-norm projection of the
  fingers and the object onto contact (:meth:`~underact.grasp.Grasp.close_contacts`) puts it,
  and that is checked the same way.

Then the whole sidecar is checked: loaded back, the initial grasp at the default squeeze is
solved, and its outcome (or the physical causes of its failure, :mod:`underact.analysis.diagnosis`)
is part of the result.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from lxml import etree
from numpy.typing import NDArray

from underact.description import load_hand as read_description
from underact.description import write_annotations
from underact.description._problems import ProblemLog
from underact.description._urdf import rotation_rpy
from underact.description._xml import elements, local_name, namespace_of, parse_document
from underact.description.types import (
    HandDescription,
    JointAnnotation,
    PadAnnotation,
    Pulley,
    SourceLocation,
    TendonAnnotation,
    Vector3,
)
from underact.errors import GraspError, InvalidArgumentError, UnderactError
from underact.grasp import Grasp
from underact.model import HandModel
from underact.objects import ObjectShape

FloatArray = NDArray[np.float64]

#: Torsion stiffness [N·m/rad] assumed on a finger's first flexing joint of a plain hand.
ASSUMED_STIFFNESS = 0.05
#: Each further flexing joint of the finger is this many times stiffer.
STIFFNESS_RATIO = 4.0
#: Pulley radius [m] assumed on a finger's first flexing joint: this fraction of the distance
#: from the joint to the fingertip (half the previous joint's on each further one)...
PULLEY_FRACTION = 0.1
#: ...but at least this [m].
MIN_PULLEY = 0.002
#: A joint can flex its finger when ``|a × r| ≥`` this ``× |r|``.
FLEXING = 0.3
#: Half-angle [rad] of the arc pad put on a cylinder's side.
ARC_HALF_ANGLE = math.pi / 3


@dataclass(frozen=True)
class PadChoice:
    """A pad ``init`` put on a fingertip, and the geometry it came from.

    Attributes:
        pad: The pad.
        source: What it was made from, e.g. ``collision box 20 × 10 × 8 mm``.
    """

    pad: PadAnnotation
    source: str


@dataclass(frozen=True)
class GraspCheck:
    """The written sidecar, tried.

    Attributes:
        touched: The tendons brought every pad onto the object at ``object_xyz``.
        converged: The initial grasp at the default squeeze reached an equilibrium, with body
            contacts as ``report`` solves it.
        squeeze: That squeeze [m, or rad for angle inputs].
        messages: What stood in the way, in physical terms (empty when it worked).
        works: Where it did not converge, a smaller squeeze that reaches an equilibrium (the
            largest the continuation reached), or ``None``.
    """

    touched: bool
    converged: bool
    squeeze: float
    messages: tuple[str, ...] = ()
    works: float | None = None


@dataclass(frozen=True)
class Sidecar:
    """What ``init`` chose for a hand and an object.

    Attributes:
        description: The hand with the chosen annotations (``annotated=True``).
        xml: The sidecar document (UTF-8), with the assumptions as comments.
        object_xyz: Where the object's centre starts, palm frame [m].
        placement: How ``object_xyz`` was found.
        pads: The pads and their geometry (empty when the hand's own pads were kept).
        assumed_springs: The springs assumed (joint models), for a plain hand.
        assumed_tendons: The tendons assumed (pulley routes), for a plain hand.
        direct: Joints left on their own direct drive.
        notes: Everything else worth saying (skipped links, kept annotations).
        check: The outcome of trying the sidecar.
    """

    description: HandDescription
    xml: bytes
    object_xyz: Vector3
    placement: str
    pads: tuple[PadChoice, ...]
    assumed_springs: tuple[JointAnnotation, ...]
    assumed_tendons: tuple[TendonAnnotation, ...]
    direct: tuple[str, ...]
    notes: tuple[str, ...] = ()
    check: GraspCheck | None = field(default=None)


# ---------------------------------------------------------------------- geometry
@dataclass(frozen=True)
class _Primitive:
    """A URDF primitive on a link: ``kind``, ``size`` [m], pose in the link frame."""

    kind: str  # box, cylinder, sphere
    size: tuple[float, ...]  # box: x y z; cylinder: radius, length; sphere: radius
    rotation: FloatArray
    centre: FloatArray
    element: str  # collision or visual

    def describe(self) -> str:
        mm = [f"{v * 1e3:.4g}" for v in self.size]
        if self.kind == "box":
            return f"{self.element} box {' × '.join(mm)} mm"
        if self.kind == "cylinder":
            return f"{self.element} cylinder radius {mm[0]} mm, length {mm[1]} mm"
        return f"{self.element} sphere radius {mm[0]} mm"


def _link_primitives(desc: HandDescription) -> dict[str, _Primitive]:
    """The first collision primitive of each link (else its first visual one)."""
    log = ProblemLog()
    robot = parse_document(desc.urdf_xml, str(desc.urdf_path), log)
    out: dict[str, _Primitive] = {}
    if robot is None:
        return out
    for link in elements(robot):
        if namespace_of(link) is not None or local_name(link) != "link":
            continue
        name = link.get("name", "")
        for kind in ("collision", "visual"):
            found = _first_primitive(link, kind)
            if found is not None:
                out[name] = found
                break
    return out


def _child(element: etree._Element, tag: str) -> etree._Element | None:
    for child in elements(element):
        if namespace_of(child) is None and local_name(child) == tag:
            return child
    return None


def _numbers(text: str | None, count: int) -> tuple[float, ...] | None:
    try:
        values = tuple(float(v) for v in (text or "").split())
    except ValueError:
        return None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        return None
    return values


def _first_primitive(link: etree._Element, kind: str) -> _Primitive | None:
    for element in elements(link):
        if namespace_of(element) is not None or local_name(element) != kind:
            continue
        geometry = _child(element, "geometry")
        if geometry is None:
            continue
        origin = _child(element, "origin")
        xyz = _numbers(origin.get("xyz", "0 0 0") if origin is not None else "0 0 0", 3)
        rpy = _numbers(origin.get("rpy", "0 0 0") if origin is not None else "0 0 0", 3)
        if xyz is None or rpy is None:
            continue
        rotation = rotation_rpy((rpy[0], rpy[1], rpy[2]))
        centre = np.asarray(xyz, dtype=float)
        for shape in elements(geometry):
            tag = local_name(shape)
            size: tuple[float, ...] | None = None
            if tag == "box":
                size = _numbers(shape.get("size"), 3)
            elif tag == "cylinder":
                radius, length = _numbers(shape.get("radius"), 1), _numbers(shape.get("length"), 1)
                size = radius + length if radius and length else None
            elif tag == "sphere":
                size = _numbers(shape.get("radius"), 1)
            if size is not None and all(0.0 < v < 10.0 for v in size):
                return _Primitive(tag, size, rotation, centre, kind)
    return None


def _unit(v: FloatArray) -> FloatArray:
    return np.asarray(v / np.linalg.norm(v))


def _vector(v: FloatArray) -> Vector3:
    values = [0.0 if abs(float(x)) < 1e-15 else float(x) for x in v]
    return (values[0], values[1], values[2])


def _orthogonal(n: FloatArray, prefer: FloatArray | None = None) -> FloatArray:
    """A unit vector orthogonal to ``n``: ``prefer`` made orthogonal, else the coordinate axis
    least aligned with ``n`` made orthogonal."""
    if prefer is not None:
        t = prefer - (prefer @ n) * n
        if np.linalg.norm(t) > 1e-6:
            return _unit(t)
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(n)))] = 1.0
    return _unit(axis - (axis @ n) * n)


def _pad_from_primitive(
    name: str,
    link: str,
    primitive: _Primitive,
    facing: FloatArray,
    plane_normal: FloatArray | None,
) -> PadAnnotation | None:
    """The pad on ``primitive`` that looks along ``facing`` (unit, link frame).

    ``plane_normal`` is the hand plane's normal in the link frame for a planar hand (pad
    normals and tangents must then lie in the plane), ``None`` for a spatial hand. ``None`` when
    the primitive gives no usable pad (no extent along any in-plane direction).
    """
    R, c = primitive.rotation, primitive.centre
    source = SourceLocation("<underact init>")

    def in_plane(v: FloatArray) -> bool:
        return plane_normal is None or abs(float(v @ plane_normal)) < 1e-6

    if primitive.kind == "sphere":
        (rho,) = primitive.size
        n = facing
        t = _orthogonal(n, None if plane_normal is None else np.cross(plane_normal, n))
        return PadAnnotation(
            name,
            link,
            "sphere",
            _vector(c + rho * n),
            _vector(n),
            _vector(t),
            0.0,
            0.0,
            rho,
            source,
        )
    if primitive.kind == "box":
        half = 0.5 * np.asarray(primitive.size)
        axes = [R[:, k] for k in range(3)]
        candidates = [k for k in range(3) if in_plane(axes[k])]
        if not candidates:
            return None
        k = max(candidates, key=lambda i: abs(float(axes[i] @ facing)))
        n = axes[k] * (1.0 if axes[k] @ facing >= 0 else -1.0)
        others = [i for i in range(3) if i != k and in_plane(axes[i])]
        if not others:
            return None
        j = max(others, key=lambda i: half[i])
        t = axes[j]
        width = 2.0 * float(half[3 - k - j])
        length = 2.0 * float(half[j])
        xyz = c + half[k] * n - half[j] * t
        return PadAnnotation(
            name, link, "flat", _vector(xyz), _vector(n), _vector(t), length, width, 0.0, source
        )
    rho, height = primitive.size
    a = R[:, 2]
    along = float(a @ facing)
    if abs(along) > 0.7 and in_plane(a):  # the object is off an end cap: a flat pad across it
        n = a * (1.0 if along > 0 else -1.0)
        t = _orthogonal(n, None if plane_normal is None else np.cross(plane_normal, n))
        xyz = c + 0.5 * height * n - rho * t
        return PadAnnotation(
            name,
            link,
            "flat",
            _vector(xyz),
            _vector(n),
            _vector(t),
            2 * rho,
            2 * rho,
            0.0,
            source,
        )
    radial = facing - along * a
    if np.linalg.norm(radial) < 1e-9:
        return None
    u = _unit(radial)
    if plane_normal is not None and in_plane(a):  # lying in the plane: a flat pad along it
        xyz = c + rho * u - 0.5 * height * a
        return PadAnnotation(
            name,
            link,
            "flat",
            _vector(xyz),
            _vector(u),
            _vector(a),
            height,
            2 * rho,
            0.0,
            source,
        )
    # an arc of the side, ±ARC_HALF_ANGLE about the object's direction, turning about +a
    side = np.cross(a, u)
    n0 = math.cos(ARC_HALF_ANGLE) * u - math.sin(ARC_HALF_ANGLE) * side
    t0 = np.cross(a, n0)
    xyz = c + rho * n0
    return PadAnnotation(
        name, link, "cylinder", _vector(xyz), _vector(n0), _vector(t0),
        2 * ARC_HALF_ANGLE * rho, height, rho, source,
    )  # fmt: skip


# ---------------------------------------------------------------------- the choice
def _poses(hand: HandModel, theta: FloatArray) -> dict[str, tuple[FloatArray, FloatArray]]:
    """World rotation and origin of every link at hand coordinates ``theta``."""
    import pinocchio as pin

    model = hand.pin_model
    data = model.createData()
    pin.framesForwardKinematics(model, data, hand.hand_q_pin(theta))
    out = {}
    for link in hand.description.links:
        placement = data.oMf[hand.link_frame(link)]
        out[link] = (np.array(placement.rotation), np.array(placement.translation))
    return out


def _joint_poses(hand: HandModel, theta: FloatArray) -> dict[str, tuple[FloatArray, FloatArray]]:
    """World axis and origin of every movable joint at ``theta`` (its child link's frame)."""
    links = _poses(hand, theta)
    out = {}
    for joint in hand.description.movable_joints:
        rotation, origin = links[joint.child]
        out[joint.name] = (rotation @ np.asarray(joint.axis), origin)
    return out


def _fingers(desc: HandDescription, tips: Sequence[str]) -> dict[str, list[str]]:
    """The movable joints from the palm to each fingertip link, palm first."""
    parent_joint = {j.child: j for j in desc.joints}
    out: dict[str, list[str]] = {}
    for tip in tips:
        chain = []
        link = tip
        while link in parent_joint:
            joint = parent_joint[link]
            if joint.type != "fixed":
                chain.append(joint.name)
            link = joint.parent
        out[tip] = chain[::-1]
    return out


def _start_theta(hand: HandModel) -> FloatArray:
    """The URDF's zero clipped into the limits."""
    lo, hi = hand.theta_limits()
    return np.asarray(np.clip(np.zeros(hand.n_theta), lo, hi))


def init_sidecar(
    hand: str | os.PathLike[str],
    obj: ObjectShape,
    *,
    annotations: str | os.PathLike[str] | None = None,
    allow_outside_includes: bool = False,
    tips: Sequence[str] | None = None,
    check: bool = True,
) -> Sidecar:
    """Choose pads, ``object_xyz`` and (for a plain hand) springs and tendons for ``hand``
    holding ``obj``, and write them as a sidecar (see the module's docstring for the rules).

    Args:
        hand: A bundled hand name, a ``.urdf``/``.xacro`` path or an example-robot-data name.
        obj: The object.
        annotations: A sidecar the hand already has (its pads, springs and tendons are kept).
        allow_outside_includes: Let xacro includes reach outside the hand's folder.
        tips: The fingertip links to put pads on (default: every leaf link with a primitive);
            plain hands only.
        check: Load the sidecar back and solve the initial grasp (the result's ``check``).

    Raises:
        InvalidArgumentError: no fingertip has primitive geometry to put a pad on, or ``tips``
            names a link that is no leaf link.
        HandDescriptionError: the hand's files have problems.
    """
    from underact.hands import resolve_hand

    path = resolve_hand(hand) if isinstance(hand, str) else Path(hand)
    desc = read_description(
        path, annotations=annotations, allow_outside_includes=allow_outside_includes
    )
    plain = not desc.annotated
    notes: list[str] = []
    base = HandModel(desc)
    theta0 = _start_theta(base)
    links = _poses(base, theta0)
    primitives = _link_primitives(desc)
    planar = desc.motion == "planar"

    if plain:
        leaves = [p.link for p in desc.pads]
        if tips is not None:
            for tip in tips:
                if tip not in leaves:
                    raise InvalidArgumentError(
                        f"tips: {tip!r} is not a fingertip (leaf) link of {desc.name!r}; "
                        f"fingertip links: {', '.join(leaves)}",
                        parameter="tips",
                    )
        tips = list(tips) if tips is not None else leaves
        usable = [t for t in tips if t in primitives]
        for tip in tips:
            if tip not in primitives:
                notes.append(
                    f"link {tip!r}: no collision or visual box, cylinder or sphere; no pad on it"
                )
        if not usable:
            raise InvalidArgumentError(
                f"hand {desc.name!r}: no fingertip link ({', '.join(tips) or 'none'}) has a "
                "collision or visual box, cylinder or sphere to put a pad on; add one to each "
                "fingertip link of the URDF"
            )
        centres = {t: links[t][0] @ primitives[t].centre + links[t][1] for t in usable}
    else:
        usable = [p.link for p in desc.pads]
        centres = {}
        for pad in desc.pads:
            rotation, origin = links[pad.link]
            centres[pad.link] = rotation @ np.asarray(pad.xyz) + origin
        notes.append("kept the hand's own pads, joint models and tendons")
        if desc.annotation_path is None:
            notes.append(
                "the URDF carries its own annotations, which cannot be loaded together with a "
                "sidecar: use this sidecar with a copy of the URDF without its underact "
                "elements, or copy object_xyz into the URDF's <underact:hand>"
            )
    guess = np.mean(list(centres.values()), axis=0)
    if planar:
        guess[2] = 0.0

    pads: list[PadChoice] = []
    springs: list[JointAnnotation] = []
    tendons: list[TendonAnnotation] = []
    direct: list[str] = []
    if plain:
        pads = _choose_pads(usable, primitives, links, centres, guess, planar, notes)
        springs, tendons, direct = _assume_actuation(desc, base, theta0, pads, centres, guess)
    chosen = desc
    if plain:
        chosen = dataclasses.replace(
            desc,
            annotated=True,
            joint_models=tuple(springs),
            tendons=tuple(tendons)
            + tuple(t for t in desc.tendons if t.route == "direct" and t.joint in direct),
            pads=tuple(p.pad for p in pads),
        )
    chosen, placement, touched = _place_object(chosen, obj, guess)
    xyz = chosen.object_xyz or _vector(guess)
    pads = [dataclasses.replace(c, pad=p) for c, p in zip(pads, chosen.pads, strict=False)]
    xml = _document(chosen, obj, pads, springs, tendons, direct, placement)
    result = Sidecar(
        chosen,
        xml,
        xyz,
        placement,
        tuple(pads),
        tuple(springs),
        tuple(tendons),
        tuple(direct),
        tuple(notes),
    )
    if check:
        result = dataclasses.replace(result, check=_check(path, desc, xml, obj, touched))
    return result


def _choose_pads(
    tips: Sequence[str],
    primitives: dict[str, _Primitive],
    links: dict[str, tuple[FloatArray, FloatArray]],
    centres: dict[str, FloatArray],
    guess: FloatArray,
    planar: bool,
    notes: list[str],
) -> list[PadChoice]:
    out = []
    for tip in tips:
        rotation, _ = links[tip]
        toward = guess - centres[tip]
        if planar:
            toward[2] = 0.0
        if np.linalg.norm(toward) < 1e-9:
            toward = -centres[tip] if np.linalg.norm(centres[tip]) > 1e-9 else np.array([1.0, 0, 0])
            if planar:
                toward[2] = 0.0
        facing = rotation.T @ _unit(toward)
        plane = rotation.T @ np.array([0.0, 0.0, 1.0]) if planar else None
        pad = _pad_from_primitive(tip, tip, primitives[tip], facing, plane)
        if pad is None or (pad.shape != "sphere" and pad.length <= 0.0):
            notes.append(
                f"link {tip!r}: its {primitives[tip].describe()} gives no pad facing the object "
                "(no extent in the hand's plane); no pad on it"
            )
            continue
        out.append(PadChoice(pad, primitives[tip].describe()))
    if not out:
        raise InvalidArgumentError(
            "no fingertip geometry gives a pad facing the object: " + "; ".join(notes)
        )
    return out


def _assume_actuation(
    desc: HandDescription,
    hand: HandModel,
    theta0: FloatArray,
    pads: Sequence[PadChoice],
    centres: dict[str, FloatArray],
    guess: FloatArray,
) -> tuple[list[JointAnnotation], list[TendonAnnotation], list[str]]:
    """One pulley tendon and springs over each finger's flexing revolute joints; every other
    movable joint keeps its direct drive."""
    fingers = _fingers(desc, [p.pad.link for p in pads])
    counts: dict[str, int] = {}
    for chain in fingers.values():
        for name in chain:
            counts[name] = counts.get(name, 0) + 1
    joints = _joint_poses(hand, theta0)
    lo, hi = hand.theta_limits()
    springs: list[JointAnnotation] = []
    tendons: list[TendonAnnotation] = []
    sprung: set[str] = set()
    source = SourceLocation("<underact init>")
    for tip, chain in fingers.items():
        tip_point = centres[tip]
        towards = guess - tip_point
        d = _unit(towards) if np.linalg.norm(towards) > 1e-9 else np.zeros(3)
        own = [n for n in chain if desc.joint(n).type != "prismatic" and counts[n] == 1]
        moving = []
        for name in own:
            axis, origin = joints[name]
            r = tip_point - origin
            reach = float(np.linalg.norm(r))
            if reach > 1e-9 and float(np.linalg.norm(np.cross(axis, r))) >= FLEXING * reach:
                moving.append(name)
        flexing = _largest_parallel_group(moving, joints)
        pulleys: list[Pulley] = []
        stiffness = ASSUMED_STIFFNESS
        radius = 0.0
        for name in flexing:
            axis, origin = joints[name]
            r = tip_point - origin
            reach = float(np.linalg.norm(r))
            k = hand.joint(name).coords.start
            toward = float(np.cross(axis, r) @ d)
            sign = _closing_sign(float(lo[k]), float(hi[k]), toward, reach)
            radius = max(MIN_PULLEY, PULLEY_FRACTION * reach) if not pulleys else radius / 2
            pulleys.append(Pulley(name, sign * max(MIN_PULLEY, radius), source))
            rest = float(np.clip(0.0, lo[k], hi[k]))
            springs.append(
                JointAnnotation(
                    name, "spring_revolute", {"stiffness": stiffness, "rest": rest}, source
                )
            )
            sprung.add(name)
            stiffness *= STIFFNESS_RATIO
        if pulleys:
            tendons.append(
                TendonAnnotation(f"{tip}_flexor", "pulley", pulleys=tuple(pulleys), source=source)
            )
    direct = [j.name for j in desc.movable_joints if j.name not in sprung]
    for name in direct:
        # A grasp starts a joint at its spring's rest, else at its zero clipped into the
        # limits; a direct drive starting on a stop could not be moved past it by the first
        # pull of the initial grasp. Such a joint gets a spring whose rest is mid-range: with
        # a direct drive it only sets where the joint starts.
        coords = hand.joint(name).coords
        k = coords.start
        inside = lo[k] < 0.0 < hi[k]
        finite = math.isfinite(lo[k]) and math.isfinite(hi[k])
        if not inside and finite and desc.joint(name).type != "prismatic":
            middle = 0.5 * float(lo[k] + hi[k])
            springs.append(
                JointAnnotation(
                    name,
                    "spring_revolute",
                    {"stiffness": ASSUMED_STIFFNESS, "rest": middle},
                    source,
                )
            )
    return springs, tendons, direct


def _largest_parallel_group(
    names: Sequence[str], joints: dict[str, tuple[FloatArray, FloatArray]]
) -> list[str]:
    """The largest set of ``names`` whose axes are parallel (the finger's flexion joints; an
    abduction or a roll joint turns about another axis); a tie goes to the distal set."""
    best: list[str] = []
    for name in names[::-1]:
        axis = joints[name][0]
        group = [n for n in names if abs(float(joints[n][0] @ axis)) > 0.99]
        if len(group) > len(best):
            best = group
    return best


def _closing_sign(lower: float, upper: float, toward: float, reach: float) -> float:
    """+1 if turning the joint positively closes the finger: the side that moves the fingertip
    toward the object (``toward = (a × r)·d``) when that motion is clear (at least
    :data:`FLEXING` of the fingertip's distance ``reach``); else the side of the larger range
    of motion from zero (a finger flexes farther than it extends)."""
    if abs(toward) >= FLEXING * reach:
        return 1.0 if toward > 0.0 else -1.0
    flex, extend = abs(upper), abs(lower)
    if (
        math.isfinite(flex)
        and math.isfinite(extend)
        and max(flex, extend) >= 1.5 * min(flex, extend)
    ):
        return 1.0 if flex > extend else -1.0
    return 1.0 if toward >= 0.0 else -1.0


def _place_object(
    desc: HandDescription, obj: ObjectShape, guess: FloatArray
) -> tuple[HandDescription, str, bool]:
    """The hand with ``object_xyz`` where the closing fingers meet the object, how it was
    found, and whether the tendons then bring every pad onto it (the initial grasp's first
    step). Sphere pads are turned to face the object there."""
    from underact.grasping import close_on_object

    tries = [
        (lambda: _closing_path_meeting(desc, obj, guess), "where the closing fingers meet it"),
        (
            lambda: _projection_meeting(desc, obj, guess),
            "where the fingers, moved the least, bring every pad onto it",
        ),
    ]
    placed, how = desc, "the centroid of the fingertips"
    for find, how in tries:
        found = find()
        if found is None:
            continue
        placed = _aim_sphere_pads(dataclasses.replace(desc, object_xyz=_vector(found[0])), found)
        try:
            close_on_object(Grasp(HandModel(placed), obj, bodies="ignore"))
            return placed, how, True
        except (UnderactError, np.linalg.LinAlgError):
            continue
    return placed, how, False


def _object_at(grasp: Grasp, q: FloatArray, centre: FloatArray) -> FloatArray:
    q = q.copy()
    start = grasp.object_q.start
    if grasp.hand.motion == "planar":
        q[start : start + 3] = [centre[0], centre[1], 0.0]
    else:
        q[start : start + 3] = centre
        q[start + 3 : start + 7] = [0.0, 0.0, 0.0, 1.0]
    return q


def _gaps(
    grasp: Grasp, q: FloatArray, closing: Sequence[FloatArray | None] | None = None
) -> FloatArray:
    """Pad-to-surface gaps [m] (a round pad's from its centre: it touches wherever it faces),
    then how far [m] the object's centre is off each pad: beyond a flat or curved pad's ends,
    or behind a round pad's fingertip (against ``closing``, the direction the fingertip
    moves as the tendons close; the object sits where the fingers close to)."""
    from underact.analysis.diagnosis import unclipped_parameter

    state = grasp.state(q, order=1)
    centre = state.position(grasp.contacts[0].object_frame)
    gaps, offs = [], []
    for k, contact in enumerate(grasp.contacts):
        curve = contact.curve
        if contact.pad.shape == "sphere":
            middle = state.point(contact.pad_frame, curve.centre)
            gaps.append(float(np.linalg.norm(centre - middle)) - curve.rho - grasp.obj.radius)
            v = closing[k] if closing is not None else None
            offs.append(0.0 if v is None else max(0.0, -float((centre - middle) @ v)))
        else:
            gaps.append(float(contact.gap(state)))
            s = unclipped_parameter(contact, state)
            offs.append(max(0.0, s - curve.length) + max(0.0, -s))
    return np.asarray(gaps + offs)


def _off_middle(grasp: Grasp, q: FloatArray) -> float:
    """How far [m] the object's centre faces each flat or curved pad from its middle, summed."""
    from underact.analysis.diagnosis import unclipped_parameter

    state = grasp.state(q, order=1)
    return sum(
        abs(unclipped_parameter(c, state) - 0.5 * c.curve.length)
        for c in grasp.contacts
        if c.pad.shape != "sphere"
    )


def _tip_points(grasp: Grasp, q: FloatArray) -> list[FloatArray]:
    state = grasp.state(q, order=1)
    return [state.point(c.pad_frame, c.curve.centre) for c in grasp.contacts]


def _directions(
    before: Sequence[FloatArray], after: Sequence[FloatArray]
) -> list[FloatArray | None]:
    out: list[FloatArray | None] = []
    for a, b in zip(before, after, strict=True):
        d = b - a
        out.append(_unit(d) if np.linalg.norm(d) > 1e-9 else None)
    return out


def _fit_centre(
    grasp: Grasp,
    q: FloatArray,
    centre: FloatArray,
    closing: Sequence[FloatArray | None] | None = None,
) -> tuple[FloatArray, float]:
    """The object centre that best closes every gap at the hand posture of ``q`` (Gauss–Newton
    on the centre, numerical Jacobian), and the largest gap left [m]."""
    dims = 2 if grasp.hand.motion == "planar" else 3
    c = np.array(centre, dtype=float)
    gaps = _gaps(grasp, _object_at(grasp, q, c), closing)
    h = 1e-7
    for _ in range(20):
        jac = np.empty((gaps.size, dims))
        for k in range(dims):
            e = np.zeros(3)
            e[k] = h
            jac[:, k] = (_gaps(grasp, _object_at(grasp, q, c + e), closing) - gaps) / h
        step = -np.linalg.lstsq(jac, gaps, rcond=None)[0]
        longest = float(np.max(np.abs(step)))
        if longest > 0.01:
            step *= 0.01 / longest
        c[:dims] += step
        gaps = _gaps(grasp, _object_at(grasp, q, c), closing)
        if longest < 1e-10:
            break
    return c, float(np.max(np.abs(gaps)))


def _closing_path_meeting(
    desc: HandDescription, obj: ObjectShape, guess: FloatArray
) -> tuple[FloatArray, FloatArray] | None:
    """The object centre, and the hand posture, where the fingers closed by their own tendons
    touch an object of that size at every pad, facing it.

    First every non-direct tendon is shortened by equal steps from the start posture (the free
    hand, no contact), fitting at each step the centre that best touches every pad; of the
    steps that touch every pad, the one whose contacts are nearest the pads' middles (else the
    step that comes closest) starts a Newton iteration on the tendon inputs and the centre together
    (least-norm steps: the object goes where the fingers meet it with the least change).
    ``None`` when no posture touches every pad.
    """
    from underact.grasping import free_hand_equilibrium

    grasp = Grasp(
        HandModel(dataclasses.replace(desc, object_xyz=_vector(guess))), obj, bodies="ignore"
    )
    closing = np.array([t.route != "direct" for t in desc.tendons], dtype=float)
    travel = 0.0
    lo, hi = grasp.hand.theta_limits()
    for t in desc.tendons:
        span = 0.0
        for p in t.pulleys:
            k = grasp.hand.joint(p.joint).coords.start
            if math.isfinite(hi[k] - lo[k]):
                span += abs(p.radius) * (hi[k] - lo[k])
        travel = max(travel, span)
    q = grasp.initial_guess()
    alpha0 = grasp.tendon_lengths(grasp.state(q, order=1)) - 1e-4
    centre = np.array(guess, dtype=float)
    best: tuple[tuple[float, float], FloatArray, FloatArray, FloatArray, list] | None = None
    steps = np.linspace(0.0, travel, 41) if closing.any() and travel > 0 else np.zeros(1)
    tips = _tip_points(grasp, q)
    moving: list[FloatArray | None] = [None] * len(tips)
    for tau in steps:
        alpha = alpha0 - tau * closing
        try:
            q = free_hand_equilibrium(grasp, alpha, q).q
        except (UnderactError, np.linalg.LinAlgError):
            break
        now = _tip_points(grasp, q)
        moving = [
            m if d is None else d for m, d in zip(moving, _directions(tips, now), strict=True)
        ]
        tips = now
        centre, worst = _fit_centre(grasp, q, centre, moving)
        # touching every pad first, then the contacts nearest the pads' middles
        score = (max(worst, 1e-6), _off_middle(grasp, _object_at(grasp, q, centre)))
        if best is None or score < best[0]:
            best = (score, centre.copy(), q.copy(), alpha.copy(), list(moving))
    if best is None:
        return None
    _, centre, q, alpha, moving = best
    dims = 2 if desc.motion == "planar" else 3
    h = 1e-6
    for _ in range(60):
        residual = _gaps(grasp, _object_at(grasp, q, centre), moving)
        if float(np.max(np.abs(residual))) < 1e-8:
            break
        jac = np.empty((residual.size, alpha.size + dims))
        try:
            for j in range(alpha.size):
                da = np.zeros(alpha.size)
                da[j] = h
                moved = free_hand_equilibrium(grasp, alpha - da, q).q
                jac[:, j] = (residual - _gaps(grasp, _object_at(grasp, moved, centre), moving)) / h
        except (UnderactError, np.linalg.LinAlgError):
            break
        for k in range(dims):
            e = np.zeros(3)
            e[k] = h
            shifted = _object_at(grasp, q, centre + e)
            jac[:, alpha.size + k] = (_gaps(grasp, shifted, moving) - residual) / h
        step = -np.linalg.lstsq(jac, residual, rcond=None)[0]
        longest = float(np.max(np.abs(step)))
        if longest > 0.003:
            step *= 0.003 / longest
        for _ in range(6):  # halve a step that drives a joint past its stop
            try:
                q = free_hand_equilibrium(grasp, alpha + step[: alpha.size], q).q
                break
            except (UnderactError, np.linalg.LinAlgError):
                step[: alpha.size] *= 0.5
        else:
            break
        alpha = alpha + step[: alpha.size]
        centre[:dims] += step[alpha.size :]
    if float(np.max(np.abs(_gaps(grasp, _object_at(grasp, q, centre), moving)))) > 1e-6:
        return None
    return centre, q[: grasp.n_theta]


def _projection_meeting(
    desc: HandDescription, obj: ObjectShape, guess: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The object centre and hand posture where :meth:`Grasp.close_contacts` brings the pads
    onto an object started at ``guess``."""
    grasp = Grasp(
        HandModel(dataclasses.replace(desc, object_xyz=_vector(guess))), obj, bodies="ignore"
    )
    closure = grasp.close_contacts()
    centre = closure.q[grasp.object_q.start : grasp.object_q.start + 3].copy()
    if desc.motion == "planar":
        centre[2] = 0.0
    return centre, closure.q[: grasp.n_theta]


def _aim_sphere_pads(
    desc: HandDescription, found: tuple[FloatArray, FloatArray]
) -> HandDescription:
    """Sphere pads turned so that their reference point faces the object's centre at the
    posture where they meet it."""
    centre, theta = found
    hand = HandModel(desc)
    links = _poses(hand, theta)
    pads = []
    for pad in desc.pads:
        if pad.shape != "sphere" or pad.radius <= 0.0:
            pads.append(pad)
            continue
        rotation, origin = links[pad.link]
        middle = np.asarray(pad.xyz) - pad.radius * np.asarray(pad.normal)
        toward = rotation.T @ (centre - origin) - middle
        if desc.motion == "planar":
            toward = toward - (toward @ (rotation.T @ np.array([0, 0, 1.0]))) * (
                rotation.T @ np.array([0, 0, 1.0])
            )
        if np.linalg.norm(toward) < 1e-9:
            pads.append(pad)
            continue
        n = _unit(toward)
        t = _orthogonal(n, np.asarray(pad.tangent))
        pads.append(
            dataclasses.replace(
                pad, xyz=_vector(middle + pad.radius * n), normal=_vector(n), tangent=_vector(t)
            )
        )
    return dataclasses.replace(desc, pads=tuple(pads))


def _without_annotations(urdf: bytes) -> bytes:
    """The URDF with every underact element removed."""
    from underact.description._annotations import is_annotation
    from underact.description._xml import safe_parser

    root = etree.fromstring(urdf, safe_parser())
    for element in [e for e in root.iter(etree.Element) if is_annotation(e)]:
        parent = element.getparent()
        if parent is not None:
            parent.remove(element)
    data: bytes = etree.tostring(root, xml_declaration=True, encoding="utf-8")
    return data


def _check(
    path: Path, desc: HandDescription, xml: bytes, obj: ObjectShape, touched: bool
) -> GraspCheck:
    """Load the sidecar back and solve the initial grasp at the default squeeze, with body
    contacts as ``report`` solves it (fingers that meet before the squeeze is reached are a
    cause, as a joint on its stop is)."""
    from underact.grasping import DEFAULT_SQUEEZE, initial_grasp, physical_causes

    with tempfile.TemporaryDirectory() as folder:
        sidecar = Path(folder) / "check.underact.xml"
        sidecar.write_bytes(xml)
        if desc.annotated and desc.annotation_path is None:
            # the URDF's own annotations and a sidecar cannot be loaded together: try the
            # sidecar on the URDF without them
            path = Path(folder) / "plain.urdf"
            path.write_bytes(_without_annotations(desc.urdf_xml))
        grasp = Grasp(HandModel(read_description(path, annotations=sidecar)), obj)
    try:
        result = initial_grasp(grasp, require=False)
    except GraspError as exc:
        return GraspCheck(False, False, DEFAULT_SQUEEZE, (str(exc),))
    except (UnderactError, np.linalg.LinAlgError) as exc:
        return GraspCheck(touched, False, DEFAULT_SQUEEZE, (str(exc),))
    if result.equilibrium.converged:
        return GraspCheck(True, True, DEFAULT_SQUEEZE)
    # a squeeze that works: the largest the continuation reached, else halve until one holds
    works = result.squeeze_reached if result.squeeze_reached > 0.0 else None
    squeeze = DEFAULT_SQUEEZE
    for _ in range(4 if works is None else 0):
        squeeze /= 2
        try:
            if initial_grasp(grasp, squeeze=squeeze, require=False).equilibrium.converged:
                works = squeeze
                break
        except (UnderactError, np.linalg.LinAlgError):
            break
    failed = result.equilibrium
    causes = physical_causes(grasp, failed.q, squeeze_reached=works, held=failed.problem.bodies)
    if works is not None and not any("works" in cause for cause in causes):
        causes = (*causes, _squeeze_that_works(works, grasp))
    return GraspCheck(
        True, False, DEFAULT_SQUEEZE, tuple(causes) or ("no physical cause found",), works
    )


def _squeeze_that_works(squeeze: float, grasp: Grasp) -> str:
    """The fix of a squeeze too deep: the largest that reached an equilibrium, as an option."""
    from underact.grasping import input_dimension, squeeze_option, squeeze_size

    angle = input_dimension(grasp.hand) == "angle"
    size = squeeze_size(squeeze, angle=angle, digits=4)
    option = squeeze_option(squeeze, angle=angle)
    return f"fix: a smaller squeeze: an equilibrium exists up to {size}" + (
        f" (--squeeze {option})" if option else ""
    )


def _document(
    desc: HandDescription,
    obj: ObjectShape,
    pads: Sequence[PadChoice],
    springs: Sequence[JointAnnotation],
    tendons: Sequence[TendonAnnotation],
    direct: Sequence[str],
    placement: str,
) -> bytes:
    """The sidecar with comments: what was found, what was assumed."""
    root = etree.fromstring(write_annotations(desc))
    header = [
        f" Written by `underact init` for a {obj.spec()} object. SI units. ",
        f" object_xyz: {placement}. ",
    ]
    if springs or tendons:
        header.append(
            " ASSUMED (the URDF does not say): the springs and tendons below; replace them "
            "with your hand's. "
        )
    if direct:
        header.append(" Directly driven (as the URDF's plain joints): " + ", ".join(direct) + " ")
    for position, text in enumerate(header):
        root.insert(position, etree.Comment(_comment(text)))
    found = {p.pad.name: p.source for p in pads}
    spring_joints = {s.joint for s in springs}
    tendon_names = {t.name for t in tendons}
    for element in list(root):
        if not isinstance(element.tag, str):
            continue
        tag, name = local_name(element), element.get("name") or element.get("joint")
        note = None
        if tag == "pad" and name in found:
            note = f" pad from the fingertip's {found[name]} "
        elif tag == "spring" and name in spring_joints and name in direct:
            note = " assumed spring; the joint is directly driven, so it only sets where it starts "
        elif tag == "spring" and name in spring_joints:
            note = " assumed spring "
        elif tag == "tendon" and name in tendon_names:
            note = " assumed tendon: closes this finger "
        if note:
            element.addprevious(etree.Comment(_comment(note)))
    text = etree.tostring(root, encoding="utf-8")
    tidy = etree.fromstring(text, etree.XMLParser(remove_blank_text=True))
    data: bytes = etree.tostring(tidy, xml_declaration=True, encoding="utf-8", pretty_print=True)
    return data


def _comment(text: str) -> str:
    """``text`` safe inside an XML comment (no ``--``, no trailing ``-``)."""
    return text.replace("--", "- -").rstrip("-") + " "
