r"""A meshcat view of a grasp: the hand, the object and, optionally, a reachable map.

The scene is built on a `meshcat <https://github.com/meshcat-dev/meshcat-python>`_ viewer
through Pinocchio's :class:`~pinocchio.visualize.MeshcatVisualizer`:

* the hand's URDF visual geometry (``HandModel.geometry_model("visual")``), placed by forward
  kinematics of ``Grasp.to_pinocchio(q)``;
* the object, added to that visual model as a geometry on the object's body frame
  (``underact_object``), so the same kinematics place it: a cylinder whose axis is the object
  frame's z (the palm normal for a planar hand) or a sphere, in :data:`OBJECT_COLOR`, with a
  dark radial bar that shows its rotation;
* the body contacts of every configuration shown (:func:`body_contact_points`): one magenta
  sphere per body pair that touches in any frame, at the midpoint of hpp-fcl's witness points,
  drawn over the hand's geometry (no depth test: a contact point lies inside the bodies' outline
  seen from the camera), shown in the frames where the pair touches and hidden in the others;
* optionally the object positions of a :class:`~underact.manifold.ReachableMap`'s stable
  nodes, as a point cloud coloured by the friction cost ``f`` (blue = lowest, red = highest;
  :func:`friction_colors`), joined by the map's grid edges; the nodes whose equilibrium holds
  a body contact (``ReachableMap.held_bodies``) are ringed in magenta, as in the map figure;
* an animation with one frame per configuration (at most ``max_frames``): the geometries'
  placements, and the body-contact spheres' positions and ``visible`` property.

Everything is in SI units (metres, radians), in the palm (world) frame. The scene is shifted so
that the grasp's centre is at the viewer's origin, around which meshcat's camera orbits; a
planar hand is seen from above, down the palm's z axis.

Two ways out: :func:`write_static_html` writes a self-contained page (about 1 MB, renders
offline) and :func:`serve` runs an interactive viewer on ``127.0.0.1``. Either way the meshcat
server is a subprocess of ours, bound to localhost and killed in a ``finally``
(:mod:`underact.viz.meshcat_server`); start a view from a thread that outlives it (e.g. the
main one).

``meshcat`` and ``pinocchio.visualize`` are imported only when a view is built.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from underact.errors import InvalidArgumentError
from underact.viz.meshcat_server import (
    ViewerError,
    connect,
    kill,
    start_server,
    timeouts_as_viewer_errors,
)

if TYPE_CHECKING:
    from underact.grasp import Grasp
    from underact.manifold import ReachableMap

FloatArray = NDArray[np.float64]

#: RGBA colour of the object (amber orange; no hand part uses it).
OBJECT_COLOR = (1.0, 0.62, 0.0, 1.0)
#: RGBA colour of the bar on the object that shows its rotation.
MARKER_COLOR = (0.15, 0.15, 0.15, 1.0)
#: RGB colours of the friction colour map at its low and high ends.
LOW_COLOR = (0.05, 0.25, 1.0)
HIGH_COLOR = (1.0, 0.08, 0.0)
#: RGB colour of a point whose friction cost is not finite.
UNDEFINED_COLOR = (0.5, 0.5, 0.5)
#: Default cap on the number of animation frames.
MAX_FRAMES = 400
#: Vertical field of view of meshcat's default camera [deg].
CAMERA_FOV_DEG = 75.0
#: Zoom of the camera (the view's field is about 28° instead of 75°).
CAMERA_ZOOM = 3.0

#: Scene-tree paths (relative to meshcat's root).
ROOT = "underact"
HAND_NODE = f"{ROOT}/hand"
#: Where the body contacts are drawn: one sphere per body pair touching in some frame, at
#: ``{BODY_CONTACT_NODE}/{k}`` for the pair ``grasp.bodies.pairs[k]``.
BODY_CONTACT_NODE = f"{ROOT}/body_contacts"
#: Colour of a body-contact marker (magenta, as the map figure's circles).
BODY_CONTACT_COLOR = 0xD000D0
#: Largest gap [m] drawn as a body contact (a held pair's gap is zero to the solver's tolerance).
BODY_CONTACT_GAP = 1e-6
MAP_NODE = f"{ROOT}/reachable"
#: The map's stable nodes that hold a body contact: magenta points under the coloured ones.
MAP_BODY_CONTACT_NODE = f"{MAP_NODE}/body_contacts"
#: Width of a held node's magenta point, relative to the map's points (the ring around them).
MAP_BODY_CONTACT_SCALE = 1.8
OBJECT_GEOMETRY = "underact_object"
MARKER_GEOMETRY = "underact_object_marker"


def friction_colors(
    friction: ArrayLike, *, lo: float | None = None, hi: float | None = None
) -> tuple[FloatArray, float, float]:
    """Colours of friction costs: linear from :data:`LOW_COLOR` (blue) to :data:`HIGH_COLOR`.

    Args:
        friction: Friction costs ``f`` (dimensionless), ``(N,)``.
        lo, hi: The costs mapped to the ends (default: the finite minimum and maximum).

    Returns:
        RGB colours in ``[0, 1]``, ``(N, 3)`` (:data:`UNDEFINED_COLOR` where ``f`` is not
        finite), and the ``lo`` and ``hi`` used (NaN when no cost is finite).
    """
    f = np.asarray(friction, dtype=float).reshape(-1)
    finite = np.isfinite(f)
    if lo is None:
        lo = float(f[finite].min()) if finite.any() else float("nan")
    if hi is None:
        hi = float(f[finite].max()) if finite.any() else float("nan")
    span = hi - lo
    t = np.clip((f - lo) / span, 0.0, 1.0) if span > 0 else np.full(f.shape, 0.5)
    t = np.where(finite, t, 0.0)
    colors = (1.0 - t)[:, None] * np.array(LOW_COLOR) + t[:, None] * np.array(HIGH_COLOR)
    colors[~finite] = UNDEFINED_COLOR
    return colors, float(lo), float(hi)


# ---------------------------------------------------------------------------------- ordering
def map_configurations(
    reachable: ReachableMap, *, max_frames: int | None = MAX_FRAMES
) -> FloatArray:
    """The stable nodes' configurations, in an order that makes a smooth animation.

    Nodes are visited row by row over the tendon-input grid, reversing direction on every
    other row (a boustrophedon), so that consecutive frames are grid neighbours where the map
    allows. At most ``max_frames`` are returned, evenly subsampled.

    Returns:
        Grasp configurations, ``(K, nq)``.
    """
    index = np.flatnonzero(reachable.stable)
    if index.size == 0:
        raise InvalidArgumentError("the map has no stable node to show")
    grid = reachable.grid[index]
    keys = np.zeros_like(grid)
    parity = np.zeros(grid.shape[0], dtype=np.int64)
    for axis in range(grid.shape[1]):
        keys[:, axis] = np.where(parity % 2 == 1, -grid[:, axis], grid[:, axis])
        parity = parity + keys[:, axis]
    order = index[np.lexsort(keys.T[::-1])]
    order = _subsample(order, max_frames)
    return np.asarray(reachable.q[order], dtype=float)


def _subsample(items: NDArray[Any], max_frames: int | None) -> NDArray[Any]:
    """At most ``max_frames`` of ``items``, evenly spaced, first and last kept."""
    if max_frames is None or len(items) <= max_frames:
        return items
    if max_frames < 1:
        raise InvalidArgumentError(f"max_frames {max_frames}: must be >= 1")
    pick = np.unique(np.round(np.linspace(0, len(items) - 1, max_frames)).astype(int))
    return items[pick]


# ---------------------------------------------------------------------------------- the view
class HandView:
    """A meshcat scene of a grasp in a sequence of configurations, on its own server.

    Args:
        grasp: The grasp (hand, object).
        qs: Grasp configurations, ``(K, nq)`` (one is enough: then nothing is animated). The
            scene shows ``qs[0]``; the animation steps through all of them.
        reachable: A map whose stable nodes' object positions are drawn, coloured by friction
            cost (it should be a map of the same hand and object).
        background: ``"white"`` (the default), ``"meshcat"`` (its blue gradient) or an RGB
            triple in ``[0, 1]``.
        fps: Animation frames per second (default: about 6 s for the whole animation, 2 to
            30 frames per second).
        max_frames: Cap on the number of animation frames (evenly subsampled beyond it).
        point_size: Size of the map's points [m] (default: from the object's size).

    Attributes:
        url: The viewer's web address (``http://127.0.0.1:PORT/static/``).
        server_proc: The meshcat server process (``None`` once closed).
        vis: The ``meshcat.Visualizer``.
        viz: The ``pinocchio.visualize.MeshcatVisualizer``.
        center: The scene point placed at the viewer's origin [m, palm frame].
        friction_range: The friction costs at the blue and red ends (``None`` without a map).

    The server is started by the constructor and killed by :meth:`close` (or on leaving a
    ``with`` block, or at interpreter exit); a constructor that fails kills it too.
    """

    def __init__(
        self,
        grasp: Grasp,
        qs: Sequence[ArrayLike] | ArrayLike,
        *,
        reachable: ReachableMap | None = None,
        background: str | Sequence[float] = "white",
        fps: float | None = None,
        max_frames: int | None = MAX_FRAMES,
        point_size: float | None = None,
    ) -> None:
        self.grasp = grasp
        self.qs = _check_configurations(grasp, qs)
        self.reachable = reachable
        self.friction_range: tuple[float, float] | None = None
        self.server_proc: subprocess.Popen[bytes] | None = None
        self.vis: Any = None
        self.viz: Any = None
        top, bottom = _background_colors(background)
        # Everything that can fail on the model's side (meshes, kinematics) comes first,
        # before there is a server to kill.
        scene = _prepare_scene(grasp, self.qs, reachable, max_frames)
        self.center: FloatArray = scene.center
        self.server_proc, zmq_url, self.url = start_server()
        atexit.register(self.close)
        try:
            self.vis = connect(zmq_url, self.url, self.server_proc)
            with timeouts_as_viewer_errors():
                _populate_scene(self, scene, top=top, bottom=bottom, fps=fps, point_size=point_size)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Kill the meshcat server (idempotent)."""
        if self.vis is not None:
            with contextlib.suppress(Exception):
                self.vis.window.zmq_socket.close(linger=0)
        proc, self.server_proc = self.server_proc, None
        kill(proc)
        with contextlib.suppress(Exception):
            atexit.unregister(self.close)

    @property
    def closed(self) -> bool:
        """Whether the server has been killed."""
        return self.server_proc is None

    def __enter__(self) -> HandView:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # ------------------------------------------------------------------ output
    def static_html(self) -> str:
        """The scene as a self-contained HTML page (meshcat's viewer inlined; no network)."""
        if self.closed:
            raise ViewerError("the view is closed")
        with timeouts_as_viewer_errors():
            return str(self.vis.static_html())


