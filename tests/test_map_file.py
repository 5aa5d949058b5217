"""Map files (format version 2): self-contained, and validated when read.

A map carries the hand it was made from, so viewing or plotting it opens no path named inside
it; every damaged or hostile form is one ``MapFileError`` line, found before anything large is
inflated.
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import struct
import sys
import threading
import tracemalloc
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from lxml import etree

import underact
import underact.api
from underact.cli.main import main
from underact.description import NAMESPACE, load_hand_from_text, write_annotations
from underact.description import parse as parse_module
from underact.equilibrium import build_equilibrium, solve_equilibrium
from underact.errors import HandDescriptionError
from underact.grasping import initial_grasp
from underact.hands import HANDS_DIR, bundled_hands, example_robot_data_urdfs
from underact.manifold import MapFileError, ReachableMap, map_manifold
from underact.map_file import INFLATE_FLOOR, MAP_FORMAT_VERSION, MAX_META_BYTES

OBJECT = "cylinder:diameter=20mm"
STEP = 0.002
RANGE = (-0.006, 0.006)
# the bundled iHY geometry has its fingertips meet in this pinch: only the pads touch here
CLI_FAST = ["--object", OBJECT, "--step", "2mm", "--alpha-range=-6mm,6mm", "--bodies", "ignore"]
ARRAYS = (
    "alpha0",
    "grid",
    "q",
    "lam",
    "mu",
    "friction",
    "margin",
    "min_normal",
    "clearance",
    "body_contacts",
    "parent",
    "reason",
)

# Every Python-level open() while a test watches (sys.audit "open" events).
_OPENED: list[str] = []
_WATCHING = [False]


def _audit(event: str, args: tuple[Any, ...]) -> None:
    if _WATCHING[0] and event == "open" and args and isinstance(args[0], (str, bytes, Path)):
        _OPENED.append(os.fsdecode(args[0]))


sys.addaudithook(_audit)


@pytest.fixture
def opened() -> Iterator[list[str]]:
    """The paths opened during the test."""
    _OPENED.clear()
    _WATCHING[0] = True
    try:
        yield _OPENED
    finally:
        _WATCHING[0] = False


def make_map(hand: underact.HandModel) -> tuple[underact.Grasp, Any, ReachableMap]:
    grasp = underact.Grasp(hand, underact.parse_object(OBJECT), "rolling", bodies="ignore")
    ig = initial_grasp(grasp)
    return grasp, ig, map_manifold(grasp, ig.equilibrium, step=STEP, alpha_range=RANGE)


@pytest.fixture(scope="module")
def pinch() -> tuple[underact.Grasp, Any, ReachableMap]:
    return make_map(underact.load_hand("ihy-pinch"))


@pytest.fixture(scope="module")
def good(pinch: tuple[underact.Grasp, Any, ReachableMap], tmp_path_factory: Any) -> Path:
    return pinch[2].save(tmp_path_factory.mktemp("good") / "map.npz")


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------ raw archive helpers
def members(path: Path) -> dict[str, bytes]:
    """The archive's members (``name.npy`` → raw ``.npy`` bytes)."""
    with zipfile.ZipFile(path) as archive:
        return {info.filename: archive.read(info) for info in archive.infolist()}


def npy(array: Any, *, allow_pickle: bool = False) -> bytes:
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, np.asanyarray(array), allow_pickle=allow_pickle)
    return buffer.getvalue()


def array_of(data: bytes) -> Any:
    return np.lib.format.read_array(io.BytesIO(data), allow_pickle=False)


def text_npy(data: bytes) -> bytes:
    return npy(np.frombuffer(data, dtype=np.uint8))


def write_zip(path: Path, contents: dict[str, bytes], *, stored: tuple[str, ...] = ()) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in contents.items():
            method = zipfile.ZIP_STORED if name in stored else zipfile.ZIP_DEFLATED
            archive.writestr(name, data, compress_type=method)
    return path


def meta_of(contents: dict[str, bytes]) -> dict[str, Any]:
    meta: dict[str, Any] = json.loads(array_of(contents["meta.npy"]).tobytes())
    return meta


def with_meta(contents: dict[str, bytes], meta: Any) -> dict[str, bytes]:
    return {**contents, "meta.npy": text_npy(json.dumps(meta).encode())}


def with_array(contents: dict[str, bytes], name: str, change: Callable[[Any], Any]) -> dict:
    value = array_of(contents[f"{name}.npy"]).copy()
    return {**contents, f"{name}.npy": npy(change(value))}


def patch_directory(path: Path, name: str, offset: int, fmt: str, value: int) -> None:
    """Overwrite a field of ``name``'s central-directory entry (offsets of the zip spec)."""
    with zipfile.ZipFile(path) as archive:
        start = archive.start_dir
    data = bytearray(path.read_bytes())
    at = start
    while data[at : at + 4] == b"PK\x01\x02":
        n, m, k = struct.unpack("<3H", data[at + 28 : at + 34])
        if data[at + 46 : at + 46 + n].decode() == name:
            struct.pack_into(fmt, data, at + offset, value)
            path.write_bytes(bytes(data))
            return
        at += 46 + n + m + k
    raise AssertionError(f"{name} not in the directory")


