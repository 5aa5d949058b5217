r"""Body contacts against mechanics worked out by hand (issue 11): a two-link finger pressed
onto a flat palm against its closed form, and an object pushed onto a proximal link, whose
force balance is summed here from the pad forces, the body force and the push, and whose
sensitivity with the body contact held is checked against re-solving.

Both hands are written here as URDF text from the constants below (the geometry the hand
calculations use is the geometry underact reads), in planar hands whose links turn about z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from scipy.optimize import brentq

import underact
from underact.analysis.judge import judge
from underact.bodies import START_GAP
from underact.equilibrium import build_equilibrium, solve_equilibrium
from underact.grasping import free_hand_equilibrium

# ---------------------------------------------------------------- a finger over a flat palm
# One finger standing up from the palm (proximal joint at the palm frame's origin, the link
# along +y at θ = 0), flexing toward −x (both axes +z). Its distal link carries a tip cylinder
# (axis z) at L2 along the link; the palm is a box whose top face is the plane y = −PALM_DEPTH.
L1, L2 = 0.05, 0.04  # proximal, distal length [m] (joint to joint, joint to tip axis)
TIP_RADIUS = 0.006  # [m]
PALM_DEPTH = 0.01  # the palm's top face at y = −PALM_DEPTH [m]
PALM_X = (-0.12, 0.04)  # the palm box's extent in x [m]
STIFFNESS = np.array([0.05, 0.04])  # [N·m/rad]
REST = np.array([0.0, -0.2])  # the springs' rest angles [rad] (the distal one preloaded open)
ARMS = np.array([0.009, 0.006])  # pulley radii [m]
REST_LENGTH = 0.1  # a(θ) = REST_LENGTH − ARMS·θ [m]
OPEN, PRESSED = 0.084, 0.082  # tendon inputs α [m]: tip 2.25 mm above the palm; pressed on it


def _finger_urdf() -> str:
    return f"""<?xml version="1.0"?>
<robot name="finger-on-palm" xmlns:underact="urn:underact:hand:1">
  <underact:hand motion="planar" object_xyz="0.15 0.15 0"/>
  <link name="palm">
    <collision>
      <origin xyz="{0.5 * sum(PALM_X)!r} {-PALM_DEPTH - 0.01!r} 0"/>
      <geometry><box size="{PALM_X[1] - PALM_X[0]!r} 0.02 0.03"/></geometry>
    </collision>
  </link>
  <link name="proximal_link">
    <collision>
      <origin xyz="{L1 / 2!r} 0 0"/><geometry><box size="{0.8 * L1!r} 0.008 0.02"/></geometry>
    </collision>
  </link>
  <link name="distal_link">
    <collision>
      <origin xyz="{L2!r} 0 0"/>
      <geometry><cylinder radius="{TIP_RADIUS!r}" length="0.02"/></geometry>
    </collision>
  </link>
  <joint name="proximal" type="revolute">
    <parent link="palm"/><child link="proximal_link"/>
    <origin xyz="0 0 0" rpy="0 0 {math.pi / 2!r}"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="2.5" effort="10" velocity="5"/>
  </joint>
  <joint name="distal" type="revolute">
    <parent link="proximal_link"/><child link="distal_link"/>
    <origin xyz="{L1!r} 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="2.5" effort="10" velocity="5"/>
  </joint>
  <underact:spring joint="proximal" stiffness="{float(STIFFNESS[0])!r}" rest="{float(REST[0])!r}"/>
  <underact:spring joint="distal" stiffness="{float(STIFFNESS[1])!r}" rest="{float(REST[1])!r}"/>
  <underact:tendon name="flexor" rest_length="{REST_LENGTH!r}">
    <underact:pulley joint="proximal" radius="{float(ARMS[0])!r}"/>
    <underact:pulley joint="distal" radius="{float(ARMS[1])!r}"/>
  </underact:tendon>
  <underact:pad name="tip" link="distal_link" shape="flat" xyz="0.02 0.004 0" normal="0 1 0"
                tangent="1 0 0" length="0.02" width="0.02"/>
