r"""Body contacts with friction (``bodies="friction"``, issue 11): a contact that does not
slide holds, besides its gap row, a tangent row per tangent on the material points that touch
where it is set (:class:`underact.bodies.BodyAnchor`). Their derivatives against central
differences; a contact whose slip the other constraints already prevent, against the
frictionless closed form; an object pushed onto a proximal link, whose force balance closes
only with the friction force in it; mirror symmetry of two fingertips pressed together.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from test_body_mechanics import (
    OBJECT_RADIUS,
    PRESSED,
    PUSH,
    _cradle_urdf,
    _cross,
    _Finger,
    _finger_urdf,
    _pressed_finger,
    written_hand,
)

import underact
from underact.analysis.judge import judge
from underact.analysis.mobility import mobility
from underact.bodies import BODY_MODES
from underact.equilibrium import build_equilibrium, solve_equilibrium
from underact.grasping import free_hand_equilibrium


def _grasp(name: str, shape: str, bodies: str, contact: str | None = None) -> Any:
    return underact.Grasp(
        underact.load_hand(name), underact.parse_object(shape), contact, bodies=bodies
    )


@pytest.mark.parametrize(
    ("name", "shape", "squeeze"),
    [
        ("ihy-pinch", "cylinder:diameter=20mm", 0.0016),
        ("ihy-tripod", "sphere:diameter=25mm", 0.001),
    ],
)
def test_tangent_rows_match_central_differences(name: str, shape: str, squeeze: float) -> None:
    """Each pair's anchor set at a grasp: its rows vanish there, its tangents are unit vectors
    normal to the contact normal (1 planar, 2 spatial), and its rows' Jacobian and curvature on
    the grasp's tangent coordinates match central differences a step away from the anchor."""
    grasp = _grasp(name, shape, "friction")
    bodies = grasp.bodies
    initial = underact.initial_grasp(grasp, squeeze=squeeze) if squeeze else None
    eq = (initial or underact.initial_grasp(grasp)).equilibrium
    q0 = eq.q
    q_pin = grasp.to_pinocchio(q0)
    d = bodies.distances(q_pin)
    rng = np.random.default_rng(3)
    q = grasp.integrate(q0, 1e-3 * rng.standard_normal(grasp.nv))  # rows off zero, curved
    h = 1e-7
    for k in range(len(bodies.pairs)):
        anchor = bodies.anchor(q_pin, k)
        assert len(anchor.tangents) == (1 if grasp.hand.motion == "planar" else 2)
        at, _, _ = bodies.anchor_rows(q0, q_pin, [anchor])
        np.testing.assert_allclose(at, 0.0, atol=1e-12)
        frame = anchor.frames[0]
        state = grasp.state(q0, order=1)
        world = [
            state.vector(frame, np.array(t)) if frame in state.frames else None
            for t in anchor.tangents
        ]
        for t in world:
            if t is not None:
                assert abs(np.linalg.norm(t) - 1.0) < 1e-12
                assert abs(t @ d.normal[k]) < 1e-9
        value, jac, kept = bodies.anchor_rows(q, grasp.to_pinocchio(q), [anchor])
        weights = rng.standard_normal(len(value))
        hess = bodies.curvature(kept, weights)
        num_j = np.zeros_like(jac)
        num_h = np.zeros((grasp.nv, grasp.nv))
        for i in range(grasp.nv):
            e = np.zeros(grasp.nv)
            e[i] = h
            qp, qm = grasp.integrate(q, e), grasp.integrate(q, -e)
            vp, jp, _ = bodies.anchor_rows(qp, grasp.to_pinocchio(qp), [anchor])
            vm, jm, _ = bodies.anchor_rows(qm, grasp.to_pinocchio(qm), [anchor])
            num_j[:, i] = (vp - vm) / (2 * h)
            num_h[i] = weights @ (jp - jm) / (2 * h)
        np.testing.assert_allclose(jac, num_j, atol=1e-8)
        # (the symmetric part: on SE(3) the antisymmetric one is the Lie bracket's, which the
        # curvature of a symmetric S leaves out, as every curvature here)
        sym = 0.5 * (num_h + num_h.T)
        np.testing.assert_allclose(hess, sym, atol=1e-6 * (1 + np.abs(hess).max()))


