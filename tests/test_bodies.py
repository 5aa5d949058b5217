"""Body contacts (underact.bodies, underact.equilibrium.unilateral): gaps and their derivatives
on every primitive pair against central differences, the active set in the equilibrium, and
``bodies="ignore"`` reproducing the equilibria without body contacts."""

from __future__ import annotations

from typing import Any

import coal
import numpy as np
import pytest
from gap_checks import gap_central_differences, pair_row_central_differences

import underact
from underact.bodies import (
    Feature,
    GapModel,
    _Item,
    check_bodies,
    feature_of,
    gap_function,
    gap_functions,
)
from underact.errors import InvalidArgumentError


def _gap_items(case: str, rng: np.random.Generator) -> tuple[GapModel, list[np.ndarray]]:
    unit = rng.normal(size=3)
    unit /= np.linalg.norm(unit)
    other = rng.normal(size=3)
    other /= np.linalg.norm(other)
    p = [rng.normal(size=3) for _ in range(3)]
    if case == "plane-point":
        items = [_Item(0, unit, False), _Item(0, p[0], True), _Item(1, p[1], True)]
        return GapModel(case, items, 0.01), [unit, p[0], p[1]]
    if case == "point-point":
        return GapModel(case, [_Item(0, p[0], True), _Item(1, p[1], True)], 0.02), p[:2]
    if case == "point-line":
        items = [_Item(0, p[0], True), _Item(1, p[1], True), _Item(1, unit, False)]
        return GapModel(case, items, 0.01), [p[0], p[1], unit]
    items = [
        _Item(0, p[0], True),
        _Item(0, unit, False),
        _Item(1, p[1], True),
        _Item(1, other, False),
    ]
    return GapModel(case, items, 0.01, -1.0), [p[0], unit, p[1], other]


@pytest.mark.parametrize("case", ["plane-point", "point-point", "point-line", "line-line"])
def test_gap_function_derivatives_match_central_differences(case: str) -> None:
    rng = np.random.default_rng(3)
    model, x = _gap_items(case, rng)
    _, grad, hess = gap_function(model, x)
    num_grad, num_hess = gap_central_differences(model, x)
    np.testing.assert_allclose(grad.reshape(-1), num_grad, atol=1e-8)
    np.testing.assert_allclose(hess, num_hess, atol=1e-6)
    np.testing.assert_allclose(hess, hess.T, atol=1e-12)


def test_features_name_vertices_edges_faces_and_sides() -> None:
    box = coal.Box(0.02, 0.04, 0.06)  # half sides 0.01, 0.02, 0.03
    vertex = feature_of(box, np.array([0.01, 0.02, 0.03]), np.array([1.0, 1.0, 1.0]) / 3**0.5)
    edge = feature_of(box, np.array([0.01, 0.02, 0.0]), np.array([1.0, 1.0, 0.0]) / 2**0.5)
    face = feature_of(box, np.array([0.01, 0.02, 0.0]), np.array([1.0, 0.0, 0.0]))
    assert (vertex.kind, edge.kind, face.kind) == ("point", "line", "plane")
    np.testing.assert_allclose(face.direction, [1.0, 0.0, 0.0])
    cylinder = coal.Cylinder(0.01, 0.04)
    side = feature_of(cylinder, np.array([0.01, 0.0, 0.005]), np.array([1.0, 0.0, 0.0]))
    cap = feature_of(cylinder, np.array([0.002, 0.0, 0.02]), np.array([0.0, 0.0, 1.0]))
    assert (side.kind, side.radius, cap.kind) == ("line", 0.01, "plane")
    sphere = feature_of(coal.Sphere(0.03), np.array([0.03, 0.0, 0.0]), np.array([1.0, 0, 0]))
    assert isinstance(sphere, Feature) and (sphere.kind, sphere.radius) == ("point", 0.03)


def _pinch(name: str, bodies: str, shape: str = "cylinder:diameter=25mm") -> Any:
    return underact.Grasp(underact.load_hand(name), underact.parse_object(shape), bodies=bodies)


@pytest.fixture(scope="module")
def pinch_in_contact() -> Any:
    grasp = _pinch("ihy-pinch", "contact")
    return grasp, underact.initial_grasp(grasp).equilibrium


def test_gap_rows_match_hpp_fcl_and_central_differences(pinch_in_contact: Any) -> None:
    """The gap of every pair that can touch, its Jacobian and its curvature on the grasp's
    tangent coordinates against central differences (object included)."""
    grasp, eq = pinch_in_contact
    bodies = grasp.bodies
    q = eq.q
    gaps = bodies.gaps(grasp.to_pinocchio(q))
    checked = set()
    h = 1e-7
    for k in range(len(bodies.pairs)):
        g, jac, kept = bodies.pair_rows(q, grasp.to_pinocchio(q), [k], 2)
        assert abs(g[0] - gaps[k]) < 1e-8  # the feature model is hpp-fcl's distance
        checked.add(kept[0][0].model.case)
        hess = bodies.curvature(kept, np.array([1.0]))
        num_j, num_h = pair_row_central_differences(grasp, k, q, h)
        if not np.all(np.isfinite(num_h)):
            continue  # a far pair's witness jumps between two vertices under the step
        np.testing.assert_allclose(jac[0], num_j, atol=1e-7)
        np.testing.assert_allclose(hess, num_h, atol=1e-5 * (1 + np.abs(hess).max()))
    assert {"plane-point", "point-line"} <= checked


