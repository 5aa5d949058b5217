"""Design rules (docs/method.md §8) on the bundled hands: the iHY passes, the equilibrium-point
finger is flagged."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import underact
from underact.analysis.design_rules import (
    ICC_ANGLE_LIMIT,
    SQUEEZE_RESOLUTION,
    buckling_squeeze,
    design_rules,
    instant_centres,
)
from underact.analysis.stability import analyse_stability
from underact.grasping import initial_grasp


def pinch(name: str) -> underact.Grasp:
    hand = underact.load_hand(name)
    return underact.Grasp(
        hand, underact.parse_object("cylinder:diameter=25mm"), "rolling", bodies="ignore"
    )


def test_equilibrium_point_finger_is_flagged_at_first_contact() -> None:
    grasp = pinch("equilibrium-point-pinch")
    ig = initial_grasp(grasp, require=False)
    centres = instant_centres(grasp, ig.touch_q, ig.touch.mu)
    assert [c.pad for c in centres] == ["f1_pad", "f2_pad"]
    for c in centres:
        assert c.points_at_centre
        assert c.angle < ICC_ANGLE_LIMIT
        assert c.distance < 1e-4  # [m]: the normal passes through the centre
    rules = design_rules(
        ig.equilibrium if ig.equilibrium.converged else None,
        touch=(ig.touch_q, ig.touch.mu),
        grasp=grasp,
    )
    assert rules.flagged == ("f1_pad", "f2_pad")


@pytest.mark.parametrize("name", ["ihy-pinch", "ihy-pinch-simple"])
def test_ihy_passes_the_design_rules(name: str) -> None:
    grasp = pinch(name)
    ig = initial_grasp(grasp)
    rules = design_rules(ig.equilibrium, touch=(ig.touch_q, ig.touch.mu), max_squeeze=0.0005)
    assert rules.restores and rules.elastic_restoration > 0
    assert rules.passive_force and all(n > 1.0 for n in rules.normal_forces)
    assert rules.flagged == ()
    for c in rules.centres:
        assert c.angle > np.deg2rad(45) and c.distance > 0.02  # a remote centre, side-loaded
    # mirror symmetry of the two fingers' centres
    a, b = rules.centres
    assert a.centre is not None and b.centre is not None
    np.testing.assert_allclose(a.centre, [-b.centre[0], b.centre[1]], atol=1e-12)


def test_locked_tendon_centre_of_a_two_pin_finger_matches_the_four_bar_formula() -> None:
    """For pin joints the locked-tendon motion is the four-bar's: the distal link turns about
    p = (r2·o1 − r1·o2)/(r2 − r1) (the hands' model card derives it)."""
    grasp = pinch("ihy-pinch-simple")
    ig = initial_grasp(grasp)
    hand = grasp.hand
    links = [hand.frame_id(f"f1_{link}") for link in ("proximal", "distal")]
    state = grasp.state(ig.touch_q, frames=links)
    o1 = state.position(hand.frame_id("f1_proximal"))[:2]
    o2 = state.position(hand.frame_id("f1_distal"))[:2]
    r1, r2 = 0.009, 0.00425
    expected = (r2 * o1 - r1 * o2) / (r2 - r1)
    centre = instant_centres(grasp, ig.touch_q, ig.touch.mu)[0].centre
    assert centre is not None
    np.testing.assert_allclose(centre, expected, atol=1e-9)


# --- the squeeze continuation (BucklingSearch) -------------------------------------------------

#: Words of the solver that a design rule's reason must not use (it names the physical cause).
SOLVER_WORDS = ("qp_failed", "PROXQP", "QP step", "max_iterations", "line_search")


def fine_continuation(
    eq: Any, closing: np.ndarray, step: float, until: float
) -> list[tuple[float, Any]]:
    """An independent continuation: the squeeze past ``eq`` in equal ``step`` [m], each solved
    in full from the last, up to ``until``, the first step that fails, or the first that holds
    a body pair ``eq`` does not (past it the solves fail slowly)."""
    from underact.equilibrium import build_equilibrium, solve_equilibrium

    g, out, guess = eq.problem.grasp, [], eq.q
    for k in range(1, round(until / step) + 1):
        problem = build_equilibrium(g, eq.problem.alpha + closing * k * step, guess=guess)
        result = solve_equilibrium(problem)
        if not result.converged:
            break
        out.append((k * step, result))
        if set(result.problem.bodies) - set(eq.problem.bodies):
            break
        guess = result.q
    return out


def test_the_pinch_squeeze_ends_where_its_fingertips_meet() -> None:
    """The paper's case with body contacts: squeezed past its 2 mm grasp, the pinch's
    fingertips (1.9 mm apart) meet about 0.19 mm of tendon on, with the pads still pressing.
    The rule reports that, where a fine-step continuation of full solves finds the pair taken
    up (its clearance extrapolated to zero between the last two steps without it), and in
    physical words."""
    grasp = underact.Grasp(
        underact.load_hand("ihy-pinch"), underact.parse_object("cylinder:diameter=25mm"), "rolling"
    )
    ig = initial_grasp(grasp)
    rules = design_rules(ig.equilibrium, touch=(ig.touch_q, ig.touch.mu), closing=ig.closing)
    b = rules.buckling
    assert b.event == "body contact" and b.squeeze is not None
    assert b.pairs == ("f1_distal_link_1 – f2_distal_link_1",)
    assert 0.0 < b.squeeze - b.held_to <= SQUEEZE_RESOLUTION
    assert not any(word in b.reason for word in SOLVER_WORDS)
    assert "fingers meet" in b.reason and "f1_distal_link_1 – f2_distal_link_1" in b.reason

    bodies = grasp.bodies
    assert bodies is not None
    path = fine_continuation(ig.equilibrium, ig.closing, 1e-5, 0.0005)
    free = [(s, r) for s, r in path if not r.problem.bodies]
    first_held = next(s for s, r in path if r.problem.bodies)
    assert len(free) >= 2 and first_held == pytest.approx(free[-1][0] + 1e-5)
    (s0, r0), (s1, r1) = free[-2:]
    for _, r in free:  # up to there the grasp is what it was: stable, the pads pushing
        st = analyse_stability(r)
        assert st.stable and all(f.normal > 1.0 for f in st.forces)
    c0, c1 = (float(np.min(bodies.gaps(grasp.to_pinocchio(r.q)))) for r in (r0, r1))
    meet = s1 + c1 * (s1 - s0) / (c0 - c1)  # the clearance falls linearly (1 mm per 0.1 mm)
    assert b.held_to - 1e-7 <= meet <= b.squeeze + 1e-7
    # the pads' forces reported are those just before, from the fine path
    np.testing.assert_allclose(
        b.normal_forces, [f.normal for f in analyse_stability(r1).forces], rtol=2e-3
    )


def test_a_squeeze_stable_throughout() -> None:
    """The pads-only pinch (``bodies="ignore"``) stays stable, its pads pushing and no limit
    reached, for 0.6 mm past its grasp: the rule says so, as a continuation in 0.1 mm steps
    finds."""
    grasp = pinch("ihy-pinch")
    ig = initial_grasp(grasp)
    b = buckling_squeeze(ig.equilibrium, max_squeeze=0.0006, closing=ig.closing)
    assert b.squeeze is None and b.event is None and b.reason == "stable throughout"
    assert b.held_to == pytest.approx(0.0006) and b.limits == () and b.pairs == ()
    path = fine_continuation(ig.equilibrium, ig.closing, 1e-4, 0.0006)
    assert len(path) == 6
    for _, r in path:
        st = analyse_stability(r)
        assert st.stable and all(f.normal > 1.0 for f in st.forces) and not r.active_limits
    np.testing.assert_allclose(
        b.normal_forces, [f.normal for f in analyse_stability(path[-1][1]).forces], rtol=1e-6
    )


def test_a_flexure_closing_onto_its_stop_is_the_event() -> None:
    """Squeezed on, the pads-only pinch's distal flexures close onto their upper stops (the
    map's judge rejects such a node as ``limit``): the rule reports that limit, naming the
    joints and the fix, where a continuation in 20 µm steps first has them on their stops."""
    grasp = pinch("ihy-pinch")
    ig = initial_grasp(grasp)
    b = buckling_squeeze(ig.equilibrium, max_squeeze=0.002, closing=ig.closing)
    assert b.event == "limit" and b.squeeze is not None
    assert b.limits == ("f1_distal.mode1 upper", "f2_distal.mode1 upper")
    assert "joint 'f1_distal.mode1' is on its upper stop" in b.reason and "fix:" in b.reason
    assert not any(word in b.reason for word in SOLVER_WORDS)
    step = 2e-5
    path = fine_continuation(ig.equilibrium, ig.closing, step, b.squeeze + 2 * step)
    first = next(s for s, r in path if r.active_limits)
    assert set(next(r for s, r in path if s == first).active_limits.labels) == set(b.limits)
    assert first - step <= b.held_to and b.squeeze <= first + 1e-9


def test_fingertips_pressed_together_buckle_where_the_reduced_stiffness_reaches_zero() -> None:
    """The 20 mm pinch squeezed 1.6 mm holds its fingertips pressed together; a few µm more
    and the symmetric grasp buckles (docs/reproduction.md). The rule reports buckling where
    the smallest eigenvalue of ``Zᵀ S Z`` along a 1 µm continuation extrapolates to zero, and
    the fingertips' contact, held from the start, is not an event."""
    from underact.analysis.stability import stability_core

    grasp = underact.Grasp(
        underact.load_hand("ihy-pinch"), underact.parse_object("cylinder:diameter=20mm"), "rolling"
    )
    ig = initial_grasp(grasp, squeeze=0.0016)
    assert ig.equilibrium.problem.bodies  # the fingertips already pressed together
    b = buckling_squeeze(ig.equilibrium, closing=ig.closing)
    assert b.event == "buckling" and b.squeeze is not None and b.pairs == ()
    assert not any(word in b.reason for word in SOLVER_WORDS) and "buckles" in b.reason
    path = fine_continuation(ig.equilibrium, ig.closing, 1e-6, np.floor(b.held_to * 1e6) * 1e-6)
    assert len(path) >= 2
    lam = stability_core([r for _, r in path]).smallest_eigenvalue
    assert np.all(lam > 0.0) and np.all(np.diff(lam) < 0.0)  # stable, and softening
    (s0, _), (s1, _) = path[-2:]
    zero_at = s1 + lam[-1] * (s1 - s0) / (lam[-2] - lam[-1])
    assert b.held_to - 2e-7 <= zero_at <= b.squeeze + 2e-7


def test_a_squeeze_that_drives_a_joint_onto_its_stop_names_the_joint() -> None:
    """The pads-only pin-jointed pinch squeezed on: its distal joints close onto their upper
    stops (1.2 rad) about 0.86 mm past its grasp, which locks the fingers — no equilibrium
    with the pads on the object beyond. The reason names the joints and the fix, not the
    solver; a continuation in 0.1 mm steps finds the grasp stable up to there, and the
    equilibrium where the rule last held it has the distal joints just short of the stop."""
    from underact.equilibrium import build_equilibrium, solve_equilibrium

    grasp = pinch("ihy-pinch-simple")
    ig = initial_grasp(grasp)
    b = buckling_squeeze(ig.equilibrium, max_squeeze=0.002, closing=ig.closing)
    assert b.event == "no equilibrium" and b.squeeze is not None
    assert not any(word in b.reason for word in SOLVER_WORDS)
    assert "'f1_distal' is on its upper stop" in b.reason and "fix:" in b.reason
    assert b.solver is not None  # the solver's own words, kept as a detail
    path = fine_continuation(ig.equilibrium, ig.closing, 1e-4, np.floor(b.held_to * 1e4) * 1e-4)
    assert path[-1][0] > b.held_to - 1e-4
    for _, r in path:
        assert analyse_stability(r).stable
    last = solve_equilibrium(
        build_equilibrium(
            grasp, ig.equilibrium.problem.alpha + ig.closing * b.held_to, guess=path[-1][1].q
        )
    )
    assert last.converged
    _, hi = grasp.limits()
    x = grasp.difference(grasp.initial_guess_zero(), last.q)
    for name in ("f1_distal", "f2_distal"):
        i = [c.label for c in grasp.coordinates].index(name)
        assert 0.0 <= hi[i] - x[i] < 1e-3, (name, hi[i] - x[i])


def test_the_report_says_where_the_pinch_fingers_meet(capsys: pytest.CaptureFixture[str]) -> None:
    """``underact report`` on the paper's case: the squeeze line names the event and the
    bodies in physical words (in paper units), the JSON the same with the solver kept apart."""
    import json

    from underact.cli.main import main

    args = ["report", "ihy-pinch", "--object", "cylinder:diameter=25mm"]
    assert main([*args, "--units", "paper"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if "squeeze continuation" in ln)
    assert "precision grasp ends 0.19" in line and " mm past the initial squeeze" in line
    assert "the fingers meet (f1_distal_link_1 – f2_distal_link_1)" in line
    assert not any(word in line for word in SOLVER_WORDS)
    assert main([*args, "--json"]) == 0
    b = json.loads(capsys.readouterr().out)["design_rules"]["buckling"]
    assert b["event"] == "body contact" and b["solver"] is None
    assert b["pairs"] == ["f1_distal_link_1 – f2_distal_link_1"]
    assert 0.0 < b["squeeze"] - b["held_to"] <= SQUEEZE_RESOLUTION
    assert len(b["normal_forces"]) == 2 and min(b["normal_forces"]) > 1.0


def test_fingertips_pressed_together_let_the_object_go() -> None:
    """The 20 mm pinch squeezed 2 mm has buckled: one fingertip over the other, pressing it,
    and the pads pressing the object 1.6 N. Squeezed on, the tendon pulls go into the
    fingertips' contact and the pads let go within a few µm: the rule reports it where the
    pads' normal forces along a 5 µm continuation extrapolate to zero."""
    grasp = underact.Grasp(
        underact.load_hand("ihy-pinch"), underact.parse_object("cylinder:diameter=20mm"), "rolling"
    )
    ig = initial_grasp(grasp)
    assert ig.gave_way is not None and ig.equilibrium.problem.bodies
    b = buckling_squeeze(ig.equilibrium, closing=ig.closing)
    assert b.event == "pads let go" and b.squeeze is not None
    assert "the pads let go" in b.reason and not any(w in b.reason for w in SOLVER_WORDS)
    path = fine_continuation(ig.equilibrium, ig.closing, 5e-6, 5e-5)
    normals = np.array([[f.normal for f in analyse_stability(r).forces] for _, r in path])
    k = int(np.argmax(normals[:, 0] <= 0.0))  # the first step with the pads pulling
    assert k >= 2 and np.all(normals[:k] > 0.0)
    (s0, n0), (s1, n1) = (path[k - 1][0], normals[k - 1, 0]), (path[k][0], normals[k, 0])
    zero_at = s0 + n0 * (s1 - s0) / (n0 - n1)  # the force falls linearly (66 mN per µm)
    assert b.held_to - 2e-7 <= zero_at <= b.squeeze + 2e-7