@pytest.fixture(scope="module")
def finger(tmp_path_factory: pytest.TempPathFactory) -> Any:
    hand = written_hand(tmp_path_factory, _finger_urdf(), "finger-on-palm.urdf")
    obj = underact.parse_object("cylinder:diameter=10mm")
    return underact.Grasp(hand, obj, bodies="friction"), underact.Grasp(hand, obj)


def test_a_finger_closed_onto_the_palm_with_friction_locks_its_tendon(finger: Any) -> None:
    """The two-link finger closed by its tendon onto the palm: frictionless its tip slides
    along the palm into the closed form of test_body_mechanics; with friction it sticks where
    it touches, and with the tendon and gap rows on two joints its tangent row follows from
    them with the tendon's: the tip would have to slip for the tendon to be pulled further, so
    no equilibrium is found, and the failure says why in those terms."""
    from underact.errors import UnderactError

    grasp, frictionless = finger
    theta, _, _ = _pressed_finger(PRESSED)
    plain = free_hand_equilibrium(frictionless, np.array([PRESSED]), grasp.initial_guess())
    np.testing.assert_allclose(plain.q[:2], theta, rtol=1e-8)
    with pytest.raises(UnderactError, match="sticks where it touched and locks the inputs"):
        free_hand_equilibrium(grasp, np.array([PRESSED]), grasp.initial_guess())


