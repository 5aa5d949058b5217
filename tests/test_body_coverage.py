"""Bodies that body contacts cannot keep apart (no usable collision geometry) are named, and a
STABLE verdict says what it has not checked (docs/hand-format.md, "Collision geometry")."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from lxml import etree

import underact
from underact.bodies import body_coverage, rigid_bodies
from underact.cli.main import main
from underact.hands import example_robot_data_urdfs
from underact.init import init_sidecar

FIRST_HAND = Path(__file__).parent / "data" / "first_hand.urdf"
FIRST_LINKS = (
    "palm",
    "left_proximal_link",
    "left_distal_link",
    "right_proximal_link",
    "right_distal_link",
)


def _with_collision(links: dict[str, str], tmp_path: Path, name: str) -> Path:
    """The first hand with ``<collision>`` geometry (URDF ``<geometry>`` children) on ``links``,
    each centred halfway along its 50 mm link (the palm's at its origin)."""
    root = etree.parse(str(FIRST_HAND)).getroot()
    for link in root.iter("link"):
        if link.get("name") in links:
            collision = etree.SubElement(link, "collision")
            centre = "0 0 0" if link.get("name") == "palm" else "0 0.025 0"
            etree.SubElement(collision, "origin", xyz=centre)
            geometry = etree.SubElement(collision, "geometry")
            geometry.append(etree.fromstring(links[link.get("name")]))
    path = tmp_path / name
    path.write_bytes(etree.tostring(root))
    return path


def _report(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(["report", *args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_a_hand_without_collision_geometry_is_unchecked_everywhere() -> None:
    coverage = underact.load_hand(FIRST_HAND).body_coverage
    assert coverage.material == FIRST_LINKS
    assert coverage.unchecked == FIRST_LINKS and not coverage.any_checked


def test_bundled_hands_with_primitives_are_checked_and_the_robotiq_links_are_not() -> None:
    assert underact.load_hand("ihy-pinch").body_coverage.unchecked == ()
    assert underact.load_hand("ihy-tripod").body_coverage.unchecked == ()
    robotiq = underact.load_hand("robotiq-2f85").body_coverage
    # the bundled 2F-85 has collision boxes on its silicone pads only (their followers are one
    # rigid body with them: checked); the base, drivers, couplers and spring links are drawn
    assert robotiq.any_checked
    assert set(robotiq.unchecked) == {
        "base_mount",
        *(
            f"{side}_{part}"
            for side in ("left", "right")
            for part in ("driver", "coupler", "spring_link")
        ),
    }
    assert not {"left_follower", "right_follower"} & set(robotiq.unchecked)


def test_a_finger_link_without_geometry_is_material_and_a_bare_frame_is_not(
    tmp_path: Path,
) -> None:
    box = '<box size="0.01 0.05 0.01"/>'
    path = _with_collision({"left_distal_link": box, "right_distal_link": box}, tmp_path, "d.urdf")
    coverage = body_coverage(underact.load_hand(path))
    # the palm and the proximal links carry the fingers' load though nothing is drawn on them
    assert coverage.unchecked == ("palm", "left_proximal_link", "right_proximal_link")
    # a link fixed to the palm is part of its rigid body, not a body of its own
    root = etree.parse(str(path)).getroot()
    etree.SubElement(root, "link", name="mount_frame")
    joint = etree.SubElement(root, "joint", name="mount", type="fixed")
    etree.SubElement(joint, "parent", link="palm")
    etree.SubElement(joint, "child", link="mount_frame")
    framed = tmp_path / "framed.urdf"
    framed.write_bytes(etree.tostring(root))
    hand = underact.load_hand(framed)
    assert rigid_bodies(hand.description)["mount_frame"] == "palm"
    assert body_coverage(hand).unchecked == coverage.unchecked


def test_the_report_verdict_says_what_it_has_not_checked(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, out, err = _report(capsys, str(FIRST_HAND), "--object", "cylinder:diameter=1um")
    assert code == 0, err
    assert "Stability: STABLE (pads only: the hand has no collision geometry" in out
    assert "Body contacts: not checked" in out
    code, out, err = _report(capsys, str(FIRST_HAND), "--object", "cylinder:diameter=1um", "--json")
    bodies = json.loads(out)["bodies"]
    assert bodies["collision_geometry"] is False and bodies["unchecked"] == list(FIRST_LINKS)
    # with every link drawn as a box the verdict carries no caveat
    boxes = {
        link: '<box size="0.01 0.05 0.01"/>' if "link" in link else '<box size="0.06 0.01 0.01"/>'
        for link in FIRST_LINKS
    }
    full = _with_collision(boxes, tmp_path, "full.urdf")
    code, out, err = _report(
        capsys, str(full), "--object", "cylinder:diameter=20mm", "--squeeze", "0.5mm", "--json"
    )
    assert code == 0, err
    bodies = json.loads(out)["bodies"]
    assert bodies["collision_geometry"] is True and bodies["unchecked"] == []
    # and the 1 µm object the pads alone called stable is no grasp: the fingers meet first
    code, out, err = _report(capsys, str(full), "--object", "cylinder:diameter=1um")
    assert code != 0 and "the fingers meet at left_distal_link_0 – right_distal_link_0" in err


def test_ignore_says_pads_only(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _report(
        capsys, "ihy-pinch", "--object", "cylinder:diameter=25mm", "--bodies", "ignore"
    )
    assert code == 0, err
    assert "Stability: STABLE (pads only: body contacts ignored" in out
    code, out, err = _report(capsys, "ihy-pinch", "--object", "cylinder:diameter=25mm")
    assert code == 0, err
    title = next(line for line in out.splitlines() if "Stability:" in line)
    assert title.strip() == "Stability: STABLE"


def test_a_sweep_says_its_hand_is_unchecked(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("distributed")
    argv = [
        "sweep", str(FIRST_HAND), "--object", "cylinder:diameter=20mm",
        "--vary", "squeeze=0.5mm:0.5mm:1", "--map-step", "1mm", "--alpha-range", "-1mm,1mm",
        "--workers", "1", "--out", str(tmp_path / "s.csv"),
    ]  # fmt: skip
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "not checked for collisions: the hand has no collision geometry" in out
    code = main([*argv, "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert json.loads(out)["unchecked_bodies"] == list(FIRST_LINKS)


@pytest.mark.skipif(
    "allegro_right_hand" not in example_robot_data_urdfs(), reason="example-robot-data missing"
)
def test_pairs_through_each_other_at_zero_and_a_pads_whole_body_are_left_out(
    tmp_path: Path,
) -> None:
    """The Allegro hand's crude collision boxes: its palm and its thumb's second link overlap
    with every joint at zero (by construction: no equilibrium could keep them apart), and its
    fingertip links are fixed to the last phalanges, whose boxes the object touches where it
    touches the pad. Both are left out and listed; no other pair is."""
    sidecar = init_sidecar(
        "allegro_right_hand",
        underact.parse_object("sphere:diameter=60mm"),
        tips=["link_3.0_tip", "link_15.0_tip"],
        check=False,
    )
    path = tmp_path / "allegro.underact.xml"
    path.write_bytes(sidecar.xml)
    hand = underact.load_hand("allegro_right_hand", annotations=path)
    bodies = underact.Grasp(hand, underact.parse_object("sphere:diameter=60mm")).bodies
    assert bodies is not None
    reasons = {(e.a, e.b): e.reason for e in bodies.excluded}
    assert reasons[("palm_link_0", "link_13.0_0")].startswith("through each other by 0.626 mm")
    assert [k for k, r in reasons.items() if "with every joint at zero" in r] == [
        ("palm_link_0", "link_13.0_0")
    ]
    on_pads = {b for (a, b), r in reasons.items() if r == "on the body of a pad in contact"}
    assert {"link_3.0_0", "link_15.0_0"} <= on_pads  # the phalanges the tips are fixed to
    labels = {p.label for p in bodies.pairs}
    assert "underact_object – link_3.0_0" not in labels
    assert "underact_object – link_2.0_0" in labels  # the middle phalanx is not the pad's


def test_collision_geometry_that_cannot_be_loaded_is_said_so_in_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """A mesh that is not a mesh (random bytes after an ASCII STL's first word): the hand
    loads (the mechanics needs no mesh), its collision geometry does not, and the verdict says
    so — not "the hand has no collision geometry" — with hpp-fcl's reason on one line."""
    (tmp_path / "junk.stl").write_bytes(b"solid x\n" + bytes(range(256)) * 20)
    root = etree.parse(str(FIRST_HAND)).getroot()
    palm = next(link for link in root.iter("link") if link.get("name") == "palm")
    geometry = etree.SubElement(etree.SubElement(palm, "collision"), "geometry")
    etree.SubElement(geometry, "mesh", filename="junk.stl")
    path = tmp_path / "junk.urdf"
    path.write_bytes(etree.tostring(root))
    coverage = underact.load_hand(path).body_coverage
    assert coverage.unreadable is not None and "junk.stl" in coverage.unreadable
    assert "\n" not in coverage.unreadable and "From file" not in coverage.unreadable
    assert coverage.unchecked == FIRST_LINKS
    code, out, err = _report(
        capsys, str(path), "--object", "cylinder:diameter=20mm", "--squeeze", "0.5mm"
    )
    assert code == 0, err
    assert "Stability: STABLE (pads only: the hand's collision geometry could not be loaded)" in out
    assert "Body contacts: not checked — the hand's collision geometry could not be loaded" in out