</robot>
"""


def _tip(theta: np.ndarray) -> np.ndarray:
    """The tip cylinder's axis in the palm's plane [m]: ``φ = π/2 + θ₁`` the proximal link's
    direction, ``φ + θ₂`` the distal one's."""
    phi = math.pi / 2 + theta[0]
    return np.array(
        [
            L1 * math.cos(phi) + L2 * math.cos(phi + theta[1]),
            L1 * math.sin(phi) + L2 * math.sin(phi + theta[1]),
        ]
    )


def _palm_gap(theta: np.ndarray) -> float:
    """``g(θ) = c_y(θ) − ρ + d`` [m]: the tip cylinder above the palm's top face."""
    return float(_tip(theta)[1] - TIP_RADIUS + PALM_DEPTH)


def _palm_gap_gradient(theta: np.ndarray) -> np.ndarray:
    """``∂g/∂θ = (L1 cos φ + L2 cos(φ + θ₂), L2 cos(φ + θ₂))`` [m/rad]."""
    phi = math.pi / 2 + theta[0]
    distal = L2 * math.cos(phi + theta[1])
    return np.array([L1 * math.cos(phi) + distal, distal])


def _free_finger(alpha: float) -> tuple[np.ndarray, float]:
    """The finger in the air: ``K (θ − θ_rest) = t r`` with ``r·θ = a₀ − α`` gives
    ``t = (a₀ − α − r·θ_rest) / Σ rᵢ²/Kᵢ``, ``θ = θ_rest + t r / K`` [rad, N]."""
    t = (REST_LENGTH - alpha - ARMS @ REST) / float(ARMS @ (ARMS / STIFFNESS))
    return REST + t * ARMS / STIFFNESS, t


def _pressed_finger(alpha: float) -> tuple[np.ndarray, float, float]:
    """The finger pressed on the palm: the posture from the two rows, the forces from the
    torque balance (see :func:`test_a_finger_pressed_on_the_palm_matches_its_closed_form`)."""
    wrapped = REST_LENGTH - alpha  # r·θ

    def gap_along_tendon(theta1: float) -> float:
        return _palm_gap(np.array([theta1, (wrapped - ARMS[0] * theta1) / ARMS[1]]))

    theta1 = brentq(gap_along_tendon, 0.0, wrapped / ARMS[0], xtol=1e-15, rtol=1e-15)
    theta = np.array([theta1, (wrapped - ARMS[0] * theta1) / ARMS[1]])
    balance = np.column_stack([ARMS, _palm_gap_gradient(theta)])
    tension, force = np.linalg.solve(balance, STIFFNESS * (theta - REST))
    return theta, float(tension), float(force)


def written_hand(factory: pytest.TempPathFactory, urdf: str, name: str) -> Any:
    """The hand of the URDF text ``urdf``, written to a temporary ``name``."""
    path = factory.mktemp("body_mechanics") / name
    path.write_text(urdf)
    return underact.load_hand(path)


@pytest.fixture(scope="module")
def finger(tmp_path_factory: pytest.TempPathFactory) -> Any:
    hand = written_hand(tmp_path_factory, _finger_urdf(), "finger-on-palm.urdf")
    obj = underact.parse_object("cylinder:diameter=10mm")  # far off: a free hand never meets it
    return underact.Grasp(hand, obj), underact.Grasp(hand, obj, bodies="ignore")


