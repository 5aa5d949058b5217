"""Physical diagnosis of a failed grasp: each constructed failure gives its own cause.

The hand is the first-hand fixture (tests/data/first_hand.urdf): two fingers, one tendon, a
20 mm cylinder. Its squeeze drives both proximal joints onto their 0 rad stops at about
0.76 mm, past which no equilibrium exists.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from underact.analysis.diagnosis import (
    ContactAtPadEnd,
    JointAtStop,
    ObjectTooLarge,
    ObjectTooSmall,
    PadGap,
    diagnose,
)
from underact.api import load_hand
from underact.description import load_hand as load_description
from underact.grasp import Grasp
from underact.grasping import initial_grasp
from underact.model import HandModel
from underact.objects import parse_object

FIRST_HAND = Path(__file__).parent / "data" / "first_hand.urdf"


def first_grasp(diameter: str = "20mm") -> Grasp:
    return Grasp(load_hand(FIRST_HAND), parse_object(f"cylinder:diameter={diameter}"))


@pytest.fixture(scope="module")
def held() -> tuple[Grasp, np.ndarray]:
    """The first hand holding its cylinder at a squeeze that works (0.5 mm)."""
    grasp = first_grasp()
    result = initial_grasp(grasp, squeeze=0.0005)
    assert result.equilibrium.converged
    return grasp, result.equilibrium.q


def test_a_good_grasp_has_no_cause(held: tuple[Grasp, np.ndarray]) -> None:
    grasp, q = held
    assert not diagnose(grasp, q)
    assert diagnose(grasp, q).messages() == []


def test_a_joint_driven_onto_its_stop(held: tuple[Grasp, np.ndarray]) -> None:
    grasp, q = held
    q = q.copy()
    q[grasp.labels.index("left_proximal")] = 0.0  # its lower limit
    causes = diagnose(grasp, q, squeeze_reached=0.0007).causes
    (stop,) = [c for c in causes if isinstance(c, JointAtStop)]
    assert not any(isinstance(c, ContactAtPadEnd | ObjectTooLarge | ObjectTooSmall) for c in causes)
    assert (stop.label, stop.side, stop.limit, stop.unit) == (
        "left_proximal",
        "lower",
        0.0,
        "angle",
    )
    message = stop.message()
    assert "joint 'left_proximal' is on its lower stop 0 rad" in message
    assert "a smaller squeeze (0.7 mm works)" in message


def test_a_joint_past_its_upper_stop_says_past(held: tuple[Grasp, np.ndarray]) -> None:
    grasp, q = held
    q = q.copy()
    q[grasp.labels.index("right_distal")] = 1.7  # upper limit 1.6 rad
    (stop,) = [c for c in diagnose(grasp, q).causes if isinstance(c, JointAtStop)]
    assert stop.side == "upper" and stop.label == "right_distal"
    assert "is past its upper stop 1.6 rad" in stop.message()


def test_a_contact_driven_off_its_pad(held: tuple[Grasp, np.ndarray]) -> None:
    grasp, q = held
    q = q.copy()
    q[grasp.labels.index("left_tip.s")] = 0.025  # the pad's end
    q[grasp.labels.index("object.y")] += 0.02  # the object's centre faces the pad past its end
    ends = [c for c in diagnose(grasp, q).causes if isinstance(c, ContactAtPadEnd)]
    assert len(ends) == 1
    end = ends[0]
    assert (end.pad, end.link, end.end) == ("left_tip", "left_distal_link", "end")
    assert end.length == pytest.approx(0.025)
    assert end.needed_length is not None and end.needed_length > 0.025
    assert end.overrun == pytest.approx(end.needed_length - 0.025)
    assert "has run to the end of the pad" in end.message()
    assert "fix: length ≥" in end.message()


def test_a_contact_at_the_start_of_its_pad(held: tuple[Grasp, np.ndarray]) -> None:
    grasp, q = held
    q = q.copy()
    q[grasp.labels.index("right_tip.s")] = 0.0
    (end,) = [c for c in diagnose(grasp, q).causes if isinstance(c, ContactAtPadEnd)]
    assert end.end == "start" and end.pad == "right_tip"
    assert "start of the pad (s = 0" in end.message()


def test_an_object_too_large() -> None:
    grasp = first_grasp("100mm")
    causes = diagnose(grasp, grasp.initial_guess()).causes
    assert isinstance(causes[0], ObjectTooLarge)
    too_large = causes[0]
    assert too_large.diameter == pytest.approx(0.1)
    assert 0.03 < too_large.opening < 0.1
    assert "is larger than the hand's opening" in too_large.message()
    overlaps = [c for c in causes if isinstance(c, PadGap)]
    assert [c.pad for c in overlaps] == ["left_tip", "right_tip"]
    assert all(c.gap < 0 for c in overlaps)
    assert "overlaps the object by 35 mm" in overlaps[0].message()
    assert not any(isinstance(c, JointAtStop) for c in causes)  # the size is the cause


def test_an_object_too_small(tmp_path: Path) -> None:
    """Fingers that can close only 0.1 rad leave about 13 mm between the pads: a 5 mm object
    between them is never touched."""
    urdf = tmp_path / "stiff.urdf"
    urdf.write_text(FIRST_HAND.read_text().replace('upper="1.6"', 'upper="0.1"'))
    grasp = Grasp(HandModel(load_description(urdf)), parse_object("cylinder:diameter=5mm"))
    q = grasp.initial_guess()
    q[: grasp.n_theta] = 0.1  # closed onto the upper stops
    causes = diagnose(grasp, q).causes
    assert isinstance(causes[0], ObjectTooSmall)
    small = causes[0]
    assert small.diameter == pytest.approx(0.005)
    assert 0.01 < small.closed_gap < 0.02
    assert "is smaller than the gap left when the fingers close" in small.message()
    gaps = [c for c in causes if isinstance(c, PadGap)]
    assert len(gaps) == 2 and all(c.gap > 0 for c in gaps)
    assert "does not reach the object: gap" in gaps[0].message()


def test_the_same_small_object_in_an_open_hand_is_not_too_small() -> None:
    """Before the fingers close, a gap to a small object is only a gap."""
    grasp = first_grasp("5mm")
    causes = diagnose(grasp, grasp.initial_guess()).causes
    assert not any(isinstance(c, ObjectTooSmall) for c in causes)
    assert [c.pad for c in causes if isinstance(c, PadGap)] == ["left_tip", "right_tip"]


def test_a_pad_off_the_object_gets_an_object_xyz_that_fits(
    held: tuple[Grasp, np.ndarray],
) -> None:
    grasp, q = held
    q = q.copy()
    q[grasp.labels.index("object.x")] += 0.003  # 3 mm toward the right pad
    gaps = [c for c in diagnose(grasp, q).causes if isinstance(c, PadGap)]
    assert {c.pad for c in gaps} == {"left_tip", "right_tip"}
    left = next(c for c in gaps if c.pad == "left_tip")
    assert left.gap == pytest.approx(0.003, rel=0.05)
    assert left.object_xyz is not None
    assert left.object_xyz[0] == pytest.approx(0.0, abs=3e-4)  # back between the pads
    assert "object_xyz=" in left.message()