def _check_configurations(grasp: Grasp, qs: Sequence[ArrayLike] | ArrayLike) -> FloatArray:
    arr = np.asarray(qs, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] != grasp.nq:
        raise InvalidArgumentError(
            f"configurations: need an array (K, nq={grasp.nq}) with K >= 1, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(arr), axis=1))[0])
        raise InvalidArgumentError(f"configuration {bad} is not finite (NaN or inf)")
    return arr


def _background_colors(
    background: str | Sequence[float],
) -> tuple[list[float] | None, list[float] | None]:
    """Top and bottom background colours, RGB in ``[0, 1]`` (``None``: meshcat's gradient).

    meshcat 0.3.2's bundled viewer (``main.min.js``) multiplies them by 255; its unminified
    ``main.js`` and source map are older and take 0–255, which would wrap to near black.
    """
    if isinstance(background, str):
        if background == "white":
            return [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]
        if background == "meshcat":
            return None, None
        raise InvalidArgumentError(
            f"background {background!r}: allowed: white, meshcat, or an RGB triple in [0, 1]"
        )
    rgb = [float(c) for c in background]
    if len(rgb) != 3 or not all(0.0 <= c <= 1.0 for c in rgb):
        raise InvalidArgumentError(f"background {background!r}: an RGB triple in [0, 1]")
    return rgb, list(rgb)


# ---------------------------------------------------------------------------------- the scene
@dataclass
class _Scene:
    """What the scene needs from Pinocchio, computed before any server is started.

    Attributes:
        visual: The hand's visual geometry model, with the object's geometries added.
        placements: ``oMg`` of every geometry (4×4) in every animation frame.
        center: Centre of everything shown, over all frames [m, palm frame].
        half: Half-extents of that box [m].
        spatial: Whether the hand is spatial.
        contacts: The body contacts of every animation frame: body-pair index → contact
            point [m, palm frame] (:func:`body_contact_points`).
    """

    visual: Any
    placements: list[list[FloatArray]]
    center: FloatArray
    half: FloatArray
    spatial: bool
    contacts: list[dict[int, FloatArray]]


def _prepare_scene(
    grasp: Grasp, qs: FloatArray, reachable: ReachableMap | None, max_frames: int | None
) -> _Scene:
    """Visual model (hand + object) and the placements of its geometries in every frame."""
    import pinocchio as pin

    hand = grasp.hand
    model = hand.pin_model
    spatial = hand.motion != "planar"
    visual = hand.geometry_model("visual")
    opacity = 0.55 if (spatial and reachable is not None) else 1.0
    _add_object_geometry(visual, grasp, opacity)
    data, gdata = model.createData(), visual.createData()
    placements, contacts = [], []
    for k in _subsample(np.arange(qs.shape[0]), max_frames):
        pin.forwardKinematics(model, data, grasp.to_pinocchio(qs[k]))
        pin.updateGeometryPlacements(model, data, visual, gdata)
        placements.append([gdata.oMg[i].homogeneous.copy() for i in range(visual.ngeoms)])
        contacts.append(_touching(grasp, qs[k]))
    center, half = _bounds(visual, placements)
    return _Scene(visual, placements, center, half, spatial, contacts)


def _populate_scene(
    view: HandView,
    scene: _Scene,
    *,
    top: list[float] | None,
    bottom: list[float] | None,
    fps: float | None,
    point_size: float | None,
) -> None:
    """Fill ``view.vis``: hand and object, map points, animation, background, camera."""
    import pinocchio as pin
    from pinocchio.visualize import MeshcatVisualizer

    grasp, vis = view.grasp, view.vis
    viz = MeshcatVisualizer(grasp.hand.pin_model, pin.GeometryModel(), scene.visual)
    view.viz = viz
    with contextlib.redirect_stdout(io.StringIO()):
        viz.initViewer(viewer=vis)
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    if top is not None and bottom is not None:
        vis["/Background"].set_property("top_color", top)
        vis["/Background"].set_property("bottom_color", bottom)
    shift = np.eye(4)
    shift[:3, 3] = -scene.center
    vis[ROOT].set_transform(shift)
    _set_camera(vis, scene.half, scene.spatial)
    viz.loadViewerModel(rootNodeName=HAND_NODE)
    viz.display(grasp.to_pinocchio(view.qs[0]))
    markers = _add_body_contacts(vis, grasp, scene.contacts)
    if view.reachable is not None:
        view.friction_range = _add_reachable(vis, view.reachable, grasp, point_size)
    if len(scene.placements) > 1:
        _add_animation(vis, viz, scene, markers, fps)


def body_contact_points(grasp: Grasp, q: ArrayLike) -> list[tuple[str, FloatArray]]:
    """The body contacts at ``q`` (gap ≤ :data:`BODY_CONTACT_GAP`; of two bodies, the pair of
    their closest shapes), each with its contact point: the midpoint of hpp-fcl's witness
    points [m, palm frame]; none with ``bodies="ignore"``."""
    bodies = grasp.bodies
    if bodies is None:
        return []
    return [(bodies.pairs[k].label, p) for k, p in _touching(grasp, q).items()]


def _touching(grasp: Grasp, q: ArrayLike) -> dict[int, FloatArray]:
    """Index (in ``grasp.bodies.pairs``) → contact point [m, palm frame] of every body contact
    at ``q`` (two bodies touching: the pair of their closest shapes), in pair order (see
    :func:`body_contact_points`)."""
    bodies = grasp.bodies
    if bodies is None:
        return {}
    d = bodies.distances(grasp.to_pinocchio(np.asarray(q, dtype=float)))
    near = np.flatnonzero(d.gap <= BODY_CONTACT_GAP).tolist()
    # one contact per two bodies (their closest shapes: a seam of a box and its rounded tip
    # touches with both), as the equilibrium holds it
    closest = sorted(set(bodies.touching(near, d.gap)))
    return {k: 0.5 * (d.point_a[k] + d.point_b[k]) for k in closest}


def _contact_track(contacts: list[dict[int, FloatArray]], pair: int) -> list[FloatArray]:
    """Where the marker of body pair ``pair`` sits in every frame [m, palm frame]: its contact
    point where it touches, else the last one before (the first one after, before the first
    touch) — a hidden marker stays put instead of gliding between two contacts."""
    points: list[FloatArray | None] = [c.get(pair) for c in contacts]
    first = next(p for p in points if p is not None)
    out, last = [], first
    for p in points:
        last = p if p is not None else last
        out.append(last)
    return out


def _add_body_contacts(
    vis: Any, grasp: Grasp, contacts: list[dict[int, FloatArray]]
) -> dict[int, str]:
    """A magenta sphere for every body pair that touches in some frame of ``contacts``, placed
    and shown as in the first frame (hidden where the pair does not touch there); returns
    pair index → the sphere's scene path, for the animation."""
    import meshcat.geometry as mg

    radius = float(np.clip(0.12 * grasp.obj.radius, 5e-4, 2e-3))
    pairs = sorted({k for frame in contacts for k in frame})
    # A contact point lies on the bodies' surfaces, mostly hidden inside them (a planar hand's
    # lie on its mid-plane): drawn over everything, after the opaque geometry (three.js draws
    # transparent materials last) and without a depth test.
    material = mg.MeshLambertMaterial(
        color=BODY_CONTACT_COLOR, transparent=True, opacity=1.0, depthTest=False
    )
    markers = {}
    for k in pairs:
        path = f"{BODY_CONTACT_NODE}/{k}"
        node = vis[path]
        node.set_object(mg.Sphere(radius), material)
        placement = np.eye(4)
        placement[:3, 3] = _contact_track(contacts, k)[0]
        node.set_transform(placement)
        node.set_property("visible", k in contacts[0])
        markers[k] = path
    return markers


def _add_object_geometry(visual: Any, grasp: Grasp, opacity: float) -> None:
    """Add the object (and a bar showing its rotation) on the object's frame, in place."""
    import coal
    import pinocchio as pin

    hand, obj = grasp.hand, grasp.obj
    frame = hand.object_frame
    joint = hand.pin_model.frames[frame].parentJoint
    r = float(obj.radius)
    if obj.kind == "cylinder":
        length = float(obj.length) if obj.length > 0 else 2.0 * r
        body = coal.Cylinder(r, length)
        t = max(0.04 * r, 3e-4)
        bar = coal.Box(0.9 * r, 0.12 * r, t)
        bar_at = np.array([0.45 * r, 0.0, 0.5 * length + 0.25 * t])
    else:
        body = coal.Sphere(r)
        bar = coal.Box(1.1 * r, 0.15 * r, 0.15 * r)
        bar_at = np.array([0.55 * r, 0.0, 0.0])
    for name, geom, placement, color in (
        (OBJECT_GEOMETRY, body, pin.SE3.Identity(), OBJECT_COLOR),
        (MARKER_GEOMETRY, bar, pin.SE3(np.eye(3), bar_at), MARKER_COLOR),
    ):
        go = pin.GeometryObject(name, joint, frame, placement, geom)
        rgba = np.array(color, dtype=float)
        rgba[3] = opacity
        go.meshColor = rgba
        visual.addGeometryObject(go)


def _bounds(visual: Any, placements: list[list[FloatArray]]) -> tuple[FloatArray, FloatArray]:
    """Centre and half-extents [m] of the axis-aligned box around every geometry in every
    configuration shown (geometries' local bounding boxes, transformed)."""
    corners = []
    unit = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)
    local = []
    for go in visual.geometryObjects:
        try:
            geom = go.geometry
            geom.computeLocalAABB()
            lo = np.asarray(geom.aabb_local.min_, dtype=float) * go.meshScale
            hi = np.asarray(geom.aabb_local.max_, dtype=float) * go.meshScale
            ok = bool(np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)))
        except Exception:
            ok = False
        if not ok:
            lo = hi = np.zeros(3)
        local.append(lo + unit * (hi - lo))
    for frame in placements:
        for T, pts in zip(frame, local, strict=True):
            corners.append(pts @ T[:3, :3].T + T[:3, 3])
    pts = np.vstack(corners) if corners else np.zeros((1, 3))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return 0.5 * (lo + hi), np.maximum(0.5 * (hi - lo), 1e-3)