def test_only_rows_implied_without_the_inputs_are_left_out() -> None:
    """:meth:`BodyContacts.independent_tangents` on rows built here: a tangent row in the span
    of the rows it is given (those that do not involve the inputs) is left out, one outside it
    is kept, and of two tangents that together repeat one row, the second."""
    from underact.bodies import BodyAnchor, BodyContacts

    anchor = BodyAnchor(0, (1, 2), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), ((1.0, 0, 0), (0, 1.0, 0)))
    others = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    implied = np.array([[2.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    kept = BodyContacts.independent_tangents(others, implied, anchor)
    assert kept.tangents == ((0, 1.0, 0),)
    free = np.array([[0.0, 0.0, 1.0, 1e-3], [0.0, 0.0, 2.0, 2e-3]])
    assert BodyContacts.independent_tangents(others, free, anchor).tangents == ((1.0, 0, 0),)
    nearly = np.array([[1.0, 1e-6, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])  # 1e-6 < 1e-4 outside
    assert BodyContacts.independent_tangents(others, nearly, anchor).tangents == ((0, 1.0, 0),)


@pytest.fixture(scope="module")
def cradle(tmp_path_factory: pytest.TempPathFactory) -> Any:
    hand = written_hand(tmp_path_factory, _cradle_urdf(), "cradle.urdf")
    obj = underact.parse_object(f"cylinder:diameter={2e3 * OBJECT_RADIUS}mm")
    out = {}
    for bodies in ("friction", "contact", "ignore"):
        grasp = underact.Grasp(hand, obj, bodies=bodies)
        initial = underact.initial_grasp(grasp, squeeze=0.002)
        problem = build_equilibrium(grasp, initial.alpha, guess=initial.equilibrium.q, wrench=PUSH)
        out[bodies] = (grasp, initial, solve_equilibrium(problem))
    return out


def test_an_object_pushed_onto_a_link_sticks_where_it_touched(cradle: Any) -> None:
    r"""The cradle's object pushed onto the left proximal link's edge, with friction: the
    object's balance

    .. math::  Σ_{pads} F_i + f\, u + F_t + w_{xy} = 0, \qquad
               Σ_{pads} (p_i − c) × F_i + (e − c) × (f u + F_t) + τ = 0

    closes to solver precision only with the friction force ``F_t`` of the contact's tangent
    row (``−s t`` on the object, ``s`` :attr:`Equilibrium.body_shear`, ``t`` the anchor's
    tangent in the world) — summed here from the fingers' own planar geometry as in the
    frictionless test; the friction force is a sizeable share of the normal force, the grasp
    differs from the frictionless one, and the friction cost is ``|s| / f``."""
    grasp, _, eq = cradle["friction"]
    _, _, sliding = cradle["contact"]
    labels = [p.label for p in grasp.bodies.pairs]
    rest_on = labels.index("underact_object – left_proximal_link_0")
    assert eq.converged and eq.problem.bodies == (rest_on,)
    (anchor,) = eq.problem.anchors
    assert len(anchor.tangents) == 1
    left, right = _Finger("left", eq.q[0:2]), _Finger("right", eq.q[2:4])
    c = eq.q[grasp.object_q][:2]
    to_centre = c - left.edge
    u = to_centre / np.linalg.norm(to_centre)
    f = float(eq.body_forces[0])
    (shear,) = eq.body_shear
    s = float(shear[0])
    state = grasp.state(eq.q, order=1)
    t = state.vector(grasp.hand.object_frame, np.array(anchor.tangents[0]))[:2]
    # the tangent, fixed on the object where it touched, about along the contact (the object
    # has rolled on the edge by the angle between them)
    assert abs(t @ u) < 1e-4
    assert f > 0.1 and abs(s) > 0.05 * f  # friction does work here
    pads = []
    for fing, rows in zip((left, right), grasp.contact_rows, strict=True):
        pads.append((c - OBJECT_RADIUS * fing.pad_normal, -eq.lam[rows][:2]))
    friction = -s * t
    total = sum(force for _, force in pads) + f * u + friction + PUSH[:2]
    moment = sum(_cross(p - c, force) for p, force in pads) + _cross(
        left.edge - c, f * u + friction
    )
    scale = np.abs(PUSH).max() + f
    np.testing.assert_allclose(total, 0.0, atol=1e-9 * scale)
    assert abs(moment + PUSH[2]) < 1e-9 * scale * OBJECT_RADIUS
    np.testing.assert_allclose(eq.body_friction, [abs(s) / f], rtol=1e-12)
    assert np.abs(grasp.difference(sliding.q, eq.q)).max() > 1e-5  # it would have slid
    node = judge(eq)
    assert node.reason == "" and node.friction >= abs(s) / f
    assert judge(eq, max_friction=0.5 * abs(s) / f).reason == "friction"
    count = mobility(grasp, eq.q, bodies=eq.problem.bodies)
    plain = mobility(cradle["contact"][0], eq.q, bodies=eq.problem.bodies)
    assert count.rows == plain.rows + 1 and count.rank == plain.rank + 1


def test_the_sensitivity_with_friction_matches_re_solving(cradle: Any) -> None:
    """System (10) with the gap and tangent rows held (the anchor kept) against central
    differences of re-solved equilibria: with the object stuck on the link the grasp has no
    motion left under a wrench (``∂q/∂w = 0``, as re-solving finds), the tendon takes it
    (``∂t/∂w``), and the tendon input moves it (``∂q/∂α``)."""
    from dataclasses import replace

    from underact.analysis.sensitivity import analyse_sensitivity

    grasp, initial, eq = cradle["friction"]
    sens = analyse_sensitivity(eq)

    def moved(alpha: np.ndarray, wrench: np.ndarray) -> tuple[np.ndarray, float]:
        problem = build_equilibrium(grasp, alpha, guess=eq.q, wrench=wrench)
        held = replace(problem, bodies=eq.problem.bodies, anchors=eq.problem.anchors)
        result = solve_equilibrium(held)
        assert result.converged and result.problem.anchors == eq.problem.anchors
        return result.q, float(result.mu[0])

    h = 1e-5  # [N, N·m]
    by_wrench = np.zeros_like(sens.dq_dwrench)
    tension = np.zeros(3)
    for j in range(3):
        step = np.zeros(3)
        step[j] = h
        (qp, tp), (qm, tm) = moved(initial.alpha, PUSH + step), moved(initial.alpha, PUSH - step)
        by_wrench[:, j] = grasp.difference(qm, qp) / (2 * h)
        tension[j] = (tp - tm) / (2 * h)
    assert np.abs(sens.dq_dwrench).max() < 1e-10 and np.abs(by_wrench).max() < 1e-8
    dt_dw = sens.tension_transmission.matrix[0]
    assert np.abs(dt_dw).max() > 1.0
    np.testing.assert_allclose(dt_dw, tension, rtol=1e-6, atol=1e-6 * np.abs(tension).max())
    h = 1e-7  # [m]
    (qp, _), (qm, _) = moved(initial.alpha + h, PUSH), moved(initial.alpha - h, PUSH)
    by_alpha = grasp.difference(qm, qp) / (2 * h)
    np.testing.assert_allclose(sens.dq_dalpha[:, 0], by_alpha, atol=1e-6 * np.abs(by_alpha).max())


def test_fingertips_pressed_together_with_friction_stay_symmetric() -> None:
    """ihy-pinch on 20 mm squeezed past the point where, frictionless, its pressed fingertips
    give way sideways (1.6054 mm): with friction the tips cannot slide over each other, the
    grasp stays mirror-symmetric (to solver precision) and the friction force is zero by
    symmetry."""
    grasp = _grasp("ihy-pinch", "cylinder:diameter=20mm", "friction")
    initial = underact.initial_grasp(grasp, squeeze=0.00162)
    eq = initial.equilibrium
    assert initial.gave_way is None and eq.converged and len(eq.problem.bodies) == 1
    labels = grasp.labels
    for i, name in enumerate(labels):
        if name.startswith("f1_"):
            j = labels.index("f2_" + name[3:])
            assert abs(eq.q[i] - eq.q[j]) < 1e-9
    x, psi = eq.q[labels.index("object.x")], eq.q[labels.index("object.psi")]
    assert abs(x) < 1e-11 and abs(psi) < 1e-9
    assert np.abs(eq.body_shear[0]).max() < 1e-6 * eq.body_forces[0]


def test_the_cli_offers_every_body_mode() -> None:
    """``--bodies`` takes each of :data:`~underact.bodies.BODY_MODES` (its choices are written
    out in ``cli.main``, which does not import the library: start-up time) and nothing else."""
    from cli.main import build_parser

    parser = build_parser()
    for mode in BODY_MODES:
        args = ["report", "ihy-pinch", "--object", "cylinder:diameter=20mm", "--bodies"]
        assert parser.parse_args([*args, mode]).bodies == mode
    with pytest.raises(SystemExit):
        parser.parse_args([*args, "frictionless"])


def test_a_contact_met_on_the_way_from_the_parent_is_set_where_it_touches(cradle: Any) -> None:
    """A map node's guess (its parent moved by the predictor) can already be through a body
    its parent was clear of: with friction the contact is then set where it touches on the way
    from the parent (``origins``), not at the witness points of two bodies through each other.
    The cradle's push solved from deep inside the link (the pads-only answer) with the initial
    grasp as its origin sticks where the solve from the initial grasp sticks; from the guess
    alone it sticks elsewhere."""
    from dataclasses import replace

    from underact.equilibrium.unilateral import GUESS_DEPTH, solve_unilateral

    grasp, initial, eq = cradle["friction"]
    _, _, inside = cradle["ignore"]  # the push without body contacts: into the link
    (pair,) = eq.problem.bodies
    assert grasp.bodies.gaps(grasp.to_pinocchio(inside.q))[pair] < -5e-4
    problem = replace(eq.problem, guess=inside.q, bodies=(), anchors=())
    origin = [initial.equilibrium.q]
    # found through after a first solve without it, or (as a map does: guess_depth=inf) held
    # from the first solve because the guess is through it
    for depth in (GUESS_DEPTH, np.inf):
        (on_the_way,) = solve_unilateral([problem], origins=origin, guess_depth=depth)
        assert on_the_way.converged and on_the_way.problem.bodies == (pair,)
        np.testing.assert_allclose(on_the_way.q, eq.q, rtol=0, atol=1e-9)
        (at_the_guess,) = solve_unilateral([problem], guess_depth=depth)
        assert np.abs(grasp.difference(eq.q, at_the_guess.q)).max() > 1e-5


def test_a_report_loads_a_grasp_with_friction_step_by_step(
    cradle: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``report --wrench`` with friction: the push is applied in equal steps from the initial
    grasp (the contact set again at each), so the answer is the loading path's, converging as
    the steps shrink (64 against 128 steps: 0.1 %), not the one solve's (anchored where the
    straight path to the penetrating answer first touches: a friction force of the other
    sign)."""
    import underact.report as report

    grasp, _, one_solve = cradle["friction"]
    loaded = report.build_report(grasp, squeeze=0.002, wrench=PUSH, rules=False).equilibrium
    monkeypatch.setattr(report, "FRICTION_LOADING_STEPS", 2 * report.FRICTION_LOADING_STEPS)
    finer = report.build_report(grasp, squeeze=0.002, wrench=PUSH, rules=False).equilibrium
    assert loaded.converged and finer.converged
    assert loaded.problem.bodies == finer.problem.bodies == one_solve.problem.bodies
    np.testing.assert_allclose(loaded.body_forces, finer.body_forces, rtol=1e-3)
    np.testing.assert_allclose(loaded.body_shear[0], finer.body_shear[0], rtol=2e-3)
    np.testing.assert_allclose(loaded.mu, finer.mu, rtol=1e-3)
    assert float(loaded.body_shear[0][0]) * float(one_solve.body_shear[0][0]) < 0.0