def test_a_finger_pressed_on_the_palm_matches_its_closed_form(finger: Any) -> None:
    r"""A two-link finger closed by its tendon onto the palm (free hand, no object touched).

    With the tendon input ``α`` held and the tip on the palm (gap 0), the posture follows
    from geometry alone, two equations in ``θ = (θ₁, θ₂)``:

    .. math::  a₀ − r₁θ₁ − r₂θ₂ = α, \qquad
               g(θ) = L₁ \sin φ + L₂ \sin(φ + θ₂) − ρ + d = 0, \quad φ = π/2 + θ₁

    (solved here by ``brentq`` on ``θ₁`` along the tendon row). The tension ``t`` and the
    contact force ``f`` then follow from the torque balance at each joint,

    .. math::  K_i (θ_i − θ_{rest,i}) = t\, r_i + f\, ∂g/∂θ_i ,

    ``∂g/∂θ₁ = L₁ \cos φ + L₂ \cos(φ + θ₂)``, ``∂g/∂θ₂ = L₂ \cos(φ + θ₂)``: the spring
    torque is what the tendon puts in less what the palm takes out (``∂g/∂θ < 0``: flexing
    presses the tip down). Two rows with independent gradients (a one-link finger's would be
    the same row twice), so ``t`` and ``f`` are determined.
    """
    grasp, ignored = finger
    (pair,) = [k for k, p in enumerate(grasp.bodies.pairs) if p.kind != "object"]
    assert grasp.bodies.pairs[pair].label == "palm_0 – distal_link_0"
    theta, tension, force = _pressed_finger(PRESSED)
    tip = _tip(theta)
    assert PALM_X[0] < tip[0] < PALM_X[1]  # the tip is over the face: the plane model holds
    assert force > 1.0 and tension > 0.0

    open_eq = free_hand_equilibrium(grasp, np.array([OPEN]), grasp.initial_guess())
    eq = free_hand_equilibrium(grasp, np.array([PRESSED]), open_eq.q)
    assert eq.converged and eq.problem.bodies == (pair,)
    np.testing.assert_allclose(eq.q[:2], theta, rtol=1e-8, atol=0)
    np.testing.assert_allclose(eq.mu[0], tension, rtol=1e-8)
    np.testing.assert_allclose(eq.body_forces[0], force, rtol=1e-8)
    assert eq.body_forces[0] >= 0.0
    assert abs(_palm_gap(eq.q[:2])) < 1e-10  # the held row is the palm gap, exactly
    assert abs(eq.clearance) < 1e-8  # hpp-fcl's distance agrees (its own tolerance)

    # without body contacts the tendon pulls the same finger through the palm
    through = free_hand_equilibrium(ignored, np.array([PRESSED]), open_eq.q)
    free_theta, free_tension = _free_finger(PRESSED)
    np.testing.assert_allclose(through.q[:2], free_theta, rtol=1e-10)
    np.testing.assert_allclose(through.mu[0], free_tension, rtol=1e-10)
    depth = _palm_gap(free_theta)
    assert depth < -0.01
    hpp = grasp.bodies.gaps(grasp.to_pinocchio(through.q))[pair]
    np.testing.assert_allclose(hpp, depth, rtol=0, atol=1e-9)  # hpp-fcl's EPA agrees


def test_a_finger_let_go_lifts_off_the_palm(finger: Any) -> None:
    """Loosening the tendon from the pressed finger: the solve starts with the pair held (it
    touches at the guess), whose force would pull (the closed form held on the palm at the
    looser tendon: ``f < 0``), so it leaves and the finger is the free finger in the air (no
    pair held, no force)."""
    grasp, _ = finger
    pressed = free_hand_equilibrium(
        grasp,
        np.array([PRESSED]),
        free_hand_equilibrium(grasp, np.array([OPEN]), grasp.initial_guess()).q,
    )
    (pair,) = pressed.problem.bodies
    assert grasp.bodies.gaps(grasp.to_pinocchio(pressed.q))[pair] <= START_GAP
    assert _pressed_finger(OPEN)[2] < -0.1
    eq = free_hand_equilibrium(grasp, np.array([OPEN]), pressed.q)
    theta, tension = _free_finger(OPEN)
    assert eq.converged and eq.problem.bodies == () and eq.body_forces.size == 0
    np.testing.assert_allclose(eq.q[:2], theta, rtol=1e-10)
    np.testing.assert_allclose(eq.mu[0], tension, rtol=1e-10)
    np.testing.assert_allclose(eq.clearance, _palm_gap(theta), rtol=0, atol=1e-9)
    assert eq.clearance > 2e-3


def test_the_pressed_finger_is_found_in_one_solve_from_rest(finger: Any) -> None:
    """From the rest pose, the free closing passes through the palm; the pair joins and the
    problem is solved again from where the tip first touches on the way (from the first guess,
    the held row's linearisation could not be met with the tendon's inside the joint limits)."""
    grasp, _ = finger
    eq = free_hand_equilibrium(grasp, np.array([PRESSED]), grasp.initial_guess())
    theta, _, force = _pressed_finger(PRESSED)
    np.testing.assert_allclose(eq.q[:2], theta, rtol=1e-8)
    np.testing.assert_allclose(eq.body_forces, [force], rtol=1e-8)