def _camera_direction(spatial: bool) -> FloatArray:
    """Unit vector from the scene centre towards the default camera (palm frame)."""
    if not spatial:
        return np.array([0.0, 0.0, 1.0])
    direction = np.array([1.0, -1.3, 0.8])
    return direction / np.linalg.norm(direction)


def _set_camera(vis: Any, half: FloatArray, spatial: bool) -> None:
    """Point meshcat's default camera at the origin (the scene centre), far enough to see the
    box of half-extents ``half`` [m]; from above (down the palm z) for a planar hand.

    The camera is :data:`CAMERA_ZOOM` times farther than meshcat's 75° field of view needs and
    zoomed by as much: a narrow view, with little perspective distortion of a flat hand.
    meshcat's camera sits in a frame rotated so that its y is the world's z: a world offset
    ``(x, y, z)`` is the camera position ``(x, z, -y)``; it orbits about the origin.
    """
    tan_half = np.tan(np.radians(CAMERA_FOV_DEG) / 2.0) / CAMERA_ZOOM
    aspect = 4.0 / 3.0  # the usual landscape window; the height is what limits
    if spatial:
        radius = float(np.linalg.norm(half))
        d = 1.1 * radius / np.sin(np.arctan(tan_half))
        offset = d * _camera_direction(spatial)
    else:
        d = 1.08 * max(half[1], half[0] / aspect) / tan_half + half[2]
        offset = np.array([0.0, -1e-3 * d, d])
    camera = vis["/Cameras/default/rotated/<object>"]
    camera.set_property("position", [float(offset[0]), float(offset[2]), float(-offset[1])])
    camera.set_property("zoom", float(CAMERA_ZOOM))