# ------------------------------------------------------------------------ the round trip
def test_round_trip_keeps_every_array_the_meta_and_the_hand(
    pinch: tuple[underact.Grasp, Any, ReachableMap], good: Path
) -> None:
    grasp, _, m = pinch
    back = ReachableMap.load(good)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(m, name))
        assert getattr(back, name).dtype == getattr(m, name).dtype
    assert back.step == m.step and back.meta == m.meta and back.summary() == m.summary()
    assert back.hand_text == m.hand_text and back.source == str(good)
    assert m.hand_text is not None and m.hand_text.urdf_xml == grasp.hand.description.urdf_xml
    assert m.meta["nq"] == grasp.nq and m.meta["contact_rows"] == grasp.n_contact_rows
    raw = members(good)
    assert sorted(raw) == sorted(
        f"{n}.npy" for n in (*ARRAYS, "step", "meta", "hand_urdf", "hand_annotations")
    )
    assert array_of(raw["hand_urdf.npy"]).tobytes() == grasp.hand.description.urdf_xml
    assert meta_of(raw)["version"] == MAP_FORMAT_VERSION == 2
    # saved again, it reads back the same
    again = ReachableMap.load(back.save(good.parent / "again.npz"))
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(again, name), getattr(m, name))


def test_the_rebuilt_grasp_gives_the_same_equilibria(
    pinch: tuple[underact.Grasp, Any, ReachableMap], good: Path
) -> None:
    grasp, ig, m = pinch
    rebuilt = ReachableMap.load(good).grasp()
    assert rebuilt.labels == grasp.labels and rebuilt.nq == grasp.nq
    assert [c.pad.name for c in rebuilt.contacts] == [c.pad.name for c in grasp.contacts]
    assert rebuilt.hand.description.dropped_geometry == ()
    root = initial_grasp(rebuilt).equilibrium
    np.testing.assert_allclose(root.q, ig.equilibrium.q, atol=1e-12)
    np.testing.assert_array_equal(root.problem.alpha, m.alpha0)
    for k in np.flatnonzero(m.stable)[1:5]:
        eq = solve_equilibrium(build_equilibrium(rebuilt, m.alpha[k], guess=root.q))
        assert eq.converged
        np.testing.assert_allclose(eq.q, m.q[k], atol=1e-9)


def plain_urdf_and_sidecar(name: str) -> tuple[bytes, bytes]:
    """A bundled hand as a URDF without annotations plus a sidecar holding them."""
    description = underact.load_hand(name).description
    robot = etree.fromstring(description.urdf_xml)
    for element in list(robot.iter(etree.Element)):
        parent = element.getparent()
        outer = parent is not None and etree.QName(parent).namespace != NAMESPACE
        if etree.QName(element).namespace == NAMESPACE and outer:
            parent.remove(element)  # type: ignore[union-attr]
    etree.cleanup_namespaces(robot)
    return etree.tostring(robot), write_annotations(description)


def test_a_map_whose_hand_files_are_gone_still_views_and_plots(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], opened: list[str]
) -> None:
    folder = tmp_path / "hand"
    folder.mkdir()
    urdf, sidecar = plain_urdf_and_sidecar("ihy-pinch")
    (folder / "hand.urdf").write_bytes(urdf)
    (folder / "hand.annotations.xml").write_bytes(sidecar)
    out = tmp_path / "m.npz"
    hand = [str(folder / "hand.urdf"), "--annotations", str(folder / "hand.annotations.xml")]
    code, _, err = run(capsys, "map", *hand, *CLI_FAST, "--out", str(out))
    assert code == 0, err
    shutil.rmtree(folder)
    opened.clear()
    reachable = ReachableMap.load(out)
    assert reachable.hand_text is not None and reachable.hand_text.annotations_xml == sidecar
    assert reachable.meta["hand_file"] == str(folder / "hand.urdf")  # kept as information
    description = reachable.grasp().hand.description
    assert description.annotated and description.annotations_xml == sidecar
    code, _, err = run(capsys, "plot", str(out), "--out", str(tmp_path / "m.png"))
    assert code == 0, err
    code, _, err = run(capsys, "view", str(out), "--html", str(tmp_path / "m.html"))
    assert code == 0, err
    assert (tmp_path / "m.png").stat().st_size > 1000 and (tmp_path / "m.html").is_file()
    assert not [p for p in opened if p.startswith(str(folder))]


def test_a_map_of_a_xacro_hand_needs_no_xacro(tmp_path: Path) -> None:
    pytest.importorskip("xacrodoc")
    folder = tmp_path / "hand"
    folder.mkdir()
    for name in ("ihy-pinch.urdf.xacro", "ihy_finger.xacro"):
        shutil.copy(HANDS_DIR / "ihy" / name, folder / name)
    hand = underact.load_hand(folder / "ihy-pinch.urdf.xacro")
    grasp, _, m = make_map(hand)
    path = m.save(tmp_path / "m.npz")
    shutil.rmtree(folder)
    back = ReachableMap.load(path)
    assert back.hand_text is not None and b"xacro:" not in back.hand_text.urdf_xml
    assert back.grasp().labels == grasp.labels


