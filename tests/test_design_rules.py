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
    rules = design_rules(ig.equilibrium, touch=(ig.touch_q, ig.touch.mu), max_squeeze=0.002)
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
    in full from the last, up to ``until`` or the first step that fails."""
    from underact.equilibrium import build_equilibrium, solve_equilibrium

    g, out, guess = eq.problem.grasp, [], eq.q
    for k in range(1, round(until / step) + 1):
        problem = build_equilibrium(g, eq.problem.alpha + closing * k * step, guess=guess)
        result = solve_equilibrium(problem)
        if not result.converged:
            break
        out.append((k * step, result))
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
    """The pads-only pinch (``bodies="ignore"``) stays stable, its pads pushing, for 0.6 mm
    past its grasp: the rule says so, as a continuation in 0.1 mm steps finds."""
    grasp = pinch("ihy-pinch")
    ig = initial_grasp(grasp)
    b = buckling_squeeze(ig.equilibrium, max_squeeze=0.0006, closing=ig.closing)
    assert b.squeeze is None and b.event is None and b.reason == "stable throughout"
    assert b.held_to == pytest.approx(0.0006)
    path = fine_continuation(ig.equilibrium, ig.closing, 1e-4, 0.0006)
    assert len(path) == 6
    for _, r in path:
        st = analyse_stability(r)
        assert st.stable and all(f.normal > 1.0 for f in st.forces)
    np.testing.assert_allclose(
        b.normal_forces, [f.normal for f in analyse_stability(path[-1][1]).forces], rtol=1e-6
    )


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
