"""Reading hand descriptions: URDF, xacro, annotations, defaults, round trips, safety, docs.

Every validation message is tested in ``test_description_errors.py``.
"""

from __future__ import annotations

import dataclasses
import sys
from importlib import metadata
from pathlib import Path
from typing import Any, ClassVar

import pytest

from underact import registry
from underact.description import (
    NAMESPACE,
    HandDescription,
    PadAnnotation,
    SourceLocation,
    TendonAnnotation,
    load_hand,
    schema_markdown,
    write_annotations,
)
from underact.description.schema import update_doc
from underact.errors import HandDescriptionError
from underact.plugins.joints.base import JointPlugin
from underact.registry import Param

DATA = Path(__file__).parent / "data" / "description"
TWO_FINGER = DATA / "two_finger.urdf"
TWO_FINGER_ANNOTATIONS = DATA / "two_finger.annotations.xml"
DOC = Path(__file__).parents[1] / "docs" / "hand-format.md"
NO_SOURCE = SourceLocation("<compared without source>")


def without_sources(value: Any) -> Any:
    """``value`` with every ``source`` field (recursively, in tuples) set to one placeholder."""
    if isinstance(value, tuple):
        return tuple(without_sources(v) for v in value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        changes = {
            f.name: without_sources(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if f.name != "source"
        }
        if any(f.name == "source" for f in dataclasses.fields(value)):
            changes["source"] = NO_SOURCE
        return dataclasses.replace(value, **changes)
    return value


def annotation_content(desc: HandDescription) -> tuple[Any, ...]:
    """What the annotations say, without where they were written."""
    return without_sources(
        (desc.joint_models, desc.tendons, desc.pads, desc.motion, desc.object_xyz)
    )


def reload_through_sidecar(desc: HandDescription, tmp_path: Path) -> HandDescription:
    sidecar = tmp_path / "written.annotations.xml"
    sidecar.write_bytes(write_annotations(desc))
    return load_hand(desc.urdf_path, annotations=sidecar)


# --- plain URDF ------------------------------------------------------------------------------


def test_plain_urdf_gets_direct_tendons_and_point_pads() -> None:
    desc = load_hand(TWO_FINGER)
    assert not desc.annotated
    assert desc.name == "two_finger"
    assert desc.root_link == "palm"
    movable = [j.name for j in desc.movable_joints]
    assert [t.name for t in desc.tendons] == movable
    assert all(t.route == "direct" and t.joint == t.name for t in desc.tendons)
    assert desc.joint_models == ()
    assert [p.name for p in desc.pads] == ["left_distal_link", "right_distal_link"]
    pad = desc.pads[0]
    assert (pad.link, pad.shape, pad.radius, pad.length) == ("left_distal_link", "sphere", 0.0, 0.0)
    # a planar hand: the normal lies in the plane, toward the centroid of the fingertips
    assert (pad.xyz, pad.normal, pad.tangent) == ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    right = desc.pads[1]  # its finger is turned half a turn about y: +x of its frame is -x
    assert (right.normal, right.tangent) == ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0))
    assert pad.source.file == str(TWO_FINGER) and pad.source.line == 7


def test_urdf_joints_are_read_with_defaults_and_normalised_axes(tmp_path: Path) -> None:
    urdf = tmp_path / "joints.urdf"
    urdf.write_text(
        """<robot name="j">
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="turn" type="continuous"><parent link="a"/><child link="b"/>
    <axis xyz="0 0 2"/><limit lower="-1" upper="1"/></joint>
  <joint name="slide" type="prismatic"><parent link="b"/><child link="c"/>
    <origin xyz="0.1 0 0" rpy="0 0 1.5"/><limit upper="0.02"/></joint>
  <joint name="weld" type="fixed"><parent link="c"/><child link="d"/></joint>
</robot>
"""
    )
    desc = load_hand(urdf)
    turn, slide, weld = desc.joints
    assert turn.axis == (0.0, 0.0, 1.0)
    assert (turn.lower, turn.upper) == (None, None)  # continuous: no limits
    assert slide.axis == (1.0, 0.0, 0.0)  # URDF default axis
    assert (slide.xyz, slide.rpy) == ((0.1, 0.0, 0.0), (0.0, 0.0, 1.5))
    assert (slide.lower, slide.upper) == (None, 0.02)
    assert weld.type == "fixed" and weld.source == SourceLocation(str(urdf), 7)
    assert [j.name for j in desc.movable_joints] == ["turn", "slide"]
    assert desc.links == ("a", "b", "c", "d")