def test_held_geometry_is_that_of_the_distances_of_every_member(pinch_in_contact: Any) -> None:
    """The gap models the rows hold (each group member asked for its distance alone, the
    witnesses read of the closest only) are those of the pair :meth:`touching` picks from
    :meth:`active_distances` of the whole group, built by :meth:`pair_geometry`, to the bit:
    at the grasp and at configurations moved from it (fingertips through each other, apart)."""
    grasp, eq = pinch_in_contact
    bodies = grasp.bodies
    rng = np.random.default_rng(3)
    qs = [eq.q] + [grasp.integrate(eq.q, 0.05 * rng.normal(size=grasp.nv)) for _ in range(8)]
    seen = set()
    for q in qs:
        q_pin = grasp.to_pinocchio(q)
        for k in range(len(bodies.pairs)):
            d = bodies.active_distances(q_pin, bodies.groups[k])
            (closest,) = bodies.touching([k], d.gap)
            for world in (False, True):
                expected = bodies.pair_geometry(closest, d, world=world)
                (got,) = bodies._chosen(q_pin, [k], closest=True, world=world)
                assert got.pair == expected.pair and got.frames == expected.frames
                a, b = got.model, expected.model
                assert (a.case, a.radius, a.sign, a.ring, a.angle) == (
                    b.case,
                    b.radius,
                    b.sign,
                    b.ring,
                    b.angle,
                )
                for x, y in zip(a.items, b.items, strict=True):
                    assert (x.side, x.point) == (y.side, y.point)
                    assert np.array_equal(x.local, y.local, equal_nan=True)
                seen.add(a.case)
    assert {"plane-point", "point-line"} <= seen


def test_the_paper_case_keeps_its_fingertips_apart(pinch_in_contact: Any) -> None:
    """ihy-pinch at 25 mm (the paper's case, 2 mm squeeze): with the T42-based geometry the
    fingertips stay apart, no body pair is held, and the numbers are those of the pads alone."""
    _, eq = pinch_in_contact
    assert eq.converged and eq.problem.bodies == () and eq.clearance > 1e-3
    ignored = underact.initial_grasp(_pinch("ihy-pinch", "ignore")).equilibrium
    np.testing.assert_array_equal(eq.q, ignored.q)
    np.testing.assert_array_equal(eq.lam, ignored.lam)
    from underact.analysis.judge import judge

    node = judge(eq)
    assert node.body_contacts == 0 and node.clearance == pytest.approx(eq.clearance)


def test_bodies_ignore_reproduces_the_equilibria_without_body_contacts() -> None:
    ignored = underact.initial_grasp(_pinch("ihy-pinch-simple", "ignore")).equilibrium
    plain = _pinch("ihy-pinch-simple", "ignore")
    assert plain.bodies is None
    again = underact.initial_grasp(plain).equilibrium
    np.testing.assert_array_equal(ignored.q, again.q)
    # the body-contact path with no pair touching gives the same numbers as without
    far = _pinch("ihy-pinch-simple", "contact", "cylinder:diameter=35mm")
    near = _pinch("ihy-pinch-simple", "ignore", "cylinder:diameter=35mm")
    a, b = underact.initial_grasp(far).equilibrium, underact.initial_grasp(near).equilibrium
    assert a.problem.bodies == () and a.clearance > 0.0
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.lam, b.lam)
    np.testing.assert_array_equal(a.mu, b.mu)


def test_bad_bodies_mode_is_one_line() -> None:
    with pytest.raises(
        InvalidArgumentError, match="bodies 'touch': allowed: contact, friction, ignore"
    ):
        check_bodies("touch")
    hand = underact.load_hand("ihy-pinch")
    with pytest.raises(InvalidArgumentError, match="allowed: contact, friction, ignore"):
        underact.Grasp(hand, underact.parse_object("cylinder:diameter=25mm"), bodies="x")


def _close_free_hand(grasp: Any, steps: int = 12, by: float = 0.002) -> Any:
    """The free hand closed by equal tendon pulls of ``by`` [m] until a body contact holds."""
    from underact.grasping import free_hand_equilibrium

    q = grasp.initial_guess()
    alpha = grasp.tendon_lengths(grasp.state(q, order=1)) - 1e-4
    eq = None
    for _ in range(steps):
        eq = free_hand_equilibrium(grasp, alpha, q)
        if eq.problem.bodies:
            return eq
        q, alpha = eq.q, alpha - by
    raise AssertionError(f"no body contact after {steps} steps: clearance {eq.clearance}")


def test_free_fingertips_pressed_together_are_mirror_symmetric() -> None:
    """Two fingers closed on each other by equal tendons (a 1 µm object, never touched): the
    fingertips meet on the symmetry plane and press with mirror-symmetric forces."""
    grasp = _pinch("ihy-pinch", "contact", "cylinder:diameter=0.001mm")
    eq = _close_free_hand(grasp)
    assert eq.converged and eq.problem.bodies == (12,)  # the fingertip cylinders
    assert eq.body_forces[0] > 0.0 and abs(eq.clearance) < 1e-9
    theta = eq.q[: grasp.n_theta]
    half = grasp.n_theta // 2
    np.testing.assert_allclose(theta[:half], theta[half:], atol=1e-10)
    np.testing.assert_allclose(eq.mu[0], eq.mu[1], rtol=1e-10)
    d = grasp.bodies.distances(grasp.to_pinocchio(eq.q))
    # the contact normal lies along x (hpp-fcl's normal at a zero distance is good to ~1e-5)
    np.testing.assert_allclose(np.abs(d.normal[12]), [1.0, 0.0, 0.0], atol=1e-4)