def _add_reachable(
    vis: Any, reachable: ReachableMap, grasp: Grasp, point_size: float | None
) -> tuple[float, float]:
    """The stable nodes' object positions as a point cloud coloured by friction cost, and the
    map's grid edges between them; returns the friction costs at the blue and red ends."""
    import meshcat.geometry as mg

    stable = reachable.stable
    pose = reachable.object_pose()
    n = pose.shape[0]
    pos = np.zeros((n, 3))
    if reachable.meta.get("motion", grasp.hand.motion) == "planar":
        pos[:, :2] = pose[:, :2]
        # Drawn just above the object's top face, so that they are seen from above.
        obj = grasp.obj
        top = 0.5 * (obj.length if obj.kind == "cylinder" and obj.length > 0 else 2 * obj.radius)
        pos[:, 2] = top + 1e-3
    else:
        pos[:, :] = pose[:, :3]
    colors, lo, hi = friction_colors(reachable.friction[stable])
    size = (
        point_size
        if point_size is not None
        else float(np.clip(0.25 * grasp.obj.radius, 1e-3, 4e-3))
    )
    # three.js draws a point ``size · (H/2) / depth`` pixels wide, whatever the field of view:
    # scale so that ``size`` is the point's width in metres.
    size /= np.tan(np.radians(CAMERA_FOV_DEG) / 2.0) / CAMERA_ZOOM
    vis[f"{MAP_NODE}/points"].set_object(
        mg.PointCloud(
            position=pos[stable].T.astype(np.float32),
            color=colors.T.astype(np.float32),
            size=float(size),
        )
    )
    held = stable & (reachable.held_bodies > 0)
    if held.any():
        # Larger magenta points just behind the coloured ones (seen from the default camera):
        # a magenta ring around each node that holds a body contact, as in the map figure.
        behind = _camera_direction(grasp.hand.motion != "planar") * -2e-4
        magenta = np.array([((BODY_CONTACT_COLOR >> s) & 0xFF) / 255.0 for s in (16, 8, 0)])
        vis[MAP_BODY_CONTACT_NODE].set_object(
            mg.PointCloud(
                position=(pos[held] + behind).T.astype(np.float32),
                color=np.tile(magenta, (int(held.sum()), 1)).T.astype(np.float32),
                size=float(MAP_BODY_CONTACT_SCALE * size),
            )
        )
    edges = reachable.edges()
    if edges.size:
        seg = pos[edges.reshape(-1)] - np.array([0.0, 0.0, 2e-4])
        vis[f"{MAP_NODE}/edges"].set_object(
            mg.LineSegments(
                mg.PointsGeometry(seg.T.astype(np.float32)),
                mg.LineBasicMaterial(color=0x8C8C8C),
            )
        )
    return lo, hi


