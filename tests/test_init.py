"""``underact init``: a sidecar that makes a plain or annotated hand grasp an object."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from underact.api import load_hand
from underact.cli.main import main
from underact.description import load_hand as load_description
from underact.errors import InvalidArgumentError
from underact.grasp import Grasp
from underact.hands import bundled_hands, example_robot_data_urdfs
from underact.init import _pad_from_primitive, _Primitive, init_sidecar
from underact.objects import parse_object

DATA = Path(__file__).parent / "data"
BLANK = DATA / "first_hand_blank.urdf"
FIRST_HAND = DATA / "first_hand.urdf"


def strip_annotations(source: Path, target: Path) -> Path:
    root = etree.parse(str(source)).getroot()
    for element in [e for e in root if isinstance(e.tag, str) and "underact" in e.tag]:
        root.remove(element)
    target.write_bytes(etree.tostring(root))
    return target


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_a_plain_hand_gets_pads_springs_tendons_and_a_grasp_that_works(tmp_path: Path) -> None:
    plain = strip_annotations(bundled_hands()["ihy-pinch-simple"].path, tmp_path / "plain.urdf")
    sidecar = init_sidecar(plain, parse_object("cylinder:diameter=25mm"))
    assert [c.pad.shape for c in sidecar.pads] == ["flat", "flat"]
    assert all(c.source.startswith("collision box") for c in sidecar.pads)
    assert [s.joint for s in sidecar.assumed_springs] == [
        "f1_proximal",
        "f1_distal",
        "f2_proximal",
        "f2_distal",
    ]
    assert [len(t.pulleys) for t in sidecar.assumed_tendons] == [2, 2]
    assert sidecar.direct == ()
    assert sidecar.object_xyz[0] == pytest.approx(0.0, abs=1e-9)  # a symmetric hand
    # with the assumed springs the fingertips meet before the default 2 mm squeeze (as
    # `report` finds them); the check says so, and the squeeze it offers works
    check = sidecar.check
    assert check is not None and not check.converged and check.works is not None
    assert "f1_distal_link_1 – f2_distal_link_1 meet (a body contact)" in check.messages[0]
    assert f"(--squeeze {math.floor(check.works * 1e5) / 100:g}mm)" in check.messages[-1]
    text = sidecar.xml.decode()
    assert "ASSUMED" in text and "assumed spring" in text and "collision box" in text
    written = tmp_path / "plain.underact.xml"
    written.write_bytes(sidecar.xml)
    desc = load_description(plain, annotations=written)
    assert desc.object_xyz == sidecar.object_xyz
    assert [p.name for p in desc.pads] == ["f1_distal_link", "f2_distal_link"]
    from underact.grasping import initial_grasp

    offered = math.floor(check.works * 1e5) / 1e5  # what the message offers
    grasp = Grasp(load_hand(plain, annotations=written), parse_object("cylinder:diameter=25mm"))
    assert initial_grasp(grasp, squeeze=offered).equilibrium.converged


def test_pad_normals_face_the_object(tmp_path: Path) -> None:
    sidecar = init_sidecar(BLANK, parse_object("cylinder:diameter=20mm"), check=False)
    left, right = (c.pad for c in sidecar.pads)
    assert left.normal == pytest.approx((1.0, 0.0, 0.0))  # the left finger's inner face
    assert right.normal == pytest.approx((-1.0, 0.0, 0.0))
    assert left.length == pytest.approx(0.025) and left.tangent == pytest.approx((0, 1, 0))


def test_the_first_hand_cli_walk_through(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """docs/first-hand.md: init on the blank URDF, then the designer's own actuation kept by a
    second init, whose check finds the fingertip boxes meeting short of the default squeeze
    (as `report` does) and offers the squeeze that works; report and map there."""
    out = tmp_path / "first.underact.xml"
    code, text, err = run(
        capsys, "init", str(BLANK), "--object", "cylinder:diameter=20mm", "--out", str(out)
    )
    assert code == 0, err
    assert "assumed" in text and "spring on left_proximal: 50 mN·m/rad" in text
    assert "lower stop 0 rad" in text  # the check names the physical cause
    # the designer's actuation, written over the assumed one
    root = etree.fromstring(out.read_bytes())
    ns = "{urn:underact:hand:1}"
    for element in [
        e for e in root if isinstance(e.tag, str) and e.tag[len(ns) :] in ("spring", "tendon")
    ]:
        root.remove(element)
    for joint, k in (("left_proximal", "40mN*m/rad"), ("left_distal", "20mN*m/rad")):
        for side in ("left", "right"):
            etree.SubElement(root, ns + "spring", joint=joint.replace("left", side), stiffness=k)
    tendon = etree.SubElement(root, ns + "tendon", name="flexor")
    for side in ("left", "right"):
        etree.SubElement(tendon, ns + "pulley", joint=f"{side}_proximal", radius="8mm")
        etree.SubElement(tendon, ns + "pulley", joint=f"{side}_distal", radius="4mm")
    mine = tmp_path / "mine.xml"
    mine.write_bytes(etree.tostring(root))
    final = tmp_path / "final.xml"
    data = json.loads(
        run(
            capsys,
            "init",
            str(BLANK),
            "--annotations",
            str(mine),
            "--object",
            "cylinder:diameter=20mm",
            "--out",
            str(final),
            "--json",
        )[1]
    )
    check = data["check"]
    assert not check["converged"] and data["assumed"]["springs"] == []
    assert "left_distal_link_0 – right_distal_link_0 meet (a body contact)" in check["messages"][0]
    assert data["object_xyz"][1] == pytest.approx(0.0732, abs=1e-3)
    # the report at the default squeeze fails as the check did, and at the one offered works
    report_argv = ["report", str(BLANK), "--annotations", str(final)]
    report_argv += ["--object", "cylinder:diameter=20mm"]
    code, text, err = run(capsys, *report_argv)
    assert code == 1 and "Equilibrium NOT found" in text
    assert "left_distal_link_0 – right_distal_link_0 meet" in text
    offered = f"{math.floor(check['works'] * 1e5) / 100:g}mm"
    assert f"(--squeeze {offered})" in check["messages"][-1]
    code, text, err = run(capsys, *report_argv, "--squeeze", offered, "--no-design-rules", "--json")
    assert code == 0, err
    report = json.loads(text)
    assert report["equilibrium"]["converged"] and report["stability"]["stable"]
    # only the fingertips have boxes: the palm and proximal links are not checked
    assert report["bodies"]["unchecked"] == ["palm", "left_proximal_link", "right_proximal_link"]
    code, text, err = run(
        capsys,
        "map",
        str(BLANK),
        "--annotations",
        str(final),
        "--object",
        "cylinder:diameter=20mm",
        "--squeeze",
        offered,
        "--max-nodes",
        "60",
    )
    assert code == 0, err


def test_init_checks_its_output_before_the_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(
        capsys, "init", str(BLANK), "--object", "cylinder:diameter=20mm", "--out", str(tmp_path)
    )
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "--out" in err
    bad = tmp_path / "x.txt"
    code, out, err = run(
        capsys, "init", str(BLANK), "--object", "cylinder:diameter=20mm", "--out", str(bad)
    )
    assert code == 2 and "use a .xml file" in err and not bad.exists()


def test_leaf_links_without_geometry(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = BLANK.read_text()
    one = tmp_path / "one.urdf"
    start = text.index('<link name="right_distal_link">')
    end = text.index("</link>", start) + len("</link>")
    one.write_text(text[:start] + '<link name="right_distal_link"/>' + text[end:])
    sidecar = init_sidecar(one, parse_object("cylinder:diameter=20mm"), check=False)
    assert [c.pad.link for c in sidecar.pads] == ["left_distal_link"]
    assert any("'right_distal_link'" in n and "no pad" in n for n in sidecar.notes)
    none = strip_annotations(FIRST_HAND, tmp_path / "none.urdf")
    with pytest.raises(InvalidArgumentError, match="no fingertip link"):
        init_sidecar(none, parse_object("cylinder:diameter=20mm"))
    code, out, err = run(capsys, "init", str(none), "--object", "cylinder:diameter=20mm")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "left_distal_link, right_distal_link" in err


def test_an_unknown_tip_is_named(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(
        capsys, "init", str(BLANK), "--object", "cylinder:diameter=20mm", "--pads", "palm"
    )
    assert code == 2 and "--pads" in err and "'palm' is not a fingertip" in err


def test_an_annotated_hand_keeps_its_annotations_and_gets_an_object_xyz() -> None:
    sidecar = init_sidecar(FIRST_HAND, parse_object("cylinder:diameter=20mm"))
    assert sidecar.pads == () and sidecar.assumed_springs == ()
    assert any("cannot be loaded together" in n for n in sidecar.notes)
    assert sidecar.object_xyz[1] == pytest.approx(0.0732, abs=1e-3)
    assert sidecar.check is not None and sidecar.check.converged


def test_primitives_give_their_pads() -> None:
    eye, origin = np.eye(3), np.zeros(3)
    sphere = _pad_from_primitive(
        "tip",
        "l",
        _Primitive("sphere", (0.01,), eye, origin, "collision"),
        np.array([1.0, 0, 0]),
        None,
    )
    assert sphere is not None and sphere.shape == "sphere" and sphere.radius == 0.01
    assert sphere.xyz == pytest.approx((0.01, 0.0, 0.0))
    side = _pad_from_primitive(
        "tip",
        "l",
        _Primitive("cylinder", (0.01, 0.04), eye, origin, "collision"),
        np.array([1.0, 0, 0]),
        None,
    )
    assert side is not None and side.shape == "cylinder" and side.radius == 0.01
    assert side.length == pytest.approx(2 * np.pi / 3 * 0.01)
    cap = _pad_from_primitive(
        "tip",
        "l",
        _Primitive("cylinder", (0.01, 0.04), eye, origin, "visual"),
        np.array([0.0, 0, 1.0]),
        None,
    )
    assert cap is not None and cap.shape == "flat" and cap.normal == pytest.approx((0, 0, 1))
    assert cap.length == pytest.approx(0.02)
    # a planar hand: a cylinder lying in the plane gives a flat pad along its side
    lying = _pad_from_primitive(
        "tip",
        "l",
        _Primitive(
            "cylinder",
            (0.01, 0.04),
            np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),
            origin,
            "collision",
        ),
        np.array([1.0, 0, 0]),
        np.array([0.0, 0, 1.0]),
    )
    assert lying is not None and lying.shape == "flat" and lying.length == pytest.approx(0.04)
    assert abs(lying.normal[2]) < 1e-12 and abs(lying.tangent[2]) < 1e-12


@pytest.mark.skipif(
    "allegro_right_hand" not in example_robot_data_urdfs(), reason="example-robot-data missing"
)
def test_allegro_thumb_and_index(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "a.xml"
    data = json.loads(
        run(
            capsys,
            "init",
            "allegro_right_hand",
            "--object",
            "sphere:diameter=60mm",
            "--pads",
            "link_3.0_tip,link_15.0_tip",
            "--out",
            str(out),
            "--json",
        )[1]
    )
    assert [p["shape"] for p in data["pads"]] == ["sphere", "sphere"]
    assert data["pads"][0]["from"] == "collision sphere radius 12 mm"
    # init places the object by the pads alone: where the index and thumb tips meet the
    # 60 mm sphere it also rests on the index's proximal phalanx, and the check (with body
    # contacts, as report solves it) says so instead of calling the grasp one that works
    check = data["check"]
    assert check["touched"] and not check["converged"]
    assert any("underact_object – link_1.0_0 meet (a body contact)" in m for m in check["messages"])
    assert "joint_0.0" in data["assumed"]["direct"]  # an abduction joint keeps its drive
    code, _, err = run(
        capsys,
        "mobility",
        "allegro_right_hand",
        "--annotations",
        str(out),
        "--object",
        "sphere:diameter=60mm",
    )
    assert code == 0, err


@pytest.mark.parametrize("bodies", ["contact", "friction"])
def test_a_tiny_object_in_the_first_hand_is_met_by_the_fingers_first(
    bodies: str, tmp_path: Path
) -> None:
    """docs/first-hand.md's hand (with its fingertip boxes) closing on a 1 µm object: the
    fingers meet before the pads reach it, and the error says so, with friction too (where the
    closing stops on the fingertip contact it holds, a few µm off zero at the failed solve's
    last iterate), not an ``object_xyz`` to move the object to."""
    from underact.errors import GraspError
    from underact.grasping import initial_grasp

    sidecar = tmp_path / "first_hand.underact.xml"
    sidecar.write_bytes(init_sidecar(BLANK, parse_object("cylinder:diameter=20mm")).xml)
    hand = load_hand(BLANK, annotations=sidecar)
    grasp = Grasp(hand, parse_object("cylinder:diameter=0.001mm"), bodies=bodies)
    with pytest.raises(GraspError, match=r"the fingers meet at .* before touching the object"):
        initial_grasp(grasp)