# ---------------------------------------------------------------- an object on a proximal link
# Two two-link fingers standing up at x = ∓BASE (links along +y at θ = 0), flexing inward (the
# left one about −z, the right one about +z), one tendon over all four joints, flat pads on the
# distal links' inner faces. The left proximal link is thick: pushed down and to the left, the
# object comes to rest on its inner top edge while the thin right one stays clear.
BASE = 0.03  # [m]
LINKS = (0.05, 0.045)  # proximal, distal [m]
HALF_WIDTH = {"left": 0.0155, "right": 0.006}  # of the proximal links' boxes [m]
BOX_END = 0.95 * LINKS[0]  # the proximal box's end along its link [m]
PAD_DEPTH = 0.003  # the pads' offset from the distal link's axis [m]
OBJECT_RADIUS = 0.015  # [m]
PUSH = np.array([-0.3, -0.2, 0.0])  # (f_x, f_y, τ) on the object [N, N, N·m]
CRADLE_STIFFNESS = (0.05, 0.03)  # proximal, distal [N·m/rad], rest 0
CRADLE_ARMS = (0.008, 0.005)  # [m]


def _cradle_urdf() -> str:
    parts = [
        '<?xml version="1.0"?>\n<robot name="cradle" xmlns:underact="urn:underact:hand:1">\n'
        '  <underact:hand motion="planar" object_xyz="0 0.062 0"/>\n'
        '  <link name="palm"><collision><origin xyz="0 -0.01 0"/>'
        '<geometry><box size="0.1 0.02 0.03"/></geometry></collision></link>\n'
    ]
    for side in ("left", "right"):
        x, axis, inner = (-BASE, -1, -1) if side == "left" else (BASE, 1, 1)  # inner: link y
        parts.append(
            f"""  <link name="{side}_proximal_link"><collision>
    <origin xyz="{LINKS[0] / 2!r} 0 0"/>
    <geometry><box size="{2 * BOX_END - LINKS[0]!r} {2 * HALF_WIDTH[side]!r} 0.03"/></geometry>
  </collision></link>
  <link name="{side}_distal_link"><collision>
    <origin xyz="{LINKS[1] / 2!r} 0 0"/>
    <geometry><box size="{LINKS[1]!r} {2 * PAD_DEPTH!r} 0.03"/></geometry>
  </collision></link>
  <joint name="{side}_proximal" type="revolute">
    <parent link="palm"/><child link="{side}_proximal_link"/>
    <origin xyz="{x!r} 0 0" rpy="0 0 {math.pi / 2!r}"/><axis xyz="0 0 {axis}"/>
    <limit lower="-0.8" upper="1.5" effort="10" velocity="5"/>
  </joint>
  <joint name="{side}_distal" type="revolute">
    <parent link="{side}_proximal_link"/><child link="{side}_distal_link"/>
    <origin xyz="{LINKS[0]!r} 0 0"/><axis xyz="0 0 {axis}"/>
    <limit lower="-0.8" upper="1.5" effort="10" velocity="5"/>
  </joint>
  <underact:spring joint="{side}_proximal" stiffness="{CRADLE_STIFFNESS[0]!r}"/>
  <underact:spring joint="{side}_distal" stiffness="{CRADLE_STIFFNESS[1]!r}"/>
  <underact:pad name="{side}_pad" link="{side}_distal_link" shape="flat"
                xyz="0.02 {inner * PAD_DEPTH!r} 0" normal="0 {inner} 0" tangent="1 0 0"
                length="0.03" width="0.02"/>
"""
        )
    pulleys = "".join(
        f'<underact:pulley joint="{side}_{joint}" radius="{arm!r}"/>'
        for side in ("left", "right")
        for joint, arm in zip(("proximal", "distal"), CRADLE_ARMS, strict=True)
    )
    parts.append(
        f'  <underact:tendon name="flexor" rest_length="0.2">{pulleys}</underact:tendon>\n'
        "</robot>\n"
    )
    return "".join(parts)


