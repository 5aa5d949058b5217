"""The meshcat view: the scene, the static page, the server's lifetime, a real browser's pixels.

The browser test needs Debian's Chromium (``apt-get install -y chromium``); without it, it
fails and says so. No test may leave a meshcat server or a browser behind: every test checks
that no meshcat server child of this process is alive afterwards (and kills any it finds).
"""

from __future__ import annotations

import base64
import os
import re
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from browser import INSTALL_HINT, chromium_available, screenshot

import underact
from underact.errors import InvalidArgumentError
from underact.grasping import initial_grasp
from underact.manifold import ReachableMap, map_manifold
from underact.viz import meshcat_view as mv

SERVER_MODULE = b"meshcat.servers.zmqserver"


# ------------------------------------------------------------------------------ processes
def _children_running(marker: bytes) -> list[int]:
    """Pids of this process's live (not zombie) children whose command line has ``marker``."""
    me = os.getpid()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if fields[0] != "Z" and int(fields[1]) == me and marker in cmdline:
            found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f"/proc/{pid}/stat")
    try:
        return stat.read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


@pytest.fixture(autouse=True)
def no_server_left() -> Iterator[None]:
    """Fail a test that leaves a meshcat server running — after killing it."""
    before = set(_children_running(SERVER_MODULE))
    yield
    left = [p for p in _children_running(SERVER_MODULE) if p not in before]
    for pid in left:
        try:
            os.kill(pid, 9)
            os.waitpid(pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass
    assert not left, f"meshcat server processes left running: {left}"


# ------------------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def small_map() -> tuple[underact.Grasp, ReachableMap]:
    hand = underact.load_hand("ihy-pinch")
    grasp = underact.Grasp(
        hand, underact.parse_object("cylinder:diameter=20mm"), "rolling", bodies="ignore"
    )
    ig = initial_grasp(grasp)
    m = map_manifold(grasp, ig.equilibrium, step=0.002, alpha_range=(-0.01, 0.01))
    assert m.stable.sum() >= 5
    return grasp, m


@pytest.fixture(scope="module")
def page(
    small_map: tuple[underact.Grasp, ReachableMap], tmp_path_factory: pytest.TempPathFactory
) -> Path:
    grasp, m = small_map
    out = tmp_path_factory.mktemp("view") / "sub" / "map.html"
    written = mv.write_static_html(grasp, mv.map_configurations(m), out, reachable=m)
    assert written == out
    assert not _children_running(SERVER_MODULE), "write_static_html left its server running"
    return out


def _commands(html: str) -> list[dict[str, Any]]:
    """The meshcat commands embedded in a static page, decoded."""
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


# ------------------------------------------------------------------------------ pure parts
def test_friction_colours_run_blue_to_red() -> None:
    colors, lo, hi = mv.friction_colors([0.2, 0.7, 1.2, np.inf])
    assert (lo, hi) == (0.2, 1.2)
    np.testing.assert_allclose(colors[0], mv.LOW_COLOR)
    np.testing.assert_allclose(colors[2], mv.HIGH_COLOR)
    np.testing.assert_allclose(colors[1], 0.5 * (np.array(mv.LOW_COLOR) + mv.HIGH_COLOR))
    np.testing.assert_allclose(colors[3], mv.UNDEFINED_COLOR)
    same, _, _ = mv.friction_colors([0.3, 0.3])
    np.testing.assert_allclose(same[0], same[1])


def test_map_configurations_walk_the_grid(small_map: tuple[underact.Grasp, ReachableMap]) -> None:
    _, m = small_map
    qs = mv.map_configurations(m)
    stable = np.flatnonzero(m.stable)
    assert qs.shape == (stable.size, m.q.shape[1])
    # Every stable node exactly once.
    matched = sorted(int(stable[np.argmin(np.abs(m.q[stable] - q).sum(axis=1))]) for q in qs)
    assert matched == stable.tolist()
    capped = mv.map_configurations(m, max_frames=4)
    assert capped.shape[0] == 4
    np.testing.assert_array_equal(capped[0], qs[0])
    np.testing.assert_array_equal(capped[-1], qs[-1])


def test_bad_configurations_are_refused_before_any_server(
    small_map: tuple[underact.Grasp, ReachableMap], tmp_path: Path
) -> None:
    grasp, m = small_map
    with pytest.raises(InvalidArgumentError, match="nq="):
        mv.write_static_html(grasp, np.zeros((2, 3)), tmp_path / "x.html")
    with pytest.raises(InvalidArgumentError, match="not finite"):
        mv.write_static_html(grasp, np.full((1, grasp.nq), np.nan), tmp_path / "x.html")
    with pytest.raises(InvalidArgumentError, match="background"):
        mv.write_static_html(grasp, m.q[:1], tmp_path / "x.html", background="pink")
    assert not (tmp_path / "x.html").exists()


# ------------------------------------------------------------------------------ the page
def test_static_page_is_self_contained(page: Path) -> None:
    html = page.read_text(encoding="utf-8")
    assert page.stat().st_size > 500_000  # meshcat's viewer is inlined (about 850 kB)
    assert "MeshCat.Viewer" in html
    assert not re.search(r"<script[^>]+src\s*=\s*[\"']?(https?:)?//", html, re.I)
    assert not re.search(r"<link[^>]+href\s*=\s*[\"']?(https?:)?//", html, re.I)
    leftovers = [p.name for p in page.parent.iterdir() if p.name != page.name]
    assert not leftovers, f"temporary files left beside the page: {leftovers}"


def test_static_page_holds_the_scene(
    page: Path, small_map: tuple[underact.Grasp, ReachableMap]
) -> None:
    grasp, m = small_map
    cmds = _commands(page.read_text(encoding="utf-8"))
    by_path: dict[str, list[dict[str, Any]]] = {}
    for c in cmds:
        by_path.setdefault(c.get("path", ""), []).append(c)
    obj_path = f"/meshcat/{mv.HAND_NODE}/visuals/{mv.OBJECT_GEOMETRY}"
    (obj,) = [c for c in by_path[obj_path] if c["type"] == "set_object"]
    geometry = obj["object"]["geometries"][0]
    assert geometry["type"] == "CylinderGeometry"
    assert geometry["radiusTop"] == pytest.approx(grasp.obj.radius)
    assert geometry["height"] == pytest.approx(grasp.obj.length)
    assert obj["object"]["materials"][0]["color"] == 0xFF9E00  # OBJECT_COLOR
    # The hand's URDF visuals are all there.
    visuals = {p for p in by_path if p.startswith(f"/meshcat/{mv.HAND_NODE}/visuals/")}
    assert len(visuals) >= 2 + len(grasp.hand.geometry_model("visual").geometryObjects)
    # The map's points: one per stable node, coloured by friction.
    (points,) = [c for c in by_path[f"/meshcat/{mv.MAP_NODE}/points"] if c["type"] == "set_object"]
    attrs = points["object"]["geometries"][0]["data"]["attributes"]
    n = int(m.stable.sum())
    assert len(attrs["position"]["array"].data) == 3 * 4 * n
    colors = np.frombuffer(attrs["color"]["array"].data, dtype=np.float32).reshape(n, 3)
    np.testing.assert_allclose(colors, mv.friction_colors(m.friction[m.stable])[0], atol=1e-6)
    # White background, grid and axes hidden, camera looking down the palm z (meshcat's y).
    props = {(c["path"], c["property"]): c["value"] for c in cmds if c["type"] == "set_property"}
    assert props[("/Background", "top_color")] == [1.0, 1.0, 1.0]
    assert props[("/Background", "bottom_color")] == [1.0, 1.0, 1.0]
    assert props[("/Grid", "visible")] is False
    x, up, z = props[("/Cameras/default/rotated/<object>", "position")]
    assert up > 0.1 and abs(x) < 1e-9 and abs(z) < 1e-2 * up
    # One keyframe per configuration for the object.
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    track = next(t for t in clips[obj_path]["tracks"] if t["name"] == ".position")
    assert len(track["keys"]) == n


def test_view_draws_the_body_contacts_of_the_shown_configuration(tmp_path: Path) -> None:
    """Two free fingertips closed on each other (a 1 µm object, never touched): the page marks
    their body contact at the midpoint of its witness points; apart, it marks none."""
    from underact.grasping import free_hand_equilibrium

    grasp = underact.Grasp(
        underact.load_hand("ihy-pinch"), underact.parse_object("cylinder:diameter=0.001mm")
    )
    q = grasp.initial_guess()
    alpha = grasp.tendon_lengths(grasp.state(q, order=1)) - 1e-4
    eq = free_hand_equilibrium(grasp, alpha, q)
    assert not eq.problem.bodies and mv.body_contact_points(grasp, eq.q) == []
    for _ in range(12):
        if eq.problem.bodies:
            break
        alpha = alpha - 0.002
        eq = free_hand_equilibrium(grasp, alpha, eq.q)
    assert eq.problem.bodies
    ((label, point),) = mv.body_contact_points(grasp, eq.q)
    assert label == grasp.bodies.pairs[eq.problem.bodies[0]].label
    assert abs(point[0]) < 1e-6  # on the symmetry plane
    out = tmp_path / "touching.html"
    mv.write_static_html(grasp, eq.q[None, :], out)
    cmds = [c for c in _commands(out.read_text(encoding="utf-8")) if "body_contacts" in c["path"]]
    (shape,) = [c for c in cmds if c["type"] == "set_object"]
    assert shape["path"] == f"/meshcat/{mv.BODY_CONTACT_NODE}/{eq.problem.bodies[0]}"
    assert shape["object"]["geometries"][0]["type"] == "SphereGeometry"
    assert shape["object"]["materials"][0]["depthTest"] is False  # drawn over the fingers
    (placed,) = [c for c in cmds if c["type"] == "set_transform"]
    np.testing.assert_allclose(np.array(placed["matrix"]).reshape(4, 4).T[:3, 3], point, atol=1e-6)
    (shown,) = [c for c in cmds if c["type"] == "set_property"]
    assert (shown["property"], shown["value"]) == ("visible", True)


# ------------------------------------------------------------------ body contacts, frame by frame
#: The pinch's follow path that rolls the 25 mm object until the fingertips meet, squeezes on
#: a little and comes back: the fingertips touch in a few frames in the middle only.
MEETING_PATH = np.array([[0.0, 0.0], [0.0, -1.75], [0.0, 0.0]]) * 1e-3


def _meeting(bodies: str) -> tuple[underact.Grasp, Any]:
    from underact.manifold import follow

    grasp = underact.Grasp(
        underact.load_hand("ihy-pinch"),
        underact.parse_object("cylinder:diameter=25mm"),
        bodies=bodies,
    )
    root = initial_grasp(grasp, squeeze=0.0015).equilibrium
    return grasp, follow(grasp, root, MEETING_PATH, step=0.00025)


def _body_contact_commands(html: str) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The scene commands on the body-contact spheres, and their animation clips by path."""
    cmds = _commands(html)
    prefix = f"/meshcat/{mv.BODY_CONTACT_NODE}"
    scene = [c for c in cmds if c.get("path", "").startswith(prefix)]
    anims = [c for c in cmds if c["type"] == "set_animation"]
    clips = {
        a["path"]: {t["name"]: t for t in a["clip"]["tracks"]}
        for c in anims
        for a in c["animations"]
        if a["path"].startswith(prefix)
    }
    return scene, clips


def test_animation_shows_each_frames_body_contacts(tmp_path: Path) -> None:
    """Along the meeting path the fingertips' sphere is visible exactly in the frames where the
    pair touches (those the path's body events say), at that frame's contact point; it is
    hidden elsewhere, and hidden in the static scene (the first frame does not touch)."""
    grasp, tr = _meeting("contact")
    assert grasp.bodies is not None
    labels = [p.label for p in grasp.bodies.pairs]
    ((begins, _, pair),) = [e for e in tr.body_events if e[1] == "begins"]
    ((ends, _, same),) = [e for e in tr.body_events if e[1] == "ends"]
    assert same == pair and 0 < begins < ends < len(tr.q)
    touching = [begins <= k < ends for k in range(len(tr.q))]
    points = [mv.body_contact_points(grasp, q) for q in tr.q]
    assert [bool(p) for p in points] == touching  # the view's contacts are the solver's
    out = tmp_path / "meeting.html"
    mv.write_static_html(grasp, tr.q, out)
    scene, clips = _body_contact_commands(out.read_text(encoding="utf-8"))
    path = f"/meshcat/{mv.BODY_CONTACT_NODE}/{labels.index(pair)}"
    assert [c["path"] for c in scene if c["type"] == "set_object"] == [path]  # one sphere
    props = {c["property"]: c["value"] for c in scene if c["type"] == "set_property"}
    assert props == {"visible": False}
    tracks = clips[path]
    visible = tracks[".visible"]
    assert visible["type"] == "boolean"
    assert [k["time"] for k in visible["keys"]] == list(range(len(tr.q)))
    assert [k["value"] for k in visible["keys"]] == touching
    position = [np.array(k["value"]) for k in tracks[".position"]["keys"]]
    assert len(position) == len(tr.q)
    for k, found in enumerate(points):
        if found:
            ((label, point),) = found
            assert label == pair
            np.testing.assert_allclose(position[k], point, atol=1e-9)
        else:  # hidden where it was last (or will first be) seen: it does not glide
            seen = points[begins if k < begins else ends - 1]
            np.testing.assert_allclose(position[k], seen[0][1], atol=1e-9)


def test_long_animation_keeps_one_sphere_per_pair(tmp_path: Path) -> None:
    """300 frames going through the meeting twenty times: still one sphere, 300 keyframes."""
    grasp, tr = _meeting("contact")
    qs = np.tile(tr.q, (20, 1))
    out = tmp_path / "long.html"
    mv.write_static_html(grasp, qs, out, max_frames=None)
    scene, clips = _body_contact_commands(out.read_text(encoding="utf-8"))
    assert len([c for c in scene if c["type"] == "set_object"]) == 1
    ((track),) = [t[".visible"] for t in clips.values()]
    shown = [k["value"] for k in track["keys"]]
    assert len(shown) == qs.shape[0] and sum(shown) == 20 * sum(
        bool(mv.body_contact_points(grasp, q)) for q in tr.q
    )


def test_bodies_ignore_draws_no_body_contact(tmp_path: Path) -> None:
    """The same path with ``bodies="ignore"``: the fingertips pass through each other and the
    page has no body-contact sphere nor track."""
    grasp, tr = _meeting("ignore")
    assert grasp.bodies is None and len(tr.q) > 5
    out = tmp_path / "ignored.html"
    mv.write_static_html(grasp, tr.q, out)
    scene, clips = _body_contact_commands(out.read_text(encoding="utf-8"))
    assert scene == [] and clips == {}


@pytest.fixture(scope="module")
def contact_map() -> tuple[underact.Grasp, ReachableMap]:
    hand = underact.load_hand("ihy-pinch")
    grasp = underact.Grasp(hand, underact.parse_object("cylinder:diameter=20mm"), bodies="contact")
    root = initial_grasp(grasp, squeeze=0.0013).equilibrium
    m = map_manifold(grasp, root, step=0.001, alpha_range=(-0.003, 0.003), max_nodes=80)
    held = m.stable & (m.held_bodies > 0)
    assert held.any() and (m.stable & ~held).any()
    return grasp, m


def test_map_view_rings_the_nodes_that_hold_a_body_contact(
    contact_map: tuple[underact.Grasp, ReachableMap],
    small_map: tuple[underact.Grasp, ReachableMap],
    tmp_path: Path,
) -> None:
    """The map's nodes whose equilibrium holds a body contact (as the map figure circles them)
    get a larger magenta point just under their coloured one; the frames of those nodes show
    their body contact; a map with ``bodies="ignore"`` has no such points."""
    grasp, m = contact_map
    held = m.stable & (m.held_bodies > 0)
    for k in np.flatnonzero(held):
        assert mv.body_contact_points(grasp, m.q[k])  # what the map holds, the view draws
    out = tmp_path / "contact_map.html"
    mv.write_static_html(grasp, mv.map_configurations(m), out, reachable=m)
    cmds = _commands(out.read_text(encoding="utf-8"))
    by_path = {c["path"]: c for c in cmds if c["type"] == "set_object"}
    ring = by_path[f"/meshcat/{mv.MAP_BODY_CONTACT_NODE}"]["object"]["geometries"][0]
    points = by_path[f"/meshcat/{mv.MAP_NODE}/points"]["object"]["geometries"][0]
    pos = np.frombuffer(ring["data"]["attributes"]["position"]["array"].data, np.float32)
    every = np.frombuffer(points["data"]["attributes"]["position"]["array"].data, np.float32)
    pos, every = pos.reshape(-1, 3), every.reshape(-1, 3)
    assert pos.shape[0] == int(held.sum())
    np.testing.assert_allclose(pos[:, :2], m.object_pose()[held][:, :2], atol=1e-7)
    on_top = every[np.flatnonzero(held[m.stable])]
    np.testing.assert_allclose(pos[:, :2], on_top[:, :2], atol=1e-7)
    assert np.all(pos[:, 2] < on_top[:, 2])  # under them, seen from above
    colors = np.frombuffer(ring["data"]["attributes"]["color"]["array"].data, np.float32)
    np.testing.assert_allclose(colors.reshape(-1, 3), [[0xD0 / 255, 0.0, 0xD0 / 255]] * len(pos))
    _, clips = _body_contact_commands(out.read_text(encoding="utf-8"))
    assert clips  # the animation through the map's nodes shows their body contacts
    grasp_i, m_i = small_map
    plain = tmp_path / "plain.html"
    mv.write_static_html(grasp_i, m_i.q[:1], plain, reachable=m_i)
    paths = {c.get("path", "") for c in _commands(plain.read_text(encoding="utf-8"))}
    assert f"/meshcat/{mv.MAP_NODE}/points" in paths
    assert f"/meshcat/{mv.MAP_BODY_CONTACT_NODE}" not in paths


# ------------------------------------------------------------------------------ lifetime
def test_view_kills_its_server(small_map: tuple[underact.Grasp, ReachableMap]) -> None:
    grasp, m = small_map
    with mv.HandView(grasp, m.q[:1]) as view:
        assert view.server_proc is not None
        pid = view.server_proc.pid
        assert _alive(pid)
    assert view.closed and not _alive(pid)
    view.close()  # idempotent


def test_server_killed_when_building_fails(
    small_map: tuple[underact.Grasp, ReachableMap],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    grasp, m = small_map

    def broken(*args: object, **kwargs: object) -> None:
        assert _children_running(SERVER_MODULE), "the server should be up by now"
        raise RuntimeError("camera broke")

    monkeypatch.setattr(mv, "_set_camera", broken)
    with pytest.raises(RuntimeError, match="camera broke"):
        mv.write_static_html(grasp, m.q[:1], tmp_path / "broken.html")
    assert not _children_running(SERVER_MODULE)
    assert list(tmp_path.iterdir()) == []


def _listening_addresses(pid: int) -> list[str]:
    """Local addresses (``hex-ip:hex-port``) of the TCP sockets process ``pid`` listens on."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for table in ("tcp", "tcp6"):
        for line in Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]:
            f = line.split()
            if f[3] == "0A" and f[9] in inodes:  # LISTEN
                out.append(f[1])
    return out


def test_serve_binds_localhost_only(small_map: tuple[underact.Grasp, ReachableMap]) -> None:
    grasp, m = small_map
    live = mv.serve(grasp, mv.map_configurations(m, max_frames=5), reachable=m)
    try:
        with live as url:
            assert url.startswith("http://127.0.0.1:") and url == live.url
            proc = live.view.server_proc
            assert proc is not None
            addresses = _listening_addresses(proc.pid)
            assert len(addresses) >= 2  # ZeroMQ and the web server
            assert all(a.split(":")[0] == "0100007F" for a in addresses), addresses
            direct = urllib.request.build_opener(urllib.request.ProxyHandler({}))  # no proxy
            with direct.open(url, timeout=10) as reply:
                assert reply.status == 200
                assert b"main.min.js" in reply.read()
        assert live.closed and not _alive(proc.pid)
    finally:
        live.close()


# ------------------------------------------------------------------------------ a browser
def test_page_renders_in_headless_chromium(page: Path, tmp_path: Path) -> None:
    if not chromium_available():
        pytest.fail(
            f"headless Chromium is needed to check the meshcat page: run `{INSTALL_HINT}`",
            pytrace=False,
        )
    from PIL import Image

    png = screenshot(page, tmp_path / "map.png", size=(800, 600))
    rgb = np.asarray(Image.open(png).convert("RGB")).astype(int)
    assert rgb.shape == (600, 800, 3)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    white = float(((r > 245) & (g > 245) & (b > 245)).mean())
    assert 0.3 < white < 0.98, f"white fraction {white:.3f}: blank, or the scene fills the view"
    amber = int(((r > 200) & (g > 120) & (g < 190) & (b < 60)).sum())
    grey = int(((abs(r - g) < 15) & (abs(g - b) < 30) & (r > 60) & (r < 200)).sum())
    blue = int(((b > 200) & (r < 80) & (g < 110)).sum())
    red = int(((r > 200) & (g < 50) & (b < 50)).sum())
    counts = f"amber={amber} grey={grey} blue={blue} red={red} (see {png})"
    assert amber > 1000, f"the orange object is not visible: {counts}"
    assert grey > 10_000, f"the grey hand is not visible: {counts}"
    assert blue > 50 and red > 50, f"the map's low and high friction points: {counts}"
