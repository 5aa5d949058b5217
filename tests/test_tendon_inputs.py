"""Tendon inputs in their own unit (angles as well as lengths) and squeezes that close."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import planar_grasp

from underact.cli._common import input_range, squeeze_text, tendon_input, tendon_inputs
from underact.description import load_hand
from underact.description.types import Pulley
from underact.errors import InvalidArgumentError
from underact.grasp import Grasp
from underact.grasping import closing_directions, initial_grasp
from underact.model import HandModel
from underact.objects import ObjectShape

FOUR_BAR = Path(__file__).parent / "data" / "description" / "four_bar.urdf"


def four_bar() -> Grasp:
    return Grasp(HandModel(load_hand(FOUR_BAR)), ObjectShape("cylinder", 0.01, 0.02))


def test_angle_inputs_take_angles_and_refuse_lengths() -> None:
    grasp = four_bar()  # its one input drives a revolute joint: an angle
    assert grasp.tendons[0].unit() == "angle"
    assert squeeze_text(None, grasp) == "0.02rad"
    assert tendon_input("0.02rad", "--squeeze", grasp, largest=0.1) == pytest.approx(0.02)
    assert tendon_input("1deg", "--squeeze", grasp, largest=0.1) == pytest.approx(np.pi / 180)
    with pytest.raises(InvalidArgumentError, match=r"--squeeze '2mm': the inputs of hand "):
        tendon_input("2mm", "--squeeze", grasp, largest=0.1)
    with pytest.raises(InvalidArgumentError, match=r"less than 0\.1 rad"):
        tendon_input("0.2rad", "--squeeze", grasp, largest=0.1)
    assert tendon_inputs("-0.01rad", "--delta-alpha", grasp, largest=0.1) == [pytest.approx(-0.01)]
    assert input_range(None, grasp) == (pytest.approx(-0.5), pytest.approx(0.5))


def test_length_inputs_keep_millimetres() -> None:
    grasp = planar_grasp()
    assert squeeze_text(None, grasp) == "2mm"
    assert tendon_input("2mm", "--squeeze", grasp, largest=0.1) == pytest.approx(0.002)
    with pytest.raises(InvalidArgumentError):
        tendon_input("0.02rad", "--squeeze", grasp, largest=0.1)
    assert input_range(None, grasp) == (pytest.approx(-0.02), pytest.approx(0.02))


def flipped(grasp: Grasp) -> Grasp:
    """The same hand with every tendon's sign convention reversed: a' = −a (closing lengthens)."""
    desc = grasp.hand.description
    tendons = tuple(
        replace(
            t,
            pulleys=tuple(Pulley(p.joint, -p.radius, p.source) for p in t.pulleys),
            rest_length=-t.rest_length,
        )
        for t in desc.tendons
    )
    return Grasp(HandModel(replace(desc, tendons=tendons)), grasp.obj, "rolling")


def test_a_squeeze_closes_the_hand_whatever_the_sign_convention() -> None:
    usual = planar_grasp()
    reversed_ = flipped(usual)
    np.testing.assert_array_equal(closing_directions(usual), [-1.0, -1.0])
    np.testing.assert_array_equal(closing_directions(reversed_), [1.0, 1.0])
    a = initial_grasp(usual, squeeze=0.001)
    b = initial_grasp(reversed_, squeeze=0.001)
    assert a.equilibrium.converged and b.equilibrium.converged
    np.testing.assert_allclose(b.alpha, -a.alpha, atol=1e-9)
    np.testing.assert_allclose(b.equilibrium.q, a.equilibrium.q, atol=1e-8)
    np.testing.assert_allclose(b.equilibrium.mu, -a.equilibrium.mu, atol=1e-6)


def test_paths_and_printed_steps_take_the_inputs_unit() -> None:
    from underact.cli.manifold_commands import _in_unit, _path
    from underact.manifold import parse_path

    angle, length = four_bar(), planar_grasp()
    np.testing.assert_allclose(_path("0; 0.1; 2deg", angle, parse_path), [[0], [0.1], [np.pi / 90]])
    np.testing.assert_allclose(_path("0,0; 1,-1", length, parse_path), [[0, 0], [1e-3, -1e-3]])
    with pytest.raises(InvalidArgumentError, match="needs 1 comma-separated input offsets"):
        _path("0,0", angle, parse_path)
    assert _in_unit(0.01, angle) == "0.01 rad" and _in_unit(0.00025, length) == "0.25 mm"


def test_a_squeeze_of_angle_inputs_that_fails_is_said_in_rad() -> None:
    """A squeeze the initial grasp cannot reach is named in its inputs' unit: a hand driven
    by angles fails "squeeze 0.02 rad", not "squeeze 20 mm" (the SAKE gripper, whose one
    drive is a joint angle and which has no compliance)."""
    from underact import load_hand as load
    from underact.grasping import SqueezeNotReached
    from underact.hands import example_robot_data_urdfs
    from underact.objects import parse_object

    if "alex_sake_hands" not in example_robot_data_urdfs():
        pytest.skip("example-robot-data missing")
    hand = load("alex_sake_hands", base="RightSakePalmLink")
    grasp = Grasp(hand, parse_object("cylinder:diameter=40mm"))
    with pytest.raises(SqueezeNotReached) as failure:
        initial_grasp(grasp, squeeze=0.02)
    assert str(failure.value).startswith("squeeze 0.02 rad: no equilibrium")
    assert " mm" not in str(failure.value).split(";")[0]