# --------------------------------------------------------------- nothing named is opened
def test_paths_named_in_the_meta_are_never_opened(
    pinch: tuple[underact.Grasp, Any, ReachableMap],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    opened: list[str],
) -> None:
    marker = tmp_path / "marker"
    evil = tmp_path / "evil.urdf.xacro"
    evil.write_text(
        '<robot name="evil" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        f"<xacro:property name=\"x\" value=\"${{open('{marker}', 'w').write('ran')}}\"/>"
        "<link name='${x}'/></robot>"
    )
    _, _, m = pinch
    hostile = replace(m, meta={**m.meta, "hand_file": str(evil), "annotations_file": "/etc/passwd"})
    path = hostile.save(tmp_path / "hostile.npz")

    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError(f"a hand file was loaded: {args}")

    for module in (parse_module, underact.api, underact.description):
        monkeypatch.setattr(module, "load_hand", refuse)
    monkeypatch.setattr(underact, "load_hand", refuse)
    opened.clear()
    back = ReachableMap.load(path)
    assert back.meta["hand_file"] == str(evil)
    assert back.grasp().labels == m.meta["coordinates"]
    code, _, err = run(capsys, "plot", str(path), "--out", str(tmp_path / "p.png"))
    assert code == 0, err
    assert not marker.exists()
    assert str(evil) not in opened and "/etc/passwd" not in opened


def test_meshes_are_found_only_in_trusted_folders(tmp_path: Path) -> None:
    urdfs = example_robot_data_urdfs()
    if "allegro_right_hand" not in urdfs:
        pytest.skip("example-robot-data has no allegro_right_hand")
    description = underact.load_hand(urdfs["allegro_right_hand"]).description
    text = load_hand_from_text(description.urdf_xml, name="allegro")
    assert text.dropped_geometry == () and text.urdf_xml == description.urdf_xml
    mesh = b"package://example-robot-data/robots/allegro_hand_description/meshes/"
    secret = tmp_path / "secret.stl"
    secret.write_bytes(b"solid secret\nendsolid secret\n")
    hostile = description.urdf_xml
    for target in (
        b"/etc/passwd",
        b"file://" + str(secret).encode(),
        b"package://example-robot-data/../../../../../../../../" + str(secret).encode(),
        os.path.relpath(secret, HANDS_DIR).encode(),
    ):
        first = hostile.index(b'filename="' + mesh) + len(b'filename="')
        end = hostile.index(b'"', first)
        hostile = hostile[:first] + target + hostile[end:]
    hostile = hostile.replace(
        b"</robot>", b'<material name="m"><texture filename="/etc/passwd"/></material></robot>'
    )
    loaded = load_hand_from_text(hostile, name="hostile")
    assert len(loaded.dropped_geometry) == 4 and b"texture" not in loaded.urdf_xml
    assert "'/etc/passwd'" in loaded.dropped_geometry[0]
    trusted = [os.path.realpath(p) for p in loaded.package_dirs]
    assert set(loaded.package_dirs) <= {HANDS_DIR, *description.package_dirs}
    visual = underact.HandModel(loaded).geometry_model("visual")
    paths = [os.path.realpath(g.meshPath) for g in visual.geometryObjects if g.meshPath]
    assert paths and all(any(p.startswith(t + os.sep) for t in trusted) for p in paths)
    assert visual.ngeoms == underact.HandModel(description).geometry_model("visual").ngeoms - 4