def test_a_tiny_object_is_not_a_grasp_the_fingers_meet() -> None:
    grasp = _pinch("ihy-pinch", "contact", "cylinder:diameter=0.001mm")
    with pytest.raises(underact.errors.GraspError, match=r"the fingers meet at .* before touching"):
        underact.initial_grasp(grasp)
    # the symmetric pinch's fingertips meet on its plane of symmetry x = 0: named 0.00, not −0.00
    hand = underact.load_hand("openhand-t42")
    tiny = underact.Grasp(hand, underact.parse_object("cylinder:diameter=1mm"))
    with pytest.raises(underact.errors.GraspError, match=r"x 0\.00 mm, y 99\.82 mm, z 0\.00 mm"):
        underact.initial_grasp(tiny)


def test_a_node_reached_only_through_penetration_is_rejected_as_collision(
    pinch_in_contact: Any,
) -> None:
    from dataclasses import replace

    from underact.analysis.judge import PENETRATION_TOL, REASONS, judge

    _, eq = pinch_in_contact
    assert judge(eq).reason == ""
    through = replace(eq, clearance=-2.0 * PENETRATION_TOL)
    assert judge(through).reason == "collision" and "collision" in REASONS
    held = replace(eq.problem, bodies=(12,))  # the fingertips' pair, held
    pulling = replace(eq, problem=held, body_multipliers=np.array([1.0]))  # and pulling
    assert judge(pulling).reason == "collision"
    unconverged = replace(through, converged=False)
    assert judge(unconverged).reason == "not converged"  # the one reason that comes first


@pytest.mark.parametrize("mode", ["contact", "friction"])
def test_no_stable_node_of_a_bundled_hand_map_interpenetrates(mode: str) -> None:
    """A small map of the iHY pinch with body contacts (frictionless, and not sliding): every
    stable node keeps its bodies at least −0.1 mm apart, and the map records how many body
    contacts each node holds."""
    from underact.manifold import map_manifold

    grasp = _pinch("ihy-pinch", mode, "cylinder:diameter=20mm")
    root = underact.initial_grasp(grasp, squeeze=0.0013).equilibrium
    reach = map_manifold(grasp, root, step=0.0005, alpha_range=(-0.004, 0.004), max_nodes=80)
    stable = reach.stable
    assert stable.sum() > 10
    assert np.all(reach.clearance[stable] > -1e-4)
    assert reach.body_contacts.shape == reach.clearance.shape
    # each node's clearance is the least gap of every pair there, touching or not
    least = np.array([grasp.bodies.gaps(grasp.to_pinocchio(q)).min() for q in reach.q[stable]])
    np.testing.assert_allclose(reach.clearance[stable], least, rtol=0, atol=1e-9)
    if mode == "contact":  # (with friction the tips cannot slide over each other: none)
        assert (reach.body_contacts[stable] > 0).any()
    assert reach.summary()["nodes"]["fingers_interpenetrating"] == 0


def test_follow_says_where_a_body_contact_begins_mirror_symmetrically() -> None:
    """Pulling one tendon rolls the 25 mm object until the fingertips meet; the mirrored path
    meets the same (symmetric) pair at the same sample, at the mirrored pose."""
    from underact.manifold import follow

    grasp = _pinch("ihy-pinch", "contact")
    root = underact.initial_grasp(grasp, squeeze=0.0015).equilibrium
    ways = np.array([[0.0, 0.0], [0.0, -2.0], [0.0, 0.0]]) * 1e-3
    there = follow(grasp, root, ways, step=0.00025)
    back = follow(grasp, root, ways[:, ::-1], step=0.00025)
    pair = "f1_distal_link_1 – f2_distal_link_1"
    assert [e[1:] for e in there.body_events][:1] == [("begins", pair)]
    assert [e[1:] for e in back.body_events][:1] == [("begins", pair)]
    k = there.body_events[0][0]
    assert back.body_events[0][0] == k
    a, b = there.object_pose()[k], back.object_pose()[k]
    np.testing.assert_allclose(a * [-1.0, 1.0, -1.0], b, atol=1e-9)


def test_gap_values_alone_equal_the_rows(pinch_in_contact: Any) -> None:
    grasp, eq = pinch_in_contact
    bodies, q_pin = grasp.bodies, grasp.to_pinocchio(eq.q)
    every = list(range(len(bodies.pairs)))
    g, _, _ = bodies.rows(eq.q, q_pin, every)
    np.testing.assert_allclose(bodies.gap_values(q_pin, every), g, rtol=0, atol=1e-15)


def test_one_contact_per_two_bodies_held_on_the_closest_shape(pinch_in_contact: Any) -> None:
    """The pairs between the same two rigid bodies are one group (a distal link's box and its
    rounded tip against the other distal link: four pairs), and a held pair's row is the gap of
    its group's closest pair (``min_k g_k``), whichever of them is named."""
    grasp, eq = pinch_in_contact
    bodies = grasp.bodies
    pairs = bodies.pairs
    tips = [
        k
        for k, p in enumerate(pairs)
        if {p.link_a, p.link_b} == {"f1_distal_link", "f2_distal_link"}
    ]
    assert len(tips) == 4 and all(bodies.groups[k] == tuple(tips) for k in tips)
    assert all(
        {pairs[m].link_a, pairs[m].link_b} == {pairs[k].link_a, pairs[k].link_b}
        for k in range(len(pairs))
        for m in bodies.groups[k]
    )
    q, q_pin = eq.q, grasp.to_pinocchio(eq.q)
    gaps = bodies.gaps(q_pin)
    for k in range(len(pairs)):
        g, jac, kept = bodies.rows(q, q_pin, [k])
        closest = min(bodies.groups[k], key=lambda m: gaps[m])
        assert kept[0][0].pair.index == closest
        g1, jac1, _ = bodies.pair_rows(q, q_pin, [closest])
        np.testing.assert_array_equal(g, g1)
        np.testing.assert_array_equal(jac, jac1)
        assert abs(g[0] - gaps[list(bodies.groups[k])].min()) < 1e-8