@dataclass(frozen=True)
class _Finger:
    """One cradle finger in the plane, from its joint angles alone."""

    side: str
    theta: np.ndarray  # (proximal, distal) [rad]

    @property
    def sign(self) -> float:
        """+1 where flexing turns the finger clockwise (the left one, axis −z)."""
        return 1.0 if self.side == "left" else -1.0

    def direction(self, angle: float) -> np.ndarray:
        return np.array([math.cos(angle), math.sin(angle)])

    @property
    def joints(self) -> tuple[np.ndarray, np.ndarray]:
        base = np.array([-BASE if self.side == "left" else BASE, 0.0])
        return base, base + LINKS[0] * self.direction(self._angles[0])

    @property
    def _angles(self) -> tuple[float, float]:
        """The links' directions: ``π/2 ∓ θ₁``, ``π/2 ∓ (θ₁ + θ₂)``."""
        a = math.pi / 2 - self.sign * self.theta[0]
        return a, a - self.sign * self.theta[1]

    def inward(self, angle: float) -> np.ndarray:
        """The unit normal of a link at ``angle`` toward the other finger."""
        return self.sign * np.array([math.sin(angle), -math.cos(angle)])

    @property
    def pad_normal(self) -> np.ndarray:
        return self.inward(self._angles[1])

    @property
    def edge(self) -> np.ndarray:
        """The proximal box's inner edge at its far end."""
        a = self._angles[0]
        return self.joints[0] + BOX_END * self.direction(a) + HALF_WIDTH[self.side] * self.inward(a)

    def torque(self, joint: int, point: np.ndarray, force: np.ndarray) -> float:
        """The generalised force on ``θ_joint`` of ``force`` [N] at ``point`` on the finger:
        its moment about the joint, about the joint's axis (``∓z``)."""
        arm = point - self.joints[joint]
        return -self.sign * float(arm[0] * force[1] - arm[1] * force[0])


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


@pytest.fixture(scope="module")
def cradle(tmp_path_factory: pytest.TempPathFactory) -> Any:
    hand = written_hand(tmp_path_factory, _cradle_urdf(), "cradle.urdf")
    obj = underact.parse_object(f"cylinder:diameter={2e3 * OBJECT_RADIUS}mm")
    out = []
    for bodies in ("contact", "ignore"):
        grasp = underact.Grasp(hand, obj, bodies=bodies)
        initial = underact.initial_grasp(grasp, squeeze=0.002)
        problem = build_equilibrium(grasp, initial.alpha, guess=initial.equilibrium.q, wrench=PUSH)
        out.append((grasp, initial, solve_equilibrium(problem)))
    return out