def test_the_view_says_which_meshes_it_leaves_out(
    pinch: tuple[underact.Grasp, Any, ReachableMap],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    _, _, m = pinch
    assert m.hand_text is not None
    urdf = m.hand_text.urdf_xml.replace(
        b"</link>",
        b'<visual><geometry><mesh filename="/etc/passwd"/></geometry></visual></link>',
        1,
    )
    path = replace(m, hand_text=replace(m.hand_text, urdf_xml=urdf)).save(tmp_path / "m.npz")
    code, _, err = run(capsys, "view", str(path), "--html", str(tmp_path / "m.html"))
    assert code == 0, err
    assert err.count("\n") == 1 and "not drawn" in err and "'/etc/passwd'" in err


# ---------------------------------------------------------------------- load_hand_from_text
@pytest.mark.parametrize(  # MJCF hands: tests/test_mjcf.py
    "name", sorted(n for n, h in bundled_hands().items() if h.path.suffix == ".urdf")
)
def test_load_hand_from_text_gives_load_hand_s_description(name: str) -> None:
    from_file = underact.load_hand(name).description
    from_text = load_hand_from_text(from_file.urdf_xml, name="text")
    assert write_annotations(from_text) == write_annotations(from_file)
    assert from_text.joints == tuple(
        replace(j, source=replace(j.source, file="text")) for j in from_file.joints
    )
    assert (from_text.name, from_text.motion, from_text.links) == (
        from_file.name,
        from_file.motion,
        from_file.links,
    )


def test_load_hand_from_text_validates_as_load_hand(tmp_path: Path) -> None:
    urdf, sidecar = plain_urdf_and_sidecar("ihy-pinch-simple")
    broken = sidecar.replace(b'stiffness="', b'stiffness="-', 1).replace(
        b'radius="', b'radius="x', 1
    )
    (tmp_path / "h.urdf").write_bytes(urdf)
    (tmp_path / "a.xml").write_bytes(broken)
    with pytest.raises(HandDescriptionError) as from_file:
        underact.load_hand(tmp_path / "h.urdf", annotations=tmp_path / "a.xml")
    with pytest.raises(HandDescriptionError) as from_text:
        load_hand_from_text(urdf, annotations_xml=broken, name="u", annotations_name="a")
    expected = [(p.line, p.element, p.message) for p in from_file.value.problems]
    assert len(expected) >= 2
    assert [(p.line, p.element, p.message) for p in from_text.value.problems] == expected
    assert {p.file for p in from_text.value.problems} == {"a"}
    good = load_hand_from_text(urdf, annotations_xml=sidecar, name="u")
    assert good.annotations_xml == sidecar and good.annotation_path == Path("u (annotations)")


# ------------------------------------------------------------------- damaged and hostile
def _bomb(tmp: Path, contents: dict[str, bytes]) -> Path:
    """A real zip bomb: ``q.npy`` inflates to 128 MiB of zeros from about 128 kB."""
    path = tmp / "bomb.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in contents.items():
            if name != "q.npy":
                archive.writestr(name, data)
        rows = (128 << 20) // (8 * 13)
        header = io.BytesIO()
        np.lib.format.write_array_header_1_0(
            header, {"descr": "<f8", "fortran_order": False, "shape": (rows, 13)}
        )
        with archive.open("q.npy", "w") as member:
            member.write(header.getvalue())
            zeros = bytes(1 << 20)
            for _ in range(128):
                member.write(zeros)
    return path


def _declared(tmp: Path, contents: dict[str, bytes], size: int) -> Path:
    """``q.npy`` declares ``size`` bytes once inflated (its data is the real, small one)."""
    path = write_zip(tmp / "declared.npz", contents)
    patch_directory(path, "q.npy", 24, "<L", size)
    return path


def _consistent_bomb(tmp: Path, contents: dict[str, bytes]) -> Path:
    """Every node array declares 5,000,000 nodes, headers and sizes consistent (the data is the
    real, short one): only the inflation budget stops it before 700 MB are allocated."""
    n = 5_000_000
    rows = {}
    new = dict(contents)
    for name in ("grid", "q", "lam", "mu", "friction", "margin", "min_normal", "clearance"):
        name = f"{name}.npy"
        a = array_of(contents[name])
        header = io.BytesIO()
        np.lib.format.write_array_header_1_0(
            header, {"descr": a.dtype.str, "fortran_order": False, "shape": (n, *a.shape[1:])}
        )
        new[name] = header.getvalue() + a.tobytes()
        rows[name] = len(header.getvalue()) + n * a[0].nbytes
    for name in ("parent.npy", "reason.npy"):
        a = array_of(contents[name])
        header = io.BytesIO()
        np.lib.format.write_array_header_1_0(
            header, {"descr": a.dtype.str, "fortran_order": False, "shape": (n,)}
        )
        new[name] = header.getvalue() + a.tobytes()
        rows[name] = len(header.getvalue()) + n * a.itemsize
    path = write_zip(tmp / "consistent.npz", new)
    for name, size in rows.items():
        patch_directory(path, name, 24, "<L", size)
    return path


def _bad_crc(tmp: Path, contents: dict[str, bytes]) -> Path:
    path = write_zip(tmp / "crc.npz", contents, stored=("q.npy",))
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo("q.npy")
    data = bytearray(path.read_bytes())
    data[info.header_offset + 30 + len("q.npy") + len(info.extra) + 200] ^= 0xFF
    path.write_bytes(bytes(data))
    return path


def _flag(tmp: Path, contents: dict[str, bytes]) -> Path:
    path = write_zip(tmp / "encrypted.npz", contents)
    patch_directory(path, "q.npy", 8, "<H", 1)
    return path


def _meta_change(change: Callable[[dict[str, Any]], Any]) -> Callable[..., Path]:
    def build(tmp: Path, contents: dict[str, bytes]) -> Path:
        meta = meta_of(contents)
        result = change(meta)
        return write_zip(tmp / "m.npz", with_meta(contents, meta if result is None else result))

    return build


def _array_change(name: str, change: Callable[[Any], Any]) -> Callable[..., Path]:
    def build(tmp: Path, contents: dict[str, bytes]) -> Path:
        return write_zip(tmp / "m.npz", with_array(contents, name, change))

    return build


def _members_change(change: Callable[[dict[str, bytes]], dict[str, bytes]]) -> Callable:
    def build(tmp: Path, contents: dict[str, bytes]) -> Path:
        return write_zip(tmp / "m.npz", change(dict(contents)))

    return build


def _raw(data: Callable[[bytes], bytes]) -> Callable[..., Path]:
    def build(tmp: Path, contents: dict[str, bytes]) -> Path:
        path = tmp / "raw.npz"
        path.write_bytes(data(write_zip(tmp / "source.npz", contents).read_bytes()))
        return path

    return build


def _set(d: dict[str, Any], dotted: str, value: Any) -> None:
    *path, last = dotted.split(".")
    for key in path:
        d = d[key]
    d[last] = value


def _delete(d: dict[str, Any], dotted: str) -> None:
    *path, last = dotted.split(".")
    for key in path:
        d = d[key]
    del d[last]


def _set_value(name: str, index: Any, value: Any) -> Callable[..., Path]:
    def change(a: Any) -> Any:
        a[index] = value
        return a

    return _array_change(name, change)


def _npy_bytes() -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, np.zeros((4, 4)))
    return buffer.getvalue()


