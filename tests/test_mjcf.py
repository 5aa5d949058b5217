"""MJCF hands: the description read from a MuJoCo file, checked against the file by hand.

* ``tests/data/mjcf/two_finger.xml``: every field of the description, the link frames and
  tendon lengths against an independent planar forward kinematics of the MJCF (MuJoCo's
  semantics: a hinge at ``pos`` turns its body about that point; degrees by default), and
  mobility and report through the CLI;
* ``robotiq-2f85`` (Menagerie's ``2f85.xml``): bodies, springs, the fixed tendon, the coupling
  and the two loops, and an independent closed-form solution of its linkage (jaw gap against
  driver angle) to compare with the model's free closing once loop rows exist;
* refusals: one line at ``file:line`` for what is not supported, and the untrusted-input
  rules (entities, includes outside the folder, meshes outside the folder, bounded reads).
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import underact
from underact.cli.main import main
from underact.description import load_hand, load_hand_from_text, write_annotations
from underact.description.types import CouplingAnnotation, LoopAnnotation
from underact.errors import HandDescriptionError
from underact.grasp import Grasp
from underact.hands import bundled_hands
from underact.objects import parse_object

DATA = Path(__file__).parent / "data" / "mjcf"
TWO_FINGER = DATA / "two_finger.xml"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# ---------------------------------------------------------------- the two-finger gripper
def test_two_finger_description_fields() -> None:
    desc = load_hand(TWO_FINGER)
    file = str(TWO_FINGER)
    assert desc.name == "two_finger" and desc.urdf_path == TWO_FINGER
    assert desc.root_link == "palm" and desc.motion == "planar" and desc.annotated
    assert desc.links == ("palm", "left_proximal", "left_distal", "right_proximal", "right_distal")
    assert desc.object_xyz == (0.0, 0.08, 0.0)  # <custom><numeric name="underact_object_xyz">
    joints = {j.name: j for j in desc.joints}
    assert list(joints) == [
        "left_proximal_joint",
        "left_distal_joint",
        "right_proximal_joint",
        "right_distal_joint",
    ]
    deg = math.pi / 180
    lp = joints["left_proximal_joint"]
    assert (lp.type, lp.parent, lp.child, lp.axis) == (
        "revolute",
        "palm",
        "left_proximal",
        (0.0, 0.0, -1.0),
    )
    assert lp.xyz == (-0.015, 0.02, 0.0)
    assert lp.rpy == pytest.approx((0.0, 0.0, 30 * deg), abs=1e-15)  # euler="0 0 30", degrees
    assert (lp.lower, lp.upper) == (0.0, pytest.approx(90 * deg))  # range="0 90" of the default
    assert lp.source.file == file and lp.source.line == 21
    rd = joints["right_distal_joint"]
    # The joint sits at pos="0 0.002 0" of its body: the URDF joint origin is there.
    assert rd.xyz == pytest.approx((0.0, 0.052, 0.0), abs=1e-15)
    assert rd.axis == (0.0, 0.0, 1.0) and rd.rpy == (0.0, 0.0, 0.0)
    springs = {m.joint: (m.model, m.params) for m in desc.joint_models}
    assert springs == {
        "left_proximal_joint": ("spring_revolute", {"stiffness": 0.044, "rest": 0.0}),
        "left_distal_joint": ("spring_revolute", {"stiffness": 0.195, "rest": 10 * deg}),
        "right_proximal_joint": ("spring_revolute", {"stiffness": 0.044, "rest": 0.0}),
        "right_distal_joint": ("spring_revolute", {"stiffness": 0.195, "rest": 10 * deg}),
    }
    left, right = desc.tendons
    assert (left.name, left.route) == ("left_motor", "fixed")  # named after its actuator
    assert left.coefficients == (("left_proximal_joint", 0.009), ("left_distal_joint", 0.00425))
    assert (left.pulleys, left.rest_length) == ((), 0.0)
    assert (right.name, right.route) == ("right_motor", "via_point")
    vias = [(v.link, v.xyz) for v in right.via_points]
    assert vias[0] == ("palm", (0.002, 0.0, 0.0))
    assert vias[1] == ("right_proximal", (-0.007, 0.045, 0.0))
    # a site of a body whose joint is at pos="0 0.002 0": shifted into the link (joint) frame
    assert vias[2][0] == "right_distal" and vias[2][1] == pytest.approx((-0.006, 0.018, 0.0))
    pads = {p.name: p for p in desc.pads}
    assert set(pads) == {"left_distal", "right_distal"}  # capsules on the leaf bodies
    lpad = pads["left_distal"]
    # a planar capsule tip: the half circle of radius 6 mm about the far end of the capsule
    # (0, 30 mm) facing the other finger (+x of the link at zero angles: the link is turned
    # 30° but the in-plane direction to the other tip is still +x in the link frame? no:
    # checked numerically below through the root frame instead).
    assert (lpad.link, lpad.shape, lpad.radius) == ("left_distal", "cylinder", 0.006)
    assert lpad.length == pytest.approx(math.pi * 0.006)
    centre = np.array(lpad.xyz) - 0.006 * np.array(lpad.normal)
    assert centre == pytest.approx([0.0, 0.03, 0.0], abs=1e-15)
    assert desc.couplings == () and desc.loops == ()


def _mjcf_planar_fk(q: dict[str, float]) -> dict[str, np.ndarray]:
    """World (palm) positions of the two_finger sites and tips, by MuJoCo's rules, by hand.

    A body at ``pos`` turned by ``euler z`` (degrees) in its parent; a hinge at ``pos`` (body
    frame) about ±z turns the body about that point: T = T_local · Tr(p)·Rz(±q)·Tr(−p).
    """

    def rz(angle: float) -> np.ndarray:
        c, s = math.cos(angle), math.sin(angle)
        return np.array([[c, -s], [s, c]])

    def child(parent: tuple[np.ndarray, np.ndarray], pos, euler_deg, joint_pos, sign, angle):
        r_p, p_p = parent
        r = r_p @ rz(math.radians(euler_deg))
        p = p_p + r_p @ np.asarray(pos)
        jp = np.asarray(joint_pos)
        r_j = rz(sign * angle)
        return r @ r_j, p + r @ (jp - r_j @ jp)

    palm = (np.eye(2), np.zeros(2))
    lp = child(palm, (-0.015, 0.02), 30, (0, 0), -1, q["left_proximal_joint"])
    ld = child(lp, (0, 0.05), 0, (0, 0), -1, q["left_distal_joint"])
    rp = child(palm, (0.015, 0.02), -30, (0, 0), 1, q["right_proximal_joint"])
    rd = child(rp, (0, 0.05), 0, (0, 0.002), 1, q["right_distal_joint"])

    def at(frame: tuple[np.ndarray, np.ndarray], xy) -> np.ndarray:
        return frame[1] + frame[0] @ np.asarray(xy)

    return {
        "right_anchor": at(palm, (0.002, 0)),
        "right_proximal_guide": at(rp, (-0.007, 0.045)),
        "right_distal_anchor": at(rd, (-0.006, 0.02)),
        "left_tip_end": at(ld, (0, 0.03)),
        "right_tip_end": at(rd, (0, 0.03)),
    }


def test_two_finger_frames_and_tendons_follow_mujoco_semantics() -> None:
    hand = underact.load_hand(TWO_FINGER)
    grasp = Grasp(hand, parse_object("cylinder:diameter=25mm"))
    names = [j.name for j in hand.description.joints]
    rng = np.random.default_rng(7)
    for _ in range(5):
        theta = rng.uniform(0.0, 1.2, size=4)
        q_mj = dict(zip(names, theta, strict=True))
        expected = _mjcf_planar_fk(q_mj)
        q = grasp.initial_guess()
        q[: hand.n_theta] = theta
        state = grasp.state(q, order=1)

        def world(link: str, xyz: tuple[float, float, float], state=state) -> np.ndarray:
            return state.point(hand.link_frame(link), np.asarray(xyz))[:2]

        desc = hand.description
        (_, right) = desc.tendons
        via = [world(v.link, v.xyz) for v in right.via_points]
        sites = ("right_anchor", "right_proximal_guide", "right_distal_anchor")
        for got, site in zip(via, sites, strict=True):
            assert got == pytest.approx(expected[site], abs=1e-12)
        pads = {p.name: p for p in desc.pads}
        for pad, end in (("left_distal", "left_tip_end"), ("right_distal", "right_tip_end")):
            p = pads[pad]
            centre = np.asarray(p.xyz) - p.radius * np.asarray(p.normal)
            assert world(p.link, tuple(centre)) == pytest.approx(expected[end], abs=1e-12)
        lengths = grasp.tendon_lengths(state)
        # fixed tendon: the input is MuJoCo's length Σ coef·q, sign and all
        assert lengths[0] == pytest.approx(0.009 * theta[0] + 0.00425 * theta[1], abs=1e-15)
        polyline = sum(
            float(np.linalg.norm(b - a))
            for a, b in zip(
                [expected["right_anchor"], expected["right_proximal_guide"]],
                [expected["right_proximal_guide"], expected["right_distal_anchor"]],
                strict=True,
            )
        )
        assert lengths[1] == pytest.approx(polyline, abs=1e-12)


def test_two_finger_map_text_rebuilds_the_same_hand() -> None:
    desc = load_hand(TWO_FINGER)
    again = load_hand_from_text(desc.urdf_xml, name="text")
    assert write_annotations(again) == write_annotations(desc)
    assert again.joints == tuple(
        replace(j, source=replace(j.source, file="text", line=again.joint(j.name).source.line))
        for j in desc.joints
    )
    assert again.links == desc.links and again.motion == desc.motion


def test_two_finger_mobility_and_report(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(
        capsys, "mobility", str(TWO_FINGER), "--object", "cylinder:diameter=25mm", "--json"
    )
    assert code == 0, err
    mobility = json.loads(out)
    # 4 joints + 3 object − 2 rolling contacts × 2 − 2 tendons = 1, and the rank agrees
    assert (mobility["hand_dof"], mobility["actuators"], mobility["grubler"]) == (4, 2, 1)
    assert (mobility["instantaneous"], mobility["overconstraint"]) == (1, 0)
    code, out, err = run(
        capsys, "report", str(TWO_FINGER), "--object", "cylinder:diameter=25mm", "--json"
    )
    assert code == 0, err
    report = json.loads(out)
    assert report["equilibrium"]["converged"]
    assert report["equilibrium"]["constraint_violation"] < 1e-10


# ---------------------------------------------------------------- Robotiq 2F-85
def test_robotiq_2f85_is_bundled_with_its_licence_and_card() -> None:
    entry = bundled_hands()["robotiq-2f85"]
    folder = entry.path.parent
    assert entry.path.name == "2f85.xml"
    assert "ROS-Industrial" in (folder / "LICENSE").read_text(encoding="utf-8")
    card = (folder / "README.md").read_text(encoding="utf-8")
    assert "2f85.xml" in card and "BSD-2-Clause" in card


def test_robotiq_2f85_description() -> None:
    desc = load_hand(bundled_hands()["robotiq-2f85"].path)
    file = str(bundled_hands()["robotiq-2f85"].path)
    # the hand frame: Menagerie's world turned so that the joint axes are its z (planar)
    assert desc.root_link == "hand_frame" and desc.motion == "planar"
    assert len(desc.movable_joints) == 8
    joints = {j.name: j for j in desc.joints}
    mount = joints["base_mount_fixed"]
    assert mount.xyz == (0.0, 0.007, 0.0)
    assert mount.rpy == pytest.approx((-math.pi / 2, 0.0, 0.0), abs=1e-15)
    base = joints["base_fixed"]
    assert base.type == "fixed" and base.xyz == (0.0, 0.0, 0.0038)
    assert base.rpy == pytest.approx((0.0, 0.0, -math.pi / 2), abs=1e-15)  # quat="1 0 0 -1"
    driver = joints["right_driver_joint"]
    assert driver.xyz == (0.0, 0.0306011, 0.054904) and driver.axis == (1.0, 0.0, 0.0)
    assert (driver.lower, driver.upper) == (0.0, 0.8)
    follower = joints["right_follower_joint"]
    # class "follower": the joint at pos="0 -0.018 0.0065" of a body at pos="0 0.055 0.0375"
    assert follower.xyz == pytest.approx((0.0, 0.037, 0.044), abs=1e-15)
    assert (follower.lower, follower.upper) == (-0.872664, 0.872664)
    assert joints["left_driver_joint"].rpy == pytest.approx((0.0, 0.0, math.pi))  # quat 0 0 0 1
    springs = {m.joint: m.params for m in desc.joint_models}
    assert springs == {
        "right_spring_link_joint": {"stiffness": 0.05, "rest": 2.62},
        "left_spring_link_joint": {"stiffness": 0.05, "rest": 2.62},
    }
    (tendon,) = desc.tendons
    assert (tendon.name, tendon.route) == ("fingers_actuator", "fixed")
    assert tendon.coefficients == (("right_driver_joint", 0.5), ("left_driver_joint", 0.5))
    assert desc.couplings == (
        CouplingAnnotation(
            "right_driver_joint", "left_driver_joint", 1.0, 0.0, desc.couplings[0].source
        ),
    )
    assert desc.couplings[0].source.file == file
    right, left = desc.loops
    assert isinstance(right, LoopAnnotation) and right.kind == "point"
    assert (right.link_a, right.link_b, left.link_a, left.link_b) == (
        "right_follower",
        "right_coupler",
        "left_follower",
        "left_coupler",
    )
    # anchor 0 0 0 of the follower body, whose link frame is at its joint (0, −18, 6.5) mm
    assert right.xyz_a == pytest.approx((0.0, 0.018, -0.0065), abs=1e-15)
    # the same point in the coupler at zero angles: C − B = (0, 68.2 − 62.1011, 98.4 − 50.804) mm
    assert right.xyz_b == pytest.approx((0.0, 0.0060989, 0.047596), abs=1e-15)
    assert left.xyz_a == right.xyz_a and left.xyz_b == pytest.approx(right.xyz_b)
    pads = {p.name: p for p in desc.pads}
    assert set(pads) == {"right_silicone_pad", "left_silicone_pad"}
    # the inner face of the two pad boxes (pos y −2.6 mm, half-size 4 mm), 37.5 × 22 mm; in a
    # planar hand s runs along the face turned +90° from the normal about the hand's z
    right, left = pads["right_silicone_pad"], pads["left_silicone_pad"]
    assert (right.shape, right.xyz, right.normal, right.tangent) == (
        "flat",
        (0.0, -0.0066, 0.0375),
        (0.0, -1.0, 0.0),
        (0.0, 0.0, -1.0),
    )
    assert (left.shape, left.xyz, left.normal, left.tangent) == (
        "flat",
        (0.0, -0.0066, 0.0),
        (0.0, -1.0, 0.0),
        (0.0, 0.0, 1.0),
    )
    assert (right.length, right.width) == (0.0375, 0.022)
    assert desc.object_xyz == (0.0, 0.1415, 0.0)


def test_robotiq_2f85_loops_close_at_zero_angles() -> None:
    """The two points of each loop coincide in the model at zero joint angles (the MJCF pose)."""
    hand = underact.load_hand("robotiq-2f85")
    data = hand.pin_model.createData()
    pin.framesForwardKinematics(hand.pin_model, data, hand.q_neutral)
    for loop in hand.description.loops:
        a = data.oMf[hand.link_frame(loop.link_a)].act(np.asarray(loop.xyz_a))
        b = data.oMf[hand.link_frame(loop.link_b)].act(np.asarray(loop.xyz_b))
        assert a == pytest.approx(b, abs=1e-15)


def test_robotiq_2f85_map_text_never_loses_its_loops() -> None:
    """A map stores the URDF text: rebuilt, the hand has its loops and tendon, or is refused."""
    desc = load_hand(bundled_hands()["robotiq-2f85"].path)
    assert (
        b"<underact:loop " in desc.urdf_xml and b'<mimic joint="left_driver_joint"' in desc.urdf_xml
    )
    again = load_hand_from_text(desc.urdf_xml, name="text")
    assert [(lp.link_a, lp.xyz_a, lp.link_b, lp.xyz_b) for lp in again.loops] == [
        (lp.link_a, lp.xyz_a, lp.link_b, lp.xyz_b) for lp in desc.loops
    ]
    assert [(c.follower, c.leader, c.multiplier) for c in again.couplings] == [
        (c.follower, c.leader, c.multiplier) for c in desc.couplings
    ]
    assert [(t.name, t.route, t.coefficients) for t in again.tendons] == [
        ("fingers_actuator", "fixed", (("right_driver_joint", 0.5), ("left_driver_joint", 0.5)))
    ]
    assert write_annotations(again) == write_annotations(desc)  # the fixed route round-trips


# The independent computation of the 2F-85 linkage (right finger, base frame, y–z plane [m]),
# from the MJCF's body and joint positions: A the driver pivot, D the spring-link pivot on the
# base; C the follower origin (the connect point), E the follower pivot on the spring link.
_A = np.array([0.0306011, 0.054904])
_D = np.array([0.0132, 0.0609])
_C0 = _D + np.array([0.055, 0.0375])
_E0 = _C0 + np.array([-0.018, 0.0065])
#: The pad face's reference point in the follower frame: the follower → pad offset, then the
#: inner face of the pad boxes (y −2.6 − 4 mm), at the boxes' lower end.
_FACE = np.array([-0.0189 - 0.0066, 0.01352])


def _rot(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def four_bar_gap(driver: float) -> tuple[float, float]:
    """Jaw gap [m] between the pad faces, and the spring-link angle [rad], at a driver angle.

    In free closing the spring link's preload keeps the coupler joint on its stop at 0, so the
    driver and coupler are one body and the finger is the four-bar A–C–E–D: C turns about A
    with the driver; E is where the circle about D (radius |E0 − D|) meets the circle about C
    (radius |E0 − C0|), on the branch of the assembled pose; the follower turns by the change
    of direction of C→E. Positive angles about the joint axis +x turn y toward z. Both fingers
    are mirror images (the left one's bodies are turned by 180° about z), so the gap is twice
    the face's y.
    """
    c = _A + _rot(driver) @ (_C0 - _A)
    r_de, r_ce = float(np.linalg.norm(_E0 - _D)), float(np.linalg.norm(_E0 - _C0))
    d = float(np.linalg.norm(c - _D))
    along = (r_de**2 - r_ce**2 + d**2) / (2 * d)
    height = math.sqrt(r_de**2 - along**2)
    u = (c - _D) / d
    normal = np.array([-u[1], u[0]])
    candidates = [_D + along * u + s * height * normal for s in (1.0, -1.0)]
    reference = _D + _rot(driver) @ (_E0 - _D)  # near the assembled branch
    e = min(candidates, key=lambda p: float(np.linalg.norm(p - reference)))
    v0, v = _E0 - _C0, e - c
    turn = math.atan2(v[1], v[0]) - math.atan2(v0[1], v0[0])
    face = c + _rot(turn) @ _FACE
    spring = math.atan2(*(e - _D)[::-1]) - math.atan2(*(_E0 - _D)[::-1])
    return 2.0 * float(face[0]), spring


def test_four_bar_solution_is_a_closed_loop_and_a_parallel_jaw() -> None:
    """The closed-form four-bar keeps its link lengths and runs from about 85 mm to 0."""
    gap0, spring0 = four_bar_gap(0.0)
    assert gap0 == pytest.approx(0.0854, abs=1e-9) and spring0 == pytest.approx(0.0, abs=1e-15)
    gaps = [four_bar_gap(t)[0] for t in np.linspace(0.0, 0.8, 17)]
    assert all(b < a for a, b in itertools.pairwise(gaps))  # closes monotonically
    assert abs(gaps[-1]) < 1e-3  # the faces meet at the driver's range end (0.8 rad)
    # finite-difference check that the solution moves along the loop: |C−E|, |E−D| constant
    for t in (0.1, 0.45, 0.7):
        c = _A + _rot(t) @ (_C0 - _A)
        gap, spring = four_bar_gap(t)
        e = _D + _rot(spring) @ (_E0 - _D)
        assert float(np.linalg.norm(e - c)) == pytest.approx(float(np.linalg.norm(_E0 - _C0)))
        assert gap > 0


def test_robotiq_2f85_free_closing_matches_the_four_bar() -> None:
    from underact.grasping import free_hand_equilibrium

    hand = underact.load_hand("robotiq-2f85")
    grasp = Grasp(hand, parse_object("cylinder:diameter=40mm"))
    q = grasp.initial_guess()
    q[: hand.n_theta] = 0.0  # the MJCF's pose: every loop closed, the drivers at 0
    pads = {p.name: p for p in hand.description.pads}
    coupler = [j.name for j in hand.description.joints if j.type != "fixed"].index(
        "right_coupler_joint"
    )
    checked = 0
    for driver in np.arange(0.05, 0.751, 0.05):  # continuation from the open hand
        # the input is MuJoCo's tendon length α = ½ q_r + ½ q_l [rad] (a fixed tendon)
        eq = free_hand_equilibrium(grasp, np.array([driver]), q)
        q = eq.q
        if round(driver / 0.05) % 4 != 2:  # compare at 0.1, 0.3, 0.5, 0.7 rad
            continue
        checked += 1
        state = grasp.state(q, order=1)
        # the lower end of each face (z = 0 of *_silicone_pad), as in four_bar_gap; the jaw
        # closes along the hand frame's x (the base's y), the right finger on +x
        ends = {}
        for name in ("right_silicone_pad", "left_silicone_pad"):
            pad = pads[name]
            low = min(
                (np.asarray(pad.xyz), np.asarray(pad.xyz) + pad.length * np.asarray(pad.tangent)),
                key=lambda p: float(p[2]),
            )
            ends[name] = state.point(hand.link_frame(pad.link), low)
        expected, _ = four_bar_gap(driver)
        gap = float(ends["right_silicone_pad"][0] - ends["left_silicone_pad"][0])
        assert gap == pytest.approx(expected, abs=1e-6)
        assert q[coupler] == pytest.approx(0.0, abs=1e-6)  # the coupler on its stop
    assert checked == 4


# ---------------------------------------------------------------- refusals and safety
MINI = """<mujoco model="mini">
  <worldbody>
    <body name="palm">
      <body name="finger" pos="0 0.02 0">
        <joint name="knuckle" axis="0 0 1" range="0 90"/>
        <geom type="sphere" size="0.005" pos="0 0.04 0"/>
        <site name="tip" pos="0 0.04 0"/>
      </body>
      <site name="base" pos="0.005 0 0"/>
    </body>
  </worldbody>
  <!--MORE-->
</mujoco>
"""


def problems(tmp_path: Path, more: str = "", text: str = MINI) -> list[str]:
    path = tmp_path / "hand.xml"
    path.write_text(text.replace("<!--MORE-->", more), encoding="utf-8")
    with pytest.raises(HandDescriptionError) as raised:
        load_hand(path)
    lines = str(raised.value).splitlines()
    assert all(line.startswith(str(path)) for line in lines), lines
    return lines


@pytest.mark.parametrize(
    ("weld", "xyz_a", "xyz_b", "rpy"),
    [  # at the reference pose: palm's origin seen from the finger
        ('body1="finger" body2="palm"', (0.0, -0.02, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
        (  # the anchor on body2, its image on body1 at the reference pose
            'body1="finger" body2="palm" anchor="0.01 0 0"',
            (0.01, -0.02, 0.0),
            (0.01, 0.0, 0.0),
            (0.0, 0.0, 0.0),
        ),
        (  # relpose: body2 at (0, 0.03, 0) in body1, turned a quarter about z
            'body1="finger" body2="palm" anchor="0.01 0 0" relpose="0 0.03 0 1 0 0 1"',
            (0.0, 0.04, 0.0),
            (0.01, 0.0, 0.0),
            (0.0, 0.0, math.pi / 2),
        ),
        ('body1="finger"', (0.0, -0.02, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),  # the world
    ],
)
def test_mjcf_weld_is_a_weld_loop(
    tmp_path: Path, weld: str, xyz_a: tuple[float, ...], xyz_b: tuple[float, ...], rpy: tuple
) -> None:
    from underact.grasp import Grasp
    from underact.model import HandModel
    from underact.objects import ObjectShape

    path = tmp_path / "hand.xml"
    path.write_text(
        MINI.replace("<!--MORE-->", f"<equality><weld name='w' {weld}/></equality>"),
        encoding="utf-8",
    )
    desc = load_hand(path)
    (loop,) = desc.loops
    assert (loop.name, loop.kind, loop.link_a, loop.link_b) == ("w", "weld", "finger", "palm")
    np.testing.assert_allclose(loop.xyz_a, xyz_a, atol=1e-15)
    np.testing.assert_allclose(loop.xyz_b, xyz_b, atol=1e-15)
    np.testing.assert_allclose(loop.rpy, rpy, atol=1e-15)
    assert loop.source.line == 12
    grasp = Grasp(HandModel(desc), ObjectShape("sphere", 0.01, 0.02), None)
    assert desc.motion == "planar" and grasp.n_closure_rows == 3  # x, y, rz
    if "relpose" not in weld:  # the reference pose closes the weld
        q = grasp.initial_guess()
        assert np.max(np.abs(grasp.closure_residual(grasp.state(q, order=1)))) < 1e-15


def test_mini_hand_loads(tmp_path: Path) -> None:
    path = tmp_path / "hand.xml"
    path.write_text(MINI.replace("<!--MORE-->", ""), encoding="utf-8")
    desc = load_hand(path)
    (tendon,) = desc.tendons  # no actuator: every joint is an input, as in a plain URDF
    assert (tendon.name, tendon.route, tendon.joint) == ("knuckle", "direct", "knuckle")
    (pad,) = desc.pads
    assert (pad.name, pad.shape, pad.radius) == ("finger", "cylinder", 0.005)


@pytest.mark.parametrize(
    ("more", "line", "phrase"),
    [
        (
            '<equality><tendon tendon1="t"/></equality>',
            12,
            "<equality><tendon> is not supported",
        ),
        (
            '<equality><weld site1="base" site2="tip"/></equality>',
            12,
            "a weld between sites is not supported",
        ),
        (
            '<equality><weld body1="finger" torquescale="0"/></equality>',
            12,
            "a weld without its torque is a connect",
        ),
        (
            '<equality><weld body1="finger" relpose="0 0 1"/></equality>',
            12,
            "relpose='0 0 1': expected 7 numbers",
        ),
        (
            '<equality><joint joint1="knuckle" joint2="knuckle" polycoef="0 1 0.5 0 0"/>'
            "</equality>",
            12,
            "only a linear coupling",
        ),
        (
            '<tendon><spatial name="t"><site site="base"/><geom geom="ball" sidesite="tip"/>'
            '<site site="tip"/></spatial></tendon><actuator><motor tendon="t"/></actuator>',
            12,
            "unknown geom 'ball'",
        ),
        ('<actuator><motor site="tip"/></actuator>', 12, "an actuator on a site"),
        (
            '<tendon><fixed name="t" range="0 1"><joint joint="knuckle"/></fixed></tendon>',
            12,
            "tendon length limit",
        ),
        ('<actuator><motor joint="nope"/></actuator>', 12, "unknown joint 'nope'"),
        ("<flex/>", 12, "<flex> is not supported"),
    ],
)
def test_unsupported_is_refused_at_its_line(
    tmp_path: Path, more: str, line: int, phrase: str
) -> None:
    found = problems(tmp_path, more)
    assert len(found) == 1, found
    assert f"hand.xml:{line}:" in found[0] and phrase in found[0], found


def test_wrapping_sphere_is_refused(tmp_path: Path) -> None:
    text = MINI.replace(
        '<geom type="sphere" size="0.005" pos="0 0.04 0"/>',
        '<geom type="sphere" size="0.005" pos="0 0.04 0"/><geom name="ball" size="0.003"/>',
    )
    more = (
        '<tendon><spatial name="t"><site site="base"/><geom geom="ball" sidesite="tip"/>'
        '<site site="tip"/></spatial></tendon><actuator><motor tendon="t"/></actuator>'
    )
    (found,) = problems(tmp_path, more, text)
    assert "hand.xml:12:" in found and "wrapping a sphere geom is not supported" in found


@pytest.mark.parametrize(
    ("old", "new", "phrase"),
    [
        (
            '<joint name="knuckle" axis="0 0 1" range="0 90"/>',
            '<joint name="knuckle" type="ball"/>',
            "joint type 'ball' is not supported",
        ),
        ('<joint name="knuckle" axis="0 0 1" range="0 90"/>', "<freejoint/>", "a free joint"),
        (
            '<joint name="knuckle" axis="0 0 1" range="0 90"/>',
            '<joint name="knuckle" type="slide" axis="1 0 0"/>',
            "an unlimited slide joint",
        ),
        (
            '<body name="finger" pos="0 0.02 0">',
            '<body name="finger" pos="0 20 0">',
            "implausible in a hand",
        ),
    ],
)
def test_unsupported_joints_and_units(tmp_path: Path, old: str, new: str, phrase: str) -> None:
    found = problems(tmp_path, text=MINI.replace(old, new))
    assert any(phrase in line for line in found), found


def test_wrapping_cylinder_is_a_pulley_with_the_sign_of_its_side(tmp_path: Path) -> None:
    """A tendon from a palm site around a 4 mm cylinder on the knuckle to a finger site.

    The two sites are 3 mm off the axis line on the sidesite's side, so the straight path cuts
    the drum and the tendon wraps it. Independent check: in the plane, the wrapped length is
    the two tangent segments plus the arc between the tangent points on that side; its rate
    against the joint angle, by central differences, is −radius (underact's pulley: a = rest −
    r·θ): flexing (+z) shortens a tendon on the −x side and lengthens one on the +x side.
    """
    for side_x, closes in ((-0.01, True), (0.01, False)):
        offset = 0.3 * side_x
        text = (
            MINI.replace(
                '<site name="tip" pos="0 0.04 0"/>',
                f'<site name="tip" pos="{offset} 0.04 0"/>'
                '<geom name="drum" type="cylinder" size="0.004 0.002"/>'
                f'<site name="side" pos="{side_x} 0 0"/>',
            )
            .replace(
                '<site name="base" pos="0.005 0 0"/>', f'<site name="base" pos="{offset} 0 0"/>'
            )
            .replace('<body name="finger" pos="0 0.02 0">', '<body name="finger" pos="0 0.02 0">')
        )
        more = (
            '<tendon><spatial name="t"><site site="base"/><geom geom="drum" sidesite="side"/>'
            '<site site="tip"/></spatial></tendon><actuator><motor tendon="t"/></actuator>'
        )
        path = tmp_path / "wrap.xml"
        path.write_text(text.replace("<!--MORE-->", more), encoding="utf-8")
        (tendon,) = load_hand(path).tendons
        (pulley,) = tendon.pulleys
        assert (tendon.route, pulley.joint) == ("pulley", "knuckle")
        h = 1e-6
        rate = (_wrapped_length(side_x, h) - _wrapped_length(side_x, -h)) / (2 * h)
        assert -pulley.radius == pytest.approx(rate, rel=1e-6)
        assert (pulley.radius > 0) == closes


def _wrapped_length(side_x: float, angle: float) -> float:
    """Planar length from the palm site (0.3·side_x, −20 mm) from the knuckle, around the drum
    (radius 4 mm on the knuckle axis) on the side of ``side_x``, to the finger site
    (0.3·side_x, 40 mm) turned by ``angle`` about +z [m]."""
    r = 0.004
    p = np.array([0.3 * side_x, -0.02])
    c, s = math.cos(angle), math.sin(angle)
    q = np.array([[c, -s], [s, c]]) @ np.array([0.3 * side_x, 0.04])
    side = math.atan2(0.0, side_x)

    def tangent_angle(point: np.ndarray) -> float:
        phi, beta = math.atan2(point[1], point[0]), math.acos(r / float(np.linalg.norm(point)))
        return max((phi + beta, phi - beta), key=lambda a: math.cos(a - side))

    turn = tangent_angle(q) - tangent_angle(p)
    arc = abs(math.atan2(math.sin(turn), math.cos(turn)))
    return math.sqrt(float(p @ p) - r * r) + math.sqrt(float(q @ q) - r * r) + r * arc


def test_entities_are_refused(tmp_path: Path) -> None:
    text = '<?xml version="1.0"?>\n<!DOCTYPE m [<!ENTITY x "y">]>\n' + MINI.replace(
        "<!--MORE-->", ""
    )
    (found,) = problems(tmp_path, text=text)
    assert "hand.xml:2:" in found and "entities" in found


def test_include_outside_the_folder_is_refused(tmp_path: Path) -> None:
    outside = tmp_path / "outside.xml"
    outside.write_text("<mujoco><option/></mujoco>", encoding="utf-8")
    folder = tmp_path / "hand"
    folder.mkdir()
    found = problems(folder, '<include file="../outside.xml"/>')
    assert (
        len(found) == 1 and "hand.xml:12:" in found[0] and "outside the hand's folder" in found[0]
    )


def test_include_inside_the_folder_is_read_with_its_own_lines(tmp_path: Path) -> None:
    (tmp_path / "parts.xml").write_text(
        '<mujoco>\n<equality>\n<tendon tendon1="t"/>\n</equality>\n</mujoco>', encoding="utf-8"
    )
    path = tmp_path / "hand.xml"
    path.write_text(MINI.replace("<!--MORE-->", '<include file="parts.xml"/>'), encoding="utf-8")
    with pytest.raises(HandDescriptionError) as raised:
        load_hand(path)
    (line,) = str(raised.value).splitlines()
    assert line.startswith(f"{tmp_path / 'parts.xml'}:3:") and "<equality><tendon>" in line


def test_an_include_of_a_fifo_is_not_a_wait(tmp_path: Path) -> None:
    import os

    os.mkfifo(tmp_path / "pipe.xml")
    found = problems(tmp_path, '<include file="pipe.xml"/>')
    assert len(found) == 1 and "not a regular file" in found[0]


def test_mesh_outside_the_folder_is_refused(tmp_path: Path) -> None:
    (tmp_path / "secret.stl").write_bytes(b"solid x\nendsolid x\n")
    folder = tmp_path / "hand"
    folder.mkdir()
    text = MINI.replace(
        '<geom type="sphere" size="0.005" pos="0 0.04 0"/>',
        '<geom type="sphere" size="0.005" pos="0 0.04 0"/><geom type="mesh" mesh="m"/>',
    ).replace("<worldbody>", '<asset><mesh name="m" file="../secret.stl"/></asset>\n  <worldbody>')
    found = problems(folder, text=text)
    assert len(found) == 1 and "outside the hand's folder" in found[0], found


def test_mesh_inside_the_folder_is_drawn(tmp_path: Path) -> None:
    (tmp_path / "assets").mkdir()
    (tmp_path / "assets" / "part.stl").write_bytes(b"solid x\nendsolid x\n")
    text = (
        MINI.replace("<!--MORE-->", "")
        .replace(
            '<geom type="sphere" size="0.005" pos="0 0.04 0"/>',
            '<geom type="sphere" size="0.005" pos="0 0.04 0"/>'
            '<geom type="mesh" mesh="part" contype="0" conaffinity="0"/>',
        )
        .replace(
            "<worldbody>",
            '<compiler meshdir="assets"/><asset><mesh file="part.stl" scale="0.001 0.001 0.001"/>'
            "</asset>\n  <worldbody>",
        )
    )
    path = tmp_path / "hand.xml"
    path.write_text(text, encoding="utf-8")
    desc = load_hand(path)
    assert b'<mesh filename="assets/part.stl" scale="0.001 0.001 0.001"/>' in desc.urdf_xml


def test_a_urdf_named_xml_still_loads_as_a_urdf(tmp_path: Path) -> None:
    urdf = bundled_hands()["ihy-pinch-simple"].path
    path = tmp_path / "hand.xml"
    path.write_bytes(urdf.read_bytes())
    assert load_hand(path).name == "ihy-pinch-simple"


def test_an_include_bomb_is_bounded(tmp_path: Path) -> None:
    """Each file includes the next ten times: 10**6 copies if expanded; refused within seconds."""
    for level in range(6):
        body = "".join(f'<include file="level{level + 1}.xml"/>' for _ in range(10))
        (tmp_path / f"level{level}.xml").write_text(f"<mujoco>{body}</mujoco>", encoding="utf-8")
    (tmp_path / "level6.xml").write_text("<mujoco>" + "<option/>" * 50 + "</mujoco>")
    path = tmp_path / "hand.xml"
    path.write_text(MINI.replace("<!--MORE-->", '<include file="level0.xml"/>'), encoding="utf-8")
    with pytest.raises(HandDescriptionError) as raised:
        load_hand(path)
    found = str(raised.value).splitlines()
    assert any("more than 1,000 includes" in line for line in found), found[:3]
    assert len(found) < 50


def test_a_sidecar_replaces_what_the_reader_derives(tmp_path: Path) -> None:
    desc = load_hand(TWO_FINGER)
    sidecar = tmp_path / "two_finger.underact.xml"
    sidecar.write_bytes(write_annotations(desc).replace(b"0.009", b"0.008"))
    again = load_hand(TWO_FINGER, annotations=sidecar)
    assert again.annotation_path == sidecar
    assert [c for _, c in again.tendons[0].coefficients] == [0.008, 0.00425]
    shown = [(p.name, p.shape, p.xyz, p.normal, p.length) for p in again.pads]
    assert shown == [(p.name, p.shape, p.xyz, p.normal, p.length) for p in desc.pads]
    assert b"underact:tendon" not in again.urdf_xml  # the converted URDF carries none itself


def test_tendon_defaults_apply_to_fixed_tendons(tmp_path: Path) -> None:
    """``<default><tendon stiffness>`` makes an unactuated fixed tendon elastic: refused."""
    text = MINI.replace("<worldbody>", '<default><tendon stiffness="5"/></default>\n  <worldbody>')
    more = '<tendon><fixed name="t"><joint joint="knuckle" coef="0.01"/></fixed></tendon>'
    (found,) = problems(tmp_path, more, text)
    assert "an elastic tendon" in found and "hand.xml:13:" in found


def test_robotiq_2f85_mobility_counts_its_loops_and_coupling(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """8 joints + 3 − 2·2 (rolling contacts) − 2·2 (loops) − 1 (coupling) − 1 (actuator) = 1."""
    code, out, err = run(
        capsys, "mobility", "robotiq-2f85", "--object", "cylinder:diameter=40mm", "--json"
    )
    assert code == 0, err
    mobility = json.loads(out)
    assert (mobility["hand_dof"], mobility["actuators"], mobility["grubler"]) == (8, 1, 1)
    assert (mobility["instantaneous"], mobility["overconstraint"]) == (1, 0)
    assert len(mobility["couplings"]) == 3  # the drivers' coupling and the two loops


@pytest.mark.parametrize(
    "orientation",
    [
        'euler="0 0 90"',
        'axisangle="0 0 1 90"',
        'quat="0.7071067811865476 0 0 0.7071067811865476"',
        'xyaxes="0 1 0 -1 0 0"',
    ],
)
def test_orientations_agree(tmp_path: Path, orientation: str) -> None:
    """One rotation (90° about z) written four ways gives one URDF joint origin."""
    text = MINI.replace(
        '<body name="finger" pos="0 0.02 0">', f'<body name="finger" pos="0 0.02 0" {orientation}>'
    )
    path = tmp_path / "hand.xml"
    path.write_text(text.replace("<!--MORE-->", ""), encoding="utf-8")
    (joint,) = load_hand(path).movable_joints
    assert joint.rpy == pytest.approx((0.0, 0.0, math.pi / 2), abs=1e-12)


def test_zaxis_and_extrinsic_euler(tmp_path: Path) -> None:
    def rotation(orientation: str, compiler: str = "") -> np.ndarray:
        text = MINI.replace(
            '<body name="finger" pos="0 0.02 0">',
            f'<body name="finger" pos="0 0.02 0" {orientation}>',
        ).replace("<worldbody>", f"{compiler}<worldbody>")
        path = tmp_path / "hand.xml"
        path.write_text(text.replace("<!--MORE-->", ""), encoding="utf-8")
        (joint,) = load_hand(path).movable_joints
        return pin.rpy.rpyToMatrix(*joint.rpy)

    # zaxis="1 0 0": the smallest rotation taking z to x, +90° about y
    assert rotation('zaxis="1 0 0"') == pytest.approx(pin.rpy.rpyToMatrix(0, math.pi / 2, 0))
    # extrinsic XYZ (a, b, c) = Rz(c)·Ry(b)·Rx(a) = intrinsic zyx (c, b, a)
    a, b, c = 20.0, -35.0, 50.0
    extrinsic = rotation(f'euler="{a} {b} {c}"', '<compiler eulerseq="XYZ"/>')
    intrinsic = rotation(f'euler="{c} {b} {a}"', '<compiler eulerseq="zyx"/>')
    expected = pin.rpy.rpyToMatrix(math.radians(a), math.radians(b), math.radians(c))
    assert extrinsic == pytest.approx(expected, abs=1e-12)
    assert intrinsic == pytest.approx(expected, abs=1e-12)


def test_two_joints_in_one_body_follow_mujoco(tmp_path: Path) -> None:
    """T = Tr(p1)·R1·Tr(−p1)·Tr(p2)·R2·Tr(−p2): each hinge turns the body about its own point."""
    text = MINI.replace(
        '<joint name="knuckle" axis="0 0 1" range="0 90"/>',
        '<joint name="knuckle" axis="0 0 1" range="0 90"/>'
        '<joint name="twist" pos="0.01 0 0" axis="0 1 0" range="-45 45"/>',
    )
    path = tmp_path / "hand.xml"
    path.write_text(text.replace("<!--MORE-->", ""), encoding="utf-8")
    hand = underact.load_hand(path)
    assert "finger.knuckle" in hand.description.links  # the massless link between the two
    data = hand.pin_model.createData()
    site = np.array([0.0, 0.04, 0.0])  # <site name="tip"> of the finger body
    for q1, q2 in ((0.3, -0.2), (1.1, 0.5)):
        theta = np.array([q1, q2])
        pin.framesForwardKinematics(hand.pin_model, data, hand.hand_q_pin(theta))
        offset = np.array([0.01, 0.0, 0.0])  # the finger's link frame is at its last joint
        got = data.oMf[hand.link_frame("finger")].act(site - offset)
        r1 = pin.utils.rotate("z", q1)
        r2 = pin.utils.rotate("y", q2)
        p1, p2 = np.zeros(3), offset
        body_origin, body_rot = np.array([0.0, 0.02, 0.0]), np.eye(3)
        # compose in the body frame: x ↦ p1 + R1 (p2 − p1 + R2 (x − p2))
        local = p1 + r1 @ (p2 - p1 + r2 @ (site - p2))
        assert got == pytest.approx(body_origin + body_rot @ local, abs=1e-12)


# ---------------------------------------------------------------- the 2F-85 grasps
def test_robotiq_2f85_closes_as_its_fixed_tendon_lengthens() -> None:
    from underact.grasping import closing_directions

    grasp = Grasp(underact.load_hand("robotiq-2f85"), parse_object("cylinder:diameter=40mm"))
    assert grasp.tendons[0].unit() == "angle"
    assert closing_directions(grasp).tolist() == [1.0]


def test_robotiq_2f85_pinches_a_40mm_cylinder_stably() -> None:
    """First contact at the driver angle where the closed-form jaw gap is 40 mm; the squeezed
    pinch is stable, symmetric, and its normal forces push."""
    from scipy.optimize import brentq

    from underact.report import build_report

    grasp = Grasp(underact.load_hand("robotiq-2f85"), parse_object("cylinder:diameter=40mm"))
    report = build_report(grasp, squeeze=0.02, rules=False)
    # the pads' lower ends are on the object at first contact only if the gap there is 40 mm
    # at the contact point; the driver angle lies between the closed-form gaps of 45 and 35 mm
    lo, hi = (brentq(lambda t, g=g: four_bar_gap(t)[0] - g, 0.0, 0.8) for g in (0.045, 0.035))
    assert lo < report.initial.alpha_touch[0] < hi
    assert report.stability.stable
    normals = [f.normal for f in report.stability.forces]
    assert normals[0] == pytest.approx(normals[1], rel=1e-9) and min(normals) > 0.0


def test_robotiq_2f85_cli_inputs_are_angles(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "info", "robotiq-2f85")
    assert code == 0, err
    assert "fixed" in out and "rad" in out and "tendon length r" not in out
    code, out, err = run(
        capsys, "report", "robotiq-2f85", "--object", "cylinder:diameter=40mm", "--json"
    )
    assert code == 0, err
    report = json.loads(out)
    assert report["initial_grasp"]["squeeze_unit"] == "rad"
    assert report["stability"]["stable"] is True
    # its one input drives a joint: the text lists its effort as a torque, not a tension
    code, out, err = run(
        capsys, "report", "robotiq-2f85", "--object", "cylinder:diameter=40mm",
        "--no-design-rules",
    )  # fmt: skip
    assert code == 0, err
    assert "Input torques: fingers_actuator " in out and "Tendon tensions" not in out


def test_robotiq_2f85_mimic_synergy_is_refused_and_base_is_read(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """A MuJoCo joint equality is rigid: ``--mimic synergy`` is refused in one line; ``--base``
    reaches the MJCF hand (an unknown link is refused, a real one cuts the tree)."""
    base = ("mobility", "robotiq-2f85", "--object", "cylinder:diameter=40mm")
    code, _, err = run(capsys, *base, "--mimic", "synergy")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "rigid constraints" in err
    code, _, err = run(capsys, *base, "--base", "nolink")
    assert code == 2 and "unknown link 'nolink'" in err
    cut = load_hand(bundled_hands()["robotiq-2f85"].path, base="base")
    assert cut.root_link == "base" and len(cut.loops) == 2 and len(cut.couplings) == 1


def test_robotiq_2f85_map_labels_its_input_in_rad(tmp_path: Path) -> None:
    from underact.grasping import initial_grasp
    from underact.manifold import ReachableMap, map_manifold
    from underact.viz.figures import _title, input_units

    grasp = Grasp(underact.load_hand("robotiq-2f85"), parse_object("cylinder:diameter=40mm"))
    root = initial_grasp(grasp, squeeze=0.02).equilibrium
    reachable = map_manifold(grasp, root, step=0.01, alpha_range=(-0.05, 0.05), max_nodes=12)
    assert input_units(reachable) == ["rad"] and reachable.meta["units"]["mu"] == ["N·m"]
    assert reachable.stable.any()
    assert "visited on a 0.01 rad grid" in _title(reachable, None)
    saved = reachable.save(tmp_path / "2f85.npz")  # the map carries its hand: it rebuilds
    again = ReachableMap.load(saved).grasp()
    (tendon,) = again.hand.description.tendons
    assert (tendon.route, tendon.coefficients) == (
        "fixed",
        (("right_driver_joint", 0.5), ("left_driver_joint", 0.5)),
    )
    assert len(again.hand.description.loops) == 2 and again.n_closure_rows == 5


def test_robotiq_2f85_instant_centre_is_kennedys() -> None:
    """Rule 3 on a linkage: with the driver held, the follower is the coupler link of the
    four-bar B–C–E–D, so its instant centre is where the lines B–C (coupler) and D–E (spring
    link) meet (Kennedy's theorem), computed here from the link frames alone."""
    from underact.analysis.design_rules import instant_centres
    from underact.grasping import initial_grasp

    hand = underact.load_hand("robotiq-2f85")
    grasp = Grasp(hand, parse_object("cylinder:diameter=40mm"))
    ig = initial_grasp(grasp, squeeze=0.02)
    links = [f"{side}_{part}" for side in ("right", "left") for part in ("coupler", "spring_link")]
    links += [f"{side}_follower" for side in ("right", "left")]
    state = grasp.state(ig.touch_q, order=1, frames=[hand.link_frame(n) for n in links])
    centres = {
        c.pad: c for c in instant_centres(grasp, ig.touch_q, ig.touch.mu, None, ig.touch.lam)
    }
    for side in ("right", "left"):
        (loop,) = [lp for lp in hand.description.loops if lp.link_a == f"{side}_follower"]

        def at(link: str, xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
            return state.point(hand.link_frame(link), np.asarray(xyz))[:2]

        b, c = at(f"{side}_coupler"), at(loop.link_a, loop.xyz_a)
        d, e = at(f"{side}_spring_link"), at(f"{side}_follower")
        # b + s (c − b) = d + t (e − d)
        s, _ = np.linalg.solve(np.column_stack([c - b, d - e]), d - b)
        expected = b + s * (c - b)
        centre = centres[f"{side}_silicone_pad"].centre
        assert centre is not None
        assert centre == pytest.approx(expected, abs=1e-9)


def test_mjcf_weld_in_a_spatial_hand_keeps_its_relpose_rotation(tmp_path: Path) -> None:
    from underact.closures import rpy_matrix
    from underact.description._mjcf import quaternion_matrix
    from underact.grasp import Grasp
    from underact.model import HandModel
    from underact.objects import ObjectShape

    quat = (0.9, 0.1, 0.2, 0.3)
    text = MINI.replace(
        '<joint name="knuckle" axis="0 0 1" range="0 90"/>',
        '<joint name="knuckle" axis="0 0 1" range="0 90"/>'
        '<joint name="twist" axis="1 0 0" range="-90 90"/>',
    ).replace(
        "<!--MORE-->",
        '<equality><weld name="w" body1="finger" body2="palm" anchor="0.01 0 0" '
        f'relpose="0 -0.02 0 {" ".join(map(str, quat))}"/></equality>',
    )
    path = tmp_path / "hand.xml"
    path.write_text(text, encoding="utf-8")
    desc = load_hand(path)
    (loop,) = desc.loops
    relative = quaternion_matrix(quat)
    np.testing.assert_allclose(rpy_matrix(loop.rpy), relative, atol=1e-14)
    np.testing.assert_allclose(loop.xyz_a, np.array([0.0, -0.02, 0.0]) + relative[:, 0] * 0.01)
    grasp = Grasp(HandModel(desc), ObjectShape("sphere", 0.01, 0.02), None)
    assert desc.motion == "spatial" and grasp.n_closure_rows == 6