def test_an_object_pushed_onto_a_proximal_link_rests_on_it(cradle: Any) -> None:
    r"""The cradle's object pushed by ``PUSH``: it rests on the left proximal link's inner
    edge besides its two pads, one body pair held, and the object's balance

    .. math::  Σ_{pads} F_i + f\, u + w_{xy} = 0, \qquad
               Σ_{pads} (p_i − c) × F_i + (e − c) × f u + τ = 0

    closes to solver precision, summed here from the pads' forces ``F_i = −λ_{xy,i}`` at
    their points ``p_i = c − R n_i`` (``n_i`` the pad normals), the body force ``f`` along
    ``u = (c − e)/|c − e|`` from the edge ``e`` to the centre ``c`` and the push, every point
    and direction from the joint angles by the fingers' own planar geometry; likewise each
    joint's balance ``K_i θ_i = t r_i + Σ`` (moments of the forces the object puts on the
    finger beyond the joint), the body force included on the left proximal joint.
    """
    (grasp, initial, eq), _ = cradle
    assert initial.equilibrium.problem.bodies == ()  # before the push only the pads touch
    labels = [p.label for p in grasp.bodies.pairs]
    rest_on = labels.index("underact_object – left_proximal_link_0")
    assert eq.converged and eq.problem.bodies == (rest_on,)
    assert grasp.labels[:4] == ["left_proximal", "left_distal", "right_proximal", "right_distal"]
    left, right = _Finger("left", eq.q[0:2]), _Finger("right", eq.q[2:4])
    c = eq.q[grasp.object_q][:2]
    to_centre = c - left.edge
    assert abs(np.linalg.norm(to_centre) - OBJECT_RADIUS) < 1e-9  # resting on the edge
    u = to_centre / np.linalg.norm(to_centre)
    assert u[1] > 0.5  # the link holds the object up, not only aside
    f = float(eq.body_forces[0])
    assert f > 0.1

    pads = []
    for fing, contact, rows in zip((left, right), grasp.contacts, grasp.contact_rows, strict=True):
        assert contact.pad.name == f"{fing.side}_pad"
        force = -eq.lam[rows][:2]
        assert force @ fing.pad_normal > 0.1  # both pads press
        pads.append((c - OBJECT_RADIUS * fing.pad_normal, force))
    total = sum(force for _, force in pads) + f * u + PUSH[:2]
    moment = sum(_cross(p - c, force) for p, force in pads) + _cross(left.edge - c, f * u)
    scale = np.abs(PUSH).max() + f
    np.testing.assert_allclose(total, 0.0, atol=1e-10 * scale)
    assert abs(moment + PUSH[2]) < 1e-10 * scale * OBJECT_RADIUS

    tension = float(eq.mu[0])
    for fing, (point, force) in zip((left, right), pads, strict=True):
        for i in range(2):
            on_finger = fing.torque(i, point, -force)
            if fing is left and i == 0:
                on_finger += fing.torque(0, left.edge, -f * u)
            balance = CRADLE_STIFFNESS[i] * fing.theta[i] - tension * CRADLE_ARMS[i] - on_finger
            assert abs(balance) < 1e-10 * CRADLE_STIFFNESS[0]
    assert judge(eq).reason == ""  # a stable grasp, nothing through anything


def test_without_body_contacts_the_pushed_object_passes_into_the_link(cradle: Any) -> None:
    (grasp, initial, eq), (_, ignored_initial, ignored) = cradle
    np.testing.assert_array_equal(initial.equilibrium.q, ignored_initial.equilibrium.q)
    assert ignored.converged and ignored.problem.bodies == ()
    left = _Finger("left", ignored.q[0:2])
    inside = np.linalg.norm(ignored.q[grasp.object_q][:2] - left.edge) - OBJECT_RADIUS
    assert inside < -5e-4
    rest_on = eq.problem.bodies[0]
    hpp = grasp.bodies.gaps(grasp.to_pinocchio(ignored.q))[rest_on]
    np.testing.assert_allclose(hpp, inside, rtol=0, atol=2e-8)  # EPA on a curved shape: ~3 nm


def test_the_sensitivity_with_the_object_on_the_link_matches_re_solving(cradle: Any) -> None:
    """``∂q/∂w`` and ``∂q/∂α`` of system (10) with the body pair's row held, against central
    differences of re-solved equilibria (the pair stays held on both sides)."""
    from underact.analysis.sensitivity import analyse_sensitivity

    (grasp, initial, eq), _ = cradle
    sens = analyse_sensitivity(eq)

    def moved(alpha: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        problem = build_equilibrium(grasp, alpha, guess=eq.q, wrench=wrench)
        result = solve_equilibrium(problem)
        assert result.converged and result.problem.bodies == eq.problem.bodies
        return result.q

    h = 1e-5  # [N, N·m]
    by_wrench = np.zeros_like(sens.dq_dwrench)
    for j in range(3):
        step = np.zeros(3)
        step[j] = h
        plus, minus = moved(initial.alpha, PUSH + step), moved(initial.alpha, PUSH - step)
        by_wrench[:, j] = grasp.difference(minus, plus) / (2 * h)
    np.testing.assert_allclose(sens.dq_dwrench, by_wrench, atol=1e-6 * np.abs(by_wrench).max())
    h = 1e-7  # [m]
    plus, minus = moved(initial.alpha + h, PUSH), moved(initial.alpha - h, PUSH)
    by_alpha = grasp.difference(minus, plus) / (2 * h)
    np.testing.assert_allclose(sens.dq_dalpha[:, 0], by_alpha, atol=1e-6 * np.abs(by_alpha).max())