def _remove(name: str) -> Callable[[dict[str, bytes]], dict[str, bytes]]:
    def change(c: dict[str, bytes]) -> dict[str, bytes]:
        del c[name]
        return c

    return change


def _add(name: str, data: bytes) -> Callable[[dict[str, bytes]], dict[str, bytes]]:
    return lambda c: {**c, name: data}


def _repeat_leaf(contents: dict[str, bytes]) -> dict[str, bytes]:
    """The last node (a leaf) moved onto another grid neighbour of its parent."""
    parent = int(array_of(contents["parent.npy"])[-1])
    grid = array_of(contents["grid.npy"]).copy()
    steps = np.abs(grid - grid[parent]).sum(axis=1)
    grid[-1] = grid[next(i for i in range(len(grid) - 1) if steps[i] == 1)]
    return {**contents, "grid.npy": npy(grid)}


def _add_q(data: bytes) -> Callable[[dict[str, bytes]], dict[str, bytes]]:
    return lambda c: {**c, "q.npy": data}


def _npy_header(text: bytes) -> bytes:
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(text) + 1) + text + b"\n"


def _with_reason(r: Any) -> Any:
    r[1] = 200
    return r


def _hand(data: bytes) -> Callable[[dict[str, bytes]], dict[str, bytes]]:
    return lambda c: {**c, "hand_urdf.npy": text_npy(data)}