def _add_animation(
    vis: Any, viz: Any, scene: _Scene, markers: dict[int, str], fps: float | None
) -> None:
    """One keyframe per configuration for every geometry that moves (not on the universe), and
    for every body-contact sphere of ``markers`` (pair index → scene path): its position and
    its ``visible`` property (a three.js boolean track, switching at the frame)."""
    import pinocchio as pin
    from meshcat.animation import Animation

    visual, placements, contacts = scene.visual, scene.placements, scene.contacts
    n = len(placements)
    rate = float(fps) if fps is not None else float(np.clip(n / 6.0, 2.0, 30.0))
    if not rate > 0:
        raise InvalidArgumentError(f"fps {fps}: must be > 0")
    anim = Animation(default_framerate=rate)
    moving = [
        (i, viz.getViewerNodeName(go, pin.GeometryType.VISUAL), np.asarray(go.meshScale))
        for i, go in enumerate(visual.geometryObjects)
        if go.parentJoint != 0
    ]
    tracks = {pair: _contact_track(contacts, pair) for pair in markers}
    for k, frame in enumerate(placements):
        at = anim.at_frame(vis, k)
        for i, name, scale in moving:
            T = frame[i].copy()
            T[:3, :3] = T[:3, :3] * scale  # meshcat scales as Pinocchio's visualizer does
            at[name].set_transform(T)
        for pair, path in markers.items():
            T = np.eye(4)
            T[:3, 3] = tracks[pair][k]
            at[path].set_transform(T)
            at[path].set_property("visible", "boolean", pair in contacts[k])
    vis.set_animation(anim, play=True, repetitions=1)


