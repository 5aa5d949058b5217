r"""Body contacts: hand bodies and the object do not pass through each other (docs/derivations.md,
"Body contacts").

Every pair of collision bodies that can touch — geometry on different fingers, a finger and the
palm, the object and every hand body other than the bodies of its pads — is a *body pair* with a
gap ``g(q)`` (hpp-fcl's signed distance: negative when they interpenetrate). The equilibrium
keeps every gap non-negative as a unilateral constraint,

.. math::  g_k(q) \ge 0, \qquad f_k \ge 0, \qquad f_k\, g_k(q) = 0 ,

``f_k`` the (frictionless) contact force that pushes the two bodies apart. An *active* pair is
a constraint row ``g_k(q) = 0`` like the others; its multiplier is ``ν_k = −f_k`` in
``∇V + Ωᵀλ + Aᵀμ + Σ ν_k ∇g_k = 0``.

The row of an active pair is written on the *features* that touch (a vertex, an edge or a face
of a box; the axis of a cylinder's or capsule's side, the centre of a sphere or a capsule's
end; a cylinder's cap or its rim), each a point, line, plane or circle fixed on its body with a
radius (:func:`feature_of`): the gap is then an explicit function of a few material points and
vectors (:class:`Feature`; on a rim, the least over the rim's points), with exact first and
second derivatives in the grasp's tangent coordinates.
hpp-fcl (through Pinocchio's collision model of the hand's URDF geometry) gives the distances of
every pair and, for an active one, the witness points that say which features touch.

Pairs that cannot come apart are left out and listed (:attr:`BodyContacts.excluded`): geometry
on one rigid body, and the geometry of a link and its parent (or child) across a movable joint —
they meet at their joint by construction, and the joint's travel limits are their mechanical
stop (a real finger's links are shaped around the joint, which a box drawn for each is not).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from underact.errors import InvalidArgumentError, ModelError
from underact.kinematics import KinematicState, cross_matrix, matvec

FloatArray = NDArray[np.float64]

#: The modes of ``--bodies`` / ``bodies=``: ``contact`` (bodies do not interpenetrate, their
#: contacts frictionless; the default), ``friction`` (as ``contact``, and a body contact does
#: not slide: :class:`BodyAnchor`) or ``ignore`` (no body contacts: only the pads touch).
BODY_MODES = ("contact", "friction", "ignore")
#: The modes in which bodies touch.
TOUCHING_MODES = ("contact", "friction")
#: A tangent row of a body contact with friction is held only where the part of its gradient
#: outside the span of the other rows is above this fraction of its length (else the other
#: constraints already keep the contact from slipping: :meth:`BodyContacts.independent_tangents`).
TANGENT_INDEPENDENCE = 1e-4

#: Name of the object's collision geometry in the body contacts' geometry model.
OBJECT_GEOMETRY = "underact_object"

#: A pair whose gap is below this [m] at a solution joins the active set (it penetrates).
ADD_GAP = 1e-9
#: A pair whose gap is at most this [m] at the first guess starts active (it touches).
START_GAP = 1e-7
#: An active pair whose force [N] is below ``−DROP_FORCE`` leaves the active set (it pulls).
DROP_FORCE = 1e-9
#: How far [m] a witness point may lie from a face, edge or vertex and still be on it.
FEATURE_TOL = 1e-7
#: Tolerance of hpp-fcl's GJK and EPA iterations [m] (its defaults leave witness points
#: microns off on curved shapes).
_QUERY_TOL = 1e-10
#: How far [m] outside its shape's bounding sphere a witness point may lie (hpp-fcl's
#: tolerance) and still be one.
_WITNESS_SLACK = 1e-6
#: EPA iterations of a query (hpp-fcl's penetration depth; see :meth:`BodyContacts.of`).
_EPA_ITERATIONS = 128
#: A normal component below this does not put a witness on a face.
_NORMAL_TOL = 1e-6
#: A witness on a cylinder's rim is taken on the rim (a circle) where the normal's component
#: along the rim's radius is above this (else the rim lies about flat on what it touches, every
#: rim point about equally close, and it is taken as a vertex at the witness).
_RIM_TOL = 1e-3
#: A mesh with more vertices is left out of body contacts: qhull's hull of 10⁵ points all on
#: it takes 1.4 s, of 10⁶ 19 s and 1.2 GB (measured), which a mesh file must not cost.
MAX_HULL_VERTICES = 100_000
#: Two faces of a mesh's hull are one face (a flat face triangulated) when their unit normals
#: differ by less than this (``1 − n₁·n₂``; the coplanar triangles of float32 STL boxes and
#: prisms differ by at most 1.1·10⁻¹⁶, the nearest distinct faces of a 16-sided prism by 0.076).
_COPLANAR_TOL = 1e-9
#: How far [m] a witness point may lie from a cylinder's rim (from its side and its cap) and
#: be on it, when the normal is one that only the rim has (a component above :data:`_RIM_TOL`
#: of its length both along the rim's radius and along the cap's normal); likewise from the
#: side or the cap, with a normal along theirs to within :data:`_RIM_TOL`. GJK's witness on a
#: curved surface is a convex combination of support points, on a chord inside the surface by
#: its sagitta: on the tripod's 10.475 mm distal cylinders up to 2.5·10⁻⁷ m inside the side,
#: beyond :data:`FEATURE_TOL` (measured), which named the rim a cap and put a 1.4 mm jump in
#: the gap (docs/derivations.md, "Body contacts").
_RIM_REACH = 1e-5
#: Newton steps on the rim's angle at most, and the largest step [rad].
_RIM_STEPS = 30
_RIM_MAX_STEP = 0.5


def check_bodies(mode: str) -> str:
    """``mode`` if it is one of :data:`BODY_MODES`.

    Raises:
        InvalidArgumentError: naming the value and the modes allowed.
    """
    if mode not in BODY_MODES:
        raise InvalidArgumentError(
            f"bodies {mode!r}: allowed: {', '.join(BODY_MODES)} (contact: hand bodies and the "
            "object do not interpenetrate, frictionless; friction: as contact, and a body "
            "contact does not slide; ignore: only the pads touch)",
            parameter="bodies",
        )
    return mode


@dataclass(frozen=True)
class BodyPair:
    """Two collision bodies that can touch.

    Attributes:
        a, b: Names of their collision geometry (``<link>_<k>`` as Pinocchio names it, or
            ``underact_object``).
        link_a, link_b: The links (or the object) they belong to.
        kind: ``hand`` (two hand bodies) or ``object`` (the object and a hand body).
        index: The pair's index in the geometry model's collision pairs.
    """

    a: str
    b: str
    link_a: str
    link_b: str
    kind: str
    index: int

    @property
    def label(self) -> str:
        """``"<a> – <b>"``, the names reports print."""
        return f"{self.a} – {self.b}"


@dataclass(frozen=True)
class ExcludedPair:
    """A pair of collision bodies left out, and why (``underact info`` lists them)."""

    a: str
    b: str
    reason: str


@dataclass(frozen=True)
class BodyAnchor:
    r"""Where a body contact with friction (``bodies="friction"``) sticks: the material points
    of its two bodies that touch where the contact is set, and the contact's tangent
    directions there, fixed in body a (docs/derivations.md, "Body contacts with friction").

    Its rows are ``h_i(q) = t_i(q) · (p_b(q) − p_a(q)) = 0``, one per tangent: the two points do
    not move apart along the contact's tangent plane (they may part along the normal, as the
    gap row ``g = 0`` lets the surfaces roll). A contact is set again at the start of every
    solve (a map node from its parent, a squeeze step from the step before), so along a path
    the contact rolls without slipping, to first order in the step.

    Attributes:
        pair: The body pair it was set on (the shapes that touched).
        frames: The Pinocchio frames of bodies a and b.
        point_a, point_b: The material points [m] in the frames of a and b.
        tangents: The tangent directions held, unit vectors in frame a: ``ẑ × n`` for a planar
            hand, two orthogonal ones for a spatial hand; fewer where the other constraints
            already keep the contact from slipping along one (none: the contact holds as a
            frictionless one, its friction force zero).
        locks: Whether, where it was set, a tangent row it holds followed from the other rows
            with the inputs': sticking, the contact locks the inputs (it would have to slip for
            them to change).
    """

    pair: int
    frames: tuple[int, int]
    point_a: tuple[float, float, float]
    point_b: tuple[float, float, float]
    tangents: tuple[tuple[float, float, float], ...]
    locks: bool = False

    def models(self) -> list[GapModel]:
        """Each tangent row as a :class:`GapModel` (``plane-point`` of radius 0: the tangent
        as a plane's normal through ``p_a``, and ``p_b``)."""
        return [
            GapModel(
                "plane-point",
                [
                    _Item(0, np.array(t), False),
                    _Item(0, np.array(self.point_a), True),
                    _Item(1, np.array(self.point_b), True),
                ],
                0.0,
            )
            for t in self.tangents
        ]

    def with_tangents(self, keep: Sequence[int]) -> BodyAnchor:
        """The anchor holding only the tangents ``keep`` (indices)."""
        return replace(self, tangents=tuple(self.tangents[i] for i in keep))

    def label(self, bodies: BodyContacts) -> str:
        """The pair's label (:attr:`BodyPair.label`)."""
        return bodies.pairs[self.pair].label


@dataclass(frozen=True)
class Feature:
    """The part of a convex body that touches, fixed in the body's frame.

    Attributes:
        kind: ``point`` (a vertex, a sphere's centre, a capsule's end), ``line`` (an edge, the
            axis of a cylinder's or capsule's side), ``plane`` (a face, a cylinder's cap) or
            ``circle`` (a cylinder's rim, where its side meets a cap).
        origin: A point of it [m, the body frame's coordinates]: the point, a point of the
            line, a point of the plane, the circle's centre.
        direction: The line's unit direction, the plane's outward unit normal or the circle's
            axis (its cap's outward normal; zero for a point).
        radius: The distance [m] of the surface from the point or line (0 for a vertex, an
            edge, a face or a rim).
        ring: The circle's radius ``R`` [m] (0 for the others).
        e1, e2: The circle's orthonormal axes in its plane (the cylinder's x and y axes): its
            points are ``origin + R (cos θ e1 + sin θ e2)`` (zero for the others).
        angle: The angle ``θ`` [rad] of the witness point on the circle (0 for the others).
    """

    kind: str
    origin: FloatArray
    direction: FloatArray
    radius: float
    ring: float = 0.0
    e1: FloatArray = field(default_factory=lambda: np.zeros(3))
    e2: FloatArray = field(default_factory=lambda: np.zeros(3))
    angle: float = 0.0


def _bounding_radius(shape: Any) -> float:
    """The radius [m] of a sphere about a primitive shape's centre that holds it."""
    import coal

    if isinstance(shape, coal.Box):
        return float(np.linalg.norm(np.asarray(shape.halfSide, dtype=float)))
    if isinstance(shape, coal.Cylinder):
        return float(np.hypot(shape.radius, shape.halfLength))
    if isinstance(shape, coal.Capsule):
        return float(shape.radius + shape.halfLength)
    if isinstance(shape, coal.Sphere):
        return float(shape.radius)
    if isinstance(shape, coal.ConvexBase):  # a mesh's convex hull
        return float(np.linalg.norm(np.asarray(shape.points()), axis=1).max())
    return float("inf")


def rigid_bodies(description: Any) -> dict[str, str]:
    """Each link of a hand description mapped to the rigid body it is part of: links joined by
    fixed joints are one body, named by its link nearest the root of the kinematic tree."""
    body = {link: link for link in description.links}

    def root(link: str) -> str:
        while body[link] != link:
            link = body[link]
        return link

    for joint in description.joints:
        if joint.type == "fixed" and joint.parent in body and joint.child in body:
            body[root(joint.child)] = root(joint.parent)
    return {link: root(link) for link in body}


def _is_body_shape(shape: Any) -> bool:
    """Whether collision geometry takes part in body contacts: a box, cylinder, sphere or
    capsule, or a mesh that has a convex hull (:func:`_convex_hull`)."""
    import coal

    if isinstance(shape, coal.BVHModelBase):
        return _convex_hull(shape) is not None
    return isinstance(shape, (coal.Box, coal.Sphere, coal.Cylinder, coal.Capsule, coal.ConvexBase))


def _convex_hull(shape: Any) -> Any:
    """A mesh's convex hull (hpp-fcl's, by qhull), which body contacts take for the mesh; any
    other shape as it is. ``None`` for a mesh without one (flat, or fewer than four points) or
    with more than :data:`MAX_HULL_VERTICES` vertices."""
    import coal

    if not isinstance(shape, coal.BVHModelBase):
        return shape
    if not 4 <= shape.num_vertices <= MAX_HULL_VERTICES:
        return None
    try:
        shape.buildConvexHull(False, "Qt")
    except (RuntimeError, ValueError):
        return None
    hull = shape.convex
    if hull is None or hull.num_normals_and_offsets < 4:
        return None
    return hull


@dataclass(frozen=True)
class BodyCoverage:
    """Which bodies of a hand body contacts keep apart (:func:`body_coverage`).

    Attributes:
        material: The hand's material rigid bodies, each named by a link.
        unchecked: Those without collision geometry: nothing
            stops them passing through the other bodies or the object.
        unreadable: Why the hand's collision geometry could not be loaded (a mesh that is
            missing or not a mesh), in one line; ``None`` when it could. Then every body is
            unchecked.
    """

    material: tuple[str, ...]
    unchecked: tuple[str, ...]
    unreadable: str | None = None

    @property
    def any_checked(self) -> bool:
        """Whether any body has collision geometry that body contacts use."""
        return len(self.unchecked) < len(self.material)


def body_coverage(hand: Any) -> BodyCoverage:
    """The rigid bodies of ``hand`` (a :class:`~underact.model.HandModel`) and those body
    contacts cannot keep apart, because none of their collision geometry is a box, cylinder,
    sphere, capsule or a mesh with a convex hull.

    A rigid body (:func:`rigid_bodies`) counts when it is material: it carries geometry
    (visual or collision), or it is the palm or on the chain of links from the palm to
    a pad (a finger's links carry its load whether drawn or not). A link with no geometry off
    those chains (a frame, a body between two joints of a wrist) does not. Each is named by its
    first link that carries geometry (else its link nearest the palm).
    """
    desc = hand.description
    body = rigid_bodies(desc)
    model = hand.pin_model

    unreadable: dict[str, str] = {}

    def shapes(kind: str) -> list[tuple[str, Any]]:
        try:
            geometry = hand.geometry_model(kind)
        except ModelError as exc:
            unreadable[kind] = str(exc)
            return []
        return [(model.frames[o.parentFrame].name, o.geometry) for o in geometry.geometryObjects]

    collision, visual = shapes("collision"), shapes("visual")
    checked = {body[link] for link, shape in collision if link in body and _is_body_shape(shape)}
    drawn_links = [link for link, _ in collision + visual if link in body]
    parent = {j.child: j.parent for j in desc.joints if j.child in body and j.parent in body}
    material = {body[link] for link in drawn_links}
    for pad in desc.pads:
        link = pad.link
        while link in body:
            material.add(body[link])
            link = parent.get(link, "")
    material |= {body[link] for link in body if link not in parent}  # the palm
    name: dict[str, str] = {}
    for link in drawn_links + list(body):
        name.setdefault(body[link], link)
    bodies = [b for b in dict.fromkeys(body.values()) if b in material]
    return BodyCoverage(
        tuple(name[b] for b in bodies),
        tuple(name[b] for b in bodies if b not in checked),
        unreadable.get("collision"),
    )


def _frame_placement(model: pin.Model, geom: Any) -> pin.SE3:
    """The geometry's placement in its parent frame."""
    return model.frames[geom.parentFrame].placement.inverse() * geom.placement


def feature_of(shape: Any, local: FloatArray, normal: FloatArray) -> Feature:
    """The feature of a convex ``shape`` (hpp-fcl, in its own frame) at the witness point
    ``local`` [m] where the outward normal is ``normal`` (shape frame): box vertex/edge/face,
    sphere centre, cylinder side/cap, capsule side/end.

    A witness on a face's boundary belongs to the faces the normal has a component along (a
    vertex pressed on a face is a vertex; a face pressed on anything is a face). A witness on a
    cylinder's rim (within :data:`FEATURE_TOL` of side and cap, the normal with a component
    along both) is on the rim, a ``circle``, unless the normal's radial component is below
    :data:`_RIM_TOL` (the rim about flat on what it touches: every rim point about equally
    close); that rim and any other shape are taken as a vertex at the witness point: exact to
    first order, the curvature term then misses the rim's or the surface's own curvature
    (docs/derivations.md, "Body contacts"). GJK's witness on a cylinder can lie inside it by a
    chord's sagitta, beyond :data:`FEATURE_TOL`: a normal only the rim has (components above
    :data:`_RIM_TOL` of its length along the rim's radius and along the cap's normal) at a
    witness within :data:`_RIM_REACH` of the rim is the rim, and a witness on neither side nor
    cap but within :data:`_RIM_REACH` of one, its normal along that one's to within
    :data:`_RIM_TOL`, is on it.
    """
    return _feature(
        _shape_info(shape), np.asarray(local, dtype=float), np.asarray(normal, dtype=float)
    )


def _shape_info(shape: Any) -> tuple[Any, ...]:
    """What :func:`feature_of` reads of a shape, read once (a shape's kind and its dimensions
    [m]): ``("convex", shape)``, ``("box", half sides)``, ``("sphere", r)``, ``("capsule", r,
    h)``, ``("cylinder", r, h)`` (``h`` the half length) or ``("other",)``."""
    import coal

    if isinstance(shape, coal.ConvexBase):
        return ("convex", shape)
    if isinstance(shape, coal.Box):
        return ("box", tuple(np.asarray(shape.halfSide, dtype=float).tolist()))
    if isinstance(shape, coal.Sphere):
        return ("sphere", float(shape.radius))
    if isinstance(shape, coal.Capsule):
        return ("capsule", float(shape.radius), float(shape.halfLength))
    if isinstance(shape, coal.Cylinder):
        return ("cylinder", float(shape.radius), float(shape.halfLength))
    return ("other",)


def _feature(info: tuple[Any, ...], p: FloatArray, n: FloatArray) -> Feature:
    """:func:`feature_of` of the shape :func:`_shape_info` describes."""
    kind = info[0]
    zero = np.zeros(3)
    if kind == "convex":
        return _polytope_feature(info[1], p, n)
    if kind == "box":
        return _box_feature(info[1], p, n)
    if kind == "sphere":
        return Feature("point", zero, zero, info[1])
    axis_z = np.array([0.0, 0.0, 1.0])
    if kind == "capsule":
        r, h = info[1], info[2]
        if abs(p[2]) < h - FEATURE_TOL or abs(n[2]) <= _NORMAL_TOL:
            return Feature("line", np.array([0.0, 0.0, np.clip(p[2], -h, h)]), axis_z, r)
        return Feature("point", np.array([0.0, 0.0, np.copysign(h, p[2])]), zero, r)
    if kind == "cylinder":
        r, h = info[1], info[2]
        (p0, p1, p2), (n0, n1, n2) = p.tolist(), n.tolist()  # (floats: fewer numpy calls)
        radial = float(np.hypot(p0, p1))
        # n₂ sign(p₂) (where the sign is 0 or NaN, 0: either is never above a bound)
        n_radial = float(np.hypot(n0, n1))
        n_axial = n2 if p2 > 0.0 else -n2 if p2 < 0.0 else 0.0
        side = abs(radial - r) <= FEATURE_TOL and n_radial > _NORMAL_TOL
        cap = abs(abs(p2) - h) <= FEATURE_TOL and n_axial > _NORMAL_TOL
        bound = _RIM_TOL * math.sqrt(float(n.dot(n)))  # (numpy.linalg.norm's, for less)
        # a normal only the rim has, at a witness near the rim (GJK's, up to a chord's
        # sagitta inside the surface): the rim, whatever FEATURE_TOL says of side and cap
        rim = (
            n_radial > bound
            and n_axial > bound
            and abs(radial - r) <= _RIM_REACH
            and abs(abs(p2) - h) <= _RIM_REACH
        )
        if not (side or cap or rim):  # a witness off the surface by up to a chord's sagitta:
            # on the side or the cap if the normal is theirs (to within _RIM_TOL)
            side = abs(radial - r) <= _RIM_REACH and abs(p2) < h and abs(n2) <= bound
            cap = abs(abs(p2) - h) <= _RIM_REACH and radial < r and n_radial <= bound
            side, cap = side and n_radial > bound, cap and n_axial > bound
        if side and not cap and not rim:
            return Feature("line", np.array([0.0, 0.0, p2]), axis_z, r)
        if cap and not side and not rim:  # (the witness moved onto the cap's plane)
            origin = np.array([p0, p1, math.copysign(h, p2)])
            return Feature("plane", origin, math.copysign(1.0, p2) * axis_z, 0.0)
        if rim or (side and cap and n_radial > bound):
            return Feature(
                "circle",
                np.array([0.0, 0.0, math.copysign(h, p2)]),
                math.copysign(1.0, p2) * axis_z,
                0.0,
                ring=r,
                e1=np.array([1.0, 0.0, 0.0]),
                e2=np.array([0.0, 1.0, 0.0]),
                angle=float(np.arctan2(p1, p0)),
            )
    return Feature("point", p, zero, 0.0)


def _box_feature(half: tuple[float, float, float], p: FloatArray, n: FloatArray) -> Feature:
    """:func:`feature_of` of a box of half sides ``half`` [m] (in floats: the box's rule on
    three coordinates costs less than numpy's calls on three-vectors)."""
    ps, ns = p.tolist(), n.tolist()
    sign = [1.0 if x >= 0.0 else -1.0 for x in ps]
    on = [
        abs(abs(x) - h) <= FEATURE_TOL and m * sg > _NORMAL_TOL
        for x, h, m, sg in zip(ps, half, ns, sign, strict=True)
    ]
    count = sum(on)
    zero = np.zeros(3)
    if count >= 3:
        return Feature(
            "point", np.array([sg * h for sg, h in zip(sign, half, strict=True)]), zero, 0.0
        )
    if count == 2:
        free = on.index(False)
        origin = np.array(
            [sg * h if o else x for sg, h, o, x in zip(sign, half, on, ps, strict=True)]
        )
        direction = np.zeros(3)
        direction[free] = 1.0
        return Feature("line", origin, direction, 0.0)
    if count == 1:
        axis = on.index(True)
        face = np.zeros(3)
        face[axis] = sign[axis]
        origin = p.copy()
        origin[axis] = sign[axis] * half[axis]
        return Feature("plane", origin, face, 0.0)
    return Feature("point", p, zero, 0.0)


#: A hand pair through each other by more than this [m] with every joint at zero is left out
#: of body contacts (:func:`_overlapping_at_zero`).
OVERLAP_AT_ZERO = 1e-6


def _overlapping_at_zero(
    model: pin.Model, geometry: pin.GeometryModel, pairs: Sequence[tuple[int, int]]
) -> dict[tuple[int, int], float]:
    """The pairs of geometry objects ``pairs`` through each other by more than
    :data:`OVERLAP_AT_ZERO` in the configuration the URDF draws (every joint coordinate 0,
    clamped into its limits), with their signed distances [m]: crude collision boxes that
    overlap there (the Allegro hand's palm and the second link of its thumb, 0.6 mm) are in
    contact by construction, like neighbours across a joint."""
    import coal

    if not pairs:
        return {}
    q0 = np.clip(pin.neutral(model), model.lowerPositionLimit, model.upperPositionLimit)
    data, gdata = model.createData(), geometry.createData()
    pin.updateGeometryPlacements(model, data, geometry, gdata, q0)
    objects = geometry.geometryObjects
    out = {}
    for i, j in pairs:
        request, result = coal.DistanceRequest(), coal.DistanceResult()
        request.enable_signed_distance = True
        ta, tb = gdata.oMg[i], gdata.oMg[j]
        depth = coal.distance(
            objects[i].geometry,
            coal.Transform3s(ta.rotation, ta.translation),
            objects[j].geometry,
            coal.Transform3s(tb.rotation, tb.translation),
            request,
            result,
        )
        if depth < -OVERLAP_AT_ZERO:
            out[(i, j)] = float(depth)
    return out


def _no_hull_reason(mesh: Any) -> str:
    """Why a mesh has no hull in body contacts (:func:`_convex_hull`)."""
    if mesh.num_vertices > MAX_HULL_VERTICES:
        return (
            f"a mesh of {mesh.num_vertices} vertices: body contacts take meshes of at most "
            f"{MAX_HULL_VERTICES} (simplify it, or draw the link with primitives)"
        )
    return "a mesh with no convex hull (flat, or fewer than four points)"


def _polytope_feature(shape: Any, p: FloatArray, n: FloatArray) -> Feature:
    """The vertex, edge or face of a convex polytope (a mesh's hull: its face planes
    ``nᵢ·x + oᵢ = 0``, outward ``nᵢ``, coplanar triangles one face) at the witness ``p`` where
    the outward normal is ``n``, by the box's rule: the faces ``p`` lies on (within
    :data:`FEATURE_TOL`) that ``n`` has a component along; three or more meet at a vertex,
    two at an edge (the line where their planes meet), one is a face. The edge's point and the
    face's point are ``p`` projected onto them, the vertex the hull's point nearest ``p``."""
    normals = np.asarray(shape.normals(), dtype=float)
    offsets = np.asarray(shape.offsets(), dtype=float)
    on = (np.abs(normals @ p + offsets) <= FEATURE_TOL) & (normals @ n > _NORMAL_TOL)
    planes: list[int] = []
    for i in np.flatnonzero(on).tolist():  # a face triangulated: one plane
        if all(float(normals[i] @ normals[j]) < 1.0 - _COPLANAR_TOL for j in planes):
            planes.append(i)
    zero = np.zeros(3)
    if len(planes) >= 3:
        points = np.asarray(shape.points(), dtype=float)
        vertex = points[int(np.argmin(np.einsum("ij,ij->i", points - p, points - p)))]
        return Feature("point", vertex.copy(), zero, 0.0)
    if len(planes) == 2:
        rows = normals[planes]
        # the point of both planes nearest p: p − Aᵀ(AAᵀ)⁻¹(Ap + o)
        origin = p - rows.T @ np.linalg.solve(rows @ rows.T, rows @ p + offsets[planes])
        direction = _cross(rows[0], rows[1])
        return Feature("line", origin, direction / np.linalg.norm(direction), 0.0)
    if len(planes) == 1:
        face = normals[planes[0]]
        return Feature("plane", p - (face @ p + offsets[planes[0]]) * face, face.copy(), 0.0)
    return Feature("point", p, zero, 0.0)


def _in_frame(feature: Feature, placement: pin.SE3) -> Feature:
    """The feature moved from the shape's frame into its body frame."""
    return _moved(feature, placement.rotation, placement.translation)


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a × b`` over the last axis (without ``numpy.cross``'s checks, which cost more than the
    product for one vector)."""
    return np.asarray(a[..., _NEXT] * b[..., _PREV] - a[..., _PREV] * b[..., _NEXT])


#: Component ``i`` of ``a × b`` is ``a[_NEXT[i]] b[_PREV[i]] − a[_PREV[i]] b[_NEXT[i]]``.
_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])


def _moved(feature: Feature, R: FloatArray, t: FloatArray) -> Feature:
    """The feature under the placement ``x ↦ R x + t`` (a point's direction stays zero)."""
    origin = R @ feature.origin + t
    if feature.kind == "point":
        return Feature(
            "point", origin, feature.direction, feature.radius, e1=feature.e1, e2=feature.e2
        )
    direction = R @ feature.direction
    if feature.kind != "circle":
        return Feature(
            feature.kind, origin, direction, feature.radius, e1=feature.e1, e2=feature.e2
        )
    return Feature(
        "circle",
        origin,
        direction,
        feature.radius,
        ring=feature.ring,
        e1=R @ feature.e1,
        e2=R @ feature.e2,
        angle=feature.angle,
    )


# ---------------------------------------------------------------------- the gap on features
# A gap is φ(x_1, …, x_k) of material points and vectors x_i (world coordinates), each fixed
# in one of the two frames. Each case returns φ, ∂φ/∂x_i (k × 3) and ∂²φ/∂x_i∂x_j (3k × 3k).
@dataclass(frozen=True)
class _Item:
    side: int  # 0: body a, 1: body b
    local: FloatArray  # in the body frame
    point: bool  # a point (else a vector)


@dataclass
class GapModel:
    """The gap of one active pair as a function of material points and vectors.

    Attributes:
        case: ``plane-point``, ``point-point``, ``point-line``, ``line-line``, or a rim
            against a face, a rounded point or a rounded line: ``circle-plane``,
            ``circle-point``, ``circle-line`` (the rim's centre, ``e1`` and ``e2`` first).
        items: The points and vectors it reads, each fixed in frame ``a`` or ``b``.
        radius: The radii subtracted [m].
        sign: ``±1`` of the line–line distance.
        ring: The rim's radius ``R`` [m] (the ``circle-*`` cases).
        angle: Where the search for the rim's nearest point starts, ``θ`` [rad] (the witness).
    """

    case: str
    items: list[_Item]
    radius: float
    sign: float = 1.0
    ring: float = 0.0
    angle: float = 0.0


#: The point case each rim case minimises over the rim, and where the rim's point is in it.
_RIM_CASES = {
    "circle-plane": ("plane-point", 2),
    "circle-point": ("point-point", 0),
    "circle-line": ("point-line", 0),
}


def _rim_model(fa: Feature, fb: Feature) -> GapModel | None:
    """The ``circle-*`` model of a rim against a face, a rounded point or a rounded line; None
    for a rim on a rim or on a sharp vertex or edge (no smooth distance where they touch)."""
    if (fa.kind == "circle") == (fb.kind == "circle"):
        return None
    rim, other, rs = (fa, fb, 0) if fa.kind == "circle" else (fb, fa, 1)
    items = [_Item(rs, rim.origin, True), _Item(rs, rim.e1, False), _Item(rs, rim.e2, False)]
    os = 1 - rs
    if other.kind == "plane":
        items += [_Item(os, other.direction, False), _Item(os, other.origin, True)]
        case = "circle-plane"
    elif other.radius <= 0.0:
        return None
    elif other.kind == "point":
        items.append(_Item(os, other.origin, True))
        case = "circle-point"
    else:
        items += [_Item(os, other.origin, True), _Item(os, other.direction, False)]
        case = "circle-line"
    return GapModel(case, items, other.radius, ring=rim.ring, angle=rim.angle)


def _rim_vertex(feature: Feature, witness: FloatArray | None) -> Feature:
    """A rim taken as a vertex at its witness point (or at its witness angle)."""
    if feature.kind != "circle":
        return feature
    if witness is None:
        cs, sn = np.cos(feature.angle), np.sin(feature.angle)
        witness = feature.origin + feature.ring * (cs * feature.e1 + sn * feature.e2)
    return Feature("point", np.asarray(witness, dtype=float), np.zeros(3), 0.0)


def gap_model(
    fa: Feature,
    fb: Feature,
    wb: FloatArray,
    line_sign: float,
    normal_a: FloatArray | None = None,
    wa: FloatArray | None = None,
) -> GapModel:
    """The :class:`GapModel` for features ``fa`` (body a) and ``fb`` (body b) in their frames;
    ``wb`` the witness point of b in its frame (a face on a face: taken as a vertex there),
    ``line_sign`` for two lines: ``sign((u_a × u_b)·n)``, ``n`` the a-to-b normal (0 when the
    lines are parallel). Two sharp features (a vertex on a vertex or an edge: no radius) have
    no smooth distance where they touch; given ``normal_a`` (the a-to-b normal in a's frame)
    and ``wa`` (a's witness), b's point is taken against the plane through ``wa`` normal to it
    (exact to first order). A rim (``circle``) against a face, a rounded point or a rounded
    line is the ``circle-*`` case (:func:`gap_function`); on a rim or a sharp vertex or edge it
    is taken as a vertex at its witness (``wa`` or ``wb``)."""
    return _gap_model(fa, fb, line_sign, lambda: (wb, normal_a, wa))


#: The witness points and normal a gap model may read, ``(wb, normal_a, wa)`` (:func:`gap_model`).
_Witnesses = tuple[FloatArray, FloatArray | None, FloatArray | None]


def _gap_model(
    fa: Feature, fb: Feature, line_sign: float, witnesses: Callable[[], _Witnesses]
) -> GapModel:
    """:func:`gap_model`, the witnesses and normal got from ``witnesses()`` only where they
    are read (a rim taken as a vertex, a face on a face, two sharp features)."""
    if "circle" in (fa.kind, fb.kind):
        rim = _rim_model(fa, fb)
        if rim is not None:
            return rim
        wb, _, wa = witnesses()
        fa, fb = _rim_vertex(fa, wa), _rim_vertex(fb, wb)
    z = np.zeros(3)
    if fa.kind == "plane" and fb.kind == "plane":  # face on face: the witness of b as a vertex
        fb = Feature("point", np.asarray(witnesses()[0], dtype=float), z, 0.0)
    if fa.kind == "plane" or fb.kind == "plane":
        plane, other, ps = (fa, fb, 0) if fa.kind == "plane" else (fb, fa, 1)
        radius = other.radius
        items = [
            _Item(ps, plane.direction, False),
            _Item(ps, plane.origin, True),
            _Item(1 - ps, other.origin, True),  # a line's point nearest the witness
        ]
        return GapModel("plane-point", items, radius)
    radius = fa.radius + fb.radius
    sharp = radius == 0.0 and "point" in (fa.kind, fb.kind)
    if sharp:
        witness_b, normal_a, witness_a = witnesses()
        if normal_a is not None and witness_a is not None:
            point_b = fb.origin if fb.kind == "point" else np.asarray(witness_b, dtype=float)
            items = [
                _Item(0, np.asarray(normal_a, dtype=float), False),
                _Item(0, np.asarray(witness_a, dtype=float), True),
                _Item(1, point_b, True),
            ]
            return GapModel("plane-point", items, 0.0)
    if fa.kind == "point" and fb.kind == "point":
        return GapModel(
            "point-point", [_Item(0, fa.origin, True), _Item(1, fb.origin, True)], radius
        )
    if fa.kind == "line" and fb.kind == "line":
        sign = line_sign
        if sign != 0.0:
            items = [
                _Item(0, fa.origin, True),
                _Item(0, fa.direction, False),
                _Item(1, fb.origin, True),
                _Item(1, fb.direction, False),
            ]
            return GapModel("line-line", items, radius, sign)
        fa = Feature("point", fa.origin, z, fa.radius)  # parallel lines: a point of a's line
    point, line, ps = (fa, fb, 0) if fa.kind == "point" else (fb, fa, 1)
    items = [
        _Item(ps, point.origin, True),
        _Item(1 - ps, line.origin, True),
        _Item(1 - ps, line.direction, False),
    ]
    return GapModel("point-line", items, radius)


def gap_function(model: GapModel, x: Sequence[FloatArray]) -> tuple[float, FloatArray, FloatArray]:
    """``φ``, ``∂φ/∂x`` (k, 3) and ``∂²φ/∂x∂x`` (3k, 3k) of a gap at world items ``x``: one
    entry of :func:`gap_functions`, or of :func:`_rim_gaps` for a rim case."""
    items = [np.asarray(v, dtype=float)[None] for v in x]
    radius = np.array([model.radius])
    if model.case in _RIM_CASES:
        value, grad, hess = _rim_gaps(
            model.case, items, radius, np.array([model.ring]), np.array([model.angle]), 2
        )
    else:
        value, grad, hess = gap_functions(model.case, items, radius, np.array([model.sign]), 2)
    assert grad is not None and hess is not None
    return float(value[0]), grad[0], hess[0]


def gap_functions(
    case: str,
    x: Sequence[FloatArray],
    radius: FloatArray,
    sign: FloatArray,
    order: int = 2,
) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
    r"""``φ`` (N,), and for ``order ≥ 1`` ``∂φ/∂x`` (N, k, 3), for ``order 2`` ``∂²φ/∂x∂x``
    (N, 3k, 3k), of ``N`` gaps of one point, line or plane ``case`` at once: ``x`` the ``k``
    items, each ``(N, 3)`` world values, ``radius`` (N,) the radii subtracted, ``sign`` (N,)
    the line–line signs (docs/derivations.md, "Body contacts"):

    - ``plane-point``: ``φ = n·(c − o) − r``;
    - ``point-point``: ``φ = |c_b − c_a| − r``;
    - ``point-line``: ``φ = √(d·d − (u·d)²) − r``, ``d = c − o``;
    - ``line-line``: ``φ = σ (v·d)/|v| − r``, ``v = u_a × u_b``, ``d = o_b − o_a``.
    """
    n_entries, k = len(radius), len(x)
    eye = np.eye(3)
    grad = np.zeros((n_entries, k, 3)) if order >= 1 else None
    hess = np.zeros((n_entries, 3 * k, 3 * k)) if order >= 2 else None

    def block(i: int, j: int, m: FloatArray) -> None:
        assert hess is not None
        hess[:, 3 * i : 3 * i + 3, 3 * j : 3 * j + 3] += m
        if i != j:
            hess[:, 3 * j : 3 * j + 3, 3 * i : 3 * i + 3] += m.swapaxes(-1, -2)

    def dot(a: FloatArray, b: FloatArray) -> FloatArray:
        return np.einsum("ni,ni->n", a, b)

    def outer(a: FloatArray, b: FloatArray) -> FloatArray:
        return a[:, :, None] * b[:, None, :]

    if case == "plane-point":  # φ = n·(c − o) − r
        n, o, c = x
        if grad is not None:
            grad[:, 0], grad[:, 1], grad[:, 2] = c - o, -n, n
        if hess is not None:
            block(0, 1, -eye[None])
            block(0, 2, eye[None])
        return dot(n, c - o) - radius, grad, hess
    if case == "point-point":  # φ = |c_b − c_a| − r
        ca, cb = x
        d = cb - ca
        length = np.sqrt(dot(d, d))
        e = d / length[:, None]
        if grad is not None:
            grad[:, 0], grad[:, 1] = -e, e
        if hess is not None:
            p = (eye - outer(e, e)) / length[:, None, None]
            block(0, 0, p)
            block(1, 1, p)
            block(0, 1, -p)
        return length - radius, grad, hess
    if case == "point-line":  # φ = √(d·d − (u·d)²) − r, d = c − o
        c, o, u = x
        d = c - o
        a = dot(u, d)
        s = np.sqrt(np.maximum(dot(d, d) - a * a, 0.0))
        if grad is not None or hess is not None:
            f_d, f_u = 2.0 * (d - a[:, None] * u), -2.0 * a[:, None] * d
            s2 = (2.0 * s)[:, None]
            p_d, p_u = f_d / s2, f_u / s2
        if grad is not None:
            grad[:, 0], grad[:, 1], grad[:, 2] = p_d, -p_d, p_u
        if hess is not None:
            f_dd = 2.0 * (eye - outer(u, u))
            f_du = -2.0 * (outer(u, d) + a[:, None, None] * eye)
            f_uu = -2.0 * outer(d, d)
            s2m, s3 = s2[:, :, None], (4.0 * s**3)[:, None, None]

            def second(fxy: FloatArray, fx: FloatArray, fy: FloatArray) -> FloatArray:
                return np.asarray(fxy / s2m - outer(fx, fy) / s3)

            p_dd, p_du = second(f_dd, f_d, f_d), second(f_du, f_d, f_u)
            block(0, 0, p_dd)
            block(1, 1, p_dd)
            block(0, 1, -p_dd)
            block(0, 2, p_du)
            block(1, 2, -p_du)
            block(2, 2, second(f_uu, f_u, f_u))
        return s - radius, grad, hess
    # line-line: φ = σ (v·d)/|v| − r, v = u_a × u_b, d = o_b − o_a
    oa, ua, ob, ub = x
    sg = sign
    v = _cross(ua, ub)
    nu = np.sqrt(dot(v, v))
    d = ob - oa
    vd = dot(v, d)
    value = sg * vd / nu - radius
    if grad is None:
        return value, grad, hess
    n1, n3 = nu[:, None], (nu**3)[:, None]
    h_d = v / n1
    h_v = d / n1 - vd[:, None] * v / n3
    va, vb = -cross_matrix(ub), cross_matrix(ua)  # ∂v/∂u_a, ∂v/∂u_b
    grad[:, 0], grad[:, 2] = -h_d, h_d
    grad[:, 1] = matvec(va.swapaxes(-1, -2), h_v)
    grad[:, 3] = matvec(vb.swapaxes(-1, -2), h_v)
    grad *= sg[:, None, None]
    if hess is not None:
        m1, m3, m5 = n1[:, :, None], n3[:, :, None], (nu**5)[:, None, None]
        vv = outer(v, v)
        h_dv = eye / m1 - vv / m3
        h_vv = -(outer(d, v) + outer(v, d)) / m3 - vd[:, None, None] * (eye / m3 - 3 * vv / m5)
        s3 = sg[:, None, None]
        vat, vbt = va.swapaxes(-1, -2), vb.swapaxes(-1, -2)
        block(0, 1, -s3 * h_dv @ va)
        block(0, 3, -s3 * h_dv @ vb)
        block(2, 1, s3 * h_dv @ va)
        block(2, 3, s3 * h_dv @ vb)
        block(1, 1, s3 * vat @ h_vv @ va)
        block(3, 3, s3 * vbt @ h_vv @ vb)
        block(1, 3, s3 * (vat @ h_vv @ vb - cross_matrix(h_v)))
    return value, grad, hess


def _point_cases(
    case: str, c: FloatArray, rest: Sequence[FloatArray], radius: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``F`` (N,), ``∂F/∂c`` (N, 3) and ``∂²F/∂c²`` (N, 3, 3) of ``N`` entries of a point case
    in its point ``c`` alone (the other items ``rest`` held), for the search along a rim."""
    eye = np.eye(3)
    if case == "plane-point":  # F = n·(c − o) − r
        n, o = rest
        return np.einsum("ni,ni->n", n, c - o) - radius, n, np.zeros((len(c), 3, 3))
    if case == "point-point":  # F = |p − c| − r
        d = rest[0] - c
        length = np.sqrt(np.einsum("ni,ni->n", d, d))
        e = d / length[:, None]
        hess = (eye - e[:, :, None] * e[:, None, :]) / length[:, None, None]
        return length - radius, -e, hess
    o, u = rest  # point-line: F = √f − r, f = d·d − (u·d)², d = c − o
    d = c - o
    a = np.einsum("ni,ni->n", u, d)
    s = np.sqrt(np.maximum(np.einsum("ni,ni->n", d, d) - a * a, 0.0))
    f_d = 2.0 * (d - a[:, None] * u)
    f_dd = 2.0 * (eye - u[:, :, None] * u[:, None, :])
    s1, s3 = (2.0 * s)[:, None, None], (4.0 * s**3)[:, None, None]
    return s - radius, f_d / s1[:, :, 0], f_dd / s1 - f_d[:, :, None] * f_d[:, None, :] / s3


def _rim_gaps(
    case: str,
    x: Sequence[FloatArray],
    radius: FloatArray,
    ring: FloatArray,
    angle: FloatArray,
    order: int = 2,
) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
    r"""``N`` gaps of a rim against a face, a rounded point or a rounded line at once (each
    as :func:`gap_functions` returns them): ``φ(x) = min_θ F(x, θ)``, ``F`` the point case
    (:data:`_RIM_CASES`) at the rim's point ``c(θ) = o + R (cos θ e1 + sin θ e2)`` (items
    ``o, e1, e2`` first, then the other feature's; ``ring`` the radii ``R``).

    ``θ*`` by safeguarded Newton steps from ``angle`` (each entry its own steps, until its
    own step is below 10⁻¹² rad); then, by the envelope theorem and the implicit function
    theorem on ``F_θ(x, θ*(x)) = 0``,

    .. math::  ∇φ = F_x, \qquad ∇²φ = F_{xx} − F_{xθ} F_{θx} / F_{θθ} ,

    ``F_x = Tᵀ ∂F/∂x_b`` and ``F_xx = Tᵀ ∂²F/∂x_b² T`` through the point case's derivatives
    on its items ``x_b`` (``T = ∂x_b/∂x``: ``c`` is linear in ``o, e1, e2`` at fixed ``θ``),
    ``F_xθ = Tᵀ ∂²F/∂x_b∂c c' + (∂T/∂θ)ᵀ ∂F/∂x_b``, ``F_θ = F_c·c'``,
    ``F_θθ = c'ᵀ F_cc c' + F_c·c''``. Where ``F_θθ ≤ 0`` (every rim point equally close) the
    correction is left out: the rim's point is then a vertex, exact to first order."""
    centre, e1, e2, *rest = (np.asarray(v, dtype=float) for v in x)
    base_case, ic = _RIM_CASES[case]
    n = len(radius)

    def at(theta: FloatArray, sel: NDArray[np.intp]) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``F``, ``F_θ`` and ``F_θθ`` of the entries ``sel`` at their ``θ``."""
        cs, sn, r = np.cos(theta)[:, None], np.sin(theta)[:, None], ring[sel, None]
        radial = r * (cs * e1[sel] + sn * e2[sel])
        tangent = r * (cs * e2[sel] - sn * e1[sel])  # c'(θ); c''(θ) = −radial
        value, f_c, f_cc = _point_cases(
            base_case, centre[sel] + radial, [v[sel] for v in rest], radius[sel]
        )
        f_t = np.einsum("ni,ni->n", f_c, tangent)
        f_tt = np.einsum("ni,nij,nj->n", tangent, f_cc, tangent) - np.einsum(
            "ni,ni->n", f_c, radial
        )
        return value, f_t, f_tt

    theta = np.array(angle, dtype=float)
    every = np.arange(n)
    value, f_t, f_tt = at(theta, every)
    going = every
    for _ in range(_RIM_STEPS):
        if not going.size:
            break
        ft, ftt = f_t[going], f_tt[going]
        newton = np.divide(-ft, ftt, out=np.zeros_like(ft), where=ftt > 0.0)
        step = np.where(ftt > 0.0, newton, -np.copysign(_RIM_MAX_STEP, ft))
        step = np.clip(step, -_RIM_MAX_STEP, _RIM_MAX_STEP)
        tv, tft, tftt = at(theta[going] + step, going)
        worse = (tv > value[going]) & (np.abs(step) > 1e-9)  # (below: Newton's last, rounding)
        while worse.any():
            step[worse] *= 0.5
            sub = going[worse]
            tv[worse], tft[worse], tftt[worse] = at(theta[sub] + step[worse], sub)
            worse = (tv > value[going]) & (np.abs(step) > 1e-9)
        theta[going] += step
        value[going], f_t[going], f_tt[going] = tv, tft, tftt
        going = going[np.abs(step) > 1e-12]
    cs, sn = np.cos(theta), np.sin(theta)
    a, b = ring * cs, ring * sn
    tangent = b[:, None] * -e1 + a[:, None] * e2
    c = centre + a[:, None] * e1 + b[:, None] * e2
    base_order = 2 if order >= 2 else order
    value, g, h = gap_functions(
        base_case, [*rest[:ic], c, *rest[ic:]], radius, np.ones(n), base_order
    )
    if g is None:
        return value, None, None
    c3 = slice(3 * ic, 3 * ic + 3)
    kb = len(rest) + 1
    k = kb + 2
    eye = np.eye(3)
    T = np.zeros((n, 3 * kb, 3 * k))  # ∂x_b/∂x
    T[:, c3, 0:3] = eye
    T[:, c3, 3:6] = a[:, None, None] * eye
    T[:, c3, 6:9] = b[:, None, None] * eye
    for j in range(kb):
        if j != ic:
            col = 9 + 3 * (j if j < ic else j - 1)
            T[:, 3 * j : 3 * j + 3, col : col + 3] = eye
    Tt = T.swapaxes(-1, -2)
    grad = (Tt @ g.reshape(n, -1, 1))[..., 0].reshape(n, k, 3)
    if h is None:
        return value, grad, None
    hess = Tt @ h @ T
    curved = f_tt > 0.0
    if curved.any():
        f_xt = (Tt @ (h[:, :, c3] @ tangent[:, :, None]))[..., 0]
        f_xt[:, 3:6] -= b[:, None] * g[:, ic]
        f_xt[:, 6:9] += a[:, None] * g[:, ic]
        scale = np.divide(1.0, f_tt, out=np.zeros_like(f_tt), where=curved)
        hess -= scale[:, None, None] * f_xt[:, :, None] * f_xt[:, None, :]
    return value, grad, 0.5 * (hess + hess.swapaxes(-1, -2))


# ---------------------------------------------------------------------- the pairs of a grasp
@dataclass
class PairGeometry:
    """An active pair evaluated at one configuration: its gap model and the frames it reads."""

    pair: BodyPair
    frames: tuple[int, int]
    model: GapModel

    @cached_property
    def item_frames(self) -> tuple[int, ...]:
        """The frame each item of the model is fixed in, (k,)."""
        return tuple(self.frames[it.side] for it in self.model.items)

    @cached_property
    def item_locals(self) -> FloatArray:
        """The items' coordinates in their frames, (k, 3)."""
        return np.array([it.local for it in self.model.items], dtype=float)

    @cached_property
    def item_points(self) -> NDArray[np.bool_]:
        """Which items are points (the others vectors), (k,)."""
        return np.array([it.point for it in self.model.items], dtype=bool)


@dataclass
class Distances:
    """hpp-fcl's distances of every pair at one configuration (world coordinates [m])."""

    gap: FloatArray
    point_a: FloatArray
    point_b: FloatArray
    normal: FloatArray


@dataclass
class BodyContacts:
    """The body pairs of a grasp and their gaps (see the module).

    Attributes:
        pairs: The pairs that can touch, in the geometry model's pair order.
        excluded: The pairs left out and why.
        groups: For each pair, the pairs between the same two rigid bodies (itself among
            them): one contact, held on whichever of them is closest (:meth:`touching`).
        geometry: Pinocchio's collision model (the hand's URDF geometry and the object).
    """

    pairs: list[BodyPair]
    excluded: list[ExcludedPair]
    geometry: Any
    model: pin.Model
    G: FloatArray
    groups: list[tuple[int, ...]]
    _data: Any = field(repr=False)
    _geometry_data: Any = field(repr=False)
    _frames: list[int] = field(repr=False)
    _shapes: list[Any] = field(repr=False)
    _placements: list[pin.SE3] = field(repr=False)
    _ends: list[tuple[int, int]] = field(repr=False)
    _reach: list[float] = field(repr=False)
    _supports: dict[int, Any] = field(default_factory=dict, repr=False)
    #: Whether the hand moves in the plane (``z`` normal to it): one tangent per contact.
    planar: bool = False
    #: Each shape's placement in its body frame as ``(R, t)`` arrays.
    _shape_in_frame: list[tuple[FloatArray, FloatArray]] = field(default_factory=list, repr=False)

    #: hpp-fcl's distance result of each pair, read in place (the geometry data's results are
    #: a vector fixed when it is created; reading through these costs a seventh of iterating
    #: over it anew, 5 µs against 35 µs for the tripod's 37 pairs).
    _results: list[Any] = field(default_factory=list, repr=False)
    #: What :func:`feature_of` reads of each shape (:func:`_shape_info`), read once.
    _info: list[tuple[Any, ...]] = field(default_factory=list, repr=False)
    #: :meth:`_members` of each sequence of pairs asked for.
    _member_lists: dict[tuple[int, ...], tuple[int, ...]] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self._shape_in_frame = [
            (np.array(m.rotation), np.array(m.translation)) for m in self._placements
        ]
        self._results = list(self._geometry_data.distanceResults)
        self._info = [_shape_info(shape) for shape in self._shapes]

    @classmethod
    def of(
        cls, hand: Any, obj: Any, pad_links: Sequence[str], G: FloatArray
    ) -> BodyContacts | None:
        """The body contacts of a grasp: ``hand`` (a :class:`~underact.model.HandModel`),
        ``obj`` its object shape, ``pad_links`` the links of the pads in contact (the object is
        not paired with them), ``G = ∂v_pin/∂q``. ``None`` when the URDF has no collision
        geometry."""
        import coal

        try:
            geometry = hand.geometry_model("collision")
        except ModelError:
            return None
        model = hand.pin_model
        desc = hand.description
        objects = list(geometry.geometryObjects)
        if not objects:
            return None
        count = len(objects)
        excluded: list[ExcludedPair] = []
        frame_names = [model.frames[o.parentFrame].name for o in objects]
        link_of = frame_names
        # rigid bodies: links joined by fixed joints; neighbours: one movable joint apart
        body = rigid_bodies(desc)

        def root(link: str) -> str:
            return body[link]

        neighbours = {
            frozenset((root(j.parent), root(j.child)))
            for j in desc.joints
            if j.type != "fixed" and j.parent in body and j.child in body
        }
        # read what is needed before the object is added (which moves the objects)
        names = [o.name for o in objects]
        kinds = [type(o.geometry).__name__ for o in objects]
        meshes = [isinstance(o.geometry, coal.BVHModelBase) for o in objects]
        for o in objects:  # a mesh by its convex hull
            hull = _convex_hull(o.geometry)
            if hull is not None:
                o.geometry = hull
        usable = [  # (a mesh left a mesh has no hull)
            not isinstance(o.geometry, coal.BVHModelBase) and _is_body_shape(o.geometry)
            for o in objects
        ]
        for i in np.flatnonzero(~np.array(usable)).tolist():
            excluded.append(
                ExcludedPair(
                    names[i],
                    "any",
                    _no_hull_reason(objects[i].geometry)
                    if meshes[i]
                    else f"{kinds[i]} geometry: body contacts take box, cylinder, sphere, "
                    "capsule and mesh collision geometry",
                )
            )
        shape = (
            coal.Cylinder(obj.radius, obj.length)
            if obj.kind == "cylinder"
            else coal.Sphere(obj.radius)
        )
        object_joint = model.frames[hand.object_frame].parentJoint
        geometry.addGeometryObject(
            pin.GeometryObject(
                OBJECT_GEOMETRY, object_joint, hand.object_frame, pin.SE3.Identity(), shape
            )
        )
        data = model.createData()
        candidates: list[tuple[int, int, str, str, str]] = []
        body_of = [root(link) if link in body else link for link in link_of]
        del objects
        across_a_joint: list[tuple[int, int]] = []  # neighbours: left out, listed last
        for i in range(count):
            for j in range(i + 1, count):
                if not (usable[i] and usable[j]):
                    continue
                la, lb = link_of[i], link_of[j]
                ba, bb = root(la) if la in body else la, root(lb) if lb in body else lb
                if ba == bb:
                    excluded.append(ExcludedPair(names[i], names[j], "on one rigid body"))
                elif frozenset((ba, bb)) in neighbours:
                    across_a_joint.append((i, j))
                else:
                    candidates.append((i, j, la, lb, "hand"))
        # geometry through each other where the URDF draws the hand (every joint at zero, within
        # its limits) overlaps by construction: no equilibrium could keep it apart
        overlapping = _overlapping_at_zero(model, geometry, [(i, j) for i, j, *_ in candidates])
        excluded += [
            ExcludedPair(
                names[i],
                names[j],
                f"through each other by {-depth * 1e3:.3g} mm with every joint at zero (the "
                "URDF's geometry overlaps by construction)",
            )
            for (i, j), depth in overlapping.items()
        ]
        candidates = [c for c in candidates if (c[0], c[1]) not in overlapping]
        # the pads' rigid bodies (a pad's link and the links fixed to it: the Allegro's fingertip
        # links are fixed to its last phalanges, whose geometry the object touches at the pad)
        pads = {root(link) if link in body else link for link in pad_links}
        k_obj = count
        for i in range(count):
            if not usable[i]:
                continue
            if body_of[i] in pads:
                excluded.append(
                    ExcludedPair(OBJECT_GEOMETRY, names[i], "on the body of a pad in contact")
                )
            else:
                candidates.append((k_obj, i, "object", link_of[i], "object"))
        # neighbours across a movable joint: their joint's travel limits are their stop (the
        # links are shaped around it; a box drawn for each would meet well inside the travel)
        neighbours_why = "neighbours across a joint (its limits are their stop)"
        excluded += [ExcludedPair(names[i], names[j], neighbours_why) for i, j in across_a_joint]
        pairs: list[BodyPair] = []
        all_names = [*names, OBJECT_GEOMETRY]
        all_bodies = [*body_of, OBJECT_GEOMETRY]
        ends = []
        members: dict[frozenset[str], list[int]] = {}
        for i, j, la, lb, kind in candidates:
            geometry.addCollisionPair(pin.CollisionPair(i, j))
            members.setdefault(frozenset((all_bodies[i], all_bodies[j])), []).append(len(pairs))
            pairs.append(BodyPair(all_names[i], all_names[j], la, lb, kind, len(pairs)))
            ends.append((i, j))
        if not pairs:
            return None
        groups: list[tuple[int, ...]] = [()] * len(pairs)
        for group in members.values():
            for k in group:
                groups[k] = tuple(group)
        gdata = geometry.createData()
        import coal

        for req in gdata.distanceRequests:  # witness points precise enough to name features
            req.enable_signed_distance = True
            # each query from hpp-fcl's default start, not from the last query's answer: a
            # cached guess (Pinocchio enables it) makes a pair's witness points, and so its
            # features and row, depend on the queries before, which the SQP's iterates and a
            # map's order change (measured: 8 of 9 failed held tripod problems converged alone)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the deprecated flag is the one that is set
                req.enable_cached_gjk_guess = False
            req.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess
            req.gjk_tolerance = req.epa_tolerance = _QUERY_TOL
            # EPA (shapes through each other) from the default start can take its 1000
            # iterations at this tolerance on curved shapes deep through, where its answer only
            # says that they are (the tripod's 25 mm squeeze took 21 s, 2.7 s so; the maps of
            # make bench are the same to the last node)
            req.gjk_max_iterations, req.epa_max_iterations = 1000, _EPA_ITERATIONS
        objs = list(geometry.geometryObjects)
        return cls(
            pairs,
            excluded,
            geometry,
            model,
            G,
            groups,
            data,
            gdata,
            [o.parentFrame for o in objs],
            [o.geometry for o in objs],
            [_frame_placement(model, o) for o in objs],
            ends,
            [_bounding_radius(o.geometry) + _WITNESS_SLACK for o in objs],
            planar=hand.motion == "planar",
        )

    @property
    def object_mask(self) -> NDArray[np.bool_]:
        """Which pairs are the object's (``(P,)``)."""
        return np.array([p.kind == "object" for p in self.pairs])

    # ------------------------------------------------------------------ distances
    def distances(self, q_pin: FloatArray) -> Distances:
        """Signed distances of every pair at ``q_pin`` with witness points and the a-to-b
        normal (hpp-fcl)."""
        return self.active_distances(q_pin, range(len(self.pairs)))

    def gaps(self, q_pin: FloatArray) -> FloatArray:
        """Signed distance [m] of every pair, ``(P,)`` or ``(B, P)`` for a batch (a loop over the
        batch calling hpp-fcl); NaN for a pair whose answer is no distance (:meth:`_query`)."""
        q_pin = np.asarray(q_pin)
        if q_pin.ndim > 1:
            return np.array([self.gaps(row) for row in q_pin]).reshape(len(q_pin), len(self.pairs))
        pin.computeDistances(self.model, self._data, self.geometry, self._geometry_data, q_pin)
        results = self._results
        gaps = np.array([r.min_distance for r in results])
        for k in np.flatnonzero(~(gaps > 0.0)).tolist():  # through, touching, or no number
            r = results[k]
            if not self._plausible(k, self._answer(r)):
                gaps[k] = self._query_gap(k)  # again, and NaN if still no distance
        return gaps

    def pair_geometry(self, k: int, d: Distances, *, world: bool = False) -> PairGeometry:
        """The gap model of pair ``k`` from the distances ``d`` at one configuration (the
        geometry placements of that configuration still in the geometry data); ``world``: its
        items in world coordinates at this configuration instead of in the bodies' frames."""
        return self._pair_geometry(k, d.point_a[k], d.point_b[k], d.normal[k], world)

    def _pair_geometry(
        self, k: int, pa: FloatArray, pb: FloatArray, normal: FloatArray, world: bool
    ) -> PairGeometry:
        """:meth:`pair_geometry` of pair ``k`` from its witness points ``pa``, ``pb`` and
        normal (world coordinates [m])."""
        i, j = self._ends[k]
        placed = self._geometry_data.oMg
        oMg_a, oMg_b = placed[i], placed[j]
        ra, ta, rb, tb = oMg_a.rotation, oMg_a.translation, oMg_b.rotation, oMg_b.translation
        wa_s, wb_s = (pa - ta) @ ra, (pb - tb) @ rb  # in the shapes' frames
        na_s = normal @ ra
        fa_s = _feature(self._info[i], wa_s, na_s)
        fb_s = _feature(self._info[j], wb_s, -(normal @ rb))
        sign = 0.0
        if fa_s.kind == "line" and fb_s.kind == "line":  # sign((u_a × u_b)·n), in floats
            (a0, a1, a2), (b0, b1, b2) = (
                (ra @ fa_s.direction).tolist(),
                (rb @ fb_s.direction).tolist(),
            )
            v0, v1, v2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
            if math.sqrt(v0 * v0 + v1 * v1 + v2 * v2) > 1e-9:
                n0, n1, n2 = normal.tolist()
                sign = 1.0 if v0 * n0 + v1 * n1 + v2 * n2 >= 0.0 else -1.0
        if world:  # the model on world values (the geometry placements of this configuration)
            fa, fb = _moved(fa_s, ra, ta), _moved(fb_s, rb, tb)
            model = _gap_model(fa, fb, sign, lambda: (pb, normal, pa))
        else:
            (sa, oa), (sb, ob) = self._shape_in_frame[i], self._shape_in_frame[j]
            fa, fb = _moved(fa_s, sa, oa), _moved(fb_s, sb, ob)
            # (the witnesses in the bodies' frames: only where the model reads them)
            model = _gap_model(fa, fb, sign, lambda: (sb @ wb_s + ob, sa @ na_s, sa @ wa_s + oa))
        return PairGeometry(self.pairs[k], (self._frames[i], self._frames[j]), model)

    def gap_values(self, q_pin: FloatArray, active: Sequence[int]) -> FloatArray:
        """The gaps ``g`` (k,) of the ``active`` pairs at one configuration as :meth:`rows`
        computes them, without their derivatives (for the line search;
        :meth:`batch_gap_values` of a batch of one)."""
        return self.batch_gap_values(np.asarray(q_pin)[None], [tuple(active)])[0]

    def batch_gap_values(self, q_pin: FloatArray, held: Sequence[Sequence[int]]) -> FloatArray:
        """The gaps ``g`` (B, k) of the pairs ``held[b]`` (k each) at each configuration
        ``q_pin[b]`` (B, nq_pin), each the exact gap of the closest pair of its group as
        :meth:`batch_rows` holds it, without derivatives (the line search's): hpp-fcl names
        the features per configuration, then one evaluation of the gap function per case."""
        q_pin = np.asarray(q_pin)
        geoms = [
            self._chosen(row, h, closest=True, world=True)
            for row, h in zip(q_pin, held, strict=True)
        ]
        out = np.empty((len(geoms), len(held[0]) if len(held) else 0))
        for case, entries in _by_case(geoms).items():
            models = [geoms[b][r].model for b, r in entries]
            x = [np.array([m.items[i].local for m in models]) for i in range(len(models[0].items))]
            value, _, _ = _case_derivatives(case, models, x, 0)
            for (b, r), v in zip(entries, value.tolist(), strict=True):
                out[b, r] = v
        return out

    def _chosen(
        self, q_pin: FloatArray, pairs: Sequence[int], *, closest: bool, world: bool
    ) -> list[PairGeometry]:
        """The gap models of ``pairs`` at one configuration (``closest``: of the closest pair
        of each one's group, :meth:`touching`; ``world``: items in world coordinates).

        Every pair of their groups is asked for its distance alone (:meth:`_query_gap`); the
        witness points and normal are read only of the pairs chosen (the answers
        :meth:`active_distances` gives, without its arrays of every pair)."""
        members = self._members(pairs) if closest else sorted({int(k) for k in pairs})
        pin.updateGeometryPlacements(
            self.model, self._data, self.geometry, self._geometry_data, q_pin
        )
        gap = [0.0] * len(self.pairs)
        for k in members:
            gap[k] = self._query_gap(k)
        chosen = self.touching(pairs, gap) if closest else [int(k) for k in pairs]
        out = []
        for k in chosen:
            if math.isnan(gap[k]):
                nan = np.full(3, np.nan)
                out.append(self._pair_geometry(k, nan, nan, nan, world))
            else:
                r = self._results[k]
                pa, pb, normal = r.getNearestPoint1(), r.getNearestPoint2(), r.normal
                out.append(self._pair_geometry(k, pa, pb, normal, world))
        return out

    def touching(self, active: Sequence[int], gaps: FloatArray | Sequence[float]) -> list[int]:
        """For each active pair, the pair of its group (:attr:`groups`) of least gap in
        ``gaps`` (the first of a tie): the shapes of the two bodies that touch.

        The two bodies are one contact, their gap the least over their shapes: a link drawn as
        a box with a rounded tip (a cylinder tangent to its faces) meets another body across
        the seam of its two shapes with one contact, whose gap ``min_k g_k`` is continuous with
        its gradient across the seam. Held as two rows, the two pairs' rows would be nearly
        dependent there (docs/derivations.md, "Body contacts")."""
        return [min(self.groups[k], key=lambda m: float(gaps[m])) for k in active]

    def _members(self, active: Sequence[int]) -> tuple[int, ...]:
        """Every pair of the groups of ``active``, in index order (kept per ``active``, as a
        tuple no caller can change, for at most 256 sets held)."""
        key = tuple(int(k) for k in active)
        members = self._member_lists.get(key)
        if members is None:
            members = tuple(sorted({m for k in key for m in self.groups[k]}))
            if len(self._member_lists) >= 256:
                self._member_lists.clear()
            self._member_lists[key] = members
        return members

    def active_distances(self, q_pin: FloatArray, active: Sequence[int]) -> Distances:
        """:meth:`distances` of the ``active`` pairs only (rows in that order)."""
        pin.updateGeometryPlacements(
            self.model, self._data, self.geometry, self._geometry_data, q_pin
        )
        n = len(self.pairs)
        gap = np.zeros(n)
        pa, pb, nrm = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
        for k in active:
            gap[k], pa[k], pb[k], nrm[k] = self._query(int(k))
        return Distances(gap, pa, pb, nrm)

    def _query(self, k: int) -> tuple[float, FloatArray, FloatArray, FloatArray]:
        """hpp-fcl's distance, witnesses and normal of pair ``k`` (placements updated). Where
        its tight iterations end without a number (EPA on nearly coincident curved shapes), the
        query is repeated at hpp-fcl's default tolerance (10⁻⁶ m); NaN where that too gives no
        distance (:meth:`_query_gap`)."""
        gap = self._query_gap(k)
        if math.isnan(gap):
            nan = np.full(3, np.nan)  # no distance here: the solver stops this configuration
            return gap, nan, nan, nan
        r = self._results[k]
        return gap, r.getNearestPoint1(), r.getNearestPoint2(), r.normal

    def _query_gap(self, k: int) -> float:
        """The distance of :meth:`_query` alone (its witnesses and normal left in the pair's
        distance result, :attr:`_results`, unless NaN)."""
        r = pin.computeDistance(self.geometry, self._geometry_data, k)
        gap = float(r.min_distance)
        if gap > 0.0:  # (_answer's, inline: the witnesses are not read)
            if self._plausible(k, (gap, None, None, r.normal)):
                return gap
        elif self._plausible(k, (gap, r.getNearestPoint1(), r.getNearestPoint2(), r.normal)):
            return gap
        req = self._geometry_data.distanceRequests[k]
        req.gjk_tolerance = req.epa_tolerance = 1e-6
        try:
            r = pin.computeDistance(self.geometry, self._geometry_data, k)
        finally:
            req.gjk_tolerance = req.epa_tolerance = _QUERY_TOL
        if self._plausible(k, self._answer(r)):
            return float(r.min_distance)
        return float("nan")

    @staticmethod
    def _answer(r: Any) -> tuple[float, FloatArray | None, FloatArray | None, FloatArray]:
        """hpp-fcl's distance result as :meth:`_plausible` reads it: the witness points only
        where the distance is not positive (``None`` where they are not read)."""
        gap = float(r.min_distance)
        if gap > 0.0:
            return gap, None, None, r.normal
        return gap, r.getNearestPoint1(), r.getNearestPoint2(), r.normal

    def _plausible(
        self, k: int, out: tuple[float, FloatArray | None, FloatArray | None, FloatArray]
    ) -> bool:
        """Whether hpp-fcl's answer for pair ``k`` is a distance: finite, with each witness
        point within its shape's bounding sphere (deep interpenetration can leave EPA with
        points at ±10³⁰⁸ m, which are finite; they are read only where the distance is not
        positive, and may be ``None`` where it is)."""
        gap, pa, pb, normal = out
        n0, n1, n2 = np.asarray(normal, dtype=float).tolist()
        if not all(map(math.isfinite, (gap, n0, n1, n2))):
            return False
        if gap > 0.0:  # GJK's witnesses of shapes apart are on them
            return True
        placed = self._geometry_data.oMg
        for point, g in zip((pa, pb), self._ends[k], strict=True):
            assert point is not None
            offset = np.asarray(point) - placed[g].translation
            reach = self._reach[g]
            if not all(abs(x) <= reach for x in offset.tolist()):  # (no square of 10³⁰⁸)
                return False
            if not float(offset @ offset) <= reach * reach:
                return False
        return True

    def frames_of(self, active: Sequence[int]) -> list[int]:
        """The Pinocchio frames the active pairs read."""
        return list(
            dict.fromkeys(
                f
                for k in active
                for f in (self._frames[self._ends[k][0]], self._frames[self._ends[k][1]])
            )
        )

    # ------------------------------------------------------------------ rows
    def _state(
        self, q: FloatArray, q_pin: FloatArray, frames: list[int], order: int
    ) -> KinematicState:
        """The kinematics of ``frames`` at one configuration or a batch (kept on their
        supports)."""
        from underact.kinematics import frame_support

        for f in frames:
            if f not in self._supports:
                self._supports[f] = frame_support(self.model, f, self.G)
        return KinematicState(
            self.model, self._data, q_pin, self.G, q, frames, order=order, supports=self._supports
        )

    def frames_held(self, pairs: Sequence[int]) -> list[int]:
        """The Pinocchio frames the rows of ``pairs`` can read: those of every pair of their
        groups (a row is on whichever is closest). A state holding them serves
        :meth:`batch_rows` without a kinematic evaluation of its own."""
        return self.frames_of(self._members(pairs))

    def rows(
        self, q: FloatArray, q_pin: FloatArray, active: Sequence[int], order: int = 1
    ) -> tuple[FloatArray, FloatArray, list[tuple[PairGeometry, KinematicState]]]:
        """Gaps ``g`` (k,) and their Jacobian ``∂g/∂q`` (k, nv) of the contacts of the
        ``active`` pairs at one configuration, each on the pair of its group that is closest
        (:meth:`touching`), and what their curvature needs (:meth:`curvature` evaluates the
        second derivatives itself when asked, so ``order`` is kept for the callers'
        symmetry); the evaluation of :meth:`batch_rows` on one configuration."""
        return self.pair_rows(q, q_pin, active, order, closest=True)

    def pair_rows(
        self,
        q: FloatArray,
        q_pin: FloatArray,
        pairs: Sequence[int],
        order: int = 1,
        *,
        closest: bool = False,
    ) -> tuple[FloatArray, FloatArray, list[tuple[PairGeometry, KinematicState]]]:
        """:meth:`rows` on exactly the shapes of ``pairs`` (``closest``: on the closest pair of
        each one's group instead)."""
        geoms = self._chosen(q_pin, pairs, closest=closest, world=False)
        state = self._state(q, q_pin, self.frames_of([pg.pair.index for pg in geoms]), 1)
        g, jac, _ = _evaluate_rows(state, [geoms], 1)
        return g[0], jac[0], [(pg, state) for pg in geoms]

    def batch_geometry(
        self, state: KinematicState, held: Sequence[Sequence[int]]
    ) -> list[list[PairGeometry]]:
        """For each configuration of ``state`` (one for a single state), the gap models of
        the pairs ``held[b]``, each on the closest pair of its group (hpp-fcl's distances and
        the features that touch, configuration by configuration)."""
        q_pin = np.asarray(state.q_pin).reshape(-1, self.model.nq)
        return [
            self._chosen(row, h, closest=True, world=False) if len(h) else []
            for row, h in zip(q_pin, held, strict=True)
        ]

    def _kinematics(
        self, state: KinematicState, geoms: Sequence[Sequence[PairGeometry]]
    ) -> KinematicState:
        """``state`` if it holds the frames ``geoms`` read, else a state of theirs at the
        same configurations."""
        frames = list(dict.fromkeys(f for row in geoms for pg in row for f in pg.frames))
        if set(frames) <= set(state.frames):
            return state
        return self._state(state.q, state.q_pin, frames, state.order)

    def batch_gaps(
        self,
        state: KinematicState,
        held: Sequence[Sequence[int]],
        geometry: list[list[PairGeometry]] | None = None,
        *,
        pad_to: int | None = None,
    ) -> FloatArray:
        """The gaps ``(…, k)`` of :meth:`batch_rows` without their Jacobians (the line
        search's), ``geometry`` from :meth:`batch_geometry` where known; ``pad_to`` as
        there."""
        geoms = self.batch_geometry(state, held) if geometry is None else geometry
        g = _evaluate_rows(self._kinematics(state, geoms), geoms, 0, pad_to)[0]
        return g if state.shape else g[0]

    def batch_rows(
        self,
        state: KinematicState,
        held: Sequence[Sequence[int]],
        geometry: list[list[PairGeometry]] | None = None,
        *,
        pad_to: int | None = None,
    ) -> BodyRows:
        """The rows of the pairs ``held[b]`` (one sequence per configuration of ``state``,
        one for a single state) at each configuration of ``state``, each on the closest pair
        of its group (:meth:`batch_geometry`, or ``geometry`` where known): the gaps and
        Jacobians of all rows of each case at once, on the kinematics of ``state`` (a state
        of its own, of the frames they read, where ``state`` lacks them).

        The configurations may hold different numbers of pairs: each gets ``k = pad_to``
        rows (default: the most any holds), its own first and then *padding rows*, ``g = 0``
        and ``∂g/∂q = 0`` (a batch of problems holding different numbers of pairs,
        :func:`~underact.equilibrium.sqp.solve_batches`); :meth:`batch_curvature` reads
        only each configuration's own rows."""
        geoms = self.batch_geometry(state, held) if geometry is None else geometry
        state = self._kinematics(state, geoms)
        g, jac, cases = _evaluate_rows(state, geoms, min(state.order, 2), pad_to)
        if not state.shape:
            g, jac = g[0], jac[0]
        return BodyRows(g, jac, geoms, state, cases)

    def curvature(
        self, kept: list[tuple[PairGeometry, KinematicState]], nu: FloatArray
    ) -> FloatArray:
        """``Σ_k ν_k ∇²g_k`` of the active pairs (``kept`` from :meth:`rows`; one
        configuration): :meth:`batch_curvature` of a batch of one."""
        if not kept:
            return np.zeros((self.G.shape[1], self.G.shape[1]))
        state = kept[0][1]
        rows = BodyRows(np.zeros(0), np.zeros(0), [[pg for pg, _ in kept]], state)
        return self.batch_curvature(rows, nu)

    def batch_curvature(self, rows: BodyRows, nu: FloatArray) -> FloatArray:
        """``Σ_k ν_k ∇²g_k`` (…, nv, nv) of the rows (from :meth:`batch_rows`) with multipliers
        ``nu`` (…, k): ``Σ_k ν_k (Jᵀ ∂²φ/∂x∂x J + Σ_i ∂φ/∂x_i · ∇²x_i)`` (:func:`gap_hessian`),
        the first term of all rows of a case at once, the second one contraction of each
        frame's kinematic Hessian for every row (docs/derivations.md, "Body contacts")."""
        state, cases = rows.state, rows.cases
        if state.order < 2 or not cases:
            state = self._state(state.q, state.q_pin, state.frames, 2)
            cases = _evaluate_rows(state, rows.geometry, 2)[2]
        return _curvature_rows(state, len(rows.geometry), cases, np.asarray(nu, dtype=float))

    # ------------------------------------------------------------------ friction
    @property
    def n_tangents(self) -> int:
        """Tangent rows of a body contact with friction: 1 planar, 2 spatial."""
        return 1 if self.planar else 2

    def anchor(self, q_pin: FloatArray, k: int) -> BodyAnchor:
        """The :class:`BodyAnchor` of pair ``k`` at ``q_pin``: its witness points (hpp-fcl)
        as material points of its two bodies, and the tangents of its normal ``n`` there
        (every tangent; :meth:`independent_tangents` keeps those the other rows leave free).
        NaN where the pair has no distance (the solve then stops on it)."""
        d = self.active_distances(q_pin, [k])
        i, j = self._ends[k]
        oMg_a, oMg_b = self._geometry_data.oMg[i], self._geometry_data.oMg[j]
        pa = self._placements[i].act(oMg_a.actInv(d.point_a[k]))
        pb = self._placements[j].act(oMg_b.actInv(d.point_b[k]))
        n = np.asarray(d.normal[k], dtype=float)
        if self.planar:
            t = np.cross([0.0, 0.0, 1.0], n)
            world = [t / np.linalg.norm(t)]
        else:
            e = np.eye(3)[int(np.argmin(np.abs(n)))]
            t1 = np.cross(n, e)
            t1 /= np.linalg.norm(t1)
            world = [t1, np.cross(n, t1)]
        # the tangents in frame a: R_frame = R_geom R_placementᵀ
        R_a = self._placements[i].rotation @ oMg_a.rotation.T
        return BodyAnchor(
            int(k),
            (self._frames[i], self._frames[j]),
            _triple(pa),
            _triple(pb),
            tuple(_triple(R_a @ t) for t in world),
        )

    def anchor_rows(
        self, q: FloatArray, q_pin: FloatArray, anchors: Sequence[BodyAnchor]
    ) -> tuple[FloatArray, FloatArray, list[tuple[PairGeometry, KinematicState]]]:
        """The tangent rows ``h`` (r,) of the ``anchors`` at one configuration, their Jacobian
        (r, nv) and what :meth:`curvature` needs, anchor by anchor, tangent by tangent."""
        frames = list(dict.fromkeys(f for a in anchors for f in a.frames))
        state = self._state(q, q_pin, frames, 1)
        rows = [
            PairGeometry(self.pairs[a.pair], a.frames, model)
            for a in anchors
            for model in a.models()
        ]
        h, jac, _ = _evaluate_rows(state, [rows], 1)
        return h[0], jac[0], [(pg, state) for pg in rows]

    @staticmethod
    def independent_tangents(
        others: FloatArray, tangent_rows: FloatArray, anchor: BodyAnchor
    ) -> BodyAnchor:
        """``anchor`` with the tangents whose rows ``tangent_rows`` (one per tangent, as
        :meth:`anchor_rows` gives them) are independent of the rows ``others`` (m, ·) and of
        each other: the part of a row outside their span above :data:`TANGENT_INDEPENDENCE`
        of its length.

        ``others`` are the rows held that do not involve the actuator inputs (contacts,
        closures, gaps, the tangent rows kept): a tangent along which they already keep the
        contact from slipping, whatever the inputs do, has no row — its friction force is not
        determined by the statics of rigid bodies and is taken as zero (the frictionless
        equilibrium holds there). A tangent the inputs' rows are needed to imply keeps its
        row: the contact then locks those inputs (no equilibrium at other inputs while it
        sticks; docs/derivations.md, "Body contacts with friction")."""
        basis = _row_basis(others)
        keep = []
        for t, row in enumerate(tangent_rows):
            rest = row - basis.T @ (basis @ row)
            length = float(np.linalg.norm(row))
            size = float(np.linalg.norm(rest))
            if length > 0.0 and size > TANGENT_INDEPENDENCE * length:
                keep.append(t)
                basis = np.vstack([basis, rest / size])
        return anchor.with_tangents(keep)


@dataclass
class _CaseRows:
    """The rows of one gap case in a batch: where they are and their gap function's
    derivatives at the items (``N`` rows, ``k`` items)."""

    rows: NDArray[np.intp]  # (N,) configuration of each
    slots: NDArray[np.intp]  # (N,) its place among its configuration's rows
    models: list[GapModel]
    frames: NDArray[np.intp]  # (k, N) the frame each item is fixed in
    grad: FloatArray  # (N, k, 3)
    hess: FloatArray | None  # (N, 3k, 3k), order 2
    jac: FloatArray  # (N, 3k, nv), the items' Jacobians
    local: FloatArray | None = None  # (k, N, 3), the items in their frames (order 2)


@dataclass
class BodyRows:
    """The rows of the body pairs held, evaluated at one configuration or a batch
    (:meth:`BodyContacts.batch_rows`).

    Attributes:
        gap: ``g`` (…, k) [m], the leading axes the state's.
        jac: ``∂g/∂q`` (…, k, nv) [m per unit of each tangent coordinate].
        geometry: For each configuration, the gap models of its ``k`` rows (each on the
            closest pair of its group).
        state: The kinematics they were evaluated on.
    """

    gap: FloatArray
    jac: FloatArray
    geometry: list[list[PairGeometry]]
    state: KinematicState
    cases: list[_CaseRows] = field(default_factory=list, repr=False)


def _by_case(geoms: Sequence[Sequence[PairGeometry]]) -> dict[str, list[tuple[int, int]]]:
    """The entries ``(configuration, row)`` of each gap case, in order."""
    out: dict[str, list[tuple[int, int]]] = {}
    for b, row in enumerate(geoms):
        for r, pg in enumerate(row):
            out.setdefault(pg.model.case, []).append((b, r))
    return out


def _case_derivatives(
    case: str, models: Sequence[GapModel], x: Sequence[FloatArray], order: int
) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
    """:func:`gap_functions` (a rim case: :func:`_rim_gaps`) of ``N`` entries of one case
    (``x`` its items, ``(N, 3)`` each)."""
    radius = np.array([m.radius for m in models])
    if case not in _RIM_CASES:
        return gap_functions(case, x, radius, np.array([m.sign for m in models]), order)
    ring = np.array([m.ring for m in models])
    return _rim_gaps(case, x, radius, ring, np.array([m.angle for m in models]), order)


def _batch_axis(state: KinematicState, a: FloatArray) -> FloatArray:
    """``a`` of a state's frame with a leading batch axis (of one for a single state)."""
    return a if state.shape else a[None]


@dataclass
class _FramesRead:
    """The frames the rows of a batch read, gathered from its state once: rotations
    ``(F, B, 3, 3)``, positions ``(F, B, 3)``, (order ≥ 1) Jacobians ``(F, B, 6, nv)``, and
    each frame's place among them (``slot[frame]``)."""

    slot: NDArray[np.intp]
    rot: FloatArray
    pos: FloatArray
    jac: FloatArray | None

    @classmethod
    def of(
        cls, state: KinematicState, geoms: Sequence[Sequence[PairGeometry]], order: int
    ) -> _FramesRead:
        read = list(dict.fromkeys(f for row in geoms for pg in row for f in pg.frames))
        slot = np.zeros(max(read, default=0) + 1, dtype=np.intp)
        slot[read] = np.arange(len(read))

        def table(of: Any) -> FloatArray:
            return np.stack([_batch_axis(state, of(f)) for f in read]) if read else np.zeros(0)

        jac = table(state.jacobian) if order else None
        return cls(slot, table(state.rotation), table(state.position), jac)


def _case_items(
    read: _FramesRead,
    geoms: Sequence[Sequence[PairGeometry]],
    entries: list[tuple[int, int]],
    order: int = 1,
) -> tuple[
    list[GapModel], NDArray[np.intp], FloatArray, FloatArray | None, NDArray[np.intp], FloatArray
]:
    """The models of ``entries`` (one case, ``k`` items each), their configurations (N,), and
    their items' world values ``(k, N, 3)``, (``order ≥ 1``) Jacobians ``(k, N, 3, nv)``,
    frames ``(k, N)`` and coordinates in their frames ``(k, N, 3)``: ``x = o + R l`` and
    ``J_o − [R l]× J_ω`` of a point ``l`` fixed in a frame, ``R l`` and ``−[R l]× J_ω`` of a
    vector, every item of every entry at once (from the frames ``read``)."""
    pgs = [geoms[b][r] for b, r in entries]
    models = [pg.model for pg in pgs]
    rows = np.array([b for b, _ in entries], dtype=np.intp)
    frames = np.array([pg.item_frames for pg in pgs], dtype=np.intp).T  # (k, N)
    local = np.ascontiguousarray(np.array([pg.item_locals for pg in pgs]).swapaxes(0, 1))
    point = pgs[0].item_points  # (k,): which items are points (the same in a case)
    at = (read.slot[frames], rows)  # each item's frame among those read, and its configuration
    r = matvec(read.rot[at], local)  # (k, N, 3)
    x = r.copy()
    points = (at[0][point], rows)  # (the points' frames and configurations only)
    if point.any():
        x[point] += read.pos[points]
    if not order:
        return models, rows, x, None, frames, local
    assert read.jac is not None
    jac = read.jac[at]  # (k, N, 6, nv)
    jx = -cross_matrix(r) @ jac[..., 3:, :]  # ω × r
    if point.any():
        jx[point] += read.jac[points][..., :3, :]
    return models, rows, x, jx, frames, local


def _evaluate_rows(
    state: KinematicState,
    geoms: Sequence[Sequence[PairGeometry]],
    order: int,
    pad_to: int | None = None,
) -> tuple[FloatArray, FloatArray, list[_CaseRows]]:
    """Gaps ``(B, k)``, for ``order ≥ 1`` Jacobians ``(B, k, nv)`` and what the curvature
    needs (``order 2``: the gap function's second derivatives too) of the rows ``geoms[b]``
    at the configurations of ``state`` (one for a single state): ``∂g/∂q = Σ_i ∂φ/∂x_i J_i``,
    all rows of a case at once. ``k = pad_to`` (default: the most rows of a configuration);
    a configuration with fewer rows has zeros after its own."""
    most = max((len(row) for row in geoms), default=0)
    k = most if pad_to is None else pad_to
    if most > k:
        raise ValueError(f"body rows: a configuration holds {most} pairs, padded to {k}")
    gap = np.zeros((len(geoms), k))
    jac = np.zeros((len(geoms), k, state.nv) if order else (0,))
    cases = []
    by_case = _by_case(geoms)
    read = _FramesRead.of(state, geoms, order) if by_case else None
    for case, entries in by_case.items():
        assert read is not None
        models, rows, x, jx, frames, local = _case_items(read, geoms, entries, order)
        value, grad, hess = _case_derivatives(case, models, list(x), order)
        slots = np.array([r for _, r in entries], dtype=np.intp)
        gap[rows, slots] = value
        if order:
            assert grad is not None and jx is not None
            J = jx.swapaxes(0, 1).reshape(len(rows), -1, state.nv)  # (N, 3k, nv)
            jac[rows, slots] = (grad.reshape(len(rows), 1, -1) @ J)[:, 0]
            kept = local if order >= 2 else None
            cases.append(_CaseRows(rows, slots, models, frames, grad, hess, J, kept))
    return gap, jac, cases


def _curvature_rows(
    state: KinematicState, n_conf: int, cases: Sequence[_CaseRows], nu: FloatArray
) -> FloatArray:
    """``Σ_k ν_k ∇²g_k`` (…, nv, nv) at the ``n_conf`` configurations of an order-2 ``state``
    of the rows ``cases`` (:func:`_evaluate_rows` at order 2), ``nu`` (…, k) (see
    :meth:`BodyContacts.batch_curvature`)."""
    nv = state.nv
    weights = np.asarray(nu, dtype=float).reshape(n_conf, -1)
    out = np.zeros((n_conf, nv, nv))
    # the second-derivative terms of each frame, (local, weight, point) with a batch axis:
    # one per (case, item, row slot, point), where each configuration appears once
    terms: dict[int, list[tuple[FloatArray, FloatArray, bool]]] = {}
    for c in cases:
        w = weights[c.rows, c.slots]
        if not np.any(w):
            continue
        assert c.hess is not None
        J = c.jac
        first_term = w[:, None, None] * (J.swapaxes(-1, -2) @ c.hess @ J)
        if c.rows.size < 2 or bool(np.all(c.rows[1:] > c.rows[:-1])):  # each once
            out[c.rows] += first_term
        else:
            np.add.at(out, c.rows, first_term)
        wg = w[:, None, None] * c.grad  # (N, k, 3)
        slots = list(dict.fromkeys(c.slots.tolist()))
        held = w != 0.0
        in_slot = [held & (c.slots == s) for s in slots] if len(slots) > 1 else [held]
        for i, first in enumerate(c.models[0].items):
            frames = c.frames[i]
            each_frame = list(dict.fromkeys(frames.tolist()))
            for f in each_frame:
                on = frames == f if len(each_frame) > 1 else None
                for mask in in_slot:
                    sel = np.flatnonzero(mask if on is None else on & mask)
                    if not sel.size:
                        continue
                    local = np.zeros((n_conf, 3))
                    weight = np.zeros((n_conf, 3))
                    at = c.rows[sel]
                    local[at] = (
                        c.local[i, sel]
                        if c.local is not None
                        else [c.models[n].items[i].local for n in sel.tolist()]
                    )
                    weight[at] = wg[sel, i]
                    terms.setdefault(f, []).append((local, weight, first.point))
    for frame, each in terms.items():
        if not state.shape:
            each = [(local[0], weight[0], point) for local, weight, point in each]
        out += _batch_axis(state, state.weighted_second_derivative(frame, each))
    out = 0.5 * (out + out.swapaxes(-1, -2))
    return out if state.shape else out[0]


def _triple(v: FloatArray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _row_basis(rows: FloatArray) -> FloatArray:
    """An orthonormal basis (r, nv) of the span of ``rows`` (m, nv) (SVD, rank at 10⁻¹⁰)."""
    if not rows.shape[0]:
        return np.zeros((0, rows.shape[-1]))
    _, sv, vt = np.linalg.svd(rows, full_matrices=False)
    rank = int(np.sum(sv > 1e-10 * sv[0])) if sv[0] > 0.0 else 0
    return np.asarray(vt[:rank])


def gap_hessian(state: KinematicState, pg: PairGeometry) -> FloatArray:
    r"""``∇²g`` of an active pair at one configuration (an order-2 ``state``):
    ``Σ_ij J_iᵀ ∂²φ/∂x_i∂x_j J_j + Σ_i ∂φ/∂x_i · ∇²x_i`` (symmetrised; docs/derivations.md,
    "Body contacts"), the curvature of the batch (:meth:`BodyContacts.batch_curvature`) for
    one row of weight 1."""
    cases = _evaluate_rows(state, [[pg]], 2)[2]
    out = _curvature_rows(state, 1, cases, np.ones(1))
    return out if not state.shape else out[0]


__all__ = [
    "ADD_GAP",
    "BODY_MODES",
    "DROP_FORCE",
    "TOUCHING_MODES",
    "BodyAnchor",
    "BodyContacts",
    "BodyPair",
    "BodyRows",
    "ExcludedPair",
    "Feature",
    "GapModel",
    "check_bodies",
    "feature_of",
    "gap_function",
    "gap_functions",
    "gap_hessian",
    "gap_model",
]