DAMAGED: list[tuple[str, Callable[..., Path], str]] = [
    ("empty", _raw(lambda b: b""), "is empty (0 bytes)"),
    ("truncated", _raw(lambda b: b[: len(b) // 2]), "not a zip archive"),
    ("truncated end", _raw(lambda b: b[:-5]), "not a zip archive"),
    ("renamed npy", _raw(lambda b: _npy_bytes()), "not a zip archive"),
    ("text", _raw(lambda b: b"hello, I am a map\n"), "not a zip archive"),
    ("meta a list", _meta_change(lambda m: [m]), "is a JSON list; allowed: a JSON object"),
    ("meta a number", _meta_change(lambda m: 3), "is a JSON int; allowed: a JSON object"),
    (
        "meta not JSON",
        _members_change(lambda c: {**c, "meta.npy": text_npy(b"{'a': 1")}),
        "is not JSON text",
    ),
    (
        "meta nested deep",
        _members_change(lambda c: {**c, "meta.npy": text_npy(b"[" * 200_000)}),
        "is not JSON text",
    ),
    (
        "meta too big",
        _meta_change(lambda m: {**m, "padding": "x" * (MAX_META_BYTES + 1)}),
        f"allowed: ({MAX_META_BYTES:,} bytes or fewer,)",
    ),
    ("no format", _meta_change(lambda m: _delete(m, "format")), "is not an underact map"),
    ("version 3", _meta_change(lambda m: _set(m, "version", 3)), "has format version 3"),
    ("missing motion", _meta_change(lambda m: _delete(m, "motion")), "no key 'motion'"),
    (
        "missing step",
        _meta_change(lambda m: _delete(m, "settings.step")),
        "no key 'settings.step'",
    ),
    (
        "tendons a string",
        _meta_change(lambda m: _set(m, "tendons", "f1_tendon")),
        "meta 'tendons' is 'f1_tendon'; allowed: a list of 1 to",
    ),
    (
        "tendons repeated",
        _meta_change(lambda m: _set(m, "tendons", ["a", "a"])),
        "names 'a' twice",
    ),
    (
        "negative step",
        _meta_change(lambda m: _set(m, "settings.step", -0.002)),
        "meta 'settings.step' is -0.002; allowed: a number > 0 and ≤ 1 m",
    ),
    (
        "seconds a bool",
        _meta_change(lambda m: _set(m, "seconds", True)),
        "meta 'seconds' is True; allowed: a number ≥ 0",
    ),
    (
        "object a cube",
        _meta_change(lambda m: _set(m, "object.kind", "cube")),
        "meta 'object.kind' is 'cube'; allowed: cylinder, sphere",
    ),
    (
        "radius NaN",
        _meta_change(lambda m: _set(m, "object.radius", float("nan"))),
        "meta 'object.radius' is nan; allowed: a number > 0",
    ),
    ("no contacts", _meta_change(lambda m: _set(m, "contacts", [])), "meta 'contacts' is"),
    (
        "contact a string",
        _meta_change(lambda m: _set(m, "contacts", ["f1_pad"])),
        "meta 'contacts[0]' is 'f1_pad'; allowed: a JSON object",
    ),
    (
        "motion wrong",
        _meta_change(lambda m: _set(m, "motion", "wobbly")),
        "allowed: planar, spatial",
    ),
    (
        "unknown reason",
        _meta_change(lambda m: _set(m, "reasons", [*m["reasons"], "rm -rf"])),
        "meta 'reasons' holds 'rm -rf'",
    ),
    (
        "alpha range without 0",
        _meta_change(lambda m: _set(m, "settings.alpha_range", [0.001, 0.002])),
        "meta 'settings.alpha_range[0]' is 0.001; allowed: a number ≥ -1 and ≤ 0 m",
    ),
    (
        "nq wrong",
        _meta_change(lambda m: _set(m, "nq", m["nq"] + 1)),
        "member 'q.npy' has shape (18, 13); allowed: (N=18, Q=14)",
    ),
    (
        "nq too small",
        _meta_change(lambda m: _set(m, "nq", m["nq"] - 1)),
        "meta 'nq' is 12; allowed: an integer 13 to 27",
    ),
    ("q missing", _members_change(_remove("q.npy")), "has no member 'q.npy'"),
    ("meta missing", _members_change(_remove("meta.npy")), "has no member 'meta.npy'"),
    ("hand missing", _members_change(_remove("hand_urdf.npy")), "has no member 'hand_urdf.npy'"),
    (
        "extra member",
        _members_change(_add("evil.npy", npy(np.zeros(3)))),
        "unexpected member 'evil.npy'",
    ),
    ("a script", _members_change(_add("run.sh", b"rm -rf ~")), "'run.sh' is not a .npy array"),
    (
        "too many members",
        _members_change(lambda c: {**c, **{f"x{i}.npy": b"" for i in range(40)}}),
        "declares 56 members",
    ),
    (
        "q a column short",
        _array_change("q", lambda a: a[:, :-1]),
        "member 'q.npy' has shape (18, 12); allowed: (N=18, Q=13)",
    ),
    ("mu a row short", _array_change("mu", lambda a: a[:-1]), "member 'mu.npy' has shape (17, 2)"),
    ("grid flat", _array_change("grid", lambda a: a[:, 0]), "member 'grid.npy' has shape (18,)"),
    (
        "object dtype",
        _members_change(lambda c: {**c, "q.npy": npy(np.array([None] * 18), allow_pickle=True)}),
        "holds Python objects (dtype '|O')",
    ),
    (
        "grid of floats",
        _array_change("grid", lambda a: a.astype(float)),
        "'grid.npy' has dtype '<f8'; allowed: '<i8' (int64)",
    ),
    (
        "big-endian q",
        _array_change("q", lambda a: a.astype(">f8")),
        "'q.npy' has dtype '>f8'; allowed: '<f8' (float64)",
    ),
    ("Fortran order", _array_change("q", np.asfortranarray), "Fortran order"),
    (
        "huge .npy header",
        _members_change(_add_q(b"\x93NUMPY\x01\x00" + struct.pack("<H", 60_000) + b" " * 60_000)),
        "'q.npy' has a .npy header of 60,000 bytes; allowed: at most 10,000",
    ),
    (
        "code in a .npy header",
        _members_change(_add_q(_npy_header(b"{'descr': __import__('os').getcwd(), 'shape': ()}"))),
        "'q.npy' is not a readable .npy array",
    ),
    ("not .npy at all", _members_change(_add_q(b"PK\x03\x04 nested")), "'q.npy' is not a .npy"),
    ("inf in q", _set_value("q", (0, 0), np.inf), "q of node 0 is not finite"),
    ("NaN in a stable q", _set_value("q", (0, slice(None)), np.nan), "q of node 0 is not finite"),
    ("NaN alpha0", _set_value("alpha0", 0, np.nan), "alpha0 is not finite"),
    ("NaN margin", _set_value("margin", 0, np.nan), "margin of stable node 0 is nan"),
    ("-inf margin", _set_value("margin", 0, -np.inf), "margin of stable node 0 is -inf"),
    ("step differs", _array_change("step", lambda a: np.array(0.001)), "equal to meta"),
    ("parent too far", _set_value("parent", 3, 999), "parent of node 3 is 999"),
    ("parent negative", _set_value("parent", 3, -7), "parent of node 3 is -7"),
    ("root moved", _set_value("grid", (0, 0), 1), "node 0 is not the root"),
    ("grid jump", _set_value("grid", (1, 0), 2), "not a stable node and its grid neighbour"),
    ("grid far", _set_value("grid", (1, 0), 1000), "grid has offsets outside -3…3 steps"),
    ("grid twice", _members_change(_repeat_leaf), "grid visits a node twice"),
    ("reason code", _array_change("reason", _with_reason), "reason code 200"),
    ("friction negative", _set_value("friction", 2, -1.0), "friction of node 2 is -1.0"),
    ("hand not XML", _members_change(_hand(b"<robot")), "the hand it carries is invalid"),
    (
        "hand without links",
        _members_change(_hand(b'<robot name="ihy-pinch"/>')),
        "the hand it carries is invalid",
    ),
    (
        "hand with line breaks",
        _members_change(
            _hand(
                b'<robot name="ihy-pinch"><link name="a"/><joint name="j&#10;k" type="x"/></robot>'
            )
        ),
        "the hand it carries is invalid",
    ),
    (
        "another hand",
        _members_change(_hand((HANDS_DIR / "ihy" / "ihy-tripod.urdf").read_bytes())),
        "the hand it carries is called 'ihy-tripod', not 'ihy-pinch'",
    ),
    ("declared size", lambda t, c: _declared(t, c, 5000), "declares 5,000 bytes once inflated"),
    ("2 GB declared", lambda t, c: _declared(t, c, 2 << 30), "a zip bomb"),
    ("zip bomb", _bomb, "a zip bomb"),
    ("consistent bomb", _consistent_bomb, "a zip bomb"),
    ("bad CRC", _bad_crc, "is damaged (Bad CRC-32"),
    ("encrypted", _flag, "is encrypted"),
]


@pytest.mark.parametrize(
    ("build", "message"), [d[1:] for d in DAMAGED], ids=[d[0] for d in DAMAGED]
)
def test_each_damaged_form_is_one_line(
    good: Path, tmp_path: Path, build: Callable[..., Path], message: str
) -> None:
    contents = members(good)
    path = build(tmp_path, contents)
    tracemalloc.start()
    try:
        with pytest.raises(MapFileError) as caught:
            ReachableMap.load(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    text = str(caught.value)
    assert text.startswith(f"map file {str(path)!r}: ") and "\n" not in text
    assert message in text
    assert peak < 24 << 20  # nothing large was inflated


def test_the_zip_bomb_would_inflate_past_the_floor(good: Path, tmp_path: Path) -> None:
    path = _bomb(tmp_path, members(good))
    assert path.stat().st_size < 1 << 20
    with zipfile.ZipFile(path) as archive:
        assert sum(i.file_size for i in archive.infolist()) > INFLATE_FLOOR


@pytest.mark.parametrize("kind", ["folder", "fifo", "device"])
def test_not_a_regular_file(tmp_path: Path, kind: str) -> None:
    path = tmp_path / "m.npz"
    if kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    else:
        path = Path("/dev/zero")
    result: list[BaseException] = []
    reader = threading.Thread(target=lambda: _catch(result, path), daemon=True)
    reader.start()
    reader.join(timeout=20)
    assert not reader.is_alive(), "reading the map blocked"
    (error,) = result
    assert isinstance(error, MapFileError)
    expected = "is a folder" if kind == "folder" else "is not a regular file"
    assert expected in str(error) and "\n" not in str(error)


def _catch(into: list[BaseException], path: Path) -> None:
    try:
        ReachableMap.load(path)
    except BaseException as exc:
        into.append(exc)


def test_a_missing_file(tmp_path: Path) -> None:
    with pytest.raises(MapFileError, match="no such file"):
        ReachableMap.load(tmp_path / "none.npz")


# ----------------------------------------------------------------------------- version 1
def write_version_1(m: ReachableMap, path: Path, *, clearance: bool = True) -> Path:
    """A map as format version 1 wrote it (its hand named by path only)."""
    meta = {k: v for k, v in m.meta.items() if k not in ("nq", "contact_rows")}
    arrays = {name: getattr(m, name) for name in ARRAYS if name != "reason"}
    if not clearance:
        del arrays["clearance"]
    np.savez_compressed(
        path,
        step=np.array(m.step),
        reason=m.reason.astype("U32"),
        meta=np.array(json.dumps({"format": "underact-map", "version": 1, **meta})),
        **arrays,
    )
    return path


def test_version_1_maps_load_their_numbers_but_not_their_hand(
    pinch: tuple[underact.Grasp, Any, ReachableMap],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    _, _, m = pinch
    path = write_version_1(m, tmp_path / "old.npz")
    old = ReachableMap.load(path)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(old, name), getattr(m, name))
    assert old.hand_text is None and old.summary() == m.summary()
    with pytest.raises(MapFileError, match=r"carries no hand description .*`underact map HAND"):
        old.grasp()
    code, _, err = run(capsys, "plot", str(path), "--out", str(tmp_path / "old.png"))
    assert code == 0, err
    code, out, err = run(capsys, "view", str(path), "--html", str(tmp_path / "old.html"))
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert f"map file {str(path)!r}" in err and "--out" in err
    assert not (tmp_path / "old.html").exists()
    without = ReachableMap.load(write_version_1(m, tmp_path / "older.npz", clearance=False))
    assert np.isnan(without.clearance).all() and without.clearance.shape == m.clearance.shape
    with pytest.raises(MapFileError, match="not written: the map carries no hand"):
        old.save(tmp_path / "again.npz")
    assert not (tmp_path / "again.npz").exists()


def test_a_version_1_map_with_a_bad_reason_is_refused(
    pinch: tuple[underact.Grasp, Any, ReachableMap], tmp_path: Path
) -> None:
    _, _, m = pinch
    bad = replace(m, reason=np.where(m.reason == "limit", "pwned", m.reason))
    with pytest.raises(MapFileError, match=r"reason of node .* is 'pwned'"):
        ReachableMap.load(write_version_1(bad, tmp_path / "old.npz"))


# ------------------------------------------------------------------------------- the CLI
CLI_DAMAGED = ["empty", "renamed npy", "meta a list", "zip bomb", "object dtype", "hand not XML"]


@pytest.mark.parametrize("name", CLI_DAMAGED)
def test_the_cli_answers_a_damaged_map_with_one_line(
    good: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    build = next(d[1] for d in DAMAGED if d[0] == name)
    contents = members(good)
    bad = build(tmp_path, contents)
    before = sorted(p.name for p in tmp_path.iterdir())
    for argv in (
        ["view", str(bad), "--html", str(tmp_path / "x.html")],
        ["plot", str(bad)],
        ["plot", str(bad), "--out", str(tmp_path / "y.svg")],
    ):
        code, out, err = run(capsys, *argv)
        assert code == 2 and out == ""
        assert err.startswith(f"underact: error: map file {str(bad)!r}: ")
        assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written


def test_follow_with_a_damaged_map_writes_no_plot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"")
    code, out, err = run(
        capsys,
        "follow",
        "ihy-pinch",
        "--object",
        OBJECT,
        "--path",
        "0,0; 1,1",
        "--map",
        str(bad),
        "--plot",
        str(tmp_path / "p.png"),
    )
    assert code == 2 and out == "" and len(err.splitlines()) == 1 and "is empty" in err
    assert not (tmp_path / "p.png").exists()


# --------------------------------------------------------------------------- writing
def test_save_refuses_what_would_not_read_back(
    pinch: tuple[underact.Grasp, Any, ReachableMap], tmp_path: Path
) -> None:
    _, _, m = pinch
    for broken, message in (
        (replace(m, meta={k: v for k, v in m.meta.items() if k != "tendons"}), "no key 'tendons'"),
        (replace(m, reason=np.where(m.reason == "", "nice", m.reason)), "reason 'nice'"),
        (replace(m, q=m.q[:, :-1]), "member 'q.npy' has shape"),
        (replace(m, hand_text=None), "carries no hand description"),
        (replace(m, meta={**m.meta, "extra": np.zeros(2)}), "the meta is not JSON data"),
    ):
        with pytest.raises(MapFileError, match="not written") as caught:
            broken.save(tmp_path / "m.npz")
        assert message in str(caught.value)
    assert list(tmp_path.iterdir()) == []


def test_csv_quotes_names(pinch: tuple[underact.Grasp, Any, ReachableMap], tmp_path: Path) -> None:
    _, _, m = pinch
    named = replace(m, meta={**m.meta, "tendons": ['a,"b"', "c\nd"]})
    rows = list(csv.reader(io.StringIO(named.to_csv(tmp_path / "m.csv").read_text())))
    header = rows[0]
    assert 'alpha.a,"b"' in header and "tension.c\nd" in header
    assert all(len(row) == len(header) for row in rows) and len(rows) == m.grid.shape[0] + 1
    k = int(np.flatnonzero(m.stable)[1])
    row = dict(zip(header, rows[k + 1], strict=True))
    assert float(row['alpha.a,"b"']) == m.alpha[k, 0] and row["stable"] == "True"


def test_follow_draws_its_path_on_a_version_1_map(
    pinch: tuple[underact.Grasp, Any, ReachableMap],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """``follow --map`` draws with the grasp it followed: the map's hand is not needed."""
    path = write_version_1(pinch[2], tmp_path / "old.npz")
    out = tmp_path / "path.png"
    code, _, err = run(
        capsys,
        "follow",
        "ihy-pinch",
        "--object",
        OBJECT,
        "--bodies",
        "ignore",
        "--path",
        "0,0; 1,-1",
        "--map",
        str(path),
        "--plot",
        str(out),
    )
    assert code == 0, err
    assert out.stat().st_size > 1000


def test_a_map_without_clearance_saves_it_as_nan(
    pinch: tuple[underact.Grasp, Any, ReachableMap], tmp_path: Path
) -> None:
    _, _, m = pinch
    back = ReachableMap.load(replace(m, clearance=np.zeros(0)).save(tmp_path / "m.npz"))
    assert back.clearance.shape == m.friction.shape and np.isnan(back.clearance).all()


def test_a_map_made_before_body_contacts_loads_with_none_held(good: Path, tmp_path: Path) -> None:
    """A version-2 map without ``body_contacts.npy`` (written before body contacts) still
    loads: no node held one, and it was made with only the pads touching."""
    contents = members(good)
    del contents["body_contacts.npy"]
    old = write_zip(tmp_path / "old.npz", contents)
    back = ReachableMap.load(old)
    assert back.body_contacts.dtype == np.int64 and not back.body_contacts.any()
    assert back.body_contacts.shape == back.clearance.shape
    assert back.summary()["nodes"]["with_body_contacts"] == 0


def test_a_negative_body_contact_count_is_refused(good: Path, tmp_path: Path) -> None:
    contents = members(good)
    held = np.lib.format.read_array(io.BytesIO(contents["body_contacts.npy"]))
    held[-1] = -1
    contents["body_contacts.npy"] = npy(held)
    bad = write_zip(tmp_path / "bad.npz", contents)
    with pytest.raises(MapFileError, match=r"body_contacts of node .* allowed: a count ≥ 0"):
        ReachableMap.load(bad)


def test_a_grasp_without_free_motion_is_kept_in_a_map_file(good: Path, tmp_path: Path) -> None:
    """A stable node the constraints hold rigidly (no free motion: its reduced stiffness's
    smallest eigenvalue is +inf, as for a pin-jointed hand whose fingertips press together)
    is written and read back."""
    contents = members(good)
    margin = np.lib.format.read_array(io.BytesIO(contents["margin.npy"]))
    margin[0] = np.inf
    contents["margin.npy"] = npy(margin)
    back = ReachableMap.load(write_zip(tmp_path / "rigid.npz", contents))
    assert back.margin[0] == np.inf