# ---------------------------------------------------------------------------------- outputs
def write_static_html(
    grasp: Grasp,
    qs: Sequence[ArrayLike] | ArrayLike,
    out: str | os.PathLike[str],
    *,
    reachable: ReachableMap | None = None,
    background: str | Sequence[float] = "white",
    **options: Any,
) -> Path:
    """Write a self-contained HTML page of the scene (renders offline, about 1 MB).

    Args:
        grasp, qs, reachable, background: As for :class:`HandView`.
        out: The page to write; written atomically (a temporary file, then renamed), its
            folder created if needed.
        **options: ``fps``, ``max_frames``, ``point_size`` of :class:`HandView`.

    Returns:
        The path written. The meshcat server used to build the page is killed in any case.
    """
    out = Path(out)
    view = HandView(grasp, qs, reachable=reachable, background=background, **options)
    try:
        html = view.static_html()
    finally:
        view.close()
    from underact.files import atomic_write_text

    return atomic_write_text(out, html)


class LiveView:
    """An interactive meshcat view being served on ``127.0.0.1``.

    Attributes:
        url: Its web address, e.g. ``http://127.0.0.1:7000/static/``.
        view: The :class:`HandView`.

    ``with serve(...) as url:`` gives the URL and kills the server on leaving the block;
    otherwise call :meth:`close`.
    """

    def __init__(self, view: HandView) -> None:
        self.view = view
        self.url = view.url

    def close(self) -> None:
        """Kill the server (idempotent)."""
        self.view.close()

    @property
    def closed(self) -> bool:
        """Whether the server has been killed."""
        return self.view.closed

    def __enter__(self) -> str:
        return self.url

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def serve(
    grasp: Grasp,
    qs: Sequence[ArrayLike] | ArrayLike,
    *,
    reachable: ReachableMap | None = None,
    background: str | Sequence[float] = "white",
    **options: Any,
) -> LiveView:
    """Serve the scene interactively on ``127.0.0.1`` (arguments as for :class:`HandView`).

    Returns:
        A :class:`LiveView`: its ``url`` to open in a browser, and ``close()``; as a context
        manager it yields the URL.
    """
    return LiveView(HandView(grasp, qs, reachable=reachable, background=background, **options))