def test_package_dirs_are_given_then_urdf_folders_then_example_robot_data(tmp_path: Path) -> None:
    desc = load_hand(TWO_FINGER, package_dirs=[tmp_path, DATA])
    dirs = desc.package_dirs
    assert dirs[:2] == (tmp_path, DATA)  # DATA is given and also the URDF's folder: once only
    assert dirs.count(DATA) == 1
    assert DATA.parent in dirs and Path("/") in dirs
    share = Path(str(metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share")))
    assert dirs[-1] == share
    assert desc.urdf_xml == TWO_FINGER.read_bytes()
    assert desc.urdf_path == TWO_FINGER


# --- annotations -----------------------------------------------------------------------------


ONE_JOINT_URDF = """<robot name="one">
  <link name="palm"/><link name="f"/>
  <joint name="j" type="revolute"><parent link="palm"/><child link="f"/><axis xyz="0 0 1"/>
  </joint>
</robot>
"""


def load_sidecar_for_one_joint(tmp_path: Path, annotations: str) -> HandDescription:
    """A one-joint plain URDF loaded with a sidecar holding ``annotations`` (prefix ``u``)."""
    urdf = tmp_path / "one.urdf"
    urdf.write_text(ONE_JOINT_URDF)
    sidecar = tmp_path / "one.annotations.xml"
    sidecar.write_text(f'<u:annotations xmlns:u="{NAMESPACE}">\n  {annotations}\n</u:annotations>')
    return load_hand(urdf, annotations=sidecar)


def test_sidecar_with_every_element_kind() -> None:
    desc = load_hand(TWO_FINGER, annotations=TWO_FINGER_ANNOTATIONS)
    assert desc.annotated and desc.annotation_path == TWO_FINGER_ANNOTATIONS
    assert desc.motion == "planar"
    assert desc.object_xyz == pytest.approx((0.0, 0.08, 0.0))
    models = {m.joint: m for m in desc.joint_models}
    assert models["left_proximal"].model == "spring_revolute"
    assert models["left_proximal"].params["stiffness"] == pytest.approx(0.044)
    assert models["left_proximal"].params["rest"] == pytest.approx(0.0872664626)  # 5deg
    flexure = models["left_distal"]
    assert flexure.model == "scm_flexure"
    assert flexure.params["modes"] == 3 and isinstance(flexure.params["modes"], int)
    assert flexure.params["direction"] == (0.0, 1.0, 0.0)
    assert models["right_proximal"].params == {"stiffness": 0.05, "rest": 0.0}  # default filled
    assert models["right_distal"].model == "plain"
    pulley, via, direct = desc.tendons
    assert pulley.route == "pulley" and pulley.rest_length == 0.2
    assert [(p.joint, p.radius) for p in pulley.pulleys] == [
        ("left_proximal", pytest.approx(0.009)),
        ("left_distal", pytest.approx(-0.006)),
    ]
    assert via.route == "via_point" and [v.link for v in via.via_points] == [
        "palm",
        "right_proximal_link",
        "right_distal_link",
    ]
    assert via.via_points[0].xyz == pytest.approx((0.02, -0.01, 0.0))
    assert (direct.route, direct.joint) == ("direct", "right_distal")  # route inferred
    flat, cylinder, sphere = desc.pads
    assert (flat.shape, flat.length, flat.width) == (
        "flat",
        pytest.approx(0.03),
        pytest.approx(0.01),
    )
    assert cylinder.normal == (1.0, 0.0, 0.0)  # "2 0 0" normalised
    assert cylinder.radius == pytest.approx(0.008)
    assert sphere.tangent == (1.0, 0.0, 0.0)  # chosen: orthogonal to normal (0, 1, 0)
    assert sphere.length == 0.0
    assert flat.source == SourceLocation(str(TWO_FINGER_ANNOTATIONS), 24)


def test_annotations_in_the_urdf_read_like_the_sidecar(tmp_path: Path) -> None:
    inner = TWO_FINGER_ANNOTATIONS.read_text().split('robot="two_finger">', 1)[1]
    inner = inner.rsplit("</underact:annotations>", 1)[0]
    urdf_text = TWO_FINGER.read_text().replace(
        '<robot name="two_finger">', f'<robot name="two_finger" xmlns:underact="{NAMESPACE}">'
    )
    urdf = tmp_path / "annotated.urdf"
    urdf.write_text(urdf_text.replace("</robot>", inner + "</robot>"))
    inline = load_hand(urdf)
    sidecar = load_hand(TWO_FINGER, annotations=TWO_FINGER_ANNOTATIONS)
    assert inline.annotated and inline.annotation_path is None
    assert annotation_content(inline) == annotation_content(sidecar)
    assert inline.pads[0].source.file == str(urdf)


def test_unit_suffixes_are_converted_to_si(tmp_path: Path) -> None:
    urdf = tmp_path / "units.urdf"
    urdf.write_text(
        f"""<robot name="u" xmlns:underact="{NAMESPACE}">
  <link name="palm"/><link name="f"/>
  <joint name="j" type="revolute"><parent link="palm"/><child link="f"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="1"/></joint>
  <underact:spring joint="j" stiffness="195mN*m/rad" rest="90deg"/>
  <underact:tendon name="t" rest_length="25cm"><underact:pulley joint="j" radius="9mm"/>
  </underact:tendon>
  <underact:pad name="p" link="f" xyz="1in 0 -2mm" normal="0 1 0" tangent="1 0 0"
                length="15mm" width="500um"/>
</robot>
"""
    )
    desc = load_hand(urdf)
    assert desc.tendons[0].pulleys[0].radius == pytest.approx(0.009, rel=1e-15)
    assert desc.tendons[0].rest_length == pytest.approx(0.25)
    assert desc.joint_models[0].params["stiffness"] == pytest.approx(0.195)
    assert desc.joint_models[0].params["rest"] == pytest.approx(1.5707963267948966)
    pad = desc.pads[0]
    assert pad.xyz == pytest.approx((0.0254, 0.0, -0.002))
    assert (pad.length, pad.width) == (pytest.approx(0.015), pytest.approx(0.0005))


def test_element_tags_of_joint_plugins_come_from_the_registry(tmp_path: Path) -> None:
    class Torsion(JointPlugin):
        """A test joint model with its own element."""

        name = "test_torsion"
        element = "torsion"
        params: ClassVar[tuple[Param, ...]] = (
            Param("k", "rotational_stiffness", "stiffness", plausible_max=10.0),
        )

    registry.joints.register("test_torsion", Torsion)
    try:
        desc = load_sidecar_for_one_joint(
            tmp_path,
            """<u:torsion joint="j" k="2mNm/rad"/>
  <u:pad name="p" link="f" shape="sphere" normal="0 0 1"/>""",
        )
        assert desc.joint_models[0].model == "test_torsion"
        assert desc.joint_models[0].params == {"k": pytest.approx(0.002)}
        again = reload_through_sidecar(desc, tmp_path)
        assert b"<underact:torsion" in write_annotations(desc)
        assert annotation_content(again) == annotation_content(desc)
    finally:
        registry.joints.unregister("test_torsion")


def test_third_party_route_parameters_use_its_schema(tmp_path: Path) -> None:
    class Winch:
        """A test tendon route with its own parameters."""

        name = "test_winch"
        params = (Param("drum", "length", "drum radius", plausible_max=0.1),)

    registry.tendons.register("test_winch", Winch)
    try:
        desc = load_sidecar_for_one_joint(
            tmp_path,
            """<u:tendon name="t" route="test_winch" drum="4mm" joint="j" rest_length="0.1">
    <u:pulley joint="j" radius="3mm"/><u:via link="f" xyz="0 0 0"/>
  </u:tendon>
  <u:pad name="p" link="f" shape="sphere" normal="0 0 1"/>""",
        )
        tendon = desc.tendons[0]
        assert (tendon.route, tendon.joint, tendon.rest_length) == ("test_winch", "j", 0.1)
        assert tendon.params == {"drum": pytest.approx(0.004)}
        assert len(tendon.pulleys) == 1 and len(tendon.via_points) == 1
        assert annotation_content(reload_through_sidecar(desc, tmp_path)) == annotation_content(
            desc
        )
    finally:
        registry.tendons.unregister("test_winch")


# --- round trips -----------------------------------------------------------------------------


def test_round_trip_of_every_element_kind_is_lossless(tmp_path: Path) -> None:
    desc = load_hand(TWO_FINGER, annotations=TWO_FINGER_ANNOTATIONS)
    again = reload_through_sidecar(desc, tmp_path)
    assert annotation_content(again) == annotation_content(desc)
    assert again.tendons[0].pulleys[0].radius == desc.tendons[0].pulleys[0].radius  # bit-exact
    twice = reload_through_sidecar(again, tmp_path)
    assert write_annotations(twice) == write_annotations(again)


def test_round_trip_of_plain_hand_defaults_is_lossless(tmp_path: Path) -> None:
    desc = load_hand(TWO_FINGER)
    again = reload_through_sidecar(desc, tmp_path)
    assert again.annotated and not desc.annotated
    assert annotation_content(again) == annotation_content(desc)


def test_written_sidecar_is_in_the_namespace_and_names_the_robot() -> None:
    text = write_annotations(load_hand(TWO_FINGER)).decode()
    assert text.startswith("<?xml version='1.0' encoding='utf-8'?>")
    assert f'<underact:annotations xmlns:underact="{NAMESPACE}" robot="two_finger">' in text
    assert '<underact:tendon name="left_proximal" route="direct" joint="left_proximal"/>' in text


# --- motion ----------------------------------------------------------------------------------


def test_motion_is_inferred_planar_when_axes_are_along_z_in_the_root_frame() -> None:
    # The right finger is turned half a turn about y: its axes are along +z in the root frame.
    assert load_hand(TWO_FINGER).motion == "planar"


def test_motion_is_inferred_spatial_for_out_of_plane_axes() -> None:
    assert load_hand(DATA / "spatial_finger.urdf").motion == "spatial"


@pytest.mark.parametrize(
    ("joint", "expected"),
    [
        ('type="revolute"><origin xyz="0.01 0.02 0"/><axis xyz="0 0 -1"/>', "planar"),
        ('type="revolute"><origin xyz="0 0 0.001"/><axis xyz="0 0 1"/>', "spatial"),  # z ≠ 0
        ('type="revolute"><origin rpy="1.5707963267948966 0 0"/><axis xyz="0 1 0"/>', "planar"),
        ('type="revolute"><origin rpy="0.1 0 0"/><axis xyz="0 0 1"/>', "spatial"),
        ('type="prismatic"><axis xyz="1 1 0"/>', "planar"),  # slides in the plane
        ('type="prismatic"><axis xyz="0 0 1"/>', "spatial"),  # slides out of it
        ('type="fixed"><origin xyz="0 0 0.5" rpy="0.3 0.2 0"/>', "planar"),  # fixed: no motion
    ],
)
def test_motion_inference_cases(tmp_path: Path, joint: str, expected: str) -> None:
    urdf = tmp_path / "m.urdf"
    urdf.write_text(
        f"""<robot name="m"><link name="palm"/><link name="f"/>
  <joint name="j" {joint}<parent link="palm"/><child link="f"/></joint></robot>"""
    )
    assert load_hand(urdf).motion == expected


def test_spatial_may_be_declared_for_a_planar_hand(tmp_path: Path) -> None:
    sidecar = tmp_path / "spatial.xml"
    sidecar.write_text(
        TWO_FINGER_ANNOTATIONS.read_text().replace('motion="planar"', 'motion="spatial"')
    )
    assert load_hand(TWO_FINGER, annotations=sidecar).motion == "spatial"


# --- xacro -----------------------------------------------------------------------------------


def test_xacro_is_expanded_offline() -> None:
    desc = load_hand(DATA / "xacro" / "hand.xacro")
    assert desc.name == "xacro_hand"
    assert [j.name for j in desc.joints] == [
        "left_proximal",
        "left_distal",
        "right_proximal",
        "right_distal",
    ]
    assert desc.joint("left_distal").xyz == (0.0, 0.05, 0.0)  # ${phalanx}
    assert desc.joint("left_distal").upper == pytest.approx(1.5707963267948966)  # ${pi / 2}
    assert desc.annotated and desc.tendons[0].pulleys[1].radius == pytest.approx(0.006)
    assert desc.urdf_path == DATA / "xacro" / "hand.xacro"
    assert b"xacro:" not in desc.urdf_xml and desc.urdf_xml.startswith(b"<?xml")
    assert desc.tendons[0].source.file.endswith("hand.xacro (expanded)")


def test_xacro_include_outside_the_folder_is_refused() -> None:
    source = DATA / "xacro" / "escape" / "hand.xacro"
    with pytest.raises(HandDescriptionError) as caught:
        load_hand(source)
    (problem,) = caught.value.problems
    assert (problem.file, problem.line) == (str(source), 5)
    assert "outside the hand's folder" in problem.message
    assert "allow_outside_includes=True" in problem.message


def test_xacro_include_outside_the_folder_is_allowed_with_the_flag() -> None:
    desc = load_hand(DATA / "xacro" / "escape" / "hand.xacro", allow_outside_includes=True)
    assert [j.name for j in desc.joints] == ["only_proximal", "only_distal"]
    assert desc.joint("only_distal").xyz == (0.0, 0.04, 0.0)


def test_xacro_find_uses_the_package_xml_above_the_file(tmp_path: Path) -> None:
    package = tmp_path / "my_hand"
    (package / "urdf").mkdir(parents=True)
    (package / "package.xml").write_text("<package><name>my_hand</name></package>")
    (package / "urdf" / "finger.xacro").write_text((DATA / "xacro" / "finger.xacro").read_text())
    (package / "urdf" / "hand.xacro").write_text(
        """<robot name="found" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="phalanx" value="0.03"/>
  <xacro:include filename="$(find my_hand)/urdf/finger.xacro"/>
  <link name="palm"/>
  <xacro:finger prefix="a" x="0"/>
</robot>
"""
    )
    desc = load_hand(package / "urdf" / "hand.xacro")
    assert [j.name for j in desc.joints] == ["a_proximal", "a_distal"]


def test_xacro_find_searches_package_dirs(tmp_path: Path) -> None:
    shared = tmp_path / "shared" / "fingers"
    shared.mkdir(parents=True)
    (shared / "package.xml").write_text("<package><name>fingers</name></package>")
    (shared / "finger.xacro").write_text((DATA / "xacro" / "finger.xacro").read_text())
    hand = tmp_path / "hand"
    hand.mkdir()
    (hand / "hand.xacro").write_text(
        """<robot name="h" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="phalanx" value="0.03"/>
  <xacro:include filename="$(find fingers)/finger.xacro"/>
  <link name="palm"/>
  <xacro:finger prefix="a" x="0"/>
</robot>
"""
    )
    with pytest.raises(HandDescriptionError) as caught:
        load_hand(hand / "hand.xacro", package_dirs=[tmp_path / "shared"])
    assert "outside the hand's folder" in caught.value.problems[0].message
    desc = load_hand(
        hand / "hand.xacro", package_dirs=[tmp_path / "shared"], allow_outside_includes=True
    )
    assert len(desc.joints) == 2


# --- safety ----------------------------------------------------------------------------------


@pytest.mark.parametrize("fixture", ["billion_laughs.urdf", "external_entity.urdf"])
def test_entity_declarations_are_refused_without_expansion(fixture: str) -> None:
    with pytest.raises(HandDescriptionError) as caught:
        load_hand(DATA / fixture)
    (problem,) = caught.value.problems
    assert (problem.file, problem.line) == (str(DATA / fixture), 3)
    assert "declares XML entities" in problem.message
    assert "root:" not in str(caught.value)  # /etc/passwd was not read


def test_entities_in_a_sidecar_are_refused(tmp_path: Path) -> None:
    sidecar = tmp_path / "evil.xml"
    sidecar.write_bytes((DATA / "external_entity.urdf").read_bytes())
    with pytest.raises(HandDescriptionError) as caught:
        load_hand(TWO_FINGER, annotations=sidecar)
    (problem,) = caught.value.problems
    assert problem.file == str(sidecar) and "declares XML entities" in problem.message


def test_entities_in_a_xacro_include_are_refused(tmp_path: Path) -> None:
    (tmp_path / "evil.xacro").write_bytes((DATA / "external_entity.urdf").read_bytes())
    (tmp_path / "hand.xacro").write_text(
        '<robot name="h" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        '<xacro:include filename="evil.xacro"/><link name="palm"/></robot>'
    )
    with pytest.raises(HandDescriptionError) as caught:
        load_hand(tmp_path / "hand.xacro")
    (problem,) = caught.value.problems
    assert problem.file == str(tmp_path / "evil.xacro")
    assert "declares XML entities" in problem.message


def test_utf16_entity_declaration_is_refused(tmp_path: Path) -> None:
    urdf = tmp_path / "utf16.urdf"
    urdf.write_bytes((DATA / "external_entity.urdf").read_text().encode("utf-16"))
    with pytest.raises(HandDescriptionError, match="declares XML entities"):
        load_hand(urdf)


def test_missing_xacrodoc_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "xacrodoc", None)
    with pytest.raises(HandDescriptionError) as caught:
        load_hand(DATA / "xacro" / "hand.xacro")
    assert "pip install underact[xacro]" in caught.value.problems[0].message


# --- example-robot-data ----------------------------------------------------------------------


def allegro_urdf() -> Path:
    distribution = metadata.distribution("example-robot-data")
    for file in distribution.files or []:
        if str(file).endswith("allegro_hand_description/urdf/allegro_right_hand.urdf"):
            return Path(str(distribution.locate_file(file)))
    pytest.skip("example-robot-data has no allegro_right_hand.urdf")


def test_allegro_hand_loads_as_a_plain_hand() -> None:
    desc = load_hand(allegro_urdf())
    assert not desc.annotated
    assert len(desc.movable_joints) == 16
    assert len(desc.tendons) == 16 and {t.route for t in desc.tendons} == {"direct"}
    assert len(desc.pads) == 4
    assert all(p.shape == "sphere" and p.radius == 0.0 for p in desc.pads)
    assert desc.motion == "spatial"


# --- types and docs --------------------------------------------------------------------------


def test_default_pad_and_tendon_types_are_plain_data() -> None:
    desc = load_hand(TWO_FINGER)
    assert isinstance(desc.pads[0], PadAnnotation)
    assert isinstance(desc.tendons[0], TendonAnnotation)
    assert desc.joint("left_distal").parent == "left_proximal_link"


def test_hand_format_doc_is_current() -> None:
    text = DOC.read_text(encoding="utf-8")
    assert update_doc(text) == text, (
        "docs/hand-format.md is out of date: run python -m underact.description docs/hand-format.md"
    )


def test_update_doc_needs_the_markers() -> None:
    with pytest.raises(ValueError, match="GENERATED"):
        update_doc("# no markers")


def test_schema_markdown_lists_every_joint_model_and_element() -> None:
    text = schema_markdown()
    for name in registry.joints.names():
        assert f"### Joint model `{name}`" in text
    for tag in ("hand", "tendon", "pulley", "via", "pad"):
        assert f"### `<underact:{tag}>`" in text
    assert "| `stiffness` | N·m/rad | yes |" in text  # from SpringRevolute.params


def test_doc_example_loads(tmp_path: Path) -> None:
    text = DOC.read_text(encoding="utf-8")
    example = text.split("```xml\n", 1)[1].split("```", 1)[0]
    urdf = tmp_path / "example.urdf"
    urdf.write_text(example)
    desc = load_hand(urdf)
    assert desc.annotated and desc.pads and desc.tendons
