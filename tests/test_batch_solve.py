"""One solver on many problems: a batch gives, problem by problem, what each problem solved alone
gives, and what the solver gave before it was one (recorded with the code of commit 1e6a78a on
today's hand files: ``tests/data/record_equilibria.py``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import underact
import underact.manifold
from underact.equilibrium import (
    Equilibrium,
    EquilibriumProblem,
    Status,
    build_equilibrium,
    solve_equilibria,
    solve_equilibrium,
)
from underact.grasping import initial_grasp
from underact.manifold import judge, judge_batch, map_manifold

#: Equilibria recorded by the code of commit 1e6a78a (its single-problem SQP) on the bundled hands
#: as they are now (the T42-based iHY geometry), per hand: offsets of the tendon inputs from the
#: initial grasp, warm-started from it. ``_meta`` names the code commit and the SHA-256 of each
#: hand file; regenerate with ``tests/data/record_equilibria.py`` when a hand file changes.
DATA = Path(__file__).parent / "data"
RECORDED = json.loads((DATA / "equilibria-1e6a78a-on-t42-geometry.json").read_text())

#: planar (a variant from hands/variants among them) and spatial
HANDS = {
    "ihy-pinch": ("cylinder:diameter=25mm", "rolling"),
    "ihy-pinch-simple": ("cylinder:diameter=25mm", "rolling"),
    "ihy-pin-distal": ("cylinder:diameter=25mm", "rolling"),
    "ihy-tripod": ("sphere:diameter=25mm", "point"),
}


def test_the_record_is_of_these_hand_files() -> None:
    """The record was made by the old code (1e6a78a) on exactly the hand files shipped now."""
    import hashlib

    from underact.hands import HANDS_DIR

    meta = RECORDED["_meta"]
    assert meta["code_commit"].startswith("1e6a78a")
    for file, digest in meta["hand_files_sha256"].items():
        assert hashlib.sha256((HANDS_DIR / file).read_bytes()).hexdigest() == digest, (
            f"{file} changed since the record: rerun tests/data/record_equilibria.py with 1e6a78a"
        )


@pytest.fixture(scope="module")
def recorded() -> dict[str, tuple[Any, list[EquilibriumProblem], list[dict[str, Any]]]]:
    out = {}
    for name, (shape, contact) in HANDS.items():
        grasp = underact.Grasp(
            underact.load_hand(name), underact.parse_object(shape), contact, bodies="ignore"
        )
        root = initial_grasp(grasp).equilibrium
        rec = RECORDED[name]
        np.testing.assert_allclose(root.q, rec["root_q"], rtol=0, atol=1e-12)
        problems = [
            build_equilibrium(grasp, root.problem.alpha + np.array(e["offset"]), guess=root.q)
            for e in rec["eq"]
        ]
        out[name] = (grasp, problems, rec["eq"])
    return out


def assert_same(a: Equilibrium, b: Equilibrium, *, atol_q: float = 1e-11) -> None:
    assert a.status == b.status
    if a.converged:
        assert a.iterations == b.iterations
        assert a.reason == b.reason
    else:
        # a failed QP is re-solved without ProxSuite's early exit where its infeasibility
        # certificate is false; that run to its iteration limit ends within ~1e-11 of the same
        # point from a batch's and a single problem's (bitwise different) matrices, so the
        # iteration of failure may differ by one, and the reason quotes ProxSuite's residuals
        assert abs(a.iterations - b.iterations) <= 1
        assert a.reason.split("(")[0] == b.reason.split("(")[0]
        return
    assert a.active_limits == b.active_limits
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=atol_q)
    np.testing.assert_allclose(a.lam, b.lam, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(a.mu, b.mu, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(a.limit_forces, b.limit_forces, atol=1e-9)
    assert a.kkt is not None and b.kkt is not None
    np.testing.assert_allclose(a.kkt.pseudo_stiffness, b.kkt.pseudo_stiffness, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a.kkt.jacobian, b.kkt.jacobian, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("name", list(HANDS))
def test_batch_equals_each_problem_alone(recorded, name: str) -> None:  # type: ignore[no-untyped-def]
    grasp, problems, _ = recorded[name]
    assert grasp.batched  # planar and spatial contacts alike broadcast over the batch
    together = solve_equilibria(problems)
    assert len(together) == len(problems)
    for problem, batch_result in zip(problems, together, strict=True):
        assert batch_result.problem is problem
        assert_same(batch_result, solve_equilibrium(problem))


def test_row_by_row_evaluation_equals_the_batch(recorded, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """A grasp with a plugin that does not broadcast is evaluated row by row inside the same
    loop: the same results as the batch state (here the tripod's point contacts, told not to)."""
    grasp, problems, _ = recorded["ihy-tripod"]
    batch = solve_equilibria(problems)
    monkeypatch.setattr(type(grasp.contacts[0]), "batched", False)
    assert not grasp.batched
    for together, looped in zip(batch, solve_equilibria(problems), strict=True):
        assert_same(together, looped)


@pytest.mark.parametrize("name", list(HANDS))
def test_results_equal_the_recorded_ones(recorded, name: str) -> None:  # type: ignore[no-untyped-def]
    _, problems, records = recorded[name]
    outcome = {"same": 0, "settled now": 0, "failed both": 0}
    for result, rec in zip(solve_equilibria(problems), records, strict=True):
        if rec["status"] != "converged" and result.converged:
            # before, ProxSuite failed a step of this problem (an infeasible QP it reported);
            # the active set settles that step now, and the solver goes on to an equilibrium:
            # checked here by its own residuals and by the limits it rests on
            assert result.active_limits
            assert result.stationarity <= result.settings.stationarity_tol
            outcome["settled now"] += 1
            continue
        if rec["status"] != "converged":
            # beyond the grasp (a tendon input that the hand cannot reach with these contacts):
            # both solvers stop with an infeasible QP step
            assert rec["status"] == "qp_failed" and result.status is Status.QP_FAILED
            outcome["failed both"] += 1
            continue
        outcome["same"] += 1
        assert result.status is Status.CONVERGED
        assert result.active_limits.labels == tuple(rec["active_limits"])
        # to the solver's precision: the line search's second-order correction takes steps
        # the old one backtracked, and stops at another iterate within the stationarity
        # tolerance (one tripod problem: 3 iterations, not 5; 8.7e-11 rad apart)
        np.testing.assert_allclose(result.q, rec["q"], rtol=0, atol=2e-10)
        np.testing.assert_allclose(result.lam, rec["lam"], rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(result.mu, rec["mu"], rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(result.limit_forces, rec["limit_forces"], atol=1e-9)
        assert result.energy == pytest.approx(rec["energy"], rel=1e-10, abs=1e-15)
    expected = {
        "ihy-pinch": {"same": 8, "settled now": 0, "failed both": 0},
        "ihy-pinch-simple": {"same": 8, "settled now": 0, "failed both": 0},
        "ihy-pin-distal": {"same": 6, "settled now": 0, "failed both": 2},
        "ihy-tripod": {"same": 5, "settled now": 2, "failed both": 1},
    }
    assert outcome == expected[name]


def test_one_problem_alone_equals_it_inside_a_batch_of_many(recorded) -> None:  # type: ignore[no-untyped-def]
    """Problems of several hands in one call, in mixed order: each grasp's problems form one
    batch, and every result is the problem's own."""
    everything = [(name, k) for k in range(8) for name in HANDS]
    problems = [recorded[name][1][k] for name, k in everything]
    results = solve_equilibria(problems)
    for problem, result in zip(problems, results, strict=True):
        assert result.problem is problem
    pick = everything.index(("ihy-pinch", 6))
    assert_same(results[pick], solve_equilibrium(problems[pick]))
    pick = everything.index(("ihy-tripod", 5))
    assert_same(results[pick], solve_equilibrium(problems[pick]))
    assert solve_equilibria([]) == []


def test_held_coordinates_and_free_hands_in_a_batch(recorded) -> None:  # type: ignore[no-untyped-def]
    """The free hand (no contact rows, object and contact parameters held) on the batch."""
    grasp, problems, _ = recorded["ihy-pinch"]
    fixed = tuple(range(grasp.n_theta, grasp.nv))
    free_hand = [
        build_equilibrium(grasp, p.alpha + 0.004, guess=p.guess, fixed=fixed, use_contacts=False)
        for p in problems[:4]
    ]
    for problem, result in zip(free_hand, solve_equilibria(free_hand), strict=True):
        alone = solve_equilibrium(problem)
        assert alone.converged
        assert_same(result, alone)
        np.testing.assert_array_equal(result.q[list(fixed)], problem.guess[list(fixed)])


@pytest.fixture(scope="module")
def mapped():  # type: ignore[no-untyped-def]
    hand = underact.load_hand("ihy-pinch")
    grasp = underact.Grasp(
        hand, underact.parse_object("cylinder:diameter=20mm"), "rolling", bodies="ignore"
    )
    root = initial_grasp(grasp).equilibrium
    m = map_manifold(grasp, root, step=0.001)
    # every node again, from its parent's equilibrium moved by the first-order predictor
    problems = []
    for k in range(1, len(m.grid)):
        parent = judge(
            solve_equilibrium(
                build_equilibrium(grasp, m.alpha[m.parent[k]], guess=m.q[m.parent[k]])
            )
        )
        offset = (m.grid[k] - m.grid[m.parent[k]]) * m.step
        assert parent.dq_dalpha is not None
        guess = grasp.integrate(parent.equilibrium.q, parent.dq_dalpha @ offset)
        problems.append(build_equilibrium(grasp, m.alpha[k], guess=guess))
    return grasp, root, m, problems


def test_map_nodes_batch_equals_alone(mapped) -> None:  # type: ignore[no-untyped-def]
    _, _, _, problems = mapped
    batch = solve_equilibria(problems)
    assert any(r.active_limits for r in batch)  # some of them at a limit
    for problem, together in zip(problems, batch, strict=True):
        alone = solve_equilibrium(problem)
        assert (together.status, together.iterations) == (alone.status, alone.iterations)
        assert together.active_limits == alone.active_limits
        np.testing.assert_allclose(together.q, alone.q, rtol=0, atol=1e-11)
        if judge(alone).reason == "singular":
            continue  # dependent constraints (limits on): the multipliers are not unique
        np.testing.assert_allclose(together.lam, alone.lam, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(together.mu, alone.mu, rtol=1e-8, atol=1e-10)


def test_batch_judgement_equals_single_judgement(mapped) -> None:  # type: ignore[no-untyped-def]
    _, _, _, problems = mapped
    batch = solve_equilibria(problems)
    for eq, node in zip(batch, judge_batch(batch), strict=True):
        alone = judge(eq)
        assert node.reason == alone.reason
        for a, b in [
            (node.margin, alone.margin),
            (node.friction, alone.friction),
            (node.min_normal, alone.min_normal),
        ]:
            assert (np.isnan(a) and np.isnan(b)) or a == pytest.approx(b, rel=1e-7, abs=1e-10)
        assert node.clearance == pytest.approx(alone.clearance, abs=1e-6)
        assert (node.dq_dalpha is None) == (alone.dq_dalpha is None)
        if node.dq_dalpha is not None and alone.dq_dalpha is not None:
            np.testing.assert_allclose(node.dq_dalpha, alone.dq_dalpha, rtol=1e-7, atol=1e-9)


def test_judge_agrees_with_analyse_stability(mapped) -> None:  # type: ignore[no-untyped-def]
    """The node judge and analyse_stability read the same core."""
    from underact.analysis.stability import ConditionName, analyse_stability

    _, _, _, problems = mapped
    for eq, node in zip(problems[:40], judge_batch(solve_equilibria(problems[:40])), strict=True):
        st = analyse_stability(node.equilibrium)
        margin = st.condition(ConditionName.POSITIVE_REDUCED_STIFFNESS).margin
        assert node.margin == pytest.approx(margin, rel=1e-12, abs=1e-15)
        if node.reason == "":
            assert st.stable
        assert eq is node.equilibrium.problem


def test_map_does_not_depend_on_batching(mapped, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    grasp, root, m, _ = mapped
    monkeypatch.setattr(
        underact.manifold, "solve_equilibria", lambda ps: [solve_equilibrium(p) for p in ps]
    )
    monkeypatch.setattr(
        underact.manifold,
        "judge_batch",
        lambda rs, max_friction=None: [judge(r, max_friction=max_friction) for r in rs],
    )
    single = map_manifold(grasp, root, step=0.001)
    np.testing.assert_array_equal(single.grid, m.grid)
    np.testing.assert_array_equal(single.parent, m.parent)
    np.testing.assert_array_equal(single.reason, m.reason)
    np.testing.assert_allclose(single.q, m.q, atol=1e-11)
    np.testing.assert_allclose(single.margin, m.margin, rtol=1e-7, atol=1e-10)


def test_kept_solver_state_survives_other_evaluations(mapped) -> None:  # type: ignore[no-untyped-def]
    """The state an equilibrium keeps gives the same stability and sensitivity as a fresh one,
    after the shared Pinocchio data has been used for other configurations."""
    from dataclasses import replace

    from underact.analysis.sensitivity import analyse_sensitivity
    from underact.analysis.stability import analyse_stability

    grasp, _, m, problems = mapped
    eq = solve_equilibrium(problems[3])
    assert eq.converged and eq.state is not None and eq.kinematics() is eq.state
    for q in m.q[1:6]:
        grasp.state(q)  # overwrite the shared Pinocchio data
    kept, fresh = eq, replace(eq, state=None, kkt=None)
    a, b = analyse_stability(kept), analyse_stability(fresh)
    np.testing.assert_allclose(a.pseudo_stiffness, b.pseudo_stiffness, atol=1e-13)
    np.testing.assert_allclose(a.active_jacobian, b.active_jacobian, atol=1e-15)
    ca = analyse_sensitivity(kept, a).compliance.matrix
    np.testing.assert_allclose(ca, analyse_sensitivity(fresh, b).compliance.matrix, rtol=1e-10)
    # a configuration changed by hand is not paired with the old kinematics or KKT data
    moved = replace(eq, q=m.q[5])
    assert moved.kinematics() is not eq.state
    assert moved.kkt_data() is not eq.kkt
    with pytest.raises(KeyError, match="kept state"):
        eq.state.jacobian(
            next(f for f in range(grasp.hand.pin_model.nframes) if f not in grasp.frames)
        )


def test_tripod_map_does_not_depend_on_batching(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The spatial tripod's map on the batch path (point contacts and the free-flyer object
    broadcast) is node for node the map solved and judged one node at a time (pads only: a
    problem holding a body contact is solved alone either way)."""
    grasp = underact.Grasp(
        underact.load_hand("ihy-tripod"),
        underact.parse_object("sphere:diameter=40mm"),
        "point",
        bodies="ignore",
    )
    assert grasp.batched
    root = initial_grasp(grasp).equilibrium
    window = (-0.002, 0.002)
    batch = map_manifold(grasp, root, step=0.001, alpha_range=window)
    monkeypatch.setattr(
        underact.manifold, "solve_equilibria", lambda ps: [solve_equilibrium(p) for p in ps]
    )
    monkeypatch.setattr(
        underact.manifold,
        "judge_batch",
        lambda rs, max_friction=None: [judge(r, max_friction=max_friction) for r in rs],
    )
    single = map_manifold(grasp, root, step=0.001, alpha_range=window)
    assert len(batch.grid) > 50 and 0 < batch.stable.sum() < len(batch.grid)
    np.testing.assert_array_equal(single.grid, batch.grid)
    np.testing.assert_array_equal(single.parent, batch.parent)
    np.testing.assert_array_equal(single.reason, batch.reason)
    np.testing.assert_allclose(single.q, batch.q, rtol=0, atol=1e-11)
    np.testing.assert_allclose(single.margin, batch.margin, rtol=1e-7, atol=1e-10)
