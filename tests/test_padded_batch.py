"""Problems holding different numbers of body rows in one SQP batch (docs/derivations.md, "Body
contacts", padded batches): every row's body rows are padded to the batch's most with padding
rows that change none of its numbers — at the QP a dummy coordinate pins each one
(:func:`~underact.equilibrium.qp.pad_with_dummies`), the body rows' evaluation pads them with
zeros (:meth:`~underact.bodies.BodyContacts.batch_rows`), and the results drop them. So a
batch gives, row by row, what each problem gives alone, and a body map is node for node the
map solved with the problems grouped by the number of rows they hold."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

import underact
import underact.equilibrium.sqp as sqp
from underact.equilibrium import Equilibrium, EquilibriumProblem, SolverSettings, build_equilibrium
from underact.equilibrium.qp import pad_with_dummies, sqp_steps
from underact.grasping import initial_grasp
from underact.manifold import map_manifold

SETTINGS = SolverSettings()
#: ihy-tripod, 40 mm sphere, point contacts, 1 mm squeeze: offsets of the tendon inputs [mm]
#: from its initial grasp where it holds no body pair, and where it holds two (two fingers
#: pressed on each other beside the object: pairs 20 and 23).
FREE = (-1.5, -1.5, -1.5)
TWO_PAIRS = (-2.0, -1.5, -1.5)


def test_padding_by_dummy_coordinates_changes_no_step() -> None:
    """Problems holding 0, 1 and 2 body rows in one batch of 2 body-row slots: with a dummy
    coordinate per slot pinning each padding row, ``sqp_steps`` of the padded batch gives every
    problem the step, multipliers and limits it gets alone with its real rows — indefinite
    ``S`` (convexified) and crossed limits included."""
    rng = np.random.default_rng(7)
    n, m_eq, r = 9, 3, 2
    held = [0, 1, 2, 1, 0, 2]
    A = rng.normal(size=(len(held), n, n))
    H = 0.5 * (A + np.swapaxes(A, -1, -2))  # indefinite: convexified on null(J)
    g = rng.normal(size=(len(held), n))
    J = np.zeros((len(held), m_eq + r, n))
    c = np.zeros((len(held), m_eq + r))
    J[:, :m_eq] = rng.normal(size=(len(held), m_eq, n))
    c[:, :m_eq] = 0.1 * rng.normal(size=(len(held), m_eq))
    padding = np.zeros((len(held), r), dtype=bool)
    for b, k in enumerate(held):
        J[b, m_eq : m_eq + k] = rng.normal(size=(k, n))
        c[b, m_eq : m_eq + k] = 0.05 * rng.normal(size=k)
        padding[b, k:] = True
    lo, hi = np.full((len(held), n), -0.3), np.full((len(held), n), 0.3)
    padded = sqp_steps(*pad_with_dummies(H, g, J, c, lo, hi, padding), SETTINGS)
    assert padded.solved.all()
    assert np.abs(padded.d[:, n:]).max() <= 1e-12 and np.abs(padded.z[:, n:]).max() <= 1e-12
    crossed = 0
    for b, k in enumerate(held):
        rows = m_eq + k
        alone = sqp_steps(
            H[b : b + 1],
            g[b : b + 1],
            J[b : b + 1, :rows],
            c[b : b + 1, :rows],
            lo[b : b + 1],
            hi[b : b + 1],
            SETTINGS,
        )
        assert alone.solved[0]
        assert padded.d[b, :n] == pytest.approx(alone.d[0], abs=1e-10)
        assert padded.y[b, :rows] == pytest.approx(alone.y[0], abs=1e-8)
        assert padded.z[b, :n] == pytest.approx(alone.z[0], abs=1e-8)
        assert np.abs(padded.y[b, rows:]).max(initial=0.0) <= 1e-12
        crossed += int(np.any(alone.z[0] != 0.0))
    assert crossed >= 2  # limits held in some of them


def _tripod(bodies: str) -> tuple[Any, Equilibrium]:
    grasp = underact.Grasp(
        underact.load_hand("ihy-tripod"),
        underact.parse_object("sphere:diameter=40mm"),
        "point",
        bodies=bodies,
    )
    return grasp, initial_grasp(grasp, squeeze=0.001).equilibrium


def _at(grasp: Any, root: Equilibrium, offset_mm: Sequence[float], guess: Any) -> Any:
    alpha = root.problem.alpha + 1e-3 * np.asarray(offset_mm)
    return build_equilibrium(grasp, alpha, guess=guess)


def test_ragged_body_rows_are_each_configurations_own_then_zeros() -> None:
    """``batch_rows``/``batch_gaps`` of configurations holding 0, 1 and 2 pairs, padded to 3:
    each configuration's rows (gaps, Jacobians, curvature) are those it has alone, then zero
    rows; the curvature reads no padding (a multiplier there changes nothing)."""
    grasp, root = _tripod("contact")
    bodies = grasp.bodies
    two = underact.solve_equilibrium(_at(grasp, root, TWO_PAIRS, root.q))
    assert len(two.problem.bodies) == 2
    pair_a, pair_b = two.problem.bodies
    held = [(), (pair_b,), (pair_a, pair_b)]
    rng = np.random.default_rng(2)
    q = np.array([grasp.integrate(two.q, 1e-4 * rng.standard_normal(grasp.nv)) for _ in held])
    frames = bodies.frames_held([pair_a, pair_b])
    state = grasp.state(q, frames=frames, order=2)
    rows = bodies.batch_rows(state, held, pad_to=3)
    gaps = bodies.batch_gaps(grasp.state(q, frames=frames), held, pad_to=3)
    assert rows.gap.shape == (3, 3) and rows.jac.shape == (3, 3, grasp.nv)
    nu = rng.standard_normal((3, 3))
    curvature = bodies.batch_curvature(rows, nu)
    for b, pairs in enumerate(held):
        k = len(pairs)
        alone_state = grasp.state(q[b], frames=frames, order=2)
        alone = bodies.batch_rows(alone_state, [pairs])
        np.testing.assert_allclose(rows.gap[b, :k], alone.gap, rtol=0, atol=1e-15)
        np.testing.assert_allclose(gaps[b, :k], alone.gap, rtol=0, atol=1e-15)
        np.testing.assert_allclose(rows.jac[b, :k], alone.jac, rtol=0, atol=1e-13)
        assert not rows.gap[b, k:].any() and not gaps[b, k:].any() and not rows.jac[b, k:].any()
        expected = bodies.batch_curvature(alone, nu[b, :k]) if k else 0.0
        np.testing.assert_allclose(curvature[b], expected, rtol=1e-12, atol=1e-12)
    assert np.abs(curvature[2]).max() > 1e-6  # (the curvature is there to compare)


def _problems(bodies: str) -> list[EquilibriumProblem]:
    """Tripod problems holding 0, 1 and 2 body pairs (with friction: anchors of 0, 1 and 2
    tangent rows), the first holding none; each warm-started away from its solution."""
    grasp, root = _tripod(bodies)
    free = underact.solve_equilibrium(_at(grasp, root, FREE, root.q))
    assert free.converged and not free.problem.bodies
    contact = grasp if bodies == "contact" else _tripod("contact")[0]
    two = underact.solve_equilibrium(_at(contact, root, TWO_PAIRS, root.q))
    assert two.converged and len(two.problem.bodies) == 2
    pair_a, pair_b = two.problem.bodies
    near = (-1.8, -1.5, -1.5)
    cases: list[tuple[tuple[float, ...], tuple[int, ...], tuple[int, ...]]] = [
        (FREE, (), ()),  # (offset, pairs, tangents kept of each pair's anchor)
        (near, (pair_a, pair_b), (0, 2)),
        (TWO_PAIRS, (pair_a,), (2,)),
        ((-1.9, -1.5, -1.5), (pair_b,), (1,)),
        ((-1.7, -1.5, -1.5), (), ()),
        (TWO_PAIRS, (pair_a, pair_b), (1, 0)),
    ]
    out = []
    for offset, pairs, tangents in cases:
        p = replace(_at(grasp, root, offset, free.q if pairs else root.q), bodies=pairs)
        if bodies == "friction":
            q_pin = grasp.to_pinocchio(two.q)  # anchors where the two pairs touch
            anchors = [grasp.bodies.anchor(q_pin, k) for k in pairs]
            kept = zip(anchors, tangents, strict=True)
            p = replace(p, anchors=tuple(a.with_tangents(range(t)) for a, t in kept))
        out.append(p)
    return out


def _assert_same(together: Equilibrium, alone: Equilibrium, *, atol_q: float = 1e-10) -> None:
    assert (together.status, together.reason) == (alone.status, alone.reason)
    assert together.iterations == alone.iterations
    np.testing.assert_allclose(together.q, alone.q, rtol=0, atol=atol_q)
    for a, b in [
        (together.lam, alone.lam),
        (together.mu, alone.mu),
        (together.body_multipliers, alone.body_multipliers),
        (together.limit_forces, alone.limit_forces),
    ]:
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-9)
    assert together.active_limits == alone.active_limits
    ka, kb = together.kkt, alone.kkt
    assert ka is not None and kb is not None
    nv = together.problem.grasp.nv
    assert ka.jacobian.shape == kb.jacobian.shape == (together.problem.n_rows, nv)
    np.testing.assert_allclose(ka.jacobian, kb.jacobian, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ka.pseudo_stiffness, kb.pseudo_stiffness, rtol=1e-7, atol=1e-8)
    assert together.stationarity == pytest.approx(alone.stationarity, abs=1e-10)
    assert together.constraint_violation == pytest.approx(alone.constraint_violation, abs=1e-12)
    # the KKT data kept is the problem's own, as evaluated anew from it
    fresh = replace(together, kkt=None, state=None).kkt_data()
    np.testing.assert_allclose(ka.jacobian, fresh.jacobian, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ka.pseudo_stiffness, fresh.pseudo_stiffness, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("bodies", ["contact", "friction"])
def test_a_batch_of_rows_holding_different_numbers_of_pairs(bodies: str, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """One SQP batch of problems holding 0, 1 and 2 pairs (with friction 0, 1 and 2 tangent
    rows per anchor, 0 to 3 in all), the first holding none: row by row what each problem
    gives alone — solved as a batch of one and by the single path."""
    problems = _problems(bodies)
    layouts = {(len(p.bodies), p.n_body_rows) for p in problems}
    assert {n for n, _ in layouts} == {0, 1, 2}
    assert len(layouts) == (3 if bodies == "contact" else 5)
    if bodies == "friction":
        assert {len(a.tangents) for p in problems for a in p.anchors} == {0, 1, 2}
    batches: list[int] = []
    solve = sqp._solve

    def counted(ps: Sequence[EquilibriumProblem], *, single: bool) -> list[Equilibrium]:
        batches.append(len(ps))
        return solve(ps, single=single)

    monkeypatch.setattr(sqp, "_solve", counted)
    together = sqp.solve_batches(problems)
    assert batches == [len(problems)]  # one SQP batch
    assert sum(r.converged for r in together) >= len(problems) - 1
    assert max(r.iterations for r in together) >= 3
    for p, r in zip(problems, together, strict=True):
        assert r.problem is p and len(r.body_multipliers) == p.n_body_rows
        _assert_same(r, sqp.solve_batches([p])[0])
        _assert_same(r, sqp.solve_single(p))
    # evaluated row by row (a grasp whose plugins do not broadcast), padded the same
    grasp = problems[0].grasp
    monkeypatch.setattr(type(grasp.contacts[0]), "batched", False)
    assert not grasp.batched
    for r, looped in zip(together, sqp.solve_batches(problems), strict=True):
        _assert_same(looped, r)


def _grouped(problems: Sequence[EquilibriumProblem]) -> list[Equilibrium]:
    """``solve_batches`` with the problems grouped by the number of body rows they hold, as it
    grouped them before padded batches."""
    out: list[Equilibrium | None] = [None] * len(problems)
    groups: dict[tuple[int, int], list[int]] = {}
    for i, p in enumerate(problems):
        groups.setdefault((len(p.bodies), p.n_body_rows), []).append(i)
    for members in groups.values():
        for i, r in zip(members, SOLVE_BATCHES([problems[i] for i in members]), strict=True):
            out[i] = r
    return [r for r in out if r is not None]


SOLVE_BATCHES = sqp.solve_batches


@pytest.mark.parametrize(
    ("hand", "shape", "contact", "squeeze", "window", "bodies"),
    [
        ("ihy-pinch", "cylinder:diameter=20mm", "rolling", 0.0015, 0.02, "contact"),
        ("ihy-tripod", "sphere:diameter=40mm", "point", 0.001, 0.002, "friction"),
    ],
)
def test_body_map_is_node_for_node_the_grouped_one(  # type: ignore[no-untyped-def]
    hand: str,
    shape: str,
    contact: str,
    squeeze: float,
    window: float,
    bodies: str,
    monkeypatch,
) -> None:
    """The bench's pinch body map (and the tripod's with friction, coarser) with padded batches
    is node for node the map solved with every round's problems grouped by the number of body
    rows they hold (as before: one SQP batch per group), and takes fewer SQP batches."""
    grasp = underact.Grasp(
        underact.load_hand(hand), underact.parse_object(shape), contact, bodies=bodies
    )
    root = initial_grasp(grasp, squeeze=squeeze).equilibrium
    step = 0.00025 if hand == "ihy-pinch" else 0.0005
    mixed: list[Counter[tuple[int, int]]] = []
    batches = [0]
    solve = sqp._solve

    def counted(ps: Sequence[EquilibriumProblem], *, single: bool) -> list[Equilibrium]:
        batches[0] += 1
        return solve(ps, single=single)

    def observed(ps: Sequence[EquilibriumProblem]) -> list[Equilibrium]:
        layouts = Counter((len(p.bodies), p.n_body_rows) for p in ps)
        if len(layouts) > 1:
            mixed.append(layouts)
        return SOLVE_BATCHES(ps)

    monkeypatch.setattr(sqp, "_solve", counted)
    monkeypatch.setattr(sqp, "solve_batches", observed)
    padded = map_manifold(grasp, root, step=step, alpha_range=(-window, window))
    padded_batches = batches[0]
    monkeypatch.setattr(sqp, "solve_batches", _grouped)
    batches[0] = 0
    grouped = map_manifold(grasp, root, step=step, alpha_range=(-window, window))
    assert len(mixed) >= 3 and padded_batches <= batches[0] - len(mixed)
    assert int(np.sum(padded.body_contacts > 0)) >= 10
    np.testing.assert_array_equal(padded.grid, grouped.grid)
    np.testing.assert_array_equal(padded.parent, grouped.parent)
    np.testing.assert_array_equal(padded.reason, grouped.reason)
    np.testing.assert_array_equal(padded.body_contacts, grouped.body_contacts)
    np.testing.assert_allclose(padded.q, grouped.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(padded.margin, grouped.margin, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(padded.clearance, grouped.clearance, rtol=0, atol=1e-10)