@pytest.mark.parametrize("case", ["plane-point", "point-point", "point-line", "line-line"])
def test_gap_functions_of_many_entries_are_each_entrys(case: str) -> None:
    """``gap_functions`` on entries of different items, radii and signs at once gives, entry
    by entry, what it gives for each alone (whose derivatives are checked above)."""
    rng = np.random.default_rng(3)
    models, xs = zip(*(_gap_items(case, rng) for _ in range(5)), strict=True)
    radius = rng.uniform(0.0, 0.02, size=5)
    sign = rng.choice([-1.0, 1.0], size=5)
    x = [np.array([entry[i] for entry in xs]) for i in range(len(xs[0]))]
    value, grad, hess = gap_functions(case, x, radius, sign, order=2)
    assert grad is not None and hess is not None
    for n, model in enumerate(models):
        alone = GapModel(case, model.items, float(radius[n]), float(sign[n]))
        v, g, h = gap_function(alone, xs[n])
        assert value[n] == pytest.approx(v, rel=1e-14, abs=1e-15)
        np.testing.assert_allclose(grad[n], g, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(hess[n], h, rtol=1e-12, atol=1e-12)
    only, none_g, none_h = gap_functions(case, x, radius, sign, order=0)
    np.testing.assert_array_equal(only, value)
    assert none_g is None and none_h is None


def test_batched_body_rows_equal_the_rows_of_each_configuration(pinch_in_contact: Any) -> None:
    """``batch_rows`` / ``batch_curvature`` / ``batch_gaps`` on a batch of configurations,
    each holding other pairs (other cases and frames: fingertip against fingertip, a
    fingertip on the palm, the object on a proximal link, proximal against proximal), equal
    the one-configuration rows row by row — on the grasp's batch state holding their frames
    and on one without them — and their Jacobians and curvature match central differences
    of the batch itself."""
    grasp, eq = pinch_in_contact
    bodies = grasp.bodies
    rng = np.random.default_rng(11)
    held = [(12, 0), (4, 14), (9, 15), (2, 13)]
    Q = np.array([grasp.integrate(eq.q, 1e-3 * rng.normal(size=grasp.nv)) for _ in held])
    nu = rng.normal(size=(len(held), 2))
    every = sorted({k for h in held for k in h})
    with_frames = grasp.state(Q, frames=bodies.frames_held(every))
    without = grasp.state(Q)
    assert not set(bodies.frames_held(every)) <= set(without.frames)
    cases = set()
    for state in (with_frames, without):
        rows = bodies.batch_rows(state, held)
        curv = bodies.batch_curvature(rows, nu)
        gaps = bodies.batch_gaps(state, held)
        alone = bodies.batch_gap_values(grasp.to_pinocchio(Q), held)
        assert rows.gap.shape == (4, 2) and rows.jac.shape == (4, 2, grasp.nv)
        for b, pairs in enumerate(held):
            q_pin = grasp.to_pinocchio(Q[b])
            g, jac, kept = bodies.rows(Q[b], q_pin, pairs)
            cases |= {pg.model.case for pg, _ in kept}
            np.testing.assert_allclose(rows.gap[b], g, rtol=0, atol=1e-15)
            np.testing.assert_allclose(rows.jac[b], jac, rtol=0, atol=1e-13)
            np.testing.assert_allclose(gaps[b], g, rtol=0, atol=1e-15)
            np.testing.assert_allclose(alone[b], g, rtol=0, atol=1e-15)
            one = bodies.curvature(kept, nu[b])
            np.testing.assert_allclose(curv[b], one, rtol=0, atol=1e-12 * np.abs(one).max())
    assert {"plane-point", "point-line"} <= cases
    # central differences of the batch: every row moved along the same tangent direction
    rows = bodies.batch_rows(with_frames, held)
    curv = bodies.batch_curvature(rows, nu)
    h = 1e-7
    num_j = np.zeros_like(rows.jac)
    num_h = np.zeros_like(curv)
    for i in range(grasp.nv):
        e = np.zeros(grasp.nv)
        e[i] = h
        ends = []
        for sign in (1.0, -1.0):
            moved = np.array([grasp.integrate(q, sign * e) for q in Q])
            state = grasp.state(moved, frames=bodies.frames_held(every))
            ends.append(bodies.batch_rows(state, held))
        num_j[:, :, i] = (ends[0].gap - ends[1].gap) / (2 * h)
        num_h[:, i] = np.einsum("bk,bkv->bv", nu, ends[0].jac - ends[1].jac) / (2 * h)
    np.testing.assert_allclose(rows.jac, num_j, atol=1e-7)
    np.testing.assert_allclose(curv, num_h, atol=1e-5 * (1 + np.abs(curv).max()))


@pytest.fixture(scope="module")
def buckled_pinch() -> Any:
    """The 20 mm pinch squeezed 2 mm: its fingertips pressed together and buckled."""
    grasp = _pinch("ihy-pinch", "contact", "cylinder:diameter=20mm")
    return grasp, underact.initial_grasp(grasp, squeeze=0.002)


def _mirror(grasp: Any, q: np.ndarray) -> np.ndarray:
    """The pinch's configuration mirrored in its symmetry plane: the fingers (and their pads'
    contact coordinates) swapped, the object's x and ψ negated."""
    half = grasp.n_theta // 2
    out = q.copy()
    out[:half], out[half : 2 * half] = q[half : 2 * half], q[:half]
    start = grasp.object_q.start
    pads = slice(2 * half, start)
    out[pads] = q[pads][::-1]
    out[start] *= -1.0
    out[start + 2] *= -1.0
    return out


def test_fingertips_squeezed_together_buckle_to_either_side(buckled_pinch: Any) -> None:
    """The 20 mm pinch squeezed 2 mm: its fingertips meet at about 1.6 mm and, pressed on, one
    slides over the other and the object turns. That equilibrium holds one body contact
    (pushing, no interpenetration), and its mirror image is an equilibrium alike: solved from
    the mirrored configuration it stays there, with the tendons' tensions swapped."""
    from underact.analysis.judge import judge
    from underact.equilibrium import build_equilibrium, solve_equilibrium

    grasp, start = buckled_pinch
    eq = start.equilibrium
    assert start.squeeze_reached == pytest.approx(0.002)
    # the continuation went on past the loss of stability along the softest mode, where the
    # pressed fingertips' symmetric grasp stops being stable (between 1.6 and 1.61 mm)
    gave = start.gave_way
    assert gave is not None and gave.body_contact
    assert 0.0016 < gave.squeeze_before < gave.zero_at < gave.squeeze_after < 0.00162
    assert 0.0 < gave.eigenvalue < 0.03  # N·m/rad, falling (0.039 with the tips apart)
    before = underact.initial_grasp(grasp, squeeze=0.0016).equilibrium
    assert before.problem.bodies and abs(before.q[grasp.object_q][2]) < 1e-9  # not turned
    assert judge(before).margin > 0.0
    assert eq.converged and len(eq.problem.bodies) == 1
    assert eq.body_forces[0] > 0.1 and eq.clearance > -1e-9
    psi = eq.q[grasp.object_q][2]
    assert abs(psi) > 0.3  # buckled: the object turned
    assert abs(eq.mu[0] - eq.mu[1]) > 1.0  # the tendons no longer pull alike
    mirrored = solve_equilibrium(
        build_equilibrium(grasp, start.alpha[::-1], guess=_mirror(grasp, eq.q))
    )
    assert mirrored.converged
    np.testing.assert_allclose(mirrored.q, _mirror(grasp, eq.q), atol=1e-8)
    np.testing.assert_allclose(mirrored.mu, eq.mu[::-1], rtol=1e-7)
    np.testing.assert_allclose(mirrored.body_forces, eq.body_forces, rtol=1e-7)


def test_a_squeeze_step_in_which_fingers_meet_is_cut_without_solving_on(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A squeeze step longer than the shortest in which the fingertips start to touch is cut
    as soon as its first solution (the pairs held before) has them through each other, not
    after solving again with them held (past the buckling that solve takes 30 to 100 slow
    iterations, only for the step to be cut): the 20 mm pinch squeezed 1.6 mm takes that path
    and gets, bit for bit, what solving every step in full gets."""
    from underact import grasping
    from underact.bodies import ADD_GAP
    from underact.equilibrium import build_equilibrium, solve_equilibrium

    grasp = _pinch("ihy-pinch", "contact", "cylinder:diameter=20mm")
    apart = underact.initial_grasp(grasp, squeeze=0.0015)  # the fingertips apart
    assert not apart.equilibrium.problem.bodies
    problem = build_equilibrium(
        grasp, apart.alpha_touch + apart.closing * 0.0016, guess=apart.equilibrium.q
    )
    stopped, begins = grasping._squeeze_step(problem, cut=True)
    assert begins and stopped.converged and stopped.clearance < -ADD_GAP
    assert not stopped.problem.bodies
    full = solve_equilibrium(problem)  # the step solved on: the fingertips pressed together
    assert full.converged and full.problem.bodies and full.clearance > -1e-9
    whole, begins = grasping._squeeze_step(problem, cut=False)  # a step too short to cut
    assert not begins and np.array_equal(whole.q, full.q)

    real = grasping._squeeze_step
    began = []

    def spy(problem: Any, *, cut: bool, max_iterations: int | None = None) -> Any:
        out = real(problem, cut=cut, max_iterations=max_iterations)
        began.append(out[1])
        return out

    monkeypatch.setattr(grasping, "_squeeze_step", spy)
    fast = underact.initial_grasp(grasp, squeeze=0.0016)
    assert any(began)
    monkeypatch.setattr(
        grasping,
        "_squeeze_step",
        lambda problem, *, cut, max_iterations=None: (solve_equilibrium(problem), False),
    )
    slow = underact.initial_grasp(grasp, squeeze=0.0016)
    assert fast.equilibrium.problem.bodies == slow.equilibrium.problem.bodies != ()
    np.testing.assert_array_equal(fast.equilibrium.q, slow.equilibrium.q)
    np.testing.assert_array_equal(fast.equilibrium.mu, slow.equilibrium.mu)
    np.testing.assert_array_equal(fast.equilibrium.body_forces, slow.equilibrium.body_forces)
    assert fast.squeeze_reached == slow.squeeze_reached and fast.gave_way is slow.gave_way is None


def test_a_squeeze_step_past_the_buckling_gives_way_after_a_brief_solve(
    buckled_pinch: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The step toward the buckling of the 20 mm pinch (its chord of λ reaches zero within
    reach) is solved for :data:`~underact.grasping.CROSSING_ITERATIONS` only: its last iterate
    is then on the unstable branch (the constraints met, ``Zᵀ S Z`` indefinite), where the solve
    in full fails after many more iterations, and the continuation switches branch at once.
    A brief solve that converges is the full one, with the settings' own. The squeeze to
    1.65 mm gives, bit for bit, what it gives with the steps solved in full."""
    from underact import grasping
    from underact.equilibrium import SolverSettings, build_equilibrium

    grasp, start = buckled_pinch
    gave = start.gave_way
    assert gave is not None
    below = underact.initial_grasp(grasp, squeeze=gave.squeeze_before)  # the symmetric branch
    assert below.gave_way is None and below.equilibrium.problem.bodies
    problem = build_equilibrium(
        grasp, below.alpha_touch + below.closing * gave.squeeze_after, guess=below.equilibrium.q
    )
    cap = grasping.CROSSING_ITERATIONS
    brief, begins = grasping._squeeze_step(problem, cut=True, max_iterations=cap)
    assert not brief.converged and not begins and brief.iterations == cap
    assert brief.constraint_violation < 1e-11 and grasping._past_stability(brief)
    full, _ = grasping._squeeze_step(problem, cut=True)
    assert not full.converged and full.iterations > cap
    # converged within the cap: the full solve, with the full settings
    on = build_equilibrium(
        grasp, below.alpha_touch + below.closing * 0.0016, guess=below.equilibrium.q
    )
    quick, _ = grasping._squeeze_step(on, cut=True, max_iterations=cap)
    assert quick.converged and quick.settings == SolverSettings() == on.settings
    whole, _ = grasping._squeeze_step(on, cut=True)
    assert quick.iterations == whole.iterations and np.array_equal(quick.q, whole.q)

    real = grasping._squeeze_step
    stops = []

    def spy(problem: Any, *, cut: bool, max_iterations: int | None = None) -> Any:
        out = real(problem, cut=cut, max_iterations=max_iterations)
        stops.append(max_iterations is not None and out[0].iterations == max_iterations)
        return out

    monkeypatch.setattr(grasping, "_squeeze_step", spy)
    fast = underact.initial_grasp(grasp, squeeze=0.00165)
    assert any(stops)
    monkeypatch.setattr(grasping, "CROSSING_ITERATIONS", SolverSettings().max_iterations)
    slow = underact.initial_grasp(grasp, squeeze=0.00165)
    assert fast.gave_way == slow.gave_way and fast.gave_way is not None
    np.testing.assert_array_equal(fast.equilibrium.q, slow.equilibrium.q)
    np.testing.assert_array_equal(fast.equilibrium.mu, slow.equilibrium.mu)


def test_a_squeeze_step_onto_the_unstable_branch_is_cut_after_a_brief_solve(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Squeezed 1.61 mm, the 20 mm pinch steps from 1.6003 mm to 1.61 mm, past the zero of λ
    (1.6054 mm) that the chord over its last two steps does not see yet (λ falls faster once
    the fingertips press). The brief solve stops on the unstable branch and the step is cut
    without the solve in full (which fails after 100 iterations, about 2 s). The next step
    toward the zero sees the crossing, stops there too, and gives way: the object turns
    0.074 rad."""
    from underact import grasping

    grasp = _pinch("ihy-pinch", "contact", "cylinder:diameter=20mm")
    real = grasping._squeeze_step
    calls = []

    def spy(problem: Any, *, cut: bool, max_iterations: int | None = None) -> Any:
        out = real(problem, cut=cut, max_iterations=max_iterations)
        calls.append((problem, max_iterations, out[0]))
        return out

    monkeypatch.setattr(grasping, "_squeeze_step", spy)
    start = underact.initial_grasp(grasp, squeeze=0.00161)
    cap = grasping.CROSSING_ITERATIONS
    stopped = [
        (problem, r)
        for problem, most, r in calls
        if most == cap and not r.converged and r.iterations == cap
    ]
    assert len(stopped) == 2 and all(grasping._past_stability(r) for _, r in stopped)
    assert not any(problem is stopped[0][0] for problem, most, _ in calls if most is None)
    gave = start.gave_way
    assert gave is not None and gave.body_contact
    assert 0.0016 < gave.squeeze_before < gave.zero_at < gave.squeeze_after < 0.00161
    eq = start.equilibrium
    assert eq.converged and abs(eq.q[grasp.object_q][2] - 0.0741) < 5e-4


def test_steps_of_rows_with_numbers_that_are_not_finite_fail_alone() -> None:
    """A row whose Jacobian is not finite (a body pair without a distance) gets no step and a
    reason; the other rows of the batch get theirs."""
    from underact.equilibrium import SolverSettings
    from underact.equilibrium.qp import sqp_steps

    H = np.stack([np.eye(2), np.eye(2)])
    g = np.array([[1.0, 0.0], [1.0, 0.0]])
    J = np.array([[[1.0, 1.0]], [[np.nan, 1.0]]])
    c = np.zeros((2, 1))
    lo, hi = np.full((2, 2), -1.0), np.full((2, 2), 1.0)
    steps = sqp_steps(H, g, J, c, lo, hi, SolverSettings())
    assert steps.solved.tolist() == [True, False]
    assert "not finite" in steps.failure[1] and 0 not in steps.failure
    np.testing.assert_allclose(steps.d[0], [-0.5, 0.5], atol=1e-14)  # min ½|d|² + d₀, d₀ + d₁ = 0


def test_problems_holding_other_pairs_share_a_batch(
    buckled_pinch: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Problems holding different body pairs (the buckled pinch and its mirror image, each
    starting a little off its equilibrium, and the symmetric pressed grasp at its own, which
    stops first) solved as one batch give what each gives alone, with a batch state and with
    one state per row."""
    from dataclasses import replace

    from underact.equilibrium.sqp import solve_batches, solve_single

    grasp, start = buckled_pinch
    eq = start.equilibrium
    mirrored = solve_single(
        replace(
            eq.problem,
            alpha=start.alpha[::-1].copy(),
            guess=_mirror(grasp, eq.q),
            bodies=tuple(
                grasp.bodies.touching(
                    eq.problem.bodies, grasp.bodies.gaps(grasp.to_pinocchio(_mirror(grasp, eq.q)))
                )
            ),
        )
    )
    assert mirrored.converged and mirrored.problem.bodies != eq.problem.bodies
    off = np.zeros(grasp.nv)
    off[: grasp.n_theta] = 1e-3
    # the symmetric grasp pressing its fingertips together, at its own equilibrium: it stops at
    # iteration 0, the others go on without it
    pressed = underact.initial_grasp(grasp, squeeze=0.0016).equilibrium
    assert pressed.problem.bodies and pressed.problem.bodies != eq.problem.bodies
    problems = [
        replace(r.problem, guess=grasp.integrate(r.q, off), alpha=r.problem.alpha + 1e-4)
        for r in (eq, mirrored)
    ]
    problems.insert(1, replace(pressed.problem, guess=pressed.q))
    for batched in (True, False):  # one batch state, or one state per row
        if not batched:
            monkeypatch.setattr(type(grasp), "batched", property(lambda self: False))
        together = solve_batches(problems)
        assert together[1].iterations == 0
        for p, r in zip(problems, together, strict=True):
            alone = solve_single(p)
            assert r.converged and alone.converged and r.problem.bodies == p.bodies
            np.testing.assert_allclose(r.q, alone.q, atol=1e-12)
            np.testing.assert_allclose(r.body_multipliers, alone.body_multipliers, rtol=1e-9)


def test_body_force_rates_match_re_solving() -> None:
    """``∂f/∂α`` of a held body pair (the judge's, from the KKT system (10), which a map uses
    to tell whether a contact lasts into the next node) against central differences of
    re-solved equilibria holding the same pair."""
    from dataclasses import replace

    from underact.analysis.judge import judge
    from underact.equilibrium.sqp import solve_single
    from underact.manifold import _lasting

    grasp = _pinch("ihy-pinch", "contact", "cylinder:diameter=20mm")
    eq = underact.initial_grasp(grasp, squeeze=0.0016).equilibrium  # the fingertips pressed
    node = judge(eq)
    assert node.reason == "" and node.dforce_dalpha is not None and eq.problem.bodies
    assert node.dforce_dalpha.shape == (1, len(grasp.tendons))
    h = 1e-7  # (near the buckling point the force is far from linear: 1.4e-5 at h = 1e-6)
    for i in range(len(grasp.tendons)):
        e = np.zeros(len(grasp.tendons))
        e[i] = h
        plus, minus = (
            solve_single(replace(eq.problem, alpha=eq.problem.alpha + s * e, guess=eq.q))
            for s in (1.0, -1.0)
        )
        assert plus.converged and minus.converged
        rate = (plus.body_forces - minus.body_forces) / (2 * h)
        np.testing.assert_allclose(node.dforce_dalpha[:, i], rate, rtol=1e-6)
        # a step along which the force would vanish ends the contact at the next node
        f, r = eq.body_forces[0], node.dforce_dalpha[0, i]
        held = (eq.problem.bodies, eq.body_forces, node.dforce_dalpha)
        assert _lasting(held, i, -2.0 * f / r) == ()
        assert _lasting(held, i, 0.5 * f / r if r > 0 else -0.5 * f / r) == eq.problem.bodies


def test_closing_that_overshoots_into_the_fingertips_meeting_backs_off(tmp_path: Any) -> None:
    """The iHY pinch with weak proximal drive (4 mm proximal pulleys, 38 mN·m/rad springs: the
    distal joints curl first) closing on a 25 mm cylinder: a Newton step of the closing
    overshoots the object (the free hand does not see it) far enough that the fingertips meet
    where the object is; halved, it reaches the pads' first contact with the fingertips 15 mm
    apart. (It used to end in "the pads do not reach the object".)"""
    from underact.grasping import close_on_object
    from underact.hands import HANDS_DIR

    text = (HANDS_DIR / "ihy" / "ihy-pinch.urdf").read_text(encoding="utf-8")
    for finger in ("f1", "f2"):
        old = f'<underact:pulley joint="{finger}_proximal" radius="0.009"/>'
        assert old in text
        text = text.replace(old, old.replace("0.009", "0.004"))
    assert text.count('stiffness="0.044"') == 2
    text = text.replace('stiffness="0.044"', 'stiffness="0.038"')
    path = tmp_path / "weak-proximal.urdf"
    path.write_text(text, encoding="utf-8")
    grasp = underact.Grasp(
        underact.load_hand(path), underact.parse_object("cylinder:diameter=25mm"), "rolling"
    )
    _, touch = close_on_object(grasp)
    assert touch.converged and not touch.problem.bodies and touch.clearance > 0.01
    eq = underact.initial_grasp(grasp).equilibrium
    assert eq.converged and eq.clearance > 0.0


def test_a_squeeze_that_stays_stable_or_locks_does_not_give_way() -> None:
    """No branch switch where the stability does not run out: the paper's 25 mm pinch, and
    the pin-jointed pinch on 20 mm, whose fingertips lock (their row dependent on the others,
    its smallest eigenvalue far from zero) and stop the squeeze at 1.57 mm, as the report says.
    The report's JSON carries what is known (``gave_way`` null)."""
    paper = underact.initial_grasp(_pinch("ihy-pinch", "contact"))
    assert paper.gave_way is None
    data = underact.build_report(_pinch("ihy-pinch", "contact")).to_dict()
    assert data["initial_grasp"]["gave_way"] is None
    locked = _pinch("ihy-pinch-simple", "contact", "cylinder:diameter=20mm")
    with pytest.raises(underact.grasping.SqueezeNotReached) as caught:
        underact.initial_grasp(locked, squeeze=0.002)
    assert 0.00155 < caught.value.squeeze_reached < 0.00158


def test_answers_of_hpp_fcl_that_are_no_distance_count_as_through(
    pinch_in_contact: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Deep through each other, hpp-fcl's EPA can give witness points at ±10³⁰⁸ m (finite): such
    an answer is no distance (NaN), which the active set takes as interpenetrating (−inf) so
    that the judge cannot keep the node."""
    from underact.bodies import BodyContacts
    from underact.equilibrium.unilateral import _gaps

    grasp, eq = pinch_in_contact
    bodies = grasp.bodies
    k = 12
    original = BodyContacts._plausible

    def implausible(self: Any, pair: int, out: Any) -> bool:
        return False if pair == k else original(self, pair, out)

    # a pair touching: its answer is checked, and found to be no distance
    d = bodies.distances(grasp.to_pinocchio(eq.q))
    far = [int(j) for j in np.flatnonzero(d.gap > 0)]
    assert (
        k in far
        and original(bodies, k, (1e-3, np.full(3, 1e308), d.point_b[k], d.normal[k])) is True
    )
    assert original(bodies, k, (-1e-3, np.full(3, 1e308), d.point_b[k], d.normal[k])) is False
    monkeypatch.setattr(BodyContacts, "_plausible", implausible)
    gap, *_ = bodies._query(k)
    assert np.isnan(gap)
    monkeypatch.setattr(
        BodyContacts, "gaps", lambda self, q: np.where(np.arange(len(self.pairs)) == k, np.nan, 1.0)
    )
    assert _gaps(eq.problem, eq.q)[k] == -np.inf


def test_dependent_contradictory_linearised_rows_fail_at_once() -> None:
    """Two rows asking d₀ = 0 and d₀ = 1 (dependent, contradicting each other): no QP is handed
    to ProxSuite; the failure says why and is no limit's."""
    from underact.equilibrium import SolverSettings
    from underact.equilibrium.qp import proxsuite_step

    W = np.eye(2)
    J = np.array([[1.0, 0.0], [2.0, 0.0]])
    c = np.array([0.0, -1.0])
    step = proxsuite_step(W, np.zeros(2), J, c, np.full(2, -1.0), np.full(2, 1.0), SolverSettings())
    assert not step.solved and not step.infeasible
    assert "dependent and contradict" in step.failure


def test_the_tripods_squeeze_stop_does_not_depend_on_the_process() -> None:
    """Three fingertip pairs meeting at once (the tripod on a 25 mm sphere) stop its squeeze at
    the same squeeze, bit for bit, in processes of different hash seeds (before this stop's
    body-contact changes it varied from 1.253 to 1.262 mm with the seed; which change settled
    it was not isolated: hpp-fcl's cached GJK guess alone does not bring the variation back)."""
    import subprocess
    import sys

    code = (
        "import underact; g = underact.Grasp(underact.load_hand('ihy-tripod'), "
        "underact.parse_object('sphere:diameter=25mm'), 'point'); "
        "print(repr(underact.initial_grasp(g, squeeze=0.002, require=False).squeeze_reached))"
    )
    stops = {
        subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            check=True,
            env={**__import__("os").environ, "PYTHONHASHSEED": seed},
        ).stdout.strip()
        for seed in ("1", "2")
    }
    assert len(stops) == 1 and 0.00124 < float(stops.pop()) < 0.00127


def test_a_pair_through_at_a_predicted_guess_is_held_from_the_start(monkeypatch: Any) -> None:
    """The 20 mm pinch's first map level: two of its predicted guesses have the fingertips
    0.37 mm through each other. With the map's ``guess_depth`` (any depth: a predicted
    equilibrium) the pair is held from the first solve, in one active-set round instead of
    two, and the equilibria are the same."""
    from underact.equilibrium import solve_equilibria
    from underact.equilibrium.unilateral import GUESS_DEPTH
    from underact.manifold import map_manifold

    grasp = _pinch("ihy-pinch", "contact", "cylinder:diameter=20mm")
    root = underact.initial_grasp(grasp, squeeze=0.0015).equilibrium
    levels: list[list[Any]] = []
    map_manifold(grasp, root, step=0.00025, alpha_range=(-0.00025, 0.00025), observe=levels.append)
    problems = levels[0]
    gaps = [grasp.bodies.gaps(grasp.to_pinocchio(p.guess)).min() for p in problems]
    assert sum(g < -GUESS_DEPTH for g in gaps) == 2
    import underact.equilibrium.sqp as sqp

    rounds = []
    batches = sqp.solve_batches
    monkeypatch.setattr(sqp, "solve_batches", lambda ps: rounds.append(len(ps)) or batches(ps))
    by_default = solve_equilibria(problems, body_starts=[None] * len(problems))
    assert len(rounds) == 2
    rounds.clear()
    predicted = solve_equilibria(
        problems, body_starts=[None] * len(problems), guess_depth=float("inf")
    )
    assert len(rounds) == 1
    for a, b in zip(by_default, predicted, strict=True):
        assert a.converged and b.converged and a.problem.bodies == b.problem.bodies
        np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-10)
    assert sum(bool(r.problem.bodies) for r in predicted) == 2
